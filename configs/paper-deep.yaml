# The paper's protocol with two hidden layers of 400 (SPEC section 7).
base: paper.yaml
agent:
  hidden: [400, 400]
