"""`hexa calibrate`: the report, the files, the exit codes, and every bad option as one line."""

import json
import math

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hexa_eval.cli.calibration import EXIT_UNOBSERVABLE
from hexa_eval.cli.main import EXIT_USAGE, main
from hexa_plant.config import load_machine

FLAT = """\
name: flat
machine: paper
tracker: {position_noise_mm: 0.001}
poses: {random: {count: 30, seed: 3, centre_mm: [0, 0, 1000], half_range_mm: [300, 300, 200]}}
"""


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def usage_error(capsys, *argv) -> str:
    code, out, err = run(capsys, *argv)
    assert code == EXIT_USAGE, (out, err)
    assert err.count('\n') == 1 and 'Traceback' not in err
    return err.strip()


def test_calibrate_writes_a_loadable_machine_and_a_report(capsys, tmp_path):
    code, out, err = run(capsys, 'calibrate', 'paper', '--true-seed', '0', '--out', str(tmp_path), '--json')
    assert code == 0, err
    s = json.loads(out)
    assert s['observable'] and s['rank'] == 42 and s['unknowns'] == 42 and s['frame_freedoms'] == 0
    assert s['residuals'] == 300 and s['condition_number'] == pytest.approx(417.7, rel=0.01)
    assert s['residual_rms_whitened'] == pytest.approx(0.90, abs=0.05)  # the fit is at the noise level
    assert s['joint_error_before_rms_um'] == pytest.approx(5.266, abs=0.001)
    m = load_machine(tmp_path / 'identified.yaml')
    assert m.name == 'paper-identified'
    for name in ('true.yaml', 'report.md', 'calibration.json', 'tracker.png', 'parameters.png', 'singular-values.png'):
        assert (tmp_path / name).stat().st_size > 200, name
    assert '| joint coordinates, identified vs true |' in (tmp_path / 'report.md').read_text()
    code, out, err = run(
        capsys, 'sim', 'paper-line', '--controller-machine', str(tmp_path / 'identified.yaml'), '--json'
    )
    assert code == 0 and json.loads(out)['finish_um'] < 10.0  # 31.7 um with the nominal machine


def test_evaluate_prints_the_three_models(capsys):
    code, out, err = run(capsys, 'calibrate', 'paper', '--evaluate', 'paper-line')
    assert code == 0, err
    lines = [line.split() for line in out.splitlines() if line.split()[1:2] == ['machine']]
    assert [line[0] for line in lines] == ['nominal', 'identified', 'true']
    finish = [float(line[2]) for line in lines]  # the surface finish column of the table
    assert finish[0] == pytest.approx(31.681, abs=0.01) and finish[1] < 10.0


def test_a_blind_campaign_exits_1_without_a_machine(capsys, tmp_path):
    path = tmp_path / 'flat.yaml'
    path.write_text(FLAT)
    code, out, err = run(capsys, 'calibrate', str(path), '--out', str(tmp_path / 'o'))
    assert code == EXIT_UNOBSERVABLE
    assert err.startswith('flat: not observable: rank 24 of 42 unknowns; no machine identified (18 blind')
    assert not (tmp_path / 'o' / 'identified.yaml').exists() and (tmp_path / 'o' / 'report.md').exists()
    code, out, err = run(capsys, 'calibrate', str(path), '--json')
    s = json.loads(out, parse_constant=lambda c: pytest.fail(f'{c} in the JSON'))  # strict JSON
    assert code == EXIT_UNOBSERVABLE and s['observable'] is False and s['residual_rms_whitened'] is None
    assert len(s['blind_combinations']) == 18


