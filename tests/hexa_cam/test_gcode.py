"""G-code front end: programs against hand-written YAML twins, the report, and exact error lines."""

import math
import pickle
from pathlib import Path

import numpy as np
import pytest
import yaml
from numpy.testing import assert_allclose

from hexa_cam import gcode
from hexa_cam.exceptions import GcodeError
from hexa_cam.gcode import gcode_to_document, load_gcode, parse_gcode
from hexa_cam.task import load_task, task_from_document

PROGRAMS = Path(__file__).parent / 'programs'
NAMES = sorted(p.stem for p in PROGRAMS.glob('*.nc'))
TOL_MM = 1e-9

# --------------------------------------------------------------------------------- documents


def semantic(doc):
    """What a document means, independent of how it is written: lengths in mm, every segment with its
    effective feed, turns and orientation spelled out, 'source' (a message aid) left out."""
    scale = 25.4 if doc.get('units', 'mm') == 'inch' else 1.0
    segments = []
    for seg in doc['segments']:
        (kind,) = [k for k in seg if k in ('line', 'arc')]
        geometry = {k: (np.asarray(v, float) * scale if k in ('to', 'center') else v) for k, v in seg[kind].items()}
        if kind == 'arc':
            geometry.setdefault('turns', 0)
            geometry.setdefault('direction', 'ccw')
            geometry.setdefault('plane', 'xy')
        rapid = seg.get('rapid', False)
        feed = seg.get('feed_m_min', doc.get('rapid_m_min', 60.0) if rapid else doc['feed_m_min'])
        orientation = seg.get('orientation', {'type': 'rotary', 'a_deg': [0, 0], 'b_deg': [0, 0]})
        segments.append(
            {'kind': kind, 'geometry': geometry, 'rapid': rapid, 'feed_m_min': feed, 'orientation': orientation}
        )
    return {
        'name': doc['name'],
        'start': np.asarray(doc['start'], float) * scale,
        'rapid_m_min': doc.get('rapid_m_min', 60.0),
        'segments': segments,
    }


def assert_same(a, b, path='doc'):
    if isinstance(a, dict):
        assert isinstance(b, dict) and sorted(a) == sorted(b), f'{path}: keys {sorted(a)} != {sorted(b)}'
        for k in a:
            assert_same(a[k], b[k], f'{path}.{k}')
    elif isinstance(a, (list, tuple)) and not all(isinstance(x, (int, float)) for x in a):
        assert len(a) == len(b), f'{path}: {len(a)} items != {len(b)}'
        for k, (x, y) in enumerate(zip(a, b)):
            assert_same(x, y, f'{path}[{k}]')
    elif isinstance(a, (str, bool)) or a is None:
        assert a == b, f'{path}: {a!r} != {b!r}'
    else:
        assert_allclose(np.asarray(a, float), np.asarray(b, float), rtol=0, atol=TOL_MM, err_msg=path)


def program(name):
    path = PROGRAMS / f'{name}.nc'
    return gcode_to_document(path.read_text(), str(path))


def test_every_program_has_a_twin():
    assert NAMES == ['absolute_centre', 'comments', 'helix', 'inch', 'incremental', 'orientation', 'planes', 'pocket']
    for name in NAMES:
        assert (PROGRAMS / f'{name}.yaml').exists()


@pytest.mark.parametrize('name', NAMES)
def test_program_gives_its_twin_document(name):
    doc, _ = program(name)
    twin = yaml.safe_load((PROGRAMS / f'{name}.yaml').read_text())
    assert_same(semantic(doc), semantic(twin))


def test_document_shape():
    doc, _ = program('pocket')
    assert doc['units'] == 'mm' and doc['name'] == 'pocket'
    assert doc['feed_m_min'] == 0.3  # the first cutting feed is the document default
    assert doc['rapid_m_min'] == gcode.RAPID_M_MIN == 60.0
    assert doc['start'] == [5.0, 0.0, 10.0]
    assert [s['source'] for s in doc['segments']][:3] == [f'{PROGRAMS}/pocket.nc:{n}' for n in (6, 7, 8)]
    assert 'feed_m_min' not in doc['segments'][0] and doc['segments'][1]['feed_m_min'] == 1.2
    last = doc['segments'][-1]
    assert last['rapid'] is True and 'feed_m_min' not in last  # rapids run at rapid_m_min
    assert all('orientation' not in s for s in doc['segments'])  # A = B = 0 is the default +z


