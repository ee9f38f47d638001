"""numpy <-> ROS messages, exact in both directions (float64 fields, integer-ns stamps).

Units (REP 103): the messages carry metres, m/s, m/s^2 and radians (docs/topics.md); every
function here takes and returns the core's millimetres, mm/s and mm/s^2, converted by
hexa_common.units (mm_to_m out, m_to_mm in), as hexa_ros.wire does for the raw streams.
JointState effort passes unchanged. Poses travel as quaternions computed by the plant core,
exactly as the in-process runner stores them (hexa_eval.runner.Ticks.quaternion), so the
graph and `hexa sim` evaluate identical floats (the runner rounds the positions through
hexa_common.units.through_wire_mm where the graph sends them).
"""

from __future__ import annotations

import numpy as np
from builtin_interfaces.msg import Duration as DurationMsg
from builtin_interfaces.msg import Time as TimeMsg
from geometry_msgs.msg import PoseStamped
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from hexa_common.timegrid import NS_PER_S, ns_to_sec_nanosec, stamp_to_ns
from hexa_common.units import m_to_mm, mm_to_m

LEG_NAMES = tuple(f'leg_{i}' for i in range(1, 7))
#: The machine's fixed base frame (REP 103 names: base -> platform -> tool); the frame of the
#: plant's tool pose and of the nominal path.
BASE_FRAME = 'base'


def _metres(a) -> list:
    return mm_to_m(np.asarray(a, dtype=np.float64).ravel()).tolist()


def _mm(values) -> np.ndarray:
    return m_to_mm(np.asarray(values, dtype=np.float64))


def time_msg(ns: int) -> TimeMsg:
    sec, nanosec = ns_to_sec_nanosec(int(ns))
    return TimeMsg(sec=sec, nanosec=nanosec)


def time_ns(msg) -> int:
    """Ns of a builtin_interfaces Time or Duration."""
    return stamp_to_ns(msg.sec, msg.nanosec)


def duration_msg(ns: int) -> DurationMsg:
    sec, nanosec = ns_to_sec_nanosec(int(ns))
    return DurationMsg(sec=sec, nanosec=nanosec)


def joint_state(stamp_ns: int, names, position, velocity=None, effort=None) -> JointState:
    """JointState of position (mm) and velocity (mm/s), sent in m and m/s; effort as given."""
    msg = JointState()
    msg.header.stamp = time_msg(stamp_ns)
    msg.name = list(names)
    msg.position = _metres(position)
    if velocity is not None:
        msg.velocity = _metres(velocity)
    if effort is not None:
        msg.effort = np.asarray(effort, dtype=np.float64).ravel().tolist()
    return msg


def joint_state_arrays(msg: JointState) -> tuple[int, np.ndarray, np.ndarray]:
    """(stamp ns, position (n,) mm, velocity (n,) mm/s or empty)."""
    return time_ns(msg.header.stamp), _mm(msg.position), _mm(msg.velocity)


def pose_stamped(stamp_ns: int, position_mm, quaternion_xyzw, frame_id: str = BASE_FRAME) -> PoseStamped:
    """Tool pose, position_mm sent in metres; the plant computes the quaternion
    (hexa_plant.kinematics) as the runner does."""
    msg = PoseStamped()
    msg.header.stamp = time_msg(stamp_ns)
    msg.header.frame_id = frame_id
    p = mm_to_m(np.asarray(position_mm, dtype=np.float64).reshape(3))
    msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = (float(v) for v in p)
    q = np.asarray(quaternion_xyzw, dtype=np.float64).reshape(4)
    o = msg.pose.orientation
    o.x, o.y, o.z, o.w = (float(v) for v in q)
    return msg


def pose_arrays(msg: PoseStamped) -> tuple[int, np.ndarray, np.ndarray]:
    """(stamp ns, position_mm (3,), quaternion x y z w (4,)): the carried metres in mm, the
    quaternion exactly as carried."""
    p = msg.pose.position
    o = msg.pose.orientation
    return (time_ns(msg.header.stamp), _mm([p.x, p.y, p.z]), np.array([o.x, o.y, o.z, o.w], dtype=np.float64))


def quaternion_to_matrix(q_xyzw) -> np.ndarray:
    from scipy.spatial.transform import Rotation  # here: scipy costs a servo process 0.4 s to import

    return Rotation.from_quat(np.asarray(q_xyzw, dtype=np.float64).reshape(-1, 4)).as_matrix()


def trajectory(stamp_ns: int, names, times_ns, position, velocity=None, accel=None) -> JointTrajectory:
    """JointTrajectory with time_from_start in exact ns; arrays (m, n_joints) in mm, mm/s, mm/s^2,
    sent in m, m/s, m/s^2."""
    msg = JointTrajectory()
    msg.header.stamp = time_msg(stamp_ns)
    msg.joint_names = list(names)
    pos = mm_to_m(np.asarray(position, dtype=np.float64).reshape(len(times_ns), len(msg.joint_names)))
    vel = None if velocity is None else mm_to_m(np.asarray(velocity, dtype=np.float64).reshape(pos.shape))
    acc = None if accel is None else mm_to_m(np.asarray(accel, dtype=np.float64).reshape(pos.shape))
    points = []
    for j, t in enumerate(times_ns):
        pt = JointTrajectoryPoint()
        pt.positions = pos[j].tolist()
        if vel is not None:
            pt.velocities = vel[j].tolist()
        if acc is not None:
            pt.accelerations = acc[j].tolist()
        pt.time_from_start = duration_msg(int(t))
        points.append(pt)
    msg.points = points
    return msg


def trajectory_arrays(msg: JointTrajectory) -> tuple[int, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(stamp ns, times ns (m,) int64, position (m,n) mm, velocity (m,n) mm/s, accel (m,n) mm/s^2);
    missing -> empty."""
    n = len(msg.joint_names)
    m = len(msg.points)
    times = np.array([time_ns(p.time_from_start) for p in msg.points], dtype=np.int64)

    def stack(attr):
        rows = [getattr(p, attr) for p in msg.points]
        if m == 0 or any(len(r) != n for r in rows):
            return np.empty((0, n))
        return _mm([np.asarray(r, dtype=np.float64) for r in rows]).reshape(m, n)

    return (time_ns(msg.header.stamp), times, stack('positions'), stack('velocities'), stack('accelerations'))


def seconds(ns) -> np.ndarray | float:
    return np.asarray(ns, dtype=np.float64) / NS_PER_S


def serialized(msg) -> bytes:
    """Msg as CDR bytes, exactly as long as the message: rclpy's serialize_message returns a buffer
    that runs past it (seen: 8 uninitialized bytes after a JointState or a MarkerArray), which a
    strict reader (rosbags) refuses as a size mismatch. For templates the raw writers patch (the
    evaluator's errors, the visualizer's markers); the shortest prefix that deserializes, by
    bisection (deserializing succeeds from the message's own length on)."""
    from rclpy.serialization import deserialize_message, serialize_message

    data = bytes(serialize_message(msg))
    lo, hi = 4, len(data)  # deserialize(data[:hi]) succeeds; data[:lo - 1] holds at most the header
    while lo < hi:
        mid = (lo + hi) // 2
        try:
            deserialize_message(data[:mid], type(msg))
        except Exception:  # rclpy's RMWError: the buffer ends inside the message
            lo = mid + 1
        else:
            hi = mid
    return data[:hi]
