"""hexa_eval.nodes.recording: the offered QoS the recorder writes (rosbag2's format, history and depth
from the contract), the log-time rules (sim time: stamps, /clock, the latest stamp for the rest;
realtime: reception), and a bag whose messages arrive out of order on a topic: read back by rosbags'
AnyReader and by the mcap library's ROS 2 decoder, every topic in log-time order, nothing lost."""

from types import SimpleNamespace

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from rosbags.interfaces import QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime

from hexa_eval.bag import BagWriter, typestore
from hexa_eval.nodes.recording import Timeline, bag_qos, contract_qos_names, is_stamped, offered_qos
from hexa_ros import topics

INFINITE = QosTime(9223372036, 854775807)  # RMW_DURATION_INFINITE, as rosbag2 writes it
STORE = typestore()


def endpoint(profile, **changes):
    """What rclpy's endpoint info reports for a publisher with ``profile``: discovery carries no
    history or depth (unknown, 0), the defaults resolved (infinite times, automatic liveliness)."""
    from rclpy.duration import Infinite
    from rclpy.qos import HistoryPolicy, LivelinessPolicy

    deadline = profile.deadline if profile.deadline.nanoseconds else Infinite
    fields = dict(
        history=HistoryPolicy.UNKNOWN,
        depth=0,
        reliability=profile.reliability,
        durability=profile.durability,
        deadline=deadline,
        lifespan=Infinite,
        liveliness=LivelinessPolicy.AUTOMATIC,
        liveliness_lease_duration=Infinite,
        avoid_ros_namespace_conventions=False,
    )
    fields.update(changes)
    return SimpleNamespace(**fields)


def test_a_table_publisher_is_recorded_transient_local_reliable_depth_one():
    from hexa_ros import qos

    got = bag_qos(endpoint(qos.TABLE), qos.TABLE)
    assert got.history == QosHistory.KEEP_LAST and got.depth == 1
    assert got.reliability == QosReliability.RELIABLE and got.durability == QosDurability.TRANSIENT_LOCAL
    assert got.deadline == got.lifespan == got.liveliness_lease_duration == INFINITE
    assert got.liveliness == QosLiveliness.AUTOMATIC and got.avoid_ros_namespace_conventions is False


def test_a_realtime_control_writer_keeps_its_deadline_and_the_contract_depth():
    from rclpy.qos import DurabilityPolicy, QoSProfile

    from hexa_ros import qos

    writer = qos.control('realtime', 0.020, writer=True)
    got = bag_qos(endpoint(writer), qos.CONTROL)
    assert got.deadline == QosTime(0, 30_000_000)  # one period of 20 ms + half a period
    assert (got.history, got.depth) == (QosHistory.KEEP_LAST, qos.CONTROL_DEPTH)
    assert bag_qos(endpoint(qos.DIAGNOSTICS), qos.DIAGNOSTICS).durability == QosDurability.TRANSIENT_LOCAL
    volatile = QoSProfile(depth=5, durability=DurabilityPolicy.VOLATILE)  # the endpoint's, whatever it is
    assert bag_qos(endpoint(volatile), volatile).durability == QosDurability.VOLATILE


def test_a_topic_outside_the_contract_keeps_history_unknown_as_rosbag2_writes_it():
    from hexa_ros import qos

    got, second = offered_qos([endpoint(qos.STATUS), endpoint(qos.STATUS, depth=7)])
    assert (got.history, got.depth) == (QosHistory.UNKNOWN, 0) and second.depth == 7
    # an endpoint that does tell its history keeps it
    from rclpy.qos import HistoryPolicy

    told = bag_qos(endpoint(qos.STATUS, history=HistoryPolicy.KEEP_ALL, depth=0), qos.TABLE)
    assert (told.history, told.depth) == (QosHistory.KEEP_ALL, 0)


