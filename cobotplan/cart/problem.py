"""The cart-law stage's one problem type and one result type.

Every method (:mod:`.linear`, :mod:`.variational`, :mod:`.corridor`, :mod:`.redundant`)
answers the same call, ``solve(problem)``, with a :class:`CartLaw`: per segment its
samples, or the :class:`~cobotplan.findings.Finding` that says why it has none. The
corridor plans the whole program at once (the cart's speed is continuous across the
waypoints); the paper's methods plan segment by segment (:meth:`CartProblem.segment`).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ..findings import Finding
from ..motion import SegmentMotion
from ..options import Guess
from ..robot import Robot
from .region import Region, assess, assess_ends, constraint_times, region
from .spline import HermiteSpline, PlanarSpline

#: The least cart speed [m/s] the corridor pads its samples for without a limit (:meth:`CartProblem.pad_speed`).
PAD_SPEED_FLOOR = 0.05
#: How much farther [m] a speed limit must let the cart move between two samples than the flange's bound
#: before a refused program is planned again ``loose`` (a few mm pad the samples by micrometres).
LOOSE_CHORD = 0.01


@dataclass(frozen=True, eq=False)
class LawRows:
    """Rows ``lo <= Σ_axis first[axis] * c_axis(t_first) + second[axis] * c_axis(t_second) <= hi`` on a
    cart law c(t) (x, then y on two axes), each on its values at two times of one segment (the corridor
    keeps them beside its own; :mod:`cobotplan.speeds` builds them to keep the arm's joint speeds within
    their limits).

    Attributes:
        times: Per row, its two times (rows, 2) [s], the second not before the first.
        weights: Per row, the weights of each axis's value at them (rows, 2, axes): ``weights[i, side, axis]``.
        lo, hi: The rows' bounds (any unit; each row is scaled before it is solved).
    """

    times: np.ndarray
    weights: np.ndarray
    lo: np.ndarray
    hi: np.ndarray


@dataclass(frozen=True, eq=False)
class SegmentProblem:
    """One segment's share of a :class:`CartProblem` (what the paper's per-segment methods need).

    Attributes:
        robot, rail, max_velocity, max_acceleration, clearance, alpha, guess: as the program's.
        motion: The segment's sampled flange motion law.
        keep: Clearance [m] the law aims to keep at the rows (>= ``clearance``).
        turns: Extra whole turns of joint 1 to realise instead of the taught ones, or None.
    """

    robot: Robot
    motion: SegmentMotion
    rail: tuple[float, float]
    max_velocity: float | None
    max_acceleration: float | None
    clearance: float
    alpha: float = 0.01
    guess: Guess = Guess.ADMISSIBLE
    keep: float | None = None
    turns: int | None = None

    @property
    def cart_start(self) -> float:
        """Taught q0 (cart x) at the segment's start [m]."""
        return float(self.motion.q_start[0])

    @property
    def cart_end(self) -> float:
        """Taught q0 (cart x) at the segment's end [m]."""
        return float(self.motion.q_end[0])

    @property
    def keep_radius(self) -> float:
        """The clearance to keep at the rows [m] (``keep``, at least ``clearance``)."""
        return self.clearance if self.keep is None else max(self.keep, self.clearance)

    @cached_property
    def region(self) -> Region:
        """The region λ±(t) for r_C + margin at the segment's samples."""
        return region(self.motion, self.robot.axis_xy, self.clearance)

    def replace(self, **changes) -> SegmentProblem:
        """A copy with ``changes`` (e.g. ``guess=``)."""
        return dataclasses.replace(self, **changes)


