seed: 0
torch_threads: 1
env:
  arm: arm_2dof
  max_steps: 800
  control_timestep: 0.01
  success_reward: 10.0
  step_penalty: 0.001
  action_deg: 1.0
  joints: servo
  observe_size: false
layout:
  train:
    radii:
    - 0.35
    - 0.5
    - 0.65
    - 0.8
    azimuths: 18
    azimuth_offset_deg: 0.0
    elevations_deg:
    - 0.0
  test:
    radii:
    - 0.425
    - 0.575
    - 0.725
    azimuths: 8
    azimuth_offset_deg: 10.0
    elevations_deg:
    - 0.0
curriculum:
  condition: simplification
  episode_threshold: 20
  performance_threshold: 0.9
  window: 20
  s_min: 0.01
  s_max: 0.06
  delta_plus: 0.006
  delta_minus: 0.003
story:
  count: null
  end_rule: consecutive
  reliable_successes: 20
  fine_tune_episodes: 50
  max_steps: 300000
  max_episodes: 1500
memory:
  capacity: 1000000
  relabel_size: false
  main_episodes: all
agent:
  hidden:
  - 400
  - 400
  actor_lr: 0.0001
  critic_lr: 0.0002
  gamma: 0.99
  tau: 0.001
  batch_size: 64
  sigma_start: 0.3
  sigma_end: 0.05
  sigma_episodes: 300
  sigma_schedule: run
  device: cpu
  compile: true
  update: auto
evaluation:
  every: 1
  seed: 12345
  train: true
  test: true
recording:
  stories: []
  every: 10
