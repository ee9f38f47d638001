"""The `linuxcnc` profile's mimic (hexa_cnc.cartesian_follower) against the real LinuxCNC 2.9 (issue 15,
deliverable 3): the same programs through both, their joint-command traces compared.

Both run with the SAME settings: the believed machine `paper`, T_s = 1 ms, the linuxcnc profile's
planner (trajectory period 1 ms, 1000 mm/s and 10 m/s^2 per axis, written by linuxcnc_real.config
as [TRAJ]/[AXIS_*] limits, MAX_LINEAR_VELOCITY = the axis velocity, which the mimic gets as
max_linear_velocity_mm_s), LinuxCNC homed at the program's start pose. The real stream
(LinuxcncSession.run_all: J<i>:pos-cmd of every servo period from the run marker on) starts with a
few periods at rest (the run command's latency); the mimic's tick 0 is the pose at rest.

Alignment: the first servo period where a joint has moved more than ONSET_MM from its rest value
is the motion's start in each trace; the traces are shifted so that those coincide (and the test
checks that no other whole-period shift in +-3 agrees better). Cycle time: from that start to the
last period that differs from the end pose by more than ONSET_MM. Finish: hexa's evaluation of
each trace as a set-point source (ArraySource, velocities by central differences for both) through
hexa_eval.runner.simulate with the ideal servo and the same plant, errors off and on.

The tolerances are what was measured here (tables in docs/controllers.md, "Validation against the
real LinuxCNC") with a margin; where the traces differ, the docs say why. The mimic is not tuned to
these programs: its one fix from this comparison (a G64 program's last move keeps its parabolic
terminal condition, so half the acceleration) is LinuxCNC's tc.c/tp.c behaviour.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path
from unittest import mock

import numpy as np
import pytest

from hexa_cam.gcode_writer import write_gcode
from hexa_cam.task import load_task
from hexa_cnc.cartesian_follower import CartesianFollower
from hexa_cnc.controller import load_profile
from hexa_cnc.linuxcnc_real import session as lsession
from hexa_common.timegrid import tick_time_s
from hexa_plant.config import load_machine
from hexa_plant.errors import ErrorModel

WHY = lsession.linuxcnc_available()
needs_linuxcnc = pytest.mark.skipif(WHY is not None, reason=f'LinuxCNC not installed: {WHY}')

T_P_S, T_S_S = 0.010, 0.001
#: A joint that moved more than this from rest has started (halsampler prints 6 decimals: 1e-6 mm).
ONSET_MM = 5e-6
LOCK_WAIT_S = 180.0
#: The corpus program: LinuxCNC's nc_files/3dtest.ngc (inches; a circle and letters in each of
#: G17, G18, G19 with rapids between), one of the two of nc_files that hexa's front end loads,
#: moved onto the paper machine's workspace (its X Y Z words shifted, arc centres are incremental).
CORPUS_DIR = Path('/usr/share/doc/linuxcnc/examples/nc_files')
CORPUS = '3dtest.ngc'
CORPUS_OFFSET_MM = (500.0, 20.0, 1200.0)

CORNER = """(a 90 degree corner in XY at 18 m/min, {mode}, on the paper machine's workspace)
G21 G90 G17 {mode}
G0 X500 Y20 Z1200
G1 X800 F18000
G1 Y320
M2
"""


def planner_settings() -> dict:
    """The linuxcnc profile's planner, as both the mimic and the real LinuxCNC's config take it."""
    planner = dict(load_profile('linuxcnc').planner)
    return {k: float(planner[k]) for k in ('trajectory_period_s', 'max_velocity_mm_s', 'max_acceleration_mm_s2')}


def session_profile() -> dict:
    """The real LinuxCNC's settings: the planner above; its drives (the limit2 in HAL's feedback loop,
    which never changes J<i>:pos-cmd) as fast as the profile's drive (servo max_output_mm_s, 2000
    mm/s), so that a rapid at the axis limit does not trip LinuxCNC's following error."""
    drive = float(load_profile('linuxcnc').servo_params['max_output_mm_s'])
    return {'planner': {**planner_settings(), 'drive_max_velocity_mm_s': drive}}


