"""Forward kinematics: leg lengths -> platform pose (paper §2.5, §5.2.3).

Two solvers and a plug-in seam:

- :func:`newton_fkp` tracks: batched Newton on the six leg equations from a seed pose (the previous
  one), analytic Jacobian, rotation updated multiplicatively. It reports non-convergence, a
  near-singular Jacobian, and a branch jump (a solution far from the seed: another assembly mode).
- :func:`exact_fkp` finds every real assembly mode: the paper's three-point model solved by msolve
  (:mod:`hexa_plant.fkp_exact`), each root refined by Newton on the float system and checked.
- :func:`get_solver` names a solver: ``'newton'`` (the paper's MGDexact at the first point, then
  MGDhybride tracking with an exact fallback), ``'exact'``, or ``'module.path:ClassName'``.

Poses are the tool point C (mm, base frame) and R (platform frame -> base frame).
"""

from __future__ import annotations

import importlib
import math
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from hexa_plant.fkp_exact import (EXACT_TIMEOUT_S, FkpError, poses_from_three_points,
                                  solve_three_points)

__all__ = ["NEWTON_TOL_MM", "NEWTON_MAX_ITER", "JUMP_MM", "JUMP_RAD", "JACOBIAN_COND_MAX",
           "EXACT_RESIDUAL_MAX_MM", "DEDUPLICATE_MM", "EXACT_TIMEOUT_S", "FkpError", "FkpResult", "Pose",
           "FkpSolution", "FkpSolver", "newton_fkp", "exact_fkp", "pose_distance", "rotation_angle",
           "rotation_weight_mm", "get_solver", "NewtonSolver", "ExactSolver", "known_solvers"]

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
# Batches are solved in blocks of this many problems (the working set stays in cache: 1.5x faster
# than one block of 100,000); up to NEWTON_SMALL_BATCH problems go one by one through small-array
# code (a tracking step: ~5x less per-call overhead than the blocked kernel).
NEWTON_BLOCK = 4096
NEWTON_SMALL_BATCH = 4

# Fixed probe vectors for the inverse-norm estimate: solved alongside the Newton step for free.
_PROBES = np.random.default_rng(20240611).standard_normal((6, 2))
_PROBES /= np.linalg.norm(_PROBES, axis=0)


@dataclass
class FkpResult:
    """Batched Newton outcome; use only rows with converged & ~jumped as tracking answers."""
    position_mm: np.ndarray    # (n, 3)
    R: np.ndarray              # (n, 3, 3)
    converged: np.ndarray      # (n,) bool: legs matched to tol_mm with a well-conditioned Jacobian
    iterations: np.ndarray     # (n,) int: Newton steps taken
    residual_mm: np.ndarray    # (n,) max |l_i(pose) - l_i|
    jumped: np.ndarray         # (n,) bool: farther than jump_mm / jump_rad from the seed
    condition: np.ndarray      # (n,) estimated condition number of the scaled Jacobian at the end


@dataclass
class Pose:
    position_mm: np.ndarray    # (3,)
    R: np.ndarray              # (3, 3)
    residual_mm: float = 0.0


# -- rotation helpers --------------------------------------------------------------------------

def _exp_so3(w: np.ndarray) -> np.ndarray:
    """Rodrigues, exp([w]x) = cos(t) I + sin(t)/t [w]x + (1 - cos(t))/t^2 w w^T, for w (3, m) -> (3, 3, m)."""
    theta2 = w[0] ** 2 + w[1] ** 2 + w[2] ** 2
    theta = np.sqrt(theta2)
    small = theta < 1e-4
    safe = np.where(small, 1.0, theta)
    # Taylor series below 1e-4 rad: truncation < theta^4/120, below double precision.
    a = np.where(small, 1.0 - theta2 / 6.0, np.sin(safe) / safe)
    b = np.where(small, 0.5 - theta2 / 24.0, (1.0 - np.cos(safe)) / (safe * safe))
    c = 1.0 - b * theta2                                    # cos(theta)
    E = b * w[:, None, :] * w[None, :, :]
    aw = a * w
    E[0, 0] += c
    E[1, 1] += c
    E[2, 2] += c
    E[0, 1] -= aw[2]
    E[1, 0] += aw[2]
    E[0, 2] += aw[1]
    E[2, 0] -= aw[1]
    E[1, 2] -= aw[0]
    E[2, 1] += aw[0]
    return E


