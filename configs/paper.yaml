# The paper's protocol with SPEC defaults, task simplification condition.
# Every key is optional; anything left out takes its default (arm_reach/config.py).
seed: 0
env:
  arm: arm_2dof
  max_steps: 800
  control_timestep: 0.01  # seconds per agent step: 5 physics steps of 0.002 s (SPEC section 2)
curriculum:
  condition: simplification
  episode_threshold: 20
  performance_threshold: 0.9
  window: 20
  s_min: 0.01
  s_max: 0.06          # SPEC section 4, chosen by bench/controller_sweep.py (docs/RESULTS.md)
  delta_plus: 0.006
  delta_minus: 0.003
story:
  count: null          # all 72 training targets
  end_rule: consecutive   # 20 successes at s_min in a row (the paper's text, SPEC section 6)
  reliable_successes: 20
  fine_tune_episodes: 50
  max_steps: 300000    # learning steps; the same cap for both conditions (docs/RESULTS.md)
  max_episodes: 1500   # backstop
memory:
  capacity: 1000000
agent:
  hidden: [400, 400]   # SPEC section 7, chosen on the quick protocol (docs/RESULTS.md, session 15);
                       # paper-shallow.yaml has [400]
  actor_lr: 0.0001
  critic_lr: 0.0002
  gamma: 0.99
  tau: 0.001
  batch_size: 64
  sigma_start: 0.3
  sigma_end: 0.05
  sigma_episodes: 300
evaluation:
  every: 1