@dataclass(frozen=True, eq=False)
class CartProblem:
    """The whole program's cart-law problem.

    Attributes:
        robot: The cart-mounted arm.
        motions: Every segment's motion law, in order.
        travel: Per cart axis (x, then y), its travel (lower, upper) [m].
        velocity_limits: Per axis, its speed limit [m/s], or None (no limit).
        acceleration_limits: Per axis, its acceleration limit [m/s²], or None.
        clearance: r_C + margin [m]: every row, and the motion between rows, stays farther
            than this from joint 1's axis.
        alpha: Weight α of the variational functional (7).
        guess: Initial guess of the variational method.
        wrist, elbow: Bands [rad] of the arm's wrist (|sin q5| >= sin wrist) and elbow
            (|sin q3| >= sin elbow) singularities; 0: not constrained.
        keep: Per segment, the clearance [m] the law aims to keep at the rows (>= ``clearance``);
            the planner widens it where the arm's joints turn too fast near the axis.
        turns: Per segment, extra whole turns of joint 1 to realise instead of the taught
            ones (None: the taught ones); to explore alternatives for hints.
        rows: Per segment, further rows its law keeps (:class:`LawRows`), or None.
        loose: The corridor pads its samples for the cart's motion between them at its speed
            limit (:meth:`pad_speed`); loose, at no more than a generous bound by the flange's
            speed. A limit far above what the motion needs (25 m/s over a 0.02 s sample is half
            a metre) can pad every law away; :func:`.solve` then plans loose, and the corridor's
            check between samples widens the padding where the law moves faster after all.
        explain: A two-axis cart-limits finding names the limit that stops the law (a search of
            convex programs); False: the reason alone (check's hint searches read only it).
    """

    robot: Robot
    motions: tuple[SegmentMotion, ...]
    travel: tuple[tuple[float, float], ...]
    velocity_limits: tuple[float | None, ...]
    acceleration_limits: tuple[float | None, ...]
    clearance: float
    alpha: float = 0.01
    guess: Guess = Guess.ADMISSIBLE
    wrist: float = 0.0
    elbow: float = 0.0
    keep: tuple[float | None, ...] | None = None
    turns: tuple[int | None, ...] | None = None
    rows: tuple[LawRows | None, ...] | None = None
    loose: bool = False
    explain: bool = True

    @property
    def axes(self) -> int:
        """Number of cart axes."""
        return len(self.travel)

    @property
    def rail(self) -> tuple[float, float]:
        """The x axis's travel (lower, upper) [m]: the rail of a one-axis cart."""
        return self.travel[0]

    @property
    def max_velocity(self) -> float | None:
        """The x axis's speed limit [m/s], or None."""
        return self.velocity_limits[0]

    @property
    def max_acceleration(self) -> float | None:
        """The x axis's acceleration limit [m/s²], or None."""
        return self.acceleration_limits[0]

    def segment(self, j: int) -> SegmentProblem:
        """Segment ``j``'s share (0-based index)."""
        return SegmentProblem(self.robot, self.motions[j], self.rail, self.max_velocity, self.max_acceleration,
                              self.clearance, self.alpha, self.guess, None if self.keep is None else self.keep[j],
                              None if self.turns is None else self.turns[j])

    def replace(self, **changes) -> CartProblem:
        """A copy with ``changes`` (e.g. ``keep=``, ``turns=``)."""
        return dataclasses.replace(self, **changes)

    @cached_property
    def flange_steps(self) -> tuple[tuple[float, float], ...]:
        """Per segment, the flange's largest move relative to joint 1's axis between constraint
        samples [m], and their spacing [s]."""
        return tuple((float(np.max(np.hypot(np.diff(r.x_rel), np.diff(r.y_rel)), initial=0.0)),
                      float(t[1] - t[0])) for r, t in zip(self.regions, self.grids))

    def pad_speed(self, j: int, limit: float | None) -> float:
        """The cart's speed [m/s] between segment ``j``'s samples that the corridor pads them for:
        its ``limit``; with no limit (or, ``loose``, a higher one) a generous bound by the flange's,
        its speed relative to the axis and at least :data:`PAD_SPEED_FLOOR`."""
        step, dt = self.flange_steps[j]
        bound = max(step / dt, PAD_SPEED_FLOOR)
        if not limit:
            return bound
        return min(limit, bound) if self.loose else limit

    @property
    def loose_differs(self) -> bool:
        """Whether planning ``loose`` pads a segment's samples for a cart that moves at least
        :data:`LOOSE_CHORD` less between two of them (a speed limit far above the bound)."""
        return any(v and (v - self.pad_speed(j, None)) * self.flange_steps[j][1] >= LOOSE_CHORD
                   for j in range(len(self.motions)) for v in self.velocity_limits)

    @cached_property
    def grids(self) -> tuple[np.ndarray, ...]:
        """Per segment, the constraint sample times [s] (:func:`.region.constraint_times`):
        the planner's own grid, independent of ``planner.step``."""
        return tuple(constraint_times(m) for m in self.motions)

    @cached_property
    def regions(self) -> tuple[Region, ...]:
        """Per segment, the region λ±(t) for r_C + margin on its constraint grid."""
        return tuple(region(m, self.robot.axis_xy, self.clearance, t) for m, t in zip(self.motions, self.grids))

    @cached_property
    def verdicts(self) -> tuple[Finding | None, ...]:
        """Per segment, the paper's unavoidable cases and the rail (:func:`.region.assess`)
        on its constraint grid, or None when it passes them. On two axes only the taught ends
        (:func:`.region.assess_ends` at the taught (x, y)): the crossing and the rail are
        one-axis verdicts, the planar corridor has its own, and the paper's methods are judged
        by their rows."""
        if self.axes > 1:
            return tuple(assess_ends(reg, m.cart_start, m.cart_end, m.index)
                         for m, reg in zip(self.motions, self.regions))
        return tuple(assess(reg, float(m.q_start[0]), float(m.q_end[0]), self.rail, m.index)
                     for m, reg in zip(self.motions, self.regions))


