"""The validation layer of every entry point: field limits, allocation guard, paths, addresses.

SimConfig, PidGains and AxisLimits declare their fields in :mod:`hexa_common.limits` (ErrorModel in
hexa_plant.errors.LIMITS), each a :class:`hexa_common.limits.Limit` (type, finite, range, unit,
help); they live there, not here, because the nodes of hexa_cam and hexa_cnc declare their
parameter ranges from the same rows and may not import hexa_eval. ``--set``, the CLI options,
sweep fields, SimConfig itself and the node parameters check against the same rows, so one bad
value gives one line that names the option and the value. Sizes are checked
before anything is allocated (:func:`check_allocation`), output paths before any work starts
(:func:`check_output_dir`, :func:`check_new_dir`), a Dask address before connecting
(:func:`check_scheduler`). Pure Python: the CLI imports this at start-up, numpy comes later.
"""

from __future__ import annotations

import math
import re
import socket
import tempfile
from pathlib import Path

from hexa_common.exceptions import InputError
from hexa_common.limits import AXIS_LIMITS, DERIVATIVES, GAIN_LIMITS, ORDERS, SERVO_MODES, SIM_LIMITS, Limit

__all__ = [
    'InputError',
    'Limit',
    'SIM_LIMITS',
    'GAIN_LIMITS',
    'AXIS_LIMITS',
    'MAX_TICKS',
    'MAX_SETPOINTS',
    'MAX_PATH_POINTS',
    'setting_limit',
    'check_setting',
    'cross_check',
    'check_allocation',
    'check_output_dir',
    'check_new_dir',
    'check_scheduler',
    'ORDERS',
    'SERVO_MODES',
    'DERIVATIVES',
]

#: Fields that hold a group of fields: --set takes their members, not the group.
GROUPS = ('errors', 'gains', 'axis')

#: Largest run: servo ticks (1.2 kB each at the peak over the tick arrays, the errors and the
#: plant's intermediates: hexa sim paper-line --ts 0.01 peaks at 466 MB for 229k ticks against
#: 196 MB for 2.3k; so 1e6 ticks is ~1.4 GB), CAM set-points per axis table and points of the
#: theoretical path (a few hundred bytes each).
MAX_TICKS = 1_000_000
MAX_SETPOINTS = 2_000_000
MAX_PATH_POINTS = 5_000_000


def setting_limit(key: str) -> Limit | None:
    """The limit of a ``--set`` / sweep field: a SimConfig, ErrorModel, PidGains or AxisLimits name."""
    from hexa_plant.errors import LIMITS as ERROR_LIMITS

    for table in (SIM_LIMITS, ERROR_LIMITS, GAIN_LIMITS, AXIS_LIMITS):
        if key in table:
            return table[key]
    return None


def known_settings() -> list[str]:
    from hexa_plant.errors import LIMITS as ERROR_LIMITS

    return sorted([*SIM_LIMITS, *ERROR_LIMITS, *GAIN_LIMITS, *AXIS_LIMITS])


def check_setting(key: str, value):
    """``value`` coerced for field ``key``; InputError (unknown field, or why refused) otherwise."""
    if key in GROUPS:
        raise InputError(
            key, value, 'is a group of fields: set its members one by one (e.g. sensor_max_mm, kp_1_s, tau_s)'
        )
    limit = setting_limit(key)
    if limit is None:
        raise InputError(key, value, f'unknown setting (known: {", ".join(known_settings())})')
    return limit.coerce(key, value)


def cross_check(config) -> None:
    """Relations between fields of a SimConfig (each field alone is already within its limits)."""
    if not config.T_s_s <= config.T_p_s:
        raise InputError(
            'T_s_s', config.T_s_s, f'the servo cycle must not exceed T_p_s = {config.T_p_s:g} s', ('T_p_s',)
        )
    # the first-order drive's own stability (the second order checks its sampled loop itself); a
    # profile other than the paper's may drive it too
    drives = config.servo == 'pid' or getattr(config, 'controller', 'paper') != 'paper'
    if drives and config.axis.axis_model == 'first_order' and config.T_s_s > config.axis.tau_s:
        raise InputError(
            'T_s_s',
            config.T_s_s,
            f'velocity drive: must not exceed the axis time constant tau_s = '
            f'{config.axis.tau_s:g} s (the discrete loop would be unstable)',
            ('tau_s',),
        )