def rotation_angle(R1, R2) -> np.ndarray:
    """Angle (rad) of R1 R2^T, accurate at small angles: ||R1 - R2||_F = 2 sqrt(2) sin(angle / 2)."""
    d = np.linalg.norm(np.asarray(R1, float) - np.asarray(R2, float), axis=(-2, -1))
    return 2.0 * np.arcsin(np.clip(d / (2.0 * np.sqrt(2.0)), 0.0, 1.0))


def rotation_weight_mm(machine) -> float:
    """mm per rad in pose distances: the mean platform joint radius |C B_i|.

    A rotation by a small angle about C moves the platform joints by about this times the angle,
    so position and orientation differences are compared as joint displacements.
    """
    radius = getattr(machine, "joint_radius_mm", None)    # a Machine caches it; duck types compute it
    return radius if radius is not None else float(np.mean(np.linalg.norm(machine.platform_mm, axis=1)))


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
        raise ValueError(f"lengths_mm must be (n, 6), got shape {np.shape(lengths_mm)}")
    n = lengths.shape[0]
    p = np.asarray(seed_position_mm, dtype=float).reshape(-1, 3)
    R = np.asarray(seed_R, dtype=float).reshape(-1, 3, 3)
    if p.shape[0] == 1 and n > 1:
        p = np.broadcast_to(p, (n, 3))
    if R.shape[0] == 1 and n > 1:
        R = np.broadcast_to(R, (n, 3, 3))
    if p.shape[0] != n or R.shape[0] != n:
        raise ValueError(f"{n} length vectors but {p.shape[0]} seed positions and {R.shape[0]} seed rotations")
    if not (np.all(np.isfinite(lengths)) and np.all(lengths > 0)):
        raise FkpError("fkp: lengths_mm: leg lengths must be finite and positive")
    return lengths, p, R


def newton_fkp(machine, lengths_mm, seed_position_mm, seed_R, *, tol_mm: float = NEWTON_TOL_MM,
               max_iter: int = NEWTON_MAX_ITER, jump_mm: float = JUMP_MM,
               jump_rad: float = JUMP_RAD) -> FkpResult:
    """Solve ||C + R b_i - a_i|| = l_i for n problems at once by Newton from the seeds.

    Unknowns per step are (dC, dtheta), R <- exp([dtheta]x) R, so R stays a rotation. The
    Jacobian row of leg i is [n_i, (R b_i) x n_i] (n_i the unit leg vector); its rotation columns
    are divided by r = rotation_weight_mm so that the condition number is dimensionless. Each
    problem stops on its own; the others carry on (active-set compaction).
    """
    lengths, p0, R0 = _as_batch(lengths_mm, seed_position_mm, seed_R)
    n = lengths.shape[0]
    position = np.empty((n, 3))
    R = np.empty((n, 3, 3))
    converged = np.zeros(n, dtype=bool)
    iterations = np.zeros(n, dtype=np.int64)
    residual = np.empty(n)
    condition = np.empty(n)
    if n <= NEWTON_SMALL_BATCH:
        # A tracking step solves one problem: plain small-array code, a fraction of the per-call
        # overhead of the structure-of-arrays kernel.
        b = np.asarray(machine.platform_mm, dtype=float)
        A = np.asarray(machine.base_mm, dtype=float)
        r = rotation_weight_mm(machine)
        for k in range(n):
            (position[k], R[k], converged[k], iterations[k], residual[k],
             condition[k]) = _newton_one(b, A, r, lengths[k], p0[k], R0[k], tol_mm, max_iter)
    # Blocks small enough for the working set (~30 arrays of 6 x block doubles) to stay in cache.
    for s in range(0, n if n > NEWTON_SMALL_BATCH else 0, NEWTON_BLOCK):
        e = min(n, s + NEWTON_BLOCK)
        (position[s:e], R[s:e], converged[s:e], iterations[s:e], residual[s:e],
         condition[s:e]) = _newton_block(machine, lengths[s:e], p0[s:e], R0[s:e], tol_mm, max_iter)
    if math.isinf(jump_mm) and math.isinf(jump_rad):
        jumped = np.zeros(n, dtype=bool)            # the caller judges jumps itself (the plant does)
    else:
        jumped = (np.linalg.norm(position - p0, axis=1) > jump_mm) | (rotation_angle(R, R0) > jump_rad)
    return FkpResult(position, R, converged, iterations, residual, jumped, condition)


