"""hexa_ros.wire against rclpy's own serializer: the bytes we write deserialize (rmw's
typesupport, an independent decoder) into the same message in metres (REP 103), the bytes
rmw writes decode into the same numbers in the core's millimetres, and arbitrary bytes only
ever raise WireError."""

import math

import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_array_equal
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from hexa_common.units import m_to_mm, mm_to_m, through_wire_mm
from hexa_ros import conversions, wire

names = st.lists(
    st.text(st.characters(blacklist_categories=('Cs',), blacklist_characters='\x00'), max_size=9), max_size=7
)
doubles = st.floats(allow_nan=False, width=64)
stamps = st.integers(min_value=0, max_value=(2**31 - 1) * 10**9 + 10**9 - 1)
frames = st.text(st.characters(blacklist_categories=('Cs',), blacklist_characters='\x00'), max_size=12)


def bits(a):
    return np.asarray(a, dtype=float).tobytes()


def metres(a):
    """What the wire carries for core values a (mm): one division each."""
    return mm_to_m(np.asarray(a, dtype=float))


def received(a):
    """What a receiver decodes of core values a sent over the wire."""
    with np.errstate(over='ignore'):  # ~1.8e308 mm: the decoded metres overflow to inf, as in wire
        return through_wire_mm(np.asarray(a, dtype=float))


@settings(max_examples=150, deadline=None)
@given(stamp=stamps, frame=frames, names=names, data=st.data())
def test_joint_state_both_ways(stamp, frame, names, data):
    n = len(names)
    pos = data.draw(st.lists(doubles, min_size=n, max_size=n))
    vel = data.draw(st.one_of(st.just([]), st.lists(doubles, min_size=n, max_size=n)))
    eff = data.draw(st.one_of(st.just([]), st.lists(doubles, min_size=n, max_size=n)))
    ours = wire.joint_state(stamp, names, pos, vel, eff, frame_id=frame)
    msg = deserialize_message(ours, JointState)
    assert conversions.time_ns(msg.header.stamp) == stamp and msg.header.frame_id == frame
    assert list(msg.name) == names
    # metres and m/s on the wire; effort is not a length and passes as given
    for got, want in ((msg.position, metres(pos)), (msg.velocity, metres(vel)), (msg.effort, eff)):
        assert bits(got) == bits(want)
    theirs = serialize_message(msg)
    for data in (theirs, theirs, ours, ours):  # first read learns the layout, the second uses it
        s, nm, p, v, e = wire.read_joint_state(data)
        assert s == stamp and nm == names
        assert bits(p) == bits(received(pos)) and bits(v) == bits(received(vel)) and bits(e) == bits(eff)


@settings(max_examples=100, deadline=None)
@given(stamp=stamps, frame=frames, xyz=st.lists(doubles, min_size=7, max_size=7))
def test_pose_stamped_both_ways(stamp, frame, xyz):
    ours = wire.pose_stamped(stamp, xyz[:3], xyz[3:], frame)
    msg = deserialize_message(ours, PoseStamped)
    point, o = msg.pose.position, msg.pose.orientation
    assert bits([point.x, point.y, point.z]) == bits(metres(xyz[:3]))  # metres on the wire
    assert bits([o.x, o.y, o.z, o.w]) == bits(xyz[3:])  # the quaternion as given
    s = conversions.time_ns(msg.header.stamp)
    assert s == stamp and msg.header.frame_id == frame
    for data in (serialize_message(msg), ours, ours):  # the first read learns the layout
        s2, f2, p2, q2 = wire.read_pose_stamped(data)
        assert (s2, f2) == (stamp, frame) and bits(p2) == bits(received(xyz[:3])) and bits(q2) == bits(xyz[3:])
        s3, f3, values = wire.read_pose_stamped_values(data)
        assert (s3, f3) == (stamp, frame) and type(values) is tuple
        assert bits(values) == bits(list(received(xyz[:3])) + xyz[3:])


