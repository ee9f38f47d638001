"""hexa_ros.sdk's base classes without a graph: the barrier of an axis node (a command only for
a tick whose block and previous measurement are in, in order, once), the end of path, the
parameters (the launcher's, a node's own, the contract version), the bits of hexa's servo and
follower on the bases, and the streams every SDK node opens against hexa_ros.contract."""

import numpy as np
import pytest
from rclpy.parameter import Parameter

from hexa_common.units import mm_to_m, through_wire_mm
from hexa_ros import conversions, wire
from hexa_ros.contract import axis_topic, streams_of
from hexa_ros.exceptions import ParameterError
from hexa_ros.params import ParamSpec, parameter_name, to_si
from hexa_ros.sdk import AxisNode, Setpoint


class _Wire:
    """Stands in for a publisher: keeps the serialized messages a node publishes."""

    def __init__(self):
        self.sent = []

    def publish(self, data):
        self.sent.append(data)


class Recording(AxisNode):
    """A servo whose law is visible: commands the set-point plus 0.5 times the error, as velocity
    the measured value (so a test reads which inputs each tick used)."""

    PARAMS = AxisNode.PARAMS + [ParamSpec('gain', 0.5, 'error gain [-]', low=0.0, high=10.0)]

    def setup(self):
        self.calls, self.finished = [], []

    def command(self, k, setpoint, measured):
        self.calls.append((k, setpoint, measured))
        return setpoint.position_mm + self.params['gain'] * (setpoint.position_mm - measured), measured

    def finish(self, k, measured):
        self.finished.append((k, measured))


def _node(cls, ctx, **params):
    """A node of class cls with its parameters given under their ROS names (T_p_s: tp_s, ...)."""
    overrides = [Parameter(parameter_name(k), value=to_si(k, v)) for k, v in params.items()]
    node = cls(context=ctx, parameter_overrides=overrides)
    node._pub = _Wire()
    return node


def _block(node, j, pos, vel, acc=None):
    n = node.N
    stamp = node.grid.stamp_ns(j * n)
    times = [u * node.grid.T_s_ns for u in range(len(pos))]
    name = [conversions.LEG_NAMES[node.axis - 1]]
    col = None if acc is None else np.reshape(acc, (-1, 1))
    body = np.reshape(pos, (-1, 1)) if len(pos) else np.empty((0, 1))
    node._on_block(wire.trajectory(stamp, name, times, body, None if vel is None else np.reshape(vel, (-1, 1)), col))


def _measure(node, k, value):
    lengths = [100.0 + i for i in range(6)]
    lengths[node.axis - 1] = value
    node._on_measured(wire.joint_state(node.grid.stamp_ns(k), conversions.LEG_NAMES, lengths))


def _commands(node):
    return [wire.read_joint_state_values(d) for d in node._pub.sent]


def test_an_axis_node_commands_a_tick_only_with_its_block_its_measurement_and_the_clock(ros_context):
    node = _node(Recording, ros_context, axis=3, T_p_s=0.004, T_s_s=0.001, gain=2.0)
    try:
        assert node.N == 4 and node.params['gain'] == 2.0 and node.names == ['leg_3']
        pos, vel = [10.0, 10.5, 11.0, 11.5], [500.0, 500.0, 500.0, 500.0]
        _block(node, 0, pos, vel)
        _measure(node, -1, 9.0)
        assert node.calls == []  # the clock has not reached tick 0
        node.loop.fire(node.grid.stamp_ns(1))  # ticks 0 and 1 fired
        assert [c[0] for c in node.calls] == [0]  # tick 1 waits for the measurement stamped 0
        _measure(node, 0, 10.25)
        assert [c[0] for c in node.calls] == [0, 1]
        assert node.calls[1] == (1, Setpoint(10.5, 500.0, None), 10.25)
        sent = _commands(node)
        stamp, names, position, velocity, _ = sent[1]
        assert stamp == node.grid.stamp_ns(1) and names == ('leg_3',)
        assert position == (10.5 + 2.0 * (10.5 - 10.25),) and velocity == (10.25,)
        # ticks 2, 3 with their measurements; tick 4 needs block 1, which is the end of the path
        _measure(node, 1, 10.5)
        _measure(node, 2, 11.0)
        node.loop.fire(node.grid.stamp_ns(5))
        assert [c[0] for c in node.calls] == [0, 1, 2, 3]
        _measure(node, 3, 11.5)
        assert len(node._pub.sent) == 4
        _block(node, 1, [], None)
        assert node.finished == [(4, 11.5)] and node.loop.finished
        stamp, _, position, velocity, _ = _commands(node)[4]
        assert stamp == node.grid.stamp_ns(4) and position == () and velocity == ()
        _measure(node, 4, 11.5)
        node.loop.fire(node.grid.stamp_ns(9))
        assert len(node._pub.sent) == 5  # nothing after the end
    finally:
        node.destroy_node()


