"""Both G-code front ends over LinuxCNC's own corpus: programs per second, how many become a task with
feed moves, and why the others are refused; prints one JSON object.

The corpus is every .ngc of a LinuxCNC source snapshot (a git directory or a checkout: --src DIR,
or $HEXA_LINUXCNC_SRC), extracted with the INIs, parameter files, tool tables and Python files of
configs/, nc_files/, tests/ and lib/python/ into a temporary folder (nothing of LinuxCNC is kept).

Each program is read by
- hexa: hexa's own front end (hexa_cam.gcode.load_gcode -> Task);
- linuxcnc: LinuxCNC's interpreter (hexa_cam.linuxcnc_interpreter.load_linuxcnc -> Task), with its
  configuration's INI where it has one, by this rule: an INI in the program's own folder (one whose
  SUBROUTINE_PATH or [DISPLAY] PROGRAM_PREFIX names that folder first, then the first by name); else
  the configs/**/*.ini whose SUBROUTINE_PATH or PROGRAM_PREFIX names the program's folder, nearest
  first (longest common path); else none (the minimal INI of hexa_cam.linuxcnc_interpreter);
- linuxcnc_no_ini: LinuxCNC's interpreter without any INI.
A program is accepted when it becomes a Task with at least one feed (non-rapid) segment. Refusal
reasons are tallied after replacing numbers and names by placeholders.
"""

from __future__ import annotations

import argparse
import collections
import json
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from hexa_cam import linuxcnc_interpreter as lc
from hexa_cam.exceptions import TaskError
from hexa_cam.gcode import load_gcode

KEEP = re.compile(r'^(configs|nc_files|tests|lib/python)/.*\.(ngc|ini|var|tbl|py|inc|txt)$')
TIMEOUT_S = 20.0  # per program (an endless O-word loop)

# hexa's own front end: its messages -> the reasons the issue tallies
HEXA_REASONS = [
    ('O words', 'O-words (subroutines, loops)'),
    ('the first move must be a G0', 'a first move that is not an absolute G0 X Y Z'),
    ("parameters ('#')", 'parameters (#)'),
    ("expressions ('[...]')", 'expressions ([...])'),
    ('work offsets other than G54', 'G55-G59.3 work offsets'),
    ('coordinate offsets', 'coordinate offsets (G10, G92, G52)'),
    ('canned cycles', 'canned cycles'),
    ('tool length offsets', 'tool length offsets (G43)'),
    ('cutter radius compensation', 'cutter radius compensation'),
    ('probing', 'probing'),
    ('splines', 'splines (G5)'),
    ('NURBS', 'NURBS (G5.2)'),
    ('homing and machine-coordinate', 'G28/G30/G53'),
    ('feed in units per minute', 'G93/G95 feed modes'),
    ('spindle-synchronised', 'spindle-synchronised motion'),
    ('lathe', 'lathe modes'),
    ('C, U, V, W', 'C/U/V/W axes'),
    ('unknown M', 'M codes hexa does not know'),
    ('program has no', 'no motion'),
]


def reason_of(message: str, table=None) -> str:
    for key, label in table or ():
        if key in message:
            return label
    text = re.sub(r'#<[^>]*>', '#<name>', message)
    text = re.sub(r'[oO]<[^>]*>', 'o<name>', text)
    text = re.sub(r'\([^)]*\)', '(...)', text)
    text = re.sub(r"'[^']*'", "'...'", text)
    text = re.sub(r'[-+]?\d+(\.\d+)?', 'N', text)
    text = re.sub(r'\S*/\S*', 'PATH', text)  # file names in messages
    return text.strip()[:80]


def extract(src: Path, dest: Path) -> str:
    """The snapshot's files of interest into dest; returns the commit."""
    git = ['git', '-C', str(src)]
    commit = subprocess.run(git + ['rev-parse', 'HEAD'], capture_output=True, text=True, check=True).stdout.strip()
    listing = subprocess.run(git + ['ls-tree', '-r', 'HEAD'], capture_output=True, text=True, check=True).stdout
    wanted = []
    for row in listing.splitlines():
        meta, _, path = row.partition('\t')
        if meta.split()[1] == 'blob' and KEEP.match(path):
            wanted.append((meta.split()[2], path))
    batch = subprocess.run(
        git + ['cat-file', '--batch'],
        input=''.join(f'{sha}\n' for sha, _ in wanted).encode(),
        capture_output=True,
        check=True,
    ).stdout
    pos = 0
    for sha, path in wanted:
        end = batch.index(b'\n', pos)
        header = batch[pos:end].split()
        pos = end + 1
        if len(header) < 3 or header[1] == b'missing':
            continue  # absent from the snapshot (its largest files)
        size = int(header[2])
        target = dest / path
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_bytes(batch[pos : pos + size])
        pos += size + 1
    return commit


