"""LinuxCNC's command and status channels (NML shared memory, the ``linuxcnc`` module) in a child process.

The session talks to it over its stdin/stdout, one JSON object a line. It is a process of its own
because the ``linuxcnc`` module keeps the status buffer's shared memory attached after its objects
are gone (the command channel's internal status channel is never released): only a process that
ends lets go of every segment, so the session leaves none behind. The module also maps the tool
table from ``$HOME/.tool.mmap``: this process runs with LinuxCNC's HOME.

    python -m hexa_cnc.linuxcnc_real.nml_driver NMLFILE MODULE_PATH

Requests: {"op": "ready", "timeout_s": T} | {"op": "prepare", "timeout_s": T} | {"op": "open", "path": P}
| {"op": "run"} | {"op": "poll"}. Replies: {"ok": true, ...} or {"error": text} (a LinuxCNC error
message, from its error channel) or {"fail": text} (the driver could not do it: timeout, stopped).
"""

from __future__ import annotations

import importlib.util
import json
import sys
import time

N_JOINTS = 6


class _Failed(Exception):
    pass


class _LinuxcncError(Exception):
    pass


def _load(path: str):
    spec = importlib.util.spec_from_file_location('linuxcnc', path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


class Driver:
    def __init__(self, lc, nmlfile: str):
        self.lc = lc
        lc.nmlfile = nmlfile
        self.stat = self.command = self.errors = None

    def ready(self, timeout_s: float):
        lc = self.lc
        deadline = time.monotonic() + timeout_s
        while True:
            try:
                if self.stat is None:
                    self.stat = lc.stat()
                self.stat.poll()
                if self.stat.task_state != 0:
                    break
            except lc.error:
                pass
            if time.monotonic() > deadline:
                raise _Failed('LinuxCNC status never became valid')
            time.sleep(0.02)
        self.command, self.errors = lc.command(), lc.error_channel()
        return {}

    def _check_errors(self):
        message = self.errors.poll()
        if message:
            kind, text = message
            if kind in (self.lc.NML_ERROR, self.lc.OPERATOR_ERROR):
                raise _LinuxcncError(text)

    def _wait(self, done, what: str, timeout_s: float):
        deadline = time.monotonic() + timeout_s
        while True:
            self.stat.poll()
            self._check_errors()
            if done(self.stat):
                return
            if time.monotonic() > deadline:
                raise _Failed(f'timed out after {timeout_s:g} s while {what}')
            time.sleep(0.005)

    def prepare(self, timeout_s: float):
        lc, c = self.lc, self.command
        c.state(lc.STATE_ESTOP_RESET)
        self._wait(lambda s: s.task_state == lc.STATE_ESTOP_RESET, 'leaving estop', timeout_s)
        c.state(lc.STATE_ON)
        self._wait(lambda s: s.task_state == lc.STATE_ON, 'switching the machine on', timeout_s)
        c.mode(lc.MODE_MANUAL)
        self._wait(lambda s: s.task_mode == lc.MODE_MANUAL, 'entering manual mode', timeout_s)
        c.home(-1)
        self._wait(lambda s: all(s.homed[:N_JOINTS]), 'homing', timeout_s)
        c.mode(lc.MODE_AUTO)
        self._wait(lambda s: s.task_mode == lc.MODE_AUTO, 'entering auto mode', timeout_s)
        return {'joints_mm': list(self.stat.joint_actual_position[:N_JOINTS])}

    def open(self, path: str, timeout_s: float = 10.0):
        self.command.program_open(path)
        self._wait(lambda s: s.file == path, 'opening the program', timeout_s)
        return {}

    def run(self):
        self.command.auto(self.lc.AUTO_RUN, 0)
        return {}

    def poll(self):
        self.stat.poll()
        self._check_errors()
        return {'idle': self.stat.interp_state == self.lc.INTERP_IDLE}


def main(argv=None) -> int:
    nmlfile, module_path = (argv or sys.argv[1:])[:2]
    driver = Driver(_load(module_path), nmlfile)
    out = sys.stdout
    for line in sys.stdin:
        request = json.loads(line)
        op = request.pop('op')
        try:
            reply = {'ok': True, **getattr(driver, op)(**request)}
        except _LinuxcncError as exc:
            reply = {'error': str(exc)}
        except _Failed as exc:
            reply = {'fail': str(exc)}
        except Exception as exc:  # the module's own errors (linuxcnc.error, SystemError): reported, not fatal
            reply = {'fail': f'{type(exc).__name__}: {exc}'}
        out.write(json.dumps(reply) + '\n')
        out.flush()
    return 0


if __name__ == '__main__':
    sys.exit(main())
