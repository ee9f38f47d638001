"""Pre-run verification: can this machine do this task? Every violation of every limit, not the first.

The task is sampled every dt_s (1 ms by default, the servo period) and, at each sample, the nominal
machine's leg lengths, speeds, accelerations and jerks, the base and platform joint angles, the
distance between every two leg axes, the platform/base clearance and the inverse condition number of
the homogenised Jacobian (hexa_plant.jacobian) are computed. Leg speed and acceleration are analytic
(hexa_plant.kinematics.leg_rates); leg jerk is the central difference of the analytic acceleration over
+-dt_s (what a servo running at dt_s sees: an acceleration step, a curvature jump at speed, is a jerk of
step / (2 dt_s)).

Between samples: every discrete local extremum that comes within one step's change of its limit is
bracketed by its two neighbours and refined by golden-section search on the exact function, so an
excursion that starts and ends between two samples is found; the ends of every violation are refined
by bisection. A violation is one leg (or leg pair) over one limit on one segment: its time span, its
peak against the limit and by how much. See docs/check.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from hexa_plant import jacobian

CHECK_DT_S = 1e-3
GOLDEN_ITERATIONS = 28  # a 2 ms bracket to 3e-9 s
BISECTIONS = 26  # 1 ms to 1.5e-11 s
#: Refined candidates per limit at most (the worst first): a task over a limit everywhere has one
#: violation per leg and segment anyway.
MAX_CANDIDATES = 20_000
MAX_SAMPLES = 20_000_000
_GOLDEN = (math.sqrt(5.0) - 1.0) / 2.0


@dataclass(frozen=True)
class Measure:
    """One checked quantity: its channels (legs, joints or leg pairs), unit and display scale."""

    name: str  # e.g. 'leg_speed'
    what: str  # words for a report
    unit: str
    scale: float  # display value = core value * scale
    upper: bool  # True: the limit is a maximum; False: a minimum
    channels: str  # 'leg', 'pair' or 'machine'


MEASURES = {
    m.name: m
    for m in (
        Measure('leg_length_max', 'length', 'mm', 1.0, True, 'leg'),
        Measure('leg_length_min', 'length', 'mm', 1.0, False, 'leg'),
        Measure('leg_speed', 'speed', 'mm/s', 1.0, True, 'leg'),
        Measure('leg_accel', 'acceleration', 'mm/s^2', 1.0, True, 'leg'),
        Measure('leg_jerk', 'jerk', 'mm/s^3', 1.0, True, 'leg'),
        Measure('base_joint', 'base joint angle', 'deg', 180.0 / math.pi, True, 'leg'),
        Measure('platform_joint', 'platform joint angle', 'deg', 180.0 / math.pi, True, 'leg'),
        Measure('leg_distance', 'leg-leg axis distance', 'mm', 1.0, False, 'pair'),
        Measure('clearance', 'platform/base clearance', 'mm', 1.0, False, 'machine'),
        Measure('conditioning', 'inverse condition number (homogenised Jacobian)', '', 1.0, False, 'machine'),
    )
}


def machine_limits(machine) -> dict:
    """Limit of each measure the machine has (core units: mm, s, rad); a missing limit is not checked."""
    out = {
        'leg_length_max': machine.leg_max_mm,
        'leg_length_min': machine.leg_min_mm,
        'leg_speed': machine.leg_speed_max_mm_s,
        'leg_accel': machine.leg_accel_max_mm_s2,
        'leg_jerk': machine.leg_jerk_max_mm_s3,
        'base_joint': machine.base_joint_max_rad,
        'platform_joint': machine.platform_joint_max_rad,
        'leg_distance': machine.strut_diameter_mm,
        'clearance': machine.clearance_min_mm,
        'conditioning': machine.conditioning_min,
    }
    return {k: float(v) for k, v in out.items() if v is not None}


def channel_name(measure: Measure, c: int) -> str:
    if measure.channels == 'leg':
        return f'leg {c + 1}'
    if measure.channels == 'pair':
        i, j = jacobian.LEG_PAIRS[c]
        return f'legs {i + 1}-{j + 1}'
    return 'machine'


@dataclass
class Violation:
    measure: str
    channel: int
    segment: int
    where: str  # task segment label, with the G-code file:line where there is one
    t_start_s: float
    t_end_s: float
    t_peak_s: float
    peak: float  # core units
    limit: float
    between_samples: bool  # no sample is over the limit: found by refinement only

    @property
    def excess_pct(self) -> float:
        return 100.0 * abs(self.peak - self.limit) / abs(self.limit)

    def to_dict(self) -> dict:
        m = MEASURES[self.measure]
        return {
            'measure': self.measure,
            'what': m.what,
            'channel': channel_name(m, self.channel),
            'segment': self.segment,
            'where': self.where,
            't_start_s': self.t_start_s,
            't_end_s': self.t_end_s,
            'duration_s': self.t_end_s - self.t_start_s,
            't_peak_s': self.t_peak_s,
            'peak': self.peak * m.scale,
            'limit': self.limit * m.scale,
            'unit': m.unit,
            'excess_pct': self.excess_pct,
            'between_samples': self.between_samples,
        }

    def describe(self) -> str:
        m = MEASURES[self.measure]
        rel = '>' if m.upper else '<'
        span = (
            f'at t={self.t_peak_s:.4f} s'
            if self.t_end_s - self.t_start_s < 1e-9
            else f't={self.t_start_s:.4f}..{self.t_end_s:.4f} s ({(self.t_end_s - self.t_start_s) * 1e3:.2f} ms)'
        )
        extra = ', between samples' if self.between_samples else ''
        return (
            f'{self.where} {span}: {channel_name(m, self.channel)} {m.what} {self.peak * m.scale:.6g} '
            f'{m.unit} {rel} limit {self.limit * m.scale:.6g} {m.unit} (by {self.excess_pct:.2f} %, peak at '
            f't={self.t_peak_s:.4f} s{extra})'.replace('  ', ' ')
        )


@dataclass
class Peak:
    """The worst value of a measure over the whole task (max for upper limits, min for lower ones)."""

    measure: str
    channel: int
    value: float
    t_s: float
    where: str
    limit: float | None

    def to_dict(self) -> dict:
        m = MEASURES[self.measure]
        return {
            'measure': self.measure,
            'what': m.what,
            'channel': channel_name(m, self.channel),
            'value': self.value * m.scale,
            'unit': m.unit,
            't_s': self.t_s,
            'where': self.where,
            'limit': None if self.limit is None else self.limit * m.scale,
            'use_pct': None if self.limit is None else 100.0 * self.value / self.limit,
        }


@dataclass
class CheckReport:
    task: str
    machine: str
    duration_s: float
    length_mm: float
    dt_s: float
    limits: dict
    violations: list
    peaks: list
    series: dict = field(default_factory=dict, repr=False)  # per-sample arrays for plots ('t_s', measures)

    @property
    def feasible(self) -> bool:
        return not self.violations

    def to_dict(self) -> dict:
        return {
            'task': self.task,
            'machine': self.machine,
            'feasible': self.feasible,
            'duration_s': self.duration_s,
            'length_mm': self.length_mm,
            'dt_s': self.dt_s,
            'limits': {k: v * MEASURES[k].scale for k, v in self.limits.items()},
            'n_violations': len(self.violations),
            'violations': [v.to_dict() for v in self.violations],
            'peaks': [p.to_dict() for p in self.peaks],
        }


def segment_label(task, k: int) -> str:
    """'segment 3 (line, prog.nc:12)' (the G-code line where the segment came from one)."""
    origin = task.origins[k]
    extra = '' if origin == f'segments[{k}]' else f', {origin}'
    return f'segment {k} ({task.kinds[k]}{extra})'


# ============================================================================ the measures


class _Evaluator:
    """Every measure at arbitrary times (the exact function the samples and the refinement share)."""

    def __init__(self, task, machine, dt_s: float):
        self.task, self.machine, self.h = task, machine, dt_s
        self._b = np.ascontiguousarray(machine.platform_mm, dtype=float)
        self._A = np.ascontiguousarray(machine.base_mm, dtype=float)
        self._L = jacobian.characteristic_length_mm(machine)

    conditioning = True  # False: skip the eigenvalues (a check of the leg dynamics only)

    def poses(self, t: np.ndarray, conditioning: bool | None = None) -> dict:
        """Every measure but the jerk at times t, plus the signed leg acceleration and the segment."""
        from hexa_plant import check_kernels

        s = self.task.evaluate(t)
        n = t.shape[0]
        L, v, a, base, plat = (np.empty((n, 6)) for _ in range(5))
        dist, clear, JJt = np.empty((n, 15)), np.empty(n), np.empty((n, 6, 6))
        c = np.ascontiguousarray
        check_kernels.measures(
            self._b,
            self._A,
            c(s.position_mm),
            c(s.R),
            c(s.velocity_mm_s),
            c(s.omega_rad_s),
            c(s.accel_mm_s2),
            c(s.alpha_rad_s2),
            self._L,
            L,
            v,
            a,
            base,
            plat,
            dist,
            clear,
            JJt,
        )
        if self.conditioning if conditioning is None else conditioning:
            w = np.maximum(np.linalg.eigvalsh(JJt), 0.0)
            cond = np.sqrt(w[:, 0] / w[:, -1])
        else:
            cond = np.full(n, np.nan)
        return {
            'leg_length_max': L,
            'leg_length_min': L,
            'leg_speed': np.abs(v),
            'leg_accel': np.abs(a),
            'base_joint': base,
            'platform_joint': plat,
            'leg_distance': dist,
            'clearance': clear[:, None],
            'conditioning': cond[:, None],
            'accel': a,
            'segment': s.segment,
        }

    def at(self, t: np.ndarray, conditioning: bool | None = None) -> dict:
        """Every measure at times t; the jerk from the accelerations at t -+ h (one evaluation of 3n)."""
        n = t.shape[0]
        out = self.poses(np.concatenate([t, t - self.h, t + self.h]), conditioning)
        acc = out.pop('accel')
        out = {k: v[:n] for k, v in out.items()}
        out['leg_jerk'] = np.abs(acc[2 * n :] - acc[n : 2 * n]) / (2.0 * self.h)
        return out

    def grid(self, t: np.ndarray) -> dict:
        """Every measure on the uniform grid t (spacing h): the jerk from the grid extended by one
        sample each side, no extra evaluation."""
        h = self.h
        ext = np.concatenate([[t[0] - h], t, [t[-1] + h]])
        out = self.poses(ext)
        acc = out.pop('accel')
        out = {k: v[1:-1] for k, v in out.items()}
        out['leg_jerk'] = np.abs(acc[2:] - acc[:-2]) / (2.0 * h)
        return out

    def signed(self, t, measure_index, c) -> np.ndarray:
        """Signed value (larger = worse) of measure NAMES[measure_index[i]], channel c[i], at t[i].
        Only the jerk's rows pay for the poses at t -+ h; the eigenvalues only for conditioning rows."""
        out = np.empty(t.shape[0])
        jerk = measure_index == NAMES.index('leg_jerk')
        for rows, fn in ((np.flatnonzero(jerk), self.at), (np.flatnonzero(~jerk), self.poses)):
            if not rows.size:
                continue
            q = measure_index[rows]
            data = fn(t[rows], conditioning=bool(np.any(q == NAMES.index('conditioning'))))
            for m in np.unique(q):
                sub = np.flatnonzero(q == m)
                name = NAMES[m]
                v = data[name][sub, c[rows[sub]]]
                out[rows[sub]] = v if MEASURES[name].upper else -v
        return out


