"""One colour per feedrate, per T_p and per controller, the same in every figure.

The paper's reference case (T_p 10 ms, F_r 30 m/min, the paper's controller) is blue in every
group, so a reader follows it from the feedrate figure to the cycle-time figure to the
controller comparison. Values outside the tables get a colour from SPARE, picked by a stable
hash of the value, so they too keep their colour from one figure to the next.
"""

from __future__ import annotations

import zlib

REFERENCE = '#1f77b4'  # blue: T_p 10 ms = F_r 30 m/min = controller paper
FEED_M_MIN = {30.0: REFERENCE, 45.0: '#ff7f0e', 60.0: '#d62728'}
T_P_MS = {5.0: '#2ca02c', 10.0: REFERENCE, 20.0: '#9467bd'}
CONTROLLER = {'paper': REFERENCE, 'linuxcnc': '#8c564b', 'jtc': '#e377c2'}
SPARE = ('#17becf', '#bcbd22', '#7f7f7f', '#393b79', '#637939', '#8c6d31', '#843c39', '#7b4173')
KINDS = {'feed': FEED_M_MIN, 'tp': T_P_MS, 'controller': CONTROLLER}

NOMINAL = '0.35'
TOLERANCE = 'black'
ZOOM_SPAN = '0.85'


def colour(kind: str, value) -> str:
    """The colour of a feedrate (m/min), a T_p (ms) or a controller name."""
    table = KINDS.get(kind)
    if table is None:
        raise ValueError(f'palette: kind must be one of {", ".join(KINDS)}, got {kind!r}')
    key = float(value) if kind != 'controller' else str(value)
    if key in table:
        return table[key]
    text = f'{kind}:{key:g}' if isinstance(key, float) else f'{kind}:{key}'
    return SPARE[zlib.crc32(text.encode()) % len(SPARE)]
