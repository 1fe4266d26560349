"""``check``: per segment, whether a singularity-free motion exists, and what to do if not.

The reasons and their precedence are :class:`~cobotplan.findings.Reason`'s. Nothing
is written; the corridor planner is reused to find the reasons past the paper's
geometric tests and the path along which warnings are measured.
"""

from __future__ import annotations

import math
from contextvars import ContextVar
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import pinocchio as pin

from .bounds import SPEED_SLACK
from .cart import CartLaw, planar
from .cart import solve as solve_cart
from .cart.region import ABOVE, BELOW, Region, max_radius
from .errors import InputError
from .findings import Finding, Reason
from .ik import base_targets, solve
from .motion import SegmentMotion
from .plan import Plan, SegmentPlan, between_rows, plan_prepared, prepare
from .program import load_program
from .program.units import SI, Quantity, Units, shown_in
from .robot import Robot
from .threshold import boundary, quote
from .verify import branch_geometry, cart_columns

#: Smallest singular value of the arm Jacobian below which a warning is given.
NEAR_SINGULAR_SIGMA = 0.02
#: |sin q| below which a wrist (q5) or elbow (q3) configuration counts as singular.
NEAR_SINGULAR_SIN = 0.1
#: Distance [m] beyond d4 within which the wrist centre counts as near joint 1's axis (UR arms:
#: the shoulder singularity, where the arm's two shoulder configurations meet).
NEAR_SINGULAR_REACH = 0.01
#: Rows sampled per segment for the warnings.
WARNING_SAMPLES = 400


@dataclass(frozen=True)
class SegmentCheck:
    """Verdict on one segment (numbered from 1)."""

    index: int
    start: str
    end: str
    feasible: bool
    reason: str | None
    max_radius: float
    detail: str = ""
    hints: tuple[str, ...] = ()
    warnings: tuple[str, ...] = ()


@dataclass(frozen=True)
class ProgramCheck:
    """Verdict on one program file."""

    path: Path
    name: str
    valid: bool
    errors: tuple[str, ...] = ()
    segments: tuple[SegmentCheck, ...] = field(default=())
    warnings: tuple[str, ...] = ()  # located input warnings of the reader
    units: Units = SI  # the program's, which the table and messages quote values in

    @property
    def feasible(self) -> bool:
        return self.valid and all(s.feasible for s in self.segments)

    def as_json(self) -> dict:
        return {
            "path": str(self.path), "name": self.name, "valid": self.valid, "errors": list(self.errors),
            "feasible": self.feasible,
            "segments": [{"index": s.index, "from": s.start, "to": s.end, "feasible": s.feasible,
                          "reason": s.reason, "max_radius": s.max_radius, "hints": list(s.hints),
                          "warnings": list(s.warnings)} for s in self.segments],
        }


def check_file(path: Path) -> ProgramCheck:
    """Validate and analyse one program; input problems become ``valid = False``."""
    try:
        program = load_program(path)
        robot, motions = prepare(program)
    except InputError as err:
        return ProgramCheck(Path(path), Path(path).stem, False, tuple(str(p) for p in err.problems))
    return check_plan(plan_prepared(program, robot, motions, "corridor"), Path(path))


def check_plan(plan: Plan, path: Path | None = None) -> ProgramCheck:
    """:func:`check_file`'s verdict from a corridor plan of the program at the planner's grid
    (``plan_program(program, "corridor")``, as check plans it), without planning it again."""
    if plan.method != "corridor" or plan.rate is not None:
        raise ValueError(f"check needs a corridor plan at the planner's grid, got {plan.method}"
                         + (" at a rate" if plan.rate is not None else ""))
    program = plan.program
    if plan.problem is not None and plan.problem.rows is not None:
        # the hints ask what the cart stage admits with a change: the joint-speed rows, built round today's
        # law, would hold every trial near it (a plan with the change builds its own)
        plan = replace(plan, problem=plan.problem.replace(rows=None))
    laws = _LAWS.set({})
    try:
        with shown_in(program.units):
            segments = tuple(check_segment(plan, j) for j in range(len(plan.segments)))
    finally:
        _LAWS.reset(laws)
    return ProgramCheck(Path(path if path is not None else program.path), program.display_name, True, (), segments,
                        tuple(map(str, program.warnings)), program.units)


