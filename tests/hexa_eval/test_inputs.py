"""The validation layer (hexa_eval.inputs, hexa_common.limits) at every entry point of hexa.

Property tests call ``hexa_eval.cli.main`` in process with every option and ``--set`` field
given nan, inf, huge, negative, zero and wrong-typed values: the answer is exit 2 with exactly
one line on stderr, or the command reaches its work, never an exception. Where the work is
slow (a run, a study), the function the command calls to do it is replaced by one that checks
what it was given the way the work would start (prepare) and then stops with ``Reached``.
"""

import dataclasses
import json
import math
import re

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import hexa_eval.graph.launcher as graph
import hexa_eval.runner
import hexa_eval.studies.budget
import hexa_eval.studies.engine
import hexa_eval.studies.feasibility
import hexa_eval.studies.montecarlo
import hexa_eval.studies.paper
import hexa_eval.studies.spec
import hexa_eval.studies.sweep
import hexa_plant.fkp as fkp
from hexa_eval import inputs
from hexa_eval.cli.main import main
from hexa_eval.inputs import InputError, Limit
from hexa_eval.runner import PidGains, SimConfig, prepare
from hexa_plant import fkp_exact
from hexa_plant.actuator import AxisLimits
from hexa_plant.errors import LIMITS as ERROR_LIMITS
from hexa_plant.errors import ErrorModel

FAST = settings(
    max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture]
)

#: Values a user may type for any field: the special floats, huge, negative, zero, wrong types.
NASTY = [
    'nan',
    'inf',
    '-inf',
    '1e308',
    '-1e308',
    '1e-308',
    '-1',
    '0',
    '-0',
    '1',
    '0.5',
    '1e9',
    '2147483648',
    'abc',
    'null',
    'true',
    '[]',
    '{}',
    '"x"',
    '',
    '1e-9',
]
VALUES = st.one_of(
    st.sampled_from(NASTY),
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.integers(-(10**20), 10**20).map(str),
)


def _edges(key: str) -> list[str]:
    """Values at and just past a field's limits (and its choices): where validation has to be exact."""
    limit = inputs.setting_limit(key)
    if limit is None:
        return ['1']
    if limit.choices is not None:
        return [json.dumps(c) if not isinstance(c, str) else c for c in limit.choices]
    if limit.kind is str:
        return ['paper-line', 'paper', 'paper-arc']
    lo, hi = limit.low, limit.high
    return [repr(v) for v in (lo, hi, (lo + hi) / 2, lo + (hi - lo) * 1e-3, hi * (1 + 1e-12) + 1e-300, lo - 1e-12)]


def setting_items():
    """(key, value text) of --set: every field, half of the time at or next to its limits."""
    return st.sampled_from(SETTINGS).flatmap(
        lambda k: st.tuples(st.just(k), st.one_of(VALUES, st.sampled_from(_edges(k))))
    )


SETTINGS = sorted([*inputs.SIM_LIMITS, *ERROR_LIMITS, *inputs.GAIN_LIMITS, *inputs.AXIS_LIMITS, *inputs.GROUPS, 'warp'])


class Reached(BaseException):
    """The command got past every check to its work (BaseException: main() does not catch it)."""


def outcome(capsys, argv) -> tuple[int, str]:
    """(exit code, stderr) of hexa argv; 0 when the command reached its work."""
    try:
        code = main(argv)
    except Reached:
        code = 0
    except SystemExit as exc:
        code = exc.code
    err = capsys.readouterr().err
    return code, err


def assert_clean(capsys, argv) -> tuple[int, str]:
    code, err = outcome(capsys, argv)
    assert code in (0, 2), (argv, code, err)
    if code == 2:
        lines = err.strip().splitlines()
        assert len(lines) == 1 and 'Traceback' not in err, (argv, err)
    return code, err


