# Generated from hexa_eval.graph.plan by `make docs` (python -m hexa_eval.graph.launch_file ros2_ws/src/hexa_eval):
# do not edit; tests/hexa_eval/test_launch_file.py fails when it differs from the plan.
launch:
- arg:
    name: namespace
    default: hexa
    description: 'the machine''s namespace, without a leading slash (m2: /m2): every node, and every hexa
      topic (relative), under it'
- arg:
    name: config_dir
    default: $(find-pkg-share hexa_eval)/config
    description: 'the folder of the nodes'' parameter files <node>.yaml: the default run''s, installed
      with hexa_eval, or your own (e.g. those `hexa run --keep DIR` kept, run with the same namespace)'
- arg:
    name: log_level
    default: info
    description: every node's log level (debug, info, warn, error)
- set_env:
    name: HEXA_SCHED
    value: batch
- node:
    pkg: hexa_cam
    exec: cam
    name: cam
    namespace: $(var namespace)
    output: screen
    ros_args: --log-level $(var log_level)
    param:
    - from: $(var config_dir)/cam.yaml
    remap:
    - from: /clock
      to: /$(var namespace)/clock
- node:
    pkg: hexa_cnc
    exec: path_follower
    name: path_follower
    namespace: $(var namespace)
    output: screen
    ros_args: --log-level $(var log_level)
    param:
    - from: $(var config_dir)/path_follower.yaml
    remap:
    - from: /clock
      to: /$(var namespace)/clock
- node:
    pkg: hexa_cnc
    exec: servo
    name: servo_1
    namespace: $(var namespace)
    output: screen
    ros_args: --log-level $(var log_level)
    param:
    - from: $(var config_dir)/servo_1.yaml
    remap:
    - from: /clock
      to: /$(var namespace)/clock
- node:
    pkg: hexa_cnc
    exec: servo
    name: servo_2
    namespace: $(var namespace)
    output: screen
    ros_args: --log-level $(var log_level)
    param:
    - from: $(var config_dir)/servo_2.yaml
    remap:
    - from: /clock
      to: /$(var namespace)/clock
- node:
    pkg: hexa_cnc
    exec: servo
    name: servo_3
    namespace: $(var namespace)
    output: screen
    ros_args: --log-level $(var log_level)
    param:
    - from: $(var config_dir)/servo_3.yaml
    remap:
    - from: /clock
      to: /$(var namespace)/clock
- node:
    pkg: hexa_cnc
    exec: servo
    name: servo_4
    namespace: $(var namespace)
    output: screen
    ros_args: --log-level $(var log_level)
    param:
    - from: $(var config_dir)/servo_4.yaml
    remap:
    - from: /clock
      to: /$(var namespace)/clock
- node:
    pkg: hexa_cnc
    exec: servo
    name: servo_5
    namespace: $(var namespace)
    output: screen
    ros_args: --log-level $(var log_level)
    param:
    - from: $(var config_dir)/servo_5.yaml
    remap:
    - from: /clock
      to: /$(var namespace)/clock
- node:
    pkg: hexa_cnc
    exec: servo
    name: servo_6
    namespace: $(var namespace)
    output: screen
    ros_args: --log-level $(var log_level)
    param:
    - from: $(var config_dir)/servo_6.yaml
    remap:
    - from: /clock
      to: /$(var namespace)/clock
- node:
    pkg: hexa_plant
    exec: plant
    name: plant
    namespace: $(var namespace)
    output: screen
    ros_args: --log-level $(var log_level)
    param:
    - from: $(var config_dir)/plant.yaml
    remap:
    - from: /clock
      to: /$(var namespace)/clock
- node:
    pkg: hexa_eval
    exec: evaluator
    name: evaluator
    namespace: $(var namespace)
    output: screen
    ros_args: --log-level $(var log_level)
    param:
    - from: $(var config_dir)/evaluator.yaml
    remap:
    - from: /clock
      to: /$(var namespace)/clock
- node:
    pkg: hexa_plant
    exec: visualizer
    name: visualizer
    namespace: $(var namespace)
    output: screen
    ros_args: --log-level $(var log_level)
    param:
    - from: $(var config_dir)/visualizer.yaml
    remap:
    - from: /clock
      to: /$(var namespace)/clock
