"""LinuxCNC's interpreter as a task front end: the same tasks as hexa's own, offsets and tool length
applied as LinuxCNC applies them, its refusals with file:line."""

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from hexa_cam import linuxcnc_interpreter as lc
from hexa_cam.exceptions import GcodeError, TaskError
from hexa_cam.gcode import gcode_to_document
from hexa_cam.task import load_task

pytestmark = pytest.mark.requires_linuxcnc
TOL_MM = 1e-9

PAPER_LINE = 'G21 G90 G17\nG0 X500 Y20 Z1200\nG1 X1500 F30000\nM2\n'
PAPER_ARC = 'G21 G90 G17\nG0 X100 Y600 Z700\nG3 X-400 Y100 I0 J-500 F30000\nM2\n'


def write(tmp_path, text, name='prog.ngc'):
    path = tmp_path / name
    path.write_text(text)
    return path


def assert_same_document(a, b):
    """Same start, same segments (geometry to TOL_MM, same kind, direction, plane, turns, feed, source)."""
    assert_allclose(a['start'], b['start'], rtol=0, atol=TOL_MM)
    assert a['feed_m_min'] == pytest.approx(b['feed_m_min'], rel=1e-12)
    assert a['rapid_m_min'] == b['rapid_m_min']
    assert len(a['segments']) == len(b['segments'])
    for k, (s, t) in enumerate(zip(a['segments'], b['segments'])):
        (kind,) = [key for key in s if key in ('line', 'arc')]
        assert kind in t, (k, s, t)
        for key, value in s[kind].items():
            if key in ('to', 'center'):
                assert_allclose(value, t[kind][key], rtol=0, atol=TOL_MM, err_msg=f'segment {k} {key}')
            else:
                assert value == t[kind][key], (k, key)
        assert sorted(s[kind]) == sorted(t[kind])
        assert s.get('rapid', False) == t.get('rapid', False)
        assert s.get('feed_m_min', a['feed_m_min']) == pytest.approx(t.get('feed_m_min', b['feed_m_min']), rel=1e-12)
        assert s['source'] == t['source']
        if 'orientation' in s or 'orientation' in t:
            assert_allclose(s['orientation']['a_deg'], t['orientation']['a_deg'], rtol=0, atol=1e-9)
            assert_allclose(s['orientation']['b_deg'], t['orientation']['b_deg'], rtol=0, atol=1e-9)


@pytest.mark.parametrize('text', [PAPER_LINE, PAPER_ARC], ids=['paper-line', 'paper-arc'])
def test_paper_paths_give_the_same_task_through_both_front_ends(tmp_path, text):
    path = write(tmp_path, text)
    ours, _ = gcode_to_document(text, str(path))
    theirs = lc.linuxcnc_to_document(path)
    assert_same_document(theirs, ours)
    assert theirs['feed_m_min'] == pytest.approx(30.0, rel=1e-12)
    a, b = load_task(path), load_task(path, interpreter='linuxcnc')
    assert b.duration_s == pytest.approx(a.duration_s, rel=1e-12)
    t = np.linspace(0.0, a.duration_s, 201)
    assert_allclose(b.evaluate(t).position_mm, a.evaluate(t).position_mm, rtol=0, atol=1e-9)


def test_the_paper_arc_is_the_builtin_arc(tmp_path):
    doc = lc.linuxcnc_to_document(write(tmp_path, PAPER_ARC))
    assert_allclose(doc['start'], [100, 600, 700], rtol=0, atol=TOL_MM)
    (seg,) = doc['segments']
    assert seg['arc']['direction'] == 'ccw' and seg['arc']['plane'] == 'xy'
    assert_allclose(seg['arc']['center'], [100, 100, 700], rtol=0, atol=TOL_MM)
    assert_allclose(seg['arc']['to'], [-400, 100, 700], rtol=0, atol=TOL_MM)


def assert_arc(arc, to, center, direction, plane):
    assert sorted(arc) == ['center', 'direction', 'plane', 'to']
    assert (arc['direction'], arc['plane']) == (direction, plane)
    assert_allclose(arc['to'], to, rtol=0, atol=TOL_MM)
    assert_allclose(arc['center'], center, rtol=0, atol=TOL_MM)


OFFSETS = """G21 G90
G10 L2 P1 X100 Y-50 Z20   (G54 origin at machine [100, -50, 20])
G54
G43.1 Z15                 (dynamic tool length 15 mm)
G0 X0 Y0 Z0
G18 G2 X10 Z0 Y-4 I5 K0 F600
G19 G3 Y-4 Z10 X20 J0 K5 F1200
G49
G17 G1 X30 Z10
M2
"""