@pytest.fixture
def no_work(monkeypatch, tmp_path):
    """Every slow command stops where its work starts (after the run's own prepare).

    In a scratch directory: a relative --out that passes its check is created, and must not
    land in the caller's working directory (it left '0', 'nan', 'abc'... in the repository)."""
    monkeypatch.chdir(tmp_path)

    def run(config, *a, **k):
        prepare(config)
        raise Reached

    def study(*a, **k):
        raise Reached

    monkeypatch.setattr(hexa_eval.runner, 'simulate', run)
    monkeypatch.setattr(hexa_eval.studies.paper, 'run_paper', study)
    monkeypatch.setattr(hexa_eval.studies.sweep, 'run_sweep', study)
    monkeypatch.setattr(hexa_eval.studies.montecarlo, 'monte_carlo', study)
    monkeypatch.setattr(hexa_eval.studies.feasibility, 'feasibility_map', study)
    monkeypatch.setattr(hexa_eval.studies.budget, 'error_budget', study)
    monkeypatch.setattr(graph, 'run_graph', lambda config, **k: (prepare(config), study())[1])
    monkeypatch.setattr(fkp, 'exact_fkp', study)


# -- the tables ----------------------------------------------------------------------------------
def test_every_config_field_has_exactly_one_declared_limit():
    assert set(inputs.SIM_LIMITS) | set(inputs.GROUPS) == set(SimConfig.__dataclass_fields__)
    assert set(ERROR_LIMITS) == set(ErrorModel.__dataclass_fields__)
    assert set(inputs.GAIN_LIMITS) == set(PidGains.__dataclass_fields__)
    assert set(inputs.AXIS_LIMITS) == set(AxisLimits.__dataclass_fields__)
    from hexa_cnc.interpolation import ORDERS
    from hexa_eval.runner import SERVO_MODES

    assert inputs.ORDERS == ORDERS and inputs.SERVO_MODES == SERVO_MODES
    # every default is within its own limit
    for obj, table in (
        (SimConfig(), inputs.SIM_LIMITS),
        (ErrorModel(), ERROR_LIMITS),
        (PidGains(), inputs.GAIN_LIMITS),
        (AxisLimits(), inputs.AXIS_LIMITS),
    ):
        for name, limit in table.items():
            assert limit.problem(getattr(obj, name)) is None, name
    # the sweep checks against the same rows (times in ms)
    assert hexa_eval.studies.spec.PARAMS['T_p_ms'].check(0.01) and not hexa_eval.studies.spec.PARAMS['T_p_ms'].check(
        0.0099
    )
    assert hexa_eval.studies.spec.PARAMS['sensor_max_mm'].check(1.0) and not hexa_eval.studies.spec.PARAMS[
        'sensor_max_mm'
    ].check(1.01)


def test_limit_rules_and_messages():
    lim = Limit(float, 0.0, 10.0, 'mm')
    assert lim.problem(1e308) == 'must be a finite number from 0 to 10 mm'
    assert lim.problem(math.nan) == lim.problem(math.inf) == lim.problem('abc') == lim.problem(True)
    assert lim.problem(0) is None and lim.problem(10.0) is None and lim.problem(-1e-300) is not None
    assert type(lim.coerce('x', 3)) is float and lim.coerce('x', 3) == 3.0
    open_ = Limit(float, 0.0, 1e9, 'mm/s²', low_open=True, nullable=True)
    assert (
        open_.problem(0.0)
        == "must be a finite number greater than 0 and at most 1e+09 mm/s², or null for the task's own"
    )
    assert open_.problem(None) is None and open_.problem(5e-324) is None
    count = Limit(int, 0, 30)
    assert count.problem(1.5) is not None and count.problem(1e9) is not None and count.coerce('n', 3.0) == 3
    assert type(count.coerce('n', 3.0)) is int
    order = inputs.SIM_LIMITS['order']
    assert type(order.coerce('order', 3.0)) is int and order.problem(True) and order.problem(4) and order.problem(3.5)
    assert type(SimConfig(order=21.0).order) is int
    ms = Limit(float, 1e-5, 1.0, 's').scaled(1e3, 'ms')
    assert (ms.low, ms.high, ms.unit) == (pytest.approx(0.01), 1000.0, 'ms')
    with pytest.raises(InputError) as err:
        count.coerce('fkp_iterations', 10**9)
    assert str(err.value) == 'fkp_iterations=1000000000: must be a whole number from 0 to 30'
    assert (err.value.name, err.value.value) == ('fkp_iterations', 10**9)


@FAST
@given(setting_items())
def test_check_setting_accepts_only_values_within_the_limit(item):
    key, text = item
    try:
        value = json.loads(text)
    except json.JSONDecodeError:
        value = text
    limit = inputs.setting_limit(key)
    try:
        got = inputs.check_setting(key, value)
    except InputError as exc:
        assert '\n' not in str(exc) and exc.name == key
        return
    assert limit is not None
    if got is not None and limit.choices is None and limit.kind is not str:
        assert math.isfinite(got) and type(got) is limit.kind
        assert limit.low <= got <= limit.high