def test_accelerations_in_a_block_reach_the_law(ros_context):
    node = _node(Recording, ros_context, T_p_s=0.002, T_s_s=0.001)
    try:
        _block(node, 0, [1.0, 2.0], [3.0, 4.0], acc=[-7.5, 8.25])
        _measure(node, -1, 0.0)
        _measure(node, 0, 0.5)
        node.loop.fire(node.grid.stamp_ns(1))
        assert [c[1] for c in node.calls] == [Setpoint(1.0, 3.0, -7.5), Setpoint(2.0, 4.0, 8.25)]
    finally:
        node.destroy_node()


def test_parameters_the_launcher_passes_a_nodes_own_and_the_contract_version(ros_context):
    with pytest.raises(ParameterError, match=r'^servo_1: contract_version=1: must be one of 2$'):
        _node(Recording, ros_context, contract_version=1)
    with pytest.raises(ParameterError, match=r'^servo_4: gain=11.0: must be from 0.0 to 10.0$'):
        _node(Recording, ros_context, axis=4, gain=11.0)
    with pytest.raises(ParameterError, match=r'^servo_1: ts_s=0.002: must not exceed tp_s=0.001 '):
        _node(Recording, ros_context, T_p_s=0.001, T_s_s=0.002)  # N < 1
    names = {s.name for s in AxisNode.PARAMS}
    assert {'axis', 'tp_s', 'ts_s', 'mode', 'contract_version', 'servo', 'kp_1_s', 'ki_1_s2', 'kd', 'kff'} == names
    assert _node(Recording, ros_context, axis=6).get_name() == 'servo_6'  # servo_<axis> by default


def test_hexa_servo_on_the_sdk_gives_pid_servos_bits(ros_context):
    from hexa_cnc.servo import PidServo
    from hexa_cnc.servo_node import Servo

    gains = {'kp_1_s': 250.0, 'ki_1_s2': 40.0, 'kd': 0.01, 'kff': 0.9}
    node = _node(Servo, ros_context, axis=2, servo='pid', T_p_s=0.005, T_s_s=0.001, **gains)
    try:
        rng = np.random.default_rng(5)
        pos, vel = 100.0 + rng.normal(0, 1, 10), rng.normal(0, 50, 10)
        measured = pos + rng.normal(0, 0.01, 10)
        _block(node, 0, pos[:5], vel[:5])
        _block(node, 1, pos[5:], vel[5:])
        _measure(node, -1, float(measured[0]))
        for k in range(9):
            _measure(node, k, float(measured[k + 1]))
        node.loop.fire(node.grid.stamp_ns(9))
        oracle = PidServo(1, 0.001, **gains)
        # the law sees its inputs as they came through the wire (metres), and its command goes out so
        wire_pos, wire_vel, wire_measured = (through_wire_mm(a) for a in (pos, vel, measured))
        want = [oracle.step_one(wire_pos[k], wire_vel[k], wire_measured[k]) for k in range(10)]
        want = [tuple(float(through_wire_mm(x)) for x in w) for w in want]
        got = [(c[2][0], c[3][0]) for c in _commands(node)]
        assert got == want  # bit for bit
        assert abs(want[3][1] - vel[3]) > 1e-3  # a law that acts: not the set-point velocity
    finally:
        node.destroy_node()


def test_hexa_follower_on_the_sdk_publishes_path_follower_blocks_one_ahead(ros_context):
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

    from hexa_cnc.follower import PathFollower
    from hexa_cnc.path_follower_node import Follower

    node = Follower(
        context=ros_context, parameter_overrides=[Parameter('order', value=5), Parameter('tp_s', value=0.004)]
    )
    try:
        sinks = {i: _Wire() for i in node._pubs}
        node._pubs = sinks
        t = np.arange(6) * 0.004
        pos = 500.0 + np.outer(t**2, np.arange(1, 7))
        vel = np.outer(2 * t, np.arange(1, 7))
        acc = np.outer(np.full(6, 2.0), np.arange(1, 7))
        msg = JointTrajectory(joint_names=list(conversions.LEG_NAMES))
        for j in range(6):  # what the cam sends: metres
            p = JointTrajectoryPoint(
                positions=list(mm_to_m(pos[j])), velocities=list(mm_to_m(vel[j])), accelerations=list(mm_to_m(acc[j]))
            )
            p.time_from_start.nanosec = 4_000_000 * j
            msg.points.append(p)
        node._on_table(msg)
        assert all(s.sent == [] for s in sinks.values())  # the timer has not fired for tick 0
        node.loop.fire(node.ticks.stamp_ns(0))
        assert [len(s.sent) for s in sinks.values()] == [2] * 6  # blocks 0 and 1
        wire_table = (through_wire_mm(a) for a in (pos, vel, acc))  # the table as the follower decodes it
        oracle = PathFollower(t, *wire_table, 5, 0.004, 0.001, resolution_mm=1e-4)
        node.loop.fire(node.ticks.stamp_ns(4 * oracle.n_blocks))
        for i, sink in sinks.items():
            assert len(sink.sent) == oracle.n_blocks + 1  # and the end marker
            for j, data in enumerate(sink.sent[:-1]):
                stamp, names, times, p, v, a = wire.read_trajectory_values(data)
                _, want_p, want_v = oracle.block(j)
                assert stamp == node.ticks.stamp_ns(4 * j) and names == (f'leg_{i}',) and a == ()
                assert p == tuple(through_wire_mm(want_p[:, i - 1])) and v == tuple(through_wire_mm(want_v[:, i - 1]))
                assert times == [u * 1_000_000 for u in range(4)]
            stamp, _, times, p, _, _ = wire.read_trajectory_values(sink.sent[-1])
            assert stamp == node.ticks.stamp_ns(4 * oracle.n_blocks) and times == [] and p == ()
    finally:
        node.destroy_node()


