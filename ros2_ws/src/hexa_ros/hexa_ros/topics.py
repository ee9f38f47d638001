"""Topic names of the hexa contract (docs/topics.md documents types, QoS, rates, units)."""

from __future__ import annotations

N_AXES = 6

# The version of the contract docs/topics.md writes down (hexa_ros.sdk implements it): the
# launcher passes it to the servos and the follower (parameter contract_version), and a node
# built for another version refuses to start.
CONTRACT_VERSION = 1

# The entry-point group in which a package names its node classes (`NAME = module:Class`, NAME
# the executable's), so that `hexa run --composed --replace` can build them in one process.
NODE_ENTRY_POINTS = 'hexa_nodes'

TASK = '/hexa/task'  # std_msgs/String, JSON task document (cam)
NOMINAL_PATH = '/hexa/nominal_path'  # nav_msgs/Path, theoretical path at T_c (cam)
SETPOINTS = '/hexa/setpoints'  # trajectory_msgs/JointTrajectory, table at k T_p (cam)
JOINT_STATES = '/hexa/joint_states'  # sensor_msgs/JointState, encoder readings (plant)
TRUE_JOINT_STATES = '/hexa/true_joint_states'  # sensor_msgs/JointState, true lengths at the sampling instant (plant)
TOOL_POSE = '/hexa/tool_pose'  # geometry_msgs/PoseStamped, true tool pose (plant)
DIAGNOSTICS = '/hexa/diagnostics'  # diagnostic_msgs/DiagnosticArray (evaluator)
ERRORS = 'errors'  # sensor_msgs/JointState, per-tick errors in metres (evaluator; relative, SEAM17 B)
STATUS = '/hexa/status'  # std_msgs/String JSON {state, tick, ...} (plant)
CONFIG = '/hexa/config'  # std_msgs/String JSON SimConfig (evaluator; for hexa analyze)
SUMMARY = '/hexa/summary'  # std_msgs/String JSON run summary (evaluator, at the end)
ABORT = '/hexa/abort'  # std_msgs/String JSON: a controller's abort of the run (an axis node)
#: The one joint name of an axis command that ends the run because its controller aborted it (no
#: position; the plain end marker names the axis' leg).
ABORT_MARKER = 'abort'
RECORDER_STATUS = '/hexa/recorder_status'  # std_msgs/String JSON (recorder)
CLOCK = '/clock'  # rosgraph_msgs/Clock (plant, lock-step)


def axis_setpoint(i: int) -> str:
    """trajectory_msgs/JointTrajectory, one joint leg_i, the N points of one T_p block."""
    return f'/hexa/axis_{i}/setpoint'


def axis_command(i: int) -> str:
    """sensor_msgs/JointState, one joint leg_i, stamped with its tick."""
    return f'/hexa/axis_{i}/command'


AXES = tuple(range(1, N_AXES + 1))