def test_r_form_centres_are_on_both_ends():
    doc, _ = program('pocket')
    start = np.array(doc['start'])
    for seg in doc['segments']:
        g = seg.get('arc') or seg['line']
        if 'center' in g:
            c, e = np.array(g['center']), np.array(g['to'])
            assert_allclose(np.hypot(*(start - c)[:2]), np.hypot(*(e - c)[:2]), rtol=0, atol=1e-12)
        start = np.array(g['to'])
    big = doc['segments'][10]['arc']  # G2 X30 Y0 R-10 from (20, 0): centre 5 sqrt(3) above
    assert_allclose(big['center'], [25.0, 5 * math.sqrt(3), -2.0], rtol=0, atol=1e-12)


def test_name_and_rapid_feed_options():
    text = 'G0 X0 Y0 Z0\nG1 X1 F100\nG0 X2\n'
    doc, report = gcode_to_document(text, name='probe', rapid_m_min=12.5)
    assert doc['name'] == 'probe' and doc['rapid_m_min'] == 12.5 and report.rapid_m_min == 12.5
    assert gcode_to_document(text)[0]['name'] == 'task'
    assert gcode_to_document(text, 'dir/part.ngc')[0]['name'] == 'part'
    with pytest.raises(GcodeError, match=r'^<string>: rapid_m_min must be in \(0, 1000\] m/min$'):
        gcode_to_document(text, rapid_m_min=0)


def test_modal_motion_and_feed_persist():
    doc, _ = gcode_to_document('G0 X0 Y0 Z0\nG1 X1 F120\nY2\nG2 X3 Y0 R5\nX1 Y-2 I-1 J-1\n')
    kinds = [next(iter(s)) for s in doc['segments']]
    assert kinds == ['line', 'line', 'arc', 'arc']
    assert doc['feed_m_min'] == 0.12 and all('feed_m_min' not in s for s in doc['segments'])
    assert doc['segments'][3]['arc']['direction'] == 'cw'


def test_inch_feed_and_lengths():
    doc, _ = program('inch')
    assert_allclose(doc['start'], [25.4, 25.4, 50.8], rtol=0, atol=1e-12)
    assert_allclose(doc['feed_m_min'], 0.254, rtol=1e-15)  # F10 in/min
    assert_allclose(doc['segments'][4]['feed_m_min'], 0.6, rtol=1e-15)  # a G20 after G21 F600 keeps it


def test_full_circles_and_turns():
    doc, _ = gcode_to_document('G0 X10 Y0 Z0\nG3 I-10 F100\nG2 X10.0000001 Y0 I-10 P2\n')
    first, second = (s['arc'] for s in doc['segments'])
    assert first == {'to': [10.0, 0.0, 0.0], 'center': [0.0, 0.0, 0.0], 'direction': 'ccw', 'plane': 'xy'}
    assert second['to'] == [10.0, 0.0, 0.0] and second['turns'] == 1  # end snapped onto the start


def test_zero_length_moves_are_dropped_and_reported():
    doc, report = gcode_to_document('G0 X0 Y0 Z0\nG1 X0 F100\nX1\nG0 X1\n')
    assert len(doc['segments']) == 1
    assert [(e.line, e.column, e.word, e.kind) for e in report.kind('skip')] == [
        (2, 1, 'G1', 'skip'),
        (4, 1, 'G0', 'skip'),
    ]


# ------------------------------------------------------------------------------------ report