def test_helices_in_g18_g19_with_work_offset_and_tool_length(tmp_path):
    doc = lc.linuxcnc_to_document(write(tmp_path, OFFSETS, 'offsets.ngc'))
    # machine = program + G54 origin + tool length (z): [0, 0, 0] -> [100, -50, 20 + 15]
    assert_allclose(doc['start'], [100, -50, 35], rtol=0, atol=TOL_MM)
    first, second, third = doc['segments']
    # G18 half turn about program (x 5, z 0), 4 mm down in y: cw seen from +Y, centre at the start's y
    assert_arc(first['arc'], [110, -54, 35], [105, -50, 35], 'cw', 'zx')
    assert first['source'].endswith('offsets.ngc:6')
    assert doc['feed_m_min'] == pytest.approx(0.6, rel=1e-12)
    # G19 half turn about program (y -4, z 5) from z 0 to z 10, 10 mm along x: ccw seen from +X
    assert_arc(second['arc'], [120, -54, 45], [110, -54, 40], 'ccw', 'yz')
    assert second['feed_m_min'] == pytest.approx(1.2, rel=1e-12)
    # G49 drops the tool length (the machine stays where it is): program z 10 is now machine z 30
    assert_allclose(third['line']['to'], [130, -54, 30], rtol=0, atol=TOL_MM)
    task = load_task(tmp_path / 'offsets.ngc', interpreter='linuxcnc')
    end = task.evaluate(np.array([task.duration_s])).position_mm[0]
    assert_allclose(end, [130, -54, 30], rtol=0, atol=1e-9)


def test_g92_and_rotation_are_applied(tmp_path):
    text = 'G21 G90\nG10 L2 P1 X10 R90\nG0 X0 Y0 Z5\nG92 X1 Y0 Z5\nG1 X2 F100\nM2\n'
    doc = lc.linuxcnc_to_document(write(tmp_path, text))
    # G54 rotated 90 deg about Z at machine x 10; G92 makes the current point program (1, 0, 5),
    # so program x 2 is 1 mm further along the rotated x axis, i.e. +y in the machine.
    assert_allclose(doc['start'], [10, 0, 5], rtol=0, atol=TOL_MM)
    assert_allclose(doc['segments'][0]['line']['to'], [10, 1, 5], rtol=0, atol=TOL_MM)


def test_what_linuxcnc_adds_to_hexas_language(tmp_path):
    # parameters, expressions, an O-word loop and a first move that is a feed: hexa's own front end
    # refuses each; LinuxCNC computes the moves, and the tool starts at the program origin.
    text = (
        'G21 G90\n#1 = 0\nF[100 * 3]\no100 while [#1 LT 3]\n'
        '  G1 X[#1 * 10 + 10] Y0 Z0\n  #1 = [#1 + 1]\no100 endwhile\nM2\n'
    )
    path = write(tmp_path, text)
    with pytest.raises(GcodeError):
        gcode_to_document(text, str(path))
    doc = lc.linuxcnc_to_document(path)
    assert doc['start'] == [0.0, 0.0, 0.0]
    assert [s['line']['to'][0] for s in doc['segments']] == pytest.approx([10, 20, 30], abs=TOL_MM)
    assert {s['source'] for s in doc['segments']} == {f'{path}:5'}
    assert doc['feed_m_min'] == pytest.approx(0.3, rel=1e-12)


def test_a_feed_mode_set_alone_does_not_refuse_the_next_line(tmp_path):
    doc = lc.linuxcnc_to_document(write(tmp_path, 'G21\nG0 X0 Y0 Z0\nG93\nG94 G1 X10 F600\nM2\n'))
    assert doc['feed_m_min'] == pytest.approx(0.6, rel=1e-12) and len(doc['segments']) == 1


def test_orientation_words_as_in_hexas_front_end(tmp_path):
    text = 'G21 G90\nG0 X0 Y0 Z100 A5\nG1 X50 A10 F2000\nG1 Y50 B-5\nG91 G1 X-50 A-10 B5\nM2\n'
    path = write(tmp_path, text)
    assert_same_document(lc.linuxcnc_to_document(path), gcode_to_document(text, str(path))[0])