def offset_program(text: str, offset_mm, inches: bool) -> str:
    """The program moved by offset_mm: every X, Y, Z word (absolute, G90) shifted; I J K untouched."""
    scale = 1.0 / 25.4 if inches else 1.0
    word = re.compile(r'(?<![A-Za-z])([XYZxyz])\s*([-+]?(?:\d+\.?\d*|\.\d+))')

    def shift(m):
        axis = 'xyz'.index(m.group(1).lower())
        return f'{m.group(1)}{float(m.group(2)) + offset_mm[axis] * scale:.6f}'

    out = []
    for line in text.splitlines():
        code, _, comment = line.partition('(')  # comments stay as they are
        out.append(word.sub(shift, code) + ('(' + comment if comment else ''))
    return '\n'.join(out) + '\n'


def write_programs(directory: Path) -> dict[str, Path]:
    """The programs by name: G-code files that both LinuxCNC and hexa's front end read."""
    directory.mkdir(parents=True, exist_ok=True)
    programs = {}
    for name in ('paper-line', 'paper-arc'):
        programs[name] = write_gcode(load_task(name), directory / f'{name}.ngc')
    for name, mode in (('corner-g64-p0.05', 'G64 P0.05'), ('corner-g61', 'G61')):
        path = directory / f'{name}.ngc'
        path.write_text(CORNER.format(mode=mode))
        programs[name] = path
    corpus = directory / f'corpus-{CORPUS}'
    corpus.write_text(offset_program((CORPUS_DIR / CORPUS).read_text(), CORPUS_OFFSET_MM, inches=True))
    programs['corpus-3dtest'] = corpus
    return programs


class ArraySource:
    """A stored joint trace (one row per servo tick, t = i T_s) as a set-point source with
    PathFollower's interface (block(k), blocks, trajectory, n_blocks); the velocities are central
    differences; the end is held."""

    def __init__(self, joints_mm, T_p_s, T_s_s):
        self.T_p_s, self.T_s_s = float(T_p_s), float(T_s_s)
        self.n_per_block = round(T_p_s / T_s_s)
        q = np.asarray(joints_mm, dtype=float)
        self.n_blocks = max(1, math.ceil((q.shape[0] - 1) / self.n_per_block))
        rows = self.n_blocks * self.n_per_block + 1
        self.q = np.vstack([q, np.repeat(q[-1:], max(0, rows - q.shape[0]), axis=0)])[:rows]
        self.v = np.gradient(self.q, self.T_s_s, axis=0)
        self.v[-1] = 0.0
        self.n_axes = self.q.shape[1]

    def _t(self, rows):
        k, u = np.divmod(rows, self.n_per_block)
        return tick_time_s(k, u, self.T_p_s, self.T_s_s)

    def blocks(self, start, stop):
        rows = np.arange(start * self.n_per_block, stop * self.n_per_block)
        return self._t(rows), self.q[rows], self.v[rows]

    def block(self, k):
        return self.blocks(k, k + 1)

    def last_setpoint(self):
        rows = self.q.shape[0] - 1
        return float(self._t(np.array([rows]))[0]), self.q[-1], self.v[-1]

    def trajectory(self):
        rows = np.arange(self.q.shape[0])
        return self._t(rows), self.q, self.v


def onset(q) -> int:
    moved = np.flatnonzero(np.abs(q - q[0]).max(axis=1) > ONSET_MM)
    return int(moved[0])


def motion_end(q) -> int:
    """One past the last period that differs from the end pose."""
    away = np.flatnonzero(np.abs(q - q[-1]).max(axis=1) > ONSET_MM)
    return int(away[-1]) + 1


def _pad(q, n):
    return np.vstack([q, np.repeat(q[-1:], n - q.shape[0], axis=0)])