NAMES = tuple(MEASURES)


def _grid(duration_s: float, dt: float) -> np.ndarray:
    steps = int(math.ceil(duration_s / dt))
    if steps + 1 > MAX_SAMPLES:
        raise ValueError(f'dt_s: {dt:g} s gives {steps + 1} samples for a {duration_s:g} s task (limit {MAX_SAMPLES})')
    return np.arange(steps + 1, dtype=float) * dt  # the last sample at or after the end: the end pose


# ============================================================================ refinement


def _golden_max(ev: _Evaluator, q, lo, hi, c):
    """Maximise the signed measures (q, c) on [lo, hi] per row by golden-section search: (t, value).
    Every row of every measure in one evaluation per iteration."""
    x1 = hi - _GOLDEN * (hi - lo)
    x2 = lo + _GOLDEN * (hi - lo)
    f = ev.signed(np.concatenate([x1, x2]), np.concatenate([q, q]), np.concatenate([c, c]))
    f1, f2 = f[: lo.size], f[lo.size :]
    for _ in range(GOLDEN_ITERATIONS):
        left = f1 > f2
        hi = np.where(left, x2, hi)
        lo = np.where(left, lo, x1)
        nx1 = np.where(left, hi - _GOLDEN * (hi - lo), x2)
        nx2 = np.where(left, x1, lo + _GOLDEN * (hi - lo))
        fe = ev.signed(np.where(left, nx1, nx2), q, c)
        f1, f2 = np.where(left, fe, f2), np.where(left, f1, fe)
        x1, x2 = nx1, nx2
    better = f1 >= f2
    return np.where(better, x1, x2), np.where(better, f1, f2)


