"""The task's errors: a bad task document or G-code program, a path or orientation that cannot be built.

Every class derives from hexa_common.exceptions.HexaError: bad input or a refused run,
printed as one line by the command line (exit 2).
"""

from __future__ import annotations

from hexa_common.exceptions import HexaError, SourceError
from hexa_common.yaml_source import format_path

__all__ = ['FeedPlanError', 'GcodeError', 'GcodeWriteError', 'OrientationError', 'PathError', 'TaskError']


class TaskError(SourceError):
    """A task that cannot be built; one line: ``source[:line:col]: field.path: what and why``.

    Raised by the document layer (TaskError.at), it also carries where: ``filename``; ``line`` and
    ``column`` of the YAML node (1-based; None when the document has no positions, e.g. one made
    by a program); ``path``, the field (('segments', 3, 'arc')); ``segment``, the index of the
    document segment it concerns (or None); ``message``, the text after the location. A TaskError
    made from a message alone (a missing file, a bad option) has these as None.
    """

    filename = None
    line = None
    column = None
    path = None
    message = None

    @classmethod
    def at(cls, filename: str, path, what: str, mark=None) -> 'TaskError':
        """The error at field ``path`` of ``filename``; ``mark`` = (line, column) of its node, if known."""
        path = tuple(path)
        message = f'{format_path(path)}: {what}' if path else what
        where = filename if mark is None else f'{filename}:{mark[0]}:{mark[1]}'
        exc = cls(f'{where}: {message}')
        exc.filename, exc.path, exc.message = filename, path, message
        exc.line, exc.column = mark if mark is not None else (None, None)
        return exc

    @property
    def segment(self) -> int | None:
        """Index into the document's segments of the field this error is at (None: not a segment's)."""
        p = self.path or ()
        if len(p) > 1 and p[0] == 'segments' and isinstance(p[1], int) and p[1] >= 0:
            return p[1]
        return None


class GcodeError(TaskError):
    """Malformed or unsupported G-code; str() is one line `file:line:column: message`."""

    def __init__(self, filename, line, column, message):
        self.filename = filename
        self.line = line
        self.column = column
        self.message = message
        ValueError.__init__(self, str(self))

    def __str__(self):
        if self.line is None:
            return f'{self.filename}: {self.message}'
        return f'{self.filename}:{self.line}:{self.column}: {self.message}'

    def __reduce__(self):
        return (type(self), (self.filename, self.line, self.column, self.message))


class OrientationError(HexaError, ValueError):
    """Invalid orientation definition; the message is one line saying what and why."""


class PathError(HexaError, ValueError):
    """Invalid path definition; the message is one line saying what and why."""


class FeedPlanError(TaskError):
    """No timing keeps the legs within their limits along the task (hexa_cam.feed_plan); one line."""


class GcodeWriteError(TaskError):
    """A task segment that G-code cannot express (hexa_cam.gcode_writer); one line naming the segment."""
