"""The hexa node SDK: base classes that own the contract, so a replacement node is its law alone.

A servo (an axis node) or a path follower of the hexa graph has to speak the contract of
docs/topics.md: the clock (use_sim_time in lock-step, the wall clock and the plant's t0 in
realtime), the tick barrier (hexa_ros.lockstep.TickLoop/TickTimer), the stamps of every message,
the QoS of every stream (hexa_ros.qos), the parameters the launcher passes (declared with their
ranges, hexa_ros.params) and the end-of-path marker. ``AxisNode`` and ``FollowerNode`` do all
of that; a subclass supplies what is its own:

    class MyServo(AxisNode):
        def command(self, k, setpoint, measured):       # -> (position_mm, velocity_mm_s)
            return setpoint.position_mm, setpoint.velocity_mm_s

    def main(argv=None):
        return run(MyServo, argv)

``setup()`` runs once the parameters are declared (build the law there from ``self.params``: the
ROS parameters are lower case and SI, tp_s, ts_s, ...; self.params holds them as the core's fields
and units, T_p_s, T_s_s, ..., hexa_ros.params);
``PARAMS`` is extended for a node's own parameters (``PARAMS = AxisNode.PARAMS + [ParamSpec(...)]``).
A parameter the launcher passes that a node does not declare is ignored by rclpy, so a node
declares only what it reads; the base lists declare everything the launcher passes these nodes.

Composed mode (``hexa run --composed --replace servo=PKG/EXE``) builds the node class in the
launcher's process: the package names it in the ``hexa_nodes`` entry-point group (see
examples/my_servo/setup.py), or its console script's module defines exactly one Node subclass.
"""

from __future__ import annotations

import json
import time
from typing import Any, NamedTuple

import numpy as np
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from trajectory_msgs.msg import JointTrajectory

from hexa_common.exceptions import ControllerAbort
from hexa_common.limits import GAIN_LIMITS, SIM_LIMITS
from hexa_common.timegrid import TickGrid, block_ticks, tick_time_s
from hexa_ros import conversions, fanout, qos, topics, wire
from hexa_ros.exceptions import ParameterError
from hexa_ros.lockstep import SERVO_PHASE, TickLoop, TickTimer, align_timer
from hexa_ros.params import ParamSpec, declare_all, start_value
from hexa_ros.runtime import node_main
from hexa_ros.sim_time import setup_sim_time
from hexa_ros.timers import create_timer

# The version of docs/topics.md these classes implement. The launcher passes the version it
# speaks (parameter contract_version); a node built on another one refuses to start.
CONTRACT_VERSION = topics.CONTRACT_VERSION

# The entry-point group a package names its node classes in, for composed mode.
ENTRY_POINT_GROUP = topics.NODE_ENTRY_POINTS

# Blocks a follower publishes ahead of the one in progress (the blocks do not depend on feedback).
LOOKAHEAD_BLOCKS = 1

END = 'end'  # an axis node's block table entry for the end-of-path marker

MODE = ParamSpec('mode', 'lockstep', 'timing mode', choices=('lockstep', 'realtime'))
CONTRACT = ParamSpec(
    'contract_version', CONTRACT_VERSION, 'hexa topic contract version (docs/topics.md)', choices=(CONTRACT_VERSION,)
)
T_P = ParamSpec.of('T_p_s', SIM_LIMITS['T_p_s'], 0.010, 'path-following cycle T_p [s]')
T_S = ParamSpec.of('T_s_s', SIM_LIMITS['T_s_s'], 0.001, 'servo cycle T_s [s]')

