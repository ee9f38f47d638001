"""The node plan of a run: which nodes start, with which parameters, in which order, in which
namespace.

The same plan serves one process per node (each with its generated parameters file and
``--ros-args``) and the composed graph (the node classes in one process); it is the one source of
node names, namespaces, executables and parameter files (a launch file is generated from it).
Node names, packages and executables are the ``ros2 run`` names. Parameters are the nodes' ROS
parameters: lower case, SI (hexa_ros.params.SI_PARAMETERS; the plan computes in core units and
converts each value once, through the node's own ParamSpec rows).
"""

from __future__ import annotations

import dataclasses
import json
import os
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from hexa_eval.exceptions import GraphError
from hexa_eval.runner import SimConfig
from hexa_ros import topics

CONTRACT_VERSION = topics.CONTRACT_VERSION

MODES = ('lockstep', 'realtime')

NODE_ENTRY_POINTS = topics.NODE_ENTRY_POINTS


# Node start order: observers first so they match every stream from its start; the plant last.
START_ORDER = {'recorder': 0, 'evaluator': 1, 'plant': 3}
# The nodes that stamp a frame id (hexa_ros.params.FRAME_PREFIX): the nominal path, the tool pose,
# the errors, the markers and /tf
FRAME_NODES = ('cam', 'plant', 'evaluator', 'visualizer')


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
    params: dict = field(default_factory=dict)  # ROS parameters (SI names and values)
    namespace: str = '/' + topics.DEFAULT_NAMESPACE  # absolute (hexa_ros.topics.absolute_namespace)

    def factory(self):
        """The node class for composed mode: a hexa node's, or a replacement's from its package's
        entry points (load_node_class)."""
        from hexa_cam.cam_node import Cam
        from hexa_cnc.linuxcnc_bridge_node import LinuxcncBridge
        from hexa_cnc.path_follower_node import Follower
        from hexa_cnc.servo_node import Servo
        from hexa_eval.nodes.evaluator_node import Evaluator
        from hexa_eval.nodes.recorder_node import Recorder
        from hexa_plant.plant_node import PlantNode
        from hexa_plant.visualizer_node import Visualizer

        table = {
            ('hexa_cam', 'cam'): Cam,
            ('hexa_cnc', 'path_follower'): Follower,
            ('hexa_cnc', 'linuxcnc_bridge'): LinuxcncBridge,
            ('hexa_cnc', 'servo'): Servo,
            ('hexa_plant', 'plant'): PlantNode,
            ('hexa_eval', 'evaluator'): Evaluator,
            ('hexa_eval', 'recorder'): Recorder,
            ('hexa_plant', 'visualizer'): Visualizer,
        }
        found = table.get((self.package, self.executable))
        return found if found is not None else load_node_class(self.package, self.executable)


def _package_paths(prefix: Path) -> list[str]:
    """Where a colcon-installed ament_python package's modules are, as sourcing its setup.bash
    puts them on PYTHONPATH: its prefix's site-packages, and for a --symlink-install (a develop
    install) the build directory its .egg-link (or a .pth file) names."""
    sites = sorted(prefix.glob('lib/python3*/site-packages')) + sorted(prefix.glob('local/lib/python3*/dist-packages'))
    paths = []
    for site in sites:
        paths.append(str(site))
        for link in sorted(site.glob('*.egg-link')) + sorted(site.glob('*.pth')):
            for line in link.read_text(errors='replace').splitlines()[: 1 if link.suffix == '.egg-link' else None]:
                line = line.strip()
                if line and not line.startswith(('#', 'import ')) and (site / line).is_dir():
                    paths.append(str((site / line).resolve()))
    return paths


def _module_node_class(module, what: str):
    """The one rclpy Node subclass a module defines (not imports)."""
    import inspect

    from rclpy.node import Node

    found = [
        c
        for c in vars(module).values()
        if inspect.isclass(c) and issubclass(c, Node) and c.__module__ == module.__name__
    ]
    if len(found) != 1:
        raise GraphError(
            f'{what}: its module {module.__name__} defines {len(found)} node classes, not one; name the class '
            f"in the package's {NODE_ENTRY_POINTS!r} entry points"
        )
    return found[0]