@pytest.mark.parametrize(
    'text, line, message',
    [
        ('G21\nG0 X0 Y0 Z0\nG1 X10 G2 F100\nM2\n', 3, 'same modal group'),  # LinuxCNC's own messages
        ('G21\nG0 X0 Y0 Z0\n\nG1 X1 Y#<_nope> F10\nM2\n', 4, 'Named parameter #<_nope> not defined'),
        ('G21\nG0 X0 Y0 Z0\nG2 X5 I1 F100\nM2\n', 3, 'Radius to end of arc differs'),
        ('G21\nG0 X0 Y0 Z0\nG1 X10 F100\n', 3, 'File ended with no percent sign or program end'),
        ('G21\nG0 X0 Y0 Z0\nG1 X10 C5 F100\nM2\n', 3, 'C axis'),  # what hexa cannot represent
        ('G21\nG0 X0 Y0 Z0\nG93 G1 X10 F2\nM2\n', 3, 'only feed in units per minute'),
        ('G21\nG0 X0 Y0 Z0\nG1 X1 F100 S1000 M3\nG95 G1 X10 F2\nM2\n', 4, 'only feed in units per minute'),
        ('G21\nG0 X0 Y0 Z0\nG1 X1 F100 S500 M3\nG33 Z-10 K1\nM2\n', 4, 'spindle-synchronised'),
        ('G21\nG0 X0 Y0 Z0\nG38.2 Z-10 F100\nM2\n', 3, 'probing'),
        ('G21\nG0 X0 Y0 Z0\nG0 X10\nM2\n', 3, 'no feed move'),
    ],
)
def test_refusals_name_their_line(tmp_path, text, line, message):
    path = write(tmp_path, text)
    with pytest.raises(lc.LinuxcncProgramError) as err:
        lc.linuxcnc_to_document(path)
    assert err.value.line == line and message in err.value.message
    assert str(err.value).startswith(f'{path}:{line}: ') and '\n' not in str(err.value)
    assert isinstance(err.value, TaskError)


def test_a_crash_of_the_interpreter_is_one_line(tmp_path):
    # the gcode module dereferences LinuxCNC's tool database at a tool change: absent here, it crashes
    path = write(tmp_path, 'G21\nG0 X0 Y0 Z0\nG1 X1 F100\nT1 M6\nG1 X2\nM2\n')
    with pytest.raises(lc.LinuxcncProgramError) as err:
        lc.linuxcnc_to_document(path)
    assert str(err.value).startswith(f"{path}: LinuxCNC's interpreter crashed (SIGSEGV) after line 3 ")


def test_the_users_parameter_file_is_not_written(tmp_path):
    (tmp_path / 'sim.var').write_text('5221 7.000000\n5222 0.000000\n5223 0.000000\n')
    before = (tmp_path / 'sim.var').read_text()
    ini = tmp_path / 'sim.ini'
    ini.write_text('[RS274NGC]\nPARAMETER_FILE = sim.var\n[TRAJ]\nLINEAR_UNITS = mm\nCOORDINATES = XYZABC\n')
    doc = lc.linuxcnc_to_document(write(tmp_path, PAPER_LINE), ini=str(ini))
    # #5221 is the G54 x origin: the parameter file's offsets apply
    assert_allclose(doc['start'], [507, 20, 1200], rtol=0, atol=TOL_MM)
    assert (tmp_path / 'sim.var').read_text() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ['prog.ngc', 'sim.ini', 'sim.var']


def test_the_ini_subroutine_path_is_honoured(tmp_path):
    (tmp_path / 'subs').mkdir()
    (tmp_path / 'subs' / 'square.ngc').write_text('o<square> sub\nG1 X#1 F600\nG1 Y#1\no<square> endsub\nM2\n')
    ini = tmp_path / 'm.ini'
    ini.write_text('[RS274NGC]\nPARAMETER_FILE = m.var\nSUBROUTINE_PATH = subs\n')
    path = write(tmp_path, 'G21 G90\nG0 X0 Y0 Z10\no<square> call [25]\nM2\n')
    with pytest.raises(lc.LinuxcncProgramError, match='square'):
        lc.linuxcnc_to_document(path)  # without the INI the subroutine is not found
    doc = lc.linuxcnc_to_document(path, ini=str(ini))
    assert [s['line']['to'] for s in doc['segments']] == [[25.0, 0.0, 10.0], [25.0, 25.0, 10.0]]


# ------------------------------------------------------------------ both front ends agree

COORD = st.integers(-5000, 5000).map(lambda n: n / 100)  # two decimals: exact in the program text
FEED = st.integers(10, 6000)