def test_ballbar_out_writes_the_traces(capsys, tmp_path):
    code, out, err = run(capsys, 'calibrate', 'paper-ballbar', '--out', str(tmp_path))
    assert code == 0, err
    lines = (tmp_path / 'ballbar.csv').read_text().splitlines()
    assert lines[0] == 'circle,angle_deg,t_s,radial_deviation_um' and len(lines) == 1 + 3600
    assert lines[2].startswith('1,1.000000,0.157080,')  # 1 deg of a 150 mm circle at 1 m/min: 0.157 s
    assert (tmp_path / 'ballbar.png').stat().st_size > 1000
    s = json.loads((tmp_path / 'calibration.json').read_text())
    assert s['frame_freedoms'] == 12 and s['unknowns'] == 50 and s['rank'] == 50


def test_monte_carlo_and_select(capsys):
    code, out, err = run(capsys, 'calibrate', 'paper', '--monte-carlo', '3', '--json')
    assert code == 0, err
    mc = json.loads(out)
    assert mc['draws'] == 3 and mc['observable'] == 3 and [r['true_seed'] for r in mc['runs']] == [0, 1, 2]
    assert 1.0 < mc['stats']['joint_error_rms_um']['median'] < 30.0
    code, out, err = run(capsys, 'calibrate', 'paper', '--select', '20', '--json')
    s = json.loads(out)
    assert code == 0 and len(s['selected']) == 20 and s['poses'] == 20
    assert s['observability_o1'] > s['observability_o1_candidates']


@pytest.mark.parametrize(
    'argv, message',
    [
        (('nosuch',), 'nosuch: no such campaign file (built-in campaigns: compact, compact-ballbar, paper'),
        (('paper', '--machine', 'nosuch'), 'nosuch: no such machine file'),
        (('paper', '--select', '51'), '--select 51: the campaign has 50 poses and circles'),
        (('paper', '--monte-carlo', '2', '--select', '3'), '--monte-carlo and --select exclude each other'),
        (('paper', '--evaluate', 'nosuch-task'), 'nosuch-task'),
        (('paper', '--true-seed', 'nan'), '--true-seed nan: expected a whole number'),
        (('paper', '--prior-mm', 'inf'), '--prior-mm inf: expected a finite number in [0, 10]'),
        (('paper', '--machine', 'compact'), 'pose 0: outside the limits of machine compact (legs ['),
    ],
)
def test_bad_input_is_one_line_and_exit_2(capsys, argv, message):
    assert usage_error(capsys, 'calibrate', *argv).startswith(message)


def test_argparse_errors_of_the_subcommand_are_one_line(capsys):
    with pytest.raises(SystemExit) as exc:
        main(['calibrate', 'paper', '--true-seed', '-inf'])  # '-inf' reads as an option to argparse
    err = capsys.readouterr().err
    assert exc.value.code == EXIT_USAGE
    assert err == 'hexa calibrate: argument --true-seed: expected one argument\n'


BAD_NUMBERS = st.sampled_from(['nan', 'inf', '-inf', '-1', '1e400', '10' * 30, 'x', '', '0x10', '1.5.2', '--'])
INT_OPTIONS = {
    '--true-seed': (0, 2**63 - 1),
    '--noise-seed': (0, 2**63 - 1),
    '--select': (1, 100_000),
    '--monte-carlo': (1, 100_000),
}


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    option=st.sampled_from(sorted(INT_OPTIONS) + ['--prior-mm']),
    value=st.one_of(BAD_NUMBERS, st.floats(allow_nan=True).map(repr), st.integers(-(2**70), 2**70).map(str)),
)
def test_every_option_value_is_taken_or_refused_in_one_line(capsys, option, value):
    """Valid values are left out of the run (they would calibrate); every refusal is one line, exit 2."""
    if option == '--prior-mm':
        try:
            v = float(value)
            valid = math.isfinite(v) and 0.0 <= v <= 10.0
        except ValueError:
            valid = False
    else:
        lo, hi = INT_OPTIONS[option]
        try:
            valid = lo <= int(value) <= hi
        except ValueError:
            valid = False
    if valid:
        return
    # --option=VALUE: argparse would read a value such as '-inf' or '--' as an option of its own
    argv = ['calibrate', 'paper', f'{option}={value}']
    err = usage_error(capsys, *argv)
    assert err.startswith(f'{option} ')
