"""Which piece of the admissible set the cart law keeps to: the one the taught joints require.

At every constraint sample the admissible cart positions are the rail minus a few
forbidden open intervals (the flange's cylinder, and for UR arms the reach hole, the
wrist and elbow bands: :mod:`.region`, :mod:`.arm`), a union of disjoint *gaps*. A cart
law stays in one gap per sample and moves to a gap of the next sample only where the
two overlap. Along a stretch of samples where every gap overlaps the same-index gap of
the next sample and no other, nothing can change; the choices are made where gaps split,
merge, appear or vanish. A dynamic programme over those stretches finds, among the gap
sequences that join the taught cart position at the segment's start to the one at its
end, the cheapest whose *turn* matches the taught joints: joint 1's unwrapped change
along the law (a turn more when the cart passes the other way round the wrist centre).
Paths in the same homotopy class share their turn exactly, so the state is (gap, whole
turns) and nothing is enumerated.

The turn along a path is measured on a representative law (each gap's midpoint, the
taught positions at the ends) by a function ``angle(k, x)`` that gives joint 1's wrapped
angle at sample k for cart position x: the closed-form IK's shoulder angle for UR arms
(:func:`.arm.shoulder_angle`), the flange's azimuth about the axis for other arms.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..findings import Reason
from ..program.units import say, say_span

#: Largest disagreement [rad] between the taught turn and a path's that still counts as the
#: same configuration (anything larger: the taught joints are off by a fraction of a turn).
TURN_RESIDUAL_TOLERANCE = 0.5

#: A state of :func:`choose`'s dynamic programme: (cost, turn [rad], back), ``back`` the state it
#: came from as (gap, cost, turn) at the stretch before, None at the first stretch.
_Entry = tuple[float, float, tuple[int, float, float] | None]


@dataclass(frozen=True)
class Obstacles:
    """The forbidden cart intervals at each constraint sample of one segment.

    Attributes:
        times: Constraint sample times [s] (M,).
        lower, upper: Open forbidden intervals [m] (M, K); NaN where a column has none.
        causes: The reason each column stands for (K,): ``start-inside``-like geometric
            reasons are derived from it (the shoulder's cylinder is Reason.CROSSING's cause).
        rail: Cart travel [m].
    """

    times: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    causes: tuple[Reason, ...]
    rail: tuple[float, float]

    def blocked(self, k: int, x: float) -> Reason | None:
        """The cause of the interval that holds cart position ``x`` at sample ``k`` (None: free)."""
        lo, hi = self.lower[k], self.upper[k]
        with np.errstate(invalid="ignore"):
            inside = np.flatnonzero((lo < x) & (x < hi))
        if x < self.rail[0] or x > self.rail[1]:
            return Reason.RAIL
        return self.causes[int(inside[0])] if inside.size else None


@dataclass(frozen=True)
class Gaps:
    """The admissible gaps per sample: ``lo[k, g] <= x <= hi[k, g]`` for g < count[k], left to right."""

    lo: np.ndarray
    hi: np.ndarray
    count: np.ndarray

    def holding(self, k: int, x: float) -> int:
        """Index of the gap of sample ``k`` that holds ``x`` (-1: none)."""
        n = int(self.count[k])
        inside = np.flatnonzero((self.lo[k, :n] <= x) & (x <= self.hi[k, :n]))
        return int(inside[0]) if inside.size else -1


def gaps(obstacles: Obstacles) -> Gaps:
    """The rail minus the forbidden intervals, per sample, as sorted disjoint gaps (vectorised).

    With the intervals sorted by their lower ends, gap j runs from what intervals 0..j-1
    cover (at least the rail's start) to interval j's lower end (the rail's end for the
    last); it exists when that is a positive length and interval j exists. The work is
    done with the intervals as rows (K, M), so that every step runs along the samples.
    """
    lo_r, hi_r = obstacles.rail
    lower, upper = np.ascontiguousarray(obstacles.lower.T), np.ascontiguousarray(obstacles.upper.T)
    present = ~np.isnan(lower)
    low = np.where(present, np.clip(lower, lo_r, hi_r), np.inf)
    high = np.where(present, np.clip(upper, lo_r, hi_r), -np.inf)
    low, high = _sorted_by_low(low, high)
    k, rows = low.shape
    cover = np.empty((k + 1, rows))  # row by row: numpy's accumulate along rows is slow
    cover[0] = lo_r
    for i in range(k):
        np.maximum(cover[i], high[i], out=cover[i + 1])
    ends = np.empty((k + 1, rows))
    ends[:k], ends[k] = low, hi_r
    keep = ends > cover
    keep[:k] &= np.isfinite(low)
    rank = np.empty((k + 1, rows), dtype=np.int64)
    np.subtract(keep[0], 1, out=rank[0], dtype=np.int64)
    for i in range(k):
        np.add(rank[i], keep[i + 1], out=rank[i + 1])
    count = rank[-1] + 1
    width = max(int(count.max(initial=0)), 1)
    g_lo = np.full((rows, width), np.nan)
    g_hi = np.full((rows, width), np.nan)
    c, r = np.nonzero(keep)
    g_lo[r, rank[c, r]] = cover[c, r]
    g_hi[r, rank[c, r]] = ends[c, r]
    return Gaps(g_lo, g_hi, count)


#: Compare-exchange networks (pairs of rows) that sort a few rows, by count; more rows: argsort.
_NETWORKS = {1: (), 2: ((0, 1),), 3: ((0, 1), (1, 2), (0, 1)), 4: ((0, 1), (2, 3), (0, 2), (1, 3), (1, 2))}


def _sorted_by_low(low: np.ndarray, high: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The intervals (rows of ``low``, ``high``, (K, M)) of every sample sorted by their lower ends
    (ties in any order: they leave the gaps the same)."""
    network = _NETWORKS.get(len(low))
    if network is None:
        order = np.argsort(low, axis=0)
        return np.take_along_axis(low, order, axis=0), np.take_along_axis(high, order, axis=0)
    low, high = low.copy(), high.copy()
    for i, j in network:
        swap = low[i] > low[j]
        low[i], low[j] = np.where(swap, low[j], low[i]), np.where(swap, low[i], low[j])
        high[i], high[j] = np.where(swap, high[j], high[i]), np.where(swap, high[i], high[j])
    return low, high


@dataclass(frozen=True)
class Choice:
    """The gap the cart keeps to at every sample, or why there is none.

    Attributes:
        lo, hi: The corridor [m] per sample (NaN when not ``found``).
        found: Whether a gap sequence joins the taught ends with the taught turn.
        reason: When not found, the reason (CROSSING-like walls take their obstacle's cause;
            WINDING when the ends are joined but not with the taught turn).
        detail: Evidence when not found.
        turns: Extra whole turns the joining sequences would give instead (for hints).
        time: The sample time [s] the evidence refers to, or None.
    """

    lo: np.ndarray
    hi: np.ndarray
    found: bool
    reason: Reason | None = None
    detail: str = ""
    turns: tuple[int, ...] = ()
    time: float | None = None


def choose(obstacles: Obstacles, cart_start: float, cart_end: float, angle, taught_turn: float,
           turns: int | None = None, excluded: frozenset[tuple[int, int]] = frozenset()) -> Choice:
    """The cheapest gap sequence from ``cart_start`` to ``cart_end`` whose turn is ``taught_turn``.

    Args:
        angle: ``angle(k, x)`` -> joint 1's wrapped angle [rad] at samples k for cart positions
            x (arrays), along which the turn of a sequence is measured.
        taught_turn: Joint 1's change [rad] from the segment's start to its end that the taught
            joints imply (unwrapped).
        turns: Whole turns to add to the taught one (to explore alternatives for hints).
        excluded: (sample, gap) pairs not to use (a gap too narrow for the cart's speed).

    The cost of a sequence is how far the linear-in-time law has to be pushed into it:
    Σ distance² · Δt over the samples.
    """
    g = gaps(obstacles)
    t = obstacles.times
    m = len(t)
    nan = np.full(m, np.nan)
    k0, k1 = 0, m - 1
    start, end = g.holding(k0, cart_start), g.holding(k1, cart_end)
    if start < 0 or end < 0:  # the callers check the ends first; this is the fallback
        k, x = (k0, cart_start) if start < 0 else (k1, cart_end)
        cause = obstacles.blocked(k, x) or Reason.RAIL
        return Choice(nan, nan, False, cause, f"the taught cart position {say(x, 'length', '.4f')} is not admissible",
                      (), float(t[k]))
    empty = np.flatnonzero(g.count == 0)
    if empty.size:
        k = int(empty[0])
        cause = _disconnecting(obstacles, cart_start, cart_end) or _cover_cause(obstacles, k)
        if cause == Reason.CROSSING:  # the cylinder alone covers the rail there
            cause = Reason.RAIL
        return Choice(nan, nan, False, cause,
                      f"at t = {t[k]:.3f} s no cart position on the rail {say_span(*obstacles.rail)} is admissible",
                      (), float(t[k]))
    # -- stretches: where the gaps of consecutive samples pair one to one, in order -------
    w = g.lo.shape[1]
    g_lo, g_hi = np.ascontiguousarray(g.lo.T), np.ascontiguousarray(g.hi.T)  # (w, M): comparisons run along the samples
    lo_a, hi_a, lo_b, hi_b = g_lo[:, :-1], g_hi[:, :-1], g_lo[:, 1:], g_hi[:, 1:]
    with np.errstate(invalid="ignore"):
        # overlap[i, j, k]: gap i of sample k overlaps gap j of sample k+1
        overlap = (np.maximum(lo_a[:, None, :], lo_b[None, :, :]) <= np.minimum(hi_a[:, None, :], hi_b[None, :, :]))
    used = np.arange(w)[:, None] < g.count[None, :-1]  # (w, M - 1): gap i exists at sample k
    same = (g.count[:-1] == g.count[1:]) & np.all(overlap.sum(axis=1) == used, axis=0)
    same &= np.all(np.diagonal(overlap, axis1=0, axis2=1).T | ~used, axis=0)
    breaks = np.flatnonzero(~same)  # between sample k and k+1 the structure changes
    bounds_ = np.concatenate(([0], breaks + 1, [m]))
    stretches = [(int(a), int(b) - 1) for a, b in zip(bounds_[:-1], bounds_[1:])]
    # -- per stretch and gap: representative law, its cost and turn --------------------
    linear = np.interp(t, [t[0], t[-1]], [cart_start, cart_end])
    dt = np.diff(t, prepend=t[0])
    nodes = []  # per stretch: list of (x_rep (len,), cost, turn)
    for a, b in stretches:
        per = []
        for gi in range(int(g.count[a])):
            lo, hi = g.lo[a:b + 1, gi], g.hi[a:b + 1, gi]
            x = np.clip(linear[a:b + 1], lo, hi)  # the linear law pushed into the gap
            if a == 0:
                x[0] = cart_start
            if b == m - 1:
                x[-1] = cart_end
            cost = float(np.sum((x - linear[a:b + 1]) ** 2 * dt[a:b + 1]))
            if excluded and any((k, gi) in excluded for k in range(a, b + 1)):
                cost = math.inf
            per.append((x, cost))
        nodes.append(per)
    reps = [[x for x, _ in per] for per in nodes]
    # turn inside each node, and across each transition, measured by ``angle``
    pieces = [(a, b, x) for (a, b), per in zip(stretches, reps) for x in per]  # one call of ``angle`` for all
    turned = _wrap(np.diff(angle(np.concatenate([np.arange(a, b + 1) for a, b, _ in pieces]),
                                 np.concatenate([x for _, _, x in pieces]))))
    starts = np.cumsum([0] + [b + 1 - a for a, b, _ in pieces])
    sums = iter(float(np.sum(turned[s:e - 1])) for s, e in zip(starts[:-1], starts[1:]))
    inside = [[next(sums) for _ in per] for per in reps]
    # -- dynamic programme over stretches: state (gap, whole turns relative to the first) -----
    best: list[dict[int, dict[int, _Entry]]] = [dict() for _ in stretches]
    best[0][start] = {0: (nodes[0][start][1], inside[0][start], None)}
    ref: list[dict[int, float]] = [dict() for _ in stretches]
    ref[0][start] = inside[0][start]
    for s_i in range(1, len(stretches)):
        k = stretches[s_i][0] - 1  # transition from sample k (stretch s_i - 1's last) to k + 1
        for gi_prev, entries in best[s_i - 1].items():
            x_prev = reps[s_i - 1][gi_prev][-1]
            for gi in range(int(g.count[k + 1])):
                if not overlap[gi_prev, gi, k] or not math.isfinite(nodes[s_i][gi][1]):
                    continue
                x_next = reps[s_i][gi][0]
                step = float(_wrap(angle(np.array([k + 1]), np.array([x_next]))[0]
                                   - angle(np.array([k]), np.array([x_prev]))[0]))
                for cost, turn, _back in entries.values():
                    total = turn + step + inside[s_i][gi]
                    if gi not in ref[s_i]:
                        ref[s_i][gi] = total
                    key = int(round((total - ref[s_i][gi]) / (2 * math.pi)))
                    c = cost + nodes[s_i][gi][1]
                    slot = best[s_i].setdefault(gi, {})
                    if key not in slot or c < slot[key][0]:
                        slot[key] = (c, total, (gi_prev, cost, turn))
    final = best[-1].get(end, {})
    if not final:
        k, cause = _wall(obstacles, g, stretches, best, end)
        cause = _disconnecting(obstacles, cart_start, cart_end) or cause
        return Choice(nan, nan, False, cause,
                      f"no admissible cart law joins the taught cart positions {say(cart_start, 'length', '.4f')} and "
                      f"{say(cart_end, 'length', '.4f')}: at t = {t[k]:.3f} s the {_cause_name(cause)} stands "
                      "between them", (), float(t[k]))
    want = taught_turn + (0.0 if turns is None else 2 * math.pi * turns)
    options = sorted((abs(turn - want), cost, turn, key) for key, (cost, turn, _b) in final.items())
    miss, cost, turn, key = options[0]
    reachable = tuple(sorted({int(round((tu - taught_turn) / (2 * math.pi))) for _, _, tu, _ in options}))
    if miss > TURN_RESIDUAL_TOLERANCE:
        whole = min(abs(math.remainder(tu - want, 2 * math.pi)) for _, _, tu, _ in options)
        if whole > TURN_RESIDUAL_TOLERANCE:
            detail = (f"the taught joints turn joint 1 {math.degrees(whole):.0f} deg away from any whole number of "
                      "turns the admissible cart laws give")
        else:
            need = int(round((want - turn) / (2 * math.pi)))
            detail = (f"the taught joints need joint 1 to turn {need:+d} more time(s) than any admissible cart law "
                      f"allows (the laws give {', '.join(f'{w:+d}' for w in reachable)} extra turns)")
        return Choice(nan, nan, False, Reason.WINDING, detail, reachable)
    # -- back-track the chosen sequence -------------------------------------------------
    chosen = [end]
    entry = final[key]
    for s_i in range(len(stretches) - 1, 0, -1):
        back = entry[2]
        assert back is not None  # every state after the first stretch's came from one before it
        gi_prev, cost_prev, turn_prev = back
        chosen.append(gi_prev)
        entry = next(e for e in best[s_i - 1][gi_prev].values() if e[0] == cost_prev and e[1] == turn_prev)
    chosen.reverse()
    lo, hi = np.empty(m), np.empty(m)
    for (a, b), gi in zip(stretches, chosen):
        lo[a:b + 1], hi[a:b + 1] = g.lo[a:b + 1, gi], g.hi[a:b + 1, gi]
    return Choice(lo, hi, True, turns=reachable)


def connected(obstacles: Obstacles, cart_start: float, cart_end: float) -> bool:
    """Whether some gap sequence joins ``cart_start`` at the first sample to ``cart_end`` at the last."""
    g = gaps(obstacles)
    start, end = g.holding(0, cart_start), g.holding(len(g.count) - 1, cart_end)
    if start < 0 or end < 0 or np.any(g.count == 0):
        return False
    reach = np.zeros(g.lo.shape[1], bool)
    reach[start] = True
    with np.errstate(invalid="ignore"):
        for k in range(len(g.count) - 1):
            lo = np.maximum(g.lo[k][:, None], g.lo[k + 1][None, :])
            hi = np.minimum(g.hi[k][:, None], g.hi[k + 1][None, :])
            reach = np.any(reach[:, None] & (lo <= hi), axis=0)
            if not reach.any():
                return False
    return bool(reach[end])


def _disconnecting(obstacles: Obstacles, cart_start: float, cart_end: float) -> Reason | None:
    """The cause whose obstacles, added to those of the causes before it (in precedence order),
    first separate the two taught cart positions: what the operator has to relax."""
    order = sorted(set(obstacles.causes), key=lambda r: r.precedence)
    for n in range(1, len(order) + 1):
        keep = [i for i, c in enumerate(obstacles.causes) if c in order[:n]]
        subset = Obstacles(obstacles.times, obstacles.lower[:, keep], obstacles.upper[:, keep],
                           tuple(obstacles.causes[i] for i in keep), obstacles.rail)
        if not connected(subset, cart_start, cart_end):
            return order[n - 1]
    return None


def _wrap(a):
    """Angles [rad] wrapped to (-π, π]."""
    return np.angle(np.exp(1j * np.asarray(a, dtype=float)))


def _cover_cause(obstacles: Obstacles, k: int) -> Reason:
    """The cause of the widest interval at sample ``k`` (what takes the most of the rail)."""
    lo, hi = obstacles.lower[k], obstacles.upper[k]
    width = np.where(np.isnan(lo), -np.inf, np.minimum(hi, obstacles.rail[1]) - np.maximum(lo, obstacles.rail[0]))
    cause = obstacles.causes[int(np.argmax(width))]
    return Reason.RAIL if cause == Reason.CROSSING else cause


def _wall(obstacles: Obstacles, g: Gaps, stretches, best, end: int) -> tuple[int, Reason]:
    """Where the gaps reachable from the start stop short of the end's, and what stands there."""
    last = max(i for i, slot in enumerate(best) if slot)
    a, b = stretches[last]
    k = b
    reached = sorted(best[last])
    # the obstacle just above or below the reached gaps at sample k, towards the end position
    target = 0.5 * (g.lo[-1, end] + g.hi[-1, end])
    gi = reached[-1] if target > g.hi[k, reached[-1]] else reached[0]
    x = g.hi[k, gi] if target > g.hi[k, gi] else g.lo[k, gi]
    eps = 1e-9 * max(1.0, abs(x))
    cause = obstacles.blocked(k, x + eps if target > x else x - eps) or Reason.RAIL
    return k, cause


def _cause_name(cause: Reason) -> str:
    return {Reason.CROSSING: "singular region around joint 1's axis", Reason.REACH: "arm's reach limit",
            Reason.WRIST: "wrist band", Reason.ELBOW: "elbow band"}.get(cause, str(cause))
