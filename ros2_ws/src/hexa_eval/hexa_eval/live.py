"""The evaluator's running evaluation, and what its diagnostics say (pure: no rclpy).

LiveEvaluation evaluates a graph run's ticks as they complete, in order, a chunk at a time
(hexa_eval.runner.tick_errors_of, the function `hexa sim` uses, each chunk with the tick before
it in front for the relative error, as simulate(keep_ticks=False) does): every error row depends
on its own tick only, so the rows are those of the whole run, and the final summary, taken over
their concatenation by the same summarize(cutting_rows(...)) as runner.evaluate, is `hexa sim`'s
bit for bit. The evaluator publishes each chunk's rows (ErrorRows: the errors topic) and the
running metrics of the cutting ticks so far (running()) as they come, instead of evaluating the
run twice (live, then whole).

health() is the diagnostics' verdict: ERROR for a stall or a node that left the graph, WARN for
a run out of tolerance or aborted by its controller, OK otherwise.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from hexa_eval.metrics import Summary, SummaryAccumulator, TickErrors, summarize
from hexa_eval.runner import Prepared, Ticks, cutting_rows, take_rows, tick_errors_of

#: One µm in metres: the errors topic carries metres (REP 103), the core µm.
UM_PER_M = 1e6
#: The errors topic's joint names, in this order (SEAM17 B): |ε|, ε_z, ε_tang, ε_trans, ‖δ‖.
ERROR_NAMES = ('epsilon', 'epsilon_z', 'tangential', 'transverse', 'delta')
#: The TickErrors fields behind ERROR_NAMES.
ERROR_FIELDS = ('eps_um', 'ez_um', 'eps_tang_um', 'eps_trans_um', 'dev_um')

# diagnostic_msgs/DiagnosticStatus levels
OK, WARN, ERROR = 0, 1, 2


@dataclass
class ErrorRows:
    """The errors of some cutting ticks, as the errors topic carries them: one row per tick."""

    stamps_ns: np.ndarray  # (n,) int64 tick stamps
    values_m: np.ndarray  # (n, 5) ERROR_NAMES in metres (µm / UM_PER_M)

    @classmethod
    def of(cls, stamps_ns, errors: TickErrors, cutting) -> ErrorRows:
        """The cutting rows of errors (ticks stamps_ns), converted to metres."""
        cut = np.asarray(cutting, dtype=bool)
        values = np.stack([getattr(errors, f)[cut] for f in ERROR_FIELDS], axis=1) / UM_PER_M
        return cls(np.asarray(stamps_ns, dtype=np.int64)[cut], values)

    def __len__(self) -> int:
        return len(self.stamps_ns)


def _concat(parts: list[TickErrors]) -> TickErrors:
    """The TickErrors of consecutive chunks as one (every per-tick array concatenated)."""
    if len(parts) == 1:
        return parts[0]
    first = parts[0]
    n = first.n_ticks
    return dataclasses.replace(
        first,
        **{
            f.name: np.concatenate([getattr(p, f.name) for p in parts])
            for f in dataclasses.fields(first)
            if isinstance(getattr(first, f.name), np.ndarray) and getattr(first, f.name).shape[:1] == (n,)
        },
    )


def ready_stamps(pose: dict, sampled: dict, next_ns: int, T_s_ns: int, every_tick: bool) -> list[int]:
    """Stamps from next_ns on that can be evaluated now, in order: ticks with both a tool pose and
    true lengths, up to the first tick that has one of them only (its other half is on its way).
    every_tick (lock-step): up to the first tick missing either, the run has no gap; otherwise
    (realtime: the plant skips late ticks) a tick with neither is skipped, up to the last true
    lengths received."""
    out = []
    stamp = next_ns
    last = max(sampled, default=next_ns - T_s_ns) if not every_tick else None
    while True:
        have_pose, have_lengths = stamp in pose, stamp in sampled
        if have_pose and have_lengths:
            out.append(stamp)
        elif every_tick or have_pose or have_lengths or stamp > last:
            return out
        stamp += T_s_ns


class LiveEvaluation:
    """A run's per-tick errors as its ticks arrive (module docstring)."""

    def __init__(self, prep: Prepared) -> None:
        self.prep = prep
        self.tolerance_um = float(prep.config.tolerance_um)
        self.stamps: list[int] = []  # evaluated, in order
        self._errors: list[TickErrors] = []
        self._cutting: list[np.ndarray] = []
        self._previous: Ticks | None = None  # the last tick evaluated (the relative error's tick before)
        self._acc = SummaryAccumulator()  # the cutting rows so far: running()

    @property
    def n_evaluated(self) -> int:
        return len(self.stamps)

    def next_stamp(self, t0_ns: int, T_s_ns: int) -> int:
        return self.stamps[-1] + T_s_ns if self.stamps else t0_ns

    def advance(self, ticks: Ticks, stamps_ns) -> ErrorRows:
        """Evaluate the next ticks (stamps after every one evaluated so far, in order)."""
        stamps = [int(s) for s in stamps_ns]
        if len(stamps) != len(ticks.t_s):
            raise ValueError(f'LiveEvaluation.advance: {len(stamps)} stamps for {len(ticks.t_s)} ticks')
        if not stamps:
            return ErrorRows(np.empty(0, dtype=np.int64), np.empty((0, len(ERROR_NAMES))))
        if self.stamps and stamps[0] <= self.stamps[-1]:
            raise ValueError(f'LiveEvaluation.advance: tick {stamps[0]} ns is not after {self.stamps[-1]} ns')
        if self._previous is not None:
            ticks = Ticks(
                *(
                    np.concatenate([getattr(self._previous, f.name), getattr(ticks, f.name)])
                    for f in dataclasses.fields(Ticks)
                )
            )
        errors, cutting = tick_errors_of(self.prep, ticks)
        if self._previous is not None:
            errors, cutting = take_rows(errors, slice(1, None)), cutting[1:]
        self._previous = take_rows(ticks, slice(-1, None))
        self.stamps.extend(stamps)
        self._errors.append(errors)
        self._cutting.append(cutting)
        self._acc.add(cutting_rows(errors, cutting))
        return ErrorRows.of(stamps, errors, cutting)

    def finish(self, ticks: Ticks, stamps_ns, *, aborted: bool) -> tuple[TickErrors | None, Summary | None, ErrorRows]:
        """The run's errors and summary over all its ticks (``ticks``, stamps_ns: the whole run),
        as runner.evaluate (aborted: evaluate_partial) gives them, and the rows not published yet.
        The ticks not evaluated yet are evaluated now; should the ticks evaluated live not be the
        start of the run's (a realtime sample that came late), the run is evaluated whole."""
        stamps = [int(s) for s in stamps_ns]
        m = len(self.stamps)
        if stamps[:m] != self.stamps:
            published = set(self.stamps)
            errors, cutting = tick_errors_of(self.prep, ticks)
            fresh = np.array([s not in published for s in stamps], dtype=bool)
            rows = ErrorRows.of(np.asarray(stamps)[fresh], take_rows(errors, fresh), cutting[fresh])
            self.stamps, self._errors, self._cutting = list(stamps), [errors], [cutting]
        else:
            rows = self.advance(take_rows(ticks, slice(m, None)), stamps[m:])
        if not self.stamps:  # an abort at the first tick: nothing ran (evaluate_partial)
            return None, None, rows
        errors = _concat(self._errors)
        cut = cutting_rows(errors, np.concatenate(self._cutting))
        if aborted and cut.n_ticks == 0:
            return errors, None, rows
        return errors, summarize(cut, self.tolerance_um), rows  # no cutting tick: MetricsError, as evaluate

    def running(self) -> dict:
        """The running metrics over the cutting ticks evaluated so far, units in the keys (µm;
        None while no cutting tick has been evaluated or no deviation is known)."""
        out = {'ticks_evaluated': self.n_evaluated, 'cutting_ticks_evaluated': self._acc.n_ticks}
        s = self._acc.summary(self.tolerance_um) if self._acc.n_ticks else None
        out.update(running_metrics(s, self.tolerance_um))
        return out


