"""Controller profiles through the node graph: the same bits as `hexa sim`, and a controller's
abort ends the run as a result (the ticks before it evaluated, the abort in the summary and in the
bag, `hexa analyze` giving it back)."""

import dataclasses

import numpy as np
import pytest
from numpy.testing import assert_array_equal

from hexa_eval.bag import analyze_bag
from hexa_eval.graph.launcher import run_graph
from hexa_eval.runner import simulate

PID = 'name: my-pid\nservo: pid\nservo_params: {kp_1_s: 200.0, ki_1_s2: 50.0, kd: 0.0, kff: 1.0}\n'


@pytest.fixture
def profiles(tmp_path):
    (tmp_path / 'pid.yaml').write_text(PID)
    return tmp_path


@pytest.mark.parametrize(
    'profile, derivatives, name, composed',
    [
        ('pid.yaml', 'analytic', 'my-pid', False),
        # JTC's sampler in the follower: the nodes' wire is the same composed (and 5x faster to start)
        ('jtc', 'positions_only', 'jtc', True),
        ('jtc', 'analytic', 'jtc', True),
        ('linuxcnc', 'analytic', 'linuxcnc', False),  # its own planner in the follower node, on the believed machine
    ],
)
def test_a_profile_through_the_graph_gives_the_bits_of_hexa_sim(
    short_config, profiles, tmp_path, profile, derivatives, name, composed
):
    controller = str(profiles / profile) if profile.endswith('.yaml') else profile
    config = dataclasses.replace(short_config, controller=controller, derivatives=derivatives)
    graph = run_graph(config, composed=composed, bag_dir=tmp_path / 'bag')
    sim = simulate(config)
    assert graph.summary == sim.summary
    for field in ('setpoint_mm', 'measured_mm', 'command_mm_s', 'position_mm'):
        assert_array_equal(getattr(graph.ticks, field), getattr(sim.ticks, field))
    assert graph.controller['name'] == name and graph.abort is None


@pytest.mark.parametrize('composed', [False, True])
def test_an_abort_in_the_graph_is_the_abort_of_hexa_sim(short_config, trip_profile, tmp_path, composed):
    config = dataclasses.replace(short_config, controller=str(trip_profile.path))
    sim = simulate(config)
    graph = run_graph(config, composed=composed, bag_dir=tmp_path / 'bag')
    assert sim.abort == graph.abort
    assert graph.abort['tick'] == trip_profile.tick and graph.abort['code'] == 'following_error'
    assert graph.summary == sim.summary and np.isfinite(graph.summary.finish_um)
    assert len(graph.ticks.t_s) == trip_profile.tick
    assert_array_equal(graph.ticks.measured_mm, sim.ticks.measured_mm)
    again = analyze_bag(tmp_path / 'bag')  # the bag alone: the abort and the ticks before it
    assert again.abort == sim.abort and again.summary == sim.summary
