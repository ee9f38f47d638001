"""Progress of long work on stderr: a rich bar on a terminal, nothing otherwise.

stderr only, so stdout holds nothing but what was asked for (a table, or one JSON object):
the bar's console writes to stderr, and stdout is never redirected through it (rich's Live
would otherwise proxy sys.stdout and print its closing newline there).
"""

from __future__ import annotations

import contextlib
import sys


@contextlib.contextmanager
def progress_bar(label: str, total: int | None = None):
    """Yield ``progress(done, total)`` for the work to call, or None when stderr is no terminal.

    The bar shows done/total, the elapsed time and the ETA; total may be given here when it is
    known before the first call. Start it after a study's engine: the local pool forks its
    workers first."""
    if not sys.stderr.isatty():
        yield None
        return
    from rich.console import Console
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )
    from rich.text import Text

    class Count(MofNCompleteColumn):
        """done/total; 'starting' until the work knows its total (rich would print 0/?)."""

        def render(self, task):
            return Text('starting') if task.total is None else super().render(task)

    bar = Progress(
        TextColumn(label),
        BarColumn(),
        Count(),
        TimeElapsedColumn(),
        TextColumn('eta'),
        TimeRemainingColumn(),
        console=Console(file=sys.stderr),
        transient=True,
        redirect_stdout=False,
        redirect_stderr=True,  # a warning printed meanwhile goes above the bar, on stderr too
    )
    task = bar.add_task(label, total=total)
    with bar:
        yield lambda done, total: bar.update(task, completed=done, total=total)


@contextlib.contextmanager
def counted(label: str, total: int):
    """Yield ``step()`` that counts one of `total` pieces of work done (figures written, ...),
    shown like progress_bar; step does nothing when stderr is no terminal."""
    with progress_bar(label, total=total) as progress:
        done = 0

        def step():
            nonlocal done
            done += 1
            if progress:
                progress(done, total)

        if progress:
            progress(0, total)
        yield step
