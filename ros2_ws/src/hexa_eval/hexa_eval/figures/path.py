"""The path with its error exaggerated (after the paper's Fig. 21), in the plane where the error lies.

The view is chosen from the data, not fixed to XY:

- a straight path is cut by the plane through it and the principal direction of its error (the
  first right singular vector of the drawn error vectors, normal to the line): a horizontal
  line whose error is vertical gives a vertical section x–z;
- a curved path is drawn in its own plane (the first two principal directions of the nominal
  points) when most of the error lies in that plane, or developed along the path (arc length
  against the plane's normal) when most of it is out of the plane.

A direction within SNAP_DEG of a machine axis is that axis (labels x, y, z). The error is
multiplied by a 1-2-5 factor; both axes keep one scale (equal aspect), so the factor in the
label is the factor on screen, and a section's right-hand axis reads the error in its own unit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

import hexa_eval.figures.palette as palette
from hexa_eval.figures.common import DPI, arc_length_mm, array, fail, save
from hexa_eval.figures.scale import choose_unit, format_axis, length_text
from hexa_eval.metrics import UM_PER_MM

#: The drawn error's largest value is this fraction of the path's extent (plan / section).
PLAN_FRACTION = 0.05
SECTION_FRACTION = 0.25
EXAGGERATION_FRACTION = PLAN_FRACTION
NICE_MANTISSAS = (1.0, 2.0, 5.0)
EXAGGERATED_COMPONENTS = ('transverse', 'full')
#: A section spans the drawn error and SECTION_PAD of its range each side (at least SECTION_MIN × the extent).
SECTION_PAD = 0.15
SECTION_MIN = 1e-3
#: Nominal neighbours closer than this give no tangent direction.
TANGENT_MIN_MM = 1e-12
#: A path whose second principal extent is below this fraction of its first is straight.
STRAIGHT_RATIO = 1e-3
#: A view direction this close to a machine axis is that axis.
SNAP_DEG = 1.0
AXES = 'xyz'
SUPERSCRIPT = str.maketrans('-0123456789', '⁻⁰¹²³⁴⁵⁶⁷⁸⁹')


def nice_exaggeration(max_error_mm: float, extent_mm: float, fraction: float = EXAGGERATION_FRACTION) -> float:
    """Largest 1-2-5 × 10^j factor ≥ 1 making max_error·factor ≤ fraction·extent (1 if no error)."""
    if max_error_mm <= 0.0 or extent_mm <= 0.0:
        return 1.0
    raw = fraction * extent_mm / max_error_mm
    if raw <= 1.0:
        return 1.0
    decade = 10.0 ** math.floor(math.log10(raw))
    best = max(m * decade for m in NICE_MANTISSAS if m * decade <= raw * (1 + 1e-12))
    return float(best)


def factor_text(factor: float) -> str:
    """'500', '2·10⁴', '10⁶': a 1-2-5 factor as read, never '1e+06'."""
    if factor < 1e4:
        return f'{factor:g}'
    exp = math.floor(math.log10(factor) + 1e-12)
    mant = factor / 10.0**exp
    power = f'10{str(exp).translate(SUPERSCRIPT)}'
    return power if abs(mant - 1.0) < 1e-9 else f'{mant:g}·{power}'


@dataclass(frozen=True)
class View:
    """A 2-D view of 3-D points: kind 'plan' (axes u, v in the plane) or 'section' (a along the
    path, b = p·v), the share of the drawn error's energy the view shows, and axis names."""

    kind: str
    u: np.ndarray
    v: np.ndarray
    share: float
    a_label: str
    b_label: str
    name: str


def _snap(d: np.ndarray) -> np.ndarray:
    """D as a machine axis when within SNAP_DEG of one, oriented so its largest component is > 0."""
    d = d / np.linalg.norm(d)
    i = int(np.argmax(np.abs(d)))
    d = d if d[i] > 0 else -d
    if d[i] >= math.cos(math.radians(SNAP_DEG)):
        e = np.zeros(3)
        e[i] = 1.0
        return e
    return d


def _axis_name(d: np.ndarray) -> str | None:
    hits = np.flatnonzero(np.abs(d) == 1.0)
    return AXES[hits[0]] if hits.size == 1 else None


def _dir_label(d: np.ndarray) -> str:
    name = _axis_name(d)
    return name if name else 'along (' + ', '.join(f'{c:.2f}' for c in d) + ')'


