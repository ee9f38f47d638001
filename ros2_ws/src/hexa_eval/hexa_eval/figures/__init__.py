"""Figures of runs and studies, after the paper's Figs. 21-45, written as PNG with the Agg canvas.

Figures are built on matplotlib.figure.Figure with an explicit FigureCanvasAgg: no pyplot, no
global state, no display needed. Each plot_* function has a *_figure twin returning the
Figure, so what is drawn can be inspected before it is written. One module per concept:

- palette: one colour per feedrate, T_p and controller, the same in every figure;
- scale: the length unit of an axis (nm, µm, mm) from its data, tick labels without offsets;
- errors: ‖δ‖ and the ε_z surface profile against time or path position, the tolerance where
  the verdict is taken, envelopes and a zoom for dense oscillations;
- path: the path with its error exaggerated, in the plane where the error lies;
- ticks: every per-tick metric of one run.
"""

from hexa_eval.figures.common import DPI, arc_length_mm
from hexa_eval.figures.errors import X_AXES, Curve, errors_figure, plot_errors_vs_time
from hexa_eval.figures.path import nice_exaggeration, path_exaggerated_figure, plot_path_exaggerated
from hexa_eval.figures.ticks import plot_tick_errors, tick_errors_figure

__all__ = [
    'DPI',
    'X_AXES',
    'Curve',
    'arc_length_mm',
    'errors_figure',
    'nice_exaggeration',
    'path_exaggerated_figure',
    'plot_errors_vs_time',
    'plot_path_exaggerated',
    'plot_tick_errors',
    'tick_errors_figure',
]