def _num(x) -> float | None:
    return None if x is None or (isinstance(x, float) and math.isnan(x)) else float(x)


def running_metrics(s: Summary | None, tolerance_um: float) -> dict:
    """The figures the live and the final diagnostics carry, from a summary (None: no cutting tick)."""
    return {
        'finish_um': None if s is None else _num(s.finish_um),
        'dev_max_um': None if s is None else _num(s.dev_max_um),
        'ez_abs_max_um': None if s is None else max(abs(s.ez_max_um), abs(s.ez_min_um)),
        'eps_max_um': None if s is None else _num(s.eps_max_um),
        'within_tolerance': None if s is None else bool(s.within_tolerance),
        'tolerance_um': float(tolerance_um),
    }


def abort_text(abort: dict) -> str:
    """A controller's abort in a few words: what the CNC said and when."""
    when = f' at tick {abort["tick"]}' if abort.get('tick') is not None else ''
    if abort.get('t_s') is not None:
        when += f' (t = {abort["t_s"]:.4f} s)'
    return f'aborted by the controller ({abort.get("code", "abort")}): {abort.get("message", "")}{when}'


def stall_text(status: dict) -> str:
    """The plant's 'stalled' status in the launcher's words (hexa_eval.graph.watch)."""
    who = ', '.join(status.get('waiting_for') or []) or 'unknown'
    return f'stalled at tick {status.get("tick")}: no progress for {status.get("idle_s")} s, waiting for {who}'