def _bisect(ev: _Evaluator, q, good, bad, c, limit):
    """Crossing time between a time under the limit (good) and one over it (bad), per row."""
    good, bad = good.astype(float), bad.astype(float)
    for _ in range(BISECTIONS):
        mid = 0.5 * (good + bad)
        over = ev.signed(mid, q, c) > limit
        bad = np.where(over, mid, bad)
        good = np.where(over, good, mid)
    return bad


def _candidates(f: np.ndarray, limit: float | None):
    """(sample, channel) of the samples worth refining: every channel's largest sample; under a limit,
    the largest sample of every run over it (its peak), and every local maximum under the limit that
    comes within two steps' change of it (a smooth peak between two samples rises above them by less
    than that: an excursion between samples)."""
    n = f.shape[0]
    best = np.argmax(f, axis=0)
    ks, cs = [best], [np.arange(f.shape[1])]
    if limit is not None and n >= 3:
        left = np.vstack([np.full((1, f.shape[1]), -np.inf), f[:-1]])
        right = np.vstack([f[1:], np.full((1, f.shape[1]), -np.inf)])
        with np.errstate(invalid='ignore'):
            step = np.maximum(np.nan_to_num(np.abs(f - left), posinf=0.0), np.nan_to_num(np.abs(right - f), posinf=0.0))
            local = (f >= left) & (f >= right) & (f <= limit) & (f + 2.0 * step >= limit)
        lk, lc = np.nonzero(local)
        if lk.size > MAX_CANDIDATES:
            worst = np.argsort(-(f[lk, lc]))[:MAX_CANDIDATES]
            lk, lc = lk[worst], lc[worst]
        ks.append(lk), cs.append(lc)
        bad = f > limit
        for ch in np.flatnonzero(bad.any(axis=0)):
            edge = np.diff(np.concatenate([[0], bad[:, ch].astype(np.int8), [0]]))
            a, z = np.flatnonzero(edge == 1), np.flatnonzero(edge == -1)
            peak = np.array([a_ + int(np.argmax(f[a_:z_, ch])) for a_, z_ in zip(a, z)])
            ks.append(peak), cs.append(np.full(peak.size, ch))
    k, c = np.concatenate(ks), np.concatenate(cs)
    pairs = np.unique(np.stack([k, c], axis=1), axis=0)
    return pairs[:, 0], pairs[:, 1]


