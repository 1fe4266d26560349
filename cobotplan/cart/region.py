"""The non-admissible region in the (t, x_C) plane and the paper's feasibility tests.

At sample time t the cart position x_C is forbidden in (λ⁻(t), λ⁺(t)), the
roots of eq. (6): λ± = x_P - a_x ± sqrt(r² - (y_P - a_y)²), where (a_x, a_y)
is joint 1's axis with the cart at 0. A *blob* is a maximal run of samples
where the interval exists; a cart law passes each blob below or above.

:class:`Region` answers the distance, side and fits-the-rail questions for every
stage: the flange's distance from the axis for a cart position, which side of the
flange the cart is on, and whether a blob leaves room on the rail on a side.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..findings import Finding, Reason
from ..motion import SegmentMotion
from ..program.units import say, say_span
from ..robot.model import axis_distance

#: The two sides of a blob: the cart behind the flange (x_C < x_P) or ahead of it.
BELOW, ABOVE = 0, 1
SIDE_NAMES = ("below", "above")


@dataclass(frozen=True)
class Blob:
    """One connected piece of the region: samples ``first..last`` (inclusive).

    Attributes:
        winding: Turns (integer) that the flange's azimuth around joint 1's axis
            gains when the cart passes above instead of below.
        forced: Side imposed by a taught cart position inside the blob's time span
            (the blob touches the segment's start or end), else None.
    """

    first: int
    last: int
    winding: int
    forced: int | None

    @property
    def span(self) -> slice:
        """The blob's samples as a slice."""
        return slice(self.first, self.last + 1)


@dataclass(frozen=True)
class Region:
    """λ± per sample of one segment for one radius.

    Attributes:
        radius: Radius the region was computed for [m].
        times: Sample times [s].
        lower, upper: λ⁻ and λ⁺ [m] (NaN where the region is absent).
        x_rel, y_rel: Flange position relative to the axis at q0 = 0 [m].
    """

    radius: float
    times: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    x_rel: np.ndarray
    y_rel: np.ndarray

    @property
    def present(self) -> np.ndarray:
        return ~np.isnan(self.lower)

    def runs(self) -> list[tuple[int, int]]:
        """Maximal index runs (first, last) where the region is present."""
        mask = self.present.astype(np.int8)
        edges = np.flatnonzero(np.diff(np.concatenate(([0], mask, [0]))))
        return [(int(a), int(b) - 1) for a, b in zip(edges[::2], edges[1::2])]

    def inside(self, cart: np.ndarray) -> np.ndarray:
        """True where cart positions [m] lie strictly inside the forbidden interval."""
        with np.errstate(invalid="ignore"):
            return (cart > self.lower) & (cart < self.upper)

    def clearance(self, cart, k: int | slice = slice(None)) -> np.ndarray:
        """Distance of the flange from joint 1's axis [m] at samples ``k`` for cart positions ``cart``."""
        return axis_distance(self.x_rel[k], self.y_rel[k], cart)

    def side(self, k: int, cart: float) -> int:
        """BELOW when the cart is behind the flange at sample ``k`` (x_C < x_P), else ABOVE."""
        return BELOW if cart < self.x_rel[k] else ABOVE

    def edge(self, k: int, side: int) -> float:
        """The forbidden interval's end on ``side`` at sample ``k`` [m] (λ⁻ below, λ⁺ above);
        the flange's own x when the region is absent there."""
        half = math.sqrt(max(self.radius**2 - float(self.y_rel[k]) ** 2, 0.0))
        return float(self.x_rel[k]) + (half if side == ABOVE else -half)

    def fits_rail(self, blob: Blob, side: int, rail: tuple[float, float]) -> bool:
        """Whether the cart can pass ``blob`` on ``side`` without leaving the rail."""
        return self._fits(blob.span, side, rail)

    def _fits(self, span: slice, side: int, rail: tuple[float, float]) -> bool:
        if side == BELOW:
            return bool(np.all(self.lower[span] > rail[0]))
        return bool(np.all(self.upper[span] < rail[1]))

    def with_radius(self, radius: float) -> Region:
        """The region of the same flange samples for cylinder radius ``radius`` [m]."""
        return _region(radius, self.times, self.x_rel, self.y_rel)

    def azimuth_change(self, cart: np.ndarray) -> float:
        """Unwrapped change [rad] of the flange's azimuth about the axis along a cart law."""
        phi = np.arctan2(self.y_rel, self.x_rel - cart)
        return float(np.sum(np.angle(np.exp(1j * np.diff(phi)))))

    def blobs(self, cart_start: float, cart_end: float) -> list[Blob]:
        """The blobs, each with its winding and any side the taught cart forces."""
        out = []
        for first, last, forced in self._spans(cart_start, cart_end):
            idx = slice(first, last + 1)
            lo, hi = self.lower[idx], self.upper[idx]
            pad = 1e-3 * self.radius
            turn = (self._span_change(hi + pad, first, last) - self._span_change(lo - pad, first, last))
            out.append(Blob(first, last, int(round(turn / (2 * math.pi))), forced))
        return out

    def _spans(self, cart_start: float, cart_end: float) -> list[tuple[int, int, int | None]]:
        """The blobs' sample runs (first, last) and the side the taught cart forces on each (or None)."""
        out = []
        for first, last in self.runs():
            forced = None
            if first == 0:
                # the side of the flange the cart is on (also when an inflated radius
                # puts the taught cart inside the interval)
                forced = self.side(0, cart_start)
            if last == len(self.times) - 1:
                side = self.side(-1, cart_end)
                forced = side if forced is None else forced  # conflict is the 'crossing' verdict
            out.append((first, last, forced))
        return out

    def _span_change(self, cart: np.ndarray, first: int, last: int) -> float:
        """Azimuth change over samples first-1 .. last+1 (clamped) with ``cart`` inside the blob."""
        a, b = max(first - 1, 0), min(last + 1, len(self.times) - 1)
        path = np.empty(b - a + 1)
        path[first - a: first - a + len(cart)] = cart
        if a < first:
            path[0] = cart[0]
        if b > last:
            path[-1] = cart[-1]
        phi = np.arctan2(self.y_rel[a:b + 1], self.x_rel[a:b + 1] - path)
        return float(np.sum(np.angle(np.exp(1j * np.diff(phi)))))


#: Largest spacing [s] of the constraint grid, and largest flange travel [m] between its samples.
CONSTRAINT_STEP = 0.05
CONSTRAINT_TRAVEL = 1e-3
#: Most samples of a segment's constraint grid.
MAX_CONSTRAINT_SAMPLES = 200_000


def constraint_times(motion: SegmentMotion) -> np.ndarray:
    """The segment's constraint grid [s]: uniform in time, at most :data:`CONSTRAINT_STEP` apart
    and fine enough that the flange moves at most :data:`CONSTRAINT_TRAVEL` between samples.

    The region, the verdicts and the cart law's constraints are computed on it, so they do
    not depend on ``planner.step`` (the rows' grid).
    """
    n = max(2, math.ceil(motion.duration / CONSTRAINT_STEP - 1e-9))
    for _ in range(2):
        t = motion.t0 + motion.duration * (np.arange(n + 1) / n)
        travel = float(np.max(np.linalg.norm(np.diff(motion.position_at(t), axis=0), axis=1), initial=0.0))
        if travel <= CONSTRAINT_TRAVEL or n >= MAX_CONSTRAINT_SAMPLES:
            break
        n = min(MAX_CONSTRAINT_SAMPLES, math.ceil(n * travel / CONSTRAINT_TRAVEL * 1.05))
    t = motion.t0 + motion.duration * (np.arange(n + 1) / n)
    t[-1] = motion.t1
    return t


def region(motion: SegmentMotion, axis_xy: np.ndarray, radius: float, times: np.ndarray | None = None) -> Region:
    """λ±(t) of eq. (6) for cylinder radius ``radius`` [m], at the samples of ``motion`` or at ``times`` [s]."""
    if times is None:
        times, positions = motion.times, motion.positions
    else:
        positions = motion.pose_at(times)[0] if motion.tcp is not None else motion.position_at(times)
        positions[times == motion.t0], positions[times == motion.t1] = motion.positions[0], motion.positions[-1]
    return _region(radius, times, positions[:, 0] - axis_xy[0], positions[:, 1] - axis_xy[1])


def _region(radius: float, times: np.ndarray, x_rel: np.ndarray, y_rel: np.ndarray) -> Region:
    disc = radius**2 - y_rel**2
    half = np.sqrt(np.where(disc > 0.0, disc, np.nan))
    return Region(float(radius), times, x_rel - half, x_rel + half, x_rel, y_rel)


#: Sub-intervals per row interval of the check of the motion between rows.
DENSE_SUBSTEPS = 8
#: Most points of that check per segment: fewer sub-intervals for fine grids (from 62,500 rows
#: on), whose rows are close enough that the bound is tight with two (a 1 kHz grid: 1 ms apart).
DENSE_POINTS = 500_000


def dense_substeps(n: int, substeps: int = DENSE_SUBSTEPS) -> int:
    """Sub-intervals per row interval of :func:`clearance_between` on ``n`` row intervals: ``substeps``,
    fewer past :data:`DENSE_POINTS` points, at least two and even (the interval's midpoint is a point).
    Passed as ``substeps`` for a part of those intervals, it gives the part the same sub-intervals."""
    return max(2, min(substeps, DENSE_POINTS // n)) // 2 * 2


def clearance_between(motion: SegmentMotion, axis_xy: np.ndarray, times: np.ndarray, cart: np.ndarray,
                      cart_at=None, substeps: int = DENSE_SUBSTEPS) -> np.ndarray:
    """Per row interval, a lower bound [m] on the flange's distance from joint 1's axis between rows.

    Every row interval of ``times`` [s] (rows with cart positions ``cart`` [m], (n + 1,) on one
    axis or (n + 1, 2) on two) is cut into
    sub-intervals (:data:`DENSE_SUBSTEPS`, fewer past :data:`DENSE_POINTS` points) at whose
    ends the flange follows its motion law exactly and the cart moves linearly between its
    rows (or follows ``cart_at(t)`` [m] when given). Along each sub-interval the flange
    moves relative to the axis from v to w, so it stays at least sqrt(d² - L²/4) from the
    axis (d the nearer end's distance, L the chord's length) if it moves straight; the
    path bows away from its chord by the row interval's bow divided by the sub-intervals
    squared at most (the midpoint's distance from the chord, exact for a quadratic path),
    and twice that is subtracted.
    """
    times = np.asarray(times, dtype=float)
    n = len(times) - 1
    if n < 1:
        return np.zeros(0)
    sub = dense_substeps(n, substeps)
    frac = np.arange(sub * n + 1) / sub
    t = np.interp(frac, np.arange(n + 1), times)
    p = motion.position_at(t)
    if cart_at is not None:
        x = cart_at(t)
    else:
        cart = np.asarray(cart, dtype=float)
        grid = np.arange(n + 1)
        x = np.interp(frac, grid, cart) if cart.ndim == 1 else \
            np.column_stack([np.interp(frac, grid, c) for c in cart.T])
    # the flange relative to the axis, one contiguous array per coordinate
    px, py = np.ascontiguousarray(p[:, 0]), np.ascontiguousarray(p[:, 1])
    axis = np.asarray(axis_xy, dtype=float)
    rx, ry = px - axis[0], py - axis[1]
    if np.ndim(x) == 1:
        rx -= x
    else:
        rx -= x[:, 0]
        ry -= x[:, 1]
    d = np.hypot(rx, ry)
    dx, dy = np.diff(rx), np.diff(ry)
    chord = np.sqrt(dx * dx + dy * dy)
    near = np.minimum(d[:-1], d[1:])
    ex, ey = px[::sub], py[::sub]
    bx, by = px[sub // 2::sub] - 0.5 * (ex[1:] + ex[:-1]), py[sub // 2::sub] - 0.5 * (ey[1:] + ey[:-1])
    bow = np.sqrt(bx * bx + by * by)
    bound = np.sqrt(np.maximum(near**2 - 0.25 * chord**2, 0.0)).reshape(n, sub).min(axis=1)
    return bound - 2.0 * bow / sub**2


def path_bow(motion: SegmentMotion) -> np.ndarray:
    """Per sample interval, the horizontal distance [m] of the flange path's midpoint from its chord."""
    t = motion.times
    mid = motion.position_at(0.5 * (t[1:] + t[:-1]))[:, :2]
    return np.linalg.norm(mid - 0.5 * (motion.positions[1:, :2] + motion.positions[:-1, :2]), axis=1)


def assess_ends(reg: Region, cart_start, cart_end, segment: int) -> Finding | None:
    """``start-inside`` or ``end-inside`` when the flange at a taught waypoint is within the
    region's radius of joint 1's axis, else None. The taught carts are numbers on one axis or
    (x, y) [m] on two (the axis moves with the carriage in both)."""
    t = reg.times
    for k, q0, reason in ((0, cart_start, Reason.START_INSIDE), (-1, cart_end, Reason.END_INSIDE)):
        d = float(reg.clearance(q0, k)) if np.ndim(q0) == 0 else float(reg.clearance(np.reshape(q0, (1, 2)), k)[0])
        if d <= reg.radius:
            where = "first" if k == 0 else "last"
            return Finding(segment, reason,
                           f"{reason}: the flange at the segment's {where} waypoint is {say(d, 'length', '.4f')} from "
                           f"joint 1's axis (needs more than {say(reg.radius, 'length', '.4f')})", float(t[k]))
    return None


def assess(reg: Region, cart_start: float, cart_end: float, rail: tuple[float, float],
           segment: int) -> Finding | None:
    """The paper's two unavoidable cases (§3) and the rail, in that order of precedence;
    None when no geometric or rail obstruction is found."""
    t = reg.times
    ends = assess_ends(reg, cart_start, cart_end, segment)
    if ends is not None:
        return ends
    if reg.present.all():
        side0, side1 = reg.side(0, cart_start), reg.side(-1, cart_end)
        if side0 != side1:
            return Finding(segment, Reason.CROSSING,
                           f"{Reason.CROSSING}: the region spans the whole segment and the cart starts "
                           f"{SIDE_NAMES[side0]} it and ends {SIDE_NAMES[side1]} it")
    lo, hi = rail
    for first, last, forced in reg._spans(cart_start, cart_end):  # the blobs (their windings are not needed)
        span = slice(first, last + 1)
        sides = (forced,) if forced is not None else (BELOW, ABOVE)
        if not any(reg._fits(span, s, rail) for s in sides):
            k = first + int(np.argmax((reg.lower[span] <= lo) | (reg.upper[span] >= hi)))
            which = ("on both sides" if forced is None
                     else f"on the side the taught cart positions impose ({SIDE_NAMES[forced]})")
            return Finding(segment, Reason.RAIL,
                           f"{Reason.RAIL}: between t = {t[first]:.3f} s and {t[last]:.3f} s the region blocks "
                           f"the rail {say_span(lo, hi)} {which} (at t = {t[k]:.3f} s it spans "
                           f"{say_span(reg.lower[k], reg.upper[k], spec='.4f')})", float(t[k]))
    return None


def max_radius(reg: Region, cart_start: float, cart_end: float) -> float:
    """Supremum of r_C for which the segment passes the paper's three geometric tests [m]."""
    r = min(float(reg.clearance(cart_start, 0)), float(reg.clearance(cart_end, -1)))
    if reg.side(0, cart_start) != reg.side(-1, cart_end):
        r = min(r, float(np.max(np.abs(reg.y_rel))))
    return r
