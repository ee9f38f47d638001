import os
from pathlib import Path

import pytest

# Tests count and time msolve's calls: each solves for itself (a test of the cache sets its own folder).
os.environ.setdefault('HEXA_MSOLVE_CACHE', 'off')


@pytest.fixture
def ros_context():
    """A private rclpy context on its own domain, loopback only; shut down after the test."""
    import rclpy
    from rclpy.context import Context

    from hexa_ros.env import apply_loopback_defaults, fresh_domain_id

    apply_loopback_defaults()
    ctx = Context()
    rclpy.init(context=ctx, domain_id=fresh_domain_id())
    yield ctx
    rclpy.shutdown(context=ctx)


def pytest_configure(config):
    # Tests name some files relative to the repository root, where `make test` runs them; colcon
    # test runs each package's tests from its package folder (its setup.cfg [tool:pytest]). The
    # paths to collect are resolved already (against the invocation folder).
    os.chdir(Path(__file__).resolve().parents[1])
    config.addinivalue_line(
        'markers', 'requires_linuxcnc: needs LinuxCNC 2.9 (Debian linuxcnc-uspace): its interpreter module'
    )


def pytest_collection_modifyitems(config, items):
    """Tests marked requires_linuxcnc are skipped, with the one-line reason, on a machine without
    LinuxCNC's interpreter (hexa_cam.linuxcnc_interpreter); every other test runs there."""
    marked = [item for item in items if item.get_closest_marker('requires_linuxcnc')]
    if not marked:
        return
    from hexa_cam.linuxcnc_interpreter import unavailable_reason

    why = unavailable_reason()
    if why is not None:
        skip = pytest.mark.skip(reason=f'LinuxCNC absent: {why}')
        for item in marked:
            item.add_marker(skip)
        config._linuxcnc_absent = why


def pytest_terminal_summary(terminalreporter, exitstatus, config):
    why = getattr(config, '_linuxcnc_absent', None)
    if why:
        n = sum('LinuxCNC absent' in str(r.longrepr) for r in terminalreporter.stats.get('skipped', []))
        terminalreporter.write_line(f'{n} LinuxCNC tests skipped: {why}')
