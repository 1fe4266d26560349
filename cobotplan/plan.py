"""Orchestration: taught program -> per segment cart law and IK -> verified rows on a time grid.

Pipeline per segment (paper, Algorithms 1 and 2): sample the flange's motion law,
reject the unavoidable cases (the region's verdicts), plan the cart law
(:func:`cobotplan.cart.solve`), solve the arm's IK on the cart-shifted pose (eq. 9),
then measure the produced rows (:mod:`cobotplan.verify`).

The rows are written on the planner's grid (``planner.step``) or, with a rate, at
t = k / rate: the cart law and the motion law are defined at every t, so another grid
is only bookkeeping: the same IK (tracked over both grids, so the branch is the
planned one) and the same measurement and verdict on the new rows.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from .bounds import SPEED_SLACK, WAYPOINT_TOLERANCE
from .cart import CartProblem, Guess, LawRows, SegmentLaw, SegmentProblem, solve
from .errors import InputError, InputProblem
from .findings import Finding, Reason, first_reason
from .ik import BaseTargets, IKResult, base_targets, joint_rates
from .ik import solve as solve_ik
from .motion import DegenerateArc, SegmentMotion, reversed_half_turn, segment_motion
from .program import METHODS, Program
from .program.units import say, shown_in
from .robot import Robot, check_against_robot, robot_for
from .speeds import (
    MAX_TRUST_RADIUS,
    SPEED_MARGIN,
    TRUST_RADIUS,
    WATCHED,
    aimed,
    joint_speed_rows,
    speed_between_rows,
)
from .verify import Bounds, Measurement, findings, measure, over_one

DEFAULT_METHOD = METHODS[0]
#: Times the corridor is planned again with more clearance when a joint is too fast.
SPEED_RETRIES = 3
#: Rounds of the law planned again with rows on the joints' speeds (:func:`_keep_joint_speeds`), at most.
SPEED_ROUNDS = 16
#: Rounds in a row that do not improve on the best plan after which :func:`_keep_joint_speeds` stops.
STALLED_ROUNDS = 2
#: The least share of a joint's overshoot a round of :func:`_keep_joint_speeds` asks it to shed.
LEAST_REACH = 0.2
#: Speed over its limit [1] at the planner's rows below which a joint counts as settled: the rounds go
#: on (keeping the best plan) while one that passes is faster, for the speed between rows.
SETTLED = 1.0 - SPEED_MARGIN / 2
#: A waypoint time t with |t * rate - k| within this (times max(1, k)) of an integer k
#: counts as the grid time k / rate (the planner's rule for duration / step ratios).
GRID_TOLERANCE = 1e-9


@dataclass(frozen=True)
class Trajectory:
    """Rows of a planned trajectory.

    Attributes:
        times: Row times [s], strictly increasing, from 0.
        joints: Configurations (N, axes + 6): the cart's axes [m] then the arm's joints [rad].
        joint_names: Arm joint names in model order.
        waypoint_rows: Row index of each waypoint (the first is 0); for a waypoint between
            two rows of a rate grid, the first row after its time.
    """

    times: np.ndarray
    joints: np.ndarray
    joint_names: tuple[str, ...]
    waypoint_rows: tuple[int, ...]
    cart_names: tuple[str, ...] = ("cart",)

    @property
    def axes(self) -> int:
        """Number of cart axes (the first columns of ``joints``)."""
        return len(self.cart_names)

    @property
    def header(self) -> list[str]:
        """The CSV's columns: ``t``, the cart's axes (``cart``, or ``cart_x``, ``cart_y``), the arm's joints."""
        return ["t", *self.cart_names, *self.joint_names]


def join_segments(rows: list[tuple[np.ndarray, np.ndarray]], joint_names: tuple[str, ...],
                  cart_names: tuple[str, ...] = ("cart",)) -> Trajectory:
    """Concatenate per-segment (times, joints) arrays, sharing each waypoint row once (one segment's
    arrays are taken as they are)."""
    if len(rows) == 1:  # one segment: its own arrays
        t, q = rows[0]
        return Trajectory(t, q, joint_names, (0, len(t) - 1), cart_names)
    times, joints, marks = [rows[0][0][:1]], [rows[0][1][:1]], [0]
    for t, q in rows:
        times.append(t[1:])
        joints.append(q[1:])
        marks.append(marks[-1] + len(t) - 1)
    return Trajectory(np.concatenate(times), np.vstack(joints), joint_names, tuple(marks), cart_names)


