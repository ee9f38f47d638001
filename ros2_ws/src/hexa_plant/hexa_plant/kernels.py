"""Compiled inner loops of hexa_plant's kinematics: the IKP and the Newton FKP iteration (numba).

numpy spends small stacks on per-operation overhead (~150 array operations, each a few
microseconds, for one Newton step of one pose) and large stacks on memory traffic (a dozen
(6, 6, n) temporaries). Compiled, a pose is a few hundred floating-point operations in
registers. Poses are independent and go through the same scalar code, so a pose gives the same
bits alone and inside a stack of any size; no fast-math (no reassociation, no contraction into
FMA), so every sum is in the order written. error_model='numpy': a division by zero gives
inf/NaN as in numpy (a singular problem), not ZeroDivisionError.

Newton: unknowns per step are (dC, dtheta), R <- exp([dtheta]x) R. The Jacobian row of leg i is
[n_i, (R b_i) x n_i / r] (n_i the unit leg vector, r the joint radius so that the condition
number is dimensionless). The normal equations [J^T J | -J^T f | probes] are symmetric positive
definite: Gaussian elimination without pivoting. The probes give an estimate of ||(J^T J)^-1||.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

#: Taylor series of Rodrigues' coefficients below this angle (rad): truncation < theta^4 / 120.
SMALL_ANGLE_RAD = 1e-4


@njit(cache=True, nogil=True, error_model='numpy')
def _rotation_step(w0, w1, w2, R, out):
    """Out = exp([w]x) @ R for one rotation vector w and a (3, 3) R."""
    t2 = w0 * w0 + w1 * w1 + w2 * w2
    t = math.sqrt(t2)
    if t < SMALL_ANGLE_RAD:
        a = 1.0 - t2 / 6.0
        b = 0.5 - t2 / 24.0
    else:
        a = math.sin(t) / t
        b = (1.0 - math.cos(t)) / (t * t)
    c = 1.0 - b * t2
    E00, E01, E02 = c + b * w0 * w0, b * w0 * w1 - a * w2, b * w0 * w2 + a * w1
    E10, E11, E12 = b * w1 * w0 + a * w2, c + b * w1 * w1, b * w1 * w2 - a * w0
    E20, E21, E22 = b * w2 * w0 - a * w1, b * w2 * w1 + a * w0, c + b * w2 * w2
    for j in range(3):
        r0, r1, r2 = R[0, j], R[1, j], R[2, j]
        out[0, j] = E00 * r0 + E01 * r1 + E02 * r2
        out[1, j] = E10 * r0 + E11 * r1 + E12 * r2
        out[2, j] = E20 * r0 + E21 * r1 + E22 * r2


@njit(cache=True, nogil=True, error_model='numpy')
def _leg_vectors(b, A, p, R, rb, legs):
    """R b_k and the leg vectors A_k -> B_k = C + R b_k of one pose, (6, 3) each."""
    for k in range(6):
        for i in range(3):
            rb[k, i] = R[i, 0] * b[k, 0] + R[i, 1] * b[k, 1] + R[i, 2] * b[k, 2]
            legs[k, i] = rb[k, i] + (p[i] - A[k, i])


@njit(cache=True, nogil=True, error_model='numpy')
def ikp(b, A, position, R, out):
    """Leg lengths out (n, 6) of poses position (n, 3), R (n, 3, 3)."""
    rb = np.empty((6, 3))
    legs = np.empty((6, 3))
    for q in range(position.shape[0]):
        _leg_vectors(b, A, position[q], R[q], rb, legs)
        for k in range(6):
            out[q, k] = math.sqrt(legs[k, 0] * legs[k, 0] + legs[k, 1] * legs[k, 1] + legs[k, 2] * legs[k, 2])


@njit(cache=True, nogil=True, error_model='numpy')
def newton(
    b,
    A,
    r,
    lengths,
    p0,
    R0,
    probes,
    tol_mm,
    max_iter,
    cond_max,
    max_step_mm,
    max_step_rad,
    diverged_mm,
    position,
    R_out,
    converged,
    iterations,
    residual,
    condition,
):
    """Newton for every row of lengths (n, 6) from seeds p0 (n, 3), R0 (n, 3, 3); writes the outputs.

    A row stops when every leg is matched to tol_mm after at least one step (converged if the
    condition number is <= cond_max, not trusted otherwise), when it diverges or turns non-finite,
    or after max_iter steps. Rotations get one Newton-Schulz polar step at the end.
    """
    n = lengths.shape[0]
    k_probes = probes.shape[1]
    legs = np.empty((6, 3))
    rb = np.empty((6, 3))
    f = np.empty(6)
    J = np.empty((6, 6))
    M = np.empty((6, 7 + k_probes))
    x = np.empty((6, 1 + k_probes))
    p = np.empty(3)
    Rc = np.empty((3, 3))
    Rn = np.empty((3, 3))
    for q in range(n):
        for i in range(3):
            p[i] = p0[q, i]
            for j in range(3):
                Rc[i, j] = R0[q, i, j]
        cond = np.inf
        ok = False
        its = max_iter
        res = np.inf
        for it in range(max_iter + 1):
            res = 0.0
            finite = True
            _leg_vectors(b, A, p, Rc, rb, legs)
            for k in range(6):
                norm = math.sqrt(legs[k, 0] * legs[k, 0] + legs[k, 1] * legs[k, 1] + legs[k, 2] * legs[k, 2])
                f[k] = norm - lengths[q, k]
                if not math.isfinite(f[k]):
                    finite = False
                elif abs(f[k]) > res:
                    res = abs(f[k])
                for i in range(3):
                    J[k, i] = legs[k, i] / norm
            if not finite:
                res = np.inf
            if not finite or max(abs(p[0]), abs(p[1]), abs(p[2])) > diverged_mm:
                its = it
                break
            if it > 0 and res <= tol_mm:
                ok = cond <= cond_max  # on a (near-)singular solution: not trusted
                its = it
                break
            if it == max_iter:
                break
            for k in range(6):  # rotation columns: (R b_k) x n_k / r
                J[k, 3] = (rb[k, 1] * J[k, 2] - rb[k, 2] * J[k, 1]) / r
                J[k, 4] = (rb[k, 2] * J[k, 0] - rb[k, 0] * J[k, 2]) / r
                J[k, 5] = (rb[k, 0] * J[k, 1] - rb[k, 1] * J[k, 0]) / r
            trace = 0.0
            for i in range(6):
                for j in range(i, 6):
                    s = 0.0
                    for k in range(6):
                        s += J[k, i] * J[k, j]
                    M[i, j] = s
                    M[j, i] = s
                trace += M[i, i]
                s = 0.0
                for k in range(6):
                    s += J[k, i] * f[k]
                M[i, 6] = -s
                for c in range(k_probes):
                    M[i, 7 + c] = probes[i, c]
            # elimination without pivoting, then back substitution for the 1 + k_probes columns
            for k in range(5):
                for i in range(k + 1, 6):
                    factor = M[i, k] / M[k, k]
                    for j in range(k + 1, 7 + k_probes):
                        M[i, j] -= factor * M[k, j]
            for k in range(5, -1, -1):
                for c in range(1 + k_probes):
                    acc = M[k, 6 + c]
                    for j in range(k + 1, 6):
                        acc -= M[k, j] * x[j, c]
                    x[k, c] = acc / M[k, k]
            # ||J^-1||^2 = ||(J^T J)^-1|| ~ max over the probes of ||(J^T J)^-1 z|| (||z|| = 1)
            worst = 0.0
            for c in range(1, 1 + k_probes):
                s = 0.0
                for i in range(6):
                    s += x[i, c] * x[i, c]
                if math.isnan(s) or s > worst:  # a NaN stays: singular, caught below
                    worst = s
            cond = math.sqrt(trace * math.sqrt(worst))
            if not math.isfinite(cond):
                cond = np.inf
                continue  # singular: stays put, then fails on its condition
            d0, d1, d2 = x[0, 0], x[1, 0], x[2, 0]
            w0, w1, w2 = x[3, 0] / r, x[4, 0] / r, x[5, 0] / r
            scale = 1.0
            dn = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
            wn = math.sqrt(w0 * w0 + w1 * w1 + w2 * w2)
            if dn > 0.0 and max_step_mm / dn < scale:
                scale = max_step_mm / dn
            if wn > 0.0 and max_step_rad / wn < scale:
                scale = max_step_rad / wn
            p[0] += scale * d0
            p[1] += scale * d1
            p[2] += scale * d2
            _rotation_step(scale * w0, scale * w1, scale * w2, Rc, Rn)
            Rc[:, :] = Rn
        converged[q] = ok
        iterations[q] = its
        residual[q] = res
        condition[q] = cond
        for i in range(3):
            position[q, i] = p[i]
        # one Newton-Schulz step towards the nearest rotation: removes rounding drift
        for i in range(3):
            for j in range(3):
                s = 0.0
                for k in range(3):
                    t = Rc[0, k] * Rc[0, j] + Rc[1, k] * Rc[1, j] + Rc[2, k] * Rc[2, j]  # (R^T R)[k, j]
                    s += Rc[i, k] * t
                R_out[q, i, j] = 1.5 * Rc[i, j] - 0.5 * s


@njit(cache=True, nogil=True, error_model='numpy')
def _quantize(x, resolution):
    """hexa_plant.errors.quantize on a float: np.round's decimals=0 is rint (half to even)."""
    if resolution == 0.0:
        return x
    return np.rint(x / resolution) * resolution