@st.composite
def g17_programs(draw):
    lines = ['G21 G90 G17']
    x, y, z = draw(COORD), draw(COORD), draw(COORD)
    lines.append(f'G0 X{x:.2f} Y{y:.2f} Z{z:.2f}')
    for _ in range(draw(st.integers(1, 4))):
        feed = draw(FEED)
        if draw(st.booleans()):
            x, y, z = draw(COORD), draw(COORD), draw(COORD)
            lines.append(f'G1 X{x:.2f} Y{y:.2f} Z{z:.2f} F{feed}')
        else:
            i, j = draw(COORD), draw(COORD)
            radius = math.hypot(i, j)
            if radius < 0.5:
                continue
            angle = draw(st.floats(-math.pi, math.pi))
            cx, cy = x + i, y + j
            x, y = round(cx + radius * math.cos(angle), 4), round(cy + radius * math.sin(angle), 4)
            z = draw(COORD)
            lines.append(f'{draw(st.sampled_from(["G2", "G3"]))} X{x:.4f} Y{y:.4f} Z{z:.2f} I{i:.2f} J{j:.2f} F{feed}')
    lines.append('M2')
    return '\n'.join(lines) + '\n'


@settings(
    max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture]
)
@given(g17_programs())
def test_both_front_ends_agree_where_both_accept(tmp_path, text):
    path = write(tmp_path, text)
    try:
        ours, _ = gcode_to_document(text, str(path))
    except GcodeError:
        ours = None
    try:
        theirs = lc.linuxcnc_to_document(path)
    except lc.LinuxcncProgramError:
        theirs = None
    if ours is not None and theirs is not None:
        assert_same_document(theirs, ours)


def test_a_yaml_task_names_its_program_and_interpreter(tmp_path):
    write(tmp_path, 'G21 G90\n#<x> = 700\nG0 X500 Y20 Z1200\nG1 X#<x> F30000\nM2\n', 'part.ngc')
    (tmp_path / 'hexa.ini').write_text('[RS274NGC]\nPARAMETER_FILE = hexa.var\n')
    task_yaml = tmp_path / 'part.yaml'
    task_yaml.write_text('program: part.ngc\ninterpreter: linuxcnc\nini: hexa.ini\n')
    task = load_task(task_yaml)
    end = task.evaluate(np.array([task.duration_s])).position_mm[0]
    assert_allclose(end, [700, 20, 1200], rtol=0, atol=1e-9)
    assert task.feed_mm_s == pytest.approx(500.0, rel=1e-12)
    (tmp_path / 'own.yaml').write_text('program: part.ngc\n')  # hexa's own front end: no parameters
    with pytest.raises(GcodeError, match=r"part\.ngc:2:1: parameters \('#'\) are not supported"):
        load_task(tmp_path / 'own.yaml')
    (tmp_path / 'bad.yaml').write_text('program: part.ngc\nini: hexa.ini\n')
    with pytest.raises(TaskError, match=r"bad\.yaml:2:6: ini: an INI is read by LinuxCNC's interpreter only"):
        load_task(tmp_path / 'bad.yaml')


def test_the_ini_start_up_code_runs_first(tmp_path):
    # G20 in the start-up code, then the machine's units (mm) as AXIS does; G43 H0 (no tool) as G49
    ini = tmp_path / 'm.ini'
    ini.write_text('[RS274NGC]\nPARAMETER_FILE = m.var\nRS274NGC_STARTUP_CODE = G17 G20 G43H0 G91 G54\n')
    path = write(tmp_path, 'G0 X500 Y20 Z1200\nG1 X700 F30000\nM2\n')  # absolute: the machine's G90 won
    doc = lc.linuxcnc_to_document(path, ini=str(ini))
    assert_allclose(doc['segments'][0]['line']['to'], [700, 20, 1200], rtol=0, atol=TOL_MM)
    assert doc['feed_m_min'] == pytest.approx(30.0, rel=1e-12)
    ini.write_text('[RS274NGC]\nPARAMETER_FILE = m.var\nRS274NGC_STARTUP_CODE = G20\n[TRAJ]\nLINEAR_UNITS = inch\n')
    doc = lc.linuxcnc_to_document(write(tmp_path, 'G0 X1 Y0 Z0\nG1 X2 F10\nM2\n'), ini=str(ini))
    assert_allclose(doc['segments'][0]['line']['to'], [50.8, 0, 0], rtol=0, atol=TOL_MM)
    assert doc['feed_m_min'] == pytest.approx(0.254, rel=1e-12)


def test_a_long_program_does_not_block_and_a_late_crash_names_its_line(tmp_path):
    # 30,000 lines the interpreter reports (each F word is a canon call): more than a pipe holds
    body = ''.join(f'F{100 + k % 7}\n' for k in range(30_000))
    path = write(tmp_path, f'G21\nG0 X0 Y0 Z0\n{body}G1 X10\nT1 M6\nM2\n')
    with pytest.raises(lc.LinuxcncProgramError) as err:
        lc.linuxcnc_to_document(path)
    assert 'crashed (SIGSEGV) after line 30003 ' in str(err.value)