def subroutine_dirs(ini: Path) -> list[Path]:
    """The folders an INI's programs come from: its SUBROUTINE_PATH and [DISPLAY] PROGRAM_PREFIX."""
    try:
        sections = lc.read_ini(ini)
    except OSError:
        return []
    values = sections.get('RS274NGC', {}).get('SUBROUTINE_PATH', [])[:1]
    values += sections.get('DISPLAY', {}).get('PROGRAM_PREFIX', [])[:1]
    dirs = []
    for value in values:
        for entry in value.split(':'):
            if entry.strip():
                dirs.append(Path(os.path.normpath(ini.parent / os.path.expanduser(entry.strip()))))
    return dirs


def choose_ini(program: Path, inis: list[Path], covers: dict) -> Path | None:
    folder = program.parent
    here = sorted(i for i in inis if i.parent == folder)
    if here:
        return sorted(here, key=lambda i: (folder not in covers[i], i.name))[0]
    covering = [i for i in inis if folder in covers[i] and '/configs/' in str(i)]
    if not covering:
        return None

    def common(i):
        return len(os.path.commonpath([str(i.parent), str(folder)]))

    return sorted(covering, key=lambda i: (-common(i), str(i)))[0]


def run_front_end(programs, load) -> dict:
    accepted, reasons, times = 0, collections.Counter(), []
    for program, ini in programs:
        t0 = time.perf_counter()
        try:
            task = load(program, ini)
            ok = any(not r for r in task.rapid)
            accepted += ok
            if not ok:
                reasons['only rapids'] += 1
        except TaskError as exc:
            message = getattr(exc, 'message', None) or str(exc)
            reasons[message] += 1
        times.append(time.perf_counter() - t0)
    return {'accepted': accepted, 'wall_s': sum(times), 'reasons': reasons}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    p.add_argument('--src', default=os.environ.get('HEXA_LINUXCNC_SRC'), help='LinuxCNC source snapshot (git)')
    p.add_argument('--limit', type=int, default=None, help='only the first N programs (a quick look)')
    args = p.parse_args(argv)
    if not args.src:
        print(json.dumps({'skipped': 'no LinuxCNC source snapshot: --src DIR or HEXA_LINUXCNC_SRC'}))
        return 0
    if not lc.available():
        print(json.dumps({'skipped': lc.unavailable_reason()}))
        return 0
    with tempfile.TemporaryDirectory(prefix='hexa-corpus-') as tmp:
        root = Path(tmp)
        commit = extract(Path(args.src), root)
        programs = sorted(root.rglob('*.ngc'))[: args.limit]
        inis = sorted(root.rglob('*.ini'))
        covers = {i: subroutine_dirs(i) for i in inis}
        chosen = [(prog, choose_ini(prog, inis, covers)) for prog in programs]

        def hexa(prog, ini):
            return load_gcode(prog)

        def linuxcnc(prog, ini):
            return lc.load_linuxcnc(prog, ini=None if ini is None else str(ini), timeout_s=TIMEOUT_S)

        def linuxcnc_no_ini(prog, ini):
            return lc.load_linuxcnc(prog, timeout_s=TIMEOUT_S)

        out = {
            'snapshot': commit,
            'programs': len(programs),
            'with_ini': sum(ini is not None for _, ini in chosen),
            'front_ends': {},
        }
        for name, load, table in (
            ('hexa', hexa, HEXA_REASONS),
            ('linuxcnc', linuxcnc, None),
            ('linuxcnc_no_ini', linuxcnc_no_ini, None),
        ):
            r = run_front_end(chosen, load)
            tally = collections.Counter()
            for message, n in r['reasons'].items():
                tally[reason_of(message, table)] += n
            out['front_ends'][name] = {
                'accepted': r['accepted'],
                'refused': len(programs) - r['accepted'],
                'programs_per_s': len(programs) / r['wall_s'] if r['wall_s'] else None,
                'wall_s': r['wall_s'],
                'reasons': dict(tally.most_common(15)),
            }
            print(f'{name}: {r["accepted"]}/{len(programs)} in {r["wall_s"]:.1f} s', file=sys.stderr)
    print(json.dumps(out, indent=1))
    return 0


if __name__ == '__main__':
    sys.exit(main())
