"""Cart laws (cobotplan.cart): the banded interior-point QP against scipy, the corridor law's
constraints, the speed-feasibility propagation against brute force and an exact formula,
the variational functional's gradient, the tent density and the linear law.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np
import pinocchio as pin
import pytest
from scipy.optimize import linprog, minimize

from cobotplan.cart import CartProblem
from cobotplan.cart import solve as solve_cart
from cobotplan.cart.corridor import speed_needed, speed_reachable
from cobotplan.cart.qp import BandedQP
from cobotplan.cart.qp import solve as solve_qp
from cobotplan.cart.region import ABOVE, BELOW, region
from cobotplan.cart.variational import functional, initial_guess, tent_density, variational_law
from cobotplan.motion import segment_motion

# -- helpers ---------------------------------------------------------------------------


@dataclass(frozen=True)
class Spec:
    """A difference-form QP (BandedQP.differences), kept with its data for the references below."""

    w1: float
    w2: float
    lo: np.ndarray
    hi: np.ndarray
    dv: np.ndarray | None
    da: np.ndarray | None
    fixed: np.ndarray
    x_fixed: np.ndarray


def solve(spec: Spec, x0, **kw):
    qp = BandedQP.differences(spec.w1, spec.w2, spec.lo, spec.hi, spec.dv, spec.da, spec.fixed, spec.x_fixed)
    return solve_qp(qp, x0, **kw)


def _d1_matrix(n1):
    return np.diff(np.eye(n1), axis=0)


def _d2_matrix(n1):
    return np.diff(np.eye(n1), n=2, axis=0)


def _objective(x, w1, w2):
    return 0.5 * w1 * float(np.sum(np.diff(x) ** 2)) + 0.5 * w2 * float(np.sum(np.diff(x, 2) ** 2))


def _violation(qp: Spec, x):
    """Largest violation [m] of the QP's constraints by x (fixed samples: their bounds don't count)."""
    free = np.ones(len(x), bool)
    free[qp.fixed] = False
    v = [0.0, float(np.max(np.abs(x[qp.fixed] - qp.x_fixed[qp.fixed]), initial=0.0))]
    with np.errstate(invalid="ignore"):
        v.append(float(np.max(np.where(free, qp.lo - x, 0.0), initial=0.0)))
        v.append(float(np.max(np.where(free, x - qp.hi, 0.0), initial=0.0)))
    if qp.dv is not None:
        v.append(float(np.max(np.abs(np.diff(x)) - qp.dv, initial=0.0)))
    if qp.da is not None:
        v.append(float(np.max(np.abs(np.diff(x, 2)) - qp.da, initial=0.0)))
    return max(v)


def _reference_qp(qp: Spec, x0):
    """The same QP solved by scipy's SLSQP on the full vector (dense, independent)."""
    n1 = len(qp.lo)
    d1, d2 = _d1_matrix(n1), _d2_matrix(n1)
    hess = qp.w1 * d1.T @ d1 + qp.w2 * d2.T @ d2
    cons = [{"type": "eq", "fun": lambda x: x[qp.fixed] - qp.x_fixed[qp.fixed],
             "jac": lambda x: np.eye(n1)[qp.fixed]}]
    rows, rhs = [], []
    if qp.dv is not None:
        keep = np.isfinite(qp.dv)
        rows += [d1[keep], -d1[keep]]
        rhs += [qp.dv[keep], qp.dv[keep]]
    if qp.da is not None:
        keep = np.isfinite(qp.da)
        rows += [d2[keep], -d2[keep]]
        rhs += [qp.da[keep], qp.da[keep]]
    if rows:
        a, b = np.vstack(rows), np.concatenate(rhs)
        cons.append({"type": "ineq", "fun": lambda x: b - a @ x, "jac": lambda x: -a})
    fixed = set(int(i) for i in qp.fixed)
    bounds = [(None, None) if i in fixed else
              (qp.lo[i] if np.isfinite(qp.lo[i]) else None, qp.hi[i] if np.isfinite(qp.hi[i]) else None)
              for i in range(n1)]
    res = minimize(lambda x: (0.5 * x @ hess @ x, hess @ x), x0, jac=True, method="SLSQP",
                   bounds=bounds, constraints=cons, options={"ftol": 1e-15, "maxiter": 2000})
    return res