def check_segment(plan: Plan, j: int) -> SegmentCheck:
    """Verdict, max_radius, hints and warnings for segment ``j`` (0-based) of a corridor plan."""
    result, problem = plan.segments[j], plan.problem
    assert problem is not None
    motion = result.motion
    # the largest singularity.radius that passes the paper's geometric tests with the margin kept
    if problem.axes == 1:
        radius = max_radius(problem.regions[j], problem.segment(j).cart_start, problem.segment(j).cart_end)
    else:
        radius = planar.max_radius(problem, j)
    r_max = max(0.0, radius - plan.program.singularity.margin)
    reason = result.reason
    hints = _hints(plan, j, r_max) if problem.axes == 1 else _planar_hints(plan, j, r_max)
    warnings = [w for k, w in plan.warnings if k == motion.index]
    if result.joints is not None:
        warnings += _warnings(plan.robot, motion, result.joints)
    return SegmentCheck(motion.index, motion.start_name, motion.end_name, reason is None,
                        None if reason is None else reason.value, r_max, result.detail, tuple(hints), tuple(warnings))


def reachable_end_joints(plan: Plan, j: int, turns: tuple[int, ...]) -> list[np.ndarray]:
    """End configurations the corridor reaches on segment ``j`` when it realises each of ``turns``."""
    out = []
    problem, robot = plan.problem, plan.robot
    assert problem is not None
    motion = problem.motions[j]
    for w in turns:
        choice: list[int | None] = [None] * len(problem.motions)
        choice[j] = w
        law = solve_cart(problem.replace(turns=tuple(choice)), "corridor").segments[j]
        if isinstance(law, Finding):
            continue
        ik = solve(robot, base_targets(robot, motion.positions, motion.rotations, law.positions), motion.arm_start)
        if np.all(np.isfinite(ik.joints[-1])):
            out.append(np.concatenate((np.atleast_1d(law.positions[-1]), ik.joints[-1])))
    return out


def _show(plan: Plan, value: float, quantity: Quantity, up: bool, digits: int = 4, significant: bool = False) -> str:
    """An SI value [m, rad, m/s, m/s^2] as the program writes it, with its unit, rounded toward the
    passing side (:func:`.threshold.quote`: ``up`` for an "at least")."""
    units = plan.program.units
    if not significant:
        digits = units.decimals(quantity, digits)
    return f"{quote(units.from_si(value, quantity), digits, up, significant)} {units.name(quantity)}"


def _span(plan: Plan, lo: float, hi: float) -> str:
    """A range of cart positions [m] as the program writes them, rounded inward: ``[380.7, 512.3] mm``."""
    low, high = _show(plan, lo, "length", up=True), _show(plan, hi, "length", up=False)
    return f"[{low.split()[0]}, {high.split()[0]}] {plan.program.units.length}"


def _joints(plan: Plan, q: np.ndarray) -> str:
    """A waypoint's joints as the program writes them: the cart's axes in its length unit, the arm's in its angle."""
    units, axes = plan.program.units, plan.robot.axes
    return "[" + ", ".join(units.number(float(v), "length" if i < axes else "angle", ".4f")
                           for i, v in enumerate(q)) + "]"


