"""G-code front end: an RS-274/NGC milling program becomes the task document of docs/task-format.md.

The program is interpreted the way LinuxCNC reads a block (modal groups, order of execution
within a line), every length is converted to millimetres, every feed to m/min, and the
result is the same plain mapping the YAML loader produces; `hexa_cam.motion` builds the Task.
What is supported, and how, is described in docs/gcode.md.

One concept, the interpreter of one block language, over 600 lines: the code tables say what
each word means and the interpreter's steps (words of a line, modal groups, order of execution,
motion) check each word where it stands, so that every error names its line and column; a split
would separate a check from the table or the step it belongs to.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path

from hexa_cam import document, paths
from hexa_cam.exceptions import GcodeError, TaskError
from hexa_cam.motion import task_from_document

MM_PER_INCH = 25.4
# Centre-form arcs: start and end radii may differ by this much (after unit conversion),
# the tolerance G-code controllers accept and the one hexa_cam.paths enforces (0.002 mm).
ARC_END_TOL_MM = paths.ARC_END_TOL_MM
# R-form arcs: a chord may exceed the diameter by this much before it is an error
# (within it the arc is taken as a half circle, as hexa_cam.paths does).
ARC_RADIUS_TOL_MM = paths.ARC_END_TOL_MM
# A centre-form arc whose in-plane end is this close to its start is a full circle (the end is
# snapped onto the start); hexa_cam.paths draws the same line.
FULL_CIRCLE_TOL_MM = paths.ARC_END_TOL_MM
# The task document's limits (hexa_cam.document), checked here too so that the error points at the
# G-code word rather than at a document field.
# A move shorter than this does not move the tool: it is dropped (and reported).
ZERO_MOVE_TOL_MM = document.MIN_SEGMENT_MM
# Feedrate of G0 rapids unless the caller gives one.
RAPID_M_MIN = document.RAPID_M_MIN_DEFAULT
MAX_COORD_MM = document.MAX_COORD_MM
MIN_FEED_M_MIN, MAX_FEED_M_MIN = document.MIN_FEED_M_MIN, document.MAX_FEED_M_MIN
MAX_ANGLE_DEG = document.MAX_ANGLE_DEG
# Arc P word: number of turns, P - 1 extra full turns in the document.
MAX_TURNS = document.MAX_TURNS + 1
# A rotary move smaller than this (degrees) is no orientation change.
ZERO_ANGLE_TOL_DEG = 1e-12
# No G-code number is meaningful beyond this magnitude; larger ones are typing errors.
MAX_NUMBER = 1e9

_NUMBER = re.compile(r'[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)\Z')
_NUMBER_CHARS = frozenset('+-.0123456789')
_WHITESPACE = frozenset(' \t\r\f\v')
_AXES = ('X', 'Y', 'Z')
_ROTARY = ('A', 'B')
_VALUE_LETTERS = frozenset('FSTPQRIJKXYZAB')

# Planes: (document name, in-plane axis indices (u, v) with u x v = +normal, normal index,
# centre-offset letters for u and v). Angles run from u towards v, so G3 (ccw seen from +normal)
# is a positive turn in (u, v) in every plane.
_PLANES = {
    'G17': ('xy', (0, 1), 2, ('I', 'J')),
    'G18': ('zx', (2, 0), 1, ('K', 'I')),
    'G19': ('yz', (1, 2), 0, ('J', 'K')),
}

# Supported G codes: code -> (modal group, what it sets). Group 'non_modal' is group 0.
_G_CODES = {
    'G0': ('motion', 'rapid'),
    'G1': ('motion', 'linear feed'),
    'G2': ('motion', 'clockwise arc'),
    'G3': ('motion', 'counter-clockwise arc'),
    'G80': ('motion', 'motion mode cancelled'),
    'G4': ('non_modal', 'dwell'),
    'G17': ('plane', 'XY plane'),
    'G18': ('plane', 'ZX plane'),
    'G19': ('plane', 'YZ plane'),
    'G20': ('units', 'inch'),
    'G21': ('units', 'millimetre'),
    'G90': ('distance', 'absolute distances'),
    'G91': ('distance', 'incremental distances'),
    'G90.1': ('arc_distance', 'absolute arc centres (I J K)'),
    'G91.1': ('arc_distance', 'incremental arc centres (I J K)'),
    'G94': ('feed_mode', 'feed in units per minute'),
    'G40': ('cutter_comp', 'cutter radius compensation off'),
    'G49': ('tool_length', 'tool length offset off'),
    'G54': ('work_offset', 'work coordinate system 1 (no offset)'),
    'G61': ('path_control', 'exact path'),
    'G61.1': ('path_control', 'exact stop'),
    'G64': ('path_control', 'path blending'),
    'G96': ('spindle_mode', 'constant surface speed'),
    'G97': ('spindle_mode', 'spindle RPM mode'),
    'G98': ('retract', 'canned-cycle retract to initial level'),
    'G99': ('retract', 'canned-cycle retract to R level'),
}
# Codes a controller knows but hexa does not simulate, with the reason given to the user.
_G_UNSUPPORTED = {
    **{f'G{c}': 'homing and machine-coordinate moves are not supported' for c in ('28', '28.1', '30', '30.1', '53')},
    **{f'G{c}': 'coordinate offsets are not supported' for c in ('10', '52', '92', '92.1', '92.2', '92.3')},
    **{
        f'G{c}': 'work offsets other than G54 are not supported'
        for c in ('55', '56', '57', '58', '59', '59.1', '59.2', '59.3')
    },
    **{f'G{c}': 'cutter radius compensation is not supported' for c in ('41', '41.1', '42', '42.1')},
    **{
        f'G{c}': 'tool length offsets are not supported (the tool point is the platform origin)'
        for c in ('43', '43.1', '43.2')
    },
    **{f'G{c}': 'only feed in units per minute (G94) is supported' for c in ('93', '95')},
    **{
        f'G{c}': 'canned cycles are not supported'
        for c in ('73', '74', '76', '81', '82', '83', '84', '85', '86', '87', '88', '89')
    },
    **{f'G{c}': 'probing is not supported' for c in ('38.2', '38.3', '38.4', '38.5')},
    **{f'G{c}': 'spindle-synchronised motion is not supported' for c in ('33', '33.1')},
    'G5': 'splines (G5) are not supported',
    'G5.1': 'splines (G5.1) are not supported',
    'G5.2': 'NURBS (G5.2) are not supported',
    'G7': 'lathe diameter mode is not supported',
    'G8': 'lathe radius mode is not supported',
    'G17.1': 'only the G17, G18 and G19 planes are supported',
    'G18.1': 'only the G17, G18 and G19 planes are supported',
    'G19.1': 'only the G17, G18 and G19 planes are supported',
}
_M_CODES = {
    0: ('stop', 'program pause'),
    1: ('stop', 'optional program pause'),
    2: ('stop', 'program end'),
    30: ('stop', 'program end'),
    3: ('spindle', 'spindle on clockwise'),
    4: ('spindle', 'spindle on counter-clockwise'),
    5: ('spindle', 'spindle stop'),
    6: ('tool_change', 'tool change'),
    7: ('coolant', 'mist coolant on'),
    8: ('coolant', 'flood coolant on'),
    9: ('coolant', 'coolant off'),
    48: ('override', 'feed and speed overrides enabled'),
    49: ('override', 'feed and speed overrides disabled'),
}


@dataclass(frozen=True)
class ReportEntry:
    """One accepted word that does not become a segment, or one event of the interpretation."""

    line: int
    column: int
    word: str  # as written (upper-cased), e.g. 'S12000', 'M3', 'G20', 'G4'
    kind: str  # 'word' (accepted, not simulated), 'mode' (modal state), 'start', 'skip', 'end'
    note: str


@dataclass
class GcodeReport:
    """What the front end did with the program besides making segments."""

    filename: str
    entries: list[ReportEntry] = field(default_factory=list)
    start_mm: tuple[float, float, float] | None = None
    rapid_m_min: float = RAPID_M_MIN
    end_line: int | None = None  # line of M2/M30 or closing '%'; None: ran to end of file
    lines_not_executed: int = 0  # non-blank lines after the end
    segment_positions: list[tuple[int, int]] = field(default_factory=list)  # (line, column) per segment

    def kind(self, kind: str) -> list[ReportEntry]:
        return [e for e in self.entries if e.kind == kind]

    def words(self) -> list[str]:
        return [e.word for e in self.entries]

    def __str__(self):
        return '\n'.join(f'{self.filename}:{e.line}:{e.column}: {e.word}: {e.note}' for e in self.entries)


@dataclass(frozen=True)
class _Word:
    letter: str
    value: float
    text: str  # letter + number as written
    column: int


@dataclass
class _Move:
    rapid: bool
    end: tuple
    feed_mm_min: float | None
    a_deg: tuple
    b_deg: tuple
    line: int
    column: int
    center: tuple | None = None  # arcs only
    clockwise: bool = False
    plane: str = 'xy'
    turns: int = 0
    path_control: dict | None = None  # the G61/G61.1/G64 mode in effect (None: none given)


def _code_key(letter: str, value: float) -> str | None:
    """'G1' for G1, G01 and G1.0; 'G90.1'; None when the number is not a code."""
    tenths = round(value * 10)
    if value < 0 or abs(value * 10 - tenths) > 1e-6:
        return None
    return f'{letter}{tenths // 10}' + (f'.{tenths % 10}' if tenths % 10 else '')


class _Interpreter:
    """Executes a program line by line, collecting moves and report entries."""

    def __init__(self, text: str, filename: str):
        self.filename = filename
        self.lines = text.split('\n')
        self.report = GcodeReport(filename)
        self.moves: list[_Move] = []
        self.unit_mm = 1.0
        self.plane = 'G17'
        self.incremental = False
        self.arc_incremental = True
        self.motion: str | None = None
        self.feed_mm_min: float | None = None
        self.path_control: dict | None = None
        self.position: tuple | None = None
        self.a_deg = 0.0
        self.b_deg = 0.0
        self.percent_open = False
        self.seen_code = False

    # -- errors and reporting -------------------------------------------------------------

    def error(self, line: int, column: int, message: str):
        raise GcodeError(self.filename, line, column, message)

    def note(self, line, word: _Word, kind, note):
        self.report.entries.append(ReportEntry(line, word.column, word.text, kind, note))

    # -- lexical level ---------------------------------------------------------------------

    def tokenize(self, raw: str, lineno: int) -> tuple[list[_Word], int | None, bool]:
        """Words of one line; whitespace is insignificant outside comments (RS-274/NGC)."""
        chars = []
        i, n = 0, len(raw)
        while i < n:
            c = raw[i]
            if c == '(':
                j = i + 1
                while j < n and raw[j] not in '()':
                    j += 1
                if j == n:
                    self.error(lineno, i + 1, "unbalanced '(': comment not closed on this line")
                if raw[j] == '(':
                    self.error(lineno, j + 1, "'(' inside a comment: comments do not nest")
                i = j + 1
                continue
            if c == ')':
                self.error(lineno, i + 1, "unbalanced ')': no comment is open")
            if c == ';':
                break
            if c not in _WHITESPACE:
                chars.append((c, i + 1))
            i += 1
        block_delete = chars[0][1] if chars and chars[0][0] == '/' else None  # its column
        if block_delete:
            chars = chars[1:]
        if len(chars) == 1 and chars[0][0] == '%' and not block_delete:
            return [], None, True
        words = []
        k = 0
        while k < len(chars):
            c, col = chars[k]
            letter = c.upper()
            if not (c.isascii() and c.isalpha()):
                if c == '#':
                    why = "parameters ('#') are not supported"
                elif c == '[':
                    why = "expressions ('[...]') are not supported"
                elif c in _NUMBER_CHARS:
                    why = f"number without a letter ('{c}')"
                elif c == '%':
                    why = "'%' must stand alone on its line"
                elif c == '/':
                    why = "'/' (block delete) is only allowed at the start of a line"
                else:
                    why = f'unexpected character {c!r} (U+{ord(c):04X})'
                self.error(lineno, col, why)
            if letter == 'O':
                self.error(lineno, col, 'O words (subroutines, loops) are not supported')
            k += 1
            start = k
            while k < len(chars) and chars[k][0] in _NUMBER_CHARS:
                k += 1
            number = ''.join(ch for ch, _ in chars[start:k])
            if not number and k < len(chars) and chars[k][0] in '#[':
                self.error(
                    lineno,
                    chars[k][1],
                    "parameters ('#') are not supported"
                    if chars[k][0] == '#'
                    else "expressions ('[...]') are not supported",
                )
            if not number:
                self.error(lineno, col, f'letter {letter} without a number')
            if not _NUMBER.match(number):
                self.error(lineno, col, f"bad number '{number}' after {letter}")
            value = float(number)
            if abs(value) > MAX_NUMBER:
                self.error(lineno, col, f"number '{number}' after {letter} is too large (limit {MAX_NUMBER:g})")
            words.append(_Word(letter, value, letter + number, col))
        return words, block_delete, False

    # -- one line --------------------------------------------------------------------------

    def run(self):
        for index, raw in enumerate(self.lines):
            lineno = index + 1
            words, block_delete, percent = self.tokenize(raw, lineno)
            if percent:
                if not self.percent_open and not self.seen_code:
                    self.percent_open = True
                    continue
                self.finish(lineno, index, 1, '%', 'program end (closing %)')
                return
            if block_delete:
                self.report.entries.append(
                    ReportEntry(lineno, block_delete, '/', 'word', 'block delete switch is off: the line is executed')
                )
            if not words:
                continue
            self.seen_code = True
            stop = self.execute(words, lineno)
            if stop is not None:
                self.finish(
                    lineno,
                    index,
                    stop.column,
                    stop.text,
                    f'{_M_CODES[int(stop.value)][1]}: nothing after this line is executed',
                )
                return

    def finish(self, lineno, index, column, word, note):
        self.report.end_line = lineno
        rest = [ln for ln in self.lines[index + 1 :] if ln.strip() not in ('', '%')]
        self.report.lines_not_executed = len(rest)
        if rest:
            note += f' ({len(rest)} non-blank line(s) after it ignored)'
        self.report.entries.append(ReportEntry(lineno, column, word, 'end', note))

    def classify(self, words, lineno):
        """Split a line into its G codes per group, M codes per group and value words."""
        g_by_group: dict[str, tuple[str, _Word]] = {}
        m_by_group: dict[str, tuple[int, _Word]] = {}
        values: dict[str, _Word] = {}
        for position, w in enumerate(words):
            if w.letter == 'N':
                if position != 0:
                    self.error(lineno, w.column, 'N line number must be the first word of the line')
                if not re.fullmatch(r'\d+', w.text[1:]):
                    self.error(lineno, w.column, f'line number {w.text} must be a non-negative integer')
                continue
            if w.letter == 'G':
                key = _code_key('G', w.value)
                if key in _G_UNSUPPORTED:
                    self.error(lineno, w.column, f'{key}: {_G_UNSUPPORTED[key]}')
                if key not in _G_CODES:
                    self.error(lineno, w.column, f'unknown G code {w.text}')
                self.claim(g_by_group, _G_CODES[key][0], key, w, lineno)
            elif w.letter == 'M':
                key = _code_key('M', w.value)
                code = int(key[1:]) if key is not None and '.' not in key else None
                if code not in _M_CODES:
                    self.error(lineno, w.column, f'unknown or unsupported M code {w.text}')
                self.claim(m_by_group, _M_CODES[code][0], code, w, lineno)
            elif w.letter in _VALUE_LETTERS:
                if w.letter in values:
                    self.error(lineno, w.column, f'{w.letter} word repeated on one line')
                values[w.letter] = w
            elif w.letter in 'CUVW':
                self.error(lineno, w.column, f'{w.letter} axis is not supported (axes: X Y Z and rotary A B)')
            else:
                self.error(lineno, w.column, f'{w.letter} word is not supported')
        return g_by_group, m_by_group, values

    def execute(self, words, lineno) -> _Word | None:
        """Run one line in RS-274/NGC order; returns the M2/M30 word when it ends the program."""
        g, m, v = self.classify(words, lineno)
        motion_word = g.get('motion')
        axis_words = [w for w in words if w.letter in _AXES + _ROTARY]
        motion = motion_word[0] if motion_word else (self.motion if axis_words else None)
        arc = motion in ('G2', 'G3')
        plane = g['plane'][0] if 'plane' in g else self.plane
        self.check_usage(g, v, motion, arc, plane, lineno)
        unit_mm = (MM_PER_INCH if g['units'][0] == 'G20' else 1.0) if 'units' in g else self.unit_mm

        # 1. feed rate (read in the units this line ends up in), spindle speed, tool
        if 'F' in v:
            w = v['F']
            if w.value <= 0:
                self.error(lineno, w.column, f'feed rate {w.text} must be positive')
            feed = w.value * unit_mm
            if not MIN_FEED_M_MIN <= feed / 1000.0 <= MAX_FEED_M_MIN:
                self.error(
                    lineno,
                    w.column,
                    f'feed rate {w.text} is {feed / 1000.0:g} m/min, outside '
                    f'[{MIN_FEED_M_MIN:g}, {MAX_FEED_M_MIN:g}] m/min',
                )
            self.feed_mm_min = feed
        if 'S' in v:
            w = v['S']
            if w.value < 0:
                self.error(lineno, w.column, f'spindle speed {w.text} must not be negative')
            self.note(lineno, w, 'word', 'spindle speed (spindle not simulated)')
        for letter in _ROTARY:
            if letter in v and abs(v[letter].value) > MAX_ANGLE_DEG:
                self.error(
                    lineno, v[letter].column, f'rotary angle {v[letter].text} is beyond ±{MAX_ANGLE_DEG:g} degrees'
                )
        if 'T' in v:
            w = v['T']
            if w.value < 0 or w.value != int(w.value):
                self.error(lineno, w.column, f'tool number {w.text} must be a non-negative integer')
            self.note(lineno, w, 'word', 'tool selection (tools not simulated)')
        # 2. M codes that do not stop the program
        for group in ('tool_change', 'spindle', 'coolant', 'override'):
            if group in m:
                code, w = m[group]
                self.note(lineno, w, 'word', f'{_M_CODES[code][1]} (not simulated)')
        # 3. dwell
        if 'non_modal' in g:
            key, w = g['non_modal']
            if 'P' not in v:
                self.error(lineno, w.column, 'G4 dwell needs a P word (seconds)')
            if v['P'].value < 0:
                self.error(lineno, v['P'].column, f'dwell time {v["P"].text} must not be negative')
            self.note(lineno, w, 'word', f'dwell {v["P"].value:g} s (not simulated: the task has no dwell)')
        # 4. modal settings, in NGC order
        for group in (
            'feed_mode',
            'plane',
            'units',
            'cutter_comp',
            'tool_length',
            'work_offset',
            'path_control',
            'spindle_mode',
            'distance',
            'arc_distance',
            'retract',
        ):
            if group in g:
                self.set_mode(group, *g[group], v, lineno, unit_mm)
        # 5. motion
        if motion_word:
            key, w = motion_word
            if key == 'G80':
                if axis_words:
                    self.error(lineno, axis_words[0].column, 'axis words with G80 (no motion mode)')
                self.note(lineno, w, 'mode', 'motion mode cancelled')
            self.motion = key if key != 'G80' else None
        # A G2/G3 with a centre but no axis word is a full circle at the current point.
        if axis_words or (arc and motion_word and any(c in v for c in 'IJKR')):
            if motion is None:
                self.error(
                    lineno, axis_words[0].column, 'axis words with no motion mode in effect (give G0, G1, G2 or G3)'
                )
            anchor = motion_word[1] if motion_word else axis_words[0]
            self.move(motion, v, lineno, anchor)
        # 6. program stop / end
        if 'stop' in m:
            code, w = m['stop']
            if code in (2, 30):
                return w
            self.note(lineno, w, 'word', f'{_M_CODES[code][1]} (the simulation does not pause)')
        return None

    def claim(self, by_group: dict, group: str, code, w: _Word, lineno: int):
        """Code ``code`` (word w) takes its modal group for this line; a line holds one code per group."""
        if group in by_group:
            other = by_group[group][1]
            self.error(lineno, w.column, f'{w.text} and {other.text} are in the same modal group ({group})')
        by_group[group] = (code, w)

    def check_usage(self, g, v, motion, arc, plane, lineno):
        """Words that no command on the line uses are errors, as on a controller."""
        centre_letters = _PLANES[plane][3]
        for letter in 'IJK':
            if letter in v:
                if not arc:
                    self.error(lineno, v[letter].column, f'{letter} word with no G2/G3 arc on this line')
                if letter not in centre_letters:
                    self.error(
                        lineno,
                        v[letter].column,
                        f'{letter} word is not used by an arc in the {_PLANES[plane][0].upper()} plane '
                        f'({plane}: use {" and ".join(centre_letters)})',
                    )
        if 'R' in v and not arc:
            self.error(lineno, v['R'].column, 'R word with no G2/G3 arc on this line')
        if 'R' in v and any(c in v for c in centre_letters):
            self.error(lineno, v['R'].column, 'arc given both R and a centre (I J K): use one form')
        if 'P' in v:
            users = [k for k in ('non_modal', 'path_control') if k in g] + (['arc'] if arc else [])
            if 'path_control' in g and g['path_control'][0] != 'G64':
                users.remove('path_control')
            if not users:
                self.error(
                    lineno, v['P'].column, 'P word not used by any command on this line (P goes with G4, G64 or an arc)'
                )
            if len(users) > 1:
                self.error(
                    lineno,
                    v['P'].column,
                    'P word claimed by two commands on this line (G4, G64, arc): put them on separate lines',
                )
        if 'Q' in v and not ('path_control' in g and g['path_control'][0] == 'G64'):
            self.error(lineno, v['Q'].column, 'Q word not used by any command on this line (Q goes with G64)')

    def set_mode(self, group, key, w, v, lineno, unit_mm=1.0):
        what = _G_CODES[key][1]
        if group == 'plane':
            changed = key != self.plane
            self.plane = key
        elif group == 'units':
            unit = MM_PER_INCH if key == 'G20' else 1.0
            changed = unit != self.unit_mm
            self.unit_mm = unit
        elif group == 'distance':
            changed = (key == 'G91') != self.incremental
            self.incremental = key == 'G91'
        elif group == 'feed_mode':
            changed = False  # G94 is the only feed mode hexa has
        elif group == 'arc_distance':
            changed = (key == 'G91.1') != self.arc_incremental
            self.arc_incremental = key == 'G91.1'
        else:
            changed = None
        if group == 'path_control':
            tol = f', P{v["P"].value:g}' if key == 'G64' and 'P' in v else ''
            tol += f', Q{v["Q"].value:g}' if key == 'G64' and 'Q' in v else ''
            what += f'{tol} (carried on the segments for a CNC mimic; the task timing stops at corners)'
            mode = {'G61': 'exact_path', 'G61.1': 'exact_stop', 'G64': 'blend'}[key]
            control = {'mode': mode}
            for letter, name in (('P', 'tolerance'), ('Q', 'naive_tolerance')):
                if key == 'G64' and letter in v:
                    if v[letter].value < 0:
                        self.error(
                            lineno, v[letter].column, f'G64 {v[letter].text}: the tolerance must not be negative'
                        )
                    control[name] = v[letter].value * unit_mm
            self.path_control = control
        elif changed is None:
            what += ' (no effect in hexa)'
        elif not changed:
            what += ' (already in effect)'
        self.note(lineno, w, 'mode', what)

    # -- motion ----------------------------------------------------------------------------

    def move(self, motion, v, lineno, anchor):
        u = self.unit_mm
        if self.position is None:
            missing = [a for a in _AXES if a not in v]
            if motion != 'G0' or missing or self.incremental:
                self.error(
                    lineno,
                    anchor.column,
                    'the first move must be a G0 with X, Y and Z in absolute distance mode (G90): '
                    'it places the tool at the start point',
                )
            start = tuple(v[a].value * u for a in _AXES)
            self.check_coords(start, lineno, anchor)
            self.a_deg = v['A'].value if 'A' in v else 0.0
            self.b_deg = v['B'].value if 'B' in v else 0.0
            self.position = start
            self.report.start_mm = start
            self.report.entries.append(
                ReportEntry(
                    lineno,
                    anchor.column,
                    anchor.text,
                    'start',
                    'start point [{:g}, {:g}, {:g}] mm (the tool is placed there at rest)'.format(*start),
                )
            )
            return
        end = []
        for i, a in enumerate(_AXES):
            if a not in v:
                end.append(self.position[i])
            elif self.incremental:
                end.append(self.position[i] + v[a].value * u)
            else:
                end.append(v[a].value * u)
        a1, b1 = (self.rotary(v, letter, current, lineno) for letter, current in (('A', self.a_deg), ('B', self.b_deg)))
        end = tuple(end)
        self.check_coords(end, lineno, anchor)
        rapid = motion == 'G0'
        if not rapid and self.feed_mm_min is None:
            self.error(lineno, anchor.column, f'{motion} needs a feed rate: no F word given yet')
        new = _Move(
            rapid, end, None if rapid else self.feed_mm_min, (self.a_deg, a1), (self.b_deg, b1), lineno, anchor.column
        )
        new.path_control = self.path_control
        if motion in ('G2', 'G3'):
            self.arc(new, motion == 'G2', v, lineno, anchor)
        elif math.dist(self.position, end) <= ZERO_MOVE_TOL_MM:
            if abs(a1 - self.a_deg) > ZERO_ANGLE_TOL_DEG or abs(b1 - self.b_deg) > ZERO_ANGLE_TOL_DEG:
                self.error(
                    lineno,
                    anchor.column,
                    'rotary (A/B) move without a tool-point move: hexa times '
                    'a segment by its path length, so move X, Y or Z with it',
                )
            self.report.entries.append(
                ReportEntry(lineno, anchor.column, anchor.text, 'skip', 'zero-length move dropped')
            )
            self.position = end
            return
        self.moves.append(new)
        self.position = end
        self.a_deg, self.b_deg = a1, b1

    def rotary(self, v, letter, current, lineno):
        """Target angle (degrees) of rotary axis A or B; G90/G91 apply to it as to X Y Z."""
        if letter not in v:
            return current
        angle = current + v[letter].value if self.incremental else v[letter].value
        if abs(angle) > MAX_ANGLE_DEG:
            self.error(
                lineno,
                v[letter].column,
                f'rotary axis {letter} would reach {angle:g} degrees, beyond ±{MAX_ANGLE_DEG:g}',
            )
        return angle

    def check_coords(self, point, lineno, anchor):
        if any(abs(c) > MAX_COORD_MM for c in point):
            self.error(lineno, anchor.column, f'coordinate beyond ±{MAX_COORD_MM:g} mm')

    def arc(self, new: _Move, clockwise, v, lineno, anchor):
        name, (iu, iv), normal, (lu, lv) = _PLANES[self.plane]
        start, end = self.position, list(new.end)
        su, sv, eu, ev = start[iu], start[iv], end[iu], end[iv]
        turns = 1
        if 'P' in v:
            p = v['P']
            if p.value != int(p.value) or not 1 <= p.value <= MAX_TURNS:
                self.error(lineno, p.column, f'arc turns {p.text} must be an integer from 1 to {MAX_TURNS}')
            turns = int(p.value)
        chord = math.hypot(eu - su, ev - sv)
        if 'R' in v:
            r = v['R']
            radius = r.value * self.unit_mm
            if chord <= FULL_CIRCLE_TOL_MM:
                self.error(
                    lineno,
                    r.column,
                    'R-form arc ending at its start point: a full circle needs the centre form (I J K)',
                )
            if abs(radius) < chord / 2 - ARC_RADIUS_TOL_MM:
                self.error(
                    lineno,
                    r.column,
                    f'arc radius {abs(radius):.4f} mm is too small for the chord '
                    f'of {chord:.4f} mm (tolerance {ARC_RADIUS_TOL_MM} mm)',
                )
            h = math.sqrt(max(radius * radius - chord * chord / 4, 0.0))
            # The centre is left of the chord for a ccw arc of at most 180 deg; cw or R < 0 flips it.
            side = (1.0 if not clockwise else -1.0) * (1.0 if radius > 0 else -1.0)
            cu = (su + eu) / 2 - side * h * (ev - sv) / chord
            cv = (sv + ev) / 2 + side * h * (eu - su) / chord
        else:
            if lu not in v and lv not in v:
                self.error(
                    lineno,
                    anchor.column,
                    f'arc without a centre: give {lu} and/or {lv} ({_PLANES[self.plane][0].upper()} plane) or R',
                )
            if self.arc_incremental:
                cu = su + (v[lu].value * self.unit_mm if lu in v else 0.0)
                cv = sv + (v[lv].value * self.unit_mm if lv in v else 0.0)
            else:
                for letter in (lu, lv):
                    if letter not in v:
                        self.error(lineno, anchor.column, f'absolute arc centre (G90.1) needs both {lu} and {lv}')
                cu, cv = v[lu].value * self.unit_mm, v[lv].value * self.unit_mm
            r0 = math.hypot(su - cu, sv - cv)
            r1 = math.hypot(eu - cu, ev - cv)
            if r0 <= ZERO_MOVE_TOL_MM:
                self.error(lineno, anchor.column, 'arc of zero radius: its centre is its start point')
            if abs(r1 - r0) > ARC_END_TOL_MM:
                self.error(
                    lineno,
                    anchor.column,
                    f'arc end point is not on its circle: radius {r0:.4f} mm at the start, {r1:.4f} mm '
                    f'at the end (they differ by {abs(r1 - r0):.4f} mm; tolerance {ARC_END_TOL_MM} mm)',
                )
            if chord <= FULL_CIRCLE_TOL_MM:
                end[iu], end[iv] = su, sv
        centre = [0.0, 0.0, 0.0]
        centre[iu], centre[iv], centre[normal] = cu, cv, start[normal]
        self.check_coords(centre, lineno, anchor)
        new.end = tuple(end)
        new.center = tuple(centre)
        new.clockwise = clockwise
        new.plane = name
        new.turns = turns - 1


def _document(moves: list[_Move], start, name: str, filename: str, rapid_m_min: float) -> dict:
    cutting = [mv.feed_mm_min / 1000.0 for mv in moves if not mv.rapid]
    feed_m_min = cutting[0] if cutting else rapid_m_min
    segments = []
    for mv in moves:
        if mv.center is None:
            seg = {'line': {'to': list(mv.end)}}
        else:
            geometry = {
                'to': list(mv.end),
                'center': list(mv.center),
                'direction': 'cw' if mv.clockwise else 'ccw',
                'plane': mv.plane,
            }
            if mv.turns:
                geometry['turns'] = mv.turns
            seg = {'arc': geometry}
        if mv.rapid:
            seg['rapid'] = True
        elif mv.feed_mm_min / 1000.0 != feed_m_min:
            seg['feed_m_min'] = mv.feed_mm_min / 1000.0
        # The default orientation (+z, R = I) is A = B = 0: only a tilted segment needs to say where it is.
        if any(x != 0.0 for x in mv.a_deg + mv.b_deg):
            seg['orientation'] = {'type': 'rotary', 'a_deg': list(mv.a_deg), 'b_deg': list(mv.b_deg)}
        if mv.path_control is not None:
            seg['path_control'] = dict(mv.path_control)
        seg['source'] = f'{filename}:{mv.line}'
        segments.append(seg)
    return {
        'name': name,
        'units': 'mm',
        'feed_m_min': feed_m_min,
        'rapid_m_min': rapid_m_min,
        'start': list(start),
        'segments': segments,
    }


def _task_name(filename: str) -> str:
    stem = Path(filename).stem if filename and not filename.startswith('<') else ''
    return stem or 'task'


def gcode_to_document(
    text: str, filename: str = '<string>', *, name: str | None = None, rapid_m_min: float = RAPID_M_MIN
) -> tuple[dict, GcodeReport]:
    """Translate a G-code program into a task document (docs/task-format.md) and a report.

    Raises GcodeError (`file:line:column: message`) for anything malformed or unsupported.
    """
    if not isinstance(text, str):
        raise GcodeError(filename, None, None, f'expected program text, got {type(text).__name__}')
    if not (isinstance(rapid_m_min, (int, float)) and 0 < rapid_m_min <= MAX_FEED_M_MIN):
        raise GcodeError(filename, None, None, f'rapid_m_min must be in (0, {MAX_FEED_M_MIN:g}] m/min')
    run = _Interpreter(text, filename)
    run.run()
    run.report.entries.sort(key=lambda e: (e.line, e.column))
    if run.position is None:
        last = run.report.end_line or len(text.rstrip('\n').split('\n'))
        raise GcodeError(filename, last, 1, 'program has no motion: it needs a G0 to its start point and moves')
    if not run.moves:
        first = run.report.kind('start')[0]
        raise GcodeError(
            filename,
            first.line,
            first.column,
            'program has no move after the initial G0 (the task needs at least one segment)',
        )
    run.report.rapid_m_min = float(rapid_m_min)
    run.report.segment_positions = [(mv.line, mv.column) for mv in run.moves]
    doc = _document(run.moves, run.report.start_mm, name or _task_name(filename), filename, float(rapid_m_min))
    return doc, run.report


def parse_gcode(text: str, filename: str = '<string>', *, name: str | None = None, rapid_m_min: float = RAPID_M_MIN):
    """G-code program text -> Task."""
    doc, report = gcode_to_document(text, filename, name=name, rapid_m_min=rapid_m_min)
    return _build(doc, report, filename)


def load_gcode(path, *, name: str | None = None, rapid_m_min: float = RAPID_M_MIN):
    """A .nc/.ngc/.gcode/.tap file -> Task (what load_task uses for G-code files)."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise GcodeError(str(path), None, None, f'cannot read the program: {exc.strerror or exc}') from None
    # G-code is ASCII; a stray byte becomes U+FFFD, an error where it matters (outside comments).
    text = data.decode('utf-8', errors='replace')
    return parse_gcode(text, str(path), name=name, rapid_m_min=rapid_m_min)


def _build(doc: dict, report: GcodeReport, filename: str):
    try:
        return task_from_document(doc, source=filename)
    except GcodeError:
        raise
    except TaskError as exc:
        # What only the task can see (e.g. a segment too short for its ramps): point at the G-code line
        # of the document segment the error is at (its structured location; one segment per move).
        message = exc.message if exc.message is not None else str(exc)
        segment = exc.segment
        if segment is not None and segment < len(report.segment_positions):
            line, column = report.segment_positions[segment]
            raise GcodeError(filename, line, column, message) from None
        raise GcodeError(filename, None, None, message) from None
