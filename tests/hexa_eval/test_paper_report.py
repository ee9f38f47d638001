"""The paper study's report of a real small run: provenance, a conclusion whose verdicts are the
ones its own tables give (recomputed here from the printed numbers), captions, and the HTML
version: parses, every figure inline as a data URI, no external link."""

import base64
import dataclasses
import datetime
import re
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest
import scipy

from hexa_eval.report import format_um, provenance
from hexa_eval.runner import SimConfig
from hexa_eval.studies.paper import CYCLES_MS, Case, run_paper
from hexa_eval.studies.paper_report import write_paper_report
from hexa_plant.errors import ErrorModel

TEST_LINE = (Path(__file__).parent / 'test_line.yaml').read_text()
PNG = b'\x89PNG\r\n\x1a\n'


@pytest.fixture(scope='module')
def study(tmp_path_factory):
    """Order 1 on a 200 mm line, errors off: 5 runs; the tolerance between the finishes, so some
    cases are within and some not."""
    line = tmp_path_factory.mktemp('tasks') / 'line.yaml'
    line.write_text(TEST_LINE)
    s = run_paper(SimConfig(errors=ErrorModel.off()), orders=(1,), tasks=(str(line),), curves=True)
    finishes = sorted(r.records[0]['finish_um'] for r in s.results.values())
    assert finishes[0] < finishes[-1]
    tol = float(np.mean(finishes[1:3]))  # between the 2nd and the 3rd smallest: 2 cases within
    return dataclasses.replace(s, base=s.base.replace(tolerance_um=tol))


@pytest.fixture(scope='module')
def report(study, tmp_path_factory):
    folder = tmp_path_factory.mktemp('report')
    argv = ['/some/venv/bin/hexa', 'paper', '--errors', 'off', '--out', str(folder)]
    return write_paper_report(study, folder, prov=provenance(argv))


def section(text, title):
    body = text.split(f'\n## {title}\n', 1)[1]
    return body.split('\n## ', 1)[0]


def md_rows(block):
    rows = [ln for ln in block.splitlines() if ln.startswith('| ')]
    return [[c.strip() for c in ln.strip('|').split(' | ')] for ln in rows[1:]]


def test_the_report_names_its_provenance(report):
    prov = dict(md_rows(section(report.read_text(), 'Provenance')))
    assert prov['command'].startswith('hexa paper --errors off --out ')
    assert re.fullmatch(r'[0-9a-f]{40}( \(modified\))?', prov['commit'])  # the tests run in the repository
    when = datetime.datetime.strptime(prov['date'], '%Y-%m-%d %H:%M:%S UTC').replace(tzinfo=datetime.timezone.utc)
    assert abs((datetime.datetime.now(datetime.timezone.utc) - when).total_seconds()) < 900
    assert prov['numpy'] == np.__version__ and prov['scipy'] == scipy.__version__
    assert re.fullmatch(r'\d+\.\d+\.\d+', prov['hexa'])
    assert prov['rclpy'] != '' and prov['msolve'] != ''
    assert re.match(r'\d+ \(\d+ usable\)', prov['cores'])
    assert prov['cpu'] and prov['os'].startswith(('Linux', 'Darwin', 'Windows'))