def _random_feasible_qp(rng, n1, rest=False, velocity=True, acceleration=True, w2=None):
    """A QP built around a wiggly feasible law x_ref, with tight bounds so that many bind."""
    x_ref = np.cumsum(np.cumsum(rng.normal(scale=0.02, size=n1)))
    x_ref += 0.3 * np.sin(np.linspace(0, rng.uniform(2, 9), n1))
    lo = x_ref - rng.uniform(0.0, 0.15, n1)
    hi = x_ref + rng.uniform(0.0, 0.15, n1)
    lo[rng.random(n1) < 0.3] = -np.inf
    hi[rng.random(n1) < 0.3] = np.inf
    dv = da = None
    if velocity:
        dv = np.full(n1 - 1, np.max(np.abs(np.diff(x_ref))) * rng.uniform(1.01, 1.3))
        dv[rng.random(n1 - 1) < 0.1] = np.inf
    if acceleration:
        da = np.full(n1 - 2, np.max(np.abs(np.diff(x_ref, 2))) * rng.uniform(1.01, 1.5))
    fixed = [0, n1 - 1]
    x_fixed = x_ref.copy()
    if rest:
        fixed += [1, n1 - 2]
    w2 = float(rng.choice([0.0, 1.0, 30.0])) if w2 is None else w2
    return Spec(1.0, w2, lo, hi, dv, da, np.array(sorted(fixed)), x_fixed), x_ref


# -- banded QP against a reference solver ---------------------------------------------------


@pytest.mark.parametrize("seed", range(12))
def test_banded_qp_matches_slsqp(seed):
    rng = np.random.default_rng(seed)
    n1 = int(rng.integers(20, 41))
    qp, x_ref = _random_feasible_qp(rng, n1, rest=bool(seed % 3 == 0), velocity=seed % 4 != 1,
                                    acceleration=seed % 4 != 2)
    start = np.linspace(x_ref[0], x_ref[-1], n1)
    res = solve(qp, start)
    assert res.converged
    assert np.all(np.isfinite(res.x))
    assert _violation(qp, res.x) <= 1e-8
    assert res.max_violation <= 1e-8
    assert np.array_equal(res.x[qp.fixed], qp.x_fixed[qp.fixed])  # fixed samples never move
    ref = _reference_qp(qp, x_ref)  # SLSQP from the feasible x_ref
    assert ref.success, ref.message
    assert _violation(qp, ref.x) <= 1e-8
    f_qp, f_ref = _objective(res.x, qp.w1, qp.w2), _objective(ref.x, qp.w1, qp.w2)
    # default tol = 1e-9 bounds the complementarity μ, i.e. a duality gap of about m·μ: the
    # objective is within ~1e-6 relative, the law within a fraction of a millimetre
    assert f_qp == pytest.approx(f_ref, rel=1e-5, abs=1e-10)
    assert np.max(np.abs(res.x - ref.x)) < 1e-3
    assert f_qp <= _objective(x_ref, qp.w1, qp.w2) + 1e-12  # no worse than the known feasible law
    # tightened, it converges to the same minimiser (unique: strictly convex with ends fixed)
    tight = solve(qp, start, tol=1e-11)
    assert tight.converged and _violation(qp, tight.x) <= 1e-9
    assert _objective(tight.x, qp.w1, qp.w2) == pytest.approx(f_ref, rel=1e-10, abs=1e-14)
    assert np.max(np.abs(tight.x - ref.x)) < 1e-6


def test_banded_qp_unconstrained_is_the_straight_line():
    """Only the ends fixed, no binding rows: the minimiser of Σ Δx² (+ Σ Δ²x²) is linear."""
    n1 = 41
    lo, hi = np.full(n1, -10.0), np.full(n1, 10.0)
    x_fixed = np.zeros(n1)
    x_fixed[0], x_fixed[-1] = 0.2, 0.9
    for w2 in (0.0, 5.0, 400.0):
        qp = Spec(1.0, w2, lo, hi, None, None, np.array([0, n1 - 1]), x_fixed)
        res = solve(qp, np.zeros(n1))
        assert res.converged
        assert np.allclose(res.x, np.linspace(0.2, 0.9, n1), atol=1e-8)


