"""ros2_control's joint_trajectory_controller (JTC): its trajectory sampler and its PID.

``JtcSampler`` is a set-point source (the interface of ``hexa_cnc.follower.PathFollower``): it
holds the JointTrajectory the CAM sends (hexa_cam.setpoints.SetpointTable: times, positions and
the rates the table sends) and samples it at every servo tick, as JTC's ``update()`` samples its
trajectory every update period. The rules are those of ros2_controllers'
``joint_trajectory_controller/src/trajectory.cpp``:

* ``Trajectory::sample``: the segment is the i with t_i <= t < t_(i+1) (times in integer
  nanoseconds, as rclcpp::Time); past the last point the last point is held (absent rates as 0).
* ``Trajectory::interpolate_between_points``: with ``interpolation_method: splines`` (JTC's
  default) the spline is the one the fields allow: positions only -> linear; positions and
  velocities -> cubic (Hermite); positions, velocities and accelerations -> quintic; with the
  polynomial coefficients and the powers of the time into the segment computed as that function
  does (t = (sample_ns - t_i_ns) / 1e9 s, as rclcpp::Duration::seconds()).
* ``interpolation_method: none``: "just forward the next waypoint": at t in [t_i, t_(i+1)) the
  output is point i+1 (positions, and its rates or 0).

The tick times are PathFollower's (hexa_common.timegrid.tick_time_s of the integers k, u: the same
floats); they are sampled at ``seconds_to_ns`` of those floats, the graph's integer stamps.

``JtcPid`` is the velocity command JTC sends on a ``velocity`` command interface
(``use_closed_loop_pid_adapter``, joint_trajectory_controller.cpp ``update()``):

    command = v_desired * ff_velocity_scale + Pid::compute_command(e, e_dot, period)

with control_toolbox's ``Pid::compute_command(error, error_dot, dt)`` (control_toolbox/src/pid.cpp:
P and D on this tick, the integral term of the previous ticks, clamp to [u_clamp_min, u_clamp_max],
then the integral updated with the anti-windup strategy none / conditional_integration /
back_calculation and clamped to [i_clamp_min, i_clamp_max]). Every tick it checks each joint's path
tolerance (``constraints.<joint>.trajectory``: |desired - measured| > tolerance, 0 = not enforced,
tolerances.hpp ``check_state_tolerance_per_joint``) and raises
``ControllerAbort('PATH_TOLERANCE_VIOLATED', ...)`` before the command is computed, as JTC aborts
the goal instead of writing it; ``finish`` checks the goal tolerance and goal_time
(GOAL_TOLERANCE_VIOLATED).

Simplifications (docs/controllers.md, "jtc profile"): one trajectory for the whole run (no
replacement, no action goal tolerances other than the controller's parameters, no speed scaling,
no command timeout, no angle wrap-around); the feed-forward and the error's rate take the velocity
of the tick's own sample, where JTC feeds forward the next update's sample (t + update period);
the measured velocity (the velocity state interface) is the difference of two measured positions
over T_s, or absent (``velocity_state: none``, then e_dot = 0 as in JTC without one).
"""

from __future__ import annotations

import math

import numpy as np

from hexa_cnc.digitization import quantize
from hexa_cnc.exceptions import ControllerAbort, FollowerError, ServoError
from hexa_cnc.follower import samples_per_interval, table_time_problem
from hexa_cnc.servo import ServoCommand, _ServoBase, law_parameter
from hexa_common.timegrid import NS_PER_S, seconds_to_ns, tick_time_s


def _fail(field: str, what: str) -> ServoError:
    return ServoError(f'{__name__}: {field}: {what}')


def _number(name, value, **checks):
    """A finite float (None when allowed), or ServoError naming the parameter."""
    return law_parameter(__name__, name, value, **checks)


