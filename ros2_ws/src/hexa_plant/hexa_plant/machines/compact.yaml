# A compact symmetric 6-6 hexapod of our own (not from the paper): base joints on a
# 400 mm circle in pairs 20 deg apart, platform joints on a 200 mm circle, each leg
# leaning 30 deg tangentially; the tool point is 150 mm below the platform joints.
# Leg stroke and joint angle limits as a real machine would have them.
name: compact
description: compact symmetric 6-6 hexapod with leg and joint limits (hexa example)
units: mm
base:
  - [69.459, 393.923, 0.000]
  - [-69.459, 393.923, 0.000]
  - [-375.877, -136.808, 0.000]
  - [-306.418, -257.115, 0.000]
  - [306.418, -257.115, 0.000]
  - [375.877, -136.808, 0.000]
platform:
  - [128.558, 153.209, 150.000]
  - [-128.558, 153.209, 150.000]
  - [-196.962, 34.730, 150.000]
  - [-68.404, -187.939, 150.000]
  - [68.404, -187.939, 150.000]
  - [196.962, 34.730, 150.000]
limits:
  leg_length_mm: [600.0, 1100.0]
  base_joint_angle_deg: 45.0
  platform_joint_angle_deg: 45.0
home_mm: [0.0, 0.0, 650.0]