# ============================================================================ the check


def check(task, machine, dt_s: float = CHECK_DT_S, *, keep_series: bool = False, measures=None) -> CheckReport:
    """Check ``task`` against every limit ``machine`` has; peaks of every measure whatever the limits.
    ``measures``: only these (names of MEASURES), e.g. the leg dynamics for the feed planner."""
    dt = float(dt_s)
    if not (math.isfinite(dt) and 0.0 < dt <= 1.0):
        raise ValueError(f'dt_s: expected a number in (0, 1] s, got {dt_s!r}')
    chosen = set(NAMES if measures is None else measures)
    unknown = chosen - set(NAMES)
    if unknown:
        raise ValueError(f'measures: unknown {sorted(unknown)} (known: {", ".join(NAMES)})')
    limits = {k: v for k, v in machine_limits(machine).items() if k in chosen}
    ev = _Evaluator(task, machine, dt)
    ev.conditioning = 'conditioning' in chosen
    t = _grid(task.duration_s, dt)
    data = ev.grid(t)
    seg = data.pop('segment')
    n = t.shape[0]
    # candidates of every measure, refined together
    signs = {name: (1.0 if m.upper else -1.0) for name, m in MEASURES.items()}
    cand = []
    for q, name in enumerate(NAMES):
        if name not in chosen:
            continue
        f = signs[name] * data[name]
        lim = limits.get(name)
        k, c = _candidates(f, None if lim is None else signs[name] * lim)
        cand.append((np.full(k.size, q), k, c))
    Q, K, C = (np.concatenate(a) for a in zip(*cand))
    TR, FR = _golden_max(ev, Q, t[np.maximum(K - 1, 0)], t[np.minimum(K + 1, n - 1)], C)
    violations, peaks = [], []
    for q, name in enumerate(NAMES):
        if name not in chosen:
            continue
        sign = signs[name]
        f = sign * data[name]
        limit = limits.get(name)
        mine = Q == q
        k, c, tr, fr = K[mine], C[mine], TR[mine], FR[mine]
        for ch in _peak_channels(name, f):
            j = int(np.argmax(f[:, ch]))
            val, when = f[j, ch], t[j]
            r = np.flatnonzero(c == ch)
            if r.size and fr[r].max() > val:
                val, when = fr[r].max(), tr[r[np.argmax(fr[r])]]
            s_at = int(task.locate(np.array([min(when, task.duration_s)]))[0][0])
            peaks.append(Peak(name, int(ch), float(sign * val), float(when), segment_label(task, s_at), limit))
        if limit is not None:
            violations += _violations(task, ev, q, t, seg, f, sign * limit, k, c, tr, fr, sign)
    violations.sort(key=lambda v: (v.t_start_s, v.measure, v.channel))
    series = {'t_s': t, **{k: v for k, v in data.items() if k in chosen}} if keep_series else {}
    return CheckReport(task.name, machine.name, task.duration_s, task.length_mm, dt, limits, violations, peaks, series)


