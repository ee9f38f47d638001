# Generated from hexa_eval.graph.plan by `make docs` (python -m hexa_eval.graph.launch_file ros2_ws/src/hexa_eval):
# do not edit; tests/hexa_eval/test_launch_file.py fails when it differs from the plan.
# hexa_plant/plant as node plant
/**:
  ros__parameters:
    axis.a_max_m_s2: 30.0
    axis.axis_model: first_order
    axis.damping_ns_per_m: 5000.0
    axis.load_mass_kg: 30.0
    axis.motor_mass_kg: 200.0
    axis.stiffness_n_per_m: 100000000.0
    axis.tau_s: 0.002
    axis.v_max_m_s: 2.0
    axis.velocity_gain_ns_per_m: 115000.0
    command_interface: position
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
    expected_observers: 1
    expected_readers: 7
    fkp: tracking
    fkp_batch: block
    machine: paper
    mode: lockstep
    seed: 0
    servo: ideal
    tp_s: 0.01
    ts_s: 0.001
    use_sim_time: true