@dataclass(frozen=True)
class SegmentPlan:
    """Outcome for one segment on the planner's grid.

    Attributes:
        motion: The sampled motion law.
        problem: The cart-law problem it was planned as.
        cart: The cart law, or None when there is none (``findings`` say why).
        ik: The arm's IK along it, or None.
        joints: Rows (n+1, 7), or None.
        measurement: Figures measured on the rows, or None.
        findings: Why the rows are not usable (empty when they are).
        seconds: Wall time for the segment [s].
    """

    motion: SegmentMotion
    problem: SegmentProblem
    cart: SegmentLaw | None = None
    ik: IKResult | None = None
    joints: np.ndarray | None = None
    measurement: Measurement | None = None
    findings: tuple[Finding, ...] = ()
    seconds: float = 0.0

    @property
    def ok(self) -> bool:
        return not self.findings

    @property
    def reason(self) -> Reason | None:
        """The most fundamental reason the segment failed, or None."""
        return first_reason(self.findings)

    @property
    def finding(self) -> Finding | None:
        """The finding of :attr:`reason` (None when the segment is fine)."""
        return next((f for f in self.findings if f.reason == self.reason), None)

    @property
    def detail(self) -> str:
        """The message of :attr:`reason` (empty when the segment is fine)."""
        return self.finding.message if self.finding else ""

    @property
    def label(self) -> str:
        m = self.motion
        return f"segment {m.index} ({m.start_name} -> {m.end_name})"


@dataclass(frozen=True)
class RateRows:
    """The rows at a controller rate and their verification.

    Attributes:
        rate_hz: The rate [Hz]; rows at t = k / rate_hz, the last exactly at the program's end.
        measurements: Per segment, the figures of its rows at this rate.
        findings: Why these rows must not be used (empty when they may).
        waypoint_times_between_rows: (name, t) of each waypoint whose time is not a multiple
            of the period (it has no row of its own).
        velocities: The rows' exact time derivatives (N, 7) [m/s, rad/s], when asked for; at
            a waypoint row, those of the segment that starts there.
    """

    rate_hz: float
    measurements: tuple[Measurement, ...]
    findings: tuple[Finding, ...]
    waypoint_times_between_rows: tuple[tuple[str, float], ...] = ()
    velocities: np.ndarray | None = None


@dataclass(frozen=True)
class Plan:
    """Outcome for a whole program.

    Attributes:
        program: The taught program.
        robot: The robot model it was planned for.
        method: Cart law method used.
        segments: Per-segment outcomes on the planner's grid.
        trajectory: The rows to write (at the rate when one was asked for), or None unless
            every segment is ok (and the rows at the rate pass).
        seconds: Wall time of planning [s] (excluding model loading).
        rate: The rows at a controller rate, when one was asked for and every segment is ok.
        problem: The cart-law problem of the segments' laws (with any widened clearance and the
            rows on the joints' speeds they were planned with).
        warnings: (segment, message): what the rows do that the program asks for but a
            controller may not like: a joint speed that jumps where the taught timing makes
            the flange's speed jump (given to the segment that starts at the waypoint; the
            program's end to the last).
    """

    program: Program
    robot: Robot
    method: str
    segments: tuple[SegmentPlan, ...]
    trajectory: Trajectory | None = None
    seconds: float = 0.0
    rate: RateRows | None = field(default=None)
    problem: CartProblem | None = field(default=None, repr=False)
    warnings: tuple[tuple[int, str], ...] = ()

    @property
    def findings(self) -> tuple[Finding, ...]:
        """Every finding, the planner's grid's first, then the rate's."""
        return tuple(f for s in self.segments for f in s.findings) + (self.rate.findings if self.rate else ())

    @property
    def ok(self) -> bool:
        return self.trajectory is not None

    def label(self, finding: Finding) -> str:
        """``segment j (A -> B)`` of a finding."""
        return self.segments[finding.segment - 1].label


def prepare(program: Program) -> tuple[Robot, list[SegmentMotion]]:
    """Load the robot, check the program against it and sample every segment.

    Raises:
        InputError: the program does not fit the robot (limits, poses, arc vias).
    """
    robot = robot_for(program)
    check_against_robot(program, robot)
    poses = [robot.tcp_in_world(w.joints) for w in program.waypoints]  # the taught primitives are the TCP's
    tcp = robot.tcp if robot.has_tcp else None
    motions = []
    times = program.times
    for j in range(1, len(program.waypoints)):
        a, b = program.waypoints[j - 1], program.waypoints[j]
        assert b.move is not None and b.duration is not None  # the schema requires them after the first waypoint
        try:
            motion = segment_motion(j, a.name, b.name, a.joints, b.joints, poses[j - 1], poses[j], b.move, b.via,
                                    b.timing_law, times[j - 1], b.duration, program.planner.step, tcp)
            motions.append(_half_turn_as_taught(robot, motion))
        except DegenerateArc as exc:  # a via the format check let through
            line, col = program.source.locate(("waypoints", j, "via"))
            raise InputError([InputProblem(program.path, line, col, f"waypoints[{j}].via", str(exc),
                                           "move the via point off the chord between the two waypoints")]) from None
    return robot, motions


