"""Inverse kinematics of the fixed arm on the cart-shifted pose (eq. 9).

``clik`` is the closed-loop resolved-rate scheme in its discrete form: at each
sample the joint velocity that tracks the motion (a first-order predictor) is
corrected by Newton steps on the SE(3) log error until the pose matches, with
damped least squares near singular configurations. It works for any arm.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace

import numpy as np
import pinocchio as pin

from . import linalg
from .robot import Robot
from .robot.model import BaseTargets, base_targets

__all__ = ["BaseTargets", "IKResult", "base_targets", "clik", "joint_rates", "solve"]

#: Pose error [m, rad] (norm of the SE(3) log) at which CLIK stops refining a sample.
CLIK_TOLERANCE = 1e-10
#: CLIK stops refining a sample whose error shrank by less than this factor in one Newton
#: step: Newton converges quadratically on a reachable pose, so it has stalled on one out of
#: reach (inside the shoulder's reach hole, or beyond the arm's reach).
CLIK_STALL = 0.99
#: Manipulability (|det J|) below which damping starts, and the largest damping factor.
DAMPING_THRESHOLD = 1e-4
DAMPING_MAX = 1e-2
#: Largest joint change [rad] of one Newton step.
MAX_NEWTON_STEP = 0.2


@dataclass(frozen=True)
class IKResult:
    """Arm joints along a segment.

    Attributes:
        joints: Arm joints [rad], shape (N, 6), row 0 the segment's taught start.
        max_pose_error: Largest residual pose error over the samples [m or rad].
        iterations: Newton iterations over all samples.
        damped_samples: Samples solved with damping (near a singularity).
        seconds: Wall time [s].
        method: ``clik``, ``analytic``, or ``analytic+clik`` (closed form, CLIK across poses it cannot reach).
    """

    joints: np.ndarray
    max_pose_error: float
    iterations: int
    damped_samples: int
    seconds: float
    method: str


def clik(robot: Robot, targets: np.ndarray | BaseTargets, q_start: np.ndarray, max_iterations: int = 30) -> IKResult:
    """Track base-frame flange targets (N, 4, 4) from the taught arm joints ``q_start`` [rad]."""
    started = time.perf_counter()
    targets = targets[:] if isinstance(targets, BaseTargets) else targets
    m, d, fid = robot.model, robot.data, robot.flange_id
    local = pin.ReferenceFrame.LOCAL
    n = len(targets)
    out = np.empty((n, 6))
    q = np.array(q_start, dtype=float)
    out[0] = q
    previous = q.copy()
    worst, total, damped = 0.0, 0, 0
    eye = np.eye(6)
    for k in range(1, n):
        target = pin.SE3(targets[k])
        guess = q + (q - previous)
        previous = q
        q = guess
        err_norm = np.inf
        for _ in range(max_iterations):
            pin.computeJointJacobians(m, d, q)
            err = pin.log6(pin.updateFramePlacement(m, d, fid).actInv(target)).vector
            last, err_norm = err_norm, math.sqrt(err.dot(err))  # np.linalg.norm(err), without its checks
            if err_norm < CLIK_TOLERANCE:
                break
            if err_norm > CLIK_STALL * last:  # stalled: the pose is out of reach
                break
            total += 1
            jac = pin.getFrameJacobian(m, d, fid, local)
            w = abs(linalg.det(jac))
            if w < DAMPING_THRESHOLD:
                lam2 = DAMPING_MAX**2 * (1.0 - (w / DAMPING_THRESHOLD) ** 2)
                damped += 1
                dq = jac.T @ linalg.solve(jac @ jac.T + lam2 * eye, err)
            else:
                dq = linalg.solve(jac, err)
            step = linalg.max_abs(dq)
            if step > MAX_NEWTON_STEP:
                dq *= MAX_NEWTON_STEP / step
            q = q + dq
        worst = max(worst, err_norm)
        out[k] = q
    return IKResult(out, worst, total, damped, time.perf_counter() - started, "clik")


#: Largest joint step [rad] between rows that the analytic tracker may take before the
#: segment is handed to CLIK instead (a branch swap or a jump near a singularity).
ANALYTIC_MAX_STEP = 0.5
#: Poses tracked at once by the closed-form solver (its temporaries stay in the cache); a doubt
#: within a chunk hands the rest of the segment to CLIK from the last row before it.
ANALYTIC_CHUNK = 8192
#: Poses ahead of an unreachable one searched for the first the closed form reaches again.
REACH_WINDOW = 50_000
#: Pose error [m or rad] above which an analytic row is not trusted.
ANALYTIC_POSE_TOLERANCE = 1e-9


def solve(robot: Robot, targets: np.ndarray | BaseTargets, q_start: np.ndarray, out: np.ndarray | None = None
          ) -> IKResult:
    """Arm joints along base-frame targets: closed form for UR arms wherever it reaches, else CLIK.

    The closed-form tracker (about 20x faster) is used when the arm fits the UR
    kinematics, on every row whose pose it reaches; its rows are checked against the
    targets. A stretch of poses it cannot reach (the flange inside the shoulder's reach
    hole or beyond the arm's reach) is crossed by :func:`clik` from the last closed-form
    row, and the closed form takes over again at the first reachable pose after it (the
    nearest of its solutions to CLIK's row there). Any other doubt (a large step, a pose
    error) sends the rest of the segment, from the last row before it, to :func:`clik`.
    Long segments are tracked in chunks of :data:`ANALYTIC_CHUNK` poses (each starting at
    the previous chunk's last row), which bounds the memory of its temporaries; ``targets`` may be a
    :class:`BaseTargets`, whose poses are then made a chunk at a time too. ``out`` (N, 6), when
    given, receives the joints (e.g. the arm's columns of the rows) and is the result's ``joints``.
    """
    analytic = robot.analytic
    if analytic is None:
        result = clik(robot, targets, q_start)
        if out is None:
            return result
        out[:] = result.joints
        return replace(result, joints=out)
    from .robot.ur import pose_errors

    started = time.perf_counter()
    n = len(targets)
    q = np.empty((n, 6)) if out is None else out
    q[0] = q_start
    worst, iterations, damped, crossed, crossings = 0.0, 0, 0, False, 0
    k = 0  # last row filled
    while k < n - 1:
        b = min(n, k + ANALYTIC_CHUNK + 1)
        poses = targets[k:b]
        part = analytic.joints_along(poses, q[k])  # its steps are checked below
        filled = np.isfinite(part).all(axis=1)
        good = len(part) if filled.all() else int(np.argmin(filled))  # rows part[:good] reached
        vouched = 0  # rows part[:vouched] kept: reached, and no step or pose error in doubt
        if good >= 1 and (crossed or np.allclose(part[0], q[k], atol=1e-9)):
            vouched = good
            if good > 1:
                dp, dr = pose_errors(analytic.forward(part[:good]), poses[:good])
                error = np.maximum(dp, dr)
                doubt = ~(error <= ANALYTIC_POSE_TOLERANCE)  # NaN is in doubt too
                doubt[1:] |= np.abs(np.diff(part[:good], axis=0)).max(axis=1) > ANALYTIC_MAX_STEP
                if doubt.any():
                    vouched = int(np.argmax(doubt))  # the rows before the first in doubt
                if vouched:
                    worst = max(worst, float(error[:vouched].max()))
                    q[k:k + vouched] = part[:vouched]
        if vouched == good >= 1:
            crossed = False
            k += good - 1
            if good == len(part):
                continue
            # the poses from k + 1 on are out of the closed form's reach: CLIK across them
            ahead = targets[k + 1:min(n, k + 1 + REACH_WINDOW)]
            reach = np.isfinite(analytic.solve(ahead)).all(axis=2).any(axis=1)
            last = k + (int(np.argmax(reach)) if reach.any() else len(ahead))  # last row out of reach
            last += 1 if last < n - 1 else 0  # ... and the first one back in reach
        else:  # a step or pose error the closed form cannot vouch for: CLIK from the row before it to the end
            k += max(vouched - 1, 0)
            last = n - 1
        stretch = clik(robot, targets[k:last + 1], q[k])
        q[k:last + 1] = stretch.joints
        worst = max(worst, stretch.max_pose_error)
        iterations += stretch.iterations
        damped += stretch.damped_samples
        k, crossed, crossings = last, True, crossings + 1
    method = "analytic+clik" if crossings else "analytic"
    return IKResult(q, worst, iterations, damped, time.perf_counter() - started, method)


def joint_rates(robot: Robot, arm: np.ndarray, rotations: np.ndarray, linear_world: np.ndarray,
                angular_body: np.ndarray, cart_rate: np.ndarray) -> np.ndarray:
    """Arm joint speeds [rad/s] (N, 6) that move the flange at the given velocity relative to the cart.

    Args:
        arm: Arm joints (N, 6) [rad] on the motion.
        rotations: The flange's orientations in the world (N, 3, 3) at those rows.
        linear_world: The flange's velocity in the world (N, 3) [m/s].
        angular_body: Its angular velocity in its own frame (N, 3) [rad/s].
        cart_rate: The cart's speed [m/s]: along x (N,), or in x and y (N, 2).

    Solves J q̇ = ν with J the flange's LOCAL Jacobian and ν the body twist relative to the
    arm's base (least squares at a singular configuration).
    """
    m, d, fid = robot.model, robot.data, robot.flange_id
    local = pin.ReferenceFrame.LOCAL
    relative = np.array(linear_world, dtype=float)
    cart_rate = np.asarray(cart_rate, dtype=float)
    if cart_rate.ndim == 2:
        relative[:, :cart_rate.shape[1]] -= cart_rate
    else:
        relative[:, 0] -= cart_rate
    jac = np.array([pin.computeFrameJacobian(m, d, q, fid, local) for q in arm])
    twist = np.empty((len(arm), 6))
    twist[:, :3] = np.einsum("nji,nj->ni", rotations, relative)
    twist[:, 3:] = angular_body
    out = np.empty((len(arm), 6))
    well = np.abs(np.linalg.det(jac)) > 1e-9
    if np.any(well):
        out[well] = np.linalg.solve(jac[well], twist[well][:, :, None])[:, :, 0]
    for k in np.flatnonzero(~well):  # at a singular configuration: least squares
        out[k] = np.linalg.lstsq(jac[k], twist[k], rcond=None)[0]
    return out
