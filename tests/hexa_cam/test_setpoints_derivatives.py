"""The set-point table's derivatives modes (what a JointTrajectory sender puts in the message):
analytic and finite as before, positions_only (no rates sent), zero_accelerations (analytic
velocities, accelerations 0), and the spline joint_trajectory_controller samples each with."""

import numpy as np
import pytest

from hexa_cam.setpoints import DERIVATIVES, setpoint_table
from hexa_cam.task import load_task
from hexa_cnc.exceptions import FollowerError
from hexa_cnc.jtc import JtcSampler
from hexa_common import limits
from hexa_plant.config import load_machine
from hexa_plant.kinematics import ikp, leg_rates

PAPER = load_machine('paper')
T_P, T_S = 0.01, 0.001


@pytest.fixture(scope='module')
def tables():
    task = load_task('paper-arc')
    return task, {mode: setpoint_table(task, PAPER, T_P, derivatives=mode) for mode in DERIVATIVES}


def test_the_choices_are_the_limits_choices():
    assert limits.DERIVATIVES == DERIVATIVES
    assert limits.SIM_LIMITS['derivatives'].problem('zero_accelerations') is None
    assert limits.SIM_LIMITS['derivatives'].problem('positions_only') is None
    assert 'positions_only' in limits.SIM_LIMITS['derivatives'].problem('spline')


def test_analytic_and_zero_accelerations_rates_are_leg_rates(tables):
    task, by_mode = tables
    t = by_mode['analytic'].t_s
    s = task.evaluate(t)
    vel, acc = leg_rates(PAPER, s.position_mm, s.R, s.velocity_mm_s, s.omega_rad_s, s.accel_mm_s2, s.alpha_rad_s2)
    assert np.array_equal(by_mode['analytic'].velocity_mm_s, vel)
    assert np.array_equal(by_mode['analytic'].accel_mm_s2, acc)
    z = by_mode['zero_accelerations']
    assert np.array_equal(z.velocity_mm_s, vel) and np.all(z.accel_mm_s2 == 0.0)
    assert np.abs(acc).max() > 100.0  # the accelerations it leaves out are not negligible


def test_every_mode_has_the_same_lengths(tables):
    task, by_mode = tables
    s = task.evaluate(by_mode['analytic'].t_s)
    L = ikp(PAPER, s.position_mm, s.R)
    for mode, table in by_mode.items():
        assert table.derivatives == mode
        assert np.array_equal(table.length_mm, L), mode
        assert np.array_equal(table.t_s, by_mode['analytic'].t_s)


def test_finite_rates_are_the_second_order_differences(tables):
    _, by_mode = tables
    f = by_mode['finite']
    L = f.length_mm
    assert np.array_equal(f.velocity_mm_s[1:-1], (L[2:] - L[:-2]) / (2.0 * T_P))
    assert np.array_equal(f.accel_mm_s2[1:-1], (L[2:] - 2.0 * L[1:-1] + L[:-2]) / (T_P * T_P))


def test_what_each_table_sends(tables):
    _, by_mode = tables
    for mode in ('analytic', 'finite', 'zero_accelerations'):
        pos, vel, acc = by_mode[mode].sent()
        assert vel is by_mode[mode].velocity_mm_s and acc is by_mode[mode].accel_mm_s2
    table = by_mode['positions_only']
    pos, vel, acc = table.sent()
    assert pos is table.length_mm and vel is None and acc is None
    assert not table.sends_velocities and not table.sends_accelerations
    # the arrays a receiver that needs rates gets are zeros (JTC's fill for an absent field)
    assert np.all(table.velocity_mm_s == 0.0) and np.all(table.accel_mm_s2 == 0.0)


def test_the_cams_message_omits_what_the_table_does_not_send(tables):
    from hexa_cam.cam_node import _table_msg
    from hexa_common.units import through_wire_mm
    from hexa_ros import conversions

    _, by_mode = tables
    for mode, table in by_mode.items():
        msg = _table_msg(table)
        _, times, pos, vel, acc = conversions.trajectory_arrays(msg)
        assert np.array_equal(pos, through_wire_mm(table.length_mm))  # metres on the wire
        if mode == 'positions_only':
            assert all(len(p.velocities) == 0 and len(p.accelerations) == 0 for p in msg.points)
        else:
            assert np.array_equal(vel, through_wire_mm(table.velocity_mm_s))
            assert np.array_equal(acc, through_wire_mm(table.accel_mm_s2))


@pytest.mark.parametrize(
    'mode, kind',
    [('analytic', 'quintic'), ('finite', 'quintic'), ('zero_accelerations', 'quintic'), ('positions_only', 'linear')],
)
def test_jtc_samples_each_mode_with_the_spline_its_fields_allow(tables, mode, kind):
    _, by_mode = tables
    table = by_mode[mode]
    # the finite differences' one-sided last velocity is not 0: JTC refuses such a goal unless allowed
    sampler = JtcSampler(table, T_P, T_S, allow_nonzero_velocity_at_trajectory_end=mode == 'finite')
    assert sampler.kind == kind
    # at the table's points the sample is the point, and so are the rates it was sent
    p, v, a = sampler.sample(table.t_s)
    assert np.array_equal(p, table.length_mm)
    if kind == 'quintic':
        assert np.array_equal(v[:-1], table.velocity_mm_s[:-1]) and np.array_equal(a[:-1], table.accel_mm_s2[:-1])
    else:  # linear: the slope of each segment
        np.testing.assert_allclose(v[:-1], np.diff(table.length_mm, axis=0) / T_P, rtol=1e-12)
    # a sender that drops the accelerations gets the cubic
    cubic = JtcSampler.from_arrays(
        table.t_s,
        table.length_mm,
        table.velocity_mm_s,
        T_p_s=T_P,
        T_s_s=T_S,
        allow_nonzero_velocity_at_trajectory_end=True,
    )
    assert cubic.kind == 'cubic'


def test_jtc_refuses_the_finite_table_whose_last_velocity_is_not_zero(tables):
    _, by_mode = tables
    table = by_mode['finite']
    assert np.abs(table.velocity_mm_s[-1]).max() > 1e-3
    with pytest.raises(FollowerError, match='velocity of the last point of joint .* is not zero'):
        JtcSampler(table, T_P, T_S)


def test_zero_accelerations_quintic_has_zero_acceleration_at_every_point(tables):
    _, by_mode = tables
    table = by_mode['zero_accelerations']
    _, _, a = JtcSampler(table, T_P, T_S).sample(table.t_s[:-1])
    assert np.all(a == 0.0)
    # the analytic one does not
    _, _, a = JtcSampler(by_mode['analytic'], T_P, T_S).sample(by_mode['analytic'].t_s[:-1])
    assert np.abs(a).max() > 100.0


def test_an_unknown_mode_is_refused():
    with pytest.raises(ValueError, match='derivatives: expected one of analytic, finite, positions_only'):
        setpoint_table(load_task('paper-line'), PAPER, T_P, derivatives='spline')
