# Generated from hexa_eval.graph.plan by `make docs` (python -m hexa_eval.graph.launch_file ros2_ws/src/hexa_eval):
# do not edit; tests/hexa_eval/test_launch_file.py fails when it differs from the plan.
# hexa_cam/cam as node cam
/**:
  ros__parameters:
    cad_resolution_m: 1.0e-07
    chord_m: -1.0
    derivatives: analytic
    feed_m_s: 0.0
    feed_plan: programmed
    ini: ''
    interpreter: hexa
    machine: paper
    plan_machine: paper
    task: paper-line
    tc_s: 0.0
    tp_s: 0.01
    use_sim_time: false
