"""linuxcnc_bridge: the real LinuxCNC 2.9 as the run's controller (controller profile linuxcnc-real).

In the graph it replaces the path follower and the six servos: it runs the run's task, written as
G-code (hexa_cam.gcode_writer), through a headless LinuxCNC configured for the believed machine
(hexa_cnc.linuxcnc_real: genhexkins on its joints, its leg limits, servo period T_s) and publishes
the six joint position commands of every LinuxCNC servo period on /hexa/axis_<i>/command, the
servos' topics and wire format (sensor_msgs/JointState, one joint, position m and velocity m/s),
stamped with LinuxCNC's servo time counted from the start of its motion: the last servo period at
rest before LinuxCNC moves (its interpreter's and planner's start-up latency dropped, as the nominal
task starts moving at t = 0) is tick 0, or tick `shift` when that period reached the node too late
for tick 0 (the ticks by which it came after t0, plus a margin): t0 + (index - origin + shift) T_s.

Realtime only (LinuxCNC keeps wall-clock time). Start-up: LinuxCNC is started and homed at the
task's start pose on a worker thread; only then are the six command publishers created, so the
plant (which waits for a publisher on every command topic) announces t0 on /hexa/status once
LinuxCNC is ready to run. The program is started lead_s before t0 and its samples are buffered:
the node's T_s timer (the servos' phase of the cycle) publishes the sample of tick k when tick k
comes, as a servo commands its tick (the plant applies the latest command it has). The run is as
long as the CAM's set-point table (/hexa/setpoints, what the plant and the evaluator count):
LinuxCNC's stream is cut there, or held at its last sample (the machine at rest) up to there. The
same samples, in T_p blocks, go out on /hexa/axis_<i>/setpoint as the follower's blocks would (the
evaluator's following-error stream, the bag's record of the whole joint stream), with the empty
end-of-path block; after the last tick an empty command on each axis ends the path, and LinuxCNC
is shut down. A LinuxCNC error (a following error, a kinematics
error) is logged in LinuxCNC's words and ends the stream the same way; LinuxCNC stopping, Ctrl-C
and the node's destruction all close the session, which leaves no process, no shared memory, no
lock file and no port behind.
"""

from __future__ import annotations

import json
import tempfile
import threading
import time
from pathlib import Path

import numpy as np
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from trajectory_msgs.msg import JointTrajectory

from hexa_cnc.follower import samples_per_interval
from hexa_cnc.linuxcnc_real.config import check_orientation_convention
from hexa_common.limits import SIM_LIMITS
from hexa_common.timegrid import TickGrid
from hexa_ros import conversions, qos, topics, wire
from hexa_ros.lockstep import SERVO_PHASE, align_timer
from hexa_ros.params import ParamSpec, declare_all
from hexa_ros.runtime import node_main
from hexa_ros.timers import create_timer

PARAMS = [
    ParamSpec.of('task', SIM_LIMITS['task'], 'paper-line', 'built-in task name or task/G-code file path'),
    ParamSpec.of('machine', SIM_LIMITS['machine'], 'paper', 'the machine the CNC believes in (name or YAML)'),
    ParamSpec.of(
        'feed_m_min', SIM_LIMITS['feed_m_min'], None, "feedrate override [m/s] (0: the task's own)", unset=0.0
    ),
    ParamSpec.of('T_p_s', SIM_LIMITS['T_p_s'], 0.010, 'block period T_p [s] of the set-point blocks'),
    ParamSpec.of('T_s_s', SIM_LIMITS['T_s_s'], 0.001, 'servo cycle T_s [s] (LinuxCNC SERVO_PERIOD)'),
    ParamSpec('planner_json', '{}', 'the profile planner mapping (JSON; hexa_cnc.linuxcnc_real.config)'),
    ParamSpec('lead_s', 0.2, 'the program starts this long before t0 [s]', low=0.0, high=0.45),
    ParamSpec('mode', 'realtime', 'timing mode (LinuxCNC keeps wall-clock time)', choices=('realtime',)),
]


#: A sample is published this many ticks after the tick at which the first one arrived, at least (a
#: stream that starts late is delayed as a whole rather than missing every cycle).
ARRIVAL_MARGIN_TICKS = 20
POLL_S = 0.05  # how often the executor's thread looks at the worker (errors, LinuxCNC homed)