def test_the_conclusion_states_the_verdicts_of_the_tables(report, study):
    text = report.read_text()
    tol = study.tolerance_um
    cases = md_rows(section(text, 'Every case'))
    assert len(cases) == 5
    within = {}
    for path, order, tp, feed, finish, verdict in cases:
        x = float(finish)
        c = Case(next(iter(study.tasks)), int(order), float(tp), float(feed))
        assert abs(x - study.results[c].records[0]['finish_um']) <= 1e-3 * abs(x)  # the run's number, printed
        assert finish == format_um(study.results[c].records[0]['finish_um'])
        within[(float(tp), float(feed))] = x <= tol
        assert verdict == ('yes' if x <= tol else 'no')
    n_in = sum(within.values())
    assert 0 < n_in < 5
    conclusion = section(text, 'Conclusion')
    assert f'{n_in} of 5 cases meet the {tol:g} µm tolerance' in conclusion
    bullet = next(ln for ln in conclusion.splitlines() if ln.startswith('- ') and 'order 1:' in ln)
    assert f'{n_in} of 5 cases within {tol:g} µm' in bullet
    # HSM: within at 30 m/min, per T_p; UHSM: within at 60 m/min, T_p 10 ms (hexa_eval.studies.paper)
    hsm = {tp: within[(tp, 30.0)] for tp in CYCLES_MS}
    yes = [tp for tp, v in hsm.items() if v]
    no = [tp for tp, v in hsm.items() if not v]
    ms = lambda tps: ', '.join(f'{t:g}' for t in tps)
    if not no:
        assert f'HSM (30 m/min) feasible at every T_p ({ms(yes)} ms)' in bullet
    elif not yes:
        assert f'HSM (30 m/min) not feasible at any T_p ({ms(no)} ms)' in bullet
    else:
        assert f'HSM (30 m/min) feasible at T_p {ms(yes)} ms, not at T_p {ms(no)} ms' in bullet
    uhsm = within[(10.0, 60.0)]
    assert ('UHSM (60 m/min, T_p 10 ms) feasible' in bullet) == uhsm
    assert ('UHSM (60 m/min, T_p 10 ms) not feasible' in bullet) == (not uhsm)
    for (tp, feed), ok in within.items():
        assert (f'T_p {tp:g} ms and F_r {feed:g} m/min' in bullet) == (not ok)  # the cases outside, named


def test_every_figure_has_a_caption(report):
    text = report.read_text()
    lines = text.splitlines()
    figures = [i for i, ln in enumerate(lines) if ln.startswith('![')]
    assert len(figures) == 3  # the feedrate and cycle-time groups of order 1, and the path
    for i in figures:
        link = lines[i][lines[i].index('(') + 1 : -1]
        assert (report.parent / link).read_bytes()[:8] == PNG
        caption = lines[i + 2]
        assert caption.startswith('*') and caption.endswith('*') and len(caption) > 40


class Page(HTMLParser):
    def __init__(self):
        super().__init__()
        self.images, self.links, self.captions, self.tags = [], [], [], []
        self._in_caption = False

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        self.tags.append(tag)
        if tag == 'img':
            self.images.append(a.get('src', ''))
        for key in ('href', 'src'):
            if key in a and tag != 'img':
                self.links.append(a[key])
        if tag == 'figcaption':
            self._in_caption = True
            self.captions.append('')

    def handle_endtag(self, tag):
        if tag == 'figcaption':
            self._in_caption = False

    def handle_data(self, data):
        if self._in_caption:
            self.captions[-1] += data


def test_the_html_report_is_one_self_contained_file(report):
    page = report.with_suffix('.html')
    html = page.read_text(encoding='utf-8')
    parser = Page()
    parser.feed(html)
    parser.close()
    assert parser.tags[0] == 'html' and 'table' in parser.tags
    assert len(parser.images) == 3 and parser.links == []
    for src in parser.images:
        assert src.startswith('data:image/png;base64,')
        assert base64.b64decode(src.split(',', 1)[1], validate=True)[:8] == PNG
    assert len(parser.captions) == 3 and all(len(c) > 40 for c in parser.captions)
    assert 'http://' not in html and 'https://' not in html
    assert 'Conclusion' in html and 'Provenance' in html


# -- the other studies' figures, read as an engineer would ------------------------------------------
from hexa_eval.report import format_um as _format_um  # noqa: E402
from hexa_eval.studies import paper_report  # noqa: E402
from hexa_eval.studies.budget import Budget, BudgetRow  # noqa: E402
from hexa_eval.studies.feasibility import Cell, FeasibilityMap  # noqa: E402
from hexa_eval.studies.montecarlo import MonteCarlo  # noqa: E402

UNIT = re.compile(r'\((µm|m/min|ms)\)$|^draws$|^error source')  # a unit, or what is counted / named


@pytest.fixture
def drawn(monkeypatch):
    """The Figure each *_figure call saved (its PNG is written as well)."""
    figures = []
    save = paper_report._save

    def keep(fig, path):
        figures.append(fig)
        return save(fig, path)

    monkeypatch.setattr(paper_report, '_save', keep)
    return figures


