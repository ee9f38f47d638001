"""The per-period loop of hexa_cnc.trajectory_planner, compiled (numba): tp.c ``tpRunCycle``.

A program of a few seconds is thousands of trajectory periods, each a few dozen scalar
operations that depend on the previous period: interpreted, the loop alone took ~10x the paper
profile's whole set-point source. Compiled it is the same scalar arithmetic in the same order
(no fast-math: no reassociation, no FMA contraction), so its floats are those of the Python
statement-by-statement transcription it replaced. error_model='numpy' as hexa_plant.kernels.

Inputs, per queued segment i (constants once the queue is finalized and the feed override is 1):
target (length), a_t (``tcGetTangentialMaxAccel``), v_t (``tpGetRealTargetVel``), vf
(``tpGetRealFinalVel`` with the next segment), stops (TC_TERM_COND_STOP or _EXACT), parabolic
(TC_TERM_COND_PARABOLIC), tangent (TC_TERM_COND_TANGENT), bv_this (tc->blend_vel from
``tpComputeBlendVelocity`` of the pair i, i+1). Output: per period k = 0 .. K the active segment,
its progress, the blending next segment (-1: none), its progress, and both speeds.
"""

from __future__ import annotations

import math
import sys

import numpy as np
from numba import njit

TP_POS_EPSILON = 1e-12
TP_VEL_EPSILON = 1e-8
TP_TIME_EPSILON = 1e-12


@njit(cache=True, nogil=True, error_model='numpy')
def _update(i, final_vel, Tc, target, a_t, v_t, stops, prog, vel, cyc, tvel, split, remove, fdec):
    """tpUpdateCycle: tpCalculateTrapezoidalAccel, tcUpdateDistFromAccel, tpCheckEndCondition."""
    # tpCalculateTrapezoidalAccel
    dx = target[i] - prog[i]
    amax = a_t[i]
    dt_c = cyc[i]
    cv = vel[i]
    tmp_adt = amax * dt_c * 0.5
    term3 = tmp_adt * tmp_adt
    discr = final_vel * final_vel + amax * (2.0 * dx - cv * dt_c) + term3
    maxnewvel = -tmp_adt
    if discr > term3:
        maxnewvel += math.sqrt(discr)
    vt = v_t[i]
    if maxnewvel > vt:
        newvel = vt
    elif maxnewvel < -vt:
        newvel = -vt
    else:
        newvel = maxnewvel
    acc = (newvel - cv) / (dt_c if dt_c > TP_TIME_EPSILON else TP_TIME_EPSILON)
    if acc > amax:
        acc = amax
    elif acc < -amax:
        acc = -amax
    # tcUpdateDistFromAccel
    v_next = cv + acc * dt_c
    if v_next < 0.0:
        v_next = 0.0
        if dx < cv * dt_c:
            prog[i] = target[i]
    else:
        p = prog[i] + (v_next + cv) * 0.5 * dt_c
        if p > target[i]:
            p = target[i]
        elif p < 0.0:
            p = 0.0
        prog[i] = p
    vel[i] = v_next
    fdec[i] = abs(maxnewvel - v_next) < TP_VEL_EPSILON and acc < 0.0
    # tpCheckEndCondition
    cyc[i] = Tc
    dx = target[i] - prog[i]
    if dx <= TP_POS_EPSILON:
        prog[i] = target[i]
        split[i] = True
        cyc[i] = 0.0
        tvel[i] = v_next
        if stops[i]:
            remove[i] = True
        return
    if stops[i]:
        return
    v_f = final_vel
    v_avg = (v_next + v_f) / 2.0
    dt = TP_TIME_EPSILON / 2.0
    if v_avg > TP_VEL_EPSILON:
        dt = max(dt, dx / v_avg)
    elif dx > v_avg * Tc and dx > TP_POS_EPSILON:
        return
    a = (v_f - v_next) / dt
    if a > amax or a < -amax:  # sat_inplace
        a = amax if a > 0.0 else -amax
        disc = (v_next / a) ** 2 + 2.0 / a * dx
        if disc < 0.0:
            return
        if disc < TP_TIME_EPSILON * TP_TIME_EPSILON:
            dt = -v_next / a
        elif a > 0.0:
            dt = -v_next / a + math.sqrt(disc)
        else:
            dt = -v_next / a - math.sqrt(disc)
        v_f = v_next + dt * a
    if dt < TP_TIME_EPSILON:
        prog[i] = target[i]
        split[i] = True
        cyc[i] = 0.0
        tvel[i] = v_f
    elif dt < Tc:
        split[i] = True
        cyc[i] = dt
        tvel[i] = v_f


