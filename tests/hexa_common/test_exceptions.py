"""One error root: every error class of hexa lives in its package's exceptions.py and is a HexaError."""

import ast
import importlib
from pathlib import Path

import pytest

from hexa_common.exceptions import HexaError

SRC = Path(__file__).resolve().parents[2] / 'ros2_ws' / 'src'
PACKAGES = sorted(p.name for p in SRC.iterdir() if (p / p.name / '__init__.py').is_file())
BUILTIN_ERRORS = {'Exception', 'ValueError', 'RuntimeError', 'TypeError', 'OSError', 'KeyError'}
#: Exported classes that are results, not errors: a controller's abort ends a run with exit 1 and
#: must never be caught as bad input (exit 2).
RESULTS = {'hexa_common': {'ControllerAbort'}, 'hexa_cnc': {'ControllerAbort'}}


def modules():
    for pkg in PACKAGES:
        for path in sorted((SRC / pkg / pkg).rglob('*.py')):
            yield pkg, path


def test_the_packages_are_the_six_of_the_workspace():
    assert PACKAGES == ['hexa_cam', 'hexa_cnc', 'hexa_common', 'hexa_eval', 'hexa_plant', 'hexa_ros']


@pytest.mark.parametrize('pkg', PACKAGES)
def test_every_exported_error_is_a_hexa_error(pkg):
    module = importlib.import_module(f'{pkg}.exceptions')
    assert module.__all__, f'{pkg}.exceptions exports nothing'
    for name in module.__all__:
        obj = getattr(module, name)
        if isinstance(obj, type) and name in RESULTS.get(pkg, ()):
            assert issubclass(obj, Exception) and not issubclass(obj, HexaError), name
        elif isinstance(obj, type):
            assert issubclass(obj, HexaError), f'{pkg}.exceptions.{name} does not derive from HexaError'


def test_no_error_class_is_defined_outside_an_exceptions_module():
    stray = []
    for pkg, path in modules():
        if path.name == 'exceptions.py':
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ClassDef) and not node.name.startswith('_'):
                bases = {b.id for b in node.bases if isinstance(b, ast.Name)}
                if bases & BUILTIN_ERRORS or any(b.endswith('Error') for b in bases):
                    stray.append(f'{path.relative_to(SRC)}: {node.name}')
    assert not stray, 'error classes outside exceptions.py: ' + ', '.join(stray)


def test_the_old_base_classes_still_hold_for_callers_that_catch_them():
    from hexa_cam.exceptions import GcodeError, TaskError
    from hexa_common.exceptions import SourceError
    from hexa_plant.exceptions import FkpError

    assert issubclass(GcodeError, TaskError) and issubclass(TaskError, SourceError)
    assert issubclass(SourceError, ValueError) and issubclass(FkpError, RuntimeError)


def test_one_line_and_location():
    from hexa_cam.exceptions import GcodeError

    err = GcodeError('prog.ngc', 12, 5, 'G5 is not supported\nsecond line')
    assert err.one_line() == 'prog.ngc:12:5: G5 is not supported'
    assert err.location == 'prog.ngc:12:5'
    assert HexaError('').one_line() == 'HexaError'
    assert HexaError('x').location is None


def test_the_command_line_prints_any_hexa_error_as_one_line_with_exit_2(monkeypatch, capsys):
    from hexa_cnc.exceptions import DigitizationError
    from hexa_eval.cli import simulate
    from hexa_eval.cli.main import main

    def refuse(args):
        raise DigitizationError('setpoint_resolution_mm: must be positive\nmore')

    monkeypatch.setattr(simulate, 'cmd_sim', refuse)
    assert main(['sim', 'paper-line']) == 2
    assert capsys.readouterr().err == 'setpoint_resolution_mm: must be positive\n'


def test_a_yaml_error_carries_its_place_as_data():
    from hexa_plant.config import machine_from_text
    from hexa_plant.exceptions import MachineError

    with pytest.raises(MachineError) as err:
        machine_from_text('name: m\nbase: 3\nplatform: 3\n', 'm.yaml')
    assert str(err.value).startswith('m.yaml:2:7: base: ')
    assert (err.value.filename, err.value.line, err.value.column) == ('m.yaml', 2, 7)
    assert err.value.location == 'm.yaml:2:7'
