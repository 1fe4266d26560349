"""Closed-form inverse kinematics of the Universal Robots arms (CB-series and e-series).

The arm follows the standard UR Denavit-Hartenberg convention: ``A_i = Rz(q_i) Tz(d_i)
Tx(a_i) Rx(alpha_i)`` with ``alpha = (pi/2, 0, 0, pi/2, -pi/2, 0)``, ``a = (0, a2, a3, 0,
0, 0)`` and ``d = (d1, 0, 0, d4, d5, d6)``. A pinocchio model of the arm relates to that
chain through two fixed transforms::

    T_model(q) = base @ T_dh(q) @ tool

For the example-robot-data URDFs (``ur_description``), measured with :func:`fit`:
``base = Rz(pi)`` (the model's universe frame is ``base_link``, the DH base is the
URDF's ``base`` frame) and ``tool = I`` (the ``tool0`` frame is the DH flange). The
joint angles are the same in both conventions (no zero offsets, no sign flips). The
URDFs write pi/2 as 1.57079632679, so pinocchio's FK differs from the exact DH chain by
~1e-11 m / rad; :func:`fit` absorbs what it can into ``base``. The e-series models
(:mod:`.dh`) are built from the DH table with the same ``base`` and ``tool``.

Solutions are indexed ``4 * shoulder + 2 * wrist + elbow``:

* shoulder 0/1: ``q1 = phi + asin(d4 / r)`` / ``q1 = phi + pi - asin(d4 / r)``, with
  ``(r, phi)`` the polar coordinates of the wrist centre (frame-5 origin);
* wrist 0/1: ``q5 = +acos(.)`` / ``q5 = -acos(.)`` (``sin q5 >= 0`` / ``<= 0``);
* elbow 0/1: ``q3 = +acos(.)`` / ``q3 = -acos(.)``.

All angles are in radians, all lengths in metres, poses are 4x4 homogeneous matrices.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

TWO_PI = 2.0 * np.pi

#: DH lengths (d1, a2, a3, d4, d5, d6) [m] of the UR arms; alpha = (pi/2, 0, 0, pi/2,
#: -pi/2, 0) and a1 = d2 = d3 = a4 = a5 = a6 = 0 for all of them.
#:
#: CB-series (``ur3``, ``ur5``, ``ur10``): as in example-robot-data's ``ur_description``
#: URDFs (checked by :func:`fit` against pinocchio's FK).
#:
#: e-series: as Universal Robots publish them in "DH Parameters for calculations of
#: kinematics and dynamics" (universal-robots.com/articles/ur/application-installation/
#: dh-parameters-for-calculations-of-kinematics-and-dynamics; UR3e, UR5e, UR10e, UR20 read
#: there), the same figures as UR's ROS 2 description (Universal_Robots_ROS2_Description,
#: config/<model>/default_kinematics.yaml, UR30 read there) and ros-industrial's
#: ur_kinematics (ur_kin.cpp, UR16e, UR10e, UR20, UR30 read there):
#:
#: ======  ========  ========  ========  ========  ========  ========
#: model   d1        a2        a3        d4        d5        d6
#: ======  ========  ========  ========  ========  ========  ========
#: UR3e    0.15185   -0.24355  -0.2132   0.13105   0.08535   0.0921
#: UR5e    0.1625    -0.425    -0.3922   0.1333    0.0997    0.0996
#: UR10e   0.1807    -0.6127   -0.57155  0.17415   0.11985   0.11655
#: UR16e   0.1807    -0.4784   -0.36     0.17415   0.11985   0.11655
#: UR20    0.2363    -0.862    -0.7287   0.201     0.1593    0.1543
#: UR30    0.2363    -0.637    -0.5037   0.201     0.1593    0.1543
#: ======  ========  ========  ========  ========  ========  ========
UR_DH: dict[str, tuple[float, float, float, float, float, float]] = {
    "ur3": (0.1519, -0.24365, -0.21325, 0.11235, 0.08535, 0.0819),
    "ur5": (0.089159, -0.425, -0.39225, 0.10915, 0.09465, 0.0823),
    "ur10": (0.1273, -0.612, -0.5723, 0.163941, 0.1157, 0.0922),
    "ur3e": (0.15185, -0.24355, -0.2132, 0.13105, 0.08535, 0.0921),
    "ur5e": (0.1625, -0.425, -0.3922, 0.1333, 0.0997, 0.0996),
    "ur10e": (0.1807, -0.6127, -0.57155, 0.17415, 0.11985, 0.11655),
    "ur16e": (0.1807, -0.4784, -0.36, 0.17415, 0.11985, 0.11655),
    "ur20": (0.2363, -0.862, -0.7287, 0.201, 0.1593, 0.1543),
    "ur30": (0.2363, -0.637, -0.5037, 0.201, 0.1593, 0.1543),
}

#: Relative slack on the reach tests (``d4 / r <= 1``, ``|cos q3| <= 1``) before a branch
#: is declared unreachable; within it the cosine/sine is clipped to +-1 [-].
REACH_TOLERANCE = 1e-10

#: ``|sin q5|`` below which :meth:`URKinematics.solve` treats the wrist as singular:
#: joint 6's axis is then parallel to joints 2-4, the pose fixes only a one-parameter
#: family of solutions, and q6 is set to the caller's reference value (q2..q4 solved for
#: it, so the solution stays exact) [-].
WRIST_SINGULAR_SIN = 1e-10

#: :func:`fit` acceptance: largest position [m] / rotation [rad] mismatch.
FIT_TOLERANCE = 1e-9

#: Number of generic configurations :func:`fit` compares on.
FIT_SAMPLES = 12

#: :meth:`URKinematics.track` accepts ``q_start`` as row 0 when its FK is within this of
#: ``T[0]`` (position [m] and rotation [rad]).
START_POSE_TOLERANCE = 1e-6

#: Branch-swap test of :meth:`URKinematics.track`: a step of the followed branch is a swap
#: when it exceeds ``TRACK_JUMP_MIN`` [rad] and ``TRACK_JUMP_RATIO`` times the smallest
#: step any of the 8 solutions would have made from the same previous row.
TRACK_JUMP_MIN = 0.05
TRACK_JUMP_RATIO = 3.0

#: In :meth:`URKinematics.track`, poses with ``|sin q5|`` below this are near the wrist
#: singularity, where q6 is barely determined by the pose (rounding noise in ``T`` moves
#: it a lot): there q6 is kept from the previous row when the resulting pose error stays
#: within :data:`TRACK_POSE_TOLERANCE` [-].
TRACK_NEAR_SINGULAR_SIN = 1e-6

#: Largest position [m] / rotation [rad] error :meth:`URKinematics.track` accepts for a
#: row made near-singular-continuous (see :data:`TRACK_NEAR_SINGULAR_SIN`).
TRACK_POSE_TOLERANCE = 1e-10

#: After a swap, this many samples are chosen one by one (nearest solution) before the
#: vectorised branch-following resumes [samples].
TRACK_GREEDY_WINDOW = 8

_ALPHA = (np.pi / 2, 0.0, 0.0, np.pi / 2, -np.pi / 2, 0.0)
#: Rows per block of :meth:`URKinematics.forward` on long inputs.
FORWARD_CHUNK = 16384


def wrap_angle(x):
    """Angles [rad] wrapped to (-pi, pi] (element-wise; NaN stays NaN)."""
    return _wrap(np.asarray(x, dtype=float))


def _wrap(x: np.ndarray) -> np.ndarray:
    """:func:`wrap_angle` for float arrays (no conversion)."""
    return x + TWO_PI * np.floor((np.pi - x) / TWO_PI)


def _is_identity(m: np.ndarray) -> bool:
    return bool(np.array_equal(m, np.eye(4)))


def rot_z(angle: float) -> np.ndarray:
    """Homogeneous 4x4 rotation about z by ``angle`` [rad]."""
    c, s = np.cos(angle), np.sin(angle)
    out = np.eye(4)
    out[:2, :2] = [[c, -s], [s, c]]
    return out


def pose_errors(Ta: np.ndarray, Tb: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Position [m] and rotation [rad] differences of pose stacks (..., 4, 4).

    The rotation difference is the angle of ``Ra^T Rb`` (exact, via atan2 of the
    quaternion-like half-angle terms, accurate for tiny angles).
    """
    Ta = np.asarray(Ta, dtype=float)
    Tb = np.asarray(Tb, dtype=float)
    dp = np.linalg.norm(Ta[..., :3, 3] - Tb[..., :3, 3], axis=-1)
    R = np.matmul(np.swapaxes(Ta[..., :3, :3], -1, -2), Tb[..., :3, :3])
    tr = R[..., 0, 0] + R[..., 1, 1] + R[..., 2, 2]
    w = np.stack([R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0],
                  R[..., 1, 0] - R[..., 0, 1]], axis=-1)
    dr = np.arctan2(np.linalg.norm(w, axis=-1), tr - 1.0)
    return dp, dr


