"""The corridor cart law: one law for the whole program, inside the admissible set, within the limits.

Per segment, on its constraint grid (:func:`.region.constraint_times`, independent of
``planner.step``), the admissible cart positions are the rail minus the flange's
cylinder around joint 1's axis and, for UR arms, the arm's own forbidden intervals (the
reach hole, the wrist and elbow bands: :mod:`.arm`). :mod:`.components` picks the gap of
that set the taught joints require at every sample (the corridor). The law is then one
cubic Hermite spline (:mod:`.spline`) over every run of segments between waypoints where
the cart rests: a banded QP minimises ∫ ẋ² + τ² ẍ² dt subject to the corridor at every
constraint sample, the taught q0 at every waypoint, the cart's speed and acceleration
limits on every piece (exact or sufficient on the whole piece), and continuity of
position and speed across interior waypoints (the spline is C1). The cart rests at a
waypoint where the flange rests on both sides of it, and at the program's ends when it has
an acceleration limit (it stands still before and after). Where the limits admit no law
that rests at such an interior waypoint, the cart passes it moving (the arm holds the
flange still; the plan warns of it): a program is refused for the cart's limits only when
no law of the whole program, resting only where it must, exists. The problem may carry further
rows per segment (:class:`.problem.LawRows`: the arm's joint speeds, from :mod:`cobotplan.speeds`),
which the law keeps too.

Between constraint samples the law is checked by :func:`.region.clearance_between`; where
the flange would come too close the rows keep more clearance and the law is solved again.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from ..findings import Finding, Reason
from ..motion import SegmentMotion
from ..program.units import say
from .components import Obstacles, choose
from .obstacles import ArmObstacles, arm_obstacles, turn_measure, violated
from .problem import CartLaw, CartProblem, SegmentLaw
from .qp import BandedQP
from .qp import solve as solve_qp
from .region import Region, clearance_between
from .spline import HermiteSpline, acceleration_rows, objective_band, pair_rows, speed_rows, unknown_count, value_rows

#: Time constant τ [s] weighting acceleration against speed in the objective.
SMOOTHING_TIME = 0.5
#: Knot spacing [s] of the spline (each segment has at least MIN_PIECES pieces).
KNOT_SPACING = 0.2
MIN_PIECES = 4
#: Times the knot spacing is halved when the limits admit no law on the coarser spline.
REFINEMENTS = 2
#: Largest constraint violation [m] of a solver result that still counts as admissible.
FEASIBILITY_TOLERANCE = 1e-9
#: Stopping tolerance of the QP on the scaled objective.
SOLVER_TOLERANCE = 1e-7
#: Timing laws that start and stop at rest: where both neighbours of a waypoint rest, so does the cart.
REST_TIMINGS = ("quintic", "trapezoidal")
#: Times the law is solved again with more clearance where the motion between samples dips.
BETWEEN_ROUNDS = 4
#: QP rows slacker than this [m] at the start are left out until the answer comes near them
#: (:func:`.qp.solve`'s ``screen``: the answer is still the minimiser with every row).
SCREEN_DISTANCE = 0.05


@dataclass(frozen=True)
class Corridor:
    """A segment's admissible corridor on its constraint grid.

    Attributes:
        times: Constraint sample times [s].
        lo, hi: The cart's bounds [m] at them.
        region: The flange's region for the clearance kept (for the check between samples).
        arm: The arm's obstacles it keeps out of (lazy ones are checked on the law).
    """

    times: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    region: Region
    arm: ArmObstacles | None = None


def planning_radius(step: float, clearance: float, cart_speed: float, dt: float) -> float:
    """Radius [m] to keep at samples so that the motion between them stays beyond ``clearance``.

    Between two samples the flange moves relative to the axis by at most
    L = step + v·Δt (``step`` the flange's own largest move [m]); a chord of length L between
    points at distance R keeps at least sqrt(R² - L²/4) from the axis, so R =
    sqrt(clearance² + L²/4) suffices for straight relative motion; a small absolute pad
    covers the path's curvature.
    """
    chord = step + cart_speed * dt
    return math.sqrt(clearance**2 + 0.25 * chord**2) + 1e-6 + 1e-3 * chord


def speed_reachable(lo: np.ndarray, hi: np.ndarray, x_start: float, x_end: float,
                    step: float) -> tuple[bool, int]:
    """Whether a law with |Δx| ≤ ``step`` [m] fits the corridor; else the first blocked sample.

    Forward interval propagation a_i = max(lo_i, a_{i-1} - step), written as a
    cumulative maximum of lo_k + k·step (and likewise for b), so it is vectorised.
    """
    lo = lo.copy()
    hi = hi.copy()
    lo[0] = hi[0] = x_start
    lo[-1] = hi[-1] = x_end
    k = np.arange(len(lo)) * step
    a = np.maximum.accumulate(lo + k) - k
    b = np.minimum.accumulate(hi - k) + k
    bad = np.flatnonzero(a > b + 1e-12)
    return (bad.size == 0, int(bad[0]) if bad.size else -1)


def speed_needed(lo: np.ndarray, hi: np.ndarray, x_start: float, x_end: float, dt: float) -> float:
    """Smallest cart speed [m/s] for which the corridor is passable (bisection, inf if never)."""
    top = float(np.max(hi) - np.min(lo)) / dt + abs(x_end - x_start) / dt
    if not speed_reachable(lo, hi, x_start, x_end, top * dt)[0]:
        return math.inf
    low = 0.0
    for _ in range(60):
        mid = 0.5 * (low + top)
        if speed_reachable(lo, hi, x_start, x_end, mid * dt)[0]:
            top = mid
        else:
            low = mid
    return top


def _admit_taught_ends(reg: Region, lo: np.ndarray, hi: np.ndarray, cart_start: float, cart_end: float,
                       clearance: float) -> None:
    """Let the cart stay at a taught end while that is admissible (in place).

    The samples keep an inflated radius; a cart taught just outside the true cylinder can
    lie inside the inflated interval, which would demand a jump at the first sample. For
    the first (last) samples where the taught q0 is outside the corridor but the flange is
    still farther than ``clearance`` from the axis, the corridor is widened to q0.
    """
    n1 = len(lo)
    for order, q0 in ((range(n1), cart_start), (range(n1 - 1, -1, -1), cart_end)):
        for k in order:
            if lo[k] <= q0 <= hi[k]:
                break
            if reg.clearance(q0, k) <= clearance:
                break
            lo[k], hi[k] = min(lo[k], q0), max(hi[k], q0)


# -- per segment: the corridor --------------------------------------------------------------


def corridor(problem: CartProblem, j: int, extra: float = 0.0, full: bool = True) -> Corridor | Finding:
    """Segment ``j``'s corridor (0-based), or the finding that says why the cart has none.

    Args:
        extra: Clearance [m] to keep at the samples beyond what the step needs (raised when
            the check between samples finds a dip).
        full: Keep out of every arm condition; False: of the inner reach hole only, the rest
            checked on the law (:func:`.obstacles.violated`).
    """
    motion, times = problem.motions[j], problem.grids[j]
    verdict = problem.verdicts[j]
    if verdict is not None:
        return verdict
    seg = problem.segment(j)
    keep = seg.keep_radius
    vmax = problem.max_velocity
    positions = problem.regions[j]
    step, dt = problem.flange_steps[j]
    radius = planning_radius(step, keep, problem.pad_speed(j, vmax), dt) + extra
    reg = positions.with_radius(radius)
    arm = arm_obstacles(problem, j, times, full)
    if isinstance(arm, Finding):
        return arm
    lower = np.column_stack([reg.lower, arm.lower])
    upper = np.column_stack([reg.upper, arm.upper])
    obstacles = Obstacles(times, lower, upper, (Reason.CROSSING, *arm.causes), problem.rail)
    angle, taught = turn_measure(problem, j, times, arm.geometry)
    choice = choose(obstacles, seg.cart_start, seg.cart_end, angle, taught, seg.turns)
    if not choice.found:
        assert choice.reason is not None
        return Finding(motion.index, choice.reason, f"{choice.reason}: {choice.detail}", choice.time, choice.turns)
    lo, hi = choice.lo.copy(), choice.hi.copy()
    _admit_taught_ends(reg, lo, hi, seg.cart_start, seg.cart_end, keep)
    if vmax:
        ok, k = speed_reachable(lo, hi, seg.cart_start, seg.cart_end, vmax * dt)
        if not ok:
            need = speed_needed(lo, hi, seg.cart_start, seg.cart_end, dt)
            return Finding(motion.index, Reason.CART_LIMITS,
                           f"{Reason.CART_LIMITS}: getting round the admissible region by t = {times[k]:.3f} s needs "
                           f"a cart speed of {say(need, 'velocity', '.4g')}, cart.max_velocity is "
                           f"{say(vmax, 'velocity')}",
                           float(times[k]))
    return Corridor(times, lo, hi, positions.with_radius(keep), arm)


# -- the whole program: runs of segments and their spline ------------------------------------


def rests(problem: CartProblem) -> list[bool]:
    """Per waypoint, whether the cart rests there (where the limits allow: module docstring)."""
    motions = problem.motions
    ends = problem.max_acceleration is not None
    rest = [ends or motions[0].timing_law in REST_TIMINGS]
    for a, b in zip(motions[:-1], motions[1:]):
        rest.append(a.timing_law in REST_TIMINGS and b.timing_law in REST_TIMINGS)
    rest.append(ends or motions[-1].timing_law in REST_TIMINGS)
    return rest


class RestTrials:
    """Per waypoint whether the law rests there (:func:`rests`), and the trials of passing a waypoint
    where the flange rests moving when no law that rests there exists.

    A run of segments with no law within the limits has its resting interior ends released (the cart
    may pass them moving), and the runs they joined are planned as one. If that run has no law
    either, the waypoints it released rest again for good, so the findings are those of the runs
    as they were, and segments that planned keep their law. Each waypoint is released at most once.
    """

    def __init__(self, rest: list[bool]):
        self.rest = rest
        self.released: set[int] = set()  # passed moving, on trial
        self.kept: set[int] = set()  # released in vain: rest again, for good

    def failed(self, run: list[int], count: int) -> bool:
        """Segments ``run`` (indices, consecutive) of a ``count``-segment program have no law: release
        or restore rests as the class docstring says; whether any changed (plan again)."""
        inside = [w for w in self.released if run[0] < w <= run[-1]]  # waypoints between the run's segments
        if inside:
            for w in inside:
                self.rest[w] = True
                self.released.discard(w)
                self.kept.add(w)
            return True
        ends = [w for w in (run[0], run[-1] + 1) if 0 < w < count and self.rest[w] and w not in self.kept]
        for w in ends:
            self.rest[w] = False
            self.released.add(w)
        return bool(ends)


def _knots(motion: SegmentMotion, spacing: float) -> np.ndarray:
    pieces = max(MIN_PIECES, math.ceil(motion.duration / spacing - 1e-9))
    knots = motion.t0 + motion.duration * (np.arange(pieces + 1) / pieces)
    knots[-1] = motion.t1
    return knots


def _run_law(problem: CartProblem, run: list[int], corridors: dict[int, Corridor], rest: list[bool],
             spacing: float):
    """The spline of one run of segments (indices ``run``), or None when the limits admit none."""
    motions = [problem.motions[j] for j in run]
    parts = [_knots(m, spacing) for m in motions]
    knots = np.concatenate([parts[0]] + [p[1:] for p in parts[1:]])
    n = unknown_count(knots)
    offsets = np.cumsum([0] + [len(p) - 1 for p in parts])  # knot index of each waypoint of the run
    x_fixed = np.zeros(n)
    fixed = []
    for w, k in enumerate(offsets):
        q0 = float(motions[w].q_start[0]) if w < len(motions) else float(motions[-1].q_end[0])
        x_fixed[2 * k] = q0
        fixed.append(2 * k)
        if rest[run[0] + w]:
            fixed.append(2 * k + 1)  # slope 0: at rest
    times = np.concatenate([corridors[j].times for j in run])
    lo = np.concatenate([corridors[j].lo for j in run])
    hi = np.concatenate([corridors[j].hi for j in run])
    rows = [value_rows(knots, times, lo, hi)]
    rows += [pair_rows(knots, r.times, r.weights, r.lo, r.hi)
             for r in (problem.rows[j] for j in run if problem.rows) if r is not None]
    if problem.max_velocity:
        rows += speed_rows(knots, problem.max_velocity)
    if problem.max_acceleration:
        rows += acceleration_rows(knots, problem.max_acceleration)
    travel = max(abs(float(motions[-1].q_end[0] - motions[0].q_start[0])), 1e-2)
    kappa = (len(knots) - 1) / travel**2 / max(float(knots[-1] - knots[0]), 1e-9)
    hessian = kappa * objective_band(knots, SMOOTHING_TIME)
    qp = BandedQP(hessian, tuple(rows), np.array(sorted(set(fixed))), x_fixed)
    # start: the corridor's middle where it is narrow, the linear law elsewhere
    linear = np.interp(times, knots[offsets], x_fixed[2 * offsets])
    guess = np.clip(linear, lo, hi)
    at_knots = np.interp(knots, times, guess)
    z0 = np.empty(n)
    z0[0::2] = at_knots
    z0[1::2] = np.gradient(at_knots, knots)
    result = solve_qp(qp, z0, tol=SOLVER_TOLERANCE, screen=SCREEN_DISTANCE)
    z = result.x
    if not (np.all(np.isfinite(z)) and result.max_violation <= FEASIBILITY_TOLERANCE):
        return None, result
    z[qp.fixed] = x_fixed[qp.fixed]
    return HermiteSpline.from_unknowns(knots, z), result


def solve(problem: CartProblem) -> CartLaw:
    """The corridor law of the whole program (see the module docstring).

    Each segment is first planned keeping out of the arm's inner reach hole only; where the
    law then breaks another arm condition (the elbow's reach, a band), or the segment has no
    law, it is planned again with every condition (so a refusal always names its first cause).
    """
    started = time.perf_counter()
    count = len(problem.motions)
    extra = [0.0] * count
    full = [False] * count
    trials = RestTrials(rests(problem))
    rest = trials.rest
    iterations = 0
    budget = BETWEEN_ROUNDS + count + 1  # rounds; each change of the rests adds one
    laws: dict[tuple, HermiteSpline | None] = {}
    rounds = 0
    while rounds < budget:
        rounds += 1
        corridors: dict[int, Corridor] = {}
        out: list[SegmentLaw | Finding | None] = [None] * count
        again = False
        for j in range(count):
            c = corridor(problem, j, extra[j], full[j])
            if isinstance(c, Finding) and not full[j]:
                full[j] = True
                c = corridor(problem, j, extra[j], True)
            if isinstance(c, Finding):
                out[j] = c
            else:
                corridors[j] = c
        runs, current = [], []
        for j in range(count):
            if j in corridors:
                current.append(j)
            if current and (j not in corridors or rest[j + 1] or j == count - 1):
                runs.append(current)
                current = []
        dipped = False
        for run in runs:
            # a run planned before with the same corridors and rests has the same law (rests put back)
            key = (tuple(run), tuple(rest[run[0]:run[-1] + 2]), tuple(extra[j] for j in run),
                   tuple(full[j] for j in run))
            if key not in laws:
                spline, result = None, None
                spacing = KNOT_SPACING
                for _refine in range(REFINEMENTS + 1):
                    spline, result = _run_law(problem, run, corridors, rest, spacing)
                    iterations += result.iterations
                    if spline is not None:
                        break
                    spacing /= 2
                laws[key] = spline
            spline = laws[key]
            if spline is None:
                lazy = [j for j in run if not full[j]]
                for j in lazy:
                    full[j] = True
                # with every arm condition already kept: try passing the run's resting ends moving
                changed = not lazy and trials.failed(run, count)
                budget += int(changed)
                again = again or bool(lazy) or changed
                for j in run:
                    out[j] = _limits_finding(problem, j)
                continue
            for j in run:
                c = corridors[j]
                x = spline.value(c.times)
                if c.arm is not None and violated(c.arm, problem, x):
                    full[j] = again = True
                    continue
                between = clearance_between(problem.motions[j], problem.robot.axis_xy, c.times, x,
                                            spline.value, substeps=2)
                keep = problem.segment(j).keep_radius
                if float(between.min(initial=np.inf)) <= keep:
                    extra[j] += keep - float(between.min()) + 1e-6
                    dipped = True
                m = problem.motions[j]
                positions = spline.value(m.times)
                positions[0], positions[-1] = m.q_start[0], m.q_end[0]
                out[j] = SegmentLaw(m, positions, spline=spline)
        if not (dipped or again):
            break
    segments = tuple(s if s is not None else _limits_finding(problem, j) for j, s in enumerate(out))
    return CartLaw("corridor", segments, time.perf_counter() - started, iterations, True, "")


def _limits_finding(problem: CartProblem, j: int) -> Finding:
    motion = problem.motions[j]
    vmax, amax = problem.max_velocity, problem.max_acceleration
    limits = " and ".join(f for f in (f"cart.max_velocity = {say(vmax, 'velocity')}" if vmax else "",
                                      f"cart.max_acceleration = {say(amax, 'acceleration')}" if amax else "") if f)
    return Finding(motion.index, Reason.CART_LIMITS,
                   f"{Reason.CART_LIMITS}: no cart law within {limits or 'the rail'} keeps to the admissible region "
                   f"the taught joints require between {motion.start_name} and {motion.end_name}")