@njit(cache=True, nogil=True, error_model='numpy')
def run_cycles(Tc, target, a_t, v_t, vf, stops, parabolic, tangent, bv_this, max_cycles):
    """TpRunCycle until the queue is empty: (seg_a, prog_a, seg_b, prog_b, vel_a, vel_b), K+1 rows;
    K = -1 (empty arrays) when the program needs more than max_cycles periods."""
    n = target.shape[0]
    prog = np.zeros(n)
    vel = np.zeros(n)
    cyc = np.full(n, Tc)
    tvel = np.zeros(n)
    split = np.zeros(n, dtype=np.bool_)
    remove = np.zeros(n, dtype=np.bool_)
    bnext = np.zeros(n, dtype=np.bool_)
    fdec = np.zeros(n, dtype=np.bool_)
    active = np.zeros(n, dtype=np.bool_)
    cap = 1024
    seg_a = np.empty(cap, dtype=np.int64)
    seg_b = np.empty(cap, dtype=np.int64)
    out = np.empty((cap, 4))
    seg_a[0], seg_b[0] = 0, -1
    out[0, 0] = out[0, 1] = out[0, 2] = out[0, 3] = 0.0
    m = 1
    h = 0
    while h < n:
        if m >= max_cycles:
            return seg_a[:0], out[:0, 0], seg_b[:0], out[:0, 1], out[:0, 2], out[:0, 3]
        if m == cap:
            cap *= 2
            seg_a2 = np.empty(cap, dtype=np.int64)
            seg_b2 = np.empty(cap, dtype=np.int64)
            out2 = np.empty((cap, 4))
            seg_a2[:m] = seg_a[:m]
            seg_b2[:m] = seg_b[:m]
            out2[:m] = out[:m]
            seg_a, seg_b, out = seg_a2, seg_b2, out2
        has_next = h + 1 < n
        j = h + 1
        moved = False
        if not active[h]:  # tpActivateSegment
            active[h] = True
            bnext[h] = False
            fdec[h] = False
        if split[h]:
            # tpHandleSplitCycle
            if not remove[h]:
                prog[h] = target[h]
                remove[h] = True
                if has_next:
                    if tangent[h]:
                        cyc[j] = Tc - cyc[h]
                        vel[j] = tvel[h]
                    _update(j, vf[j] if j + 1 < n else 0.0, Tc, target, a_t, v_t, stops, prog, vel, cyc, tvel,
                            split, remove, fdec)  # fmt: skip
                    moved = True
        elif not remove[h]:
            # tpHandleRegularCycle
            cyc[h] = Tc
            _update(h, vf[h] if has_next else 0.0, Tc, target, a_t, v_t, stops, prog, vel, cyc, tvel,
                    split, remove, fdec)  # fmt: skip
            # tcIsBlending (tc->blend_vel from tpComputeBlendVelocity; 0 without a next segment)
            if has_next:
                bnext[h] = bnext[h] or (parabolic[h] and fdec[h] and vel[h] < bv_this[h])
                if bnext[h]:
                    # tpUpdateBlend: the next segment runs this period too (its target velocity is its
                    # reqvel: tpGetRealTargetVel of an unsynchronized move), with no next of its own
                    _update(j, 0.0, Tc, target, a_t, v_t, stops, prog, vel, cyc, tvel, split, remove, fdec)
                    moved = True
        if remove[h]:  # tpCompleteSegment
            vel[h] = 0.0
            h += 1
            if h < n:
                seg_a[m], seg_b[m] = h, -1
                out[m, 0], out[m, 1], out[m, 2], out[m, 3] = prog[h], 0.0, vel[h], 0.0
            else:
                seg_a[m], seg_b[m] = n - 1, -1
                out[m, 0], out[m, 1], out[m, 2], out[m, 3] = target[n - 1], 0.0, 0.0, 0.0
        elif moved:
            seg_a[m], seg_b[m] = h, j
            out[m, 0], out[m, 1], out[m, 2], out[m, 3] = prog[h], prog[j], vel[h], vel[j]
        else:
            seg_a[m], seg_b[m] = h, -1
            out[m, 0], out[m, 1], out[m, 2], out[m, 3] = prog[h], 0.0, vel[h], 0.0
        m += 1
    return seg_a[:m], out[:m, 0], seg_b[:m], out[:m, 1], out[:m, 2], out[:m, 3]


def warm_up() -> dict[str, str]:
    """Run run_cycles once on a one-segment program (the argument types a plan passes), so numba
    compiles and caches it before a run needs it (for hexa_eval.kernel_warm_up); returns
    hexa_plant.kernels.kernel_report of this module ('compiled' or 'cached')."""
    from hexa_plant.kernels import kernel_report

    one = np.ones(1)
    yes, no = np.ones(1, dtype=np.bool_), np.zeros(1, dtype=np.bool_)
    run_cycles(0.001, one, one * 100.0, one * 10.0, one * 0.0, yes, no, no, one * 0.0, 10_000)
    return kernel_report(sys.modules[__name__])
