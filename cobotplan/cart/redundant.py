"""The paper's "redundant approach" (§4, eq. 11 and 12): null-space resolution on the cart-and-arm chain.

At every sample the whole chain (``Robot.model7``: the cart's axes [m], one prismatic joint
each, then the arm's q1..q6 [rad]; 7 joints on a rail, 8 on a two-axis cart) moves by the
discretised eq. (11), closed-loop on the task error:

    q̇ = J⁺(q) (v_d + K_TASK · e) + [I - J⁺(q) J(q)] · K_NULL · (∂w/∂q)ᵀ

with J the 6x7 (6x8 on two axes) frame Jacobian of the flange in the LOCAL frame, v_d the flange's
feedforward twist from the motion law (LOCAL frame), e = log6(oMf⁻¹ · oM_d) the
SE(3) error (LOCAL frame, so Jacobian, twist and error all live in the same frame),
and w(q) of eq. (12):

    w(q) = -1/2 Σ_k ((q_k - q_k,mid) / (q_k,max - q_k,min))²

with the paper's ranges q_min = [0, -2π, ..., -2π], q_max = [1, 2π, ..., 2π] (its rail's
[0, 1] m, whatever the program's rail). On a two-axis cart both axes are extra degrees of
freedom (J is 6x8) and w keeps the paper's [0, 1] m for x; the paper has no y axis, so y
takes its own travel (lower, upper) from the program: the null space pulls y to the middle
of its travel, with time constant (upper - lower)² / K_NULL. A narrow y travel makes that
pull stiff (explicit Euler overshoots it once h · K_NULL / range² > 2); the travel limit
below then holds y, and x and the arm go on by eq. (11) on the 7 joints left, which is the
one-axis scheme with y frozen: on the paper's line with y in [-1e-3, 1e-3] m the clearance is
the one-axis scheme's within 2e-5 m and the miss at P2 within 4e-4 rad.

**Travel is a hard limit, per axis.** A step that would take an axis past its travel is
recomputed with that axis held where it is (the others and the arm track the task, by eq. (11)
on the joints left when that still leaves redundancy, by the arm's pseudo-inverse alone when
only the arm is left). When several axes would leave, the one that overshoots most is held
first and the step recomputed; if it still takes another axis out, that one is held too. So no
axis is ever planned off its travel.

J⁺ is a damped (Maciejewski–Klein) pseudo-inverse (:func:`damped_pinv`, by SVD; the step
applies it as Jᵀ (J Jᵀ + λ² I)⁻¹), so the step is finite at and near a singular Jacobian.
Nothing here steers the arm to the taught configuration at the segment's end: that is the
paper's point (Fig. 7).

Discretisation: explicit Euler with the motion's sample spacing (``SUBSTEPS`` = 1),
the paper's "discretized version of (11)". Its tracking error grows with the step
and the joint speed: ~1e-7 m on the paper's 200 s line, 1e-6 to 2e-4 m on faster
programs, on one axis or two (``SUBSTEPS`` = 4 divides it by about 4).

Gains on the paper's case (programs/paper_ur10_line.yaml) with this model: the
paper's unit null-space gain already gives its qualitative result. The gradient of
eq. (12) pulls the cart to 0.5 m (where it starts), so the cart wanders only in
0.455-0.500 m, the flange keeps 0.231 m from joint 1's axis (> r_C = 0.2 m), and the
arm ends at P2 with the cart at 0.493 m (taught 0.75 m) and shoulder_pan 0.61 rad
(taught 1.235 rad). Smaller gains (0.1, 0.01) let the task drag the cart into the
region (clearance 0.14 m); larger ones (10) behave like 1 with a larger tracking error.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from .. import linalg
from ..motion import SegmentMotion
from ..robot import Robot
from .problem import CartLaw, CartProblem, SegmentLaw, segment_by_segment

#: Joint ranges of eq. (12) (paper §4): cart [m], then the six arm joints [rad].
Q_MIN = np.array([0.0] + [-2.0 * math.pi] * 6)
Q_MAX = np.array([1.0] + [2.0 * math.pi] * 6)
Q_MID = 0.5 * (Q_MIN + Q_MAX)


def joint_ranges(travel: tuple[tuple[float, float], ...]) -> tuple[np.ndarray, np.ndarray]:
    """(q_min, q_max) of eq. (12) for a cart with the axes of ``travel`` (per axis (lower, upper) [m]).

    One axis: the paper's :data:`Q_MIN`, :data:`Q_MAX` (x in [0, 1] m, whatever the rail). Two
    axes: x keeps the paper's [0, 1] m, y takes its own travel, the arm the paper's ±2π.
    """
    if len(travel) == 1:
        return Q_MIN, Q_MAX
    lower = [float(Q_MIN[0])] + [float(lo) for lo, _ in travel[1:]]
    upper = [float(Q_MAX[0])] + [float(hi) for _, hi in travel[1:]]
    return np.array(lower + list(Q_MIN[1:])), np.array(upper + list(Q_MAX[1:]))

#: Null-space gain K_NULL of eq. (11) [unit(q_k)²/s per joint, i.e. m²/s for the cart and
#: rad²/s for the arm]: q̇_k = K_NULL ∂w/∂q_k = -K_NULL (q_k - q_k,mid) / range_k², so alone
#: the cart relaxes towards its mid value with time constant range_0² / K_NULL = 1 s and an
#: arm joint with (4π)² / K_NULL ≈ 158 s. The paper writes eq. (11) without a gain, i.e. 1.
K_NULL = 1.0
#: Proportional gain on the SE(3) task error [1/s] (K_TASK · dt must stay well below 1).
K_TASK = 10.0
#: Integration substeps per sample interval (the step is the motion's dt / SUBSTEPS).
SUBSTEPS = 1
#: Smallest singular value of J below which damping starts [m/rad, mixed task units].
DAMPING_THRESHOLD = 0.05
#: Largest damping factor λ [same units] of the damped pseudo-inverse (reached at σ_min = 0).
DAMPING_MAX = 0.05
#: Largest change of one joint in one step [m or rad]; bigger steps are scaled down.
MAX_STEP = 0.2


def objective(q: np.ndarray, q_min: np.ndarray = Q_MIN, q_max: np.ndarray = Q_MAX) -> float:
    """w(q) of eq. (12) for the configuration ``q`` (cart axes, then arm; dimensionless), with
    the ranges ``q_min``, ``q_max`` (default: the paper's 7-axis ones; :func:`joint_ranges`)."""
    u = (np.asarray(q, dtype=float) - 0.5 * (q_min + q_max)) / (q_max - q_min)
    return -0.5 * float(u @ u)


def objective_gradient(q: np.ndarray, q_min: np.ndarray = Q_MIN, q_max: np.ndarray = Q_MAX) -> np.ndarray:
    """(∂w/∂q)ᵀ of eq. (12) [1/m for the cart axes, 1/rad for the arm joints]."""
    return -(np.asarray(q, dtype=float) - 0.5 * (q_min + q_max)) / (q_max - q_min) ** 2


def damped_pinv(jac: np.ndarray) -> tuple[np.ndarray, np.ndarray, bool]:
    """Damped pseudo-inverse J⁺ = V diag(gain) Uᵀ (n x m) from J's thin SVD U, σ, Vᵀ, with gain =
    σ / (σ² + λ²) (1 / σ undamped), the null-space projector I - J⁺J (n x n), and whether damping
    was applied (λ > 0: σ_min < DAMPING_THRESHOLD). Finite for any finite ``jac``, singular or not."""
    u, s, vt = linalg.svd(jac)  # numpy.linalg.svd(jac, full_matrices=False)
    smin = float(s[-1]) if s.size else 0.0
    damped = smin < DAMPING_THRESHOLD
    if damped:  # λ² > 0, so σ / (σ² + λ²) is 0 where σ is
        gain = s / (s * s + DAMPING_MAX**2 * (1.0 - (smin / DAMPING_THRESHOLD) ** 2))
    else:  # every σ >= DAMPING_THRESHOLD > 0
        gain = 1.0 / s
    pinv = (vt.T * gain) @ u.T
    kept = vt.T * (gain * s)  # J⁺J = V diag(σ·gain) Vᵀ
    return pinv, np.eye(jac.shape[1]) - kept @ vt, damped


def damped_step(jac: np.ndarray, task: np.ndarray, gradient: np.ndarray) -> tuple[np.ndarray, bool]:
    """J⁺ task + (I - J⁺J) gradient, eq. (11)'s joint velocity (n,), with the J⁺ of :func:`damped_pinv`,
    and whether damping was applied.

    Computed without the SVD, as gradient + Jᵀ (J Jᵀ + λ² I)⁻¹ (task - J gradient): the damped
    pseudo-inverse V diag(σ / (σ² + λ²)) Uᵀ is Jᵀ (J Jᵀ + λ² I)⁻¹, and σ_min² is the smallest
    eigenvalue of J Jᵀ, so one symmetric eigenvalue problem and one solve of J's row size
    replace the SVD (the same step to rounding: tested against :func:`damped_pinv`).
    """
    normal = jac.dot(jac.T)  # ndarray.dot: the same product as @, without the ufunc's overhead
    smallest = max(float(linalg.eigvalsh(normal)[0]), 0.0)  # σ_min²
    damped = smallest < DAMPING_THRESHOLD**2
    if damped:  # λ² > 0: J Jᵀ + λ² I is positive definite however singular J is
        normal.flat[::len(normal) + 1] += DAMPING_MAX**2 * (1.0 - smallest / DAMPING_THRESHOLD**2)
    return gradient + jac.T.dot(linalg.solve(normal, task - jac.dot(gradient))), damped


def desired_poses(motion: SegmentMotion, substeps: int) -> tuple[np.ndarray, list[pin.SE3]]:
    """Times [s] and desired flange poses (world) every dt / ``substeps``; the sample rows are
    exactly the motion's samples."""
    n = len(motion.times)
    if substeps == 1:
        return motion.times, motion.poses()
    frac = np.arange(substeps * (n - 1) + 1) / substeps
    times = np.interp(frac, np.arange(n), motion.times)
    positions, rotations = motion.position_at(times), motion.rotation_at(times)
    positions[::substeps], rotations[::substeps] = motion.positions, motion.rotations
    return times, [pin.SE3(r, p) for r, p in zip(rotations, positions)]


def solve(problem: CartProblem) -> CartLaw:
    """The cart and arm rows of eq. (11), segment by segment (never refuses: the rows are judged)."""
    return segment_by_segment(problem, "redundant", lambda seg: redundant_segment(problem.robot, seg.motion,
                                                                                    problem.travel))


def _travel(travel, axes: int) -> tuple[tuple[float, float], ...]:
    """Per axis (lower, upper) [m] from ``travel``: one (lower, upper) pair on a rail, or one per axis."""
    travel = tuple(travel)
    if len(travel) == 2 and all(isinstance(v, (int, float, np.floating)) for v in travel):
        travel = (travel,)
    if len(travel) != axes:
        raise ValueError(f"travel for {len(travel)} cart axis/axes, the robot has {axes}")
    return tuple((float(lo), float(hi)) for lo, hi in travel)


def redundant_segment(robot: Robot, motion: SegmentMotion, travel) -> SegmentLaw:
    """Integrate eq. (11) along ``motion`` from the taught start ``motion.q_start`` (axes + 6,).

    Explicit Euler with step h = motion.dt / SUBSTEPS: with T_i the desired poses,
    the feedforward twist over a step is v_d = log6(T_i⁻¹ T_{i+1}) / h (exact for the
    sampled law), carried from the desired frame to the flange's LOCAL frame.

    Args:
        robot: The cart-mounted arm; its ``model7`` (the cart's axes, then the arm) is the chain used.
        motion: The sampled flange motion law (world frame).
        travel: Per cart axis its travel (lower, upper) [m] (``CartProblem.travel``; on a rail
            one (lower, upper) pair will do). Travel acts as a hard joint limit per axis: a step
            that would take an axis past it is recomputed with that axis held (the others and
            the arm track the task), so the scheme never plans an axis off its travel.

    Returns:
        The cart rows as a :class:`SegmentLaw` ((n + 1,) on a rail, (n + 1, 2) on two axes) with
        the arm rows (n + 1, 6) as its ``arm`` and, as ``arm_error``, the largest norm of the
        SE(3) log error [m, rad mixed] over the samples.
    """
    model = robot.model7
    data = model.createData()
    fid = model.getFrameId(robot.flange)
    local = pin.ReferenceFrame.LOCAL
    k = robot.axes
    limits = _travel(travel, k)
    lo = np.array([a for a, _ in limits])
    hi = np.array([b for _, b in limits])
    q_min, q_max = joint_ranges(limits)

    times, targets = desired_poses(motion, SUBSTEPS)
    n = len(motion.times)
    rows = np.empty((n, model.nq))
    q = np.array(motion.q_start, dtype=float)
    rows[0] = q
    steps, damped = 0, 0
    mid, span2 = 0.5 * (q_min + q_max), (q_max - q_min) ** 2  # of objective_gradient
    lo_k, hi_k = lo.tolist(), hi.tolist()

    def flange(q_now: np.ndarray) -> pin.SE3:
        pin.computeJointJacobians(model, data, q_now)
        return pin.updateFramePlacement(model, data, fid)

    # One placement (and Jacobian, kept in ``data``) per configuration: the pose reached by a step
    # gives both the recorded error and the next step's task.
    offset = flange(q).actInv(targets[0])  # desired pose seen from the flange
    err = pin.log6(offset).vector
    worst = math.sqrt(float(err @ err))
    for i, h in enumerate(np.diff(times).tolist()):
        jac = pin.getFrameJacobian(model, data, fid, local)
        twist = offset.act(pin.log6(targets[i].actInv(targets[i + 1]))).vector / h
        task = twist + K_TASK * err
        gradient = K_NULL * (-(q - mid) / span2)  # objective_gradient(q, q_min, q_max)
        dq, was_damped = damped_step(jac, task, gradient)
        nxt = q + h * dq
        held = None
        while True:
            cart_next = nxt[:k].tolist()
            if held is None and all(a <= c <= b for a, c, b in zip(lo_k, cart_next, hi_k)):
                break  # every axis in its travel (NaN is not)
            held = np.zeros(k, dtype=bool) if held is None else held
            leaving = ~held & ~((lo <= nxt[:k]) & (nxt[:k] <= hi))  # NaN counts as leaving
            if not leaving.any():
                break
            # The axis that overshoots most at its limit (one at a time: a stiff pull on one axis
            # spreads over the others through the projector), the other joints track the task.
            over = np.where(leaving, np.nan_to_num(np.maximum(lo - nxt[:k], nxt[:k] - hi), nan=np.inf), -np.inf)
            held[int(np.argmax(over))] = True
            free = np.concatenate((~held, np.ones(6, dtype=bool)))
            # redundancy left: eq. (11) on the joints that move; else the arm's J⁺ alone
            sub, sub_damped = damped_step(jac[:, free], task, gradient[free] if free.sum() > 6 else np.zeros(6))
            was_damped = was_damped or sub_damped
            nxt = q.copy()
            nxt[:k][held] = np.minimum(np.maximum(q[:k][held], lo[held]), hi[held])
            nxt[free] += h * sub
        step = linalg.max_abs(nxt - q)
        if math.isfinite(step):  # always, for finite input; never propagate a NaN
            q = nxt if step <= MAX_STEP else q + (nxt - q) * (MAX_STEP / step)  # bigger steps scaled down
        steps += 1
        damped += int(was_damped)
        offset = flange(q).actInv(targets[i + 1])
        err = pin.log6(offset).vector
        if (i + 1) % SUBSTEPS == 0:
            rows[(i + 1) // SUBSTEPS] = q
            worst = max(worst, math.sqrt(float(err.dot(err))))
    cart = rows[:, 0].copy() if k == 1 else rows[:, :k].copy()
    return SegmentLaw(motion, cart, arm=rows[:, k:].copy(), arm_error=worst,
                      note=f"eq. (11) with K_NULL = {K_NULL:g}, K_TASK = {K_TASK:g} 1/s, {SUBSTEPS} substep(s); "
                      f"{damped} damped step(s)")
