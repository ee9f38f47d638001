"""The controller's errors: bad interpolation, follower, servo, digitization or profile input,
and the controller's own abort of a run.

Every error class derives from hexa_common.exceptions.HexaError: bad input or a refused run,
printed as one line by the command line (exit 2). ``ControllerAbort`` does not: a CNC that stops a
run (a following error, a violated tolerance) is a result the runner records (exit 1).
"""

from __future__ import annotations

from hexa_common.exceptions import ControllerAbort, HexaError

__all__ = [
    'ControllerAbort',
    'ControllerError',
    'DigitizationError',
    'FollowerError',
    'InterpolationError',
    'LinuxcncError',
    'ServoError',
]


class InterpolationError(HexaError, ValueError):
    """Bad input to an interpolator; the message is one line 'module: field: what'."""


class DigitizationError(HexaError, ValueError):
    """Bad quantizer parameter; the message is one line 'module: field: what'."""


class FollowerError(HexaError, ValueError):
    """Bad follower input; the message is one line 'module: field: what'."""


class ServoError(HexaError, ValueError):
    """Bad servo parameter or input; the message is one line 'module: field: what'."""


class ControllerError(HexaError, ValueError):
    """A controller profile that cannot be used; one line ``file:line:col: field: what``."""


class LinuxcncError(HexaError, RuntimeError):
    """The real LinuxCNC cannot run this session (absent, another one running, a start-up that fails,
    a bad planner mapping, LinuxCNC stopping); one line 'linuxcnc-real: what and why'."""
