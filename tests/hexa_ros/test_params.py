import math

import pytest
import rclpy
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from rclpy.parameter import Parameter

from hexa_common.limits import AXIS_LIMITS, SIM_LIMITS, Limit
from hexa_ros.exceptions import ParameterError
from hexa_ros.params import (
    READ_ONLY,
    SI_DIGITS,
    SI_PARAMETERS,
    ParamSpec,
    declare_all,
    field_name,
    from_si,
    parameter_name,
    ros_parameters,
    to_si,
)

SPECS = [
    ParamSpec('ts_s', 0.001, 'servo period [s]', low=1e-5, high=0.1, read_only=False),
    ParamSpec('axis', 1, 'axis index', low=1, high=6),
    ParamSpec('mode', 'lockstep', 'timing mode', choices=('lockstep', 'realtime'), read_only=False),
]


def test_descriptors_ranges_and_on_set_validation(ros_context):
    node = rclpy.create_node('params_probe', context=ros_context)
    try:
        values = declare_all(node, SPECS)
        assert values == {'ts_s': 0.001, 'axis': 1, 'mode': 'lockstep'}
        d = node.describe_parameter('ts_s')
        assert d.floating_point_range[0].from_value == 1e-5 and d.floating_point_range[0].to_value == 0.1
        assert node.describe_parameter('axis').integer_range[0].to_value == 6
        assert node.describe_parameter('axis').read_only
        ok = node.set_parameters([Parameter('ts_s', value=0.002)])[0]
        assert ok.successful and node.get_parameter('ts_s').value == 0.002
        bad = node.set_parameters([Parameter('ts_s', value=0.5)])[0]
        assert not bad.successful and node.get_parameter('ts_s').value == 0.002
        assert bad.reason == 'params_probe: ts_s=0.5: must be from 1e-05 to 0.1'
        bad_choice = node.set_parameters([Parameter('mode', value='offline')])[0]
        assert not bad_choice.successful
        assert bad_choice.reason == "params_probe: mode='offline': must be one of lockstep, realtime"
        fixed = node.set_parameters([Parameter('axis', value=2)])[0]  # in range, but read-only
        assert not fixed.successful and node.get_parameter('axis').value == 1
        assert fixed.reason == 'params_probe: axis=2: ' + READ_ONLY.replace('NAME', 'axis')
    finally:
        node.destroy_node()


def test_out_of_range_start_value_is_one_line_error(ros_context):
    node = rclpy.create_node(
        'params_probe2', context=ros_context, parameter_overrides=[Parameter('mode', value='offline')]
    )
    try:
        with pytest.raises(ParameterError, match=r"^params_probe2: mode='offline': must be one of lockstep, realtime$"):
            declare_all(node, SPECS)
    finally:
        node.destroy_node()


# -- parameters made from a core limit row (ParamSpec.of) -------------------------------------

NUMBERS = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(-(10**12), 10**12),
    st.sampled_from([0.0, -0.0, 1e-6, 1.0, 1.0000001, 30, 31, -1.0, 2**31 - 1, 2**31]),
)


def test_of_takes_range_choices_and_type_from_the_row():
    tau = ParamSpec.of('axis.tau_s', AXIS_LIMITS['tau_s'], 0.002)
    d = tau.descriptor()
    assert (d.floating_point_range[0].from_value, d.floating_point_range[0].to_value) == (0.0, 1.0)
    assert tau.limit is AXIS_LIMITS['tau_s'] and tau.description == 'axis time constant [s]'
    seed = ParamSpec.of('seed', SIM_LIMITS['seed'], 0)
    assert seed.descriptor().integer_range[0].to_value == 2**31 - 1
    order = ParamSpec.of('order', SIM_LIMITS['order'], 3.0)  # coerced to the row's int
    assert order.default == 3 and type(order.default) is int and order.choices == (1, 2, 21, 3, 5)
    feed = ParamSpec.of('feed_m_min', SIM_LIMITS['feed_m_min'], None, unset=0.0)
    assert feed.name == 'feed_m_s' and feed.key == 'feed_m_min'
    # SI (m/s): 1e-3 m/min = 1/60000 m/s, 1000 m/min = 16.67 m/s; widened to take in unset
    assert feed.default == 0.0 and (feed.low, feed.high) == (0.0, 1000.0 / 60)


def test_of_refuses_an_unset_value_that_is_a_setting_or_is_missing():
    with pytest.raises(ValueError, match='is a valid setting'):
        ParamSpec.of('feed_m_min', SIM_LIMITS['feed_m_min'], None, unset=1.0)
    with pytest.raises(ValueError, match='nullable'):
        ParamSpec.of('feed_m_min', SIM_LIMITS['feed_m_min'], None)
    with pytest.raises(ValueError, match='nullable'):
        ParamSpec.of('T_p_s', SIM_LIMITS['T_p_s'], 0.01, unset=-1.0)


