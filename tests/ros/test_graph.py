"""The node graph end to end on a 20 mm line (130 ticks): multi-process and composed
runs agree bit for bit with each other, with `hexa sim` and with `hexa analyze` on the bag;
the bag holds every tick of every stream; a killed node ends the run naming it."""
import math
import os
import signal
import time

import numpy as np
import pytest

from hexa_eval.bag import analyze_bag, message_counts, read_messages
from hexa_eval.graph import GraphError, executable_path, node_plan, run_graph

from pathlib import Path

SHORT_LINE = str(Path(__file__).with_name('short_line.yaml'))


def live_pids(pids):
    out = []
    for pid in pids:
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            continue
        try:   # a zombie is gone for our purposes only once reaped; Popen.wait reaped ours
            with open(f'/proc/{pid}/stat') as f:
                if f.read().split()[2] == 'Z':
                    continue
        except OSError:
            continue
        out.append(pid)
    return out


EXECUTABLES = [('hexa_cam', 'cam'), ('hexa_cnc', 'path_follower'), ('hexa_cnc', 'servo'),
               ('hexa_plant', 'plant'), ('hexa_eval', 'evaluator'), ('hexa_eval', 'recorder')]


def same(a: dict, b: dict):
    assert a.keys() == b.keys()
    for k in a:
        x, y = a[k], b[k]
        if isinstance(x, float) and math.isnan(x):
            assert isinstance(y, float) and math.isnan(y), k
        else:
            assert x == y, (k, x, y)


def test_ament_index_resolves_every_executable():
    for pkg, exe in EXECUTABLES:
        path = executable_path(pkg, exe)
        assert path.parts[-3:] == ('lib', pkg, exe) and os.access(path, os.X_OK)
    with pytest.raises(GraphError, match='not in the ament index'):
        executable_path('hexa_no_such_package', 'x')


@pytest.fixture(scope='module')
def process_run(tmp_path_factory):
    from hexa_eval.runner import SimConfig
    bag = tmp_path_factory.mktemp('proc') / 'bag'
    pids = {}
    result = run_graph(SimConfig(task=SHORT_LINE), bag_dir=bag, on_started=pids.update)
    return result, bag, pids


def test_process_graph_bag_has_every_tick_and_analyze_matches(process_run):
    result, bag, pids = process_run
    n = result.summary.n_ticks
    assert n == len(result.ticks.t_s) == 130
    counts = message_counts(bag)
    assert counts['/hexa/tool_pose'] == n and counts['/hexa/true_joint_states'] == n
    assert counts['/hexa/joint_states'] == n + 1                       # + the start lengths (tick -1)
    n_blocks = n // 10
    for i in range(1, 7):
        assert counts[f'/hexa/axis_{i}/command'] == n + 1              # + the end marker
        assert counts[f'/hexa/axis_{i}/setpoint'] == n_blocks + 1
    for topic in ('/hexa/setpoints', '/hexa/task', '/hexa/nominal_path', '/hexa/config', '/hexa/summary'):
        assert counts[topic] == 1, topic
    clocks = {m.clock.sec * 10**9 + m.clock.nanosec for _, _, m in read_messages(bag, {'/clock'})}
    stamps = sorted(m.header.stamp.sec * 10**9 + m.header.stamp.nanosec
                    for _, _, m in read_messages(bag, {'/hexa/tool_pose'}))
    assert len(set(np.diff(stamps))) == 1 and np.diff(stamps)[0] == 1_000_000   # one T_s apart
    assert set(stamps) <= clocks and len(clocks) == n + 1                         # /clock: ticks 0..n
    same(analyze_bag(bag).summary.to_dict(), result.summary.to_dict())
    assert live_pids(pids.values()) == []


def test_composed_graph_is_bit_identical_to_processes(process_run, tmp_path, short_config):
    composed = run_graph(short_config, composed=True, bag_dir=tmp_path / 'bag')
    same(composed.summary.to_dict(), process_run[0].summary.to_dict())
    np.testing.assert_array_equal(composed.ticks.position_mm, process_run[0].ticks.position_mm)
    np.testing.assert_array_equal(composed.ticks.quaternion, process_run[0].ticks.quaternion)


