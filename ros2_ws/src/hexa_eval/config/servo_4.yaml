# Generated from hexa_eval.graph.plan by `make docs` (python -m hexa_eval.graph.launch_file ros2_ws/src/hexa_eval):
# do not edit; tests/hexa_eval/test_launch_file.py fails when it differs from the plan.
# hexa_cnc/servo as node servo_4
/**:
  ros__parameters:
    axis: 4
    contract_version: 2
    controller: paper
    kd: 0.0
    kff: 1.0
    ki_1_s2: 0.0
    kp_1_s: 300.0
    mode: lockstep
    servo: ideal
    tp_s: 0.01
    ts_s: 0.001
    use_sim_time: true
