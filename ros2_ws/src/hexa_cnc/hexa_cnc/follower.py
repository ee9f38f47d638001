"""Path follower: the CNC's upper control level (paper §2.7, §3.8, §5.2.2-5.2.3).

The follower holds the actuator set-point table L_i(t_k), dL_i/dt, d2L_i/dt2 at
t_k = k T_p (k = 0 ... K-1) and runs one interval ahead: at t = k T_p it computes, for
the interval [t_k, t_{k+1}], the N = floor(T_p / T_s) servo set-points at the servo
ticks

    t = k T_p + u T_s,     u = 0 ... N-1,

by the polynomial interpolator of the chosen order (``hexa_cnc.interpolation``) at the
local times tau = u T_s.  The servos consume that block during [k T_p, (k+1) T_p); the
end point of the table (t_{K-1}) is held afterwards (``last_setpoint``).

Tick times are always computed as ``k * T_p_s + u * T_s_s`` from the integers k, u
(``hexa_common.timegrid.tick_time_s``), never accumulated, so the follower, the servo nodes,
the plant and the offline runner obtain bit-identical floats; N is the grid's
``block_ticks`` rule, here behind the follower's input checks.

If T_p is not a multiple of T_s, the last (T_p - N T_s) of every interval is not
sampled: the paper's N = floor(T_p / T_s).  The ticks are then not on one uniform T_s
grid (e.g. T_p = 2.5 ms, T_s = 1 ms gives ticks 0, 1, 2.5, 3.5, 5, ... ms).

Optional signal digitization: with ``resolution_mm`` the emitted positions are rounded
to the nearest multiple of it (``hexa_cnc.digitization.quantize``); velocities, which
only feed the servo's feed-forward, are not quantized.
"""

from __future__ import annotations

import numpy as np

from hexa_cnc.exceptions import FollowerError
from hexa_common.timegrid import block_ticks, tick_time_s

from . import interpolation as _interp
from .digitization import quantize

# A table time may differ from k*T_p by this fraction of T_p (rounding of the CAM side).
TABLE_TIME_TOL_REL = 1e-6


def _fail(field: str, what: str) -> FollowerError:
    return FollowerError(f'{__name__}: {field}: {what}')


def _positive(name: str, value, unit: str) -> float:
    try:
        out = float(value)
    except (TypeError, ValueError):
        raise _fail(name, f'{value!r} is not a number') from None
    if not np.isfinite(out) or out <= 0.0:
        raise _fail(name, f'must be finite and > 0 {unit}, got {out!r}')
    return out


def _positive_time(name: str, value) -> float:
    return _positive(name, value, 's')


def samples_per_interval(T_p_s, T_s_s) -> int:
    """N = floor(T_p / T_s) (hexa_common.timegrid.block_ticks) of two checked periods; FollowerError."""
    T_p = _positive_time('T_p_s', T_p_s)
    T_s = _positive_time('T_s_s', T_s_s)
    try:
        return block_ticks(T_p, T_s)
    except ValueError as exc:  # 'T_s_s: servo period ... exceeds the path period ...'
        raise FollowerError(f'{__name__}: {exc}') from None


def table_time_problem(t_s: np.ndarray, T_p_s: float, T_s_s: float) -> str | None:
    """Why a set-point table's times are not k*T_p from 0 (to TABLE_TIME_TOL_REL*T_p), or None.

    Every joint set-point source (the paper's follower, the JTC sampler) reads the CAM's table
    on this grid."""
    K = t_s.shape[0]
    if K < 2:
        return f'need at least 2 set-points, got {K}'
    expected = tick_time_s(np.arange(K), 0, T_p_s, T_s_s)
    worst = int(np.argmax(np.abs(t_s - expected)))
    if abs(t_s[worst] - expected[worst]) > TABLE_TIME_TOL_REL * T_p_s:
        return (
            f't[{worst}]={t_s[worst]!r} s is not {worst}*T_p={expected[worst]!r} s: '
            f'the table must start at 0 and be sampled every T_p={T_p_s!r} s'
        )
    return None