#: Samples of the linear cart law along which a half turn's two geodesics are tracked.
HALF_TURN_PROBE = 200


def _half_turn_as_taught(robot: Robot, motion: SegmentMotion) -> SegmentMotion:
    """For a rotation of exactly π, the geodesic along which the arm arrives at its taught joints.

    Both ways round are equally short, so the slerp's direction is not the taught data's;
    the arm's joints (wrist 3 above all) end a turn apart. The IK is tracked along each
    direction with the cart moving linearly (the cart law barely moves the wrist), and the
    direction whose end joints are the taught ones is kept.
    """
    if not motion.half_turn:
        return motion
    other = reversed_half_turn(motion)
    best, error = motion, math.inf
    for candidate in (motion, other):
        t = np.linspace(candidate.t0, candidate.t1, HALF_TURN_PROBE)
        positions, rotations = candidate.pose_at(t)
        cart = candidate.linear_cart(t)
        ik = solve_ik(robot, base_targets(robot, positions, rotations, cart), candidate.arm_start)
        miss = float(np.nanmax(np.abs(ik.joints[-1] - candidate.arm_end))) if np.isfinite(ik.joints[-1]).all() \
            else math.inf
        if miss < error:
            best, error = candidate, miss
    return best


def problem_for(program: Program, robot: Robot, motions: list[SegmentMotion],
                guess: Guess | str = Guess.ADMISSIBLE) -> CartProblem:
    """The cart-law problem of ``program``'s segments."""
    bounds = Bounds.of(program)
    return CartProblem(robot, tuple(motions), bounds.travel, bounds.velocity_limits, bounds.acceleration_limits,
                       bounds.clearance, program.planner.alpha, Guess(guess),
                       float(program.singularity.wrist), float(program.singularity.elbow))


class _Steps:
    """Progress in steps: the cart law, then per segment its IK and its measurement (and again at a
    rate), reported as ``progress(done, total, label)``."""

    def __init__(self, progress, segments: int, rate: bool):
        self.progress, self.done = progress, 0
        self.total = 1 + 2 * segments * (2 if rate else 1)

    def __call__(self, label: str) -> None:
        self.done += 1
        if self.progress is not None:
            self.progress(min(self.done, self.total), self.total, label)

    def restart(self) -> None:
        """The law is planned again: the steps of the planner's grid start over."""
        self.done = 0


def _segment_rows(program: Program, robot: Robot, problem: CartProblem, law, j: int,
                  previous: tuple[float, np.ndarray] | None, started: float, steps: _Steps) -> SegmentPlan:
    """IK and measurements of segment ``j``'s rows on the planner's grid."""
    motion, segment = problem.motions[j], problem.segment(j)
    found = law.segments[j]
    if isinstance(found, Finding):
        return SegmentPlan(motion, segment, findings=(found,), seconds=time.perf_counter() - started)
    joints = np.empty((len(motion.times), motion.axes + 6))  # the rows: the cart's axes, then the arm
    joints[:, :motion.axes] = np.reshape(found.positions, (len(joints), -1))
    if found.arm is not None:  # the method moved the arm itself
        joints[:, motion.axes:] = found.arm
        ik = IKResult(joints[:, motion.axes:], found.arm_error, 0, 0, 0.0, law.method)
        residual = math.nan
    else:  # the IK writes the rows' arm columns
        ik = solve_ik(robot, BaseTargets(robot, motion.positions, motion.rotations, found.positions),
                      motion.arm_start, out=joints[:, motion.axes:])
        residual = ik.max_pose_error
    steps(f"segment {motion.index}: measuring")
    if float(np.max(np.abs(joints[-1] - motion.q_end))) <= WAYPOINT_TOLERANCE:
        joints[-1] = motion.q_end  # the row at the waypoint is the taught configuration
    m = measure(robot, motion, motion.times, joints, residual, previous,
                cart_at=lambda t, law=found: law.at(t)[0], rest=(j == 0, j == len(problem.motions) - 1),
                bands=(problem.wrist, problem.elbow))
    findings_ = findings(m, Bounds.of(program), robot, motion, law.method)
    steps(f"segment {motion.index + 1}: inverse kinematics" if j + 1 < len(problem.motions) else "planned")
    return SegmentPlan(motion, segment, found, ik, joints, m, tuple(findings_), time.perf_counter() - started)


