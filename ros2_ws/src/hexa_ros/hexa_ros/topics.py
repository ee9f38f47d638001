"""Topic names of the hexa contract (docs/topics.md documents types, QoS, rates, units).

Every hexa topic is relative: a node resolves it in its namespace, so `-r __ns:=/m2` (or
Node(namespace='m2')) moves a whole machine and two machines share one ROS domain. `hexa run`
starts every node in the namespace --namespace (DEFAULT_NAMESPACE: the full names stay
/hexa/...). /clock is ROS' absolute clock topic: rclpy's TimeSource subscribes to it by that
name, so a lock-step graph remaps it into its namespace (clock_remap: /clock:=/<ns>/clock), the
plant and every node with use_sim_time alike.
"""

from __future__ import annotations

import re

N_AXES = 6

# The version of the contract docs/topics.md writes down (hexa_ros.sdk implements it): the
# launcher passes it to the servos and the follower (parameter contract_version), and a node
# built for another version refuses to start.
CONTRACT_VERSION = 2  # 2: relative topics, SI lower-case parameters, servo_<axis> node names

# The entry-point group in which a package names its node classes (`NAME = module:Class`, NAME
# the executable's), so that `hexa run --composed --replace` can build them in one process.
NODE_ENTRY_POINTS = 'hexa_nodes'

TASK = 'task'  # std_msgs/String, JSON task document (cam)
NOMINAL_PATH = 'nominal_path'  # nav_msgs/Path, theoretical path at T_c (cam)
SETPOINTS = 'setpoints'  # trajectory_msgs/JointTrajectory, table at k T_p (cam)
JOINT_STATES = 'joint_states'  # sensor_msgs/JointState, encoder readings (plant)
TRUE_JOINT_STATES = 'true_joint_states'  # sensor_msgs/JointState, true lengths at the sampling instant (plant)
TOOL_POSE = 'tool_pose'  # geometry_msgs/PoseStamped, true tool pose (plant)
DIAGNOSTICS = 'diagnostics'  # diagnostic_msgs/DiagnosticArray (evaluator)
ERRORS = 'errors'  # sensor_msgs/JointState, per-tick errors in metres (evaluator)
STATUS = 'status'  # std_msgs/String JSON {state, tick, ...} (plant)
CONFIG = 'config'  # std_msgs/String JSON SimConfig (evaluator; for hexa analyze)
SUMMARY = 'summary'  # std_msgs/String JSON run summary (evaluator, at the end)
ABORT = 'abort'  # std_msgs/String JSON: a controller's abort of the run (an axis node)
#: The one joint name of an axis command that ends the run because its controller aborted it (no
#: position; the plain end marker names the axis' leg).
ABORT_MARKER = 'abort'
RECORDER_STATUS = 'recorder_status'  # std_msgs/String JSON (recorder)
CLOCK = '/clock'  # rosgraph_msgs/Clock (plant, lock-step): absolute, remapped into the namespace (clock_remap)
MARKERS = 'markers'  # visualization_msgs/MarkerArray, the machine in metres, frame base (visualizer)


def axis_setpoint(i: int) -> str:
    """trajectory_msgs/JointTrajectory, one joint leg_i, the N points of one T_p block."""
    return f'axis_{i}/setpoint'


def axis_command(i: int) -> str:
    """sensor_msgs/JointState, one joint leg_i, stamped with its tick."""
    return f'axis_{i}/command'


AXES = tuple(range(1, N_AXES + 1))


# -- namespaces --------------------------------------------------------------------------------
DEFAULT_NAMESPACE = 'hexa'
_TOKEN = re.compile(r'[A-Za-z_][A-Za-z0-9_]*')
NAMESPACE_MAX = 200  # rmw's topic name limit is 255: room for the longest hexa topic and a node name


def namespace_problem(namespace: str) -> str | None:
    """Why namespace is not a ROS namespace (rcl's rules: '/'-separated tokens of letters, digits
    and '_', none starting with a digit, no empty token), or None. 'hexa' and '/hexa' are one."""
    ns = namespace if namespace.startswith('/') else '/' + namespace
    if ns == '/':
        return None
    if len(ns) > NAMESPACE_MAX:
        return f'longer than {NAMESPACE_MAX} characters'
    for token in ns[1:].split('/'):
        if not token:
            return "an empty name between two '/' (or a trailing '/')"
        if not _TOKEN.fullmatch(token):
            if token[0].isdigit():
                return f'{token!r} starts with a digit'
            bad = next(c for c in token if not (c.isalnum() or c == '_') or not c.isascii())
            return f'{bad!r} is not a letter, digit or _'
    return None


def absolute_namespace(namespace: str) -> str:
    """'/hexa' of 'hexa' or '/hexa'; ValueError when it is no ROS namespace."""
    why = namespace_problem(namespace)
    if why is not None:
        raise ValueError(f'namespace {namespace!r}: {why}')
    ns = namespace if namespace.startswith('/') else '/' + namespace
    return ns


def full_name(namespace: str, topic: str) -> str:
    """A topic's name as a node in namespace resolves it (absolute topics stay, /clock is remapped
    by clock_remap, not here)."""
    if topic.startswith('/'):
        return topic
    ns = absolute_namespace(namespace)
    return f'{ns.rstrip("/")}/{topic}'


def clock_topic(namespace: str) -> str:
    """Where a lock-step graph in namespace keeps its clock: <ns>/clock (root: /clock)."""
    return full_name(namespace, CLOCK.lstrip('/'))


def clock_remap(namespace: str) -> str:
    """The remapping rule that moves /clock into namespace (for --ros-args -r)."""
    return f'{CLOCK}:={clock_topic(namespace)}'


def prefix_in(namespace: str, prefix: str) -> str:
    """A topic-name prefix as a node in namespace reads it: an absolute one as it is, a relative
    one under the namespace ('' : everything in it, '/hexa/'; 'axis_': '/hexa/axis_')."""
    if prefix.startswith('/'):
        return prefix
    return f'{absolute_namespace(namespace).rstrip("/")}/{prefix}'