def _read_at_a_glance(fig):
    """Every axis labelled with its unit; every title inside the figure (a study's label names every
    error source: it must wrap, not run off the edges)."""
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    width = fig.bbox.width
    titles = [ax.title for ax in fig.axes] + ([fig._suptitle] if fig._suptitle is not None else [])
    for t in titles:
        if t.get_text():
            box = t.get_window_extent(renderer)
            assert box.x0 >= 0 and box.x1 <= width, (t.get_text(), box.x0, box.x1, width)
    for ax in fig.axes:
        assert UNIT.search(ax.get_xlabel()) and UNIT.search(ax.get_ylabel()), (ax.get_xlabel(), ax.get_ylabel())


def _inside(ax, x, y):
    (x0, x1), (y0, y1) = sorted(ax.get_xlim()), sorted(ax.get_ylim())
    return x0 <= x <= x1 and y0 <= y <= y1


ALL_ERRORS = SimConfig()  # every error source on: the longest label


def test_the_budget_figure_gives_every_sources_value_even_below_a_visible_bar(drawn, tmp_path):
    rows = [
        BudgetRow('cad', ['cad_max_mm=0.001'], 1.62e-6, 0.0),
        BudgetRow('sensor', ['sensor_max_mm=0.001'], 8.545, 8.5),
        BudgetRow('configuration', ['configuration_max_mm=0.01'], 26.318, 26.3),
        BudgetRow('timing', ['timing_max_s=1e-05'], 1.73e-4, 1.7e-4),
    ]
    budget = Budget(ALL_ERRORS, 'finish_um', (0,), rows, 1.62e-6, 31.681, feed_used_m_min=30.0)
    assert budget.label == "paper-line, order 3, T_p 10 ms, F_r 30 m/min (the task's)"
    paper_report.budget_figure(budget, tmp_path / 'b.png')
    (ax,) = drawn[0].axes
    _read_at_a_glance(drawn[0])
    labels = [t.get_text() for t in ax.texts]
    assert labels == [_format_um(r.finish_um) for r in rows] == ['1.62e-6', '8.545', '26.318', '1.73e-4']
    assert all(_inside(ax, t.xy[0], t.xy[1]) for t in ax.texts)
    assert ax.get_xlim()[1] > 31.681  # 'all together' is on the figure


def test_the_feasibility_figure_shows_every_cell_also_when_none_is_feasible(drawn, tmp_path):
    tps = (5.0, 10.0, 20.0)
    cells = {}
    for tp, status, feed in zip(tps, ('limit', 'above', 'failed'), (41.0, 120.0, None)):
        cells[(1, tp)] = Cell(1, tp, status, feed)
        cells[(3, tp)] = Cell(3, tp, 'none')
    fmap = FeasibilityMap(
        ALL_ERRORS.replace(tolerance_um=10.0), (1, 3), tps, (5.0, 120.0), 2.0, 'finish_um', (0,), cells
    )
    paper_report.feasibility_figure(fmap, tmp_path / 'f.png')
    (ax,) = drawn[0].axes
    _read_at_a_glance(drawn[0])
    assert list(ax.get_xticks()) == list(tps)
    crosses = [ln for ln in ax.get_lines() if ln.get_marker() == 'x']
    assert len(crosses) == 1 and list(crosses[0].get_xdata()) == list(tps)  # order 3: none anywhere
    assert all(_inside(ax, x, y) for x, y in crosses[0].get_xydata())
    order1 = next(ln for ln in ax.get_lines() if ln.get_label() == 'order 1')
    assert all(_inside(ax, x, y) for x, y in order1.get_xydata() if np.isfinite(y))
    assert [t.get_text() for t in ax.texts] == ['≥', '?']


def test_the_montecarlo_figure_counts_draws_in_whole_numbers(drawn, tmp_path):
    values = np.random.default_rng(3).gamma(4.0, 6.0, 20)
    mc = MonteCarlo(ALL_ERRORS, 'finish_um', tuple(range(20)), values, tolerance_um=10.0, feed_used_m_min=30.0)
    paper_report.montecarlo_figure(mc, tmp_path / 'mc.png')
    ax_h, ax_r = drawn[0].axes
    _read_at_a_glance(drawn[0])
    assert all(float(v).is_integer() for v in ax_h.get_yticks()) and all(
        float(v).is_integer() for v in ax_r.get_xticks()
    )
    assert sum(p.get_height() for p in ax_h.patches) == 20
    for ln in ax_r.get_lines():
        assert all(_inside(ax_r, x, y) for x, y in ln.get_xydata())
