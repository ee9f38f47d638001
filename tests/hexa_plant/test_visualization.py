"""The machine as drawn (hexa_plant.visualization): legs as long as the IKP says, in metres; the frames
compose back to the tool pose; plates, tool, cylinders and the sim-time decimation."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose, assert_array_equal
from scipy.spatial.transform import Rotation

from hexa_plant import visualization as vis
from hexa_plant.config import load_machine
from hexa_plant.kinematics import ikp, platform_points

MACHINES = ('paper', 'compact')
HOME_MM = {'paper': (0.0, 0.0, 1000.0), 'compact': (0.0, 0.0, 650.0)}


def poses(machine_name: str, seed: int, n: int, tilt_deg: float = 8.0):
    """Poses (n) around the machine's home: +-150 mm, +-100 mm in z, rotations up to ~tilt_deg."""
    rng = np.random.default_rng(seed)
    home = np.array(HOME_MM[machine_name])
    pos = home + rng.uniform([-150, -150, -100], [150, 150, 100], (n, 3))
    q = Rotation.from_rotvec(rng.normal(size=(n, 3)) * np.radians(tilt_deg) / 2).as_quat()
    return pos, q


@pytest.mark.parametrize('name', MACHINES)
@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(1, 40))
def test_every_leg_is_as_long_as_the_ikp_says_in_metres(name, seed, n):
    machine = load_machine(name)
    pos, q = poses(name, seed, n)
    scene = vis.scene(machine, pos, q)
    d = scene.legs_m[:, :, 1, :] - scene.legs_m[:, :, 0, :]
    lengths_m = np.sqrt(np.sum(d * d, axis=-1))
    ikp_mm = ikp(machine, pos, Rotation.from_quat(q).as_matrix())
    assert lengths_m.shape == (n, 6)
    assert np.max(np.abs(lengths_m - ikp_mm / 1000.0)) <= 1e-12
    assert 0.5 < lengths_m.min() and lengths_m.max() < 2.0  # metres, not millimetres


@pytest.mark.parametrize('name', MACHINES)
def test_legs_run_from_the_base_joints_to_the_platform_joints_exactly(name):
    machine = load_machine(name)
    pos, q = poses(name, 1, 30)
    scene = vis.scene(machine, pos, q)
    assert_array_equal(scene.legs_m[:, :, 0, :], np.broadcast_to(machine.base_mm / 1000.0, (30, 6, 3)))
    assert_array_equal(
        scene.legs_m[:, :, 1, :], platform_points(machine, pos, Rotation.from_quat(q).as_matrix()) / 1000.0
    )
    # a pose alone draws the same bits as in a stack
    one = vis.scene(machine, pos[7], q[7])
    assert_array_equal(one.legs_m[0], scene.legs_m[7])
    assert_array_equal(one.platform_outline_m[0], scene.platform_outline_m[7])


@pytest.mark.parametrize('name', MACHINES)
@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(1, 20))
def test_base_platform_tool_compose_to_the_tool_pose(name, seed, n):
    machine = load_machine(name)
    pos, q = poses(name, seed, n, tilt_deg=30.0)
    scene = vis.scene(machine, pos, q)
    tool = vis.compose(scene.base_to_platform, scene.platform_to_tool)
    assert np.max(np.abs(tool.translation_m - pos / 1000.0)) <= 1e-12
    assert_array_equal(tool.quaternion, q)  # times the identity: the pose's own quaternion
    # the platform frame sits at the plate's centre, its offset to the tool fixed and nonzero
    c = vis.plate_centre_mm(machine)
    assert np.linalg.norm(c) > 100.0
    assert_allclose(scene.platform_to_tool.translation_m, np.broadcast_to(-c / 1000.0, (n, 3)), rtol=0, atol=0)
    centre = pos + Rotation.from_quat(q).apply(c)
    assert np.max(np.abs(scene.base_to_platform.translation_m - centre / 1000.0)) <= 1e-12
    assert_array_equal(scene.base_to_platform.quaternion, q)


def test_compose_is_the_product_of_rigid_transforms():
    rng = np.random.default_rng(3)
    qa, qb = Rotation.random(5, random_state=rng), Rotation.random(5, random_state=rng)
    ta, tb = rng.normal(size=(5, 3)), rng.normal(size=(5, 3))
    out = vis.compose(vis.Transforms(ta, qa.as_quat()), vis.Transforms(tb, qb.as_quat()))
    assert_allclose(out.translation_m, ta + qa.apply(tb), atol=1e-14)
    expected = (qa * qb).as_quat()
    sign = np.sign(np.sum(expected * out.quaternion, axis=1))[:, None]  # q and -q are one rotation
    assert_allclose(out.quaternion * sign, expected, atol=1e-15)
    # a point of the child frame lands where applying both in turn puts it
    p = rng.normal(size=3)
    assert_allclose(Rotation.from_quat(out.quaternion).apply(p) + out.translation_m, qa.apply(qb.apply(p) + tb) + ta)