def test_report_lists_non_moving_words_and_modes():
    _, report = program('comments')
    words = [(e.line, e.word, e.kind) for e in report.entries]
    assert words == [
        (3, 'G21', 'mode'),
        (3, 'G90', 'mode'),
        (4, 'G0', 'start'),
        (9, 'S5000', 'word'),
        (9, 'M3', 'word'),
        (10, '/', 'word'),
        (11, 'G64', 'mode'),
        (12, 'G4', 'word'),
        (12, 'M8', 'word'),
        (13, 'T2', 'word'),
        (13, 'M6', 'word'),
        (14, 'M9', 'word'),
        (14, 'M5', 'word'),
        (15, 'M30', 'end'),
    ]
    assert report.end_line == 15 and report.lines_not_executed == 1
    assert report.start_mm == (0.0, 0.0, 10.0)
    assert report.segment_positions == [(5, 7), (6, 7), (9, 7), (10, 8), (14, 13)]
    text = str(report).splitlines()
    assert text[7] == f'{PROGRAMS}/comments.nc:12:7: G4: dwell 0.5 s (not simulated: the task has no dwell)'
    assert text[-1] == (
        f'{PROGRAMS}/comments.nc:15:7: M30: program end: nothing after this line is '
        'executed (1 non-blank line(s) after it ignored)'
    )


def test_report_mode_changes():
    _, report = program('inch')
    assert [(e.line, e.column, e.note) for e in report.kind('mode') if e.word in ('G20', 'G21')] == [
        (2, 1, 'inch'),
        (7, 1, 'millimetre'),
        (8, 1, 'inch'),
    ]
    _, report = program('planes')
    assert [(e.line, e.word) for e in report.kind('mode')][2:] == [(4, 'G18'), (5, 'G19'), (7, 'G18'), (8, 'G17')]
    assert report.end_line == 9 and report.lines_not_executed == 0


def test_nothing_after_m2_is_read():
    doc, report = gcode_to_document('G0 X0 Y0 Z0\nG1 X1 F60 M2\nG1 X( garbage #1\nG7\n')
    assert len(doc['segments']) == 1 and report.end_line == 2 and report.lines_not_executed == 2


def test_percent_delimiters():
    doc, report = gcode_to_document('%\nG0 X0 Y0 Z0\nG1 X1 F60\n%\nG1 X2\n')
    assert len(doc['segments']) == 1 and report.end_line == 4
    assert report.kind('end')[0].note == 'program end (closing %) (1 non-blank line(s) after it ignored)'


# ------------------------------------------------------------------------------------ errors

HEAD = 'G21 G90\nG0 X0 Y0 Z0\n'  # errors below are on line 3 unless the case has its own head

