"""The paper's study: its cases and tables, the findings kinematics alone must show (errors
off, the full grid computed once), verdicts, the report with its figures, seeds, --graph."""

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from hexa_eval.report import format_um
from hexa_eval.runner import SimConfig, simulate
from hexa_eval.studies.engine import Engine, execute_run, summary_of
from hexa_eval.studies.paper import (
    CYCLES_MS,
    FEEDS_M_MIN,
    PAPER_TASKS,
    Case,
    run_paper,
    study_cases,
    study_groups,
    study_tables,
)
from hexa_eval.studies.paper_report import paper_figure_jobs, write_paper_report
from hexa_eval.studies.table import METRIC_NAMES
from hexa_plant.errors import ErrorModel

OFF = ErrorModel.off()
SHORT_LINE = str(Path(__file__).resolve().parents[1] / 'ros' / 'short_line.yaml')
TEST_LINE = (Path(__file__).parent / 'test_line.yaml').read_text()


@pytest.fixture(scope='module')
def engine():
    with Engine(workers=2) as e:
        yield e


@pytest.fixture(scope='module')
def kinematic(engine):
    """The whole study, errors off, curves kept: 50 runs."""
    return run_paper(SimConfig(errors=OFF), engine=engine, curves=True)


def summary(study, task, order, tp, feed):
    r = study.results[Case(task, order, tp, feed)]
    assert r.ok, r.errors
    return summary_of(r.records[0])


# -- cases and tables ---------------------------------------------------------------------------
def test_the_study_has_50_cases_in_four_tables_and_the_shared_case_runs_once():
    cases = study_cases()
    assert len(cases) == len(set(cases)) == 2 * 5 * 5
    tables = study_tables()
    assert [(t.task, t.kind) for t in tables] == [
        ('paper-line', 'feedrate'),
        ('paper-line', 'cycle'),
        ('paper-arc', 'feedrate'),
        ('paper-arc', 'cycle'),
    ]
    feed, cycle = tables[0], tables[1]
    assert [(c.order, c.T_p_ms, c.feed_m_min) for c in feed.cases[:4]] == [
        (1, 10, 30),
        (1, 10, 45),
        (1, 10, 60),
        (3, 10, 30),
    ]
    assert [c.order for c in feed.cases[::3]] == [1, 3, 5, 2, 21]  # 2 and 2+1 as extra rows
    assert all(c.T_p_ms == 10 for c in feed.cases) and all(c.feed_m_min == 30 for c in cycle.cases)
    assert [c.T_p_ms for c in cycle.cases[:3]] == list(CYCLES_MS)
    shared = Case('paper-line', 1, 10.0, 30.0)
    assert shared in feed.cases and shared in cycle.cases
    groups = study_groups()
    assert len(groups) == 20 and all(len(g.cases) == 3 for g in groups)
    assert study_groups(orders=(1,), tasks=('paper-arc',))[0].cases == tuple(
        Case('paper-arc', 1, 10.0, f) for f in FEEDS_M_MIN
    )


def test_a_case_sets_task_order_cycle_and_feed_and_keeps_the_rest():
    base = SimConfig(T_s_s=0.0005, errors=OFF, tolerance_um=3.0)
    c = Case('paper-arc', 5, 20.0, 45.0).config(base, seed=7)
    assert (c.task, c.order, c.T_p_s, c.feed_m_min, c.seed) == ('paper-arc', 5, 0.02, 45.0, 7)
    assert (c.T_s_s, c.errors, c.tolerance_um) == (0.0005, OFF, 3.0)


# -- what kinematics alone must show -----------------------------------------------------------------
@pytest.mark.parametrize('task', PAPER_TASKS)
def test_first_order_error_grows_with_feedrate_and_cycle_time(kinematic, task):
    for name in ('eps_max_um', 'dev_max_um', 'finish_um'):
        by_feed = [getattr(summary(kinematic, task, 1, 10.0, f), name) for f in FEEDS_M_MIN]
        by_cycle = [getattr(summary(kinematic, task, 1, tp, 30.0), name) for tp in CYCLES_MS]
        assert by_feed[0] < by_feed[1] < by_feed[2], (name, by_feed)
        assert by_cycle[0] < by_cycle[1] < by_cycle[2], (name, by_cycle)
    # Linear interpolation of smooth leg lengths: the chord error goes as (F_r T_p)^2.
    dev = lambda tp, f: summary(kinematic, task, 1, tp, f).dev_max_um
    assert dev(10.0, 60.0) / dev(10.0, 30.0) == pytest.approx(4.0, rel=0.05)
    assert dev(20.0, 30.0) / dev(10.0, 30.0) == pytest.approx(4.0, rel=0.05)
    assert dev(10.0, 60.0) == pytest.approx(dev(20.0, 30.0), rel=1e-3)  # same F_r T_p, same chord
    assert dev(10.0, 30.0) > 1.0  # and it is microns, not noise