def _hints(plan: Plan, j: int, r_max: float) -> list[str]:
    result, problem = plan.segments[j], plan.problem
    assert problem is not None
    reason = result.reason
    if reason is None:
        duration = _least_duration(plan, j)  # None unless a joint goes over its limit between rows
        if duration is None:
            return []
        return [f"lengthen the segment to '{result.motion.end_name}': with duration: "
                f"{quote(duration, 4, up=True, significant=True)} s the joints stay within their speed limits "
                f"between rows too ({SHORTEST})"]
    motion = result.motion
    reg, rail = problem.regions[j], problem.rail
    cart_start, cart_end = float(motion.q_start[0]), float(motion.q_end[0])
    shrink = _shrink(plan, j, r_max) if reason in (Reason.START_INSIDE, Reason.END_INSIDE, Reason.CROSSING) else ""
    a, b = motion.start_name, motion.end_name
    out = []
    if reason in (Reason.START_INSIDE, Reason.END_INSIDE):
        k, name = (0, a) if reason == Reason.START_INSIDE else (-1, b)
        ranges = " or ".join(filter(None, (_side_range(plan, reg, k, side, rail) for side in (BELOW, ABOVE))))
        if ranges:
            out.append(f"re-teach waypoint '{name}' with the cart at {ranges} (same flange pose), "
                       f"within the rail {plan.program.units.show_list(rail, 'length')}")
        else:
            out.append(f"re-teach waypoint '{name}' with the flange farther from joint 1's axis: no cart "
                       "position on the rail clears it")
    elif reason == Reason.CROSSING:
        side_a, side_b = reg.side(0, cart_start), reg.side(-1, cart_end)
        for k, name, other, side in ((-1, b, a, side_a), (0, a, b, side_b)):
            where = _side_range(plan, reg, k, side, rail)
            if where:
                out.append(f"re-teach waypoint '{name}' on the same side of the axis as '{other}': "
                           f"cart at {where}")
    elif reason == Reason.RAIL:
        for blob in reg.blobs(cart_start, cart_end):
            span = blob.span
            options = []
            if blob.forced in (None, BELOW) and not reg.fits_rail(blob, BELOW, rail):
                lowest = _show(plan, float(np.min(reg.lower[span])), "length", up=False)
                options.append(f"lower cart.limits[0] below {lowest}")
            if blob.forced in (None, ABOVE) and not reg.fits_rail(blob, ABOVE, rail):
                highest = _show(plan, float(np.max(reg.upper[span])), "length", up=True)
                options.append(f"raise cart.limits[1] above {highest}")
            if len(options) == (1 if blob.forced is not None else 2):
                out.append(" or ".join(options) + ", or re-teach the waypoints farther from joint 1's axis")
                break
    elif reason == Reason.CART_LIMITS:
        out += _limit_hints(plan, j)
    elif reason == Reason.WINDING:
        finding = result.finding
        ends = reachable_end_joints(plan, j, finding.turns if finding else ())
        for q in ends:
            out.append(f"re-teach waypoint '{b}' with joints {_joints(plan, q)} "
                       "(what the arm reaches on a side the cart can pass)")
        if not ends and result.joints is not None:  # the rows arrive, with some joints a turn off
            reached = result.joints[-1]
            off = [name for name, got, want in zip((*plan.robot.cart_names, *plan.robot.joint_names), reached,
                                                   motion.q_end)
                   if abs(got - want) > 1e-6]
            out.append(f"re-teach waypoint '{b}' with joints {_joints(plan, reached)} "
                       f"({', '.join(off)} as the arm arrives: the taught value is a turn away)")
        elif not ends:
            out.append(f"re-teach waypoint '{b}' with joint 1 (and the wrist joints that follow it) a turn "
                       "away from the taught values, so it matches a side the cart can pass")
    elif reason == Reason.REACH:
        out += _reach_hints(plan, j)
    elif reason in (Reason.WRIST, Reason.ELBOW):
        out += _band_hints(plan, j, reason)
    elif reason == Reason.UNREACHABLE:
        out.append(f"re-teach the waypoints so the path between '{a}' and '{b}' stays inside the arm's reach")
    elif reason == Reason.JOINT_LIMITS:
        duration = _least_duration(plan, j)
        if duration is not None:
            least = quote(duration, 4, up=True, significant=True)
            assert result.measurement is not None  # a segment too fast was measured
            fastest = result.measurement.fastest_joint
            other = ("re-teach the waypoints farther from joint 1's axis" if fastest == plan.robot.joint_names[0]
                     else f"re-teach the waypoints so {fastest} need not turn as far")
            out.append(f"lengthen the segment to '{b}': with duration: {least} s the joints stay within their "
                       f"speed limits ({SHORTEST}), or {other}")
        else:
            out.append(f"re-teach '{a}' or '{b}' so the joints stay away from their limits, or lengthen the duration")
    if shrink and reason in (Reason.START_INSIDE, Reason.END_INSIDE, Reason.CROSSING):
        out.append(shrink if out else shrink.removeprefix("or "))
    return out