ERRORS = [
    # unknown and unsupported codes
    (HEAD + 'G1 X2 G12', '3:7: unknown G code G12'),
    (HEAD + 'M123', '3:1: unknown or unsupported M code M123'),
    (HEAD + 'G28', '3:1: G28: homing and machine-coordinate moves are not supported'),
    (HEAD + 'G93 G1 X1 F1', '3:1: G93: only feed in units per minute (G94) is supported'),
    (HEAD + 'G41 D1', '3:1: G41: cutter radius compensation is not supported'),
    (HEAD + 'G55', '3:1: G55: work offsets other than G54 are not supported'),
    (HEAD + 'G1 X1 E5 F1', '3:7: E word is not supported'),
    (HEAD + 'G1 C5 F1', '3:4: C axis is not supported (axes: X Y Z and rotary A B)'),
    (HEAD + 'O100 sub', '3:1: O words (subroutines, loops) are not supported'),
    (HEAD + '#1=5', "3:1: parameters ('#') are not supported"),
    (HEAD + 'G1 X[1+2] F1', "3:5: expressions ('[...]') are not supported"),
    # modal groups and repeated words
    (HEAD + 'G1 G2 X1', '3:4: G2 and G1 are in the same modal group (motion)'),
    (HEAD + 'G17 G1 G18 X1', '3:8: G18 and G17 are in the same modal group (plane)'),
    (HEAD + 'G20 G21', '3:5: G21 and G20 are in the same modal group (units)'),
    (HEAD + 'M3 M5', '3:4: M5 and M3 are in the same modal group (spindle)'),
    (HEAD + 'G1 X1 X2 F100', '3:7: X word repeated on one line'),
    (HEAD + 'G1 N10 X1', '3:4: N line number must be the first word of the line'),
    # words no command uses
    (HEAD + 'G1 X10 I5 F100', '3:8: I word with no G2/G3 arc on this line'),
    (HEAD + 'G1 X10 R5 F100', '3:8: R word with no G2/G3 arc on this line'),
    (HEAD + 'G1 X1 P2 F100', '3:7: P word not used by any command on this line (P goes with G4, G64 or an arc)'),
    (HEAD + 'G2 X10 Y0 I5 K1 F100', '3:14: K word is not used by an arc in the XY plane (G17: use I and J)'),
    (HEAD + 'G18 G2 X10 Z0 J5 F100', '3:15: J word is not used by an arc in the ZX plane (G18: use K and I)'),
    (HEAD + 'G2 X10 Y0 I5 R5 F100', '3:14: arc given both R and a centre (I J K): use one form'),
    (HEAD + 'G4 X1', '3:1: G4 dwell needs a P word (seconds)'),
    # lexical errors
    (HEAD + 'G1 X1.2.3 F100', "3:4: bad number '1.2.3' after X"),
    (HEAD + 'G1 X1 F100-5', "3:7: bad number '100-5' after F"),
    (HEAD + 'G1 X F100', '3:4: letter X without a number'),
    (HEAD + 'G1 X1 (a comment F100', "3:7: unbalanced '(': comment not closed on this line"),
    (HEAD + 'G1 X1 ) F100', "3:7: unbalanced ')': no comment is open"),
    (HEAD + 'G1 (a (b) c) X1 F1', "3:7: '(' inside a comment: comments do not nest"),
    (HEAD + '5 G1 X1', "3:1: number without a letter ('5')"),
    (HEAD + 'G1 X1 @ F1', "3:7: unexpected character '@' (U+0040)"),
    (HEAD + 'G1 X1 Y2 % F1', "3:10: '%' must stand alone on its line"),
    (HEAD + 'G1 X1e3 F1', '3:6: E word is not supported'),  # no exponents in G-code
    (HEAD + 'G1 X12345678901 F1', "3:4: number '12345678901' after X is too large (limit 1e+09)"),
    # motion
    (HEAD + 'G1 X10', '3:1: G1 needs a feed rate: no F word given yet'),
    (HEAD + 'G1 X10 Y1\n', '3:1: G1 needs a feed rate: no F word given yet'),
    (HEAD + 'G1 X1 F0', '3:7: feed rate F0 must be positive'),
    (HEAD + 'G1 X1 F0.5', '3:7: feed rate F0.5 is 0.0005 m/min, outside [0.001, 1000] m/min'),
    (HEAD + 'G20 G1 X1 F50000', '3:11: feed rate F50000 is 1270 m/min, outside [0.001, 1000] m/min'),
    (HEAD + 'G1 X2000000 F100', '3:1: coordinate beyond ±1e+06 mm'),
    (
        HEAD + 'G1 A10 F100',
        '3:1: rotary (A/B) move without a tool-point move: hexa times a segment '
        'by its path length, so move X, Y or Z with it',
    ),
    (HEAD + 'G80 X1', '3:5: axis words with G80 (no motion mode)'),
    ('G21\nX10', '2:1: axis words with no motion mode in effect (give G0, G1, G2 or G3)'),
    (
        'G21 (no start point)\nG1 X0 Y0 Z0 F100',
        '2:1: the first move must be a G0 with X, Y and Z in absolute '
        'distance mode (G90): it places the tool at the start point',
    ),
    (
        'G0 X0 Y0\nG1 X1 F100',
        '1:1: the first move must be a G0 with X, Y and Z in absolute distance mode (G90): '
        'it places the tool at the start point',
    ),
    (
        'G91 G0 X0 Y0 Z0',
        '1:5: the first move must be a G0 with X, Y and Z in absolute distance mode (G90): '
        'it places the tool at the start point',
    ),
    ('', '1:1: program has no motion: it needs a G0 to its start point and moves'),
    ('(nothing)\nM2\n', '2:1: program has no motion: it needs a G0 to its start point and moves'),
    ('G0 X0 Y0 Z0\nM2', '1:1: program has no move after the initial G0 (the task needs at least one segment)'),
    # arcs
    (HEAD + 'G2 X10 Y0 F100', '3:1: arc without a centre: give I and/or J (XY plane) or R'),
    (HEAD + 'G19 G2 Y10 Z0 F100', '3:5: arc without a centre: give J and/or K (YZ plane) or R'),
    (HEAD + 'G90.1 G2 X10 Y0 I5 F100', '3:7: absolute arc centre (G90.1) needs both I and J'),
    (
        HEAD + 'G2 X10 Y0.5 I5 F100',
        '3:1: arc end point is not on its circle: radius 5.0000 mm at the start, '
        '5.0249 mm at the end (they differ by 0.0249 mm; tolerance 0.002 mm)',
    ),
    (
        HEAD + 'G1 F100\nX10 Y0.5 G3 I5',
        '4:10: arc end point is not on its circle: radius 5.0000 mm at the start, '
        '5.0249 mm at the end (they differ by 0.0249 mm; tolerance 0.002 mm)',
    ),
    (
        HEAD + 'G2 X10 Y0.15 I5 F100',
        '3:1: arc end point is not on its circle: radius 5.0000 mm at the start, '
        '5.0022 mm at the end (they differ by 0.0022 mm; tolerance 0.002 mm)',
    ),
    # 0.0001 inch off is 0.00254 mm: beyond the tolerance after conversion
    (
        'G20\nG0 X0 Y0 Z0\nG2 X2.0001 Y0 I1 F10',
        '3:1: arc end point is not on its circle: radius 25.4000 mm at '
        'the start, 25.4025 mm at the end (they differ by 0.0025 mm; '
        'tolerance 0.002 mm)',
    ),
    (HEAD + 'G2 X0 Y0 I0 J0 F100', '3:1: arc of zero radius: its centre is its start point'),
    (
        HEAD + 'G2 X10 Y0 R4 F100',
        '3:11: arc radius 4.0000 mm is too small for the chord of 10.0000 mm (tolerance 0.002 mm)',
    ),
    (
        HEAD + 'G2 X0 Y0 R5 F100',
        '3:10: R-form arc ending at its start point: a full circle needs the centre form (I J K)',
    ),
    (HEAD + 'G2 X0 Y0 I5 P0 F100', '3:13: arc turns P0 must be an integer from 1 to 1001'),
    (HEAD + 'G2 X0 Y0 I5 P1.5 F100', '3:13: arc turns P1.5 must be an integer from 1 to 1001'),
    (
        HEAD + 'G4 P1 G2 X0 Y0 I5 F100',
        '3:4: P word claimed by two commands on this line (G4, G64, arc): put them on separate lines',
    ),
]


