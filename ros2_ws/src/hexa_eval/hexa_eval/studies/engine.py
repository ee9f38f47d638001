"""The engine that runs a study's runs: in this process, a local process pool, or a Dask cluster.

Runs execute in this process (workers = 1), in a local process pool kept for the engine's whole
life, or on an existing Dask cluster (scheduler address). The local pool is concurrent.futures'
ProcessPoolExecutor, forked on Linux: the workers inherit every module the parent has imported,
so they start in milliseconds instead of paying ~1 s of imports each, as dask.distributed's
LocalCluster workers do (spawned, plus a scheduler and nannies: about 3 s before the first run
here). On a cluster, Dask does the distribution: scheduling, data transfer, work stealing and
retrying on lost workers are its job, not this module's. Runs are sent in chunks of one cache
group (hexa_eval.studies.keys), so each worker pays the first-tick exact FKP once per chunk.
A run that raises is a record with status ``failed`` and its error in one line.
"""

from __future__ import annotations

import concurrent.futures as cf
import dataclasses
import math
import multiprocessing
import os
import queue
import signal
import sys
import threading
import time
from typing import Any, Callable, Iterator, Sequence

from hexa_eval.exceptions import SweepError
from hexa_eval.metrics import Summary
from hexa_eval.runner import SimConfig, simulate
from hexa_eval.studies.keys import cache_group

#: Runs per chunk sent to a worker: small enough for steady progress and little lost work on an
#: interruption, large enough that the per-chunk overhead (pickling, the first exact FKP) is amortized.
MAX_CHUNK_RUNS = 25
#: Chunks in flight per worker slot: one running, one queued so no worker waits for the parent.
WINDOW_PER_SLOT = 2
#: Seconds to wait for a Dask scheduler to answer.
CONNECT_TIMEOUT_S = 5.0
STATUS_OK, STATUS_FAILED = 'ok', 'failed'


def one_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return f'{type(exc).__name__}: {text[0]}' if text else type(exc).__name__


def failed_record(error: str) -> dict:
    return {'status': STATUS_FAILED, 'error': error, 'wall_s': 0.0}


def cut_mask(config: SimConfig, t_s):
    """Ticks on cutting segments (what the summary is taken over)."""
    import numpy as np

    from hexa_cam.task import load_task

    task = load_task(config.task, feed_m_min=config.feed_m_min, interpreter=config.interpreter, ini=config.ini)
    return np.asarray(task.cutting)[task.evaluate(t_s).segment]


def curves_of(result, mode: str) -> dict:
    """Per-tick arrays of the cut for figures: 'time' (t from the cut's start, ‖δ‖, ε_z, the
    path position s) and, with 'path', the tool points and error vectors too."""
    import numpy as np

    e = result.errors
    cut = cut_mask(result.config, e.t_s)
    t = e.t_s[cut]
    out = {'t_s': t - t[0], 'dev_um': e.dev_um[cut], 'ez_um': e.ez_um[cut]}
    # The path position s: arc length of the theoretical points (P_th = P_sim − ε) on the cut.
    p_th = result.ticks.position_mm[cut] - e.eps_vec_um[cut] / 1000.0
    out['s_mm'] = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p_th, axis=0), axis=1))])
    if mode == 'path':
        out.update(position_mm=result.ticks.position_mm[cut], eps_vec_um=e.eps_vec_um[cut])
    return out


def record_of(result) -> dict:
    """The metric columns of a finished run."""
    s = result.summary.to_dict()
    zeta = s.pop('zeta_max_um')
    s.update({f'zeta_{i + 1}_max_um': z for i, z in enumerate(zeta)})
    s.update(
        status=STATUS_OK,
        error='',
        feed_used_m_min=result.feed_m_min,
        fkp_fallbacks=int(result.fkp_fallbacks),
        simulated_s=result.simulated_s,
        wall_s=result.wall_s,
    )
    return s


def execute_run(config: SimConfig, curves: str | None = None, graph: bool = False) -> dict:
    """Run one config: its record (status, error, metrics), plus 'curves' if asked. Any
    Exception becomes a failed record; KeyboardInterrupt and SystemExit pass."""
    t0 = time.perf_counter()
    try:
        if graph:
            from hexa_eval.graph.launcher import run_graph

            result = run_graph(config, mode='lockstep', composed=True)
        else:
            result = simulate(config)
        rec = record_of(result)
        if curves:
            rec['curves'] = curves_of(result, curves)
        return rec
    except Exception as exc:  # a failed run is data, not the end of the sweep
        rec = failed_record(one_line(exc))
        rec['wall_s'] = time.perf_counter() - t0
        return rec


