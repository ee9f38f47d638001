"""The exaggerated path: drawn in the plane where the error lies, one scale, an honest factor."""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from hexa_eval.exceptions import PlotError
from hexa_eval.figures import nice_exaggeration, path_exaggerated_figure, plot_path_exaggerated
from hexa_eval.figures.path import factor_text


def line(n=400):
    x = np.linspace(500.0, 1500.0, n)
    return np.column_stack([x, np.full(n, 20.0), np.full(n, 1200.0)])


def arc(n=500):
    phi = np.linspace(math.pi / 2, math.pi, n)
    c = np.array([100.0, 100.0, 700.0])
    er = np.column_stack([np.cos(phi), np.sin(phi), np.zeros_like(phi)])
    return phi, c, er, c + 500.0 * er


def sim_line(ax):
    """The simulated (drawn) curve: the second line of the axes."""
    return ax.get_lines()[1]


def test_nice_exaggeration_and_its_text():
    assert nice_exaggeration(0.002, 1000.0) == 20000.0  # raw 25000 → 2·10^4
    assert nice_exaggeration(0.003, 1000.0) == 10000.0
    assert nice_exaggeration(0.001, 1000.0) == 50000.0  # raw 50000 exactly
    assert nice_exaggeration(0.0, 1000.0) == 1.0
    assert nice_exaggeration(100.0, 1000.0) == 1.0  # already visible: no shrinking
    assert [factor_text(f) for f in (500.0, 2000.0, 2e4, 1e6, 5e5)] == ['500', '2000', '2·10⁴', '10⁶', '5·10⁵']


def test_a_horizontal_line_with_a_vertical_error_is_a_vertical_section(tmp_path, figcheck):
    nominal = line()
    n = len(nominal)
    err_um = np.column_stack(
        [np.zeros(n), 0.01 * np.sin(np.linspace(0, 20, n)), 2.0 + 2.0 * np.sin(np.linspace(0, 60, n))]
    )
    sim = nominal + err_um / 1000.0
    fig, factor = path_exaggerated_figure(nominal, sim, err_um, title='line')
    ax = fig.axes[0]
    assert fig.view.kind == 'section' and list(fig.view.v) == [0.0, 0.0, 1.0]
    assert factor == 50000.0  # largest drawn 4 µm, 0.25 · 1000 mm / 4 µm = 62500 → 5·10^4
    assert ax.get_xlabel() == 'x (mm)' and ax.get_ylabel() == 'z (mm): nominal + 5·10⁴ × error'
    assert ax.get_title() == 'line\nvertical section x–z, transverse error exaggerated ×5·10⁴'
    assert_allclose(sim_line(ax).get_ydata(), 1200.0 + factor * err_um[:, 2] / 1000.0, atol=1e-9)
    assert ax.get_aspect() == 1.0  # one scale: the factor on screen is the factor in the label
    figcheck.assert_data_on_screen(ax, min_lines=2)
    # the right-hand axis reads the error itself, in µm
    sec = [c for c in ax.get_children() if type(c).__name__ == 'SecondaryAxis'][0]
    assert sec.get_ylabel() == 'transverse error along z (µm)'
    assert 'simulated: transverse error ×5·10⁴ (1 mm drawn = 20 nm)' in [
        t.get_text() for t in fig.legends[0].get_texts()
    ]
    figcheck.assert_png(plot_path_exaggerated(nominal, sim, err_um, tmp_path / 'line.png', dpi=50), 500)


def test_a_line_with_a_sideways_error_is_a_horizontal_section():
    nominal = line()
    n = len(nominal)
    err_um = np.column_stack([np.full(n, -30.0), 1e-3 * np.sin(np.linspace(0, 30, n)), np.zeros(n)])
    fig, factor = path_exaggerated_figure(nominal, nominal + err_um / 1000.0, err_um)
    assert fig.view.kind == 'section' and list(fig.view.v) == [0.0, 1.0, 0.0]
    assert 'section x–y' in fig.axes[0].get_title() and 'vertical' not in fig.axes[0].get_title()
    assert factor == 2e8  # 1 nm drawn at 0.25 · 1000 mm → 2.5·10^8 → 2·10^8; the 30 µm lag is not drawn
    assert_allclose(sim_line(fig.axes[0]).get_xdata(), nominal[:, 0], atol=1e-9)  # at P_th, not slid by the lag