# -- the entry points, property-based ----------------------------------------------------------------
SIM_OPTIONS = ['--tp', '--ts', '--feed', '--seed', '--order']
#: Values each option accepts, at and inside its limits.
OPTION_EDGES = {
    '--tp': ['10', '5', '20', '0.01', '1000'],
    '--ts': ['1', '0.5', '0.01', '5'],
    '--feed': ['30', '60', '0.001', '1000'],
    '--seed': ['0', '7', '2147483647', '2147483648'],
    '--order': ['1', '2', '21', '3', '5'],
}


def option_items():
    return st.sampled_from(SIM_OPTIONS).flatmap(
        lambda o: st.tuples(st.just(o), st.one_of(VALUES, st.sampled_from(OPTION_EDGES[o])))
    )


@FAST
@given(
    st.lists(option_items(), max_size=2),
    st.lists(setting_items(), max_size=2),
    st.sampled_from(['sim', 'run', 'montecarlo', 'budget', 'compare']),
)
def test_sim_like_commands_exit_2_in_one_line_or_reach_their_work(capsys, no_work, options, sets, command):
    argv = [command, 'paper-line']
    for opt, v in options:
        argv += [f'{opt}={v}']
    for key, v in sets:
        argv += ['--set', f'{key}={v}']
    if command in ('montecarlo', 'budget'):
        argv += ['--workers', '1']
    assert_clean(capsys, argv)


PROFILE_NAMES = ['paper', 'nosuch', '', ',', 'paper,', '/etc/passwd', '/', 'x\x00y', 'a' * 300, '/proc/none/p.yaml']


@FAST
@given(
    st.lists(st.one_of(st.sampled_from(PROFILE_NAMES), VALUES), min_size=1, max_size=3),
    st.sampled_from(['sim', 'run', 'paper', 'montecarlo', 'compare']),
)
def test_controller_options_exit_2_in_one_line_or_reach_their_work(capsys, no_work, names, command):
    argv = [command] + ([] if command == 'paper' else ['paper-line'])
    if command == 'compare':
        argv += [f'--controllers={",".join(names)}']
    else:
        argv += [f'--controller={names[0]}']
    if command == 'montecarlo':
        argv += ['--workers', '1']
    assert_clean(capsys, argv)


@FAST
@given(
    st.sampled_from(['/etc/passwd', '/etc/passwd/sub', '/', '', 'x\x00y', '/proc/none/bag']),
    st.lists(st.sampled_from(['servo=a/b', 'x', '=', 'plant=', 'cam=p/e']), max_size=2),
    st.sampled_from(['lockstep', 'realtime', 'fast']),
)
def test_run_checks_its_bag_replacements_and_mode_before_the_graph_starts(capsys, no_work, bag, replace, mode):
    argv = ['run', 'paper-line', f'--bag={bag}', f'--mode={mode}'] + [f'--replace={r}' for r in replace]
    code, err = assert_clean(capsys, argv)
    assert code == 2  # none of these bags can be written


FRAME_PREFIXES = ['', 'm2/', 'cell_1/m2/', 'm2', '/m2/', '2m/', 'm 2/', 'm2//', 'x\x00y/', 'm/' * 100, 'm/' * 101]


@FAST
@given(st.one_of(st.sampled_from(FRAME_PREFIXES), VALUES))
def test_run_checks_its_frame_prefix_before_the_graph_starts(capsys, no_work, prefix):
    code, err = assert_clean(capsys, ['run', 'paper-line', f'--frame-prefix={prefix}'])
    # names each followed by /, as tf2 frame prefixes are written, and at most 200 characters
    valid = re.fullmatch(r'(?:[A-Za-z_]\w*/)*', prefix, re.ASCII) is not None and len(prefix) <= 200
    assert code == (0 if valid else 2), (prefix, err)
    if not valid:
        assert err.startswith(f'--frame-prefix {prefix!r}: must be '), err


@FAST
@given(st.lists(VALUES, min_size=6, max_size=6), st.sampled_from(['ikp', 'fkp']))
def test_kinematics_commands_exit_2_in_one_line_or_answer(capsys, no_work, values, command):
    option = '--pose' if command == 'ikp' else '--lengths'
    assert_clean(capsys, [command, option, *values])


