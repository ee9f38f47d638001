"""Every per-tick metric of one run against time: ε and its split, ε_z, ‖δ‖, ‖δN_c‖, ζ_i."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from hexa_eval.figures.common import DPI, save
from hexa_eval.figures.scale import choose_unit, format_axis, peak_um
from hexa_eval.metrics import TickErrors


def _length_panel(ax, t, curves: list[tuple[np.ndarray, str]], what: str, lw: float = 0.8) -> None:
    """Curves in µm on ax, in the unit their largest magnitude calls for."""
    curves = [(y, label) for y, label in curves if np.isfinite(y).any()]
    peak = peak_um(*(y for y, _ in curves))
    unit = choose_unit(peak)
    for y, label in curves:
        ax.plot(t, y * unit.per_um, lw=lw, label=label)
    ax.set_ylabel(f'{what} ({unit.name})')
    format_axis(ax.yaxis, peak * unit.per_um)


def tick_errors_figure(errors: TickErrors, *, title: str | None = None) -> Figure:
    """Five rows sharing the time axis; every length row in its own unit (nm, µm or mm)."""
    t = errors.t_s
    fig = Figure(figsize=(9.0, 11.0), layout='constrained')
    axes = fig.subplots(5, 1, sharex=True)
    _length_panel(
        axes[0],
        t,
        [(errors.eps_um, '‖ε‖'), (errors.eps_tang_um, 'ε tangential'), (errors.eps_trans_um, 'ε transverse')],
        'error',
    )
    _length_panel(axes[1], t, [(errors.ez_um, 'ε_z')], 'ε_z')
    dev = [(errors.dev_um, f'‖δ‖ ({errors.dev_source})')]
    if errors.dev_source != 'polyline':
        dev.append((errors.dev_poly_um, '‖δ‖ polyline'))
    _length_panel(axes[2], t, dev, 'deviation')
    axes[3].plot(t, errors.dNc_norm, lw=0.8, label='‖δN_c‖')
    axes[3].set_ylabel('‖δN_c‖ (–)')
    format_axis(axes[3].yaxis, peak_um(errors.dNc_norm))
    _length_panel(
        axes[4], t, [(errors.zeta_um[:, i], f'ζ_{i + 1}') for i in range(errors.zeta_um.shape[1])], 'ζ_i', 0.6
    )
    axes[4].set_xlabel('time t (s)')
    for ax in axes:
        ax.grid(True, lw=0.3)
        if ax.get_lines():
            ax.legend(loc='upper right', fontsize='x-small', ncols=3)
    if title:
        fig.suptitle(title)
    return fig


def plot_tick_errors(errors: TickErrors, path: str | Path, *, title: str | None = None, dpi: int = DPI) -> Path:
    """Write tick_errors_figure as PNG; returns the path written."""
    return save(tick_errors_figure(errors, title=title), path, dpi)
