"""Length units chosen from the data (nm, µm, mm) and tick labels without offsets.

Errors are computed in µm. An axis shows them in the unit that puts its largest magnitude
between 1 and 1000 (nm below 1 µm, mm from 1000 µm), and its tick labels are plain numbers in
that unit: never an offset ("+1.2e1") and never a multiplier ("1e-4") away from the ticks.
Values far below a nanometre (floating-point noise of a kinematic chain) keep nm and print each
tick in scientific notation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from matplotlib.ticker import FuncFormatter, ScalarFormatter


@dataclass(frozen=True)
class Unit:
    name: str
    per_um: float  # value in this unit = value in µm · per_um


NM, UM, MM = Unit('nm', 1e3), Unit('µm', 1.0), Unit('mm', 1e-3)
#: Below this largest magnitude (in the chosen unit) ticks print as 1e-06, 2e-06, ...
SCIENTIFIC_BELOW = 1e-2


def peak_um(*arrays) -> float:
    """Largest finite magnitude over the arrays (0 if none)."""
    best = 0.0
    for a in arrays:
        x = np.abs(np.asarray(a, dtype=float))
        x = x[np.isfinite(x)]
        if x.size:
            best = max(best, float(x.max()))
    return best


def choose_unit(peak: float) -> Unit:
    """The unit for this peak (µm): nm below 1 µm, mm from 1000 µm, µm otherwise (and for 0 or no data)."""
    if not math.isfinite(peak) or peak <= 0.0:
        return UM
    if peak < 1.0:
        return NM
    if peak >= 1000.0:
        return MM
    return UM


def length_text(value_um: float, digits: int = 3) -> str:
    """A length in its own unit with `digits` significant digits: '2.16 µm', '12.3 nm', '1.2·10⁻⁶ nm'."""
    if value_um is None or not math.isfinite(value_um):
        return 'n/a'
    unit = choose_unit(abs(value_um))
    return f'{number_text(value_um * unit.per_um, digits)} {unit.name}'


SUPERSCRIPT = str.maketrans('-0123456789', '⁻⁰¹²³⁴⁵⁶⁷⁸⁹')


def number_text(x: float, digits: int = 3) -> str:
    """A plain number as read: '387', '3.87·10⁵', '1.2·10⁻⁶' (never '3.87e+05')."""
    if x == 0 or not math.isfinite(x) or 1e-3 <= abs(x) < 1e4:
        return f'{x:.{digits}g}'
    exp = math.floor(math.log10(abs(x)))
    mant = f'{x / 10.0**exp:.{digits}g}'
    if mant.lstrip('-') == '10':  # rounding reached the next decade
        exp, mant = exp + 1, mant.replace('10', '1')
    return f'{mant}·10{str(exp).translate(SUPERSCRIPT)}'


def _scientific(v, _pos=None) -> str:
    return '0' if v == 0 else f'{v:.2g}'


def format_axis(axis, peak_in_unit: float) -> None:
    """Plain tick labels on a matplotlib Axis holding values of this magnitude."""
    if 0.0 < peak_in_unit < SCIENTIFIC_BELOW:
        axis.set_major_formatter(FuncFormatter(_scientific))
        return
    fmt = ScalarFormatter(useOffset=False)
    fmt.set_powerlimits((-6, 7))  # no '×10^k' multiplier in the ranges choose_unit leaves
    axis.set_major_formatter(fmt)