#: Half-width [m] of the cart travel searched round the rail for where the arm reaches a pose.
REACH_SEARCH = 10.0


def _reach_hints(plan: Plan, j: int) -> list[str]:
    """Where the arm, in its taught configuration, reaches the flange's pose at the instant the
    segment leaves its reach: cart positions off the rail (widen the travel), or none (re-teach)."""
    from .cart import arm

    result, problem, robot = plan.segments[j], plan.problem, plan.robot
    assert problem is not None
    motion, finding = result.motion, result.finding
    a, b = motion.start_name, motion.end_name
    advice = (f"re-teach the waypoints so the path between '{a}' and '{b}' stays where the arm reaches it in its "
              "taught configuration from some cart position")
    t = None if finding is None else finding.time
    if t is None or robot.analytic is None or problem.axes > 1:
        return [advice + " on the rail (or widen cart.limits)"]
    positions, rotations = motion.pose_at(np.array([t]))
    flange = np.zeros((1, 4, 4))
    flange[:, :3, :3], flange[:, :3, 3], flange[:, 3, 3] = rotations, positions, 1.0
    lo, hi = problem.rail
    wide = (lo - REACH_SEARCH, hi + REACH_SEARCH)
    found = arm.forbidden_intervals(robot, flange, int(arm.branch_of(robot.analytic, motion.arm_start)), problem.wrist,
                                    problem.elbow, rail=wide)
    free = [part for p, q in _complement(found.lower[0], found.upper[0], wide)
            for part in ((p, min(q, lo)), (max(p, hi), q)) if part[1] > part[0]]  # its parts off the rail
    if not free:
        return [advice + f": at t = {t:.3f} s no cart position reaches the flange's pose (it is beyond the arm's reach "
                "in that configuration)"]
    where = " or ".join(_span(plan, p, q) for p, q in free)
    return [f"at t = {t:.3f} s the arm reaches the flange's pose in its taught configuration with the cart at {where}, "
            f"off the rail {plan.program.units.show_list((lo, hi), 'length')}: widen cart.limits to include it, or "
            f"{advice} on the rail"]