def _newton_one(b, A, r, lengths, p0, R0, tol_mm, max_iter):
    """The iteration of _newton_block for a single problem, with (6, 3) arrays."""
    p = np.array(p0, dtype=float)
    R = np.array(R0, dtype=float)
    cond, res, it = np.inf, np.inf, 0
    J = np.empty((6, 6))
    rhs = np.empty((6, 1 + _PROBES.shape[1]))
    rhs[:, 1:] = _PROBES
    for it in range(max_iter + 1):
        rb = b @ R.T                                                # R b_i, (6, 3)
        legs = rb + (p - A)
        norm = np.sqrt(np.einsum("ki,ki->k", legs, legs))
        f = norm - lengths
        res = float(np.max(np.abs(f)))
        if not (res < np.inf) or float(np.max(np.abs(p))) > DIVERGED_MM:
            break
        if it > 0 and res <= tol_mm:
            return p, _polar(R), bool(cond <= JACOBIAN_COND_MAX), it, res, cond
        if it == max_iter:
            break
        unit = legs / norm[:, None]
        J[:, :3] = unit
        J[:, 3] = (rb[:, 1] * unit[:, 2] - rb[:, 2] * unit[:, 1]) / r
        J[:, 4] = (rb[:, 2] * unit[:, 0] - rb[:, 0] * unit[:, 2]) / r
        J[:, 5] = (rb[:, 0] * unit[:, 1] - rb[:, 1] * unit[:, 0]) / r
        G = J.T @ J
        rhs[:, 0] = -(J.T @ f)
        try:
            sol = np.linalg.solve(G, rhs)
            cond = float(np.sqrt(np.trace(G) * np.sqrt(np.max(np.sum(sol[:, 1:] ** 2, axis=0)))))
        except np.linalg.LinAlgError:
            cond = np.inf
        if not cond < np.inf:
            cond = np.inf
            continue                        # singular: stays put, then fails on its condition
        dp, dth = sol[:3, 0], sol[3:, 0] / r
        np_, nth = math.sqrt(dp @ dp), math.sqrt(dth @ dth)
        scale = min(1.0, MAX_STEP_MM / np_ if np_ > 0 else 1.0, MAX_STEP_RAD / nth if nth > 0 else 1.0)
        p = p + scale * dp
        R = _exp_so3_one(scale * dth) @ R
    return p, _polar(R), False, it, res, cond


def _exp_so3_one(w: np.ndarray) -> np.ndarray:
    """_exp_so3 for one rotation vector (3,) with scalar math."""
    x, y, z = float(w[0]), float(w[1]), float(w[2])
    t2 = x * x + y * y + z * z
    if t2 < 1e-8:
        a, b = 1.0 - t2 / 6.0, 0.5 - t2 / 24.0
    else:
        t = math.sqrt(t2)
        a, b = math.sin(t) / t, (1.0 - math.cos(t)) / t2
    c = 1.0 - b * t2
    return np.array([[c + b * x * x, b * x * y - a * z, b * x * z + a * y],
                     [b * x * y + a * z, c + b * y * y, b * y * z - a * x],
                     [b * x * z - a * y, b * y * z + a * x, c + b * z * z]])


def _polar(R: np.ndarray) -> np.ndarray:
    """One Newton-Schulz step towards the nearest rotation (removes rounding drift)."""
    return 1.5 * R - 0.5 * R @ R.T @ R