@pytest.mark.parametrize('text, expected', ERRORS, ids=[e[1] for e in ERRORS])
def test_malformed_program_gives_its_one_line_error(text, expected):
    with pytest.raises(GcodeError) as info:
        gcode_to_document(text, 'bad.nc')
    assert str(info.value) == f'bad.nc:{expected}'
    line, column, message = expected.split(':', 2)
    assert (info.value.line, info.value.column, info.value.message) == (int(line), int(column), message[1:])
    assert info.value.filename == 'bad.nc' and '\n' not in str(info.value)


def test_arc_end_within_tolerance_is_accepted():
    # hypot(5, 0.14) - 5 = 0.00196 mm < 0.002; 0.00007 in = 0.00178 mm after conversion
    gcode_to_document(HEAD + 'G2 X10 Y0.14 I5 F100')
    gcode_to_document('G20\nG0 X0 Y0 Z0\nG2 X2.00007 Y0 I1 F10')
    # a chord exceeding the diameter by less than the tolerance is a half circle
    doc, _ = gcode_to_document(HEAD + 'G2 X10.003 Y0 R5 F100')
    assert_allclose(doc['segments'][0]['arc']['center'], [5.0015, 0.0, 0.0], rtol=0, atol=1e-12)


def test_error_type_and_pickling():
    with pytest.raises(GcodeError) as info:
        gcode_to_document(HEAD + 'G1 X1', 'bad.nc')
    err = info.value
    assert isinstance(err, gcode.TaskError) and isinstance(err, ValueError)
    again = pickle.loads(pickle.dumps(err))
    assert str(again) == str(err) == 'bad.nc:3:1: G1 needs a feed rate: no F word given yet'
    assert str(GcodeError('f.nc', None, None, 'cannot read')) == 'f.nc: cannot read'
    with pytest.raises(GcodeError, match=r'^<string>: expected program text, got bytes$'):
        gcode_to_document(b'G0 X0')