@njit(cache=True, nogil=True, error_model='numpy')
def motion(
    cmd,
    ideal,
    encoder,
    noise,
    encoder_mm,
    previous,
    first_tick,
    jitter_s,
    time_resolution_s,
    skew_s,
    T_s_s,
    timing,
    actual,
    measured,
    sampled,
):
    """Axes and sensors of m ticks (plant_model.Plant.move), (m, 6) each, the same operations in
    the same order as the numpy expressions documented there. ideal: the axis stops where its
    quantized reading equals the command (actual = q(cmd) - noise); otherwise cmd already holds
    the axis model's leg lengths and encoder (m, 6) what its encoder side is at (the leg itself for
    the first-order model, the motor for the second-order one; unread when ideal). timing: sample
    at the tick's real instant, linearly between the previous and this tick's true lengths."""
    m = cmd.shape[0]
    for j in range(m):
        nominal = (first_tick + j) * T_s_s
        offset = _quantize(nominal + jitter_s[j], time_resolution_s) - nominal
        for i in range(6):
            a = _quantize(cmd[j, i], encoder_mm) - noise[j, i] if ideal else cmd[j, i]
            actual[j, i] = a
            measured[j, i] = _quantize((a if ideal else encoder[j, i]) + noise[j, i], encoder_mm)
            before = previous[i] if j == 0 else actual[j - 1, i]
            sampled[j, i] = a + (a - before) * (offset - skew_s[i]) / T_s_s if timing else a