@pytest.mark.parametrize('task', PAPER_TASKS)
def test_third_and_fifth_order_stay_below_five_hundredths_of_a_micron_everywhere(kinematic, task):
    for order in (3, 5):
        for c in study_cases((order,), (task,)):
            s = summary(kinematic, task, order, c.T_p_ms, c.feed_m_min)
            worst = max(s.eps_max_um, abs(s.ez_max_um), abs(s.ez_min_um), s.dev_max_um, s.finish_um)
            assert worst < 0.05, (c, worst)


def test_second_orders_lie_between_first_and_third(kinematic):
    for c in study_cases((2, 21)):
        s = summary(kinematic, c.task, c.order, c.T_p_ms, c.feed_m_min)
        first = summary(kinematic, c.task, 1, c.T_p_ms, c.feed_m_min)
        third = summary(kinematic, c.task, 3, c.T_p_ms, c.feed_m_min)
        assert third.eps_max_um < s.eps_max_um < first.eps_max_um, c


def test_the_study_holds_the_runners_own_numbers(kinematic):
    c = Case('paper-arc', 1, 20.0, 30.0)
    direct = simulate(c.config(SimConfig(errors=OFF), seed=0)).summary
    assert summary(kinematic, *dataclasses.astuple(c)).to_dict() == direct.to_dict()


# -- tables and verdicts ------------------------------------------------------------------------------
def test_tables_print_each_case_in_the_paper_columns(kinematic):
    text = kinematic.table_text(kinematic.tables()[2])  # arc, feedrate group
    assert text.splitlines()[0].strip() == 'arc (paper-arc), feedrate group (T_p = 10 ms)'
    s = summary(kinematic, 'paper-arc', 1, 10.0, 60.0)
    row = next(line for line in text.splitlines() if line.split()[:3] == ['1', '10', '60'])
    assert row.split()[3:] == [
        format_um(v) for v in (s.eps_max_um, s.eps_min_um, s.ez_max_um, s.ez_min_um, s.dev_max_um, s.dev_min_um)
    ]
    assert sum(1 for line in text.splitlines() if line.split()[:1] == ['2+1']) == 3


def test_verdicts_follow_the_finish_and_the_tolerance(kinematic):
    tol = kinematic.tolerance_um
    for c, r in kinematic.results.items():
        assert kinematic.within(c) == (summary_of(r.records[0]).finish_um <= tol)
    arc1 = next(f for f in kinematic.feasibility() if (f.task, f.order) == ('paper-arc', 1))
    assert arc1.hsm == {tp: kinematic.within(Case('paper-arc', 1, tp, 30.0)) for tp in CYCLES_MS}
    assert arc1.uhsm == kinematic.within(Case('paper-arc', 1, 10.0, 60.0))
    third = [f for f in kinematic.feasibility() if f.order == 3]
    assert all(f.uhsm and all(f.hsm.values()) for f in third)  # errors off, 0.05 µm << 10 µm
    doc = kinematic.to_dict()
    assert len(doc['cases']) == 50 and doc['errors'] == [] and doc['seeds'] == [0]
    json.dumps(doc, allow_nan=False)


