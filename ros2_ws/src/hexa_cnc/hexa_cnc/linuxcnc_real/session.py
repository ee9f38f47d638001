"""A session of the real LinuxCNC 2.9: start it headless, run one program, stream its joint commands.

    with LinuxcncSession(machine, T_s_s=0.001, home_position_mm=start) as session:   # start + ready
        session.prepare()                            # estop off, machine on, home all, auto mode
        for index, joints_mm in session.run(program_path):    # batches while the program runs
            ...                                      # index (n,) servo periods, joints_mm (n, 6) leg lengths

LinuxCNC's servo time of a sample is ``index * T_s`` (index counted by HAL's sampler, one per
servo period, from the first period with the run marker up: a HAL bit the session raises just
before the run command and lowers once the interpreter is idle again, sampled with the joints, so
that the run's first and last servo periods are known exactly whatever the stream's latency). The
program has ended when LinuxCNC's interpreter is idle (program_status IDLE) and the marker's fall
has been read. An error on LinuxCNC's error channel while the program runs ends it: a following
error, a kinematics error or a joint soft limit is a :class:`hexa_cnc.exceptions.ControllerAbort`
with LinuxCNC's own message; LinuxCNC stopping by itself is a LinuxcncError.

How it runs, and what it leaves (nothing):

- ``rtapi_app`` refuses to run as root: when the caller is root the whole of LinuxCNC (the
  ``linuxcnc`` script, ``halsampler``, ``halcmd``) runs as the system user ``hexa-rtapi`` (created
  with ``useradd --system --no-create-home --shell /usr/sbin/nologin`` on first use when absent;
  its HOME is the session's directory, in /tmp); a non-root caller runs it as itself. A start that
  fails because another program holds one of LinuxCNC's fixed SysV keys for a moment is retried.
- Command and status go through the ``linuxcnc`` Python module (NML shared memory; the module is
  loaded by file path from the system's dist-packages), in a child process (nml_driver: the module
  keeps a shared-memory segment attached for as long as the process that used it lives). The NML
  file written for the session is LinuxCNC's own without its ``TCP=5005`` option, so
  ``linuxcncsvr`` listens on no port, and the display is hexa's script (no linuxcncrsh, which
  would listen on 0.0.0.0:5007).
- LinuxCNC takes the global lock ``/tmp/linuxcnc.lock`` and fixed shared-memory keys: one LinuxCNC
  per machine. A session refuses to start while the lock exists (the ``linuxcnc`` script would
  otherwise kill the other instance's processes by name).
- Closing asks the display to exit (LinuxCNC's own orderly shutdown), then ends by PID (SIGTERM,
  then SIGKILL) what of the session is still alive, removes the SysV shared-memory segments and
  semaphores, the /dev/shm entries and the lock file that appeared with the session and belong to
  its user, and the session's directory. A crash of LinuxCNC, an exception or Ctrl-C in the caller
  all end in the same close; if the calling process dies, the display sees it and shuts LinuxCNC
  down, and the next session's start removes the dead one's directory and what LinuxCNC's own
  shutdown left of its IPC, owned by the session account (sweep_stale_sessions).
"""

from __future__ import annotations

import contextlib
import json
import os
import pwd
import queue
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from hexa_cnc.exceptions import ControllerAbort, LinuxcncError
from hexa_cnc.linuxcnc_real.config import N_JOINTS, RUN_MARKER, WrittenConfig, write_config