def _planar_hints(plan: Plan, j: int, r_max: float) -> list[str]:
    """Hints for a segment on two cart axes: where to re-teach a waypoint inside the region, how
    far to shrink the radius, the travel, and (as on one axis) the limits, the winding, the bands
    and the duration."""
    result, problem = plan.segments[j], plan.problem
    assert problem is not None
    reason, motion = result.reason, result.motion
    if reason is None:
        return []
    (x_lo, x_hi), (y_lo, y_hi) = problem.travel
    units = plan.program.units
    travel = (f"the travel {units.show_list((x_lo, x_hi), 'length').rsplit(' ', 1)[0]} x "
              f"{units.show_list((y_lo, y_hi), 'length')}")
    shrink = _shrink(plan, j, r_max) if reason in (Reason.START_INSIDE, Reason.END_INSIDE, Reason.CROSSING) else ""
    out = []
    if reason in (Reason.START_INSIDE, Reason.END_INSIDE):
        k, name, q = (0, motion.start_name, motion.q_start) if reason == Reason.START_INSIDE else \
            (-1, motion.end_name, motion.q_end)
        flange = motion.positions[k, :2] - plan.robot.axis_xy  # the carriage that puts the axis under the flange
        where = _nearest_clear(flange, q[:2], problem.clearance, problem.travel)
        if where is None:
            out.append(f"re-teach waypoint '{name}' with the flange farther from joint 1's axis: no carriage position "
                       f"in {travel} clears it")
        else:
            decimals = units.decimals("length", 4)
            x, y = (units.from_si(float(v), "length") for v in where)
            out.append(f"re-teach waypoint '{name}' with the carriage at ({x:.{decimals}f}, {y:.{decimals}f}) "
                       f"{units.length}, the nearest position in {travel} that keeps the flange "
                       f"{units.from_si(problem.clearance, 'length'):.{decimals}f} {units.length} from joint 1's "
                       "axis (same flange pose)")
    elif reason in (Reason.CROSSING, Reason.RAIL):
        out.append(f"widen cart.limits (now {travel}) so the base can pass round the flange, or re-teach the "
                   "waypoints farther from joint 1's axis")
    elif reason == Reason.REACH:
        out.append(f"re-teach the waypoints so the path between '{motion.start_name}' and '{motion.end_name}' stays "
                   f"where the arm reaches it in its taught configuration from some carriage position in {travel}")
    elif reason in (Reason.CART_LIMITS, Reason.WINDING, Reason.WRIST, Reason.ELBOW, Reason.JOINT_LIMITS,
                    Reason.UNREACHABLE):
        out += _hints(plan, j, r_max)
    if shrink and reason in (Reason.START_INSIDE, Reason.END_INSIDE, Reason.CROSSING):
        out.append(shrink if out else shrink.removeprefix("or "))
    return out


def _nearest_clear(flange: np.ndarray, taught: np.ndarray, radius: float,
                   travel: tuple[tuple[float, float], ...]) -> np.ndarray | None:
    """The carriage position (x, y) [m] nearest ``taught`` that is more than ``radius`` from
    ``flange`` (the carriage position that puts joint 1's axis under the flange) and inside the
    travel, or None (on the circle of radius 1.0001 ``radius``: the radial one and 3600 round it)."""
    lo = np.array([travel[0][0], travel[1][0]])
    hi = np.array([travel[0][1], travel[1][1]])
    away = taught - flange
    norm = float(np.hypot(*away))
    angles = np.linspace(0.0, 2.0 * math.pi, 3600, endpoint=False)
    ring = np.column_stack([np.cos(angles), np.sin(angles)])
    if norm > 0.0:
        ring = np.vstack([away / norm, ring])
    points = flange + 1.0001 * radius * ring
    inside = np.all((points >= lo) & (points <= hi), axis=1)
    if not inside.any():
        return None
    points = points[inside]
    return points[int(np.argmin(np.hypot(*(points - taught).T)))]


#: Bisection steps of the least limit or duration that passes, and the largest factor tried.
HINT_BISECTIONS = 16
HINT_MAX_FACTOR = 2.0**20


#: The corridor laws of the plan's problem with changes, that :func:`check_plan`'s hints have solved:
#: the hints of a run's segments bisect the same problems, and each is solved once.
_LAWS: ContextVar[dict | None] = ContextVar("cobotplan_check_laws", default=None)


def _law(plan: Plan, **changes) -> CartLaw:
    """The corridor law of the plan's problem with ``changes`` (``clearance=``, ``velocity_limits=`` ...),
    its cart-limits findings not explained (the hints read only a finding's reason)."""
    problem = plan.problem
    assert problem is not None
    laws = _LAWS.get()
    key = tuple(sorted(changes.items()))
    if laws is not None and key in laws:
        return laws[key]
    law = solve_cart(problem.replace(explain=False, **changes), "corridor")
    if laws is not None:
        laws[key] = law
    return law


def _passes(plan: Plan, j: int, **changes) -> bool:
    """Whether segment ``j`` gets a corridor law once the plan's problem takes ``changes``, and every
    other segment keeps its own (or, refused today, today's reason): a hint must not trade one
    segment's refusal for another's."""
    law = _law(plan, **changes)
    for k, (seg, found) in enumerate(zip(plan.segments, law.segments)):
        if isinstance(found, Finding) and (k == j or seg.reason != found.reason):
            return False
    return True