def test_graph_equals_hexa_sim(process_run, short_config):
    from hexa_eval.runner import simulate
    sim = simulate(short_config)
    assert process_run[0].summary.to_dict() == sim.summary.to_dict()
    graph, offline = process_run[0].to_dict(), sim.to_dict()
    assert {k: graph[k] for k in offline if k != 'wall_s'} == {k: v for k, v in offline.items() if k != 'wall_s'}
    assert graph['mode'] == 'lockstep' and graph['missed_cycles'] == 0
    np.testing.assert_array_equal(sim.ticks.position_mm, process_run[0].ticks.position_mm)
    np.testing.assert_array_equal(sim.ticks.measured_mm, process_run[0].ticks.measured_mm)


def test_killed_servo_ends_the_run_naming_it(tmp_path, short_config):
    from hexa_eval.runner import SimConfig
    long = short_config.replace(task=short_config.task)   # same task, killed early
    pids = {}
    killed_at = []

    def progress(done, total):
        if 0 < done < total and not killed_at and pids:
            os.kill(pids['servo_3'], signal.SIGKILL)
            killed_at.append(time.monotonic())

    with pytest.raises(GraphError, match=r'servo_3') as err:
        run_graph(long, bag_dir=tmp_path / 'bag', on_started=pids.update, progress=progress)
    assert killed_at, 'the run finished before the kill'
    assert time.monotonic() - killed_at[0] < 8.0, err.value
    assert live_pids(pids.values()) == []
    counts = message_counts(tmp_path / 'bag')                    # the bag opens
    assert counts['/hexa/tool_pose'] >= 1
    assert len(list(read_messages(tmp_path / 'bag', {'/hexa/tool_pose'}))) == counts['/hexa/tool_pose']


MINIMAL_SERVO = r'''#!{python}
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
T_s = node.declare_parameter('T_s_s', 0.001).value
T_p = node.declare_parameter('T_p_s', 0.010).value
for name in ('servo', 'kp_1_s', 'ki_1_s2', 'kd', 'kff', 'mode'):
    node.declare_parameter(name, rclpy.Parameter.Type.STRING if name in ('servo', 'mode') else rclpy.Parameter.Type.DOUBLE)
T_s_ns = round(T_s * 1e9); N = round(T_p / T_s)
t0 = -(-10**9 // (N * T_s_ns)) * N * T_s_ns
qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=4096, reliability=ReliabilityPolicy.RELIABLE,
                 durability=DurabilityPolicy.TRANSIENT_LOCAL)
blocks, measured, state = {{}}, set(), {{'next': 0, 'fired': -1, 'done': False}}
ns = lambda st: st.sec * 10**9 + st.nanosec
pub = node.create_publisher(JointState, f'/hexa/axis_{{axis}}/command', qos)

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

node.create_subscription(JointTrajectory, f'/hexa/axis_{{axis}}/setpoint', on_block, qos)
node.create_subscription(JointState, '/hexa/joint_states', on_js, qos)
node.create_timer(T_s, on_timer)
try:
    rclpy.spin(node)
except BaseException:
    pass
'''


def test_replaced_servos_from_the_contract_give_the_same_run(process_run, tmp_path, short_config):
    import sys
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
        plan = node_plan(short_config, mode='lockstep', bag_dir=tmp_path / 'b', replace={'servo': 'test_servo/servo'})
        assert [s.package for s in plan if s.name.startswith('servo_')] == ['test_servo'] * 6
        result = run_graph(short_config, bag_dir=tmp_path / 'bag', replace={'servo': 'test_servo/servo'})
    finally:
        os.environ['AMENT_PREFIX_PATH'] = old
    same(result.summary.to_dict(), process_run[0].summary.to_dict())