def load_node_class(package: str, executable: str):
    """A replacement node's class for composed mode, from its package's entry points: the entry
    point named like the executable in group hexa_nodes (the class), else in console_scripts
    (whose module must define exactly one Node subclass). The package is looked up in the ament
    index (as for one process per node) and its modules put on sys.path if they are not."""
    import importlib
    import importlib.metadata
    import sys

    from ament_index_python.packages import PackageNotFoundError, get_package_prefix

    what = f'{package}/{executable}'
    try:
        prefix = Path(get_package_prefix(package))
    except ValueError as exc:  # not a ROS package name
        raise GraphError(f'{what}: {exc}') from None
    except PackageNotFoundError:
        raise GraphError(
            f'{package}: not in the ament index (AMENT_PREFIX_PATH); build it with colcon and source its '
            'install/setup.bash'
        ) from None
    paths = [p for p in _package_paths(prefix) if p not in sys.path]
    sys.path.extend(paths)
    importlib.invalidate_caches()
    by_group = {NODE_ENTRY_POINTS: None, 'console_scripts': None}
    for dist in importlib.metadata.distributions():
        if (dist.metadata['Name'] or '').replace('-', '_') != package:
            continue
        for ep in dist.entry_points:
            if ep.group in by_group and ep.name == executable and by_group[ep.group] is None:
                by_group[ep.group] = ep
    try:
        if by_group[NODE_ENTRY_POINTS] is not None:
            return by_group[NODE_ENTRY_POINTS].load()
        if by_group['console_scripts'] is not None:
            ep = by_group['console_scripts']
            return _module_node_class(importlib.import_module(ep.module), what)
    except GraphError:
        raise
    except Exception as exc:  # the user's module failed to import
        first = str(exc).splitlines()[0] if str(exc) else ''
        raise GraphError(f'{what}: cannot load its node class: {type(exc).__name__}: {first}') from None
    raise GraphError(
        f'{what}: no entry point {executable!r} in groups {NODE_ENTRY_POINTS} or console_scripts of package '
        f'{package} (prefix {prefix}); cannot run it composed'
    )


def node_specs(name: str) -> list:
    """The ParamSpec rows of the hexa node a plan entry is named after (servo_3: the servo's); none
    for a node this table does not know (its values then go through the SI table alone)."""
    from hexa_cam import cam_node
    from hexa_cnc import linuxcnc_bridge_node, path_follower_node, servo_node
    from hexa_eval.nodes import evaluator_node, recorder_node
    from hexa_plant import plant_node, visualizer_node

    kind = 'servo' if name.startswith('servo_') else name
    return {
        'cam': lambda: cam_node.PARAMS,
        'path_follower': lambda: path_follower_node.PARAMS,
        'linuxcnc_bridge': lambda: linuxcnc_bridge_node.PARAMS,
        'servo': lambda: servo_node.PARAMS,
        'plant': lambda: plant_node.PARAMS,
        'evaluator': evaluator_node.config_specs,
        'recorder': lambda: recorder_node.PARAMS,
        'visualizer': lambda: visualizer_node.PARAMS,
    }.get(kind, list)()


def recorded_topics(mode: str, viz: bool = True) -> list[str]:
    """Every stream of a run, which the recorder must have subscribed before it closes the bag:
    in a short run the recorder can otherwise close before it has discovered a servo's command
    publisher (seen: two of six command topics absent from a bag). viz: the visualizer's markers."""
    per_axis = [t for i in topics.AXES for t in (topics.axis_setpoint(i), topics.axis_command(i))]
    return (
        [
            topics.TASK,
            topics.NOMINAL_PATH,
            topics.SETPOINTS,
            topics.CONFIG,
            topics.STATUS,
            topics.SUMMARY,
            topics.ABORT,
            topics.JOINT_STATES,
            topics.TRUE_JOINT_STATES,
            topics.TOOL_POSE,
            topics.ERRORS,
        ]
        + per_axis
        + ([topics.CLOCK] if mode == 'lockstep' else [])
        + ([topics.MARKERS] if viz else [])
    )


