"""Progress on stderr, nothing but the asked-for output on stdout: commands run as a user runs
them in a terminal (stderr on a pseudo-terminal, so the bar shows) with stdout to a pipe."""

import json
import os
import pty
import re
import subprocess
import sys
import threading
from pathlib import Path

import pytest

from hexa_eval.bag import message_counts

SHORT_LINE = str(Path(__file__).resolve().parents[1] / 'ros' / 'short_line.yaml')
ANSI = re.compile(r'\x1b\[[0-9;?]*[A-Za-z]')
COUNT = re.compile(r'(\d+)/(\d+|\?)')


def run_in_terminal(*argv, timeout_s=600):
    """(exit code, stdout bytes, stderr lines): stderr on a pty, ANSI codes removed, split at CR and LF."""
    master, slave = pty.openpty()
    env = {**os.environ, 'COLUMNS': '120', 'TERM': 'xterm-256color'}
    env.pop('NO_COLOR', None)
    proc = subprocess.Popen(
        [sys.executable, '-m', 'hexa_eval.cli', *argv],
        stdout=subprocess.PIPE,
        stderr=slave,
        stdin=subprocess.DEVNULL,
        env=env,
    )
    os.close(slave)
    chunks = []

    def pump():
        while True:
            try:
                b = os.read(master, 65536)
            except OSError:  # EIO: the child closed its end
                break
            if not b:
                break
            chunks.append(b)

    reader = threading.Thread(target=pump, daemon=True)
    reader.start()
    try:
        out, _ = proc.communicate(timeout=timeout_s)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    reader.join(timeout=10)
    os.close(master)
    text = ANSI.sub('', b''.join(chunks).decode('utf-8', 'replace'))
    return proc.returncode, out, [ln.strip() for ln in re.split(r'[\r\n]+', text) if ln.strip()]


def bar_counts(lines, label):
    """(done, total) of every drawn line of the bar `label`; total None while it was unknown."""
    out = []
    for ln in lines:
        if ln.startswith(label):
            if 'starting' in ln:
                out.append((0, None))
                continue
            m = COUNT.search(ln)
            assert m, ln
            assert m.group(2) != '?', ln  # a bar without a total
            out.append((int(m.group(1)), int(m.group(2))))
    return out


def check_bar(lines, label, total=None):
    counts = [c for c in bar_counts(lines, label) if c[1] is not None]
    assert counts, f'no progress line for {label!r} in {lines[-5:]}'
    assert counts[-1][0] == counts[-1][1] and (total is None or counts[-1][1] == total), counts[-3:]
    assert all(0 <= d <= t for d, t in counts)
    drawn = [ln for ln in lines if ln.startswith(label) and COUNT.search(ln)]
    assert all('eta' in ln for ln in drawn)  # and its time to go
    return counts


def test_sim_json_under_a_terminal_is_one_json_object_and_the_bar_is_on_stderr():
    code, out, err = run_in_terminal('sim', SHORT_LINE, '--order', '1', '--json')
    assert code == 0, err[-5:]
    text = out.decode('utf-8')
    assert text.endswith('}\n') and text.count('\n') == 1  # one line, no blank line before or after
    doc = json.loads(text)
    assert doc['order'] == 1 and doc['finish_um'] > 0
    check_bar(err, 'simulating')


def test_montecarlo_json_under_a_terminal(tmp_path):
    code, out, err = run_in_terminal('montecarlo', SHORT_LINE, '--draws', '3', '--workers', '1', '--json')
    assert code == 0, err[-5:]
    doc = json.loads(out.decode('utf-8'))  # nothing else on stdout
    assert out.decode('utf-8').strip().count('\n') == 0
    assert doc['draws'] == doc['ok'] == 3
    check_bar(err, 'monte carlo', total=3)


def test_paper_shows_the_runs_then_the_figures_with_totals_and_json_stays_alone(tmp_path):
    """`hexa paper` (orders 3: 10 runs, 6 figures): a total from the start, the figures counted."""
    code, out, err = run_in_terminal(
        'paper', '--errors', 'off', '--orders', '3', '--workers', '2', '--out', str(tmp_path), '--json'
    )
    # 1: a case failed (an exact FKP timed out on a loaded machine); stdout and the bars still hold
    assert code in (0, 1), err[-5:]
    doc = json.loads(out.decode('utf-8'))
    assert len(doc['cases']) == 10 and doc['report'] == str(tmp_path / 'report.md')
    assert code == (0 if all(c['ok'] for c in doc['cases']) else 1)
    check_bar(err, 'checking the task and machine', total=1)  # the seconds before the first run
    runs = check_bar(err, 'paper study', total=10)
    assert runs[0] == (0, 10)  # the total before the first run ends (not 0/?)
    figures = list((tmp_path / 'figures').glob('*.png'))
    assert len(figures) == 6 or code == 1  # 4 groups and 2 paths when every case ran
    assert figures  # a group with one case that ran is still drawn
    check_bar(err, 'paper figures', total=len(figures))
    assert (tmp_path / 'report.html').stat().st_size > 0


@pytest.mark.parametrize('argv', [('sim', SHORT_LINE, '--order', '1')])
def test_the_text_output_has_no_terminal_codes_on_stdout(argv):
    code, out, err = run_in_terminal(*argv)
    assert code in (0, 1), err[-5:]
    text = out.decode('utf-8')
    assert '\x1b' not in text and '━' not in text  # the bar stayed on stderr
    assert text.splitlines()[0] == f'{SHORT_LINE} on paper'


def test_calibrate_counts_its_steps_and_its_monte_carlo_its_calibrations(tmp_path):
    code, out, err = run_in_terminal('calibrate', 'paper', '--out', str(tmp_path), '--json')
    assert code == 0, err[-5:]
    assert json.loads(out.decode('utf-8'))['observable']  # nothing else on stdout
    assert check_bar(err, 'calibrate', total=2)[0] == (0, 2)  # identify, write the outputs
    code, out, err = run_in_terminal('calibrate', 'paper', '--monte-carlo', '3', '--json')
    assert code == 0, err[-5:]
    assert json.loads(out.decode('utf-8'))['draws'] == 3
    check_bar(err, 'calibrations', total=3)


def test_analyze_shows_its_reading_of_the_bag(tmp_path):
    bag = tmp_path / 'bag'
    run = subprocess.run(
        [sys.executable, '-m', 'hexa_eval.cli', 'run', SHORT_LINE, '--composed', '--bag', str(bag), '--json'],
        capture_output=True,
        timeout=300,
    )
    assert run.returncode == 0, run.stderr[-500:]
    code, out, err = run_in_terminal('analyze', str(bag), '--json')
    assert code == 0, err[-5:]
    again, ran = json.loads(out.decode('utf-8')), json.loads(run.stdout)  # nothing else on stdout
    assert (again['finish_um'], again['dev_max_um']) == (ran['finish_um'], ran['dev_max_um'])
    total = sum(message_counts(bag).values())
    check_bar(err, 'reading the bag', total=total)
