"""plant: the true machine at T_s, and the owner of /clock in lock-step.

Lock-step (use_sim_time): for tick k it waits until its timer has fired for k and all six
commands stamped k have arrived, moves the axes once (actuators, sensors, timing errors)
and publishes, stamped k, /hexa/joint_states (encoder readings, the servos' feedback) and
/hexa/true_joint_states (true lengths); the tool pose (FKP with the true machine) follows on
/hexa/tool_pose, for each tick of a T_p block once its last tick is stepped (fkp_batch
'block', the default: one stacked Newton call per block, the same bits as one per tick at a
tenth of the cost) or every tick (fkp_batch 'tick'). Only then does /clock advance to k+1.
Before tick 0 it publishes the axes' start lengths stamped k = -1. Six empty commands end
the run: /hexa/status 'done'. An abort marker ends it too, at the tick before: a servo whose
controller aborted the run (hexa_ros.sdk, /hexa/abort) answers its tick with it; 'done' then
names it (ended_by). While waiting it republishes /clock and, after watchdog_s
without progress, reports 'stalled' naming the servos whose commands are missing.

Realtime (wall clock): when every reader has matched it announces t0 (a wall time a little
ahead) on /hexa/status; its T_s timer (phase PLANT_PHASE of the cycle; the servos command at
SERVO_PHASE) then steps tick (now - t0) // T_s with the latest command of each axis, whatever
its stamp (asynchronous axes are real). Missed cycles, per axis: ticks stepped without that
axis' command for the tick (late or absent) plus ticks the plant's own timer skipped. They
go out with 'done' after the last tick of the set-point table. Tool poses are solved on a
worker thread, so an FKP recovery never stalls the T_s loop: the rest pose exactly before the
start, then by continuation from it (Plant.track), since late commands put the machine far
from the CAM's path that seeds a lock-step tick.

Start-up: before it reports ready (tick 0, or t0 in realtime) the plant does the work a first
tick would otherwise stall on, on a start-up thread while its status timer keeps reporting
'waiting' (naming the step): numba's kernels loaded or, with a cold cache, compiled (~13 s,
hexa_plant.kernel_warm_up), then the exact FKP of the start pose (~1 s of msolve; cached by its
input, so the first tick gives the same bits as without it). The final status says how long it
took and how many kernels were compiled.

Every exact FKP of the run (the start pose, each recovery, on whichever thread) is charged to one
msolve budget (hexa_plant.fkp_exact.RUN_BUDGET_S), as a `hexa sim` run's are: a run whose Newton
keeps failing stops instead of spending 30 s per tick. The final status gives what it spent.

The drive takes the servos' commands by its command_interface parameter (position, or velocity
through the axis model of the axis.* parameters: docs/plant.md; when not set, the old servo
parameter's), and the tool pose comes from the FKP solver its fkp parameter names
(hexa_plant.fkp.make_fkp_solver: tracking, newton, exact or module.path:ClassName).

Newton seeds come from the theoretical path on /hexa/nominal_path exactly as
hexa_eval.runner.path_seeds builds them, so the graph and `hexa sim` give the same bits.
Hot streams are raw CDR (hexa_ros.wire)."""

from __future__ import annotations

import json
import threading
import time
from concurrent.futures import ThreadPoolExecutor

import numpy as np
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path
from rclpy.clock import Clock as RclClock
from rclpy.clock import ClockType
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from trajectory_msgs.msg import JointTrajectory

