"""The in-process simulator (timing mode ``offline``): the whole CNC chain in one process.

It chains the same core objects the nodes wrap, in the order the graph runs them:

  CAM      task -> set-point table L_i(k T_p) (nominal machine) and theoretical path
  follower block k: the N = floor(T_p/T_s) interpolated set-points of interval k (the controller
           profile's set-point source, hexa_cnc.controller)
  servo    per tick: the profile's servo law (ideal, PID on the measured length, ...); an abort
           by the controller (a following error) ends the run as a result
  plant    per tick: axes, sensors, timing errors; FKP with the true machine
  eval     per tick errors against the theoretical pose at the same time; summary

Where nothing feeds back (ideal servo) the ticks are processed as stacks; the plant
guarantees stack and tick-by-tick results are bit-identical. Poses leave the plant as
quaternions, as they do in geometry_msgs/Pose, so the graph and this runner evaluate
the very same numbers.

Units: messages carry metres (REP 103), the core millimetres, so every length, speed or
acceleration the graph sends to another process arrives rounded by mm -> m -> mm
(hexa_common.units.through_wire_mm, ~1 value in 100 moves by an ulp). The runner rounds its
values at exactly those seams, on the stacked arrays, so it computes on the graph's floats:
the CAM's table (/setpoints: the follower's input, the plant's start lengths), the nominal
path (/nominal_path: the plant's seeds), the set-point blocks (axis_<i>/setpoint: the servos'
and the evaluator's input), the commands (axis_<i>/command: the plant's input), the
measurements (/joint_states, the start lengths at tick -1 included: the servos' and the
evaluator's input), the true lengths and the tool pose (the evaluator's input). What stays
inside a process is not rounded: the plant locates the tool from its own true lengths.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field

import numpy as np

from hexa_cam.feed_plan import auto_feed
from hexa_cam.setpoints import SetpointTable, TheoreticalPath, check_task, setpoint_table, theoretical_path
from hexa_cam.task import Task, load_task
from hexa_cnc.controller import ControllerProfile, command_interface, load_profile, servo_law, setpoint_source
from hexa_cnc.exceptions import ControllerAbort
from hexa_cnc.servo import IdealServo
from hexa_common.limits import check_fields
from hexa_common.timegrid import seconds_to_ns, tick_time_s
from hexa_common.units import through_wire_mm
from hexa_eval.exceptions import MetricsError
from hexa_eval.inputs import AXIS_LIMITS, GAIN_LIMITS, SIM_LIMITS, InputError, check_allocation, cross_check
from hexa_eval.metrics import Summary, SummaryAccumulator, TickErrors, summarize, tick_errors
from hexa_plant.actuator import AxisLimits
from hexa_plant.config import Machine, load_machine
from hexa_plant.errors import ErrorModel
from hexa_plant.fkp_exact import run_budget
from hexa_plant.kinematics import ikp, matrices_from_quaternions, quaternions_from_matrices
from hexa_plant.plant_model import Plant
from hexa_plant.seeds import PathSeeds

SERVO_MODES = ('ideal', 'pid')
#: T_p blocks simulated and evaluated at a time when a run streams (simulate(keep_ticks=False)):
#: 512 blocks are 5,120 ticks at T_p 10 ms, T_s 1 ms, ~7 MB of per-tick arrays in flight,
#: whatever the task's length.
STREAM_BLOCKS = 512


@dataclass(frozen=True)
class PidGains:
    """Position loop with velocity feed-forward; the defaults suit the default AxisLimits."""

    kp_1_s: float = 300.0
    ki_1_s2: float = 0.0
    kd: float = 0.0
    kff: float = 1.0

    def __post_init__(self):
        check_fields(self, GAIN_LIMITS)


@dataclass(frozen=True)
class SimConfig:
    """Everything that defines one run. Times in seconds, feed in m/min, lengths in mm."""

    task: str = 'paper-line'
    machine: str = 'paper'
    order: int = 3
    T_p_s: float = 0.010
    T_s_s: float = 0.001
    feed_m_min: float | str | None = None  # None: the task's own; 'auto' or 'auto:F': hexa_cam.feed_plan
    errors: ErrorModel = field(default_factory=ErrorModel)
    seed: int = 0
    servo: str = 'ideal'
    gains: PidGains = field(default_factory=PidGains)
    axis: AxisLimits = field(default_factory=AxisLimits)
    T_c_s: float | None = None  # None: the task's (or T_p)
    chord_mm: float | None = None  # None: the task's
    derivatives: str = 'analytic'  # or 'finite': what a CNC given positions only would do
    accel_max_mm_s2: float | None = None  # order 21 with a set acceleration
    tolerance_um: float = 10.0
    controller_machine: str | None = None  # the CNC's model (CAM IKP); None: the nominal machine
    controller: str = 'paper'  # the controller profile (hexa_cnc.controller): built-in name or YAML
    fkp: str = 'tracking'  # the plant's FKP solver (hexa_plant.fkp.make_fkp_solver): built-in or module:Class
    interpreter: str = 'hexa'  # G-code front end: 'hexa' (hexa_cam.gcode) or 'linuxcnc' (LinuxCNC's own)
    ini: str | None = None  # the LinuxCNC INI of interpreter 'linuxcnc' ([RS274NGC] settings)

    def __post_init__(self):
        # Every field within hexa_eval.inputs.SIM_LIMITS (coerced to its declared type), the groups
        # of the right type and within theirs. Relations between fields (T_s <= T_p) are checked by
        # prepare(): a sweep may combine values that fail together, and records those runs as failed.
        auto, programmed = auto_feed(self.feed_m_min)  # 'auto' / 'auto:F': hexa_cam.feed_plan
        if auto:
            if programmed is not None:
                SIM_LIMITS['feed_m_min'].coerce('feed_m_min', programmed)
            check_fields(self, {k: v for k, v in SIM_LIMITS.items() if k != 'feed_m_min'})
        else:
            check_fields(self, SIM_LIMITS)
        for name, kind in (('errors', ErrorModel), ('gains', PidGains), ('axis', AxisLimits)):
            if not isinstance(getattr(self, name), kind):
                raise InputError(name, getattr(self, name), f'must be a {kind.__name__}')
        check_fields(self.axis, AXIS_LIMITS)

    def replace(self, **changes) -> 'SimConfig':
        """Change fields; error magnitudes may be given by their ErrorModel names too."""
        errors = {k: changes.pop(k) for k in list(changes) if k in ErrorModel.__dataclass_fields__}
        gains = {k: changes.pop(k) for k in list(changes) if k in PidGains.__dataclass_fields__}
        axis = {k: changes.pop(k) for k in list(changes) if k in AxisLimits.__dataclass_fields__}
        unknown = set(changes) - set(self.__dataclass_fields__)
        if unknown:
            raise ValueError(f'unknown setting(s) {", ".join(sorted(unknown))}')
        # Groups first, then one replace: the cross-field checks see the final values only.
        if errors:
            changes['errors'] = changes.get('errors', self.errors).replace(**errors)
        if gains:
            changes['gains'] = dataclasses.replace(changes.get('gains', self.gains), **gains)
        if axis:
            axis = {k: AXIS_LIMITS[k].coerce(k, v) for k, v in axis.items()}  # before AxisLimits' own check
            changes['axis'] = dataclasses.replace(changes.get('axis', self.axis), **axis)
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, doc: dict) -> 'SimConfig':
        if not isinstance(doc, dict):
            raise InputError('config', doc, 'must be a mapping of SimConfig fields')
        doc = dict(doc)
        for name, kind in (('errors', ErrorModel), ('gains', PidGains), ('axis', AxisLimits)):
            group = doc.get(name, {})
            if not isinstance(group, dict):
                raise InputError(name, group, f'must be a mapping of {kind.__name__} fields')
            unknown = set(group) - set(kind.__dataclass_fields__)
            if unknown:
                raise InputError(name, group, f'unknown field(s) {", ".join(sorted(map(str, unknown)))}')
            if kind is AxisLimits:
                group = {k: AXIS_LIMITS[k].coerce(k, v) for k, v in group.items()}
            doc[name] = kind(**group)
        unknown = set(doc) - set(cls.__dataclass_fields__)
        if unknown:
            raise InputError('config', doc, f'unknown field(s) {", ".join(sorted(map(str, unknown)))}')
        return cls(**doc)


@dataclass
class Prepared:
    """The CAM's and the CNC's view of a run, shared by the runner and the nodes."""

    config: SimConfig
    task: Task
    machine: Machine
    table: SetpointTable
    theoretical: TheoreticalPath
    follower: object  # the profile's set-point source (hexa_cnc.follower.PathFollower's interface)
    profile: ControllerProfile | None = None
    command_interface: str = 'position'  # what the profile's law drives (the plant's drive); external: position

    @property
    def n_ticks(self) -> int:
        return self.follower.n_blocks * self.follower.n_per_block


def prepare(config: SimConfig) -> Prepared:
    if config.servo not in SERVO_MODES:
        raise ValueError(f'servo must be one of {SERVO_MODES}, got {config.servo!r}')
    cross_check(config)
    profile = load_profile(config.controller)  # a bad profile is refused before any work
    from hexa_cam.feed_plan import planned

    auto, programmed = auto_feed(config.feed_m_min)
    task = load_task(
        config.task,
        feed_m_min=programmed if auto else config.feed_m_min,
        interpreter=config.interpreter,
        ini=config.ini,
    )
    machine = load_machine(config.machine)
    # feed auto (the run's, or the task's own `feed: auto`): the highest feed the legs hold, never
    # above the programmed F ('auto:F' or the task's)
    plan = planned(task, machine, auto)
    if plan is not None and profile.setpoints == 'cartesian_planner':
        raise InputError(
            'feed_m_min',
            config.feed_m_min,
            f'feed auto times the CAM table; controller {profile.name} plans its own feed (its Cartesian planner)',
        )
    task = plan.task if plan is not None else task
    check_allocation(config, task.duration_s, _arcs(task), T_c_s=config.T_c_s or task.T_c_s, chord_mm=task.chord_mm)
    if not any(task.cutting):
        # the summary is taken over the cutting ticks: say so now, not after the run
        raise MetricsError(
            f'{task.source}: no cutting move to evaluate (every move is a rapid, G0): '
            'the surface finish is taken over cutting moves only'
        )
    check_task(task, machine)
    # The CNC computes its tables with the machine it believes in (an identified one after a
    # calibration); the plant keeps building the true machine from the nominal one.
    cam_machine = load_machine(config.controller_machine) if config.controller_machine else machine
    table = setpoint_table(
        task,
        cam_machine,
        config.T_p_s,
        derivatives=config.derivatives,
        cad_resolution_mm=config.errors.cad_resolution_mm,
    )
    T_c = config.T_c_s or task.T_c_s or config.T_p_s
    chord = config.chord_mm if config.chord_mm is not None else task.chord_mm
    theoretical = theoretical_path(task, T_c, chord)
    # External set-points (the real LinuxCNC) run in the graph only, where the CAM table's grid is the
    # run's: the evaluator and hexa analyze take the paper profile's source for it.
    follower = setpoint_source(
        load_profile('paper') if profile.setpoints == 'external' else profile,
        table=received_table(table),
        task=task,
        machine=cam_machine,
        order=config.order,
        T_p_s=config.T_p_s,
        T_s_s=config.T_s_s,
        accel_max_mm_s2=config.accel_max_mm_s2,
        resolution_mm=config.errors.setpoint_resolution_mm or None,
    )
    interface = 'position'  # external set-points: the axes go where the outside CNC commands
    if profile.setpoints != 'external':  # a refused servo parameter stops the run here, not at tick 0
        interface = command_interface(servo_law(profile, **law_inputs(config, 6)))
    return Prepared(config, task, machine, table, theoretical, follower, profile, interface)


def received_table(table: SetpointTable) -> SetpointTable:
    """The CAM's table as the path follower and the plant receive it (/setpoints, in metres)."""
    return dataclasses.replace(
        table,
        length_mm=through_wire_mm(table.length_mm),
        velocity_mm_s=through_wire_mm(table.velocity_mm_s),
        accel_mm_s2=through_wire_mm(table.accel_mm_s2),
    )


