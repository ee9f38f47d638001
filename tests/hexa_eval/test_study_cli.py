"""`hexa paper / sweep / montecarlo / feasibility / budget` as a user runs them: output, JSON,
resuming from the command line, and bad input as one line with exit code 2."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from hexa_eval.cli.main import EXIT_USAGE, main
from hexa_eval.runner import SimConfig, simulate
from hexa_eval.studies.paper import Case
from hexa_eval.studies.table import read_table
from hexa_plant.errors import ErrorModel

TEST_LINE = (Path(__file__).parent / 'test_line.yaml').read_text()
# every error source on except those drawn at the first tick: one exact FKP for every seed
NO_FIRST_TICK_DRAWS = ['--set', 'sensor_max_mm=0', '--set', 'oa_max_mm=0', '--set', 'cb_max_mm=0']


@pytest.fixture(scope='module')
def line(tmp_path_factory):
    path = tmp_path_factory.mktemp('tasks') / 'line.yaml'
    path.write_text(TEST_LINE)
    return str(path)


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def usage_error(capsys, *argv) -> str:
    code, out, err = run(capsys, *argv)
    assert code == EXIT_USAGE, (out, err)
    assert err.count('\n') == 1 and 'Traceback' not in err
    return err.strip()


def test_hexa_paper_json_from_the_installed_command():
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    proc = subprocess.run(
        [
            sys.executable,
            '-m',
            'hexa_eval.cli',
            'paper',
            '--errors',
            'off',
            '--orders',
            '1',
            '--workers',
            '2',
            '--json',
        ],
        capture_output=True,
        text=True,
        env=env,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(proc.stdout)
    assert len(doc['cases']) == 10 and doc['errors'] == [] and doc['engine'] == 'pool'
    assert [t['title'] for t in doc['tables']][0] == 'line (paper-line), feedrate group (T_p = 10 ms)'
    arc = next(c for c in doc['cases'] if (c['task'], c['T_p_ms'], c['feed_m_min']) == ('paper-arc', 20.0, 30.0))
    direct = simulate(Case('paper-arc', 1, 20.0, 30.0).config(SimConfig(errors=ErrorModel.off()), 0)).summary
    assert arc['summaries'][0] == direct.to_dict()
    assert arc['within_tolerance'] == (direct.finish_um <= 10.0)
    verdict = next(f for f in doc['feasibility'] if (f['task'], f['order']) == ('paper-arc', 1))
    assert verdict['hsm_at_30_m_min']['20'] == arc['within_tolerance']


def test_hexa_sweep_runs_resumes_and_reports(capsys, line, tmp_path):
    spec = tmp_path / 'spec.yaml'
    spec.write_text(f'name: cli\ntask: {line}\nerrors: off\nparameters:\n  order: [1, 3]\n  T_p_ms: [5, 10]\n')
    out_dir = tmp_path / 'out'
    code, out, _ = run(capsys, 'sweep', str(spec), '--out', str(out_dir), '--workers', '1', '--max-runs', '3')
    assert code == 0 and 'incomplete: run the same command again to resume' in out
    assert len(read_table(out_dir / 'runs.csv')) == 3
    code, out, _ = run(capsys, 'sweep', str(spec), '--out', str(out_dir), '--workers', '2', '--json')
    doc = json.loads(out)
    assert code == 0 and (doc['runs'], doc['skipped'], doc['executed'], doc['complete']) == (4, 3, 1, True)
    assert doc['summary']['ok'] == 4 and doc['parquet'].endswith('runs.parquet')
    code, out, _ = run(capsys, 'sweep', str(spec), '--out', str(out_dir))
    assert (
        code == 0
        and out.startswith('Sweep cli: ')
        and '0 run(s) now (0 failed), 4 already in the table; complete.' in out
    )


def test_hexa_montecarlo_feasibility_and_budget(capsys, line, tmp_path):
    code, out, _ = run(
        capsys,
        'montecarlo',
        line,
        '--order',
        '1',
        '--draws',
        '4',
        '--workers',
        '2',
        *NO_FIRST_TICK_DRAWS,
        '--json',
        '--out',
        str(tmp_path / 'mc'),
    )
    mc = json.loads(out)
    assert code == 0 and mc['draws'] == 4 and mc['ok'] == 4 and mc['first_seed'] == 0
    assert mc['stats']['max'] == max(mc['values'])
    assert (tmp_path / 'mc' / 'montecarlo.md').exists() and len(read_table(tmp_path / 'mc' / 'runs.csv')) == 4
    code, out, _ = run(
        capsys,
        'feasibility',
        line,
        '--errors',
        'off',
        '--orders',
        '1',
        '--tps',
        '10',
        '--tolerance',
        '1',
        '--workers',
        '1',
        '--json',
    )
    fm = json.loads(out)
    cell = fm['cells'][0]
    assert code == 0 and cell['status'] == 'limit' and cell['first_outside_m_min'] - cell['max_feed_m_min'] == 0.5
    code, out, _ = run(capsys, 'budget', line, '--order', '3', '--workers', '2', '--out', str(tmp_path / 'b'))
    assert code == 0 and out.splitlines()[0].startswith('error budget of finish_um (µm): line')
    assert [line_.split()[0] for line_ in out.splitlines()[3:10]] == [  # title, header, rule, rows
        'cad',
        'sensor',
        'configuration',
        'fkp',
        'timing',
        'digitization',
        'async',
    ]
    assert (tmp_path / 'b' / 'budget.png').exists()
    assert out.splitlines()[10].split()[0] == 'none' and out.splitlines()[11].startswith('  all together')
    page = (tmp_path / 'b' / 'budget.html').read_text()
    assert page.count('<img src="data:image/png;base64,') == 1 and 'Provenance' in page
    assert '## Provenance' in (tmp_path / 'b' / 'budget.md').read_text()


def test_bad_input_is_one_line_and_exit_2(capsys, line, tmp_path):
    bad = tmp_path / 'bad.yaml'
    bad.write_text(f'task: {line}\nparameters:\n  foo: [1, 2]\n')
    assert usage_error(capsys, 'sweep', str(bad)).startswith(f'{bad}:3:3: parameters.foo: unknown parameter')
    assert usage_error(capsys, 'sweep', str(tmp_path / 'none.yaml')).endswith(
        'none.yaml: cannot read: No such file or directory'
    )
    assert usage_error(capsys, 'paper', '--ts', '6') == "--ts 6.0 ms must not exceed the study's shortest T_p, 5 ms"
    assert usage_error(capsys, 'paper', '--workers', '2', '--scheduler', 'tcp://127.0.0.1:8786').startswith(
        '--workers and --scheduler exclude each other'
    )
    assert usage_error(capsys, 'paper', '--graph', '--workers', '2').startswith('--graph runs the cases one after')
    assert usage_error(capsys, 'paper', '--set', 'nonsense=1').startswith('--set nonsense=1: unknown setting (known: ')
    assert (
        usage_error(capsys, 'budget', line, '--errors', 'off')
        == 'budget: --errors off leaves no error source to budget'
    )
    metric = usage_error(capsys, 'montecarlo', line, '--metric', 'dev_source')
    assert metric.startswith('--metric dev_source: expected one of eps_max_um,') and ' finish_um,' in metric
    assert (
        usage_error(capsys, 'feasibility', line, '--feed-range', '50', '10')
        == '--feed-range 50 10: need 0.001 <= LO < HI <= 1000 m/min'
    )
    assert (
        usage_error(capsys, 'feasibility', line, '--tps', '2', '--ts', '3')
        == '--ts 3.0 ms must not exceed the shortest --tps, 2 ms'
    )
    assert usage_error(capsys, 'montecarlo', 'no-such-task', '--draws', '1', '--workers', '1').startswith(
        'no-such-task: no such task'
    )
    assert usage_error(capsys, 'budget', line, '--machine', 'nomachine').startswith('nomachine: no such machine')
    assert usage_error(capsys, 'feasibility', str(bad)).startswith(f"{bad}:1:7: unknown key 'task'")


def test_no_progress_bar_without_a_terminal():
    from hexa_eval.cli.progress import progress_bar

    assert not sys.stderr.isatty()
    with progress_bar('x') as progress:
        assert progress is None