# Ranges and checks of the configuration fields are the core's limit rows (hexa_common.limits).
AXIS = ParamSpec('axis', 1, 'axis (leg) index; the node is named servo_<axis>', low=1, high=6)
AXIS_PARAMS = [
    AXIS,
    T_P,
    T_S,
    MODE,
    CONTRACT,
    # the run's servo law and its gains (what the launcher passes; a law reads the ones it needs)
    ParamSpec.of('servo', SIM_LIMITS['servo'], 'ideal', 'servo law'),
    ParamSpec.of('kp_1_s', GAIN_LIMITS['kp_1_s'], 300.0, 'PID proportional gain [1/s]'),
    ParamSpec.of('ki_1_s2', GAIN_LIMITS['ki_1_s2'], 0.0, 'PID integral gain [1/s^2]'),
    ParamSpec.of('kd', GAIN_LIMITS['kd'], 0.0, 'PID derivative gain [-]'),
    ParamSpec.of('kff', GAIN_LIMITS['kff'], 1.0, 'velocity feed-forward gain [-]'),
]

FOLLOWER_PARAMS = [T_P, T_S, MODE, CONTRACT]


class Setpoint(NamedTuple):
    """An axis' set-point for one tick, as the follower's block gave it."""

    position_mm: float
    velocity_mm_s: float
    accel_mm_s2: float | None = None  # when the follower sends accelerations


class Table(NamedTuple):
    """The CAM's set-point table (setpoints): points at k*T_p, six joints."""

    t_s: Any  # (m,) path time [s]
    position_mm: Any  # (m, 6)
    velocity_mm_s: Any  # (m, 6)
    accel_mm_s2: Any  # (m, 6), or (0, 6) when the CAM sent none


def periods(params: dict, node: str = '') -> tuple[int, TickGrid]:
    """N = floor(T_p / T_s) and the lock-step tick grid of a node's parameters; ParameterError
    when T_s exceeds T_p."""
    try:
        n = block_ticks(params['T_p_s'], params['T_s_s'])
    except ValueError:
        why = periods_refusal(params['T_p_s'], params['T_s_s'])
        raise ParameterError(f'{node}: {why}' if node else why) from None
    return n, TickGrid.from_periods(params['T_s_s'], n)


def periods_refusal(T_p_s: float, T_s_s: float) -> str:
    """Why T_s above T_p is refused, naming the parameters (ts_s, tp_s)."""
    return f'ts_s={T_s_s!r}: must not exceed tp_s={T_p_s!r} (the servo period exceeds the path period)'


def realtime_grid(status: dict, n: int) -> TickGrid | None:
    """The realtime tick grid the plant announces on status (t0 and T_s in ns), or None
    while the plant has not started a realtime run."""
    if status.get('state') in ('running', 'done') and status.get('mode') == 'realtime':
        return TickGrid(int(status['T_s_ns']), n, int(status['t0_ns']))
    return None


