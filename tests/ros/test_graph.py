"""The node graph end to end on a 20 mm line (130 ticks): multi-process and composed lock-step
runs agree bit for bit with each other, with a repeat and with `hexa sim`; `hexa analyze` on
the bag gives exactly the evaluator's numbers; the bag holds every tick of every stream; a
killed node ends the run naming it and leaves nothing behind; Ctrl-C to `hexa run` ends
everything cleanly with a valid bag; realtime mode counts missed cycles; a servo written
from docs/topics.md alone gives the same run."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from hexa_eval.bag import analyze_bag, message_counts, read_messages, read_raw
from hexa_eval.exceptions import GraphError
from hexa_eval.graph.launcher import run_graph
from hexa_eval.graph.plan import executable_path, node_plan
from hexa_ros import wire

SHORT_LINE = str(Path(__file__).with_name('short_line.yaml'))
TICK_ARRAYS = (
    't_s',
    'setpoint_mm',
    'command_mm',
    'command_mm_s',
    'measured_mm',
    'sampled_mm',
    'position_mm',
    'quaternion',
)
EXECUTABLES = [
    ('hexa_cam', 'cam'),
    ('hexa_cnc', 'path_follower'),
    ('hexa_cnc', 'servo'),
    ('hexa_plant', 'plant'),
    ('hexa_eval', 'evaluator'),
    ('hexa_eval', 'recorder'),
]


def live_pids(pids):
    """Those of pids still running (a zombie counts as gone only once reaped: ours are)."""
    out = []
    for pid in pids:
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            continue
        try:
            with open(f'/proc/{pid}/stat') as f:
                if f.read().rsplit(')', 1)[1].split()[0] == 'Z':
                    continue
        except OSError:
            continue
        out.append(pid)
    return out


def children_of(pid):
    """PIDs whose parent is pid (from /proc)."""
    out = []
    for entry in os.listdir('/proc'):
        if entry.isdigit():
            try:
                with open(f'/proc/{entry}/stat') as f:
                    if int(f.read().rsplit(')', 1)[1].split()[1]) == pid:
                        out.append(int(entry))
            except (OSError, ValueError, IndexError):
                pass
    return out


def assert_same_ticks(a, b):
    for name in TICK_ARRAYS:
        np.testing.assert_array_equal(getattr(a.ticks, name), getattr(b.ticks, name), err_msg=name)


def stamps(bag, topic):
    return [wire.read_stamp(data) for _, _, data in read_raw(bag, {topic})]


@pytest.fixture(scope='module')
def short():
    from hexa_eval.runner import SimConfig

    return SimConfig(task=SHORT_LINE)


@pytest.fixture(scope='module')
def sim(short):
    from hexa_eval.runner import simulate

    return simulate(short)


@pytest.fixture(scope='module')
def process_run(tmp_path_factory, short):
    bag = tmp_path_factory.mktemp('proc') / 'bag'
    pids, policies = {}, {}

    def progress(done, total):  # while ticking: every node process has set its policy
        if done > 0 and not policies:
            policies.update({name: os.sched_getscheduler(pid) for name, pid in pids.items()})

    result = run_graph(short, bag_dir=bag, on_started=pids.update, progress=progress)
    return result, bag, pids, policies


@pytest.fixture(scope='module')
def composed_run(tmp_path_factory, short):
    bag = tmp_path_factory.mktemp('composed') / 'bag'
    return run_graph(short, composed=True, bag_dir=bag), bag


def test_ament_index_resolves_every_executable():
    for pkg, exe in EXECUTABLES:
        path = executable_path(pkg, exe)
        assert path.parts[-3:] == ('lib', pkg, exe) and os.access(path, os.X_OK)
    with pytest.raises(GraphError, match='not in the ament index'):
        executable_path('hexa_no_such_package', 'x')


def test_lockstep_node_processes_run_sched_batch(process_run):
    *_, pids, policies = process_run
    assert set(policies) == set(pids) and len(pids) == 12  # 10 nodes + the recorder + the visualizer
    assert set(policies.values()) == {os.SCHED_BATCH}
    assert os.sched_getscheduler(0) == os.SCHED_OTHER  # the launcher keeps its own


def test_process_graph_bag_has_every_tick_and_analyze_matches(process_run):
    result, bag, pids, _ = process_run
    n = result.summary.n_ticks
    assert n == len(result.ticks.t_s) == 130
    counts = message_counts(bag)
    assert counts['/hexa/tool_pose'] == n and counts['/hexa/true_joint_states'] == n
    assert counts['/hexa/joint_states'] == n + 1  # + the start lengths (tick -1)
    n_blocks = n // 10
    for i in range(1, 7):
        assert counts[f'/hexa/axis_{i}/command'] == n + 1  # + the end marker
        assert counts[f'/hexa/axis_{i}/setpoint'] == n_blocks + 1
    for topic in ('/hexa/setpoints', '/hexa/task', '/hexa/nominal_path', '/hexa/config', '/hexa/summary'):
        assert counts[topic] == 1, topic
    # the visualizer's frames at 25 Hz of sim time (ticks 0, 40, 80, 120), the frames of every pose
    assert counts['/hexa/markers'] == 4 and counts['/tf'] == n and counts['/tf_static'] == 1
    poses = stamps(bag, '/hexa/tool_pose')
    assert sorted(poses) == poses and len(set(np.diff(poses))) == 1 and np.diff(poses)[0] == 1_000_000
    for topic in ('/hexa/true_joint_states', '/hexa/joint_states', '/hexa/axis_3/command'):
        assert set(poses) <= set(stamps(bag, topic)), topic  # every tick on every stream
    clocks = set(stamps(bag, '/hexa/clock'))  # /clock, remapped into the run's namespace
    assert set(poses) <= clocks and len(clocks) == n + 1  # /clock: ticks 0..n, one T_s apart
    again = analyze_bag(bag)
    assert again.summary.to_dict() == result.summary.to_dict()  # hexa analyze == evaluator, exactly
    assert_same_ticks(again, result)
    assert live_pids(pids.values()) == []


def test_the_machine_drawn_in_the_bag_has_the_plants_true_leg_lengths(process_run):
    from hexa_eval.machine_view import decode_frame, read_frames

    _, bag, _, _ = process_run
    true = {}
    for _, _, data in read_raw(bag, {'/hexa/true_joint_states'}):
        stamp, _, position, _, _ = wire.read_joint_state_values(data)
        true[stamp] = np.array(position)
    frames = read_frames(bag)
    assert [frames.tick_of(s) for s in frames.stamps] == [0, 40, 80, 120]
    for stamp in frames.stamps:
        frame = decode_frame(frames.markers[int(stamp)])
        assert frame.frame_id == 'base'
        lengths_m = np.linalg.norm(frame.legs_m[:, 1] - frame.legs_m[:, 0], axis=1)
        # the pose is the FKP of these lengths (one Newton step a tick): nanometres apart, in metres
        assert np.max(np.abs(lengths_m - true[int(stamp)] / 1000.0)) < 1e-8
    from hexa_plant.visualization import frame_prefix_of

    tf = [m.transforms[0] for _, _, m in read_messages(bag, {'/tf'})]
    parent = tf[0].header.frame_id  # the tool pose's frame, its prefix on the children
    assert {(t.header.frame_id, t.child_frame_id) for t in tf} == {(parent, frame_prefix_of(parent) + 'platform')}
    assert [t.header.stamp.sec * 10**9 + t.header.stamp.nanosec for t in tf] == stamps(bag, '/hexa/tool_pose')


def test_without_the_visualizer_the_run_is_the_same_and_the_bag_has_no_markers(composed_run, short, tmp_path):
    bag = tmp_path / 'bag'
    plain = run_graph(short, composed=True, bag_dir=bag, viz=False)
    assert plain.summary.to_dict() == composed_run[0].summary.to_dict()  # an observer: nothing changes
    counts = message_counts(bag)
    assert '/hexa/markers' not in counts and counts['/tf'] == plain.summary.n_ticks  # /tf: from the poses
    assert 'visualizer' not in {s.name for s in node_plan(short, mode='lockstep', bag_dir=bag, viz=False)}


def test_multi_process_composed_and_hexa_sim_are_bit_identical(process_run, composed_run, sim):
    for graph in (process_run[0], composed_run[0]):
        assert graph.summary.to_dict() == sim.summary.to_dict()
        assert_same_ticks(graph, sim)
        as_json, offline = graph.to_dict(), sim.to_dict()
        assert {k: as_json[k] for k in offline if k != 'wall_s'} == {k: v for k, v in offline.items() if k != 'wall_s'}
        assert as_json['mode'] == 'lockstep' and as_json['missed_cycles'] == 0
    assert sim.summary.eps_max_um > 1.0  # errors on: a comparison of real numbers


def test_two_lockstep_runs_with_one_seed_are_bit_identical_and_seeds_differ(composed_run, short):
    again = run_graph(short, composed=True)  # no bag: the evaluator's numbers alone
    assert again.summary.to_dict() == composed_run[0].summary.to_dict()
    assert again.to_dict()['following_error_max_um'] == composed_run[0].to_dict()['following_error_max_um']
    other = run_graph(short.replace(seed=1), composed=True)
    assert other.summary.eps_max_um != again.summary.eps_max_um


def test_killed_servo_ends_the_run_naming_it_and_the_bag_holds_what_came_before(tmp_path, short):
    from hexa_eval.runner import prepare

    slow = short.replace(feed_m_min=3.0)  # 410 ticks: still running when killed
    pids, killed_at = {}, []

    def progress(done, total):
        # a few blocks in (the plant reports its tick every 0.25 s: the first report may come
        # before the first block's poses), and well before the end
        if 30 <= done < total and not killed_at and pids:
            os.kill(pids['servo_3'], signal.SIGKILL)
            killed_at.append(time.monotonic())

    with pytest.raises(GraphError, match=r'^servo_3: exited with code -9') as err:
        run_graph(slow, bag_dir=tmp_path / 'bag', on_started=pids.update, progress=progress)
    assert killed_at, 'the run finished before the kill'
    assert time.monotonic() - killed_at[0] < 8.0, err.value
    assert live_pids(pids.values()) == []
    counts = message_counts(tmp_path / 'bag')  # the bag opens
    for topic in ('/hexa/tool_pose', '/hexa/joint_states'):
        got = stamps(tmp_path / 'bag', topic)
        assert len(got) == counts[topic] >= 2
        assert np.all(np.diff(got) == 1_000_000), topic  # everything up to the kill, no gap
    assert counts['/hexa/tool_pose'] < prepare(slow).n_ticks


def test_a_hung_callback_in_the_composed_graph_ends_the_run_naming_its_node(tmp_path, short, monkeypatch):
    # Composed, every node shares one executor thread: a callback that never returns stops the
    # plant's own stall watch too. The launcher's thread watch must end the run anyway.
    from hexa_cnc import servo_node
    from hexa_eval.graph import composed

    monkeypatch.setattr(composed, 'CALLBACK_HANG_S', 2.0)
    act = servo_node.Servo._act

    def hanging_act(self, k):
        if self.axis == 4 and k == 60:
            time.sleep(3600)  # a servo that never answers tick 60
        act(self, k)

    monkeypatch.setattr(servo_node.Servo, '_act', hanging_act)
    t0 = time.monotonic()
    with pytest.raises(GraphError, match=r'^servo_4: a callback has not returned for \d+ s'):
        run_graph(short, composed=True, bag_dir=tmp_path / 'bag')
    assert time.monotonic() - t0 < 30.0
    got = stamps(tmp_path / 'bag', '/hexa/tool_pose')  # the bag opens, ticks before the hang
    assert 0 < len(got) <= 60 and np.all(np.diff(got) == 1_000_000)


def test_ctrl_c_to_hexa_run_stops_every_node_and_leaves_a_valid_bag(tmp_path):
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from std_msgs.msg import String

    from hexa_ros import qos, topics
    from hexa_ros.env import apply_loopback_defaults, fresh_domain_id, run_environment

    apply_loopback_defaults()
    domain = fresh_domain_id()
    env = run_environment(domain_id=domain)
    bag = tmp_path / 'bag'
    proc = subprocess.Popen(
        [sys.executable, '-m', 'hexa_eval.cli', 'run', SHORT_LINE, '--feed', '3', '--bag', str(bag)],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain)
    node = rclpy.create_node('ctrl_c_probe', context=ctx, namespace=topics.DEFAULT_NAMESPACE)  # hexa run's
    executor = SingleThreadedExecutor(context=ctx)
    executor.add_node(node)
    seen = {}
    node.create_subscription(String, topics.STATUS, lambda m: seen.update(json.loads(m.data)), qos.STATUS)
    nodes = []
    try:
        t_end = time.monotonic() + 90
        while not (seen.get('state') == 'running' and seen.get('tick', 0) > 20) and time.monotonic() < t_end:
            executor.spin_once(timeout_sec=0.1)
            assert proc.poll() is None, proc.communicate()
        assert seen.get('state') == 'running', seen
        nodes = children_of(proc.pid)
        assert len(nodes) == 12  # cam .. recorder and the visualizer, each a process
        proc.send_signal(signal.SIGINT)  # what Ctrl-C does
        out, errs = proc.communicate(timeout=30)
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=ctx)
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    assert proc.returncode == 130 and 'hexa: interrupted' in errs, (proc.returncode, errs[-500:])
    assert live_pids(nodes + [proc.pid]) == []
    counts = message_counts(bag)  # closed: metadata written, readable
    poses = stamps(bag, '/hexa/tool_pose')
    assert len(poses) == counts['/hexa/tool_pose'] >= 20 and np.all(np.diff(poses) == 1_000_000)


@pytest.fixture(scope='module')
def realtime_run(tmp_path_factory, short):
    """A composed realtime run of the short line at T_p 40 ms, T_s 20 ms (62 ticks) with its bag,
    and the wall-clock interval (ns) it ran in."""
    slow = short.replace(feed_m_min=1.0, T_p_s=0.040, T_s_s=0.020)
    bag = tmp_path_factory.mktemp('realtime') / 'bag'
    wall0 = time.time_ns()
    result = run_graph(slow, mode='realtime', composed=True, bag_dir=bag)
    return result, bag, slow, (wall0, time.time_ns())


def test_realtime_mode_counts_missed_cycles(realtime_run):
    result, bag, slow, _ = realtime_run
    d = result.to_dict()
    n = result.ticks_planned
    from hexa_eval.runner import prepare

    assert d['mode'] == 'realtime' and n == prepare(slow).n_ticks > 50
    assert set(d['missed_by_servo']) == {f'servo_{i}' for i in range(1, 7)}
    assert d['missed_cycles'] == sum(d['missed_by_servo'].values())
    assert d['missed_cycle_share'] == d['missed_cycles'] / (6 * n)
    assert d['missed_cycle_share'] < 0.25  # 20 ms cycles: the graph keeps up
    assert d['n_ticks'] == len(result.ticks.t_s) == n - d['plant_skipped']
    t0 = int(json.loads(list(read_messages(bag, {'/hexa/status'}))[-1][2].data)['t0_ns'])
    assert abs(t0 - time.time_ns()) < 60e9  # realtime stamps are wall times
    again = analyze_bag(bag)
    assert again.summary.to_dict() == result.summary.to_dict()
    assert again.to_dict()['missed_cycles'] == d['missed_cycles']


INFINITE = {'sec': 9223372036, 'nsec': 854775807}  # RMW_DURATION_INFINITE, as rosbag2 writes it


def read_independently(bag):
    """A bag as two readers that share no code with hexa see it: per topic the (log time, decoded
    message) pairs of the mcap library's ROS 2 decoder and of rosbags' AnyReader (log-time order),
    the log times in file order, the counts of metadata.yaml and of the MCAP summary, and the offered
    QoS of metadata.yaml and of the MCAP channels."""
    import yaml
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    seen = {'meta': meta, 'mcap': {}, 'rosbags': {}, 'in_file': {}, 'summary_counts': {}, 'channel_qos': {}}
    seen['counts'] = {t['topic_metadata']['name']: t['message_count'] for t in meta['topics_with_message_count']}
    seen['qos'] = {
        t['topic_metadata']['name']: t['topic_metadata']['offered_qos_profiles']
        for t in meta['topics_with_message_count']
    }
    (mcap_file,) = bag.glob('*.mcap')
    with open(mcap_file, 'rb') as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        for cid, channel in summary.channels.items():
            seen['channel_qos'][channel.topic] = yaml.safe_load(channel.metadata['offered_qos_profiles']) or []
            seen['summary_counts'][channel.topic] = summary.statistics.channel_message_counts.get(cid, 0)
        for _, channel, message, decoded in reader.iter_decoded_messages(log_time_order=True):
            seen['mcap'].setdefault(channel.topic, []).append((message.log_time, decoded))
        for _, channel, message in reader.iter_messages(log_time_order=False):
            seen['in_file'].setdefault(channel.topic, []).append(message.log_time)
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_KILTED)) as reader:
        for conn, t, raw in reader.messages():
            seen['rosbags'].setdefault(conn.topic, []).append((t, reader.deserialize(raw, conn.msgtype)))
    return seen


def stamp_of(msg):
    """The header stamp (or /clock's time) of a decoded message in ns; None without one."""
    stamp = getattr(getattr(msg, 'header', None), 'stamp', None) or getattr(msg, 'clock', None)
    return None if stamp is None else stamp.sec * 1_000_000_000 + stamp.nanosec


def contract_qos(topic, mode, config):
    """The profile the contract gives the publishers of topic in mode, as rosbag2 writes it (the
    middleware's defaults resolved: zero durations are infinite, liveliness automatic); None for a
    topic the contract does not list."""
    from hexa_ros import qos
    from hexa_ros import topics as names
    from hexa_ros.contract import STREAMS, axis_topic

    def in_bag(name):  # hexa run's full names: relative topics in /hexa, /clock remapped there
        return names.clock_topic(names.DEFAULT_NAMESPACE) if name == names.CLOCK else names.full_name('hexa', name)

    rows = [s for s in STREAMS if topic in {in_bag(axis_topic(s, i)) for i in names.AXES}]
    if not rows:
        return None
    (row,) = rows
    profile = getattr(qos, row.qos)
    if row.qos == 'CONTROL' and mode == 'realtime':
        profile = qos.control(mode, config.T_p_s if row.rate == 'per T_p' else config.T_s_s, writer=True)

    def duration(d):
        ns = d.nanoseconds
        return INFINITE if ns == 0 else {'sec': ns // 1_000_000_000, 'nsec': ns % 1_000_000_000}

    return {
        'history': profile.history.name.lower(),
        'depth': profile.depth,
        'reliability': profile.reliability.name.lower(),
        'durability': profile.durability.name.lower(),
        'deadline': duration(profile.deadline),
        'lifespan': duration(profile.lifespan),
        'liveliness': 'automatic',
        'liveliness_lease_duration': duration(profile.liveliness_lease_duration),
        'avoid_ros_namespace_conventions': False,
    }


def assert_reads_like_a_rosbag2_bag(seen, mode, config):
    """Every message decodes in both readers, the counts agree everywhere, each topic's log times are
    non-decreasing as read (in the file: as they arrived, then the held-back ones), every stream of the
    contract offers the contract's QoS."""
    assert seen['counts'] == seen['summary_counts'] and sum(seen['counts'].values()) == seen['meta']['message_count']
    for topic, n in seen['counts'].items():
        by_mcap, by_rosbags = seen['mcap'].get(topic, []), seen['rosbags'].get(topic, [])
        assert len(by_mcap) == len(by_rosbags) == len(seen['in_file'].get(topic, [])) == n, topic
        assert [t for t, _ in by_mcap] == [t for t, _ in by_rosbags] == sorted(t for t, _ in by_mcap), topic
        # in the file: in log-time order as they arrived, then (written at close, sorted) any the
        # recorder held back because they would have gone back in time (hexa_eval.nodes.recording:
        # a writer the recorder discovered after the run had started delivers its history late)
        in_file = seen['in_file'].get(topic, [])
        assert sum(b < a for a, b in zip(in_file, in_file[1:])) <= 1, topic
        assert [stamp_of(m) for _, m in by_mcap] == [stamp_of(m) for _, m in by_rosbags], topic
    checked = 0
    for topic, profiles in seen['qos'].items():
        assert profiles == seen['channel_qos'][topic], topic  # metadata.yaml and the MCAP channel agree
        want = contract_qos(topic, mode, config)
        if want is None:  # no contract row: not hexa's stream
            continue
        assert profiles and all(p == want for p in profiles), (topic, profiles, want)
        checked += 1
    assert checked >= 20, checked  # the tables, the status, every axis' streams, the plant's
    table = seen['qos']['/hexa/task'][0]
    assert (table['durability'], table['reliability'], table['history'], table['depth']) == (
        'transient_local',
        'reliable',
        'keep_last',
        1,
    )  # what `ros2 bag play` republishes the task with: late readers still get it


def test_the_lockstep_bag_reads_in_mcap_and_rosbags_logged_in_sim_time_with_the_contracts_qos(process_run, short):
    result, bag, *_ = process_run
    seen = read_independently(bag)
    assert_reads_like_a_rosbag2_bag(seen, 'lockstep', short)
    status = json.loads(seen['mcap']['/hexa/status'][-1][1].data)
    t0, T_s, n = int(status['t0_ns']), int(status['T_s_ns']), result.summary.n_ticks
    end_ns = t0 + n * T_s  # the last /clock: tick n
    for topic, pairs in seen['mcap'].items():
        for t, msg in pairs:
            stamp = stamp_of(msg)
            if stamp is not None:
                assert t == stamp, topic  # a stamped message is logged at its stamp
            else:
                assert 0 <= t <= end_ns, topic  # a JSON string: the latest stamp received before it
    assert [t for t, _ in seen['mcap']['/hexa/tool_pose']] == [t0 + k * T_s for k in range(n)]
    assert [t for t, _ in seen['mcap']['/hexa/clock']][-1] == end_ns
    assert seen['mcap']['/hexa/summary'][0][0] >= t0  # received once the run had ticked
    # the bag spans sim time: 0 (the tables' stamps) .. tick n, not the wall-clock seconds it took
    assert seen['meta']['starting_time']['nanoseconds_since_epoch'] == 0
    assert seen['meta']['duration']['nanoseconds'] == end_ns


def test_the_realtime_bag_reads_in_mcap_and_rosbags_logged_at_reception_with_the_contracts_qos(realtime_run):
    result, bag, slow, (wall0, wall1) = realtime_run
    seen = read_independently(bag)
    assert_reads_like_a_rosbag2_bag(seen, 'realtime', slow)
    assert '/hexa/clock' not in seen['counts'] and '/clock' not in seen['counts']
    for topic, pairs in seen['mcap'].items():
        assert all(wall0 <= t <= wall1 for t, _ in pairs), topic  # reception times: the run's wall clock
    # a pose is received after the plant stepped its tick (its stamp, a wall time here)
    lags_ns = [t - stamp_of(m) for t, m in seen['mcap']['/hexa/tool_pose']]
    assert len(lags_ns) == result.summary.n_ticks and 0 < min(lags_ns) and max(lags_ns) < 10e9
    control = seen['qos']['/hexa/axis_1/command'][0]
    assert control['deadline'] == {'sec': 0, 'nsec': 30_000_000}  # T_s 20 ms and half of it: the realtime contract


def test_an_overloaded_realtime_graph_loses_no_sample(tmp_path):
    """The paper line at T_s 1 ms, one process per node: far more than two cores keep up with
    (most servo cycles are missed), yet every tick the plant stepped reaches the bag and the
    evaluator. With Fast DDS' default shared-memory port (512 samples) the recorder and the
    evaluator lost up to a third of them here (project profile: 4096).

    Late commands leave each leg at its own tick, up to 600 mm from the CAM's pose; each pose
    is still the FKP of the lengths the plant sampled (within the FKP error source's one Newton
    step), found by continuation with no exact recovery. Newton seeded from the CAM's path
    gave poses up to 600 mm off it here, and the CI's run spent its 60 s of exact recoveries."""
    from hexa_eval.runner import SimConfig, make_plant, path_seeds, prepare
    from hexa_plant.kinematics import ikp, matrices_from_quaternions

    bag = tmp_path / 'bag'
    config = SimConfig(task='paper-line', T_p_s=0.010, T_s_s=0.001, order=3)
    result = run_graph(config, mode='realtime', bag_dir=bag)
    final = json.loads(list(read_messages(bag, {'/hexa/status'}))[-1][2].data)
    n = final['n_ticks']  # the ticks the plant stepped
    counts = message_counts(bag)
    assert final['state'] == 'done' and n > 500
    assert counts['/hexa/tool_pose'] == counts['/hexa/true_joint_states'] == n
    assert counts['/hexa/joint_states'] == n + 1  # + the start lengths
    assert len(result.ticks.t_s) == n and analyze_bag(bag).summary.to_dict() == result.summary.to_dict()
    prep = prepare(config)
    true_machine = make_plant(prep, path_seeds(prep)).true_machine
    ticks = result.ticks
    legs_mm = ikp(true_machine, ticks.position_mm, matrices_from_quaternions(ticks.quaternion))
    assert np.abs(legs_mm - ticks.sampled_mm).max() < 0.05
    assert final['fkp_fallbacks'] == 0 and final['msolve_calls'] <= 1  # the rest pose (or its cached answer)


def test_hexa_analyze_prints_the_evaluators_numbers_and_rejects_a_non_bag(process_run, tmp_path):
    result, bag, *_ = process_run
    out = subprocess.run(
        [sys.executable, '-m', 'hexa_eval.cli', 'analyze', str(bag), '--json'],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode == 0, out.stderr
    doc = json.loads(out.stdout)
    assert {k: doc[k] for k in result.summary.to_dict()} == result.summary.to_dict()
    bad = subprocess.run(
        [sys.executable, '-m', 'hexa_eval.cli', 'analyze', str(tmp_path)], capture_output=True, text=True, timeout=120
    )
    assert bad.returncode == 2 and bad.stderr.strip() == f'{tmp_path}: not a rosbag2 bag (no metadata.yaml)'


def test_analyze_opens_the_bag_once_and_reports_its_reading(process_run, monkeypatch):
    """One rosbags Reader for both passes (opening one parses every topic's QoS: ~1 s on the paper
    line), and progress(done, total) over the bag's messages, ending at total."""
    from hexa_eval import bag as bag_module

    result, bag, *_ = process_run
    opened = []

    class Counting(bag_module.Reader):
        def open(self):
            opened.append(self)
            super().open()

    monkeypatch.setattr(bag_module, 'Reader', Counting)
    calls = []
    again = analyze_bag(bag, progress=lambda done, total: calls.append((done, total)))
    total = sum(message_counts(bag).values())
    assert len(opened) == 1 + 1  # analyze_bag's, and message_counts' just now
    assert calls[-1] == (total, total) and len(calls) == total // bag_module.PROGRESS_EVERY + 1
    assert [d for d, _ in calls] == sorted(d for d, _ in calls) and {t for _, t in calls} == {total}
    assert again.summary == result.summary


def test_launcher_rejects_bad_requests_in_one_line(tmp_path, short):
    with pytest.raises(GraphError, match=r'^--mode offline: expected one of lockstep, realtime$'):
        run_graph(short, mode='offline')
    with pytest.raises(GraphError, match=r"^servo_1: a/b: 'a' is not a valid package name"):  # composed too
        run_graph(short, composed=True, replace={'servo': 'a/b'})
    with pytest.raises(GraphError, match=r"^a/b: 'a' is not a valid package name"):
        run_graph(short, replace={'servo': 'a/b'})
    with pytest.raises(GraphError, match=r'^--replace nosuch: no such node'):
        node_plan(short, mode='lockstep', bag_dir=None, replace={'nosuch': 'a/b'})
    (tmp_path / 'exists').mkdir()
    with pytest.raises(GraphError, match=r'bag directory already exists$'):
        run_graph(short, bag_dir=tmp_path / 'exists')


MINIMAL_SERVO = r"""#!{python}
# A servo written from docs/topics.md alone: for tick k, wait for the /clock to reach k, the
# set-point block covering k and joint_states stamped k-1; answer the block's point as command.
import sys, rclpy
from rclpy.node import Node
from rclpy.qos import QoSProfile, HistoryPolicy, ReliabilityPolicy, DurabilityPolicy
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

rclpy.init(args=sys.argv)
node = Node('servo')
axis = node.declare_parameter('axis', 1).value
T_s = node.declare_parameter('ts_s', 0.001).value
T_p = node.declare_parameter('tp_s', 0.010).value
for name in ('servo', 'kp_1_s', 'ki_1_s2', 'kd', 'kff', 'mode'):
    kind = rclpy.Parameter.Type.STRING if name in ('servo', 'mode') else rclpy.Parameter.Type.DOUBLE
    node.declare_parameter(name, kind)
T_s_ns = round(T_s * 1e9); N = round(T_p / T_s)
t0 = -(-10**9 // (N * T_s_ns)) * N * T_s_ns
qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=4096, reliability=ReliabilityPolicy.RELIABLE,
                 durability=DurabilityPolicy.TRANSIENT_LOCAL)
blocks, measured, state = {{}}, set(), {{'next': 0, 'fired': -1, 'done': False}}
ns = lambda st: st.sec * 10**9 + st.nanosec
pub = node.create_publisher(JointState, f'axis_{{axis}}/command', qos)  # relative: the run's namespace

def pump():
    while not state['done'] and state['next'] <= state['fired']:
        k = state['next']; start = k // N * N
        if start not in blocks or k - 1 not in measured:
            return
        msg = JointState(); msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(t0 + k * T_s_ns, 10**9)
        msg.name = [f'leg_{{axis}}']
        pts = blocks[start].points
        if pts:
            msg.position = [pts[k - start].positions[0]]; msg.velocity = [pts[k - start].velocities[0]]
        else:
            state['done'] = True
        pub.publish(msg); state['next'] += 1

def on_block(m):
    blocks[(ns(m.header.stamp) - t0) // T_s_ns] = m; pump()

def on_js(m):
    measured.add((ns(m.header.stamp) - t0) // T_s_ns); pump()

def on_timer():
    state['fired'] = max(state['fired'], (node.get_clock().now().nanoseconds - t0) // T_s_ns); pump()

node.create_subscription(JointTrajectory, f'axis_{{axis}}/setpoint', on_block, qos)
node.create_subscription(JointState, 'joint_states', on_js, qos)
node.create_timer(T_s, on_timer)
try:
    rclpy.spin(node)
except BaseException:
    pass
"""


def test_replaced_servos_from_the_contract_give_the_same_run(process_run, tmp_path, short):
    prefix = tmp_path / 'prefix'
    (prefix / 'share' / 'ament_index' / 'resource_index' / 'packages').mkdir(parents=True)
    (prefix / 'share' / 'ament_index' / 'resource_index' / 'packages' / 'test_servo').write_text('')
    exe = prefix / 'lib' / 'test_servo' / 'servo'
    exe.parent.mkdir(parents=True)
    exe.write_text(MINIMAL_SERVO.format(python=sys.executable))
    exe.chmod(0o755)
    old = os.environ['AMENT_PREFIX_PATH']
    os.environ['AMENT_PREFIX_PATH'] = f'{prefix}{os.pathsep}{old}'
    try:
        plan = node_plan(short, mode='lockstep', bag_dir=tmp_path / 'b', replace={'servo': 'test_servo/servo'})
        assert [s.package for s in plan if s.name.startswith('servo_')] == ['test_servo'] * 6
        result = run_graph(short, replace={'servo': 'test_servo/servo'})
    finally:
        os.environ['AMENT_PREFIX_PATH'] = old
    assert result.summary.to_dict() == process_run[0].summary.to_dict()
