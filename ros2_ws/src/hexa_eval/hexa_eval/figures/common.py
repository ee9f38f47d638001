"""What every figure module shares: input checks, one-line errors, the PNG writer."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from hexa_eval.exceptions import PlotError

DPI = 120
#: zlib level of the PNGs: 3 writes in about half the time of the default 6, ~10 % larger files.
PNG_COMPRESS_LEVEL = 3


def fail(field: str, what: str) -> PlotError:
    return PlotError(f'plots: {field}: {what}')


def array(value: Any, shape_tail: tuple[int, ...], field: str, n: int | None = None) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.ndim != 1 + len(shape_tail) or arr.shape[1:] != shape_tail:
        want = '(n' + ''.join(f', {k}' for k in shape_tail) + (',)' if not shape_tail else ')')
        raise fail(field, f'expected shape {want}, got {arr.shape}')
    if n is not None and len(arr) != n:
        raise fail(field, f'expected {n} rows, got {len(arr)}')
    if len(arr) == 0:
        raise fail(field, 'is empty')
    return arr


def arc_length_mm(points_mm: Any) -> np.ndarray:
    """Cumulative length (mm) of a polyline (n,3), 0 at its first point."""
    p = np.asarray(points_mm, dtype=float)
    steps = np.linalg.norm(np.diff(p, axis=0), axis=1)
    return np.concatenate([[0.0], np.cumsum(steps)])


def save(fig: Figure, path: str | Path, dpi: int) -> Path:
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    FigureCanvasAgg(fig)
    fig.savefig(out, dpi=dpi, format='png', pil_kwargs={'compress_level': PNG_COMPRESS_LEVEL})
    return out