def test_banded_qp_taut_string_around_an_obstacle():
    """Bounds only, w2 = 0: the optimum of Σ Δx² in a tube is the taut string: straight
    segments from the ends to the obstacle's corner (computed by hand here)."""
    n1 = 51
    lo, hi = np.full(n1, -np.inf), np.full(n1, np.inf)
    lo[25] = 1.0  # a single post at k = 25 that the law must pass above
    x_fixed = np.zeros(n1)
    qp = Spec(1.0, 0.0, lo, hi, None, None, np.array([0, n1 - 1]), x_fixed)
    res = solve(qp, np.zeros(n1))
    k = np.arange(n1)
    want = np.where(k <= 25, k / 25.0, (50 - k) / 25.0)
    assert res.converged
    assert np.allclose(res.x, want, atol=1e-7)


def test_banded_qp_speed_limit_binds():
    """Held at 0 up to k = 5, at least 1 from k = 15: the taut string would ramp at 0.1 m/step,
    the acceleration weight rounds its corners, so a limit of 0.11 m/step must bind."""
    n1 = 30
    lo, hi = np.full(n1, -np.inf), np.full(n1, np.inf)
    hi[:6] = 0.0
    lo[15:] = 1.0
    x_fixed = np.zeros(n1)
    x_fixed[-1] = 1.0
    unlimited = Spec(1.0, 50.0, lo, hi, None, None, np.array([0, n1 - 1]), x_fixed)
    free_run = solve(unlimited, np.zeros(n1))
    assert free_run.converged and np.max(np.diff(free_run.x)) > 0.11  # would be too fast
    qp = Spec(1.0, 50.0, lo, hi, np.full(n1 - 1, 0.11), None, np.array([0, n1 - 1]), x_fixed)
    res = solve(qp, np.zeros(n1))
    assert res.converged
    assert np.max(np.abs(np.diff(res.x))) == pytest.approx(0.11, abs=1e-8)  # binding, not exceeded
    assert _violation(qp, res.x) <= 1e-9
    ref = _reference_qp(qp, np.clip(np.linspace(-0.5, 1.5, n1), 0.0, 1.0))
    assert _objective(res.x, 1.0, 50.0) == pytest.approx(_objective(ref.x, 1.0, 50.0), rel=1e-6)


def test_banded_qp_reports_an_infeasible_problem():
    n1 = 25
    lo, hi = np.full(n1, -np.inf), np.full(n1, np.inf)
    lo[10:15] = 2.0
    x_fixed = np.zeros(n1)
    # the cart must get from 0 to >= 2 within 10 steps of at most 0.1
    qp = Spec(1.0, 1.0, lo, hi, np.full(n1 - 1, 0.1), None, np.array([0, n1 - 1]), x_fixed)
    res = solve(qp, np.zeros(n1))
    assert not res.converged or res.max_violation > 1e-6
    assert _violation(qp, res.x) > 1e-6


# -- corridor law ------------------------------------------------------------------------


def _crossing_motion(law="quintic", duration=8.0, step=0.05, cart=(0.2, 0.3), t0=0.0):
    """Flange line crossing y = 0 at x ≈ 0.6 (axis at the origin), identity orientation."""
    pose0 = pin.SE3(np.eye(3), np.array([0.6, -0.5, 0.5]))
    pose1 = pin.SE3(np.eye(3), np.array([0.55, 0.5, 0.5]))
    q0 = np.r_[cart[0], np.zeros(6)]
    q1 = np.r_[cart[1], np.zeros(6)]
    return segment_motion(1, "A", "B", q0, q1, pose0, pose1, "line", None, law, t0, duration, step)