@njit(cache=True, nogil=True, error_model='numpy')
def first_order_axes(tau, v_max, a_max, T_s, u, length, velocity, out):
    """The first-order axes of m ticks (hexa_plant.actuator.AxisModel.step, the same operations in
    the same order: clip is min(max(.)) on a finite value): per tick and axis, from the command u
    (m, 6), length (6,) and velocity (6,) updated in place; out (m, 6) gets the lengths."""
    for j in range(u.shape[0]):
        for i in range(6):
            a = min(max((u[j, i] - velocity[i]) / tau, -a_max), a_max)
            v = min(max(velocity[i] + a * T_s, -v_max), v_max)
            velocity[i] = v
            length[i] = length[i] + v * T_s
            out[j, i] = length[i]


@njit(cache=True, nogil=True, error_model='numpy')
def second_order_axes(Phi, Gamma, gain, v_max, force_max, u, state, load, motor):
    """The two-mass axes of m ticks (hexa_plant.actuator.SecondOrderAxisModel): per tick and axis
    the velocity loop's force from the command u (m, 6) and the motor velocity at the tick's start,
    then the exact map s <- Phi s + Gamma F of state (6, 4) = (x_l, x_m - x_l, v_m, v_l), updated in
    place; load (m, 6) gets x_l, motor (m, 6) x_m. Phi's first column is e_0: x_l moves by increments."""
    for j in range(u.shape[0]):
        for i in range(6):
            c = min(max(u[j, i], -v_max), v_max)
            f = min(max(gain * (c - state[i, 2]), -force_max), force_max)
            x, d, vm, vl = state[i, 0], state[i, 1], state[i, 2], state[i, 3]
            x = x + (Phi[0, 1] * d + Phi[0, 2] * vm + Phi[0, 3] * vl + Gamma[0] * f)
            d2 = Phi[1, 1] * d + Phi[1, 2] * vm + Phi[1, 3] * vl + Gamma[1] * f
            vm2 = Phi[2, 1] * d + Phi[2, 2] * vm + Phi[2, 3] * vl + Gamma[2] * f
            vl2 = Phi[3, 1] * d + Phi[3, 2] * vm + Phi[3, 3] * vl + Gamma[3] * f
            state[i, 0], state[i, 1], state[i, 2], state[i, 3] = x, d2, vm2, vl2
            load[j, i] = x
            motor[j, i] = x + d2