def _least(plan: Plan, j: int, key: str, axis: int) -> float | None:
    """The least value of one axis's cart limit ``key`` (``velocity_limits`` or
    ``acceleration_limits``) with which segment ``j`` gets a corridor law (the other limits
    unchanged), by bisection; None when no value up to :data:`HINT_MAX_FACTOR` times today's passes."""
    problem = plan.problem
    assert problem is not None

    def passes(value: float) -> bool:
        limits = list(getattr(problem, key))
        limits[axis] = value
        return _passes(plan, j, **{key: tuple(limits)})

    low = float(getattr(problem, key)[axis])
    high = low
    while not passes(high):
        high *= 2.0
        if high > low * HINT_MAX_FACTOR:
            return None
    return boundary(passes, high, low, HINT_BISECTIONS)


def _limit_hints(plan: Plan, j: int) -> list[str]:
    """The least cart.max_velocity and cart.max_acceleration (of each axis) that let segment ``j``
    pass, each alone."""
    problem = plan.problem
    assert problem is not None
    out = []
    limits: tuple[tuple[str, str, Quantity], ...] = (("velocity_limits", "max_velocity", "velocity"),
                                                     ("acceleration_limits", "max_acceleration", "acceleration"))
    for key, name, quantity in limits:
        for axis, value in enumerate(getattr(problem, key)):
            if not value:
                continue
            least = _least(plan, j, key, axis)
            which = "" if problem.axes == 1 else f" of {plan.robot.cart_names[axis]}"
            if least is not None:
                shown = _show(plan, least, quantity, up=True, significant=True)
                out.append(f"raise cart.{name}{which} to at least {shown} (from "
                           f"{plan.program.units.show(value, quantity)})")
    if not out:
        out.append("the cart's limits do not explain it: re-teach the waypoints so the cart need not move as far")
    return out


#: The least duration is bisected until known within this share of itself, in at most
#: DURATION_BISECTIONS steps (enough for a first bracket up to four times as wide as the duration).
DURATION_TOLERANCE = 1e-3
DURATION_BISECTIONS = 12
#: What the duration hints say of the duration they quote: near it the law's joint speeds need not
#: fall steadily as the duration grows (the rounds of :mod:`.speeds` stop where they stop).
SHORTEST = "the shortest found; near it a longer one may not be, so plan the one you choose"


def _band_hints(plan: Plan, j: int, reason: Reason) -> list[str]:
    """Where a taught waypoint inside a band clears it, and the largest band value that passes."""
    from .cart import arm

    problem, robot = plan.problem, plan.robot
    assert problem is not None
    key, joint = ("wrist", 4) if reason == Reason.WRIST else ("elbow", 2)
    band = float(getattr(problem, key))
    motion = problem.motions[j]
    out = []
    for name, q, t in ((motion.start_name, motion.q_start, motion.t0), (motion.end_name, motion.q_end, motion.t1)):
        value = abs(math.sin(float(q[problem.axes + joint])))
        if value >= math.sin(band):
            continue
        if problem.axes > 1:
            out.append(f"waypoint '{name}' is taught with |sin q{joint + 1}| = {value:.4f}, inside the {key} band: "
                       f"re-teach it with |sin q{joint + 1}| >= {quote(math.sin(band), 4, up=True)} (another carriage "
                       "position or tool pose)")
            continue
        positions, rotations = motion.pose_at(np.array([t]))
        flange = np.eye(4)[None].repeat(1, axis=0)
        flange[:, :3, :3], flange[:, :3, 3] = rotations, positions
        found = arm.forbidden_intervals(robot, flange, int(arm.branch_of(robot.analytic, q[problem.axes:])),
                                        problem.wrist, problem.elbow, rail=problem.rail)
        free = _complement(found.lower[0], found.upper[0], problem.rail)
        where = " or ".join(_span(plan, lo, hi) for lo, hi in free)
        out.append(f"waypoint '{name}' is taught with |sin q{joint + 1}| = {value:.4f}: re-teach it with the cart at "
                   + (f"{where} (the same tool pose)" if where else "a pose farther from the band (no cart position "
                      "on the rail clears it)"))
    largest = _largest_band(plan, j, key)
    if largest is not None:
        out.append(f"or set singularity.{key} to at most {_show(plan, largest, 'angle', up=False)} (from "
                   f"{plan.program.units.show(band, 'angle')})")
    return out


