"""Forward kinematics: leg lengths -> platform pose (paper §2.5, §5.2.3).

Two solvers and a plug-in seam:

- :func:`newton_fkp` tracks: batched Newton on the six leg equations from a seed pose (the previous
  one), analytic Jacobian, rotation updated multiplicatively. It reports non-convergence, a
  near-singular Jacobian, and a branch jump (a solution far from the seed: another assembly mode).
- :func:`exact_fkp` finds every real assembly mode: the paper's three-point model solved by msolve
  (:mod:`hexa_plant.fkp_exact`), each root refined by Newton on the float system and checked.
- :func:`make_fkp_solver`, the one factory of FKP solvers (the plant's ``fkp``): ``'tracking'``
  (the plant's built-in, :class:`hexa_plant.plant_model.TrackingSolver`), ``'newton'`` (the paper's
  MGDexact at the first point, then MGDhybride tracking with an exact fallback, to NEWTON_TOL_MM),
  ``'exact'``, or ``'module.path:ClassName'``: a class (or factory) whose instances have the
  :class:`FkpSolver` method ``solve(machine, lengths_mm, previous) -> FkpSolution``.

Poses are the tool point C (mm, base frame) and R (platform frame -> base frame).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from hexa_common.plugins import PluginError, load_plugin
from hexa_plant.exceptions import FkpError
from hexa_plant.fkp_exact import EXACT_TIMEOUT_S, poses_from_three_points, solve_three_points

__all__ = [
    'NEWTON_TOL_MM',
    'NEWTON_MAX_ITER',
    'JUMP_MM',
    'JUMP_RAD',
    'JACOBIAN_COND_MAX',
    'EXACT_RESIDUAL_MAX_MM',
    'DEDUPLICATE_MM',
    'EXACT_TIMEOUT_S',
    'FkpError',
    'FkpResult',
    'Pose',
    'FkpSolution',
    'FkpSolver',
    'newton_fkp',
    'exact_fkp',
    'pose_distance',
    'rotation_angle',
    'rotation_weight_mm',
    'make_fkp_solver',
    'NewtonSolver',
    'ExactSolver',
    'known_solvers',
]

# Converged when every leg length is matched to this. The float noise floor of a 1.4 m leg is
# ~1e-12 mm, and Newton's last step typically lands there, well inside the tolerance.
NEWTON_TOL_MM = 1e-10
NEWTON_MAX_ITER = 30
# A tracking answer farther than this from its seed is taken for another assembly mode. One servo
# period moves the tool about a millimetre (60 m/min, 1 ms); the paper machine's assembly modes
# are at least 130 mm or 12 degrees apart in the cases tested (tests/hexa_plant/test_fkp.py).
JUMP_MM = 20.0
JUMP_RAD = 0.2
# Condition number (2-norm, estimated) of the scaled Jacobian [n_i, (R b_i x n_i) / r] above which
# the pose is too close to a singularity to be trusted: leg noise of 1e-12 mm would move it 1e-6 mm.
JACOBIAN_COND_MAX = 1e6
# Step limits: inactive near a solution, they keep far-off starts from flying away.
MAX_STEP_MM = 200.0
MAX_STEP_RAD = 0.5
# Beyond this the iterate has diverged (no hexapod is kilometres long).
DIVERGED_MM = 1e6
# Exact solver: every refined root must match the leg lengths to this; roots closer than
# DEDUPLICATE_MM (pose_distance) are one assembly mode.
EXACT_RESIDUAL_MAX_MM = 1e-9
DEDUPLICATE_MM = 1e-6
REFINE_MAX_ITER = 50

# Fixed probe vectors for the inverse-norm estimate: solved alongside the Newton step for free.
_PROBES = np.random.default_rng(20240611).standard_normal((6, 2))
_PROBES /= np.linalg.norm(_PROBES, axis=0)


@dataclass
class FkpResult:
    """Batched Newton outcome; use only rows with converged & ~jumped as tracking answers."""

    position_mm: np.ndarray  # (n, 3)
    R: np.ndarray  # (n, 3, 3)
    converged: np.ndarray  # (n,) bool: legs matched to tol_mm with a well-conditioned Jacobian
    iterations: np.ndarray  # (n,) int: Newton steps taken
    residual_mm: np.ndarray  # (n,) max |l_i(pose) - l_i|
    jumped: np.ndarray  # (n,) bool: farther than jump_mm / jump_rad from the seed
    condition: np.ndarray  # (n,) estimated condition number of the scaled Jacobian at the end


@dataclass
class Pose:
    position_mm: np.ndarray  # (3,)
    R: np.ndarray  # (3, 3)
    residual_mm: float = 0.0


# -- rotation helpers --------------------------------------------------------------------------


def rotation_angle(R1, R2) -> np.ndarray:
    """Angle (rad) of R1 R2^T, accurate at small angles: ||R1 - R2||_F = 2 sqrt(2) sin(angle / 2)."""
    d = np.linalg.norm(np.asarray(R1, float) - np.asarray(R2, float), axis=(-2, -1))
    return 2.0 * np.arcsin(np.clip(d / (2.0 * np.sqrt(2.0)), 0.0, 1.0))


def rotation_weight_mm(machine) -> float:
    """Mm per rad in pose distances: the mean platform joint radius |C B_i|.

    A rotation by a small angle about C moves the platform joints by about this times the angle,
    so position and orientation differences are compared as joint displacements.
    """
    return machine.joint_radius_mm  # computed once per Machine (its arrays are read-only)


def pose_distance(machine, position_mm, R, reference_position_mm, reference_R) -> np.ndarray:
    """||C - C_ref|| + rotation_weight_mm(machine) * angle(R R_ref^T)."""
    dp = np.linalg.norm(np.asarray(position_mm, float) - np.asarray(reference_position_mm, float), axis=-1)
    return dp + rotation_weight_mm(machine) * rotation_angle(R, reference_R)


# -- Newton tracking ---------------------------------------------------------------------------


def _as_batch(lengths_mm, seed_position_mm, seed_R):
    lengths = np.asarray(lengths_mm, dtype=float)
    if lengths.ndim == 1:
        lengths = lengths[None, :]
    if lengths.ndim != 2 or lengths.shape[1] != 6:
        raise ValueError(f'lengths_mm must be (n, 6), got shape {np.shape(lengths_mm)}')
    n = lengths.shape[0]
    p = np.asarray(seed_position_mm, dtype=float).reshape(-1, 3)
    R = np.asarray(seed_R, dtype=float).reshape(-1, 3, 3)
    if p.shape[0] == 1 and n > 1:
        p = np.broadcast_to(p, (n, 3))
    if R.shape[0] == 1 and n > 1:
        R = np.broadcast_to(R, (n, 3, 3))
    if p.shape[0] != n or R.shape[0] != n:
        raise ValueError(f'{n} length vectors but {p.shape[0]} seed positions and {R.shape[0]} seed rotations')
    if not (np.all(np.isfinite(lengths)) and np.all(lengths > 0)):
        raise FkpError('fkp: lengths_mm: leg lengths must be finite and positive')
    return lengths, p, R


def newton_fkp(
    machine,
    lengths_mm,
    seed_position_mm,
    seed_R,
    *,
    tol_mm: float = NEWTON_TOL_MM,
    max_iter: int = NEWTON_MAX_ITER,
    jump_mm: float = JUMP_MM,
    jump_rad: float = JUMP_RAD,
) -> FkpResult:
    """Solve ||C + R b_i - a_i|| = l_i for n problems at once by Newton from the seeds.

    Unknowns per step are (dC, dtheta), R <- exp([dtheta]x) R, so R stays a rotation. The
    Jacobian row of leg i is [n_i, (R b_i) x n_i] (n_i the unit leg vector); its rotation columns
    are divided by r = rotation_weight_mm so that the condition number is dimensionless. Each
    problem stops on its own. The iteration is compiled (hexa_plant.kernels): a problem
    gives the same bits alone as inside a stack of any size.
    """
    # numba's import costs ~0.3 s: processes that never solve the FKP do not pay it
    from hexa_plant import kernels

    lengths, p0, R0 = _as_batch(lengths_mm, seed_position_mm, seed_R)
    n = lengths.shape[0]
    position = np.empty((n, 3))
    R = np.empty((n, 3, 3))
    converged = np.zeros(n, dtype=bool)
    iterations = np.zeros(n, dtype=np.int64)
    residual = np.empty(n)
    condition = np.empty(n)
    kernels.newton(
        np.ascontiguousarray(machine.platform_mm, dtype=float),
        np.ascontiguousarray(machine.base_mm, dtype=float),
        rotation_weight_mm(machine),
        np.ascontiguousarray(lengths),
        np.ascontiguousarray(p0),
        np.ascontiguousarray(R0),
        _PROBES,
        float(tol_mm),
        int(max_iter),
        JACOBIAN_COND_MAX,
        MAX_STEP_MM,
        MAX_STEP_RAD,
        DIVERGED_MM,
        position,
        R,
        converged,
        iterations,
        residual,
        condition,
    )
    if math.isinf(jump_mm) and math.isinf(jump_rad):
        jumped = np.zeros(n, dtype=bool)  # the caller judges jumps itself (the plant does)
    else:
        jumped = (np.linalg.norm(position - p0, axis=1) > jump_mm) | (rotation_angle(R, R0) > jump_rad)
    return FkpResult(position, R, converged, iterations, residual, jumped, condition)


# -- exact solver ------------------------------------------------------------------------------


def exact_fkp(
    machine,
    lengths_mm,
    reference_position_mm=None,
    reference_R=None,
    *,
    timeout_s: float = EXACT_TIMEOUT_S,
    msolve: str | None = None,
) -> list[Pose]:
    """Every real assembly mode for lengths_mm (6,), sorted by pose_distance to the reference.

    The reference defaults to the machine's home pose (home_mm, identity). Each msolve root is
    refined by Newton on the float system, must match every leg to EXACT_RESIDUAL_MAX_MM, and
    roots within DEDUPLICATE_MM of each other count once. Raises FkpError when msolve is
    missing, fails, times out, prints something unreadable or no real pose exists.
    """
    lengths = np.asarray(lengths_mm, dtype=float)
    if lengths.shape != (6,):
        raise ValueError(f'lengths_mm must be (6,), got shape {lengths.shape}')
    if not (np.all(np.isfinite(lengths)) and np.all(lengths > 0)):
        raise FkpError('fkp: lengths_mm: leg lengths must be finite and positive')
    if np.any(lengths > DIVERGED_MM):
        # the integer system's coefficients would grow with the lengths' digits (1e308: ~4000 digits)
        raise FkpError(f'fkp: lengths_mm: leg lengths must be at most {DIVERGED_MM:g} mm')
    ref_p = np.asarray(
        getattr(machine, 'home_mm', np.zeros(3)) if reference_position_mm is None else reference_position_mm,
        dtype=float,
    ).reshape(3)
    ref_R = np.eye(3) if reference_R is None else np.asarray(reference_R, dtype=float).reshape(3, 3)

    points = solve_three_points(machine.base_mm, machine.platform_mm, lengths, msolve=msolve, timeout_s=timeout_s)
    if len(points) == 0:
        raise FkpError(
            f'fkp: lengths {np.array2string(lengths, precision=3)} mm: no real assembly mode '
            '(the platform cannot be assembled with these legs)'
        )
    C, R = poses_from_three_points(machine.platform_mm, points)
    res = newton_fkp(
        machine, np.broadcast_to(lengths, (len(C), 6)), C, R, max_iter=REFINE_MAX_ITER, jump_mm=np.inf, jump_rad=np.inf
    )
    ok = res.converged & (res.residual_mm <= EXACT_RESIDUAL_MAX_MM)
    if not np.any(ok):
        raise FkpError(
            f'fkp: msolve found {len(C)} real roots but none refines to legs within '
            f'{EXACT_RESIDUAL_MAX_MM:g} mm (singular configuration?)'
        )
    poses: list[Pose] = []
    for k in np.flatnonzero(ok):
        if any(
            pose_distance(machine, res.position_mm[k], res.R[k], q.position_mm, q.R) <= DEDUPLICATE_MM for q in poses
        ):
            continue
        poses.append(Pose(res.position_mm[k].copy(), res.R[k].copy(), float(res.residual_mm[k])))
    poses.sort(key=lambda q: float(pose_distance(machine, q.position_mm, q.R, ref_p, ref_R)))
    return poses


# -- plug-in solvers ---------------------------------------------------------------------------


@dataclass
class FkpSolution:
    pose: Pose
    method: str  # 'newton' or 'exact': who produced pose
    jumped: bool  # pose is farther than the jump thresholds from `previous` (branch change)
    fell_back: bool  # Newton failed or jumped, so the exact solver answered
    reason: str = ''  # why it fell back, for logs


@runtime_checkable
class FkpSolver(Protocol):
    """What the plant asks of a plug-in FKP solver, once per tick, in tick order.

    ``machine`` is the true machine (hexa_plant.config.Machine: base_mm, platform_mm, home_mm, ...),
    ``lengths_mm`` the six leg lengths (6,) at the tick's sampling instant, ``previous`` the pose of
    the tick before (the start pose the CAM gives at the first tick; None when a caller has none).
    The answer's ``pose`` (position_mm (3,), R (3, 3), residual_mm) is the tool pose; ``method`` 'exact'
    or anything else (a tracking answer), ``fell_back`` counts in the run's fkp_fallbacks."""

    def solve(self, machine, lengths_mm, previous: Pose | None) -> FkpSolution: ...