def start_lengths(prep: 'Prepared') -> np.ndarray:
    """The lengths the servos' first tick reads: the table's first row as the plant received
    it, sent on /joint_states at tick -1 (two crossings of the wire)."""
    return through_wire_mm(through_wire_mm(prep.table.length_mm[0]))


def _arcs(task: Task) -> list[tuple[float, float]]:
    """(sweep_rad, radius_mm) of the task's circular segments: what the chord refinement cuts."""
    return [
        (float(s.sweep_rad), float(s.radius_mm))
        for s in task.segments
        if getattr(s, 'sweep_rad', None) is not None and getattr(s, 'radius_mm', None) is not None
    ]


def law_inputs(config: SimConfig, n_axes: int) -> dict:
    """What hexa_cnc.controller.servo_law takes of a run besides the profile."""
    return dict(n_axes=n_axes, T_s_s=config.T_s_s, servo=config.servo, gains=dataclasses.asdict(config.gains))


def make_servo(prep: Prepared, n_axes: int):
    """The profile's servo law, or None where the set-points pass straight to the axes (the ideal
    servo: the plant then moves whole stacks of ticks at once)."""
    law = servo_law(prep.profile, **law_inputs(prep.config, n_axes))
    return None if type(law) is IdealServo else law


def make_plant(prep: Prepared, seeds: PathSeeds) -> Plant:
    c = prep.config
    start_p, start_R = seeds.start()
    return Plant(
        prep.machine,
        c.errors,
        c.seed,
        c.T_s_s,
        start_position_mm=start_p,
        start_R=start_R,
        initial_lengths_mm=through_wire_mm(prep.table.length_mm[0]),  # from /setpoints
        command_interface=prep.command_interface,
        axis=c.axis,
        fkp=c.fkp,
    )


