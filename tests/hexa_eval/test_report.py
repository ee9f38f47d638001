"""Tables in the paper's Table 2 format: exact cells, Markdown shape, strict JSON, seed medians."""

import dataclasses
import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hexa_eval.exceptions import ReportError
from hexa_eval.metrics import Summary, summarize, tick_errors
from hexa_eval.report import (
    HEADERS,
    aggregate,
    format_number,
    format_um,
    markdown_table,
    median_table,
    render_table,
    row_cells,
    table_rows,
    to_json,
    to_markdown,
)

BASE = dict(
    eps_max_um=12.3456,
    eps_min_um=0.1234,
    ez_max_um=3.2,
    ez_min_um=-4.56789,
    dev_max_um=7.0,
    dev_min_um=0.0004,
    finish_um=7.76789,
    eps_rms_um=5.0,
    dev_rms_um=3.0,
    trans_max_um=6.0,
    tang_max_um=9.0,
    tang_mean_um=-1.0,
    dev_poly_max_um=math.nan,
    dnc_max=1e-6,
    zeta_max_um=[1.0] * 6,
    rel_max_um=0.1,
    within_tolerance=True,
    tolerance_um=10.0,
    dev_source='nominal',
    n_ticks=10,
)


def summary(**kw):
    return Summary(**{**BASE, **kw})


RESULTS = [
    ({'order': 1, 'T_p_s': 0.010, 'feed_m_min': 30}, summary()),
    ({'order': 21, 'T_p_s': 0.005, 'feed_m_min': 45.0}, summary(eps_max_um=1.23449, dev_max_um=math.nan)),
    ({'order': np.int64(5), 'T_p_s': np.float64(0.02), 'feed_m_min': 60}, summary(ez_min_um=-0.0, eps_max_um=1.2346)),
]


def data_lines(text):
    return [ln for ln in text.splitlines() if ln.strip() and ln.split()[0] in {'1', '2', '2+1', '3', '5'}]


def test_row_cells_are_formatted_like_the_paper():
    assert row_cells(*RESULTS[0]) == ['1', '10', '30', '12.346', '0.123', '3.200', '-4.568', '7.000', '4.00e-4']
    assert row_cells(*RESULTS[1])[:4] == ['2+1', '5', '45', '1.234']
    assert row_cells(*RESULTS[1])[7] == 'n/a'
    assert row_cells(*RESULTS[2])[:4] == ['5', '20', '60', '1.235']
    assert row_cells(*RESULTS[2])[6] == '0'  # ε_z min -0.0: never a negative zero


def stated_half_unit(text: str) -> float:
    """Half a unit of the last digit the text states: 12.346 -> 5e-4, 1.23e-5 -> 5e-8, 0 -> 0.5."""
    mantissa, _, exp = text.partition('e')
    decimals = len(mantissa.partition('.')[2])
    return 0.5 * 10.0 ** (int(exp or 0) - decimals)


@settings(max_examples=500, deadline=None)
@given(st.floats(allow_nan=False, allow_infinity=False, min_value=-1e300, max_value=1e300))
def test_a_printed_number_parses_back_within_its_stated_digits(x):
    text = format_number(x)
    back = float(text)
    assert abs(back - x) <= stated_half_unit(text) * (1 + 1e-9) + abs(x) * 1e-15
    assert not (back == 0.0 and text.startswith('-'))  # never a negative zero
    assert back == 0.0 or (back < 0) == (x < 0)
    if x != 0.0:
        assert back != 0.0  # a value is never printed as 0 (0.000 for 1e-5 µm)
        digits = text.partition('e')[0].lstrip('-').replace('.', '').lstrip('0')
        assert len(digits) >= 3  # at least 3 significant digits shown


@pytest.mark.parametrize(
    'x, text',
    [
        (1.2e-5, '1.20e-5'),
        (-1.234e-5, '-1.23e-5'),
        (-0.0, '0'),
        (0.0, '0'),
        (12.3456, '12.346'),
        (0.1234, '0.123'),
        (0.01234, '0.0123'),
        (0.0012345, '0.00123'),
        (0.0009996, '1.00e-3'),
        (3.2, '3.200'),
        (1234.5678, '1234.568'),
        (2.5e7, '2.50e7'),
        (math.nan, 'n/a'),
        (None, 'n/a'),
    ],
)
def test_digits_follow_the_value(x, text):
    assert format_number(x) == text == format_um(x)


def test_every_table_is_drawn_by_rich_with_no_hand_drawn_dashes():
    text = render_table(['path', 'order', 'finish (µm)'], [['line', '3', format_um(1.2e-5)]], title='t [x]', left=2)
    lines = text.splitlines()
    assert lines[0].strip() == 't [x]'  # brackets are data, not markup
    assert not any(set(ln.strip()) == {'-'} or '--' in ln for ln in lines)
    assert lines[-1].split() == ['line', '3', '1.20e-5']
    md = markdown_table(['a', 'b|c'], [['x|y', '1']]).splitlines()
    assert md[0] == '| a | b\\|c |' and md[1] == '|:---|---:|' and md[2] == '| x\\|y | 1 |'