def _far(machine, pose: Pose, previous: Pose | None, jump_mm: float, jump_rad: float) -> bool:
    if previous is None:
        return False
    return bool(
        np.linalg.norm(pose.position_mm - previous.position_mm) > jump_mm
        or rotation_angle(pose.R, previous.R) > jump_rad
    )


class ExactSolver:
    """msolve at every call; the assembly mode closest to the previous pose (home at the start)."""

    def __init__(
        self,
        *,
        timeout_s: float = EXACT_TIMEOUT_S,
        msolve: str | None = None,
        jump_mm: float = JUMP_MM,
        jump_rad: float = JUMP_RAD,
    ):
        self.timeout_s, self.msolve = timeout_s, msolve
        self.jump_mm, self.jump_rad = jump_mm, jump_rad

    def closest(self, machine, lengths_mm, previous: Pose | None) -> Pose:
        ref_p = None if previous is None else previous.position_mm
        ref_R = None if previous is None else previous.R
        return exact_fkp(machine, lengths_mm, ref_p, ref_R, timeout_s=self.timeout_s, msolve=self.msolve)[0]

    def solve(self, machine, lengths_mm, previous: Pose | None) -> FkpSolution:
        pose = self.closest(machine, lengths_mm, previous)
        return FkpSolution(pose, 'exact', _far(machine, pose, previous, self.jump_mm, self.jump_rad), False)