def check_allocation(
    config, duration_s: float, arcs=(), *, T_c_s: float | None = None, chord_mm: float | None = None
) -> None:
    """Refuse a run whose arrays would exceed MAX_TICKS / MAX_SETPOINTS / MAX_PATH_POINTS before any
    is allocated. ``arcs``: (sweep_rad, radius_mm) of the task's circular segments (what the chord
    refinement cuts); T_c_s, chord_mm: the values the run will use (the task's where the config
    leaves them unset)."""
    T_c = T_c_s or config.T_c_s or config.T_p_s
    chord = config.chord_mm if config.chord_mm is not None else chord_mm
    setpoints = math.ceil(duration_s / config.T_p_s) + 1
    if setpoints > MAX_SETPOINTS:
        raise InputError(
            'T_p_s',
            config.T_p_s,
            f'{setpoints:.3g} set-points ({duration_s:g} s of task / T_p) exceed MAX_SETPOINTS = {MAX_SETPOINTS:.3g}',
            ('feed_m_min',),
        )
    n = max(1, math.floor(config.T_p_s / config.T_s_s * (1 + 1e-9)))
    ticks = (setpoints - 1) * n
    if ticks > MAX_TICKS:
        raise InputError(
            'T_s_s',
            config.T_s_s,
            f'{ticks:.3g} servo ticks ({duration_s:g} s of task / T_s) exceed MAX_TICKS = {MAX_TICKS:.3g}',
            ('feed_m_min',),
        )
    points = duration_s / T_c
    if chord is not None and chord > 0:
        for sweep_rad, radius_mm in arcs:
            ratio = chord / radius_mm if radius_mm > 0 else 1.0
            if ratio < 1.0:
                points += abs(sweep_rad) / (2.0 * math.acos(1.0 - ratio))
    if points > MAX_PATH_POINTS:
        which, value = ('chord_mm', chord) if duration_s / T_c <= MAX_PATH_POINTS else ('T_c_s', T_c)
        raise InputError(
            which, value, f'{points:.3g} theoretical path points exceed MAX_PATH_POINTS = {MAX_PATH_POINTS:.3g}'
        )


# -- paths and addresses --------------------------------------------------------------------
def _probe(option: str, path: Path, shown) -> None:
    """Write and remove a file in ``path``: permissions as the system applies them (root included)."""
    try:
        with tempfile.TemporaryFile(dir=path):
            pass
    except OSError as exc:
        raise InputError(option, str(shown), f'directory is not writable ({exc.strerror or exc})') from None


def _plain(option: str, path) -> None:
    if str(path).strip() == '' or '\x00' in str(path):
        raise InputError(option, str(path), 'expected a directory path')


def check_output_dir(option: str, path) -> Path:
    """A writable directory, created if missing (with its parents): checked before any work, so a
    run never computes for minutes and then fails to write its results."""
    p = Path(path)
    _plain(option, path)
    if p.exists() and not p.is_dir():
        raise InputError(option, str(path), 'exists and is not a directory')
    try:
        p.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(option, str(path), f'cannot be created ({exc.strerror or exc})') from None
    _probe(option, p, path)
    return p


def check_new_dir(option: str, path) -> Path:
    """A directory that does not exist yet, in a writable (created if missing) parent: a bag."""
    p = Path(path)
    _plain(option, path)
    if p.exists() or p.is_symlink():
        raise InputError(option, str(path), 'already exists (a bag goes into a new directory)')
    parent = p.absolute().parent
    if parent.exists() and not parent.is_dir():
        raise InputError(option, str(path), f'cannot be created: {parent} is not a directory')
    try:
        parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(option, str(path), f'cannot be created ({exc.strerror or exc})') from None
    _probe(option, parent, path)
    return p


_ADDRESS = re.compile(r'^(tcp|tls)://(\[[0-9a-fA-F:.]+\]|[A-Za-z0-9.\-]+):(\d{1,5})$')


def check_scheduler(address: str, timeout_s: float = 2.0) -> str:
    """A Dask scheduler address ``tcp://host:port`` (or tls://) that accepts a TCP connection within
    ``timeout_s``: a wrong address is one line at once, not a long wait inside distributed."""
    m = _ADDRESS.match(address or '')
    if not m:
        raise InputError('--scheduler', address, 'expected tcp://HOST:PORT (e.g. tcp://127.0.0.1:8786)')
    host, port = m.group(2).strip('[]'), int(m.group(3))
    if not 1 <= port <= 65535:
        raise InputError('--scheduler', address, f'port {port} is not in 1..65535')
    try:
        with socket.create_connection((host, port), timeout=timeout_s):
            pass
    except OSError as exc:
        why = exc.strerror or type(exc).__name__
        raise InputError('--scheduler', address, f'cannot connect within {timeout_s:g} s ({why})') from None
    return address
