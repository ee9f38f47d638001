# Generated from hexa_eval.graph.plan by `make docs` (python -m hexa_eval.graph.launch_file ros2_ws/src/hexa_eval):
# do not edit; tests/hexa_eval/test_launch_file.py fails when it differs from the plan.
# hexa_eval/evaluator as node evaluator
/**:
  ros__parameters:
    accel_max_m_s2: -1.0
    axis.a_max_m_s2: 30.0
    axis.axis_model: first_order
    axis.damping_ns_per_m: 5000.0
    axis.load_mass_kg: 30.0
    axis.motor_mass_kg: 200.0
    axis.stiffness_n_per_m: 100000000.0
    axis.tau_s: 0.002
    axis.v_max_m_s: 2.0
    axis.velocity_gain_ns_per_m: 115000.0
    chord_m: -1.0
    controller: paper
    controller_machine: ''
    derivatives: analytic
    errors.axis_skew_max_s: 5.0e-06
    errors.cad_resolution_m: 1.0e-07
    errors.cb_max_m: 1.0e-05
    errors.clock_jitter_s: 1.0e-06
    errors.encoder_resolution_m: 1.0e-07
    errors.fkp_iterations: 1
    errors.oa_max_m: 1.0e-05
    errors.sensor_max_m: 1.0e-06
    errors.setpoint_resolution_m: 1.0e-07
    errors.time_resolution_s: 1.0e-07
    expected_nodes:
    - cam
    - path_follower
    - servo_1
    - servo_2
    - servo_3
    - servo_4
    - servo_5
    - servo_6
    - plant
    - evaluator
    - visualizer
    feed_m_s: -1.0
    feed_plan: programmed
    fkp: tracking
    gains.kd: 0.0
    gains.kff: 1.0
    gains.ki_1_s2: 0.0
    gains.kp_1_s: 300.0
    ini: ''
    interpreter: hexa
    machine: paper
    order: 3
    seed: 0
    servo: ideal
    task: paper-line
    tc_s: -1.0
    tolerance_m: 1.0e-05
    tp_s: 0.01
    ts_s: 0.001
    use_sim_time: false