def _lp_feasible(n1, fixed, lo, hi, dv, da):
    """Independent existence check of a law with scipy's HiGHS LP."""
    bounds = [(fixed[i], fixed[i]) if i in fixed else (lo[i], hi[i]) for i in range(n1)]
    if any(a > b for a, b in bounds):
        return False
    a_ub, b_ub = [], []
    if dv is not None:
        a_ub += [_d1_matrix(n1), -_d1_matrix(n1)]
        b_ub += [np.full(n1 - 1, dv)] * 2
    if da is not None:
        a_ub += [_d2_matrix(n1), -_d2_matrix(n1)]
        b_ub += [np.full(n1 - 2, da)] * 2
    res = linprog(np.zeros(n1), A_ub=np.vstack(a_ub), b_ub=np.concatenate(b_ub), bounds=bounds, method="highs")
    return res.status == 0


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


# -- variational ----------------------------------------------------------------------------


def _synthetic_region(n=60, r=0.2):
    t = np.linspace(0.0, 1.0, n)
    x = 0.5 + 0.1 * t
    y = -0.4 + 0.8 * t
    return region(SimpleNamespace(positions=np.column_stack([x, y, np.zeros(n)]), times=t * 6.0),
                  np.zeros(2), r)


def test_tent_density_shape():
    reg = _synthetic_region()
    present = reg.present
    centre = 0.5 * (reg.lower + reg.upper)
    h, dh = tent_density(np.where(present, centre, 0.0), reg)
    assert np.allclose(h[present], 1.0) and np.all(h[~present] == 0.0)
    for edge in (reg.lower, reg.upper):
        h, _ = tent_density(np.where(present, edge, 0.0), reg)
        assert np.allclose(h, 0.0, atol=1e-12)
    # linear between: a quarter of the way in from an edge is 1/2
    quarter = reg.lower + 0.25 * (reg.upper - reg.lower)
    h, dh = tent_density(np.where(present, quarter, 0.0), reg)
    assert np.allclose(h[present], 0.5)
    half = 0.5 * (reg.upper - reg.lower)
    assert np.allclose(dh[present], 1.0 / half[present])  # rising toward the centre
    three_q = reg.lower + 0.75 * (reg.upper - reg.lower)
    h, dh = tent_density(np.where(present, three_q, 0.0), reg)
    assert np.allclose(h[present], 0.5) and np.allclose(dh[present], -1.0 / half[present])
    # outside: zero, with zero slope
    h, dh = tent_density(np.where(present, reg.upper + 0.01, 5.0), reg)
    assert np.all(h == 0.0) and np.all(dh == 0.0)


def test_functional_value_is_eq10_time_scaled():
    reg = _synthetic_region()
    rng = np.random.default_rng(13)
    x = rng.uniform(0.2, 0.9, len(reg.times))
    alpha, dt = 0.01, reg.times[1] - reg.times[0]
    value, _ = functional(x, reg, alpha, dt)
    h = np.zeros(len(x))
    for i in range(len(x)):
        if reg.present[i] and reg.lower[i] < x[i] < reg.upper[i]:
            c, half = 0.5 * (reg.lower[i] + reg.upper[i]), 0.5 * (reg.upper[i] - reg.lower[i])
            h[i] = 1.0 - abs(x[i] - c) / half
    want = dt * h.sum() + alpha * dt * np.sum((np.diff(x) / dt) ** 2)  # Riemann sums of (7)
    assert value == pytest.approx(want, rel=1e-12)


def test_functional_gradient_matches_finite_differences():
    reg = _synthetic_region()
    rng = np.random.default_rng(14)
    alpha, dt = 0.01, reg.times[1] - reg.times[0]
    centre = np.nan_to_num(0.5 * (reg.lower + reg.upper), nan=0.0)
    for _ in range(5):
        x = rng.uniform(0.2, 0.9, len(reg.times))
        # stay away from the kinks of the tent (edges and centre) so FD is exact-ish
        h_fd = 1e-7
        for i in range(len(x)):
            if reg.present[i]:
                for k in (reg.lower[i], reg.upper[i], centre[i]):
                    if abs(x[i] - k) < 1e-4:
                        x[i] += 3e-4
        _, grad = functional(x, reg, alpha, dt)
        fd = np.empty_like(x)
        for i in range(len(x)):
            e = np.zeros_like(x)
            e[i] = h_fd
            fd[i] = (functional(x + e, reg, alpha, dt)[0] - functional(x - e, reg, alpha, dt)[0]) / (2 * h_fd)
        assert np.allclose(grad, fd, rtol=1e-5, atol=1e-7)
        assert np.any(tent_density(x, reg)[0] > 0)  # the density term took part


