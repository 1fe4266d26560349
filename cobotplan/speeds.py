"""Joint-speed rows: rows on the cart law that keep the arm's joints within their speed limits,
linearised in the cart's position around a law planned before.

The rows' speeds are measured as the plan measures them (:mod:`cobotplan.verify`): a joint's
speed between two samples is its change over their interval. The arm follows the flange by
inverse kinematics, so at each sample its joints are a function q(x) of the cart's position
alone, with dq/dx = −J(q)⁻¹(ε, 0) (ε the cart's direction in the flange's frame, as a twist:
:func:`cobotplan.ik.joint_rates` of a cart moving at 1 m/s under a still flange). Around a law
x̄ that the IK has followed,

    q_(i+1) − q_i ≈ q̄_(i+1) − q̄_i + dq/dx|_(i+1) (x_(i+1) − x̄_(i+1)) − dq/dx|_i (x_i − x̄_i),

and the rows ask |q_(i+1) − q_i| <= :func:`aimed` ω Δt of every joint whose peak is at least
:data:`WATCHED` times its limit ω, and |x − x̄| <= a trust radius at the samples, where the
linearisation holds. The planner solves the law again with them and builds them anew around the
best law so far (``cobotplan.plan._keep_joint_speeds``); the rows it writes are measured as
always, so these rows only steer the law and never vouch for it.

Between the samples a joint can go faster than its change over their interval says: a
controller that follows the path more finely meets that peak. :func:`speed_between_rows`
estimates it (a cubic Hermite through the joints and their rates), for the rounds' settling, the
plan's warning and check's duration hint.
"""

from __future__ import annotations

import numpy as np

from .cart import LawRows, SegmentLaw
from .cart.spline import HermiteSpline
from .ik import BaseTargets, joint_rates
from .ik import solve as solve_ik
from .motion import SegmentMotion
from .robot import Robot

#: Fraction of each joint's speed limit the rows aim below it, for the linearisation's error and the
#: speed between rows (neither bounded by it: the plan measures the rows it writes).
SPEED_MARGIN = 0.02
#: How far [m] from the law they are built around the law may first move in one round.
TRUST_RADIUS = 0.1
#: The most it may move [m] in one round once rounds have shed what they asked.
MAX_TRUST_RADIUS = 0.4
#: Joints whose peak speed on the segment is below this fraction of their limit get no rows.
WATCHED = 0.5
#: The longest interval [s] between the nodes on which :func:`speed_between_rows` takes the joints.
NODE_SPACING = 0.01
#: Nodes closer than this [s] are one.
NODE_GAP = 1e-9


def aimed(ratio: float, reach: float) -> float:
    """The speed, over its limit, that the rows ask of a joint whose peak is ``ratio`` times its limit:
    above the ceiling 1 - :data:`SPEED_MARGIN` it sheds the share ``reach`` of the excess (1: all of
    it), below it may go up to the ceiling. (The rows hold the speeds at the planner's rows; between
    them, and at a controller's rate, a joint may go a little faster: hence the margin.)"""
    ceiling = 1.0 - SPEED_MARGIN
    return ceiling + (1.0 - reach) * max(ratio - ceiling, 0.0)


def joint_speed_rows(robot: Robot, motion: SegmentMotion, arm: np.ndarray, cart: np.ndarray,
                     reach: float = 1.0, trust: float = TRUST_RADIUS) -> LawRows | None:
    """Rows that keep the arm's joint speeds within their limits on ``motion``, linearised around
    the law ``cart`` [m] at its samples ((n + 1,) on one axis, (n + 1, 2) on two), which the arm's
    joints ``arm`` (n + 1, 6) [rad] follow; None when no joint comes near its limit.

    Args:
        reach: The share of its excess over the ceiling that each joint above it is asked to shed
            (:func:`aimed`).
        trust: How far [m] from ``cart`` the law may move (each axis, at every sample).
    """
    cart = np.reshape(cart, (len(arm), -1))
    n, axes = cart.shape
    times = motion.times
    dt = np.diff(times)
    steps = np.diff(arm, axis=0)
    limit = robot.velocity_limit
    peak = np.max(np.abs(steps) / dt[:, None], axis=0, initial=0.0)
    watched = np.flatnonzero(np.isfinite(limit) & (peak >= WATCHED * limit))
    if not watched.size:
        return None
    still = np.zeros((n, 3))
    along = np.stack([joint_rates(robot, arm, motion.rotations, still, still,  # dq/dc_axis [rad/m], (n, 6, axes)
                                  np.ones(n) if axes == 1 else np.tile(np.eye(2)[axis], (n, 1)))
                      for axis in range(axes)], axis=2)
    pairs, weights, lo, hi = [], [], [], []
    for axis in range(axes):  # the trust region
        w = np.zeros((n, 2, axes))
        w[:, 0, axis] = 1.0
        pairs.append(np.column_stack([times, times]))
        weights.append(w)
        lo.append(cart[:, axis] - trust)
        hi.append(cart[:, axis] + trust)
    interval = np.column_stack([times[:-1], times[1:]])
    for k in watched:
        bound = aimed(peak[k] / limit[k], reach) * limit[k] * dt
        w = np.stack([-along[:-1, k], along[1:, k]], axis=1)  # (n - 1, 2, axes)
        offset = np.einsum("isa,isa->i", w, np.stack([cart[:-1], cart[1:]], axis=1)) - steps[:, k]
        pairs.append(interval)
        weights.append(w)
        lo.append(offset - bound)  # the linear part's constant, moved over
        hi.append(offset + bound)
    return LawRows(*(np.concatenate(a) for a in (pairs, weights, lo, hi)))