def test_load_gcode_missing_file(tmp_path):
    missing = tmp_path / 'none.nc'
    with pytest.raises(GcodeError, match=rf'^{missing}: cannot read the program: No such file or directory$'):
        load_gcode(missing)


def test_stray_bytes_are_errors_outside_comments(tmp_path):
    path = tmp_path / 'bytes.nc'
    path.write_bytes(b'(caf\xe9 is fine in a comment)\nG0 X0 Y0 Z0\nG1 X1 F1\xff\n')
    with pytest.raises(GcodeError) as info:
        load_gcode(path)
    assert str(info.value) == f"{path}:3:9: unexpected character '\ufffd' (U+FFFD)"


# ------------------------------------------------------------------------ Task-level checks


def assert_same_motion(a, b, n=4001):
    assert_allclose(a.duration_s, b.duration_s, rtol=1e-12)
    t = np.linspace(-0.01, a.duration_s + 0.01, n)
    sa, sb = a.evaluate(t), b.evaluate(t)
    assert_allclose(sa.position_mm, sb.position_mm, rtol=0, atol=TOL_MM)
    assert_allclose(sa.velocity_mm_s, sb.velocity_mm_s, rtol=0, atol=1e-9 * max(1.0, np.abs(sb.velocity_mm_s).max()))
    assert_allclose(sa.accel_mm_s2, sb.accel_mm_s2, rtol=0, atol=1e-9 * max(1.0, np.abs(sb.accel_mm_s2).max()))
    assert_allclose(sa.R, sb.R, rtol=0, atol=1e-12)
    assert_allclose(sa.omega, sb.omega, rtol=0, atol=1e-12)
    assert_allclose(sa.alpha, sb.alpha, rtol=0, atol=1e-9)
    assert np.array_equal(sa.segment_index, sb.segment_index)


@pytest.mark.parametrize('name', NAMES)
def test_program_gives_the_task_of_its_twin(name):
    from_gcode = load_task(PROGRAMS / f'{name}.nc')
    from_yaml = load_task(PROGRAMS / f'{name}.yaml')
    assert len(from_gcode.segments) == len(from_yaml.segments)
    assert from_gcode.rapid == from_yaml.rapid
    assert_same_motion(from_gcode, from_yaml)


def test_r_form_matches_the_task_radius_form():
    # the task document's own R form (hexa_cam.paths) against the centre this front end computes
    body = 'G21 G90\nG0 X20 Y0 Z0\nG2 X30 Y0 R-10 F1200\nG3 X40 Y10 R10\n'
    by_hand = {
        'name': 'r',
        'feed_m_min': 1.2,
        'start': [20, 0, 0],
        'segments': [
            {'arc': {'to': [30, 0, 0], 'radius': -10, 'direction': 'cw'}},
            {'arc': {'to': [40, 10, 0], 'radius': 10, 'direction': 'ccw'}},
        ],
    }
    assert_same_motion(parse_gcode(body, name='r'), task_from_document(by_hand))