def summary_of(record: dict) -> Summary:
    """The Summary back from a record or table row."""
    doc = {k: record.get(k) for k in (f.name for f in dataclasses.fields(Summary)) if k != 'zeta_max_um'}
    doc['zeta_max_um'] = [record.get(f'zeta_{i}_max_um') for i in range(1, 7)]
    return Summary.from_dict(doc)


def call_chunk(fn: Callable, items: Sequence) -> list:
    """What a worker does with a chunk: fn of every item, in order."""
    return [fn(x) for x in items]


def _run_job(job: tuple) -> dict:
    return execute_run(*job)


def _ignore_sigint():
    # Ctrl-C reaches the whole process group; the parent decides what stops, and stops the workers.
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _noop(_=None) -> int:
    return os.getpid()


# -- the engine ---------------------------------------------------------------------------------------
def default_workers() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:
        return os.cpu_count() or 1


def plan_chunks(groups: Sequence[Any], slots: int, max_chunk: int = MAX_CHUNK_RUNS) -> list[list[int]]:
    """Positions 0..n-1 split into chunks of one cache group each, big first.

    Fewer groups than slots: each group is split so every slot gets work; a group is never
    mixed with another (each worker then pays a group's exact FKP at most once per chunk)."""
    by_group: dict[Any, list[int]] = {}
    for i, g in enumerate(groups):
        by_group.setdefault(g, []).append(i)
    per_group = max(1, math.ceil(slots / max(1, len(by_group))))
    chunks = []
    for members in by_group.values():
        pieces = max(per_group, math.ceil(len(members) / max_chunk))
        size = math.ceil(len(members) / pieces)
        chunks += [members[k : k + size] for k in range(0, len(members), size)]
    chunks.sort(key=len, reverse=True)  # longest first: the last chunks to finish are short ones
    return chunks