def test_the_report_has_every_table_verdict_and_figure(kinematic, engine, tmp_path):
    jobs = paper_figure_jobs(kinematic, tmp_path / 'figures')
    assert sum(j.kind == 'time' for j in jobs) == 20 and sum(j.kind == 'path' for j in jobs) == 2
    three = next(j for j in jobs if j.path.endswith('arc-order1-feedrate.png'))
    assert list(three.series) == ['F_r 30 m/min', 'F_r 45 m/min', 'F_r 60 m/min']
    c60 = three.series['F_r 60 m/min']
    t, dev, ez = c60.t_s, c60.dev_um, c60.ez_um
    assert c60.tp_s == 0.01 and c60.colour == ('feed', 60.0)
    assert abs(c60.s_mm[-1] - 500.0 * np.pi / 2) < 2.0  # the quarter arc, to a tick each end (1 mm at 60 m/min)
    s = summary(kinematic, 'paper-arc', 1, 10.0, 60.0)
    assert t[0] == 0.0 and dev.max() == s.dev_max_um and ez.max() - ez.min() == s.finish_um  # the cut only
    report = write_paper_report(kinematic, tmp_path, engine=engine)
    text = report.read_text()
    assert text.count('\n### ') == 4
    links = [line[line.index('(') + 1 : -1] for line in text.splitlines() if line.startswith('![')]
    assert len(links) == 22
    for link in links:
        assert (tmp_path / link).read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    line3_5 = format_um(summary(kinematic, 'paper-line', 3, 5.0, 30.0).finish_um)
    assert 'e-' in line3_5  # ~1e-7 µm: its digits, not 0.000
    assert '| arc | 1 | 20 | 30 | ' in text and f'| line | 3 | 5 | 30 | {line3_5} | yes |' in text
    arc1_20 = f'{format_um(summary(kinematic, "paper-arc", 1, 20.0, 30.0).finish_um)}'
    assert f'| arc | 1 | 20 | 30 | {arc1_20} | {"yes" if float(arc1_20) <= 10 else "no"} |' in text
    doc = json.loads((tmp_path / 'study.json').read_text())
    assert doc['cases'][0]['summaries'][0]['finish_um'] == kinematic.results[study_cases()[0]].records[0]['finish_um']


# -- seeds -------------------------------------------------------------------------------------------
def test_with_several_seeds_cells_are_medians_and_the_worst_seed_decides(tmp_path, engine):
    line = tmp_path / 'line.yaml'
    line.write_text(TEST_LINE)
    study = run_paper(SimConfig(tolerance_um=0.5), seeds=(0, 1, 2), orders=(1,), tasks=(str(line),), engine=engine)
    c = Case(str(line), 1, 10.0, 30.0)
    finishes = [r['finish_um'] for r in study.results[c].records]
    assert len(set(finishes)) == 3  # the seeds draw different errors
    assert study.results[c].finish_um() == (float(np.median(finishes)), max(finishes))
    assert study.within(c) == (max(finishes) <= 0.5)
    text = study.table_text(study.tables()[0])
    row = next(line for line in text.splitlines() if line.split()[:3] == ['1', '10', '30'])
    eps = sorted(r['eps_max_um'] for r in study.results[c].records)
    assert f'{format_um(eps[1])} [{format_um(eps[0])}, {format_um(eps[2])}]' in row
    assert 'median [min, max] over 3 seeds' in text


# -- through the ROS graph ------------------------------------------------------------------------------
def test_graph_mode_sends_every_case_through_run_graph(tmp_path, monkeypatch):
    import hexa_eval.graph.launcher as graph

    calls = []

    def fake_run_graph(config, *, mode, composed, **kw):
        calls.append((config.order, config.T_p_s, config.feed_m_min, mode, composed))
        return simulate(config)

    monkeypatch.setattr(graph, 'run_graph', fake_run_graph)
    line = tmp_path / 'line.yaml'
    line.write_text(TEST_LINE)
    study = run_paper(SimConfig(errors=OFF), orders=(1,), tasks=(str(line),), graph=True)
    assert study.engine == 'graph' and study.graph and len(calls) == 5
    assert {c[3:] for c in calls} == {('lockstep', True)}
    assert sorted(c[1:3] for c in calls) == [(0.005, 30.0), (0.01, 30.0), (0.01, 45.0), (0.01, 60.0), (0.02, 30.0)]


def test_one_case_through_the_lockstep_graph_gives_the_in_process_numbers(monkeypatch):
    """Covers the real --graph path (composed node graph, lock-step) on the 20 mm line; slow (~5 s)."""
    pytest.importorskip('rclpy')
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    config = SimConfig(task=SHORT_LINE, order=1, feed_m_min=30.0)
    through_graph = execute_run(config, graph=True)
    assert through_graph['status'] == 'ok', through_graph['error']
    in_process = execute_run(config)
    assert {k: through_graph[k] for k in METRIC_NAMES} == {k: in_process[k] for k in METRIC_NAMES}