class LinuxcncBridge(Node):
    PARAMS = PARAMS  # --help lists them (hexa_ros.runtime.node_main)

    def __init__(self, **kwargs):
        super().__init__('linuxcnc_bridge', **kwargs)
        from hexa_cam.gcode_writer import write_gcode
        from hexa_cam.task import load_task
        from hexa_plant.config import load_machine

        p = declare_all(self, PARAMS)
        self.p = p
        self.N = samples_per_interval(p['T_p_s'], p['T_s_s'])
        self.grid = TickGrid.from_periods(p['T_s_s'], self.N)
        self.task = load_task(p['task'], feed_m_min=p['feed_m_min'] or None)
        self.machine = load_machine(p['machine'])
        try:
            self.planner = json.loads(p['planner_json'])
        except json.JSONDecodeError as exc:
            raise ValueError(f'planner_json: not JSON: {exc}') from None
        check_orientation_convention(self.task)  # genhexkins reads A/B/C its own way
        self._tmp = tempfile.TemporaryDirectory(prefix='hexa-bridge-')
        self.program = write_gcode(self.task, Path(self._tmp.name) / f'{self.task.name}.ngc')
        self.session = None
        self.t0_ns = None
        self.n_ticks = None  # the CAM table's ticks: the run's length
        self.error: BaseException | None = None
        self.abort = None
        self._rows: list[list[float]] = []  # LinuxCNC's samples, by servo period (the worker appends)
        self.origin = None  # LinuxCNC's last servo period at rest before it moves: tick `shift`
        self.shift = None  # 0 when the lead covered LinuxCNC's start-up, else the ticks it came late by
        self._stream_done = False  # the worker has every sample it will get
        self.last_tick = -1  # the last tick commanded
        self.next_block = 0  # the next set-point block to publish
        self.ended = False
        self.aligned = False
        self._cmd_pubs = []
        self._block_pubs = []
        self._writers = [wire.JointStateWriter([conversions.LEG_NAMES[i]], 1, 1) for i in range(6)]
        self._times = [u * self.grid.T_s_ns for u in range(self.N)]
        self._ready = threading.Event()
        self._go = threading.Event()
        self._stop = threading.Event()
        self.create_subscription(String, topics.STATUS, self._on_status, qos.STATUS)
        self.create_subscription(JointTrajectory, topics.SETPOINTS, self._on_table, qos.TABLE)
        self._worker = threading.Thread(target=self._work, name='linuxcnc-session', daemon=True)
        self._worker.start()
        self._poll = create_timer(self, POLL_S, self._on_poll)
        self._timer = create_timer(self, p['T_s_s'], self._on_realtime_timer)

    # -- the session, on its worker thread
    def _work(self):
        from hexa_cnc.exceptions import ControllerAbort
        from hexa_cnc.linuxcnc_real.session import LinuxcncSession

        start = self.task.evaluate(0.0)
        try:
            self.session = LinuxcncSession(
                self.machine,
                T_s_s=self.p['T_s_s'],
                home_position_mm=start.position_mm[0],
                home_rotation=start.R[0],
                profile=self.planner,
            )
            with self.session:
                self.session.prepare()
                self.session.open(self.program)
                self._ready.set()
                while not self._go.wait(0.05):
                    if self._stop.is_set():
                        return
                delay_s = (self.t0_ns - time.time_ns()) / 1e9 - self.p['lead_s']
                if delay_s > 0:
                    time.sleep(delay_s)
                try:
                    for _, joints in self.session.run(self.program):
                        self._rows.extend(joints.tolist())  # list.extend: atomic for the timer's reads
                        if self.origin is None:
                            moving = np.flatnonzero(np.any(np.array(self._rows) != self._rows[0], axis=1))
                            if moving.size:
                                # LinuxCNC moves from here: its period before is tick `shift` of the run
                                self.shift = max(0, self.grid.ticks_reached(time.time_ns()) + ARRIVAL_MARGIN_TICKS)
                                self.origin = int(moving[0]) - 1
                        if self._stop.is_set():
                            return
                except ControllerAbort as exc:
                    self.abort = exc
                    self.get_logger().error(f'LinuxCNC aborted the run: {exc.code}: {exc.message}')
        except BaseException as exc:  # raised again on the executor's thread (_on_poll)
            self.error = exc
        finally:
            if self.origin is None:  # no motion at all: the stream as it came
                self.shift, self.origin = 0, 0
            self._stream_done = True
            self._ready.set()

    # -- the executor's thread
    def _on_poll(self):
        if self.error is not None:
            raise self.error
        if self._ready.is_set() and not self._cmd_pubs and self.session is not None:
            # LinuxCNC is homed: now the plant may see the command publishers and start
            T_s, T_p = self.p['T_s_s'], self.p['T_p_s']
            self._cmd_pubs = [
                self.create_publisher(JointState, topics.axis_command(i), qos.control('realtime', T_s, writer=True))
                for i in topics.AXES
            ]
            self._block_pubs = [
                self.create_publisher(
                    JointTrajectory, topics.axis_setpoint(i), qos.control('realtime', T_p, writer=True)
                )
                for i in topics.AXES
            ]

    def _on_table(self, msg: JointTrajectory) -> None:
        if self.n_ticks is None:
            self.n_ticks = (len(msg.points) - 1) * self.N

    def _on_status(self, msg: String) -> None:
        doc = json.loads(msg.data)
        if self.t0_ns is None and doc.get('state') in ('running', 'done') and doc.get('mode') == 'realtime':
            self.t0_ns = int(doc['t0_ns'])
            self.grid = TickGrid(int(doc['T_s_ns']), self.N, self.t0_ns)
            self._go.set()

    def _row(self, k: int):
        """LinuxCNC's sample for tick k (its servo period origin + k - shift; before that the machine at
        rest where it was homed; past the end of its stream, its last, at rest); None: not in yet."""
        rows = self._rows
        if k < 0 or self.origin is None or not rows:
            return None
        k = self.origin + max(0, k - self.shift)
        if k < len(rows):
            return rows[k]
        if self._stream_done and rows:
            return rows[-1]
        return None

    def _on_realtime_timer(self) -> None:
        if self.t0_ns is None or self.ended or not self._cmd_pubs or self.n_ticks is None:
            return
        if not self.aligned:
            align_timer(self._timer, self.grid.t0_ns, self.grid.T_s_ns, SERVO_PHASE)
            self.aligned = True
            return
        k = self.grid.ticks_reached(time.time_ns())
        if k <= self.last_tick or k < 0:
            return
        self._publish_blocks()
        if k >= self.n_ticks:
            self._end()
            return
        row = self._row(k)
        if row is None:
            return  # LinuxCNC's sample is not in: a missed cycle (the plant counts it)
        self.last_tick = k
        previous = self._row(k - 1) if k > 0 else None
        stamp = self.grid.stamp_ns(k)
        T_s = self.p['T_s_s']
        for i in range(6):
            v = 0.0 if previous is None else (row[i] - previous[i]) / T_s
            self._cmd_pubs[i].publish(self._writers[i].write(stamp, (row[i], v)))

    def _publish_blocks(self):
        """Every T_p block whose samples are in (the end-of-path marker after the last)."""
        n_blocks = self.n_ticks // self.N
        T_s = self.p['T_s_s']
        while self.next_block <= n_blocks:
            b = self.next_block
            stamp = self.grid.stamp_ns(b * self.N)
            if b == n_blocks:
                for i, pub in enumerate(self._block_pubs):
                    pub.publish(wire.trajectory(stamp, [conversions.LEG_NAMES[i]], [], np.empty((0, 1))))
            else:
                rows = [self._row(k) for k in range(b * self.N - 1, (b + 1) * self.N)]
                if rows[-1] is None:
                    return
                rows[0] = rows[0] if rows[0] is not None else rows[1]  # before tick 0: at rest
                pos = np.array(rows[1:])
                vel = np.diff(np.array(rows), axis=0) / T_s
                for i, pub in enumerate(self._block_pubs):
                    pub.publish(
                        wire.trajectory(
                            stamp, [conversions.LEG_NAMES[i]], self._times, pos[:, i : i + 1], vel[:, i : i + 1]
                        )
                    )
            self.next_block += 1

    def _end(self):
        self._stream_done = True  # what LinuxCNC has not sent by now is the machine at rest: blocks complete
        self._publish_blocks()
        stamp = self.grid.stamp_ns(self.n_ticks)
        for i, pub in enumerate(self._cmd_pubs):
            pub.publish(wire.joint_state(stamp, [conversions.LEG_NAMES[i]], ()))
        self.ended = True
        self._stop.set()  # LinuxCNC's samples past the table are not needed: the session closes

    def on_stop(self, executor=None):
        self._stop.set()
        self._worker.join(timeout=30.0)
        if self.session is not None:
            self.session.close()  # idempotent; the worker's with-block normally did it

    def destroy_node(self):
        self.on_stop()
        self._tmp.cleanup()
        super().destroy_node()


def main(argv=None) -> int:
    return node_main(LinuxcncBridge, argv)


if __name__ == '__main__':
    raise SystemExit(main())
