seed: 2
torch_threads: 1
env:
  arm: arm_6dof
  max_steps: 800
  success_reward: 10.0
  step_penalty: 0.001
  action_deg: 1.0
layout:
  train:
    radii:
    - 0.4
    - 0.6
    - 0.8
    azimuths: 12
    azimuth_offset_deg: 0.0
    elevations_deg:
    - 0.0
    - 30.0
  test:
    radii:
    - 0.5
    - 0.7
    azimuths: 6
    azimuth_offset_deg: 15.0
    elevations_deg:
    - 15.0
    - -15.0
curriculum:
  condition: simplification
  episode_threshold: 20
  performance_threshold: 0.9
  window: 20
  s_min: 0.025
  s_max: 0.1
  delta_plus: 0.01
  delta_minus: 0.005
story:
  count: 3
  reliable_successes: 20
  fine_tune_episodes: 50
  max_episodes: 400
memory:
  capacity: 1000000
agent:
  hidden:
  - 400
  actor_lr: 0.0001
  critic_lr: 0.0002
  gamma: 0.99
  tau: 0.001
  batch_size: 64
  sigma_start: 0.3
  sigma_end: 0.05
  sigma_episodes: 300
  device: cpu
  compile: true
evaluation:
  every: 1
  seed: 12345
  train: true
  test: true
recording:
  stories: []
  every: 10
