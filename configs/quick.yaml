# A reduced protocol: the paper's settings on the first 3 stories of the shuffled training
# targets, each story capped at 400 episodes, so that a run finishes in minutes on one core.
base: paper.yaml
story:
  count: 3
  max_episodes: 400
