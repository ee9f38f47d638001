"""A headless LinuxCNC 2.9 configuration for the machine the CNC believes in (issue 15, deliverable 2).

LinuxCNC runs its own trajectory planner, genhexkins and motion controller on the **believed**
machine (hexa_plant.config.Machine, millimetres): genhexkins' base and platform joint pins are the
machine's A_i and B_i, joint limits are its leg stroke, speed and acceleration, the trajectory
limits come from the profile's planner mapping, and the servo thread runs every T_s. The machine
is homed where the program starts (joint HOME = IKP of that pose), so the first servo period of
the run is the program's start pose at rest, as the plant expects at t = 0.

The HAL file is written here in full (no basic_sim.tcl, no GUI, no halui, no spindle): motion,
a `limit2` per joint standing for the drive (its speed limit is the leg's: a program that needs a
faster joint than the drive can follow lags behind, and LinuxCNC reports its own following
error), and a `sampler` on the six joint position commands `J<i>:pos-cmd` (and a run marker the session
sets), read by `halsampler`.

The DISPLAY is a shell script that needs no GUI and opens no socket (linuxcncrsh listens on
0.0.0.0:5007: not used): it writes a ready file when LinuxCNC has started everything before it,
then waits until a stop file appears or the owning process is gone, and exits, which is what makes
the `linuxcnc` script shut LinuxCNC down (so a crash of the owner still ends the session).

Pure: no rclpy, no LinuxCNC import; only files are written.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hexa_cnc.exceptions import LinuxcncError as ControllerError
from hexa_plant.config import Machine
from hexa_plant.kinematics import ikp, rotation_matrices

N_JOINTS = 6
#: Joint travel written when the machine gives no leg stroke (mm): effectively unlimited.
UNLIMITED_TRAVEL_MM = 1.0e5
#: Depth of the sampler FIFO (samples): halsampler drains it continuously; at T_s = 1 ms this is
#: 16 s of slack before a sample would be lost (a lost sample is an error of the session).
SAMPLER_DEPTH = 16384
#: Planner keys of a controller profile read here (SEAM.md §5), with their defaults.
PLANNER_DEFAULTS = {
    'max_velocity_mm_s': 1000.0,  # trajectory (tool point) speed limit: 60 m/min
    'max_acceleration_mm_s2': 10000.0,  # 1 g
    'max_angular_velocity_deg_s': 360.0,
    'max_angular_acceleration_deg_s2': 3600.0,
    'trajectory_period_s': None,  # None: the servo period
    'ferror_mm': 1.0,  # following-error limit at speed (LinuxCNC FERROR)
    'min_ferror_mm': 0.1,  # at rest (MIN_FERROR)
    # Joint (leg) limits; None: the machine's leg_speed_mm_s / leg_accel_mm_s2, else these defaults.
    'joint_max_velocity_mm_s': None,
    'joint_max_acceleration_mm_s2': None,
    # The drive's speed limit (the limit2 in the feedback loop); None: the joint's max velocity.
    'drive_max_velocity_mm_s': None,
}
DEFAULT_JOINT_VELOCITY_MM_S = 2000.0
#: The HAL signal the session raises just before the run and lowers once the program has ended.
RUN_MARKER = 'hexa:run'
DEFAULT_JOINT_ACCELERATION_MM_S2 = 30000.0

_DISPLAY = """#!/bin/sh
# hexa's headless LinuxCNC display: no GUI, no socket. LinuxCNC starts it last (task, motion and
# HAL are up): say so, then live until told to stop or until the owning process is gone.
: > {ready}
while [ ! -e {stop} ] && [ -d /proc/{owner_pid} ]; do
    sleep 0.05
