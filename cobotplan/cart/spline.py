"""The cart law as a cubic Hermite spline: position and speed at the knots, cubic between.

The unknowns are z = [p_0, m_0, p_1, m_1, ...]: the law's value [m] and slope [m/s] at
each knot. On piece i (knots t_i, t_(i+1), h = t_(i+1) - t_i, u = (t - t_i) / h)

    x(t) = H00(u) p_i + h H10(u) m_i + H01(u) p_(i+1) + h H11(u) m_(i+1),

so the law is C1 everywhere, a knot's value or slope is one unknown (the taught q0 at a
waypoint, rest there, are fixed unknowns), and every row below touches four consecutive
unknowns: the QP stays banded. The bounds are exact or sufficient on the whole piece:
ẍ is linear on a piece, so its two end values bound it; ẋ is quadratic, and its three
Bernstein coefficients m_i, 3(p_(i+1) - p_i)/h - m_i - m_(i+1), m_(i+1) bound it (convex hull).
Rows are scaled to metres (speed rows by h, acceleration rows by h²).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from .qp import Rows

#: Gauss-Legendre nodes and weights on [0, 1], exact for the degree-4 products below.
_GAUSS_U = 0.5 + 0.5 * np.array([-np.sqrt(3 / 5), 0.0, np.sqrt(3 / 5)])
_GAUSS_W = np.array([5 / 18, 8 / 18, 5 / 18])


def _basis(u: np.ndarray, order: int = 0) -> np.ndarray:
    """Hermite basis (H00, H10, H01, H11) or its ``order``-th derivative in u, shape (len(u), 4)."""
    u = np.asarray(u, dtype=float)
    if order == 0:
        u2, u3 = u**2, u**3
        return np.column_stack([2 * u3 - 3 * u2 + 1, u3 - 2 * u2 + u, -2 * u3 + 3 * u2, u3 - u2])
    if order == 1:
        u2 = u**2
        return np.column_stack([6 * u2 - 6 * u, 3 * u2 - 4 * u + 1, -6 * u2 + 6 * u, 3 * u2 - 2 * u])
    return np.column_stack([12 * u - 6, 6 * u - 4, -12 * u + 6, 6 * u - 2])


@dataclass(frozen=True)
class HermiteSpline:
    """A C1 cubic law x(t) [m] given by its values and slopes at increasing knot times [s]."""

    knots: np.ndarray
    values: np.ndarray
    slopes: np.ndarray

    @classmethod
    def from_unknowns(cls, knots: np.ndarray, z: np.ndarray) -> HermiteSpline:
        return cls(np.asarray(knots, float), np.array(z[0::2], float), np.array(z[1::2], float))

    def _pieces(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        t = np.asarray(t, dtype=float)
        i = np.clip(np.searchsorted(self.knots, t, side="right") - 1, 0, len(self.knots) - 2)
        h = self.knots[i + 1] - self.knots[i]
        return i, np.clip((t - self.knots[i]) / h, 0.0, 1.0), h

    def _combine(self, i: np.ndarray, b: np.ndarray, h: np.ndarray) -> np.ndarray:
        return (b[:, 0] * self.values[i] + b[:, 1] * h * self.slopes[i] + b[:, 2] * self.values[i + 1]
                + b[:, 3] * h * self.slopes[i + 1])

    @cached_property
    def _power(self) -> np.ndarray:
        """Per piece, the cubic's coefficients in u (c0, c1, c2, c3) [m], one row each (4, pieces)."""
        h = np.diff(self.knots)
        p0, p1 = self.values[:-1], self.values[1:]
        m0, m1 = self.slopes[:-1] * h, self.slopes[1:] * h
        return np.stack([p0, m0, 3.0 * (p1 - p0) - 2.0 * m0 - m1, 2.0 * (p0 - p1) + m0 + m1])

    def _locate(self, t: np.ndarray):
        """Piece index, u, h and the coefficients at times ``t``, and where t is a knot (its index)."""
        t = np.asarray(t, dtype=float)
        knots = self.knots
        right = np.searchsorted(knots, t, side="right")
        i = np.clip(right - 1, 0, len(knots) - 2)
        lo = knots.take(i)
        h = knots.take(i + 1) - lo
        u = np.clip((t - lo) / h, 0.0, 1.0)
        c0, c1, c2, c3 = (row.take(i) for row in self._power)
        knot = np.maximum(right - 1, 0)
        exact = (right > 0) & (knots.take(knot) == t)  # knots increase: t's knot is right - 1
        return u, h, (c0, c1, c2, c3), knot[exact], exact

    def value(self, t: np.ndarray) -> np.ndarray:
        """Position [m] at times ``t`` [s] (:meth:`at`'s first part)."""
        u, _, (c0, c1, c2, c3), knot, exact = self._locate(t)
        x = ((c3 * u + c2) * u + c1) * u + c0  # Horner in u on the piece's cubic
        x[exact] = self.values[knot]
        return x

    def at(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Position [m] and speed [m/s] at times ``t`` [s]; exactly the knots' values there."""
        u, h, (c0, c1, c2, c3), knot, exact = self._locate(t)
        x = ((c3 * u + c2) * u + c1) * u + c0  # Horner in u on the piece's cubic
        v = ((3.0 * c3 * u + 2.0 * c2) * u + c1) / h
        x[exact] = self.values[knot]
        v[exact] = self.slopes[knot]
        return x, v

    def acceleration(self, t: np.ndarray) -> np.ndarray:
        """ẍ [m/s²] at times ``t`` [s] (at a knot, the piece that starts there)."""
        i, u, h = self._pieces(t)
        return self._combine(i, _basis(u, 2), h) / h**2

    def peak_speed(self) -> tuple[float, float]:
        """The largest |ẋ| [m/s] over the knots' span, and its time [s]: per piece ẋ is a quadratic in u,
        largest at an end or at its vertex."""
        c0, c1, c2, c3 = self._power
        h = np.diff(self.knots)
        with np.errstate(divide="ignore", invalid="ignore"):
            vertex = np.where(c3 != 0.0, -c2 / (3.0 * c3), 0.0)
        u = np.column_stack([np.zeros_like(h), np.ones_like(h), np.clip(vertex, 0.0, 1.0)])  # (pieces, 3)
        speed = np.abs((3.0 * c3[:, None] * u + 2.0 * c2[:, None]) * u + c1[:, None]) / h[:, None]
        piece, at = np.unravel_index(int(np.argmax(speed)), speed.shape)
        return float(speed[piece, at]), float(self.knots[piece] + u[piece, at] * h[piece])


def unknown_count(knots: np.ndarray) -> int:
    """Unknowns of a spline on ``knots``: a value and a slope per knot."""
    return 2 * len(knots)


def value_rows(knots: np.ndarray, t: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> Rows:
    """Rows lo <= x(t) <= hi at times ``t`` [s] (each inside the knots' span)."""
    knots = np.asarray(knots, float)
    t = np.asarray(t, float)
    i = np.clip(np.searchsorted(knots, t, side="right") - 1, 0, len(knots) - 2)
    h = knots[i + 1] - knots[i]
    b = _basis(np.clip((t - knots[i]) / h, 0.0, 1.0))
    b[:, 1] *= h
    b[:, 3] *= h
    return Rows(2 * i, b, np.asarray(lo, float), np.asarray(hi, float))


def speed_rows(knots: np.ndarray, vmax: float) -> tuple[Rows, Rows]:
    """|ẋ| <= vmax on every piece: |m_j| <= vmax at the knots, and the middle Bernstein
    coefficient of each piece, both scaled by the piece's length (metres)."""
    knots = np.asarray(knots, float)
    h = np.diff(knots)
    k = len(knots)
    hk = np.concatenate((h, h[-1:]))  # a knot's slope row, scaled by its piece
    slopes = Rows(2 * np.arange(k) + 1, hk[:, None], -vmax * hk, vmax * hk)
    middle = np.column_stack([-3 * np.ones_like(h), -h, 3 * np.ones_like(h), -h])
    return slopes, Rows(2 * np.arange(k - 1), middle, -vmax * h, vmax * h)


def acceleration_rows(knots: np.ndarray, amax: float) -> tuple[Rows, Rows]:
    """|ẍ| <= amax on every piece: its values at both ends (ẍ is linear on a piece), times h²."""
    h = np.diff(np.asarray(knots, float))
    first = 2 * np.arange(len(h))
    ones = np.ones_like(h)
    start = np.column_stack([-6 * ones, -4 * h, 6 * ones, -2 * h])
    end = np.column_stack([6 * ones, 2 * h, -6 * ones, 4 * h])
    bound = amax * h**2
    return Rows(first, start, -bound, bound), Rows(first, end, -bound, bound)


def objective_band(knots: np.ndarray, tau: float) -> np.ndarray:
    """∫ ẋ² + τ² ẍ² dt over the knots' span as ½ zᵀ H z: H in upper band storage (4, 2K)."""
    knots = np.asarray(knots, float)
    h = np.diff(knots)
    d1, d2 = _basis(_GAUSS_U, 1), _basis(_GAUSS_U, 2)
    # per piece, in the variables (p0, h m0, p1, h m1): ∫ẋ² = (1/h) ∫ b1 b1ᵀ du, ∫ẍ² = (1/h³) ∫ b2 b2ᵀ du
    k1 = np.einsum("g,gi,gj->ij", _GAUSS_W, d1, d1)
    k2 = np.einsum("g,gi,gj->ij", _GAUSS_W, d2, d2)
    scale = np.array([1.0, 0.0, 1.0, 0.0])[None, :] + np.outer(h, [0.0, 1.0, 0.0, 1.0])  # to (p0, m0, p1, m1)
    blocks = 2.0 * (k1[None] / h[:, None, None] + tau**2 * k2[None] / h[:, None, None] ** 3)
    blocks *= scale[:, :, None] * scale[:, None, :]
    n = unknown_count(knots)
    band = np.zeros((4, n))
    first = 2 * np.arange(len(h))
    for a in range(4):
        for b in range(a, 4):
            band[3 - (b - a), first + b] += blocks[:, a, b]  # distinct columns within one (a, b)
    return band


# -- two axes: the unknowns of x and y interleaved per knot ------------------------------------
#
# A planar law c(t) = (x(t), y(t)) is two splines on the same knots. Its unknowns are
# interleaved per knot, z = [x_p0, x_m0, y_p0, y_m0, x_p1, ...], so that a row mixing both
# axes at one time (a·x(t) + b·y(t), the linearised clearance) touches eight consecutive
# unknowns and every one-axis row of either axis stays a window of at most six: the QP stays
# banded.

#: Unknowns per knot of a planar law.
PLANAR_STRIDE = 4


@dataclass(frozen=True)
class PlanarSpline:
    """A C1 cubic law c(t) = (x(t), y(t)) [m]: one :class:`HermiteSpline` per axis on the same knots."""

    x: HermiteSpline
    y: HermiteSpline

    @property
    def knots(self) -> np.ndarray:
        return self.x.knots

    @classmethod
    def from_unknowns(cls, knots: np.ndarray, z: np.ndarray) -> PlanarSpline:
        """From interleaved unknowns z = [x_p, x_m, y_p, y_m] per knot."""
        z = np.asarray(z, float)
        return cls(HermiteSpline(np.asarray(knots, float), z[0::4].copy(), z[1::4].copy()),
                   HermiteSpline(np.asarray(knots, float), z[2::4].copy(), z[3::4].copy()))

    def at(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Positions (N, 2) [m] and velocities (N, 2) [m/s] at times ``t`` [s]."""
        (x, vx), (y, vy) = self.x.at(t), self.y.at(t)
        return np.column_stack([x, y]), np.column_stack([vx, vy])

    def acceleration(self, t: np.ndarray) -> np.ndarray:
        """Accelerations (N, 2) [m/s²] at times ``t`` [s] (at a knot, the piece that starts there)."""
        return np.column_stack([self.x.acceleration(t), self.y.acceleration(t)])


def planar_unknown_count(knots: np.ndarray) -> int:
    """Unknowns of a planar law on ``knots``."""
    return PLANAR_STRIDE * len(knots)


def planar_index(j: np.ndarray, axis: int) -> np.ndarray:
    """Index in the interleaved unknowns of one-axis unknown ``j`` (2 per knot) of ``axis`` (0: x, 1: y)."""
    j = np.asarray(j)
    return PLANAR_STRIDE * (j // 2) + 2 * axis + j % 2


def interleave(rows: Rows, axis: int, n: int) -> Rows:
    """One axis's rows (on its own unknowns [p_0, m_0, ...]) as rows on the ``n`` interleaved unknowns."""
    cols = planar_index(rows.first[:, None] + np.arange(rows.width), axis)
    first = cols[:, 0]
    width = int(np.max(cols[:, -1] - first)) + 1
    first = np.minimum(first, n - width)
    weights = np.zeros((len(first), width))
    np.put_along_axis(weights, cols - first[:, None], rows.weights, axis=1)
    return Rows(first, weights, rows.lo, rows.hi)


def interleave_band(band: np.ndarray) -> np.ndarray:
    """A one-axis objective (upper band storage on [p, m] per knot) applied to both axes:
    the band of the sum on the interleaved unknowns."""
    kd, n1 = len(band) - 1, band.shape[1]
    entries = []
    for d in range(kd + 1):
        j = np.arange(d, n1)
        value = band[kd - d, d:]
        live = value != 0.0
        entries.append((j[live] - d, j[live], value[live]))
    rows = []
    for axis in (0, 1):
        for i, j, value in entries:
            a, b = planar_index(i, axis), planar_index(j, axis)
            rows.append((b - a, b, value))
    kd2 = max(int(np.max(dist, initial=0)) for dist, _, _ in rows)
    out = np.zeros((kd2 + 1, PLANAR_STRIDE * (n1 // 2)))
    for dist, col, value in rows:
        np.add.at(out, (kd2 - dist, col), value)
    return out


def planar_value_rows(knots: np.ndarray, t: np.ndarray, a: np.ndarray, b: np.ndarray, lo: np.ndarray,
                      hi: np.ndarray) -> Rows:
    """Rows lo <= a·x(t) + b·y(t) <= hi at times ``t`` [s] (each inside the knots' span), on the
    interleaved unknowns: eight consecutive ones per row."""
    one = value_rows(knots, t, lo, hi)
    a = np.asarray(a, float)[:, None]
    b = np.asarray(b, float)[:, None]
    w = one.weights
    weights = np.column_stack([a * w[:, :2], b * w[:, :2], a * w[:, 2:], b * w[:, 2:]])
    return Rows(PLANAR_STRIDE * (one.first // 2), weights, one.lo, one.hi)


def pair_rows(knots: np.ndarray, times: np.ndarray, weights: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> Rows:
    """Rows lo <= Σ_axis w[0, axis] c_axis(t_1) + w[1, axis] c_axis(t_2) <= hi on the law's values at two
    times per row (``times`` (rows, 2), t_1 <= t_2, inside the knots' span; ``weights`` (rows, 2, axes)),
    each scaled to unit largest weight: on one axis's unknowns, or on two axes' interleaved ones. A row
    weighs the unknowns from t_1's piece to t_2's: all rows get the widest window."""
    knots = np.asarray(knots, float)
    times = np.asarray(times, float)
    weights = np.asarray(weights, float)
    axes = weights.shape[2]
    n = unknown_count(knots) if axes == 1 else planar_unknown_count(knots)
    i = np.clip(np.searchsorted(knots, times, side="right") - 1, 0, len(knots) - 2)
    columns, values = [], []
    for side in range(2):
        h = knots[i[:, side] + 1] - knots[i[:, side]]
        b = _basis(np.clip((times[:, side] - knots[i[:, side]]) / h, 0.0, 1.0))
        b[:, 1] *= h
        b[:, 3] *= h
        one = 2 * i[:, side, None] + np.arange(4)  # the piece's unknowns on one axis
        for axis in range(axes):
            columns.append(one if axes == 1 else planar_index(one, axis))
            values.append(b * weights[:, side, axis, None])
    cols, vals = np.concatenate(columns, axis=1), np.concatenate(values, axis=1)
    first = cols.min(axis=1)
    width = int(np.max(cols.max(axis=1) - first, initial=0)) + 1
    first = np.minimum(first, n - width)
    out = np.zeros((len(times), width))
    np.add.at(out, (np.arange(len(times))[:, None], cols - first[:, None]), vals)
    scale = np.max(np.abs(out), axis=1)
    scale[scale == 0] = 1.0
    return Rows(first, out / scale[:, None], np.asarray(lo, float) / scale, np.asarray(hi, float) / scale)


def control_point_rows(knots: np.ndarray, lo: float, hi: float) -> tuple[Rows, Rows, Rows]:
    """lo <= x(t) <= hi on the whole span: the four Bézier control points of every piece,
    p_i, p_i + h m_i / 3, p_(i+1) - h m_(i+1) / 3, p_(i+1), lie in [lo, hi] (a cubic piece lies in
    the convex hull of its control points). One-axis rows (values, and the inner points)."""
    knots = np.asarray(knots, float)
    h = np.diff(knots)
    k = len(knots)
    values = Rows(2 * np.arange(k), np.ones((k, 1)), np.full(k, float(lo)), np.full(k, float(hi)))
    ones = np.ones_like(h)
    out_ = Rows(2 * np.arange(k - 1), np.column_stack([ones, h / 3]), np.full(k - 1, float(lo)),
                np.full(k - 1, float(hi)))
    in_ = Rows(2 * np.arange(1, k), np.column_stack([ones, -h / 3]), np.full(k - 1, float(lo)),
               np.full(k - 1, float(hi)))
    return values, out_, in_
