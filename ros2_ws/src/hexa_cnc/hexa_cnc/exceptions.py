"""The controller's errors: bad interpolation, follower, servo or digitization input.

Every class derives from hexa_common.exceptions.HexaError: bad input or a refused run,
printed as one line by the command line (exit 2).
"""

from __future__ import annotations

from hexa_common.exceptions import HexaError

__all__ = ['DigitizationError', 'FollowerError', 'InterpolationError', 'LinuxcncError', 'ServoError']


class InterpolationError(HexaError, ValueError):
    """Bad input to an interpolator; the message is one line 'module: field: what'."""


class DigitizationError(HexaError, ValueError):
    """Bad quantizer parameter; the message is one line 'module: field: what'."""


class FollowerError(HexaError, ValueError):
    """Bad follower input; the message is one line 'module: field: what'."""


class ServoError(HexaError, ValueError):
    """Bad servo parameter or input; the message is one line 'module: field: what'."""


class LinuxcncError(HexaError, RuntimeError):
    """The real LinuxCNC cannot run this session (absent, another one running, a start-up that fails,
    a bad planner mapping, LinuxCNC stopping); one line 'linuxcnc-real: what and why'."""


# Not in __all__: not a HexaError (every exported error is one), a result the runner keeps.
class ControllerAbort(Exception):
    """The controller stopped the run (SEAM.md §3): a result, not bad input (NOT a HexaError).

    ``code``: 'following_error' (``message`` in LinuxCNC's own words, joints numbered from 0:
    'joint 2 following error'), 'PATH_TOLERANCE_VIOLATED', 'GOAL_TOLERANCE_VIOLATED'; ``axis``:
    0-based index. The runner adds the tick and time.
    """

    def __init__(self, code: str, message: str, *, axis: int | None = None, value_mm=None, limit_mm=None):
        super().__init__(message)
        self.code = code
        self.message = message
        self.axis = axis
        self.value_mm = value_mm
        self.limit_mm = limit_mm
