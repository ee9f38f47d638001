"""hexa_cnc.cartesian_follower: planner -> IK of the believed machine -> cubic, on the seam of PathFollower.

Oracles: the leg lengths |R b_i + p - a_i| computed here with numpy (genhexkins' inverse kinematics,
not hexa_plant's compiled kernel); cubic.c's way points (x_{j-2} + 4 x_{j-1} + x_j) / 6 at the
trajectory-period knots; PathFollower's tick times for the same T_p, T_s.
"""

import math

import numpy as np
import pytest

from hexa_cam.task import load_task, task_from_document
from hexa_cnc.cartesian_follower import CartesianFollower, cartesian_source, default_limits
from hexa_cnc.exceptions import FollowerError
from hexa_cnc.follower import PathFollower
from hexa_plant.config import load_machine

MACHINE = load_machine('paper')


def legs(machine, P, R):
    b = np.asarray(machine.platform_mm, dtype=float)
    a = np.asarray(machine.base_mm, dtype=float)
    world = np.einsum('nij,kj->nki', R, b) + P[:, None, :]
    return np.linalg.norm(world - a[None], axis=2)


def small_task():
    doc = {
        'start': [0, 0, 1000],
        'feed_m_min': 6,
        'segments': [
            {'line': {'to': [40, 0, 1000]}, 'path_control': {'mode': 'blend', 'tolerance': 0.2}},
            {'line': {'to': [40, 30, 1010]}, 'orientation': {'type': 'rotary', 'a_deg': [0, 3], 'b_deg': [0, 0]}},
        ],
    }
    return task_from_document(doc)


@pytest.fixture(scope='module')
def follower():
    return CartesianFollower(small_task(), MACHINE, 0.01, 0.001, trajectory_period_s=0.002)


def test_joint_points_are_the_ik_of_the_planned_poses(follower):
    path = follower.path
    np.testing.assert_allclose(follower.joint_points_mm, legs(MACHINE, path.position_mm, path.R), rtol=0, atol=1e-9)


def test_knots_are_cubic_c_way_points(follower):
    q = follower.joint_points_mm
    K = q.shape[0] - 1
    T = follower.trajectory_period_s
    j = np.arange(2, K + 1)
    pos = follower.cubic.evaluate(j * T)[0]
    expected = (q[j - 2] + 4.0 * q[j - 1] + q[j]) / 6.0
    np.testing.assert_allclose(pos, expected, rtol=0, atol=1e-9)


def test_starts_and_ends_at_rest_on_the_program_ends(follower):
    t, pos, vel = follower.trajectory()
    start = legs(MACHINE, np.array([[0.0, 0, 1000]]), np.eye(3)[None])[0]
    np.testing.assert_allclose(pos[0], start, atol=1e-9)
    np.testing.assert_allclose(vel[0], 0.0, atol=1e-12)
    tk = small_task()
    R_end = np.asarray(tk.orientations[-1].rotation(np.array([tk.segments[-1].duration_s])))
    end = legs(MACHINE, np.array([[40.0, 30, 1010]]), R_end)[0]
    np.testing.assert_allclose(pos[-1], end, atol=1e-9)
    np.testing.assert_allclose(vel[-1], 0.0, atol=1e-9)
    assert t[-1] >= follower.cubic.duration_s


def test_tick_times_are_path_followers(follower):
    K = follower.n_blocks + 1
    pf = PathFollower(np.arange(K) * 0.01, np.zeros((K, 6)), np.zeros((K, 6)), np.zeros((K, 6)), 1, 0.01, 0.001)
    assert pf.n_blocks == follower.n_blocks and pf.n_per_block == follower.n_per_block == 10
    assert np.array_equal(pf.trajectory()[0], follower.trajectory()[0])
    assert np.array_equal(pf.block(3)[0], follower.block(3)[0])


def test_blocks_are_bit_identical(follower):
    t, pos, vel = follower.trajectory()
    N = follower.n_per_block
    tb, pb, vb = follower.blocks(2, 6)
    assert np.array_equal(tb, t[2 * N : 6 * N]) and np.array_equal(pb, pos[2 * N : 6 * N])
    assert np.array_equal(vb, vel[2 * N : 6 * N])
    for k in (0, 5, follower.n_blocks - 1):
        tk_, pk, vk = follower.block(k)
        assert np.array_equal(pk, pos[k * N : (k + 1) * N]) and np.array_equal(vk, vel[k * N : (k + 1) * N])
    acc = follower.accelerations(2, 6)
    assert acc.shape == pb.shape


