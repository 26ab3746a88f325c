# Seconds, for tests: tiny networks, a few short stories, small memories.
base: paper.yaml
env:
  max_steps: 100
story:
  count: 2
  reliable_successes: 2
  fine_tune_episodes: 2
  max_episodes: 12
curriculum:
  episode_threshold: 2
  window: 3
  s_min: 0.04          # large targets, so that tiny runs see successes and every phase
  s_max: 0.12
  delta_plus: 0.04
  delta_minus: 0.02
memory:
  capacity: 5000
agent:
  hidden: [16]
  batch_size: 16
  sigma_episodes: 10
  compile: false       # tiny networks: compiling would cost more than it saves
evaluation:
  seed: 7
layout:
  test:
    radii: [0.5]
    azimuths: 4
