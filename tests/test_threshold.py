"""cobotplan.threshold: the bisection's boundary and the numbers hints quote, on the passing side."""

import math

from hypothesis import given
from hypothesis import strategies as st

from cobotplan.threshold import boundary, quote

values = st.floats(min_value=1e-6, max_value=1e6, allow_nan=False)


@given(values, st.integers(1, 6))
def test_a_quoted_bound_lies_on_the_passing_side_within_one_unit_of_its_last_digit(value, digits):
    up, down = float(quote(value, digits, up=True)), float(quote(value, digits, up=False))
    assert down <= value <= up
    assert up - down <= 10.0**-digits + 1e-12 * value


@given(values, st.integers(1, 6))
def test_significant_digits_round_toward_the_passing_side_too(value, digits):
    up, down = float(quote(value, digits, up=True, significant=True)), float(quote(value, digits, up=False,
                                                                                     significant=True))
    assert down <= value <= up
    unit = 10.0 ** (math.floor(math.log10(value)) - digits + 1)
    assert up - down <= unit + 1e-12 * value
    assert len(f"{up:.{digits}g}".replace(".", "").lstrip("0").split("e")[0]) <= digits


@given(st.floats(0.0, 1.0))
def test_the_boundary_passes_and_is_within_the_bracket_over_two_to_the_steps(edge):
    found = boundary(lambda x: x <= edge, 0.0, 1.0, 20)
    assert found <= edge and edge - found <= 2.0**-20