LINUXCNC = Path('/usr/bin/linuxcnc')
HALSAMPLER = Path('/usr/bin/halsampler')
HALCMD = Path('/usr/bin/halcmd')
STDBUF = Path('/usr/bin/stdbuf')
LINUXCNC_MODULE = Path('/usr/lib/python3/dist-packages/linuxcnc.cpython-311-x86_64-linux-gnu.so')
SYSTEM_NML = Path('/usr/share/linuxcnc/linuxcnc.nml')
LOCK_FILE = Path('/tmp/linuxcnc.lock')
SESSION_PARENT = '/tmp'
SESSION_PREFIX = 'hexa-lcnc-session-'
OWNER_FILE = 'owner'  # 'pid start-ticks' of the process that ran the session
RTAPI_USER = 'hexa-rtapi'
READY_TIMEOUT_S = 60.0
COMMAND_TIMEOUT_S = 10.0
SHUTDOWN_TIMEOUT_S = 15.0
KILL_GRACE_S = 3.0
#: After the interpreter is idle, samples still in the sampler FIFO are read for at most this long.
DRAIN_TIMEOUT_S = 2.0
#: No joint sample for this long while a program runs: LinuxCNC's motion has stopped (a crash).
STALL_TIMEOUT_S = 1.0
#: LinuxCNC's shutdown after a crash may wait on a realtime that is gone: it gets this long.
CRASHED_SHUTDOWN_TIMEOUT_S = 3.0
#: LinuxCNC exiting while it starts is retried this many times in all, START_RETRY_S apart.
START_ATTEMPTS = 3
START_RETRY_S = 1.0
#: Process names of a LinuxCNC session (what may be left running after a crash).
SESSION_PROCESSES = ('rtapi_app', 'linuxcncsvr', 'milltask', 'io', 'halcmd', 'halsampler', 'linuxcnc', 'inihal')

_FOLLOWING = re.compile(r'joint (\d+) following error')
_SOFT_LIMIT = re.compile(r'Exceeded (?:POSITIVE|NEGATIVE) soft limit \(([-+0-9.eE]+)\) on joint (\d+)')
_KINEMATICS = re.compile(r'kinematics', re.IGNORECASE)


def linuxcnc_available() -> str | None:
    """None when the real LinuxCNC can run here, else one line saying why not."""
    for path in (LINUXCNC, HALSAMPLER, LINUXCNC_MODULE):
        if not path.exists():
            return f'{path} is absent (install linuxcnc-uspace)'
    return None


def abort_from_message(text: str) -> ControllerAbort:
    """LinuxCNC's error text as a ControllerAbort (SEAM.md §3), joints numbered from 0 as LinuxCNC does."""
    m = _FOLLOWING.search(text)
    if m:
        return ControllerAbort('following_error', text, axis=int(m.group(1)))
    m = _SOFT_LIMIT.search(text)
    if m:
        return ControllerAbort('joint_limit', text, axis=int(m.group(2)), limit_mm=float(m.group(1)))
    if _KINEMATICS.search(text):
        return ControllerAbort('kinematics_error', text)
    return ControllerAbort('linuxcnc_error', text)


# ----------------------------------------------------------------------------------- system snapshot


def _sysv(kind: str) -> dict[int, int]:
    """{id: uid} of the SysV shared-memory segments ('shm') or semaphore sets ('sem')."""
    out = {}
    with open(f'/proc/sysvipc/{kind}') as f:
        header = f.readline().split()
        ident, uid = header.index('shmid' if kind == 'shm' else 'semid'), header.index('uid')
        for line in f:
            cols = line.split()
            if cols:
                out[int(cols[ident])] = int(cols[uid])
    return out


def listening_sockets() -> set[tuple[str, str, int, int]]:
    """(protocol, local address:port, uid, inode) of every listening TCP and bound UDP socket."""
    out = set()
    for proto, listen_state in (('tcp', '0A'), ('tcp6', '0A'), ('udp', '07'), ('udp6', '07')):
        with contextlib.suppress(OSError), open(f'/proc/net/{proto}') as f:
            next(f)
            for line in f:
                cols = line.split()
                if cols[3] == listen_state:
                    out.add((proto, cols[1], int(cols[7]), int(cols[9])))
    return out


def socket_inodes(pids) -> set[int]:
    """Inodes of the sockets the processes ``pids`` hold open."""
    out = set()
    for pid in pids:
        with contextlib.suppress(OSError):
            for fd in os.listdir(f'/proc/{pid}/fd'):
                with contextlib.suppress(OSError):
                    target = os.readlink(f'/proc/{pid}/fd/{fd}')
                    if target.startswith('socket:['):
                        out.add(int(target[8:-1]))
    return out


def _proc_info(pid: int) -> tuple[str, float, int] | None:
    """(name, start time in clock ticks, real uid) of a live process, None when gone or a zombie."""
    try:
        stat = Path(f'/proc/{pid}/stat').read_text()
        status = Path(f'/proc/{pid}/status').read_text()
    except OSError:
        return None
    uid = int(next(line for line in status.splitlines() if line.startswith('Uid:')).split()[1])
    name = stat[stat.index('(') + 1 : stat.rindex(')')]
    rest = stat[stat.rindex(')') + 2 :].split()
    if rest[0] == 'Z':
        return None
    return name, float(rest[19]), uid