def aligned(real, mimic, shift: int = 0):
    """Both traces from the mimic's tick 0, motion starts coinciding (+ shift periods), padded."""
    start = onset(real) - onset(mimic) + shift
    r = real[start:] if start >= 0 else np.vstack([np.repeat(real[:1], -start, axis=0), real])
    n = max(r.shape[0], mimic.shape[0])
    return _pad(r, n), _pad(mimic, n)


def max_difference_mm(real, mimic, shift: int = 0, periods: int | None = None) -> float:
    """Over the aligned traces, or their first ``periods`` servo periods."""
    r, m = aligned(real, mimic, shift)
    return float(np.abs(r[:periods] - m[:periods]).max())


def finish(task: str, joints_mm, errors: bool) -> dict:
    """The evaluation hexa makes of a joint trace: the trace as the set-point source of a run of ``task``
    (ideal servo, the nominal plant, errors off or the default model): its summary figures."""
    from hexa_eval import runner

    config = runner.SimConfig(
        task=task,
        machine='paper',
        T_p_s=T_P_S,
        T_s_s=T_S_S,
        servo='ideal',
        errors=ErrorModel() if errors else ErrorModel.off(),
    )
    source = ArraySource(joints_mm, T_P_S, T_S_S)
    with mock.patch.object(runner, 'setpoint_source', lambda *args, **kwargs: source):
        result = runner.simulate(config)
    s = result.summary
    return {'finish_um': s.finish_um, 'dev_max_um': s.dev_max_um, 'eps_max_um': s.eps_max_um}


@dataclass
class Comparison:
    name: str
    program: Path
    real: np.ndarray  # (n, 6) from the run marker
    mimic: np.ndarray  # (m, 6) from tick 0
    real_wall_s: float
    mimic_wall_s: float

    @property
    def max_joint_difference_mm(self) -> float:
        return max_difference_mm(self.real, self.mimic)

    @property
    def cycle_s(self) -> tuple[float, float]:
        return tuple((motion_end(q) - onset(q)) * T_S_S for q in (self.real, self.mimic))

    def max_joint_difference_mm_over(self, periods: int | None) -> float:
        return max_difference_mm(self.real, self.mimic, periods=periods)

    def best_shift(self, window: int = 3, periods: int | None = None) -> int:
        shifts = range(-window, window + 1)
        return min(shifts, key=lambda s: max_difference_mm(self.real, self.mimic, s, periods))

    def finishes(self, errors: bool) -> tuple[dict, dict]:
        r, m = aligned(self.real, self.mimic)
        return finish(str(self.program), r, errors), finish(str(self.program), m, errors)


def compare(name: str, program: Path) -> Comparison:
    """Run ``program`` through the real LinuxCNC and through the mimic with the same settings."""
    import time

    machine = load_machine('paper')
    task = load_task(program)  # hexa's front end: the program the mimic plans
    planner = planner_settings()
    t0 = time.perf_counter()
    follower = CartesianFollower(
        task, machine, T_P_S, T_S_S, max_linear_velocity_mm_s=planner['max_velocity_mm_s'], **planner
    )
    mimic = follower.trajectory()[1]
    mimic_wall = time.perf_counter() - t0
    start = task.evaluate(0.0)
    t0 = time.perf_counter()
    with lsession.LinuxcncSession(
        machine,
        T_s_s=T_S_S,
        home_position_mm=start.position_mm[0],
        home_rotation=start.R[0],
        profile=session_profile(),
        lock_wait_s=LOCK_WAIT_S,
    ) as session:
        session.prepare()
        real = session.run_all(program).joints_mm
    real_wall = time.perf_counter() - t0
    return Comparison(name, program, real, mimic, real_wall, mimic_wall)