def _newton_block(machine, lengths, p0, R0, tol_mm, max_iter):
    n = lengths.shape[0]
    b = np.asarray(machine.platform_mm, dtype=float)
    A = np.asarray(machine.base_mm, dtype=float).T[:, :, None]    # (3, 6, 1)
    r = rotation_weight_mm(machine)

    # Structure of arrays: the problem index is the last, contiguous axis, so every step is a
    # handful of long vector operations.
    position = np.array(p0.T, order="C")                             # (3, n), own copy
    R = np.array(np.transpose(R0, (1, 2, 0)), order="C")             # (3, 3, n)
    converged = np.zeros(n, dtype=bool)
    iterations = np.full(n, max_iter, dtype=np.int64)
    residual = np.full(n, np.inf)
    condition = np.full(n, np.inf)

    active = np.arange(n)
    p_a, R_a, l_a = position, R, np.ascontiguousarray(lengths.T)    # (3, m), (3, 3, m), (6, m)
    cond_a = None
    for it in range(max_iter + 1):
        # einsum, not matmul: BLAS rounds a column differently with the stack size, and the
        # plant needs a tick solved alone and inside a stack to give the same bits.
        rb = np.einsum("kj,ijm->ikm", b, R_a, optimize=False)       # R b_i: (3, 6, m)
        legs = rb + p_a[:, None, :] - A
        norm = np.sqrt(legs[0] ** 2 + legs[1] ** 2 + legs[2] ** 2)  # (6, m)
        f = norm - l_a
        res = np.max(np.abs(f), axis=0)
        residual[active] = res
        bad = ~np.isfinite(res) | (np.max(np.abs(p_a), axis=0) > DIVERGED_MM)
        if it == 0:
            # Even a seed already on the solution takes one step: the condition number comes from
            # that step's solve (taken at a point within tol of the answer).
            done = np.zeros_like(bad)
        else:
            at_tol = res <= tol_mm
            done = at_tol & (cond_a <= JACOBIAN_COND_MAX)
            bad |= at_tol & ~done          # on a (near-)singular solution: not trusted
        finished = done | bad
        if np.any(finished):
            idx = active[finished]
            position[:, idx] = p_a[:, finished]
            R[:, :, idx] = R_a[:, :, finished]
            converged[idx] = done[finished]
            iterations[idx] = it
            keep = ~finished
            active, p_a, R_a, l_a = active[keep], p_a[:, keep], R_a[:, :, keep], l_a[:, keep]
            rb, legs, norm, f = rb[:, :, keep], legs[:, :, keep], norm[:, keep], f[:, keep]
        if active.size == 0 or it == max_iter:
            break
        m = active.size
        unit = legs / norm
        J = np.empty((6, 6, m))                                     # (column, leg, problem)
        J[0:3] = unit
        J[3] = (rb[1] * unit[2] - rb[2] * unit[1]) / r
        J[4] = (rb[2] * unit[0] - rb[0] * unit[2]) / r
        J[5] = (rb[0] * unit[1] - rb[1] * unit[0]) / r
        # Normal equations [J^T J | -J^T f | probes]: symmetric positive definite, so elimination
        # needs no pivoting (pivot search and row swaps cost more than the rest of the step).
        system = np.empty((6, 7 + _PROBES.shape[1], m))
        system[:, :6] = np.einsum("ikm,jkm->ijm", J, J)
        system[:, 6] = -np.einsum("ikm,km->im", J, f)
        system[:, 7:] = _PROBES[:, :, None]
        j_norm2 = system[0, 0] + system[1, 1] + system[2, 2] + system[3, 3] + system[4, 4] + system[5, 5]
        sol = _solve_spd6(system)                                   # (6, 1 + probes, m)
        # ||J^-1||^2 = ||(J^T J)^-1|| ~ max over the probes of ||(J^T J)^-1 z|| / ||z||.
        with np.errstate(invalid="ignore"):
            cond_a = np.sqrt(j_norm2 * np.max(np.sum(sol[:, 1:] ** 2, axis=0), axis=0) ** 0.5)
        cond_a[~np.isfinite(cond_a)] = np.inf
        condition[active] = cond_a
        step = sol[:, 0]
        step[:, ~np.isfinite(cond_a)] = 0.0     # singular: stays put, then fails on its condition
        dp, dth = step[0:3], step[3:6] / r
        with np.errstate(divide="ignore", invalid="ignore"):
            scale = np.minimum(1.0, np.minimum(MAX_STEP_MM / np.sqrt(np.sum(dp ** 2, axis=0)),
                                               MAX_STEP_RAD / np.sqrt(np.sum(dth ** 2, axis=0))))
        scale[~np.isfinite(scale)] = 1.0   # zero step
        p_a = p_a + scale * dp
        R_a = _compose(_exp_so3(scale * dth), R_a)

    if active.size:            # hit max_iter
        position[:, active] = p_a
        R[:, :, active] = R_a
    # One polar (Newton-Schulz) step removes rounding drift when poses are reused as seeds for
    # millions of ticks.
    R = 1.5 * R - 0.5 * _compose(R, _compose(np.swapaxes(R, 0, 1), R))
    return position.T, np.transpose(R, (2, 0, 1)), converged, iterations, residual, condition


