"""hexa_plant.visualizer_node: tool poses in, one MarkerArray per 1/rate_hz of sim time out, stamped
with the pose's tick, in metres, the legs those of the true machine at that pose; a bad parameter is
one line and exit 2."""

import subprocess
import time

import numpy as np
import pytest
import rclpy
from geometry_msgs.msg import PoseStamped
from hypothesis import given, settings
from hypothesis import strategies as st
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message, serialize_message
from rosbags.typesys import Stores, get_typestore
from scipy.spatial.transform import Rotation
from visualization_msgs.msg import Marker, MarkerArray

from hexa_plant import visualization as vis
from hexa_plant.kinematics import ikp
from hexa_plant.visualizer_node import MARKERS_QOS, MarkerBuilder, MarkerWriter, Visualizer, true_machine
from hexa_ros import conversions, qos, runtime, topics, wire
from hexa_ros.env import run_environment

T_S_NS = 1_000_000
T0_NS = 1_000_000_000
N_TICKS = 300  # 0.3 s of sim time


def poses(n: int):
    rng = np.random.default_rng(5)
    t = np.arange(n) / n
    pos = np.column_stack([500.0 + 20.0 * t, 20.0 + 0 * t, 1200.0 + 5.0 * np.sin(6 * t)])
    q = Rotation.from_rotvec(rng.normal(size=(n, 3)) * 1e-3).as_quat()
    return pos, q


@pytest.fixture
def visualizer_run(ros_context):
    """A visualizer at 50 Hz of sim time fed N_TICKS poses; every MarkerArray it sent."""
    viz = Visualizer(
        context=ros_context,
        parameter_overrides=[
            Parameter('machine', value='paper'),
            Parameter('seed', value=3),
            Parameter('errors.oa_max_m', value=1e-5),
            Parameter('errors.cb_max_m', value=1e-5),
            Parameter('rate_hz', value=50.0),
            Parameter('frame_prefix', value='m2/'),
        ],
    )
    other = rclpy.create_node('pose_source', context=ros_context)
    got = []
    other.create_subscription(MarkerArray, topics.MARKERS, got.append, MARKERS_QOS)
    pub = other.create_publisher(PoseStamped, topics.TOOL_POSE, qos.CONTROL)
    executor = runtime.make_executor(ros_context, 'events')
    executor.add_node(viz)
    executor.add_node(other)
    pos, q = poses(N_TICKS)
    try:
        assert runtime.spin_until(executor, lambda: pub.get_subscription_count() >= 1, timeout_s=10)
        for k in range(N_TICKS):  # the plant's raw messages (a block at a time is how it sends them)
            pub.publish(wire.pose_stamped(T0_NS + k * T_S_NS, pos[k], q[k], conversions.BASE_FRAME))
        assert runtime.spin_until(executor, lambda: len(got) >= 15, timeout_s=20)
        runtime.spin_until(executor, lambda: False, timeout_s=0.3)  # nothing more comes
        yield viz, got, pos, q
    finally:
        executor.shutdown()
        other.destroy_node()
        viz.destroy_node()


def test_one_frame_per_period_of_sim_time_stamped_with_its_tick(visualizer_run):
    viz, got, _, _ = visualizer_run
    assert len(got) == 15 and viz.published == 15  # 0.3 s at 50 Hz: ticks 0, 20, ..., 280
    stamps = [conversions.time_ns(a.markers[0].header.stamp) for a in got]
    assert stamps == [T0_NS + k * T_S_NS for k in range(0, N_TICKS, 20)]
    for a in got:
        assert {conversions.time_ns(m.header.stamp) for m in a.markers} == {
            conversions.time_ns(a.markers[0].header.stamp)
        }
        assert {m.header.frame_id for m in a.markers} == {'m2/base'}
        kinds = {(m.ns, m.id): m.type for m in a.markers}
        assert kinds == {
            **{('legs', i): Marker.CYLINDER for i in range(1, 7)},
            ('base_plate', 0): Marker.LINE_STRIP,
            ('platform_plate', 0): Marker.LINE_STRIP,
            ('joints', 0): Marker.SPHERE_LIST,
            ('tool', 0): Marker.CYLINDER,
            ('tool', 1): Marker.SPHERE,
        }


