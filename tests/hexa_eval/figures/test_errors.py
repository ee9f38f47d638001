"""‖δ‖ and the ε_z surface profile: the tolerance on the verdict's row, units from the data,
envelopes and zoom for dense curves, the path position axis, every curve on screen."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from hexa_eval.exceptions import PlotError
from hexa_eval.figures import Curve, errors_figure, palette, plot_errors_vs_time
from hexa_eval.figures.errors import envelope, window_samples

T_S = 1e-3


def saw(n, tp_s, amp_um, offset_um=0.0):
    """A T_p saw-tooth sampled at T_S, the shape linear interpolation leaves."""
    t = np.arange(n) * T_S
    return t, offset_um + amp_um * ((t / tp_s) % 1.0)


def feed_group(amp_um=(2.0, 4.5, 8.0), tp_s=0.01, length_mm=1000.0):
    """Three feedrates over one path: the faster, the shorter in time, the larger the error."""
    out = {}
    for feed, amp in zip((30.0, 45.0, 60.0), amp_um):
        duration = length_mm / (feed * 1000.0 / 60.0)
        n = int(duration / T_S)
        t, ez = saw(n, tp_s, amp, offset_um=-1.0)
        out[f'F_r {feed:g} m/min'] = Curve(t, 1.5 * (ez + 1.0), ez, feed * 1000.0 / 60.0 * t, tp_s, ('feed', feed))
    return out


def tolerance_artists(ax):
    return [a for a in ax.get_children() if a.get_gid() == 'tolerance']


def test_tolerance_is_on_the_surface_profile_row_where_the_verdict_is(figcheck):
    fig = errors_figure(None, feed_group(), tolerance_um=5.0, title='line, order 1')
    dev, ez = fig.rows['dev'], fig.rows['ez']
    assert tolerance_artists(dev) == []  # no tube asked: the verdict is the finish, not ‖δ‖
    (line,) = tolerance_artists(ez)
    assert_allclose(line.get_ydata(), [5.0, 5.0])  # µm axis: the line at 5 µm
    assert ez.get_ylabel() == 'surface profile ε_z − min ε_z (µm)'
    assert dev.get_ylabel() == 'deviation ‖δ‖ (µm)'
    assert ez.get_xlabel() == 'time t (s)'
    for ax in (dev, ez):
        figcheck.assert_data_on_screen(ax, min_lines=3)
    # the profile's peak is each curve's finish: 60 m/min (8 µm) is above the line, 30 (2 µm) below
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert labels[:3] == ['F_r 30 m/min: finish 2 µm', 'F_r 45 m/min: finish 4.5 µm', 'F_r 60 m/min: finish 8 µm']
    assert 'tolerance 5 µm (surface finish)' in labels
    assert fig._suptitle.get_text() == 'line, order 1'


def test_tube_tolerance_goes_on_the_deviation_row():
    fig = errors_figure(None, feed_group(), tolerance_um=5.0, tube_um=9.0)
    (tube,) = tolerance_artists(fig.rows['dev'])
    assert_allclose(tube.get_ydata(), [9.0, 9.0])
    assert len(tolerance_artists(fig.rows['ez'])) == 1


def test_every_feedrate_has_its_palette_colour_and_is_drawn_on_top_when_smaller(figcheck):
    fig = errors_figure(None, feed_group(), tolerance_um=5.0)
    ez = fig.rows['ez']
    by_colour = {}
    for ln in figcheck.data_lines(ez):
        by_colour.setdefault(ln.get_color(), []).append(ln.get_zorder())
    assert set(by_colour) == {palette.colour('feed', f) for f in (30, 45, 60)}
    # the smallest (30 m/min) curve lies above the largest (60 m/min): not hidden under it
    assert min(by_colour[palette.colour('feed', 30)]) > max(by_colour[palette.colour('feed', 60)])


def test_dense_curves_get_an_envelope_per_window_and_a_zoom(figcheck):
    fig = errors_figure(None, feed_group(), tolerance_um=5.0)
    ez, zoom = fig.rows['ez'], fig.zooms['ez']
    assert zoom is not None and len(ez.collections) == 3  # one band per curve
    raw = [ln for ln in figcheck.data_lines(ez) if ln.get_alpha() is not None and ln.get_alpha() < 0.5]
    assert len(raw) == 3 and all(len(ln.get_xdata()) >= 1000 for ln in raw)  # every tick, faint
    # the zoom: four T_p windows of the densest curve, raw, within the main row's x range
    x0, x1 = zoom.get_xlim()
    assert_allclose(x1 - x0, 4 * 0.01, rtol=0.05)
    figcheck.assert_data_on_screen(zoom, min_lines=3)
    assert zoom.get_ylim() == ez.get_ylim()  # shared: one unit on the row


def test_envelope_is_the_min_and_max_per_window():
    x = np.arange(10.0)
    y = np.array([0, 5, 1, 2, 9, 3, np.nan, 4, 8, 7.0])
    edges, lo, hi = envelope(x, y, 4)
    assert_allclose(edges, [0, 4, 8, 9])
    assert_allclose(lo, [0, 3, 7])
    assert_allclose(hi, [5, 9, 8])
    assert window_samples(np.arange(100) * 1e-3, 0.01) == 10
    assert window_samples(np.arange(1000) * 1e-3, None) == 5  # 200 windows


@pytest.mark.parametrize('scale_um, unit', [(2e-5, 'nm'), (3.0, 'µm'), (4000.0, 'mm')])
def test_unit_follows_the_data(scale_um, unit, figcheck):
    series = feed_group(amp_um=tuple(scale_um * k for k in (1.0, 1.5, 2.0)))
    fig = errors_figure(None, series, tolerance_um=10.0)
    for row in ('dev', 'ez'):
        ax = fig.rows[row]
        assert ax.get_ylabel().endswith(f'({unit})'), ax.get_ylabel()
        assert ax.yaxis.get_offset_text().get_text() == ''
        figcheck.assert_data_on_screen(ax, min_lines=3)
    ez = fig.rows['ez']
    (tol,) = tolerance_artists(ez)
    if scale_um == 3.0:  # in view: a line at 10 µm
        assert_allclose(tol.get_ydata(), [10.0, 10.0])
    if scale_um == 2e-5:  # ten microns over nanometre data: named, not drawn to scale
        assert tol.get_text().startswith('tolerance 10 µm (surface finish) ↑ far above')
    if scale_um == 4000.0:  # ten microns under millimetre data: drawn, at 0.01 mm
        assert_allclose(tol.get_ydata(), [0.01, 0.01])


def test_curves_orders_of_magnitude_apart_share_a_log_row_and_all_show():
    series = feed_group(amp_um=(1e-5, 1e-3, 2e-2))
    fig = errors_figure(None, series, tolerance_um=10.0)
    ez = fig.rows['ez']
    assert ez.get_yscale() == 'log' and ez.get_ylabel() == 'surface profile ε_z − min ε_z (nm, log)'
    lo, hi = ez.get_ylim()
    for amp in (1e-5, 1e-3, 2e-2):  # every curve's peak (in nm) is inside the row
        assert lo < amp * 1e3 < hi


def test_arc_axis_lines_the_feedrates_up(figcheck):
    fig = errors_figure(None, feed_group(), tolerance_um=5.0, x_axis='arc')
    ez = fig.rows['ez']
    assert ez.get_xlabel() == 'path position s (mm)'
    ends = {round(float(np.max(ln.get_xdata())), -1) for ln in figcheck.data_lines(ez)}
    assert ends == {1000.0}  # each feedrate ends at the path's end, not at its own time
    assert_allclose(ez.get_xlim(), (0.0, 1000.0), atol=1.0)
    fig_t = errors_figure(None, feed_group(), tolerance_um=5.0, x_axis='time')
    ends_t = {round(float(np.max(ln.get_xdata())), 1) for ln in figcheck.data_lines(fig_t.rows['ez'])}
    assert ends_t == {2.0, 1.3, 1.0}


def test_sparse_curves_are_plain_lines_without_zoom(tmp_path, figcheck):
    t1 = np.linspace(0, 1, 50)
    t2 = np.linspace(0, 2, 80)
    series = {'T_s 1 ms': (t1, t1, -t1), 'T_s 2 ms': (t2, t2**2, t2)}
    fig = errors_figure(None, series)
    assert fig.zooms['ez'] is None and len(fig.rows['ez'].collections) == 0
    assert [len(ln.get_xdata()) for ln in figcheck.data_lines(fig.rows['dev'])] == [80, 50]  # larger first
    # the profile is ε_z above its lowest point: −t1 from 0 to −1 becomes 1 − t1
    prof = [ln for ln in figcheck.data_lines(fig.rows['ez']) if len(ln.get_xdata()) == 50][0]
    assert_allclose(prof.get_ydata(), 1.0 - t1)
    out = plot_errors_vs_time(None, series, tmp_path / 'sub' / 'dev.png', dpi=50)
    assert out == tmp_path / 'sub' / 'dev.png'
    figcheck.assert_png(out, 450, 330)


def test_dense_figure_is_written(tmp_path, figcheck):
    out = plot_errors_vs_time(None, feed_group(), tmp_path / 'dense.png', tolerance_um=5.0, x_axis='arc', dpi=50)
    figcheck.assert_png(out, 525, 330)


@pytest.mark.parametrize(
    'call, match',
    [
        (lambda: errors_figure(np.arange(3.0), {}), r'^plots: series: no curves'),
        (
            lambda: errors_figure(np.arange(3.0), {'a': (np.zeros(3), np.zeros(4))}),
            r"^plots: series\['a'\]\.ez_um: expected 3 rows",
        ),
        (lambda: errors_figure(None, {'a': (np.zeros(3), np.zeros(3))}), r"^plots: series\['a'\]: gives no times"),
        (
            lambda: errors_figure(None, {'a': (np.arange(3.0), np.zeros(3), np.zeros(3))}, x_axis='arc'),
            r"^plots: series\['a'\]: gives no path position s_mm",
        ),
        (
            lambda: errors_figure(None, {'a': (np.arange(3.0), np.zeros(3), np.zeros(3))}, x_axis='x'),
            r'^plots: x_axis: ',
        ),
        (
            lambda: errors_figure(None, {'a': Curve(np.arange(3.0), np.zeros(3), np.zeros(3), tp_s=-1.0)}),
            r"^plots: series\['a'\]\.tp_s: must be a finite time > 0",
        ),
    ],
)
def test_bad_input_is_one_line(call, match):
    with pytest.raises(PlotError, match=match):
        call()