@settings(max_examples=300, deadline=None)
@given(NUMBERS)
def test_a_row_parameter_accepts_exactly_what_its_row_accepts(value):
    """ParamSpec.problem is the row's check (plus the unset value): no second rule anywhere."""
    for spec in (
        ParamSpec.of('axis.tau_s', AXIS_LIMITS['tau_s'], 0.002),
        ParamSpec.of('seed', SIM_LIMITS['seed'], 0),
        ParamSpec.of('chord_mm', SIM_LIMITS['chord_mm'], None, unset=-1.0),
    ):
        row_ok = spec.limit.problem(spec.core(value)) is None
        assert (spec.problem(value) is None) == (row_ok or value == spec.unset), (spec.name, value)


def test_row_refusals_name_the_parameter_the_value_and_the_rule():
    tau = ParamSpec.of('axis.tau_s', AXIS_LIMITS['tau_s'], 0.002)
    assert tau.problem(0.0) == 'axis.tau_s=0.0: must be a finite number greater than 0 and at most 1 s'
    assert tau.problem(math.nan) == 'axis.tau_s=nan: must be a finite number greater than 0 and at most 1 s'
    chord = ParamSpec.of('chord_mm', SIM_LIMITS['chord_mm'], None, unset=-1.0)
    assert chord.problem(-0.5) == 'chord_m=-0.5: must be a finite number from 1e-09 to 1 m, or -1.0 (not set)'
    assert chord.problem(-1.0) is None and chord.problem(1e-4) is None and chord.problem(2.0) is not None


ROW_SPECS = [
    ParamSpec.of('fkp_iterations', Limit(int, 0, 30, '', 'Newton steps'), 1),
    ParamSpec.of('tau_s', AXIS_LIMITS['tau_s'], 0.002),
]


@pytest.mark.parametrize(
    'override, line',
    [
        (
            Parameter('fkp_iterations', value=1_000_000_000),
            'params_probe3: fkp_iterations=1000000000: must be a whole number from 0 to 30',
        ),
        (
            Parameter('tau_s', value=2.5),
            'params_probe3: tau_s=2.5: must be a finite number greater than 0 and at most 1 s',
        ),
        (
            Parameter('tau_s', value=0.0),
            'params_probe3: tau_s=0.0: must be a finite number greater than 0 and at most 1 s',
        ),
        (Parameter('tau_s', value=1), 'params_probe3: tau_s=1: must be a double (write 1.0, not 1)'),
        (Parameter('tau_s', value='fast'), "params_probe3: tau_s='fast': must be a double"),
        (Parameter('fkp_iterations', value=2.0), 'params_probe3: fkp_iterations=2.0: must be an integer'),
    ],
)
def test_a_start_value_the_descriptor_refuses_is_one_line(ros_context, override, line):
    """Rclpy refuses an out-of-range or mistyped start value while declaring (its own exception,
    not a ValueError): declare_all makes it the one ParameterError line node_main prints."""
    node = rclpy.create_node('params_probe3', context=ros_context, parameter_overrides=[override])
    try:
        with pytest.raises(ParameterError) as err:
            declare_all(node, ROW_SPECS)
        assert str(err.value) == line
    finally:
        node.destroy_node()


# -- SI names and values at the ROS boundary ----------------------------------------------------


def test_the_table_names_are_lower_case_and_si():
    for field, si in SI_PARAMETERS.items():
        assert si.name == si.name.lower() and field_name(si.name) == field, field
        assert not si.name.endswith(('_mm', '_um', '_mm_s', '_mm_s2', '_m_min')), si.name
    assert parameter_name('errors.sensor_max_mm') == 'errors.sensor_max_m'
    assert parameter_name('axis.stiffness_N_per_um') == 'axis.stiffness_n_per_m'
    assert parameter_name('kp_1_s') == 'kp_1_s' and parameter_name('T_p_s') == 'tp_s'
    assert to_si('chord_mm', 0.5) == 0.0005 and to_si('tolerance_um', 10.0) == 1e-05
    assert to_si('feed_m_min', 3.0) == 0.05 and to_si('axis.stiffness_N_per_um', 200.0) == 2e8
    assert to_si('kp_1_s', 300.0) == 300.0 and to_si('seed', 7) == 7 and to_si('task', 'x') == 'x'


SCALED = sorted(f for f, si in SI_PARAMETERS.items() if si.factor != 1)