def _planned(program: Program, robot: Robot, problem: CartProblem, method: str, steps: _Steps) -> list[SegmentPlan]:
    """The cart law of every segment, then the IK and measurements of each segment's rows."""
    started = time.perf_counter()
    law = solve(problem, method)
    steps("segment 1: inverse kinematics")
    segments, previous = [], None
    for j, motion in enumerate(problem.motions):
        seg = _segment_rows(program, robot, problem, law, j, previous, started, steps)
        segments.append(seg)
        previous = (float(motion.times[-2]), seg.joints[-2]) if seg.joints is not None and len(motion.times) > 1 \
            else None
    return segments


def _too_fast(seg: SegmentPlan) -> bool:
    """Whether the segment is refused with a joint faster than its limit."""
    return (seg.reason == Reason.JOINT_LIMITS and seg.measurement is not None
            and seg.measurement.max_joint_speed_ratio > 1.0 + SPEED_SLACK)


def _plan_all(program: Program, robot: Robot, problem: CartProblem, method: str, steps: _Steps
              ) -> tuple[list[SegmentPlan], CartProblem]:
    """The cart law of every segment, then the IK and measurements of each segment's rows.

    The corridor keeps the least clearance the limits allow. Near joint 1's axis the arm's
    joints turn at about (the flange's tangential speed) / (its distance), so where a joint
    would exceed its speed limit, the law is planned again with that segment's clearance
    scaled by the overshoot (a few times at most). Where a joint is still too fast, the law
    keeps rows on the joints' speeds (:func:`_keep_joint_speeds`).
    """
    keep: list[float | None] = [None] * len(problem.motions)
    widened: dict[int, float | None] = {}  # segment -> its keep before the last widening
    frozen: set[int] = set()  # segments a wider berth did not help: they keep their joint-limits finding
    segments: list[SegmentPlan] = []
    rounds = 2 * SPEED_RETRIES + 1 if method == "corridor" else 1
    for round_ in range(rounds):
        segments = _planned(program, robot, problem, method, steps)
        changed = False
        for j, seg in enumerate(segments):
            if j in widened and seg.cart is None:  # the wider berth has no law: back to the last one
                keep[j] = widened.pop(j)
                frozen.add(j)
                changed = True
            elif _too_fast(seg) and j not in frozen and round_ < rounds - 2 and seg.measurement is not None:
                # (not in the last two rounds, which are left to plan a widening that lost its law back)
                widened[j] = keep[j]
                keep[j] = problem.segment(j).keep_radius * min(1.1 * seg.measurement.max_joint_speed_ratio, 2.0)
                changed = True
        if not changed:
            break
        problem = problem.replace(keep=tuple(keep))
        steps.restart()
    if method == "corridor" and any(map(_too_fast, segments)):
        return _keep_joint_speeds(program, robot, problem, segments, steps)
    return segments, problem


