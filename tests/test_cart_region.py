"""The non-admissible region λ±(t) (cobotplan.cart.region): eq. (6), runs, verdicts, max_radius, winding.

Inputs are synthetic: ``region`` reads only ``positions`` and ``times`` of the motion,
so a namespace stands in for a SegmentMotion; Regions are also built directly.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from cobotplan.cart.region import ABOVE, BELOW, Region, max_radius, region
from cobotplan.cart.region import assess as _assess

WIDE_RAIL = (-100.0, 100.0)


def _fake_motion(xy, times=None):
    xy = np.asarray(xy, dtype=float)
    pos = np.column_stack([xy, np.full(len(xy), 1.3)])
    times = np.arange(len(xy), dtype=float) * 0.1 if times is None else np.asarray(times, float)
    return SimpleNamespace(positions=pos, times=times)


def _region_of(x_rel, y_rel, radius, times=None):
    """Region for flange coordinates already relative to the axis (axis at the origin)."""
    return region(_fake_motion(np.column_stack([x_rel, y_rel]), times), np.zeros(2), radius)


def _quadratic_roots(xp, yp, r):
    """Real roots of λ² - 2 x_P λ + x_P² + y_P² - r² (eq. 6), via numpy's companion matrix."""
    roots = np.roots([1.0, -2.0 * xp, xp**2 + yp**2 - r**2])
    if np.iscomplexobj(roots) and np.any(np.abs(roots.imag) > 0):
        return None
    roots = np.sort(roots.real)
    return roots[0], roots[1]


# -- λ± --------------------------------------------------------------------------------


def test_lambda_matches_eq6_roots():
    rng = np.random.default_rng(0)
    axis = np.array([0.13, -0.07])
    r = 0.2
    xy = np.column_stack([rng.uniform(-1, 1, 400), rng.uniform(-0.4, 0.4, 400)])
    reg = region(_fake_motion(xy), axis, r)
    assert np.allclose(reg.x_rel, xy[:, 0] - axis[0]) and np.allclose(reg.y_rel, xy[:, 1] - axis[1])
    for k, (x, y) in enumerate(xy - axis):
        roots = _quadratic_roots(x, y, r)
        if abs(y) > r:
            assert roots is None
            assert np.isnan(reg.lower[k]) and np.isnan(reg.upper[k])
        elif abs(y) < r - 1e-6:
            lo, hi = roots
            assert reg.lower[k] == pytest.approx(lo, abs=1e-9)
            assert reg.upper[k] == pytest.approx(hi, abs=1e-9)
            # and the roots are exactly where the clearance equals r
            for lam in (reg.lower[k], reg.upper[k]):
                assert math.hypot(x - lam, y) == pytest.approx(r, abs=1e-12)


def test_region_for_another_radius_is_that_radius_region():
    """A region re-derived for another radius (the corridor inflates the problem's) holds that
    radius's eq. (6) roots at the same flange samples."""
    rng = np.random.default_rng(3)
    xy = np.column_stack([rng.uniform(-1, 1, 200), rng.uniform(-0.4, 0.4, 200)])
    base = _region_of(xy[:, 0], xy[:, 1], 0.2)
    for r in (0.05, 0.25, 0.39):
        other = base.with_radius(r)
        assert other.radius == r and other.times is base.times
        for k, (x, y) in enumerate(xy):
            roots = _quadratic_roots(x, y, r)
            if abs(y) > r:
                assert np.isnan(other.lower[k]) and np.isnan(other.upper[k])
            elif abs(y) < r - 1e-6:
                assert (other.lower[k], other.upper[k]) == pytest.approx(roots, abs=1e-9)


def test_lambda_nan_exactly_outside_the_radius():
    r = 0.25
    y = np.array([-0.3, -0.2500001, -0.2499999, -0.1, 0.0, 0.1, 0.2499999, 0.2500001, 0.3, 1.0])
    reg = _region_of(np.linspace(-1, 1, len(y)), y, r)
    assert np.array_equal(np.isnan(reg.lower), np.abs(y) > r)
    assert np.array_equal(np.isnan(reg.upper), np.abs(y) > r)
    assert np.array_equal(reg.present, np.abs(y) < r)
    assert np.all(reg.lower[reg.present] <= reg.upper[reg.present])


