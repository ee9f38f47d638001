"""LinuxCNC's own RS-274/NGC interpreter as a task front end (``interpreter: linuxcnc``).

The program goes through the interpreter LinuxCNC's AXIS preview uses, the ``gcode`` module of
a LinuxCNC 2.9 installation (``gcode.parse(file, canon, initcodes)``), with everything it
implements: parameters, expressions, O-word subroutines and loops, canned cycles, cutter
compensation, G5x/G92 offsets, G43.1 tool length, splines, remaps and the INI's subroutine
paths. Its canonical moves (STRAIGHT_TRAVERSE, STRAIGHT_FEED, ARC_FEED in any plane, helices,
SET_FEED_RATE) become hexa's task document (hexa_cam.document normal form, through the same
writer as hexa's own front end, hexa_cam.gcode), and hexa_cam.motion builds the Task.

Machine coordinates are what the task holds: program coordinates, rotated by G10 L2 R and
translated by the G5x and G92 offsets, plus the tool length offset, as LinuxCNC's canon layer
(emccanon.cc ``from_prog``) and AXIS's ``Translated`` compute them.

The interpreter runs in a child process (the same Python, hexa_cam/linuxcnc_child.py): the
gcode module keeps its state in C globals, writes its parameter file where it is told, and some
programs crash it (a tool change, ``T1 M6``, or
``G43 H1`` needs LinuxCNC's tool database, absent outside a running LinuxCNC, and the module
dereferences it). A crash is then one line naming the last line the interpreter reached.
"""

from __future__ import annotations

import glob
import json
import math
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
from pathlib import Path

from hexa_cam.exceptions import LinuxcncAbsent, LinuxcncProgramError, TaskError

MM_PER_INCH = 25.4
# The gcode module hands every length in inches (mm / 25.4): back in mm, a value is rounded to this
# many decimals (0.1 pm), so that a program's 500 is 500.0 again, not 500.00000000000006.
MM_DECIMALS = 10
# Where Debian's linuxcnc-uspace installs the interpreter module (CPython 3.11 build); HEXA_LINUXCNC_GCODE
# names another build.
GCODE_MODULE_GLOBS = ('/usr/lib/python3/dist-packages/gcode.cpython-*.so', '/usr/lib/python3/dist-packages/gcode*.so')
# Axes the interpreter is told the machine has when no INI says (hexa's X Y Z and tilts A B; C is
# allowed in the program but must not move).
DEFAULT_COORDINATES = 'XYZABC'
# LinuxCNC's Python modules that remap code imports (in the gcode module's folder).
LINUXCNC_PYTHON = ('pyhal.py', 'hal.py', '_hal.*.so', 'linuxcnc.*.so', 'linuxcnc_util.py')
CHILD = Path(__file__).with_name('linuxcnc_child.py')
_G43_H0 = re.compile(r'G0*43(?![.\d])\s*H\s*\+?0*(\.0*)?(?![.\d])', re.IGNORECASE)
# A parse that takes longer than this is stopped (an endless O-word loop).
TIMEOUT_S = 60.0
# CANON_PLANE of the gcode module -> hexa's plane of the arc: (name, indices of the arc's first
# and second coordinates, index of the axis coordinate). ARC_FEED's first/second are X/Y in G17,
# Y/Z in G19 and Z/X in G18, hexa's (u, v) of the same planes (hexa_cam.gcode._PLANES).
_PLANES = {1: ('xy', (0, 1), 2), 2: ('yz', (1, 2), 0), 3: ('zx', (2, 0), 1)}
NOT_PER_MINUTE = (930, 950)  # G93 inverse time, G95 per revolution (the gcode module's modal numbers)
SYNCHED = (330, 331, 760)  # G33, G33.1, G76
_PLANE_NAMES = {4: 'G17.1 (UV)', 5: 'G18.1 (WU)', 6: 'G19.1 (VW)'}


def gcode_module_path() -> str | None:
    """The gcode extension module for this Python, or None when LinuxCNC is not installed."""
    import importlib.machinery

    override = os.environ.get('HEXA_LINUXCNC_GCODE')
    candidates = [override] if override else sorted({p for g in GCODE_MODULE_GLOBS for p in glob.glob(g)})
    tag = f'cpython-{sys.version_info.major}{sys.version_info.minor}'
    for path in candidates:
        name = os.path.basename(path)
        if os.path.isfile(path) and any(name.endswith(s) for s in importlib.machinery.EXTENSION_SUFFIXES):
            if name == 'gcode.so' or tag in name or name.startswith('gcode.abi3'):
                return path
    return None


