"""`hexa run --feed auto`: the node graph runs the planned timing (the cam node plans the task and
publishes the set-point table of that timing, the evaluator evaluates against the same plan) and
gives the same bits as `hexa sim --feed auto`; the evaluator's report carries the feed plan
(programmed vs achieved feed, cycle time) as hexa sim's does.

The task is the 130-tick short line on the paper machine with legs limited to 60 mm/s (a machine
YAML written here): at its 30 m/min the legs would need more, so the plan slows it down."""

from pathlib import Path

import numpy as np
import pytest

from hexa_eval.bag import analyze_bag
from hexa_eval.graph.launcher import run_graph
from hexa_eval.graph.plan import node_plan

SHORT_LINE = str(Path(__file__).with_name('short_line.yaml'))
TICK_ARRAYS = ('t_s', 'setpoint_mm', 'command_mm', 'measured_mm', 'sampled_mm', 'position_mm', 'quaternion')
SLOW_LEG_MM_S = 60.0


@pytest.fixture(scope='module')
def config(tmp_path_factory):
    from importlib import resources

    from hexa_eval.runner import SimConfig

    text = (resources.files('hexa_plant') / 'machines' / 'paper.yaml').read_text()
    assert 'leg_speed_mm_s: 500.0' in text
    path = tmp_path_factory.mktemp('machine') / 'slow-legs.yaml'
    path.write_text(text.replace('leg_speed_mm_s: 500.0', f'leg_speed_mm_s: {SLOW_LEG_MM_S}'))
    return SimConfig(task=SHORT_LINE, machine=str(path), feed_m_min='auto')


@pytest.fixture(scope='module')
def sim(config):
    from hexa_eval.runner import simulate

    return simulate(config)


@pytest.fixture(scope='module')
def graph_bag(tmp_path_factory):
    return tmp_path_factory.mktemp('feed-auto') / 'bag'


@pytest.fixture(scope='module')
def graph(config, graph_bag):
    return run_graph(config, bag_dir=graph_bag)


def _plan(doc):
    return {k: v for k, v in doc.items() if k != 'plan_s'}  # the planner's wall time


def test_the_plan_slows_the_task_down(sim):
    f = sim.feed_plan
    assert f['plan_rounds'] >= 1 and f['plan_feasible']
    assert f['cycle_s'] > 2.0 * f['programmed_cycle_s']  # 0.122 s at F -> 0.263 s planned
    assert sim.summary.n_ticks == 270 > 130
    assert f['achieved_mean_feed_m_min'] < 0.5 * f['programmed_mean_feed_m_min']


def test_graph_and_hexa_sim_give_the_same_bits_and_the_same_feed_plan(graph, graph_bag, sim):
    assert graph.summary.to_dict() == sim.summary.to_dict()
    for name in TICK_ARRAYS:
        np.testing.assert_array_equal(getattr(graph.ticks, name), getattr(sim.ticks, name), err_msg=name)
    assert graph.feed_plan is not None
    assert _plan(graph.feed_plan) == pytest.approx(_plan(sim.feed_plan), rel=0, abs=0)
    doc = graph.to_dict()
    assert _plan(doc['feed_plan']) == _plan(sim.to_dict()['feed_plan'])
    again = analyze_bag(graph_bag)  # `hexa analyze`: the plan again, from the bag alone
    assert _plan(again.feed_plan) == _plan(graph.feed_plan) and again.summary == graph.summary
    assert doc['feed_plan']['simulated_mean_cutting_feed_m_min'] == pytest.approx(
        sim.feed_plan['achieved_mean_feed_m_min'], rel=0.05
    )


def test_the_launcher_asks_the_cam_and_the_evaluator_for_the_plan(config):
    """The plan's parameters are SI (feed_m_s: the cap in m/s); each node reads them back, through its
    own rows, as the core's (feed_m_min 25)."""
    from hexa_eval.graph.plan import node_specs
    from hexa_eval.nodes.evaluator_node import unflatten_config

    def core(plan, name):  # {field: core value}, as the node's declare_all returns them
        return {s.key: s.core(plan[name][s.name]) for s in node_specs(name) if s.name in plan[name]}

    specs = {s.name: s.params for s in node_plan(config.replace(feed_m_min='auto:25'), mode='lockstep', bag_dir=None)}
    cam, evaluator = core(specs, 'cam'), core(specs, 'evaluator')
    assert specs['cam']['feed_m_s'] == 25.0 / 60
    assert (cam['feed_plan'], cam['feed_m_min'], cam['plan_machine']) == ('auto', 25.0, config.machine)
    assert (evaluator['feed_plan'], evaluator['feed_m_min']) == ('auto', 25.0)
    assert core(specs, 'path_follower')['feed_m_min'] == 25.0
    assert unflatten_config(evaluator).feed_m_min == 'auto:25'
    plain = {s.name: s.params for s in node_plan(config.replace(feed_m_min=None), mode='lockstep', bag_dir=None)}
    assert plain['cam']['feed_plan'] == plain['evaluator']['feed_plan'] == 'programmed'
    assert unflatten_config(core(plain, 'evaluator')).feed_m_min is None


def test_a_task_that_asks_for_feed_auto_runs_the_same_plan_in_the_graph(config, sim, tmp_path):
    """`feed: auto` in the task YAML, no option: the cam node and the evaluator plan it alike."""
    path = tmp_path / 'short-line-auto.yaml'
    path.write_text(Path(SHORT_LINE).read_text() + 'feed: auto\n')
    graph = run_graph(config.replace(task=str(path), feed_m_min=None), composed=True)
    assert graph.summary.to_dict() == sim.summary.to_dict()  # the same 270 ticks, the same finish
    assert _plan(graph.feed_plan) == _plan(sim.feed_plan)