def health(
    metrics: dict, *, abort: dict | None = None, stall: dict | None = None, dead: tuple[str, ...] = ()
) -> tuple[int, str]:
    """(level, message) of the diagnostics: every condition found, the worst first.

    ERROR: the plant reports a stall (its status, ``stall``), or nodes of the run left the graph
    (``dead``); WARN: the deviation left the tolerance tube (the summary's within_tolerance, the
    verdict `hexa sim` prints: max ‖δ‖ <= tolerance_um on the cutting ticks) or the controller
    aborted the run (``abort``); OK otherwise."""
    errors, warnings = [], []
    if dead:
        errors.append(f'{", ".join(dead)} left the graph during the run')
    if stall is not None:
        errors.append(f'plant {stall_text(stall)}')
    if metrics.get('within_tolerance') is False:
        dev, tol = metrics.get('dev_max_um'), metrics['tolerance_um']
        warnings.append(
            f'out of tolerance: max ‖δ‖ {dev:.3f} µm > {tol:g} µm'
            if dev is not None
            else f'out of tolerance: no deviation known against {tol:g} µm'
        )
    if abort is not None:
        warnings.append(abort_text(abort))
    if errors or warnings:
        return (ERROR if errors else WARN), '; '.join(errors + warnings)
    if metrics.get('within_tolerance') is None:
        return OK, 'no cutting tick evaluated yet'
    return OK, f'within the {metrics["tolerance_um"]:g} µm tolerance (max ‖δ‖ {metrics["dev_max_um"]:.3f} µm)'


class NodeWatch:
    """Which of a run's nodes left the graph: a node counts once it has been seen, and is dead
    when it is no longer there (a node that has not started yet is not missed)."""

    def __init__(self, expected) -> None:
        self.expected = tuple(expected)
        self.seen: set[str] = set()
        self.dead: list[str] = []  # in the order they left

    def update(self, present) -> list[str]:
        """The nodes present now (names); returns those newly found gone."""
        present = set(present)
        gone = []
        for name in self.expected:
            if name in present:
                self.seen.add(name)
            elif name in self.seen and name not in self.dead:
                gone.append(name)
        self.dead.extend(gone)
        return gone