def unavailable_reason() -> str | None:
    """Why LinuxCNC's interpreter cannot be used here (one sentence), or None when it can."""
    if gcode_module_path() is not None:
        return None
    v = f'{sys.version_info.major}.{sys.version_info.minor}'
    return (
        f"LinuxCNC's interpreter is not installed (no gcode module for Python {v} in "
        '/usr/lib/python3/dist-packages: apt-get install linuxcnc-uspace, see the README)'
    )


def available() -> bool:
    return unavailable_reason() is None


# ====================================================================== the INI file


def read_ini(path: Path) -> dict:
    """LinuxCNC's INI: {SECTION: {KEY: [values...]}} (a key may repeat, as REMAP does)."""
    sections: dict = {}
    current = None
    for raw in path.read_text(encoding='utf-8', errors='replace').splitlines():
        line = raw.strip()
        if not line or line[0] in '#;':
            continue
        if line.startswith('[') and ']' in line:
            current = sections.setdefault(line[1 : line.index(']')].strip().upper(), {})
            continue
        key, sep, value = line.partition('=')
        if sep and current is not None:
            current.setdefault(key.strip().upper(), []).append(value.strip())
    return sections


def _ini_value(ini: dict, section: str, key: str, default=None):
    values = ini.get(section, {}).get(key)
    return values[0] if values else default


def _settings(ini_path: str | None, tmp: Path) -> dict:
    """What the child needs: the INI it gives the interpreter (INI_FILE_NAME), its working directory
    (the INI's: LinuxCNC resolves SUBROUTINE_PATH and PARAMETER_FILE from there), a temporary copy of
    the parameter file (the interpreter writes it back at the end; the user's is never changed), the
    start-up codes and the machine's axes and units."""
    if ini_path is None:
        ini_file = tmp / 'hexa.ini'
        ini_file.write_text('[RS274NGC]\nPARAMETER_FILE = hexa.var\n[TRAJ]\nCOORDINATES = XYZABC\nLINEAR_UNITS = mm\n')
        ini = read_ini(ini_file)
    else:
        ini_file = Path(ini_path).resolve()
        try:
            ini = read_ini(ini_file)
        except OSError as exc:
            raise TaskError(f'--ini {ini_path}: cannot read the INI file: {exc.strerror or exc}') from None
    folder = ini_file.parent
    parameter = _ini_value(ini, 'RS274NGC', 'PARAMETER_FILE', 'rs274ngc.var')
    temp_parameter = tmp / os.path.basename(parameter)
    source = (folder / parameter) if ini_path is not None else None
    if source is not None and source.is_file():
        shutil.copyfile(source, temp_parameter)
    startup = _ini_value(ini, 'RS274NGC', 'RS274NGC_STARTUP_CODE') or _ini_value(ini, 'EMC', 'RS274NGC_STARTUP_CODE')
    if startup:
        # G43 H0 (tool 0's offset: none) reads LinuxCNC's tool database, which the standalone module
        # lacks (it crashes); without a tool the offset is zero, which is G49.
        startup = _G43_H0.sub('G49', startup)
    units = (_ini_value(ini, 'TRAJ', 'LINEAR_UNITS', 'mm') or 'mm').lower()
    inch = units in ('inch', 'in', 'imperial')
    coordinates = _ini_value(ini, 'TRAJ', 'COORDINATES', DEFAULT_COORDINATES) or DEFAULT_COORDINATES
    mask = 0
    for letter in coordinates.upper():
        if letter in 'XYZABCUVW':
            mask |= 1 << 'XYZABCUVW'.index(letter)
    # As AXIS does: the start-up code, then the machine's units (a program without G20/G21 is in
    # the machine's units), then absolute distances.
    initcodes = ([startup] if startup else []) + ['G20' if inch else 'G21', 'G90']
    return {
        'ini': str(ini_file),
        'cwd': str(folder),
        'parameter_file': str(temp_parameter),
        'initcodes': initcodes,
        'axis_mask': mask or 7,
        'length_units': 1 / MM_PER_INCH if inch else 1.0,
    }


# ====================================================================== the child: the interpreter