@FAST
@given(
    st.dictionaries(
        st.sampled_from(
            ['--ts', '--first-seed', '--seeds', '--tolerance', '--orders', '--out', '--scheduler', '--machine']
        ),
        VALUES,
        max_size=3,
    ),
    st.lists(setting_items(), max_size=1),
)
def test_paper_exits_2_in_one_line_or_reaches_its_work(capsys, no_work, options, sets):
    argv = ['paper']
    for opt, v in options.items():
        argv += [f'{opt}={v}']
    if '--scheduler' not in options:
        argv += ['--workers', '1']
    for key, v in sets:
        argv += ['--set', f'{key}={v}']
    assert_clean(capsys, argv)


@FAST
@given(
    st.dictionaries(
        st.sampled_from(['--tps', '--feed-range', '--resolution', '--ts', '--first-seed', '--seeds', '--tolerance']),
        VALUES,
        max_size=3,
    )
)
def test_feasibility_exits_2_in_one_line_or_reaches_its_work(capsys, no_work, options):
    argv = ['feasibility', 'paper-line', '--workers', '1']
    for opt, v in options.items():
        argv += [f'{opt}={v}'] if opt != '--feed-range' else [opt, v.lstrip('-') or '1', '100']
    assert_clean(capsys, argv)


SWEEP_PARAMS = sorted(hexa_eval.studies.spec.PARAMS)


@FAST
@given(st.sampled_from(SWEEP_PARAMS), VALUES, st.sampled_from(['', '--max-runs=0', '--scheduler=nowhere']))
def test_sweep_fields_exit_2_in_one_line_or_reach_the_work(capsys, no_work, tmp_path_factory, name, text, extra):
    folder = tmp_path_factory.mktemp('sweep')
    value = text if text not in ('', '"x"') else repr(text)
    spec = folder / 'spec.yaml'
    spec.write_text(f'task: paper-line\nparameters:\n  {name}: {value}\n')
    argv = ['sweep', str(spec), '--out', str(folder / 'out')] + ([extra] if extra else ['--workers', '1'])
    code, err = assert_clean(capsys, argv)
    if code == 2 and not extra:
        assert err.startswith(f'{spec}:3:') or err.startswith('--'), err