def over_at_samples(task, machine, dt_s: float = CHECK_DT_S, measures=None) -> bool:
    """True if a sample is already over a limit (no refinement: a quick 'certainly infeasible')."""
    chosen = set(NAMES if measures is None else measures)
    limits = {k: v for k, v in machine_limits(machine).items() if k in chosen}
    ev = _Evaluator(task, machine, float(dt_s))
    ev.conditioning = 'conditioning' in limits
    data = ev.grid(_grid(task.duration_s, float(dt_s)))
    return any(np.any(data[k] > v) if MEASURES[k].upper else np.any(data[k] < v) for k, v in limits.items())


def _peak_channels(name, f):
    """Per leg for leg measures; the worst pair only for leg-leg distances (15 rows say little more)."""
    if MEASURES[name].channels == 'pair':
        return [int(np.argmax(f.max(axis=0)))]
    return range(f.shape[1])


def _violations(task, ev, q, t, seg, f, slim, k, c, tr, fr, sign) -> list:
    n = t.shape[0]
    name = NAMES[q]
    bad = f > slim
    starts, ends, chans = [], [], []
    cut = np.flatnonzero(np.diff(seg) != 0) + 1  # a new segment starts a new run
    for ch in np.flatnonzero(bad.any(axis=0)):
        edge = np.diff(np.concatenate([[0], bad[:, ch].astype(np.int8), [0]]))
        for a, z in zip(np.flatnonzero(edge == 1), np.flatnonzero(edge == -1)):
            bounds = np.concatenate([[a], cut[(cut > a) & (cut < z)], [z]])
            for p, r in zip(bounds[:-1], bounds[1:]):
                starts.append(int(p)), ends.append(int(r) - 1), chans.append(int(ch))
    starts, ends, chans = np.array(starts, int), np.array(ends, int), np.array(chans, int)
    qq = np.full(starts.size, q)
    runs = []
    if starts.size:
        # a run's ends: bisection against the sample under the limit beside it, or the segment boundary
        prev_bad = (starts > 0) & bad[np.maximum(starts - 1, 0), chans]
        next_bad = (ends < n - 1) & bad[np.minimum(ends + 1, n - 1), chans]
        t_in = _bisect(ev, qq, t[np.maximum(starts - 1, 0)], t[starts], chans, slim)
        t_in = np.where(starts == 0, t[0], t_in)
        t_in = np.where(prev_bad, task.start_times_s[seg[starts]], t_in)
        t_out = _bisect(ev, qq, t[np.minimum(ends + 1, n - 1)], t[ends], chans, slim)
        t_out = np.where(ends == n - 1, t[-1], t_out)
        t_out = np.where(next_bad, task.start_times_s[np.minimum(seg[ends] + 1, len(task.segments) - 1)], t_out)
        for i in range(starts.size):
            a, z, ch = starts[i], ends[i], chans[i]
            j = a + int(np.argmax(f[a : z + 1, ch]))
            runs.append(
                [
                    int(ch),
                    int(seg[j]),
                    float(t_in[i]),
                    float(t_out[i]),
                    float(t[j]),
                    float(f[j, ch]),
                    False,
                    int(a),
                    int(z),
                ]
            )
    # refined peaks: raise a run's peak, or a new excursion found between two samples. A run is
    # found by its channel and first sample (sorted per channel: no scan of every run per peak).
    by_channel = {}
    for i, run in enumerate(runs):
        by_channel.setdefault(run[0], []).append((run[7], i))
    index = {ch: (np.array([a for a, _ in v]), np.array([i for _, i in v])) for ch, v in by_channel.items()}
    between = {}
    for r in np.flatnonzero(fr > slim):
        ch, kk, tp, fp = int(c[r]), int(k[r]), float(tr[r]), float(fr[r])
        host = None
        if ch in index:
            firsts, ids = index[ch]
            j = int(np.searchsorted(firsts, kk + 1, side='right')) - 1  # runs starting at or before kk + 1
            for jj in (j, j - 1):
                if 0 <= jj < ids.size:
                    run = runs[ids[jj]]
                    if run[7] - 1 <= kk <= run[8] + 1 and run[2] - ev.h <= tp <= run[3] + ev.h:
                        host = run
                        break
        if host is not None:
            if fp > host[5]:
                host[4], host[5] = tp, fp
        elif (ch, round(tp, 9)) not in between:
            between[(ch, round(tp, 9))] = (ch, kk, tp, fp)
    if between:
        # two neighbouring samples bracketing one excursion refine to (nearly) the same peak: one report
        merged = []
        for b in sorted(between.values(), key=lambda b: (b[0], b[2])):
            if merged and merged[-1][0] == b[0] and b[2] - merged[-1][2] < ev.h:
                if b[3] > merged[-1][3]:
                    merged[-1] = b
            else:
                merged.append(b)
        ch, kk, tp, fp = (np.array(x) for x in zip(*merged))
        qb = np.full(ch.size, q)
        t_a = _bisect(ev, qb, t[np.maximum(kk - 1, 0)], tp, ch, slim)
        t_b = _bisect(ev, qb, t[np.minimum(kk + 1, n - 1)], tp, ch, slim)
        at = task.locate(np.minimum(tp, task.duration_s))[0]
        for i in range(ch.size):
            runs.append(
                [int(ch[i]), int(at[i]), float(t_a[i]), float(t_b[i]), float(tp[i]), float(fp[i]), True, -1, -1]
            )
    T = task.duration_s
    return [
        Violation(name, ch, s, segment_label(task, s), min(ta, T), min(tb, T), min(tp, T), sign * fp, sign * slim, btw)
        for ch, s, ta, tb, tp, fp, btw, _, _ in runs
    ]


