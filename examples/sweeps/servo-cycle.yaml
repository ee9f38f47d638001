# The servo cycle T_s against the path-following cycle T_p on the paper's line, kinematics
# only (errors off, deterministic: one seed): 2 orders x 3 T_p x 4 T_s = 24 runs. With
# T_s = 4 ms and T_p = 5 ms the servo gets one set-point per cycle (N = floor(T_p / T_s) = 1).
name: servo-cycle
task: paper-line
errors: off
parameters:
  order: [1, 3]
  T_p_ms: [5, 10, 20]
  T_s_ms: [0.5, 1, 2, 4]
