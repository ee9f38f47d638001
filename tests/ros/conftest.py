import os
import sys
from pathlib import Path
from types import SimpleNamespace

import pytest

ROOT = Path(__file__).resolve().parents[2]
INSTALL = ROOT / 'ros2_ws' / 'install'
SHORT_LINE = str(Path(__file__).with_name('short_line.yaml'))


@pytest.fixture(scope='session', autouse=True)
def ament_index():
    """The colcon install prefixes on AMENT_PREFIX_PATH, as `source install/setup.bash` does."""
    pkgs = ['hexa_common', 'hexa_ros', 'hexa_plant', 'hexa_cam', 'hexa_cnc', 'hexa_eval']
    prefixes = [str(INSTALL / p) for p in pkgs if (INSTALL / p).is_dir()]
    if len(prefixes) != len(pkgs):
        pytest.skip('ros2_ws not built: run `make build` (colcon build --symlink-install)')
    old = os.environ.get('AMENT_PREFIX_PATH', '')
    os.environ['AMENT_PREFIX_PATH'] = os.pathsep.join(prefixes + ([old] if old else []))
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    yield
    os.environ['AMENT_PREFIX_PATH'] = old


@pytest.fixture
def short_config():
    from hexa_eval.runner import SimConfig

    return SimConfig(task=SHORT_LINE)


@pytest.fixture
def trip_profile(tmp_path, monkeypatch):
    """A controller profile whose servo law (tests/ros/trip_law.py) aborts at tick .tick: .path is
    the YAML file. The law is found by name in this process and in every servo node process."""
    here = str(Path(__file__).parent)
    monkeypatch.syspath_prepend(here)
    monkeypatch.setenv('PYTHONPATH', here + os.pathsep + os.environ.get('PYTHONPATH', ''))
    path = tmp_path / 'trip.yaml'
    path.write_text('name: trips\nservo: trip_law:TripAt\nservo_params: {kp_1_s: 300, ki_1_s2: 0, kd: 0, kff: 1}\n')
    import trip_law

    yield SimpleNamespace(path=path, tick=trip_law.TRIP_TICK)
    sys.modules.pop('trip_law', None)
