# LinuxCNC 2.9's motion controller on a hexapod with genhexkins (docs/controllers.md, "linuxcnc
# profile"): the Cartesian trajectory planner runs every trajectory period (trapezoids within the
# axis limits, G61 / G61.1 / G64 P Q as the program sets them, blends, look-ahead), the inverse
# kinematics of the machine the CNC believes every period, cubic.c interpolates the joints to the
# servo period, and each joint has LinuxCNC's pid component driving a velocity-mode drive, with
# motion's following-error check aborting the run ("joint N following error").
#
# The values are an INI a milling hexapod's integrator would write for the paper's machine:
# [TRAJ]/[AXIS_X..Z] 1000 mm/s (60 m/min, the paper's top feed) and 10 m/s² (the tasks' own
# acceleration); [JOINT_n] PID on a velocity drive: P 300 1/s with FF1 1 (the drive follows the
# command's rate), FERROR 1 mm at MAX_VELOCITY 1000 mm/s, MIN_FERROR 0.5 mm at rest; MAXOUTPUT is
# the drive's 2000 mm/s (hexa_plant.actuator.AxisLimits).
name: linuxcnc
description: LinuxCNC 2.9 motion — Cartesian trajectory planner + genhexkins IK every period, cubic interpolation, pid + following error
setpoints: cartesian_planner
planner:
  trajectory_period_s: 0.001
  max_velocity_mm_s: 1000.0
  max_acceleration_mm_s2: 10000.0
  max_linear_velocity_mm_s: 1000.0  # [TRAJ] MAX_LINEAR_VELOCITY, as the real LinuxCNC's config has it
interpolator: linuxcnc_cubic
servo: linuxcnc_pid
servo_params:
  p: 300.0
  i: 0.0
  d: 0.0
  ff0: 0.0
  ff1: 1.0
  ff2: 0.0
  max_output_mm_s: 2000.0
  ferror_mm: 1.0
  min_ferror_mm: 0.5
  max_velocity_mm_s: 1000.0
