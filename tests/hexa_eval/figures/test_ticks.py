"""Every per-tick metric of a run: one row each, lengths in the unit of their data."""

import numpy as np

from hexa_eval.figures import plot_tick_errors, tick_errors_figure
from hexa_eval.metrics import tick_errors


def run(scale_mm):
    n = 100
    t = np.arange(n) * 1e-3
    p_th = np.column_stack([500.0 + 500.0 * t, np.full(n, 20.0), np.full(n, 1200.0)])
    rng = np.random.default_rng(0)
    p_sim = p_th + rng.uniform(-scale_mm, scale_mm, (n, 3))
    ax = np.tile([0.0, 0.0, 1.0], (n, 1))
    legs = np.full((n, 6), 1000.0)
    return tick_errors(
        t,
        p_sim,
        ax,
        p_th,
        np.tile([500.0, 0, 0], (n, 1)),
        ax,
        legs + rng.normal(0, scale_mm, (n, 6)),
        legs,
        deviation_mm=np.abs(p_sim[:, 2] - 1200.0),
        polyline=p_th,
    )


def test_tick_errors_overview(tmp_path, figcheck):
    e = run(3e-3)
    fig = tick_errors_figure(e, title='one run')
    assert [len(a.get_lines()) for a in fig.axes] == [3, 1, 2, 1, 6]
    assert [a.get_ylabel() for a in fig.axes] == ['error (µm)', 'ε_z (µm)', 'deviation (µm)', '‖δN_c‖ (–)', 'ζ_i (µm)']
    for a in fig.axes:
        assert all(figcheck.share(a, ln.get_xydata()) > 0.95 for ln in a.get_lines())
    figcheck.assert_png(plot_tick_errors(e, tmp_path / 'ticks.png', dpi=50), 450, 550)


def test_tick_errors_in_nanometres():
    fig = tick_errors_figure(run(3e-7))  # 0.3 nm
    assert fig.axes[1].get_ylabel() == 'ε_z (nm)'
    assert np.max(np.abs(fig.axes[1].get_lines()[0].get_ydata())) > 0.1  # in nm, not 1e-4 µm