@dataclass
class Ticks:
    """What the graph's topics carry, per servo tick (n ticks)."""

    t_s: np.ndarray  # (n,) tick times k T_p + u T_s
    setpoint_mm: np.ndarray  # (n, 6) follower output
    command_mm: np.ndarray  # (n, 6) servo output (position, ideal) ...
    command_mm_s: np.ndarray  # (n, 6) ... or velocity (pid)
    measured_mm: np.ndarray  # (n, 6) encoder readings (/hexa/joint_states)
    sampled_mm: np.ndarray  # (n, 6) true lengths at the sampling instant
    position_mm: np.ndarray  # (n, 3) true tool point (/hexa/tool_pose)
    quaternion: np.ndarray  # (n, 4) true tool orientation, x y z w


@dataclass
class SimResult:
    """One run. ``ticks`` and ``errors`` are None for a streamed run (simulate(keep_ticks=False)),
    which keeps the figures below instead."""

    config: SimConfig
    ticks: Ticks | None
    errors: TickErrors | None
    summary: Summary | None  # None: the controller aborted before the first cutting tick
    fkp_fallbacks: int = 0
    wall_s: float = 0.0
    feed_m_min: float = 0.0
    streamed_following_max_mm: np.ndarray | None = None  # (6,) max |set-point - reading| per axis
    streamed_simulated_s: float | None = None
    feed_plan: dict | None = None  # feed auto: programmed vs achieved feed and cycle time
    abort: dict | None = None  # the controller's abort (ControllerAbort.to_dict()), None: ran to the end
    controller: dict | None = None  # the profile's summary (hexa_cnc.controller.ControllerProfile.summary)

    @property
    def aborted(self) -> bool:
        return self.abort is not None

    @property
    def following_error_max_um(self) -> np.ndarray:
        """Per axis, the largest |set-point - encoder reading| the servos saw (µm)."""
        if self.ticks is None:
            return self.streamed_following_max_mm * 1000.0
        if not len(self.ticks.t_s):
            return np.zeros(6)
        return np.abs(self.ticks.setpoint_mm - self.ticks.measured_mm).max(axis=0) * 1000.0

    @property
    def simulated_s(self) -> float:
        if self.ticks is None:
            return self.streamed_simulated_s
        return float(self.ticks.t_s[-1] + self.config.T_s_s) if len(self.ticks.t_s) else 0.0

    def to_dict(self) -> dict:
        out = self.summary.to_dict() if self.summary is not None else {}
        out.update(
            order=self.config.order,
            T_p_ms=self.config.T_p_s * 1e3,
            T_s_ms=self.config.T_s_s * 1e3,
            feed_m_min=self.feed_m_min,
            task=self.config.task,
            machine=self.config.machine,
            seed=self.config.seed,
            servo=self.config.servo,
            errors=self.config.errors.enabled(),
            fkp_fallbacks=self.fkp_fallbacks,
            simulated_s=self.simulated_s,
            wall_s=self.wall_s,
            following_error_max_um=self.following_error_max_um.tolist(),
        )
        if self.feed_plan is not None:
            out['feed_plan'] = self.feed_plan
        out.update(controller=self.controller, aborted=self.abort)
        return out