def test_velocity_is_the_derivative_of_the_position(follower):
    t, pos, vel = follower.trajectory()
    fd = np.gradient(pos, t, axis=0)
    inner = slice(5, -5)
    assert np.max(np.abs(fd[inner] - vel[inner])) < 0.02 * max(1.0, np.abs(vel).max())


def test_believed_machine_is_the_one_inverted():
    other = load_machine('compact')
    tk = small_task()
    a = CartesianFollower(tk, MACHINE, 0.01, 0.001)
    b = CartesianFollower(tk, other, 0.01, 0.001, max_acceleration_mm_s2=a.planner.limits.max_acceleration_mm_s2)
    np.testing.assert_allclose(b.joint_points_mm, legs(other, b.path.position_mm, b.path.R), atol=1e-9)
    assert not np.allclose(
        a.joint_points_mm[: b.joint_points_mm.shape[0]], b.joint_points_mm[: a.joint_points_mm.shape[0]]
    )


def test_default_limits_come_from_the_machine():
    assert default_limits(MACHINE)['max_acceleration_mm_s2'] == MACHINE.leg_accel_max_mm_s2
    f = cartesian_source(load_task('paper-line'), MACHINE, 0.01, 0.001)
    assert f.planner.limits.max_acceleration_mm_s2 == (MACHINE.leg_accel_max_mm_s2,) * 3
    assert f.path.speed_mm_s.max() == pytest.approx(500.0, rel=1e-12)  # 30 m/min, not capped


def test_trajectory_period_must_be_a_multiple_of_the_servo_period():
    with pytest.raises(FollowerError, match='trajectory_period_s: 0.0015 s is not a whole multiple'):
        CartesianFollower(small_task(), MACHINE, 0.01, 0.001, trajectory_period_s=0.0015)
    with pytest.raises(FollowerError, match='trajectory_period_s: must be finite'):
        CartesianFollower(small_task(), MACHINE, 0.01, 0.001, trajectory_period_s=math.nan)
    with pytest.raises(FollowerError, match='max_velocity_mm_s: expected a number or 3 numbers'):
        CartesianFollower(small_task(), MACHINE, 0.01, 0.001, max_velocity_mm_s='fast')
    with pytest.raises(FollowerError, match='max_acceleration_mm_s2: expected 3 finite values > 0'):
        CartesianFollower(small_task(), MACHINE, 0.01, 0.001, max_acceleration_mm_s2=[1.0, -1.0, 1.0])
    with pytest.raises(FollowerError, match='arc_blend_enable: expected true or false'):
        CartesianFollower(small_task(), MACHINE, 0.01, 0.001, arc_blend_enable='yes')
    with pytest.raises(FollowerError, match='max_angular_velocity_deg_s: expected a number'):
        CartesianFollower(small_task(), MACHINE, 0.01, 0.001, max_angular_velocity_deg_s=None)
    with pytest.raises(FollowerError, match='default_path_control: expected'):
        CartesianFollower(small_task(), MACHINE, 0.01, 0.001, default_path_control={'mode': 'G64'})
    with pytest.raises(FollowerError, match='block index'):
        CartesianFollower(small_task(), MACHINE, 0.01, 0.001).block(10**6)


def test_a_gcode_square_under_g64_p_keeps_within_p_of_its_corners():
    from hexa_cam import paths
    from hexa_cam.gcode import parse_gcode

    P = 0.05
    program = 'G21 G90\nG0 X0 Y0 Z1000\nG64 P0.05\nG1 X40 F3000\nY40\nX0\nY0\nM2\n'
    f = CartesianFollower(parse_gcode(program), MACHINE, 0.01, 0.001)
    assert len(f.planner.blends) == 3  # the three inner corners, each an arc blend
    corners = [(0, 0, 1000), (40, 0, 1000), (40, 40, 1000), (0, 40, 1000), (0, 0, 1000)]
    sides = [paths.Line(a, b, 50.0) for a, b in zip(corners[:-1], corners[1:])]
    off = np.min([s.distance(f.path.position_mm)[0] for s in sides], axis=0)
    assert 0.0 < off.max() <= P
    np.testing.assert_allclose(f.path.position_mm[-1], corners[-1], atol=1e-9)
    t, pos, vel = f.last_setpoint()
    assert t == f.trajectory()[0][-1]
    np.testing.assert_array_equal(pos, f.trajectory()[1][-1])
