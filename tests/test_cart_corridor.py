"""The corridor law's speed feasibility (cobotplan.cart.corridor): ``speed_reachable`` against sequential
propagation and scipy's LP, ``speed_needed`` against the exact minimum step through the intervals."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import linprog

from cobotplan.cart.corridor import speed_needed, speed_reachable


def _d1_matrix(n1):
    return np.diff(np.eye(n1), axis=0)


def _propagate(lo, hi, xs, xe, step):
    """Sequential forward propagation of the reachable interval (brute force)."""
    lo, hi = lo.copy(), hi.copy()
    lo[0] = hi[0] = xs
    lo[-1] = hi[-1] = xe
    a, b = xs, xs
    for i in range(1, len(lo)):
        a, b = max(lo[i], a - step), min(hi[i], b + step)
        if a > b + 1e-12:
            return False, i
    return True, -1


def _exact_min_step(lo, hi, xs, xe):
    """Smallest Lipschitz step of a law through the intervals: max (lo_i - hi_j) / |i - j|."""
    lo, hi = lo.copy(), hi.copy()
    lo[0] = hi[0] = xs
    lo[-1] = hi[-1] = xe
    if np.any(lo > hi):
        return math.inf
    i, j = np.meshgrid(np.arange(len(lo)), np.arange(len(lo)), indexing="ij")
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(i != j, (lo[:, None] - hi[None, :]) / np.abs(i - j), -np.inf)
    return max(0.0, float(ratio.max()))


def _random_corridor(rng, n):
    centre = np.cumsum(rng.normal(scale=0.05, size=n))
    width = rng.uniform(0.0, 0.3, n)
    lo, hi = centre - width, centre + width
    if n < 3:
        return lo, hi, float(centre[0]), float(centre[-1])
    # a blob: a stretch where the corridor jumps up
    a = int(rng.integers(1, n - 1))
    b = min(n - 1, a + int(rng.integers(1, max(2, n // 3))))
    jump = rng.uniform(-1.0, 1.0)
    lo[a:b] += jump
    hi[a:b] += jump
    return lo, hi, float(centre[0]), float(centre[-1])


def test_speed_reachable_matches_sequential_propagation():
    rng = np.random.default_rng(10)
    outcomes = set()
    for _ in range(400):
        n = int(rng.integers(2, 80))
        lo, hi, xs, xe = _random_corridor(rng, n)
        step = float(rng.uniform(0.0, 0.3))
        lo_in, hi_in = lo.copy(), hi.copy()
        got = speed_reachable(lo, hi, xs, xe, step)
        want = _propagate(lo, hi, xs, xe, step)
        assert got == want
        outcomes.add(got[0])
        assert np.array_equal(lo, lo_in) and np.array_equal(hi, hi_in)  # inputs not modified
    assert outcomes == {True, False}


def test_speed_reachable_agrees_with_an_lp():
    """Independent existence check: the feasibility LP |x_{i+1} - x_i| <= step, lo <= x <= hi."""
    rng = np.random.default_rng(11)
    for _ in range(40):
        n = int(rng.integers(3, 30))
        lo, hi, xs, xe = _random_corridor(rng, n)
        step = float(rng.uniform(0.02, 0.3))
        d1 = _d1_matrix(n)
        bounds = [(xs, xs)] + [(lo[i], hi[i]) if lo[i] <= hi[i] else (hi[i], hi[i] - 1.0)
                               for i in range(1, n - 1)] + [(xe, xe)]
        if any(b[0] > b[1] for b in bounds):
            continue
        res = linprog(np.zeros(n), A_ub=np.vstack([d1, -d1]), b_ub=np.full(2 * (n - 1), step),
                      bounds=bounds, method="highs")
        ok, _ = speed_reachable(lo, hi, xs, xe, step)
        if abs(_exact_min_step(lo, hi, xs, xe) - step) > 1e-9:  # away from the threshold
            assert ok == (res.status == 0)


def test_speed_needed_matches_the_exact_minimum():
    rng = np.random.default_rng(12)
    for _ in range(150):
        n = int(rng.integers(2, 60))
        lo, hi, xs, xe = _random_corridor(rng, n)
        dt = float(rng.uniform(0.01, 0.2))
        want = _exact_min_step(lo, hi, xs, xe) / dt
        got = speed_needed(lo, hi, xs, xe, dt)
        if math.isinf(want):
            assert math.isinf(got)
            continue
        assert got == pytest.approx(want, rel=1e-9, abs=1e-12)
        # and it is the threshold of the brute-force propagation
        assert _propagate(lo, hi, xs, xe, got * dt * (1 + 1e-7) + 1e-13)[0]
        if want > 1e-9:
            assert not _propagate(lo, hi, xs, xe, want * dt * (1 - 1e-7))[0]