def test_inside_and_clearance_agree_with_eq5():
    rng = np.random.default_rng(1)
    r = 0.2
    x, y = rng.uniform(-0.5, 0.5, 300), rng.uniform(-0.3, 0.3, 300)
    reg = _region_of(x, y, r)
    cart = rng.uniform(-0.5, 0.5, 300)
    d = np.hypot(x - cart, y)
    assert np.allclose(reg.clearance(cart), d, atol=1e-15)
    violates = d < r
    assert np.array_equal(reg.inside(cart), violates)


# -- runs ------------------------------------------------------------------------------


def _runs_by_loop(mask):
    out, start = [], None
    for i, m in enumerate(mask):
        if m and start is None:
            start = i
        if not m and start is not None:
            out.append((start, i - 1))
            start = None
    if start is not None:
        out.append((start, len(mask) - 1))
    return out


def _region_from_mask(mask):
    n = len(mask)
    lower = np.where(mask, -0.1, np.nan)
    upper = np.where(mask, 0.1, np.nan)
    return Region(0.2, np.arange(n) * 0.1, lower, upper, np.zeros(n), np.where(mask, 0.0, 1.0))


@pytest.mark.parametrize("mask", [
    [], [0], [1], [1, 1, 1], [0, 0, 0], [1, 0, 1], [0, 1, 0], [1, 1, 0, 0, 1, 1, 1, 0, 1],
])
def test_runs_handmade(mask):
    mask = np.array(mask, dtype=bool)
    assert _region_from_mask(mask).runs() == _runs_by_loop(mask)


def test_runs_random():
    rng = np.random.default_rng(2)
    for _ in range(200):
        mask = rng.random(rng.integers(1, 60)) < rng.uniform(0.1, 0.9)
        assert _region_from_mask(mask).runs() == _runs_by_loop(mask)


def assess(reg, cart_start, cart_end, rail):
    """The verdict's reason as text, or None when the segment passes."""
    found = _assess(reg, cart_start, cart_end, rail, 1)
    return None if found is None else found.reason.value


# -- assess ----------------------------------------------------------------------------


def _crossing_line(n=101, x=0.5, y0=-0.5, y1=0.5, r=0.2):
    """Flange at constant x, y sweeping across the axis line: one blob in the middle."""
    return _region_of(np.full(n, x), np.linspace(y0, y1, n), r)


def test_assess_feasible_case():
    reg = _crossing_line()
    assert assess(reg, 0.0, 1.0, WIDE_RAIL) is None


def test_assess_start_inside_and_end_inside():
    r = 0.2
    reg = _region_of(np.array([0.5, 0.5, 0.5]), np.array([0.1, 0.5, -0.1]), r)
    # start: flange 0.1 from the axis line, cart 0.05 along x from it -> 0.112 < r
    v = _assess(reg, 0.45, 0.0, WIDE_RAIL, 1)
    assert v.reason.value == "start-inside" and v.time == 0.0 and v.segment == 1
    v = _assess(reg, 0.0, 0.55, WIDE_RAIL, 1)
    assert v.reason.value == "end-inside" and v.time == pytest.approx(0.2)
    # both inside: the start is reported first
    assert assess(reg, 0.5, 0.5, WIDE_RAIL) == "start-inside"
    # exactly at the radius counts as inside (eq. 5 is strict)
    reg = _region_of(np.array([0.5, 0.5]), np.array([0.0, 1.0]), r)
    assert assess(reg, 0.5 - r, 0.0, WIDE_RAIL) == "start-inside"
    assert assess(reg, 0.5 - r - 1e-9, 0.0, WIDE_RAIL) is None


