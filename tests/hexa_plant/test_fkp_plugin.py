"""The plant's FKP goes through one factory (hexa_plant.fkp.make_fkp_solver): the built-in tracking
or a user's class by 'module.path:ClassName', which gets the FkpSolver protocol one tick at a time."""

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal
from scipy.spatial.transform import Rotation

from hexa_plant.config import load_machine
from hexa_plant.errors import ErrorModel
from hexa_plant.exceptions import FkpError
from hexa_plant.fkp import NEWTON_TOL_MM, FkpSolution, FkpSolver, Pose, make_fkp_solver, newton_fkp
from hexa_plant.kinematics import ikp
from hexa_plant.plant_model import METHOD_EXACT, METHOD_RECOVERED, METHOD_TRACK, Plant, TrackingSolver

T_S = 0.001


class NewtonFromPrevious:
    """A user's solver: newton_fkp from the previous tick's pose, to its default tolerance."""

    def __init__(self):
        self.calls = 0
        self.previous = []

    def solve(self, machine, lengths_mm, previous):
        self.calls += 1
        self.previous.append(previous)
        r = newton_fkp(machine, lengths_mm, previous.position_mm, previous.R)
        assert r.converged[0] and not r.jumped[0]
        return FkpSolution(Pose(r.position_mm[0], r.R[0], float(r.residual_mm[0])), 'newton', False, False)


class ExactEveryFifth(NewtonFromPrevious):
    """Claims a fallback every fifth tick: what the plant counts and marks."""

    def solve(self, machine, lengths_mm, previous):
        sol = super().solve(machine, lengths_mm, previous)
        if self.calls % 5 == 0:
            return FkpSolution(sol.pose, 'exact', False, True, 'testing')
        return sol


class NoPose:
    def solve(self, machine, lengths_mm, previous):
        return FkpSolution(None, 'newton', False, False)


class NanPose:
    def solve(self, machine, lengths_mm, previous):
        return FkpSolution(Pose(np.full(3, np.nan), np.eye(3)), 'newton', False, False)


@pytest.fixture(scope='module')
def machine():
    return load_machine('paper')


def _trajectory(n=150):
    t = np.arange(n) * T_S
    pos = np.column_stack([200 + 1000.0 * t, 20 + 0 * t, 1000 + 0 * t])
    R = Rotation.from_rotvec(np.column_stack([0.2 * t, 0 * t, 0 * t])).as_matrix()
    return pos, R


def _run(machine, fkp, errors=None):
    pos, R = _trajectory()
    lengths = ikp(machine, pos, R)
    plant = Plant(
        machine,
        errors or ErrorModel(),
        3,
        T_S,
        start_position_mm=pos[0],
        start_R=R[0],
        initial_lengths_mm=lengths[0],
        fkp=fkp,
    )
    motion = plant.move(lengths, np.zeros_like(lengths))
    # two calls, as the graph's plant locates block by block
    a = plant.locate(motion.sampled_mm[:70], pos[:70], R[:70])
    b = plant.locate(motion.sampled_mm[70:], pos[70:], R[70:])
    return plant, a, b, pos, R


def test_a_plugin_class_is_used_and_gives_the_builtin_poses(machine):
    # every error source on but the FKP's own (a Newton budget of the built-in tracking: an error on purpose)
    errors = ErrorModel().replace(fkp_iterations=0)
    builtin, a0, b0, pos, R = _run(machine, 'tracking', errors)
    assert isinstance(builtin.fkp, TrackingSolver)
    plugin, a1, b1, _, _ = _run(machine, f'{__name__}:NewtonFromPrevious', errors)
    solver = plugin.fkp
    assert type(solver).__name__ == 'NewtonFromPrevious' and isinstance(solver, FkpSolver)
    assert solver.calls == len(pos)  # one solve per tick, nothing else answered
    # the first tick's previous is the start pose; each after, the pose the plant kept
    assert_array_equal(solver.previous[0].position_mm, pos[0])
    assert_array_equal(solver.previous[0].R, R[0])
    assert_array_equal(solver.previous[71].position_mm, b1.position_mm[0])
    for got, ref in ((a1, a0), (b1, b0)):
        # the true machine is not the nominal one, yet both find the same root to Newton's tolerance
        assert_allclose(got.position_mm, ref.position_mm, rtol=0, atol=1e-9)
        assert_allclose(got.R, ref.R, rtol=0, atol=1e-12)
        assert (got.residual_mm <= NEWTON_TOL_MM).all()
    assert (a1.method == METHOD_TRACK).all() and (b1.method == METHOD_TRACK).all()
    assert a0.method[0] == METHOD_EXACT  # the built-in's exact first tick
    assert np.abs(a0.position_mm - pos[:70]).max() > 1e-3  # the errors do move the tool
    assert plugin.fallbacks == 0