def _inv_rigid(T: np.ndarray) -> np.ndarray:
    """Inverse of one rigid 4x4 transform."""
    out = np.eye(4)
    out[:3, :3] = T[:3, :3].T
    out[:3, 3] = -T[:3, :3].T @ T[:3, 3]
    return out


def _as_matrix4(value, what: str) -> np.ndarray:
    m = np.array(value, dtype=float)
    if m.shape != (4, 4):
        raise ValueError(f"{what} must be a 4x4 matrix, got shape {m.shape}")
    m.setflags(write=False)
    return m


@dataclass(frozen=True, eq=False)
class URKinematics:
    """DH model of a UR arm plus the fixed corrections to a pinocchio model.

    ``T_model(q) = base @ T_dh(q) @ tool``.

    Attributes:
        name: Parameter set name, a key of :data:`UR_DH` (``ur3`` ... ``ur30``).
        d1: Base to shoulder height [m].
        a2: Upper-arm length [m] (negative in the UR convention).
        a3: Forearm length [m] (negative in the UR convention).
        d4: Shoulder offset: distance of the wrist centre from the plane of joints 2-3 [m].
        d5: Wrist-1 to wrist-2 offset [m].
        d6: Wrist-2 to flange offset [m].
        base: DH base frame expressed in the model's base (universe) frame, 4x4.
        tool: Model flange frame expressed in the DH flange frame, 4x4.
    """

    name: str
    d1: float
    a2: float
    a3: float
    d4: float
    d5: float
    d6: float
    base: np.ndarray = field(default_factory=lambda: rot_z(np.pi))
    tool: np.ndarray = field(default_factory=lambda: np.eye(4))
    _base_inv: np.ndarray = field(init=False, repr=False)
    _tool_inv: np.ndarray = field(init=False, repr=False)

    def __post_init__(self):
        for key in ("d1", "a2", "a3", "d4", "d5", "d6"):
            object.__setattr__(self, key, float(getattr(self, key)))
        base = _as_matrix4(self.base, "base")
        tool = _as_matrix4(self.tool, "tool")
        object.__setattr__(self, "base", base)
        object.__setattr__(self, "tool", tool)
        bi, ti = _inv_rigid(base), _inv_rigid(tool)
        bi.setflags(write=False)
        ti.setflags(write=False)
        object.__setattr__(self, "_base_inv", bi)
        object.__setattr__(self, "_tool_inv", ti)

    @classmethod
    def named(cls, name: str, base=None, tool=None) -> URKinematics:
        """Parameter set ``name`` from :data:`UR_DH`; default corrections as for the ERD URDFs."""
        if name not in UR_DH:
            raise KeyError(f"unknown UR parameter set '{name}' (known: {', '.join(UR_DH)})")
        kwargs = {}
        if base is not None:
            kwargs["base"] = base
        if tool is not None:
            kwargs["tool"] = tool
        return cls(name, *UR_DH[name], **kwargs)

    @property
    def dh(self) -> tuple[float, float, float, float, float, float]:
        """(d1, a2, a3, d4, d5, d6) [m]."""
        return (self.d1, self.a2, self.a3, self.d4, self.d5, self.d6)

    # -- forward -------------------------------------------------------------------------

    def forward_dh(self, q) -> np.ndarray:
        """Flange pose in the DH base frame, (N, 4, 4), for joints ``q`` (N, 6) [rad].

        The product ``A_1 ... A_6`` written out per axis: joints 2-4 are parallel, so frame 4
        is frame 1 turned by q2 + q3 + q4 about z1, after the links a2, a3 in the plane of
        frame 1 and the offset d4 along z1; frames 5 and 6 follow by their joints' turns.
        """
        q = _check_joints(q)
        n = len(q)
        out = np.zeros((n, 4, 4))
        out[:, 3, 3] = 1.0
        for a in range(0, n, FORWARD_CHUNK):
            self._forward_dh_into(q[a:a + FORWARD_CHUNK], out[a:a + FORWARD_CHUNK])
        return out

    def _forward_dh_into(self, q: np.ndarray, out: np.ndarray) -> None:
        """:meth:`forward_dh` of ``q`` (n, 6) written into the first three rows of ``out`` (n, 4, 4)."""
        d1, a2, a3, d4, d5, d6 = self.dh
        c1, s1 = np.cos(q[:, 0]), np.sin(q[:, 0])
        q23 = q[:, 1] + q[:, 2]
        q234 = q23 + q[:, 3]
        c234, s234 = np.cos(q234), np.sin(q234)
        c5, s5 = np.cos(q[:, 4]), np.sin(q[:, 4])
        c6, s6 = np.cos(q[:, 5]), np.sin(q[:, 5])
        u = a2 * np.cos(q[:, 1]) + a3 * np.cos(q23)  # frame 4's origin along x1 = (c1, s1, 0)
        v = a2 * np.sin(q[:, 1]) + a3 * np.sin(q23)  # ... along y1 = (0, 0, 1)
        # x4 = c234 x1 + s234 y1, y4 = z1 = (s1, -c1, 0), z4 = s234 x1 - c234 y1
        x4 = (c234 * c1, c234 * s1, s234)
        z4 = (s234 * c1, s234 * s1, -c234)
        y4 = (s1, -c1, 0.0)
        for i in range(3):
            x5 = c5 * x4[i] + s5 * y4[i]  # x5 = c5 x4 + s5 y4, y5 = -z4, z5 = -s5 x4 + c5 y4
            z5 = c5 * y4[i] - s5 * x4[i]
            out[:, i, 0] = c6 * x5 - s6 * z4[i]
            out[:, i, 1] = -s6 * x5 - c6 * z4[i]
            out[:, i, 2] = z5
            out[:, i, 3] = d5 * z4[i] + d6 * z5
        out[:, 0, 3] += u * c1 + d4 * s1
        out[:, 1, 3] += u * s1 - d4 * c1
        out[:, 2, 3] += d1 + v

    def forward(self, q) -> np.ndarray:
        """Flange pose in the model's base frame, (N, 4, 4), for joints ``q`` (N, 6) [rad].

        Matches pinocchio's FK of the fitted frame (``base @ T_dh(q) @ tool``). Long inputs
        are computed in chunks of :data:`FORWARD_CHUNK` rows (cache-sized temporaries).
        """
        q = _check_joints(q)
        n = len(q)
        out = np.zeros((n, 4, 4))
        out[:, 3, 3] = 1.0
        tool = None if _is_identity(self.tool) else self.tool
        rot, shift = self.base[:3, :3], self.base[:3, 3]
        for a in range(0, n, FORWARD_CHUNK):
            part = out[a:a + FORWARD_CHUNK]
            self._forward_dh_into(q[a:a + FORWARD_CHUNK], part)
            part[:, :3] = np.matmul(rot, part[:, :3])
            part[:, :3, 3] += shift
            if tool is not None:
                part[:] = part @ tool
        return out

    # -- inverse -------------------------------------------------------------------------

    def solve(self, T, q6_ref=None) -> np.ndarray:
        """All 8 analytic IK solutions of flange poses ``T`` (N, 4, 4) in the model base frame.

        Args:
            T: Target poses (N, 4, 4); translations in metres.
            q6_ref: q6 [rad] used where the wrist is singular (``|sin q5| <``
                :data:`WRIST_SINGULAR_SIN`; joint 6 parallel to joints 2-4, q6 not fixed by
                the pose): scalar or (N,); default 0. q2..q4 are solved for that q6, so
                the solution is exact (not NaN).

        Returns:
            (N, 8, 6) joint angles [rad] wrapped to (-pi, pi], branch index
            ``4 * shoulder + 2 * wrist + elbow`` (see module docstring). Rows of a branch
            that cannot reach the pose are NaN. Never raises for reachable-or-not poses.

        Raises:
            ValueError: ``T`` is not of shape (N, 4, 4).
        """
        return self._solve(_check_poses(T), q6_ref)[0]

    def _solve(self, T: np.ndarray, q6_ref=None, singular_sin: float = WRIST_SINGULAR_SIN,
               branch: int | None = None) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`solve` on checked poses, q6 = ``q6_ref`` where ``|sin q5| < singular_sin``.

        Returns the (N, 8, 6) solutions and the (N, 8) ``|sin q5|`` of each branch; with
        ``branch`` (an index ``4 * shoulder + 2 * wrist + elbow``), only that branch's, (N, 6)
        and (N,), computed by the same formulas (the same numbers as column ``branch`` of the
        eight, at about a fifth of the cost).
        Arrays are indexed [pose, shoulder, wrist, elbow]; for a given shoulder the wrist
        flip is ``(q5, q6) -> (-q5, q6 + pi)`` (negates s5, c6 and s6, keeps c5), q2..q4
        then follow per branch.
        """
        n = len(T)
        shoulders: tuple[int, ...]
        wrists: tuple[int, ...]
        elbows: tuple[int, ...]
        if branch is None:
            shoulders, wrists, elbows = (0, 1), (0, 1), (0, 1)
        else:
            shoulders, wrists, elbows = (branch // 4,), ((branch // 2) % 2,), (branch % 2,)
        q6_ref = np.broadcast_to(np.asarray(0.0 if q6_ref is None else q6_ref, dtype=float), (n,))
        d1, a2, a3, d4, d5, d6 = self.dh
        with np.errstate(invalid="ignore", over="ignore"):
            # flange in the DH base: rotate/translate the 3x4 block (tool correction if any)
            M = T if _is_identity(self._tool_inv) else T @ self._tool_inv
            M = np.matmul(self._base_inv[:3, :3], M[:, :3, :])
            M[:, :, 3] += self._base_inv[:3, 3]
        x6x, x6y, x6z = M[:, 0, 0], M[:, 1, 0], M[:, 2, 0]
        y6x, y6y, y6z = M[:, 0, 1], M[:, 1, 1], M[:, 2, 1]
        z6x, z6y, z6z = M[:, 0, 2], M[:, 1, 2], M[:, 2, 2]
        px, py, pz = M[:, 0, 3], M[:, 1, 3], M[:, 2, 3]
        with np.errstate(invalid="ignore", divide="ignore"):
            # shoulder: the wrist centre p5 satisfies p5 . z1 = d4, z1 = (s1, -c1, 0)
            p5x = px - d6 * z6x
            p5y = py - d6 * z6y
            r = np.hypot(p5x, p5y)
            phi = np.arctan2(p5y, p5x)
            ratio = d4 / r
            ok1 = ratio <= 1.0 + REACH_TOLERANCE
            ratio = np.where(ok1, np.minimum(ratio, 1.0), np.nan)
            alpha = np.arcsin(ratio)
            cphi, sphi = p5x / r, p5y / r
            ca = np.sqrt(np.maximum((r - d4) * (r + d4), 0.0)) / r  # cos(alpha)
            # q1 = phi + alpha | phi + pi - alpha
            q1 = np.stack([phi + alpha if s == 0 else phi + np.pi - alpha for s in shoulders], axis=1)  # (N, S)
            c1 = np.stack([cphi * ca - sphi * ratio if s == 0 else -(cphi * ca) - sphi * ratio
                           for s in shoulders], axis=1)
            s1 = np.stack([sphi * ca + cphi * ratio if s == 0 else -(sphi * ca) + cphi * ratio
                           for s in shoulders], axis=1)

            def along_x1(vx, vy):  # component along x1 = (c1, s1, 0), (N, S)
                return vx[:, None] * c1 + vy[:, None] * s1

            def along_z1(vx, vy):  # component along z1 = (s1, -c1, 0), (N, S)
                return vx[:, None] * s1 - vy[:, None] * c1

            # wrist 2: cos q5 = z6 . z1; |sin q5| = norm of z6 across z1 (not
            # sqrt(1 - c5^2), which loses half the digits next to the wrist singularity)
            zx = along_x1(z6x, z6y)
            c5 = np.clip(along_z1(z6x, z6y), -1.0, 1.0)
            s5a = np.hypot(zx, z6z[:, None])
            q5a = np.arctan2(s5a, c5)
            # wrist 3 (wrist branch 0, s5 > 0): x6 . z1 = c6 s5, y6 . z1 = -s6 s5
            xz = along_z1(x6x, x6y)
            yz = along_z1(y6x, y6y)
            q6a = np.arctan2(-yz, xz)
            h6 = np.hypot(xz, yz)
            c6a, s6a = xz / h6, -yz / h6
            singular = s5a < singular_sin  # (N, S)
            q6 = np.stack([q6a if w == 0 else q6a + np.pi for w in wrists], axis=2)  # (N, S, W)
            c6 = np.stack([c6a if w == 0 else -c6a for w in wrists], axis=2)
            s6 = np.stack([s6a if w == 0 else -s6a for w in wrists], axis=2)
            xx, yx = along_x1(x6x, x6y), along_x1(y6x, y6y)
            xy, yy, zy = x6z[:, None], y6z[:, None], z6z[:, None]
            wx = along_x1(px, py) - d6 * zx  # wrist centre in the arm plane (frame 1)
            wy = (pz - d1)[:, None] - d6 * zy
            if singular.any():
                q6s = self._singular_q6(wx, wy, xx, xy, yx, yy, q6_ref)
                cs, ss = np.cos(q6s), np.sin(q6s)
                sing3 = singular[:, :, None]
                q6 = np.where(sing3, q6s[:, :, None], q6)
                c6 = np.where(sing3, cs[:, :, None], c6)
                s6 = np.where(sing3, ss[:, :, None], s6)
            s5 = np.stack([s5a if w == 0 else -s5a for w in wrists], axis=2)
            C5 = c5[:, :, None]
            E = (slice(None), slice(None), None)  # (N, S) -> (N, S, 1)

            # frame-4 origin o4 = p - d6 z6 + d5 (s6 x6 + c6 y6) and x4 = c5 (c6 x6 - s6 y6)
            # - s5 z6, both in the plane of frame 1 (x1, y1 = (0, 0, 1))
            ox = wx[E] + d5 * (s6 * xx[E] + c6 * yx[E])
            oy = wy[E] + d5 * (s6 * xy[E] + c6 * yy[E])
            q234 = np.arctan2(C5 * (c6 * xy[E] - s6 * yy[E]) - s5 * zy[E],
                              C5 * (c6 * xx[E] - s6 * yx[E]) - s5 * zx[E])
            c3 = (ox * ox + oy * oy - a2 * a2 - a3 * a3) / (2.0 * a2 * a3)
            ok3 = np.abs(c3) <= 1.0 + REACH_TOLERANCE
            c3 = np.where(ok3, np.clip(c3, -1.0, 1.0), np.nan)
            s3a = np.sqrt(1.0 - c3 * c3)
            q3a = np.arctan2(s3a, c3)
            g = np.arctan2(oy, ox)
            h = np.arctan2(a3 * s3a, a2 + a3 * c3)

            out = np.empty((n, len(shoulders), len(wrists), len(elbows), 6))
            out[..., 0] = _wrap(q1)[:, :, None, None]
            for i, e in enumerate(elbows):
                if e == 0:
                    out[:, :, :, i, 1] = _wrap(g - h)
                    out[:, :, :, i, 2] = q3a
                    out[:, :, :, i, 3] = _wrap(q234 - g + h - q3a)
                else:
                    out[:, :, :, i, 1] = _wrap(g + h)
                    out[:, :, :, i, 2] = _wrap(-q3a)  # q3a = pi -> +pi, not -pi
                    out[:, :, :, i, 3] = _wrap(q234 - g - h + q3a)
            for i, w in enumerate(wrists):
                out[:, :, i, :, 4] = (q5a if w == 0 else _wrap(-q5a))[:, :, None]
            out[..., 5] = _wrap(q6)[..., None]
            out[~ok3] = np.nan  # also NaN where the shoulder is unreachable (c3 NaN)
        if branch is not None:
            return out.reshape(n, 6), s5a[:, 0]
        abs_s5 = np.repeat(s5a, 4, axis=1)
        return out.reshape(n, 8, 6), abs_s5

    def _singular_q6(self, wx, wy, xx, xy, yx, yy, q6_ref) -> np.ndarray:
        """q6 [rad] for a singular wrist (z6 parallel to z1), per pose and shoulder (N, 2).

        Inputs are the arm-plane (frame 1) coordinates of the wrist centre ``(wx, wy)`` and
        of the flange axes x6 ``(xx, xy)`` and y6 ``(yx, yy)``. Joints 2, 3, 4 and 6 are then
        parallel and q6 moves the frame-4 origin on a circle of radius d5:
        ``rho^2 = |w|^2 + d5^2 + 2 d5 R cos(q6 - beta)`` is the squared distance the
        elbow must span. ``q6_ref`` is kept when the elbow reaches it, else the nearest q6
        with ``|cos q3| <= 1 - 1e-9`` is taken, so a singular branch the arm can reach is
        never NaN, whatever ``q6_ref``.
        """
        a2, a3, d5 = self.a2, self.a3, self.d5
        a = wx * xx + wy * xy
        b = wx * yx + wy * yy
        big_r = np.hypot(a, b)
        beta = np.arctan2(a, b)
        margin = 1e-9
        base_sq = wx * wx + wy * wy + d5 * d5
        rho_lo = a2 * a2 + a3 * a3 - 2.0 * a2 * a3 * (1.0 - margin)
        rho_hi = a2 * a2 + a3 * a3 + 2.0 * a2 * a3 * (1.0 - margin)
        den = np.where(big_r > 1e-12, 2.0 * d5 * big_r, np.inf)
        lo = (rho_lo - base_sq) / den
        hi = (rho_hi - base_sq) / den
        ref = np.broadcast_to(q6_ref[:, None], wx.shape)
        theta_ref = _wrap(ref - beta)
        c_ref = np.cos(theta_ref)
        c_new = np.clip(c_ref, lo, hi)
        move = (c_new != c_ref) & (np.abs(c_new) <= 1.0)
        theta = np.where(theta_ref >= 0.0, 1.0, -1.0) * np.arccos(np.clip(c_new, -1.0, 1.0))
        return np.where(move, beta + theta, ref)

    # -- trajectories --------------------------------------------------------------------

    def track(self, T, q_start) -> tuple[np.ndarray, float]:
        """Continuous joint trajectory through poses ``T`` (N, 4, 4), starting at ``q_start``.

        ``T[0]`` should be the pose of ``q_start`` (6,) [rad]; then row 0 *is* ``q_start``
        (any multiples of 2*pi kept, e.g. joint 1 at 4.0 rad). If ``forward(q_start)`` is
        farther than :data:`START_POSE_TOLERANCE` from ``T[0]``, row 0 is instead the IK
        solution of ``T[0]`` nearest to ``q_start``, unwrapped next to it.

        Every later row is an IK solution of its pose, unwrapped relative to the previous
        row (no 2*pi jumps). The branch of row 0 is evaluated for all poses at once and
        followed up to the first sample where it is unreachable, is near the wrist
        singularity (``|sin q5| <`` :data:`TRACK_NEAR_SINGULAR_SIN`) or jumps (its step
        exceeds :data:`TRACK_JUMP_MIN` rad and :data:`TRACK_JUMP_RATIO` times the smallest
        step any of the 8 solutions would make: a branch swap across the wrist or elbow
        singularity). From there samples are chosen one by one as the solution nearest to
        the previous row (Euclidean norm of the wrapped joint differences); near the wrist
        singularity q6 is kept from the previous row whenever the pose stays within
        :data:`TRACK_POSE_TOLERANCE`. After :data:`TRACK_GREEDY_WINDOW` such samples the
        vectorised branch-following resumes on the branch last chosen (the stretch doubles
        each time that resumption fails at once, e.g. along a singular stretch).

        Returns:
            ``(q, max_step)``: joints (N, 6) [rad], NaN rows from the first pose no branch
            reaches on; ``max_step`` the largest absolute single-joint change between
            consecutive finite rows [rad] (0.0 for a single finite row, NaN if row 0 is NaN).

        Raises:
            ValueError: ``T`` not of shape (N, 4, 4) with N >= 1, or ``q_start`` not six
                finite numbers.
        """
        q = self.joints_along(T, q_start)
        return q, (float("nan") if not np.isfinite(q[0]).all() else _max_step(q))

    def joints_along(self, T, q_start) -> np.ndarray:
        """The joints (N, 6) [rad] of :meth:`track`, without their largest step (the same checks and errors)."""
        T = _check_poses(T)
        n = len(T)
        if n == 0:
            raise ValueError("track needs at least one pose")
        q_start = np.array(q_start, dtype=float)
        if q_start.shape != (6,) or not np.all(np.isfinite(q_start)):
            raise ValueError(f"q_start must be 6 finite joint angles, got {q_start!r}")
        out = np.full((n, 6), np.nan)
        sols0, s5_0 = self._solve(T[:1])
        near0 = s5_0 < TRACK_NEAR_SINGULAR_SIN
        dp, dr = pose_errors(self.forward(q_start[None]), T[:1])
        if dp[0] <= START_POSE_TOLERANCE and dr[0] <= START_POSE_TOLERANCE:
            out[0] = q_start
        else:
            cand = self._step_candidates(T[:1], q_start[5], sols0, near0)[0]
            pick = _nearest(cand, q_start)
            if pick < 0:
                return out
            out[0] = _unwrap_to(cand[pick], q_start)
        cand0 = self._step_candidates(T[:1], out[0, 5], sols0, near0)[0]
        branch = max(_nearest(cand0, out[0]), 0)

        # The followed branch alone, solved once per branch from the row it is first followed
        # at (the 8 solutions only where a step is large and along the one-by-one stretches).
        followed: dict[int, tuple[int, np.ndarray, np.ndarray]] = {}

        def along(b: int, start: int) -> tuple[np.ndarray, np.ndarray]:
            """Branch ``b``'s solutions and near-singular flags from row ``start`` on."""
            if b not in followed:
                q_b, s5_b = self._solve(T[start:], branch=b)
                followed[b] = (start, q_b, s5_b < TRACK_NEAR_SINGULAR_SIN)
            first_row, q_b, near_b = followed[b]
            return q_b[start - first_row:], near_b[start - first_row:]

        k = 0  # last filled row
        window = TRACK_GREEDY_WINDOW
        while k < n - 1:
            seg, seg_near = along(branch, k + 1)  # (M, 6) wrapped, (M,)
            prev = np.vstack([out[k:k + 1], seg[:-1]])
            step = wrap_angle(seg - prev)  # NaN where unreachable
            size = np.linalg.norm(step, axis=1)
            # a jump: a large step that another branch would not need (only large steps
            # are compared with the 8 solutions, which keeps the common case cheap)
            jump = np.zeros(len(seg), bool)
            with np.errstate(invalid="ignore"):
                large = np.flatnonzero(size > TRACK_JUMP_MIN)
                if large.size:
                    alld = np.linalg.norm(wrap_angle(self._solve(T[k + 1 + large])[0] - prev[large, None, :]), axis=2)
                    best = np.min(alld, axis=1, initial=np.inf, where=np.isfinite(alld))
                    jump[large] = size[large] > TRACK_JUMP_RATIO * best
            bad = ~np.isfinite(size) | jump | seg_near
            first = int(np.argmax(bad)) if bad.any() else len(seg)
            if first > 0:
                rows = out[k] + np.cumsum(step[:first], axis=0)
                vals = seg[:first]  # exact solutions plus exact multiples of 2*pi
                out[k + 1:k + 1 + first] = vals + TWO_PI * np.round((rows - vals) / TWO_PI)
                k += first
                window = TRACK_GREEDY_WINDOW
            else:  # no progress: widen the one-by-one stretch (long singular runs stay O(N log N))
                window *= 2
            if k >= n - 1:
                break
            # one by one: nearest solution to the previous row; the candidates of the
            # stretch are solved at once with q6 kept from row k at near-singular wrists
            stop = min(n - 1, k + window)
            span = slice(k + 1, stop + 1)
            sols, s5 = self._solve(T[span])
            near = s5 < TRACK_NEAR_SINGULAR_SIN
            batch = self._step_candidates(T[span], out[k, 5], sols, near)
            for j in range(k + 1, stop + 1):
                i = j - k - 1
                cand = batch[i]
                pick = _nearest(cand, out[j - 1])
                if (pick >= 0 and near[i].any()
                        and np.linalg.norm(wrap_angle(cand[pick] - out[j - 1])) > TRACK_JUMP_MIN):
                    # q6 of row k no longer fits: keep the previous row's instead
                    cand = self._step_candidates(T[j:j + 1], out[j - 1, 5], sols[i:i + 1], near[i:i + 1])[0]
                    pick = _nearest(cand, out[j - 1])
                if pick < 0:
                    return out
                out[j] = _unwrap_to(cand[pick], out[j - 1])
                branch = pick
            k = stop
        return out

    def _step_candidates(self, T: np.ndarray, q6_prev: float, sols: np.ndarray,
                         near: np.ndarray) -> np.ndarray:
        """The 8 solutions (M, 8, 6) of poses ``T`` (M, 4, 4) for steps that hold q6 [rad].

        Branches near the wrist singularity (``near`` (M, 8)) get q6 = ``q6_prev``, with
        q2..q4 re-solved for it, when that keeps the pose within
        :data:`TRACK_POSE_TOLERANCE`; the others keep ``sols`` (M, 8, 6).
        """
        if not near.any():
            return sols
        alt, _ = self._solve(T, q6_ref=q6_prev, singular_sin=TRACK_NEAR_SINGULAR_SIN)
        with np.errstate(invalid="ignore"):
            fk = self.forward(np.nan_to_num(alt.reshape(-1, 6))).reshape(len(T), 8, 4, 4)
            dp, dr = pose_errors(fk, T[:, None])
            good = (near & np.isfinite(alt[..., 0])
                    & (dp <= TRACK_POSE_TOLERANCE) & (dr <= TRACK_POSE_TOLERANCE))
        return np.where(good[..., None], alt, sols)