def test_parse_gcode_end_point():
    task = parse_gcode((PROGRAMS / 'helix.nc').read_text(), 'helix.nc')
    end = task.evaluate(np.array([task.duration_s])).position_mm[0]
    assert_allclose(end, [0.0, 0.0, 5.0], rtol=0, atol=1e-9)
    # three turns of radius 10 falling 6 mm, then a quarter turn rising 1 mm
    helix_length = math.hypot(3 * 2 * math.pi * 10, 6) + math.hypot(math.pi / 2 * 10, 1)
    assert_allclose(task.length_mm, 5 + helix_length + 10 + 10, rtol=1e-12)


def test_task_errors_come_back_as_gcode_errors(monkeypatch):
    # What only the task can find is reported at the G-code line and column of the segment it names.
    def refuse(doc, source):
        raise gcode.TaskError.at(source, ('segments', 1, 'arc'), 'boom')

    monkeypatch.setattr(gcode, 'task_from_document', refuse)
    with pytest.raises(GcodeError) as info:
        parse_gcode(HEAD + 'G1 X1 F100\nN5 G2 X3 Y0 R1\n', 'p.nc')
    assert str(info.value) == 'p.nc:4:4: segments[1].arc: boom'

    def refuse_all(doc, source):
        raise gcode.TaskError.at(source, ('feed_m_min',), 'boom')

    monkeypatch.setattr(gcode, 'task_from_document', refuse_all)
    with pytest.raises(GcodeError) as info:
        parse_gcode(HEAD + 'G1 X1 F100\n', 'p.nc')
    assert str(info.value) == 'p.nc: feed_m_min: boom'


def test_plane_directions_as_seen_from_the_positive_normal():
    # G18 G3 from (0,0,0) about (10,0,0) to (10,0,10): a positive turn about +Y passes x = 10 - 5 sqrt 2
    # on its way; G19 G2 from (10,0,10) about y = z = 10, clockwise seen from +X, passes y = 10 - 5 sqrt 2.
    task = load_gcode(PROGRAMS / 'planes.nc')
    s = 5 * math.sqrt(2)
    first, second = task.segments[0], task.segments[1]
    assert_allclose(first.position(np.array([first.duration_s / 2]))[0], [10 - s, 0, s], rtol=0, atol=1e-9)
    assert_allclose(second.position(np.array([second.duration_s / 2]))[0], [10, 10 - s, 10 + s], rtol=0, atol=1e-9)
    third = task.segments[2]  # full circle about +X advancing 10 mm along X
    assert_allclose(third.length_mm, math.hypot(2 * math.pi * 5, 10), rtol=1e-12)


def test_load_task_reads_gcode_and_overrides_cutting_feeds():
    task = load_task(str(PROGRAMS / 'pocket.nc'), feed_m_min=45)
    assert task.rapid == (False,) * 11 + (True,)
    assert_allclose(task.feeds_mm_s, [45e3 / 60] * 11 + [60e3 / 60], rtol=1e-15)
    with pytest.raises(GcodeError):
        load_task(str(PROGRAMS / 'pocket.yaml').replace('.yaml', '.missing.nc'))


def test_path_control_modes_are_carried_on_the_moves():
    doc, _ = gcode_to_document('G20 G90\nG0 X0 Y0 Z0\nG1 X1 F10\nG64 P0.01 Q0.001\nX2\nG61\nY1\nG61.1\nX0\nG64\nY0\n')
    assert [s.get('path_control') for s in doc['segments']] == [
        None,  # before any path-control word
        {'mode': 'blend', 'tolerance': 0.254, 'naive_tolerance': 0.0254},  # inch words, mm document
        {'mode': 'exact_path'},
        {'mode': 'exact_stop'},
        {'mode': 'blend'},
    ]
    task = task_from_document(doc)
    assert task.path_controls[2] == {'mode': 'exact_path'}


def test_negative_g64_tolerance_is_an_error():
    with pytest.raises(GcodeError, match=r'<string>:3:5: G64 P-0.1: the tolerance must not be negative'):
        parse_gcode('G21 G90\nG0 X0 Y0 Z0\nG64 P-0.1\nG1 X1 F100\n')