class PathFollower:
    """Interpolating path follower over a uniform set-point table.

    Parameters
    ----------
    table_t_s : (K,) table times; must be k * T_p_s (to TABLE_TIME_TOL_REL * T_p), K >= 2.
    length_mm, velocity_mm_s, accel_mm_s2 : (K, n_axes) joint set-points and their first
        two time derivatives (n_axes is 6 for the hexapod; any n_axes >= 1 works).
    order : interpolation order, one of ``hexa_cnc.interpolation.ORDERS``.
    T_p_s : path-following cycle time (the interval length).
    T_s_s : servo cycle time, 0 < T_s_s <= T_p_s.
    accel_max_mm_s2 : order 21 only; None = calculated acceleration, a positive value =
        fixed acceleration (see ``interpolation.two_plus_one_profile``).  Ignored by the
        other orders.
    resolution_mm : optional set-point resolution (positions rounded to its multiples).
    """

    def __init__(
        self,
        table_t_s,
        length_mm,
        velocity_mm_s,
        accel_mm_s2,
        order,
        T_p_s,
        T_s_s,
        *,
        accel_max_mm_s2=None,
        resolution_mm=None,
    ):
        if (
            isinstance(order, (bool, np.bool_))
            or not isinstance(order, (int, np.integer))
            or int(order) not in _interp.ORDERS
        ):
            raise _fail('order', f'{order!r} is not one of {_interp.ORDERS}')
        self.order = int(order)
        self.accel_max_mm_s2 = None
        if self.order == 21 and accel_max_mm_s2 is not None:
            self.accel_max_mm_s2 = _positive('accel_max_mm_s2', accel_max_mm_s2, 'mm/s^2')
        self.T_p_s = _positive_time('T_p_s', T_p_s)
        self.T_s_s = _positive_time('T_s_s', T_s_s)
        self.n_per_block = samples_per_interval(self.T_p_s, self.T_s_s)
        self.resolution_mm = None if resolution_mm is None else _positive('resolution_mm', resolution_mm, 'mm')

        t = self._table_array('table_t_s', table_t_s, 1)
        problem = table_time_problem(t, self.T_p_s, self.T_s_s)
        if problem:
            raise _fail('table_t_s', problem)
        K = t.shape[0]
        self.table_t_s = t
        self.length_mm = self._table_array('length_mm', length_mm, 2, K)
        n_axes = self.length_mm.shape[1]
        self.velocity_mm_s = self._table_array('velocity_mm_s', velocity_mm_s, 2, K, n_axes)
        self.accel_mm_s2 = self._table_array('accel_mm_s2', accel_mm_s2, 2, K, n_axes)
        self.n_axes = n_axes
        self.n_blocks = K - 1
        self._u = np.arange(self.n_per_block)
        self._tau = tick_time_s(0, self._u, self.T_p_s, self.T_s_s)

    @staticmethod
    def _table_array(name, value, ndim, K=None, n_axes=None):
        try:
            arr = np.array(value, dtype=float)
        except (TypeError, ValueError):
            raise _fail(name, 'is not numeric') from None
        if arr.ndim != ndim:
            raise _fail(name, f'must be {"(K,)" if ndim == 1 else "(K, n_axes)"}, got shape {arr.shape}')
        if K is not None and arr.shape[0] != K:
            raise _fail(name, f'has {arr.shape[0]} rows, table_t_s has {K}')
        if n_axes is not None and arr.shape[1] != n_axes:
            raise _fail(name, f'has {arr.shape[1]} axes, length_mm has {n_axes}')
        if ndim == 2 and arr.shape[1] < 1:
            raise _fail(name, 'has no axis column')
        if not np.all(np.isfinite(arr)):
            bad = np.argwhere(~np.isfinite(arr))[0]
            raise _fail(name, f'non-finite value at index {tuple(int(i) for i in bad)}')
        arr.setflags(write=False)
        return arr

    # ------------------------------------------------------------------ evaluation
    def _interpolate(self, rows):
        """Set-points for the intervals starting at table rows ``rows`` (all at once).

        Axes of all requested intervals are stacked into one (n_rows * n_axes,) vector,
        so block(k) and trajectory() run the same element-wise arithmetic.
        """
        rows = np.asarray(rows)
        n = self.n_axes

        def ends(table):
            return table[rows].reshape(-1), table[rows + 1].reshape(-1)

        p0, p1 = ends(self.length_mm)
        v0, v1 = ends(self.velocity_mm_s)
        a0, a1 = ends(self.accel_mm_s2)
        pos, vel = _interp._evaluate(self.order, self.T_p_s, p0, p1, v0, v1, a0, a1, self._tau, self.accel_max_mm_s2, 1)
        N = self.n_per_block
        pos = pos.reshape(N, rows.size, n).transpose(1, 0, 2).reshape(rows.size * N, n)
        vel = vel.reshape(N, rows.size, n).transpose(1, 0, 2).reshape(rows.size * N, n)
        if self.resolution_mm is not None:
            pos = quantize(pos, self.resolution_mm)
        return pos, vel

    def block(self, k):
        """Block k, emitted at k*T_p: (t_s (N,), setpoint_mm (N, n_axes),
        setpoint_velocity_mm_s (N, n_axes)) at the ticks k*T_p + u*T_s, u = 0..N-1."""
        if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or not 0 <= k < self.n_blocks:
            raise _fail('k', f'block index must be an int in [0, {self.n_blocks - 1}], got {k!r}')
        k = int(k)
        pos, vel = self._interpolate(np.array([k]))
        return tick_time_s(k, self._u, self.T_p_s, self.T_s_s), pos, vel

    def blocks(self, start, stop):
        """Blocks start .. stop-1 concatenated: (t_s, setpoint_mm, setpoint_velocity_mm_s), bit-identical
        to block(k) for each k (a long run streams through its blocks in chunks of these)."""
        if not 0 <= start < stop <= self.n_blocks:
            raise _fail('blocks', f'need 0 <= start < stop <= {self.n_blocks}, got {start!r}, {stop!r}')
        ks = np.arange(start, stop)
        pos, vel = self._interpolate(ks)
        t = tick_time_s(ks[:, None], self._u[None, :], self.T_p_s, self.T_s_s).reshape(-1)
        return t, pos, vel

    def last_setpoint(self):
        """End of the table, held after the last block: (t_s float, setpoint_mm (n_axes,),
        setpoint_velocity_mm_s (n_axes,)) at t = (K-1)*T_p."""
        k = self.n_blocks
        pos = self.length_mm[k].copy()
        if self.resolution_mm is not None:
            pos = quantize(pos, self.resolution_mm)
        return float(tick_time_s(k, 0, self.T_p_s, self.T_s_s)), pos, self.velocity_mm_s[k].copy()

    def profile_modes(self):
        """Order 21 only: (n_blocks, n_axes) int8 ``interpolation.MODE_*`` of each
        interval (2+1 profile, linear, or the cubic Hermite fallback); None otherwise."""
        if self.order != 21:
            return None
        rows = np.arange(self.n_blocks)
        prof = _interp._profile(
            self.T_p_s,
            self.length_mm[rows].reshape(-1),
            self.length_mm[rows + 1].reshape(-1),
            self.velocity_mm_s[rows].reshape(-1),
            self.velocity_mm_s[rows + 1].reshape(-1),
            self.accel_max_mm_s2,
        )
        return prof.mode.reshape(self.n_blocks, self.n_axes)

    def trajectory(self):
        """Every block concatenated, then the last set-point: (t_s (M,), setpoint_mm
        (M, n_axes), setpoint_velocity_mm_s (M, n_axes)), M = n_blocks * N + 1.
        Bit-identical to concatenating block(0) ... block(n_blocks-1), last_setpoint()."""
        ks = np.arange(self.n_blocks)
        pos, vel = self._interpolate(ks)
        t = tick_time_s(ks[:, None], self._u[None, :], self.T_p_s, self.T_s_s).reshape(-1)
        t_end, p_end, v_end = self.last_setpoint()
        return (np.append(t, t_end), np.vstack([pos, p_end[None, :]]), np.vstack([vel, v_end[None, :]]))
