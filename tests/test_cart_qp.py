"""The banded interior-point QP (cobotplan.cart.qp) against scipy's SLSQP, and on problems whose
minimiser is known in closed form (the straight line, the taut string, a binding speed limit)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest
from scipy.optimize import minimize

from cobotplan.cart.qp import BandedQP
from cobotplan.cart.qp import solve as solve_qp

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


#: Screen distances [m] every reference test runs with: none, and one that leaves most rows out of the
#: first solve (the start is the straight line, the bounds are within 0.15 m of a wiggly law).
SCREENS = (None, 0.02)


@pytest.mark.parametrize("screen", SCREENS)
@pytest.mark.parametrize("seed", range(12))
def test_banded_qp_matches_slsqp(seed, screen):
    rng = np.random.default_rng(seed)
    n1 = int(rng.integers(20, 41))
    qp, x_ref = _random_feasible_qp(rng, n1, rest=bool(seed % 3 == 0), velocity=seed % 4 != 1,
                                    acceleration=seed % 4 != 2)
    start = np.linspace(x_ref[0], x_ref[-1], n1)
    res = solve(qp, start, screen=screen)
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
    tight = solve(qp, start, tol=1e-11, screen=screen)
    assert tight.converged and _violation(qp, tight.x) <= 1e-9
    f_tight = _objective(tight.x, qp.w1, qp.w2)
    if screen is None:  # from the far rows' large slacks the plain path overshoots the test by orders
        assert f_tight == pytest.approx(f_ref, rel=1e-10, abs=1e-14)
    else:  # the stopping test's own bound: the duality gap is at most (inequality sides) · tol · scale
        sides = 2 * (n1 + (0 if qp.dv is None else n1 - 1) + (0 if qp.da is None else n1 - 2))
        scale = 1.0 + max(float(np.max(np.abs(b[np.isfinite(b)]), initial=0.0))
                          for b in (qp.lo, qp.hi, qp.dv if qp.dv is not None else qp.lo,
                                    qp.da if qp.da is not None else qp.lo))
        assert abs(f_tight - f_ref) <= sides * 1e-11 * scale
    assert np.max(np.abs(tight.x - ref.x)) < 1e-6


@pytest.mark.parametrize("seed", range(4))
def test_screened_spline_qp_is_the_whole_problem_minimiser(seed):
    """The corridor's kind of QP (a Hermite spline's value rows, four weights each, under an obstacle that
    pushes the law off the straight line): the screened solve, which starts without the rows more than
    2 cm slack at the straight line, has every row and gives the unscreened minimiser (tight tolerance)."""
    from cobotplan.cart.spline import objective_band, unknown_count, value_rows

    rng = np.random.default_rng(seed)
    knots = np.linspace(0.0, 20.0, 41)
    t = np.linspace(0.0, 20.0, 161)
    lo = np.full(len(t), -1.0)
    hi = np.full(len(t), 2.0)
    centre, width = rng.uniform(6, 14), rng.uniform(2, 5)
    wall = np.abs(t - centre) < width
    hi[wall] = 0.3 - 0.2 * np.cos((t[wall] - centre) / width * np.pi / 2)  # the law must dip below it
    n = unknown_count(knots)
    x_fixed = np.zeros(n)
    x_fixed[0], x_fixed[-2] = 0.5, 0.5 + rng.uniform(-0.2, 0.2)
    qp = BandedQP(objective_band(knots, 0.5), (value_rows(knots, t, lo, hi),), np.array([0, n - 2]), x_fixed)
    start = np.zeros(n)
    start[0::2] = np.linspace(x_fixed[0], x_fixed[-2], len(knots))
    start[1::2] = (x_fixed[-2] - x_fixed[0]) / 20.0
    plain = solve_qp(qp, start, tol=1e-11)
    screened = solve_qp(qp, start, tol=1e-11, screen=0.02)
    assert plain.converged and screened.converged
    values = qp.rows[0].apply(screened.x)
    assert np.all(values <= hi + 1e-9) and np.all(values >= lo - 1e-9) and screened.max_violation <= 1e-9
    assert np.any(values > hi - 1e-6)  # the wall binds: the screen had something to get right
    assert np.max(np.abs(screened.x - plain.x)) < 1e-6


@pytest.mark.parametrize("screen", (None, 1.0))
def test_banded_qp_unconstrained_is_the_straight_line(screen):
    """Only the ends fixed, no binding rows: the minimiser of Σ Δx² (+ Σ Δ²x²) is linear (screened,
    every row is left out: the solve is one Newton step)."""
    n1 = 41
    lo, hi = np.full(n1, -10.0), np.full(n1, 10.0)
    x_fixed = np.zeros(n1)
    x_fixed[0], x_fixed[-1] = 0.2, 0.9
    for w2 in (0.0, 5.0, 400.0):
        qp = Spec(1.0, w2, lo, hi, None, None, np.array([0, n1 - 1]), x_fixed)
        res = solve(qp, np.zeros(n1), screen=screen)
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


@pytest.mark.parametrize("screen", (None, 0.05))
def test_banded_qp_speed_limit_binds(screen):
    """Held at 0 up to k = 5, at least 1 from k = 15: the taut string would ramp at 0.1 m/step,
    the acceleration weight rounds its corners, so a limit of 0.11 m/step must bind (screened,
    the speed rows start 0.11 m slack and are left out: the first answer breaks them and they
    are added back)."""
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
    res = solve(qp, np.zeros(n1), screen=screen)
    assert res.converged
    assert np.max(np.abs(np.diff(res.x))) == pytest.approx(0.11, abs=1e-8)  # binding, not exceeded
    assert _violation(qp, res.x) <= 1e-9
    ref = _reference_qp(qp, np.clip(np.linspace(-0.5, 1.5, n1), 0.0, 1.0))
    assert _objective(res.x, 1.0, 50.0) == pytest.approx(_objective(ref.x, 1.0, 50.0), rel=1e-6)


@pytest.mark.parametrize("screen", (None, 0.05))
def test_banded_qp_reports_an_infeasible_problem(screen):
    n1 = 25
    lo, hi = np.full(n1, -np.inf), np.full(n1, np.inf)
    lo[10:15] = 2.0
    x_fixed = np.zeros(n1)
    # the cart must get from 0 to >= 2 within 10 steps of at most 0.1
    qp = Spec(1.0, 1.0, lo, hi, np.full(n1 - 1, 0.1), None, np.array([0, n1 - 1]), x_fixed)
    res = solve(qp, np.zeros(n1), screen=screen)
    assert not res.converged or res.max_violation > 1e-6
    assert _violation(qp, res.x) > 1e-6


@pytest.mark.parametrize("screen", (None, 0.05))
def test_an_infeasible_qp_stops_once_its_duals_diverge(screen, monkeypatch):
    """The infeasible problem above: the solver gives up within a few dozen iterations, once s·z has
    grown past DIVERGED; without that test it runs to its iteration cap (150 per solve)."""
    import cobotplan.cart.qp as qp_module

    n1 = 25
    lo, hi = np.full(n1, -np.inf), np.full(n1, np.inf)
    lo[10:15] = 2.0
    qp = Spec(1.0, 1.0, lo, hi, np.full(n1 - 1, 0.1), None, np.array([0, n1 - 1]), np.zeros(n1))
    res = solve(qp, np.zeros(n1), screen=screen, max_iterations=150)
    assert not res.converged and res.max_violation > 0.5 and res.iterations < 40
    monkeypatch.setattr(qp_module, "DIVERGED", np.inf)
    assert solve(qp, np.zeros(n1), screen=screen, max_iterations=150).iterations >= 150