#: JTC's ``interpolation_method`` parameter values.
INTERPOLATION_METHODS = ('splines', 'none')
#: The spline kinds a JtcSampler may use ('none': the next waypoint, held).
SPLINE_KINDS = ('linear', 'cubic', 'quintic', 'none')
#: control_toolbox's anti-windup strategies (the gains' ``antiwindup_strategy``).
ANTIWINDUP_STRATEGIES = ('none', 'conditional_integration', 'back_calculation')
#: What the measured velocity is: the difference of the measurements, or no velocity state.
VELOCITY_STATES = ('difference', 'none')
# JTC refuses a trajectory whose last velocity exceeds float epsilon (allow_nonzero_velocity_at_trajectory_end).
_FLOAT_EPSILON = float(np.finfo(np.float32).eps)
# control_toolbox is_zero()'s default tolerance.
_DOUBLE_EPSILON = float(np.finfo(float).eps)


def _ffail(field: str, what: str) -> FollowerError:
    return FollowerError(f'{__name__}: {field}: {what}')


def spline_kind(has_velocities: bool, has_accelerations: bool, interpolation_method: str = 'splines') -> str:
    """The spline JTC samples a trajectory with (trajectory.cpp interpolate_between_points)."""
    if interpolation_method == 'none':
        return 'none'
    if has_velocities:
        return 'quintic' if has_accelerations else 'cubic'
    if has_accelerations:
        raise _ffail('accel_mm_s2', 'accelerations without velocities: JTC interpolates no position from them')
    return 'linear'


def _powers(x, n):
    """trajectory.cpp generate_powers: [1, x, x*x, ...] each from the previous one."""
    out = [np.ones_like(x)]
    for _ in range(n):
        out.append(out[-1] * x)
    return out


def interpolate(kind, T, t, p0, p1, v0=None, v1=None, a0=None, a1=None):
    """(position, velocity, acceleration) at time t into a segment of duration T from state 0 to
    state 1, with trajectory.cpp interpolate_between_points' arithmetic (0 < t <= T; arrays)."""
    tp = _powers(t, 5)
    if kind == 'linear':
        c1 = (p1 - p0) / T
        return tp[0] * p0 + tp[1] * c1, tp[0] * c1, np.zeros_like(p0 * t)
    Tp = _powers(np.asarray(T, dtype=float), 5)
    if kind == 'cubic':
        c0, c1 = p0, v0
        c2 = (-3.0 * p0 + 3.0 * p1 - 2.0 * v0 * Tp[1] - v1 * Tp[1]) / Tp[2]
        c3 = (2.0 * p0 - 2.0 * p1 + v0 * Tp[1] + v1 * Tp[1]) / Tp[3]
        pos = tp[0] * c0 + tp[1] * c1 + tp[2] * c2 + tp[3] * c3
        vel = tp[0] * c1 + tp[1] * 2.0 * c2 + tp[2] * 3.0 * c3
        acc = tp[0] * 2.0 * c2 + tp[1] * 6.0 * c3
        return pos, vel, acc
    if kind != 'quintic':
        raise _ffail('kind', f'{kind!r} is not a spline')
    c0, c1, c2 = p0, v0, 0.5 * a0
    c3 = (-20.0 * p0 + 20.0 * p1 - 3.0 * a0 * Tp[2] + a1 * Tp[2] - 12.0 * v0 * Tp[1] - 8.0 * v1 * Tp[1]) / (2.0 * Tp[3])
    c4 = (30.0 * p0 - 30.0 * p1 + 3.0 * a0 * Tp[2] - 2.0 * a1 * Tp[2] + 16.0 * v0 * Tp[1] + 14.0 * v1 * Tp[1]) / (
        2.0 * Tp[4]
    )
    c5 = (-12.0 * p0 + 12.0 * p1 - a0 * Tp[2] + a1 * Tp[2] - 6.0 * v0 * Tp[1] - 6.0 * v1 * Tp[1]) / (2.0 * Tp[5])
    pos = tp[0] * c0 + tp[1] * c1 + tp[2] * c2 + tp[3] * c3 + tp[4] * c4 + tp[5] * c5
    vel = tp[0] * c1 + tp[1] * 2.0 * c2 + tp[2] * 3.0 * c3 + tp[3] * 4.0 * c4 + tp[4] * 5.0 * c5
    acc = tp[0] * 2.0 * c2 + tp[1] * 6.0 * c3 + tp[2] * 12.0 * c4 + tp[3] * 20.0 * c5
    return pos, vel, acc


