"""The cart laws' cubic Hermite splines (cobotplan.cart.spline): the planar rows are the one-axis rows of each
axis on the interleaved unknowns, the objective's band is the integral it stands for, and a piece lies within its
Bézier control points."""

from __future__ import annotations

import numpy as np
import pytest

from cobotplan.cart.spline import (
    HermiteSpline,
    PlanarSpline,
    acceleration_rows,
    control_point_rows,
    interleave,
    interleave_band,
    objective_band,
    planar_value_rows,
    speed_rows,
)


def test_planar_rows_evaluate_the_planar_spline():
    """Rows on the interleaved unknowns are the one-axis rows of each axis, and a·x(t) + b·y(t) rows are
    the spline's values; the objective's band is the sum of ∫ẋ² + τ²ẍ² of both axes (dense quadrature)."""
    rng = np.random.default_rng(7)
    knots = np.cumsum(np.r_[0.0, rng.uniform(0.1, 0.4, 12)])
    n = 4 * len(knots)
    z = rng.normal(size=n)
    spline = PlanarSpline.from_unknowns(knots, z)
    t = rng.uniform(knots[0], knots[-1], 50)
    a, b = rng.normal(size=50), rng.normal(size=50)
    rows = planar_value_rows(knots, t, a, b, np.zeros(50), np.zeros(50))
    assert rows.width == 8
    c = spline.at(t)[0]
    assert np.allclose(rows.apply(z), a * c[:, 0] + b * c[:, 1], atol=1e-12)
    for axis in (0, 1):
        own = np.empty(2 * len(knots))
        own[0::2], own[1::2] = z[2 * axis::4], z[2 * axis + 1::4]
        for family in (*speed_rows(knots, 0.3), *acceleration_rows(knots, 0.7), *control_point_rows(knots, 0, 1)):
            mapped = interleave(family, axis, n)
            assert mapped.width <= 6
            assert np.allclose(mapped.apply(z), family.apply(own), atol=1e-12)
    tau = 0.5
    band = interleave_band(objective_band(knots, tau))
    dense = np.zeros((n, n))
    kd = len(band) - 1
    for d in range(kd + 1):
        for j in range(d, n):
            dense[j - d, j] = dense[j, j - d] = band[kd - d, j]
    integral = 0.0  # midpoint rule per piece (c̈ jumps at the knots)
    for t0, t1 in zip(knots[:-1], knots[1:]):
        tt = t0 + (t1 - t0) * (np.arange(4000) + 0.5) / 4000
        v, acc = spline.at(tt)[1], spline.acceleration(tt)
        integral += (t1 - t0) * float(np.mean(np.sum(v**2, axis=1) + tau**2 * np.sum(acc**2, axis=1)))
    assert 0.5 * z @ dense @ z == pytest.approx(integral, rel=1e-6)


def test_control_points_bound_the_whole_piece():
    """A cubic piece lies within the range of its four Bézier control points (the box rows' claim)."""
    rng = np.random.default_rng(3)
    knots = np.cumsum(np.r_[0.0, rng.uniform(0.1, 0.5, 30)])
    law = HermiteSpline(knots, rng.normal(size=len(knots)), 3 * rng.normal(size=len(knots)))
    values, out_, in_ = control_point_rows(knots, -np.inf, np.inf)
    own = np.empty(2 * len(knots))
    own[0::2], own[1::2] = law.values, law.slopes
    points = np.column_stack([values.apply(own)[:-1], out_.apply(own), in_.apply(own), values.apply(own)[1:]])
    for i in range(len(knots) - 1):
        x = law.at(np.linspace(knots[i], knots[i + 1], 201))[0]
        assert points[i].min() - 1e-12 <= x.min() and x.max() <= points[i].max() + 1e-12


def test_values_are_the_hermite_form_and_exact_at_the_knots():
    """value(t) and at(t) are the cubic Hermite form x = H00 p_i + h H10 m_i + H01 p_(i+1) + h H11 m_(i+1)
    (written out here), the knots' own values and slopes at the knots, the end pieces continued outside."""
    rng = np.random.default_rng(11)
    knots = np.cumsum(np.r_[0.0, rng.uniform(0.05, 0.5, 15)])
    values, slopes = rng.normal(size=16), rng.normal(size=16)
    spline = HermiteSpline(knots, values, slopes)
    t = np.concatenate([rng.uniform(knots[0], knots[-1], 200), knots])
    i = np.clip(np.searchsorted(knots, t, side="right") - 1, 0, len(knots) - 2)
    h = knots[i + 1] - knots[i]
    u = (t - knots[i]) / h
    want = ((2 * u**3 - 3 * u**2 + 1) * values[i] + h * (u**3 - 2 * u**2 + u) * slopes[i]
            + (-2 * u**3 + 3 * u**2) * values[i + 1] + h * (u**3 - u**2) * slopes[i + 1])
    rate = ((6 * u**2 - 6 * u) * values[i] + h * (3 * u**2 - 4 * u + 1) * slopes[i]
            + (-6 * u**2 + 6 * u) * values[i + 1] + h * (3 * u**2 - 2 * u) * slopes[i + 1]) / h
    x, v = spline.at(t)
    assert np.allclose(x, want, atol=1e-12) and np.allclose(v, rate, atol=1e-10)
    assert np.array_equal(spline.value(t), x)
    assert np.array_equal(x[-len(knots):], values) and np.array_equal(v[-len(knots):], slopes)
    outside = np.array([knots[0] - 0.1, knots[-1] + 0.1])  # clamped to the end pieces' ends
    assert np.allclose(spline.value(outside), values[[0, -1]], atol=1e-12)


@pytest.mark.parametrize("seed", range(5))
def test_the_peak_speed_is_the_largest_speed_on_a_dense_grid(seed):
    """peak_speed against a brute-force grid of 20001 times: at least every sampled |ẋ| and no more than
    one grid step's change above their largest, and |ẋ| at the time it names is the peak."""
    rng = np.random.default_rng(seed)
    knots = np.cumsum(rng.uniform(0.05, 0.3, 12))
    spline = HermiteSpline(knots, rng.normal(size=12), rng.normal(scale=3.0, size=12))
    peak, when = spline.peak_speed()
    t = np.linspace(knots[0], knots[-1], 20001)
    speed = np.abs(spline.at(t)[1])
    assert peak >= speed.max() - 1e-12
    assert abs(spline.at(np.array([when]))[1][0]) == pytest.approx(peak, abs=1e-12)
    assert peak - speed.max() <= 1e-7 * max(1.0, peak) + np.abs(np.diff(speed)).max()


def test_the_peak_speed_of_a_quadratic_is_at_its_end():
    """x = t² on knots where every piece's cubic term is zero (c3 = 0: no vertex of ẋ): |ẋ| = 2t
    is largest at the last knot."""
    knots = np.array([0.0, 0.3, 0.5, 1.0])
    peak, when = HermiteSpline(knots, knots**2, 2.0 * knots).peak_speed()
    assert peak == pytest.approx(2.0, abs=1e-12) and when == pytest.approx(1.0, abs=1e-12)
