"""Units from the data, tick labels without offsets, numbers as read, one palette."""

import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from hexa_eval.figures import palette
from hexa_eval.figures.scale import MM, NM, UM, choose_unit, format_axis, length_text, number_text, peak_um


@pytest.mark.parametrize(
    'peak, unit',
    [(2.3e-5, NM), (0.004, NM), (0.999, NM), (1.0, UM), (27.5, UM), (999.0, UM), (1000.0, MM), (4.2e4, MM), (0.0, UM)],
)
def test_unit_from_the_peak(peak, unit):
    assert choose_unit(peak) == unit


def test_peak_ignores_nan_and_sign():
    assert peak_um([float('nan'), -3.0, 2.0], [1.0]) == 3.0
    assert peak_um([float('nan')]) == 0.0


@pytest.mark.parametrize(
    'um, text',
    [
        (2.16, '2.16 µm'),
        (0.0258e-3, '0.0258 nm'),
        (9.39e-8, '9.39·10⁻⁵ nm'),
        (15500.0, '15.5 mm'),
        (0.5, '500 nm'),
        (0.0, '0 µm'),
    ],
)
def test_length_text(um, text):
    assert length_text(um) == text


def test_number_text_never_prints_e_notation():
    assert number_text(3.87e5) == '3.87·10⁵'
    assert number_text(9.996e5) == '1·10⁶'  # rounding to the next decade
    assert number_text(412.0) == '412'
    assert 'e' not in number_text(1.5e-9)


@pytest.mark.parametrize('lo, hi', [(15.4999, 15.5001), (0.0, 2e-6), (0.0, 0.02), (0.0, 600.0)])
def test_tick_labels_carry_no_offset_or_multiplier(lo, hi):
    fig = Figure()
    ax = fig.subplots()
    ax.plot([0, 1], [lo, hi])
    ax.set_ylim(lo, hi)
    format_axis(ax.yaxis, max(abs(lo), abs(hi)))
    FigureCanvasAgg(fig).draw()
    assert ax.yaxis.get_offset_text().get_text() == ''
    labels = [t.get_text() for t in ax.get_yticklabels() if t.get_text()]
    assert len(labels) >= 2
    values = [float(t.replace('−', '-')) for t in labels]
    assert min(values) >= lo - (hi - lo) and max(values) <= hi + (hi - lo)  # labels are the values themselves


def test_palette_is_one_colour_per_value_everywhere():
    assert palette.colour('feed', 30) == palette.colour('tp', 10) == palette.colour('controller', 'paper')
    feeds = {palette.colour('feed', f) for f in (30, 45, 60)}
    tps = {palette.colour('tp', t) for t in (5, 10, 20)}
    assert len(feeds) == 3 and len(tps) == 3
    assert palette.colour('feed', 37.5) == palette.colour('feed', 37.5) in palette.SPARE  # stable for spare values
    with pytest.raises(ValueError, match='palette: kind'):
        palette.colour('order', 3)