def _keep_joint_speeds(program: Program, robot: Robot, problem: CartProblem, segments: list[SegmentPlan],
                       steps: _Steps) -> tuple[list[SegmentPlan], CartProblem]:
    """Plan again where joints are too fast, the law keeping rows on their speeds (:mod:`.speeds`)
    built around the best plan so far, for at most :data:`SPEED_ROUNDS` rounds.

    A round's rows ask every joint above the ceiling (:func:`.speeds.aimed`) to shed a share ``reach``
    of its excess, all of it at first, within ``trust`` [m] of the law they are built around. Where
    that leaves a segment with no law, or makes the cart pass a waypoint where the plan before rested,
    the round asked too much: the share is halved for good, and below :data:`LEAST_REACH` the rounds
    end. A round that does not improve on the best halves the trust radius, and after
    :data:`STALLED_ROUNDS` of them in a row the rounds end; one that sheds what it asked doubles it
    (up to :data:`.speeds.MAX_TRUST_RADIUS`). The plan kept is the best: fewer segments refused,
    fewer refused for other reasons than a joint's speed, less overshoot, then less speed above
    :data:`SETTLED` where rows steer, at the rows or between them (:func:`between_rows`); the rounds
    end once no segment is refused and every steered one is settled. A heuristic: a refusal that
    remains says this law did not get the joints within their limits, not that none could.
    """
    def score(segs: list[SegmentPlan], steered: list[LawRows | None]) -> tuple[int, int, float, float]:
        """Refused, refused for other reasons than speed, overshoot; then speed above SETTLED, at the
        rows or between them, of the segments that pass with rows (``steered``: per segment, its rows
        or None)."""
        fast = [s.measurement.max_joint_speed_ratio for s in segs if _too_fast(s) and s.measurement is not None]
        refused = sum(not s.ok for s in segs)
        close = [max(peak(s) - SETTLED, 0.0) for s, r in zip(segs, steered) if r is not None and s.ok]
        return refused, refused - len(fast), sum(fast), sum(close)

    # by id, a plan being scored in several rounds (each entry holds its plan, so the id stays its own)
    peaks: dict[int, tuple[SegmentPlan, float]] = {}

    def peak(seg: SegmentPlan) -> float:
        """The segment's fastest joint speed over its limit, at the rows or between them."""
        if id(seg) not in peaks:
            assert seg.measurement is not None  # a segment that passes was measured
            found = between_rows(robot, seg)
            peaks[id(seg)] = seg, max(seg.measurement.max_joint_speed_ratio,
                                      0.0 if found is None else float(found[0].max()))
        return peaks[id(seg)][1]

    def passing(segs: list[SegmentPlan]) -> set[int]:
        return {k for k, _ in passing_rests(program, segs)}

    best, best_problem = segments, problem
    rests = passing(segments)
    rows: list[LawRows | None] = list(problem.rows or (None,) * len(segments))
    reach, trust, stalled = 1.0, TRUST_RADIUS, 0
    for _ in range(SPEED_ROUNDS):
        trial_rows = list(rows)
        asked = {}
        for j, seg in enumerate(best):
            if (_too_fast(seg) or rows[j] is not None) and seg.cart is not None and seg.joints is not None \
                    and np.all(np.isfinite(seg.joints)):
                axes = seg.motion.axes
                trial_rows[j] = joint_speed_rows(robot, seg.motion, seg.joints[:, axes:], seg.joints[:, :axes],
                                                 reach, trust)
                if seg.measurement is not None:
                    asked[j] = aimed(seg.measurement.max_joint_speed_ratio, reach)
        trial = problem.replace(rows=tuple(trial_rows))
        steps.restart()
        planned = _planned(program, robot, trial, "corridor", steps)
        if any(s.cart is not None and p.cart is None for s, p in zip(best, planned)) or passing(planned) - rests:
            reach /= 2  # asked too much at once
            if reach < LEAST_REACH:
                break
            continue
        if score(planned, trial_rows) < score(best, trial_rows):
            measured = {j: planned[j].measurement for j in asked}
            shed = all(m is not None and m.max_joint_speed_ratio <= asked[j] + SPEED_MARGIN
                       for j, m in measured.items())
            best, best_problem, rows = planned, trial, trial_rows
            trust = min(2.0 * trust, MAX_TRUST_RADIUS) if shed else trust
            stalled = 0
        else:
            trust /= 2
            stalled += 1
            if stalled == STALLED_ROUNDS:
                break
        if score(best, rows) == (0, 0, 0.0, 0.0):  # nothing refused, every steered joint settled
            break
    return best, best_problem


def plan_segment(program: Program, robot: Robot, motion: SegmentMotion, method: str,
                 guess: Guess | str = Guess.ADMISSIBLE) -> SegmentPlan:
    """One segment planned on its own (its neighbours do not constrain it)."""
    problem = problem_for(program, robot, [motion], guess)
    with shown_in(program.units):
        return _plan_all(program, robot, problem, method, _Steps(None, 1, False))[0][0]


def plan_program(program: Program, method: str | None = None, guess: Guess | str = Guess.ADMISSIBLE,
                 rate_hz: float | None = None, velocities: bool = False, progress=None) -> Plan:
    """Plan every segment of ``program`` with ``method`` (default: planner.method, else corridor).

    Args:
        rate_hz: Write the rows at t = k / rate_hz [Hz] instead of the planner's grid.
        velocities: With ``rate_hz``, also compute the rows' exact time derivatives.
        progress: Called as progress(done, total, label) as the work advances (the cart law,
            per segment its inverse kinematics and its measurement, then the same at the rate).

    Raises:
        InputError: the program does not fit its robot.
        ValueError: ``rate_hz`` is not a positive finite number of Hz.
    """
    if rate_hz is not None and not (math.isfinite(rate_hz) and rate_hz > 0):
        raise ValueError(f"rate_hz must be a positive number of Hz, got {rate_hz!r}")
    robot, motions = prepare(program)
    return plan_prepared(program, robot, motions, method, guess, rate_hz, velocities, progress)


def plan_prepared(program: Program, robot: Robot, motions: list[SegmentMotion], method: str | None = None,
                  guess: Guess | str = Guess.ADMISSIBLE, rate_hz: float | None = None, velocities: bool = False,
                  progress=None) -> Plan:
    """:func:`plan_program` on a program already :func:`prepare`-d (its robot and motions); its
    findings and warnings quote values in the program's units (:func:`.program.units.say`)."""
    with shown_in(program.units):
        return _plan_prepared(program, robot, motions, method, guess, rate_hz, velocities, progress)


