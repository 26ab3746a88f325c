# Seconds, for tests: tiny networks, a few short stories, small memories.
base: paper.yaml
env:
  max_steps: 60
story:
  count: 2
  reliable_successes: 2
  fine_tune_episodes: 2
  max_episodes: 6
curriculum:
  episode_threshold: 2
  window: 3
memory:
  capacity: 5000
agent:
  hidden: [16]
  batch_size: 16
  sigma_episodes: 10
evaluation:
  seed: 7
layout:
  test:
    radii: [0.5]
    azimuths: 4
