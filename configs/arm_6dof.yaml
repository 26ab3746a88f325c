# The paper's protocol on the spatial 6-DoF arm (assets/arm_6dof.xml, reach 0.5 m).
# Targets lie on spherical shells about the shoulder; sizes scale with the reach
# (S_min = 5 % of R, as in the 2-DoF task).
base: paper.yaml
env:
  arm: arm_6dof
layout:
  train:              # 3 shells x 12 azimuths x 2 elevations = 72 stories
    radii: [0.4, 0.6, 0.8]
    azimuths: 12
    azimuth_offset_deg: 0
    elevations_deg: [0, 30]
  test:               # 2 shells x 6 azimuths x 2 elevations = 24, between the training ones
    radii: [0.5, 0.7]
    azimuths: 6
    azimuth_offset_deg: 15
    elevations_deg: [15, -15]
curriculum:
  s_min: 0.025
  s_max: 0.1
  delta_plus: 0.01
  delta_minus: 0.005
agent:
  hidden: [400]        # the network this arm was measured with (docs/RESULTS.md, session 10)