class NewtonSolver:
    """The paper's simulator: MGDexact + closest solution at the first call, then MGDhybride.

    Tracks by Newton from the previous pose; when Newton does not converge or jumps to another
    assembly mode, the exact solver answers with the mode closest to the previous pose.
    """

    def __init__(
        self,
        *,
        tol_mm: float = NEWTON_TOL_MM,
        max_iter: int = NEWTON_MAX_ITER,
        jump_mm: float = JUMP_MM,
        jump_rad: float = JUMP_RAD,
        timeout_s: float = EXACT_TIMEOUT_S,
        msolve: str | None = None,
    ):
        self.tol_mm, self.max_iter = tol_mm, max_iter
        self.jump_mm, self.jump_rad = jump_mm, jump_rad
        self.exact = ExactSolver(timeout_s=timeout_s, msolve=msolve, jump_mm=jump_mm, jump_rad=jump_rad)
        self.started = False

    def reset(self) -> None:
        self.started = False

    def solve(self, machine, lengths_mm, previous: Pose | None) -> FkpSolution:
        if not self.started or previous is None:
            sol = self.exact.solve(machine, lengths_mm, previous)
            self.started = True
            return sol
        res = newton_fkp(
            machine,
            np.asarray(lengths_mm, float)[None, :],
            previous.position_mm,
            previous.R,
            tol_mm=self.tol_mm,
            max_iter=self.max_iter,
            jump_mm=self.jump_mm,
            jump_rad=self.jump_rad,
        )
        if res.converged[0] and not res.jumped[0]:
            return FkpSolution(Pose(res.position_mm[0], res.R[0], float(res.residual_mm[0])), 'newton', False, False)
        reason = (
            'newton jumped to another assembly mode'
            if res.converged[0]
            else f'newton did not converge (residual {res.residual_mm[0]:.3g} mm, condition {res.condition[0]:.3g})'
        )
        pose = self.exact.closest(machine, lengths_mm, previous)
        return FkpSolution(pose, 'exact', _far(machine, pose, previous, self.jump_mm, self.jump_rad), True, reason)