def test_a_plugin_fallback_is_counted_and_marked(machine):
    plant, a, b, _, _ = _run(machine, f'{__name__}:ExactEveryFifth', ErrorModel.off())
    methods = np.concatenate([a.method, b.method])
    assert plant.fallbacks == 30 and (methods[4::5] == METHOD_RECOVERED).all()
    assert (np.delete(methods, np.s_[4::5]) == METHOD_TRACK).all()


def test_the_builtin_names_and_the_factory(machine):
    assert isinstance(make_fkp_solver('tracking'), TrackingSolver)
    assert type(make_fkp_solver('newton')).__name__ == 'NewtonSolver'
    assert isinstance(make_fkp_solver(' hexa_plant.plant_model:TrackingSolver '), TrackingSolver)
    assert make_fkp_solver('tracking', iterations=6).iterations == 6
    # the built-in as a one-tick solver, from the previous pose
    pos, R = _trajectory(3)
    lengths = ikp(machine, pos, R)
    sol = make_fkp_solver('tracking').solve(machine, lengths[1], Pose(pos[0], R[0]))
    assert sol.method == 'newton' and not sol.fell_back
    assert_allclose(sol.pose.position_mm, pos[1], atol=1e-9)
    # farther than JUMP_MM from previous: the exact solver answers, closest to it
    far = Pose(pos[0] + [0.0, 0.0, 40.0], R[0])
    sol = make_fkp_solver('tracking').solve(machine, lengths[1], far)
    assert sol.method == 'exact' and sol.fell_back
    assert_allclose(sol.pose.position_mm, pos[1], atol=1e-9)


@pytest.mark.parametrize(
    'name, message',
    [
        ('trackin', r"^fkp: solver: unknown solver 'trackin' \(known: 'exact', 'newton', 'tracking', or "),
        ('', r'^fkp: solver: .* is not a solver name'),
        ('no_such_module_xyz:Solver', r"^fkp: solver: 'no_such_module_xyz:Solver': cannot import 'no_such_module_xyz'"),
        (f'{__name__}:Missing', r"has no 'Missing'$"),
        (f'{__name__}:T_S', r'has no solve\(machine, lengths_mm, previous\) method$'),
        (f'{__name__}:Pose', r'cannot be made with no options'),
    ],
)
def test_a_bad_name_is_one_clear_error(machine, name, message):
    pos, R = _trajectory(2)
    with pytest.raises(FkpError, match=message) as err:
        Plant(
            machine,
            ErrorModel.off(),
            0,
            T_S,
            start_position_mm=pos[0],
            start_R=R[0],
            initial_lengths_mm=ikp(machine, pos[:1], R[:1])[0],
            fkp=name,
        )
    assert '\n' not in str(err.value)


@pytest.mark.parametrize('cls, message', [('NoPose', 'must return an FkpSolution'), ('NanPose', 'non-finite')])
def test_a_plugin_answer_that_is_no_pose_is_refused(machine, cls, message):
    with pytest.raises(FkpError, match=message):
        _run(machine, f'{__name__}:{cls}', ErrorModel.off())


def test_the_plant_takes_a_solver_the_factory_made(machine):
    """The node makes its solver once (refusing a bad name at start) and hands it to the plant."""
    solver = make_fkp_solver(f'{__name__}:NewtonFromPrevious')
    plant, a, b, pos, _ = _run(machine, solver, ErrorModel.off())
    assert plant.fkp is solver and solver.calls == len(pos)
    assert_allclose(np.vstack([a.position_mm, b.position_mm]), pos, rtol=0, atol=1e-9)