def test_text_table_has_one_row_per_run_with_the_cells_in_order():
    text = table_rows(RESULTS, title='Line, T_s 1 ms')
    assert '\x1b' not in text  # no terminal control in logs
    assert 'Line, T_s 1 ms' in text
    for h in HEADERS:
        assert h in text
    rows = data_lines(text)
    assert len(rows) == 3
    for line, (params, s) in zip(rows, RESULTS):
        assert line.split() == row_cells(params, s)
    assert all(ln == ln.rstrip() for ln in text.splitlines())


def test_markdown_shape():
    md = to_markdown(RESULTS).splitlines()
    assert len(md) == 2 + len(RESULTS)
    for ln in md:
        assert ln.startswith('| ') or ln.startswith('|:')
        assert ln.count('|') == 10  # 9 columns
    assert md[0] == '| ' + ' | '.join(HEADERS) + ' |'
    assert md[1] == '|:---|' + '---:|' * 8
    assert md[2] == '| 1 | 10 | 30 | 12.346 | 0.123 | 3.200 | -4.568 | 7.000 | 4.00e-4 |'


def test_json_is_strict_and_round_trips():
    text = to_json(RESULTS)
    doc = json.loads(text)
    assert [d['params']['order'] for d in doc] == [1, 21, 5]
    assert doc[1]['summary']['dev_max_um'] is None  # NaN becomes null
    assert doc[0]['summary']['eps_max_um'] == 12.3456
    for d, (_, s) in zip(doc, RESULTS):
        back = Summary.from_dict(d['summary'])
        for f in dataclasses.fields(Summary):
            a, b = getattr(back, f.name), getattr(s, f.name)
            assert (isinstance(a, float) and math.isnan(a) and math.isnan(b)) or a == b, f.name


def test_table_from_a_real_summary():
    n = 51  # ε_z steps of 0.1 µm, through 0
    t = np.arange(n) * 1e-3
    p_th = np.column_stack([500.0 + 500.0 * t, np.full(n, 20.0), np.full(n, 1200.0)])
    p_sim = p_th + np.array([0.0, 0.0, 1e-3]) * np.linspace(-2.0, 3.0, n)[:, None]  # ε_z −2 … 3 µm
    ax = np.tile([0.0, 0.0, 1.0], (n, 1))
    legs = np.full((n, 6), 1000.0)
    e = tick_errors(t, p_sim, ax, p_th, np.tile([500.0, 0, 0], (n, 1)), ax, legs, legs, polyline=p_th)
    cells = row_cells({'order': 3, 'T_p_s': 0.01, 'feed_m_min': 30}, summarize(e))
    assert cells == ['3', '10', '30', '3.000', '0', '3.000', '-2.000', '3.000', '0']  # exact zeros


def test_median_table_min_max_and_iqr():
    seeds = [summary(eps_max_um=1.0), summary(eps_max_um=5.0), summary(eps_max_um=20.0)]
    agg = aggregate(seeds)
    assert agg['eps_max_um'] == (5.0, 1.0, 20.0)
    assert agg['ez_min_um'] == (-4.56789, -4.56789, -4.56789)
    assert math.isnan(agg['dev_poly_max_um'][0])
    # numpy linear percentiles of [1, 5, 20]: 25 % at rank 0.5 → 3, 75 % at rank 1.5 → 12.5
    assert aggregate(seeds, spread='iqr')['eps_max_um'] == (5.0, 3.0, 12.5)

    params = {'order': 3, 'T_p_s': 0.01, 'feed_m_min': 30}
    text = median_table([(params, seeds)], title='Arc')
    assert '5.000 [1.000, 20.000]' in text and '-4.568 [-4.568, -4.568]' in text
    assert 'median [min, max] over 3 seeds, µm' in text
    iqr = median_table([(params, seeds)], spread='iqr')
    assert '5.000 [3.000, 12.500]' in iqr and '25th, 75th percentile' in iqr
    assert len([ln for ln in text.splitlines() if ln.split()[:3] == ['3', '10', '30']]) == 1


@pytest.mark.parametrize(
    'call, match',
    [
        (
            lambda: table_rows([({'order': 1, 'T_p_s': 0.01}, summary())]),
            r'^report: results\[0\]: params miss feed_m_min',
        ),
        (lambda: table_rows([(summary(),)]), r'^report: results\[0\]: expected a \(params, Summary\) pair'),
        (
            lambda: to_json([({'order': 1, 'T_p_s': 0.01, 'feed_m_min': 3}, {'eps': 1})]),
            r'^report: results\[0\]: expected a Summary',
        ),
        (lambda: aggregate([summary()], spread='std'), r'^report: spread: must be one of minmax, iqr'),
        (lambda: median_table([({'order': 1, 'T_p_s': 0.01, 'feed_m_min': 3}, [])]), r'^report: summaries: no seeds'),
    ],
)
def test_bad_results_are_one_line(call, match):
    with pytest.raises(ReportError, match=match) as info:
        call()
    assert '\n' not in str(info.value)