@settings(max_examples=80, deadline=None)
@given(
    stamp=stamps,
    names=names.filter(len),
    m=st.integers(0, 12),
    rates=st.sampled_from(['pva', 'pv', 'p']),
    seed=st.integers(0, 2**32 - 1),
)
def test_trajectory_both_ways(stamp, names, m, rates, seed):
    rng = np.random.default_rng(seed)
    n = len(names)
    pos = rng.normal(size=(m, n)) * 1e3
    vel = rng.normal(size=(m, n)) if 'v' in rates else None
    acc = rng.normal(size=(m, n)) if 'a' in rates else None
    times = np.sort(rng.integers(0, 10**12, size=m))
    ours = wire.trajectory(stamp, names, times, pos, vel, acc)
    msg = deserialize_message(ours, JointTrajectory)
    for j, point in enumerate(msg.points):  # metres, m/s, m/s^2 on the wire
        assert bits(point.positions) == bits(metres(pos[j]))
        for got, want in ((point.velocities, vel), (point.accelerations, acc)):
            assert bits(got) == bits([] if want is None else metres(want[j]))
    s, t, p, v, a = conversions.trajectory_arrays(msg)
    assert s == stamp and list(msg.joint_names) == names
    assert_array_equal(t, times)
    assert bits(p) == bits(received(pos).reshape(-1, n) if m else np.empty((0, n)))
    for got, want in ((v, vel), (a, acc)):
        assert bits(got) == bits(np.empty((0, n)) if want is None or m == 0 else received(want))
    for data in (serialize_message(msg), ours, ours):
        s2, n2, t2, p2, v2, a2 = wire.read_trajectory(data)
        assert s2 == stamp and n2 == names
        assert_array_equal(t2, times)
        for ours_, theirs in ((p2, p), (v2, v), (a2, a)):
            assert ours_.shape == theirs.shape and bits(ours_) == bits(theirs)
        s3, n3, t3, *rates = wire.read_trajectory_values(data)  # the same, as flat tuples
        assert (s3, list(n3), t3) == (stamp, names, times.tolist())
        assert [bits(r) for r in rates] == [bits(x.ravel()) for x in (p2, v2, a2)]


def test_a_learned_layout_never_misreads_another_message_of_the_same_size():
    a = wire.joint_state(1, ['ab'], [1.0], [2.0])
    b = wire.joint_state(2, ['a', 'b'], [], [])  # other names, other counts
    c = wire.joint_state(3, ['xy'], [5.0], [6.0])  # same size as a, other name bytes
    d = wire.joint_state(4, ['ab'], [7.0, 8.0], [])  # same name, other counts
    for data, want in (
        (a, (1, ['ab'], [1.0], [2.0])),
        (a, (1, ['ab'], [1.0], [2.0])),
        (c, (3, ['xy'], [5.0], [6.0])),
        (d, (4, ['ab'], [7.0, 8.0], [])),
        (b, (2, ['a', 'b'], [], [])),
        (a, (1, ['ab'], [1.0], [2.0])),
    ):
        s, names, p, v, _ = wire.read_joint_state(data)
        assert (s, names, p.tolist(), v.tolist()) == want
    t1 = wire.trajectory(0, ['leg_1'], [0, 1], [[1.0], [2.0]], [[3.0], [4.0]])
    t2 = wire.trajectory(0, ['leg_1'], [0, 1, 2, 3], [[1.0], [2.0], [3.0], [4.0]])
    for data, pos, vel in ((t1, [1, 2], [3, 4]), (t2, [1, 2, 3, 4], None), (t1, [1, 2], [3, 4])):
        _, _, _, p, v, _ = wire.read_trajectory(data)
        assert p[:, 0].tolist() == pos and (v.shape == (0, 1) if vel is None else v[:, 0].tolist() == vel)


