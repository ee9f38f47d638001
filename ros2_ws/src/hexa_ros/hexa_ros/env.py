"""Loopback-only DDS environment for every process hexa starts.

Fast DDS, left alone, multicasts discovery out of every interface. hexa keeps DDS on this
host by construction: ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST (discovery peers on
127.0.0.1 only) and a Fast DDS default profile whose only transports are shared memory and
UDPv4 bound to 127.0.0.1. Values the user already set win: a multi-machine user chooses
their own range, domain and profile.
"""

from __future__ import annotations

import itertools
import os
from collections.abc import MutableMapping
from pathlib import Path

PROFILE_FILENAME = 'fastdds_loopback.xml'
DEFAULT_RMW = 'rmw_fastrtps_cpp'
# The DDS port mapping (7400 + 250 * domain + ...) puts domains above 101 inside Linux's
# ephemeral port range (32768-60999), where any socket's outgoing port may take a participant's
# discovery port: ROS 2's "About Domain ID" says choose 0..101 on Linux. 0 is everyone's default,
# so generated ids stay inside [FIRST_DOMAIN_ID, LAST_DOMAIN_ID] (ROS's own domain_coordinator
# hands out 1..100 for its tests).
FIRST_DOMAIN_ID = 1
LAST_DOMAIN_ID = 101

_domain_counter = itertools.count()


def profile_path() -> Path:
    """The Fast DDS XML profile shipped as package data (SHM + UDPv4 on 127.0.0.1)."""
    path = Path(__file__).resolve().parent / 'config' / PROFILE_FILENAME
    if not path.is_file():
        raise FileNotFoundError(f'{path}: hexa_ros Fast DDS profile missing from the installation')
    return path


def apply_loopback_defaults(env: MutableMapping[str, str] | None = None) -> dict[str, str]:
    """Set the loopback-only DDS variables the user has not set; return what was set.

    Must run before rclpy.init(): the middleware reads them when the context starts.
    """
    target = os.environ if env is None else env
    defaults = {
        'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST',
        'FASTDDS_DEFAULT_PROFILES_FILE': str(profile_path()),
        'RMW_IMPLEMENTATION': DEFAULT_RMW,
    }
    applied = {}
    for name, value in defaults.items():
        if not target.get(name):
            target[name] = value
            applied[name] = value
    return applied


def fresh_domain_id(salt: int = 0) -> int:
    """A domain id for one run or test: differs between calls in a process and between processes."""
    span = LAST_DOMAIN_ID - FIRST_DOMAIN_ID + 1
    mixed = os.getpid() * 7919 + next(_domain_counter) * 104729 + salt * 31 + int.from_bytes(os.urandom(2), 'little')
    return FIRST_DOMAIN_ID + mixed % span


def run_environment(base: MutableMapping[str, str] | None = None, *, domain_id: int | None = None) -> dict[str, str]:
    """Environment for the processes of one run: loopback defaults plus its own ROS_DOMAIN_ID.

    A domain id the user exported is kept (their choice); otherwise a fresh one is drawn so
    concurrent runs and tests never see each other.
    """
    env = dict(os.environ if base is None else base)
    apply_loopback_defaults(env)
    if domain_id is not None:
        env['ROS_DOMAIN_ID'] = str(domain_id)
    elif not env.get('ROS_DOMAIN_ID'):
        env['ROS_DOMAIN_ID'] = str(fresh_domain_id())
    return env
