"""The controller's errors: bad interpolation, follower, servo, digitization or profile input,
and the controller's own abort of a run.

Every error class derives from hexa_common.exceptions.HexaError: bad input or a refused run,
printed as one line by the command line (exit 2). ``ControllerAbort`` does not: a CNC that stops a
run (a following error, a violated tolerance) is a result the runner records (exit 1).
"""

from __future__ import annotations

from hexa_common.exceptions import HexaError

__all__ = [
    'ControllerAbort',
    'ControllerError',
    'DigitizationError',
    'FollowerError',
    'InterpolationError',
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


class ControllerAbort(Exception):
    """The controller stopped the run, as the real one would: a result, not an error.

    ``code`` is what a caller branches on: 'following_error' (LinuxCNC; ``message`` in its own
    words, joints numbered from 0: 'joint 2 following error'), 'PATH_TOLERANCE_VIOLATED' and
    'GOAL_TOLERANCE_VIOLATED' (control_msgs/FollowJointTrajectory's error codes). ``axis`` is the
    0-based axis; the runner adds the tick and its time (``tick``, ``t_s``)."""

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