def test_six_axes_of_the_same_size_each_keep_their_learned_layout():
    # the plant reads six command streams that differ only in the joint name: each must stay
    # on the fast path (one learned layout per stream), not evict the others' on every read
    msgs = [wire.joint_state(10**9 + k, [f'leg{k}'], [float(k)], [2.0 * k]) for k in range(1, 7)]
    for _ in range(2):
        for k, data in enumerate(msgs, start=1):
            stamp, names, p, v, _ = wire.read_joint_state(data)
            assert (stamp, names, p.tolist(), v.tolist()) == (10**9 + k, [f'leg{k}'], [float(k)], [2.0 * k])
    learned = [lay.names for group in wire._JOINT_STATES[len(msgs[0])].values() for lay in group.values()]
    assert all((f'leg{k}',) in learned for k in range(1, 7))


def test_clock_both_ways():
    ns = 1_234_000_000_567
    msg = deserialize_message(wire.clock(ns), Clock)
    assert conversions.time_ns(msg.clock) == ns
    assert wire.read_clock(serialize_message(msg)) == ns


def test_big_endian_is_read_too():
    body = np.array([7, 9], dtype='>i4').tobytes()[:4] + np.array([9], dtype='>u4').tobytes()
    assert wire.read_stamp(b'\x00\x00\x00\x00' + body) == 7 * 10**9 + 9


@pytest.mark.parametrize(
    'reader', [wire.read_joint_state, wire.read_pose_stamped, wire.read_trajectory, wire.read_clock]
)
def test_truncations_of_a_valid_message_raise_wire_error(reader):
    if reader is wire.read_pose_stamped:
        full = wire.pose_stamped(5, [1, 2, 3], [0, 0, 0, 1], conversions.BASE_FRAME)
    elif reader is wire.read_trajectory:
        full = wire.trajectory(5, ['leg_1'], [0, 1000], [[1.0], [2.0]], [[3.0], [4.0]])
    elif reader is wire.read_clock:
        full = wire.clock(5)
    else:
        full = wire.joint_state(5, conversions.LEG_NAMES, range(6), range(6))
    reader(full)
    for cut in range(len(full)):
        with pytest.raises(wire.WireError):
            reader(full[:cut])


@settings(max_examples=400, deadline=None)
@given(st.binary(max_size=200))
def test_arbitrary_bytes_only_raise_wire_error(data):
    for reader in (wire.read_joint_state, wire.read_pose_stamped, wire.read_trajectory, wire.read_clock):
        try:
            reader(data)
        except wire.WireError as exc:
            assert '\n' not in str(exc)


def test_wire_encoders_are_faster_than_message_objects():
    # The reason this module exists; a loose bound that still fails if it regresses to objects.
    import time

    pos = np.arange(6.0)
    t0 = time.perf_counter()
    for _ in range(2000):
        serialize_message(conversions.joint_state(10**9, conversions.LEG_NAMES, pos, pos))
    objects = time.perf_counter() - t0
    t0 = time.perf_counter()
    for _ in range(2000):
        wire.joint_state(10**9, conversions.LEG_NAMES, pos, pos)
    raw = time.perf_counter() - t0
    assert raw < objects / 2, (raw, objects)
    data = wire.joint_state(10**9, conversions.LEG_NAMES, pos, pos)
    t0 = time.perf_counter()
    for _ in range(2000):
        deserialize_message(data, JointState)
    objects = time.perf_counter() - t0
    t0 = time.perf_counter()
    for _ in range(2000):
        wire.read_joint_state(data)
    assert time.perf_counter() - t0 < objects / 2
    assert math.isfinite(objects)