def interpret(path, *, ini: str | None = None, timeout_s: float = TIMEOUT_S) -> dict:
    """The canonical events of a program through LinuxCNC's interpreter (in a child process).

    Returns {'result', 'error', 'line', 'message', 'events'}; raises LinuxcncProgramError when the
    interpreter crashes or does not finish, LinuxcncAbsent when it is not installed.
    """
    module = gcode_module_path()
    if module is None:
        raise LinuxcncAbsent(unavailable_reason())
    program = Path(path)
    if not program.is_file():
        raise LinuxcncProgramError(str(path), None, 'no such program file')
    with tempfile.TemporaryDirectory(prefix='hexa-linuxcnc-') as tmp:
        settings = _settings(ini, Path(tmp))
        settings['module'] = module
        settings['python_dir'] = _linuxcnc_python(Path(tmp), module)
        progress = Path(tmp) / 'line'  # the last line the interpreter reached (the child overwrites it)
        proc = subprocess.Popen(
            [sys.executable, '-I', str(CHILD), str(program.resolve()), json.dumps(settings), str(progress)],
            stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
        )
        try:
            out, err = proc.communicate(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.communicate()
            raise LinuxcncProgramError(
                str(path), None, f"LinuxCNC's interpreter did not finish within {timeout_s:g} s"
            ) from None
        reached = progress.read_bytes().split() if progress.exists() else []
        last = int(reached[0]) if reached else None
    if proc.returncode != 0:
        if proc.returncode < 0:
            why = f'crashed ({signal.Signals(-proc.returncode).name})'
        else:
            tail = [ln for ln in err.decode(errors='replace').splitlines() if ln.strip()]
            why = f'failed: {tail[-1].strip() if tail else f"exit status {proc.returncode}"}'
        hint = ''
        if proc.returncode == -signal.SIGSEGV:
            hint = ' (a tool change or G43 H needs the tool database of a running LinuxCNC: use G43.1)'
        # The crash is in a line the interpreter had not reported yet: after the last it did.
        where = f'after line {last}' if last else 'before its first line'
        raise LinuxcncProgramError(str(path), None, f"LinuxCNC's interpreter {why} {where}{hint}")
    try:
        run = json.loads(out)
    except ValueError:
        raise LinuxcncProgramError(
            str(path), last, "LinuxCNC's interpreter gave no result (its output is not JSON)"
        ) from None
    if run['error'] and not run['line']:
        # Refused before the program's first line: the INI's set-up (a remap's Python module, a
        # start-up code) failed, and LinuxCNC said why on stderr.
        said = [ln.strip() for ln in err.decode(errors='replace').splitlines() if ln.strip()]
        causes = [ln for ln in said if re.match(r'\w+(Error|Exception): ', ln)]
        if said:
            run['message'] += f' (LinuxCNC at start-up: {"; ".join(causes[-1:] + said[-1:])})'
    return run


def _linuxcnc_python(tmp: Path, module: str) -> str:
    """A folder holding links to LinuxCNC's own Python modules (hal, pyhal, linuxcnc), next to its gcode
    module, for the Python of an INI's remaps; the rest of the system's site-packages stays out."""
    folder = tmp / 'linuxcnc-python'
    folder.mkdir()
    source = Path(module).parent
    for pattern in LINUXCNC_PYTHON:
        for path in source.glob(pattern):
            (folder / path.name).symlink_to(path)
    return str(folder)


# ====================================================================== events -> task document


def _translated(p, g5x, g92, rotation_deg, tlo):
    """Machine coordinates (mm, deg) of a canon position (inch, deg), as emccanon's from_prog."""
    x, y, z, a, b, c, u, v, w = p
    lin = [x, y, z, u, v, w]
    lin = [_mm(q) for q in lin]
    x, y, z, u, v, w = lin
    x, y, z, u, v, w = x + g92[0], y + g92[1], z + g92[2], u + g92[6], v + g92[7], w + g92[8]
    a, b, c = a + g92[3], b + g92[4], c + g92[5]
    if rotation_deg:
        t = math.radians(rotation_deg)
        x, y = x * math.cos(t) - y * math.sin(t), x * math.sin(t) + y * math.cos(t)
    x, y, z, u, v, w = x + g5x[0], y + g5x[1], z + g5x[2], u + g5x[6], v + g5x[7], w + g5x[8]
    a, b, c = a + g5x[3], b + g5x[4], c + g5x[5]
    return (x + tlo[0], y + tlo[1], z + tlo[2]), (a + tlo[3], b + tlo[4], c + tlo[5]), (u, v, w)


def _mm(inch: float) -> float:
    return round(inch * MM_PER_INCH, MM_DECIMALS)


def _offsets(p):
    """A canon offset (inch for lengths, deg for angles) in mm / deg."""
    return tuple(_mm(q) if i not in (3, 4, 5) else q for i, q in enumerate(p))


class _Translator:
    """Turns the interpreter's events into hexa_cam.gcode moves (the writer of the task document)."""

    def __init__(self, filename: str):
        from hexa_cam import gcode as hexa_gcode

        self.g = hexa_gcode
        self.filename = filename
        self.g5x = self.g92 = self.tlo = (0.0,) * 9
        self.rotation = 0.0
        self.plane = 1
        self.feed_mm_min = None
        self.last_cut_line = None
        self.position = None  # machine mm
        self.angles = None  # machine (a, b, c) deg
        self.start = None
        self.first = True
        self.moves = []
        self.started = False

    def fail(self, line, message):
        raise LinuxcncProgramError(self.filename, line, message)

    def begin(self):
        # The tool is where the interpreter starts: program (0, 0, 0) under the offsets the parameter
        # file set at the start (LinuxCNC's gcode module starts at canon position 0).
        xyz, abc, _ = _translated((0.0,) * 9, self.g5x, self.g92, self.rotation, self.tlo)
        self.position, self.angles = xyz, abc
        self.start = xyz
        self.started = True

    def run(self, events):
        for line, kind, *args in events:
            if kind in ('traverse', 'feed', 'arc') and not self.started:
                self.begin()
            getattr(self, '_' + kind)(line, *args)

    def _refuse(self, line, message):
        self.fail(line, message)

    def _feed_rate(self, line, rate):
        self.feed_mm_min = _mm(rate)

    def _modes(self, line, feed_mode, motion_mode):
        # the modes the moves of ``line`` ran in (linuxcnc_child._Canon.next_line)
        if self.last_cut_line != line:
            return
        if feed_mode in NOT_PER_MINUTE:
            self.fail(line, 'only feed in units per minute (G94) is supported (inverse time G93, per revolution G95)')
        if motion_mode in SYNCHED:
            self.fail(line, 'spindle-synchronised motion (G33, G33.1, G76) is not supported')

    def _plane(self, line, plane):
        self.plane = plane

    def _g5x(self, line, p):
        self.g5x = _offsets(p)

    def _g92(self, line, p):
        self.g92 = _offsets(p)

    def _rotation(self, line, theta):
        self.rotation = theta

    def _tool_offset(self, line, p):
        self.tlo = _offsets(p)

    def _check_axes(self, line, abc, uvw):
        if abs(abc[2] - self.angles[2]) > self.g.ZERO_ANGLE_TOL_DEG or abs(abc[2]) > self.g.ZERO_ANGLE_TOL_DEG:
            self.fail(line, 'the C axis (rotation about Z) is not supported: hexa tilts the tool with A and B only')
        if any(abs(q) > 1e-9 for q in uvw):
            self.fail(line, 'U, V, W axes are not supported')

    def _linear(self, line, p, rapid):
        xyz, abc, uvw = _translated(p, self.g5x, self.g92, self.rotation, self.tlo)
        self._check_axes(line, abc, uvw)
        if self.first and rapid:
            # hexa's rule (hexa_cam.gcode): a first move that is a traverse places the tool there
            # at rest; it is the task's start, not a segment.
            self.first = False
            self.position, self.angles = xyz, abc
            self.start = xyz
            return
        self.first = False
        if not rapid:
            self._cutting(line)
        a0, b0 = self.angles[0], self.angles[1]
        if math.dist(self.position, xyz) <= self.g.ZERO_MOVE_TOL_MM:
            if abs(abc[0] - a0) > self.g.ZERO_ANGLE_TOL_DEG or abs(abc[1] - b0) > self.g.ZERO_ANGLE_TOL_DEG:
                self.fail(
                    line,
                    'rotary (A/B) move without a tool-point move: hexa times a segment by its path length, '
                    'so move X, Y or Z with it',
                )
            self.position, self.angles = xyz, abc
            return
        self.moves.append(
            self.g._Move(rapid, xyz, None if rapid else self.feed_mm_min, (a0, abc[0]), (b0, abc[1]), line, 0)
        )
        self.position, self.angles = xyz, abc

    def _cutting(self, line):
        self.last_cut_line = line
        if not self.feed_mm_min:
            self.fail(line, 'feed move at feed rate 0')

    def _traverse(self, line, p):
        self._linear(line, p, True)

    def _feed(self, line, p):
        self._linear(line, p, False)

    def _arc(self, line, p):
        first_end, second_end, first_c, second_c, rotation, axis_end, a, b, c, u, v, w = p
        if self.plane not in _PLANES:
            self.fail(line, f'arcs in the {_PLANE_NAMES.get(self.plane, self.plane)} plane are not supported')
        if self.rotation and self.plane != 1:
            self.fail(line, 'a G18/G19 arc in a coordinate system rotated about Z (G10 L2 R) is in no XY/YZ/ZX plane')
        self.first = False
        self._cutting(line)
        name, (iu, iv), normal = _PLANES[self.plane]
        end = [0.0] * 3
        end[iu], end[iv], end[normal] = first_end, second_end, axis_end
        centre = [0.0] * 3
        centre[iu], centre[iv] = first_c, second_c
        xyz, abc, uvw = _translated((*end, a, b, c, u, v, w), self.g5x, self.g92, self.rotation, self.tlo)
        cxyz, _, _ = _translated((*centre, 0, 0, 0, 0, 0, 0), self.g5x, self.g92, self.rotation, self.tlo)
        self._check_axes(line, abc, uvw)
        cxyz = list(cxyz)
        cxyz[normal] = self.position[normal]  # hexa's arc centre lies in the start's plane
        move = self.g._Move(
            False,
            xyz,
            self.feed_mm_min,
            (self.angles[0], abc[0]),
            (self.angles[1], abc[1]),
            line,
            0,
            center=tuple(cxyz),
            clockwise=rotation < 0,
            plane=name,
            turns=abs(int(rotation)) - 1,
        )
        self.moves.append(move)
        self.position, self.angles = xyz, abc


def linuxcnc_to_document(
    path,
    *,
    ini: str | None = None,
    name: str | None = None,
    rapid_m_min: float | None = None,
    timeout_s: float = TIMEOUT_S,
) -> dict:
    """A program through LinuxCNC's interpreter -> the task document (hexa_cam.document form)."""
    from hexa_cam import gcode as hexa_gcode

    filename = str(path)
    rapid = hexa_gcode.RAPID_M_MIN if rapid_m_min is None else float(rapid_m_min)
    run = interpret(path, ini=ini, timeout_s=timeout_s)
    translator = _Translator(filename)
    translator.run(run['events'])  # the moves up to a refusal are checked first: hexa's reasons come first
    if run['error']:
        # line 0: before the program's first line (the INI's set-up, a start-up code)
        raise LinuxcncProgramError(filename, run['line'] or None, run['message'] or f'error {run["result"]}')
    if translator.position is None or not translator.moves:
        last = run['events'][-1][0] if run['events'] else None
        raise LinuxcncProgramError(filename, last, 'program has no move (the task needs at least one segment)')
    if not any(not mv.rapid for mv in translator.moves):
        last = translator.moves[-1].line
        raise LinuxcncProgramError(filename, last, 'program has no feed move (G1, G2, G3): only rapids')
    return hexa_gcode._document(
        translator.moves, translator.start, name or hexa_gcode._task_name(filename), filename, rapid
    )


def load_linuxcnc(
    path,
    *,
    ini: str | None = None,
    name: str | None = None,
    rapid_m_min: float | None = None,
    timeout_s: float = TIMEOUT_S,
):
    """A program through LinuxCNC's interpreter -> Task (what load_task does for interpreter='linuxcnc')."""
    from hexa_cam.motion import task_from_document

    doc = linuxcnc_to_document(path, ini=ini, name=name, rapid_m_min=rapid_m_min, timeout_s=timeout_s)
    try:
        return task_from_document(doc, source=str(path))
    except TaskError as exc:
        # What only the task sees (a segment too short for its ramps): at the program line of the segment.
        segment = exc.segment
        message = exc.message if exc.message is not None else str(exc)
        if segment is not None and segment < len(doc['segments']):
            line = int(doc['segments'][segment]['source'].rpartition(':')[2])
            raise LinuxcncProgramError(str(path), line, message) from None
        raise LinuxcncProgramError(str(path), None, message) from None
