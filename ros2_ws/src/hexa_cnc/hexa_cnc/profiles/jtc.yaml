# ros2_control's joint_trajectory_controller (ros2_controllers; docs/controllers.md, "jtc profile"):
# the CAM's set-point table is the JointTrajectory it receives (which rates it carries: the run's
# `derivatives`, analytic by default: positions, velocities and accelerations, so a quintic);
# JTC samples it every update period (= T_s) with the spline its fields allow, and drives each
# joint's velocity command interface with control_toolbox's PID plus the velocity feed-forward.
# The gains are a stiff position loop on the plant's velocity drive (as the paper profile's PID:
# 300 1/s); the tolerances are those a milling user would set: a path tolerance of 0.5 mm on every
# joint (JTC aborts beyond it) and a goal within 50 µm once the trajectory has ended, the joints
# stopped to 5 mm/s: JTC differentiates the encoder, and the default sensor error (±1 µm redrawn
# every T_s) alone makes up to 2 mm/s of that velocity at 1 ms.
name: jtc
description: ros2_control joint_trajectory_controller — spline by the fields sent, PID + ff_velocity_scale, tolerances
setpoints: cam_table
interpolator: jtc
interpolator_params:
  interpolation_method: splines
servo: jtc_pid
servo_params:
  p: 300.0
  i: 0.0
  d: 0.0
  ff_velocity_scale: 1.0
  path_tolerance_mm: 0.5
  goal_tolerance_mm: 0.05
  stopped_velocity_tolerance_mm_s: 5.0
  goal_time_s: 0.5