# -- the cases of issue 12, one by one -----------------------------------------------------------
@pytest.mark.parametrize(
    'argv, message',
    [
        (['sim', 'paper-line', '--tp', 'inf'], '--tp inf: must be a finite number from 0.01 to 1000 ms'),
        (['sim', 'paper-line', '--tp', '1e308'], '--tp 1e+308: must be a finite number from 0.01 to 1000 ms'),
        (['sim', 'paper-line', '--ts', '1e-6'], '--ts 1e-06: must be a finite number from 0.001 to 1000 ms'),
        (
            ['sim', 'paper-line', '--ts', '0.002'],
            '--ts 0.002: 1.14e+06 servo ticks (2.2875 s of task / T_s) exceed MAX_TICKS = 1e+06',
        ),
        (['sim', 'paper-line', '--seed', '-1'], '--seed -1: must be a whole number from 0 to 2147483647'),
        (
            ['sim', 'paper-line', '--set', 'sensor_max_mm=1e308'],
            '--set sensor_max_mm=1e308: must be a finite number from 0 to 1 mm',
        ),
        (
            ['sim', 'paper-line', '--set', 'chord_mm=0'],
            '--set chord_mm=0: must be a finite number from 1e-06 to 1000 mm',
        ),
        (['sim', 'paper-line', '--set', 'T_c_s=nan'], '--set T_c_s=nan: must be a finite number'),
        (['sim', 'paper-line', '--set', 'errors=3'], '--set errors=3: is a group of fields'),
        (['sim', 'paper-line', '--set', 'servo=xyz'], '--set servo=xyz: must be one of ideal, pid'),
        (
            ['sim', 'paper-line', '--set', 'derivatives=foo'],
            '--set derivatives=foo: must be one of analytic, finite, positions_only, zero_accelerations',
        ),
        (
            ['sim', 'paper-line', '--set', 'fkp_iterations=1e9'],
            '--set fkp_iterations=1e9: must be a whole number from 0 to 30',
        ),
        (['sim', 'paper-line', '--set', 'cad_resolution_mm=1e308'], '--set cad_resolution_mm=1e308: must be a finite'),
        (
            ['sim', 'paper-line', '--set', 'accel_max_mm_s2=0'],
            '--set accel_max_mm_s2=0: must be a finite number greater than 0',
        ),
        (['sim', 'paper-line', '--set', 'kp_1_s=nan'], '--set kp_1_s=nan: must be a finite number from 0 to 1e+06 1/s'),
        (['sim', 'paper-line', '--set', 'sensor_max_mm=abc'], '--set sensor_max_mm=abc: must be a finite number'),
        (['sim', 'paper-line', '--set', 'T_p_s=-1'], '--set T_p_s=-1: must be a finite number from 1e-05 to 1 s'),
        (['sim', 'paper-line', '--set', 'task=null'], '--set task=null: must be a name or a file path, not null'),
        (
            ['sim', 'paper-line', '--servo', 'pid', '--set', 'tau_s=0.0005'],
            '--ts 1.0, --set tau_s=0.0005: velocity drive: must not exceed the axis time constant tau_s = 0.0005 s',
        ),
        (['sim', 'paper-line', '--order', '4'], 'hexa sim: argument --order: invalid choice: 4'),
        (['sim', 'paper-line', '--plot', '/etc/passwd'], '--plot /etc/passwd: exists and is not a directory'),
        (['fkp', '--lengths', '1e308', '1', '1', '1', '1', '1'], '--lengths 1e+308 1 1 1 1 1: six finite leg lengths'),
        (['ikp', '--pose', 'nan', '0', '1000', '0', '0', '0'], '--pose nan 0 1000 0 0 0: expected finite x y z'),
        (['ikp', '--pose', '0', '0', '1000', 'inf', '0', '0'], '--pose 0 0 1000 inf 0 0: expected finite'),
        (
            ['run', 'paper-line', '--bag', '/etc/passwd/sub'],
            '--bag /etc/passwd/sub: cannot be created: /etc/passwd is not a directory',
        ),
        (['paper', '--ts', '0'], '--ts 0.0: must be a finite number from 0.001 to 1000 ms'),
        (['paper', '--ts', '-1'], '--ts -1.0: must be a finite number'),
        (['paper', '--first-seed', '-1'], '--first-seed -1: seeds -1..-1: must be a whole number from 0'),
        (['paper', '--machine', '/nonexistent.yaml'], '/nonexistent.yaml: no such machine file'),
        (['paper', '--out', '/etc/passwd'], '--out /etc/passwd: exists and is not a directory'),
        (['montecarlo', 'paper-line', '--out', '/etc/passwd/x'], '--out /etc/passwd/x: cannot be created'),
        (['feasibility', 'paper-line', '--tps', 'nan'], '--tps nan: nan: must be a finite number from 0.01 to 1000 ms'),
        (['feasibility', 'paper-line', '--resolution', '0'], '--resolution 0: must be > 0'),
        (['budget', 'paper-line', '--seed', '-5'], '--seed -5: must be a whole number from 0'),
        (['paper', '--scheduler', 'garbage'], '--scheduler garbage: expected tcp://HOST:PORT'),
        (['paper', '--scheduler', 'tcp://127.0.0.1:1'], '--scheduler tcp://127.0.0.1:1: cannot connect within 2 s'),
    ],
)
def test_each_bad_input_of_issue_12_is_one_line_and_exit_2(capsys, no_work, argv, message):
    code, err = outcome(capsys, argv)
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(message), err


def test_a_program_of_rapids_only_is_refused_before_the_run_with_its_file(capsys, tmp_path):
    program = tmp_path / 'rapids.nc'
    program.write_text('G21 G90\nG0 X0 Y0 Z0\nG0 X10 Y0 Z0\n')
    code, err = outcome(capsys, ['sim', str(program)])
    assert code == 2 and err.strip() == (
        f'{program}: no cutting move to evaluate (every move is a rapid, G0): '
        'the surface finish is taken over cutting moves only'
    )


def test_sweep_seeds_are_checked_against_the_seed_limit_with_the_position():
    with pytest.raises(hexa_eval.studies.spec.SweepError) as err:
        hexa_eval.studies.spec.parse_spec('task: paper-line\nseeds: [1, 3000000000]\n', 'spec.yaml')
    assert str(err.value) == (
        'spec.yaml:2:12: seeds[1]: 3000000000: a seed must be a whole number from 0 to 2147483647'
    )


