"""UR arm on a cart: models, forward kinematics and a closed-form IK written from the DH table.

The arm is example-robot-data's URDF of the CB-series arm, loaded with pinocchio.
The inverse kinematics is the classic analytic solution of a UR arm (three
parallel axes 2, 3, 4; axes 1, 5, 6 each perpendicular to their neighbours),
written here from Universal Robots' published DH lengths (d1, a2, a3, d4, d5, d6)
and held against pinocchio's forward kinematics by the tests. It returns the
solution of one *branch*:

* shoulder ``s1``: theta1 = atan2(p5y, p5x) + s1 acos(d4 / r5) + pi/2, r5 the distance of
  the wrist centre from joint 1's axis (no solution when r5 <= d4: the inner reach hole);
* wrist ``s5``: the sign of sin q5 (q5 = 0 aligns axes 4 and 6);
* elbow ``s3``: the sign of sin q3 (q3 = 0: the arm stretched out; no solution beyond).

A continuous motion keeps its branch unless it passes one of those singular sets,
so the taught branch is the branch of the taught joints, and the admissible set is
where that branch's solution exists and stays away from them.

Frames: world x is the rail; the carriage is the world translated by (q0, 0, 0);
the arm's ``base_link`` is the carriage composed with the mount; the DH base is
``base_link`` turned by Rz(pi) (example-robot-data's convention); ``tool0`` is the
DH flange.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import numpy as np
import pinocchio as pin

TWO_PI = 2.0 * math.pi

#: Universal Robots' DH lengths of the CB-series arms: d1, a2, a3, d4, d5, d6 [m].
DH = {
    "ur3": (0.1519, -0.24365, -0.21325, 0.11235, 0.08535, 0.0819),
    "ur5": (0.089159, -0.425, -0.39225, 0.10915, 0.09465, 0.0823),
    "ur10": (0.1273, -0.612, -0.5723, 0.163941, 0.1157, 0.0922),
}
#: DH twist angles alpha_i [rad] of every UR arm.
ALPHA = (math.pi / 2, 0.0, 0.0, math.pi / 2, -math.pi / 2, 0.0)
#: example-robot-data's URDF of each arm (its "ur3" loader points at the UR5's file: not used).
URDF = {"ur3": "ur3_robot.urdf", "ur5": "ur5_robot.urdf", "ur10": "ur10_robot.urdf"}
#: base_link -> DH base.
BASE_TO_DH = np.diag([-1.0, -1.0, 1.0, 1.0])
#: All eight branches (s1, s5, s3).
BRANCHES = tuple((s1, s5, s3) for s1 in (1, -1) for s5 in (1, -1) for s3 in (1, -1))


def wrap(angle):
    """Angle(s) [rad] wrapped into (-pi, pi]."""
    return np.pi - np.mod(np.pi - np.asarray(angle, float), TWO_PI)


def _urdf_path(model: str) -> Path:
    from example_robot_data.robots_loader import getModelPath

    rel = f"ur_description/urdf/{URDF[model]}"
    return Path(getModelPath(rel)) / rel


def rpy_matrix(rpy) -> np.ndarray:
    """R = Rz(yaw) Ry(pitch) Rx(roll) for rpy = (roll, pitch, yaw) [rad]."""
    roll, pitch, yaw = map(float, rpy)
    cr, sr, cp, sp, cy, sy = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch), \
        math.cos(yaw), math.sin(yaw)
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1.0]])
    ry = np.array([[cp, 0, sp], [0, 1.0, 0], [-sp, 0, cp]])
    rx = np.array([[1.0, 0, 0], [0, cr, -sr], [0, sr, cr]])
    return rz @ ry @ rx


def dh_matrices(theta: np.ndarray, i: int, dh) -> np.ndarray:
    """Standard DH transforms A_i(theta) = Rz(theta) Tz(d) Tx(a) Rx(alpha), shape (..., 4, 4)."""
    d = (dh[0], 0.0, 0.0, dh[3], dh[4], dh[5])[i]
    a = (0.0, dh[1], dh[2], 0.0, 0.0, 0.0)[i]
    ca, sa = math.cos(ALPHA[i]), math.sin(ALPHA[i])
    ct, st = np.cos(theta), np.sin(theta)
    out = np.zeros(np.shape(theta) + (4, 4))
    out[..., 0, 0], out[..., 0, 1], out[..., 0, 2], out[..., 0, 3] = ct, -st * ca, st * sa, a * ct
    out[..., 1, 0], out[..., 1, 1], out[..., 1, 2], out[..., 1, 3] = st, ct * ca, -ct * sa, a * st
    out[..., 2, 1], out[..., 2, 2], out[..., 2, 3] = sa, ca, d
    out[..., 3, 3] = 1.0
    return out


def dh_forward(q: np.ndarray, dh) -> np.ndarray:
    """DH base -> flange for joints q (..., 6)."""
    q = np.asarray(q, float)
    out = np.broadcast_to(np.eye(4), q.shape[:-1] + (4, 4)).copy()
    for i in range(6):
        out = out @ dh_matrices(q[..., i], i, dh)
    return out


def _inverse(t: np.ndarray) -> np.ndarray:
    out = np.zeros_like(t)
    rt = np.swapaxes(t[..., :3, :3], -1, -2)
    out[..., :3, :3] = rt
    out[..., :3, 3] = -np.einsum("...ij,...j->...i", rt, t[..., :3, 3])
    out[..., 3, 3] = 1.0
    return out


@dataclass(frozen=True)
class BranchIK:
    """One branch's closed-form solution for N targets.

    Attributes:
        q: (N, 6) joint angles wrapped into (-pi, pi] (NaN where ``exists`` is False).
        exists: (N,) the branch has a solution: r5 > d4 and |cos q3| <= 1.
        r5: (N,) distance of the wrist centre from joint 1's axis [m].
        sin5: (N,) |sin q5|.
        sin3: (N,) |sin q3| (0 where no solution).
    """

    q: np.ndarray
    exists: np.ndarray
    r5: np.ndarray
    sin5: np.ndarray
    sin3: np.ndarray


def solve_branch(targets: np.ndarray, dh, branch) -> BranchIK:
    """Closed-form IK of the DH flange poses ``targets`` (N, 4, 4) in the DH base, one branch.

    With n, o, z the flange's axes and p its origin: the wrist centre p5 = p - d6 z fixes
    q1; z against the arm plane's normal fixes q5; n and o fix q6; the origin of frame 4,
    p4 = p5 + d5 (sin q6 n + cos q6 o), seen from joint 2 in the arm plane, fixes the planar
    2R problem of q2 and q3; the x axis of frame 4 fixes q2 + q3 + q4.
    """
    s1, s5, s3 = branch
    d1, a2, a3, d4, d5, d6 = dh
    t = np.asarray(targets, float).reshape(-1, 4, 4)
    n, o, z, p = t[:, :3, 0], t[:, :3, 1], t[:, :3, 2], t[:, :3, 3]
    p5 = p - d6 * z
    r5 = np.hypot(p5[:, 0], p5[:, 1])
    shoulder = r5 > d4
    phi = np.arccos(np.clip(d4 / np.maximum(r5, 1e-300), -1.0, 1.0))
    th1 = np.arctan2(p5[:, 1], p5[:, 0]) + s1 * phi + np.pi / 2
    c1, sn1 = np.cos(th1), np.sin(th1)
    c5 = np.clip((p[:, 0] * sn1 - p[:, 1] * c1 - d4) / d6, -1.0, 1.0)
    th5 = s5 * np.arccos(c5)
    sin5 = np.sqrt(np.maximum(0.0, 1.0 - c5 * c5))
    th6 = np.arctan2(-s5 * (o[:, 0] * sn1 - o[:, 1] * c1), s5 * (n[:, 0] * sn1 - n[:, 1] * c1))
    c6, sn6 = np.cos(th6), np.sin(th6)
    p4 = p5 + d5 * (sn6[:, None] * n + c6[:, None] * o)
    u = c1 * p4[:, 0] + sn1 * p4[:, 1]  # Rz(-q1) p4 - (0, 0, d1), then Rx(-pi/2): (u, w) in the arm plane
    w = p4[:, 2] - d1
    c3 = (u * u + w * w - a2 * a2 - a3 * a3) / (2 * a2 * a3)
    elbow = np.abs(c3) <= 1.0
    th3 = s3 * np.arccos(np.clip(c3, -1.0, 1.0))
    sin3 = np.where(elbow, np.abs(np.sin(th3)), 0.0)
    th2 = np.arctan2(w, u) - np.arctan2(a3 * np.sin(th3), a2 + a3 * np.cos(th3))
    sn5 = np.sin(th5)
    x4 = (c5 * c6)[:, None] * n - (c5 * sn6)[:, None] * o - sn5[:, None] * z  # frame 4's x axis
    th4 = np.arctan2(x4[:, 2], c1 * x4[:, 0] + sn1 * x4[:, 1]) - th2 - th3
    exists = shoulder & elbow
    q = wrap(np.stack([th1, th2, th3, th4, th5, th6], axis=1))
    q[~exists] = np.nan
    return BranchIK(q, exists, r5, sin5, sin3)


@cache
def _arm_model(model: str) -> pin.Model:
    return pin.buildModelFromUrdf(str(_urdf_path(model)))


@dataclass(frozen=True, eq=False)
class Arm:
    """A UR arm mounted on the cart.

    Attributes:
        name: ``ur3``, ``ur5`` or ``ur10``.
        mount: (4, 4) base_link in the carriage frame.
    """

    name: str
    mount: np.ndarray

    @property
    def dh(self):
        return DH[self.name]

    @property
    def model(self) -> pin.Model:
        return _arm_model(self.name)

    @property
    def lower(self) -> np.ndarray:
        return np.array(self.model.lowerPositionLimit)

    @property
    def upper(self) -> np.ndarray:
        return np.array(self.model.upperPositionLimit)

    @property
    def velocity(self) -> np.ndarray:
        """Joint speed limits [rad/s]: the data sheet's (not the URDF's)."""
        from published_ur import DATA_SHEET_SPEED

        return np.radians(np.array(DATA_SHEET_SPEED[self.name], float))

    @property
    def axis_xy(self) -> np.ndarray:
        """(x, y) [m] of joint 1's axis in the world with the cart at 0 (the axis is vertical)."""
        return self.mount[:2, 3].copy()

    def forward(self, q7) -> np.ndarray:
        """World pose (4, 4) of ``tool0`` for the 7 joints q7 = (q0, q1..q6), with pinocchio."""
        q7 = np.asarray(q7, float)
        model = self.model
        data = model.createData()
        pin.framesForwardKinematics(model, data, q7[1:])
        carriage = np.eye(4)
        carriage[0, 3] = q7[0]
        return carriage @ self.mount @ data.oMf[model.getFrameId("tool0")].homogeneous

    def forward_many(self, q7: np.ndarray) -> np.ndarray:
        """World poses (N, 4, 4) of ``tool0`` for rows of 7 joints, with pinocchio."""
        model = self.model
        data = model.createData()
        fid = model.getFrameId("tool0")
        out = np.empty((len(q7), 4, 4))
        for i, row in enumerate(np.asarray(q7, float)):
            pin.framesForwardKinematics(model, data, row[1:])
            out[i] = data.oMf[fid].homogeneous
        out = self.mount @ out
        out[:, 0, 3] += np.asarray(q7, float)[:, 0]
        return out

    def dh_targets(self, poses_world: np.ndarray, cart: np.ndarray) -> np.ndarray:
        """Flange poses (N, 4, 4) in the DH base for world poses and cart positions (N,) [m]."""
        w = np.asarray(poses_world, float).reshape(-1, 4, 4)
        c = BASE_TO_DH @ _inverse(self.mount)  # world at cart 0 -> DH base
        out = np.zeros_like(w)
        out[:, :3, :3] = np.einsum("ij,njk->nik", c[:3, :3], w[:, :3, :3], optimize=True)
        shifted = w[:, :3, 3].copy()
        shifted[:, 0] -= np.asarray(cart, float).reshape(-1)
        out[:, :3, 3] = shifted @ c[:3, :3].T + c[:3, 3]
        out[:, 3, 3] = 1.0
        return out

    def dh_grid(self, poses_world: np.ndarray, cart: np.ndarray) -> np.ndarray:
        """Flange poses (K * N, 4, 4) in the DH base for every pose (K) with every cart position (N)."""
        base = self.dh_targets(poses_world, np.zeros(len(poses_world)))
        out = np.repeat(base, len(cart), axis=0)
        shift = (BASE_TO_DH @ _inverse(self.mount))[:3, 0]
        out[:, :3, 3] -= np.tile(np.asarray(cart, float), len(poses_world))[:, None] * shift
        return out

    def solve(self, poses_world: np.ndarray, cart: np.ndarray, branch) -> BranchIK:
        """The branch's IK of world flange poses with the cart at ``cart``."""
        return solve_branch(self.dh_targets(poses_world, cart), self.dh, branch)

    def branch_of(self, q7) -> tuple[int, int, int]:
        """The branch (s1, s5, s3) whose solution is the configuration q7."""
        q7 = np.asarray(q7, float)
        pose = self.forward(q7)[None]
        best, err = None, np.inf
        for b in BRANCHES:
            sol = self.solve(pose, q7[:1], b)
            if sol.exists[0]:
                e = float(np.max(np.abs(wrap(sol.q[0] - q7[1:]))))
                if e < err:
                    best, err = b, e
        if best is None or err > 1e-6:
            raise ValueError(f"no branch reproduces the joints {q7.tolist()} (closest {err:.2e} rad)")
        return best


def make_arm(model: str, mount_xyz=(0.0, 0.0, 0.0), mount_rpy=(0.0, 0.0, 0.0)) -> Arm:
    """The arm ``model`` with base_link at ``mount_xyz`` [m], ``mount_rpy`` [rad] in the carriage."""
    if model not in DH:
        raise ValueError(f"the reference knows the arms {sorted(DH)}, not '{model}'")
    mount = np.eye(4)
    mount[:3, :3] = rpy_matrix(mount_rpy)
    mount[:3, 3] = np.asarray(mount_xyz, float)
    if abs(abs(mount[2, 2]) - 1.0) > 1e-9:
        raise ValueError("joint 1's axis must be vertical")
    return Arm(model, mount)


def unwrap_next(previous: np.ndarray, wrapped: np.ndarray) -> np.ndarray:
    """The representative of ``wrapped`` (mod 2 pi) nearest ``previous``, joint by joint."""
    return previous + wrap(wrapped - previous)