from hexa_common.exceptions import InputError
from hexa_common.limits import AXIS_LIMITS, PLANT_LIMITS, SIM_LIMITS
from hexa_common.timegrid import TickGrid, block_ticks, seconds_to_ns, tick_time_s
from hexa_plant.actuator import AxisLimits, make_axis_model
from hexa_plant.config import load_machine
from hexa_plant.errors import LIMITS as ERROR_LIMITS
from hexa_plant.errors import ErrorModel
from hexa_plant.exceptions import FkpError
from hexa_plant.fkp import make_fkp_solver
from hexa_plant.fkp_exact import MsolveBudget, charged_to
from hexa_plant.kinematics import quaternions_from_matrices
from hexa_plant.plant_model import Plant, command_interface_of
from hexa_plant.seeds import PathSeeds
from hexa_ros import conversions, qos, topics, wire
from hexa_ros.exceptions import ParameterError
from hexa_ros.lockstep import (
    PLANT_PHASE,
    WATCHDOG_S,
    ClockOwner,
    Inbox,
    Stopwatch,
    TickLoop,
    TickTimer,
    align_timer,
    realtime_start_ns,
)
from hexa_ros.params import FRAME_PREFIX, ParamSpec, declare_all, refusal_of
from hexa_ros.runtime import node_main
from hexa_ros.sim_time import setup_sim_time
from hexa_ros.timers import create_timer

STATUS_PERIOD_S = 0.25
STARTUP_KERNELS = 'start-up: loading or compiling the numba kernels'
STARTUP_EXACT = 'start-up: exact FKP of the start pose'
# Realtime: how long the FKP thread may work through its backlog after the last tick without a batch out.
FKP_BACKLOG_LIMIT_S = 60.0
END = 'end'
ABORTED = 'aborted'  # an axis' end marker when its controller aborted the run
FKP_BATCHES = ('block', 'tick')


def _field_specs(prefix, instance, limits):
    """One parameter per field of ``instance`` (its defaults), typed and ranged by its limit row."""
    return [ParamSpec.of(f'{prefix}.{name}', limit, getattr(instance, name)) for name, limit in limits.items()]


PARAMS = (
    [
        ParamSpec.of('machine', SIM_LIMITS['machine'], 'paper', 'built-in machine name or machine YAML path'),
        ParamSpec.of('seed', SIM_LIMITS['seed'], 0, 'seed of every error draw'),
        ParamSpec.of('T_p_s', SIM_LIMITS['T_p_s'], 0.010, 'path-following cycle T_p [s]'),
        ParamSpec.of('T_s_s', SIM_LIMITS['T_s_s'], 0.001, 'servo cycle T_s [s]'),
        ParamSpec.of(
            'servo', SIM_LIMITS['servo'], 'ideal', 'servo law the axes answer to (when command_interface is not set)'
        ),
        ParamSpec.of(
            'command_interface',
            PLANT_LIMITS['command_interface'],
            None,
            "the drive's command: position (the axis is put at it) or velocity (through the axis model); "
            "'' (not set): the servo parameter's (ideal: position, pid: velocity)",
            unset='',
        ),
        ParamSpec.of('fkp', PLANT_LIMITS['fkp'], 'tracking', PLANT_LIMITS['fkp'].help),
        # the node's own (not configuration fields: no core row)
        ParamSpec('expected_readers', 6, 'readers of joint_states to wait for before tick 0', low=0, high=1000),
        ParamSpec('expected_observers', 0, 'readers of tool_pose to wait for before tick 0', low=0, high=1000),
        ParamSpec(
            'watchdog_s', WATCHDOG_S, 'wall seconds without progress that count as a stall', low=0.1, high=3600.0
        ),
        ParamSpec(
            'fkp_batch',
            'block',
            'tool poses solved per T_p block (one stacked Newton call) or per tick',
            choices=FKP_BATCHES,
        ),
        ParamSpec('mode', 'lockstep', 'timing mode', choices=('lockstep', 'realtime')),
        FRAME_PREFIX,  # of the tool pose's frame
    ]
    + _field_specs('errors', ErrorModel(), ERROR_LIMITS)
    + _field_specs('axis', AxisLimits(), AXIS_LIMITS)
)