@pytest.mark.parametrize('name', MACHINES)
def test_plates_are_closed_outlines_through_every_joint_once(name):
    machine = load_machine(name)
    pos, q = poses(name, 2, 4)
    scene = vis.scene(machine, pos, q)
    base, plat = scene.base_outline_m, scene.platform_outline_m
    assert base.shape == (7, 3) and plat.shape == (4, 7, 3)
    assert_array_equal(base[0], base[-1])
    assert_array_equal(plat[:, 0], plat[:, -1])
    assert sorted(map(tuple, base[:-1])) == sorted(map(tuple, machine.base_mm / 1000.0))
    for j in range(4):
        assert sorted(map(tuple, plat[j, :-1])) == sorted(map(tuple, scene.legs_m[j, :, 1, :]))
    # around the centroid: the angles of successive corners turn one way, once round
    d = base[:-1, :2] - base[:-1, :2].mean(axis=0)
    turn = np.diff(np.unwrap(np.arctan2(d[:, 1], d[:, 0])))
    assert np.all(turn > 0) and np.sum(turn) < 2 * np.pi


def test_an_outline_does_not_depend_on_the_order_the_joints_are_listed_in():
    machine = load_machine('paper')
    import dataclasses

    shuffled = dataclasses.replace(machine, base_mm=machine.base_mm[[3, 0, 5, 1, 4, 2]])
    a, b = vis.scene(machine, [0, 0, 1000], [0, 0, 0, 1]), vis.scene(shuffled, [0, 0, 1000], [0, 0, 0, 1])
    start = int(np.argmin(a.base_outline_m[:-1, 0] + 10 * a.base_outline_m[:-1, 1]))
    other = int(np.argmin(b.base_outline_m[:-1, 0] + 10 * b.base_outline_m[:-1, 1]))
    assert_array_equal(np.roll(a.base_outline_m[:-1], -start, 0), np.roll(b.base_outline_m[:-1], -other, 0))


def test_the_tool_runs_from_the_plate_centre_to_the_tool_point():
    machine = load_machine('paper')
    pos, q = poses('paper', 4, 10)
    scene = vis.scene(machine, pos, q)
    assert_array_equal(scene.tool_m[:, 1], pos / 1000.0)
    assert_allclose(scene.tool_m[:, 0], scene.base_to_platform.translation_m, atol=1e-15)
    assert_allclose(np.linalg.norm(scene.tool_m[:, 0] - scene.tool_m[:, 1], axis=1), 0.2364585 * np.ones(10), atol=1e-6)


@settings(max_examples=50, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_cylinders_are_their_segments(seed):
    rng = np.random.default_rng(seed)
    seg = rng.normal(size=(8, 2, 3))
    seg[0, 1] = seg[0, 0] + [0.0, 0.0, -0.7]  # straight down: the rotation axis is undefined
    seg[1, 1] = seg[1, 0] + [0.0, 0.0, 0.4]  # straight up: the identity
    centre, q, length = vis.cylinders(seg)
    assert_allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-15)
    assert_allclose(length, np.linalg.norm(seg[:, 1] - seg[:, 0], axis=1), rtol=1e-15)
    # the marker's +z is the segment's direction (scipy as the independent reader of the quaternion)
    z = Rotation.from_quat(q).apply([0.0, 0.0, 1.0])
    assert_allclose(z * length[:, None], seg[:, 1] - seg[:, 0], atol=1e-14)
    assert_allclose(vis.cylinder_segments(centre, q, length), seg, atol=1e-14)
    assert_array_equal(q[1], [0.0, 0.0, 0.0, 1.0])


def test_decimation_keeps_the_first_pose_of_every_period_of_sim_time():
    stamps = 1_000_000_000 + np.arange(1000) * 1_000_000  # 1 s of ticks at 1 ms
    mask, last, origin = vis.decimate(stamps, 40_000_000)  # 25 Hz
    assert origin == stamps[0] and last == 24
    assert_array_equal(np.flatnonzero(mask), np.arange(0, 1000, 40))
    mask, _, _ = vis.decimate(stamps, 1)  # faster than the ticks: every one
    assert mask.all()
    mask, _, _ = vis.decimate(stamps, 10**10)  # slower than the run: the first only
    assert_array_equal(np.flatnonzero(mask), [0])
    with pytest.raises(ValueError, match='must be positive'):
        vis.decimate(stamps, 0)


@settings(max_examples=100, deadline=None)
@given(
    period=st.integers(1, 50),
    gaps=st.lists(st.integers(1, 7), min_size=1, max_size=120),
    cuts=st.lists(st.integers(0, 120), max_size=6),
)
def test_decimation_in_batches_is_the_decimation_of_the_whole(period, gaps, cuts):
    stamps = np.cumsum(gaps) + 12345
    whole, last_whole, _ = vis.decimate(stamps, period)
    drawn, origin, last = [], None, None
    for part in np.split(stamps, sorted(set(c for c in cuts if c < len(stamps)))):
        mask, last, origin = vis.decimate(part, period, origin, last)
        drawn += part[mask].tolist()
    assert drawn == stamps[whole].tolist() and last == last_whole
    buckets = (np.array(drawn) - stamps[0]) // period
    assert len(set(buckets.tolist())) == len(drawn)  # one frame per period
    assert len(drawn) == len(set(((stamps - stamps[0]) // period).tolist()))  # and every period has its frame


def test_frame_prefix_of_a_base_frame():
    assert vis.frame_prefix_of('base') == ''
    assert vis.frame_prefix_of('m2/base') == 'm2/'
    assert vis.frame_prefix_of('hexa_base') == 'hexa_'
    assert vis.frame_prefix_of('world') == 'world/'


def test_a_stack_of_positions_and_quaternions_must_agree():
    with pytest.raises(ValueError, match='3 positions but 2 quaternions'):
        vis.scene(load_machine('paper'), np.zeros((3, 3)), np.tile([0, 0, 0, 1.0], (2, 1)))