# ============================================================================ a controller's trajectory

#: What a controller's set-points are checked against: its legs' stroke and dynamics (the geometry
#: of the path, joint cones, interference, conditioning, is the task's: hexa_cam.check.check).
TICK_MEASURES = ('leg_length_max', 'leg_length_min', 'leg_speed', 'leg_accel', 'leg_jerk')


def tick_rates(length_mm: np.ndarray, h_s: float) -> dict:
    """Leg speed, acceleration and jerk of joint set-points given every h_s (one row per servo tick),
    by finite differences at the ticks: v_k = (q_k+1 - q_k-1) / 2h, a_k = (q_k+1 - 2 q_k + q_k-1) / h^2,
    j_k = (a_k+1 - a_k-1) / 2h (the analytic check's jerk stencil: an acceleration step reads step / 2h
    in both). The axes are at rest before the first tick and held at the last one after it (what
    every set-point source does), so each measure has a value at every tick. Signed, (n, 6) each."""
    q = np.asarray(length_mm, dtype=float)
    h = float(h_s)
    p = np.concatenate([np.repeat(q[:1], 2, axis=0), q, np.repeat(q[-1:], 2, axis=0)])  # k = -2 .. n+1
    v = (p[3:-1] - p[1:-3]) / (2.0 * h)
    acc = (p[2:] - 2.0 * p[1:-1] + p[:-2]) / (h * h)  # k = -1 .. n
    return {'speed': v, 'accel': acc[1:-1], 'jerk': (acc[2:] - acc[:-2]) / (2.0 * h)}