def test_metadata_yaml_holds_the_profiles_in_rosbag2s_v9_format(tmp_path):
    from hexa_ros import qos

    writer = BagWriter(tmp_path / 'bag')
    writer.add_topic('/hexa/task', 'std_msgs/msg/String', offered_qos([endpoint(qos.TABLE)], qos.TABLE))
    writer.close()
    meta = yaml.safe_load((tmp_path / 'bag' / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    (topic,) = meta['topics_with_message_count']
    infinite = {'sec': 9223372036, 'nsec': 854775807}
    assert topic['topic_metadata']['offered_qos_profiles'] == [
        {
            'history': 'keep_last',
            'depth': 1,
            'reliability': 'reliable',
            'durability': 'transient_local',
            'deadline': infinite,
            'lifespan': infinite,
            'liveliness': 'automatic',
            'liveliness_lease_duration': infinite,
            'avoid_ros_namespace_conventions': False,
        }
    ]


def test_the_contract_names_every_recorded_stream_with_its_profile():
    names = contract_qos_names(lambda name: topics.full_name(topics.DEFAULT_NAMESPACE, name))
    assert names['/hexa/task'] == names['/hexa/setpoints'] == names['/hexa/config'] == 'TABLE'
    assert names['/hexa/axis_1/setpoint'] == names['/hexa/axis_6/command'] == names['/hexa/tool_pose'] == 'CONTROL'
    assert (
        names['/clock'] == 'CLOCK' and names['/hexa/status'] == 'STATUS' and names['/hexa/diagnostics'] == 'DIAGNOSTICS'
    )
    # the recorder resolves the contract's names as it sees them (namespace, remapping)
    moved = contract_qos_names(lambda name: topics.full_name('m2', name) if name != topics.CLOCK else '/m2/clock')
    assert moved['/m2/task'] == 'TABLE' and moved['/m2/clock'] == 'CLOCK' and '/hexa/task' not in moved


def test_stamped_types_are_those_that_start_with_a_header_or_a_time():
    stamped = ['sensor_msgs/msg/JointState', 'geometry_msgs/msg/PoseStamped', 'nav_msgs/msg/Path']
    stamped += ['trajectory_msgs/msg/JointTrajectory', 'rosgraph_msgs/msg/Clock', 'diagnostic_msgs/msg/DiagnosticArray']
    assert all(is_stamped(STORE, t) for t in stamped)
    assert not any(is_stamped(STORE, t) for t in ('std_msgs/msg/String', 'visualization_msgs/msg/MarkerArray'))
    assert not is_stamped(STORE, 'no_pkg/msg/Nothing')


def stamped_bytes(msgtype: str, ns: int) -> bytes:
    """A serialized message of msgtype stamped ns, by rosbags (not hexa_ros.wire, which reads it)."""
    Time = STORE.types['builtin_interfaces/msg/Time']
    t = Time(sec=ns // 10**9, nanosec=ns % 10**9)
    if msgtype == 'rosgraph_msgs/msg/Clock':
        msg = STORE.types[msgtype](clock=t)
    else:
        Header = STORE.types['std_msgs/msg/Header']
        msg = STORE.types['geometry_msgs/msg/PoseStamped'](
            header=Header(stamp=t, frame_id='base'),
            pose=STORE.types['geometry_msgs/msg/Pose'](
                position=STORE.types['geometry_msgs/msg/Point'](x=0.0, y=0.0, z=0.0),
                orientation=STORE.types['geometry_msgs/msg/Quaternion'](x=0.0, y=0.0, z=0.0, w=1.0),
            ),
        )
    return bytes(STORE.serialize_cdr(msg, msgtype))


def string_bytes(text: str) -> bytes:
    return bytes(STORE.serialize_cdr(STORE.types['std_msgs/msg/String'](data=text), 'std_msgs/msg/String'))


def test_sim_time_logs_stamps_and_the_latest_stamp_for_messages_without_one():
    line = Timeline(sim_time=True)
    line.add_topic('/clock', True)
    line.add_topic('/hexa/tool_pose', True)
    line.add_topic('/hexa/status', False)
    received = 1_797_000_000_000_000_000  # a wall time: never a lock-step log time
    assert line.log_time('/hexa/status', string_bytes('{}'), received) == 0  # before any stamp
    assert line.log_time('/clock', stamped_bytes('rosgraph_msgs/msg/Clock', 1_003_000_000), received) == 1_003_000_000
    pose = stamped_bytes('geometry_msgs/msg/PoseStamped', 1_001_000_000)
    assert line.log_time('/hexa/tool_pose', pose, received) == 1_001_000_000  # its own stamp, not the clock's
    assert line.log_time('/hexa/status', string_bytes('{}'), received) == 1_003_000_000  # the latest stamp
    assert line.log_time('/hexa/tool_pose', b'\x00\x01\x00', received) == 1_003_000_000  # a stamp that does not decode
    assert line.unreadable_stamps == 1
    realtime = Timeline(sim_time=False)
    realtime.add_topic('/hexa/tool_pose', True)
    assert realtime.log_time('/hexa/tool_pose', pose, received) == received


def test_a_message_that_would_go_back_on_its_topic_is_held_until_close():
    line = Timeline(sim_time=True)
    assert line.admit('/a', 5, b'5') and line.admit('/b', 1, b'1') and line.admit('/a', 5, b'5 again')
    assert not line.admit('/a', 3, b'3') and not line.admit('/a', 2, b'2') and line.admit('/a', 6, b'6')
    assert line.held == 2
    assert line.release() == [('/a', 2, b'2'), ('/a', 3, b'3')] and line.held == 0 and line.release() == []


ARRIVALS = st.lists(
    st.tuples(st.sampled_from(['/hexa/tool_pose', '/clock', '/hexa/status']), st.integers(0, 50)),
    min_size=1,
    max_size=40,
)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(arrivals=ARRIVALS)
def test_out_of_order_arrivals_read_back_in_log_time_order_by_rosbags_and_mcap(tmp_path_factory, arrivals):
    """What the recorder does with each sample (log time, admit or hold, release at close), into a
    real bag; both independent readers see every message, each topic's log times non-decreasing,
    each stamped message at its stamp, every JSON string at the latest stamp received before it."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    from rosbags.highlevel import AnyReader

    types = {'/hexa/tool_pose': 'geometry_msgs/msg/PoseStamped', '/clock': 'rosgraph_msgs/msg/Clock'}
    types['/hexa/status'] = 'std_msgs/msg/String'
    bag = tmp_path_factory.mktemp('order') / 'bag'
    writer = BagWriter(bag)
    line = Timeline(sim_time=True)
    for topic, msgtype in types.items():
        writer.add_topic(topic, msgtype)
        line.add_topic(topic, is_stamped(STORE, msgtype))
    expected, latest = [], 0
    for i, (topic, ms) in enumerate(arrivals):
        ns = 1_000_000_000 + ms * 1_000_000
        data = string_bytes(str(i)) if topic == '/hexa/status' else stamped_bytes(types[topic], ns)
        if topic != '/hexa/status':
            latest = max(latest, ns)
        expected.append((topic, latest if topic == '/hexa/status' else ns))
        log_ns = line.log_time(topic, data, received_ns=i)
        if line.admit(topic, log_ns, data):
            writer.write(topic, log_ns, data)
    for topic, log_ns, data in line.release():
        writer.write(topic, log_ns, data)
    writer.close()

    def by_topic(pairs):
        out = {}
        for topic, t in pairs:
            out.setdefault(topic, []).append(t)
        return out

    want = {topic: sorted(ts) for topic, ts in by_topic(expected).items()}
    with AnyReader([bag], default_typestore=STORE) as reader:
        got = []
        for conn, t, raw in reader.messages():
            msg = reader.deserialize(raw, conn.msgtype)
            stamp = msg.clock if conn.topic == '/clock' else getattr(msg, 'header', None)
            stamp = getattr(stamp, 'stamp', stamp)
            if stamp is not None:
                assert t == stamp.sec * 10**9 + stamp.nanosec
            got.append((conn.topic, t))
    assert by_topic(got) == want
    assert [t for _, t in got] == sorted(t for _, t in got)
    with open(next(bag.glob('*.mcap')), 'rb') as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        decoded = [(c.topic, m.log_time) for _, c, m, _ in reader.iter_decoded_messages()]
        in_file = [(c.topic, m.log_time) for _, c, m in reader.iter_messages(log_time_order=False)]
    assert by_topic(decoded) == want
    # in the file: what kept its topic's order as it came, then the held ones, sorted
    last, kept, held = {}, [], []
    for topic, t in expected:
        (kept if t >= last.get(topic, 0) else held).append((topic, t))
        last[topic] = max(last.get(topic, 0), t)
    assert in_file == kept + sorted(held, key=lambda m: m[1])


@pytest.mark.parametrize('sim_time', [True, False])
def test_timestamps_never_go_below_zero(sim_time):
    line = Timeline(sim_time=sim_time)
    line.add_topic('/clock', True)
    # a clock at -1 s (sec -1): an MCAP log time is unsigned
    Time = STORE.types['builtin_interfaces/msg/Time']
    raw = bytes(
        STORE.serialize_cdr(
            STORE.types['rosgraph_msgs/msg/Clock'](clock=Time(sec=-1, nanosec=0)), 'rosgraph_msgs/msg/Clock'
        )
    )
    assert line.log_time('/clock', raw, 7) == (0 if sim_time else 7)