def _plan_prepared(program: Program, robot: Robot, motions: list[SegmentMotion], method: str | None,
                   guess: Guess | str, rate_hz: float | None, velocities: bool, progress) -> Plan:
    method = method or program.planner.method or DEFAULT_METHOD
    started = time.perf_counter()
    steps = _Steps(progress, len(motions), rate_hz is not None)
    problem = problem_for(program, robot, motions, guess)
    segments, problem = _plan_all(program, robot, problem, method, steps)
    trajectory, rate = None, None
    if all(s.ok for s in segments):
        rows = [(s.motion.times, s.joints) for s in segments if s.joints is not None]
        assert len(rows) == len(segments)  # a segment without findings has its joints
        trajectory = join_segments(rows, robot.joint_names, robot.cart_names)
        if rate_hz is not None:
            trajectory, rate = _at_rate(program, robot, segments, float(rate_hz), velocities, steps, method)
            if rate.findings:
                trajectory = None
    return Plan(program, robot, method, tuple(segments), trajectory, time.perf_counter() - started, rate, problem,
                tuple(speed_jumps(robot, segments)
                      + (passing_rests(program, segments) if method == DEFAULT_METHOD else [])
                      + fast_between_rows(robot, segments)))


def between_rows(robot: Robot, seg: SegmentPlan) -> tuple[np.ndarray, float] | None:
    """:func:`.speeds.speed_between_rows` of a segment whose rows were measured with a joint at
    :data:`.speeds.WATCHED` of its speed limit or more and whose arm the IK follows (not the cart
    method's own); else None."""
    m, law = seg.measurement, seg.cart
    if m is None or law is None or law.arm is not None or seg.joints is None \
            or not m.max_joint_speed_ratio >= WATCHED or not np.all(np.isfinite(seg.joints)):
        return None
    return speed_between_rows(robot, seg.motion, law, seg.joints[:, seg.motion.axes:])


def fast_between_rows(robot: Robot, segments: list[SegmentPlan]) -> list[tuple[int, str]]:
    """Warnings where the joints of a segment that plans go over their speed limits between rows
    (:func:`between_rows`): the CSV keeps the limits at its rows, a controller that follows the path
    more finely does not."""
    out = []
    for seg in segments:
        found = between_rows(robot, seg) if seg.ok else None
        if found is None or not found[0].max() > 1.0 + SPEED_SLACK:
            continue
        peaks, t = found
        over = [robot.joint_names[k] for k in np.flatnonzero(peaks > 1.0 + SPEED_SLACK)]
        who, them = (f"{over[0]} goes over its speed limit", "it") if len(over) == 1 else \
            (f"{', '.join(over[:-1])} and {over[-1]} go over their speed limits", "them")
        out.append((seg.motion.index, f"between rows {who}, up to {over_one(float(peaks.max()))} times at "
                    f"t = {t:.3f} s (within {them} at the rows): a controller sampling the path more finely than "
                    "planner.step meets that, and 'plan --rate' or 'export' at such a rate (500 Hz, say) can refuse "
                    f"it; 'cobotplan check' finds a duration of the segment to '{seg.motion.end_name}' that keeps "
                    f"{them} within"))
    return out


#: Cart speed [m/s] at a waypoint above which the cart passes it moving.
CART_REST_TOLERANCE = 1e-9


def passing_rests(program: Program, segments: list[SegmentPlan]) -> list[tuple[int, str]]:
    """Warnings where the flange rests at an interior waypoint but the cart passes it moving (the
    corridor rests there unless no law within the cart's limits does: :mod:`.cart.corridor`)."""
    from .cart.corridor import REST_TIMINGS

    out = []
    for before, after in zip(segments[:-1], segments[1:]):
        if before.cart is None or not (before.motion.timing_law in REST_TIMINGS
                                       and after.motion.timing_law in REST_TIMINGS):
            continue
        speed = float(np.linalg.norm(np.atleast_1d(before.cart.at(np.array([before.motion.t1]))[1][0])))
        if speed > CART_REST_TOLERANCE:
            out.append((after.motion.index, f"at waypoint {after.motion.start_name} (t = {after.motion.t0:g} s) the "
                        f"flange rests but the cart passes at {say(speed, 'velocity', '.3g')}: "
                        "no cart law within the cart's limits "
                        "stops there, so the arm moves to hold the flange still"))
    return out


#: Joint speed jump [rad/s] at a waypoint below which no warning is given.
SPEED_JUMP_TOLERANCE = 1e-3
#: Change of the flange's taught velocity [m/s, rad/s] at a waypoint below which it is continuous there.
FLANGE_JUMP_TOLERANCE = 1e-9