def speed_between_rows(robot: Robot, motion: SegmentMotion, law: SegmentLaw, arm: np.ndarray
                       ) -> tuple[np.ndarray, float]:
    """Each arm joint's fastest speed between the planner's rows, over its limit (6,), and the time [s]
    of the fastest.

    The joints are taken at the rows ``arm`` (n + 1, 6) [rad] and, by the IK tracked from the taught
    start, at the cart law's knots inside the segment (where its acceleration may jump) and at times
    splitting longer intervals to at most :data:`NODE_SPACING`; their instantaneous rates there
    (:func:`cobotplan.ik.joint_rates` under the flange's motion law and the cart's law) make a cubic
    Hermite through them, whose peak is the estimate. (The rows' own speeds are their differences
    over their intervals, which such a peak can exceed.)"""
    t = motion.times
    extra = [np.zeros(0)]
    splits = np.ceil(np.diff(t) / NODE_SPACING - 1e-9).astype(int)
    for k in np.flatnonzero(splits > 1):
        extra.append(t[k] + (t[k + 1] - t[k]) * np.arange(1, splits[k]) / splits[k])
    if law.spline is not None:
        extra.append(law.spline.knots)
    more = np.unique(np.concatenate(extra))
    more = more[(more > t[0]) & (more < t[-1])]
    if len(more):
        more = more[np.concatenate(([True], np.diff(more) > NODE_GAP))]
        near = np.clip(np.searchsorted(t, more), 1, len(t) - 1)
        more = more[np.minimum(more - t[near - 1], t[near] - more) > NODE_GAP]  # not on a row
    times = np.sort(np.concatenate([t, more]))
    on_row = np.zeros(len(times), bool)
    on_row[np.searchsorted(times, t)] = True
    joints = np.empty((len(times), 6))
    joints[on_row] = arm  # the rows as written
    cart, cart_rate = law.at(times)
    if len(more):
        positions, rotations = motion.pose_at(times)
        nodes = np.flatnonzero(~on_row)
        before = np.searchsorted(t, times[nodes]) - 1  # the row before each node
        firsts = np.flatnonzero(np.diff(np.concatenate(([-1], before))))  # each interval's first node
        if len(firsts) > len(t) // 4:  # most intervals have nodes: track over every time
            joints[nodes] = solve_ik(robot, BaseTargets(robot, positions, rotations, cart),
                                     motion.arm_start).joints[nodes]
        else:  # each interval's nodes tracked from the row before them (the IK's first target is its start)
            for a, b in zip(firsts, np.append(firsts[1:], len(nodes))):
                span = np.concatenate(([nodes[a] - 1], nodes[a:b]))  # the row, then the nodes
                joints[span[1:]] = solve_ik(robot, BaseTargets(robot, positions[span], rotations[span], cart[span]),
                                            arm[before[a]]).joints[1:]
    else:
        rotations = motion.rotations
    linear, angular = motion.velocity_at(times)
    rates = joint_rates(robot, joints, rotations, linear, angular, cart_rate)
    peaks = [HermiteSpline(times, joints[:, k], rates[:, k]).peak_speed() for k in range(6)]
    ratios = np.array([speed for speed, _ in peaks]) / robot.velocity_limit
    return ratios, peaks[int(np.argmax(ratios))][1]
