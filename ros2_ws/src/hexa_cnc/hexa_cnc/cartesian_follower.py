"""The `linuxcnc` profile's set-point source: Cartesian planner -> IK of the believed machine -> cubic.

What LinuxCNC's motion controller does in coordinated mode (src/emc/motion/control.c,
EMCMOT_MOTION_COORD): every trajectory period ``tpRunCycle`` (hexa_cnc.trajectory_planner) gives the
next Cartesian pose, ``kinematicsInverse`` turns it into joint positions (genhexkins.c
``genhexKinematicsInverse``: the leg lengths |R b_i + p - a_i|, here hexa_plant.kinematics.ikp of the
machine the CNC believes in), and each joint's cubic interpolator (hexa_cnc.cubic, cubic.c) gives the
servo set-points, velocities and accelerations at every servo tick.

The source has the interface of hexa_cnc.follower.PathFollower (docs SEAM §1): blocks of
N = floor(T_p / T_s) ticks at t = k T_p + u T_s (hexa_common.timegrid.tick_time_s, the same floats
as PathFollower's), n_blocks covering the planner's motion and the cubic's settling (two trajectory
periods), the end point held afterwards.
"""

from __future__ import annotations

import math

import numpy as np

from hexa_cnc.cubic import CubicInterpolator
from hexa_cnc.exceptions import FollowerError
from hexa_cnc.follower import samples_per_interval
from hexa_cnc.trajectory_planner import PlannerLimits, TrajectoryPlanner, check_number
from hexa_common.timegrid import tick_time_s

__all__ = ['CartesianFollower', 'cartesian_source', 'default_limits']

#: A trajectory period may differ from a whole number of servo periods by this fraction (LinuxCNC
#: requires TRAJ_PERIOD to be a multiple of SERVO_PERIOD).
RATE_TOL_REL = 1e-9
#: Defaults where the machine declares nothing (mm/s, mm/s^2): 60 m/min, the paper's highest feed,
#: so that the mimic does not cap the paper's programmed feeds; 10 m/s^2 per axis.
DEFAULT_MAX_VELOCITY_MM_S = 1000.0
DEFAULT_MAX_ACCELERATION_MM_S2 = 10000.0


def _fail(field: str, what: str) -> FollowerError:
    return FollowerError(f'{__name__}: {field}: {what}')


def _flag(name: str, value) -> bool:
    if not isinstance(value, (bool, np.bool_)):
        raise _fail(name, f'expected true or false, got {value!r}')
    return bool(value)


def default_limits(machine) -> dict:
    """Per-axis Cartesian limits for a machine: its leg acceleration limit (a pure translation moves
    each leg at most as fast as the tool) if it declares one, else the defaults above; the velocity is
    DEFAULT_MAX_VELOCITY_MM_S (a leg speed limit is a check, hexa_cam.check, not a planner limit)."""
    accel = getattr(machine, 'leg_accel_max_mm_s2', None) or DEFAULT_MAX_ACCELERATION_MM_S2
    return {'max_velocity_mm_s': DEFAULT_MAX_VELOCITY_MM_S, 'max_acceleration_mm_s2': float(accel)}