def check_ticks(
    t_s: np.ndarray,
    length_mm: np.ndarray,
    machine,
    h_s: float,
    segment: np.ndarray,
    label,
    *,
    name: str,
    length_path_mm: float = 0.0,
) -> CheckReport:
    """Check joint set-points given at servo ticks (a controller's trajectory: t_s (n,), length_mm
    (n, 6), spacing h_s) against the machine's stroke and leg speed/acceleration/jerk limits.

    The set-points exist at the ticks only (the drive is handed one per tick): every measure is the
    finite difference of tick_rates at the ticks, with no refinement between them. segment (n,)
    names the task segment each tick belongs to (-1: none) and label(k) its words for a report;
    violations and peaks are those of check(), their ``where`` is the label."""
    t = np.asarray(t_s, dtype=float)
    q = np.asarray(length_mm, dtype=float)
    seg = np.asarray(segment, dtype=int)
    rates = tick_rates(q, h_s)
    data = {
        'leg_length_max': q,
        'leg_length_min': q,
        'leg_speed': np.abs(rates['speed']),
        'leg_accel': np.abs(rates['accel']),
        'leg_jerk': np.abs(rates['jerk']),
    }
    limits = {k: v for k, v in machine_limits(machine).items() if k in TICK_MEASURES}
    violations, peaks = [], []
    cut = np.flatnonzero(np.diff(seg) != 0) + 1  # a new segment starts a new run
    for measure in TICK_MEASURES:
        sign = 1.0 if MEASURES[measure].upper else -1.0
        f = sign * data[measure]
        limit = limits.get(measure)
        for ch in range(f.shape[1]):
            j = int(np.argmax(f[:, ch]))
            peaks.append(Peak(measure, ch, float(data[measure][j, ch]), float(t[j]), label(int(seg[j])), limit))
        if limit is None:
            continue
        bad = f > sign * limit
        for ch in np.flatnonzero(bad.any(axis=0)):
            edge = np.diff(np.concatenate([[0], bad[:, ch].astype(np.int8), [0]]))
            for a, z in zip(np.flatnonzero(edge == 1), np.flatnonzero(edge == -1)):
                bounds = np.concatenate([[a], cut[(cut > a) & (cut < z)], [z]])
                for p0, p1 in zip(bounds[:-1], bounds[1:]):
                    k = p0 + int(np.argmax(f[p0:p1, ch]))
                    violations.append(
                        Violation(
                            measure,
                            int(ch),
                            int(seg[k]),
                            label(int(seg[k])),
                            float(t[p0]),
                            float(t[p1 - 1]),
                            float(t[k]),
                            float(data[measure][k, ch]),
                            float(limit),
                            False,
                        )
                    )
    violations.sort(key=lambda v: (v.t_start_s, v.measure, v.channel))
    duration = float(t[-1] - t[0]) if t.size else 0.0
    return CheckReport(name, machine.name, duration, length_path_mm, float(h_s), limits, violations, peaks)
