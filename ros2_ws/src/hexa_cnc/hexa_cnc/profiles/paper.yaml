# The paper's CNC (Rolland, §2.6-2.7, §5.2): the CAM computes the joint set-point table with the
# machine the CNC believes, every T_p; the path follower interpolates it to the servo ticks with
# the run's order (--order 1, 2, 21 for 2+1, 3, 5); the run's servo (--servo ideal or pid, gains
# by --set kp_1_s=... ki_1_s2=... kd=... kff=...) drives each axis.
name: paper
description: the paper's CNC — CAM joint table at T_p, polynomial interpolation, ideal or PID servo
setpoints: cam_table
interpolator: paper
servo: paper