def cutting_rows(errors: TickErrors, mask) -> TickErrors:
    """The ticks where the tool cuts (lead moves and rapids do not make the surface)."""
    n = errors.n_ticks
    return dataclasses.replace(
        errors,
        **{
            f.name: getattr(errors, f.name)[mask]
            for f in dataclasses.fields(errors)
            if isinstance(getattr(errors, f.name), np.ndarray) and getattr(errors, f.name).shape[:1] == (n,)
        },
    )


def evaluate(prep: Prepared, ticks: Ticks) -> tuple[TickErrors, Summary]:
    """Errors of recorded ticks against the nominal task: used by the runner, the evaluator
    node and ``hexa analyze`` alike, so all three give the same numbers. Errors are kept for
    every tick; the summary is taken over the cutting ticks only."""
    errors, cutting = tick_errors_of(prep, ticks)
    return errors, summarize(cutting_rows(errors, cutting), prep.config.tolerance_um)


def tick_errors_of(prep: Prepared, ticks: Ticks) -> tuple[TickErrors, np.ndarray]:
    """Per-tick errors of ticks and the mask of those where the tool cuts. Every row depends
    on its own tick only, except the relative error (on the tick before): a streamed run
    passes each chunk with the last tick of the previous one in front."""
    th = prep.task.evaluate(ticks.t_s)
    R_sim = matrices_from_quaternions(ticks.quaternion)
    th_lengths = ikp(prep.machine, th.position_mm, th.R)
    errors = tick_errors(
        ticks.t_s,
        ticks.position_mm,
        R_sim[:, :, 2],
        th.position_mm,
        th.velocity_mm_s,
        th.R[:, :, 2],
        ticks.sampled_mm,
        th_lengths,
        deviation_mm=prep.task.deviation(ticks.position_mm, ticks.t_s, th),
        polyline=prep.theoretical,
    )
    return errors, np.asarray(prep.task.cutting)[th.segment]