done
exit 0
"""


@dataclass(frozen=True)
class WrittenConfig:
    """What write_config wrote, and the numbers the session needs."""

    directory: Path
    ini_path: Path
    hal_path: Path
    display_path: Path
    ready_path: Path  # the display creates it once LinuxCNC is up
    stop_path: Path  # create it to make the display exit (LinuxCNC then shuts down)
    T_s_s: float
    home_position_mm: np.ndarray  # (3,) the pose LinuxCNC is homed at
    home_abc_deg: np.ndarray  # (3,) genhexkins' A B C of that pose
    home_joints_mm: np.ndarray  # (6,) IKP of the believed machine at that pose
    planner: dict


def genhexkins_abc_deg(rotation) -> np.ndarray:
    """Genhexkins' A, B, C (degrees) of a rotation: R = Rz(C) Ry(B) Rx(A) (roll, pitch, yaw about the
    base axes, LinuxCNC's pmRpyMatConvert), B in [-90, 90]."""
    R = rotation_matrices(rotation)[0]
    b = math.asin(max(-1.0, min(1.0, -R[2, 0])))
    if abs(math.cos(b)) > 1e-12:
        a = math.atan2(R[2, 1], R[2, 2])
        c = math.atan2(R[1, 0], R[0, 0])
    else:  # gimbal lock: C = 0, A takes the whole rotation about the common axis
        a = math.atan2(-R[1, 2], R[1, 1])
        c = 0.0
    return np.degrees([a, b, c])


def check_orientation_convention(task) -> None:
    """Refuse (one line naming the segment) a task that tilts about A and B at once: hexa's A/B words
    mean R = Rx(A) Ry(B), genhexkins' R = Rz(C) Ry(B) Rx(A); they agree where A or B is 0 throughout."""
    from hexa_cam.gcode_writer import segment_angles_deg

    for k, ((a0, b0), (a1, b1)) in enumerate(segment_angles_deg(task)):
        if (a0 or a1) and (b0 or b1):
            raise ControllerError(
                f'linuxcnc-real: {task.source}: {task.origins[k]}: A and B both non-zero: genhexkins reads '
                "R = Rz(C) Ry(B) Rx(A), hexa's A/B words R = Rx(A) Ry(B) (tilt about one of them at a time)"
            )


def planner_settings(profile: dict | None, machine: Machine) -> dict:
    """The profile's planner mapping completed with the defaults and the machine's leg limits."""
    given = dict((profile or {}).get('planner', profile or {}) or {})
    unknown = sorted(set(given) - set(PLANNER_DEFAULTS))
    if unknown:
        raise ControllerError(
            f'linuxcnc-real: planner: unknown key(s) {", ".join(unknown)} (expected {", ".join(PLANNER_DEFAULTS)})'
        )
    out = {**PLANNER_DEFAULTS, **given}
    if out['joint_max_velocity_mm_s'] is None:
        out['joint_max_velocity_mm_s'] = machine.leg_speed_max_mm_s or DEFAULT_JOINT_VELOCITY_MM_S
    if out['joint_max_acceleration_mm_s2'] is None:
        out['joint_max_acceleration_mm_s2'] = machine.leg_accel_max_mm_s2 or DEFAULT_JOINT_ACCELERATION_MM_S2
    if out['drive_max_velocity_mm_s'] is None:
        out['drive_max_velocity_mm_s'] = out['joint_max_velocity_mm_s']
    for key, value in out.items():
        if value is None and key == 'trajectory_period_s':
            continue
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not (math.isfinite(value) and value > 0):
            raise ControllerError(f'linuxcnc-real: planner: {key}: expected a number > 0, got {value!r}')
        out[key] = float(value)
    return out


def _period_ns(seconds: float, what: str) -> int:
    ns = round(seconds * 1e9)
    if ns < 10_000 or abs(ns - seconds * 1e9) > 1e-3:
        raise ControllerError(f'linuxcnc-real: {what} {seconds!r} s: expected a whole number of ns, at least 10 us')
    return ns