def _solve_spd6(system: np.ndarray) -> np.ndarray:
    """Gaussian elimination without pivoting on (6, 6 + k, m): [G | rhs] per problem -> x (6, k, m).

    G symmetric positive definite (no pivoting needed, no growth). Vectorized over the problems
    (last axis): several times faster than np.linalg.solve on a stack of 6x6 matrices, whose
    per-matrix LAPACK call dominates. A singular G gives inf/nan, caught by the caller's condition
    test. Overwrites system.
    """
    M = system
    with np.errstate(divide="ignore", invalid="ignore"):
        for k in range(5):
            factor = M[k + 1:, k] / M[k, k]
            M[k + 1:, k + 1:] -= factor[:, None, :] * M[k, None, k + 1:]
        x = np.empty((6, M.shape[1] - 6, M.shape[2]))
        for k in range(5, -1, -1):
            acc = M[k, 6:].copy()
            for j in range(k + 1, 6):
                acc -= M[k, j] * x[j]
            x[k] = acc / M[k, k]
    return x


def _compose(E: np.ndarray, R: np.ndarray) -> np.ndarray:
    """E @ R for (3, 3, m) stacks in structure-of-arrays layout."""
    return np.einsum("ikm,kjm->ijm", E, R, optimize=False)


# -- exact solver ------------------------------------------------------------------------------

def exact_fkp(machine, lengths_mm, reference_position_mm=None, reference_R=None, *,
              timeout_s: float = EXACT_TIMEOUT_S, msolve: str | None = None) -> list[Pose]:
    """Every real assembly mode for lengths_mm (6,), sorted by pose_distance to the reference.

    The reference defaults to the machine's home pose (home_mm, identity). Each msolve root is
    refined by Newton on the float system, must match every leg to EXACT_RESIDUAL_MAX_MM, and
    roots within DEDUPLICATE_MM of each other count once. Raises FkpError when msolve is
    missing, fails, times out, prints something unreadable or no real pose exists.
    """
    lengths = np.asarray(lengths_mm, dtype=float)
    if lengths.shape != (6,):
        raise ValueError(f"lengths_mm must be (6,), got shape {lengths.shape}")
    if not (np.all(np.isfinite(lengths)) and np.all(lengths > 0)):
        raise FkpError("fkp: lengths_mm: leg lengths must be finite and positive")
    ref_p = np.asarray(getattr(machine, "home_mm", np.zeros(3)) if reference_position_mm is None
                       else reference_position_mm, dtype=float).reshape(3)
    ref_R = np.eye(3) if reference_R is None else np.asarray(reference_R, dtype=float).reshape(3, 3)

    points = solve_three_points(machine.base_mm, machine.platform_mm, lengths, msolve=msolve,
                                timeout_s=timeout_s)
    if len(points) == 0:
        raise FkpError(f"fkp: lengths {np.array2string(lengths, precision=3)} mm: no real assembly mode "
                       "(the platform cannot be assembled with these legs)")
    C, R = poses_from_three_points(machine.platform_mm, points)
    res = newton_fkp(machine, np.broadcast_to(lengths, (len(C), 6)), C, R, max_iter=REFINE_MAX_ITER,
                     jump_mm=np.inf, jump_rad=np.inf)
    ok = res.converged & (res.residual_mm <= EXACT_RESIDUAL_MAX_MM)
    if not np.any(ok):
        raise FkpError(f"fkp: msolve found {len(C)} real roots but none refines to legs within "
                       f"{EXACT_RESIDUAL_MAX_MM:g} mm (singular configuration?)")
    poses: list[Pose] = []
    for k in np.flatnonzero(ok):
        if any(pose_distance(machine, res.position_mm[k], res.R[k], q.position_mm, q.R) <= DEDUPLICATE_MM
               for q in poses):
            continue
        poses.append(Pose(res.position_mm[k].copy(), res.R[k].copy(), float(res.residual_mm[k])))
    poses.sort(key=lambda q: float(pose_distance(machine, q.position_mm, q.R, ref_p, ref_R)))
    return poses


# -- plug-in solvers ---------------------------------------------------------------------------

@dataclass
class FkpSolution:
    pose: Pose
    method: str            # 'newton' or 'exact': who produced pose
    jumped: bool           # pose is farther than the jump thresholds from `previous` (branch change)
    fell_back: bool        # Newton failed or jumped, so the exact solver answered
    reason: str = ""       # why it fell back, for logs