def path_seeds(prep: Prepared) -> PathSeeds:
    """The plant's Newton seeds: the theoretical path as the plant receives it from the cam node."""
    th = prep.theoretical
    return PathSeeds.from_path(th.t_s, through_wire_mm(th.position_mm), th.R)


def tracking_seeds(seeds: PathSeeds, t_s):
    """Seeds at the follower's tick times (seconds, converted to stamps as the graph does)."""
    return seeds.at(seconds_to_ns(t_s))


def simulate(config: SimConfig, progress=None, keep_ticks: bool = True) -> SimResult:
    """Run ``config`` in process. ``progress(done, total)`` is called per T_p block if given.
    Every exact FKP of the run shares one msolve budget (hexa_plant.fkp_exact.RUN_BUDGET_S).

    keep_ticks False streams: STREAM_BLOCKS blocks at a time are simulated, evaluated and
    dropped, so memory grows with the summary's inputs only (24 bytes a tick, not ~1.3 kB);
    the result has the same summary, bit for bit, and no ticks or errors."""
    if load_profile(config.controller).setpoints == 'external':
        raise InputError(
            'controller',
            config.controller,
            'its set-points come from outside hexa (LinuxCNC keeps wall-clock time): hexa run --mode realtime runs it',
        )
    with run_budget():
        if not keep_ticks:
            return _simulate_streaming(config, progress)
        return _simulate(config, progress)


