# Generated from hexa_eval.graph.plan by `make docs` (python -m hexa_eval.graph.launch_file ros2_ws/src/hexa_eval):
# do not edit; tests/hexa_eval/test_launch_file.py fails when it differs from the plan.
# hexa_plant/visualizer as node visualizer
/**:
  ros__parameters:
    errors.cb_max_m: 1.0e-05
    errors.oa_max_m: 1.0e-05
    machine: paper
    seed: 0
    use_sim_time: false
