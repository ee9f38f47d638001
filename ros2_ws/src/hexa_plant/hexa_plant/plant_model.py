"""The machine that really moves (paper §5.1): true configuration, actuators, sensors, FKP.

The CNC believes the nominal machine; the plant moves with the TRUE one (nominal
plus configuration errors drawn once). Each servo tick it

1. moves the axes (``move``) through the drive's command interface (ros2_control's names):
   ``position`` (the ``ideal`` servo) puts each axis where its sensor reads the command, so
   the true length is the command minus the sensor error; ``velocity`` (the ``pid`` servo)
   integrates the velocity command through the axis model (hexa_plant.actuator: first or
   second order) and the sensor reads its encoder side (the leg, or the motor of a
   second-order axis) plus its error. Encoder readings are quantized. The lengths the
   platform actually has at the sampling instant include the timing errors
   (clock jitter and resolution, per-axis skew), by linear interpolation between
   this tick's and the previous tick's lengths.
2. finds the tool pose (``locate``) by FKP with the true machine. The built-in solver
   (``fkp='tracking'``): at the first tick the exact solver's real root closest to the start
   pose (the paper's PlusPres), carried to the true machine by Newton; Newton from the CAM's
   pose of each tick after; and the exact solver again when Newton fails or lands on another
   assembly mode. Any other solver (hexa_plant.fkp.make_fkp_solver: 'newton', 'exact',
   'module.path:ClassName') gets the hexa_plant.fkp.FkpSolver protocol, one tick at a time:
   ``solve(true_machine, lengths_mm (6,), previous)`` with the previous tick's pose (the
   start pose at the first tick). A realtime plant, whose late axes leave it off the CAM's
   path, locates its rest pose and then follows the machine by continuation (``track``).

``move``/``locate`` take stacks of ticks and process them in order; ``step`` is one
tick. Stack and tick give bit-identical numbers (same elementwise operations, same
random streams), which is what lets the node graph and the in-process runner agree.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hexa_common.limits import COMMAND_INTERFACES, SERVO_COMMAND_INTERFACE
from hexa_plant.actuator import AxisLimits, make_axis_model
from hexa_plant.config import Machine
from hexa_plant.errors import ErrorDraws, ErrorModel
from hexa_plant.exceptions import FkpError
from hexa_plant.fkp import JACOBIAN_COND_MAX, NEWTON_TOL_MM, FkpSolution, Pose, exact_fkp, make_fkp_solver, newton_fkp

#: Newton steps per tick when the FKP error source is off. Seeds are the CAM's pose of the
#: same tick, within the errors' reach (< 1 mm) of the answer: three steps reach double
#: precision from there, the fourth is margin; rows failing NEWTON_TOL_MM go to the exact solver.
TRACK_ITERATIONS = 4
#: Tolerance that no residual meets: every row takes exactly its budget of steps.
NEVER_STOP = -1.0
#: A Newton answer farther than this both from its seed (the CAM's pose of the tick) and from
#: the previous tick's pose has jumped to another assembly mode (those are > 100 mm away).
JUMP_MM = 5.0
JUMP_RAD = 0.05
#: Plant.track: the largest leg-length step between solved rows (the tool point moves about as
#: much as the legs, and must stay within JUMP_MM of the pose before).
BRIDGE_MM = JUMP_MM / 4
#: Plant.track: how many times a step that Newton does not take is halved before the exact solver.
TRACK_HALVINGS = 6

#: Exact solves are ~1 s; studies start many runs from the same lengths (same start pose,
#: same true machine per seed), so first-tick solutions are kept, keyed by the exact bytes.
_EXACT_CACHE: dict = {}
_EXACT_CACHE_MAX = 256

#: How each tick's pose was found.
METHOD_EXACT, METHOD_TRACK, METHOD_RECOVERED = 0, 1, 2


@dataclass
class Motion:
    """Per tick (m, 6): true lengths after the drive, what the encoders read, lengths at the sampling instant."""

    actual_mm: np.ndarray
    measured_mm: np.ndarray
    sampled_mm: np.ndarray


@dataclass
class Located:
    position_mm: np.ndarray  # (m, 3)
    R: np.ndarray  # (m, 3, 3)
    method: np.ndarray  # (m,) METHOD_*
    residual_mm: np.ndarray  # (m,)


class Plant:
    """The true machine; see the module docstring for the tick model."""

    def __init__(
        self,
        machine: Machine,
        errors: ErrorModel,
        seed: int,
        T_s_s: float,
        *,
        start_position_mm,
        start_R=np.eye(3),
        initial_lengths_mm,
        command_interface: str | None = None,
        servo_mode: str | None = None,
        axis: AxisLimits | None = None,
        fkp='tracking',
    ):
        self.command_interface = command_interface_of(command_interface, servo_mode)
        self.nominal = machine
        self.errors = errors
        self.T_s_s = float(T_s_s)
        #: the old name of the command interface (callers that still read it)
        self.servo_mode = 'ideal' if self.command_interface == 'position' else 'pid'
        draws = ErrorDraws.from_seed(seed)
        self.true_machine = machine.perturbed(draws.configuration, errors.oa_max_mm, errors.cb_max_mm)
        self.skew_s = draws.skew.uniform(0.0, errors.axis_skew_max_s, 6) if errors.axis_skew_max_s else np.zeros(6)
        self._sensor = draws.sensor
        self._timing = draws.timing
        self._tick = 0
        self._previous_mm = np.array(initial_lengths_mm, dtype=float)
        self._initial_mm = self._previous_mm.copy()
        velocity = self.command_interface == 'velocity'
        self._axis = make_axis_model(axis or AxisLimits(), self.T_s_s, initial_lengths_mm) if velocity else None
        self.fkp = make_fkp_solver(fkp) if isinstance(fkp, str) else fkp  # a name, or a solver made by it
        self._tracking = isinstance(self.fkp, TrackingSolver)  # the built-in: batched, seeded by the CAM
        self._start = (np.asarray(start_position_mm, dtype=float), np.asarray(start_R, dtype=float))
        self._pose = None  # previous located pose (position (3,), R (3, 3))
        self._pose_mm = None  # its leg lengths (6,): where track continues from (built-in solver)
        self.fallbacks = 0

    # -- 1. axes, sensors, timing -------------------------------------------------------------
    def move(self, command_position_mm, command_velocity_mm_s) -> Motion:
        """Axes and sensors of m ticks (rows), compiled (hexa_plant.kernels.motion), as
            actual   = q(cmd) - noise  (position)  or the axis model's leg lengths (velocity)
            measured = q(actual + noise)  (position)  or q(encoder side + noise) (velocity)
            sampled  = actual + (actual - previous) * (offset - skew) / T_s   (timing errors on)
        with q the encoder quantization, noise the sensor error, previous the row before (the
        last tick's for the first), offset = q_t(k T_s + jitter) - k T_s the tick's real sampling
        instant. The random draws are made here, per call, in the same order for one row at a
        time as for a stack: the graph's plant (one tick per call) and hexa sim (a stack) agree."""
        from hexa_plant import kernels  # numba's import only where the plant runs

        cmd = np.asarray(command_position_mm, dtype=float).reshape(-1, 6)
        m = cmd.shape[0]
        e = self.errors
        noise = self._sensor.uniform(-e.sensor_max_mm, e.sensor_max_mm, (m, 6)) if e.sensor_max_mm else np.zeros((m, 6))
        encoder = cmd
        if self._axis is not None:
            cmd, encoder = self._axis.move(command_velocity_mm_s)
        timing = bool(e.clock_jitter_s or e.time_resolution_s or e.axis_skew_max_s)
        jitter = (
            self._timing.uniform(-e.clock_jitter_s, e.clock_jitter_s, m) if timing and e.clock_jitter_s else np.zeros(m)
        )
        actual, measured, sampled = np.empty((m, 6)), np.empty((m, 6)), np.empty((m, 6))
        kernels.motion(
            np.ascontiguousarray(cmd),
            self._axis is None,
            np.ascontiguousarray(encoder),
            noise,
            float(e.encoder_resolution_mm),
            self._previous_mm,
            self._tick,
            jitter,
            float(e.time_resolution_s),
            self.skew_s,
            self.T_s_s,
            timing,
            actual,
            measured,
            sampled,
        )
        self._previous_mm = actual[-1].copy()
        self._tick += m
        return Motion(actual, measured, sampled)

    # -- 2. tool pose --------------------------------------------------------------------------
    def locate(self, lengths_mm, seed_position_mm, seed_R) -> Located:
        """Tool poses for ticks in order, by Newton from each tick's seed (the CAM's theoretical
        pose of the same instant).

        Seeding from the theoretical pose rather than the previous solution makes every tick
        independent, so a stack of ticks is solved in one vectorized call and gives, row for row,
        the same bits as one tick at a time. Another assembly mode is over a hundred millimetres
        from the true pose; a Newton answer has jumped to one when it is far (JUMP_MM / JUMP_RAD)
        from its seed AND from the previous tick's pose — either alone happens without a jump:
        a servo lagging its set-points puts the machine centimetres behind the CAM's pose, and
        ticks 10 ms apart at 60 m/min are 10 mm apart. A jumped or unconverged answer is
        replaced by the exact solver's real solution closest to the previous tick's pose.
        """
        lengths = np.asarray(lengths_mm, dtype=float).reshape(-1, 6)
        if not self._tracking:
            return self._locate_with_plugin(lengths)
        seeds_p = np.asarray(seed_position_mm, dtype=float).reshape(-1, 3)
        seeds_R = np.asarray(seed_R, dtype=float).reshape(-1, 3, 3)
        m = lengths.shape[0]
        res, converged = self._newton(lengths, seeds_p, seeds_R)
        off_seed = _far(res.position_mm, res.R, seeds_p, seeds_R)
        out = Located(res.position_mm, res.R, np.full(m, METHOD_TRACK, dtype=np.int8), res.residual_mm)
        j = 0
        if self._pose is None:
            self._first_pose(lengths[0], out)
            j = 1
        while j < m:
            # rows pass as a block while converged and continuous; the first that is not is
            # recovered, and the check goes on from it (exactly what one tick at a time does)
            prev_p = np.vstack([self._pose[0][None], out.position_mm[j : m - 1]])
            prev_R = np.concatenate([self._pose[1][None], out.R[j : m - 1]])
            jumped = off_seed[j:] & _far(out.position_mm[j:], out.R[j:], prev_p, prev_R)
            bad = np.flatnonzero(~converged[j:] | jumped)
            stop = j + (bad[0] if bad.size else m - j)
            if stop > j:
                self._pose = (out.position_mm[stop - 1].copy(), out.R[stop - 1].copy())
            if stop < m:
                self.fallbacks += 1
                self._exact(self.true_machine, lengths[stop], self._pose, out, stop, METHOD_RECOVERED)
                self._pose = (out.position_mm[stop].copy(), out.R[stop].copy())
            j = stop + 1
        if m:
            self._pose_mm = lengths[-1].copy()
        return out

    def track(self, lengths_mm) -> Located:
        """Tool poses for rows in order by continuation from the last located pose: for a machine
        that is not on the CAM's path. In a realtime run late commands leave each leg at its own
        tick, and the platform can be 100 mm and more from the CAM's pose of any instant: Newton
        from there fails, and every failure cost an exact solve (~1 s). Here each row is solved by
        Newton from the pose before it; a step of more than BRIDGE_MM in a leg goes through
        interpolated lengths (solved, not returned); a step Newton does not take (unconverged, or
        farther than JUMP_MM) is halved, up to TRACK_HALVINGS times, before the exact solver's root
        closest to the pose before. The FKP error source's budget of Newton steps is per step.
        The first pose comes from locate (a realtime plant's rest pose)."""
        lengths = np.asarray(lengths_mm, dtype=float).reshape(-1, 6)
        if not self._tracking:
            return self._locate_with_plugin(lengths)
        if self._pose is None:
            raise RuntimeError('Plant.track continues from a located pose: locate the first one')
        m = lengths.shape[0]
        out = Located(np.empty((m, 3)), np.empty((m, 3, 3)), np.empty(m, dtype=np.int8), np.empty(m))
        for j, target in enumerate(lengths):
            start = self._pose_mm
            n = max(1, int(np.ceil(np.max(np.abs(target - start)) / BRIDGE_MM)))
            for step in range(1, n + 1):
                out.residual_mm[j], out.method[j] = self._continue_to(start + (target - start) * (step / n))
            out.position_mm[j], out.R[j] = self._pose
        return out

    def _continue_to(self, lengths, halvings: int = 0) -> tuple[float, int]:
        """One continuation step from the pose before to ``lengths`` (6,); (residual, method)."""
        p0, R0 = self._pose[0][None], self._pose[1][None]
        res, ok = self._newton(lengths[None], p0, R0)
        if ok[0] and not _far(res.position_mm, res.R, p0, R0)[0]:
            residual, method = float(res.residual_mm[0]), METHOD_TRACK
            self._pose = (res.position_mm[0].copy(), res.R[0].copy())
        elif halvings < TRACK_HALVINGS:
            self._continue_to((self._pose_mm + lengths) / 2, halvings + 1)
            return self._continue_to(lengths, halvings + 1)
        else:
            self.fallbacks += 1
            best = _exact_closest(self.true_machine, lengths, self._pose)
            residual, method = float(best.residual_mm), METHOD_RECOVERED
            self._pose = (best.position_mm.copy(), best.R.copy())
        self._pose_mm = lengths.copy()
        return residual, method

    def solve_start(self) -> None:
        """The exact solve the first tick needs (_first_pose: the nominal machine at the start
        lengths), done now and cached by its input, so the first tick only runs Newton from it: a
        node does this start-up work (~1 s of msolve) before it reports ready. Another FKP solver
        has its own start (its first solve): nothing to do here."""
        if self._tracking:
            _exact_closest(self.nominal, self._initial_mm, self._start)

    def _locate_with_plugin(self, lengths) -> Located:
        """Poses of the rows in order by the FkpSolver protocol, one tick at a time: solve(true
        machine, lengths (6,), previous pose), previous the start pose at the first tick."""
        m = lengths.shape[0]
        out = Located(np.empty((m, 3)), np.empty((m, 3, 3)), np.empty(m, dtype=np.int8), np.empty(m))
        for j in range(m):
            p0, R0 = self._start if self._pose is None else self._pose
            previous = Pose(p0.copy(), R0.copy())  # the plug-in's to keep or change
            sol = self.fkp.solve(self.true_machine, lengths[j].copy(), previous)
            p, R = _plugin_pose(self.fkp, sol)
            out.position_mm[j], out.R[j] = p, R
            out.residual_mm[j] = float(getattr(sol.pose, 'residual_mm', np.nan))
            exact = METHOD_EXACT if sol.method == 'exact' else METHOD_TRACK
            out.method[j] = METHOD_RECOVERED if sol.fell_back else exact
            self.fallbacks += bool(sol.fell_back)
            self._pose = (p, R)
        return out

    def step(self, command_position_mm, command_velocity_mm_s, seed_position_mm, seed_R):
        """One tick: (Motion, Located) for a single row."""
        motion = self.move(command_position_mm, command_velocity_mm_s)
        return motion, self.locate(motion.sampled_mm, seed_position_mm, seed_R)

    def _first_pose(self, lengths, out):
        """The first tick (the paper's MGDexact + PlusPres): the exact solver's real solutions of the
        NOMINAL machine at the start lengths, the one closest to the start pose, carried to the true
        machine by Newton. The nominal solve is the same for every seed (cached), and the assembly
        mode is continuous in the configuration errors; if Newton fails or lands away from that
        root, the true machine is solved exactly instead."""
        root = _exact_closest(self.nominal, self._initial_mm, self._start)
        res, ok = self._newton(lengths[None], root.position_mm[None], root.R[None])
        if ok[0] and not _far(res.position_mm, res.R, root.position_mm[None], root.R[None])[0]:
            out.position_mm[0], out.R[0], out.residual_mm[0] = res.position_mm[0], res.R[0], res.residual_mm[0]
            out.method[0] = METHOD_EXACT
        else:
            self._exact(self.true_machine, lengths, self._start, out, 0, METHOD_EXACT)
        self._pose = (out.position_mm[0].copy(), out.R[0].copy())

    def _newton(self, lengths, seed_p, seed_R):
        """A fixed number of Newton steps for every row (the same whatever the stack: newton_fkp
        solves each problem by the same compiled code)."""
        res = newton_fkp(
            self.true_machine,
            lengths,
            seed_p,
            seed_R,
            tol_mm=NEVER_STOP,
            max_iter=self.errors.fkp_iterations or TRACK_ITERATIONS,
            jump_mm=np.inf,
            jump_rad=np.inf,
        )
        ok = np.isfinite(res.residual_mm) & (res.condition <= JACOBIAN_COND_MAX)
        if not self.errors.fkp_iterations:
            ok &= res.residual_mm <= NEWTON_TOL_MM
        return res, ok

    @staticmethod
    def _exact(machine, lengths, reference, out, j, method):
        best = _exact_closest(machine, lengths, reference)
        out.position_mm[j], out.R[j], out.method[j], out.residual_mm[j] = (
            best.position_mm,
            best.R,
            method,
            best.residual_mm,
        )


def command_interface_of(command_interface: str | None, servo_mode: str | None = None) -> str:
    """The drive's command interface from its name or the old servo name ('ideal' -> 'position',
    'pid' -> 'velocity'); 'position' when neither is given, ValueError when they disagree."""
    if servo_mode is not None and servo_mode not in SERVO_COMMAND_INTERFACE:
        raise ValueError(f"servo_mode must be 'ideal' or 'pid', got {servo_mode!r}")
    if command_interface is not None and command_interface not in COMMAND_INTERFACES:
        raise ValueError(f'command_interface must be one of {", ".join(COMMAND_INTERFACES)}, got {command_interface!r}')
    implied = None if servo_mode is None else SERVO_COMMAND_INTERFACE[servo_mode]
    if command_interface is not None and implied is not None and implied != command_interface:
        raise ValueError(
            f'command_interface {command_interface!r} and servo_mode {servo_mode!r} disagree '
            f'(servo_mode {servo_mode!r} is the {implied!r} interface): give one of them'
        )
    return command_interface or implied or 'position'


class TrackingSolver:
    """The plant's built-in FKP (``fkp='tracking'``, the paper's MGDexact + MGDhybride).

    The plant runs it batched (Plant.locate): every tick seeded by the CAM's pose of the same
    instant, a fixed budget of Newton steps, the exact solver on failure or a jump. As an FkpSolver
    for any other caller, one tick: TRACK_ITERATIONS Newton steps from ``previous`` (home at the
    start: the exact solver's root closest to it), the exact solver's root closest to ``previous``
    when Newton does not reach NEWTON_TOL_MM or lands farther than JUMP_MM / JUMP_RAD from it."""

    def __init__(self, *, iterations: int = TRACK_ITERATIONS):
        self.iterations = int(iterations)

    def solve(self, machine, lengths_mm, previous: Pose | None) -> FkpSolution:
        lengths = np.asarray(lengths_mm, dtype=float).reshape(6)
        if previous is None:
            ref = (np.asarray(machine.home_mm, dtype=float), np.eye(3))
            best = _exact_closest(machine, lengths, ref)
            return FkpSolution(Pose(best.position_mm, best.R, best.residual_mm), 'exact', False, False)
        ref = (np.asarray(previous.position_mm, dtype=float), np.asarray(previous.R, dtype=float))
        res = newton_fkp(
            machine,
            lengths[None],
            ref[0],
            ref[1],
            tol_mm=NEVER_STOP,
            max_iter=self.iterations,
            jump_mm=np.inf,
            jump_rad=np.inf,
        )
        ok = np.isfinite(res.residual_mm[0]) and res.condition[0] <= JACOBIAN_COND_MAX
        ok = ok and res.residual_mm[0] <= NEWTON_TOL_MM
        jumped = bool(_far(res.position_mm, res.R, ref[0][None], ref[1][None])[0])
        if ok and not jumped:
            return FkpSolution(Pose(res.position_mm[0], res.R[0], float(res.residual_mm[0])), 'newton', False, False)
        best = _exact_closest(machine, lengths, ref)
        far = bool(_far(best.position_mm[None], best.R[None], ref[0][None], ref[1][None])[0])
        reason = 'newton jumped to another assembly mode' if ok else 'newton did not converge'
        return FkpSolution(Pose(best.position_mm, best.R, best.residual_mm), 'exact', far, True, reason)


def _plugin_pose(solver, sol) -> tuple[np.ndarray, np.ndarray]:
    """The pose of a plug-in's answer, checked: a finite (3,) position and (3, 3) rotation."""
    name = f'{type(solver).__module__}:{type(solver).__qualname__}'
    pose = getattr(sol, 'pose', None)
    try:
        p = np.array(pose.position_mm, dtype=float).reshape(3)
        R = np.array(pose.R, dtype=float).reshape(3, 3)
    except (AttributeError, TypeError, ValueError):
        raise FkpError(
            f'fkp: {name}.solve must return an FkpSolution whose pose has position_mm (3,) and R (3, 3)'
        ) from None
    if not (np.all(np.isfinite(p)) and np.all(np.isfinite(R))):
        raise FkpError(f'fkp: {name}.solve returned a non-finite pose')
    return p, R


def _far(p, R, ref_p, ref_R) -> np.ndarray:
    """Rows farther than JUMP_MM / JUMP_RAD from their reference pose."""
    moved = np.linalg.norm(p - ref_p, axis=1)
    cos = (np.einsum('nij,nij->n', R, ref_R) - 1.0) / 2.0
    return (moved > JUMP_MM) | (np.arccos(np.clip(cos, -1.0, 1.0)) > JUMP_RAD)


def _exact_closest(machine: Machine, lengths, reference):
    """exact_fkp's real solution closest to ``reference``; cached by the exact input bytes, because
    studies start many runs from the same lengths on the same machine (~1 s per solve)."""
    key = b''.join(
        np.ascontiguousarray(a, dtype=float).tobytes()
        for a in (machine.base_mm, machine.platform_mm, lengths, reference[0], reference[1])
    )
    best = _EXACT_CACHE.get(key)
    if best is None:
        best = exact_fkp(machine, lengths, reference[0], reference[1])[0]
        if len(_EXACT_CACHE) >= _EXACT_CACHE_MAX:
            _EXACT_CACHE.pop(next(iter(_EXACT_CACHE)))
        _EXACT_CACHE[key] = best
    return best
