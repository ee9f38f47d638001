"""Running hexa nodes: one node per process (the `ros2 run` entry points) or many nodes in
one process on one executor (composed mode).

Stopping is ours, not rclpy's: SIGINT/SIGTERM only set a flag, so a node still holding
data (the recorder's open bag) can drain its subscriptions and close cleanly before the
context goes down. A node may define on_stop(executor) for that.

Executor: rclpy's EventsExecutor (C++, event queue) by default. The SingleThreadedExecutor
rebuilds its wait set from every entity of every node on each wait (about 400 in the composed
graph, ~0.5 ms per wait measured) and dispatches a callback for ~350 µs; the EventsExecutor
dispatches one for ~85 µs (same message, same machine; 33 µs with raw messages).
HEXA_EXECUTOR=single selects the standard one, HEXA_EXECUTOR=multi rclpy's
MultiThreadedExecutor (2 threads; every node's callbacks stay mutually exclusive) — for
comparison, or if the experimental executor misbehaves.
"""

from __future__ import annotations

import os
import signal
import sys
import time
from typing import Callable, Iterable

import rclpy
from rclpy.executors import MultiThreadedExecutor, SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions
from rclpy.task import Future

from hexa_common.exceptions import HexaError
from hexa_ros.env import apply_loopback_defaults
from hexa_ros.exceptions import ParameterError

SPIN_SLICE_S = 0.05
EXIT_BAD_PARAMETER = 2
EXIT_RUN_FAILED = 1  # a run that could not go on (a HexaError in a callback): one line
EXECUTOR_ENV = 'HEXA_EXECUTOR'
EXECUTORS = ('events', 'single', 'multi')
MULTI_THREADS = 2
DEFAULT_EXECUTOR = 'events'
SCHED_ENV = 'HEXA_SCHED'
# Set by hexa's launcher to its own pid: a node process whose parent is no longer that process
# (the launcher was killed: OOM, a test timeout, SIGKILL) stops as on SIGINT instead of running
# on, orphaned, in its domain. Polled between spin slices: no preexec_fn (PR_SET_PDEATHSIG) in a
# launcher that has threads.
PARENT_ENV = 'HEXA_LAUNCHER_PID'
SCHED_POLICIES = ('normal', 'batch')


def executor_kind(kind: str | None = None) -> str:
    kind = kind or os.environ.get(EXECUTOR_ENV) or DEFAULT_EXECUTOR
    if kind not in EXECUTORS:
        raise ValueError(f'{EXECUTOR_ENV}: {kind!r} is not one of {", ".join(EXECUTORS)}')
    return kind


def make_executor(context=None, kind: str | None = None):
    """The executor hexa nodes spin on (see the module docstring)."""
    kind = executor_kind(kind)
    if kind == 'events':
        from rclpy.experimental import EventsExecutor

        return EventsExecutor(context=context)
    if kind == 'multi':
        return MultiThreadedExecutor(num_threads=MULTI_THREADS, context=context)
    return SingleThreadedExecutor(context=context)


class StopFlag:
    """Set by SIGINT/SIGTERM (or by code); checked between executor slices."""

    def __init__(self) -> None:
        self.requested = False
        self.signal = None

    def __call__(self, signum=None, frame=None) -> None:
        self.requested = True
        self.signal = signum

    def install(self) -> 'StopFlag':
        signal.signal(signal.SIGINT, self)
        signal.signal(signal.SIGTERM, self)
        return self


def spin_slice(executor, slice_s: float = SPIN_SLICE_S) -> None:
    """Run callbacks for slice_s seconds without returning to Python between them (a future
    nobody completes: the executors' own loop, not one spin_once call per callback)."""
    executor.spin_until_future_complete(Future(), timeout_sec=slice_s)


def spin_until(
    executor,
    done: Callable[[], bool],
    stop: StopFlag | None = None,
    timeout_s: float | None = None,
    slice_s: float = SPIN_SLICE_S,
) -> bool:
    """Spin in slices until done() or stop or timeout; True when done() held."""
    t_end = None if timeout_s is None else time.monotonic() + timeout_s
    while not done():
        if stop is not None and stop.requested:
            return False
        if t_end is not None and time.monotonic() > t_end:
            return False
        spin_slice(executor, slice_s)
    return True


def parent_gone(env=None) -> Callable[[], bool]:
    """A done() for spin_until: True once the launcher named by HEXA_LAUNCHER_PID is not this
    process' parent any more (always False when it is not set: `ros2 run`, `ros2 launch`)."""
    value = (os.environ if env is None else env).get(PARENT_ENV, '')
    if not value.isdigit():
        return lambda: False
    launcher = int(value)
    return lambda: os.getppid() != launcher