def test_sweep_out_and_scheduler_are_checked_before_any_run(capsys, no_work, tmp_path):
    spec = tmp_path / 'spec.yaml'
    spec.write_text('task: paper-line\nparameters:\n  order: [1, 3]\n')
    for argv, message in (
        (['--out', '/etc/passwd'], '--out /etc/passwd: exists and is not a directory'),
        (['--scheduler', 'garbage'], '--scheduler garbage: expected tcp://HOST:PORT'),
    ):
        code, err = outcome(capsys, ['sweep', str(spec), *argv])
        assert code == 2 and err.strip() == err.strip().splitlines()[0] and err.startswith(message), err


def test_output_paths_are_created_writable_directories(tmp_path):
    made = inputs.check_output_dir('--out', tmp_path / 'a' / 'b')
    assert made.is_dir()
    (tmp_path / 'file').write_text('x')
    with pytest.raises(InputError, match='exists and is not a directory'):
        inputs.check_output_dir('--out', tmp_path / 'file')
    with pytest.raises(InputError, match='cannot be created'):
        inputs.check_output_dir('--out', tmp_path / 'file' / 'sub')
    with pytest.raises(InputError, match='already exists'):
        inputs.check_new_dir('--bag', tmp_path / 'a')
    assert not (tmp_path / 'c' / 'bag').exists()
    inputs.check_new_dir('--bag', tmp_path / 'c' / 'bag')
    assert (tmp_path / 'c').is_dir() and not (tmp_path / 'c' / 'bag').exists()


def test_allocation_guard_names_the_size_before_allocating():
    c = SimConfig(T_p_s=0.01, T_s_s=1e-6)
    with pytest.raises(InputError) as err:
        inputs.check_allocation(c, 100.0)
    assert err.value.name == 'T_s_s' and '1e+08 servo ticks' in err.value.why
    inputs.check_allocation(SimConfig(), 100.0)  # 1e5 ticks: fine
    with pytest.raises(InputError, match='theoretical path points exceed MAX_PATH_POINTS'):
        inputs.check_allocation(SimConfig(chord_mm=1e-6), 1.0, arcs=[(1e4, 1e3)])
    with pytest.raises(InputError, match='theoretical path points') as err:  # the task's own chord counts
        inputs.check_allocation(SimConfig(), 1.0, arcs=[(1e4, 1e3)], chord_mm=1e-6)
    assert (err.value.name, err.value.value) == ('chord_mm', 1e-6)
    inputs.check_allocation(SimConfig(), 1.0, arcs=[(1e4, 1e3)], chord_mm=1e-3)  # 3.5e6 points: fine
    with pytest.raises(InputError, match='set-points'):
        inputs.check_allocation(SimConfig(T_p_s=1e-5, T_s_s=1e-5), 1e3)


def test_from_dict_and_replace_refuse_bad_values_with_the_field_named():
    with pytest.raises(InputError, match=r'T_p_s=inf: must be a finite number'):
        SimConfig.from_dict({'T_p_s': math.inf})
    with pytest.raises(InputError, match=r'errors=3: must be a mapping of ErrorModel fields'):
        SimConfig.from_dict({'errors': 3})
    with pytest.raises(InputError, match=r'gains.*unknown field\(s\) kq'):
        SimConfig.from_dict({'gains': {'kq': 1}})
    with pytest.raises(InputError, match=r'tau_s=nan'):
        SimConfig().replace(tau_s=math.nan)
    # both sides of a relation change together: no spurious failure on the way
    c = SimConfig(servo='pid').replace(T_s_s=0.004, tau_s=0.005)
    assert (c.T_s_s, c.axis.tau_s) == (0.004, 0.005)
    assert SimConfig.from_dict(SimConfig().to_dict()) == SimConfig()
    assert dataclasses.replace(SimConfig(), T_p_s=1).T_p_s == 1.0 and type(SimConfig(T_p_s=1).T_p_s) is float


