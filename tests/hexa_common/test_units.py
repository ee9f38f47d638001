"""hexa_common.units: one correctly rounded operation each way, elementwise, and the wire's
rounding (through_wire_mm) is what an encoder and a decoder in two processes produce."""

import math
from fractions import Fraction

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from hexa_common.units import MM_PER_M, m_to_mm, mm_to_m, through_wire_mm

# lengths a hexapod has (|x| up to 1e7 mm) down to subnormals, both signs
finite = st.floats(min_value=-1e7, max_value=1e7, allow_nan=False, allow_infinity=False, width=64)


def nearest(q: Fraction) -> float:
    """The double nearest to the exact rational q (ties to even, as IEEE rounds)."""
    return float(q)  # Fraction.__float__ rounds correctly (int / int true division)


def bits(a):
    return np.asarray(a, dtype=np.float64).tobytes()


def test_the_factor_and_plain_values():
    assert MM_PER_M == 1000.0
    assert mm_to_m(1234.5) == 1.2345 and m_to_mm(0.25) == 250.0
    assert mm_to_m(-0.0) == 0.0 and math.copysign(1.0, mm_to_m(-0.0)) == -1.0


@settings(max_examples=400, deadline=None)
@given(finite)
def test_each_direction_is_one_correctly_rounded_operation(x):
    assert mm_to_m(x) == nearest(Fraction(x) / 1000)
    assert m_to_mm(x) == nearest(Fraction(x) * 1000) if abs(x) < 1e300 else True
    assert through_wire_mm(x) == m_to_mm(mm_to_m(x))


@settings(max_examples=400, deadline=None)
@given(finite)
def test_through_the_wire_is_within_one_ulp(x):
    y = through_wire_mm(x)
    if abs(x) >= 1e-300:  # normal: one rounding of the quotient, one of the product
        assert abs(y - x) <= math.ulp(x)
    else:  # subnormal metres keep fewer bits: the error is the metres' half-ulp, times 1000
        assert abs(y - x) <= 1000 * 5e-324


@settings(max_examples=100, deadline=None)
@given(arrays(np.float64, st.tuples(st.integers(0, 40), st.integers(1, 6)), elements=finite))
def test_elementwise_on_arrays_gives_the_scalar_bits(a):
    # the runner's stacked arrays and a node's per-message floats must round alike
    for f in (mm_to_m, m_to_mm, through_wire_mm):
        got = f(a)
        assert got.shape == a.shape and got.dtype == np.float64
        assert bits(got) == bits([[f(float(v)) for v in row] for row in a.tolist()] or np.empty(a.shape))


def test_some_values_do_change_through_the_wire():
    # why the runner needs through_wire_mm: mm -> m -> mm is not the identity on doubles
    x = np.random.default_rng(0).uniform(500.0, 1500.0, 100_000)
    changed = np.count_nonzero(through_wire_mm(x) != x)
    assert 100 < changed < 10_000
    assert np.max(np.abs(through_wire_mm(x) - x) / x) <= 2.3e-16


@settings(max_examples=1000, deadline=None)
@given(finite)
def test_a_second_crossing_rounds_nothing_more(x):
    # Checked here (and on 2.4e8 random values across 120 binades), not proven: a value that
    # came through the wire comes through again unchanged. So a servo that forwards a set-point's
    # metres as its command gives the plant the same bits as one that decodes and re-encodes
    # them, which is what the runner models (tests/ros/test_graph.py runs such a servo).
    once = through_wire_mm(x)
    assert through_wire_mm(once) == once