class AxisNode(Node):
    """One axis (parameter axis:=1..6) at T_s: the lock-step or realtime servo side of the contract.
    The node is named servo_<axis> (NODE_NAME_<axis>); its topics are relative, in its namespace.

    Lock-step: for tick k it needs, stamped for k, the set-point block covering k
    (axis_<i>/setpoint) and the measurement the plant made after tick k-1
    (joint_states stamped k-1); it then publishes command(k, ...) stamped k on
    axis_<i>/command (position m, velocity m/s on the wire; command() works in mm and mm/s,
    hexa_ros.wire converts). An empty set-point block marks the end
    of the path: finish() is called and an empty command answers it.

    A command() or finish() that raises hexa_common.exceptions.ControllerAbort (a following error,
    a tolerance) ends the run as a result: the abort goes out on abort with its tick and
    time, and the tick is answered with the abort marker (an end marker naming the joint 'abort':
    the plant ends the run at the tick before).

    Realtime (wall clock): t0 comes from the plant's status; each timer call commands the
    current tick (now - t0) // T_s from the latest measurement and the block covering it. A tick
    whose block has not arrived is not commanded (the plant counts it as a missed cycle).
    """

    NODE_NAME = 'servo'  # the node is named NODE_NAME_<axis> (servo_3) unless remapped (__node)
    PARAMS = AXIS_PARAMS

    def __init__(self, **kwargs):
        super().__init__(self.default_name(kwargs), **kwargs)
        setup_sim_time(self)  # before any timer: how /clock is read (hexa_ros.sim_time)
        self.params = p = declare_all(self, self.PARAMS)
        self.axis = p['axis']
        self.realtime = p['mode'] == 'realtime'
        self.N, self.grid = periods(p, self.get_name())
        self.names = [conversions.LEG_NAMES[self.axis - 1]]
        self._writer = wire.JointStateWriter(self.names, 1, 1)
        self._measurements = wire.JointStateReader()
        self.blocks = {}  # first tick -> (pos (N,), vel (N,), acc (N,) or None) or END
        self.measured = {}  # tick -> measured length of this axis
        self.started = not self.realtime
        self.ended = False
        self.last_tick = -1  # realtime: the last tick commanded
        self.aligned = False  # realtime: timer phase set (align_timer)
        self.setup()
        control = qos.control(p['mode'], p['T_s_s'])
        self._pub = self.create_publisher(
            JointState, topics.axis_command(self.axis), qos.control(p['mode'], p['T_s_s'], writer=True)
        )
        self._abort_pub = self.create_publisher(String, topics.ABORT, qos.TABLE)
        self.create_subscription(
            JointTrajectory,
            topics.axis_setpoint(self.axis),
            self._on_block,
            qos.control(p['mode'], p['T_p_s']),
            raw=True,
        )
        # composed: one /joint_states subscription for the six servos (hexa_ros.fanout)
        fanout.subscribe(self, JointState, topics.JOINT_STATES, self._on_measured, control, raw=True)
        if self.realtime:
            self.create_subscription(String, topics.STATUS, self._on_status, qos.STATUS)
            self._timer = create_timer(self, p['T_s_s'], self._on_realtime_timer)
        else:
            self.loop = TickLoop(self.grid, ready=self._ready, act=self._act)
            self._ticker = TickTimer(self, self.grid.T_s_ns, self.loop.fire)

    @classmethod
    def default_name(cls, kwargs: dict) -> str:
        """NODE_NAME_<axis>, the axis as the start arguments give it (the node's cli_args; and in
        the default context the process' command line, which rclpy.init read), else axis 1's."""
        import sys

        args = list(kwargs.get('cli_args') or ())
        if kwargs.get('context') is None:
            args = list(sys.argv) + args
        axis = start_value('axis', args)
        for p in kwargs.get('parameter_overrides') or ():  # Node(parameter_overrides=...) wins
            if p.name == 'axis':
                axis = str(p.value)
        try:
            axis = int(axis) if axis is not None else AXIS.default
        except ValueError:
            axis = AXIS.default  # declare_all refuses it, naming the parameter
        return f'{cls.NODE_NAME}_{axis}'

    # -- what a subclass supplies
    def setup(self) -> None:
        """Called once the parameters (self.params) are declared, before any message: build the law."""

    def command(self, k: int, setpoint: Setpoint, measured: float) -> tuple[float, float]:
        """The command of tick k: (position_mm, velocity_mm_s) from this tick's set-point and the
        measurement the plant made after tick k-1 (mm)."""
        raise NotImplementedError(f'{type(self).__name__}.command')

    def finish(self, k: int, measured: float | None) -> None:
        """The path has ended at tick k (the last measurement, None in realtime when there was none)."""

    # -- the contract
    def _on_block(self, data: bytes) -> None:
        stamp, names, times, pos, vel, acc = wire.read_trajectory_values(data)
        start = self.grid.tick(stamp)
        if not pos:
            self.blocks[start] = END
        else:
            # floats, not arrays: the tick indexes one value of each; the first joint's column
            # (the contract names one joint, this axis' leg)
            n = len(names)
            self.blocks[start] = (pos[::n], vel[::n] if vel else (0.0,) * len(times), acc[::n] if acc else None)
        if not self.realtime:
            self.loop.pump()

    def _on_measured(self, data: bytes) -> None:
        stamp, _, position, _, _ = self._measurements.read(data)
        k = self.grid.tick(stamp)
        if self.realtime:
            self.measured = {k: position[self.axis - 1]}  # only the latest matters
            return
        self.measured[k] = position[self.axis - 1]
        self.loop.pump()

    def _ready(self, k: int) -> bool:
        return (k // self.N) * self.N in self.blocks and (k - 1) in self.measured

    def _act(self, k: int) -> None:
        start = (k // self.N) * self.N
        block = self.blocks[start]
        measured = self.measured.pop(k - 1)
        if block is END:
            self.loop.last_tick = k
            self._end(k, measured)
            return
        self._command(k, block, k - start, measured)
        if k - start == self.N - 1:
            del self.blocks[start]

    def _end(self, k: int, measured: float | None) -> None:
        self.ended = True
        names = self.names
        try:
            self.finish(k, measured)
        except ControllerAbort as abort:
            self._publish_abort(k, abort)
            names = [topics.ABORT_MARKER]
        self._pub.publish(wire.joint_state(self.grid.stamp_ns(k), names, ()))

    def _command(self, k: int, block, u: int, measured: float) -> None:
        pos, vel, acc = block
        setpoint = Setpoint(pos[u], vel[u], None if acc is None else acc[u])
        try:
            command = self.command(k, setpoint, measured)
        except ControllerAbort as abort:
            self.ended = True
            if not self.realtime:
                self.loop.last_tick = k
            self._publish_abort(k, abort)
            self._pub.publish(wire.joint_state(self.grid.stamp_ns(k), [topics.ABORT_MARKER], ()))
            return
        self._pub.publish(self._writer.write(self.grid.stamp_ns(k), command))

    def _publish_abort(self, k: int, abort: ControllerAbort) -> None:
        """The controller's abort at tick k, timed as the runner times it (k T_p + u T_s)."""
        abort.tick = int(k)
        abort.t_s = float(tick_time_s(k // self.N, k % self.N, self.params['T_p_s'], self.params['T_s_s']))
        doc = dict(abort.to_dict(), node=self.get_name())
        self._abort_pub.publish(String(data=json.dumps(doc)))
        self.get_logger().warning(f'{abort.code}: {abort.message} at tick {k}')

    # -- realtime
    def _on_status(self, msg: String) -> None:
        grid = None if self.started else realtime_grid(json.loads(msg.data), self.N)
        if grid is not None:
            self.grid = grid
            self.started = True

    def _on_realtime_timer(self) -> None:
        if not self.started or self.ended:
            return
        if not self.aligned:
            align_timer(self._timer, self.grid.t0_ns, self.grid.T_s_ns, SERVO_PHASE)
            self.aligned = True
            return
        if not self.measured:
            return
        k = self.grid.ticks_reached(time.time_ns())
        if k <= self.last_tick or k < 0:
            return
        self.last_tick = k
        start = (k // self.N) * self.N
        block = self.blocks.get(start)
        if block is None:
            return  # the follower is late: a missed cycle
        (measured,) = self.measured.values()
        if block is END:
            self._end(k, measured)
            return
        for old in [s for s in self.blocks if s < start]:
            del self.blocks[old]
        self._command(k, block, k - start, measured)


class FollowerNode(Node):
    """The path follower's side of the contract: takes the CAM's set-point table
    (setpoints), makes a set-point source of it (make_source) and publishes its blocks,
    one of N = floor(T_p/T_s) points per axis every T_p, on axis_<i>/setpoint stamped
    with the block's first tick.

    Block j goes out one T_p ahead (at (j-1) T_p), so a servo holds it when its tick comes, as a
    CNC's interpolator runs ahead of its axes. Lock-step: the T_p timer runs on /clock; when it
    has fired for tick j*N and the table has arrived, blocks up to j+1 are out, and no tick waits
    for the follower. Realtime: the timer runs on the wall clock and t0 comes from the plant's
    status. After the last block an empty trajectory stamped at the next block start marks
    the end of the path.

    The source is what hexa_cnc.follower.PathFollower is: n_blocks, n_per_block (= N) and
    block(j) -> (t_s (N,), pos_mm (N, 6), vel_mm_s (N, 6)); with SEND_ACCELERATIONS, also
    accelerations(j, j + 1) -> (N, 6) mm/s^2, sent in the blocks.
    """

    NODE_NAME = 'path_follower'
    PARAMS = FOLLOWER_PARAMS
    SEND_ACCELERATIONS = False

    def __init__(self, **kwargs):
        super().__init__(self.NODE_NAME, **kwargs)
        setup_sim_time(self)  # before any timer: how /clock is read (hexa_ros.sim_time)
        self.params = p = declare_all(self, self.PARAMS)
        self.realtime = p['mode'] == 'realtime'
        self.N, self.ticks = periods(p, self.get_name())
        self.source = None
        self.next_block = 0  # the next block to publish
        self.started = not self.realtime
        self._times = [u * self.ticks.T_s_ns for u in range(self.N)]
        self.setup()
        control = qos.control(p['mode'], p['T_p_s'], writer=True)
        self._pubs = {i: self.create_publisher(JointTrajectory, topics.axis_setpoint(i), control) for i in topics.AXES}
        self._sub = self.create_subscription(JointTrajectory, topics.SETPOINTS, self._on_table, qos.TABLE)
        if self.realtime:
            self.create_subscription(String, topics.STATUS, self._on_status, qos.STATUS)
            self._timer = create_timer(self, p['T_p_s'], self._on_realtime_timer)
        else:
            block_grid = TickGrid(T_s_ns=self.ticks.block_ns, block_ticks=1, t0_ns=self.ticks.t0_ns)
            self.loop = TickLoop(block_grid, ready=lambda j: self.source is not None, act=self._publish_ahead)
            self._ticker = TickTimer(self, self.ticks.block_ns, self.loop.fire)

    # -- what a subclass supplies
    def setup(self) -> None:
        """Called once the parameters (self.params) are declared, before any message."""

    def make_source(self, table: Table):
        """The set-point source of the CAM's table (see the class docstring)."""
        raise NotImplementedError(f'{type(self).__name__}.make_source')

    # -- the contract
    def _on_table(self, msg: JointTrajectory) -> None:
        if self.source is not None:
            return
        _, t_ns, position, velocity, accel = conversions.trajectory_arrays(msg)
        source = self.make_source(Table(conversions.seconds(t_ns), position, velocity, accel))
        if source.n_per_block != self.N:
            raise ValueError(
                f'{self.get_name()}: the source makes blocks of {source.n_per_block} ticks, not N={self.N}'
            )
        self.source = source
        if not self.realtime:
            self.loop.last_tick = source.n_blocks
            self.loop.pump()

    def _publish_ahead(self, j: int) -> None:
        """Every block up to j + LOOKAHEAD_BLOCKS (and the end marker) not yet published."""
        while self.next_block <= min(j + LOOKAHEAD_BLOCKS, self.source.n_blocks):
            self._publish_block(self.next_block)
            self.next_block += 1

    def _publish_block(self, j: int) -> None:
        stamp = self.ticks.stamp_ns(j * self.N)
        if j == self.source.n_blocks:  # end of path marker
            for i, pub in self._pubs.items():
                pub.publish(wire.trajectory(stamp, [conversions.LEG_NAMES[i - 1]], [], np.empty((0, 1))))
            return
        _, pos, vel = self.source.block(j)
        acc = self.source.accelerations(j, j + 1) if self.SEND_ACCELERATIONS else None
        for i, pub in self._pubs.items():
            column = slice(i - 1, i)
            pub.publish(
                wire.trajectory(
                    stamp,
                    [conversions.LEG_NAMES[i - 1]],
                    self._times,
                    pos[:, column],
                    vel[:, column],
                    None if acc is None else acc[:, column],
                )
            )

    # -- realtime
    def _on_status(self, msg: String) -> None:
        grid = None if self.started else realtime_grid(json.loads(msg.data), self.N)
        if grid is not None:
            self.ticks = grid
            self.started = True
            self._on_realtime_timer()

    def _on_realtime_timer(self) -> None:
        if not self.started or self.source is None:
            return
        self._publish_ahead((time.time_ns() - self.ticks.t0_ns) // self.ticks.block_ns)


def run(node_class, argv: list[str] | None = None) -> int:
    """A node's main(): one process spinning one node_class (hexa_ros.runtime.node_main: loopback
    environment, scheduling, a bad parameter in one line and exit 2)."""
    return node_main(node_class, argv)
