"""hexa_eval.nodes.recorder_node: the bag closes only once every required topic is in it; it holds
each topic's offered QoS (metadata.yaml) and logs in sim time in lock-step, reception time in realtime."""

import json
import time

import rclpy
import yaml
from geometry_msgs.msg import PoseStamped
from rclpy.parameter import Parameter
from std_msgs.msg import String

from hexa_eval.bag import message_counts, read_messages
from hexa_eval.nodes.recorder_node import Recorder
from hexa_ros import qos, runtime, topics

INFINITE = {'sec': 9223372036, 'nsec': 854775807}
# the full names a node in hexa run's default namespace publishes the (relative) contract topics under
TOOL_POSE, STATUS, SUMMARY = (
    topics.full_name(topics.DEFAULT_NAMESPACE, t) for t in (topics.TOOL_POSE, topics.STATUS, topics.SUMMARY)
)


def offered(bag, topic):
    """The offered_qos_profiles metadata.yaml holds for topic."""
    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    (entry,) = [t for t in meta['topics_with_message_count'] if t['topic_metadata']['name'] == topic]
    return entry['topic_metadata']['offered_qos_profiles']


def profile(history, depth, durability):
    return {
        'history': history,
        'depth': depth,
        'reliability': 'reliable',
        'durability': durability,
        'deadline': INFINITE,
        'lifespan': INFINITE,
        'liveliness': 'automatic',
        'liveliness_lease_duration': INFINITE,
        'avoid_ros_namespace_conventions': False,
    }


def test_the_bag_waits_for_a_required_topic_published_late(ros_context, tmp_path):
    """Relative names (the summary, prefix '') are the recorder's namespace's; absolute ones stay."""
    bag = tmp_path / 'bag'
    recorder = Recorder(
        context=ros_context,
        namespace='m3',
        parameter_overrides=[
            Parameter('bag_dir', value=str(bag)),
            Parameter('prefixes', value=['', '/late']),
            Parameter('required', value=[topics.SUMMARY, '/late/stream']),
        ],
    )
    other = rclpy.create_node('late_publisher', context=ros_context, namespace='m3')
    stranger = rclpy.create_node('other_machine', context=ros_context, namespace='m4')
    executor = runtime.make_executor(ros_context, 'events')
    executor.add_node(recorder)
    executor.add_node(other)
    try:
        summary = other.create_publisher(String, topics.SUMMARY, qos.STATUS)
        summary.publish(String(data=json.dumps({'summary': {}})))
        foreign = stranger.create_publisher(String, topics.SUMMARY, qos.STATUS)  # /m4/summary: not recorded
        foreign.publish(String(data=json.dumps({'summary': {'other': 1}})))
        # summary in, quiet for five scans: still open
        assert not runtime.spin_until(executor, lambda: recorder.closed, timeout_s=1.5)
        assert not recorder.closed and recorder.required == {'/m3/summary', '/late/stream'}
        assert recorder.prefixes == ('/m3/', '/late')
        late = other.create_publisher(String, '/late/stream', qos.CONTROL)
        for k in range(5):  # published before the recorder subscribes
            late.publish(String(data=f'late {k}'))
        assert runtime.spin_until(executor, lambda: recorder.closed, timeout_s=10)
        counts = message_counts(bag)
        assert counts['/late/stream'] == 5 and counts['/m3/summary'] == 1 and '/m4/summary' not in counts
        assert [m.data for _, _, m in read_messages(bag, {'/late/stream'})] == [f'late {k}' for k in range(5)]
        # the summary is a contract stream (STATUS: depth 16); /late/stream is not: its history and
        # depth stay unknown, as rosbag2 writes what discovery does not carry
        assert offered(bag, '/m3/summary') == [profile('keep_last', qos.STATUS_DEPTH, 'transient_local')]
        assert offered(bag, '/late/stream') == [profile('unknown', 0, 'transient_local')]
        # lock-step (the default) and no stamp seen: the strings are logged at sim time 0
        assert {t for _, t, _ in read_messages(bag)} == {0}
    finally:
        executor.shutdown()
        other.destroy_node()
        stranger.destroy_node()
        recorder.destroy_node()


def test_log_times_are_the_stamps_in_lockstep_and_reception_times_in_realtime(ros_context, tmp_path):
    stamps_ns = [1_000_000_000, 1_001_000_000, 1_002_000_000]
    recorders = {
        mode: Recorder(
            context=ros_context,
            namespace=topics.DEFAULT_NAMESPACE,  # two recorders, one graph (its namespace: its summary)
            cli_args=['--ros-args', '-r', f'__node:=recorder_{mode}'],
            parameter_overrides=[
                Parameter('bag_dir', value=str(tmp_path / mode)),
                Parameter('prefixes', value=['/hexa/']),
                Parameter('required', value=[SUMMARY, TOOL_POSE, STATUS]),  # absolute: the /hexa graph's
                Parameter('mode', value=mode),
            ],
        )
        for mode in ('lockstep', 'realtime')
    }
    other = rclpy.create_node('stamped_publisher', context=ros_context, namespace=topics.DEFAULT_NAMESPACE)
    executor = runtime.make_executor(ros_context, 'events')
    for node in (*recorders.values(), other):
        executor.add_node(node)
    try:
        wall0 = time.time_ns()
        poses = other.create_publisher(PoseStamped, topics.TOOL_POSE, qos.CONTROL)
        for ns in stamps_ns:
            msg = PoseStamped()
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(ns, 10**9)
            poses.publish(msg)

        def written(topic, n):
            return lambda: all(r.writer.counts[topic] == n for r in recorders.values())

        assert runtime.spin_until(executor, written(TOOL_POSE, 3), timeout_s=10)
        # then the strings: received after every pose, so after the latest stamp
        other.create_publisher(String, topics.STATUS, qos.STATUS).publish(String(data='{"state": "done"}'))
        assert runtime.spin_until(executor, written(STATUS, 1), timeout_s=10)
        other.create_publisher(String, topics.SUMMARY, qos.STATUS).publish(String(data='{}'))
        assert runtime.spin_until(executor, lambda: all(r.closed for r in recorders.values()), timeout_s=10)
        wall1 = time.time_ns()
    finally:
        executor.shutdown()
        other.destroy_node()
        for r in recorders.values():
            r.destroy_node()
    lock = list(read_messages(tmp_path / 'lockstep'))
    assert [t for topic, t, _ in lock if topic == TOOL_POSE] == stamps_ns
    assert [t for topic, t, _ in lock if topic != TOOL_POSE] == [stamps_ns[-1]] * 2  # status, summary
    meta = yaml.safe_load((tmp_path / 'lockstep' / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert meta['starting_time']['nanoseconds_since_epoch'] == stamps_ns[0]
    assert meta['duration']['nanoseconds'] == stamps_ns[-1] - stamps_ns[0]
    real = list(read_messages(tmp_path / 'realtime'))
    assert len(real) == 5 and all(wall0 <= t <= wall1 for _, t, _ in real)
    assert [topic for topic, _, _ in real] == [TOOL_POSE] * 3 + [STATUS, SUMMARY]
    for mode in recorders:
        assert offered(tmp_path / mode, TOOL_POSE) == [profile('keep_last', qos.CONTROL_DEPTH, 'transient_local')]
