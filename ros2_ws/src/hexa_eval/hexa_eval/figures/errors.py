"""Deviation ‖δ‖ and the surface profile of ε_z along a run, one curve per case.

Two rows: the deviation from the nominal curve (top) and the surface profile ε_z − min ε_z
(bottom), whose peak is the surface finish max − min of ε_z on which the paper's verdict is
taken (§6.2): the tolerance is drawn there, so a curve under the line is a case within it.
A tube tolerance (‖δ‖ ≤ tube, what `hexa sim` also reports) can be drawn on the top row.

Dense curves (set-point interpolation repeats every T_p: thousands of ticks, hundreds of
saw-teeth) are drawn as their envelope, min and max per T_p window, over the raw ticks drawn
faint; a right-hand column zooms on a few T_p windows in the middle of the run, where the raw
shape reads. The x axis is time or the path position s (arc length of the theoretical points,
mm), on which runs at different feedrates line up.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch
from matplotlib.ticker import MaxNLocator, NullLocator

import hexa_eval.figures.palette as palette
from hexa_eval.figures.common import DPI, array, fail, save
from hexa_eval.figures.scale import choose_unit, format_axis, length_text, number_text, peak_um

X_AXES = ('time', 'arc')
X_LABELS = {'time': 'time t (s)', 'arc': 'path position s (mm)'}
#: Envelopes when a curve has at least this many windows of at least MIN_WINDOW_SAMPLES ticks.
MIN_WINDOWS = 20
MIN_WINDOW_SAMPLES = 3
#: Without a T_p, windows of this many ticks.
DEFAULT_WINDOWS = 200
#: The zoom column shows this many T_p windows (or ticks per window · this) mid-run.
ZOOM_WINDOWS = 4
#: A tolerance up to this multiple of the data's peak is drawn to scale; a larger one is named.
TOLERANCE_IN_VIEW = 5.0
TOLERANCE_IN_VIEW_LOG = 100.0
#: The finish tolerance dashed, the deviation tube dotted: two verdicts, two lines.
TOLERANCE_STYLE = {'ez': '--', 'dev': ':'}
HEADROOM = 1.08
#: Peaks more than LOG_RATIO apart put a row on a log axis, from LOG_FLOOR below the smallest
#: peak to LOG_HEADROOM above the top.
LOG_RATIO = 30.0
LOG_FLOOR = 30.0
LOG_HEADROOM = 2.0
#: Line styles in drawing order: a curve drawn over an equal one is dashed, so both colours show.
CURVE_STYLES = ('-', (0, (6, 3)), (0, (2, 2)), (0, (8, 2, 2, 2)))
#: At most this many ticks a main axis: tick labels are most of a figure's drawing time.
X_TICKS, Y_TICKS = 8, 5
FALLBACK_COLOURS = ('#1f77b4', '#ff7f0e', '#d62728', '#2ca02c', '#9467bd', '#8c564b', '#e377c2', '#17becf')


@dataclass(frozen=True)
class Curve:
    """One run's curve. Microns, seconds, mm. colour: (kind, value) for hexa_eval.figures.palette
    (('feed', 30), ('tp', 10), ('controller', 'paper')) or a matplotlib colour; tp_s sets the
    envelope's window; s_mm (path position) is needed for x_axis='arc'."""

    t_s: Any
    dev_um: Any
    ez_um: Any
    s_mm: Any = None
    tp_s: float | None = None
    colour: Any = None


def _curves(t_s: Any, series: Mapping[str, Any]) -> dict[str, Curve]:
    if not series:
        raise fail('series', 'no curves to plot')
    out = {}
    for label, data in series.items():
        where = f'series[{label!r}]'
        t_field = f'{where}.t_s'
        if isinstance(data, Curve):
            c = data
        elif len(data) == 3:
            c = Curve(*data)
        elif len(data) == 2:
            if t_s is None:
                raise fail(where, 'gives no times and t_s is None')
            c, t_field = Curve(t_s, *data), 't_s'
        else:
            raise fail(where, 'expected (dev_um, ez_um), (t_s, dev_um, ez_um) or a Curve')
        t = array(c.t_s, (), t_field)
        s = None if c.s_mm is None else array(c.s_mm, (), f'{where}.s_mm', len(t))
        if c.tp_s is not None and not (math.isfinite(c.tp_s) and c.tp_s > 0):
            raise fail(f'{where}.tp_s', f'must be a finite time > 0, got {c.tp_s!r}')
        out[str(label)] = Curve(
            t,
            array(c.dev_um, (), f'{where}.dev_um', len(t)),
            array(c.ez_um, (), f'{where}.ez_um', len(t)),
            s,
            c.tp_s,
            c.colour,
        )
    return out


