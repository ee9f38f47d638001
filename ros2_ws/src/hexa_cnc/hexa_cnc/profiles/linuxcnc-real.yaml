# The real LinuxCNC 2.9 (Debian's linuxcnc-uspace) as the CNC of a run (issue 15; docs/controllers.md):
# a headless simulation configured for the machine the CNC believes (genhexkins' joints from the
# machine YAML, the limits below, SERVO_PERIOD = T_s) runs the task written out as G-code; its six
# joint position commands of every servo period (HAL sampler) go to the plant as the axis commands
# (the linuxcnc_bridge node). LinuxCNC keeps wall-clock time: hexa run --mode realtime only; the
# deterministic twin is the `linuxcnc` profile. The limits are the `linuxcnc` profile's.
name: linuxcnc-real
description: the real LinuxCNC 2.9 (linuxcnc-uspace) driving the emulated hexapod — hexa run --mode realtime
setpoints: external
planner:
  trajectory_period_s: 0.001
  max_velocity_mm_s: 1000.0
  max_acceleration_mm_s2: 10000.0
  ferror_mm: 1.0
  min_ferror_mm: 0.5
  # the drive (HAL limit2 in the loop): the linuxcnc profile's MAXOUTPUT, the plant's 2000 mm/s
  drive_max_velocity_mm_s: 2000.0