def session_processes() -> dict[int, tuple[str, float, int]]:
    """Live processes whose name is one of LinuxCNC's: {pid: (name, start ticks, real uid)}."""
    out = {}
    for entry in os.listdir('/proc'):
        if entry.isdigit():
            info = _proc_info(int(entry))
            if info and info[0] in SESSION_PROCESSES:
                out[int(entry)] = info
    return out


def _dev_shm() -> dict[str, int]:
    out = {}
    for name in os.listdir('/dev/shm'):
        with contextlib.suppress(OSError):
            out[name] = os.stat(f'/dev/shm/{name}').st_uid
    return out


@dataclass
class Snapshot:
    """What exists of LinuxCNC's kind on the machine at one moment (before a session, after it)."""

    shm: dict[int, int]  # id -> owner uid
    sem: dict[int, int]
    dev_shm: dict[str, int]  # name -> owner uid
    sockets: set[tuple[str, str, int, int]]
    processes: dict[int, tuple[str, float, int]]
    lock: bool

    @classmethod
    def take(cls) -> 'Snapshot':
        return cls(_sysv('shm'), _sysv('sem'), _dev_shm(), listening_sockets(), session_processes(), LOCK_FILE.exists())

    def left_by(self, later: 'Snapshot', uid: int) -> dict:
        """What ``later`` holds that this snapshot did not and that belongs to ``uid`` (the user LinuxCNC
        ran as; its rtapi_app runs as root: any new one counts): the leftovers of a session. Other
        users' processes (other programs on the machine) are not a session's."""
        return {
            'shm': sorted(i for i, u in later.shm.items() if u == uid and i not in self.shm),
            'sem': sorted(i for i, u in later.sem.items() if u == uid and i not in self.sem),
            'dev_shm': sorted(n for n, u in later.dev_shm.items() if u == uid and n not in self.dev_shm),
            'sockets': sorted(s for s in later.sockets - self.sockets if s[2] == uid),
            'processes': sorted(
                pid
                for pid, info in later.processes.items()
                if (info[2] == uid or info[0] == 'rtapi_app') and self.processes.get(pid, (None, None))[1] != info[1]
            ),
            'lock': later.lock and not self.lock,
        }


# ----------------------------------------------------------------------------------------- the session


def _rtapi_account() -> tuple[int, int, str]:
    """(uid, gid, home-less name) LinuxCNC runs as: the caller when not root, else hexa-rtapi."""
    if os.geteuid() != 0:
        entry = pwd.getpwuid(os.geteuid())
        return entry.pw_uid, entry.pw_gid, entry.pw_name
    try:
        entry = pwd.getpwnam(RTAPI_USER)
    except KeyError:
        subprocess.run(
            ['useradd', '--system', '--no-create-home', '--home-dir', '/nonexistent', '--shell', '/usr/sbin/nologin']
            + [RTAPI_USER],
            check=True,
            capture_output=True,
        )
        entry = pwd.getpwnam(RTAPI_USER)
    return entry.pw_uid, entry.pw_gid, entry.pw_name


@dataclass
class Timings:
    started_s: float = 0.0  # monotonic time of start()
    ready_s: float | None = None  # LinuxCNC up (display started, status valid)
    prepared_s: float | None = None  # homed, auto mode: ready to run
    run_started_s: float | None = None
    run_ended_s: float | None = None
    closed_s: float | None = None


@dataclass
class RunResult:
    """The whole joint stream of one program run."""

    index: np.ndarray  # (n,) servo periods since the run started (0, 1, ...)
    joints_mm: np.ndarray  # (n, 6)
    T_s_s: float
    errors: list[str] = field(default_factory=list)

    @property
    def t_s(self) -> np.ndarray:
        return self.index * self.T_s_s