class Engine:
    """Where runs execute; see the module docstring. Use as a context manager.

    workers: processes of the local pool (default: the CPUs this process may use); 1 runs in
    this process. scheduler: address of a running Dask scheduler (tcp://host:port); the
    cluster's workers need hexa installed and the same task files at the same paths.
    """

    def __init__(
        self,
        workers: int | None = None,
        scheduler: str | None = None,
        *,
        max_chunk: int = MAX_CHUNK_RUNS,
        connect_timeout_s: float = CONNECT_TIMEOUT_S,
    ):
        if workers is not None and workers < 1:
            raise SweepError(f'--workers: expected a count >= 1, got {workers}')
        self.scheduler = scheduler
        self.max_chunk = max_chunk
        self._client = None
        self._pool = None
        self._finished = queue.Queue()  # Dask futures as they finish (their done callbacks put them)
        if scheduler:
            self._client = self._connect(scheduler, connect_timeout_s)
            self.slots = max(1, sum(self._client.nthreads().values()))
        else:
            self.slots = workers or default_workers()
            if self.slots > 1:
                self._pool = self._start_pool()

    @property
    def kind(self) -> str:
        return 'dask' if self._client is not None else ('pool' if self.slots > 1 else 'serial')

    @staticmethod
    def _connect(address: str, timeout_s: float):
        try:
            from distributed import Client
        except ImportError:
            raise SweepError('--scheduler: dask.distributed is not installed') from None
        # distributed's own timeout does not bound its handshake (a port that accepts and never
        # answers held it 40 s): connect in a daemon thread and give up at the deadline.
        box = {}

        def connect():
            try:
                box['client'] = Client(address, timeout=timeout_s, set_as_default=False)
            except Exception as exc:  # noqa: BLE001  (reported below, one line)
                box['error'] = exc

        worker = threading.Thread(target=connect, name='hexa-dask-connect', daemon=True)
        worker.start()
        worker.join(timeout_s + 1.0)
        if worker.is_alive():
            raise SweepError(f'--scheduler {address}: no Dask scheduler answered within {timeout_s:g} s')
        if 'error' in box:
            raise SweepError(f'--scheduler {address}: cannot connect ({one_line(box["error"])})') from None
        return box['client']

    def _start_pool(self):
        method = 'fork' if sys.platform.startswith('linux') else 'spawn'
        pool = cf.ProcessPoolExecutor(
            self.slots, mp_context=multiprocessing.get_context(method), initializer=_ignore_sigint
        )
        # Start every worker now, before the caller starts threads (a progress bar): a fork
        # copies the parent as it is, and a worker forked later would inherit those threads' locks.
        list(pool.map(_noop, range(self.slots)))
        return pool

    def _kill_pool(self):
        """Stop the pool's workers now (they ignore SIGINT): by PID, then reap them."""
        pool, self._pool = self._pool, None
        if pool is None:
            return
        for p in list(getattr(pool, '_processes', {}).values()):
            if p.is_alive():
                p.terminate()
        pool.shutdown(wait=True, cancel_futures=True)

    def close(self):
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None
        if self._client is not None:
            self._client.close()
            self._client = None

    def __enter__(self) -> 'Engine':
        return self

    def __exit__(self, *exc):
        if exc[0] is not None and self._pool is not None:
            self._kill_pool()
        self.close()

    # -- execution ---------------------------------------------------------------------------
    def imap(self, configs: Sequence[SimConfig], options: Sequence[tuple] | None = None) -> Iterator[tuple[int, dict]]:
        """(position, record) for every config, in completion order. options[i] = (curves, graph)."""
        options = list(options) if options is not None else [(None, False)] * len(configs)
        jobs = [(c, *o) for c, o in zip(configs, options)]
        yield from self.imap_calls(
            _run_job, jobs, groups=[cache_group(c) for c in configs], failure=lambda exc: failed_record(one_line(exc))
        )

    def map(
        self,
        configs: Sequence[SimConfig],
        options: Sequence[tuple] | None = None,
        progress: Callable[[int, int], None] | None = None,
    ) -> list[dict]:
        """Records in the order of configs."""
        out: list = [None] * len(configs)
        if progress:
            progress(0, len(configs))  # the total before the first run ends (a bar shows 0/N, not 0/?)
        for done, (i, rec) in enumerate(self.imap(configs, options), 1):
            out[i] = rec
            if progress:
                progress(done, len(configs))
        return out

    def imap_calls(
        self,
        fn: Callable,
        items: Sequence,
        *,
        groups: Sequence | None = None,
        failure: Callable[[BaseException], Any] | None = None,
    ) -> Iterator[tuple[int, Any]]:
        """(position, fn(item)) in completion order; fn must be picklable (a module-level function).
        Items of one group travel in the same chunks (see plan_chunks); without groups every item
        is its own chunk. A chunk lost with its worker becomes failure(exc) per item, or raises."""
        if self.kind == 'serial':
            for i, item in enumerate(items):
                yield i, fn(item)
            return
        groups = list(groups) if groups is not None else list(range(len(items)))
        chunks = [(ch, 0) for ch in plan_chunks(groups, self.slots, self.max_chunk)]
        pending: dict = {}
        completed = False
        try:
            while chunks or pending:
                while chunks and len(pending) < self.slots * WINDOW_PER_SLOT:
                    ch, attempt = chunks[0]
                    if attempt and pending:
                        break  # a suspect runs alone: if the pool dies, it is the culprit
                    chunks.pop(0)
                    pending[self._submit(fn, [items[i] for i in ch])] = (ch, attempt)
                    if attempt:
                        break
                for fut in self._wait_first(list(pending)):
                    ch, attempt = pending.pop(fut)
                    results, retry = self._collect(fut, ch, attempt, failure)
                    chunks[:0] = retry
                    for i, res in zip(ch, results or ()):
                        yield i, res
            completed = True
        finally:
            if not completed:
                self._abandon(pending)

    def _submit(self, fn, items):
        if self._client is not None:
            fut = self._client.submit(call_chunk, fn, items, pure=False)
            fut.add_done_callback(self._finished.put)
            return fut
        if self._pool is None:  # rebuilt after a worker died
            self._pool = self._start_pool()
        return self._pool.submit(call_chunk, fn, items)

    def _wait_first(self, futures):
        if self._client is None:
            return cf.wait(futures, return_when=cf.FIRST_COMPLETED).done
        wanted = set(futures)
        done = []
        while not done:
            try:  # short timeouts keep Ctrl-C responsive
                done = [self._finished.get(timeout=0.5)]
            except queue.Empty:
                continue
            while not self._finished.empty():
                done.append(self._finished.get_nowait())
            done = [f for f in done if f in wanted]
        return done

    def _collect(self, fut, chunk, attempt, failure):
        """(results, chunks to retry). A dead local worker takes its pool with it: its items (and
        every other item in flight) are retried once each on their own, so only an item that kills
        a worker again fails."""
        try:
            return fut.result(), []
        except cf.process.BrokenProcessPool as exc:
            self._kill_pool()
            if attempt == 0:
                return None, [([i], 1) for i in chunk]
            if failure is None:
                raise
            return [failure(RuntimeError(f'worker process died ({one_line(exc)})'))] * len(chunk), []
        except Exception as exc:  # Dask: a lost worker (KilledWorker), a task that cannot unpickle...
            if failure is None:
                raise
            return [failure(exc)] * len(chunk), []

    def _abandon(self, pending):
        if self._client is not None:
            self._client.cancel(list(pending))
        else:
            self._kill_pool()