def _colour(c: Curve, i: int) -> str:
    if isinstance(c.colour, tuple) and len(c.colour) == 2:
        return palette.colour(*c.colour)
    if c.colour is not None:
        return c.colour
    return FALLBACK_COLOURS[i % len(FALLBACK_COLOURS)]


def window_samples(t_s: np.ndarray, tp_s: float | None) -> int:
    """Ticks per envelope window: one T_p at the median tick, or n / DEFAULT_WINDOWS."""
    if tp_s is not None and len(t_s) > 1:
        dt = float(np.median(np.diff(t_s)))
        if dt > 0:
            return max(1, int(round(tp_s / dt)))
    return max(1, math.ceil(len(t_s) / DEFAULT_WINDOWS))


def envelope(x: np.ndarray, y: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Min and max of y over consecutive windows of k samples, as steps: (edges, lo, hi) with
    edges the x of each window's first sample and of the last sample (len(lo) + 1 values);
    NaNs are skipped (a window of NaNs is NaN)."""
    starts = np.arange(0, len(y), k)
    yy = np.where(np.isfinite(y), y, np.nan)
    with np.errstate(invalid='ignore'):
        lo = np.fmin.reduceat(yy, starts)
        hi = np.fmax.reduceat(yy, starts)
    edges = np.append(x[starts], x[-1])
    return edges, lo, hi


def _profile(ez: np.ndarray) -> np.ndarray:
    finite = ez[np.isfinite(ez)]
    return ez - (finite.min() if finite.size else 0.0)


def in_view(tol_um: float, peak: float, log: bool = False) -> bool:
    """Whether a tolerance is drawn to scale next to data of this peak (else it is named)."""
    return tol_um <= (TOLERANCE_IN_VIEW_LOG if log else TOLERANCE_IN_VIEW) * peak or tol_um == peak == 0.0


def _tolerance(ax, tol_um: float | None, peak: float, unit, what: str, shown: bool, ls: str) -> None:
    """Draw the tolerance on ax: a line to scale, or a note saying how far above the data it is."""
    if tol_um is None:
        return
    if shown:
        ax.axhline(
            tol_um * unit.per_um,
            color=palette.TOLERANCE,
            ls=ls,
            lw=1.0,
            gid='tolerance',
            zorder=5,
            label=f'tolerance {length_text(tol_um, 3)} ({what})',
        )
        return
    ax.text(
        0.99,
        0.97,
        f'tolerance {length_text(tol_um, 3)} ({what}) ↑ far above: {number_text(tol_um / peak)} × the largest value'
        if peak > 0
        else f'tolerance {length_text(tol_um, 3)} ({what}) ↑ above: every value is 0',
        transform=ax.transAxes,
        ha='right',
        va='top',
        fontsize='small',
        gid='tolerance',
        bbox={'boxstyle': 'round', 'fc': 'white', 'ec': palette.TOLERANCE, 'lw': 0.6},
        zorder=10,
    )


def errors_figure(
    t_s: Any,
    series: Mapping[str, Any],
    *,
    title: str | None = None,
    tolerance_um: float | None = None,
    tube_um: float | None = None,
    x_axis: str = 'time',
    zoom: bool = True,
) -> Figure:
    """‖δ‖ (top) and the surface profile ε_z − min ε_z (bottom) against time or path position.

    series: label → Curve, (t_s, dev_um, ez_um), or (dev_um, ez_um) sampled at t_s.
    tolerance_um: the surface-finish tolerance, drawn on the profile row (the verdict).
    tube_um: the deviation tube, drawn on the ‖δ‖ row. x_axis: 'time' or 'arc' (needs s_mm).
    """
    if x_axis not in X_AXES:
        raise fail('x_axis', f'must be one of {", ".join(X_AXES)}, got {x_axis!r}')
    curves = _curves(t_s, series)
    if x_axis == 'arc':
        for label, c in curves.items():
            if c.s_mm is None:
                raise fail(f'series[{label!r}]', "gives no path position s_mm, which x_axis 'arc' needs")
    xs = {lb: (c.s_mm if x_axis == 'arc' else c.t_s) for lb, c in curves.items()}
    rows = {
        'dev': {lb: c.dev_um for lb, c in curves.items()},
        'ez': {lb: _profile(c.ez_um) for lb, c in curves.items()},
    }
    finish = {lb: peak_um(y) for lb, y in rows['ez'].items()}
    colours = {lb: _colour(c, i) for i, (lb, c) in enumerate(curves.items())}
    windows = {lb: window_samples(c.t_s, c.tp_s) for lb, c in curves.items()}
    dense = {
        lb: windows[lb] >= MIN_WINDOW_SAMPLES and len(c.t_s) >= MIN_WINDOWS * windows[lb] for lb, c in curves.items()
    }
    show_zoom = zoom and any(dense.values())

    # A fixed layout: the constrained one costs more than the drawing (hexa paper draws ~20).
    fig = Figure(figsize=(10.5, 6.6) if show_zoom else (9.0, 6.6))
    grid = {'left': 0.085, 'right': 0.975, 'top': 0.91, 'bottom': 0.17, 'hspace': 0.1}
    if show_zoom:
        grid.update(wspace=0.04, width_ratios=(3.2, 1.0))
        axes = fig.subplots(2, 2, sharex='col', sharey='row', gridspec_kw=grid)
        main, zooms = axes[:, 0], axes[:, 1]
    else:
        grid.update(left=0.1)
        main, zooms = fig.subplots(2, 1, sharex=True, gridspec_kw=grid), (None, None)

    # The zoom: ZOOM_WINDOWS windows of the densest curve, centred where every curve has data.
    span = None
    if show_zoom:
        lb = max((lb for lb in curves if dense[lb]), key=lambda lb: len(curves[lb].t_s) / windows[lb])
        lo_x = max(float(np.nanmin(x)) for x in xs.values())
        hi_x = min(float(np.nanmax(x)) for x in xs.values())
        x_ref = xs[lb]
        k = windows[lb]
        mid = int(np.searchsorted(x_ref, 0.5 * (lo_x + hi_x)))
        a = max(0, min(mid - ZOOM_WINDOWS * k // 2, len(x_ref) - 1))
        b = min(len(x_ref) - 1, a + ZOOM_WINDOWS * k)
        span = (float(x_ref[a]), float(x_ref[b]))

    # Larger curves first: a small one drawn last stays visible on top of a large one.
    order = sorted(curves, key=lambda lb: -peak_um(rows['dev'][lb], rows['ez'][lb]))
    tolerances = {'dev': (tube_um, 'tube on ‖δ‖'), 'ez': (tolerance_um, 'surface finish')}
    ylabels = {'dev': 'deviation ‖δ‖', 'ez': 'surface profile ε_z − min ε_z'}
    for row, (ax, zax) in zip(('dev', 'ez'), zip(main, zooms)):
        values = rows[row]
        peaks = [p for p in (peak_um(y) for y in values.values()) if p > 0]
        peak = max(peaks, default=0.0)
        # Curves orders of magnitude apart: a log axis, else the small ones lie flat on zero.
        log = len(peaks) > 1 and peak > LOG_RATIO * min(peaks)
        tol, what = tolerances[row]
        shown_tol = tol is not None and in_view(tol, peak, log)
        top_um = max(peak, tol) if shown_tol else peak
        unit = choose_unit(top_um)
        f = unit.per_um
        if log:
            ax.set_yscale('log', nonpositive='mask')
            ax.yaxis.set_minor_locator(NullLocator())  # decades read; minor ticks cost a draw each
            bottom = min(peaks) * f / LOG_FLOOR
            ax.set_ylim(bottom, top_um * f * LOG_HEADROOM)
        else:
            ax.set_ylim(0.0, top_um * f * HEADROOM if top_um > 0 else 1.0)
        for z, lb in enumerate(order):
            x, y, col, ls = xs[lb], values[lb] * f, colours[lb], CURVE_STYLES[z % len(CURVE_STYLES)]
            if not np.isfinite(y).any():
                continue
            if dense[lb]:
                edges, lo, hi = envelope(x, y, windows[lb])
                if log:  # the lower envelope (often 0) has no place on a log axis: fill from the floor
                    lo = np.maximum(lo, bottom)
                ax.plot(x, y, color=col, lw=0.4, alpha=0.3, zorder=2 + z)
                ax.fill_between(
                    edges,
                    np.append(lo, lo[-1]),
                    np.append(hi, hi[-1]),
                    step='post',
                    color=col,
                    alpha=0.18,
                    lw=0,
                    zorder=2 + z,
                )
                ax.plot(edges, np.append(hi, hi[-1]), drawstyle='steps-post', color=col, lw=1.0, ls=ls, zorder=2.5 + z)
                if not log:
                    ax.plot(
                        edges, np.append(lo, lo[-1]), drawstyle='steps-post', color=col, lw=0.7, ls=ls, zorder=2.5 + z
                    )
            else:
                ax.plot(x, y, color=col, lw=1.0, ls=ls, zorder=2 + z)
            if zax is not None:
                m = (x >= span[0]) & (x <= span[1])
                zax.plot(x[m], y[m], color=col, lw=1.0, ls=ls, marker='.', ms=2.0, zorder=2 + z)
        ls = TOLERANCE_STYLE[row]
        _tolerance(ax, tol, peak, unit, what, shown_tol, ls)
        if zax is not None and shown_tol:
            zax.axhline(tol * f, color=palette.TOLERANCE, ls=ls, lw=1.0, gid='tolerance')
        ax.set_ylabel(f'{ylabels[row]} ({unit.name}{", log" if log else ""})')
        if not log:
            ax.yaxis.set_major_locator(MaxNLocator(Y_TICKS))
            format_axis(ax.yaxis, top_um * f)
        ax.grid(True, lw=0.3)
        if zax is not None:
            ax.axvspan(*span, color=palette.ZOOM_SPAN, alpha=0.5, lw=0, zorder=1)
            zax.set_xlim(*span)
            zax.xaxis.set_major_locator(MaxNLocator(3))
            zax.grid(True, lw=0.3)
            zax.tick_params(labelleft=False)
    main[1].set_xlabel(X_LABELS[x_axis])
    main[1].xaxis.set_major_locator(MaxNLocator(X_TICKS))
    lo_x = min(float(np.nanmin(x)) for x in xs.values())
    hi_x = max(float(np.nanmax(x)) for x in xs.values())
    main[0].set_xlim(lo_x, hi_x if hi_x > lo_x else lo_x + 1.0)
    if zooms[0] is not None:
        zooms[0].set_title(f'zoom: {ZOOM_WINDOWS} windows mid-run', fontsize='small')
        zooms[1].set_xlabel(X_LABELS[x_axis])

    styles = {lb: CURVE_STYLES[z % len(CURVE_STYLES)] for z, lb in enumerate(order)}
    handles = [
        Line2D([], [], color=colours[lb], lw=1.5, ls=styles[lb], label=f'{lb}: finish {length_text(finish[lb])}')
        for lb in curves
    ]
    for ax in main:
        handles += [h for h in ax.get_lines() if h.get_gid() == 'tolerance']
    if any(dense.values()):
        handles.append(Patch(color='0.6', alpha=0.4, label='band: min–max per T_p window; faint: every tick'))
    fig.legend(
        handles=handles,
        loc='lower center',
        bbox_to_anchor=(0.5, 0.005),
        ncols=min(3, len(handles)),
        fontsize='small',
        frameon=False,
    )
    if title:
        fig.suptitle(title, y=0.985)
    fig.rows = {'dev': main[0], 'ez': main[1]}  # what is where, for callers and tests
    fig.zooms = {'dev': zooms[0], 'ez': zooms[1]}
    return fig


def plot_errors_vs_time(
    t_s: Any,
    series: Mapping[str, Any],
    path: str | Path,
    *,
    title: str | None = None,
    tolerance_um: float | None = None,
    tube_um: float | None = None,
    x_axis: str = 'time',
    dpi: int = DPI,
) -> Path:
    """Write errors_figure as PNG; returns the path written."""
    fig = errors_figure(t_s, series, title=title, tolerance_um=tolerance_um, tube_um=tube_um, x_axis=x_axis)
    return save(fig, path, dpi)