def _tangents(nominal: np.ndarray, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Index of the nominal vertex nearest each point, and the unit 3-D tangent there (0 where
    the nominal curve has no direction: repeated points)."""
    from scipy.spatial import cKDTree

    if len(nominal) < 2:
        return np.zeros(len(points), dtype=np.intp), np.zeros((len(points), 3))
    _, j = cKDTree(nominal).query(points)
    d = nominal[np.minimum(j + 1, len(nominal) - 1)] - nominal[np.maximum(j - 1, 0)]
    norm = np.linalg.norm(d, axis=1)
    return j, np.divide(d, norm[:, None], out=np.zeros_like(d), where=norm[:, None] > TANGENT_MIN_MM)


def _principal(vectors: np.ndarray) -> np.ndarray:
    """Unit direction of largest second moment of the vectors (about 0)."""
    return np.linalg.svd(vectors, full_matrices=False)[2][0]


def _energy(x: np.ndarray) -> float:
    return float(np.sum(x * x))


def choose_view(nominal: np.ndarray, drawn_mm: np.ndarray) -> View:
    """The view in which the drawn error (n,3) lies, for a path through the nominal points."""
    centred = nominal - nominal.mean(axis=0)
    _, sv, vt = np.linalg.svd(centred, full_matrices=False)
    total = _energy(drawn_mm)
    if sv[0] == 0.0 or sv[1] <= STRAIGHT_RATIO * sv[0]:
        u = _snap(vt[0]) if sv[0] > 0 else np.array([1.0, 0.0, 0.0])
        normal = drawn_mm - np.outer(drawn_mm @ u, u)
        if _energy(normal) > 0.0:
            v = _principal(normal)
        else:  # no error to orient by: the vertical section (or x for a vertical line)
            v = np.array([0.0, 0.0, 1.0]) if abs(u[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
        v = v - (v @ u) * u
        v = _snap(v)
        share = _energy(drawn_mm @ v) / total if total > 0 else 1.0
        name = 'vertical section' if _axis_name(v) == 'z' else 'section'
        return View(
            'section',
            u,
            v,
            share,
            f'{_dir_label(u)} (mm)',
            f'{_dir_label(v)} (mm)',
            f'{name} {_dir_label(u)}–{_dir_label(v)}',
        )
    n = _snap(vt[2])
    out = _energy(drawn_mm @ n)
    share_in = 1.0 - out / total if total > 0 else 1.0
    if share_in >= 0.5:
        if _axis_name(n):
            u, v = (np.eye(3)[i] for i in range(3) if i != AXES.index(_axis_name(n)))
        else:
            u = _snap(vt[0])
            v = np.cross(n, u)
        name = f'{_dir_label(u).upper()}{_dir_label(v).upper()} plan' if _axis_name(u) and _axis_name(v) else 'plan'
        return View('plan', u, v, share_in, f'{_dir_label(u)} (mm)', f'{_dir_label(v)} (mm)', name)
    vname = 'vertical section' if _axis_name(n) == 'z' else 'section'
    return View(
        'section',
        np.zeros(3),
        n,
        1.0 - share_in,
        'path position s (mm)',
        f'{_dir_label(n)} (mm)',
        f'{vname} developed along the path',
    )


def path_exaggerated_figure(
    nominal_mm: Any,
    sim_mm: Any,
    error_vec_um: Any,
    *,
    exaggeration: float | None = None,
    title: str | None = None,
    component: str = 'transverse',
    colour: Any = None,
) -> tuple[Figure, float]:
    """The path with its error multiplied by a factor, in the view choose_view picks.

    Drawn: the nominal curve (m,3) and the simulated points (n,3) moved to P_th + factor·e,
    P_th = sim − ε: with component 'transverse' (default) e is the part of ε across the nominal
    curve (an along-path lag, magnified, would slide points along the path and hide the shape),
    with 'full' all of ε. The factor (default: the nice number making the largest drawn error
    PLAN_FRACTION, or SECTION_FRACTION, of the path's extent) multiplies both view axes' error
    alike. colour: the simulated curve's, as for hexa_eval.figures.palette.colour (kind, value).
    Returns (figure, factor).
    """
    nominal = array(nominal_mm, (3,), 'nominal_mm')
    sim = array(sim_mm, (3,), 'sim_mm')
    err_mm = array(error_vec_um, (3,), 'error_vec_um', len(sim)) / UM_PER_MM
    if component not in EXAGGERATED_COMPONENTS:
        raise fail('component', f'must be one of {", ".join(EXAGGERATED_COMPONENTS)}, got {component!r}')
    if exaggeration is not None:
        factor = float(exaggeration)
        if not math.isfinite(factor) or factor <= 0.0:
            raise fail('exaggeration', f'must be a finite factor > 0, got {exaggeration!r}')
    p_th = sim - err_mm
    j, tan = _tangents(nominal, p_th)
    drawn = err_mm.copy()
    if component == 'transverse':
        drawn -= np.einsum('ij,ij->i', drawn, tan)[:, None] * tan
    view = choose_view(nominal, drawn)

    if view.kind == 'plan':
        basis = np.stack([view.u, view.v], axis=1)
        nom2, base2, err2 = nominal @ basis, p_th @ basis, drawn @ basis
        extent = float(np.max(np.ptp(np.vstack([nom2, sim @ basis]), axis=0)))
        biggest = float(np.max(np.linalg.norm(err2, axis=1)))
        fraction = PLAN_FRACTION
    else:
        if view.u.any():  # straight: the coordinate along the line
            a_nom, a_pts = nominal @ view.u, p_th @ view.u
        else:  # developed: arc length of the nominal, plus the along-tangent offset
            s_nom = arc_length_mm(nominal)
            a_nom = s_nom
            a_pts = s_nom[j] + np.einsum('ij,ij->i', p_th - nominal[j], tan)
        nom2 = np.column_stack([a_nom, nominal @ view.v])
        base2 = np.column_stack([a_pts, p_th @ view.v])
        err2 = np.column_stack([np.zeros(len(drawn)), drawn @ view.v])
        extent = float(np.ptp(a_nom))
        biggest = float(np.max(np.abs(err2[:, 1])))
        fraction = SECTION_FRACTION
    if exaggeration is None:
        factor = nice_exaggeration(biggest, extent, fraction)
    shown = base2 + factor * err2
    if view.kind == 'section':  # from the nominal to the drawn error's extremes, with a margin
        b0 = float(np.median(nom2[:, 1]))
        e_lo, e_hi = min(0.0, float(np.min(err2[:, 1]))) * factor, max(0.0, float(np.max(err2[:, 1]))) * factor
        pad = max(SECTION_PAD * (e_hi - e_lo), SECTION_MIN * extent)
        b_lo, b_hi = b0 + e_lo - pad, b0 + e_hi + pad

    what = 'transverse error' if component == 'transverse' else 'error'
    ftext = factor_text(factor)
    col = palette.colour(*colour) if isinstance(colour, tuple) else (colour or '#d62728')
    if view.kind == 'plan':
        size = (7.0, 7.5)
    else:  # as tall as the section's equal-aspect box needs, plus the labels
        ratio = (b_hi - b_lo) / (1.04 * extent)
        size = (10.0, float(np.clip(1.9 + 8.4 * ratio, 3.5, 8.0)))
    fig = Figure(figsize=size, layout='constrained')
    ax = fig.subplots()
    ax.plot(nom2[:, 0], nom2[:, 1], color=palette.NOMINAL, lw=1.0, label='nominal')
    ax.plot(
        shown[:, 0],
        shown[:, 1],
        color=col,
        lw=0.8,
        label=f'simulated: {what} ×{ftext} (1 mm drawn = {length_text(UM_PER_MM / factor)})',
    )
    ax.set_xlabel(view.a_label)
    ax.set_ylabel(
        view.b_label.replace(' (mm)', f' (mm): nominal + {ftext} × error') if view.kind == 'section' else view.b_label
    )
    # One scale on both axes: the factor in the label is the one on screen. A section sets its
    # limits and lets the box follow; a plan lets the limits follow the square box.
    ax.set_aspect('equal', adjustable='box' if view.kind == 'section' else 'datalim')
    ax.grid(True, lw=0.3)
    if view.kind == 'section':
        peak_um = biggest * UM_PER_MM
        unit = choose_unit(peak_um)
        k = unit.per_um * UM_PER_MM / factor  # drawn mm → error in unit
        sec = ax.secondary_yaxis('right', functions=(lambda b: (b - b0) * k, lambda e: b0 + e / k))
        sec.set_ylabel(f'{what} along {_dir_label(view.v)} ({unit.name})')
        format_axis(sec.yaxis, peak_um * unit.per_um)
        ax.set_ylim(b_lo, b_hi)
        lo, hi = float(np.min(nom2[:, 0])), float(np.max(nom2[:, 0]))
        ax.set_xlim(lo - 0.02 * extent, hi + 0.02 * extent)
    fig.legend(loc='outside lower center', ncols=2, fontsize='small', frameon=False)
    shown_share = f'; the view shows {view.share * 100:.1f} % of it' if view.share < 0.995 else ''
    ax.set_title(
        f'{title + chr(10) if title else ""}{view.name}, {what} exaggerated ×{ftext}{shown_share}', fontsize='medium'
    )
    fig.view = view  # what was chosen, for callers and tests
    return fig, factor


def plot_path_exaggerated(
    nominal_mm: Any,
    sim_mm: Any,
    error_vec_um: Any,
    path: str | Path,
    *,
    exaggeration: float | None = None,
    title: str | None = None,
    component: str = 'transverse',
    colour: Any = None,
    dpi: int = DPI,
) -> Path:
    """Write path_exaggerated_figure as PNG; returns the path written."""
    fig, _ = path_exaggerated_figure(
        nominal_mm, sim_mm, error_vec_um, exaggeration=exaggeration, title=title, component=component, colour=colour
    )
    return save(fig, path, dpi)
