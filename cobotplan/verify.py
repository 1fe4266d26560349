"""One measurement of produced rows, on any time grid, and one verdict on it.

:func:`measure` recomputes every figure of a segment's rows from the rows themselves
(forward kinematics), never from the planner's intermediate results: the flange's
clearance from joint 1's axis at the rows and a lower bound on it between them, its
distance from the taught primitive and from the motion law (position and
orientation), the error at the waypoints, and the speed and acceleration of every
joint and of the cart. :func:`findings` holds those figures against the program's
limits (:class:`Bounds`) and the tolerances of :mod:`cobotplan.bounds`. ``plan`` (on
the planner's grid and at a controller rate), ``check`` and ``compare`` all use them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .bounds import (
    ACCELERATION_SLACK,
    IK_RESIDUAL_TOLERANCE,
    JOINT_LIMIT_SLACK,
    ORIENTATION_TOLERANCE,
    PATH_TOLERANCE,
    RAIL_SLACK,
    SPEED_SLACK,
    WAYPOINT_TOLERANCE,
)
from .cart.region import clearance_between, dense_substeps
from .findings import Finding, Reason
from .motion import SegmentMotion
from .program import Program
from .program.units import say, say_span
from .robot import Robot
from .robot.model import VECTORISED_ROWS
from .threshold import quote


@dataclass(frozen=True)
class Bounds:
    """The program's limits that rows must keep.

    Attributes:
        clearance: r_C + margin [m]: rows and the motion between them stay farther from the axis.
        travel: Per cart axis (x, then y), its travel (lower, upper) [m].
        velocity_limits: Per axis, its speed limit [m/s] or None (no limit).
        acceleration_limits: Per axis, its acceleration limit [m/s²] or None.
        wrist, elbow: Bands [rad]: |sin q5| >= sin(wrist), |sin q3| >= sin(elbow) (0: none).
    """

    clearance: float
    travel: tuple[tuple[float, float], ...]
    velocity_limits: tuple[float | None, ...]
    acceleration_limits: tuple[float | None, ...]
    wrist: float = 0.0
    elbow: float = 0.0

    @classmethod
    def of(cls, program: Program) -> Bounds:
        """The bounds ``program`` sets."""
        s, c = program.singularity, program.cart
        return cls(float(s.radius + s.margin), tuple((float(lo), float(hi)) for lo, hi in c.travel),
                   c.velocity_limits, c.acceleration_limits, float(s.wrist), float(s.elbow))

    @property
    def axes(self) -> int:
        """Number of cart axes."""
        return len(self.travel)


@dataclass(frozen=True, eq=False)
class Measurement:
    """Figures of one segment's rows, measured by forward kinematics of the rows.

    Attributes:
        segment: Segment number, from 1.
        joint_names: The arm's joint names (for messages).
        times: Row times [s] (n,).
        rows: Configurations (n, axes + 6): the cart's axes [m] then the arm's joints [rad].
        clearance: Flange distance from joint 1's axis at each row [m] (n,).
        clearance_between: Per row interval, a lower bound on that distance between the rows [m];
            the intervals start at ``between_times`` (the last is the last row's time).
        between_times: The row times the intervals of ``clearance_between`` and ``speeds`` run
            between: ``times``, preceded by the row before the segment when its interval
            straddles the segment's start waypoint.
        path_error: The TCP's distance from the taught primitive [m] (n,).
        timing_error: The TCP's distance from the motion law's point at the row's time [m] (n,).
        orientation_error: Angle between the flange's orientation and the motion law's [rad] (n,).
        neighbours: The rows around ``rows`` that the speeds and accelerations are taken with
            (the row before the segment, the rests at the program's ends).
        speed_peaks: Per axis, its largest speed between rows, |speeds| (axes + 6,) [m/s, rad/s].
        acceleration_peaks: Per axis, its largest acceleration, |accelerations| (axes + 6,) [m/s², rad/s²].
        acceleration_peak_rows: Per axis, where in ``accelerations`` that is (the first such) (axes + 6,).
        start_error, end_error: |q - q_taught| at the segment's first and last waypoint (axes + 6,), or
            None when that waypoint has no row on the grid.
        ik_residual: The inverse kinematics' largest residual [m or rad] (NaN when the arm's rows
            come from the method itself, as with ``redundant``).
        arm_between: For UR arms, per row interval of ``between_times``, the least (wrist
            |sin q5|, elbow |sin q3|) in the taught branch between the rows (n - 1, 2), with
            NaN where the branch has no solution there (out of the arm's reach); None otherwise.
        arm_lost: For UR arms, per row, whether the taught branch has no solution there (n,) (the
            arm must leave its taught configuration to hold the flange); None otherwise.
        speed_limit: The arm's joint speed limits [rad/s] (6,).
    """

    segment: int
    joint_names: tuple[str, ...]
    times: np.ndarray
    rows: np.ndarray
    clearance: np.ndarray
    clearance_between: np.ndarray
    between_times: np.ndarray
    path_error: np.ndarray
    timing_error: np.ndarray
    orientation_error: np.ndarray
    neighbours: Neighbours
    speed_peaks: np.ndarray
    acceleration_peaks: np.ndarray
    acceleration_peak_rows: np.ndarray
    start_error: np.ndarray | None
    end_error: np.ndarray | None
    ik_residual: float
    speed_limit: np.ndarray
    arm_between: np.ndarray | None = None
    arm_lost: np.ndarray | None = None

    # -- summaries ---------------------------------------------------------------------

    @property
    def axes(self) -> int:
        """Number of cart axes (the first columns of ``rows``)."""
        return self.rows.shape[1] - 6

    @property
    def cart(self) -> np.ndarray:
        """The cart at the rows [m]: (n,) on one axis, (n, axes) on more."""
        return cart_columns(self.rows)

    @property
    def min_clearance(self) -> float:
        """Smallest clearance at the rows [m]."""
        return float(self.clearance.min(initial=math.inf))

    @property
    def min_clearance_time(self) -> float:
        """When it occurs [s] (NaN without rows)."""
        return float(self.times[int(np.argmin(self.clearance))]) if len(self.times) else math.nan

    @property
    def min_clearance_between(self) -> float:
        """Smallest clearance between rows [m] (inf without an interval)."""
        return float(self.clearance_between.min(initial=math.inf))

    @property
    def max_path_error(self) -> float:
        return float(self.path_error.max(initial=0.0))

    @property
    def max_timing_error(self) -> float:
        return float(self.timing_error.max(initial=0.0))

    @property
    def max_orientation_error(self) -> float:
        return float(self.orientation_error.max(initial=0.0))

    @property
    def end_joint_error(self) -> float:
        """Largest |q - q_taught| at the segment's end [m or rad] (NaN without a row there)."""
        return math.nan if self.end_error is None else float(self.end_error.max())

    @property
    def waypoint_error(self) -> float:
        """Largest |q - q_taught| at both of the segment's waypoints that have rows [m or rad]."""
        errs = [e.max() for e in (self.start_error, self.end_error) if e is not None]
        return float(max(errs)) if errs else math.nan

    @property
    def speed_ratio(self) -> np.ndarray:
        """Per row interval, each arm joint's speed over its limit (n - 1, 6)."""
        return np.abs(self.speeds[:, self.axes:]) / self.speed_limit

    @property
    def speeds(self) -> np.ndarray:
        """Per row interval of ``between_times``, signed speed of every axis [m/s, rad/s] (computed
        from the rows on each access; the measurement keeps only :attr:`speed_peaks`)."""
        return _speeds(self.between_times, self.rows, self.neighbours.before, 0, len(self.between_times) - 1)

    @property
    def accelerations(self) -> np.ndarray:
        """Signed acceleration of every axis at the rows that have a neighbour on both sides (the row
        before the segment and the rests included) [m/s², rad/s²] (computed from the rows on each
        access; the measurement keeps only its peaks)."""
        return _accelerations(self.times, self.rows, self.neighbours, 0, self.neighbours.count(len(self.rows)))[0]

    @property
    def acceleration_times(self) -> np.ndarray:
        """The times of :attr:`accelerations` [s]."""
        return self.neighbours.times(self.times)[1:-1]

    @property
    def joint_speed_ratios(self) -> np.ndarray:
        """Per arm joint, its largest speed over its limit (6,) (the column maxima of :attr:`speed_ratio`)."""
        return self.speed_peaks[self.axes:] / self.speed_limit

    @property
    def max_joint_speed_ratio(self) -> float:
        return float(self.joint_speed_ratios.max(initial=0.0))

    @property
    def fastest_joint(self) -> str:
        return self.joint_names[int(np.argmax(self.joint_speed_ratios))] if len(self.between_times) > 1 \
            else self.joint_names[0]

    @property
    def cart_speeds(self) -> np.ndarray:
        """Per axis, its largest speed between rows [m/s] (axes,)."""
        return self.speed_peaks[:self.axes]

    @property
    def cart_accelerations(self) -> np.ndarray:
        """Per axis, its largest acceleration at the rows [m/s²] (axes,)."""
        return self.acceleration_peaks[:self.axes]

    def acceleration_peak(self, axis: int) -> float:
        """The time [s] of axis ``axis``'s largest acceleration."""
        return float(self.neighbours.times(self.times)[1 + int(self.acceleration_peak_rows[axis])])

    @property
    def max_cart_speed(self) -> float:
        """The cart's largest speed between rows [m/s] (of any axis)."""
        return float(self.cart_speeds.max())

    @property
    def max_cart_acceleration(self) -> float:
        """The cart's largest acceleration at the rows [m/s²] (of any axis)."""
        return float(self.cart_accelerations.max())

    @property
    def cart_travel(self) -> float:
        """The length of the cart's path through its rows [m] (Σ|Δq0| on one axis)."""
        steps = np.diff(self.rows[:, :self.axes], axis=0)
        return float(np.abs(steps[:, 0]).sum() if self.axes == 1 else np.hypot(*steps.T).sum())


@dataclass(frozen=True, eq=False)
class Neighbours:
    """The rows a segment's speeds and accelerations are taken with, besides its own.

    Attributes:
        before: The row before the segment (axes + 6,) when its interval is one of the segment's
            (it straddles the segment's start waypoint), else None.
        previous: (time, row) of the row before the first one (the previous segment's), or None.
        rest: Whether the robot stands still before the first row and after the last: the same
            row one interval before (after) is then a neighbour.
    """

    before: np.ndarray | None
    previous: tuple[float, np.ndarray] | None
    rest: tuple[bool, bool]

    def around(self, times: np.ndarray, rows: np.ndarray
               ) -> tuple[list[tuple[float, np.ndarray]], list[tuple[float, np.ndarray]]]:
        """(time, row) of the neighbours before the rows and after them, in order."""
        front = [] if self.previous is None else [(float(self.previous[0]), np.asarray(self.previous[1], float))]
        if len(times) > 1 and self.rest[0]:  # from rest: the same row one interval before
            front.insert(0, (2.0 * times[0] - times[1], rows[0]))
        back = [(2.0 * times[-1] - times[-2], rows[-1])] if len(times) > 1 and self.rest[1] else []
        return front, back

    def times(self, times: np.ndarray) -> np.ndarray:
        """The times of the rows with their neighbours, in order [s]."""
        front, back = self.around(times, times[:, None])
        return np.concatenate(([t for t, _ in front], times, [t for t, _ in back]))

    def count(self, n: int) -> int:
        """The number of accelerations of ``n`` rows with these neighbours."""
        k = n + (self.previous is not None) + (n > 1 and self.rest[0]) + (n > 1 and self.rest[1])
        return max(k - 2, 0)


def _speeds(between_times: np.ndarray, rows: np.ndarray, before: np.ndarray | None, a: int, b: int) -> np.ndarray:
    """The speeds of row intervals a..b - 1 of ``between_times`` [m/s, rad/s]: (rows[i + 1] - rows[i]) /
    (t[i + 1] - t[i]) over the rows, preceded by ``before`` when given."""
    if before is None:
        q = rows[a:b + 1]
    else:
        q = rows[a - 1:b] if a > 0 else np.vstack([before, rows[:b]])
    speeds = np.diff(q, axis=0)
    speeds /= np.diff(between_times[a:b + 1])[:, None]
    return speeds


def _accelerations(times: np.ndarray, rows: np.ndarray, neighbours: Neighbours, a: int, b: int
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Accelerations a..b - 1 of the rows with their neighbours, and their times: the second
    differences (v(i + 1) - v(i)) / ((t(i + 2) - t(i)) / 2) of the speeds v between consecutive ones."""
    front, back = neighbours.around(times, rows)
    h, n = len(front), len(rows)
    lo, hi = a, b + 2  # the rows (with neighbours) these accelerations take
    parts_t: list[Any] = []
    parts_q: list[np.ndarray] = []
    for t, q in front[lo:min(hi, h)]:
        parts_t.append([t])
        parts_q.append(q[None])
    r0, r1 = max(lo - h, 0), min(hi - h, n)
    if r1 > r0:
        parts_t.append(times[r0:r1])
        parts_q.append(rows[r0:r1])
    for t, q in back[max(lo - h - n, 0):max(hi - h - n, 0)]:
        parts_t.append([t])
        parts_q.append(q[None])
    acc_t = np.concatenate(parts_t) if parts_t else np.zeros(0)
    if len(acc_t) <= 2:
        return np.zeros((0, rows.shape[1])), np.zeros(0)
    acc_q = np.concatenate(parts_q) if len(parts_q) > 1 else parts_q[0]
    v = np.diff(acc_q, axis=0) / np.diff(acc_t)[:, None]
    return np.diff(v, axis=0) / (0.5 * (acc_t[2:] - acc_t[:-2]))[:, None], acc_t[1:-1]


def _peaks(blocks, width: int, rows: bool = True) -> tuple[np.ndarray, np.ndarray | None]:
    """Per column, the largest |x| of consecutive blocks (m, width) of a table, and (with ``rows``)
    its row, the first such (NaN counts as the largest, as with numpy's max and argmax)."""
    peak, where, start = np.zeros(width), np.zeros(width, dtype=np.int64) if rows else None, 0
    for block in blocks:
        if len(block):
            size = np.abs(block)
            top = size.max(axis=0)
            if where is not None:
                better = (top > peak) | (np.isnan(top) & ~np.isnan(peak))
                where = np.where(better, start + size.argmax(axis=0), where)
            peak = np.maximum(peak, top)
        start += len(block)
    return peak, where


def cart_columns(rows: np.ndarray) -> np.ndarray:
    """The cart's columns of configurations (n, axes + 6): (n,) on one axis, (n, axes) on more
    (the shapes :class:`~cobotplan.robot.Robot` takes)."""
    k = rows.shape[1] - 6
    return rows[:, 0] if k == 1 else rows[:, :k]


def measure(robot: Robot, motion: SegmentMotion, times: np.ndarray, rows: np.ndarray,
            ik_residual: float = math.nan, previous: tuple[float, np.ndarray] | None = None,
            waypoint_rows: tuple[np.ndarray | None, np.ndarray | None] | None = None,
            cart_at=None, rest: tuple[bool, bool] = (False, False), flange: np.ndarray | None = None,
            bands: tuple[float, float] = (0.0, 0.0),
            law_poses: tuple[np.ndarray, np.ndarray] | None = None) -> Measurement:
    """Measure one segment's rows ``rows`` (n, axes + 6) at ``times`` [s] (any grid inside the segment).

    Args:
        ik_residual: The inverse kinematics' largest residual on these rows [m or rad].
        previous: (time, row) of the row just before the first one (the previous segment's),
            so that the acceleration at the first row is measured across the waypoint.
        waypoint_rows: The configurations at the segment's two waypoint times when they are
            not rows of this grid (None for a waypoint without one); by default the first
            and last rows when they are at those times.
        cart_at: The cart law, ``cart_at(t) -> positions [m]``, for the motion between rows
            (default: the cart moves linearly between its rows).
        rest: Whether the robot stands still before the first row and after the last (the
            program's start and end): the accelerations then include those from and to rest,
            measured against a row one interval before (after) with the same configuration.
        flange: The rows' flange poses in the arm's base (N, 4, 4), when the IK computed them
            (each row's forward kinematics is then not computed again).
        bands: The program's wrist and elbow bands [rad] (0: none), which decide where the arm
            is checked between dense rows.
        law_poses: The motion law's flange positions (n, 3) [m] and orientations (n, 3, 3) at
            ``times``, when already computed (by default the motion's samples on its own grid,
            else :meth:`~cobotplan.motion.SegmentMotion.pose_at`).
    """
    times = np.asarray(times, dtype=float)
    rows = np.asarray(rows, dtype=float)
    n = len(rows)
    cart = cart_columns(rows)
    # the figures of each row, from its forward kinematics, MEASURE_CHUNK rows at a time
    clearance, path_error, timing_error, orientation_error = (np.empty(n) for _ in range(4))
    ur = robot.analytic is not None
    values, gap, arm_lost = (np.empty((n, 2)), np.empty(n), np.empty(n, bool)) if ur else (None, None, None)
    own_grid = times is motion.times  # the planner's own grid: the motion law's samples
    # one FK for all the rows, whatever the chunks (the closed form on many rows, as flange_poses_world)
    closed = flange is None and robot.analytic is not None and n > VECTORISED_ROWS
    for a in range(0, n, MEASURE_CHUNK):
        b = min(n, a + MEASURE_CHUNK)
        part = slice(a, b)
        in_base: np.ndarray | None
        if flange is not None:
            in_base = flange[part]
        else:
            in_base = robot.analytic.forward(rows[part, motion.axes:]) if closed else None
        poses = robot.flange_poses_world(rows[part], in_base)
        world, rotations = poses[:, :3, 3], poses[:, :3, :3]
        # the taught path and timing are the TCP's
        tool = world if motion.tcp is None else world + np.einsum("nij,j->ni", rotations, motion.tcp[:3, 3])
        clearance[part] = robot.clearance(world, cart[part])
        if law_poses is not None:
            law_positions, law_rotations = law_poses[0][part], law_poses[1][part]
        elif own_grid:
            law_positions, law_rotations = motion.positions[part], motion.rotations[part]
        else:
            law_positions, law_rotations = motion.pose_at(times[part])
        difference = (rotations - law_rotations).reshape(b - a, 9)
        chord = np.sqrt(np.einsum("ni,ni->n", difference, difference)) / (2.0 * np.sqrt(2.0))
        orientation_error[part] = 2.0 * np.arcsin(np.minimum(chord, 1.0))
        path_error[part] = motion.primitive.distance(tool)
        timing_error[part] = np.linalg.norm(tool - _tcp_law(motion, times[part], law_positions), axis=1)
        if values is not None and gap is not None and arm_lost is not None:
            values[part], gap[part], arm_lost[part] = arm_at_rows(robot, motion, poses, rows[part])
        del poses, world, rotations, tool, difference
    # Row intervals: the segment's own, and the one from the row before it when that one
    # straddles the segment's start waypoint (a waypoint between two rows of a rate grid).
    between = _clearance_between(motion, robot.axis_xy, times, cart, cart_at)
    i_times, i_rows = times, rows
    if previous is not None and len(times) and times[0] > motion.t0:
        (t_prev, q_prev), t0 = previous, motion.t0
        k = motion.axes
        c_prev, c_first = robot.carriage(q_prev[:k])[:2], robot.carriage(rows[0, :k])[:2]
        c_wp = np.array([np.interp(t0, [t_prev, times[0]], [c_prev[i], c_first[i]]) for i in range(2)])
        p_prev = robot.flange_positions_world(q_prev[None, :])[0, :2] - robot.axis_xy - c_prev
        p_wp = motion.positions[0, :2] - robot.axis_xy - c_wp
        pair = np.vstack([c_wp[:k], c_first[:k]])
        before = clearance_between(motion, robot.axis_xy, np.array([t0, times[0]]), pair[:, 0] if k == 1 else pair)
        near = min(np.hypot(*p_prev), np.hypot(*p_wp))
        chord = np.hypot(*(p_wp - p_prev))  # the previous segment's piece, taken straight
        between = np.concatenate(([min(math.sqrt(max(near**2 - 0.25 * chord**2, 0.0)), before[0])], between))
        i_times, i_rows = np.concatenate(([t_prev], times)), np.vstack([q_prev, rows])
    neighbours = Neighbours(i_rows[0] if len(i_rows) > len(rows) else None, previous, rest)
    width = rows.shape[1]
    speed_peaks, _ = _peaks((_speeds(i_times, rows, neighbours.before, a, min(a + MEASURE_CHUNK, len(i_times) - 1))
                             for a in range(0, len(i_times) - 1, MEASURE_CHUNK)), width, rows=False)
    count = neighbours.count(n)
    acceleration_peaks, acceleration_peak_rows = _peaks(
        (_accelerations(times, rows, neighbours, a, min(a + MEASURE_CHUNK, count))[0]
         for a in range(0, count, MEASURE_CHUNK)), width)
    arm_between = None
    if values is not None and gap is not None:
        if not ik_residual <= IK_RESIDUAL_TOLERANCE:  # rows off the motion law: ask at the law's own poses
            arm_lost = _taught_branch(robot, motion, times, cart)[1]
        if len(i_rows) > len(rows):  # the previous segment's row
            before_values, before_gap, _ = arm_at_rows(robot, motion, robot.flange_poses_world(i_rows[:1]), i_rows[:1])
            values, gap = np.vstack([before_values, values]), np.concatenate([before_gap, gap])
        sines = (math.sin(bands[0]), math.sin(bands[1]))
        arm_between = _arm_between(robot, motion, i_times, i_rows, cart_at, (values, gap), sines)
    if waypoint_rows is None:
        waypoint_rows = (rows[0] if times[0] == motion.t0 else None, rows[-1] if times[-1] == motion.t1 else None)
    start, end = waypoint_rows
    return Measurement(
        segment=motion.index, joint_names=robot.joint_names, times=times, rows=rows,
        clearance=clearance, clearance_between=between, between_times=i_times,
        path_error=path_error, timing_error=timing_error, orientation_error=orientation_error,
        neighbours=neighbours, speed_peaks=speed_peaks, acceleration_peaks=acceleration_peaks,
        acceleration_peak_rows=np.asarray(acceleration_peak_rows),
        start_error=None if start is None else np.abs(start - motion.q_start),
        end_error=None if end is None else np.abs(end - motion.q_end),
        ik_residual=float(ik_residual), speed_limit=robot.velocity_limit, arm_between=arm_between,
        arm_lost=arm_lost,
    )


#: Rows whose figures :func:`measure` computes at a time (bounds the pose stacks held in memory).
MEASURE_CHUNK = 1 << 16


def _clearance_between(motion: SegmentMotion, axis_xy: np.ndarray, times: np.ndarray, cart: np.ndarray,
                       cart_at) -> np.ndarray:
    """:func:`~cobotplan.cart.region.clearance_between` of every row interval, :data:`MEASURE_CHUNK`
    intervals at a time with the sub-intervals of the whole (the same bounds, less memory)."""
    n = len(times) - 1
    if n <= MEASURE_CHUNK:
        return clearance_between(motion, axis_xy, times, cart, cart_at)
    sub = dense_substeps(n)
    return np.concatenate([clearance_between(motion, axis_xy, times[a:a + MEASURE_CHUNK + 1],
                                             cart[a:a + MEASURE_CHUNK + 1], cart_at, sub)
                           for a in range(0, n, MEASURE_CHUNK)])


#: Points per row interval at which the arm's reach and bands are checked between rows.
ARM_SUBSTEPS = 4


def branch_geometry(robot: Robot, motion: SegmentMotion, t: np.ndarray, cart: np.ndarray):
    """The taught branch's geometry (:class:`~cobotplan.cart.arm.ArmGeometry`) at times ``t`` of the
    motion law, and the cart positions along the rail to evaluate it at, for the cart at ``cart``
    ((N,) or (N, 2)) [m]: on two axes y is carried over to the flange."""
    from .cart import arm

    positions, rotations = motion.pose_at(t)
    if motion.axes > 1:  # the geometry moves the cart along x: carry y over to the flange
        positions[:, 1] -= cart[:, 1]
    x = cart if motion.axes == 1 else cart[:, 0]
    flange = np.zeros((len(t), 4, 4))
    flange[:, :3, :3], flange[:, :3, 3], flange[:, 3, 3] = rotations, positions, 1.0
    return arm.arm_geometry(robot, flange, int(arm.branch_of(robot.analytic, motion.arm_start))), x


def _taught_branch(robot: Robot, motion: SegmentMotion, t: np.ndarray, cart: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray]:
    """At times ``t`` of the motion law with the cart at ``cart`` [m]: the taught branch's (wrist
    |sin q5|, elbow |sin q3|) (N, 2), and where the branch has no solution (N,) (the wrist centre
    within d4 of joint 1's axis, or beyond the elbow's reach)."""
    geometry, x = branch_geometry(robot, motion, t, cart)
    values = np.column_stack([geometry.wrist_sine(x), geometry.elbow_sine(x)])
    with np.errstate(invalid="ignore"):
        lost = ~geometry.reachable(x) | (geometry.shoulder_distance(x) < robot.analytic.d4)
    return values, lost


#: Up to this many points the arm is checked between every pair of rows; past it, only between rows
#: whose values come within :func:`_near` of a band or the reach hole (the rest cannot reach it).
ARM_POINTS = 40_000
#: Pad [|sin| or m] of that test beyond what the rows' own changes allow.
ARM_NEAR_PAD = 1e-3


def arm_at_rows(robot: Robot, motion: SegmentMotion, poses: np.ndarray, rows: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """From the rows themselves (UR arms): per row the (wrist |sin q5|, elbow |sin q3|) (n, 2), the
    wrist centre's distance from joint 1's axis less d4 [m] (n,), and whether the row is in
    another branch than the taught one (n,): its shoulder (the wrist centre's side of link 1's
    x axis), wrist (sign of sin q5) or elbow (sign of sin q3) differs where the sign is clear.

    ``poses`` are the rows' flange poses in the world (N, 4, 4) [m]."""
    from .cart import arm

    kin = robot.analytic
    k = motion.axes
    q = rows[:, k:]
    flange = poses if np.array_equal(kin.tool, np.eye(4)) else poses @ np.linalg.inv(kin.tool)
    dh_base = robot.mount.homogeneous @ kin.base  # the DH base in the world with the cart at 0
    rot, origin = dh_base[:3, :3], dh_base[:3, 3]
    w = flange[:, :3, 3] - kin.d6 * flange[:, :3, 2] - origin
    w[:, :k] -= rows[:, :k]
    wx = w[:, 0] * rot[0, 0] + w[:, 1] * rot[1, 0] + w[:, 2] * rot[2, 0]  # rotᵀ w, the DH base's x and y
    wy = w[:, 0] * rot[0, 1] + w[:, 1] * rot[1, 1] + w[:, 2] * rot[2, 1]
    values = np.abs(np.sin(q[:, [4, 2]]))
    gap = np.hypot(wx, wy) - kin.d4
    taught = int(arm.branch_of(kin, motion.arm_start))
    signs = np.column_stack([wx * np.cos(q[:, 0]) + wy * np.sin(q[:, 0]), np.sin(q[:, 4]), np.sin(q[:, 2])])
    want = np.array([1.0 if taught < 4 else -1.0, 1.0 if (taught // 2) % 2 == 0 else -1.0,
                     1.0 if taught % 2 == 0 else -1.0])
    lost = np.any(signs * want < -1e-9, axis=1)
    return values, gap, lost


def _near(values: np.ndarray, floor: float) -> np.ndarray:
    """Per row interval, whether ``values`` at the rows (n,) may come below ``floor`` between them:
    an end within twice the interval's change, plus the rows' curvature and :data:`ARM_NEAR_PAD`."""
    step = np.abs(np.diff(values))
    bend = np.zeros_like(step)
    if len(values) > 2:
        curve = np.abs(np.diff(values, 2))
        bend[:-1] = curve
        bend[1:] = np.maximum(bend[1:], curve)
    return np.minimum(values[:-1], values[1:]) < floor + 2.0 * step + bend + ARM_NEAR_PAD


def _arm_between(robot: Robot, motion: SegmentMotion, times: np.ndarray, rows: np.ndarray, cart_at,
                 at_rows: tuple[np.ndarray, np.ndarray] | None = None, bands: tuple[float, float] = (0.0, 0.0)
                 ) -> np.ndarray:
    """Per row interval, the least |sin q5| and |sin q3| of the taught branch at points between the
    rows (the flange on its motion law, the cart on its law), NaN where the branch has no solution.

    ``at_rows``: the rows' own (values (n, 2), reach gap (n,)) (:func:`arm_at_rows`); with many rows
    only the intervals that come near a band (``bands``: sin of the wrist and elbow bands), the
    elbow's ends of travel or the reach hole are checked between rows; the others take the smaller
    of their ends' values."""
    n = len(times) - 1
    if n < 1:
        return np.zeros((0, 2))
    check = np.ones(n, bool)
    out = np.zeros((n, 2))
    if at_rows is not None and n * ARM_SUBSTEPS > ARM_POINTS:
        values, gap = at_rows
        check = _near(gap, 0.0) | _near(values[:, 0], bands[0]) | _near(values[:, 1], bands[1])
        out = np.minimum(values[:-1], values[1:])
    idx = np.flatnonzero(check)
    if idx.size:
        frac = (np.arange(1, ARM_SUBSTEPS + 1) / (ARM_SUBSTEPS + 1))[None, :]
        t = (times[idx, None] + frac * (times[idx + 1] - times[idx])[:, None]).ravel()
        t = np.clip(t, motion.t0, motion.t1)  # an interval from the previous segment's row starts at its waypoint
        if cart_at is not None:
            cart = cart_at(t)
        else:
            cart = np.column_stack([np.interp(t, times, rows[:, i]) for i in range(motion.axes)])
            cart = cart[:, 0] if motion.axes == 1 else cart
        values, lost = _taught_branch(robot, motion, t, cart)
        with np.errstate(invalid="ignore"):
            part = np.min(values.reshape(idx.size, ARM_SUBSTEPS, 2), axis=1)
        part[np.any(lost.reshape(idx.size, ARM_SUBSTEPS), axis=1)] = np.nan
        out[idx] = part
    return out


def _tcp_law(motion: SegmentMotion, times: np.ndarray, flange_positions: np.ndarray) -> np.ndarray:
    """The motion law's TCP positions at ``times`` (the flange's when there is no TCP)."""
    if motion.tcp is None:
        return flange_positions
    positions = motion.tcp_position_at(times)
    positions[times == motion.t0] = motion.primitive.start
    positions[times == motion.t1] = motion.primitive.end
    return positions


def over_one(ratio: float) -> str:
    """A ratio over 1 to the digits that show it over 1: two decimals, or four rounded up (1.004 is not
    "1.00", nor 1.00004 "1.0000")."""
    return f"{ratio:.2f}" if round(ratio, 2) > 1 else quote(ratio, 4, up=True)


def findings(m: Measurement, bounds: Bounds, robot: Robot, motion: SegmentMotion, method: str,
             finer: str = "use a smaller planner.step") -> list[Finding]:
    """Every bound the measured rows break, as findings of segment ``m.segment``.

    Args:
        method: The cart law's name (for messages).
        finer: What the operator can do when only the motion between rows comes too close.
    """
    seg, out = m.segment, []
    radius = bounds.clearance

    def add(reason: Reason, message: str, t: float | None = None) -> None:
        out.append(Finding(seg, reason, message, t))

    if m.min_clearance <= radius:
        add(Reason.SINGULAR, f"the {method} cart law enters the singular region: at t = {m.min_clearance_time:.3f} s "
            f"the flange is {say(m.min_clearance, 'length', '.4f')} from joint 1's axis (needs more than "
            f"{say(radius, 'length', '.4f')})",
            m.min_clearance_time)
    elif m.min_clearance_between <= radius:
        k = int(np.argmin(m.clearance_between))
        t0, t1 = m.between_times[k], m.between_times[k + 1]
        add(Reason.SINGULAR, f"between the rows at t = {t0:.4f} and {t1:.4f} s the flange may come within "
            f"{say(m.min_clearance_between, 'length', '.6f')} of joint 1's axis (needs more than "
            f"{say(radius, 'length', '.6f')}); {finer}", float(t0))
    axes, arm = m.axes, m.rows[:, m.axes:]
    for i, ((lo, hi), vmax, amax) in enumerate(zip(bounds.travel, bounds.velocity_limits, bounds.acceleration_limits)):
        # one axis: "the cart", "the rail"; two: "cart_x", "its travel"
        who, track = ("the cart", "the rail") if axes == 1 else (robot.cart_names[i], "its travel")
        cart = m.rows[:, i]
        if cart.min() < lo - RAIL_SLACK or cart.max() > hi + RAIL_SLACK:
            add(Reason.RAIL, f"{who} leaves {track} {say_span(lo, hi)} (reaches "
                f"{say_span(float(cart.min()), float(cart.max()), spec='.4f')})")
        limit = "cart.max_velocity" if axes == 1 else "its cart.max_velocity"
        if vmax and m.cart_speeds[i] > vmax * (1 + SPEED_SLACK):
            add(Reason.CART_LIMITS, f"{who} moves at {say(m.cart_speeds[i], 'velocity', '.4f')} between rows, over "
                f"{limit} of {say(vmax, 'velocity')}")
        limit = "cart.max_acceleration" if axes == 1 else "its cart.max_acceleration"
        if amax and m.cart_accelerations[i] > amax + ACCELERATION_SLACK:
            when = m.acceleration_peak(i)
            add(Reason.CART_LIMITS, f"{who} accelerates at {say(m.cart_accelerations[i], 'acceleration', '.4f')} "
                f"at t = {when:.3f} s, over {limit} = {say(amax, 'acceleration')}", when)
    if m.max_joint_speed_ratio > 1 + SPEED_SLACK:
        add(Reason.JOINT_LIMITS, f"{m.fastest_joint} moves at {over_one(m.max_joint_speed_ratio)} times its speed "
            "limit")
    outside = (arm < robot.lower - JOINT_LIMIT_SLACK) | (arm > robot.upper + JOINT_LIMIT_SLACK)  # NaN: inside
    if np.any(outside):
        # per joint out, how far [rad] its rows go beyond its limits (a column at a time: 10^6 rows stay lean)
        far = {int(j): np.where(outside[:, j], np.maximum(robot.lower[j] - arm[:, j], arm[:, j] - robot.upper[j]),
                                -np.inf) for j in np.flatnonzero(outside.any(axis=0))}
        col = max(far, key=lambda j: float(far[j].max()))
        row = int(np.argmax(far[col]))  # the farthest out
        first = float(m.times[int(np.flatnonzero(outside[:, col])[0])])
        add(Reason.JOINT_LIMITS, f"{robot.joint_names[col]} reaches {say(arm[row, col], 'angle', '.4f')} at "
            f"t = {m.times[row]:.3f} s, outside its limits "
            f"{say_span(robot.lower[col], robot.upper[col], 'angle', '.4f')}"
            + (f" (from t = {first:.3f} s)" if first < m.times[row] else ""), first)
    for col, (band, joint, reason) in enumerate(((bounds.wrist, 4, Reason.WRIST), (bounds.elbow, 2, Reason.ELBOW))):
        if band > 0 and len(m.times):
            value = np.abs(np.sin(arm[:, joint]))
            k = int(np.argmin(value))
            if value[k] < math.sin(band):
                add(reason, f"at t = {m.times[k]:.3f} s |sin q{joint + 1}| = {value[k]:.4f}, inside the {reason} band "
                    f"(needs at least sin({say(band, 'angle')}) = {math.sin(band):.4f})", float(m.times[k]))
            elif m.arm_between is not None and len(m.arm_between):
                between = np.nan_to_num(m.arm_between[:, col], nan=np.inf)
                k = int(np.argmin(between))
                if between[k] < math.sin(band):
                    t0, t1 = m.between_times[k], m.between_times[k + 1]
                    add(reason, f"between the rows at t = {t0:.4f} and {t1:.4f} s |sin q{joint + 1}| falls to "
                        f"{between[k]:.4f}, inside the {reason} band (needs at least {math.sin(band):.4f}); {finer}",
                        float(t0))
    if m.arm_lost is not None and m.arm_lost.any():
        lost_rows = np.flatnonzero(m.arm_lost)
        k0, k1 = int(lost_rows[0]), int(lost_rows[-1])
        add(Reason.REACH, f"from t = {m.times[k0]:.3f} to {m.times[k1]:.3f} s the arm cannot hold the flange in its "
            "taught configuration (the wrist centre comes within d4 of joint 1's axis, or beyond the elbow's "
            "reach): the rows change configuration there", float(m.times[k0]))
    elif m.arm_between is not None and np.isnan(m.arm_between).any(axis=1).any():
        k = int(np.flatnonzero(np.isnan(m.arm_between).any(axis=1))[0])
        t0, t1 = m.between_times[k], m.between_times[k + 1]
        add(Reason.REACH, f"between the rows at t = {t0:.4f} and {t1:.4f} s the taught branch cannot hold the "
            f"flange (out of the arm's reach); {finer}", float(t0))
    lost = not math.isnan(m.ik_residual) and not m.ik_residual <= IK_RESIDUAL_TOLERANCE
    if lost:
        add(Reason.UNREACHABLE, f"inverse kinematics left a pose error of {m.ik_residual:.2e} (m or rad): "
            "a sample is out of the arm's reach or at a singularity")
    if m.end_error is not None and m.end_joint_error > WAYPOINT_TOLERANCE and not lost:
        # a lost IK ends anywhere: that is 'unreachable'
        j = int(np.argmax(m.end_error))
        name = (*robot.cart_names, *robot.joint_names)[j]
        turns = m.end_error[j] / (2 * np.pi)
        extra = f" ({turns:.2f} turns)" if j >= axes and turns > 0.4 else ""
        add(Reason.WINDING, f"the arm reaches {motion.end_name} with {name} "
            f"{say(m.end_error[j], 'length' if j < axes else 'angle', '.3g')} away from the "
            f"taught value{extra}", motion.t1)
    if m.max_path_error > PATH_TOLERANCE or m.max_timing_error > PATH_TOLERANCE:
        add(Reason.PATH, f"the {'TCP' if motion.tcp is not None else 'flange'} leaves the taught motion by "
            f"{max(m.max_path_error, m.max_timing_error) * 1000:.2f} mm")
    if m.max_orientation_error > ORIENTATION_TOLERANCE:
        add(Reason.PATH, "the flange's orientation leaves the taught slerp by "
            f"{say(m.max_orientation_error, 'angle', '.2e')}")
    return out