def frame_prefix_problem(prefix: str) -> str | None:
    """'--frame-prefix P: must be ...' when P is not what the nodes' frame_prefix takes, else None."""
    from hexa_ros.params import FRAME_PREFIX

    if FRAME_PREFIX.problem(prefix) is None:
        return None
    return f'--frame-prefix {prefix!r}: must be {FRAME_PREFIX.rule()}'


def node_plan(
    config: SimConfig,
    *,
    mode: str,
    bag_dir: Path | None,
    replace: dict[str, str] | None = None,
    fkp_batch: str = 'block',
    shared_servo_input: bool = False,
    viz: bool = True,
    namespace: str = topics.DEFAULT_NAMESPACE,
    frame_prefix: str = '',
) -> list[NodeSpec]:
    """The run's nodes with their parameters (what the generated YAML files hold), all in
    ``namespace``; the recorder only when there is a bag to write. shared_servo_input: the servos
    read joint_states through one subscription (composed, hexa_ros.fanout). viz: the visualizer (an
    observer of the tool poses; the plant does not wait for it). frame_prefix: of the frame ids of
    every node that stamps one (FRAME_NODES), set only when not ''."""
    from hexa_ros.params import ros_parameters

    why = topics.namespace_problem(namespace)
    if why is not None:
        raise GraphError(f'--namespace {namespace}: not a ROS namespace: {why}')
    why = frame_prefix_problem(frame_prefix)
    if why is not None:
        raise GraphError(why)
    ns = topics.absolute_namespace(namespace)
    from hexa_eval.nodes.evaluator_node import flatten_config

    c = config
    from hexa_cam.feed_plan import auto_feed
    from hexa_cnc.controller import command_interface, load_profile, servo_law

    # feed auto ('auto', 'auto:F'): the cam plans under F (0: the task's) on the run's machine, as
    # hexa_eval.runner.prepare does; the evaluator's config carries the same 'auto' (flatten_config)
    auto, feed = auto_feed(c.feed_m_min)

    profile = load_profile(c.controller)
    # The real LinuxCNC (issue 15, setpoints: external): one bridge node replaces the path follower
    # and the six servos; it publishes the axis commands of every servo period, the plant's drive
    # puts each axis there.
    real = profile.setpoints == 'external'
    controller = str(Path(c.controller).resolve()) if Path(c.controller).suffix in ('.yaml', '.yml') else c.controller
    gains = dataclasses.asdict(c.gains)
    # the plant's drive: put at the command (position) or following it (velocity, the axis model)
    interface = (
        'position'
        if real
        else command_interface(servo_law(profile, n_axes=1, T_s_s=c.T_s_s, servo=c.servo, gains=gains))
    )
    drive = 'ideal' if interface == 'position' else 'pid'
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
                'interpreter': c.interpreter,
                'ini': c.ini or '',
                'feed_m_min': float(feed or 0.0),
                'feed_plan': 'auto' if auto else 'programmed',
                'plan_machine': c.machine,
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
                'contract_version': CONTRACT_VERSION,
                'controller': controller,
                'servo': c.servo,
                **{k: float(v) for k, v in gains.items()},
                # a Cartesian planner's input: the task, on the machine the CNC believes
                'task': c.task,
                'interpreter': c.interpreter,
                'ini': c.ini or '',
                'machine': c.controller_machine or c.machine,
                'feed_m_min': float(feed or 0.0),  # a planner plans its own timing: the programmed F
            },
        ),
    ]
    if real:
        if mode != 'realtime':
            raise GraphError(f'--controller {c.controller}: LinuxCNC keeps wall-clock time: run with --mode realtime')
        specs[1] = NodeSpec(
            'linuxcnc_bridge',
            'hexa_cnc',
            'linuxcnc_bridge',
            {
                **no_clock,
                'task': c.task,
                'machine': c.controller_machine or c.machine,
                'feed_m_min': float(feed or 0.0),
                'T_p_s': c.T_p_s,
                'T_s_s': c.T_s_s,
                'planner_json': json.dumps(profile.planner),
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
                    'controller': controller,
                    'T_p_s': c.T_p_s,
                    'T_s_s': c.T_s_s,
                    'kp_1_s': float(g.kp_1_s),
                    'ki_1_s2': float(g.ki_1_s2),
                    'kd': float(g.kd),
                    'kff': float(g.kff),
                    'mode': mode,
                    'contract_version': CONTRACT_VERSION,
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
        'servo': drive,
        'command_interface': interface,
        'fkp': c.fkp,
        'expected_readers': servo_readers + JOINT_STATE_OBSERVERS + (bag_dir is not None),
        'expected_observers': TOOL_POSE_READERS + (bag_dir is not None),
        'fkp_batch': fkp_batch,
        'mode': mode,
    }
    plant.update({f'errors.{k}': (float(v) if isinstance(v, float) else v) for k, v in e.to_dict().items()})
    plant.update({f'axis.{k}': v if isinstance(v, str) else float(v) for k, v in vars(c.axis).items()})
    specs.append(NodeSpec('plant', 'hexa_plant', 'plant', plant))
    # The evaluator measures against the nominal task and never uses the CAM's tables.
    specs.append(
        NodeSpec(
            'evaluator',
            'hexa_eval',
            'evaluator',
            {**no_clock, **flatten_config(c.replace(controller_machine=None, controller=controller))},
        )
    )
    if viz:  # the true machine the plant moves: its machine, seed and configuration errors
        specs.append(
            NodeSpec(
                'visualizer',
                'hexa_plant',
                'visualizer',
                {
                    **no_clock,
                    'machine': c.machine,
                    'seed': c.seed,
                    'errors.oa_max_mm': float(e.oa_max_mm),
                    'errors.cb_max_mm': float(e.cb_max_mm),
                },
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
                    'mode': mode,  # log times: sim time in lock-step, reception time in realtime
                    # linuxcnc-real: no follower, so no set-point block streams
                    # no servos with a real LinuxCNC: no set-point readers, no abort writer
                    'required': [
                        t
                        for t in recorded_topics(mode, viz)
                        if not (real and (t.endswith('/setpoint') or t == topics.ABORT))
                    ],
                },
            )
        )
    if frame_prefix:
        for spec in specs:
            if spec.name in FRAME_NODES:
                spec.params['frame_prefix'] = frame_prefix
    # the evaluator's diagnostics: ERROR when one of the run's nodes leaves the graph mid-run
    next(s for s in specs if s.name == 'evaluator').params['expected_nodes'] = [s.name for s in specs]
    for s in specs:  # core units -> the nodes' SI parameters, through each node's own rows
        s.params = ros_parameters(s.params, node_specs(s.name))
        s.namespace = ns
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
    except ValueError as exc:  # not a ROS package name
        raise GraphError(f'{package}/{executable}: {exc}') from None
    except PackageNotFoundError:
        raise GraphError(
            f'{package}: not in the ament index (AMENT_PREFIX_PATH); run `make build` and '
            'source ros2_ws/install/setup.bash'
        ) from None
    path = Path(prefix) / 'lib' / package / executable
    if not (path.is_file() and os.access(path, os.X_OK)):
        raise GraphError(f'{package}/{executable}: no executable {path}')
    return path


def fully_qualified_name(spec: NodeSpec) -> str:
    """/<namespace>/<name>: the node's key in its parameters file (rcl matches it exactly)."""
    return f'{spec.namespace.rstrip("/")}/{spec.name}'


def write_params(directory: Path, spec: NodeSpec) -> Path:
    path = directory / f'{spec.name}.yaml'
    path.write_text(yaml.safe_dump({fully_qualified_name(spec): {'ros__parameters': spec.params}}, sort_keys=True))
    return path


def ros_args(spec: NodeSpec, params_file: Path) -> list[str]:
    """The node's --ros-args: its parameters file, its name and namespace, and /clock moved into
    the namespace (rclpy's TimeSource and the plant use the absolute /clock; hexa_ros.topics)."""
    return [
        '--ros-args',
        '--params-file',
        str(params_file),
        '-r',
        f'__node:={spec.name}',
        '-r',
        f'__ns:={spec.namespace}',
        '-r',
        topics.clock_remap(spec.namespace),
    ]