class LinuxcncSession:
    """One headless LinuxCNC for one believed machine; a context manager (see the module docstring)."""

    def __init__(
        self,
        machine,
        *,
        T_s_s: float,
        home_position_mm,
        home_rotation=None,
        profile: dict | None = None,
        keep_directory: bool = False,
        lock_wait_s: float = 0.0,
    ):
        problem = linuxcnc_available()
        if problem:
            raise LinuxcncError(f'linuxcnc-real: {problem}')
        self.machine = machine
        self.T_s_s = float(T_s_s)
        self._home = (home_position_mm, home_rotation)
        self._profile = profile
        self._keep = keep_directory
        self._lock_wait_s = float(lock_wait_s)
        self.timings = Timings()
        self.config: WrittenConfig | None = None
        self.before: Snapshot | None = None
        self.leftovers: dict | None = None
        self._proc: subprocess.Popen | None = None
        self._sampler: subprocess.Popen | None = None
        self._samples: queue.Queue = queue.Queue()
        self._reader: threading.Thread | None = None
        self._last_index = -1
        self._tracked: dict[int, tuple[str, float, int]] = {}
        self._driver: subprocess.Popen | None = None
        self._hal: subprocess.Popen | None = None
        self._opened: Path | None = None
        self._closed = False
        self._uid = self._gid = None
        self._crashed = False

    # -- life cycle -----------------------------------------------------------------------------

    def __enter__(self):
        self.start()
        return self

    def __exit__(self, *exc):
        self.close()
        return False

    @property
    def directory(self) -> Path | None:
        return self.config.directory if self.config else None

    @property
    def linuxcnc_pid(self) -> int | None:
        return self._proc.pid if self._proc else None

    def processes(self) -> dict[int, tuple[str, float, int]]:
        """The session's processes seen so far (LinuxCNC's, halsampler, halcmd, the NML driver): {pid: info}."""
        self._track()
        out = dict(self._tracked)
        for child in (self._driver, self._sampler, self._hal, self._proc):
            if child is not None and _proc_info(child.pid):
                out[child.pid] = _proc_info(child.pid)
        return out

    def start(self):
        """Write the configuration, start LinuxCNC as the unprivileged user, wait until it is up and
        the joint stream flows."""
        self.timings.started_s = time.monotonic()
        lock_deadline = time.monotonic() + self._lock_wait_s
        while LOCK_FILE.exists() and time.monotonic() < lock_deadline:
            time.sleep(0.2)  # another LinuxCNC (another session's) may be finishing
        if LOCK_FILE.exists():
            raise LinuxcncError(
                f'linuxcnc-real: {LOCK_FILE} exists: another LinuxCNC is running on this machine (one at a time)'
            )
        self.before = Snapshot.take()
        sweep_stale_sessions()
        for attempt in range(1, START_ATTEMPTS + 1):
            try:
                self._start()
                return
            except _StartFailed as exc:
                # LinuxCNC's fixed SysV keys (RTAPI's, HAL's) may be held for a moment by another
                # program of the machine (LinuxCNC's gcode module in another process): a new start
                self._shutdown()
                self._clean_ipc()
                if not self._keep:
                    shutil.rmtree(self.config.directory, ignore_errors=True)
                self._reset()
                if attempt == START_ATTEMPTS:
                    self.close()
                    raise LinuxcncError(f'{exc} (after {attempt} attempts)') from None
                time.sleep(START_RETRY_S)
            except BaseException:
                self.close()
                raise

    def _reset(self):
        """Forget a failed start's processes (ended by _shutdown) before the next attempt."""
        self._proc = self._sampler = self._driver = self._hal = self._reader = None
        self._samples = queue.Queue()
        self._last_index = -1
        self._tracked = {}
        self._opened = None
        self._crashed = False

    def _start(self):
        uid, gid, _ = _rtapi_account()
        self._uid, self._gid = uid, gid
        # in /tmp itself: the caller's TMPDIR may be private (a graph run's), and LinuxCNC's user must enter it
        directory = Path(tempfile.mkdtemp(prefix=SESSION_PREFIX, dir=SESSION_PARENT))
        os.chmod(directory, 0o755)
        (directory / OWNER_FILE).write_text(f'{os.getpid()} {_proc_info(os.getpid())[1]:.0f}\n')
        position, rotation = self._home
        self.config = write_config(
            directory,
            self.machine,
            T_s_s=self.T_s_s,
            home_position_mm=position,
            home_rotation=rotation,
            profile=self._profile,
            owner_pid=os.getpid(),
        )
        nml = directory / 'hexa.nml'
        nml.write_text(SYSTEM_NML.read_text().replace(' TCP=5005', ''))
        ini = self.config.ini_path
        ini.write_text(ini.read_text().replace('[EMC]\n', f'[EMC]\nNML_FILE = {nml}\n', 1))
        for path in [directory, *directory.iterdir()]:
            os.chown(path, uid, gid)
        env = {
            'PATH': '/usr/bin:/bin:/usr/sbin:/sbin',
            'HOME': str(directory),  # LinuxCNC's print files and its tool table mmap (.tool.mmap) live here
            'LANG': 'C',
        }
        self._env = env
        log = open(directory / 'linuxcnc.log', 'wb')
        self._proc = subprocess.Popen(
            [str(LINUXCNC), str(ini)],
            cwd=directory,
            env=env,
            user=uid,
            group=gid,
            extra_groups=[],
            stdin=subprocess.DEVNULL,
            stdout=log,
            stderr=subprocess.STDOUT,
            start_new_session=True,
        )
        log.close()
        deadline = time.monotonic() + READY_TIMEOUT_S
        while not self.config.ready_path.exists():
            self._track()
            if self._proc.poll() is not None:
                raise _StartFailed(
                    f'linuxcnc-real: LinuxCNC exited while starting (code {self._proc.returncode}): '
                    f'{self._log_tail()} | {self._log_tail("linuxcnc_debug.txt", 2)}'
                )
            if time.monotonic() > deadline:
                raise LinuxcncError(f'linuxcnc-real: LinuxCNC not up after {READY_TIMEOUT_S:g} s: {self._log_tail()}')
            time.sleep(0.02)
        self._track()
        # Command and status in a child process (nml_driver: why), with LinuxCNC's HOME (its tool mmap).
        self._driver = subprocess.Popen(
            [sys.executable, '-m', 'hexa_cnc.linuxcnc_real.nml_driver', str(nml), str(LINUXCNC_MODULE)],
            cwd=directory,
            env={**os.environ, 'HOME': str(directory)},
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=open(directory / 'nml_driver.log', 'wb'),
            start_new_session=True,
        )
        self._ask('ready', timeout_s=max(1.0, deadline - time.monotonic()))
        self._sampler = subprocess.Popen(
            # line-buffered (stdbuf): each servo period's line is readable as soon as halsampler has it
            [str(STDBUF), '-oL', str(HALSAMPLER), '-c', '0', '-t'],
            cwd=directory,
            env=env,
            user=uid,
            group=gid,
            extra_groups=[],
            stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE,
            stderr=open(directory / 'halsampler.log', 'wb'),
            start_new_session=True,
        )
        self._reader = threading.Thread(target=self._read_samples, name='halsampler-reader', daemon=True)
        self._reader.start()
        while self._last_index < 0:
            if self._sampler.poll() is not None:
                raise LinuxcncError(f'linuxcnc-real: halsampler exited: {self._log_tail("halsampler.log")}')
            if time.monotonic() > deadline:
                raise LinuxcncError('linuxcnc-real: no joint sample from halsampler')
            time.sleep(0.005)
        self._halcmd('sets', RUN_MARKER, '0')  # the persistent halcmd, started now rather than at the run
        self._track()
        self.timings.ready_s = time.monotonic()

    def _read_samples(self):
        """Halsampler's lines ('index j0 ... j5 marker') to the queue, in batches of what arrived together;
        None at its end."""
        fd = self._sampler.stdout.fileno()
        pending = b''
        while True:
            chunk = os.read(fd, 65536)
            if not chunk:
                break
            pending += chunk
            lines = pending.split(b'\n')
            pending = lines.pop()
            rows = [line.split() for line in lines]
            rows = [r for r in rows if len(r) == N_JOINTS + 2]
            if rows:
                index = np.array([int(r[0]) for r in rows], dtype=np.int64)
                joints = np.array([[float(c) for c in r[1 : N_JOINTS + 1]] for r in rows])
                marker = np.array([r[N_JOINTS + 1] == b'1' for r in rows])
                self._last_index = int(index[-1])
                self._samples.put((index, joints, marker))
        self._samples.put(None)

    def _track(self):
        """Remember every LinuxCNC process that appeared since the session started (by PID and start
        time, so that close ends exactly these)."""
        for pid, info in session_processes().items():
            # rtapi_app is setuid root: any new one is this session's (one LinuxCNC at a time: the lock)
            mine = info[2] == self._uid or info[0] == 'rtapi_app'
            if mine and self.before.processes.get(pid, (None, None))[1] != info[1]:
                self._tracked.setdefault(pid, info)

    def _log_tail(self, name='linuxcnc.log', lines=3) -> str:
        try:
            text = (self.config.directory / name).read_text(errors='replace').strip().splitlines()
        except (OSError, AttributeError):
            return '(no log)'
        return ' | '.join(text[-lines:]) or '(empty log)'

    # -- commands ---------------------------------------------------------------------------------

    def _ask(self, op: str, **args) -> dict:
        """One request to the NML driver; a LinuxCNC error becomes a ControllerAbort."""
        if self._proc.poll() is not None:
            raise LinuxcncError(f'linuxcnc-real: LinuxCNC stopped ({op}): {self._log_tail()}')
        try:
            self._driver.stdin.write((json.dumps({'op': op, **args}) + '\n').encode())
            self._driver.stdin.flush()
            line = self._driver.stdout.readline()
        except OSError:
            line = b''
        if not line:
            raise LinuxcncError(f'linuxcnc-real: the NML driver ended ({op}): {self._log_tail("nml_driver.log")}')
        reply = json.loads(line)
        if 'error' in reply:
            raise abort_from_message(reply['error'])
        if 'fail' in reply:
            raise LinuxcncError(f'linuxcnc-real: {op}: {reply["fail"]}')
        return reply

    def prepare(self):
        """Estop off, machine on, home every joint (where the machine stands: the program's start),
        auto mode. Afterwards the session is ready to run."""
        self._ask('prepare', timeout_s=COMMAND_TIMEOUT_S)
        self.timings.prepared_s = time.monotonic()

    def _halcmd(self, *args):
        """One HAL command through the session's halcmd (a persistent process reading its stdin: a
        command is one write, not a process started, so the run marker moves at once)."""
        if self._hal is None or self._hal.poll() is not None:
            self._hal = subprocess.Popen(
                [str(HALCMD), '-k', '-f'],
                cwd=self.config.directory,
                env=self._env,
                user=self._uid,
                group=self._gid,
                extra_groups=[],
                stdin=subprocess.PIPE,
                stdout=subprocess.DEVNULL,
                stderr=open(self.config.directory / 'halcmd.log', 'ab'),
                start_new_session=True,
            )
        try:
            self._hal.stdin.write((' '.join(args) + '\n').encode())
            self._hal.stdin.flush()
        except OSError as exc:
            raise LinuxcncError(f'linuxcnc-real: halcmd {" ".join(args)}: {exc}') from None

    def open(self, program) -> Path:
        """Load ``program`` (a G-code file) into LinuxCNC's interpreter, ready to run; a copy in the
        session's directory (LinuxCNC's user reads it there: the caller's may be private)."""
        source = Path(program)
        copy = self.config.directory / f'program{source.suffix or ".ngc"}'
        shutil.copyfile(source, copy)
        os.chown(copy, self._uid, self._gid)
        self._ask('open', path=str(copy))
        self._opened = source.resolve()
        return copy

    def run(self, program, *, timeout_s: float = 3600.0):
        """Run ``program`` (a G-code file); yields (index (n,), joints_mm (n, 6)) batches as LinuxCNC
        produces them, index 0 being the first servo period after the run marker went up (just before
        the run command); ends with the last servo period before the marker went down (just after the
        interpreter was idle again). Raises ControllerAbort on a LinuxCNC error, LinuxcncError when
        LinuxCNC stops."""
        if self._opened != Path(program).resolve():
            self.open(program)
        self._opened = None  # a program runs once per open
        self._halcmd('sets', RUN_MARKER, '1')
        # the run command only once the marker is in the stream: its first servo period is still at rest
        pending = self._first_marked(time.monotonic() + COMMAND_TIMEOUT_S)
        origin = int(pending[0][0])
        self._ask('run')
        self.timings.run_started_s = time.monotonic()
        deadline = time.monotonic() + timeout_s
        started = lowered = False
        drain_deadline = None
        last_sample_s = time.monotonic()
        while True:
            with contextlib.suppress(queue.Empty):
                while True:
                    item, pending = (pending, None) if pending is not None else (self._samples.get(timeout=0.002), None)
                    last_sample_s = time.monotonic()
                    if item is None:
                        raise LinuxcncError(f'linuxcnc-real: the joint stream ended: {self._log_tail()}')
                    index, joints, marker = item
                    if not marker.all():  # the marker went down: the run is over
                        last = int(np.argmin(marker))
                        if last:
                            yield index[:last] - origin, joints[:last]
                        self.timings.run_ended_s = time.monotonic()
                        return
                    yield index - origin, joints
                    if self._samples.empty():
                        break
            if not lowered:
                running = not self._ask('poll')['idle']
                started = started or running
                # IDLE again after it ran (or a program so short that it ran between two polls)
                if (started and not running) or (not started and time.monotonic() - self.timings.run_started_s > 1.0):
                    self._halcmd('sets', RUN_MARKER, '0')
                    lowered = True
                    drain_deadline = time.monotonic() + DRAIN_TIMEOUT_S
            elif time.monotonic() > drain_deadline:
                raise LinuxcncError('linuxcnc-real: the joint stream stalled after the end of the program')
            if time.monotonic() - last_sample_s > STALL_TIMEOUT_S:
                self._crashed = True
                gone = sorted({info[0] for pid, info in self._tracked.items() if not _alive(pid, info)})
                raise LinuxcncError(
                    f'linuxcnc-real: no joint sample for {STALL_TIMEOUT_S:g} s: LinuxCNC stopped '
                    f'(gone: {", ".join(gone) or "none"})'
                )
            if time.monotonic() > deadline:
                raise LinuxcncError(f'linuxcnc-real: the program did not end within {timeout_s:g} s')

    def _first_marked(self, deadline: float):
        """The stream from its first sample with the run marker up (the samples before: the machine at
        rest before the run, not part of it)."""
        while time.monotonic() < deadline:
            with contextlib.suppress(queue.Empty):
                item = self._samples.get(timeout=0.01)
                if item is None:
                    raise LinuxcncError(f'linuxcnc-real: the joint stream ended: {self._log_tail()}')
                index, joints, marker = item
                if marker.any():
                    first = int(np.argmax(marker))
                    return index[first:], joints[first:], marker[first:]
        raise LinuxcncError('linuxcnc-real: the run marker never reached the joint stream')

    def run_all(self, program, **kwargs) -> RunResult:
        """run() collected: the whole joint stream; checks that it has one sample per servo period."""
        parts = list(self.run(program, **kwargs))
        index = np.concatenate([p[0] for p in parts])
        joints = np.concatenate([p[1] for p in parts])
        gaps = np.flatnonzero(np.diff(index) != 1)
        if index.size == 0 or index[0] != 0 or gaps.size:
            where = f'after sample {index[gaps[0]]}' if gaps.size else 'at the start'
            raise LinuxcncError(f'linuxcnc-real: the joint stream misses servo periods ({where})')
        return RunResult(index, joints, self.T_s_s)

    # -- the end ----------------------------------------------------------------------------------

    def close(self):
        """Stop LinuxCNC and leave nothing of the session behind (see the module docstring). Idempotent."""
        if self._closed:
            return
        self._closed = True
        try:
            self._shutdown()
        finally:
            if self.before is not None:
                self._clean_ipc()
                if self.config is not None and not self._keep:
                    shutil.rmtree(self.config.directory, ignore_errors=True)
                if self._uid is not None:
                    self.leftovers = self.before.left_by(Snapshot.take(), self._uid)
            self.timings.closed_s = time.monotonic()

    def _shutdown(self):
        if self._proc is not None:
            self._track()
        if self.config is not None:
            with contextlib.suppress(OSError):
                self.config.stop_path.touch()  # the display exits: LinuxCNC's own orderly shutdown
        if self._driver is not None:
            with contextlib.suppress(OSError):
                self._driver.stdin.close()  # the driver ends at the end of its input
            try:
                self._driver.wait(timeout=KILL_GRACE_S)
            except subprocess.TimeoutExpired:
                _end(self._driver)
            with contextlib.suppress(OSError):
                self._driver.stdout.close()
        if self._hal is not None:
            with contextlib.suppress(OSError):
                self._hal.stdin.close()
            try:
                self._hal.wait(timeout=KILL_GRACE_S)
            except subprocess.TimeoutExpired:
                _end(self._hal)
        if self._sampler is not None:
            _end(self._sampler)
        if self._proc is not None:
            try:
                self._proc.wait(timeout=CRASHED_SHUTDOWN_TIMEOUT_S if self._crashed else SHUTDOWN_TIMEOUT_S)
            except subprocess.TimeoutExpired:
                _end(self._proc)
        if self._reader is not None:
            self._reader.join(timeout=KILL_GRACE_S)
        # Whatever of the session outlived LinuxCNC's shutdown (its processes after a crash), by PID.
        for pid, info in self._tracked.items():
            _end_pid(pid, info)

    def _clean_ipc(self):
        uid = self._uid
        if uid is None:
            return
        for kind, flag in (('shm', '-m'), ('sem', '-s')):
            new = {i for i, owner in _sysv(kind).items() if owner == uid and i not in getattr(self.before, kind)}
            for ident in sorted(new):
                subprocess.run(['ipcrm', flag, str(ident)], capture_output=True)
        for name in set(os.listdir('/dev/shm')) - set(self.before.dev_shm):
            path = Path('/dev/shm') / name
            with contextlib.suppress(OSError):
                if path.stat().st_uid == uid:
                    path.unlink()
        with contextlib.suppress(OSError):
            if not self.before.lock and LOCK_FILE.exists() and LOCK_FILE.stat().st_uid == uid:
                LOCK_FILE.unlink()