def _ini(machine: Machine, T_s_s: float, planner: dict, home_joints, home_pose, display: Path, hal: Path) -> str:
    servo_ns = _period_ns(T_s_s, 'T_s')
    traj_ns = _period_ns(planner['trajectory_period_s'] or T_s_s, 'trajectory_period_s')
    if traj_ns % servo_ns:
        raise ControllerError(
            f'linuxcnc-real: trajectory_period_s {planner["trajectory_period_s"]!r} s is not a multiple of T_s'
        )
    lo = machine.leg_min_mm if machine.leg_min_mm is not None else -UNLIMITED_TRAVEL_MM
    hi = machine.leg_max_mm if machine.leg_max_mm is not None else UNLIMITED_TRAVEL_MM
    v, a = planner['max_velocity_mm_s'], planner['max_acceleration_mm_s2']
    w, wa = planner['max_angular_velocity_deg_s'], planner['max_angular_acceleration_deg_s2']
    lines = [
        '# Written by hexa_cnc.linuxcnc_real.config: a headless LinuxCNC for the believed machine',
        f'# {machine.name!r}; millimetres and degrees.',
        '[EMC]',
        'VERSION = 1.1',
        f'MACHINE = hexa-{machine.name}',
        'DEBUG = 0',
        '',
        '[DISPLAY]',
        f'DISPLAY = {display}',
        'CYCLE_TIME = 0.100',
        '',
        '[RS274NGC]',
        f'PARAMETER_FILE = {display.parent / "hexa.var"}',
        'RS274NGC_STARTUP_CODE = G21 G90 G17 G40 G49 G94 G61',
        '',
        '[EMCMOT]',
        'EMCMOT = motmod',
        'COMM_TIMEOUT = 2.0',
        f'SERVO_PERIOD = {servo_ns}',
        f'TRAJ_PERIOD = {traj_ns}',
        '',
        '[TASK]',
        'TASK = milltask',
        'CYCLE_TIME = 0.001',
        '',
        '[HAL]',
        f'HALFILE = {hal}',
        '',
        '[TRAJ]',
        'COORDINATES = X Y Z A B C',
        'LINEAR_UNITS = mm',
        'ANGULAR_UNITS = degree',
        'HOME = ' + ' '.join(f'{x + 0.0:.9f}' for x in home_pose),
        'NO_FORCE_HOMING = 0',
        f'DEFAULT_LINEAR_VELOCITY = {v!r}',
        f'MAX_LINEAR_VELOCITY = {v!r}',
        f'DEFAULT_LINEAR_ACCELERATION = {a!r}',
        f'MAX_LINEAR_ACCELERATION = {a!r}',
        f'DEFAULT_ANGULAR_VELOCITY = {w!r}',
        f'MAX_ANGULAR_VELOCITY = {w!r}',
        '',
        '[EMCIO]',
        'EMCIO = io',
        'CYCLE_TIME = 0.100',
        f'TOOL_TABLE = {display.parent / "hexa.tbl"}',
        '',
        '[KINS]',
        'KINEMATICS = genhexkins',
        f'JOINTS = {N_JOINTS}',
        '',
    ]
    for i in range(N_JOINTS):
        lines += [
            f'[JOINT_{i}]',
            'TYPE = LINEAR',
            f'MAX_VELOCITY = {planner["joint_max_velocity_mm_s"]!r}',
            f'MAX_ACCELERATION = {planner["joint_max_acceleration_mm_s2"]!r}',
            f'MIN_LIMIT = {lo!r}',
            f'MAX_LIMIT = {hi!r}',
            f'FERROR = {planner["ferror_mm"]!r}',
            f'MIN_FERROR = {planner["min_ferror_mm"]!r}',
            # Homing where the machine is (no search): the current position becomes HOME_OFFSET = HOME.
            'HOME_SEARCH_VEL = 0',
            'HOME_LATCH_VEL = 0',
            f'HOME_OFFSET = {home_joints[i]:.9f}',
            f'HOME = {home_joints[i]:.9f}',
            'HOME_SEQUENCE = 0',
            '',
        ]
    for axis, lin in zip('XYZABC', (True, True, True, False, False, False)):
        lines += [
            f'[AXIS_{axis}]',
            f'MIN_LIMIT = {-UNLIMITED_TRAVEL_MM!r}',
            f'MAX_LIMIT = {UNLIMITED_TRAVEL_MM!r}',
            f'MAX_VELOCITY = {v if lin else w!r}',
            f'MAX_ACCELERATION = {a if lin else wa!r}',
            '',
        ]
    return '\n'.join(lines)


