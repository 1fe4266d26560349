"""The Cartesian motion law p(t) of the flange along one segment: its pose and twist at any t.

Position follows the taught primitive (line, or circular arc through ``via``),
orientation the geodesic (slerp) between the two taught orientations, and the
path parameter s(τ), τ = (t - t_j) / duration, one of three timing laws. The
law is defined at every time of the segment (:meth:`SegmentMotion.pose_at`,
:meth:`SegmentMotion.velocity_at`); the samples at ``planner.step`` are one grid on it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from .program.schema import interval_count

#: Fraction of the duration spent accelerating (and decelerating) by the trapezoidal law.
TRAPEZOID_RAMP = 0.2
#: How close [rad] to π an orientation change counts as a half turn (two equally short geodesics).
HALF_TURN_TOLERANCE = 1e-6


def timing(law: str, tau: np.ndarray) -> np.ndarray:
    """Path parameter s(τ) in [0, 1] for normalised time τ in [0, 1].

    ``linear``: s = τ. ``quintic``: s = 10τ³ - 15τ⁴ + 6τ⁵ (rest to rest).
    ``trapezoidal``: constant acceleration over the first and last 20 % of the
    duration, constant speed between.
    """
    tau = np.clip(np.asarray(tau, dtype=float), 0.0, 1.0)
    if law == "linear":
        return tau.copy()
    if law == "quintic":
        return tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)
    if law == "trapezoidal":
        r = TRAPEZOID_RAMP
        acc = 1.0 / (r * (1.0 - r))  # s(1) = 1
        rising = 0.5 * acc * tau**2
        cruise = 0.5 * acc * r**2 + acc * r * (tau - r)
        falling = 1.0 - 0.5 * acc * (1.0 - tau) ** 2
        return np.where(tau < r, rising, np.where(tau <= 1.0 - r, cruise, falling))
    raise ValueError(f"unknown timing law '{law}'")


def timing_rate(law: str, tau: np.ndarray) -> np.ndarray:
    """ds/dτ of :func:`timing` at normalised times τ in [0, 1]."""
    tau = np.clip(np.asarray(tau, dtype=float), 0.0, 1.0)
    if law == "linear":
        return np.ones_like(tau)
    if law == "quintic":
        return 30.0 * tau**2 * (1.0 - tau) ** 2
    if law == "trapezoidal":
        r = TRAPEZOID_RAMP
        acc = 1.0 / (r * (1.0 - r))
        return np.where(tau < r, acc * tau, np.where(tau <= 1.0 - r, acc * r, acc * (1.0 - tau)))
    raise ValueError(f"unknown timing law '{law}'")


class DegenerateArc(ValueError):
    """The arc's via is collinear with, or coincides with, the segment's endpoints."""


#: Samples per block of the slerp's second term in :meth:`SegmentMotion.tcp_rotation_at`.
ROTATION_CHUNK = 1 << 16


@dataclass(frozen=True)
class Primitive:
    """Position along a line or a circular arc as a function of s in [0, 1].

    Attributes:
        start, end: Flange positions at s = 0 and s = 1 [m], world frame.
        center: Arc centre [m] (None for a line).
        sweep: Arc angle [rad] from start to end through the via (0 for a line).
        normal: Unit normal of the arc's plane, oriented so the sweep is positive.
    """

    start: np.ndarray
    end: np.ndarray
    center: np.ndarray | None = None
    sweep: float = 0.0
    normal: np.ndarray | None = None

    @classmethod
    def line(cls, start, end) -> Primitive:
        return cls(np.asarray(start, float), np.asarray(end, float))

    @classmethod
    def arc(cls, start, via, end) -> Primitive:
        """The circle through ``start``, ``via``, ``end`` [m], from start through via to end.

        Raises:
            DegenerateArc: the three points are collinear or coincide (no unique circle).
        """
        a, b, c = (np.asarray(p, dtype=float) for p in (start, via, end))
        u, v = b - a, c - a
        w = np.cross(u, v)
        ww = float(w @ w)
        if ww <= 1e-24:
            raise DegenerateArc("the via point is collinear with the segment's endpoints")
        # Circumcentre of the triangle (a, b, c).
        center = a + (np.cross(w, u) * (v @ v) + np.cross(v, w) * (u @ u)) / (2.0 * ww)
        normal = w / math.sqrt(ww)
        ra, rc = a - center, c - center
        sweep = math.atan2(float(np.cross(ra, rc) @ normal), float(ra @ rc))
        if sweep <= 0.0:
            sweep += 2.0 * math.pi
        return cls(a, c, center, sweep, normal)

    @property
    def is_arc(self) -> bool:
        return self.center is not None

    def position(self, s: np.ndarray) -> np.ndarray:
        """Positions [m], shape (len(s), 3), at path parameters ``s``."""
        s = np.asarray(s, dtype=float)
        if not self.is_arc:
            return self.start + s[:, None] * (self.end - self.start)
        assert self.normal is not None  # an arc has its plane's normal
        u = self.start - self.center  # in the arc's plane, so Rodrigues reduces to cos/sin
        angle = (s * self.sweep)[:, None]
        return self.center + np.cos(angle) * u + np.sin(angle) * np.cross(self.normal, u)

    def tangent(self, s: np.ndarray) -> np.ndarray:
        """dp/ds [m], shape (len(s), 3), at path parameters ``s``."""
        s = np.asarray(s, dtype=float)
        if not self.is_arc:
            return np.broadcast_to(self.end - self.start, (len(s), 3)).copy()
        assert self.normal is not None  # an arc has its plane's normal
        u = self.start - self.center
        angle = (s * self.sweep)[:, None]
        return self.sweep * (np.cos(angle) * np.cross(self.normal, u) - np.sin(angle) * u)

    def distance(self, points: np.ndarray) -> np.ndarray:
        """Distance [m] of ``points`` (N, 3) from the primitive (line segment or arc)."""
        p = np.asarray(points, dtype=float)
        if not self.is_arc:
            d = self.end - self.start
            s = np.clip((p - self.start) @ d / max(float(d @ d), 1e-300), 0.0, 1.0)
            return np.linalg.norm(p - (self.start + s[:, None] * d), axis=1)
        assert self.normal is not None  # an arc has its plane's normal
        rel = p - self.center
        height = rel @ self.normal
        inplane = rel - height[:, None] * self.normal
        radius = float(np.linalg.norm(self.start - self.center))
        e1 = (self.start - self.center) / radius
        e2 = np.cross(self.normal, e1)
        angle = np.mod(np.arctan2(inplane @ e2, inplane @ e1), 2.0 * math.pi)
        on_arc = angle <= self.sweep
        to_circle = np.hypot(height, np.linalg.norm(inplane, axis=1) - radius)
        to_ends = np.minimum(np.linalg.norm(p - self.start, axis=1), np.linalg.norm(p - self.end, axis=1))
        return np.where(on_arc, to_circle, to_ends)


@dataclass(frozen=True)
class SegmentMotion:
    """The motion law of one segment, and its samples at the planner's step.

    The taught primitive and the slerp are the TCP's (the flange's when the robot has no
    TCP); the flange, whose origin P must stay clear of joint 1's axis and which the
    arm's IK places, follows it rigidly: T_flange(t) = T_tcp(t) · tcp⁻¹.

    Attributes:
        index: Segment number, from 1.
        start_name, end_name: Waypoint names at its ends.
        timing_law: ``linear``, ``quintic`` or ``trapezoidal``.
        t0, duration: Start time and duration [s].
        q_start, q_end: Taught configurations at the ends (cart in m, arm in rad).
        primitive: The TCP's path (line or arc).
        rotation_start, rotation_end: Taught TCP orientations, world frame.
        omega: Rotation vector [rad] of the slerp: R(s) = R_start exp(s ω); log(R_startᵀ R_end)
            unless a half turn was resolved the other way (both geodesics are as short).
        tcp: The TCP in the flange frame (4, 4), or None when the TCP is the flange.
        times: Sample times [s], n + 1 of them, first t0 and last t0 + duration.
        positions: Flange positions [m] at the samples, shape (n + 1, 3).
        rotations: Flange orientations at the samples, shape (n + 1, 3, 3).
    """

    index: int
    start_name: str
    end_name: str
    timing_law: str
    t0: float
    duration: float
    q_start: np.ndarray
    q_end: np.ndarray
    primitive: Primitive
    rotation_start: np.ndarray
    rotation_end: np.ndarray
    omega: np.ndarray
    tcp: np.ndarray | None
    times: np.ndarray
    positions: np.ndarray
    rotations: np.ndarray

    @property
    def t1(self) -> float:
        return self.t0 + self.duration

    @property
    def axes(self) -> int:
        """Number of cart axes (the cart values at the start of ``q_start``)."""
        return len(self.q_start) - 6

    @property
    def cart_start(self) -> float | np.ndarray:
        """Taught cart at the start [m]: q0 on one axis, (x, y) on two."""
        return float(self.q_start[0]) if self.axes == 1 else self.q_start[:self.axes].copy()

    @property
    def cart_end(self) -> float | np.ndarray:
        """Taught cart at the end [m]: q0 on one axis, (x, y) on two."""
        return float(self.q_end[0]) if self.axes == 1 else self.q_end[:self.axes].copy()

    @property
    def arm_start(self) -> np.ndarray:
        """Taught arm joints at the start (6,) [rad]."""
        return self.q_start[self.axes:]

    @property
    def arm_end(self) -> np.ndarray:
        """Taught arm joints at the end (6,) [rad]."""
        return self.q_end[self.axes:]

    def linear_cart(self, t: np.ndarray) -> np.ndarray:
        """The cart moving linearly in time from its taught start to its taught end: (N,) [m]
        on one axis, (N, axes) on more (the shapes :class:`~cobotplan.robot.Robot` takes)."""
        u = (np.asarray(t, dtype=float) - self.t0) / self.duration
        k = self.axes
        out = self.q_start[:k] + u[:, None] * (self.q_end[:k] - self.q_start[:k])
        return out[:, 0] if k == 1 else out

    @property
    def dt(self) -> float:
        """Sample spacing [s]."""
        return self.duration / (len(self.times) - 1)

    @property
    def half_turn(self) -> bool:
        """Whether the orientation turns by π, so that the slerp could go either way round."""
        return abs(float(np.linalg.norm(self.omega)) - np.pi) < HALF_TURN_TOLERANCE

    def path_parameter(self, t: np.ndarray) -> np.ndarray:
        return timing(self.timing_law, (np.asarray(t, dtype=float) - self.t0) / self.duration)

    def tcp_rotation_at(self, t: np.ndarray) -> np.ndarray:
        """TCP orientations (N, 3, 3) at times ``t`` [s]: the geodesic R(s) = R0 exp(s ω) (slerp).

        ω's axis is fixed, so exp(s ω) = I + sin(sθ) K + (1 - cos(sθ)) K² (K the skew matrix of
        the unit axis, from pinocchio; θ = |ω|): vectorised over the samples.
        """
        s = self.path_parameter(t)
        theta = float(np.linalg.norm(self.omega))
        if theta == 0.0:
            return np.broadcast_to(self.rotation_start, (len(s), 3, 3)).copy()
        k = pin.skew(self.omega / theta)
        # R0 exp(sθK) = R0 + sin(sθ) R0 K + (1 - cos(sθ)) R0 K²: two scaled constant matrices per sample
        r0 = self.rotation_start
        first, second = (r0 @ k).ravel(), (r0 @ k @ k).ravel()
        out = np.multiply.outer(np.sin(s * theta), first)
        turn = 1.0 - np.cos(s * theta)
        for a in range(0, len(s), ROTATION_CHUNK):  # the second term a block at a time: no (N, 9) temporary
            out[a:a + ROTATION_CHUNK] += np.multiply.outer(turn[a:a + ROTATION_CHUNK], second)
        out += r0.ravel()
        return out.reshape(len(s), 3, 3)

    def tcp_position_at(self, t: np.ndarray) -> np.ndarray:
        """TCP positions [m] (N, 3) at times ``t`` [s]: the taught primitive."""
        return self.primitive.position(self.path_parameter(t))

    def _flange(self, positions: np.ndarray, rotations: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Flange positions and orientations from TCP ones (T_flange = T_tcp · tcp⁻¹)."""
        if self.tcp is None:
            return positions, rotations
        r_t, p_t = self.tcp[:3, :3], self.tcp[:3, 3]
        flange_r = rotations @ r_t.T
        return positions - flange_r @ p_t, flange_r

    def position_at(self, t: np.ndarray) -> np.ndarray:
        """Flange positions [m] (N, 3) at arbitrary times ``t`` [s] in the segment."""
        if self.tcp is None:
            return self.tcp_position_at(t)
        return self._flange(self.tcp_position_at(t), self.tcp_rotation_at(t))[0]

    def rotation_at(self, t: np.ndarray) -> np.ndarray:
        """Flange orientations (N, 3, 3) at arbitrary times ``t`` [s]."""
        rotations = self.tcp_rotation_at(t)
        return rotations if self.tcp is None else rotations @ self.tcp[:3, :3].T

    def pose_at(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Flange positions [m] (N, 3) and orientations (N, 3, 3) of the law at times ``t`` [s];
        exactly the taught poses at the segment's two ends."""
        t = np.asarray(t, dtype=float)
        positions, rotations = self._flange(self.tcp_position_at(t), self.tcp_rotation_at(t))
        for end, k in ((self.t0, 0), (self.t1, -1)):
            at = t == end
            positions[at] = self.positions[k]
            rotations[at] = self.rotations[k]
        return positions, rotations

    def velocity_at(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The flange's linear velocity [m/s] in the world (N, 3) and angular velocity [rad/s]
        in its own frame (N, 3) at times ``t`` [s]: the TCP's ṗ = dp/ds ṡ and, along the
        geodesic R(s) = R0 exp(s ω), its body rate ω ṡ, carried rigidly to the flange."""
        t = np.asarray(t, dtype=float)
        s = self.path_parameter(t)
        sdot = timing_rate(self.timing_law, (t - self.t0) / self.duration) / self.duration
        linear = self.primitive.tangent(s) * sdot[:, None]
        angular = self.omega[None, :] * sdot[:, None]
        if self.tcp is None:
            return linear, angular
        r_t, p_t = self.tcp[:3, :3], self.tcp[:3, 3]
        # p_f = p_tcp - R_tcp R_tᵀ p_t, so ṗ_f = ṗ_tcp - R_tcp (ω_tcp × R_tᵀ p_t); ω_f = R_t ω_tcp
        lever = np.cross(angular, r_t.T @ p_t)
        linear = linear - np.einsum("nij,nj->ni", self.tcp_rotation_at(t), lever)
        return linear, angular @ r_t.T

    def poses(self) -> list[pin.SE3]:
        """Sampled flange poses in the world frame."""
        return [pin.SE3(r, p) for r, p in zip(self.rotations, self.positions)]


def segment_motion(index: int, start_name: str, end_name: str, q_start, q_end,
                   pose_start: pin.SE3, pose_end: pin.SE3, move: str, via, timing_law: str,
                   t0: float, duration: float, step: float, tcp: pin.SE3 | None = None,
                   omega: np.ndarray | None = None) -> SegmentMotion:
    """Sample the motion law of segment ``index`` (from 1).

    Args:
        pose_start, pose_end: TCP poses in the world at the two waypoints (the flange's when
            ``tcp`` is None).
        move: ``line`` or ``arc``; ``via`` [m] is the arc's intermediate point (the TCP's).
        t0: Segment start time [s]; duration [s]; step: largest sample spacing [s].
        tcp: The TCP in the flange frame, or None.
        omega: The slerp's rotation vector [rad] (default: log(R_startᵀ R_end)).

    Raises:
        DegenerateArc: an arc via is collinear with the endpoints.
    """
    if move == "arc":
        primitive = Primitive.arc(pose_start.translation, via, pose_end.translation)
    else:
        primitive = Primitive.line(pose_start.translation, pose_end.translation)
    n = interval_count(duration, step)
    times = t0 + duration * (np.arange(n + 1) / n)
    times[-1] = t0 + duration
    if omega is None:
        omega = pin.log3(pose_start.rotation.T @ pose_end.rotation)
    tcp_matrix = None if tcp is None else np.array(tcp.homogeneous)
    motion = SegmentMotion(
        index=index, start_name=start_name, end_name=end_name, timing_law=timing_law,
        t0=float(t0), duration=float(duration),
        q_start=np.asarray(q_start, dtype=float), q_end=np.asarray(q_end, dtype=float),
        primitive=primitive,
        rotation_start=pose_start.rotation.copy(), rotation_end=pose_end.rotation.copy(),
        omega=np.array(omega, dtype=float), tcp=tcp_matrix,
        times=times, positions=np.empty((0, 3)), rotations=np.empty((0, 3, 3)),
    )
    positions = motion.tcp_position_at(times)
    positions[0], positions[-1] = pose_start.translation, pose_end.translation
    rotations = motion.tcp_rotation_at(times)
    rotations[0], rotations[-1] = pose_start.rotation, pose_end.rotation
    positions, rotations = motion._flange(positions, rotations)
    object.__setattr__(motion, "positions", positions)
    object.__setattr__(motion, "rotations", rotations)
    return motion


def reversed_half_turn(motion: SegmentMotion) -> SegmentMotion:
    """The same segment with a half turn's slerp the other way round (ω -> -ω)."""
    start = pin.SE3(motion.rotation_start, motion.primitive.start)
    end = pin.SE3(motion.rotation_end, motion.primitive.end)
    via = None if not motion.primitive.is_arc else motion.tcp_position_at(np.array([0.5 * (motion.t0 + motion.t1)]))[0]
    tcp = None if motion.tcp is None else pin.SE3(motion.tcp)
    n = len(motion.times) - 1
    return segment_motion(motion.index, motion.start_name, motion.end_name, motion.q_start, motion.q_end, start, end,
                          "arc" if motion.primitive.is_arc else "line", via, motion.timing_law, motion.t0,
                          motion.duration, motion.duration / n, tcp, -motion.omega)
