"""A first run: the graph on an empty numba cache (every node process compiles its kernels)
completes and gives hexa sim's numbers, the plant reporting while it compiles; the launcher
judges the plant's silence only once the run has started."""

import time

import pytest

from hexa_eval.exceptions import GraphError
from hexa_eval.graph import watch as graph_watch
from hexa_eval.graph.launcher import run_graph

PLANT_KERNELS = ['ikp', 'motion', 'newton', 'quaternions', 'first_order_axes', 'second_order_axes']


@pytest.fixture
def statuses(monkeypatch):
    """(arrival time, document) of every /hexa/status the launcher receives."""
    from hexa_ros.monitor import RunMonitor

    log = []
    on_status = RunMonitor._on_status

    def record(self, msg):
        on_status(self, msg)
        log.append((time.monotonic(), self.status))

    monkeypatch.setattr(RunMonitor, '_on_status', record)
    return log


def test_graph_on_an_empty_numba_cache_completes_and_matches_hexa_sim(tmp_path, monkeypatch, statuses, short_config):
    from hexa_eval.kernel_warm_up import warm_up
    from hexa_eval.runner import simulate

    # this process holds every kernel in memory before the cache moves, so whatever lands in the
    # new cache was compiled by the node processes
    warm_up()
    sim = simulate(short_config)
    cache = tmp_path / 'numba'
    cache.mkdir()
    monkeypatch.setenv('NUMBA_CACHE_DIR', str(cache))  # the nodes inherit the launcher's environment
    # a first run solves its start pose (a user's msolve cache would answer it at once)
    monkeypatch.setenv('HEXA_MSOLVE_CACHE', 'off')

    result = run_graph(short_config)

    assert result.summary.to_dict() == sim.summary.to_dict()
    assert result.summary.n_ticks == 130 and sim.summary.eps_max_um > 1.0
    done = [doc for _, doc in statuses if doc.get('state') == 'done']
    # cold: the plant compiled what only it runs (the cam, compiling ikp and quaternions at the
    # same time, may have cached those first)
    assert len(done) == 1 and {'motion', 'newton'} <= set(done[0]['kernels_compiled']) <= set(PLANT_KERNELS)
    indexes = {p.name.split('-')[0] for p in cache.glob('*/*.nbi')}
    assert {f'kernels.{k}' for k in PLANT_KERNELS} <= indexes  # plant and cam
    assert 'polyline_kernel.deviation_in_window' in indexes  # the evaluator
    # the plant reported while it compiled, every 0.25 s: no gap near the launcher's silence limit
    steps = [w for _, doc in statuses for w in doc.get('waiting_for') or []]
    assert any('numba kernels' in w for w in steps) and any('exact FKP of the start pose' in w for w in steps)
    arrivals = [t for t, _ in statuses]
    gaps = [b - a for a, b in zip(arrivals, arrivals[1:])]
    assert max(gaps) < 3.0, max(gaps)
    assert done[0]['startup_s'] > max(gaps)


class FakeMonitor:
    """What watch_run reads of hexa_ros.monitor.RunMonitor: one status, received age_s ago."""

    def __init__(self, status, age_s):
        self.status, self.age_s, self.summary, self.recorder = status, age_s, None, None
        self.status_at = time.monotonic() - age_s

    def status_age_s(self):
        return self.age_s


def watch(monitor):
    graph_watch.watch_run(lambda: time.sleep(0.01), monitor, None, 130, None, None, False)


WAITING = {
    'state': 'waiting',
    'tick': 0,
    'waiting_for': ['its start-up: loading or compiling the numba kernels (12 s so far)'],
}


def test_silence_before_the_start_is_judged_by_the_start_up_budget(monkeypatch):
    monkeypatch.setattr(graph_watch, 'STARTUP_S', 1.0)
    t0 = time.monotonic()
    with pytest.raises(GraphError, match=r'^plant: not started within 1 s and no status for 30\.0 s \(hung or gone\)$'):
        watch(FakeMonitor(WAITING, 30.0))
    assert time.monotonic() - t0 >= 1.0  # silent for 30 s, yet not judged before the budget
    with pytest.raises(
        GraphError,
        match=r'^not started within 1 s: the plant is waiting for its start-up: '
        r'loading or compiling the numba kernels \(12 s so far\)$',
    ):
        watch(FakeMonitor(WAITING, 0.1))


def test_silence_once_the_plant_runs_ends_the_run_naming_it():
    assert graph_watch.STARTUP_S >= 120.0  # a cold cache on a loaded machine fits the budget
    silent_s = graph_watch.STATUS_SILENCE_S + 0.5
    t0 = time.monotonic()
    with pytest.raises(GraphError, match=rf'^plant: no status for {silent_s:.1f} s \(hung or gone\)$'):
        watch(FakeMonitor({'state': 'running', 'tick': 40, 'waiting_for': []}, silent_s))
    assert time.monotonic() - t0 < 1.0
