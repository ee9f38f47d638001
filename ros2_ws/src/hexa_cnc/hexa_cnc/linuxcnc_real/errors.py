"""Errors of the LinuxCNC session that are not a controller abort: LinuxCNC absent, another
LinuxCNC running, a start-up that fails, a bad planner mapping. A HexaError: one line, exit 2."""

from __future__ import annotations

from hexa_common.exceptions import HexaError

__all__ = ['LinuxcncError']


class LinuxcncError(HexaError, RuntimeError):
    """The real LinuxCNC cannot run this session; the message is one line 'linuxcnc-real: what and why'."""