def _opened(node):
    """{topic: message type} of the node's publishers and subscriptions (hexa's own topics)."""

    def kind(t):
        return f'{t.__module__.split(".")[0]}/{t.__name__}'

    def relative(name):  # the contract's names are relative: the node's namespace resolves them
        return name.removeprefix('/hexa/')

    pubs = {relative(p.topic_name): kind(p.msg_type) for p in node.publishers if p.topic_name.startswith('/hexa/')}
    subs = {relative(s.topic_name): kind(s.msg_type) for s in node.subscriptions if s.topic_name.startswith('/hexa/')}
    return pubs, subs


@pytest.mark.parametrize('mode', ['lockstep', 'realtime'])
def test_sdk_nodes_open_the_streams_the_contract_lists(ros_context, mode):
    from hexa_cnc.path_follower_node import Follower

    servo = Recording(
        context=ros_context,
        namespace='hexa',
        parameter_overrides=[Parameter('axis', value=5), Parameter('mode', value=mode)],
    )
    follower = Follower(context=ros_context, namespace='hexa', parameter_overrides=[Parameter('mode', value=mode)])
    try:
        for node, kind, axes in ((servo, 'servo_i', (5,)), (follower, 'path_follower', range(1, 7))):
            writes, reads = streams_of(kind)
            want_pubs = {axis_topic(s, i): s.msg_type for s in writes for i in axes}
            want_subs = {
                axis_topic(s, i): s.msg_type
                for s in reads
                for i in axes
                if mode == 'realtime' or not any(r.endswith('(realtime)') and r.startswith(kind) for r in s.readers)
            }
            want_subs = {t: m for t, m in want_subs.items() if '/axis_' not in t or t.endswith(f'_{axes[0]}/setpoint')}
            pubs, subs = _opened(node)
            assert pubs == want_pubs, kind
            assert subs == want_subs, kind
    finally:
        servo.destroy_node()
        follower.destroy_node()


def test_a_follower_that_sends_accelerations_puts_them_in_its_blocks(ros_context):
    from hexa_cnc.follower import PathFollower
    from hexa_ros.sdk import FollowerNode, Table

    class Ramp:
        """A set-point source: PathFollower's blocks, accelerations by differencing its velocities."""

        def __init__(self, table: Table):
            self.inner = PathFollower(
                table.t_s, table.position_mm, table.velocity_mm_s, table.accel_mm_s2, 3, 0.002, 0.001
            )
            self.n_blocks, self.n_per_block = self.inner.n_blocks, self.inner.n_per_block

        def block(self, j):
            return self.inner.block(j)

        def accelerations(self, j0, j1):
            _, _, vel = self.inner.blocks(j0, j1)
            return np.diff(vel, axis=0, prepend=vel[:1]) / 0.001

    class Sender(FollowerNode):
        SEND_ACCELERATIONS = True

        def make_source(self, table):
            return Ramp(table)

    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

    node = Sender(context=ros_context, parameter_overrides=[Parameter('tp_s', value=0.002)])
    try:
        node._pubs = {i: _Wire() for i in node._pubs}
        msg = JointTrajectory(joint_names=list(conversions.LEG_NAMES))
        for j in range(4):
            p = JointTrajectoryPoint(
                positions=[10.0 + j**2 * (i + 1) for i in range(6)],
                velocities=[1000.0 * j * (i + 1) for i in range(6)],
                accelerations=[500.0 * (i + 1) for i in range(6)],
            )
            p.time_from_start.nanosec = 2_000_000 * j
            msg.points.append(p)
        node._on_table(msg)
        node.loop.fire(node.ticks.stamp_ns(2 * node.source.n_blocks))
        for i, sink in node._pubs.items():
            for j, data in enumerate(sink.sent[:-1]):
                _, _, _, _, _, a = wire.read_trajectory_values(data)
                want = node.source.accelerations(j, j + 1)[:, i - 1]
                assert a == tuple(want) and len(a) == 2
            assert any(a != 0.0 for d in sink.sent[:-1] for a in wire.read_trajectory_values(d)[5])
    finally:
        node.destroy_node()
