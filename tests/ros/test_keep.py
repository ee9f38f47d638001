"""`hexa run --keep DIR`: the parameter files the launcher generated and every node's log stay in DIR
after a real run (not deleted with the temporary directory); each file is the node's plan in the ROS 2
parameters file format, each log the node's stdout and stderr. A DIR that cannot be one is refused before
any node starts: one line, exit 2."""

import json
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from hexa_eval.graph.plan import node_plan
from hexa_eval.runner import SimConfig

SHORT_LINE = str(Path(__file__).with_name('short_line.yaml'))


def hexa(*args, timeout=300):
    return subprocess.run(
        [sys.executable, '-m', 'hexa_eval.cli', *map(str, args)], capture_output=True, text=True, timeout=timeout
    )


def test_a_kept_run_leaves_its_parameter_files_and_node_logs(tmp_path):
    keep = tmp_path / 'kept' / 'run1'  # created, with its parent
    proc = hexa('run', SHORT_LINE, '--keep', keep, '--json')
    assert proc.returncode == 0, proc.stderr[-2000:]
    result = json.loads(proc.stdout)
    plan = node_plan(SimConfig(task=SHORT_LINE), mode='lockstep', bag_dir=None)
    names = [s.name for s in plan]
    assert {'cam', 'path_follower', 'servo_1', 'servo_6', 'plant', 'evaluator'} <= set(names)
    assert sorted(p.name for p in keep.glob('*.yaml')) == sorted(f'{n}.yaml' for n in names)
    for spec in plan:  # what the node was started with: its plan, in the ROS 2 parameters file format
        doc = yaml.safe_load((keep / f'{spec.name}.yaml').read_text())
        ((_, body),) = doc.items()
        assert body == {'ros__parameters': spec.params}, spec.name
    assert sorted(p.name for p in (keep / 'logs').glob('*.log')) == sorted(f'{n}.log' for n in names)
    # each node's stdout and stderr (empty on a clean run: the nodes say nothing at log level info)
    assert all((keep / 'logs' / f'{n}.log').is_file() for n in names)
    assert result['eps_max_um'] >= 0.0


@pytest.mark.parametrize('under, why', [('file', 'exists and is not a directory'), ('file/sub', 'cannot be created')])
def test_a_keep_dir_that_cannot_be_one_is_one_line_and_exit_2(tmp_path, under, why):
    (tmp_path / 'file').write_text('a file, not a directory')
    bad = tmp_path / under
    proc = hexa('run', SHORT_LINE, '--keep', bad, timeout=60)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f'--keep {bad}: {why}'), proc.stderr
    assert 'Traceback' not in proc.stderr
