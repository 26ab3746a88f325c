# The paper's baseline: the same protocol with the target always at s_min.
base: paper.yaml
curriculum:
  condition: baseline
