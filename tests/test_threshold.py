"""cobotplan.threshold: the bisection's and false position's boundaries and the numbers hints quote, on the
passing side."""

import math

from hypothesis import given
from hypothesis import strategies as st

from cobotplan.threshold import boundary, crossing, quote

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


def _counted(excess):
    calls = []

    def counted(x):
        calls.append(x)
        return excess(x)
    return counted, calls


@given(st.floats(1.05, 1.95), st.floats(0.2, 5.0), st.sampled_from([1e-3, 1e-6]))
def test_false_position_finds_a_passing_value_within_its_tolerance_of_a_smooth_edge(edge, curve, tolerance):
    """excess(x) = (edge / x)^curve - 1, as a joint's speed over its limit goes with the duration x:
    the result passes, is within tolerance of the edge, and takes fewer trials than bisection to the
    same width."""
    excess, calls = _counted(lambda x: (edge / x) ** curve - 1.0)
    found = crossing(excess, 2.0, 1.0, excess(2.0), excess(1.0), tolerance, 60)
    calls = calls[2:]
    assert found is not None and excess(found) <= 0 and found >= edge
    assert found - edge <= tolerance * found * 1.0000001
    assert len(calls) < math.ceil(math.log2(1.0 / (tolerance * edge)))


@given(st.floats(0.01, 0.99))
def test_false_position_on_a_step_keeps_its_bracket_and_shrinks_it(edge):
    """A test that only jumps (passes at 0.9984, fails at 1.0005 of the limit): the result still
    passes and is within the tolerance; each trial cuts at least a tenth of the bracket."""
    excess, calls = _counted(lambda x: -0.0016 if x >= edge else 0.0005)
    found = crossing(excess, 1.0, 0.0, -0.0016, 0.0005, 1e-3, 200)
    assert found is not None and found >= edge and found - edge <= 1e-3 * found
    assert len(calls) <= math.ceil(math.log(1e-3 * edge) / math.log(0.9)) + 1


def test_false_position_stops_when_a_trial_cannot_tell():
    """Near the edge (1.7) the test cannot tell: the first trial there ends the search with None."""
    excess, calls = _counted(lambda x: None if 1.6 < x < 1.8 else 1.7 - x)
    assert crossing(excess, 2.0, 1.0, -0.3, 0.7, 1e-9, 50) is None
    assert len(calls) == 1 and 1.6 < calls[0] < 1.8