def _table_fields(table):
    """(t_s, positions, velocities or None, accelerations or None) of a SetpointTable (its
    ``sent()`` fields) or of any object with t_s, length_mm and optional velocity_mm_s, accel_mm_s2."""
    if hasattr(table, 'sent'):
        pos, vel, acc = table.sent()
    else:
        pos = table.length_mm
        vel, acc = getattr(table, 'velocity_mm_s', None), getattr(table, 'accel_mm_s2', None)
    return table.t_s, pos, vel, acc


class _Fields:
    """A bare trajectory (JtcSampler.from_arrays)."""

    def __init__(self, t_s, length_mm, velocity_mm_s, accel_mm_s2):
        self.t_s, self.length_mm, self.velocity_mm_s, self.accel_mm_s2 = t_s, length_mm, velocity_mm_s, accel_mm_s2


class JtcSampler:
    """JTC's trajectory sampling as a set-point source (PathFollower's blocks of servo ticks).

    Parameters
    ----------
    table : the CAM's SetpointTable (its ``sent()`` fields: a rate it does not send is absent) or an
        object with t_s (K,), length_mm (K, n) and velocity_mm_s, accel_mm_s2 ((K, n) or None).
        Times must be k * T_p (as PathFollower's), K >= 2.
    T_p_s, T_s_s : the table's period and the servo (update) period; N = floor(T_p / T_s) ticks a block.
    interpolation_method : 'splines' (JTC's default) or 'none'.
    allow_nonzero_velocity_at_trajectory_end : JTC's parameter (False: a last point moving faster
        than float epsilon is refused, as JTC rejects the goal).
    resolution_mm : optional set-point resolution: the emitted positions are rounded to its multiples
        (hexa's signal digitization, as PathFollower's; not JTC's own). The rates are not.
    """

    def __init__(
        self,
        table,
        T_p_s,
        T_s_s,
        *,
        interpolation_method='splines',
        allow_nonzero_velocity_at_trajectory_end=False,
        resolution_mm=None,
    ):
        if interpolation_method not in INTERPOLATION_METHODS:
            raise _ffail(
                'interpolation_method', f'{interpolation_method!r} is not one of {", ".join(INTERPOLATION_METHODS)}'
            )
        self.interpolation_method = interpolation_method
        self.n_per_block = samples_per_interval(T_p_s, T_s_s)  # checks both periods
        self.T_p_s, self.T_s_s = float(T_p_s), float(T_s_s)
        t, pos, vel, acc = _table_fields(table)
        t = self._array('table_t_s', t, 1)
        problem = table_time_problem(t, self.T_p_s, self.T_s_s)
        if problem:
            raise _ffail('table_t_s', problem)
        K = t.shape[0]
        self.length_mm = self._array('length_mm', pos, 2, K)
        n = self.length_mm.shape[1]
        self.velocity_mm_s = None if vel is None else self._array('velocity_mm_s', vel, 2, K, n)
        self.accel_mm_s2 = None if acc is None else self._array('accel_mm_s2', acc, 2, K, n)
        self.kind = spline_kind(self.velocity_mm_s is not None, self.accel_mm_s2 is not None, interpolation_method)
        if self.velocity_mm_s is not None and not allow_nonzero_velocity_at_trajectory_end:
            last = np.abs(self.velocity_mm_s[-1])
            if np.any(last > _FLOAT_EPSILON):
                j = int(np.argmax(last))
                raise _ffail(
                    'velocity_mm_s',
                    f'velocity of the last point of joint {j} is not zero: {self.velocity_mm_s[-1, j]:.15f} '
                    '(allow_nonzero_velocity_at_trajectory_end is false)',
                )
        self.table_t_s = t
        self.points_ns = seconds_to_ns(t)  # time_from_start, as the CAM's message carries them
        if np.any(np.diff(self.points_ns) <= 0):
            raise _ffail('table_t_s', 'times are not strictly increasing')
        self.resolution_mm = None
        if resolution_mm is not None:
            res = float(resolution_mm)
            if not (math.isfinite(res) and res > 0.0):
                raise _ffail('resolution_mm', f'must be finite and > 0 mm, got {resolution_mm!r}')
            self.resolution_mm = res
        self.n_axes = n
        self.n_blocks = K - 1
        self._u = np.arange(self.n_per_block)

    @classmethod
    def from_arrays(cls, table_t_s, length_mm, velocity_mm_s=None, accel_mm_s2=None, *, T_p_s, T_s_s, **params):
        """A sampler of bare arrays (None: the field is absent from the trajectory)."""
        return cls(_Fields(table_t_s, length_mm, velocity_mm_s, accel_mm_s2), T_p_s, T_s_s, **params)

    @staticmethod
    def _array(name, value, ndim, K=None, n=None):
        try:
            arr = np.array(value, dtype=float)
        except (TypeError, ValueError):
            raise _ffail(name, 'is not numeric') from None
        if arr.ndim != ndim or (ndim == 2 and arr.shape[1] < 1):
            raise _ffail(name, f'must be {"(K,)" if ndim == 1 else "(K, n_axes)"}, got shape {arr.shape}')
        if K is not None and arr.shape[0] != K:
            raise _ffail(name, f'has {arr.shape[0]} rows, table_t_s has {K}')
        if n is not None and arr.shape[1] != n:
            raise _ffail(name, f'has {arr.shape[1]} axes, length_mm has {n}')
        if not np.all(np.isfinite(arr)):
            raise _ffail(name, 'contains a non-finite value')
        arr.setflags(write=False)
        return arr

    # ------------------------------------------------------------------ sampling
    def sample(self, t_s):
        """(position (m, n), velocity (m, n), acceleration (m, n)) of the trajectory at the times
        t_s (m,) (seconds, sampled at their integer nanoseconds), by Trajectory::sample's rules."""
        sample_ns = np.atleast_1d(seconds_to_ns(np.asarray(t_s, dtype=float)))
        m, n = sample_ns.shape[0], self.n_axes
        pos, vel, acc = np.empty((m, n)), np.zeros((m, n)), np.zeros((m, n))
        last = self.n_blocks  # index of the last point
        seg = np.searchsorted(self.points_ns, sample_ns, side='right') - 1  # t_i <= s < t_(i+1)
        if np.any(seg < 0):
            raise _ffail('t_s', 'a sample before the first point (the trajectory starts at 0)')
        held = seg >= last
        inside = ~held
        if np.any(held):  # the whole trajectory has played out: the last point
            pos[held] = self.length_mm[last]
            if self.velocity_mm_s is not None:
                vel[held] = self.velocity_mm_s[last]
            if self.accel_mm_s2 is not None:
                acc[held] = self.accel_mm_s2[last]
        if np.any(inside):
            i = seg[inside]
            if self.kind == 'none':  # forward the next waypoint
                pos[inside] = self.length_mm[i + 1]
                if self.velocity_mm_s is not None:
                    vel[inside] = self.velocity_mm_s[i + 1]
                if self.accel_mm_s2 is not None:
                    acc[inside] = self.accel_mm_s2[i + 1]
            else:
                t0, t1 = self.points_ns[i], self.points_ns[i + 1]
                so_far = ((sample_ns[inside] - t0) / NS_PER_S)[:, None]  # rclcpp::Duration::seconds()
                T = ((t1 - t0) / NS_PER_S)[:, None]

                def ends(table):
                    return (None, None) if table is None else (table[i], table[i + 1])

                v0, v1 = ends(self.velocity_mm_s)
                a0, a1 = ends(self.accel_mm_s2)
                p, v, a = interpolate(self.kind, T, so_far, self.length_mm[i], self.length_mm[i + 1], v0, v1, a0, a1)
                pos[inside], vel[inside], acc[inside] = p, v, a
        if self.resolution_mm is not None:
            pos = quantize(pos, self.resolution_mm)
        return pos, vel, acc

    def _times(self, start, stop):
        ks = np.arange(start, stop)
        return tick_time_s(ks[:, None], self._u[None, :], self.T_p_s, self.T_s_s).reshape(-1)

    def _check_block(self, k):
        if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or not 0 <= k < self.n_blocks:
            raise _ffail('k', f'block index must be an int in [0, {self.n_blocks - 1}], got {k!r}')
        return int(k)

    def block(self, k):
        """Block k: (t_s (N,), setpoint_mm (N, n), setpoint_velocity_mm_s (N, n)) at k T_p + u T_s."""
        k = self._check_block(k)
        return self.blocks(k, k + 1)

    def blocks(self, start, stop):
        """Blocks start .. stop-1 concatenated (bit-identical to block(k) for each k: every tick is
        sampled on its own)."""
        if not 0 <= start < stop <= self.n_blocks:
            raise _ffail('blocks', f'need 0 <= start < stop <= {self.n_blocks}, got {start!r}, {stop!r}')
        t = self._times(start, stop)
        pos, vel, _ = self.sample(t)
        return t, pos, vel

    def accelerations(self, start, stop):
        """(n_ticks, n) set-point accelerations of blocks start .. stop-1 (0 for linear and none
        without accelerations)."""
        if not 0 <= start < stop <= self.n_blocks:
            raise _ffail('accelerations', f'need 0 <= start < stop <= {self.n_blocks}, got {start!r}, {stop!r}')
        return self.sample(self._times(start, stop))[2]

    def last_setpoint(self):
        """The last point, held after the last block: (t_s, setpoint_mm (n,), setpoint_velocity_mm_s (n,))."""
        t = float(tick_time_s(self.n_blocks, 0, self.T_p_s, self.T_s_s))
        pos, vel, _ = self.sample([t])
        return t, pos[0], vel[0]

    def trajectory(self):
        """Every block, then the last point: (t_s (M,), setpoint_mm (M, n), setpoint_velocity_mm_s
        (M, n)), M = n_blocks * N + 1, as PathFollower.trajectory()."""
        t, pos, vel = self.blocks(0, self.n_blocks)
        t_end, p_end, v_end = self.last_setpoint()
        return np.append(t, t_end), np.vstack([pos, p_end[None, :]]), np.vstack([vel, v_end[None, :]])