# -- studies: a failed case is exit 1 with its reason ------------------------------------------------
def test_sweep_exits_1_and_names_each_failure(capsys, tmp_path):
    spec = tmp_path / 'spec.yaml'
    spec.write_text('task: paper-line\nparameters:\n  T_s_ms: [1, 20]\nerrors: off\n')
    code, err = outcome(capsys, ['sweep', str(spec), '--out', str(tmp_path / 'out'), '--workers', '1'])
    assert code == 1
    assert err.strip().splitlines() == [
        'hexa sweep: failed: 1 run(s): InputError: T_s_s=0.02: the servo cycle must not exceed T_p_s = 0.01 s'
    ]


def test_paper_exits_1_and_names_each_failed_case(capsys, monkeypatch):
    real = hexa_eval.studies.engine.simulate

    def fails_at_60(config, *a, **k):
        if config.feed_m_min == 60.0:
            raise ValueError('no 60 m/min today')
        return real(config, *a, **k)

    monkeypatch.setattr(hexa_eval.studies.engine, 'simulate', fails_at_60)
    code, err = outcome(capsys, ['paper', '--orders', '1', '--errors', 'off', '--workers', '1', '--json'])
    assert code == 1
    lines = err.strip().splitlines()
    assert len(lines) == 2 and all(line.startswith('hexa paper: failed: ') for line in lines)
    assert all(line.endswith('seed 0: ValueError: no 60 m/min today') for line in lines)  # line and arc


# -- msolve: one budget per run ------------------------------------------------------------------
def test_msolve_budget_is_shared_by_every_call_of_a_run():
    with fkp_exact.run_budget(1e-9) as budget:
        budget.charge(1.0)
        with pytest.raises(fkp_exact.FkpError, match="the run's budget of 1e-09 s of exact solves is spent"):
            fkp_exact.run_msolve('x1\n0\nx1\n')
    budget = fkp_exact.MsolveBudget(10.0)
    assert budget.timeout(30.0) == 10.0
    budget.charge(4.0)
    assert budget.timeout(30.0) == 6.0 and budget.timeout(2.0) == 2.0 and budget.calls == 1
    with pytest.raises(ValueError):
        fkp_exact.MsolveBudget(math.inf)


# -- node parameters --------------------------------------------------------------------------------
def test_node_cycle_and_gain_ranges_are_the_core_limits():
    """The nodes' ranged descriptors for the cycles and the PID gains equal the core's limits, so a
    parameters file and --set accept the same values (every row of every node: tests/ros/test_node_limits.py)."""
    from hexa_cam import cam_node
    from hexa_cnc import path_follower_node, servo_node
    from hexa_plant import plant_node

    shared = {'T_p_s': inputs.SIM_LIMITS['T_p_s'], 'T_s_s': inputs.SIM_LIMITS['T_s_s'], **inputs.GAIN_LIMITS}
    seen = 0
    for module in (cam_node, path_follower_node, servo_node, plant_node):
        for spec in module.PARAMS:
            field = spec.field or spec.name  # the core field of an SI parameter (tp_s: T_p_s)
            if field in shared:
                limit = shared[field]  # seconds and gains: their SI range is the core's
                assert (spec.low, spec.high) == (limit.low, limit.high), (module.__name__, spec.name)
                seen += 1
    # T_p in four nodes, T_s in three, the four gains in the servo and in the follower (which builds the
    # run's law to know whether it takes the set-points' accelerations)
    assert seen == 4 + 3 + 4 + 4


def test_a_port_that_accepts_but_never_answers_is_one_line_within_the_timeout():
    """Distributed's handshake alone waited as long as the peer kept the socket open."""
    import socket
    import time

    with socket.socket() as server:
        server.bind(('127.0.0.1', 0))
        server.listen(4)
        address = f'tcp://127.0.0.1:{server.getsockname()[1]}'
        assert inputs.check_scheduler(address) == address  # it does accept connections
        t0 = time.monotonic()
        with pytest.raises(hexa_eval.studies.spec.SweepError) as err:
            hexa_eval.studies.engine.Engine(scheduler=address, connect_timeout_s=1.0)
        waited = time.monotonic() - t0
    assert str(err.value) == f'--scheduler {address}: no Dask scheduler answered within 1 s'
    assert 1.0 <= waited < 5.0


def test_the_sweep_parameter_table_in_the_docs_is_the_limits():
    from pathlib import Path

    text = (Path(__file__).resolve().parents[2] / 'docs' / 'studies.md').read_text()
    for name, param in hexa_eval.studies.spec.PARAMS.items():
        assert f'| `{name}` | {param.rule} |' in text, name