def _decimal(digits: int, exponent: int, sign: int) -> float:
    return float(f'{"-" if sign else ""}{digits}e{exponent}')


@settings(max_examples=2000, deadline=None)
@given(st.sampled_from(SCALED), st.integers(1, 10**SI_DIGITS - 1), st.integers(-250, 250), st.booleans())
def test_core_to_si_and_back_is_exact_for_15_significant_digits(field, digits, exponent, sign):
    """The launcher's to_si and the node's from_si: the node computes on the launcher's core value
    bit for bit, for every value of up to 15 significant digits (DBL_DIG), also through the YAML
    file (repr of the SI value)."""
    x = _decimal(digits, exponent, sign)
    y = to_si(field, x)
    assert from_si(field, y) == x, (field, x, y)
    assert from_si(field, float(repr(y))) == x
    assert y == pytest.approx(x * float(SI_PARAMETERS[field].factor), rel=1e-15)


@settings(max_examples=300, deadline=None)
@given(st.sampled_from(SCALED), st.floats(allow_nan=False, allow_infinity=False, min_value=1e-200, max_value=1e200))
def test_any_double_comes_back_to_its_15th_digit(field, x):
    """A value with more digits than DBL_DIG (a computed one: 0.1 + 0.2) is not promised the same bits,
    but it moves by half a unit of its 15th significant digit at most (5e-15 relative)."""
    assert from_si(field, to_si(field, x)) == pytest.approx(x, rel=5e-15, abs=0)


def test_ros_parameters_converts_through_each_spec_and_keeps_unset():
    specs = [
        ParamSpec.of('chord_mm', SIM_LIMITS['chord_mm'], None, unset=-1.0),
        ParamSpec.of('T_p_s', SIM_LIMITS['T_p_s'], 0.01),
    ]
    out = ros_parameters({'chord_mm': -1.0, 'T_p_s': 0.02, 'use_sim_time': True, 'accel_max_mm_s2': 5000.0}, specs)
    assert out == {'chord_m': -1.0, 'tp_s': 0.02, 'use_sim_time': True, 'accel_max_m_s2': 5.0}
    assert ros_parameters({'chord_mm': 0.25}, specs) == {'chord_m': 0.00025}


def test_declare_all_returns_core_fields_in_core_units(ros_context):
    specs = [
        ParamSpec.of('chord_mm', SIM_LIMITS['chord_mm'], None, unset=-1.0),
        ParamSpec.of('feed_m_min', SIM_LIMITS['feed_m_min'], None, unset=0.0),
        ParamSpec.of('T_p_s', SIM_LIMITS['T_p_s'], 0.01),
    ]
    node = rclpy.create_node(
        'params_probe4',
        context=ros_context,
        parameter_overrides=[Parameter('chord_m', value=to_si('chord_mm', 0.003)), Parameter('feed_m_s', value=0.05)],
    )
    try:
        values = declare_all(node, specs)
        assert values == {'chord_mm': 0.003, 'feed_m_min': 3.0, 'T_p_s': 0.01}
        assert node.get_parameter('chord_m').value == 3e-06
        d = node.describe_parameter('chord_m').floating_point_range[0]
        assert (d.from_value, d.to_value) == (-1.0, 1.0)  # SI range, widened to the unset -1
    finally:
        node.destroy_node()


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.floats(allow_nan=True, allow_infinity=True))
def test_a_set_is_refused_with_the_start_up_reason_and_read_only(ros_context, value):
    """Every SetParameters of a run parameter is refused; the reason is the start-up line (node,
    parameter, value, SI range) when the value is out of range, and says read-only either way."""
    spec = ParamSpec.of('axis.v_max_mm_s', AXIS_LIMITS['v_max_mm_s'], 500.0)  # (0, 1e6] mm/s: (0, 1000] m/s
    node = rclpy.create_node('params_probe5', context=ros_context)
    try:
        declare_all(node, [spec])
        result = node.set_parameters([Parameter('axis.v_max_m_s', value=value)])[0]
        assert not result.successful and node.get_parameter('axis.v_max_m_s').value == 0.5
        tail = ': ' + READ_ONLY.replace('NAME', 'axis.v_max_m_s')
        why = spec.problem(value)
        expected = f'params_probe5: {why}{tail}' if why else f'params_probe5: axis.v_max_m_s={value!r}{tail}'
        assert result.reason == expected
        assert (why is None) == (0.0 < value <= 1000.0)
        if why is not None:
            assert why == f'axis.v_max_m_s={value!r}: must be a finite number greater than 0 and at most 1000 m/s'
    finally:
        node.destroy_node()
