# Generated from hexa_eval.graph.plan by `make docs` (python -m hexa_eval.graph.launch_file ros2_ws/src/hexa_eval):
# do not edit; tests/hexa_eval/test_launch_file.py fails when it differs from the plan.
# hexa_cnc/path_follower as node path_follower
/**:
  ros__parameters:
    accel_max_m_s2: 0.0
    contract_version: 2
    controller: paper
    feed_m_s: 0.0
    ini: ''
    interpreter: hexa
    kd: 0.0
    kff: 1.0
    ki_1_s2: 0.0
    kp_1_s: 300.0
    machine: paper
    mode: lockstep
    order: 3
    servo: ideal
    setpoint_resolution_m: 1.0e-07
    task: paper-line
    tp_s: 0.01
    ts_s: 0.001
    use_sim_time: true