# ============================================================================ the PID


def _per_joint(name, value, n_axes, *, nonnegative=True) -> np.ndarray:
    """A tolerance or gain given once for every joint or as a list of n_axes values."""
    values = list(value) if isinstance(value, (list, tuple, np.ndarray)) else [value]
    if len(values) == 1:
        values = values * n_axes
    if len(values) != n_axes:
        raise _fail(name, f'must be one number or {n_axes}, got {len(values)}')
    return np.array([_number(name, x, nonnegative=nonnegative) for x in values])


def _bound(name, value) -> float:
    """A clamp: a float, +-inf allowed (JTC's .inf defaults), not NaN."""
    if isinstance(value, (bool, np.bool_)):
        raise _fail(name, f'{value!r} is not a number')
    try:
        out = float(value)
    except (TypeError, ValueError):
        raise _fail(name, f'{value!r} is not a number') from None
    if math.isnan(out):
        raise _fail(name, 'is NaN')
    return out


class JtcPid(_ServoBase):
    """JTC's closed-loop velocity command per joint: ff_velocity_scale * v + control_toolbox Pid.

    Parameters (JTC's ``gains.<joint>`` and ``constraints``; mm and s):
      p (1/s), i (1/s^2), d, ff_velocity_scale, u_clamp_max / u_clamp_min (mm/s, default +-inf),
      i_clamp_max / i_clamp_min (mm/s, the integral TERM's clamp, default +-inf),
      antiwindup_strategy ('none', 'conditional_integration', 'back_calculation'),
      tracking_time_constant (s, back_calculation; 0: control_toolbox's default sqrt(d/i) or p/i),
      error_deadband (mm: no integration while |e| <= it; JTC passes 0.0),
      velocity_state ('difference': the measured velocity is the difference of measurements over T_s;
      'none': no velocity state interface, e_dot = 0),
      path_tolerance_mm (constraints.<joint>.trajectory, one or n_axes values, 0 = not enforced),
      goal_tolerance_mm (constraints.<joint>.goal, 0 = not enforced),
      stopped_velocity_tolerance_mm_s (constraints.stopped_velocity_tolerance, 0.01 as JTC's default;
      checked only with a velocity state), goal_time_s (constraints.goal_time, 0 = wait forever).
    """

    command_interface = 'velocity'

    def __init__(
        self,
        n_axes,
        T_s_s,
        *,
        p=0.0,
        i=0.0,
        d=0.0,
        ff_velocity_scale=0.0,
        u_clamp_max=math.inf,
        u_clamp_min=-math.inf,
        i_clamp_max=math.inf,
        i_clamp_min=-math.inf,
        antiwindup_strategy='none',
        tracking_time_constant=0.0,
        error_deadband=0.0,
        velocity_state='difference',
        path_tolerance_mm=0.0,
        goal_tolerance_mm=0.0,
        stopped_velocity_tolerance_mm_s=0.01,
        goal_time_s=0.0,
    ):
        super().__init__(n_axes)
        self.T_s_s = _number('T_s_s', T_s_s, positive=True)
        self.dt_s = seconds_to_ns(self.T_s_s) / NS_PER_S  # the update period as rclcpp::Duration::seconds()
        self.p, self.i, self.d = (_number(k, v) for k, v in (('p', p), ('i', i), ('d', d)))
        self.ff_velocity_scale = _number('ff_velocity_scale', ff_velocity_scale)
        self.u_clamp_max, self.u_clamp_min = self._clamp_pair('u_clamp', u_clamp_min, u_clamp_max)
        self.i_clamp_max, self.i_clamp_min = self._clamp_pair('i_clamp', i_clamp_min, i_clamp_max)
        if antiwindup_strategy not in ANTIWINDUP_STRATEGIES:
            raise _fail(
                'antiwindup_strategy', f'{antiwindup_strategy!r} is not one of {", ".join(ANTIWINDUP_STRATEGIES)}'
            )
        self.antiwindup_strategy = antiwindup_strategy
        tau = _number('tracking_time_constant', tracking_time_constant, nonnegative=True)
        eps = _DOUBLE_EPSILON
        if antiwindup_strategy == 'back_calculation' and tau <= eps and abs(self.i) > eps:
            # control_toolbox Pid::set_gains: the default tracking time constant
            tau = math.sqrt(self.d / self.i) if abs(self.d) > eps else self.p / self.i
        if antiwindup_strategy == 'back_calculation' and abs(self.i) > eps and not tau > 0.0:
            raise _fail('tracking_time_constant', f'back_calculation needs a positive one, got {tau!r}')
        self.tracking_time_constant = tau
        self.error_deadband = _number('error_deadband', error_deadband, nonnegative=True)
        if velocity_state not in VELOCITY_STATES:
            raise _fail('velocity_state', f'{velocity_state!r} is not one of {", ".join(VELOCITY_STATES)}')
        self.velocity_state = velocity_state
        self.path_tolerance_mm = _per_joint('path_tolerance_mm', path_tolerance_mm, self.n_axes)
        self.goal_tolerance_mm = _per_joint('goal_tolerance_mm', goal_tolerance_mm, self.n_axes)
        self.stopped_velocity_tolerance_mm_s = _number(
            'stopped_velocity_tolerance_mm_s', stopped_velocity_tolerance_mm_s, nonnegative=True
        )
        self.goal_time_s = _number('goal_time_s', goal_time_s, nonnegative=True)
        self.reset()

    @staticmethod
    def _clamp_pair(name, low, high):
        lo, hi = _bound(f'{name}_min', low), _bound(f'{name}_max', high)
        if lo > hi:
            raise _fail(name, f'min {lo!r} exceeds max {hi!r}')
        return hi, lo

    def reset(self):
        super().reset()
        self._i_term = np.zeros(self.n_axes)
        self._previous_measured = None
        self._last_setpoint = None
        self._last_setpoint_velocity = None

    @property
    def i_term(self) -> np.ndarray:
        """control_toolbox's i_term_ (mm/s) per joint."""
        return self._i_term.copy()

    # ------------------------------------------------------------------ the law
    def _error_dot(self, desired_v, measured, previous):
        """The desired minus the current velocity (JTC compute_error_for_joint), 0 without a velocity state."""
        if self.velocity_state == 'none':
            return desired_v * 0.0
        current_v = (measured - previous) / self.T_s_s if previous is not None else measured * 0.0
        return desired_v - current_v

    def _path_check(self, error):
        tol = self.path_tolerance_mm
        bad = (tol > 0.0) & (np.abs(error) > tol)
        if bad.any():
            j = int(np.argmax(bad))
            raise ControllerAbort(
                'PATH_TOLERANCE_VIOLATED',
                f'Aborted due to path tolerance violation: joint {j} position error {error[j]:.6g} mm, '
                f'tolerance {tol[j]:g} mm',
                axis=j,
                value_mm=float(error[j]),
                limit_mm=float(tol[j]),
            )

    def _compute(self, e, e_dot, i_term):
        """control_toolbox Pid::compute_command(error, error_dot, dt): (cmd, the new i_term)."""
        p_term = self.p * e
        d_term = self.d * e_dot
        unsat = p_term + i_term + d_term
        cmd = np.minimum(np.maximum(unsat, self.u_clamp_min), self.u_clamp_max)  # std::clamp
        integrate = ~(np.abs(e) <= max(self.error_deadband, 0.0))
        if self.antiwindup_strategy == 'back_calculation' and abs(self.i) > _DOUBLE_EPSILON:
            grown = i_term + self.dt_s * (self.i * e + 1 / self.tracking_time_constant * (cmd - unsat))
        elif self.antiwindup_strategy == 'conditional_integration':
            hold = ~(np.abs(unsat - cmd) <= _DOUBLE_EPSILON) & (e * unsat > 0)
            grown = np.where(hold, i_term, i_term + self.dt_s * self.i * e)
        elif self.antiwindup_strategy == 'back_calculation':  # i = 0: nothing to integrate
            grown = i_term
        else:
            grown = i_term + self.dt_s * self.i * e
        i_term = np.where(integrate, grown, i_term)
        i_term = np.minimum(np.maximum(i_term, self.i_clamp_min), self.i_clamp_max)
        return cmd, i_term

    def step(self, setpoint_mm, setpoint_velocity_mm_s, measured_mm, setpoint_accel_mm_s2=None) -> ServoCommand:
        """One update: path tolerance check, then the velocity command (mm/s)."""
        desired = self._vector('setpoint_mm', setpoint_mm)
        desired_v = self._vector('setpoint_velocity_mm_s', setpoint_velocity_mm_s)
        measured = self._vector('measured_mm', measured_mm)
        e = desired - measured
        self._stats.add(e)
        self._path_check(e)
        e_dot = self._error_dot(desired_v, measured, self._previous_measured)
        pid, self._i_term = self._compute(e, e_dot, self._i_term)
        u = desired_v * self.ff_velocity_scale + 0.0 + pid
        self._previous_measured = measured
        self._last_setpoint, self._last_setpoint_velocity = desired, desired_v
        return ServoCommand(position_mm=desired.copy(), velocity_mm_s=u)

    def step_one(
        self, setpoint_mm, setpoint_velocity_mm_s, measured_mm, setpoint_accel_mm_s2=None
    ) -> tuple[float, float]:
        """step() for one axis: (position_mm, velocity_mm_s), the same bits (the same numpy
        operations on one-element arrays)."""
        self._one_axis()
        command = self.step(
            np.array([self._scalar('setpoint_mm', setpoint_mm)]),
            np.array([self._scalar('setpoint_velocity_mm_s', setpoint_velocity_mm_s)]),
            np.array([self._scalar('measured_mm', measured_mm)]),
        )
        return float(command.position_mm[0]), float(command.velocity_mm_s[0])

    def finish(self, measured_mm, *, goal_mm=None, goal_velocity_mm_s=None, time_after_end_s=math.inf) -> str:
        """JTC's check once the last point's time has passed: 'SUCCESSFUL' if every joint is within
        its goal tolerance (and, with a velocity state, within stopped_velocity_tolerance);
        otherwise raises ControllerAbort('GOAL_TOLERANCE_VIOLATED') when goal_time > 0 and
        ``time_after_end_s`` exceeds it (the default: the run has ended, no more time is given),
        else returns 'PENDING' (goal_time 0: JTC waits indefinitely). ``goal_mm`` defaults to the
        last set-point stepped (the table's end pose, at rest)."""
        measured = self._vector('measured_mm', measured_mm)
        if goal_mm is None:
            if self._last_setpoint is None:
                raise _fail('goal_mm', 'no goal: give goal_mm or step at least once')
            goal_mm, goal_velocity_mm_s = self._last_setpoint, self._last_setpoint_velocity
        goal = self._vector('goal_mm', goal_mm)
        goal_v = (
            np.zeros(self.n_axes) if goal_velocity_mm_s is None else self._vector('goal_velocity', goal_velocity_mm_s)
        )
        e = goal - measured
        tol = self.goal_tolerance_mm
        outside = (tol > 0.0) & (np.abs(e) > tol)
        moving = np.zeros(self.n_axes, dtype=bool)
        if self.velocity_state == 'difference' and self.stopped_velocity_tolerance_mm_s > 0.0:
            e_dot = self._error_dot(goal_v, measured, self._previous_measured)
            moving = np.abs(e_dot) > self.stopped_velocity_tolerance_mm_s
        if not (outside | moving).any():
            return 'SUCCESSFUL'
        if self.goal_time_s != 0.0 and time_after_end_s > self.goal_time_s:
            j = int(np.argmax(outside | moving))
            over = time_after_end_s - self.goal_time_s
            late = 'the run ended' if math.isinf(over) else f'exceeding by {over:g} seconds'
            what = f'goal error {e[j]:.6g} mm, tolerance {tol[j]:g} mm'
            if moving[j]:
                stopped = self.stopped_velocity_tolerance_mm_s
                what += f', velocity error {e_dot[j]:.6g} mm/s, stopped_velocity_tolerance {stopped:g} mm/s'
            raise ControllerAbort(
                'GOAL_TOLERANCE_VIOLATED',
                f'Aborted due to goal_time_tolerance ({late}): joint {j} {what}',
                axis=j,
                value_mm=float(e[j]),
                limit_mm=float(tol[j]),
            )
        return 'PENDING'