def _servo_and_plant(servo, plant, setpoint, setpoint_v, last, tick_progress=None, setpoint_a=None, first_tick=0):
    """The servos and the plant over consecutive ticks: (command, command rate, measured, sampled,
    the last measured lengths, the controller's abort or None). No servo (ideal) passes the
    set-points through, the whole stack at once; a servo steps tick by tick on the previous tick's
    measurement. A ControllerAbort at a tick ends the stack there: the arrays hold the ticks before
    it (the abort's tick is not commanded, as a CNC that trips stops commanding).

    Set-points and last come as the servos receive them; command and measured go out as their
    receivers (the plant, the servos) read them (through_wire_mm), sampled as the plant has it."""
    if servo is None:
        command, command_v = through_wire_mm(setpoint), through_wire_mm(setpoint_v)  # the ideal servo's
        motion = plant.move(command, command_v)
        return command, command_v, through_wire_mm(motion.measured_mm), motion.sampled_mm, last, None
    n = setpoint.shape[0]
    command_mm, command_mm_s = np.empty((n, 6)), np.empty((n, 6))
    measured, sampled = np.empty((n, 6)), np.empty((n, 6))
    with_accel = setpoint_a is not None and servo.uses_acceleration
    row = np.empty((2, 6))  # one tick's command: rounded in one call (this loop runs per tick)
    for j in range(n):
        try:
            if with_accel:
                cmd = servo.step(setpoint[j], setpoint_v[j], last, setpoint_accel_mm_s2=setpoint_a[j])
            else:
                cmd = servo.step(setpoint[j], setpoint_v[j], last)
        except ControllerAbort as abort:
            abort.tick = first_tick + j
            rows = slice(0, j)
            return command_mm[rows], command_mm_s[rows], measured[rows], sampled[rows], last, abort
        row[0], row[1] = cmd.position_mm, cmd.velocity_mm_s
        command_mm[j], command_mm_s[j] = through_wire_mm(row)
        motion = plant.move(command_mm[j], command_mm_s[j])
        measured[j], sampled[j] = through_wire_mm(motion.measured_mm[0]), motion.sampled_mm[0]
        last = measured[j]
        if tick_progress:
            tick_progress(j)
    return command_mm, command_mm_s, measured, sampled, last, None


def _finish(servo, last, n_ticks: int) -> ControllerAbort | None:
    """The law's check once the path has ended (JTC's goal tolerance), as an abort or None."""
    if servo is None:
        return None
    try:
        servo.finish(last)
    except ControllerAbort as abort:
        abort.tick = n_ticks
        return abort
    return None


def _setpoint_accel(source, k0: int, k1: int, servo):
    """The set-point accelerations of blocks k0..k1-1 where the law uses them (FF2) and the source
    has them; None otherwise."""
    if servo is None or not servo.uses_acceleration or not hasattr(source, 'accelerations'):
        return None
    return through_wire_mm(source.accelerations(k0, k1))  # in the set-point blocks


def _abort_time(abort: ControllerAbort | None, config: SimConfig, n_per_block: int) -> None:
    """Stamp the abort with its tick's time, k T_p + u T_s as the grid computes it everywhere
    (hexa_common.timegrid.tick_time_s; the SDK's axis node times a graph's abort the same way)."""
    if abort is not None:
        k, u = divmod(abort.tick, n_per_block)
        abort.t_s = float(tick_time_s(k, u, config.T_p_s, config.T_s_s))