def speed_jumps(robot: Robot, segments: list[SegmentPlan]) -> list[tuple[int, str]]:
    """Warnings where the taught timing makes the flange's velocity jump at a waypoint.

    Linear timing leaves and arrives at speed: where it meets a segment that arrives or
    leaves at another velocity (another line's direction, a rest, the program's start
    or end), the arm's joints must change speed in no time. The jump is the difference of
    the joint speeds that each side's flange velocity needs at the waypoint, the cart's
    speed being the same on both sides.
    """
    out = []
    for j in range(len(segments) + 1):
        before = segments[j - 1] if j > 0 else None
        after = segments[j] if j < len(segments) else None
        ref = after if after is not None else before
        assert ref is not None
        if (before is not None and before.joints is None) or (after is not None and after.joints is None):
            continue
        assert ref.joints is not None  # ref is before or after
        q = ref.joints[0] if after is not None else ref.joints[-1]
        k = ref.motion.axes
        cart = np.zeros(1) if k == 1 else np.zeros((1, k))
        if ref.cart is not None:
            cart = ref.cart.at(np.array([ref.motion.t0 if after is not None else ref.motion.t1]))[1]
        twists: list[tuple[np.ndarray, np.ndarray] | None] = []
        for seg, t in ((before, None if before is None else before.motion.t1),
                       (after, None if after is None else after.motion.t0)):
            # the flange stands still before the program and after it
            twists.append(None if seg is None or t is None else seg.motion.velocity_at(np.array([t])))
        still = [np.zeros((1, 3)), np.zeros((1, 3))]
        (l0, w0), (l1, w1) = (tw if tw is not None else still for tw in twists)
        if max(float(np.abs(l1 - l0).max()), float(np.abs(w1 - w0).max())) <= FLANGE_JUMP_TOLERANCE:
            continue  # the flange's velocity is continuous here: any jump is the cart law's, checked as such
        rates = []
        for seg, tw in zip((before, after), twists):
            if seg is None or tw is None:
                rates.append(np.zeros(6))
                continue
            rot = seg.motion.rotations[-1 if seg is before else 0][None]
            rates.append(joint_rates(robot, q[k:][None], rot, tw[0], tw[1], cart)[0])
        jump = np.abs(rates[1] - rates[0])
        k = int(np.argmax(jump))
        if jump[k] > SPEED_JUMP_TOLERANCE:
            name = after.motion.start_name if after is not None else ref.motion.end_name  # ref: before
            when = ref.motion.t0 if after is not None else ref.motion.t1
            out.append((ref.motion.index, f"at waypoint {name} (t = {when:g} s) the taught timing makes the "
                        f"flange's velocity jump: {robot.joint_names[k]} changes speed by "
                        f"{say(jump[k], 'turn_rate', '.3g')} in no time ({_jump_remedy(before, after)})"))
    return out


def _jump_remedy(before: SegmentPlan | None, after: SegmentPlan | None) -> str:
    """What the operator can change where the flange's velocity jumps between ``before`` and ``after``."""
    if before is None:
        return "give the first segment quintic or trapezoidal timing to start from rest"
    if after is None:
        return "give the last segment quintic or trapezoidal timing to stop at rest"
    linear = [s.motion.timing_law == "linear" for s in (before, after)]
    if all(linear):
        return ("the flange changes direction or speed there: blend the corner with an arc, match the speeds, "
                "or stop there with quintic or trapezoidal timing on both sides")
    which = "arriving" if linear[0] else "leaving"
    return f"the {which} segment is linear-timed while the other rests there: give it quintic or trapezoidal timing"


def _grid_index(t: float, rate: float) -> int | None:
    """k when t is the grid time k / rate within :data:`GRID_TOLERANCE`, else None."""
    ratio = t * rate
    k = round(ratio)
    return int(k) if abs(ratio - k) <= GRID_TOLERANCE * max(1.0, abs(ratio)) else None