def _complement(lower: np.ndarray, upper: np.ndarray, rail: tuple[float, float]) -> list[tuple[float, float]]:
    """The rail minus the open intervals (lower, upper) (NaN: none), as sorted closed pieces."""
    pieces, start = [], rail[0]
    for lo, hi in sorted((a, b) for a, b in zip(lower, upper) if not math.isnan(a)):
        if lo > start:
            pieces.append((start, min(lo, rail[1])))
        start = max(start, hi)
    if start < rail[1]:
        pieces.append((start, rail[1]))
    return [(a, b) for a, b in pieces if b > a]


def _shrink(plan: Plan, j: int, r_max: float) -> str:
    """The hint to shrink singularity.radius, below the largest radius [m] with which segment ``j``
    gets a corridor law: ``r_max`` (the geometry's bound) when the cart's limits allow it, else
    less (bisection); empty when none passes."""
    margin = float(plan.program.singularity.margin)

    def passes(radius: float) -> bool:
        return _passes(plan, j, clearance=radius + margin)

    if r_max <= 0.0:
        return ""
    # "below r_max": the geometry's bound itself is where the clearance is only just kept
    largest = r_max if passes(r_max * (1.0 - 1e-6)) else None
    if largest is None:
        smallest = _law(plan, clearance=SMALLEST_RADIUS * r_max + margin).segments[j]
        if isinstance(smallest, Finding):
            return f"shrinking singularity.radius alone does not help (at any radius: {smallest.reason.value})"
        largest = boundary(passes, SMALLEST_RADIUS * r_max, r_max, HINT_BISECTIONS)
    return f"or shrink singularity.radius below {_show(plan, largest, 'length', up=False)}"


#: The least radius, as a part of the geometry's bound, that the radius hint tries.
SMALLEST_RADIUS = 1e-3


def _largest_band(plan: Plan, j: int, key: str) -> float | None:
    """The largest ``singularity.<key>`` [rad] with which segment ``j`` gets a corridor law (bisection)."""
    problem = plan.problem
    assert problem is not None
    low, high = 0.0, float(getattr(problem, key))
    if not _passes(plan, j, **{key: 0.0}):
        return None
    return boundary(lambda band: _passes(plan, j, **{key: band}), low, high, HINT_BISECTIONS)


def _speed_excess(robot: Robot, seg: SegmentPlan) -> float | None:
    """A segment's fastest joint speed over its limit, less 1, at its rows and between them
    (:func:`.plan.between_rows`): <= 0 when it plans and keeps its joints within their limits there;
    None when it is refused for another reason than a joint's speed (or on a joint's position with
    its speeds within their limits)."""
    m = seg.measurement
    if m is None or not math.isfinite(m.max_joint_speed_ratio):
        return None
    if seg.ok:
        between = between_rows(robot, seg)
        peak = max(m.max_joint_speed_ratio, 0.0 if between is None else float(between[0].max()))
        return peak - 1.0 if peak > 1.0 + SPEED_SLACK else min(peak - 1.0, 0.0)
    if seg.reason != Reason.JOINT_LIMITS or m.max_joint_speed_ratio <= 1.0 + SPEED_SLACK:
        return None
    return m.max_joint_speed_ratio - 1.0


