# Generated from hexa_eval.graph.plan by `make docs` (python -m hexa_eval.graph.launch_file ros2_ws/src/hexa_eval):
# do not edit; tests/hexa_eval/test_launch_file.py fails when it differs from the plan.
# hexa_eval/evaluator as node evaluator
/**:
  ros__parameters:
    T_c_s: -1.0
    T_p_s: 0.01
    T_s_s: 0.001
    accel_max_mm_s2: -1.0
    axis.a_max_mm_s2: 30000.0
    axis.axis_model: first_order
    axis.damping_Ns_per_m: 5000.0
    axis.load_mass_kg: 30.0
    axis.motor_mass_kg: 200.0
    axis.stiffness_N_per_um: 100.0
    axis.tau_s: 0.002
    axis.v_max_mm_s: 2000.0
    axis.velocity_gain_Ns_per_m: 115000.0
    chord_mm: -1.0
    controller: paper
    controller_machine: ''
    derivatives: analytic
    errors.axis_skew_max_s: 5.0e-06
    errors.cad_resolution_mm: 0.0001
    errors.cb_max_mm: 0.01
    errors.clock_jitter_s: 1.0e-06
    errors.encoder_resolution_mm: 0.0001
    errors.fkp_iterations: 1
    errors.oa_max_mm: 0.01
    errors.sensor_max_mm: 0.001
    errors.setpoint_resolution_mm: 0.0001
    errors.time_resolution_s: 1.0e-07
    feed_m_min: -1.0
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
    tolerance_um: 10.0
    use_sim_time: false