# Measured here (docs/controllers.md, "Validation against the real LinuxCNC"): max joint difference
# paper line 5.0e-7 mm, paper arc 0.0992, G64 P0.05 corner 0.0890, G61 corner 0.0196; cycle times
# equal or 1 ms apart; |finish real - mimic| <= 0.003 um errors off, <= 2.1 um errors on. These
# traces differ in LinuxCNC's first trajectory period only (it plans the first move before the
# interpreter has queued the second: unfinalized, an arc at half its tangential acceleration, a G64
# line parabolic, a G61 line without the corner's kink reduction), which delays or advances the rest
# of the first move by a fraction of a period; the margins (1.5x there) allow for that race.
# The corpus program (46.6 s) agreed within 5e-7 mm over the whole run in one run; in others the
# real LinuxCNC ran moves after the first circle faster (46.545 s, 46.414 s in all: 0.1 %, 0.4 %):
# how LinuxCNC plans a move depends on when its interpreter queued it, which the mimic does not
# model. Its comparison covers the first move (the G17 circle and the rapids before it,
# CORPUS_WINDOW_S), and its cycle time: never longer than the mimic's, shorter by at most 1 %
# (the cycle entry is that fraction); its finish figure is not compared (against hexa's own timing
# of the program it measures the timing, 53 mm, not a finish).
CORPUS_WINDOW_S = 8.9
# name: (max joint difference mm, |cycle real - mimic| s (the corpus: a fraction, above),
#        |finish real - mimic| um errors off, errors on,
#        compared seconds of motion from its start, None: all)
TOLERANCES = {
    'paper-line': (5e-6, 0.0, 0.01, 0.5, None),
    'paper-arc': (0.15, 0.002, 0.01, 3.0, None),
    'corner-g64-p0.05': (0.135, 0.002, 0.01, 1.2, None),
    'corner-g61': (0.03, 0.002, 0.01, 0.5, None),
    'corpus-3dtest': (0.22, 0.01, None, None, CORPUS_WINDOW_S),
}


@pytest.fixture(scope='module')
def programs(tmp_path_factory):
    return write_programs(tmp_path_factory.mktemp('mimic-programs'))


@pytest.fixture(scope='module')
def comparisons():
    return {}


@needs_linuxcnc
@pytest.mark.parametrize('name', list(TOLERANCES))
def test_the_mimic_follows_the_real_linuxcnc(programs, comparisons, name):
    c = comparisons.setdefault(name, compare(name, programs[name]))
    max_mm, cycle_s, finish_off_um, finish_on_um, window_s = TOLERANCES[name]
    periods = None if window_s is None else onset(c.mimic) + round(window_s / T_S_S)
    # the alignment: no other whole period fits better
    assert c.best_shift(periods=periods) == 0
    # both start at rest at the same pose (the home LinuxCNC was given is the mimic's start)
    assert np.abs(c.real[0] - c.mimic[0]).max() <= 1e-6
    assert c.max_joint_difference_mm_over(periods) <= max_mm, c.max_joint_difference_mm_over(periods)
    real_cycle, mimic_cycle = c.cycle_s
    if window_s is None:
        assert abs(real_cycle - mimic_cycle) <= cycle_s + 1e-9, (real_cycle, mimic_cycle)
    else:  # the corpus: the real LinuxCNC was never slower, and faster by at most this fraction
        assert -T_S_S - 1e-9 <= mimic_cycle - real_cycle <= cycle_s * mimic_cycle, (real_cycle, mimic_cycle)
    for errors, tol in ((False, finish_off_um), (True, finish_on_um)):
        if tol is not None:
            real_f, mimic_f = c.finishes(errors)
            assert abs(real_f['finish_um'] - mimic_f['finish_um']) <= tol, (errors, real_f, mimic_f)


def test_offset_program_moves_absolute_words_only():
    text = 'n102\tg0 x0 y0 z0 f30\nn104 g17 g02 i.5 j.5 (start xy circle)\ng1 X-1.5 Z.25\n'
    out = offset_program(text, (25.4, 50.8, -25.4), inches=True)
    assert out.splitlines() == [
        'n102\tg0 x1.000000 y2.000000 z-1.000000 f30',
        'n104 g17 g02 i.5 j.5 (start xy circle)',
        'g1 X-0.500000 Z-0.750000',
    ]
