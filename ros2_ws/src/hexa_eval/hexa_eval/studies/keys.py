"""Run keys: a stable hash of every field of a run's SimConfig.

A task, machine or controller-profile file is replaced by the SHA-256 of its bytes (so moving a file keeps the key,
editing it does not). Runs with equal keys are the same run and are run once. Runs that share
the plant's first-tick exact FKP (same task, machine, feedrate, seed and error model) share a
cache group, so a worker pays the ~1 s msolve solve once per group.
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
from importlib import resources
from pathlib import Path

from hexa_eval.runner import SimConfig


# -- keys -----------------------------------------------------------------------------------------
@functools.lru_cache(maxsize=256)
def _digest(kind: str, name: str, mtime_ns: int) -> str:
    """sha256 of a task, machine or profile: of its file's bytes, or of the built-in's resource."""
    package, folder = _BUILTIN_FOLDERS[kind]
    if mtime_ns < 0:  # built-in
        data = (resources.files(package) / folder / f'{name}.yaml').read_bytes()
    else:
        data = Path(name).read_bytes()
    return 'sha256:' + hashlib.sha256(data).hexdigest()


_BUILTIN_FOLDERS = {
    'task': ('hexa_cam', 'tasks'),
    'machine': ('hexa_plant', 'machines'),
    'controller': ('hexa_cnc', 'profiles'),
}


def _builtins(kind: str) -> list[str]:
    from hexa_cam.task import builtin_tasks
    from hexa_cnc.controller import builtin_profiles
    from hexa_plant.config import builtin_machines

    return {'task': builtin_tasks, 'machine': builtin_machines, 'controller': builtin_profiles}[kind]()


def _identity(kind: str, name: str) -> str:
    builtins = _builtins(kind)
    if name in builtins:
        return f'{name}@' + _digest(kind, name, -1)
    try:
        return _digest(kind, name, os.stat(name).st_mtime_ns)
    except OSError:
        return name  # missing: the run fails and is recorded under this name


def run_key(c: SimConfig) -> str:
    """Stable hash of every field of a run (16 hex digits)."""
    doc = c.to_dict()
    doc['task'] = _identity('task', c.task)
    doc['machine'] = _identity('machine', c.machine)
    doc['controller'] = _identity('controller', c.controller)
    if c.controller_machine is not None:
        doc['controller_machine'] = _identity('machine', c.controller_machine)
    text = json.dumps(doc, sort_keys=True, separators=(',', ':'), allow_nan=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def cache_group(c: SimConfig) -> tuple:
    """Runs that start from the same first-tick leg lengths on the same true machine share the
    plant's exact FKP solve: everything but order, cycle times, servo and tolerance."""
    return (c.task, c.machine, c.feed_m_min, c.seed, c.errors)