class CartesianFollower:
    """LinuxCNC's coordinated motion as a set-point source (module docstring).

    task: a hexa_cam Task; machine: the machine the CNC believes in (hexa_plant Machine); T_p_s, T_s_s:
    the publishing block and servo periods; trajectory_period_s: LinuxCNC's TRAJ period (a multiple of
    T_s); max_velocity_mm_s, max_acceleration_mm_s2 (scalar or per X Y Z), max_linear_velocity_mm_s,
    max_angular_velocity_deg_s, max_angular_acceleration_deg_s2, arc_blend_enable,
    arc_blend_gap_cycles, arc_blend_tangent_kink_ratio: PlannerLimits; default_path_control: see
    TrajectoryPlanner.
    """

    def __init__(
        self,
        task,
        machine,
        T_p_s,
        T_s_s,
        *,
        trajectory_period_s=0.001,
        max_velocity_mm_s=None,
        max_acceleration_mm_s2=None,
        max_linear_velocity_mm_s=math.inf,
        max_angular_velocity_deg_s=360.0,
        max_angular_acceleration_deg_s2=3600.0,
        arc_blend_enable=True,
        arc_blend_gap_cycles=4.0,
        arc_blend_tangent_kink_ratio=0.1,
        default_path_control=None,
    ):
        self.n_per_block = samples_per_interval(T_p_s, T_s_s)
        self.T_p_s = float(T_p_s)
        self.T_s_s = float(T_s_s)
        try:
            T_traj = float(trajectory_period_s)
        except (TypeError, ValueError):
            raise _fail('trajectory_period_s', f'{trajectory_period_s!r} is not a number') from None
        if not (math.isfinite(T_traj) and T_traj > 0.0):
            raise _fail('trajectory_period_s', f'must be finite and > 0 s, got {trajectory_period_s!r}')
        rate = round(T_traj / self.T_s_s)
        if rate < 1 or abs(rate * self.T_s_s - T_traj) > RATE_TOL_REL * T_traj:
            raise _fail(
                'trajectory_period_s',
                f'{T_traj!r} s is not a whole multiple of the servo period T_s={self.T_s_s!r} s '
                '(LinuxCNC: TRAJ_PERIOD = n * SERVO_PERIOD)',
            )
        self.trajectory_period_s = T_traj
        self.interpolation_rate = int(rate)
        defaults = default_limits(machine)
        limits = PlannerLimits(
            max_velocity_mm_s=defaults['max_velocity_mm_s'] if max_velocity_mm_s is None else max_velocity_mm_s,
            max_acceleration_mm_s2=(
                defaults['max_acceleration_mm_s2'] if max_acceleration_mm_s2 is None else max_acceleration_mm_s2
            ),
            max_linear_velocity_mm_s=max_linear_velocity_mm_s,
            max_angular_velocity_rad_s=math.radians(
                check_number('max_angular_velocity_deg_s', max_angular_velocity_deg_s)
            ),
            max_angular_acceleration_rad_s2=math.radians(
                check_number('max_angular_acceleration_deg_s2', max_angular_acceleration_deg_s2)
            ),
            arc_blend_enable=_flag('arc_blend_enable', arc_blend_enable),
            arc_blend_gap_cycles=arc_blend_gap_cycles,
            arc_blend_tangent_kink_ratio=arc_blend_tangent_kink_ratio,
        )
        if default_path_control is not None and (
            not isinstance(default_path_control, dict)
            or default_path_control.get('mode') not in ('exact_path', 'exact_stop', 'blend')
        ):
            raise _fail(
                'default_path_control',
                f'expected {{mode: exact_path | exact_stop | blend, ...}}, got {default_path_control!r}',
            )
        self.machine = machine
        self.planner = TrajectoryPlanner(task, T_traj, limits, default_path_control=default_path_control)
        self.path = self.planner.plan()
        from hexa_plant.kinematics import ikp

        # kinematicsInverse every trajectory period, all periods at once
        self.joint_points_mm = ikp(machine, self.path.position_mm, self.path.R)
        self.n_axes = self.joint_points_mm.shape[1]
        self.cubic = CubicInterpolator(self.joint_points_mm, T_traj)
        self.n_blocks = max(1, int(math.ceil(self.cubic.duration_s / self.T_p_s - 1e-12)))
        self._u = np.arange(self.n_per_block)

    # ------------------------------------------------------------------ evaluation
    def _ticks(self, ks):
        return tick_time_s(ks[:, None], self._u[None, :], self.T_p_s, self.T_s_s).reshape(-1)

    def _eval(self, t):
        return self.cubic.evaluate(t)

    def _check_k(self, k):
        if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or not 0 <= k < self.n_blocks:
            raise _fail('k', f'block index must be an int in [0, {self.n_blocks - 1}], got {k!r}')
        return int(k)

    def block(self, k):
        """Block k: (t_s (N,), setpoint_mm (N, 6), setpoint_velocity_mm_s (N, 6))."""
        k = self._check_k(k)
        t = self._ticks(np.array([k]))
        pos, vel, _ = self._eval(t)
        return t, pos, vel

    def blocks(self, start, stop):
        """Blocks start .. stop-1 concatenated (element-wise the same arithmetic as block(k))."""
        if not 0 <= start < stop <= self.n_blocks:
            raise _fail('blocks', f'need 0 <= start < stop <= {self.n_blocks}, got {start!r}, {stop!r}')
        t = self._ticks(np.arange(start, stop))
        pos, vel, _ = self._eval(t)
        return t, pos, vel

    def accelerations(self, start, stop):
        """(n, 6) joint accelerations (cubic.c acc_cmd) of the ticks of blocks start .. stop-1."""
        if not 0 <= start < stop <= self.n_blocks:
            raise _fail('accelerations', f'need 0 <= start < stop <= {self.n_blocks}, got {start!r}, {stop!r}')
        return self._eval(self._ticks(np.arange(start, stop)))[2]

    def last_setpoint(self):
        """The end point, held after the last block: (t_s, setpoint_mm (6,), setpoint_velocity_mm_s (6,))."""
        t = float(tick_time_s(self.n_blocks, 0, self.T_p_s, self.T_s_s))
        pos, vel, _ = self._eval(np.array([t]))
        return t, pos[0], vel[0]

    def trajectory(self):
        """Every block, then the end point: (t_s (M,), setpoint_mm (M, 6), setpoint_velocity_mm_s (M, 6))."""
        t = np.append(self._ticks(np.arange(self.n_blocks)), tick_time_s(self.n_blocks, 0, self.T_p_s, self.T_s_s))
        pos, vel, _ = self._eval(t)
        return t, pos, vel


def cartesian_source(task, machine, T_p_s, T_s_s, **params) -> CartesianFollower:
    """The factory's entry point: a CartesianFollower with the profile's planner mapping as params."""
    return CartesianFollower(task, machine, T_p_s, T_s_s, **params)