@runtime_checkable
class FkpSolver(Protocol):
    def solve(self, machine, lengths_mm, previous: Pose | None) -> FkpSolution: ...


def _far(machine, pose: Pose, previous: Pose | None, jump_mm: float, jump_rad: float) -> bool:
    if previous is None:
        return False
    return bool(np.linalg.norm(pose.position_mm - previous.position_mm) > jump_mm
                or rotation_angle(pose.R, previous.R) > jump_rad)


class ExactSolver:
    """msolve at every call; the assembly mode closest to the previous pose (home at the start)."""

    def __init__(self, *, timeout_s: float = EXACT_TIMEOUT_S, msolve: str | None = None,
                 jump_mm: float = JUMP_MM, jump_rad: float = JUMP_RAD):
        self.timeout_s, self.msolve = timeout_s, msolve
        self.jump_mm, self.jump_rad = jump_mm, jump_rad

    def closest(self, machine, lengths_mm, previous: Pose | None) -> Pose:
        ref_p = None if previous is None else previous.position_mm
        ref_R = None if previous is None else previous.R
        return exact_fkp(machine, lengths_mm, ref_p, ref_R, timeout_s=self.timeout_s, msolve=self.msolve)[0]

    def solve(self, machine, lengths_mm, previous: Pose | None) -> FkpSolution:
        pose = self.closest(machine, lengths_mm, previous)
        return FkpSolution(pose, "exact", _far(machine, pose, previous, self.jump_mm, self.jump_rad), False)


class NewtonSolver:
    """The paper's simulator: MGDexact + closest solution at the first call, then MGDhybride.

    Tracks by Newton from the previous pose; when Newton does not converge or jumps to another
    assembly mode, the exact solver answers with the mode closest to the previous pose.
    """

    def __init__(self, *, tol_mm: float = NEWTON_TOL_MM, max_iter: int = NEWTON_MAX_ITER,
                 jump_mm: float = JUMP_MM, jump_rad: float = JUMP_RAD, timeout_s: float = EXACT_TIMEOUT_S,
                 msolve: str | None = None):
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
        res = newton_fkp(machine, np.asarray(lengths_mm, float)[None, :], previous.position_mm, previous.R,
                         tol_mm=self.tol_mm, max_iter=self.max_iter, jump_mm=self.jump_mm, jump_rad=self.jump_rad)
        if res.converged[0] and not res.jumped[0]:
            return FkpSolution(Pose(res.position_mm[0], res.R[0], float(res.residual_mm[0])), "newton", False, False)
        reason = ("newton jumped to another assembly mode" if res.converged[0]
                  else f"newton did not converge (residual {res.residual_mm[0]:.3g} mm, "
                       f"condition {res.condition[0]:.3g})")
        pose = self.exact.closest(machine, lengths_mm, previous)
        return FkpSolution(pose, "exact", _far(machine, pose, previous, self.jump_mm, self.jump_rad), True, reason)


_BUILTIN = {"newton": NewtonSolver, "exact": ExactSolver}


def known_solvers() -> list[str]:
    return sorted(_BUILTIN)


def get_solver(name: str, **options) -> FkpSolver:
    """A solver by name: 'newton', 'exact', or 'module.path:ClassName' (called with **options)."""
    if name in _BUILTIN:
        return _BUILTIN[name](**options)
    known = ", ".join(repr(k) for k in known_solvers())
    if ":" not in name:
        raise FkpError(f"fkp: solver: unknown solver {name!r} (known: {known}, or 'module.path:ClassName')")
    module_name, _, attr = name.partition(":")
    try:
        module = importlib.import_module(module_name)
    except ImportError as exc:
        raise FkpError(f"fkp: solver: cannot import {module_name!r} for {name!r}: {exc}") from None
    try:
        factory = getattr(module, attr)
    except AttributeError:
        raise FkpError(f"fkp: solver: module {module_name!r} has no {attr!r}") from None
    if not callable(factory) and options:
        raise FkpError(f"fkp: solver: {name!r} is an object, not a class or factory: it takes no options")
    solver = factory(**options) if callable(factory) else factory
    if not callable(getattr(solver, "solve", None)):
        raise FkpError(f"fkp: solver: {name!r} has no solve(machine, lengths_mm, previous) method")
    return solver
