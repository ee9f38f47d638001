"""`hexa view BAG --out FILE.png`: the machine at one tick drawn from a real run's bag (the composed
graph on the 20 mm test line): the figure's artists are the markers' legs, plates and tool with the
task's nominal path, its three axes one scale that holds them all, its title the task and the time;
every bad input is one line and exit 2 (hypothesis drives the options)."""

import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hexa_eval.bag import BagWriter, message_counts, typestore
from hexa_eval.cli.main import main
from hexa_eval.machine_view import decode_frame, read_frames, view_figure
from hexa_plant import visualization as vis
from hexa_plant.visualizer_node import true_machine

SHORT_LINE = str(Path(__file__).resolve().parents[1] / 'ros' / 'short_line.yaml')
N_TICKS = 130  # the short line's run
FRAME_TICKS = [0, 40, 80, 120]  # the visualizer's 25 Hz of sim time


@pytest.fixture(scope='module')
def bag(tmp_path_factory):
    from hexa_eval.graph.launcher import run_graph
    from hexa_eval.runner import SimConfig

    path = tmp_path_factory.mktemp('view') / 'bag'
    run_graph(SimConfig(task=SHORT_LINE), composed=True, bag_dir=path)
    return path


def one_line_exit_2(capsys, argv) -> str:
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse's own refusals (hexa_eval.cli.main.OneLineParser)
        code = exc.code
    assert code == 2
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1, err
    return lines[0]


def test_the_bag_holds_a_frame_per_period_and_the_view_reads_them_all(bag):
    counts = message_counts(bag)
    assert counts['/hexa/markers'] == len(FRAME_TICKS) and counts['/tf'] == N_TICKS and counts['/tf_static'] == 1
    frames = read_frames(bag)
    assert frames.n_ticks == N_TICKS and frames.markers_topic == '/hexa/markers'
    assert [frames.tick_of(s) for s in frames.stamps] == FRAME_TICKS


def test_the_drawn_legs_are_the_true_machines_legs_at_the_recorded_pose(bag):
    from hexa_eval.bag import read_raw
    from hexa_plant.kinematics import ikp, matrices_from_quaternions
    from hexa_ros import wire

    frames = read_frames(bag)
    config = frames.config
    _, true = true_machine(
        config['machine'], config['seed'], config['errors']['oa_max_mm'], config['errors']['cb_max_mm']
    )
    poses = {}
    for _, _, data in read_raw(bag, {'/hexa/tool_pose'}):
        stamp, _, values = wire.read_pose_stamped_values(data)
        poses[stamp] = np.array(values)
    for stamp in frames.stamps:
        frame = decode_frame(frames.markers[int(stamp)])
        p = poses[int(stamp)]
        lengths_m = np.linalg.norm(frame.legs_m[:, 1] - frame.legs_m[:, 0], axis=1)
        expected_m = ikp(true, p[:3], matrices_from_quaternions(p[3:]))[0] / 1000.0
        assert np.max(np.abs(lengths_m - expected_m)) < 1e-12
        np.testing.assert_array_equal(frame.tool_point_m, p[:3] / 1000.0)


def test_hexa_view_draws_the_machine_at_the_tick_with_the_nominal_path(bag, tmp_path, capsys):
    out = tmp_path / 'tick.png'
    assert main(['view', str(bag), '--tick', '83', '--out', str(out)]) == 0
    assert out.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    assert 'tick 80 (0.080 s)' in capsys.readouterr().out  # the nearest frame to 83
    frames = read_frames(bag)
    fig, frame = view_figure(frames, 83)
    (ax,) = fig.axes
    labels = [line.get_label() for line in ax.lines]
    assert labels.count('legs') == 1 and len([x for x in labels if x == 'legs' or x.startswith('_child')]) >= 6
    for label in ('base plate', 'moving plate', 'tool', 'nominal path (cut)'):
        assert label in labels, label
    from hexa_cam.motion import Task

    leads = not all(Task.from_document(frames.task_doc).cutting)
    assert ('lead moves' in labels) == leads
    legs = [line for line in ax.lines if line.get_color() == ax.lines[0].get_color()][:6]
    for line, seg in zip(legs, frame.legs_m * 1000.0):
        xs, ys, zs = line.get_data_3d()
        np.testing.assert_allclose(np.column_stack([xs, ys, zs]), seg, rtol=0, atol=1e-9)
    # one scale on all three axes, holding the machine and the path
    spans = [np.diff(ax.get_xlim())[0], np.diff(ax.get_ylim())[0], np.diff(ax.get_zlim())[0]]
    assert max(spans) - min(spans) < 1e-9 * max(spans)
    points = np.vstack([frame.legs_m.reshape(-1, 3), frame.base_outline_m, frame.platform_outline_m]) * 1000.0
    for i, lim in enumerate((ax.get_xlim(), ax.get_ylim(), ax.get_zlim())):
        assert lim[0] <= points[:, i].min() and points[:, i].max() <= lim[1]
    assert 1000.0 < spans[0] < 3000.0  # millimetres: a metre-sized machine
    assert ax.get_xlabel() == 'x (mm)' and ax.get_zlabel() == 'z (mm)'
    assert ax.get_title() == 'short-line on paper: t = 0.080 s (tick 80 of 130)'


