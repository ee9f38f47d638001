# Generated from hexa_eval.graph.plan by `make docs` (python -m hexa_eval.graph.launch_file ros2_ws/src/hexa_eval):
# do not edit; tests/hexa_eval/test_launch_file.py fails when it differs from the plan.
# hexa_cam/cam as node cam
/**:
  ros__parameters:
    T_c_s: 0.0
    T_p_s: 0.01
    cad_resolution_mm: 0.0001
    chord_mm: -1.0
    derivatives: analytic
    feed_m_min: 0.0
    feed_plan: programmed
    ini: ''
    interpreter: hexa
    machine: paper
    plan_machine: paper
    task: paper-line
    use_sim_time: false