class PlantNode(Node):
    PARAMS = PARAMS  # --help lists them (hexa_ros.runtime.node_main)

    def __init__(self, **kwargs):
        super().__init__('plant', **kwargs)
        setup_sim_time(self)  # before any timer: how /clock is read (hexa_ros.sim_time)
        self.p = p = declare_all(self, PARAMS)
        self.base_frame = p['frame_prefix'] + conversions.BASE_FRAME
        self.realtime = p['mode'] == 'realtime'
        try:
            self.N = block_ticks(p['T_p_s'], p['T_s_s'])
        except ValueError:
            why = f'ts_s={p["T_s_s"]!r}: must not exceed tp_s={p["T_p_s"]!r} (the servo period exceeds the path period)'
            raise ParameterError(f'{self.get_name()}: {why}') from None
        self.grid = TickGrid.for_run(p['T_p_s'], p['T_s_s'])  # realtime: t0 moves to the start instant
        self.machine = load_machine(p['machine'])
        # command_interface, when set, decides; the old servo parameter only when it is not
        self.command_interface = p['command_interface'] or command_interface_of(None, p['servo'])
        # refused now, one line (hexa_ros.runtime.node_main), not at tick 0, naming the parameter
        try:
            self.errors = ErrorModel(**{k.split('.', 1)[1]: v for k, v in p.items() if k.startswith('errors.')})
            self.axis_limits = AxisLimits(**{k.split('.', 1)[1]: v for k, v in p.items() if k.startswith('axis.')})
            if self.command_interface == 'velocity':
                make_axis_model(self.axis_limits, p['T_s_s'], np.zeros(6))  # the second order's stability
            self.fkp = make_fkp_solver(p['fkp'])  # made once: the plant core gets this one
        except FkpError as exc:
            why = str(exc).removeprefix('fkp: solver: ')
            raise ParameterError(f'{self.get_name()}: fkp={p["fkp"]!r}: {why}') from None
        except InputError as exc:  # a core field's check across fields: the parameter, in SI
            group = 'errors.' if exc.name in ERROR_LIMITS else 'axis.' if exc.name in AXIS_LIMITS else ''
            raise ParameterError(f'{self.get_name()}: {refusal_of(group + exc.name, exc.value, exc.why)}') from None
        except ValueError as exc:
            raise ParameterError(f'{self.get_name()}: {exc}') from None
        self.core = None
        # every exact FKP of the run (start-up, lock-step ticks, the realtime FKP thread) shares one
        # msolve budget, as hexa_eval.runner.simulate's run does (hexa_plant.fkp_exact.RUN_BUDGET_S)
        self.msolve_budget = MsolveBudget()
        self._initial_lengths = None
        self.n_table_ticks = None
        self.path_seeds = None  # hexa_plant.seeds.PathSeeds from /hexa/nominal_path
        self._pending = []  # (k, sampled lengths (6,)) not yet located (fkp_batch 'block')
        self.started = False
        self.done = False
        self.n_stepped = 0
        self.progress = Stopwatch()
        # start-up work off the executor thread, so the status keeps flowing (module docstring)
        self._startup_t0 = time.monotonic()
        self._startup_s = None
        self._startup_step = STARTUP_KERNELS
        self._kernels = {}
        self._startup_error = None
        self._start_known = threading.Event()  # _build: the start pose is known
        self._startup_done = threading.Event()
        # a daemon: a node stopped while it compiles exits at once (numba writes its cache atomically)
        threading.Thread(target=self._start_up, name='hexa_startup', daemon=True).start()
        control = qos.control(p['mode'], p['T_s_s'])
        out = qos.control(p['mode'], p['T_s_s'], writer=True)
        self._pub_js = self.create_publisher(JointState, topics.JOINT_STATES, out)
        self._pub_true = self.create_publisher(JointState, topics.TRUE_JOINT_STATES, out)
        # measured lengths; true lengths at the sampling instant and after the drive (docs/topics.md)
        self._write_measured = wire.JointStateWriter(conversions.LEG_NAMES, 6)
        self._write_true = wire.JointStateWriter(conversions.LEG_NAMES, 6, 6)
        self._pub_pose = self.create_publisher(PoseStamped, topics.TOOL_POSE, out)
        self._pub_status = self.create_publisher(String, topics.STATUS, qos.STATUS)
        self.inbox = Inbox(list(topics.AXES))
        self.latest = {i: None for i in topics.AXES}  # realtime: (tick, value) per axis
        self.late = {i: 0 for i in topics.AXES}  # realtime: ticks stepped without axis i's command
        self.skipped = 0  # realtime: ticks the plant's timer missed
        self._held = {}  # realtime: command each axis holds
        self._fkp_jobs = []  # realtime: pose batches on the FKP thread
        self.aligned = False  # realtime: timer phase set (align_timer)
        self._timed_from = self._timed_to = None  # wall clock of the timed ticks
        self.finishing = False  # last tick stepped, poses may be pending
        self.ended_by = None  # the servos that ended the run before the others (a controller abort)
        self._cmd_subs = [self._command_subscription(i, control) for i in topics.AXES]
        self.create_subscription(JointTrajectory, topics.SETPOINTS, self._on_table, qos.TABLE)
        self.create_subscription(Path, topics.NOMINAL_PATH, self._on_path, qos.TABLE)
        if self.realtime:
            self.clock_owner = None
            self._timer = create_timer(self, p['T_s_s'], self._on_realtime_timer)
        else:
            self.clock_owner = ClockOwner(self, self.grid, qos.CLOCK)
            self.loop = TickLoop(self.grid, ready=self.inbox.has, act=self._step)
            self._ticker = TickTimer(self, self.grid.T_s_ns, self._on_tick)
        steady = RclClock(clock_type=ClockType.STEADY_TIME)
        self._status_timer = create_timer(self, STATUS_PERIOD_S, self._report, clock=steady)

    def destroy_node(self):
        if hasattr(self, '_start_known'):  # not when a parameter was refused in __init__
            self._start_known.set()  # a start-up thread still waiting for the table ends
        return super().destroy_node()

    def _start_up(self) -> None:
        """The start-up thread: the kernels, then (once the table and the path are in) the first pose."""
        try:
            from hexa_plant.kernel_warm_up import warm_up

            self._kernels = warm_up()
            self._start_known.wait()
            if self.core is None:
                return  # destroyed before the run's table came
            self._startup_step = STARTUP_EXACT
            with charged_to(self.msolve_budget):
                if self.realtime:
                    # the rest pose, exactly, as a machine is homed before it runs: the run tracks from there
                    self.core.locate(self._initial_lengths[None], *self._seed([0]))
                else:
                    self.core.solve_start()  # what the first tick solves exactly, cached
            self._startup_s = time.monotonic() - self._startup_t0
        except BaseException as exc:  # raised again on the executor's thread (_started_up)
            self._startup_error = exc
        finally:
            self._startup_done.set()

    def _started_up(self) -> bool:
        """Whether the start-up work is done; a failure in it is raised here, on the executor's
        thread, so the node stops with it."""
        if self._startup_error is not None:
            raise self._startup_error
        return self._startup_done.is_set()

    def _command_subscription(self, i: int, control):
        # Missed cycles are counted from the stamps, not from deadline-missed events: taking QoS
        # events under the EventsExecutor deadlocked a realtime run here (the executor thread,
        # holding the GIL, blocked in EventHandler.take_data while the middleware's event thread
        # waited for it), and the stamps say more anyway (which tick, late or absent).
        return self.create_subscription(JointState, topics.axis_command(i), self._on_command(i), control, raw=True)

    # -- start: the table's first lengths and the path's seeds, then the reader gate
    def _on_table(self, msg: JointTrajectory) -> None:
        if self._initial_lengths is None:
            self._initial_lengths = conversions.trajectory_arrays(msg)[2][0]
            self.n_table_ticks = (len(msg.points) - 1) * self.N
            self._build()

    def _on_path(self, msg: Path) -> None:
        if self.path_seeds is None and msg.poses:
            # Newton seeds: the theoretical path exactly as published (hexa_eval.runner.path_seeds).
            stamps, positions, quaternions = zip(*(conversions.pose_arrays(p) for p in msg.poses))
            self.path_seeds = PathSeeds(np.array(stamps, dtype=np.int64), np.array(positions), np.array(quaternions))
            self._build()

    def _build(self) -> None:
        if self.core is not None or self._initial_lengths is None or self.path_seeds is None:
            return
        p = self.p
        start_p, start_R = self.path_seeds.start()
        self.core = Plant(
            self.machine,
            self.errors,
            p['seed'],
            p['T_s_s'],
            start_position_mm=start_p,
            start_R=start_R,
            initial_lengths_mm=self._initial_lengths,
            command_interface=self.command_interface,
            axis=self.axis_limits,
            fkp=self.fkp,
        )
        if self.realtime:
            self._fkp_worker = ThreadPoolExecutor(max_workers=1, thread_name_prefix='hexa_fkp')
        # The first pose needs the exact solver (~1 s of msolve): on the start-up thread, after the
        # kernels. Realtime solves the rest pose; lock-step its first tick's exact solve, like hexa sim.
        self._start_known.set()

    def _gate_open(self) -> bool:
        return (
            self._started_up()
            and self.core is not None
            and all(s.get_publisher_count() >= 1 for s in self._cmd_subs)
            and self._pub_js.get_subscription_count() >= self.p['expected_readers']
            and self._pub_pose.get_subscription_count() >= self.p['expected_observers']
            # the observers (evaluator, recorder) read the set-point blocks too: block 0 goes out at
            # tick 0 on a volatile stream, so a bag whose recorder had not subscribed yet missed it
            and all(
                self.count_subscribers(topics.axis_setpoint(i)) >= self.p['expected_observers'] for i in topics.AXES
            )
        )

    def _start(self) -> None:
        if self.realtime:
            self.grid = TickGrid(self.grid.T_s_ns, self.N, realtime_start_ns(time.time_ns(), self.grid.block_ns))
        self.started = True
        self.progress.touch()
        self._pub_js.publish(wire.joint_state(self.grid.stamp_ns(-1), conversions.LEG_NAMES, self._initial_lengths))
        if not self.realtime:
            self.clock_owner.publish(0)

    # -- the tick
    def _on_command(self, i: int):
        reader = wire.JointStateReader()

        def on_command(data: bytes) -> None:
            stamp, names, position, velocity, _ = reader.read(data)
            if not position:  # the end of the path, or of the run by the controller's abort
                value = ABORTED if tuple(names) == (topics.ABORT_MARKER,) else END
            else:
                value = (position[0], velocity[0] if velocity else 0.0)
            k = self.grid.tick(stamp)
            if self.realtime:
                self.latest[i] = (k, value)
                return
            self.inbox.put(k, i, value)
            self.loop.pump()

        return on_command

    def _on_tick(self, now_ns: int) -> bool:
        return self.started and self.loop.fire(now_ns)

    def _seed(self, ks):
        """Seeds at ticks ks: the path at each tick's instant (elementwise, so the same bits as
        hexa sim's whole-run seeds)."""
        ks = np.asarray(ks)
        t_s = tick_time_s(ks // self.N, ks % self.N, self.p['T_p_s'], self.p['T_s_s'])
        return self.path_seeds.at(seconds_to_ns(t_s))

    def _move(self, k: int, pos, vel) -> None:
        """Axes and sensors for tick k, then what the observers read (_observe)."""
        self._observe(k, self._move_axes(k, pos, vel))

    def _move_axes(self, k: int, pos, vel):
        """Axes and sensors for tick k; publishes the measurement (the servos' input)."""
        motion = self.core.move(pos, vel)
        self._pub_js.publish(self._write_measured.write(self.grid.stamp_ns(k), motion.measured_mm[0].tolist()))
        return motion

    def _observe(self, k: int, motion) -> None:
        """True lengths for tick k; the pose follows per block or per tick (observers only)."""
        true = motion.sampled_mm[0].tolist() + motion.actual_mm[0].tolist()
        self._pub_true.publish(self._write_true.write(self.grid.stamp_ns(k), true))
        self._pending.append((k, motion.sampled_mm[0]))
        self.n_stepped += 1
        if self.n_stepped == self.N + 1:
            # the tick rate is timed from here: the first block holds start-up (the exact first pose)
            self._timed_from = time.monotonic()
        if self.p['fkp_batch'] == 'tick' or k % self.N == self.N - 1:
            self._locate()

    def _locate(self) -> None:
        """Tool poses of the pending ticks. Realtime: on the FKP thread, in order, so a slow solve
        (an exact recovery) never holds up the T_s loop; the core's axis and pose states are apart."""
        if not self._pending:
            return
        pending, self._pending = self._pending, []
        if self.realtime:
            self._fkp_jobs.append(self._fkp_worker.submit(self._publish_poses, pending))
        else:
            self._publish_poses(pending)

    def _publish_poses(self, pending) -> None:
        ks = [k for k, _ in pending]
        lengths = np.array([s for _, s in pending])
        with charged_to(self.msolve_budget):  # an exact recovery: on the run's one budget
            # realtime: late commands leave the machine off the CAM's path, so it is followed by
            # continuation from its rest pose (Plant.track), not seeded from the path
            located = self.core.track(lengths) if self.realtime else self.core.locate(lengths, *self._seed(ks))
        position, R = located.position_mm, located.R
        self.progress.touch()  # an FKP backlog shrinking is progress (watchdog)
        q = quaternions_from_matrices(R)
        for j, k in enumerate(ks):
            self._pub_pose.publish(wire.pose_stamped(self.grid.stamp_ns(k), position[j], q[j], self.base_frame))

    def _step(self, k: int) -> None:
        cmds = self.inbox.pop(k)
        values = [cmds[i] for i in topics.AXES]
        if END in values or ABORTED in values:
            if ABORTED in values:  # a controller's abort: the run ends here
                self.ended_by = [f'servo_{i}' for i, v in cmds.items() if v is ABORTED]
            elif values.count(END) != len(values):
                early = [f'servo_{i}' for i, v in cmds.items() if v is END]
                raise RuntimeError(f'tick {k}: {", ".join(early)} ended the path before the others')
            self._finish()
            self.loop.last_tick = k - 1
            return
        pos, vel = zip(*values)  # (position, velocity) per axis
        motion = self._move_axes(k, pos, vel)
        # The next tick as soon as the servos have their input: what only the observers read
        # (true lengths, a block's poses and its FKP) is not in the barrier, and one process per
        # node overlaps it with the servos' next tick.
        self.clock_owner.publish(k + 1)
        self._observe(k, motion)
        self.progress.touch()

    def _on_realtime_timer(self) -> None:
        if not self.started or self.done or self.finishing:
            return
        if not self.aligned:
            align_timer(self._timer, self.grid.t0_ns, self.grid.T_s_ns, PLANT_PHASE)
            self.aligned = True
            return
        k = self.grid.ticks_reached(time.time_ns())
        if k < 0 or k < self.n_stepped + self.skipped:
            return
        last = self.n_stepped + self.skipped  # the tick after the last one handled
        if k >= self.n_table_ticks:
            self.skipped += max(0, self.n_table_ticks - last)
            self._finish()
            return
        self.skipped += k - last
        pos, vel = np.empty(6), np.empty(6)
        for i in topics.AXES:
            got = self.latest[i]
            # an axis that has not answered yet, or ended, holds the table's start / its last command
            value = None if got is None else got[1]
            if got is None or got[0] != k:
                self.late[i] += 1  # this axis' command for k is not in: a missed cycle
            if value is None or value in (END, ABORTED):
                value = self._held.get(i, (self._initial_lengths[i - 1], 0.0))
            self._held[i] = value
            pos[i - 1], vel[i - 1] = value
        self._move(k, pos, vel)
        self.progress.touch()

    def _finish(self) -> None:
        """The last tick is stepped; 'done' once every pose is out. Realtime: the FKP thread may
        still be working (exact recoveries take ~1 s each), so the status timer keeps reporting
        'running' with the backlog and sends 'done' when it is empty."""
        self._locate()
        self._timed_to = time.monotonic()
        self.finishing = True
        if self.clock_owner is not None:
            self.clock_owner.finish()
        self._complete_if_posed()

    def _fkp_backlog(self) -> int:
        return sum(not job.done() for job in self._fkp_jobs)

    def _complete_if_posed(self) -> None:
        if self.finishing and not self.done and self._fkp_backlog() == 0:
            for job in self._fkp_jobs:
                job.result()  # re-raises an FKP thread failure here
            self.done = True
            self._report(final=True)

    # -- status and watchdog
    def _waiting_for(self) -> list[str]:
        startup = (
            []
            if self._startup_s is not None
            else [f'its {self._startup_step} ({time.monotonic() - self._startup_t0:.0f} s so far)']
        )
        if self.core is None:
            tables = ', '.join(self.resolve_topic_name(t) for t in (topics.SETPOINTS, topics.NOMINAL_PATH))
            return [f'cam ({tables})'] + startup
        if startup:
            return startup
        if not self.started:
            out = [f'servo_{i}' for i, s in zip(topics.AXES, self._cmd_subs) if s.get_publisher_count() < 1]
            for pub, want, what in (
                (self._pub_js, self.p['expected_readers'], topics.JOINT_STATES),
                (self._pub_pose, self.p['expected_observers'], topics.TOOL_POSE),
            ):
                n = pub.get_subscription_count()
                if n < want:
                    out.append(f'{want - n} reader(s) of {what}')
            return out
        if self.realtime:
            return []
        return [f'servo_{i}' for i in self.inbox.missing(self.loop.next_tick)]

    def missed_cycles(self) -> dict:
        """Realtime: per axis, the servo cycles not applied on time: ticks stepped with an older
        command of that axis (late or absent) plus the ticks the plant's own timer skipped."""
        return {f'servo_{i}': self.late[i] + self.skipped for i in topics.AXES}

    def _report(self, final: bool = False) -> None:
        if not self.started and not self.done and self._gate_open():
            self._start()
        if not final:
            self._complete_if_posed()
        if self.done and not final:
            return
        doc = {
            'node': self.get_name(),
            'mode': self.p['mode'],
            't0_ns': self.grid.t0_ns,
            'T_s_ns': self.grid.T_s_ns,
            'fkp_fallbacks': 0 if self.core is None else int(self.core.fallbacks),
        }
        if final:
            doc.update(
                state='done',
                n_ticks=self.n_stepped,
                startup_s=round(self._startup_s, 3),
                kernels_compiled=sorted(k for k, v in self._kernels.items() if v == 'compiled'),
                msolve_calls=self.msolve_budget.calls,
                msolve_s=round(self.msolve_budget.spent_s, 3),
                ended_by=self.ended_by,
            )
            if self._timed_from is not None:  # wall time of the ticks after the first block
                doc.update(
                    ticks_timed=self.n_stepped - self.N - 1, ticking_wall_s=round(self._timed_to - self._timed_from, 6)
                )
            if self.realtime:
                doc.update(
                    missed_cycles=self.missed_cycles(), plant_skipped=self.skipped, ticks_planned=self.n_table_ticks
                )
        else:
            # before tick 0 the launcher's start-up limit applies; after it, the watchdog
            idle = self.progress.idle_s()
            # realtime: after the last tick the FKP thread may still be solving (an exact recovery
            # takes ~1 s); that gets a longer limit than a tick does
            limit = FKP_BACKLOG_LIMIT_S if self.finishing and self._fkp_backlog() else self.p['watchdog_s']
            state = ('stalled' if idle > limit else 'running') if self.started else 'waiting'
            tick = self.n_stepped + self.skipped if self.realtime else self.loop.next_tick
            doc.update(state=state, tick=tick, idle_s=round(idle, 3), waiting_for=self._waiting_for())
            if self.started and self.realtime:
                doc.update(n_ticks_planned=self.n_table_ticks, fkp_backlog=self._fkp_backlog())
        self._pub_status.publish(String(data=json.dumps(doc)))


def main(argv=None) -> int:
    return node_main(PlantNode, argv)


if __name__ == '__main__':
    raise SystemExit(main())
