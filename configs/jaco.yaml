# The same protocol on the Kinova Jaco arm shipped with dm_control (built by code, reach ~1 m).
# The base stands on the floor, so the shells are above it.
base: arm_6dof.yaml
env:
  arm: jaco
layout:
  train:
    elevations_deg: [15, 45]
  test:
    elevations_deg: [30, 60]
curriculum:
  s_min: 0.05
  s_max: 0.2
  delta_plus: 0.02
  delta_minus: 0.01