#: Built-in solvers by name: 'module:Class' (the plant's own tracking lives with the plant).
_BUILTIN = {
    'tracking': 'hexa_plant.plant_model:TrackingSolver',
    'newton': 'hexa_plant.fkp:NewtonSolver',
    'exact': 'hexa_plant.fkp:ExactSolver',
}


def known_solvers() -> list[str]:
    return sorted(_BUILTIN)


def make_fkp_solver(name_or_path: str, **options) -> FkpSolver:
    """An FKP solver: a built-in name (known_solvers(): 'tracking', 'newton', 'exact') or
    'module.path:ClassName' (a class or factory called with **options, or an object that has
    solve). Every caller that picks a solver goes through here; a bad name is one FkpError line."""
    if not isinstance(name_or_path, str) or not name_or_path.strip():
        raise FkpError(f"fkp: solver: {name_or_path!r} is not a solver name or 'module.path:ClassName'")
    name = name_or_path.strip()
    if ':' not in name and name not in _BUILTIN:
        known = ', '.join(repr(k) for k in known_solvers())
        raise FkpError(f"fkp: solver: unknown solver {name!r} (known: {known}, or 'module.path:ClassName')")
    try:
        factory = load_plugin('fkp: solver', name, _BUILTIN)
    except PluginError as exc:  # the one plug-in loader; the plant's callers catch FkpError
        raise FkpError(str(exc)) from None
    if not callable(factory) and options:
        raise FkpError(f'fkp: solver: {name!r} is an object, not a class or factory: it takes no options')
    try:
        solver = factory(**options) if callable(factory) else factory
    except TypeError as exc:
        raise FkpError(f'fkp: solver: {name!r} cannot be made with {options or "no options"}: {exc}') from None
    if not callable(getattr(solver, 'solve', None)):
        raise FkpError(f'fkp: solver: {name!r} has no solve(machine, lengths_mm, previous) method')
    return solver
