"""The root of every error hexa reports to a user.

Every package keeps its own ``exceptions.py`` with a curated ``__all__`` (as rosbags keeps one
``errors.py`` per subpackage); each class there derives from :class:`HexaError`, so a caller
catches one type. A ``HexaError`` is bad input or a refused run, never a bug: the command line
prints :meth:`HexaError.one_line` and exits with :data:`EXIT_USAGE` (``hexa_eval.cli.main`` is
the one place that does). Where the input was a file, the error carries its position as data
(``filename``, ``line``, ``column``), so a front end that maps positions (G-code lines to task
segments) reads attributes instead of parsing the message.
"""

from __future__ import annotations

__all__ = ['EXIT_USAGE', 'ControllerAbort', 'HexaError', 'InputError', 'PluginError', 'SourceError']

#: Exit code of a command refused for bad input (one line on stderr).
EXIT_USAGE = 2


class HexaError(Exception):
    """Bad input or a refused run: one line, ``file:line:col: what and why`` where there is a file.

    ``str(error)`` is the whole line as the user reads it (it already names the place);
    ``filename``, ``line`` (1-based) and ``column`` (1-based) repeat that place as data where it
    is known (None where not).
    """

    filename: str | None = None
    line: int | None = None
    column: int | None = None

    @property
    def location(self) -> str | None:
        """``file:line:col`` (as much of it as is known), or None."""
        if self.filename is None:
            return None
        return ':'.join(str(p) for p in (self.filename, self.line, self.column) if p is not None)

    def one_line(self) -> str:
        """The message's first line, or the class name for an empty message."""
        text = str(self)
        return text.splitlines()[0] if text.strip() else type(self).__name__


class SourceError(HexaError, ValueError):
    """Bad input, with a one-line message that names the file and position."""


class InputError(HexaError, ValueError):
    """A configuration value outside its declared limits; ``str`` is one line ``name=value: why``."""

    def __init__(self, name: str, value, why: str, related: tuple[str, ...] = ()):
        self.name, self.value, self.why = name, value, why
        self.related = related  # other fields of a refused relation (T_s_s > T_p_s: T_p_s)
        super().__init__(f'{name}={value!r}: {why}')


class PluginError(HexaError, ValueError):
    """A plug-in name that names nothing loadable (hexa_common.plugins); one line ``kind: name: why``."""


class ControllerAbort(Exception):
    """The controller stopped the run, as the real one would: a result, not an error (so not a
    HexaError: it never becomes exit 2). Raised by a servo law (hexa_cnc), caught by the runner
    and by the SDK's axis node (hexa_ros.sdk), which both end the run there and keep every tick
    before it; the command then exits 1.

    ``code`` is what a caller branches on: 'following_error' (LinuxCNC; ``message`` in its own
    words, joints numbered from 0: 'joint 2 following error'), 'PATH_TOLERANCE_VIOLATED' and
    'GOAL_TOLERANCE_VIOLATED' (control_msgs/FollowJointTrajectory's error codes). ``axis`` is the
    0-based axis; the runner or the node adds the tick and its time (``tick``, ``t_s``)."""

    def __init__(self, code: str, message: str, *, axis: int | None = None, value_mm=None, limit_mm=None):
        super().__init__(message)
        self.code, self.message, self.axis = code, message, axis
        self.value_mm = None if value_mm is None else float(value_mm)
        self.limit_mm = None if limit_mm is None else float(limit_mm)
        self.tick: int | None = None
        self.t_s: float | None = None

    def to_dict(self) -> dict:
        return {
            'code': self.code,
            'message': self.message,
            'axis': self.axis,
            'value_mm': self.value_mm,
            'limit_mm': self.limit_mm,
            'tick': self.tick,
            't_s': self.t_s,
        }
