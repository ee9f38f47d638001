"""hexa_eval.nodes.recorder_node: the bag closes only once every required topic is in it."""

import json

import rclpy
from rclpy.parameter import Parameter
from std_msgs.msg import String

from hexa_eval.bag import message_counts, read_messages
from hexa_eval.nodes.recorder_node import Recorder
from hexa_ros import qos, runtime, topics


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
    finally:
        executor.shutdown()
        other.destroy_node()
        stranger.destroy_node()
        recorder.destroy_node()