def _hal(machine: Machine, planner: dict) -> str:
    lines = [
        '# Written by hexa_cnc.linuxcnc_real.config: motion on genhexkins, a drive per joint, the sampler.',
        'loadrt [KINS]KINEMATICS',
        'loadrt [EMCMOT]EMCMOT servo_period_nsec=[EMCMOT]SERVO_PERIOD traj_period_nsec=[EMCMOT]TRAJ_PERIOD '
        'num_joints=[KINS]JOINTS',
        'loadrt limit2 names=' + ','.join(f'J{i}_drive' for i in range(N_JOINTS)),
        f'loadrt sampler depth={SAMPLER_DEPTH} cfg={"f" * N_JOINTS}b',
        'addf motion-command-handler servo-thread',
        'addf motion-controller servo-thread',
    ]
    lines += [f'addf J{i}_drive servo-thread' for i in range(N_JOINTS)]
    lines += ['addf sampler.0 servo-thread', '']
    lines.append('# genhexkins: the believed machine, base joints A_i (base frame) and platform joints B_i, mm')
    for i in range(N_JOINTS):
        for frame, pts in (('base', machine.base_mm), ('platform', machine.platform_mm)):
            for k, c in enumerate('xyz'):
                lines.append(f'setp genhexkins.{frame}.{i}.{c} {float(pts[i][k])!r}')
    lines += [
        '',
        '# estop and tool-change loopbacks (no I/O hardware)',
        'net estop-loop iocontrol.0.user-enable-out => iocontrol.0.emc-enable-in',
        'net tool-prep-loop iocontrol.0.tool-prepare => iocontrol.0.tool-prepared',
        'net tool-change-loop iocontrol.0.tool-change => iocontrol.0.tool-changed',
        '',
        '# each drive follows its motor command at most at its speed limit; the sampler records the',
        '# joint position commands (leg lengths, mm) of every servo period',
    ]
    for i in range(N_JOINTS):
        lines += [
            f'setp J{i}_drive.maxv {planner["drive_max_velocity_mm_s"]!r}',
            f'net J{i}:motor-cmd joint.{i}.motor-pos-cmd => J{i}_drive.in',
            f'net J{i}:motor-fb J{i}_drive.out => joint.{i}.motor-pos-fb',
            f'net J{i}:pos-cmd joint.{i}.pos-cmd => sampler.0.pin.{i}',
        ]
    lines += [
        '',
        f'# the run marker (no writer: the session sets it with halcmd sets): sampled as column {N_JOINTS}, it',
        '# marks in the stream itself the servo periods from just before the run to just after its end',
        f'newsig {RUN_MARKER} bit',
        f'net {RUN_MARKER} => sampler.0.pin.{N_JOINTS}',
    ]
    return '\n'.join(lines) + '\n'


def write_config(
    directory,
    machine: Machine,
    *,
    T_s_s: float,
    home_position_mm,
    home_rotation=None,
    profile: dict | None = None,
    owner_pid: int | None = None,
) -> WrittenConfig:
    """Write the INI, HAL, display, tool table and parameter file into ``directory`` (created if
    needed) for ``machine`` homed at the pose (home_position_mm, home_rotation; default R = I)."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    planner = planner_settings(profile, machine)
    position = np.asarray(home_position_mm, dtype=float).reshape(3)
    rotation = np.eye(3) if home_rotation is None else rotation_matrices(home_rotation)[0]
    abc = genhexkins_abc_deg(rotation)
    joints = ikp(machine, position, rotation)[0]
    home_pose = [*position.tolist(), *abc.tolist()]

    paths = {name: directory / name for name in ('hexa.ini', 'hexa.hal', 'hexa-display', 'ready', 'stop')}
    for stale in (paths['ready'], paths['stop']):
        stale.unlink(missing_ok=True)
    display = _DISPLAY.format(ready=paths['ready'], stop=paths['stop'], owner_pid=owner_pid or os.getpid())
    paths['hexa-display'].write_text(display, encoding='utf-8')
    paths['hexa-display'].chmod(0o755)
    paths['hexa.ini'].write_text(
        _ini(machine, T_s_s, planner, joints, home_pose, paths['hexa-display'], paths['hexa.hal']), encoding='utf-8'
    )
    paths['hexa.hal'].write_text(_hal(machine, planner), encoding='utf-8')
    (directory / 'hexa.tbl').write_text('T1 P1 D0 Z0 ;no tool length: the tool point is the platform origin\n')
    (directory / 'hexa.var').write_text('')
    return WrittenConfig(
        directory=directory,
        ini_path=paths['hexa.ini'],
        hal_path=paths['hexa.hal'],
        display_path=paths['hexa-display'],
        ready_path=paths['ready'],
        stop_path=paths['stop'],
        T_s_s=float(T_s_s),
        home_position_mm=position,
        home_abc_deg=abc,
        home_joints_mm=joints,
        planner=planner,
    )
