"""The machine that really moves (paper §5.1): true configuration, actuators, sensors, FKP.

The CNC believes the nominal machine; the plant moves with the TRUE one (nominal
plus configuration errors drawn once). Each servo tick it

1. moves the axes (``move``): ideal mode puts each axis where its sensor reads the
   command, so the true length is the command minus the sensor error; pid mode
   integrates the velocity command through the axis model and the sensor reads the
   true length plus its error. Encoder readings are quantized. The lengths the
   platform actually has at the sampling instant include the timing errors
   (clock jitter and resolution, per-axis skew), by linear interpolation between
   this tick's and the previous tick's lengths.
2. finds the tool pose (``locate``) by FKP with the true machine: the exact solver at
   the first tick (the real solution closest to the start pose, the paper's
   PlusPres), Newton tracking from the previous pose after, and the exact solver
   again when tracking fails or jumps to another assembly mode.

``move``/``locate`` take stacks of ticks and process them in order; ``step`` is one
tick. Stack and tick give bit-identical numbers (same elementwise operations, same
random streams), which is what lets the node graph and the in-process runner agree.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hexa_plant.actuator import AxisLimits, AxisModel
from hexa_plant.config import Machine
from hexa_plant.errors import ErrorDraws, ErrorModel, quantize
from hexa_plant.fkp import NEWTON_TOL_MM, exact_fkp, newton_fkp

#: Newton iteration cap when the FKP is iterated to convergence (error source off).
TRACK_MAX_ITER = 30
#: With a fixed iteration budget, a tick whose leg residual exceeds this (mm) counts as
#: a tracking failure and is solved exactly instead.
BUDGET_ACCEPT_MM = 1e-2
#: A tracked pose farther than this from the previous one is a jump to another branch.
JUMP_MM = 5.0
JUMP_RAD = 0.05
#: Bit-for-bit fixed-point passes of the stacked tracking before falling back to ticks.
MAX_PASSES = 12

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
    position_mm: np.ndarray   # (m, 3)
    R: np.ndarray             # (m, 3, 3)
    method: np.ndarray        # (m,) METHOD_*
    residual_mm: np.ndarray   # (m,)


class Plant:
    """The true machine; see the module docstring for the tick model."""

    def __init__(self, machine: Machine, errors: ErrorModel, seed: int, T_s_s: float, *,
                 start_position_mm, start_R=np.eye(3), initial_lengths_mm,
                 servo_mode: str = 'ideal', axis: AxisLimits | None = None):
        if servo_mode not in ('ideal', 'pid'):
            raise ValueError(f"servo_mode must be 'ideal' or 'pid', got {servo_mode!r}")
        self.nominal = machine
        self.errors = errors
        self.T_s_s = float(T_s_s)
        self.servo_mode = servo_mode
        draws = ErrorDraws.from_seed(seed)
        self.true_machine = machine.perturbed(draws.configuration, errors.oa_max_mm, errors.cb_max_mm)
        self.skew_s = (draws.skew.uniform(0.0, errors.axis_skew_max_s, 6) if errors.axis_skew_max_s
                       else np.zeros(6))
        self._sensor = draws.sensor
        self._timing = draws.timing
        self._tick = 0
        self._previous_mm = np.array(initial_lengths_mm, dtype=float)
        self._axis = AxisModel(axis or AxisLimits(), self.T_s_s, initial_lengths_mm) if servo_mode == 'pid' else None
        self._start = (np.asarray(start_position_mm, dtype=float), np.asarray(start_R, dtype=float))
        self._pose = None  # previous located pose (position (3,), R (3, 3))
        self.fallbacks = 0

    # -- 1. axes, sensors, timing -------------------------------------------------------------
    def move(self, command_position_mm, command_velocity_mm_s) -> Motion:
        cmd = np.asarray(command_position_mm, dtype=float).reshape(-1, 6)
        m = cmd.shape[0]
        e = self.errors
        noise = self._sensor.uniform(-e.sensor_max_mm, e.sensor_max_mm, (m, 6)) if e.sensor_max_mm \
            else np.zeros((m, 6))
        if self._axis is None:
            # The axis stops where its (quantized) reading equals the command.
            actual = quantize(cmd, e.encoder_resolution_mm) - noise
        else:
            u = np.asarray(command_velocity_mm_s, dtype=float).reshape(-1, 6)
            actual = np.empty((m, 6))
            for j in range(m):
                actual[j] = self._axis.step(u[j])
        measured = quantize(actual + noise, e.encoder_resolution_mm)
        previous = np.vstack([self._previous_mm[None, :], actual[:-1]])
        sampled = actual + (actual - previous) * (self._instant_offsets(m)[:, None] - self.skew_s) / self.T_s_s \
            if (e.clock_jitter_s or e.time_resolution_s or e.axis_skew_max_s) else actual
        self._previous_mm = actual[-1].copy()
        self._tick += m
        return Motion(actual, measured, sampled)

    def _instant_offsets(self, m: int) -> np.ndarray:
        """How far (s) each tick's real sampling instant is from its nominal time k T_s."""
        e = self.errors
        ticks = np.arange(self._tick, self._tick + m)
        nominal = ticks * self.T_s_s
        jitter = self._timing.uniform(-e.clock_jitter_s, e.clock_jitter_s, m) if e.clock_jitter_s else 0.0
        return quantize(nominal + jitter, e.time_resolution_s) - nominal

    # -- 2. tool pose --------------------------------------------------------------------------
    def locate(self, lengths_mm, hint_position_mm=None, hint_R=None) -> Located:
        """Tool poses for ticks in order. ``hint_*`` (m, 3)/(m, 3, 3) only speeds up stacks: the
        result is the tick-by-tick tracking result whatever the hint."""
        lengths = np.asarray(lengths_mm, dtype=float).reshape(-1, 6)
        m = lengths.shape[0]
        out = Located(np.empty((m, 3)), np.empty((m, 3, 3)), np.empty(m, dtype=np.int8), np.empty(m))
        start = 0
        if self._pose is None:
            self._exact(lengths[0], self._start, out, 0)
            start = 1
        if m - start > 1 and hint_position_mm is not None:
            start = self._track_stack(lengths, start, np.asarray(hint_position_mm).reshape(-1, 3),
                                      np.asarray(hint_R).reshape(-1, 3, 3), out)
        for j in range(start, m):
            self._track_one(lengths[j], out, j)
        return out

    def step(self, command_position_mm, command_velocity_mm_s):
        """One tick: (Motion, Located) for a single row."""
        motion = self.move(command_position_mm, command_velocity_mm_s)
        return motion, self.locate(motion.sampled_mm)

    def _newton(self, lengths, seed_p, seed_R):
        budget = self.errors.fkp_iterations
        res = newton_fkp(self.true_machine, lengths, seed_p, seed_R,
                         tol_mm=NEWTON_TOL_MM if not budget else 0.0,
                         max_iter=budget or TRACK_MAX_ITER, jump_mm=JUMP_MM, jump_rad=JUMP_RAD)
        ok = ~res.jumped & (res.residual_mm <= (BUDGET_ACCEPT_MM if budget else NEWTON_TOL_MM))
        if not budget:
            ok &= res.converged
        return res, ok

    def _exact(self, lengths, reference, out, j, method=METHOD_EXACT):
        key = b''.join(np.ascontiguousarray(a, dtype=float).tobytes() for a in (
            self.true_machine.base_mm, self.true_machine.platform_mm, lengths, reference[0], reference[1]))
        best = _EXACT_CACHE.get(key)
        if best is None:
            best = exact_fkp(self.true_machine, lengths, reference[0], reference[1])[0]
            if len(_EXACT_CACHE) >= _EXACT_CACHE_MAX:
                _EXACT_CACHE.pop(next(iter(_EXACT_CACHE)))
            _EXACT_CACHE[key] = best
        self._store(out, j, best.position_mm, best.R, method, best.residual_mm)

    def _store(self, out, j, p, R, method, residual):
        out.position_mm[j], out.R[j], out.method[j], out.residual_mm[j] = p, R, method, residual
        self._pose = (out.position_mm[j].copy(), out.R[j].copy())

    def _track_one(self, lengths, out, j):
        p, R = self._pose
        res, ok = self._newton(lengths[None], p[None], R[None])
        if ok[0]:
            self._store(out, j, res.position_mm[0], res.R[0], METHOD_TRACK, res.residual_mm[0])
        else:
            self.fallbacks += 1
            self._exact(lengths, self._pose, out, j, METHOD_RECOVERED)

    def _track_stack(self, lengths, start, hint_p, hint_R, out) -> int:
        """Stacked tracking: iterate 'seed tick j with the solution of tick j-1' over the whole
        stack until no bit changes; that fixed point IS the tick-by-tick result. Returns the
        first tick that still needs tick-by-tick treatment."""
        seeds_p = np.vstack([self._pose[0][None], hint_p[start:-1]])
        seeds_R = np.concatenate([self._pose[1][None], hint_R[start:-1]])
        prev = None
        for _ in range(MAX_PASSES):
            res, ok = self._newton(lengths[start:], seeds_p, seeds_R)
            if prev is not None and np.array_equal(res.position_mm, prev.position_mm) \
                    and np.array_equal(res.R, prev.R):
                break
            prev = res
            seeds_p = np.vstack([self._pose[0][None], res.position_mm[:-1]])
            seeds_R = np.concatenate([self._pose[1][None], res.R[:-1]])
        else:
            res = None
        if res is None:
            return start
        bad = np.flatnonzero(~ok)
        good_until = start + (bad[0] if bad.size else len(ok))
        sl = slice(start, good_until)
        out.position_mm[sl] = res.position_mm[:good_until - start]
        out.R[sl] = res.R[:good_until - start]
        out.method[sl] = METHOD_TRACK
        out.residual_mm[sl] = res.residual_mm[:good_until - start]
        if good_until > start:
            self._pose = (out.position_mm[good_until - 1].copy(), out.R[good_until - 1].copy())
        return good_until