def sweep_stale_sessions() -> list[Path]:
    """Remove the directories of sessions whose process died without closing them (SIGKILL: LinuxCNC
    then shut itself down, its display saw the owner gone, but a dead process removes nothing).
    Only with no LinuxCNC running (no lock) and only directories whose owner is gone; returns them."""
    removed = []
    if LOCK_FILE.exists():
        return removed
    for directory in Path(SESSION_PARENT).glob(SESSION_PREFIX + '*'):
        try:
            pid, start = (int(x) for x in (directory / OWNER_FILE).read_text().split())
        except (OSError, ValueError):
            continue
        info = _proc_info(pid)
        if info is None or round(info[1]) != start:
            shutil.rmtree(directory, ignore_errors=True)
            removed.append(directory)
    if removed:
        _sweep_rtapi_ipc()
    return removed


def _sweep_rtapi_ipc() -> None:
    """A killed session's SysV segments, semaphores and /dev/shm entries: LinuxCNC's own shutdown
    after its owner died leaves some (seen: NML's semaphore, key 0x3ea). Everything the dedicated
    account owns is a session's; removed only while none of its processes runs (no LinuxCNC)."""
    try:
        uid = pwd.getpwnam(RTAPI_USER).pw_uid
    except KeyError:
        return  # no dedicated account (not root): nothing of ours can be told apart
    if any(info[2] == uid for info in session_processes().values()):
        return
    for kind, flag in (('shm', '-m'), ('sem', '-s')):
        for ident in sorted(i for i, owner in _sysv(kind).items() if owner == uid):
            subprocess.run(['ipcrm', flag, str(ident)], capture_output=True)
    for name in os.listdir('/dev/shm'):
        path = Path('/dev/shm') / name
        with contextlib.suppress(OSError):
            if path.stat().st_uid == uid:
                path.unlink()


class _StartFailed(LinuxcncError):
    """LinuxCNC exited while it started (retried)."""


def _end(proc: subprocess.Popen):
    """SIGTERM, then SIGKILL, to a child started by the session (and its own process group)."""
    if proc.poll() is not None:
        return
    for sig in (signal.SIGTERM, signal.SIGKILL):
        with contextlib.suppress(ProcessLookupError, PermissionError):
            os.killpg(proc.pid, sig)
        try:
            proc.wait(timeout=KILL_GRACE_S)
            return
        except subprocess.TimeoutExpired:
            continue


def _alive(pid: int, info) -> bool:
    now = _proc_info(pid)
    return now is not None and now[1] == info[1]


def _end_pid(pid: int, info: tuple[str, float, int]):
    """SIGTERM, then SIGKILL, to one process of the session, if it is still that process."""
    for sig in (signal.SIGTERM, signal.SIGKILL):
        if not _alive(pid, info):
            return
        with contextlib.suppress(ProcessLookupError):
            os.kill(pid, sig)
        deadline = time.monotonic() + KILL_GRACE_S
        while time.monotonic() < deadline:
            if not _alive(pid, info):
                return
            time.sleep(0.02)
