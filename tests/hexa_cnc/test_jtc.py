"""JtcSampler and JtcPid: joint_trajectory_controller's sampling (trajectory.cpp) and PID
(control_toolbox Pid + ff_velocity_scale, tolerances.hpp), against scipy's CubicHermiteSpline, a
quintic solved with numpy.linalg.solve, numpy.interp, a re-implementation of control_toolbox's
compute_command written here, and first-order axes."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.interpolate import CubicHermiteSpline

from hexa_cnc.exceptions import ControllerAbort, FollowerError, ServoError
from hexa_cnc.follower import PathFollower
from hexa_cnc.jtc import JtcPid, JtcSampler, interpolate

T_P, T_S = 0.01, 0.001


def random_table(seed, K=12, n=3, rest_end=True):
    rng = np.random.default_rng(seed)
    t = np.arange(K) * T_P
    pos = np.cumsum(rng.uniform(-2.0, 2.0, (K, n)), axis=0) + 500.0
    vel = rng.uniform(-300.0, 300.0, (K, n))
    acc = rng.uniform(-5e4, 5e4, (K, n))
    if rest_end:
        vel[-1] = 0.0
    return t, pos, vel, acc


def quintic_oracle(T, p0, p1, v0, v1, a0, a1):
    """Coefficients c0..c5 of p(t) = sum c_j t^j with the six end conditions, by linear algebra."""
    rows = [
        [1, 0, 0, 0, 0, 0],
        [0, 1, 0, 0, 0, 0],
        [0, 0, 2, 0, 0, 0],
        [1, T, T**2, T**3, T**4, T**5],
        [0, 1, 2 * T, 3 * T**2, 4 * T**3, 5 * T**4],
        [0, 0, 2, 6 * T, 12 * T**2, 20 * T**3],
    ]
    return np.linalg.solve(np.array(rows, dtype=float), np.array([p0, v0, a0, p1, v1, a1]))


def ticks():
    return np.arange(11 * 10) * T_S  # the blocks' ticks of a 12-point table


def test_cubic_with_velocities_is_scipy_cubic_hermite():
    t, pos, vel, _ = random_table(1)
    s = JtcSampler.from_arrays(t, pos, vel, T_p_s=T_P, T_s_s=T_S)
    assert s.kind == 'cubic'
    tt, p, v = s.blocks(0, s.n_blocks)
    spline = CubicHermiteSpline(t, pos, vel, axis=0)
    np.testing.assert_allclose(p, spline(tt), rtol=0, atol=1e-9)
    np.testing.assert_allclose(v, spline(tt, 1), rtol=0, atol=1e-6)
    np.testing.assert_allclose(s.accelerations(0, s.n_blocks), spline(tt, 2), rtol=0, atol=1e-3)


def test_quintic_with_accelerations_is_the_solved_quintic():
    t, pos, vel, acc = random_table(2)
    s = JtcSampler.from_arrays(t, pos, vel, acc, T_p_s=T_P, T_s_s=T_S)
    assert s.kind == 'quintic'
    tt, p, v = s.blocks(0, s.n_blocks)
    seg = np.minimum((tt / T_P + 1e-9).astype(int), len(t) - 2)
    want_p, want_v = np.empty_like(p), np.empty_like(v)
    for m, (time, i) in enumerate(zip(tt, seg)):
        x = time - t[i]
        for j in range(pos.shape[1]):
            c = quintic_oracle(T_P, pos[i, j], pos[i + 1, j], vel[i, j], vel[i + 1, j], acc[i, j], acc[i + 1, j])
            want_p[m, j] = np.polyval(c[::-1], x)
            want_v[m, j] = np.polyval(np.polyder(c[::-1]), x)
    np.testing.assert_allclose(p, want_p, rtol=0, atol=1e-9)
    np.testing.assert_allclose(v, want_v, rtol=0, atol=1e-6)


def test_positions_only_is_linear():
    t, pos, _, _ = random_table(3)
    s = JtcSampler.from_arrays(t, pos, T_p_s=T_P, T_s_s=T_S)
    assert s.kind == 'linear'
    tt, p, v = s.blocks(0, s.n_blocks)
    for j in range(pos.shape[1]):
        np.testing.assert_allclose(p[:, j], np.interp(tt, t, pos[:, j]), rtol=0, atol=1e-9)
    seg = (tt / T_P + 1e-9).astype(int)
    np.testing.assert_allclose(v, (pos[seg + 1] - pos[seg]) / T_P, rtol=1e-9)
    assert np.all(s.accelerations(0, s.n_blocks) == 0.0)


def test_interpolation_none_forwards_the_next_waypoint():
    t, pos, vel, acc = random_table(4)
    for v_in, a_in in ((None, None), (vel, None), (vel, acc)):
        s = JtcSampler.from_arrays(t, pos, v_in, a_in, T_p_s=T_P, T_s_s=T_S, interpolation_method='none')
        assert s.kind == 'none'
        tt, p, v = s.blocks(0, s.n_blocks)
        nxt = (tt / T_P + 1e-9).astype(int) + 1
        assert np.array_equal(p, pos[nxt])
        assert np.array_equal(v, np.zeros_like(v) if v_in is None else vel[nxt])


def test_after_the_last_point_the_last_point_is_held():
    t, pos, vel, acc = random_table(5)
    s = JtcSampler.from_arrays(t, pos, vel, acc, T_p_s=T_P, T_s_s=T_S)
    p, v, a = s.sample([t[-1], t[-1] + 0.5])
    assert np.array_equal(p, pos[[-1, -1]]) and np.array_equal(v, vel[[-1, -1]]) and np.array_equal(a, acc[[-1, -1]])
    t_end, p_end, v_end = s.last_setpoint()
    assert t_end == t[-1] and np.array_equal(p_end, pos[-1])


def test_ticks_are_the_path_followers_floats_and_blocks_are_bit_identical():
    t, pos, vel, acc = random_table(6)
    s = JtcSampler.from_arrays(t, pos, vel, acc, T_p_s=T_P, T_s_s=T_S)
    f = PathFollower(t, pos, vel, acc, 5, T_P, T_S)
    tt, p, v = s.trajectory()
    assert np.array_equal(tt, f.trajectory()[0])
    whole = s.blocks(0, s.n_blocks)
    parts = [s.block(k) for k in range(s.n_blocks)]
    for a, b in zip(whole, zip(*parts)):
        assert np.array_equal(a, np.concatenate(b))
    assert np.array_equal(p[:-1], whole[1]) and np.array_equal(v[:-1], whole[2])


def test_resolution_rounds_the_positions_only():
    t, pos, vel, acc = random_table(8)
    exact = JtcSampler.from_arrays(t, pos, vel, acc, T_p_s=T_P, T_s_s=T_S)
    coarse = JtcSampler.from_arrays(t, pos, vel, acc, T_p_s=T_P, T_s_s=T_S, resolution_mm=0.01)
    (_, p0, v0), (_, p1, v1) = exact.trajectory(), coarse.trajectory()
    assert np.array_equal(v0, v1)
    assert np.abs(p1 - p0).max() <= 0.005 + 1e-12 and np.abs(p1 - p0).max() > 1e-3
    np.testing.assert_allclose(np.round(p1 / 0.01) * 0.01, p1, rtol=0, atol=1e-12)


def test_trajectories_jtc_rejects():
    t, pos, vel, acc = random_table(7, rest_end=False)
    with pytest.raises(FollowerError, match='last point of joint'):
        JtcSampler.from_arrays(t, pos, vel, T_p_s=T_P, T_s_s=T_S)
    JtcSampler.from_arrays(t, pos, vel, T_p_s=T_P, T_s_s=T_S, allow_nonzero_velocity_at_trajectory_end=True)
    with pytest.raises(FollowerError, match='accelerations without velocities'):
        JtcSampler.from_arrays(t, pos, None, acc, T_p_s=T_P, T_s_s=T_S)
    with pytest.raises(FollowerError, match='interpolation_method'):
        JtcSampler.from_arrays(t, pos, T_p_s=T_P, T_s_s=T_S, interpolation_method='cubic')
    with pytest.raises(FollowerError, match='table_t_s'):
        JtcSampler.from_arrays(t * 1.5, pos, T_p_s=T_P, T_s_s=T_S)


# hypothesis: any table, any kind: the table's points are hit exactly, the spline is continuous in
# the derivatives its kind matches (linear: position; cubic: + velocity; quintic: + acceleration).
@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 10_000),
    K=st.integers(2, 8),
    kind=st.sampled_from(['linear', 'cubic', 'quintic']),
    T_s=st.sampled_from([0.001, 0.002, 0.0025]),
)
def test_points_hit_exactly_and_spline_continuity(seed, K, kind, T_s):
    t, pos, vel, acc = random_table(seed, K=K, n=2)
    v_in = None if kind == 'linear' else vel
    a_in = acc if kind == 'quintic' else None
    s = JtcSampler.from_arrays(t, pos, v_in, a_in, T_p_s=T_P, T_s_s=T_s)
    assert s.kind == kind
    p, v, a = s.sample(t)
    assert np.array_equal(p, pos)  # at t_k: 1.0 * p_k + 0 * ...
    if kind != 'linear':
        assert np.array_equal(v[:-1], vel[:-1])
    if kind == 'quintic':
        assert np.array_equal(a[:-1], acc[:-1])
    # the end of each segment meets the next point
    T = np.full((K - 1, 1), T_P)
    args = [pos[:-1], pos[1:]]
    if kind != 'linear':
        args += [vel[:-1], vel[1:]]
    if kind == 'quintic':
        args += [acc[:-1], acc[1:]]
    pe, ve, ae = interpolate(kind, T_P, T, *args)
    scale = 1.0 + np.abs(pos).max()
    np.testing.assert_allclose(pe, pos[1:], rtol=0, atol=1e-9 * scale)
    if kind != 'linear':
        np.testing.assert_allclose(ve, vel[1:], rtol=0, atol=1e-7 * (1.0 + np.abs(vel).max()))
    if kind == 'quintic':
        np.testing.assert_allclose(ae, acc[1:], rtol=0, atol=1e-5 * (1.0 + np.abs(acc).max()))


# ============================================================================ the PID
class PidToolbox:
    """Oracle: control_toolbox Pid::compute_command(error, error_dot, dt) as pid.cpp writes it."""

    def __init__(self, p, i, d, u_max=math.inf, u_min=-math.inf, strategy='none', i_max=math.inf, i_min=-math.inf,
                 tau=0.0, deadband=0.0):  # fmt: skip
        self.p, self.i, self.d, self.u_max, self.u_min = p, i, d, u_max, u_min
        self.strategy, self.i_max, self.i_min, self.deadband = strategy, i_max, i_min, deadband
        eps = np.finfo(float).eps
        if strategy == 'back_calculation' and abs(tau) <= eps and abs(i) > eps:
            tau = math.sqrt(d / i) if abs(d) > eps else p / i
        self.tau, self.i_term = tau, 0.0

    def compute(self, error, error_dot, dt):
        eps = np.finfo(float).eps
        p_term, d_term = self.p * error, self.d * error_dot
        unsat = p_term + self.i_term + d_term
        cmd = min(max(unsat, self.u_min), self.u_max)
        if not abs(error) <= self.deadband:
            if self.strategy == 'back_calculation' and not abs(self.i) <= eps:
                self.i_term += dt * (self.i * error + 1 / self.tau * (cmd - unsat))
            elif self.strategy == 'conditional_integration':
                if not (not abs(unsat - cmd) <= eps and error * unsat > 0):
                    self.i_term += dt * self.i * error
            elif self.strategy == 'none':
                self.i_term += dt * self.i * error
        self.i_term = min(max(self.i_term, self.i_min), self.i_max)
        return cmd


@pytest.mark.parametrize(
    'strategy, extra',
    [
        ('none', {}),
        ('conditional_integration', dict(u_clamp_max=40.0, u_clamp_min=-40.0)),
        ('back_calculation', dict(u_clamp_max=40.0, u_clamp_min=-40.0)),
        ('back_calculation', dict(u_clamp_max=40.0, u_clamp_min=-30.0, tracking_time_constant=0.02)),
        ('none', dict(i_clamp_max=2.0, i_clamp_min=-1.0, error_deadband=0.001)),
    ],
)
def test_jtc_pid_is_ff_velocity_scale_plus_control_toolbox_pid(strategy, extra):
    rng = np.random.default_rng(11)
    n, ticks_ = 2, 400
    gains = dict(p=80.0, i=400.0, d=0.2, ff_velocity_scale=0.9)
    law = JtcPid(n, T_S, antiwindup_strategy=strategy, **gains, **extra)
    kw = dict(
        u_max=extra.get('u_clamp_max', math.inf),
        u_min=extra.get('u_clamp_min', -math.inf),
        i_max=extra.get('i_clamp_max', math.inf),
        i_min=extra.get('i_clamp_min', -math.inf),
        tau=extra.get('tracking_time_constant', 0.0),
        deadband=extra.get('error_deadband', 0.0),
    )
    oracles = [PidToolbox(80.0, 400.0, 0.2, strategy=strategy, **kw) for _ in range(n)]
    t = np.arange(ticks_) * T_S
    sp = np.stack([3 * np.sin(20 * t), 2 * np.cos(13 * t)], 1)
    sv = np.stack([60 * np.cos(20 * t), -26 * np.sin(13 * t)], 1)
    meas = sp + rng.normal(0, 0.05, sp.shape)
    clamped = 0
    for k in range(ticks_):
        u = law.step(sp[k], sv[k], meas[k]).velocity_mm_s
        cur_v = (meas[k] - meas[k - 1]) / T_S if k else np.zeros(n)
        want = [
            sv[k, j] * 0.9 + 0.0 + o.compute(sp[k, j] - meas[k, j], sv[k, j] - cur_v[j], 0.001)
            for j, o in enumerate(oracles)
        ]
        np.testing.assert_allclose(u, want, rtol=0, atol=1e-12 * max(1.0, np.abs(want).max()))
        clamped += int(np.any(np.abs(u - sv[k] * 0.9) >= 40.0 - 1e-9))
    if 'u_clamp_max' in extra:
        assert clamped > 0  # the clamp (and so the anti-windup) was exercised
    assert np.allclose(law.i_term, [o.i_term for o in oracles], rtol=0, atol=1e-12)


@pytest.mark.parametrize('strategy', ['none', 'conditional_integration', 'back_calculation'])
def test_anti_windup_while_saturated_against_the_error(strategy):
    # the D term saturates the output (desired 300 mm/s, axis still) while the error is slightly
    # negative: conditional integration still integrates (e * u_unsat < 0), back-calculation bleeds
    law = JtcPid(1, T_S, p=80.0, i=400.0, d=0.2, u_clamp_max=40.0, u_clamp_min=-40.0, antiwindup_strategy=strategy)
    oracle = PidToolbox(80.0, 400.0, 0.2, u_max=40.0, u_min=-40.0, strategy=strategy)
    for k in range(30):
        u = law.step([0.0], [300.0], [0.01]).velocity_mm_s[0]
        assert u == pytest.approx(oracle.compute(-0.01, 300.0, 0.001), abs=1e-12)
        assert law.i_term[0] == pytest.approx(oracle.i_term, abs=1e-15)
    assert law.i_term[0] < 0.0  # it did integrate


def test_step_one_gives_step_bits_and_no_velocity_state_means_no_d():
    a, b = (
        JtcPid(1, T_S, p=10.0, i=3.0, d=0.5, ff_velocity_scale=1.0),
        JtcPid(1, T_S, p=10.0, i=3.0, d=0.5, ff_velocity_scale=1.0),
    )
    c = JtcPid(1, T_S, p=10.0, d=0.5, velocity_state='none')
    for k in range(50):
        sp, sv, m = math.sin(k / 7), math.cos(k / 7), math.sin((k - 1) / 7)
        assert a.step([sp], [sv], [m]).velocity_mm_s[0] == b.step_one(sp, sv, m)[1]
        assert c.step([sp], [sv], [m]).velocity_mm_s[0] == 10.0 * (sp - m)  # e_dot = 0: P alone


def test_path_tolerance_aborts_before_the_command():
    law = JtcPid(6, T_S, p=10.0, path_tolerance_mm=[0.0, 0.1, 0.1, 0.05, 0.1, 0.1])
    sp = np.zeros(6)
    law.step(sp, sp, np.array([5.0, 0.1, -0.1, 0.05, 0.0, 0.0]))  # joint 0 not enforced; others at the edge
    with pytest.raises(ControllerAbort) as info:
        law.step(sp, sp, np.array([5.0, 0.0, 0.0, -0.0501, 0.0, 0.2]))
    abort = info.value
    assert abort.code == 'PATH_TOLERANCE_VIOLATED' and abort.axis == 3
    assert abort.value_mm == pytest.approx(0.0501) and abort.limit_mm == 0.05
    assert 'path tolerance violation' in abort.message and 'joint 3' in abort.message


def test_path_tolerance_on_a_too_slow_axis_in_closed_loop():
    # a first-order axis whose drive saturates at 50 mm/s, asked for 100 mm/s: the error grows
    law = JtcPid(1, T_S, p=50.0, ff_velocity_scale=1.0, path_tolerance_mm=0.5)
    x, v = 0.0, 0.0
    with pytest.raises(ControllerAbort) as info:
        for k in range(2000):
            sp = 100.0 * k * T_S
            u = law.step([sp], [100.0], [x]).velocity_mm_s[0]
            assert abs(sp - x) <= 0.5
            v += (min(u, 50.0) - v) * (T_S / 0.01)
            x += v * T_S
    assert info.value.code == 'PATH_TOLERANCE_VIOLATED' and abs(info.value.value_mm) > 0.5


def test_goal_tolerance_and_goal_time():
    law = JtcPid(2, T_S, p=10.0, goal_tolerance_mm=0.01, goal_time_s=0.5, velocity_state='none')
    law.step([1.0, 2.0], [0.0, 0.0], [1.0, 2.0])
    assert law.finish([1.005, 2.0]) == 'SUCCESSFUL'
    assert law.finish([1.0, 2.02], time_after_end_s=0.3) == 'PENDING'  # still within goal_time
    with pytest.raises(ControllerAbort) as info:
        law.finish([1.0, 2.02])  # the run has ended: goal_time is over
    abort = info.value
    assert abort.code == 'GOAL_TOLERANCE_VIOLATED' and abort.axis == 1
    assert abort.value_mm == pytest.approx(-0.02) and abort.limit_mm == 0.01
    with pytest.raises(ControllerAbort, match='exceeding by 0.1 seconds'):
        law.finish([1.0, 2.02], time_after_end_s=0.6)
    # goal_time 0: JTC waits for the goal indefinitely, no abort
    patient = JtcPid(2, T_S, goal_tolerance_mm=0.01, velocity_state='none')
    patient.step([1.0, 2.0], [0.0, 0.0], [1.0, 2.0])
    assert patient.finish([1.0, 2.02]) == 'PENDING'


def test_goal_checks_the_stopped_velocity_with_a_velocity_state():
    law = JtcPid(1, T_S, goal_tolerance_mm=0.01, goal_time_s=0.1, stopped_velocity_tolerance_mm_s=0.5)
    law.step([1.0], [0.0], [0.999])
    assert law.finish([0.9992]) == 'SUCCESSFUL'  # 0.2 mm/s
    with pytest.raises(ControllerAbort, match='velocity error -1 mm/s') as info:
        law.finish([1.0])  # within 0.01 mm, but still moving at 1 mm/s
    assert info.value.code == 'GOAL_TOLERANCE_VIOLATED' and info.value.axis == 0


@pytest.mark.parametrize(
    'kwargs, field',
    [
        (dict(antiwindup_strategy='clamp'), 'antiwindup_strategy'),
        (dict(u_clamp_max=1.0, u_clamp_min=2.0), 'u_clamp'),
        (dict(path_tolerance_mm=[0.1, 0.2]), 'path_tolerance_mm'),
        (dict(goal_tolerance_mm=-1.0), 'goal_tolerance_mm'),
        (dict(velocity_state='encoder'), 'velocity_state'),
        (dict(p=math.inf), 'p'),
        (dict(u_clamp_max='fast'), 'u_clamp_max'),
        (dict(i_clamp_min=math.nan), 'i_clamp_min'),
        (dict(path_tolerance_mm=['a', 0.1, 0.1]), 'path_tolerance_mm'),
    ],
)
def test_bad_parameters(kwargs, field):
    with pytest.raises(ServoError, match=f'jtc: {field}'):
        JtcPid(3, T_S, **kwargs)