def test_the_default_is_the_middle_and_time_picks_the_nearest_frame(bag, tmp_path, capsys):
    assert main(['view', str(bag), '--out', str(tmp_path / 'a.png')]) == 0
    assert 'tick 80 ' in capsys.readouterr().out  # the middle (tick 64) is nearest frame 80
    assert main(['view', str(bag), '--t', '0.015', '--out', str(tmp_path / 'b.png')]) == 0
    assert 'tick 0 ' in capsys.readouterr().out


BAD_TEXT = st.sampled_from(['nan', 'inf', '-inf', 'x', '1e400', '', '0x10'])
LAST_S = (N_TICKS - 1) * 0.001


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(value=st.one_of(st.integers(-(10**6), -1), st.integers(N_TICKS, 10**12), BAD_TEXT, st.just('1.5')))
def test_a_tick_out_of_the_run_is_one_line_and_exit_2(bag, tmp_path, capsys, value):
    line = one_line_exit_2(capsys, ['view', str(bag), '--tick', str(value), '--out', str(tmp_path / 'x.png')])
    assert '--tick' in line
    assert not (tmp_path / 'x.png').exists()


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    value=st.one_of(
        st.floats(min_value=LAST_S + 0.0006, max_value=1e300),
        st.floats(max_value=-1e-12, allow_infinity=True, allow_nan=False),
        BAD_TEXT.filter(lambda v: v != '0x10'),
    )
)
def test_a_time_out_of_the_run_is_one_line_and_exit_2(bag, tmp_path, capsys, value):
    line = one_line_exit_2(capsys, ['view', str(bag), '--t', str(value), '--out', str(tmp_path / 'x.png')])
    assert '--t' in line
    assert not (tmp_path / 'x.png').exists()


@settings(max_examples=4, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(t=st.floats(min_value=0.0, max_value=LAST_S + 0.0004))
def test_every_time_within_the_run_draws_the_nearest_frame(bag, tmp_path, capsys, t):
    assert main(['view', str(bag), '--t', repr(t), '--out', str(tmp_path / 'x.png')]) == 0
    shown = int(capsys.readouterr().out.split(': tick ')[1].split()[0])
    tick = min(N_TICKS - 1, round(t / 0.001))
    assert shown == min(FRAME_TICKS, key=lambda f: (abs(f - tick), f))


@pytest.mark.parametrize(
    'out,why',
    [('figure.jpg', 'expected a .png file name'), ('', 'expected a .png file name'), ('dir.png/', 'is a directory')],
)
def test_a_bad_output_is_refused_before_the_bag_is_read(tmp_path, capsys, out, why):
    (tmp_path / 'dir.png').mkdir()
    line = one_line_exit_2(capsys, ['view', str(tmp_path / 'no-bag'), '--out', str(tmp_path / out) if out else ''])
    assert line.startswith('--out') and why in line


def test_no_bag_a_foreign_bag_and_a_bag_without_markers_are_one_line(tmp_path, capsys):
    assert 'no such bag' in one_line_exit_2(capsys, ['view', str(tmp_path / 'nope'), '--out', str(tmp_path / 'a.png')])
    plain = tmp_path / 'plain'
    plain.mkdir()
    assert 'not a rosbag2 bag' in one_line_exit_2(capsys, ['view', str(plain), '--out', str(tmp_path / 'a.png')])
    bag = tmp_path / 'no-viz'
    writer = BagWriter(bag)
    writer.add_topic('/hexa/config', 'std_msgs/msg/String')
    store = typestore()
    msg = store.types['std_msgs/msg/String'](data=json.dumps({'machine': 'paper', 'T_s_s': 0.001}))
    writer.write('/hexa/config', 1, bytes(store.serialize_cdr(msg, 'std_msgs/msg/String')))
    writer.close()
    line = one_line_exit_2(capsys, ['view', str(bag), '--out', str(tmp_path / 'a.png')])
    assert 'no markers in the bag' in line and '--no-viz' in line


def test_the_tick_and_time_options_exclude_each_other(bag, tmp_path, capsys):
    line = one_line_exit_2(capsys, ['view', str(bag), '--tick', '3', '--t', '0.1', '--out', str(tmp_path / 'a.png')])
    assert 'not allowed with argument' in line


def test_the_visualization_frames_match_the_bag_tf_offsets(bag):
    from hexa_eval.bag import read_messages

    (static,) = [m for _, _, m in read_messages(bag, {'/tf_static'})]
    t = static.transforms[0].transform.translation
    from hexa_plant.config import load_machine

    np.testing.assert_array_equal([t.x, t.y, t.z], -vis.plate_centre_mm(load_machine('paper')) / 1000.0)
