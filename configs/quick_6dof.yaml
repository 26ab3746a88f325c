# The quick protocol (quick.yaml) on the spatial 6-DoF arm: the arm_6dof settings on the
# first 3 stories, with the paper's story rule and caps.
base: arm_6dof.yaml
story:
  count: 3
