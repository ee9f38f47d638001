"""The node SDK in the graph: a minimal AxisNode subclass runs in it; examples/my_servo, built by
colcon, swapped in with `hexa run --replace servo=my_servo/my_servo`, one process per node and
composed, gives the bits of `--servo pid`; a replacement that fails to start says so in one line."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from hexa_eval.exceptions import GraphError
from hexa_eval.graph.launcher import run_graph
from hexa_eval.graph.plan import load_node_class

ROOT = Path(__file__).resolve().parents[2]
HERE = Path(__file__).resolve().parent
SHORT_LINE = str(HERE / 'short_line.yaml')
VENV_BIN = Path(sys.executable).parent
SITE = f'lib/python{sys.version_info.major}.{sys.version_info.minor}/site-packages'
# hexa sim and hexa run agree on these; the rest is wall time or what only a graph reports
WALL_OR_GRAPH = {
    'wall_s',
    'missed_by_servo',
    'missed_cycle_share',
    'missed_cycles',
    'mode',
    'plant_skipped',
    'real_time_factor',
    'ticking_wall_s',
    'ticks_per_s',
    'ticks_timed',
}


@pytest.fixture(scope='module')
def short():
    from hexa_eval.runner import SimConfig

    return SimConfig(task=SHORT_LINE)


@pytest.fixture(scope='module')
def my_servo(tmp_path_factory):
    """examples/my_servo built by colcon (a plain install) in a workspace of its own; the
    environment its install/setup.bash gives (AMENT_PREFIX_PATH, PYTHONPATH) for the test."""
    ws = tmp_path_factory.mktemp('ws')
    build = subprocess.run(
        [
            str(VENV_BIN / 'colcon'),
            '--log-base',
            str(ws / 'log'),
            'build',
            '--base-paths',
            str(ROOT / 'examples' / 'my_servo'),
            '--build-base',
            str(ws / 'build'),
            '--install-base',
            str(ws / 'install'),
        ],
        cwd=ws,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert build.returncode == 0, build.stdout[-2000:] + build.stderr[-2000:]
    prefix = ws / 'install' / 'my_servo'
    assert (prefix / 'lib' / 'my_servo' / 'my_servo').is_file()
    assert (prefix / 'share' / 'ament_index' / 'resource_index' / 'packages' / 'my_servo').is_file()
    saved = {k: os.environ.get(k) for k in ('AMENT_PREFIX_PATH', 'PYTHONPATH')}
    for key, path in (('AMENT_PREFIX_PATH', prefix), ('PYTHONPATH', prefix / SITE)):
        os.environ[key] = os.pathsep.join([str(path)] + ([saved[key]] if saved[key] else []))
    yield prefix
    for key, value in saved.items():
        if value is None:
            os.environ.pop(key, None)
        else:
            os.environ[key] = value


@pytest.fixture(scope='module')
def helper_prefix(tmp_path_factory):
    """A package prefix for tests/ros/sdk_helpers.py, as pip and colcon would lay it out: the
    ament index marker, lib/sdk_test/<executable> scripts, and in site-packages a .pth naming
    this directory and a dist-info with the node classes in the hexa_nodes group."""
    prefix = tmp_path_factory.mktemp('helpers') / 'sdk_test'
    (prefix / 'share' / 'ament_index' / 'resource_index' / 'packages').mkdir(parents=True)
    (prefix / 'share' / 'ament_index' / 'resource_index' / 'packages' / 'sdk_test').write_text('')
    (prefix / 'lib' / 'sdk_test').mkdir(parents=True)
    for exe, fn in (('echo', 'echo_main'), ('broken', 'broken_main')):
        script = prefix / 'lib' / 'sdk_test' / exe
        script.write_text(
            f'#!{sys.executable}\nimport sys\nsys.path.insert(0, {str(HERE)!r})\n'
            f'from sdk_helpers import {fn}\nraise SystemExit({fn}())\n'
        )
        script.chmod(0o755)
    site = prefix / SITE
    dist = site / 'sdk_test-0.0.dist-info'
    dist.mkdir(parents=True)
    (dist / 'METADATA').write_text('Metadata-Version: 2.1\nName: sdk_test\nVersion: 0.0\n')
    (dist / 'entry_points.txt').write_text(
        '[hexa_nodes]\necho = sdk_helpers:EchoServo\nbroken = sdk_helpers:BrokenServo\n'
    )
    (site / 'sdk_test.pth').write_text(f'{HERE}\n')
    old = os.environ['AMENT_PREFIX_PATH']
    os.environ['AMENT_PREFIX_PATH'] = f'{prefix}{os.pathsep}{old}'
    yield prefix
    os.environ['AMENT_PREFIX_PATH'] = old


def _json(args, env=None):
    run = subprocess.run(
        [sys.executable, '-m', 'hexa_eval.cli', *args, '--json'], capture_output=True, text=True, timeout=300, env=env
    )
    assert run.returncode == 0, run.stderr[-3000:]
    return json.loads(run.stdout)


def _metrics(doc):
    return {k: v for k, v in doc.items() if k not in WALL_OR_GRAPH}


def test_the_example_package_swapped_in_gives_the_builtin_pid_servos_bits(my_servo, short):
    assert load_node_class('my_servo', 'my_servo').__name__ == 'MyServo'  # the hexa_nodes entry point
    pid = _json(['sim', SHORT_LINE, '--servo', 'pid'])
    ideal = _json(['sim', SHORT_LINE])
    assert pid['eps_max_um'] != ideal['eps_max_um']  # the law matters on this task
    replace = ['--servo', 'pid', '--replace', 'servo=my_servo/my_servo']
    processes = _json(['run', SHORT_LINE, *replace])
    composed = _json(['run', SHORT_LINE, *replace, '--composed'])
    assert processes['mode'] == composed['mode'] == 'lockstep' and processes['missed_cycles'] == 0
    assert _metrics(processes) == _metrics(pid)
    assert _metrics(composed) == _metrics(pid)
    assert max(pid['following_error_max_um']) > 1.0  # a PID that lags: real numbers compared


def test_a_minimal_axis_node_from_a_test_helper_runs_composed(helper_prefix, short):
    from hexa_eval.runner import simulate

    result = run_graph(short, composed=True, replace={'servo': 'sdk_test/echo'})
    assert result.summary.to_dict() == simulate(short).summary.to_dict()  # the ideal servo's run


def test_a_replacement_that_fails_to_start_says_so_in_one_line(helper_prefix, short):
    with pytest.raises(GraphError) as err:
        run_graph(short, replace={'servo': 'sdk_test/broken'})
    message = str(err.value)
    assert '\n' not in message
    assert message.startswith('servo_') and 'exited with code 2 during the run (no law for axis' in message
    with pytest.raises(GraphError, match=r'^servo_1: no law for axis 1$'):
        run_graph(short, composed=True, replace={'servo': 'sdk_test/broken'})
    with pytest.raises(GraphError, match=r"^servo_1: sdk_test/nosuch: no entry point 'nosuch' in groups hexa_nodes"):
        run_graph(short, composed=True, replace={'servo': 'sdk_test/nosuch'})
    with pytest.raises(GraphError, match=r'^servo_1: nosuch_pkg: not in the ament index'):
        run_graph(short, composed=True, replace={'servo': 'nosuch_pkg/servo'})
