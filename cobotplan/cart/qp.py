"""A primal-dual interior-point solver for the cart's banded QP.

    minimise   ½ xᵀ H x + gᵀ x
    subject to lo_i ≤ Σ_k a_ik x_(f_i + k) ≤ hi_i   for every row i of every row family,
               x_j = x̄_j                           for j in the fixed set

H is banded (upper band storage) and every inequality row touches a window of a few
consecutive unknowns, so every Newton system Gᵀ W G + H is banded too and each
iteration costs O(unknowns) with LAPACK's banded Cholesky; Mehrotra's predictor-corrector
needs a dozen or two iterations whatever the size. The unknowns are those of a 1-D cart
law: its samples (rows of unit weight, differences for speed and acceleration), or the
values and slopes of a cubic Hermite spline (rows of four weights). Keep rows at unit
scale (Δx ≤ v·dt rather than Δx/dt ≤ v) and the objective's gradients of order one: the
stopping test is absolute.

Most rows of a cart law never bind (the rail far from the law, a corridor wall the law
keeps away from): :func:`solve` can leave the rows that are slack at the start out of a
first solve and add back those its answer comes near (``screen``), which keeps the
iterations on the rows that matter and the answer the whole problem's minimiser.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache, cached_property

import numpy as np

#: Right-hand side [m] given to bounds that cannot bind (infinite ones, rows on fixed
#: unknowns only): they stay in the problem so every family is a contiguous array.
_INACTIVE = 1e6


@dataclass(frozen=True)
class Rows:
    """A family of inequality rows ``lo[i] <= Σ_k weights[i, k] * x[first[i] + k] <= hi[i]``.

    Infinite bounds never bind. All rows of a family have the same window width
    (``weights.shape[1]``).
    """

    first: np.ndarray
    weights: np.ndarray
    lo: np.ndarray
    hi: np.ndarray

    @classmethod
    def bounds(cls, lo: np.ndarray, hi: np.ndarray) -> Rows:
        """lo_j <= x_j <= hi_j for every unknown."""
        n = len(lo)
        return cls(np.arange(n), np.ones((n, 1)), np.asarray(lo, float), np.asarray(hi, float))

    @classmethod
    def differences(cls, order: int, bound: np.ndarray) -> Rows:
        """|Δ^order x_j| <= bound_j (order 1: x_(j+1) - x_j; order 2: x_(j+2) - 2 x_(j+1) + x_j)."""
        stencil = np.array([[-1.0, 1.0], [1.0, -2.0, 1.0]][order - 1])
        bound = np.asarray(bound, float)
        m = len(bound)
        return cls(np.arange(m), np.broadcast_to(stencil, (m, order + 1)).copy(), -bound, bound)

    @property
    def width(self) -> int:
        return self.weights.shape[1]

    def apply(self, x: np.ndarray) -> np.ndarray:
        """The rows' values at x."""
        if self.width == 1:
            return self.weights[:, 0] * x[self.first]
        return np.einsum("ij,ij->i", self.weights, x[self.first[:, None] + np.arange(self.width)])

    @cached_property
    def _columns(self) -> np.ndarray:
        """The unknowns each row weighs, flattened row by row ((rows * width,))."""
        return (self.first[:, None] + np.arange(self.width)).ravel()

    @cached_property
    def _normal_pattern(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per row, the products weights[k] * weights[k + d] (rows, terms), and for each term
        its diagonal offset d and its column k + d within the row's window."""
        pairs = [(k, d) for d in range(self.width) for k in range(self.width - d)]
        ks = np.array([k for k, _ in pairs])
        ds = np.array([d for _, d in pairs])
        # C order, so that (products * w[:, None]).ravel() is a view in the order of its flat indices
        return np.ascontiguousarray(self.weights[:, ks] * self.weights[:, ks + ds]), ds, ks + ds

    def transpose(self, y: np.ndarray, n: int) -> np.ndarray:
        """Σ_i y_i (row i)ᵀ as a vector of n unknowns."""
        return np.bincount(self._columns, (self.weights * y[:, None]).ravel(), minlength=n)

    def add_normal(self, w: np.ndarray, band: np.ndarray) -> None:
        """band += Σ_i w_i (row i)ᵀ (row i), in upper band storage."""
        products, where = self._normal_index(len(band) - 1, band.shape[1])
        band += np.bincount(where, (products * w[:, None]).ravel(), minlength=band.size).reshape(band.shape)

    def _normal_index(self, kd: int, n: int) -> tuple[np.ndarray, np.ndarray]:
        """:attr:`_normal_pattern`'s products and their flat indices into a (kd + 1, n) band."""
        cache = self._normal_indices
        if (kd, n) not in cache:
            products, ds, cols = self._normal_pattern
            where = (kd - ds)[None, :] * n + self.first[:, None] + cols[None, :]
            cache[kd, n] = (products, where.ravel())
        return cache[kd, n]

    @cached_property
    def _normal_indices(self) -> dict[tuple[int, int], tuple[np.ndarray, np.ndarray]]:
        return {}


@dataclass(frozen=True)
class BandedQP:
    """The problem data.

    Attributes:
        hessian: H in upper band storage, shape (kd + 1, n): ``hessian[kd - d, j] = H[j - d, j]``.
        rows: The inequality row families.
        fixed: Indices of unknowns held at ``x_fixed``.
        x_fixed: Values of the fixed unknowns (an entry for every unknown; the others are ignored).
        gradient: g, or None for zero.
    """

    hessian: np.ndarray
    rows: tuple[Rows, ...]
    fixed: np.ndarray
    x_fixed: np.ndarray
    gradient: np.ndarray | None = None

    @property
    def size(self) -> int:
        return self.hessian.shape[1]

    @classmethod
    def differences(cls, w1: float, w2: float, lo: np.ndarray, hi: np.ndarray, dv: np.ndarray | None,
                    da: np.ndarray | None, fixed, x_fixed: np.ndarray) -> BandedQP:
        """½ Σ w1 (Δx_j)² + ½ Σ w2 (Δ²x_j)² over samples x with lo <= x <= hi, |Δx| <= dv,
        |Δ²x| <= da (either None for no such rows)."""
        n = len(lo)
        band = np.zeros((3, n))
        if w1 and n > 1:
            weight = np.full(n - 1, float(w1))
            band[2, :-1] += weight
            band[2, 1:] += weight
            band[1, 1:] -= weight
        if w2 and n > 2:
            weight = np.full(n - 2, float(w2))
            band[2, :-2] += weight
            band[2, 1:-1] += 4.0 * weight
            band[2, 2:] += weight
            band[1, 1:-1] -= 2.0 * weight
            band[1, 2:] -= 2.0 * weight
            band[0, 2:] += weight
        rows = [Rows.bounds(lo, hi)]
        if dv is not None and n > 1:
            rows.append(Rows.differences(1, dv))
        if da is not None and n > 2:
            rows.append(Rows.differences(2, da))
        return cls(band, tuple(rows), np.asarray(fixed, dtype=int), np.asarray(x_fixed, dtype=float))


@dataclass(frozen=True)
class QPResult:
    """The solver's answer.

    Attributes:
        x: The last iterate.
        converged: Whether the stopping test was met.
        iterations: Iterations done.
        max_violation: Largest violation of an inequality row by ``x`` [row units, m].
    """

    x: np.ndarray
    converged: bool
    iterations: int
    max_violation: float


@cache
def _lapack():
    """LAPACK's banded Cholesky routines (dpbtrf, dpbtrs), as scipy wraps them.

    ``scipy.linalg`` costs about 0.2 s to import (its array-API layer pulls in numpy.ma,
    f2py and testing) for these two routines: a third of the whole ``plan`` command. Its
    compiled LAPACK wrapper is loaded on its own instead, which costs a few milliseconds;
    should scipy ever lay its files out otherwise, the public import is used.
    """
    from ..linalg import scipy_compiled

    module = scipy_compiled("linalg", "_flapack")
    if module is None:
        from scipy.linalg import lapack

        return lapack.dpbtrf, lapack.dpbtrs
    return module.dpbtrf, module.dpbtrs


def _factor(band: np.ndarray):
    """Banded Cholesky factor of a symmetric positive definite matrix (upper band storage),
    computed in place (pass a column-major array, e.g. the transpose of a C-ordered one, so
    that LAPACK's wrapper copies nothing)."""
    factor, info = _lapack()[0](band, overwrite_ab=1)
    return factor if info == 0 else None


def _back(factor: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    return _lapack()[1](factor, rhs)[0]


class _Block:
    """One row family's share of the stack G x <= h: its rows with a kept side, ``-row <= -lo`` for
    those at ``lower`` and ``row <= hi`` for those at ``upper`` (None: every row)."""

    def __init__(self, rows: Rows, lower: np.ndarray | None, upper: np.ndarray | None, n: int, kd: int):
        self.rows, self.lower, self.upper = rows, lower, upper
        size = len(rows.first)
        # one side held on every row: the stack's part is the rows themselves, nothing to gather
        self.only = None
        if lower is not None and upper is not None:
            self.only = ("upper" if len(upper) == size and not len(lower) else
                         "lower" if len(lower) == size and not len(upper) else None)
        width = rows.width
        self.weights = np.ascontiguousarray(rows.weights.T)  # (width, rows): one contiguous column per term
        self.columns = [rows.first + k for k in range(width)]
        self.flat = rows._columns
        products, ds, cols = rows._normal_pattern
        self.products = products
        # flat indices of the products into the transposed band (n, kd + 1): [j, kd - d] = H[j - d, j]
        self.where = ((rows.first[:, None] + cols[None, :]) * (kd + 1) + (kd - ds)[None, :]).ravel()
        self.size = len(rows.first)

    def values(self, x: np.ndarray) -> np.ndarray:
        """The rows' values at x."""
        out = self.weights[0] * x.take(self.columns[0])
        for k in range(1, len(self.columns)):
            out += self.weights[k] * x.take(self.columns[k])
        return out

    def combine(self, y_lower: np.ndarray, y_upper: np.ndarray, sign: float) -> np.ndarray:
        """Per row, y_upper + sign * y_lower gathered onto the rows (either side may be absent)."""
        if self.lower is None:
            return y_upper + sign * y_lower
        if self.only == "upper":
            return y_upper
        if self.only == "lower":
            return y_lower if sign > 0 else -y_lower
        out = np.zeros(self.size)
        out[self.upper] = y_upper
        if sign > 0:
            out[self.lower] += y_lower
        else:
            out[self.lower] -= y_lower
        return out


class _System:
    """The inequalities as one stack G x <= h: per family, -rows <= -lo, then rows <= hi.

    ``keep``: per family, masks (lower, upper) of the sides to hold (None: every side, with the
    bounds that cannot bind set to :data:`_INACTIVE`); rows with no kept side are left out.
    """

    def __init__(self, qp: BandedQP, keep: list[tuple[np.ndarray, np.ndarray]] | None = None,
                 bounds: list[tuple[np.ndarray, np.ndarray]] | None = None):
        n = qp.size
        self.n = n
        self.bandwidth = kd = max([len(qp.hessian) - 1] + [rows.width - 1 for rows in qp.rows])
        bounds = _bounds(qp) if bounds is None else bounds
        self.blocks, parts = [], []
        for k, (rows, (h_lower, h_upper)) in enumerate(zip(qp.rows, bounds)):
            if keep is None:
                self.blocks.append(_Block(rows, None, None, n, kd))
                parts += [h_lower, h_upper]
                continue
            kl, ku = keep[k]
            used = np.flatnonzero(kl | ku)
            if used.size == 0:
                continue
            sub = Rows(rows.first[used], rows.weights[used], rows.lo[used], rows.hi[used])
            self.blocks.append(_Block(sub, np.flatnonzero(kl[used]), np.flatnonzero(ku[used]), n, kd))
            parts += [h_lower[used][kl[used]], h_upper[used][ku[used]]]
        self.h = np.concatenate(parts) if parts else np.zeros(0)
        edges = np.cumsum([0] + [len(p) for p in parts])
        self.slices = [slice(int(a), int(b)) for a, b in zip(edges[:-1], edges[1:])]

    def apply(self, x: np.ndarray) -> np.ndarray:
        out = np.empty(len(self.h))
        for k, block in enumerate(self.blocks):
            v = block.values(x)
            if block.lower is None:
                np.negative(v, out=out[self.slices[2 * k]])
                out[self.slices[2 * k + 1]] = v
            elif block.only == "upper":
                out[self.slices[2 * k + 1]] = v
            elif block.only == "lower":
                np.negative(v, out=out[self.slices[2 * k]])
            else:
                np.negative(v[block.lower], out=out[self.slices[2 * k]])
                out[self.slices[2 * k + 1]] = v[block.upper]
        return out

    def transpose(self, y: np.ndarray) -> np.ndarray:
        out = np.zeros(self.n)
        for k, block in enumerate(self.blocks):
            r = block.combine(y[self.slices[2 * k]], y[self.slices[2 * k + 1]], -1.0)
            out += np.bincount(block.flat, (block.rows.weights * r[:, None]).ravel(), minlength=self.n)
        return out

    def normal(self, w: np.ndarray) -> np.ndarray:
        """Σ_i w_i g_i g_iᵀ over the stack, in transposed upper band storage (n, kd + 1)."""
        kd1 = self.bandwidth + 1
        out = np.zeros(self.n * kd1)
        for k, block in enumerate(self.blocks):
            r = block.combine(w[self.slices[2 * k]], w[self.slices[2 * k + 1]], 1.0)
            out += np.bincount(block.where, (block.products * r[:, None]).ravel(), minlength=out.size)
        return out.reshape(self.n, kd1)


def _bounds(qp: BandedQP) -> list[tuple[np.ndarray, np.ndarray]]:
    """Per family, the right-hand sides (-lo, hi) of its two sides, :data:`_INACTIVE` where a bound
    is infinite or the row weighs fixed unknowns only (it cannot move)."""
    free = np.ones(qp.size, bool)
    free[qp.fixed] = False
    out = []
    for rows in qp.rows:
        live = free[rows.first[:, None] + np.arange(rows.width)].any(axis=1)
        out.append((-np.where(live & np.isfinite(rows.lo), rows.lo, -_INACTIVE),
                    np.where(live & np.isfinite(rows.hi), rows.hi, _INACTIVE)))
    return out


def solve(qp: BandedQP, x_start: np.ndarray, tol: float = 1e-9, max_iterations: int = 150,
          screen: float | None = None) -> QPResult:
    """Mehrotra predictor-corrector from ``x_start`` (fixed entries taken from ``qp.x_fixed``).

    The stopping test is absolute (residuals and every complementarity product below
    ``tol``), so give the objective a natural scale: weights that make typical gradients
    of order one.

    ``screen`` [row units]: solve first without the inequality sides that are slacker than
    this at ``x_start``; the answer is then held against every row, the sides it breaks or
    comes within :data:`SCREEN_MARGIN` of are added, and the smaller problem solved again
    until none is. The first that passes solves a relaxation and meets every row, so it is
    the whole problem's minimiser (H is positive definite on the free unknowns); only the
    path there is shorter. None: every side from the start.

    On an infeasible problem the iterates diverge: the loop stops once the duals have grown past
    :data:`DIVERGED`, or at the first non-finite direction, and the result reports the violation
    of the last iterate.
    """
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        if screen is None:
            return _solve(qp, _System(qp), x_start, tol, max_iterations)
        return _screened(qp, x_start, tol, max_iterations, float(screen))


#: Mean complementarity product s·z above which iterates that are not yet feasible count as diverging (an
#: infeasible problem: the duals grow without bound). The start has it at most 1; the feasible problems of
#: the planner peak below 10^3 on their way to 0.
DIVERGED = 1e8
#: Slack [row units] below which a side left out by the screen is added back.
SCREEN_MARGIN = 1e-4
#: The screened solve's start: every slack at least START_SLACK [row units], every
#: complementarity product START_GAP (the far sides that centre the plain start are left out).
START_SLACK = 0.1
START_GAP = 1e-3
#: Rounds of the screened solve before every side is taken.
SCREEN_ROUNDS = 4


def _screened(qp: BandedQP, x_start: np.ndarray, tol: float, max_iterations: int, screen: float) -> QPResult:
    bounds = _bounds(qp)
    x0 = np.array(x_start, dtype=float)
    x0[qp.fixed] = qp.x_fixed[qp.fixed]
    values = [rows.apply(x0) for rows in qp.rows]
    slack = [(v + h_lower, h_upper - v) for v, (h_lower, h_upper) in zip(values, bounds)]
    keep = [((s_lower <= screen) & (h_lower < _INACTIVE), (s_upper <= screen) & (h_upper < _INACTIVE))
            for (s_lower, s_upper), (h_lower, h_upper) in zip(slack, bounds)]
    iterations = 0
    for _round in range(SCREEN_ROUNDS):
        result = _solve(qp, _System(qp, keep, bounds), x0, tol, max_iterations, centred=True)
        iterations += result.iterations
        if not (result.converged and np.all(np.isfinite(result.x))):
            break
        grow, violation = False, 0.0
        for k, (rows, (h_lower, h_upper)) in enumerate(zip(qp.rows, bounds)):
            v = rows.apply(result.x)
            s_lower, s_upper = v + h_lower, h_upper - v
            violation = max(violation, -float(np.min(s_lower, initial=0.0)), -float(np.min(s_upper, initial=0.0)))
            add_lower = ~keep[k][0] & (s_lower < SCREEN_MARGIN)
            add_upper = ~keep[k][1] & (s_upper < SCREEN_MARGIN)
            if add_lower.any() or add_upper.any():
                keep[k] = (keep[k][0] | add_lower, keep[k][1] | add_upper)
                grow = True
        if not grow:
            return QPResult(result.x, True, iterations, max(violation, 0.0))
    result = _solve(qp, _System(qp, None, bounds), x0, tol, max_iterations)
    return QPResult(result.x, result.converged, iterations + result.iterations, result.max_violation)


def _dot(a: np.ndarray, b: np.ndarray) -> float:
    """a · b without BLAS (whose threads make long dot products slow under load)."""
    return float(np.add.reduce(a * b))


def _solve(qp: BandedQP, system: _System, x_start: np.ndarray, tol: float, max_iterations: int,
           centred: bool = False) -> QPResult:
    n = qp.size
    kd = system.bandwidth
    x = np.array(x_start, dtype=float)
    x[qp.fixed] = qp.x_fixed[qp.fixed]
    free = np.ones(n, bool)
    free[qp.fixed] = False
    fixed = np.flatnonzero(~free)
    q_band = np.zeros((kd + 1, n))
    q_band[kd + 1 - len(qp.hessian):] = qp.hessian
    q_band[kd] += 1e-12 * max(float(np.max(np.abs(qp.hessian), initial=0.0)), 1.0)
    q_band_t = np.ascontiguousarray(q_band.T)  # (n, kd + 1): its transpose is LAPACK's column-major band
    gradient = np.zeros(n) if qp.gradient is None else np.asarray(qp.gradient, dtype=float)

    def hess_mul(v: np.ndarray) -> np.ndarray:
        out = q_band[kd] * v
        for d in range(1, kd + 1):
            out[:-d] += q_band[kd - d, d:] * v[d:]
            out[d:] += q_band[kd - d, d:] * v[:-d]
        return out

    h = system.h
    m = len(h)
    # Band entries coupling a fixed unknown to others: zeroed so fixed unknowns never move.
    cut = [(kd - k, np.concatenate((fixed[fixed >= k], fixed[fixed + k < n] + k))) for k in range(1, kd + 1)]

    def factored(band: np.ndarray):
        """The Cholesky factor of a Newton matrix (transposed band storage, overwritten) with the
        fixed unknowns decoupled, or None when it is not positive definite to working precision."""
        band[fixed, kd] = 1.0
        for row, idx in cut:
            band[idx, row] = 0.0
        return _factor(band.T)

    if m == 0:  # no inequality: the minimiser over the free unknowns, in one Newton step
        factor = factored(q_band_t.copy())
        if factor is not None:
            rhs = -(hess_mul(x) + gradient)
            rhs[fixed] = 0.0
            x += _back(factor, rhs)
        return QPResult(x, factor is not None, 1, 0.0)
    if centred:  # every side at least START_SLACK from its bound, with s z = START_GAP
        s = np.maximum(h - system.apply(x), START_SLACK)
        z = np.minimum(1.0, START_GAP / s)
    else:
        s = np.maximum(h - system.apply(x), 1e-3)
        z = np.minimum(1.0, 1.0 / s)  # rows that cannot bind start with small duals
    scale = 1.0 + float(np.max(np.abs(h[np.abs(h) < _INACTIVE]), initial=0.0))
    it, converged = 0, False
    for it in range(1, max_iterations + 1):  # noqa: B007 (the count is returned after the loop)
        r_d = hess_mul(x) + gradient + system.transpose(z)
        r_d[fixed] = 0.0
        r_p = system.apply(x) + s - h
        mu = _dot(s, z) / m
        if mu > DIVERGED and np.max(np.abs(r_p)) > tol * scale:  # the duals grow without bound short of
            break  # feasibility: an infeasible problem
        if (np.max(np.abs(r_p)) <= tol * scale and np.max(np.abs(r_d)) <= tol
                and float(np.max(s * z)) <= tol * scale):
            converged = True
            break
        w = z / s
        band = system.normal(w)
        band += q_band_t
        factor = factored(band)
        if factor is None:  # not positive definite to working precision: stop where we are
            break

        def direction(rc_over_s, factor=factor, w=w, r_d=r_d, r_p=r_p, s=s, z=z):
            """Newton step for the complementarity residual r_c, passed as r_c / s."""
            rhs = -r_d - system.transpose(w * r_p - rc_over_s)
            rhs[fixed] = 0.0
            dx = _back(factor, rhs)
            dz = w * (system.apply(dx) + r_p) - rc_over_s
            ds = -s * (rc_over_s + dz) / z
            return dx, ds, dz

        def step_length(ds, dz, s=s, z=z):
            """Largest step in (0, 1] keeping s and z positive."""
            ratio = np.divide(-s, ds, out=np.full(m, np.inf), where=ds < 0)
            ratio_z = np.divide(-z, dz, out=np.full(m, np.inf), where=dz < 0)
            return min(1.0, float(ratio.min()), float(ratio_z.min()))

        dx, ds, dz = direction(z)  # affine: r_c = s z
        a_aff = step_length(ds, dz)
        mu_aff = _dot(s + a_aff * ds, z + a_aff * dz) / m
        sigma = (mu_aff / mu) ** 3 if mu > 0 else 0.0
        dx, ds, dz = direction(z + (ds * dz - sigma * mu) / s)
        alpha = 0.99 * step_length(ds, dz)
        if not (np.all(np.isfinite(dx)) and np.isfinite(alpha)):  # diverging: infeasible problem
            break
        x += alpha * dx
        s += alpha * ds
        z += alpha * dz
    violation = float(np.max(system.apply(x) - h, initial=0.0))
    return QPResult(x, converged, it, violation)
