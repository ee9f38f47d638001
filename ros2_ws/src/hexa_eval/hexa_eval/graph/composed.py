"""Every node of a run in one process, on one executor, and its watchdog for hung callbacks.

What the launcher's process watch cannot see from the executor's thread: a callback that has
not returned for CALLBACK_HANG_S is stopped and its node named.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
import time

from hexa_eval.exceptions import GraphError
from hexa_eval.graph.plan import START_ORDER, ros_args
from hexa_eval.graph.watch import WATCH_SLICE_S, init_context, watch_run

# Composed mode: a callback that has not returned for this long has hung the one executor
# (an exact FKP recovery inside a plant callback may take up to its 30 s timeout).
CALLBACK_HANG_S = 45.0


class _CallbackHung(BaseException):
    """Raised inside a hung callback by _CallbackWatch (a BaseException: no node's
    `except Exception` swallows it)."""


class _CallbackWatch:
    """Composed mode's watchdog for the one thing watch_run cannot see from the executor's thread:
    a callback that never returns. A thread expects a heartbeat between executor slices; without
    one for CALLBACK_HANG_S it names the node whose method is running (the innermost frame of
    the main thread whose `self` is a node) and sends the main thread HANG_SIGNAL, whose handler
    raises _CallbackHung there: a sleep or a blocking wait returns, a loop stops at its next
    line. A callback stuck in C code that never returns to the interpreter cannot be stopped.
    Works where the run's thread is the main thread (signal handlers live there); elsewhere it
    does nothing."""

    HANG_SIGNAL = signal.SIGUSR1

    def __init__(self, limit_s: float):
        self.limit_s = limit_s
        self.message = None
        self._beat = time.monotonic()
        self._main = threading.main_thread().ident
        self._done = threading.Event()
        self._thread = threading.Thread(target=self._run, name='hexa-callback-watch', daemon=True)
        self._installed = False
        self._previous = None

    def __enter__(self):
        if threading.current_thread() is threading.main_thread():
            self._previous = signal.signal(self.HANG_SIGNAL, self._raise)
            self._installed = True
            self._thread.start()
        return self

    def __exit__(self, *exc):
        self._done.set()
        if self._installed:
            self._thread.join()
            # None: the previous handler was not set from Python; the default is what it was
            signal.signal(self.HANG_SIGNAL, signal.SIG_DFL if self._previous is None else self._previous)

    def beat(self) -> None:
        self._beat = time.monotonic()

    def _raise(self, signum, frame):
        raise _CallbackHung(self.message)

    def _running_node(self) -> str:
        from rclpy.node import Node

        frame = sys._current_frames().get(self._main)
        while frame is not None:
            me = frame.f_locals.get('self')
            if isinstance(me, Node):
                return me.get_name()
            frame = frame.f_back
        return 'a node'

    def _run(self) -> None:
        while not self._done.wait(min(1.0, self.limit_s / 4)):
            idle = time.monotonic() - self._beat
            if idle > self.limit_s and self.message is None:
                self.message = (
                    f'{self._running_node()}: a callback has not returned for {idle:.0f} s (composed graph stopped)'
                )
                signal.pthread_kill(self._main, self.HANG_SIGNAL)


def serial_executor(executor_name: str) -> bool:
    """Whether an executor never runs two callbacks at once (what composed sharing needs)."""
    return executor_name != 'multi'


def run_composed(specs, files, prep, progress, domain_id, stop_flag, executor_name, mode, recording: bool) -> dict:
    import rclpy

    from hexa_ros.env import apply_loopback_defaults, fresh_domain_id
    from hexa_ros.fanout import shared_subscriptions
    from hexa_ros.monitor import RunMonitor
    from hexa_ros.runtime import make_executor, shutdown_executor, spin_slice, stop_nodes
    from hexa_ros.sim_time import shared_sim_time

    apply_loopback_defaults()
    if domain_id is None:
        domain_id = int(os.environ['ROS_DOMAIN_ID']) if os.environ.get('ROS_DOMAIN_ID') else fresh_domain_id()
    ctx = init_context(domain_id)
    executor = make_executor(ctx, executor_name)
    nodes = []
    try:
        monitor = RunMonitor(context=ctx, namespace=specs[0].namespace)
        executor.add_node(monitor)
        # one /clock subscription and one clock per node kind, one /joint_states subscription for
        # the servos (callbacks run from one node's): only where callbacks never run in parallel
        serial = serial_executor(executor_name)
        with shared_sim_time(enabled=mode == 'lockstep' and serial), shared_subscriptions(enabled=serial):
            for s in sorted(specs, key=lambda s: START_ORDER.get(s.name, 2)):
                try:
                    node = s.factory()(context=ctx, cli_args=ros_args(s, files[s.name]))
                except Exception as exc:
                    raise GraphError(f'{s.name}: {exc}') from None
                nodes.append(node)
                executor.add_node(node)

        def spin():
            try:
                spin_slice(executor, WATCH_SLICE_S)
                hang.beat()
            except (KeyboardInterrupt, GraphError):
                raise
            except Exception as exc:  # a node's callback raised: the composed graph cannot go on
                raise GraphError(
                    f'composed graph: a node failed: {type(exc).__name__}: '
                    f'{str(exc).splitlines()[0] if str(exc) else ""}'
                ) from None

        with _CallbackWatch(CALLBACK_HANG_S) as hang:
            try:
                watch_run(spin, monitor, None, prep.n_ticks, progress, stop_flag, recording)
            except _CallbackHung as exc:  # a BaseException: it passes spin()'s handlers
                raise GraphError(str(exc)) from None
        return monitor.summary
    finally:
        stop_nodes(executor, nodes)
        shutdown_executor(executor)
        rclpy.shutdown(context=ctx)
