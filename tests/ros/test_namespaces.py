"""Two machines in one ROS domain (issue 17): every hexa topic is relative, `hexa run` starts each
graph in its namespace and moves lock-step /clock there (<ns>/clock), so two lock-step graphs on
one ROS_DOMAIN_ID at the same time each give exactly their own `hexa sim` result."""

import threading
import time
from pathlib import Path

import pytest

from hexa_eval.bag import message_counts, read_messages, read_raw
from hexa_eval.exceptions import GraphError
from hexa_eval.graph.launcher import run_graph
from hexa_eval.graph.plan import FRAME_NODES, node_plan, ros_args
from hexa_eval.runner import SimConfig, simulate
from hexa_ros import wire
from hexa_ros.env import fresh_domain_id

SHORT_LINE = str(Path(__file__).with_name('short_line.yaml'))


def test_two_lockstep_graphs_share_a_domain_under_two_namespaces(tmp_path):
    """/m1: node processes on the short line at 0.3 m/min (4010 ticks, 8-30 s of ticking); once it
    ticks, /m2 starts composed on the short line at its own feed with another seed, and records a
    bag. /m2 runs from start to end while /m1 ticks; each result is its own `hexa sim`'s."""
    one = SimConfig(task=SHORT_LINE, seed=0, feed_m_min=0.3)
    two = SimConfig(task=SHORT_LINE, seed=1)
    domain = fresh_domain_id()
    bag = tmp_path / 'bag'
    out = {}
    ticking = {'m1': [], 'm2': []}  # wall times at which each plant had stepped part (m2: any) of its run
    m1_ticks = threading.Event()

    def progress_of(ns):
        def progress(done, total):
            if 0 < done and (done < total or ns == 'm2'):
                ticking[ns].append(time.monotonic())
                m1_ticks.set() if ns == 'm1' else None

        return progress

    def processes():
        try:
            out['m1'] = run_graph(one, domain_id=domain, namespace='m1', progress=progress_of('m1'))
        except BaseException as exc:  # reported by the main thread
            out['m1'] = exc
        finally:
            m1_ticks.set()

    t0, t0_mono = time.perf_counter(), time.monotonic()
    thread = threading.Thread(target=processes)
    thread.start()
    try:
        assert m1_ticks.wait(300)
        assert 'm1' not in out, out.get('m1')
        out['m2'] = run_graph(
            two,
            composed=True,
            bag_dir=bag,
            domain_id=domain,
            namespace='/m2',
            frame_prefix='m2/',
            progress=progress_of('m2'),
        )
        m2_done = time.monotonic()
    finally:
        thread.join(timeout=600)
    wall_s = time.perf_counter() - t0
    assert not thread.is_alive()
    assert not isinstance(out['m1'], BaseException), out['m1']
    # m2 ran from its start to its end while m1 was ticking
    m1_from, m1_to = min(ticking['m1']) - t0_mono, max(ticking['m1']) - t0_mono
    print(
        f'two namespaces, one domain ({domain}): {wall_s:.1f} s wall; m1 ticking {m1_from:.1f}..{m1_to:.1f} s, '
        f'm2 from {min(ticking["m2"]) - t0_mono:.1f} s, done at {m2_done - t0_mono:.1f} s'
    )
    assert min(ticking['m1']) < min(ticking['m2']) and m2_done < max(ticking['m1']), ticking
    for ns, config in (('m1', one), ('m2', two)):
        sim = simulate(config)
        graph = out[ns]
        assert graph.summary.to_dict() == sim.summary.to_dict(), ns
        print(
            f'{ns} seed {config.seed}: {len(sim.ticks.t_s)} ticks, eps_max_um {graph.summary.eps_max_um!r} '
            f'(hexa sim: {sim.summary.eps_max_um!r})'
        )
    assert out['m1'].summary.eps_max_um != out['m2'].summary.eps_max_um  # two runs, not one seen twice
    counts = message_counts(bag)
    n2 = len(out['m2'].ticks.t_s)
    # the /m2 recorder wrote /m2's streams and its clock, nothing of /m1 (its own status excluded)
    assert counts['/m2/clock'] >= n2 and counts['/m2/tool_pose'] == n2 == 130
    # ... and the frame tree the recorder derives from the poses, on tf2's own absolute topics
    assert all(t.startswith('/m2/') for t in counts.keys() - {'/tf', '/tf_static'}), sorted(counts)
    assert counts['/tf'] == n2 and counts['/tf_static'] == 1
    # --frame-prefix m2/: every frame id of m2 is its own (m1's are base, platform, tool)
    frames = {
        topic: {frame_ids(m) for _, _, m in read_messages(bag, {topic})}
        for topic in ('/m2/tool_pose', '/m2/errors', '/m2/nominal_path', '/m2/markers', '/tf', '/tf_static')
    }
    assert frames == {
        '/m2/tool_pose': {('m2/base',)},
        '/m2/errors': {('m2/base',)},
        '/m2/nominal_path': {('m2/base',)},
        '/m2/markers': {('m2/base',)},
        '/tf': {('m2/base', 'm2/platform')},
        '/tf_static': {('m2/platform', 'm2/tool')},
    }
    assert '/m2/axis_6/command' in counts and '/m2/summary' in counts
    # /m2/clock is m2's plant's alone: its ticks never go back (m1's would interleave)
    clock = [wire.read_clock(data) for _, _, data in read_raw(bag, {'/m2/clock'})]
    assert len(clock) == counts['/m2/clock'] and clock == sorted(clock) and len(set(clock)) >= n2


def frame_ids(msg) -> tuple:
    """The frame ids a message names: its header's, its markers', or its transforms' (parent, child)."""
    if hasattr(msg, 'transforms'):
        return tuple(sorted({f for t in msg.transforms for f in (t.header.frame_id, t.child_frame_id)}))
    if hasattr(msg, 'markers'):
        return tuple(sorted({m.header.frame_id for m in msg.markers}))
    return (msg.header.frame_id,)


def test_a_frame_prefix_goes_to_every_node_that_stamps_a_frame_and_a_bad_one_is_refused(tmp_path):
    specs = node_plan(SimConfig(task=SHORT_LINE), mode='lockstep', bag_dir=None, frame_prefix='cell_1/m2/')
    assert {s.name for s in specs if s.params.get('frame_prefix') == 'cell_1/m2/'} == set(FRAME_NODES)
    plain = node_plan(SimConfig(task=SHORT_LINE), mode='lockstep', bag_dir=None)
    assert all('frame_prefix' not in s.params for s in plain)  # '': the nodes' default
    longest = node_plan(SimConfig(task=SHORT_LINE), mode='lockstep', bag_dir=None, frame_prefix='m/' * 100)
    assert {s.params.get('frame_prefix') for s in longest if s.name in FRAME_NODES} == {'m/' * 100}  # 200
    for bad in ('m2', '/m2/', '2m/', 'm 2/', 'm2//', 'nan', '-1', 'm/' * 101):  # 202 characters: over the bound
        with pytest.raises(GraphError, match=r"^--frame-prefix '.*': must be '' or names"):
            node_plan(SimConfig(task=SHORT_LINE), mode='lockstep', bag_dir=None, frame_prefix=bad)


def test_the_plan_puts_every_node_in_the_namespace_with_its_clock(tmp_path):
    specs = node_plan(SimConfig(task=SHORT_LINE), mode='lockstep', bag_dir=tmp_path / 'bag', namespace='m2')
    assert [s.name for s in specs] == [
        'cam',
        'path_follower',
        *[f'servo_{i}' for i in range(1, 7)],
        'plant',
        'evaluator',
        'visualizer',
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
