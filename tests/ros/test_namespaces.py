"""Two machines in one ROS domain (issue 17): every hexa topic is relative, `hexa run` starts each
graph in its namespace and moves lock-step /clock there (<ns>/clock), so two lock-step graphs on
one ROS_DOMAIN_ID at the same time each give exactly their own `hexa sim` result: one as node
processes (with a bag) under /m1, one composed under /m2 with another seed."""

import threading
import time
from pathlib import Path

import numpy as np
import pytest

from hexa_eval.bag import message_counts
from hexa_eval.exceptions import GraphError
from hexa_eval.graph.launcher import run_graph
from hexa_eval.graph.plan import node_plan, ros_args
from hexa_eval.runner import SimConfig, simulate
from hexa_ros.env import fresh_domain_id

SHORT_LINE = str(Path(__file__).with_name('short_line.yaml'))


def test_two_lockstep_graphs_share_a_domain_under_two_namespaces(tmp_path):
    one, two = SimConfig(task=SHORT_LINE, seed=0), SimConfig(task=SHORT_LINE, seed=1)
    domain = fresh_domain_id()
    bag = tmp_path / 'bag'
    out = {}

    def processes():
        try:
            out['m1'] = run_graph(one, bag_dir=bag, domain_id=domain, namespace='m1')
        except BaseException as exc:  # reported by the main thread
            out['m1'] = exc

    t0 = time.perf_counter()
    thread = threading.Thread(target=processes)
    thread.start()
    try:
        out['m2'] = run_graph(two, composed=True, domain_id=domain, namespace='/m2')
    finally:
        thread.join(timeout=600)
    wall_s = time.perf_counter() - t0
    assert not thread.is_alive()
    assert not isinstance(out['m1'], BaseException), out['m1']
    print(f'two namespaces, one domain ({domain}): {wall_s:.1f} s wall')
    for ns, config in (('m1', one), ('m2', two)):
        sim = simulate(config)
        graph = out[ns]
        assert graph.summary.to_dict() == sim.summary.to_dict(), ns
        print(ns, f'seed {config.seed}: eps_max_um {graph.summary.eps_max_um!r} (hexa sim: {sim.summary.eps_max_um!r})')
    assert out['m1'].summary.eps_max_um != out['m2'].summary.eps_max_um  # two runs, not one seen twice
    np.testing.assert_array_equal(out['m1'].ticks.position_mm, simulate(one).ticks.position_mm)
    counts = message_counts(bag)
    # the /m1 recorder wrote /m1's streams and its clock, nothing of /m2 (its own status excluded)
    assert counts['/m1/clock'] >= len(out['m1'].ticks.t_s) and counts['/m1/tool_pose'] == len(out['m1'].ticks.t_s)
    assert all(t.startswith('/m1/') for t in counts), sorted(counts)
    assert '/m1/axis_6/command' in counts and '/m1/summary' in counts


def test_the_plan_puts_every_node_in_the_namespace_with_its_clock(tmp_path):
    specs = node_plan(SimConfig(task=SHORT_LINE), mode='lockstep', bag_dir=tmp_path / 'bag', namespace='m2')
    assert [s.name for s in specs] == [
        'cam',
        'path_follower',
        *[f'servo_{i}' for i in range(1, 7)],
        'plant',
        'evaluator',
        'recorder',
    ]
    for s in specs:
        assert s.namespace == '/m2'
        args = ros_args(s, tmp_path / f'{s.name}.yaml')
        assert args[args.index('-r') :] == ['-r', f'__node:={s.name}', '-r', '__ns:=/m2', '-r', '/clock:=/m2/clock']
    recorder = specs[-1].params
    assert 'summary' in recorder['required'] and '/clock' in recorder['required']  # resolved by the node


@pytest.mark.parametrize(
    'namespace, why',
    [
        ('2m', "'2m' starts with a digit"),
        ('m-2', "'-' is not a letter, digit or _"),
        ('/m2/', "an empty name between two '/' (or a trailing '/')"),
        ('a//b', "an empty name between two '/' (or a trailing '/')"),
        ('m 2', "' ' is not a letter, digit or _"),
    ],
)
def test_a_bad_namespace_is_refused_before_any_node_starts(namespace, why):
    with pytest.raises(GraphError) as err:
        node_plan(SimConfig(task=SHORT_LINE), mode='lockstep', bag_dir=None, namespace=namespace)
    assert str(err.value) == f'--namespace {namespace}: not a ROS namespace: {why}'