@njit(cache=True, nogil=True, error_model='numpy')
def quaternions(R, out):
    """Unit quaternions out (n, 4) (x, y, z, w), w >= 0, of rotation matrices R (n, 3, 3):
    scipy's Rotation.from_matrix algorithm (kinematics.quaternions_from_matrices), per matrix."""
    for m in range(R.shape[0]):
        d0, d1, d2 = R[m, 0, 0], R[m, 1, 1], R[m, 2, 2]
        trace = d0 + d1 + d2
        choice, best = 0, d0  # np.argmax of (d0, d1, d2, trace): the first largest
        if d1 > best:
            choice, best = 1, d1
        if d2 > best:
            choice, best = 2, d2
        if trace > best:
            choice = 3
        q = out[m]
        if choice == 3:
            q[0] = R[m, 2, 1] - R[m, 1, 2]
            q[1] = R[m, 0, 2] - R[m, 2, 0]
            q[2] = R[m, 1, 0] - R[m, 0, 1]
            q[3] = 1.0 + trace
        else:
            i = choice
            j, k = (i + 1) % 3, (i + 2) % 3
            q[i] = 1.0 - trace + 2.0 * R[m, i, i]
            q[j] = R[m, j, i] + R[m, i, j]
            q[k] = R[m, k, i] + R[m, i, k]
            q[3] = R[m, k, j] - R[m, j, k]
        norm = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
        sign = -1.0 if q[3] / norm < 0.0 else 1.0
        for c in range(4):
            q[c] = sign * (q[c] / norm)


def kernel_report(module) -> dict[str, str]:
    """Per public kernel of module (a numba dispatcher whose name has no leading underscore):
    'compiled' when this process compiled it (numba's cache missed), 'cached' when it was
    loaded from the cache, 'unused' when it has not run here. The helpers a kernel calls are
    compiled into it, so they are not listed."""
    from numba.core.registry import CPUDispatcher

    out = {}
    for name, f in sorted(vars(module).items()):
        if isinstance(f, CPUDispatcher) and not name.startswith('_'):
            out[name] = (
                'compiled'
                if f.stats.cache_misses
                else 'cached'
                if f.stats.cache_hits
                else 'unused'
                if not f.signatures
                else 'compiled'
            )
    return out