def test_assess_crossing():
    # the region exists for the whole segment (|y| < r everywhere)
    n = 50
    reg = _region_of(np.linspace(0.3, 0.7, n), np.linspace(-0.1, 0.1, n), 0.2)
    assert reg.present.all()
    v = assess(reg, 0.0, 1.0, WIDE_RAIL)  # below at the start, above at the end
    assert v == "crossing"
    v = assess(reg, 1.0, 0.0, WIDE_RAIL)  # and vice versa
    assert v == "crossing"
    assert assess(reg, 0.0, 0.1, WIDE_RAIL) is None  # same side: fine
    assert assess(reg, 1.0, 0.95, WIDE_RAIL) is None
    # a single sample where the region vanishes lets the cart change sides
    y = np.linspace(-0.1, 0.1, n)
    y[n // 2] = 0.5
    reg = _region_of(np.linspace(0.3, 0.7, n), y, 0.2)
    assert assess(reg, 0.0, 1.0, WIDE_RAIL) is None


def test_assess_rail():
    reg = _crossing_line(x=0.5, r=0.2)  # forbids up to (0.3, 0.7) at the middle
    assert assess(reg, 0.0, 1.0, (0.0, 1.0)) is None
    assert assess(reg, 0.0, 0.25, (0.0, 0.69)) is None  # above blocked, below fine
    assert assess(reg, 0.8, 0.9, (0.31, 1.0)) is None  # below blocked, above fine
    v = _assess(reg, 0.8, 0.9, (0.31, 0.69), 1)  # both blocked
    assert v.reason.value == "rail"
    k = int(np.argmin(np.abs(reg.y_rel)))
    assert reg.times[0] < v.time < reg.times[-1]
    lo_k, hi_k = reg.lower[int(round(v.time / 0.1))], reg.upper[int(round(v.time / 0.1))]
    assert lo_k <= 0.31 or hi_k >= 0.69  # the reported sample really blocks the rail
    assert reg.lower[k] < 0.31 and reg.upper[k] > 0.69


def test_assess_rail_on_the_side_the_taught_cart_imposes():
    """A blob touching the start, the taught cart below it: the cart cannot change sides
    while the region lasts, so the rail blocking *below* is fatal even if above is open."""
    n = 60
    x = np.linspace(0.75, -0.5, n)  # the flange moves toward -x while near the axis line
    y = np.linspace(-0.05, -0.35, n)
    reg = _region_of(x, y, 0.2)
    (blob,) = reg.blobs(0.3, 0.3)
    assert blob.first == 0 and blob.forced == BELOW and blob.last < n - 1
    lowest = float(np.min(reg.lower[: blob.last + 1]))
    assert lowest < 0.3  # λ⁻ sinks below the taught cart position later in the blob
    rail = (lowest + 0.01, 2.0)  # the cart fits the rail at both ends, above is open
    assert np.all(reg.upper[: blob.last + 1] < rail[1])
    v = assess(reg, 0.3, 0.3, rail)
    assert v == "rail"
    # with the rail reaching below λ⁻ everywhere, it is fine again
    assert assess(reg, 0.3, 0.3, (lowest - 0.01, 2.0)) is None


def test_assess_precedence():
    """start-inside before end-inside before crossing before rail."""
    n = 20
    reg = _region_of(np.full(n, 0.5), np.zeros(n), 0.2)
    assert assess(reg, 0.5, 0.5, (0.45, 0.55)) == "start-inside"
    assert assess(reg, 0.0, 0.5, (0.45, 0.55)) == "end-inside"
    assert assess(reg, 0.0, 1.0, (0.45, 0.55)) == "crossing"
    assert assess(reg, 0.0, 0.1, (0.25, 0.55)) is None  # λ⁻ = 0.3 > 0.25: below is open
    assert assess(reg, 0.0, 0.1, (0.31, 0.55)) == "rail"


# -- blobs: forced sides -------------------------------------------------------------------


def test_blob_forced_sides():
    n = 40
    y = np.concatenate([np.linspace(0.0, 0.5, 20), np.linspace(0.5, 0.0, 20)])
    reg = _region_of(np.full(n, 0.5), y, 0.2)  # blobs at both ends, none in the middle
    blobs = reg.blobs(0.0, 1.0)
    assert [(b.first, b.last) for b in blobs] == reg.runs()
    assert blobs[0].first == 0 and blobs[-1].last == n - 1
    assert blobs[0].forced == BELOW and blobs[-1].forced == ABOVE
    blobs = reg.blobs(1.0, 0.0)
    assert blobs[0].forced == ABOVE and blobs[-1].forced == BELOW
    # an interior blob is free
    reg = _crossing_line()
    (blob,) = reg.blobs(0.0, 1.0)
    assert blob.forced is None and 0 < blob.first <= blob.last < len(reg.times) - 1


# -- winding ---------------------------------------------------------------------------------


def test_azimuth_change_of_a_circle():
    """Flange on a circle of radius R around the axis, cart fixed: change = swept angle."""
    for turns, r in ((2.25, 0.5), (-1.5, 0.3), (0.1, 1.0)):
        theta = np.linspace(0.3, 0.3 + 2 * math.pi * turns, 2001)
        reg = _region_of(r * np.cos(theta), r * np.sin(theta), 0.2)
        assert reg.azimuth_change(np.zeros(len(theta))) == pytest.approx(2 * math.pi * turns, abs=1e-9)
        # moving cart, flange moving with it: same relative motion, same winding
        cart = np.linspace(-0.4, 0.9, len(theta))
        reg = _region_of(r * np.cos(theta) + cart, r * np.sin(theta), 0.2)
        assert reg.azimuth_change(cart) == pytest.approx(2 * math.pi * turns, abs=1e-9)


def test_azimuth_change_fixed_flange_moving_cart():
    """Flange fixed at (0, h): cart from -L to +L turns it by π - 2 atan(h / L)."""
    h, big_l = 0.1, 1.0
    cart = np.linspace(-big_l, big_l, 1001)
    reg = _region_of(np.zeros(1001), np.full(1001, h), 0.05)
    assert reg.azimuth_change(cart) == pytest.approx(math.pi - 2 * math.atan(h / big_l), abs=1e-12)
    assert reg.azimuth_change(cart[::-1]) == pytest.approx(-(math.pi - 2 * math.atan(h / big_l)), abs=1e-12)


@pytest.mark.parametrize("x", [0.5, -0.3])
def test_blob_winding_crossing_and_dip(x):
    # crossing upwards (y from -0.5 to 0.5): passing above (cart at +x of the flange) turns the
    # flange through azimuth π (change -π), below through 0 (change +π): winding -1
    (blob,) = _crossing_line(x=x, y0=-0.5, y1=0.5).blobs(-5.0, 5.0)
    assert blob.winding == -1
    (blob,) = _crossing_line(x=x, y0=0.5, y1=-0.5).blobs(-5.0, 5.0)
    assert blob.winding == +1
    # dips into the region and leaves on the same side of the axis line: no winding
    t = np.linspace(0.0, 1.0, 201)
    for sign in (1.0, -1.0):
        y = sign * (0.35 - 0.3 * np.sin(math.pi * t))  # from 0.35 down to 0.05 and back
        reg = _region_of(np.full_like(t, x) + 0.1 * t, y, 0.2)
        (blob,) = reg.blobs(-5.0, 5.0)
        assert blob.winding == 0


def test_blob_winding_equals_difference_of_side_paths():
    """Independent: two cart laws that coincide just outside the blob (cart under the flange,
    relative position (0, y) with |y| >= r) and pass it hugging λ⁺ resp. λ⁻: the difference
    of their unwrapped azimuth changes is a whole number of turns, the blob's winding."""
    t = np.linspace(0.0, 1.0, 301)
    cases = [
        (0.5 + 0.2 * t, -0.6 + 1.2 * t, [-1]),  # crossing up
        (0.5 - 0.1 * t, 0.4 - 0.8 * t, [1]),  # crossing down
        (0.2 * np.sin(3 * t), 0.5 * np.cos(2 * math.pi * t), [1, -1]),  # down across, later back up
        (0.3 + 0.0 * t, 0.3 - 0.25 * np.sin(math.pi * t) ** 2, [0]),  # dips to y = 0.05, stays > 0
    ]
    for x, y, expected in cases:
        reg = _region_of(x, y, 0.2)
        blobs = reg.blobs(-50.0, 50.0)
        assert [b.winding for b in blobs] == expected
        for blob in blobs:
            assert 0 < blob.first and blob.last < len(t) - 1
            sl = slice(blob.first - 1, blob.last + 2)
            xs, ys = reg.x_rel[sl], reg.y_rel[sl]
            changes = []
            for edge in (reg.upper[sl] + 1e-4, reg.lower[sl] - 1e-4):
                cart = xs.copy()
                cart[1:-1] = edge[1:-1]
                phi = np.unwrap(np.arctan2(ys, xs - cart))
                changes.append(phi[-1] - phi[0])
            turns = (changes[0] - changes[1]) / (2 * math.pi)
            assert turns == pytest.approx(round(turns), abs=1e-9)
            assert blob.winding == round(turns)


# -- max_radius --------------------------------------------------------------------------


def _paper_tests_pass(x_rel, y_rel, cart_start, cart_end, r):
    """The paper's three geometric tests, written out independently."""
    if math.hypot(x_rel[0] - cart_start, y_rel[0]) <= r:
        return False
    if math.hypot(x_rel[-1] - cart_end, y_rel[-1]) <= r:
        return False
    if np.all(np.abs(y_rel) < r):  # region present at every sample
        half0 = math.sqrt(r * r - y_rel[0] ** 2)
        half1 = math.sqrt(r * r - y_rel[-1] ** 2)
        above0 = cart_start >= x_rel[0] + half0
        above1 = cart_end >= x_rel[-1] + half1
        if above0 != above1:
            return False
    return True


def test_max_radius_is_the_supremum_of_passing_radii():
    rng = np.random.default_rng(5)
    for _trial in range(60):
        n = int(rng.integers(2, 40))
        x = np.cumsum(rng.normal(scale=0.05, size=n)) + rng.uniform(-0.5, 0.5)
        y = np.cumsum(rng.normal(scale=0.05, size=n)) + rng.uniform(-0.3, 0.3)
        cs, ce = float(rng.uniform(-1, 1)), float(rng.uniform(-1, 1))
        r_max = max_radius(_region_of(x, y, 1.0), cs, ce)
        # the formula in the docstring's terms: min(d0, d1), and max|y| when the sides differ
        d0, d1 = math.hypot(x[0] - cs, y[0]), math.hypot(x[-1] - ce, y[-1])
        want = min(d0, d1)
        if (x[0] - cs) * (x[-1] - ce) < 0:
            want = min(want, float(np.max(np.abs(y))))
        assert r_max == pytest.approx(want, abs=1e-15)
        # supremum: passes just below, fails just above
        if r_max > 1e-6:
            assert _paper_tests_pass(x, y, cs, ce, r_max * (1 - 1e-9))
            assert assess(_region_of(x, y, r_max * (1 - 1e-9)), cs, ce, WIDE_RAIL) is None
        assert not _paper_tests_pass(x, y, cs, ce, r_max * (1 + 1e-9) + 1e-12)
        assert assess(_region_of(x, y, r_max * (1 + 1e-9) + 1e-12), cs, ce, WIDE_RAIL) is not None


def test_max_radius_paper_case_like_line():
    """Cart starts below and ends above a flange crossing the axis line: max|y| limits r."""
    n = 100
    x = np.full(n, 0.5)
    y = np.linspace(-0.15, 0.1, n)
    reg = _region_of(x, y, 1.0)
    assert max_radius(reg, 0.0, 1.0) == pytest.approx(0.15)
    assert max_radius(reg, 0.0, 0.1) == pytest.approx(min(math.hypot(0.5, 0.15), math.hypot(0.4, 0.1)))
