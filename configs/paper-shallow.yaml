# The paper's protocol with one hidden layer of 400: the paper's literal reading and the
# default through session 14. The full protocol, the shipped agents and most of docs/RESULTS.md
# ran on it.
base: paper.yaml
agent:
  hidden: [400]