def stop_nodes(executor, nodes: Iterable) -> None:
    for node in nodes:
        hook = getattr(node, 'on_stop', None)
        if hook is not None:
            hook(executor)
    for node in nodes:
        executor.remove_node(node)
        node.destroy_node()


def shutdown_executor(executor) -> None:
    """executor.shutdown(), and nothing printed after it.

    rclpy's MultiThreadedExecutor (9.1) destroys its guard condition in shutdown() while a task it
    had queued for its next wait may still trigger it; that task's InvalidHandle stays in the
    executor's list of futures (only its next spin reads them) and is printed as "The following
    exception was never retrieved" whenever the task is collected, into whatever runs then. Those
    tasks belong to the executor, not to a node: read them here.
    """
    executor.shutdown()
    for future in getattr(executor, '_futures', ()):  # MultiThreadedExecutor only
        if future.done():
            future.exception()


def apply_scheduling(env=None) -> str:
    """Set this process' scheduling policy from HEXA_SCHED (before rclpy.init: the middleware's
    threads inherit it); returns the policy applied.

    'batch' (Linux SCHED_BATCH, what `hexa run` asks of a lock-step graph's processes): a
    process that wakes does not preempt the running one. A lock-step tick is a chain: the plant
    publishes /hexa/joint_states and /clock to seven processes, and with the default policy each
    one it wakes takes a core from the plant in the middle of its publishing (measured here: 0.42
    ms from the plant's step to its /hexa/joint_states out, 0.65 ms more to /clock; one process
    per node 482 -> 563 ticks/s, every node process batch). A simulation has no deadline to meet
    on time; realtime mode keeps the default. '' or 'normal': the default policy. Switching to
    SCHED_BATCH needs no privilege.
    """
    policy = (os.environ if env is None else env).get(SCHED_ENV, '') or 'normal'
    if policy not in SCHED_POLICIES:
        raise ValueError(f'{SCHED_ENV}: {policy!r} is not one of {", ".join(SCHED_POLICIES)}')
    if policy == 'batch':
        if not hasattr(os, 'SCHED_BATCH'):
            return 'normal'  # not Linux: the default policy
        try:
            os.sched_setscheduler(0, os.SCHED_BATCH, os.sched_param(0))
        except OSError as exc:  # a sandbox that forbids it: the same run, slower
            print(f'{SCHED_ENV}=batch: not applied ({exc.strerror}); running with the default policy', file=sys.stderr)
            return 'normal'
    return policy


def wants_help(argv: list[str]) -> bool:
    """Whether the command line (before any --ros-args) asks for --help / -h."""
    args = argv[1:]
    if '--ros-args' in args:
        args = args[: args.index('--ros-args')]
    return '--help' in args or '-h' in args


def node_main(factory: Callable[..., object], argv: list[str] | None = None) -> int:
    """Entry point body of one node process: loopback env, scheduling, init, spin until signalled.

    factory(context=...) builds the node; ParameterError becomes one line on stderr (exit 2), and
    so does a HexaError a callback raises during the run, naming the node (exit 1): the message
    says what went wrong, as the CLI's does, where a traceback would bury it.
    --help prints the node's parameters (factory.PARAMS) and exits 0 without starting rclpy.
    """
    argv = sys.argv if argv is None else argv
    if wants_help(argv):
        from hexa_ros.params import help_text

        doc = (sys.modules[factory.__module__].__doc__ or '').strip().split('\n\n')[0]
        print(help_text(os.path.basename(argv[0]) if argv else factory.__name__, list(factory.PARAMS), doc))
        return 0
    apply_loopback_defaults()
    try:
        apply_scheduling()
    except ValueError as exc:
        print(f'{exc}', file=sys.stderr)
        return EXIT_BAD_PARAMETER
    rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    stop = StopFlag().install()
    executor = make_executor()
    node = None
    try:
        try:
            node = factory()
        except (ParameterError, ValueError) as exc:
            print(f'{exc}', file=sys.stderr)
            return EXIT_BAD_PARAMETER
        executor.add_node(node)
        gone = parent_gone()
        try:
            spin_until(executor, gone, stop)
        except HexaError as exc:  # a run that cannot go on (the msolve budget spent, ...): one line
            text = exc.one_line()
            name = node.get_name()
            print(text if text.startswith(f'{name}: ') else f'{name}: {text}', file=sys.stderr)
            return EXIT_RUN_FAILED
        if gone():
            print(f'{node.get_name()}: its launcher (pid {os.environ[PARENT_ENV]}) is gone; stopping', file=sys.stderr)
    finally:
        if node is not None:
            stop_nodes(executor, [node])
        shutdown_executor(executor)
        if rclpy.ok():
            rclpy.shutdown()
    return 0