def _least_duration(plan: Plan, j: int) -> float | None:
    """The least duration [s] of segment ``j`` with which it plans and keeps its joints within their
    speed limits at the rows and between them (:func:`_speed_excess`).

    Joint speeds scale like 1 / duration along a fixed path, so the overshoot gives the first
    bracket; a longer segment also changes the cart law, so every trial is planned. Near the least
    duration the trials' speeds jump (the rows aim 2 % below the limits), so it is bisected, a trial
    that cannot tell counting as failing.
    """
    from .plan import plan_prepared, prepare

    program = plan.program

    def excess(duration: float) -> float | None:
        waypoints = list(program.waypoints)
        waypoints[j + 1] = waypoints[j + 1].model_copy(update={"duration": duration})
        changed = program.model_copy(update={"waypoints": tuple(waypoints)})
        changed._source = program.source
        robot, motions = prepare(changed)
        return _speed_excess(robot, plan_prepared(changed, robot, motions, "corridor").segments[j])

    def passes(duration: float) -> bool:
        found = excess(duration)
        return found is not None and found <= 0

    duration, over = program.waypoints[j + 1].duration, _speed_excess(plan.robot, plan.segments[j])
    assert duration is not None  # a later waypoint's
    if over is None or over <= 0:
        return None
    low = float(duration)
    high = low * (1.0 + over) * 1.02
    for _ in range(6):
        at_high = excess(high)
        if at_high is None:
            return None
        if at_high <= 0:
            break
        low, high = high, high * 1.5
    else:
        return None
    steps = min(DURATION_BISECTIONS, max(1, math.ceil(math.log2((high - low) / (DURATION_TOLERANCE * low)))))
    return boundary(passes, high, low, steps)


def _side_range(plan: Plan, reg: Region, k: int, side: int, rail: tuple[float, float]) -> str:
    """The cart positions on ``side`` of the forbidden interval at sample k, within the rail."""
    edge = reg.edge(k, side)
    if side == BELOW:
        return f"q0 < {_show(plan, edge, 'length', up=False)}" if edge > rail[0] else ""
    return f"q0 > {_show(plan, edge, 'length', up=True)}" if edge < rail[1] else ""


def _warnings(robot: Robot, motion: SegmentMotion, joints: np.ndarray) -> list[str]:
    """Wrist and elbow near-singularities along the planned path (smallest singular value)."""
    step = max(1, len(joints) // WARNING_SAMPLES)
    rows = np.arange(0, len(joints), step)
    m, d = robot.model, robot.data
    sigma = np.empty(len(rows))
    for i, k in enumerate(rows):
        jac = pin.computeFrameJacobian(m, d, joints[k, robot.axes:], robot.flange_id, pin.ReferenceFrame.LOCAL)
        sigma[i] = np.linalg.svd(jac, compute_uv=False)[-1]
    out: list[str] = []
    low = sigma < NEAR_SINGULAR_SIGMA
    if not low.any():
        return out
    q = joints[rows, robot.axes:]
    kinds = {
        "wrist singularity (q5 near 0 or pi)": np.abs(np.sin(q[:, 4])) < NEAR_SINGULAR_SIN,
        "elbow singularity (arm nearly stretched)": np.abs(np.sin(q[:, 2])) < NEAR_SINGULAR_SIN,
    }
    if robot.analytic is not None:
        geometry, x = branch_geometry(robot, motion, motion.times[rows], cart_columns(joints[rows]))
        kinds["shoulder singularity (the wrist centre near joint 1's axis)"] = \
            geometry.shoulder_distance(x) - robot.analytic.d4 < NEAR_SINGULAR_REACH
    named = np.zeros(len(rows), bool)
    for label, mask in kinds.items():
        hit = low & mask
        named |= hit
        if hit.any():
            i = int(np.flatnonzero(hit)[np.argmin(sigma[hit])])
            out.append(f"{label} at t = {motion.times[rows[i]]:.3f} s: smallest singular value {sigma[i]:.4f}")
    other = low & ~named
    if other.any():
        i = int(np.flatnonzero(other)[np.argmin(sigma[other])])
        out.append(f"near-singular configuration at t = {motion.times[rows[i]]:.3f} s: "
                   f"smallest singular value {sigma[i]:.4f}")
    return out