def test_initial_guesses():
    reg = _synthetic_region()
    xs, xe = 0.1, 0.3
    blobs = reg.blobs(xs, xe)
    rail = (0.0, 1.2)
    lin = initial_guess("linear", reg, blobs, (BELOW,), xs, xe, rail)
    assert np.allclose(lin, np.linspace(xs, xe, len(reg.times)))
    for side in (BELOW, ABOVE):
        adm = initial_guess("admissible", reg, blobs, (side,), xs, xe, rail)
        assert adm[0] == xs and adm[-1] == xe
        assert np.all(tent_density(adm, reg)[0] == 0.0)  # admissible by construction
        rl = initial_guess("rail", reg, blobs, (side,), xs, xe, rail)
        sl = slice(blobs[0].first, blobs[0].last + 1)
        assert np.all(rl[sl] == rail[side])
        assert rl[0] == xs and rl[-1] == xe
    with pytest.raises(ValueError):
        initial_guess("random", reg, blobs, (BELOW,), xs, xe, rail)


def test_variational_law_improves_the_functional_and_keeps_the_ends():
    n = 80
    reg = _synthetic_region(n)
    motion = SimpleNamespace(dt=float(reg.times[1] - reg.times[0]), q_start=np.r_[0.1, np.zeros(6)],
                             q_end=np.r_[0.3, np.zeros(6)])
    rail = (0.0, 1.2)
    guess = initial_guess("admissible", reg, reg.blobs(0.1, 0.3), (BELOW,), 0.1, 0.3, rail)
    law, _, _, _ = variational_law(motion, reg, guess, 0.01, rail)
    x = law.positions
    assert x[0] == 0.1 and x[-1] == 0.3
    assert np.all(x >= rail[0]) and np.all(x <= rail[1])
    assert functional(x, reg, 0.01, motion.dt)[0] <= functional(guess, reg, 0.01, motion.dt)[0] + 1e-15
    # from the linear guess, which crosses the region, it gets (nearly) out of it
    motion = SimpleNamespace(dt=motion.dt, q_start=np.r_[0.1, np.zeros(6)], q_end=np.r_[0.9, np.zeros(6)])
    lin = initial_guess("linear", reg, [], (), 0.1, 0.9, rail)
    assert np.any(tent_density(lin, reg)[0] > 0)  # crosses the region
    law, _, _, _ = variational_law(motion, reg, lin, 0.01, rail)
    x = law.positions
    assert x[0] == 0.1 and x[-1] == 0.9
    assert functional(x, reg, 0.01, motion.dt)[0] < functional(lin, reg, 0.01, motion.dt)[0]


# -- linear law ------------------------------------------------------------------------------


@pytest.mark.parametrize("t0, duration, step", [(0.0, 200.0, 200.0 / 5067), (3.3, 7.0, 0.3)])
def test_linear_law(t0, duration, step):
    motion = _crossing_motion("quintic", duration=duration, step=step, cart=(0.5, 0.75), t0=t0)
    law = solve_cart(CartProblem(SimpleNamespace(axis_xy=np.zeros(2)), (motion,), ((-9.0, 9.0),), (None,), (None,), 0.2),
                     "linear")
    assert law.method == "linear"
    x = law.segments[0].positions
    assert x[0] == 0.5 and x[-1] == 0.75
    want = 0.5 + (motion.times - t0) / duration * 0.25
    assert np.allclose(x, want, atol=1e-14)
    assert np.allclose(np.diff(x, 2), 0.0, atol=1e-13)  # constant speed
    assert np.allclose(np.diff(x) / np.diff(motion.times), 0.25 / duration, rtol=1e-6)
