"""Compile every numba kernel a run uses before it needs them (`make build`, the tests).

hexa_plant's kernels through hexa_plant.kernel_warm_up, the §4.6 polyline search through
hexa_eval.metrics.polyline_deviation (apart from hexa_eval.polyline_kernel, which metrics imports:
there it would close an import circle), and the limit checker's pass (hexa_plant.check_kernels)
through hexa_cam.check on the paper line, and the LinuxCNC planner's period loop
(hexa_cnc.tp_kernels, the linuxcnc controller profile).
"""

from __future__ import annotations

import numpy as np

from hexa_eval import polyline_kernel
from hexa_eval.metrics import polyline_deviation
from hexa_plant import kernel_warm_up
from hexa_plant.kernels import kernel_report


def warm_up_polyline() -> dict[str, str]:
    """Run both polyline kernels once through polyline_deviation (with and without a
    nearest-index guess) on a three-point polyline, so numba compiles them for the argument types
    a run passes and caches them; returns, per kernel, 'compiled' or 'cached'."""
    poly = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]])
    pts = poly[:2] + [0.0, 0.5, 0.0]
    polyline_deviation(pts, poly, np.zeros(2, dtype=np.int64), 1)
    polyline_deviation(pts, poly, window=1)
    return kernel_report(polyline_kernel)


def warm_up_check() -> dict[str, str]:
    """The checker's compiled pass, run once by `hexa check` of the paper line (~2.7 s cold)."""
    from hexa_cam.check import check
    from hexa_cam.task import load_task
    from hexa_plant import check_kernels
    from hexa_plant.config import load_machine

    check(load_task('paper-line'), load_machine('paper'))
    return kernel_report(check_kernels)


def warm_up() -> dict[str, str]:
    """Every kernel of a run or a check, compiled or loaded: {kernel name: 'compiled' | 'cached'}."""
    from hexa_cnc import tp_kernels

    return {**kernel_warm_up.warm_up(), **warm_up_polyline(), **warm_up_check(), **tp_kernels.warm_up()}
