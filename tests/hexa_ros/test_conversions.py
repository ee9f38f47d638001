import numpy as np
from numpy.testing import assert_allclose, assert_array_equal
from rclpy.serialization import deserialize_message, serialize_message
from scipy.spatial.transform import Rotation

from hexa_common.units import mm_to_m, through_wire_mm
from hexa_ros import conversions as c


def roundtrip(msg):
    return deserialize_message(serialize_message(msg), type(msg))


def test_joint_state_carries_metres_and_round_trips_as_the_wire_rounds():
    rng = np.random.default_rng(3)
    pos, vel = rng.normal(size=6) * 1e3, rng.normal(size=6)
    msg = roundtrip(c.joint_state(1_234_567_890_123, c.LEG_NAMES, pos, vel, effort=[7.0] * 6))
    assert_array_equal(msg.position, mm_to_m(pos))  # m, m/s on the wire (REP 103)
    assert_array_equal(msg.velocity, mm_to_m(vel))
    assert list(msg.effort) == [7.0] * 6  # not a length: as given
    stamp, p, v = c.joint_state_arrays(msg)
    assert stamp == 1_234_567_890_123
    assert_array_equal(p, through_wire_mm(pos))  # mm again, rounded as every receiver rounds it
    assert_array_equal(v, through_wire_mm(vel))
    assert_allclose(p, pos, rtol=2.3e-16, atol=0)


def test_trajectory_round_trip_is_bit_exact_with_ns_times():
    rng = np.random.default_rng(4)
    times = np.arange(10, dtype=np.int64) * 1_000_000 + 3
    pos, vel, acc = (rng.normal(size=(10, 6)) for _ in range(3))
    msg = roundtrip(c.trajectory(5, c.LEG_NAMES, times, pos, vel, acc))
    assert_array_equal(msg.points[3].positions, mm_to_m(pos[3]))
    assert_array_equal(msg.points[3].velocities, mm_to_m(vel[3]))
    assert_array_equal(msg.points[3].accelerations, mm_to_m(acc[3]))
    stamp, t, p, v, a = c.trajectory_arrays(msg)
    assert stamp == 5
    assert_array_equal(t, times)
    for got, want in ((p, pos), (v, vel), (a, acc)):
        assert_array_equal(got, through_wire_mm(want))
    _, _, _, v2, _ = c.trajectory_arrays(c.trajectory(0, ['a'], [0, 1], [[1.0], [2.0]]))
    assert v2.shape == (0, 1)


def test_pose_round_trip_carries_the_quaternion_exactly():
    q = Rotation.from_rotvec([0.1, -0.2, 0.3]).as_quat()
    pos = np.array([500.0, 20.0, 1200.123456789])
    msg = roundtrip(c.pose_stamped(42, pos, q))
    assert msg.header.frame_id == 'base'
    point = msg.pose.position
    assert (point.x, point.y, point.z) == (0.5, 0.02, 1200.123456789 / 1000.0)  # metres
    stamp, p, q2 = c.pose_arrays(msg)
    assert stamp == 42
    assert_array_equal(p, through_wire_mm(pos))
    assert_array_equal(q2, q)
    assert_allclose(c.quaternion_to_matrix(q2)[0], Rotation.from_rotvec([0.1, -0.2, 0.3]).as_matrix(), atol=1e-15)
