"""The node plan of a run: which nodes start, with which parameters, in which order.

The same plan serves one process per node (each with its generated parameters file and
``--ros-args``) and the composed graph (the node classes in one process). Node names, packages
and executables are the ``ros2 run`` names.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from hexa_eval.exceptions import GraphError
from hexa_eval.runner import SimConfig
from hexa_ros import topics

MODES = ('lockstep', 'realtime')


# Node start order: observers first so they match every stream from its start; the plant last.
START_ORDER = {'recorder': 0, 'evaluator': 1, 'plant': 3}


# Readers the plant waits for before tick 0: six servos (composed: their one shared
# subscription) and the evaluator (and the recorder) read /hexa/joint_states; the evaluator
# (and the recorder) read /hexa/tool_pose.
JOINT_STATE_OBSERVERS = 1  # the evaluator (+ the recorder when recording)


JOINT_STATE_READERS = 6 + JOINT_STATE_OBSERVERS


TOOL_POSE_READERS = 1


@dataclass
class NodeSpec:
    name: str  # node name (also the parameters file key)
    package: str
    executable: str
    params: dict = field(default_factory=dict)

    def factory(self):
        """The node class for composed mode."""
        from hexa_cam.cam_node import Cam
        from hexa_cnc.linuxcnc_bridge_node import LinuxcncBridge
        from hexa_cnc.path_follower_node import Follower
        from hexa_cnc.servo_node import Servo
        from hexa_eval.nodes.evaluator_node import Evaluator
        from hexa_eval.nodes.recorder_node import Recorder
        from hexa_plant.plant_node import PlantNode

        table = {
            ('hexa_cam', 'cam'): Cam,
            ('hexa_cnc', 'path_follower'): Follower,
            ('hexa_cnc', 'linuxcnc_bridge'): LinuxcncBridge,
            ('hexa_cnc', 'servo'): Servo,
            ('hexa_plant', 'plant'): PlantNode,
            ('hexa_eval', 'evaluator'): Evaluator,
            ('hexa_eval', 'recorder'): Recorder,
        }
        try:
            return table[(self.package, self.executable)]
        except KeyError:
            raise GraphError(
                f'{self.name}: {self.package}/{self.executable} cannot run composed '
                '(only the hexa nodes can); run without --composed'
            ) from None


def recorded_topics(mode: str) -> list[str]:
    """Every stream of a run, which the recorder must have subscribed before it closes the bag:
    in a short run the recorder can otherwise close before it has discovered a servo's command
    publisher (seen: two of six command topics absent from a bag)."""
    per_axis = [t for i in topics.AXES for t in (topics.axis_setpoint(i), topics.axis_command(i))]
    return (
        [
            topics.TASK,
            topics.NOMINAL_PATH,
            topics.SETPOINTS,
            topics.CONFIG,
            topics.STATUS,
            topics.SUMMARY,
            topics.JOINT_STATES,
            topics.TRUE_JOINT_STATES,
            topics.TOOL_POSE,
        ]
        + per_axis
        + ([topics.CLOCK] if mode == 'lockstep' else [])
    )


def node_plan(
    config: SimConfig,
    *,
    mode: str,
    bag_dir: Path | None,
    replace: dict[str, str] | None = None,
    fkp_batch: str = 'block',
    shared_servo_input: bool = False,
) -> list[NodeSpec]:
    """The run's nodes with their parameters (what the generated YAML files hold); the
    recorder only when there is a bag to write. shared_servo_input: the servos read
    /hexa/joint_states through one subscription (composed, hexa_ros.fanout)."""
    from hexa_eval.nodes.evaluator_node import flatten_config

    c = config
    # Every node that reads the clock runs on /clock in lock-step. The cam (publishes once) and
    # the evaluator (stamps diagnostics with the ticks it evaluated) never read it, and each
    # /clock reader is one more process woken every tick, so they do not subscribe.
    sim = {'use_sim_time': mode == 'lockstep'}
    no_clock = {'use_sim_time': False}
    e = c.errors
    specs = [
        NodeSpec(
            'cam',
            'hexa_cam',
            'cam',
            {
                **no_clock,
                'task': c.task,
                'machine': c.controller_machine or c.machine,
                'feed_m_min': float(c.feed_m_min or 0.0),
                'T_p_s': c.T_p_s,
                'T_c_s': float(c.T_c_s or 0.0),
                'chord_mm': -1.0 if c.chord_mm is None else float(c.chord_mm),
                'derivatives': c.derivatives,
                'cad_resolution_mm': float(e.cad_resolution_mm),
            },
        ),
        NodeSpec(
            'path_follower',
            'hexa_cnc',
            'path_follower',
            {
                **sim,
                'order': c.order,
                'T_p_s': c.T_p_s,
                'T_s_s': c.T_s_s,
                'accel_max_mm_s2': float(c.accel_max_mm_s2 or 0.0),
                'setpoint_resolution_mm': float(e.setpoint_resolution_mm),
                'mode': mode,
            },
        ),
    ]
    # The real LinuxCNC (issue 15): one bridge node replaces the path follower and the six servos; it
    # publishes the axis commands of every servo period, the plant's drive puts each axis there.
    real = getattr(config, 'controller', 'paper') == 'linuxcnc-real'
    if real:
        if mode != 'realtime':
            raise GraphError('--controller linuxcnc-real: LinuxCNC keeps wall-clock time: run with --mode realtime')
        specs[1] = NodeSpec(
            'linuxcnc_bridge',
            'hexa_cnc',
            'linuxcnc_bridge',
            {
                **no_clock,
                'task': c.task,
                'machine': c.controller_machine or c.machine,
                'feed_m_min': float(c.feed_m_min or 0.0),
                'T_p_s': c.T_p_s,
                'T_s_s': c.T_s_s,
                'planner_json': json.dumps(getattr(config, 'controller_planner', None) or {}),
                'mode': mode,
            },
        )
    g = c.gains
    for i in range(1, 7) if not real else ():
        specs.append(
            NodeSpec(
                f'servo_{i}',
                'hexa_cnc',
                'servo',
                {
                    **sim,
                    'axis': i,
                    'servo': c.servo,
                    'T_p_s': c.T_p_s,
                    'T_s_s': c.T_s_s,
                    'kp_1_s': float(g.kp_1_s),
                    'ki_1_s2': float(g.ki_1_s2),
                    'kd': float(g.kd),
                    'kff': float(g.kff),
                    'mode': mode,
                },
            )
        )
    servo_readers = 0 if real else 1 if shared_servo_input else 6  # of /hexa/joint_states
    plant = {
        **sim,
        'machine': c.machine,
        'seed': c.seed,
        'T_p_s': c.T_p_s,
        'T_s_s': c.T_s_s,
        'servo': 'ideal' if real else c.servo,  # linuxcnc-real: the axis goes where LinuxCNC commands
        'expected_readers': servo_readers + JOINT_STATE_OBSERVERS + (bag_dir is not None),
        'expected_observers': TOOL_POSE_READERS + (bag_dir is not None),
        'fkp_batch': fkp_batch,
        'mode': mode,
    }
    plant.update({f'errors.{k}': (float(v) if isinstance(v, float) else v) for k, v in e.to_dict().items()})
    plant.update({f'axis.{k}': float(v) for k, v in vars(c.axis).items()})
    specs.append(NodeSpec('plant', 'hexa_plant', 'plant', plant))
    # The evaluator measures against the nominal task and never uses the CAM's tables.
    specs.append(
        NodeSpec(
            'evaluator', 'hexa_eval', 'evaluator', {**no_clock, **flatten_config(c.replace(controller_machine=None))}
        )
    )
    if bag_dir is not None:
        specs.append(
            NodeSpec(
                'recorder',
                'hexa_eval',
                'recorder',
                {
                    'bag_dir': str(bag_dir),
                    # linuxcnc-real: no follower, so no set-point block streams
                    'required': [t for t in recorded_topics(mode) if not (real and t.endswith('/setpoint'))],
                },
            )
        )
    for key, target in (replace or {}).items():
        pkg, _, exe = target.partition('/')
        if not pkg or not exe:
            raise GraphError(f'--replace {key}={target}: expected NODE=PACKAGE/EXECUTABLE')
        hits = [s for s in specs if s.name == key or s.name.rsplit('_', 1)[0] == key]
        if not hits:
            raise GraphError(f'--replace {key}: no such node (nodes: {", ".join(s.name for s in specs)})')
        for s in hits:
            s.package, s.executable = pkg, exe
    return specs


def executable_path(package: str, executable: str) -> Path:
    """lib/<package>/<executable> under the package's ament prefix (what `ros2 run` starts)."""
    from ament_index_python.packages import PackageNotFoundError, get_package_prefix

    try:
        prefix = get_package_prefix(package)
    except PackageNotFoundError:
        raise GraphError(
            f'{package}: not in the ament index (AMENT_PREFIX_PATH); run `make build` and '
            'source ros2_ws/install/setup.bash'
        ) from None
    path = Path(prefix) / 'lib' / package / executable
    if not (path.is_file() and os.access(path, os.X_OK)):
        raise GraphError(f'{package}/{executable}: no executable {path}')
    return path


def write_params(directory: Path, spec: NodeSpec) -> Path:
    path = directory / f'{spec.name}.yaml'
    path.write_text(yaml.safe_dump({spec.name: {'ros__parameters': spec.params}}, sort_keys=True))
    return path


def ros_args(spec: NodeSpec, params_file: Path) -> list[str]:
    return ['--ros-args', '--params-file', str(params_file), '-r', f'__node:={spec.name}']
