"""Which way round the flange a planar base goes: free directions, their lifts, the taught class.

Seen from the flange (ρ = P_xy - axis_xy, the flange relative to joint 1's axis with the
carriage moved by c, so ρ = centre - c with centre = P_xy - axis_xy at c = 0), the base must
keep ρ outside a fixed disk (radius r_C + margin; for UR arms also the wrist centre's disk,
radius d4, offset by W - P, which holds ρ's origin too) and inside the box of axis travel,
which moves with the flange: B(t) = centre(t) - box.

Both disks hold the origin, so their union U is star-shaped about it: every ray from the
origin leaves U once, at :func:`exit_radius`. Along the ray of direction θ the admissible ρ
form one interval, from max(entry into B, exit from U) to the exit from B, so the admissible
set at one instant is described by its *free directions*: the θ whose ray meets B outside U,
a union of arcs (:func:`free_arcs`; all of the circle when U lies inside B). Where the
arcs of consecutive samples overlap the base can turn from one to the other; a path is
known up to homotopy by the arcs it keeps to and by its *lift*, the unwrapped angle of ρ
(how many times it has wound round the flange).

The homotopy classes of a segment are labelled by the integer n in

    unwrapped change of ρ's angle = wrap(θ_end - θ_start) + 2π n,

n = 0 the direct way. :func:`reachable` propagates the lifted arcs forward over the samples
(a dynamic programme whose state is (arc, lift), changed only where the arcs split, merge,
appear or vanish: elsewhere nothing can change), and gives the classes the box allows;
:func:`corridor` intersects it with the same propagation backwards from the end of one class:
the lifted directions a law of that class keeps to at every sample.

Joint 1's angle is the angle of the wrist centre about the axis plus a term of its distance
alone (q1 = φ + asin(d4 / r) on shoulder branch 0), so along a class its turn is fixed, and
the classes differ by whole turns of joint 1: the taught joint 1 picks the class.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: Classes considered on either side of the direct one (more turns round the flange than this
#: are never a taught configuration's).
MAX_TURNS = 3
#: Lift window (columns of the programme's state) beyond MAX_TURNS: representation shifts.
_PAD = 2
#: Angles [rad] closer than this count as one candidate boundary.
_ANGLE_EPS = 1e-12
TWO_PI = 2.0 * math.pi


@dataclass(frozen=True)
class Arcs:
    """Free directions per sample: arc g of sample k is ``lo[k, g] <= θ <= hi[k, g]`` [rad],
    lo in [-π, π), hi - lo < 2π, for g < count[k]; ``full[k]``: every direction is free (one
    arc, [-π, π])."""

    lo: np.ndarray
    hi: np.ndarray
    count: np.ndarray
    full: np.ndarray

    def holding(self, k: int, theta: float) -> tuple[int, float]:
        """(arc, θ lifted into that arc's representation) of direction ``theta`` [rad] at sample k; (-1, nan)
        when no arc holds it (within 1e-9 rad)."""
        for g in range(int(self.count[k])):
            lo, hi = float(self.lo[k, g]), float(self.hi[k, g])
            lifted = lo + (theta - lo) % TWO_PI
            if lifted <= hi + 1e-9:
                return g, min(lifted, hi)
            if lifted >= lo + TWO_PI - 1e-9:  # just below lo
                return g, lo
        return -1, math.nan


def ray_box(lo: np.ndarray, hi: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Entry and exit distances [m] of the rays r·u (r >= 0, u (M, J, 2) unit) through boxes lo <= ρ <= hi
    ((M, 2) each); entry > exit where the ray misses the box."""
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / u
        a = (lo[:, None, :] - 0.0) * inv
        b = (hi[:, None, :] - 0.0) * inv
        near = np.fmin(a, b)
        far = np.fmax(a, b)
    # a component of u that is zero: the ray is inside that slab iff 0 lies in it
    zero = u == 0.0
    inside = (lo[:, None, :] <= 0.0) & (0.0 <= hi[:, None, :])
    near = np.where(zero, np.where(inside, -np.inf, np.inf), near)
    far = np.where(zero, np.where(inside, np.inf, -np.inf), far)
    entry = np.maximum(np.max(near, axis=2), 0.0)
    return entry, np.min(far, axis=2)


def exit_radius(u: np.ndarray, radius: np.ndarray, offset: np.ndarray, offset_radius: np.ndarray) -> np.ndarray:
    """Where the rays r·u (u (M, J, 2) unit) leave the union of the disk |ρ| <= radius and the disk
    |ρ - offset| <= offset_radius (both (M,) radii, offset (M, 2); the second holds the origin)."""
    proj = np.einsum("mjc,mc->mj", u, offset)
    disc = proj**2 - np.sum(offset**2, axis=1)[:, None] + offset_radius[:, None] ** 2
    second = np.where(offset_radius[:, None] > 0.0, proj + np.sqrt(np.maximum(disc, 0.0)), 0.0)
    return np.maximum(radius[:, None], second)


def _circle_edge_angles(lo: np.ndarray, hi: np.ndarray, centre: np.ndarray, radius: np.ndarray) -> np.ndarray:
    """Angles (M, 8) of the points where the circle (centre (M, 2), radius (M,)) crosses the box's edges
    (NaN where it does not)."""
    out = []
    for axis in (0, 1):
        other = 1 - axis
        for side in (lo, hi):
            d = side[:, axis] - centre[:, axis]
            half = np.sqrt(np.where(radius**2 - d**2 >= 0.0, radius**2 - d**2, np.nan))
            for sign in (-1.0, 1.0):
                v = centre[:, other] + sign * half
                ok = (v >= lo[:, other]) & (v <= hi[:, other])
                point = np.empty((len(d), 2))
                point[:, axis] = side[:, axis]
                point[:, other] = v
                out.append(np.where(ok, np.arctan2(point[:, 1], point[:, 0]), np.nan))
    return np.column_stack(out)


def free_arcs(lo: np.ndarray, hi: np.ndarray, radius: np.ndarray, offset: np.ndarray | None = None,
              offset_radius: np.ndarray | None = None) -> Arcs:
    """The free directions of the boxes lo <= ρ <= hi ((M, 2) [m]) outside the union of the disk
    |ρ| <= radius (M,) and, when given, the disk |ρ - offset| <= offset_radius.

    The boundary of a free arc is the direction of a box corner or of a point where a circle
    crosses a box edge (where the ray's exit from the box meets the exit from the union):
    these candidates are sorted, and each gap between neighbours is free or not as its
    middle direction is (exact, vectorised).
    """
    m = len(lo)
    if offset is None:
        offset, offset_radius = np.zeros((m, 2)), np.zeros(m)
    elif offset_radius is None:
        raise ValueError("free_arcs: an offset disk needs its offset_radius")
    corners = np.column_stack([np.arctan2(y[:, 1], x[:, 0]) for x in (lo, hi) for y in (lo, hi)])
    cand = [corners, _circle_edge_angles(lo, hi, np.zeros((m, 2)), radius)]
    if np.any(offset_radius > 0.0):
        cand.append(_circle_edge_angles(lo, hi, offset, np.where(offset_radius > 0.0, offset_radius, np.nan)))
    c = np.sort(np.column_stack(cand), axis=1)  # NaN last
    dup = np.zeros_like(c, bool)
    dup[:, 1:] = ~(np.diff(c, axis=1) > _ANGLE_EPS)
    c = np.sort(np.where(dup, np.nan, c), axis=1)
    valid = ~np.isnan(c)
    nv = valid.sum(axis=1)
    j = np.arange(c.shape[1])
    nxt = np.where(j[None, :] + 1 < nv[:, None], np.roll(c, -1, axis=1), c[:, :1] + TWO_PI)
    mid = 0.5 * (c + nxt)
    u = np.stack([np.cos(mid), np.sin(mid)], axis=2)
    u = np.where(valid[:, :, None], u, 1.0)
    entry, leave = ray_box(lo, hi, u)
    free = valid & (leave > np.maximum(entry, exit_radius(u, radius, offset, offset_radius)))
    full = free.sum(axis=1) == nv
    # rotate each row so that its first gap is not free: runs then do not wrap
    first_blocked = np.argmax(valid & ~free, axis=1)
    order = np.where(j[None, :] < nv[:, None], (j[None, :] + first_blocked[:, None]) % np.maximum(nv, 1)[:, None],
                     j[None, :])
    wrapped = (j[None, :] + first_blocked[:, None]) >= nv[:, None]
    c_r = np.take_along_axis(c, order, axis=1) + np.where(wrapped & (j[None, :] < nv[:, None]), TWO_PI, 0.0)
    n_r = np.take_along_axis(nxt, order, axis=1) + np.where(wrapped & (j[None, :] < nv[:, None]), TWO_PI, 0.0)
    f_r = np.take_along_axis(free, order, axis=1) & ~full[:, None]
    prev = np.zeros_like(f_r)
    prev[:, 1:] = f_r[:, :-1]
    after = np.zeros_like(f_r)
    after[:, :-1] = f_r[:, 1:]
    starts, ends = f_r & ~prev, f_r & ~after
    count = np.where(full, 1, starts.sum(axis=1))
    width = max(int(count.max(initial=0)), 1)
    a_lo = np.full((m, width), np.nan)
    a_hi = np.full((m, width), np.nan)
    rs, cs = np.nonzero(starts)
    re, ce = np.nonzero(ends)
    rank = (np.cumsum(starts, axis=1) - 1)[rs, cs]
    low = c_r[rs, cs]
    high = n_r[re, ce]
    shift = TWO_PI * np.floor((low + math.pi) / TWO_PI)
    a_lo[rs, rank] = low - shift
    a_hi[rs, rank] = high - shift
    a_lo[full, 0], a_hi[full, 0] = -math.pi, math.pi
    # sort each sample's arcs by their lower end
    key = np.where(np.isnan(a_lo), np.inf, a_lo)
    idx = np.argsort(key, axis=1)
    return Arcs(np.take_along_axis(a_lo, idx, axis=1), np.take_along_axis(a_hi, idx, axis=1), count, full)


# -- the lifted programme ---------------------------------------------------------------------


def _overlaps(arcs: Arcs) -> np.ndarray:
    """overlap[k, i, j, s]: arc i of sample k meets arc j of sample k + 1 lifted by 2π(s - 1)."""
    lo_a, hi_a = arcs.lo[:-1, :, None, None], arcs.hi[:-1, :, None, None]
    shift = TWO_PI * (np.arange(3) - 1.0)
    lo_b = arcs.lo[1:, None, :, None] + shift
    hi_b = arcs.hi[1:, None, :, None] + shift
    with np.errstate(invalid="ignore"):
        return np.maximum(lo_a, lo_b) <= np.minimum(hi_a, hi_b)


@dataclass(frozen=True)
class Lifts:
    """A propagation of lifted arcs: per stretch of samples where nothing changes, which (arc, lift)
    are reached. ``states[s][g, w]``: arc g lifted by 2π(w - W), W = MAX_TURNS + _PAD."""

    stretch: np.ndarray
    states: tuple[np.ndarray, ...]


def _stretches(arcs: Arcs, overlap: np.ndarray) -> np.ndarray:
    """Per sample its stretch index: consecutive samples whose arcs pair one to one, in order, unlifted."""
    k = overlap.shape[1]
    present = np.arange(k)[None, :] < arcs.count[:-1, None]
    diag = np.diagonal(overlap[..., 1], axis1=1, axis2=2)
    total = overlap.sum(axis=(2, 3))
    same = (arcs.count[:-1] == arcs.count[1:]) & np.all(~present | (diag & (total == 1)), axis=1)
    same |= arcs.full[:-1] & arcs.full[1:]
    return np.concatenate(([0], np.cumsum(~same)))


def _propagate(arcs: Arcs, overlap: np.ndarray, stretch: np.ndarray, start: np.ndarray, backward: bool) -> Lifts:
    count = int(stretch[-1]) + 1
    firsts = np.searchsorted(stretch, np.arange(count))
    lasts = np.searchsorted(stretch, np.arange(count), side="right") - 1
    states: list[np.ndarray | None] = [None] * count
    order = range(count - 1, -1, -1) if backward else range(count)
    state = start.copy()
    for n_done, s in enumerate(order):
        if n_done:
            if backward:  # from the first sample of stretch s + 1 back to the last of s
                k = int(lasts[s])
                ov = overlap[k]  # (i at k, j at k + 1, shift)
                new = np.zeros_like(state)
                for sh in range(3):  # arc j lifted by w' at k + 1 meets arc i lifted by w' - (sh - 1) at k
                    m = ov[:, :, sh].astype(np.uint8)
                    moved = (m @ state.astype(np.uint8)) > 0
                    d = sh - 1
                    if d > 0:
                        new[:, :-d] |= moved[:, d:]
                    elif d < 0:
                        new[:, -d:] |= moved[:, :d]
                    else:
                        new |= moved
            else:
                k = int(firsts[s]) - 1
                ov = overlap[k]
                new = np.zeros_like(state)
                for sh in range(3):
                    m = ov[:, :, sh].T.astype(np.uint8)  # (j, i)
                    moved = (m @ state.astype(np.uint8)) > 0
                    d = sh - 1
                    if d > 0:
                        new[:, d:] |= moved[:, :-d]
                    elif d < 0:
                        new[:, :d] |= moved[:, -d:]
                    else:
                        new |= moved
            state = new
        k = int(firsts[s])
        state[int(arcs.count[k]):] = False
        if arcs.full[k] and state[0].any():
            state[0] = True
        states[s] = state.copy()
    return Lifts(stretch, tuple(states))  # type: ignore[arg-type]


@dataclass(frozen=True)
class Classes:
    """The homotopy classes of one segment that the box allows.

    Attributes:
        arcs: The free directions per sample.
        theta_start, theta_end: ρ's angle [rad] at the taught ends, in their arcs' representation.
        start_arc, end_arc: The arcs that hold them at the first and the last sample.
        direct: wrap(θ_end - θ_start) [rad]: the lift of class 0.
        turns: The classes n (|n| <= MAX_TURNS) that join the taught ends.
        stuck: When no class joins the ends: the first sample the paths from the start cannot pass
            (the last sample when they reach it but not the end's direction); else None.
    """

    arcs: Arcs
    theta_start: float
    theta_end: float
    start_arc: int
    end_arc: int
    direct: float
    turns: tuple[int, ...]
    stuck: int | None
    _overlap: np.ndarray
    _forward: Lifts

    def lift(self, n: int) -> float:
        """ρ's unwrapped angle change [rad] along class n."""
        return self.direct + TWO_PI * n

    def _column(self, n: int) -> int:
        """The lift column at the end sample of class n."""
        w = MAX_TURNS + _PAD
        return w + int(round((self.direct + TWO_PI * n - (self.theta_end - self.theta_start)) / TWO_PI))


def classes(arcs: Arcs, theta_start: float, theta_end: float) -> Classes | None:
    """The classes joining direction ``theta_start`` at the first sample to ``theta_end`` at the last
    (angles of ρ [rad]); None when a taught end's direction is not free."""
    s_arc, s_theta = arcs.holding(0, theta_start)
    e_arc, e_theta = arcs.holding(len(arcs.count) - 1, theta_end)
    if s_arc < 0 or e_arc < 0:
        return None
    overlap = _overlaps(arcs)
    stretch = _stretches(arcs, overlap)
    w = MAX_TURNS + _PAD
    k_arcs = arcs.lo.shape[1]
    start = np.zeros((k_arcs, 2 * w + 1), bool)
    start[s_arc, w] = True
    forward = _propagate(arcs, overlap, stretch, start, backward=False)
    end_state = forward.states[-1][e_arc]
    direct = math.remainder(theta_end - theta_start, TWO_PI)
    turns = []
    for n in range(-MAX_TURNS, MAX_TURNS + 1):
        col = w + int(round((direct + TWO_PI * n - (e_theta - s_theta)) / TWO_PI))
        if 0 <= col < len(end_state) and end_state[col]:
            turns.append(n)
    stuck = None
    if not turns:
        dead = [s for s, state in enumerate(forward.states) if not state.any()]
        stuck = int(np.searchsorted(stretch, dead[0])) if dead else len(arcs.count) - 1
    return Classes(arcs, s_theta, e_theta, s_arc, e_arc, direct, tuple(turns), stuck, overlap, forward)


def corridor(cls: Classes, n: int, guide: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The lifted directions [rad] (lo, hi) per sample that a law of class ``n`` keeps to, in the lift that
    starts at θ_start (-inf, inf where every direction is free).

    The (arc, lift) pairs both reached from the start and leading to the end of class n; from one
    stretch to the next the pair kept is one that meets the previous (there is always one: the
    previous leads to the end), the nearest to ``guide`` (the lifted angle [rad] a law would
    like to have, per sample).
    """
    arcs = cls.arcs
    w = MAX_TURNS + _PAD
    end = np.zeros_like(cls._forward.states[-1])
    end[cls.end_arc, cls._column(n)] = True
    backward = _propagate(arcs, cls._overlap, cls._forward.stretch, end, backward=True)
    m = len(arcs.count)
    lo, hi = np.full(m, -np.inf), np.full(m, np.inf)
    stretch = cls._forward.stretch
    chosen: tuple[int, int] | None = (cls.start_arc, w)
    for s, (f, b) in enumerate(zip(cls._forward.states, backward.states)):
        idx = np.flatnonzero(stretch == s)
        allowed = f & b
        if s and chosen is not None:  # keep to pairs that meet the previous one
            g0, w0 = chosen
            meets = np.zeros_like(allowed)
            ov = cls._overlap[idx[0] - 1, g0]  # (j, shift)
            for sh in range(3):
                col = w0 + sh - 1
                if 0 <= col < allowed.shape[1]:
                    meets[:, col] |= ov[:, sh]
            allowed &= meets
        gs, ws = np.nonzero(allowed)
        if gs.size == 0:
            raise ValueError(f"class {n} does not join the taught ends")
        if arcs.full[idx[0]]:
            chosen = None  # every direction: the next stretch may take any pair of the class
            continue
        shift = TWO_PI * (ws - w)
        a = arcs.lo[idx[0], gs] + shift
        b_ = arcs.hi[idx[0], gs] + shift
        target = float(guide[idx[0]])
        pick = int(np.argmin(np.maximum(0.0, np.maximum(a - target, target - b_))))
        chosen = (int(gs[pick]), int(ws[pick]))
        lift = TWO_PI * (chosen[1] - w)
        lo[idx] = arcs.lo[idx, chosen[0]] + lift
        hi[idx] = arcs.hi[idx, chosen[0]] + lift
    return lo, hi
