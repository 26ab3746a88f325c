# The quick protocol (quick.yaml) on the spatial 6-DoF arm: the arm_6dof settings on the
# first 3 stories, each story capped at 400 episodes.
base: arm_6dof.yaml
story:
  count: 3
  max_episodes: 400