def test_the_paper_arc_with_a_radial_error_is_its_xy_plan(tmp_path, figcheck):
    phi, c, er, nominal = arc()
    err_um = 5.0 * np.sin(30 * phi)[:, None] * er  # radial, ±5 µm
    fig, factor = path_exaggerated_figure(nominal, nominal + err_um / 1000.0, err_um, colour=('feed', 30))
    ax = fig.axes[0]
    assert fig.view.kind == 'plan' and fig.view.name == 'XY plan'
    assert factor == 5000.0  # 0.05 · 500 mm / 5 µm
    assert ax.get_xlabel() == 'x (mm)' and ax.get_ylabel() == 'y (mm)'
    r = np.linalg.norm(sim_line(ax).get_xydata() - c[:2], axis=1)
    assert_allclose(r, 500.0 + factor * 5e-3 * np.sin(30 * phi), atol=1e-8)  # ±25 mm on screen
    assert sim_line(ax).get_color() == '#1f77b4'  # F_r 30 m/min's colour
    figcheck.assert_data_on_screen(ax, min_lines=2)
    figcheck.assert_png(
        plot_path_exaggerated(nominal, nominal + err_um / 1000.0, err_um, tmp_path / 'arc.png', dpi=50), 350
    )


def test_the_arc_with_a_mostly_vertical_error_is_developed_along_the_path(figcheck):
    phi, c, er, nominal = arc()
    ez = 3.0 * np.sin(40 * phi)
    err_um = 0.6 * np.sin(30 * phi)[:, None] * er + np.column_stack([np.zeros_like(phi)] * 2 + [ez])
    fig, factor = path_exaggerated_figure(nominal, nominal + err_um / 1000.0, err_um)
    ax = fig.axes[0]
    assert fig.view.kind == 'section' and fig.view.name == 'vertical section developed along the path'
    assert ax.get_xlabel() == 'path position s (mm)'
    assert_allclose(sim_line(ax).get_xdata(), 500.0 * (phi - phi[0]), atol=1e-3)  # arc length (of the chords)
    assert_allclose(sim_line(ax).get_ydata(), 700.0 + factor * ez / 1000.0, atol=1e-9)
    share = np.sum(ez**2) / np.sum(ez**2 + (0.6 * np.sin(30 * phi)) ** 2)  # the radial part is not in this view
    assert ax.get_title().endswith(f'; the view shows {share * 100:.1f} % of it') and 0.9 < share < 0.99
    figcheck.assert_data_on_screen(ax, min_lines=2)


def test_along_path_error_is_drawn_only_with_component_full():
    phi, c, er, nominal = arc(801)
    tang = np.column_stack([-np.sin(phi), np.cos(phi), np.zeros_like(phi)])
    err_um = -30.0 * tang + 1.0 * er  # 30 µm late, 1 µm outwards
    sim = nominal + err_um / 1000.0
    fig, factor = path_exaggerated_figure(nominal, sim, err_um)
    assert factor == 20000.0  # from the 1 µm radial part only: 0.05 · 500 mm / 1 µm = 25000 → 2·10^4
    r = np.linalg.norm(sim_line(fig.axes[0]).get_xydata() - c[:2], axis=1)
    assert_allclose(r[1:-1], 500.0 + 20.0, atol=1e-3)  # the lag is not drawn: every point 20 mm out
    # (the end vertices' one-sided tangent is a chord's, 0.1° off: a little of the lag shows there)
    fig, factor = path_exaggerated_figure(nominal, sim, err_um, component='full')
    assert factor == 500.0  # 0.05 · 500 mm / 30.017 µm → 833 → 500
    assert 'transverse' not in fig.axes[0].get_title() and '×500' in fig.axes[0].get_title()


@pytest.mark.parametrize(
    'call, match',
    [
        (
            lambda: path_exaggerated_figure(np.zeros((3, 3)), np.zeros((3, 2)), np.zeros((3, 3))),
            r'^plots: sim_mm: expected shape \(n, 3\)',
        ),
        (
            lambda: path_exaggerated_figure(np.zeros((3, 3)), np.zeros((3, 3)), np.zeros((3, 3)), exaggeration=-1),
            r'^plots: exaggeration: ',
        ),
        (
            lambda: path_exaggerated_figure(np.zeros((3, 3)), np.zeros((3, 3)), np.zeros((3, 3)), component='z'),
            r'^plots: component: ',
        ),
    ],
)
def test_bad_input_is_one_line(call, match):
    with pytest.raises(PlotError, match=match):
        call()