@dataclass(frozen=True)
class SegmentLaw:
    """A segment's cart law at its samples.

    Attributes:
        motion: The segment's motion law (its samples are the law's samples).
        positions: The cart at the samples [m], first and last the taught cart: (n + 1,) on
            one axis, (n + 1, 2) on two (x, y).
        arm: For methods that move the arm themselves (``redundant``): its joints at the
            samples (n + 1, 6) [rad]; None when the arm follows by inverse kinematics.
        arm_error: The largest task error of that motion [m or rad].
        note: Short remark on how it went (solver iterations, damping).
        spline: The continuous law when the method planned one (the corridor: one spline over
            a run of segments, position and speed continuous across their waypoints); None
            for a sampled law, continued by :meth:`at` on its own.
    """

    motion: SegmentMotion
    positions: np.ndarray
    arm: np.ndarray | None = None
    arm_error: float = 0.0
    spline: HermiteSpline | PlanarSpline | None = None
    note: str = ""

    @property
    def times(self) -> np.ndarray:
        return self.motion.times

    def at(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Position [m] and speed [m/s] at any times ``t`` [s] of the segment ((N,) each on one
        axis, (N, 2) on two).

        With a spline, the spline (the taught q0 exactly at the segment's ends). The
        continuous law of a sampled one is the uniform quadratic B-spline whose control
        points are the samples (phantom end points 2x_0 - x_1 and 2x_n - x_(n-1)): the
        piecewise-linear law with each corner rounded off over one step. It passes through
        the taught q0 at both ends, its speed is a convex combination of two adjacent secant
        speeds and its acceleration on each piece is the samples' second difference over
        step², so the discrete bounds on the samples (rail, speed, acceleration, rest) hold
        at every t. At the sample times it differs from the samples by at most
        |x_(i+1) - 2x_i + x_(i-1)| / 8.
        """
        if self.spline is not None:
            t = np.asarray(t, dtype=float)
            value, rate = self.spline.at(t)
            value[t == self.motion.t0], value[t == self.motion.t1] = self.positions[0], self.positions[-1]
            return value, rate
        x = self.positions
        n = len(x) - 1
        t0, h = self.motion.t0, self.motion.dt
        ext = np.concatenate(([2.0 * x[0] - x[1]], x, [2.0 * x[-1] - x[-2]]))
        u = np.clip((np.asarray(t, dtype=float) - t0) / h, 0.0, float(n))
        i = np.clip(np.rint(u).astype(int), 0, n)
        w = u - i
        if x.ndim == 2:  # one column per axis
            w = w[:, None]
        a, b, c = ext[i], ext[i + 1], ext[i + 2]  # control points x_(i-1), x_i, x_(i+1)
        value = 0.5 * (0.5 - w) ** 2 * a + (0.75 - w * w) * b + 0.5 * (0.5 + w) ** 2 * c
        rate = ((0.5 - w) * (b - a) + (0.5 + w) * (c - b)) / h
        return value, rate


@dataclass(frozen=True)
class CartLaw:
    """The cart law x_C(t) [m] of a whole program.

    Attributes:
        method: Name of the method that produced it.
        segments: Per segment, its law, or the finding that says why it has none.
        seconds: Wall time spent computing it [s].
        iterations: Solver iterations (0 for closed-form laws).
        converged: Whether the method's own stopping rule was met.
        note: Short remark on how it went.
    """

    method: str
    segments: tuple[SegmentLaw | Finding, ...]
    seconds: float = 0.0
    iterations: int = 0
    converged: bool = True
    note: str = ""

    @property
    def ok(self) -> bool:
        """Every segment has a law."""
        return not any(isinstance(s, Finding) for s in self.segments)


def segment_by_segment(problem: CartProblem, method: str, law) -> CartLaw:
    """A CartLaw from a per-segment method: ``law(segment_problem)`` -> SegmentLaw | Finding for
    every segment that passes the region's verdicts (the others keep their verdict)."""
    import time

    started = time.perf_counter()
    out: list[SegmentLaw | Finding] = []
    iterations, converged, notes = 0, True, []
    for j in range(len(problem.motions)):
        verdict = problem.verdicts[j]
        if verdict is not None:
            out.append(verdict)
            continue
        found = law(problem.segment(j))
        if isinstance(found, tuple):  # (SegmentLaw, iterations, converged, note)
            found, it, ok, note = found
            iterations, converged = iterations + it, converged and ok
            if note:
                notes.append(note)
        out.append(found)
    return CartLaw(method, tuple(out), time.perf_counter() - started, iterations, converged, "; ".join(notes))