def test_the_legs_are_the_true_machines_at_each_pose_in_metres(visualizer_run):
    _, got, pos, q = visualizer_run
    nominal, true = true_machine('paper', 3, 0.01, 0.01)
    assert np.max(np.abs(true.base_mm - nominal.base_mm)) > 1e-3  # the errors are drawn: a real difference
    ticks = np.arange(0, N_TICKS, 20)
    lengths_m = np.array([[m.scale.z for m in a.markers if m.ns == 'legs'] for a in got])
    expected_m = ikp(true, pos[ticks], Rotation.from_quat(q[ticks]).as_matrix()) / 1000.0
    assert np.max(np.abs(lengths_m - expected_m)) <= 1e-12
    assert np.max(np.abs(ikp(nominal, pos[ticks], Rotation.from_quat(q[ticks]).as_matrix()) / 1000 - lengths_m)) > 1e-6
    for a, k in zip(got, ticks):
        legs = [m for m in a.markers if m.ns == 'legs']
        centre = np.array([[m.pose.position.x, m.pose.position.y, m.pose.position.z] for m in legs])
        quat = np.array(
            [[m.pose.orientation.x, m.pose.orientation.y, m.pose.orientation.z, m.pose.orientation.w] for m in legs]
        )
        seg = vis.cylinder_segments(centre, quat, np.array([m.scale.z for m in legs]))
        np.testing.assert_allclose(seg[:, 0], true.base_mm / 1000.0, atol=1e-12)
        (tip,) = [m for m in a.markers if (m.ns, m.id) == ('tool', 1)]
        p = tip.pose.position
        np.testing.assert_array_equal([p.x, p.y, p.z], pos[k] / 1000.0)
        (plate,) = [m for m in a.markers if m.ns == 'platform_plate']
        assert len(plate.points) == 7 and plate.points[0] == plate.points[-1]


def test_a_frame_costs_well_under_the_period_it_stands_for(visualizer_run):
    viz, got, _, _ = visualizer_run
    per_frame_s = viz.publish_s / viz.published
    # 50 Hz of sim time: a frame stands for 20 ms; measured 0.2-0.5 ms (rclpy's own conversion of the
    # message, which MarkerWriter's patched bytes replace, took ~2 ms alone)
    assert per_frame_s < 0.005
    print(f'visualizer: {1e3 * per_frame_s:.3f} ms per MarkerArray (scene, bytes, publish)')


ROSBAGS = get_typestore(Stores.ROS2_KILTED)


@settings(max_examples=20, deadline=None)
# the last stamp a builtin_interfaces/Time holds (int32 seconds), less the 4 frames added below
@given(seed=st.integers(0, 2**32 - 1), stamp_ns=st.integers(0, (2**31 - 1) * 10**9 + 999_999_999 - 4))
def test_the_patched_bytes_are_the_message_rclpy_serializes(seed, stamp_ns):
    nominal, true = true_machine('compact', seed % 1000, 0.01, 0.01)
    builder = MarkerBuilder(true, 'm1/base')
    rng = np.random.default_rng(seed)
    pos = np.array([0.0, 0.0, 650.0]) + rng.uniform(-100, 100, (5, 3))
    q = Rotation.from_rotvec(rng.normal(size=(5, 3)) * 0.1).as_quat()
    scene = vis.scene(true, pos, q, centre_mm=vis.plate_centre_mm(nominal))
    writer = MarkerWriter(builder, scene)
    for j in range(5):
        ours = deserialize_message(writer.write(stamp_ns + j, scene, j), MarkerArray)
        theirs = deserialize_message(serialize_message(builder.build(stamp_ns + j, scene, j)), MarkerArray)
        assert ours == theirs  # padding aside (rmw leaves it unset), the same message
        # exactly the message's length: rosbags (a bag's other readers) refuses a longer buffer
        strict = ROSBAGS.deserialize_cdr(writer.write(stamp_ns + j, scene, j), 'visualization_msgs/msg/MarkerArray')
        assert len(strict.markers) == len(ours.markers)
        assert conversions.time_ns(ours.markers[-1].header.stamp) == stamp_ns + j


def test_the_decimation_continues_across_batches_and_the_cost_is_per_frame(ros_context):
    viz = Visualizer(context=ros_context, parameter_overrides=[Parameter('rate_hz', value=100.0)])
    try:
        pos, q = poses(100)
        stamps = T0_NS + np.arange(100) * T_S_NS
        values = np.column_stack([pos, q])
        t0 = time.perf_counter()
        drawn = viz.draw(stamps[:37], values[:37]) + viz.draw(stamps[37:], values[37:])
        assert drawn == 10 and viz.published == 10  # ticks 0, 10, ..., 90
        assert time.perf_counter() - t0 >= viz.publish_s > 0
    finally:
        viz.destroy_node()


@pytest.mark.parametrize(
    'args,message',
    [
        (['-p', 'rate_hz:=0.0'], 'visualizer: rate_hz'),
        (['-p', 'errors.oa_max_m:=0.005'], 'visualizer: errors.oa_max_m'),
        (['-p', 'machine:=no-such-machine'], 'no-such-machine'),
    ],
)
def test_a_bad_parameter_is_one_line_and_exit_2(args, message, tmp_path):
    pytest.importorskip('ament_index_python')
    from pathlib import Path

    exe = (
        Path(__file__).resolve().parents[2] / 'ros2_ws' / 'install' / 'hexa_plant' / 'lib' / 'hexa_plant' / 'visualizer'
    )
    if not exe.exists():
        pytest.skip('ros2_ws not built: run `make build`')
    proc = subprocess.run(
        [str(exe), '--ros-args', *args], env=run_environment(), capture_output=True, text=True, timeout=60
    )
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert proc.returncode == 2, proc.stderr
    assert len(lines) == 1 and message in lines[0], lines