# -- helpers ---------------------------------------------------------------------------


def _check_poses(T) -> np.ndarray:
    T = np.asarray(T, dtype=float)
    if T.ndim != 3 or T.shape[1:] != (4, 4):
        raise ValueError(f"poses must have shape (N, 4, 4), got {T.shape}")
    return T


def _check_joints(q) -> np.ndarray:
    q = np.asarray(q, dtype=float)
    if q.ndim != 2 or q.shape[1] != 6:
        raise ValueError(f"joints must have shape (N, 6), got {q.shape}")
    return q


def _nearest(cands: np.ndarray, q: np.ndarray) -> int:
    """Row of ``cands`` (8, 6) nearest to ``q`` (6,) in wrapped joint distance; -1 if all NaN."""
    dist = np.linalg.norm(wrap_angle(cands - q), axis=1)
    if not np.isfinite(dist).any():
        return -1
    return int(np.nanargmin(dist))


def _unwrap_to(sol: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """``sol`` shifted by whole turns per joint to lie within pi of ``ref`` [rad]."""
    return sol + TWO_PI * np.round((ref - sol) / TWO_PI)


def _max_step(q: np.ndarray) -> float:
    finite = q[np.all(np.isfinite(q), axis=1)]
    if len(finite) == 0:
        return float("nan")
    if len(finite) < 2:
        return 0.0
    return float(np.max(np.abs(np.diff(finite, axis=0))))


# -- fitting to a pinocchio model ------------------------------------------------------

#: Configurations :func:`fit` compares on [rad]: the neutral one (defines ``base``), then
#: :data:`FIT_SAMPLES` generic ones, a Weyl sequence: joint j of configuration k is the
#: fractional part of k·√p_j (p_j the j-th prime) spread over [-π, π), so no joint repeats
#: a value or moves in step with another (and numpy.random stays unimported).
_FIT_Q = np.vstack([np.zeros(6),
                    np.outer(np.arange(1, FIT_SAMPLES + 1), np.sqrt([2, 3, 5, 7, 11, 13])) % 1.0 * 2 * np.pi - np.pi])
_FIT_Q.setflags(write=False)


def fit(model: pin.Model, flange_id: int) -> URKinematics | None:
    """UR parameters whose FK reproduces ``model``'s FK of frame ``flange_id``, or None.

    Tries every parameter set of :data:`UR_DH` (CB-series and e-series) with the flange
    equal to the DH flange (``tool = I``); the base correction is taken from the neutral
    configuration, ``base = T_model(0) @ T_dh(0)^-1``. A set is accepted when the FK
    agrees within :data:`FIT_TOLERANCE` (metres and radians) at :data:`FIT_SAMPLES`
    generic configurations in [-pi, pi)^6 (:data:`_FIT_Q`). Returns None for any other arm or
    frame (a tool frame offset from ``tool0``, a non-UR model, a model without six
    joints). Cost: about a dozen pinocchio FK calls and one vectorised DH FK per parameter
    set (well under 5 ms).
    """
    try:
        if model.nq != 6 or model.nv != 6 or not 0 <= int(flange_id) < len(model.frames):
            return None
        data = model.createData()
        qs = _FIT_Q
        target = np.empty((len(qs), 4, 4))
        for i, q in enumerate(qs):
            pin.forwardKinematics(model, data, q)
            target[i] = pin.updateFramePlacement(model, data, int(flange_id)).homogeneous
    except Exception:  # foreign model types or a bad frame id: simply not a UR flange
        return None
    for name, params in UR_DH.items():
        probe = URKinematics(name, *params, base=np.eye(4))
        t_dh = probe.forward_dh(qs)
        base = target[0] @ _inv_rigid(t_dh[0])
        dp, dr = pose_errors(base @ t_dh[1:], target[1:])
        if np.max(dp) <= FIT_TOLERANCE and np.max(dr) <= FIT_TOLERANCE:
            # clean the rotation (orthonormal to rounding) before storing
            u, _, vt = np.linalg.svd(base[:3, :3])
            base[:3, :3] = u @ vt
            return URKinematics(name, *params, base=base)
    return None