def _simulate(config: SimConfig, progress=None) -> SimResult:
    wall0 = time.perf_counter()
    prep = prepare(config)
    f = prep.follower
    # Every block of the follower, concatenated (bit-identical to block(k) for each k), end point excluded.
    t_s, setpoint, setpoint_v = (a[: f.n_blocks * f.n_per_block] for a in f.trajectory())
    setpoint, setpoint_v = through_wire_mm(setpoint), through_wire_mm(setpoint_v)  # the blocks as received
    seeds = path_seeds(prep)
    servo = make_servo(prep, 6)
    plant = make_plant(prep, seeds)
    last = start_lengths(prep)  # the axes start at rest where the table starts
    tick_progress = None
    if progress and servo is not None:

        def tick_progress(j):
            if (j + 1) % f.n_per_block == 0:
                progress((j + 1) // f.n_per_block, f.n_blocks)

    command_mm, command_mm_s, measured, sampled, last, abort = _servo_and_plant(
        servo, plant, setpoint, setpoint_v, last, tick_progress, _setpoint_accel(f, 0, f.n_blocks, servo)
    )
    abort = abort or _finish(servo, last, len(t_s))
    _abort_time(abort, config, f.n_per_block)
    n = len(measured)  # the ticks commanded (all but those from an abort on)
    t_s, setpoint = t_s[:n], setpoint[:n]
    if n:
        seed_p, seed_R = tracking_seeds(seeds, t_s)
        located = plant.locate(sampled, seed_p, seed_R)
        position_mm, quaternion = through_wire_mm(located.position_mm), quaternions_from_matrices(located.R)
    else:  # aborted at the first tick: nothing moved
        position_mm, quaternion = np.empty((0, 3)), np.empty((0, 4))
    ticks = Ticks(t_s, setpoint, command_mm, command_mm_s, measured, through_wire_mm(sampled), position_mm, quaternion)
    errors, summary = evaluate_partial(prep, ticks) if abort else evaluate(prep, ticks)
    if progress:
        progress(f.n_blocks, f.n_blocks)
    plan = _plan_report(prep, *_cut_path(prep, t_s, position_mm))
    return SimResult(
        config,
        ticks,
        errors,
        summary,
        plant.fallbacks,
        time.perf_counter() - wall0,
        feed_m_min=prep.task.feed_mm_s * 60.0 / 1000.0,
        feed_plan=plan,
        abort=None if abort is None else abort.to_dict(),
        controller=prep.profile.summary(),
    )


def evaluate_partial(prep: Prepared, ticks: Ticks) -> tuple[TickErrors | None, Summary | None]:
    """evaluate() of the ticks before an abort: None where no tick (or no cutting tick) ran."""
    if len(ticks.t_s) == 0:
        return None, None
    errors, cutting = tick_errors_of(prep, ticks)
    rows = cutting_rows(errors, cutting)
    return errors, (summarize(rows, prep.config.tolerance_um) if rows.n_ticks else None)


def take_rows(obj, rows):
    """The same dataclass (Ticks, TickErrors) with every per-tick array (leading dimension n) cut to rows."""
    n = len(obj.t_s)
    return dataclasses.replace(
        obj,
        **{
            f.name: getattr(obj, f.name)[rows]
            for f in dataclasses.fields(obj)
            if isinstance(getattr(obj, f.name), np.ndarray) and getattr(obj, f.name).shape[:1] == (n,)
        },
    )


def _cut_path(prep: Prepared, t_s, position_mm) -> tuple[float, int]:
    """Length (mm) the true tool runs between consecutive cutting ticks, and how many such steps."""
    if getattr(prep.task, 'plan_summary', None) is None:
        return 0.0, 0
    cut = np.asarray(prep.task.cutting)[prep.task.locate(t_s)[0]]
    on = cut[1:] & cut[:-1]
    step = np.linalg.norm(np.diff(position_mm, axis=0), axis=1)
    return float(step[on].sum()), int(on.sum())


def _plan_report(prep: Prepared, length_mm: float, steps: int) -> dict | None:
    """Feed auto: the plan's figures and the simulated mean cutting feed (None otherwise)."""
    plan = getattr(prep.task, 'plan_summary', None)
    if plan is None:
        return None
    return dict(
        plan, simulated_mean_cutting_feed_m_min=length_mm / (steps * prep.config.T_s_s) * 0.06 if steps else 0.0
    )


def _simulate_streaming(config: SimConfig, progress=None) -> SimResult:
    """simulate(keep_ticks=False): the loop of simulate over chunks of blocks. The plant and
    the servo process ticks in order whatever the stack (bit-identical by design), the
    follower's blocks and every error row are per tick, and the summary's extremes and sums
    come out of SummaryAccumulator as summarize gives them on the whole run."""
    wall0 = time.perf_counter()
    prep = prepare(config)
    f = prep.follower
    seeds = path_seeds(prep)
    servo = make_servo(prep, 6)
    plant = make_plant(prep, seeds)
    last = start_lengths(prep)  # the axes start at rest where the table starts
    acc = SummaryAccumulator()
    abort = None
    following = np.zeros(6)
    previous = None  # the last tick of the previous chunk (relative error)
    t_last = None
    cut_mm, cut_steps = 0.0, 0  # feed auto: the true tool's path over cutting ticks
    for k0 in range(0, f.n_blocks, STREAM_BLOCKS):
        k1 = min(k0 + STREAM_BLOCKS, f.n_blocks)
        t_s, setpoint, setpoint_v = f.blocks(k0, k1)
        setpoint, setpoint_v = through_wire_mm(setpoint), through_wire_mm(setpoint_v)  # the blocks as received
        command_mm, command_mm_s, measured, sampled, last, abort = _servo_and_plant(
            servo, plant, setpoint, setpoint_v, last, None, _setpoint_accel(f, k0, k1, servo), k0 * f.n_per_block
        )
        _abort_time(abort, config, f.n_per_block)
        if abort is not None:
            t_s, setpoint = t_s[: len(measured)], setpoint[: len(measured)]
            if not len(t_s):
                break
        seed_p, seed_R = tracking_seeds(seeds, t_s)
        located = plant.locate(sampled, seed_p, seed_R)
        ticks = Ticks(
            t_s,
            setpoint,
            command_mm,
            command_mm_s,
            measured,
            through_wire_mm(sampled),
            through_wire_mm(located.position_mm),
            quaternions_from_matrices(located.R),
        )
        following = np.maximum(following, np.abs(setpoint - measured).max(axis=0))
        if previous is not None:
            ticks = Ticks(
                *(
                    np.concatenate([getattr(previous, g.name), getattr(ticks, g.name)])
                    for g in dataclasses.fields(Ticks)
                )
            )
        errors, cutting = tick_errors_of(prep, ticks)
        cut_mm, cut_steps = (a + b for a, b in zip((cut_mm, cut_steps), _cut_path(prep, ticks.t_s, ticks.position_mm)))
        if previous is not None:
            errors, cutting = take_rows(errors, slice(1, None)), cutting[1:]
        acc.add(cutting_rows(errors, cutting))
        previous = take_rows(ticks, slice(-1, None))
        t_last = t_s[-1]
        if progress:
            progress(k1, f.n_blocks)
        if abort is not None:
            break
    if abort is None:
        abort = _finish(servo, last, f.n_blocks * f.n_per_block)
        _abort_time(abort, config, f.n_per_block)
    summary = acc.summary(prep.config.tolerance_um) if acc.n_ticks else None
    return SimResult(
        config,
        None,
        None,
        summary,
        plant.fallbacks,
        time.perf_counter() - wall0,
        feed_m_min=prep.task.feed_mm_s * 60.0 / 1000.0,
        streamed_following_max_mm=following,
        streamed_simulated_s=0.0 if t_last is None else float(t_last + config.T_s_s),
        feed_plan=_plan_report(prep, cut_mm, cut_steps),
        abort=None if abort is None else abort.to_dict(),
        controller=prep.profile.summary(),
    )