def test_joint_state_writer_writes_what_joint_state_writes():
    names = ['leg_3']
    writer = wire.JointStateWriter(names, 1, 1)
    for stamp, p, v in ((10**9, 1.25, -3.5), (7 * 10**9 + 123, -0.0, 1e300), (2**31 * 10**9 - 1, 5e-324, 0.0)):
        data = writer.write(stamp, (p, v))
        assert data == wire.joint_state(stamp, names, [p], [v])
        msg = deserialize_message(data, JointState)  # what any ROS 2 node reads: m and m/s
        assert (conversions.time_ns(msg.header.stamp), list(msg.name), list(msg.position), list(msg.velocity)) == (
            stamp,
            names,
            [p / 1000.0],
            [v / 1000.0],
        )
        back = ((p / 1000.0) * 1000.0,), ((v / 1000.0) * 1000.0,)
        assert wire.read_joint_state_values(data) == (stamp, ('leg_3',), *back, ())
    six = wire.JointStateWriter(conversions.LEG_NAMES, 6)
    assert six.write(5, list(range(6))) == wire.joint_state(5, conversions.LEG_NAMES, list(range(6)))
    with_effort = wire.JointStateWriter(names, 1, 1, 1)  # effort is not a length: as given
    assert with_effort.write(5, (2.0, 3.0, 4.0)) == wire.joint_state(5, names, [2.0], [3.0], [4.0])
    assert list(deserialize_message(with_effort.write(5, (2.0, 3.0, 4.0)), JointState).effort) == [4.0]
    with pytest.raises(ValueError, match=r'3 values for sequences of \(1, 1, 0\)'):
        writer.write(0, (1.0, 2.0, 3.0))


def test_joint_state_reader_follows_a_stream_that_changes_layout():
    reader = wire.JointStateReader()
    msgs = [
        wire.joint_state(10**9 + k, names, pos, vel)
        for k, (names, pos, vel) in enumerate(
            [
                (['a'], [1.0], [2.0]),
                (['a'], [3.0], [4.0]),  # the learned layout
                (['b'], [5.0], [6.0]),  # same size, other name
                (['a', 'b'], [7.0, 8.0], []),
                (['a'], [9.0], [1.5]),
            ]
        )
    ]
    theirs = serialize_message(deserialize_message(msgs[0], JointState))  # what rclpy writes
    for data in msgs + [theirs, msgs[1]]:
        assert reader.read(data) == wire.read_joint_state_values(data)
    with pytest.raises(wire.WireError):
        reader.read(msgs[0][:-3])  # truncated: not the layout, and bad


def test_the_wire_carries_metres_of_a_leg_a_tool_pose_and_a_set_point_block():
    # Plain numbers a ROS 2 user would check in a bag: 1234.5 mm is 1.2345 m (REP 103).
    js = deserialize_message(wire.joint_state(0, ['leg_1'], [1234.5], [250.0]), JointState)
    assert list(js.position) == [1.2345] and list(js.velocity) == [0.25]
    pose = deserialize_message(wire.pose_stamped(0, [100.0, -20.0, 1150.0], [0, 0, 0, 1], 'base'), PoseStamped)
    point = pose.pose.position
    assert (point.x, point.y, point.z) == (0.1, -0.02, 1.15) and pose.pose.orientation.w == 1.0
    block = deserialize_message(
        wire.trajectory(0, ['leg_2'], [0, 10**6], [[1000.0], [1001.0]], [[5.0], [6.0]], [[-40.0], [0.0]]),
        JointTrajectory,
    )
    assert [list(p.positions) for p in block.points] == [[1.0], [1.001]]
    assert [list(p.velocities) for p in block.points] == [[0.005], [0.006]]
    assert [list(p.accelerations) for p in block.points] == [[-0.04], [0.0]]


@settings(max_examples=150, deadline=None)
@given(st.lists(doubles, min_size=1, max_size=6), st.lists(doubles, min_size=1, max_size=6))
def test_messages_rclpy_writes_in_metres_decode_to_millimetres(position_m, pose_m):
    # A foreign node (here rclpy) writes metres; wire reads millimetres, one multiplication each.
    n = len(position_m)
    msg = JointState(name=[f'j{i}' for i in range(n)], position=position_m, velocity=position_m[::-1])
    _, _, p, v, _ = wire.read_joint_state(serialize_message(msg))
    with np.errstate(over='ignore'):
        assert bits(p) == bits(m_to_mm(np.array(position_m))) and bits(v) == bits(m_to_mm(np.array(position_m[::-1])))
    pose = PoseStamped()
    xyz = (pose_m * 3)[:3]
    pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = xyz
    _, _, p, q = wire.read_pose_stamped(serialize_message(pose))
    with np.errstate(over='ignore'):
        assert bits(p) == bits(m_to_mm(np.array(xyz))) and bits(q) == bits([0.0, 0.0, 0.0, 1.0])