def _at_rate(program: Program, robot: Robot, segments: list[SegmentPlan], rate: float, velocities: bool,
             steps: _Steps, method: str) -> tuple[Trajectory, RateRows]:
    """The rows at t = k / rate, solved on the exact motion law and the continuous cart law.

    Per segment, the IK is tracked from the taught start over the union of the planner's
    times and the new ones, so the tracker never takes a larger step than the planner did
    and stays on the planned branch at any rate; a new row exactly at a waypoint's time is
    the taught configuration. A waypoint time between two rows has no row: the
    trajectory's ``waypoint_rows`` entry is then the first row after it.
    """
    names = [w.name for w in program.waypoints]
    wp_times = [float(t) for t in program.times]
    end = wp_times[-1]
    grid = [_grid_index(t, rate) for t in wp_times]
    grid[0] = 0
    bounds = Bounds.of(program)
    times: list[np.ndarray] = [np.array([0.0])]
    joints: list[np.ndarray] = [segments[0].motion.q_start[None, :]]
    rates: list[np.ndarray] = []
    between: list[tuple[str, float]] = []
    wp_rows = [0]
    measurements: list[Measurement] = []
    found: list[Finding] = []
    count = 1
    previous: tuple[float, np.ndarray] | None = None
    for j, seg in enumerate(segments, start=1):
        motion, law = seg.motion, seg.cart
        assert law is not None
        lo_t, hi_t = wp_times[j - 1], wp_times[j]
        g_lo, g_hi = grid[j - 1], grid[j]
        k_lo = g_lo + 1 if g_lo is not None else math.ceil(lo_t * rate)
        k_hi = g_hi - 1 if g_hi is not None else math.floor(hi_t * rate)
        interior = np.arange(k_lo, k_hi + 1) / rate
        interior = interior[(interior > lo_t) & (interior < hi_t)]
        last = j == len(segments)
        closing = g_hi is not None or last  # a row at this segment's end waypoint
        merged = np.concatenate((motion.times, interior))
        order = np.argsort(merged, kind="stable")
        merged = merged[order]
        x, x_rate = law.at(merged)
        x[0], x[-1] = motion.cart_start, motion.cart_end
        positions, rotations = motion.pose_at(merged)
        solved = np.empty((len(merged), motion.axes + 6))  # the cart's axes, then the arm the IK writes
        solved[:, :motion.axes] = np.reshape(x, (len(merged), -1))
        ik = solve_ik(robot, BaseTargets(robot, positions, rotations, x), motion.arm_start,
                      out=solved[:, motion.axes:])
        steps(f"segment {j} at {rate:g} Hz: measuring")
        where = np.empty(len(merged), dtype=int)
        where[order] = np.arange(len(merged))
        new_idx = where[len(motion.times):]
        seg_rows, seg_times = solved[new_idx], interior
        if closing:
            seg_times = np.append(seg_times, end if last or g_hi is None else g_hi / rate)  # g_hi set unless last
            seg_rows = np.vstack([seg_rows, motion.q_end])
            new_idx = np.append(new_idx, len(merged) - 1)
        else:
            between.append((names[j], hi_t))
        start_row = grid[j - 1] is not None  # the segment's first row is its start waypoint's
        # the rows measured as this segment's: its start waypoint's row when on the grid, then its own
        # (at the waypoints' exact times, which the grid times match within GRID_TOLERANCE)
        if start_row:
            m_times, m_rows = np.concatenate(([lo_t], seg_times)), np.vstack([motion.q_start, seg_rows])
            m_idx = np.concatenate(([0], new_idx))  # their places in the merged grid
        else:
            m_times, m_rows, m_idx = seg_times.copy(), seg_rows, new_idx
        if closing:
            m_times[-1] = hi_t  # the merged grid's last time (the segment's end)
        if len(m_times):
            m = measure(robot, motion, m_times, m_rows, ik.max_pose_error, previous, (solved[0], solved[-1]),
                        lambda t, law=law: law.at(t)[0], rest=(j == 1, last),
                        bands=(bounds.wrist, bounds.elbow), law_poses=(positions[m_idx], rotations[m_idx]))
            measurements.append(m)
            found += findings(m, bounds, robot, motion, method, finer="use a higher rate")
            previous = ((float(m_times[-2]), m_rows[-2]) if closing and len(m_times) > 1
                        else (float(m_times[-1]), m_rows[-1]))
        count += len(seg_times)
        wp_rows.append(count - 1 if closing else count)
        times.append(seg_times)
        joints.append(seg_rows)
        if velocities:
            need = np.concatenate(([0], new_idx))
            linear, angular = motion.velocity_at(merged[need])
            qdot = np.column_stack([x_rate[need], joint_rates(robot, ik.joints[need], rotations[need], linear,
                                                              angular, x_rate[need])])
            if j == 1:
                rates.append(qdot[:1])  # row 0 belongs to segment 1
            elif start_row:
                rates[-1][-1] = qdot[0]  # a shared waypoint row: the segment that starts there
            rates.append(qdot[1:])
        steps("planned" if last else f"segment {j + 1} at {rate:g} Hz: inverse kinematics")
    t = np.concatenate(times)
    traj = Trajectory(t, np.vstack(joints), robot.joint_names, tuple(wp_rows), robot.cart_names)
    return traj, RateRows(rate, tuple(measurements), tuple(found), tuple(between),
                          np.vstack(rates) + 0.0 if velocities else None)
