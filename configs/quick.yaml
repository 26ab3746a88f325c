# A reduced protocol: the paper's settings on the first 3 stories of the shuffled training
# targets with the paper's story rule and caps.
base: paper.yaml
story:
  count: 3
