"""Where the arm itself forbids the cart: reach and the wrist and elbow bands, as cart intervals.

For a fixed world flange pose T(t) the cart position x changes the target the arm sees
(eq. 9), hence its inverse kinematics. This module gives, per sample, the cart positions
where the closed-form IK of a UR arm (:mod:`cobotplan.robot.ur`) in one branch does not
exist or leaves the arm too near one of its own singularities, as open intervals of x [m].

Geometry (all in the arm's DH base frame, joint 1's axis its z axis). The DH base is the
world translated by (x, 0, 0), then the mount, then ``URKinematics.base``; the flange
orientation does not depend on x and the flange moves along the fixed direction ``-u``,
``u`` the world's x axis in the DH base. So the wrist centre (frame-5 origin)
``W(x) = W0 - x u``, ``W0 = P - d6 z6`` at x = 0, moves on a straight line, and:

* **shoulder reach**: the arm plane holds W at distance d4 from joint 1's axis, so there
  is no IK when ``r = |W_xy| < d4`` (the two shoulder branches meet at r = d4). ``r(x)^2``
  is a quadratic in x: one interval, closed form (with ``reach_margin`` added to d4).
* **joint 1**: with ``x1 = (cos q1, sin q1, 0)``, ``z1 = (sin q1, -cos q1, 0)`` the branch's
  q1 solves ``W . z1 = d4`` with ``vx = W . x1 >= 0`` (shoulder 0) or ``<= 0`` (shoulder 1).
  Conversely, for q1 = θ the cart position is ``x(θ) = (W0 . z1(θ) - d4) / (u . z1(θ))``:
  one x per θ, so x -> q1(x) is injective on a branch.
* **wrist band** ``|sin q5| < sin(wrist)``: ``cos q5 = z6 . z1 = ρ sin(q1 - ψ)`` (ρ, ψ the
  polar form of z6's horizontal part), so the band is the q1 arcs where
  ``|sin(q1 - ψ)| > cos(wrist) / ρ``; their four ends θ_k map to at most four cart
  positions x(θ_k), the only places the band can begin or end.
* **elbow** ``cos q3 = (D^2 - a2^2 - a3^2) / (2 a2 a3)``, D the distance, in the arm
  plane, from joint 2 to the frame-4 origin ``p4 = W - d5 z4``, ``z4 = σ (z1 × z6) / |z1 × z6|``
  (σ = +1 on wrist branch 0, -1 on 1). In the arm plane's coordinates (x1, up),
  ``v = (vx, W_z - d1)`` and ``z4 = σ (-z6_z, z6 . x1) / |sin q5|``, so
  ``D^2 = |v|^2 + d5^2 + 2 d5 σ (vx z6_z - v_y (z6 . x1)) / |sin q5|``. Unreachable where
  ``|cos q3| > 1``; in the band where ``|cos q3| > cos(elbow)``: both are ``D^2 > K`` or
  ``D^2 < K`` for constants K (:func:`elbow_thresholds`).

Roots of ``g(x) = D^2(x) - K`` (the only non-closed-form step), :func:`_elbow_roots`:

1. *Zones.* ``|v(x)|^2 = (x - x*)^2 + κ`` exactly and ``|D - |v|| <= d5``, so every root
   lies where ``√K - d5 <= |v| <= √K + d5``: at most two x intervals, closed form. A
   sample whose zones miss the rail has no root on it and costs nothing more (the cheap
   path). The zones, less the hole, cut at the wrist's extremes for near-horizontal tools,
   are the *pieces*.
2. *Monotone pieces* (:func:`_monotone`). ``g' = 2 (x - x*) - 2 d5 (v . z4)'`` with
   ``|(v . z4)'| <= B`` from bounds on ``|vx'| <= r / |vx|``, ``|q1'| <= 1 / |vx|`` and
   ``|dz4/dq1| <= |z6_z| ρ / sin²q5``; where ``min |x - x*| > d5 B``, g is strictly
   monotone: one root iff g changes sign over the piece.
3. *Other pieces* (near x*, the shoulder hole or a wrist singularity, where no first-order
   bound holds; :func:`_hard_brackets`). On a piece q1 moves monotonically over less than
   pi; there ``(u . z1)⁴ f₊ f₋``, with ``f_σ = |sin q5| (D² - K)`` of the two wrist
   branches, is a trigonometric polynomial of degree 6 in q1, a polynomial of degree 12
   in ``t = tan((q1 - θm) / 2)``. Its Bernstein coefficients over the piece bound the
   number of its roots (Descartes' rule), each sign change of an f between 13 nodes
   proves one: when the counts agree every root is alone between two nodes, else the
   polynomial is subdivided until each root is isolated (:func:`_isolate`). No root can
   be missed by either argument.
4. Each bracket is refined on f itself (regula falsi, :func:`_regula_falsi`) to
   :data:`ROOT_TOLERANCE`.

Between consecutive breakpoints (the hole's ends, the roots, the band's ends) every
condition keeps its value, so each piece is classified at one interior point; touching
pieces of the same cause are merged. Causes are exclusive, in the order of
:class:`ArmCause`: a piece is labelled by the first condition it fails.

For arms without the UR structure (``robot.analytic is None``) only a conservative outer
reach is known: :func:`reach_sphere` (every joint placement after joint 1 turns about its
joint, so the flange stays within the sum of their lengths of joint 1's origin).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum
from functools import cached_property

import numpy as np
import pinocchio as pin

from ..robot.model import Robot
from ..robot.ur import URKinematics, wrap_angle

#: Root refinement tolerance [m] of the elbow boundaries: the bracket width at the end.
ROOT_TOLERANCE = 1e-10
#: A refinement step shorter than this [m] ends it too (the error is then far smaller).
ROOT_STEP = 1e-12
#: Most refinement iterations per root (about 6 are needed).
ROOT_ITERATIONS = 60
#: Slack [m] on the zone bound ``|D - |v|| <= d5`` (rounding).
ZONE_SLACK = 1e-9
#: Pieces handled at once by the polynomial bracketing (cache-sized temporaries).
PIECE_CHUNK = 1024
#: Tool axes with |z6_z| below this (in the DH base) are near-horizontal: the elbow's pieces are cut
#: where |cos q5| is largest, since near a wrist singularity the two wrist branches' elbow roots
#: nearly coincide (and D² jumps at the singularity itself) [-].
WRIST_CUT = 1e-3
#: Fraction of a piece by which its end nodes stay inside it: a piece may end on a wrist
#: singularity (or the hole's edge), where the sign of |sin q5| (D² - K) is rounding noise.
END_NUDGE = 1e-9
#: Pieces between breakpoints narrower than this [m] take their neighbour's cause.
SLIVER = 1e-9
#: Breakpoints closer than this [m] are one breakpoint.
BREAK_TOLERANCE = 1e-12


class ArmCause(Enum):
    """Why the arm forbids a cart position (definition order is precedence)."""

    #: The wrist centre within d4 (+ reach_margin) of joint 1's axis: the inner reach hole.
    SHOULDER_REACH = "shoulder-reach"
    #: ``|cos q3| > 1``: the arm cannot stretch so far (or fold so tight) in this branch.
    ELBOW_REACH = "elbow-reach"
    #: ``|sin q5| < sin(wrist)``: axes 4 and 6 near alignment.
    WRIST = "wrist"
    #: ``|sin q3| < sin(elbow)``: the arm near full stretch (or fully folded).
    ELBOW = "elbow"
    #: Beyond the model's outer reach sphere (:func:`reach_sphere`; arms without the UR structure).
    OUTER_REACH = "outer-reach"

    def __str__(self) -> str:
        return self.value


_CODES = {ArmCause.SHOULDER_REACH: 1, ArmCause.ELBOW_REACH: 2, ArmCause.WRIST: 3, ArmCause.ELBOW: 4}


def branch_of(kin: URKinematics, q_arm) -> int | np.ndarray:
    """Branch index ``4 * shoulder + 2 * wrist + elbow`` of taught arm joints.

    The index of the closed-form solution (:meth:`URKinematics.solve` of the joints' own
    flange pose) that equals ``q_arm`` up to whole turns per joint: the one nearest in
    wrapped joint distance (at a singular configuration, where two branches coincide,
    the first of them).

    Args:
        kin: The arm's closed-form kinematics.
        q_arm: Arm joints [rad], shape (6,) or (N, 6).

    Returns:
        An int for (6,), an int array (N,) for (N, 6).

    Raises:
        ValueError: ``q_arm`` is not (6,) or (N, 6) finite angles.
    """
    q = np.asarray(q_arm, dtype=float)
    single = q.ndim == 1
    q = np.atleast_2d(q)
    if q.ndim != 2 or q.shape[1] != 6 or not np.all(np.isfinite(q)):
        raise ValueError(f"joints must be 6 finite angles [rad] per row, got shape {np.shape(q_arm)}")
    sols = kin.solve(kin.forward(q), q6_ref=q[:, 5])
    dist = np.linalg.norm(wrap_angle(sols - q[:, None, :]), axis=2)
    out = np.argmin(np.where(np.isfinite(dist), dist, np.inf), axis=1)
    return int(out[0]) if single else out


def elbow_thresholds(kin: URKinematics, angle: float) -> tuple[float, float]:
    """(K_hi, K_lo) [m²]: ``|cos q3| > cos(angle)`` is ``D² > K_hi`` or ``D² < K_lo``.

    ``D² = a2² + a3² + 2 a2 a3 cos q3`` (a2 a3 > 0 on a UR arm); ``angle = 0`` gives the
    reach limits ``(|a2| + |a3|)²`` and ``(|a2| - |a3|)²``.
    """
    base = kin.a2 ** 2 + kin.a3 ** 2
    span = 2.0 * abs(kin.a2 * kin.a3) * math.cos(angle)
    return base + span, base - span


# -- per-sample geometry ----------------------------------------------------------------


#: ``samples`` value of :class:`ArmGeometry`'s evaluations for cart positions (P, M): the samples
#: along the last axis (the layout the vectorised classifier works in).
_ALONG = "along the last axis"


@dataclass(frozen=True, eq=False)
class ArmGeometry:
    """Per-sample data of one branch, in the arm's DH base frame, as functions of the cart.

    Attributes:
        kin: The arm's closed-form kinematics.
        branch: Branch index ``4 * shoulder + 2 * wrist + elbow`` (0..7).
        wrist_centre: W with the cart at 0 [m], (M, 3).
        tool_axis: The flange's z axis z6, (M, 3).
        rail_direction: The world's x axis in the DH base, (3,) unit: ``W(x) = W0 - x u``.

    The evaluation methods take cart positions ``x`` [m] of shape (M,) or (M, P) (P
    positions per sample), or, with ``samples`` (int indices), any shape equal to that
    of ``samples``; results have the shape of ``x``, NaN where the branch has no q1
    (the wrist centre within d4 of joint 1's axis).
    """

    kin: URKinematics
    branch: int
    wrist_centre: np.ndarray
    tool_axis: np.ndarray
    rail_direction: np.ndarray

    @property
    def samples(self) -> int:
        """M, the number of samples."""
        return len(self.wrist_centre)

    @cached_property
    def reach_frame(self) -> tuple[np.ndarray, np.ndarray]:
        """(x*, κ), each (M,): the squared distance in the arm plane from joint 2 to the wrist
        centre (less the d4 offset) is ``|v(x)|² = (x - x*)² + κ`` [m, m²]."""
        o = self.wrist_centre - np.array([0.0, 0.0, self.kin.d1])
        centre = o @ self.rail_direction
        return centre, np.einsum("ij,ij->i", o, o) - self.kin.d4 ** 2 - centre ** 2

    @property
    def shoulder_sign(self) -> float:
        """+1 on shoulder branch 0 (``W . x1 >= 0``), -1 on 1."""
        return 1.0 if self.branch < 4 else -1.0

    @property
    def wrist_sign(self) -> float:
        """σ: +1 on wrist branch 0 (``sin q5 >= 0``), -1 on 1."""
        return 1.0 if (self.branch // 2) % 2 == 0 else -1.0

    def _take(self, values: np.ndarray, x: np.ndarray, samples) -> np.ndarray:
        if samples is _ALONG:  # x (P, M): the samples along its last axis
            return values
        if samples is not None:
            return values[np.asarray(samples, dtype=int)]
        if x.shape[:1] != (len(values),):
            raise ValueError(f"cart positions must have shape (M, ...) with M = {len(values)}, got {x.shape}")
        return values.reshape((len(values),) + (1,) * (x.ndim - 1))

    def _state(self, x, samples=None, edge: bool = False) -> dict[str, np.ndarray]:
        """Wrist centre, joint 1's frame and the elbow's D² at cart positions ``x`` [m].

        ``edge``: take vx = 0 wherever r < d4 (for points on the hole's edge up to rounding).
        """
        x = np.asarray(x, dtype=float)
        kin = self.kin
        h = self.tool_axis
        r2, vx, c1, s1 = self._shoulder(x, samples, edge)
        wz = self._take(self.wrist_centre[:, 2], x, samples)
        hx, hy, hz = (self._take(h[:, i], x, samples) for i in range(3))
        uz = self.rail_direction[2]
        with np.errstate(invalid="ignore", divide="ignore"):
            c5 = hx * s1 - hy * c1
            zx = hx * c1 + hy * s1
            s5 = np.sqrt(zx * zx + hz * hz)
            vy = wz - x * uz - kin.d1
            a0 = vx * vx + vy * vy + kin.d5 ** 2
            t = vx * hz - vy * zx
            d2 = a0 + 2.0 * kin.d5 * self.wrist_sign * t / s5
        return {"r2": r2, "vx": vx, "c1": c1, "s1": s1, "c5": c5, "s5": s5, "a0": a0, "t": t, "d2": d2}

    def _shoulder(self, x: np.ndarray, samples, edge: bool) -> tuple[np.ndarray, ...]:
        """(r², vx, cos q1, sin q1) at cart positions ``x`` [m] (:meth:`_state`'s first part)."""
        kin = self.kin
        w = self.wrist_centre
        wx, wy = (self._take(w[:, i], x, samples) for i in range(2))
        ux, uy = self.rail_direction[0], self.rail_direction[1]
        with np.errstate(invalid="ignore", divide="ignore"):
            px, py = wx - x * ux, wy - x * uy
            r2 = px * px + py * py
            r = np.sqrt(r2)
            vx2 = (r - kin.d4) * (r + kin.d4)
            vx = self.shoulder_sign * np.sqrt(np.maximum(vx2, 0.0) if edge else vx2)  # NaN inside the hole
            c1 = (vx * px - kin.d4 * py) / r2
            s1 = (vx * py + kin.d4 * px) / r2
        return r2, vx, c1, s1

    def _q1(self, x: np.ndarray, rows: np.ndarray) -> np.ndarray:
        """q1 [rad] of the branch at cart positions ``x`` of samples ``rows`` (vx = 0 at the hole's edge)."""
        w, u, d4 = self.wrist_centre[rows], self.rail_direction, self.kin.d4
        px, py = w[:, 0] - x * u[0], w[:, 1] - x * u[1]
        r2 = px * px + py * py
        vx = self.shoulder_sign * np.sqrt(np.maximum(r2 - d4 * d4, 0.0))
        return np.arctan2(vx * py + d4 * px, vx * px - d4 * py)

    def shoulder_distance(self, x, samples=None) -> np.ndarray:
        """Distance [m] of the wrist centre from joint 1's axis (defined everywhere)."""
        return np.sqrt(self._state(x, samples)["r2"])

    def shoulder_angle(self, x, samples=None) -> np.ndarray:
        """q1 [rad] of the branch, wrapped to (-pi, pi] (unwrap it along a path); inside the reach
        hole, where the branch has no solution, the value at the hole's edge (continuous)."""
        _, _, c1, s1 = self._shoulder(np.asarray(x, dtype=float), samples, edge=True)
        return wrap_angle(np.arctan2(s1, c1))

    def wrist_sine(self, x, samples=None) -> np.ndarray:
        """|sin q5| [-] of the branch (the same on both wrist branches)."""
        return self._state(x, samples)["s5"]

    def wrist_cosine(self, x, samples=None) -> np.ndarray:
        """cos q5 = z6 . z1 [-]."""
        return self._state(x, samples)["c5"]

    def elbow_cosine(self, x, samples=None) -> np.ndarray:
        """cos q3 [-] of the branch, unclipped: ``|cos q3| > 1`` where the elbow cannot reach."""
        d2 = self._state(x, samples)["d2"]
        return (d2 - self.kin.a2 ** 2 - self.kin.a3 ** 2) / (2.0 * self.kin.a2 * self.kin.a3)

    def elbow_sine(self, x, samples=None) -> np.ndarray:
        """|sin q3| [-] of the branch, NaN where the elbow cannot reach."""
        c3 = self.elbow_cosine(x, samples)
        with np.errstate(invalid="ignore"):
            return np.where(np.abs(c3) <= 1.0, np.sqrt(np.maximum(1.0 - c3 * c3, 0.0)), np.nan)

    def reachable(self, x, samples=None) -> np.ndarray:
        """True where the closed-form IK in the branch exists (r >= d4 and |cos q3| <= 1)."""
        with np.errstate(invalid="ignore"):
            return np.abs(self.elbow_cosine(x, samples)) <= 1.0


def arm_geometry(robot: Robot, flange_world, branch: int) -> ArmGeometry:
    """The :class:`ArmGeometry` of world flange poses ``flange_world`` (M, 4, 4) [m] in ``branch``.

    Raises:
        ValueError: the arm has no UR structure, a bad branch, or poses not (M, 4, 4) finite.
    """
    kin = robot.analytic
    if kin is None:
        raise ValueError(f"the arm '{robot.name}' has no UR kinematic structure (no closed-form IK)")
    if not (isinstance(branch, (int, np.integer)) and 0 <= int(branch) < 8):
        raise ValueError(f"branch must be an integer 0..7, got {branch!r}")
    poses = np.asarray(flange_world, dtype=float)
    if poses.ndim != 3 or poses.shape[1:] != (4, 4) or not np.all(np.isfinite(poses)):
        raise ValueError(f"flange poses must be finite and of shape (M, 4, 4), got {poses.shape}")
    dh_base = robot.mount.homogeneous @ kin.base  # DH base in the world with the cart at 0
    rot, origin = dh_base[:3, :3], dh_base[:3, 3]
    flange = poses if np.array_equal(kin.tool, np.eye(4)) else poses @ pin.SE3(kin.tool).inverse().homogeneous
    z6 = np.einsum("ji,mj->mi", rot, flange[:, :3, 2])  # rotᵀ z6_world
    p = np.einsum("mj,ji->mi", flange[:, :3, 3] - origin, rot)
    u = rot[0, :].copy()  # rotᵀ (1, 0, 0)
    for a in (z6, p, u):
        a.setflags(write=False)
    w = p - kin.d6 * z6
    w.setflags(write=False)
    return ArmGeometry(kin, int(branch), w, z6, u)


# -- the elbow as bounds on the wrist centre's distance from joint 1's axis -----------------

#: Directions of z4 per sample at which :func:`span_bounds` evaluates the elbow's distance.
SPAN_NODES = 65


@dataclass(frozen=True)
class SpanBounds:
    """Per sample, distances [m] of the wrist centre from joint 1's axis (``r``, in the horizontal
    plane of the DH base) between which the elbow keeps its conditions whatever joint 1's angle.

    Attributes:
        inner: r >= inner keeps D² >= ``fold`` (0 where nothing is asked) (M,).
        outer: r <= outer keeps D² <= ``stretch`` (NaN where no r does) (M,).
    """

    inner: np.ndarray
    outer: np.ndarray


def span_bounds(geom: ArmGeometry, stretch: float, fold: float = 0.0, nodes: int = SPAN_NODES) -> SpanBounds:
    """Sufficient bounds on r = |W_xy| for ``fold <= D² <= stretch`` [m²] in the branch (:func:`elbow_thresholds`).

    In the arm plane (x1, up) joint 2 sees the wrist centre at ``v = (vx, vz)``, ``vx = s t``
    (s the shoulder sign, ``t = sqrt(r² - d4²)``, ``vz = W_z - d1`` fixed by the flange pose),
    and the frame-4 origin at ``v - d5 e``, e the unit vector ``σ (-z6_z, z6 . x1) / |sin q5|``
    (:meth:`ArmGeometry._state`): ``D² = (s t - d5 e_x)² + (vz - d5 e_y)²``. Whatever q1, ``z6 . x1``
    lies in [-h, h] (h = |z6_xy|), so e lies on the arc ``σ (-sgn(z6_z) cos φ, sin φ)``,
    ``|φ| <= atan2(h, |z6_z|)``. For one e, ``D² <= stretch`` holds for
    ``s d5 e_x - w <= t <= s d5 e_x + w``, ``w = sqrt(stretch - (vz - d5 e_y)²)``, and
    ``D² >= fold`` holds for ``t >= s d5 e_x + w'``, ``w' = sqrt(fold - (vz - d5 e_y)²)`` (where that
    is real; else for every t). The bounds hold for every e of the arc: evaluated at ``nodes``
    directions, less what the functions can change between nodes (d5 per radian for the first
    term; for the square roots their derivative bound where the radicand stays away from zero,
    else the square root of the radicand's change). Exact (up to rounding) for a vertical tool
    axis (the arc is one point). Convex conditions in the carriage: ``r <= outer`` is a disk
    round the wrist centre's xy, ``r >= inner`` the outside of one.
    """
    kin = geom.kin
    h = geom.tool_axis
    w = geom.wrist_centre
    vz = w[:, 2] - kin.d1
    d5 = kin.d5
    alpha = np.arctan2(np.hypot(h[:, 0], h[:, 1]), np.abs(h[:, 2]))
    frac = np.linspace(-1.0, 1.0, nodes) if nodes > 1 else np.zeros(1)
    phi = alpha[:, None] * frac[None, :]
    sign_z = np.where(h[:, 2] >= 0.0, 1.0, -1.0)[:, None]
    ex = geom.wrist_sign * -sign_z * np.cos(phi)
    ey = geom.wrist_sign * np.sin(phi)
    s = geom.shoulder_sign
    q = vz[:, None] - d5 * ey
    half = alpha / max(nodes - 1, 1)  # the largest distance [rad] of a direction of the arc from a node
    slope = 2.0 * d5 * (np.abs(vz) + d5)  # |d(radicand)/dφ|
    first = s * d5 * ex

    def root_error(radicand: np.ndarray) -> np.ndarray:
        low = np.maximum(np.min(radicand, axis=1) - slope * half, 0.0)  # the radicand's least value on the arc
        with np.errstate(divide="ignore"):
            lipschitz = np.where(low > 0.0, 0.5 * slope / np.sqrt(low) * half, np.inf)
        return np.minimum(lipschitz, np.sqrt(slope * half))

    err_first = d5 * half
    rad_hi = stretch - q * q
    with np.errstate(invalid="ignore"):
        root_hi = np.sqrt(rad_hi)  # NaN: no t keeps that e's elbow within reach
        err_hi = root_error(rad_hi) + err_first
        t_hi = np.min(first + root_hi, axis=1) - err_hi
        t_lo = np.max(first - root_hi, axis=1) + err_hi
        unreachable = (np.min(rad_hi, axis=1) - slope * half < 0.0) | np.isnan(t_hi) | (t_hi < np.maximum(t_lo, 0.0))
        if fold > 0.0:
            rad_lo = fold - q * q
            live = rad_lo + (slope * half)[:, None] > 0.0  # nodes near which the radicand may be positive
            root_lo = np.sqrt(np.maximum(rad_lo, 0.0))
            t_fold = np.max(np.where(live, first + root_lo, -np.inf), axis=1)
            t_fold = t_fold + err_first + np.sqrt(slope * half)  # the root may be near zero: its Hölder bound
            t_lo = np.maximum(t_lo, t_fold)
    outer = np.where(unreachable, np.nan, np.sqrt(np.maximum(t_hi, 0.0) ** 2 + kin.d4 ** 2))
    inner = np.where(t_lo > 0.0, np.sqrt(np.maximum(t_lo, 0.0) ** 2 + kin.d4 ** 2), 0.0)
    return SpanBounds(inner, outer)


# -- the intervals -----------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class ArmIntervals:
    """Per sample, the cart positions the arm forbids, as open intervals of x [m].

    Column k of ``lower``/``upper`` holds intervals of cause ``causes[k]``; columns are
    grouped by cause in the order of :class:`ArmCause`, and within a cause sorted by x.
    Intervals of different causes do not overlap (a position is labelled by the first
    condition it fails) but may touch. The description is exact on the rail: an end
    beyond the rail (or a ray) is ``-inf``/``+inf``, and intervals that do not meet the
    rail are absent (NaN).

    Attributes:
        lower, upper: Interval ends [m], (M, K); NaN where a sample has fewer intervals.
        causes: The cause of each column, (K,).
        rail: The cart travel (lower, upper) [m] the intervals describe ((-inf, inf): all x).
        geometry: The branch's per-sample geometry (None for arms without the UR structure).
    """

    lower: np.ndarray
    upper: np.ndarray
    causes: tuple[ArmCause, ...]
    rail: tuple[float, float]
    geometry: ArmGeometry | None = None

    def of(self, cause: ArmCause) -> tuple[np.ndarray, np.ndarray]:
        """(lower, upper) of the columns of ``cause``, each (M, K_cause)."""
        cols = [k for k, c in enumerate(self.causes) if c == cause]
        return self.lower[:, cols], self.upper[:, cols]

    def cause_at(self, x) -> np.ndarray:
        """Per sample, the cause (an :class:`ArmCause` or None) of cart position ``x`` (M,) [m]."""
        x = np.asarray(x, dtype=float)
        with np.errstate(invalid="ignore"):
            inside = (x[:, None] > self.lower) & (x[:, None] < self.upper)
        out = np.full(len(x), None, dtype=object)
        hit = inside.any(axis=1)
        causes = np.array(self.causes + (None,), dtype=object)
        out[hit] = causes[np.argmax(inside[hit], axis=1)]
        return out

    def forbidden(self, x) -> np.ndarray:
        """True where cart positions ``x`` [m], (M,) or (M, P), lie inside any interval."""
        x = np.asarray(x, dtype=float)
        xe = x[..., None]
        lo = self.lower.reshape((len(self.lower),) + (1,) * (x.ndim - 1) + (-1,))
        hi = self.upper.reshape(lo.shape)
        with np.errstate(invalid="ignore"):
            return np.any((xe > lo) & (xe < hi), axis=-1)


def forbidden_intervals(robot: Robot, flange_world, branch: int | None, wrist: float = 0.0, elbow: float = 0.0,
                        reach_margin: float = 0.0, rail: tuple[float, float] | None = None,
                        hole_only: bool = False) -> ArmIntervals:
    """Per sample, the cart positions where the IK in ``branch`` fails or nears a singularity.

    Args:
        robot: The cart-mounted arm.
        flange_world: World flange poses (M, 4, 4) [m] (a TCP already turned into the flange).
        branch: Branch index ``4 * shoulder + 2 * wrist + elbow`` (:func:`branch_of`); ignored
            (may be None) for arms without the UR structure.
        wrist: Band half-width [rad] around q5 = 0 (mod pi): ``|sin q5| < sin(wrist)`` is
            forbidden; 0 = off.
        elbow: Band half-width [rad] around q3 = 0 (mod pi): ``|sin q3| < sin(elbow)``; 0 = off.
        reach_margin: Added to d4 [m] in the shoulder reach test.
        rail: Cart travel (lower, upper) [m] on which the intervals must be exact; None = all
            x. Roots are only sought on it, which is what keeps the usual case cheap.
        hole_only: Only the inner reach hole (closed form, cheap); the other conditions are
            then checked on a law by :func:`classify` (UR arms).

    Returns:
        The :class:`ArmIntervals`: for UR arms the causes SHOULDER_REACH, ELBOW_REACH, WRIST,
        ELBOW; for other arms OUTER_REACH (:func:`reach_sphere`) only.

    Raises:
        ValueError: bad arguments, or a band on an arm without the UR structure.
    """
    lo, hi = _check_rail(rail)
    for name, value in (("wrist", wrist), ("elbow", elbow)):
        if not (math.isfinite(value) and 0.0 <= value < math.pi / 2):
            raise ValueError(f"{name} must be an angle in [0, pi/2) [rad], got {value!r}")
    if not (math.isfinite(reach_margin) and reach_margin >= 0.0):
        raise ValueError(f"reach_margin must be >= 0 [m], got {reach_margin!r}")
    if robot.analytic is None:
        if wrist > 0.0 or elbow > 0.0:
            raise ValueError(f"the wrist and elbow bands need the UR kinematic structure, which '{robot.name}' "
                             "does not have")
        return _sphere_intervals(robot, flange_world, lo, hi)
    if branch is None:
        raise ValueError("a UR arm needs the branch (0..7) of its taught configuration")
    geom = arm_geometry(robot, flange_world, branch)
    kin = geom.kin
    m = geom.samples
    breaks = [_hole(geom, kin.d4 + reach_margin)]
    if hole_only:
        radius = kin.d4 + reach_margin
        lower, upper, causes = _pieces_to_intervals(
            breaks[0], lo, hi, lambda x: _classify(geom, x, radius, None, None, shoulder_only=True),
            [ArmCause.SHOULDER_REACH])
        return ArmIntervals(lower, upper, causes, (lo, hi), geom)
    hole = _hole(geom, kin.d4) if reach_margin > 0.0 else breaks[0]
    flat = np.abs(geom.tool_axis[:, 2]) < WRIST_CUT
    extreme = None
    if flat.any():  # D² may jump at a wrist singularity
        extreme = np.where(flat[:, None], _wrist_crossings(geom, 1.0, extremes=True), np.nan)
        breaks.append(extreme)
    breaks += [_elbow_roots(geom, k, lo, hi, hole, extreme) for k in elbow_thresholds(kin, 0.0)]
    wrist_cos = math.cos(wrist) if wrist > 0.0 else None
    bands = elbow_thresholds(kin, elbow) if elbow > 0.0 else None
    if wrist_cos is not None:
        breaks.append(_wrist_crossings(geom, wrist_cos))
    if bands is not None:
        breaks += [_elbow_roots(geom, k, lo, hi, hole, extreme) for k in bands]
    points = np.concatenate([b.reshape(m, -1) for b in breaks], axis=1)
    lower, upper, causes = _pieces_to_intervals(
        points, lo, hi, lambda x: _classify(geom, x, kin.d4 + reach_margin, wrist_cos, bands),
        [ArmCause.SHOULDER_REACH, ArmCause.ELBOW_REACH, ArmCause.WRIST, ArmCause.ELBOW])
    return ArmIntervals(lower, upper, causes, (lo, hi), geom)


def classify(intervals: ArmIntervals, x: np.ndarray, wrist: float = 0.0, elbow: float = 0.0,
             reach_margin: float = 0.0) -> np.ndarray:
    """Cause codes of cart positions ``x`` (M, P) [m] at the samples of ``intervals`` (UR arms): 0
    admissible, 1 the inner reach hole (d4 + ``reach_margin``), 2 beyond the elbow's reach, 3 the
    wrist band, 4 the elbow band (bands [rad] as :func:`forbidden_intervals`; 0: off), the first
    failed condition first."""
    geom = intervals.geometry
    if geom is None:
        raise ValueError("the cause codes need the UR kinematic structure")
    wrist_cos = math.cos(wrist) if wrist > 0.0 else None
    bands = elbow_thresholds(geom.kin, elbow) if elbow > 0.0 else None
    return _classify(geom, np.asarray(x, dtype=float), geom.kin.d4 + reach_margin, wrist_cos, bands)


def _classify(geom: ArmGeometry, x: np.ndarray, radius: float, wrist_cos: float | None,
              bands: tuple[float, float] | None, shoulder_only: bool = False) -> np.ndarray:
    """Cause codes (:data:`_CODES`) of cart positions ``x`` (M, P) [m], first failed condition first.

    ``radius``: the shoulder reach radius d4 + margin [m]; ``wrist_cos``: cos(wrist) or None
    (off); ``bands``: the elbow band's (K_hi, K_lo) [m²] or None (off). Where
    ``|D - |v|| <= d5`` already decides a comparison of D² with a threshold, D² is not computed.
    ``shoulder_only``: the reach hole alone (1 inside it, else 0).
    """
    # computed on xᵀ (P, M), so that every operation runs along the samples
    xt = np.ascontiguousarray(np.asarray(x, dtype=float).T)
    kin = geom.kin
    w, u = geom.wrist_centre, geom.rail_direction
    mu2 = u[0] ** 2 + u[1] ** 2
    bq = w[:, 0] * u[0] + w[:, 1] * u[1]
    cq = w[:, 0] ** 2 + w[:, 1] ** 2
    shoulder = mu2 * xt * xt - 2.0 * bq * xt + cq < radius ** 2
    if shoulder_only:
        return np.ascontiguousarray(shoulder.astype(np.int8).T)
    centre, kappa = geom.reach_frame
    v = np.sqrt(np.maximum((xt - centre) ** 2 + kappa, 0.0))
    d2_lo, d2_hi = np.maximum(v - kin.d5, 0.0) ** 2, (v + kin.d5) ** 2  # bounds on D²
    thresholds = elbow_thresholds(kin, 0.0) + (() if bands is None else bands)
    open_ = [(d2_lo <= k) & (d2_hi >= k) for k in thresholds]  # the bounds do not decide
    need = ~shoulder & (np.logical_or.reduce(open_) if wrist_cos is None else True)
    d2 = np.full(xt.shape, np.nan)  # exact D² where needed (NaN compares False)
    c5 = np.zeros(xt.shape)
    if need.sum() > 0.5 * need.size:  # most points: all of them at once
        st = geom._state(xt, _ALONG)
        d2, c5 = np.where(need, st["d2"], np.nan), st["c5"]
    elif need.any():
        _, rows = np.nonzero(need)
        st = geom._state(xt[need], rows)
        d2[need], c5[need] = st["d2"], st["c5"]
    with np.errstate(invalid="ignore"):
        above = [(d2_lo > k) | (o & (d2 > k)) for k, o in zip(thresholds, open_)]  # D² > k
        below = [(d2_hi < k) | (o & (d2 < k)) for k, o in zip(thresholds, open_)]  # D² < k
        reach = ~shoulder & (above[0] | below[1] | (need & np.isnan(d2)))  # NaN: an exact wrist singularity
        free = ~shoulder & ~reach
        band_w = free & (np.abs(c5) > wrist_cos) if wrist_cos is not None else np.zeros(xt.shape, dtype=bool)
        band_e = free & ~band_w & (above[2] | below[3]) if bands is not None else np.zeros(xt.shape, dtype=bool)
    codes = np.select([shoulder, reach, band_w, band_e], [1, 2, 3, 4], 0).astype(np.int8)
    return np.ascontiguousarray(codes.T)


def _check_rail(rail) -> tuple[float, float]:
    if rail is None:
        return -math.inf, math.inf
    lo, hi = (float(v) for v in rail)
    if not (lo < hi) or math.isnan(lo) or math.isnan(hi):
        raise ValueError(f"rail must be (lower, upper) with lower < upper [m], got {rail!r}")
    return lo, hi


def _hole(geom: ArmGeometry, radius: float) -> np.ndarray:
    """(M, 2): the cart interval where the wrist centre is within ``radius`` [m] of joint 1's axis."""
    w, u = geom.wrist_centre, geom.rail_direction
    mu2 = u[0] ** 2 + u[1] ** 2
    b = w[:, 0] * u[0] + w[:, 1] * u[1]
    c = w[:, 0] ** 2 + w[:, 1] ** 2 - radius ** 2
    disc = b * b - mu2 * c
    with np.errstate(invalid="ignore"):
        half = np.sqrt(np.where(disc > 0.0, disc, np.nan))
    return np.stack([(b - half) / mu2, (b + half) / mu2], axis=1)


def _wrist_crossings(geom: ArmGeometry, cos_band: float, extremes: bool = False) -> np.ndarray:
    """(M, 4): the cart positions where |cos q5| = ``cos_band`` (on one shoulder branch or the other).

    ``cos q5 = ρ sin(q1 - ψ)``; the band's q1 ends ``ψ + (β, π - β, π + β, -β)``, β =
    asin(cos_band / ρ), each give one cart position x(θ) (NaN when ρ <= cos_band).
    ``extremes``: instead (M, 2), where |cos q5| is largest (q1 = ψ ± π/2, the wrist
    singularities when z6 is horizontal).
    """
    h, w, u = geom.tool_axis, geom.wrist_centre, geom.rail_direction
    rho = np.hypot(h[:, 0], h[:, 1])
    psi = np.arctan2(h[:, 1], h[:, 0])
    with np.errstate(invalid="ignore", divide="ignore"):
        if extremes:
            theta = psi[:, None] + np.array([0.5 * np.pi, -0.5 * np.pi])[None, :]
        else:
            beta = np.arcsin(np.where(rho > cos_band, cos_band / rho, np.nan))
            theta = psi[:, None] + np.stack([beta, np.pi - beta, np.pi + beta, -beta], axis=1)
        s, c = np.sin(theta), np.cos(theta)
        return ((w[:, 0:1] * s - w[:, 1:2] * c) - geom.kin.d4) / (u[0] * s - u[1] * c)


# -- elbow roots -------------------------------------------------------------------------


def _elbow_roots(geom: ArmGeometry, k: float, lo: float, hi: float, hole: np.ndarray,
                 extreme: np.ndarray | None) -> np.ndarray:
    """(M, n): every cart position on the rail where the branch's D² equals ``k`` [m²] (NaN-padded).

    ``hole`` (M, 2) is the cart interval where the wrist centre is within d4 of joint 1's
    axis, ``extreme`` (M, 2) the cart positions where |cos q5| is largest for near-horizontal
    tools (else NaN), or None. The result may hold extra positions (roots of other
    branches, clusters); it never misses one of this branch.
    """
    kin = geom.kin
    m = geom.samples
    centre, kappa = geom.reach_frame
    root_k = math.sqrt(k)
    inner = max(root_k - kin.d5 - ZONE_SLACK, 0.0) ** 2
    outer = (root_k + kin.d5 + ZONE_SLACK) ** 2
    with np.errstate(invalid="ignore"):
        far = np.sqrt(np.where(outer - kappa > 0.0, outer - kappa, np.nan))
        near = np.sqrt(np.clip(inner - kappa, 0.0, None))
        joined = near == 0.0  # the zone holds x*: one piece
        za = np.maximum(np.stack([centre - far, np.where(joined, np.nan, centre + near)], axis=1), lo)
        zb = np.minimum(np.stack([np.where(joined, centre + far, centre - near), centre + far], axis=1), hi)
        some = np.flatnonzero(np.any(za < zb, axis=1))
    if not len(some):  # no zone meets the rail: no root on it
        return np.empty((m, 0))
    # the zone pieces [x* - far, x* - near] and [x* + near, x* + far] on the rail, less the hole
    # where the branch has no q1 (g is undefined there), cut at the wrist's extremes (near a
    # wrist singularity g changes fast and the two wrist branches' roots nearly coincide)
    za, zb, hs = za[some], zb[some], hole[some]
    parts = [za, zb, hs] + ([] if extreme is None else [extreme[some]])
    cuts = np.sort(np.concatenate(parts, axis=1), axis=1)
    a, b = cuts[:, :-1], cuts[:, 1:]
    mid = 0.5 * (a + b)
    with np.errstate(invalid="ignore"):
        in_zone = ((mid > za[:, :1]) & (mid < zb[:, :1])) | ((mid > za[:, 1:]) & (mid < zb[:, 1:]))
        in_hole = (mid > hs[:, :1]) & (mid < hs[:, 1:])
        rows, cols = np.nonzero(in_zone & ~in_hole & (a < b))
    out = np.full((m, a.shape[1]), np.nan)
    if not len(rows):
        return out
    a, b = a[rows, cols], b[rows, cols]
    rows = some[rows]
    h0 = np.where(np.isnan(hole[:, 0]), np.inf, hole[:, 0])
    h1 = np.where(np.isnan(hole[:, 1]), np.inf, hole[:, 1])
    # a piece that ends on the hole's edge (vx = 0 there) can never pass the certificate
    edge = (a == h1[rows]) | (b == h0[rows])
    mono = np.zeros(len(rows), dtype=bool)
    test = np.flatnonzero(~edge)
    if len(test):
        mono[test] = _monotone(geom, rows[test], a[test], b[test], centre[rows[test]], kappa[rows[test]], outer)
    sel = np.flatnonzero(mono)
    if len(sel):
        nudge = END_NUDGE * (b[sel] - a[sel])
        pa, pb = a[sel] + nudge, b[sel] - nudge
        fa, fb = _f(geom, k, pa, rows[sel]), _f(geom, k, pb, rows[sel])
        change = np.sign(fa) * np.sign(fb) <= 0.0
        sel, pa, pb, fa, fb = sel[change], pa[change], pb[change], fa[change], fb[change]
        out[rows[sel], cols[sel]] = _regula_falsi(lambda x, i: _f(geom, k, x, rows[sel[i]]), pa, pb, fa, fb)
    hard = np.flatnonzero(~mono)
    if len(hard):
        parts = [_hard_brackets(geom, k, rows[hard[i:i + PIECE_CHUNK]], a[hard[i:i + PIECE_CHUNK]],
                                b[hard[i:i + PIECE_CHUNK]], offset=i) for i in range(0, len(hard), PIECE_CHUNK)]
        item, xa, xb, fa, fb, cluster = (np.concatenate([part[j] for part in parts]) for j in range(6))
        r = rows[hard][item.astype(int)]
        unknown = np.flatnonzero(np.isnan(fa) & ~cluster)
        if len(unknown):  # brackets from subdivision: is the root this branch's?
            fa[unknown], fb[unknown] = _f(geom, k, xa[unknown], r[unknown]), _f(geom, k, xb[unknown], r[unknown])
        x = np.where(cluster, 0.5 * (xa + xb), np.nan)
        sel = np.flatnonzero(~cluster & (np.sign(fa) * np.sign(fb) <= 0.0))
        if len(sel):
            x[sel] = _regula_falsi(lambda z, i: _f(geom, k, z, r[sel[i]]), xa[sel], xb[sel], fa[sel], fb[sel])
        keep = np.isfinite(x)
        r, x = r[keep], x[keep]
        if len(r):  # one column per root of a sample
            order = np.argsort(r, kind="stable")
            r, x = r[order], x[order]
            first = np.searchsorted(r, r)
            rank = np.arange(len(r)) - first
            extra = np.full((m, int(rank.max()) + 1), np.nan)
            extra[r, rank] = x
            out = np.concatenate([out, extra], axis=1)
    return out


def _f(geom: ArmGeometry, k: float, x: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """``|sin q5| (D² - k)`` [m²] of the branch at cart positions ``x`` of samples ``rows``: the sign
    and the roots of D² - k, without the division by |sin q5|."""
    st = geom._state(x, rows, edge=True)
    return st["s5"] * (st["a0"] - k) + 2.0 * geom.kin.d5 * geom.wrist_sign * st["t"]


def _monotone(geom: ArmGeometry, rows: np.ndarray, a: np.ndarray, b: np.ndarray, centre: np.ndarray,
              kappa: np.ndarray, outer: float) -> np.ndarray:
    """True where g = D² - K is provably strictly monotone on the piece [a, b] of sample ``rows``.

    ``g' = 2 (x - x*) - 2 d5 ν'`` with ``ν = v . z4`` and ``|ν'| <= |v'| + |v| |z4'|``;
    ``|vx'| <= μ r / |vx|`` (μ = |u_xy|), ``|v_y'| = |u_z|``, ``|q1'| = |u . z1| / |vx|
    <= μ / |vx|``, ``|dz4/dq1| = |z6_z cos q5| / sin²q5 <= |z6_z| ρ / sin²q5``. With r, |vx|,
    |v| and sin²q5 bounded over the piece (r² is a quadratic in x; q1 moves
    monotonically, over less than pi, so sin²q5 is bounded by its ends unless the arc
    between them holds a wrist singularity), ``min |x - x*| > d5 B`` is the certificate.
    """
    kin = geom.kin
    w, h, u = geom.wrist_centre[rows], geom.tool_axis[rows], geom.rail_direction
    mu2 = u[0] ** 2 + u[1] ** 2
    mu = math.sqrt(mu2)
    with np.errstate(invalid="ignore", divide="ignore"):
        bq = w[:, 0] * u[0] + w[:, 1] * u[1]  # r(x)² = mu2 x² - 2 bq x + cq
        cq = w[:, 0] ** 2 + w[:, 1] ** 2

        def r2(x):
            return mu2 * x * x - 2.0 * bq * x + cq

        vertex = bq / mu2
        r2_max = np.maximum(r2(a), r2(b))
        r2_min = np.where((vertex > a) & (vertex < b), cq - bq * bq / mu2, np.minimum(r2(a), r2(b)))
        vx_min = np.sqrt(np.maximum(r2_min - kin.d4 ** 2, 0.0))
        d_min = np.where((centre > a) & (centre < b), 0.0, np.minimum(np.abs(a - centre), np.abs(b - centre)))
        v_max = np.sqrt(np.minimum(np.maximum((a - centre) ** 2, (b - centre) ** 2) + kappa, outer))
        bound = mu * np.sqrt(r2_max) / vx_min + abs(u[2])  # |v'|; the wrist's term follows
        out = d_min > kin.d5 * bound * (1.0 + 1e-9) + 1e-12
        i = np.flatnonzero(out)
        if not len(i):
            return out
        sa, sb = geom._state(a[i], rows[i], edge=True), geom._state(b[i], rows[i], edge=True)
        s5_min2 = np.minimum(sa["s5"], sb["s5"]) ** 2
        qa = np.arctan2(sa["s1"], sa["c1"])
        span = wrap_angle(np.arctan2(sb["s1"], sb["c1"]) - qa)
        h = h[i]
        psi = np.arctan2(h[:, 1], h[:, 0])
        for singular in (psi + 0.5 * np.pi, psi - 0.5 * np.pi):
            off = wrap_angle(singular - qa)
            holds = np.where(span >= 0.0, (off >= 0.0) & (off <= span), (off <= 0.0) & (off >= span))
            s5_min2 = np.where(holds, h[:, 2] ** 2, s5_min2)
        rho = np.hypot(h[:, 0], h[:, 1])
        turn = np.abs(h[:, 2]) * rho / s5_min2  # bound on |dz4/dq1|
        bound = bound[i] + v_max[i] * turn * mu / vx_min[i]
        out[i] = d_min[i] > kin.d5 * bound * (1.0 + 1e-9) + 1e-12
        return out


def _regula_falsi(f, a: np.ndarray, b: np.ndarray, fa: np.ndarray, fb: np.ndarray) -> np.ndarray:
    """Roots of ``f(x, idx)`` bracketed by [a, b] (``fa fb <= 0``), vectorised.

    Regula falsi with the Anderson-Björck weight (the Illinois method with a better
    factor): every iterate keeps a sign change inside the bracket. A root is done when
    the bracket is narrower than :data:`ROOT_TOLERANCE`, when an iterate hits f = 0, or
    when a step moves less than :data:`ROOT_STEP` (the convergence is superlinear, so the
    error is then far below the step).
    """
    a, b, fa, fb = (np.array(v, dtype=float) for v in (a, b, fa, fb))
    done = (fa == 0.0) | (fb == 0.0) | (np.abs(b - a) <= ROOT_TOLERANCE)
    b = np.where(fa == 0.0, a, b)
    active = np.flatnonzero(~done)
    for _ in range(ROOT_ITERATIONS):
        if not len(active):
            break
        aa, bb, fa_, fb_ = a[active], b[active], fa[active], fb[active]
        x = (aa * fb_ - bb * fa_) / (fb_ - fa_)
        x = np.where((x > np.minimum(aa, bb)) & (x < np.maximum(aa, bb)), x, 0.5 * (aa + bb))
        fx = f(x, active)
        flip = np.sign(fx) * np.sign(fb_) < 0.0
        with np.errstate(invalid="ignore", divide="ignore"):
            weight = 1.0 - fx / fb_
        weight = np.where(weight > 0.0, weight, 0.5)
        a[active] = np.where(flip, bb, aa)
        fa[active] = np.where(flip, fb_, weight * fa_)
        step = np.abs(x - bb)
        b[active] = x
        fb[active] = fx
        finished = (fx == 0.0) | (step <= ROOT_STEP) | (np.abs(x - a[active]) <= ROOT_TOLERANCE)
        active = active[~finished]
    return b


def _hard_brackets(geom: ArmGeometry, k: float, rows: np.ndarray, a: np.ndarray, b: np.ndarray, offset: int = 0):
    """Brackets [m] holding every root of the branch's g = D² - k on pieces [a, b] of samples ``rows``.

    On a piece (outside the hole, on one shoulder branch) q1 moves monotonically over an
    arc of less than pi, and x(q1) is one-to-one. There ``P(q1) = (u . z1)⁴ f₊ f₋``
    (:func:`_node_values`) is a trigonometric polynomial of degree 6 whose roots in the arc
    are those of the two wrist branches' ``f_σ = |sin q5| g_σ``; with ``q1 = θm + 2 atan t``
    it is ``(1 + t²)⁻⁶`` times a polynomial of degree 12 in t. Its Bernstein coefficients
    bound the number of its roots in the arc (Descartes' rule); each sign change of an
    f between consecutive nodes holds at least one root. Where the two counts agree, every
    root is alone in its node interval, and the sign changes of this branch's f are the
    brackets. Elsewhere the roots of P are isolated by subdivision (:func:`_isolate`).

    Returns:
        ``(item, xa, xb, fa, fb, cluster)``: per bracket its piece (counted from ``offset``),
        its ends [m], this branch's f there (NaN for brackets from subdivision, which may
        hold the other wrist branch's roots), and whether it is a cluster (:func:`_isolate`).
    """
    tau, theta_m, scale, p, f = _node_values(geom, k, rows, a, b)
    coef = np.einsum("nj,kj->nk", p, _FROM_VALUES)
    bound = _variation_bound(coef)
    fneg = f < 0.0
    flips = fneg[..., 1:] != fneg[..., :-1]  # (2, n, nodes - 1)
    agree = np.count_nonzero(flips, axis=(0, 2)) == bound
    ours = 0 if geom.wrist_sign > 0 else 1
    item, j = np.nonzero(flips[ours] & agree[:, None])
    ends = []
    for col in (j, j + 1):  # the bracket's ends: x(q1) and this branch's f there
        t = tau[item] * _XI[col]
        ends += [_cart_at(geom, rows[item], theta_m[item] + 2.0 * np.arctan(t)), f[ours, item, col] / scale[item, col]]
    parts = [(item, ends[0], ends[2], ends[1], ends[3], np.zeros(len(item), dtype=bool))]
    bad = np.flatnonzero(~agree)
    if len(bad):
        it, ta, tb, cluster = _isolate(coef[bad], -tau[bad], tau[bad])
        it = bad[it.astype(int)]
        nudge = END_NUDGE * (tb - ta)  # off the ends, which may sit on a wrist singularity
        xa, xb = (_cart_at(geom, rows[it], theta_m[it] + 2.0 * np.arctan(v)) for v in (ta + nudge, tb - nudge))
        nan = np.full(len(it), np.nan)
        parts.append((it, np.minimum(xa, xb), np.maximum(xa, xb), nan, nan, cluster.astype(bool)))
    out = tuple(np.concatenate([part[i] for part in parts]) for i in range(6))
    return (out[0] + offset,) + out[1:]


def _variation_bound(coef: np.ndarray) -> np.ndarray:
    """Per row, an upper bound on the sign changes of the exact coefficients: the changes among
    those above 1e-10 of the row's largest, plus two for each coefficient below (its sign is
    not trusted)."""
    neg = coef < 0.0
    changes = np.count_nonzero(neg[:, 1:] != neg[:, :-1], axis=1)
    scale = np.max(np.abs(coef), axis=1, keepdims=True)
    tiny = np.abs(coef) <= 1e-10 * scale
    rows = np.flatnonzero(tiny.any(axis=1))
    if len(rows):
        sub, small = coef[rows], tiny[rows]
        idx = np.where(~small, np.arange(coef.shape[1])[None, :], 0)
        last = np.maximum.accumulate(idx, axis=1)
        filled = np.take_along_axis(np.where(small, 0.0, np.sign(sub)), last, axis=1)
        changes[rows] = (np.count_nonzero(filled[:, 1:] * filled[:, :-1] < 0.0, axis=1)
                         + 2 * np.count_nonzero(small, axis=1))
    return changes


def _cart_at(geom: ArmGeometry, rows: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """x(q1) [m]: the cart position at which joint 1 is at ``theta`` [rad] (``W . z1 = d4``)."""
    w, u = geom.wrist_centre[rows], geom.rail_direction
    s, c = np.sin(theta), np.cos(theta)
    return ((w[:, 0] * s - w[:, 1] * c) - geom.kin.d4) / (u[0] * s - u[1] * c)


def _node_values(geom: ArmGeometry, k: float, rows: np.ndarray, a: np.ndarray, b: np.ndarray):
    """On the q1 arc of each piece [a, b], at the nodes ``t = τ ξ`` (:data:`_XI`) of
    ``q1 = θm + 2 atan t``: τ and θm [rad] (n,), the positive factor ``c = (u . z1)² (1 + t²)³``
    (n, 13), the polynomial ``P (1 + t²)⁶`` and ``c f_σ`` (2, n, 13) for σ = +1, -1, with
    ``f_σ = A |sin q5| + 2 d5 σ T`` the sign and roots of D² - k.

    With ``x1 = (cos q1, sin q1, 0)``, ``z1 = (sin q1, -cos q1, 0)`` and the cart at x(q1)
    (:func:`_cart_at`): ``vx = W . x1``, ``v_y = W_z - d1``, ``A = vx² + v_y² + d5² - k`` and
    ``T = vx z6_z - v_y (z6 . x1)``. The forms ``Lvx = vx (u . z1)``, ``Lvy = v_y (u . z1)``,
    ``Lzx = z6 . x1`` and ``Ls = u . z1`` are linear in (cos q1, sin q1, 1), so with
    ``E = Lvx² + Lvy² + (d5² - k) Ls²`` and ``S = √(Lzx² + z6_z²)`` (= |sin q5|),
    ``Ls² f_σ = E S + 2 d5 σ Ls (z6_z Lvx - Lvy Lzx)`` and ``P = Ls⁴ f₊ f₋`` is a trigonometric
    polynomial of degree 6. Each form times ``1 + t²`` is a quadratic in t; P is evaluated as
    the product (no cancellation).
    """
    kin = geom.kin
    qa = geom._q1(a, rows)
    span = wrap_angle(geom._q1(b, rows) - qa)
    theta_m = qa + 0.5 * span
    tau = np.tan(0.25 * span)
    cm, sm = np.cos(theta_m), np.sin(theta_m)
    w, h, u = geom.wrist_centre[rows], geom.tool_axis[rows], geom.rail_direction
    vz = w[:, 2] - kin.d1
    n = len(rows)
    tau2 = tau * tau
    coef = np.empty((5, n, 3))  # (a cos q1 + b sin q1 + k) (1 + t²) = c0 + c1 ξ + c2 ξ², t = τ ξ
    for i, (ca, cb, ck) in enumerate(((kin.d4 * u[0], kin.d4 * u[1], w[:, 1] * u[0] - w[:, 0] * u[1]),
                                      (u[2] * w[:, 1] - vz * u[1], vz * u[0] - u[2] * w[:, 0], u[2] * kin.d4),
                                      (h[:, 0], h[:, 1], 0.0), (-u[1], u[0], 0.0), (0.0, 0.0, 1.0))):
        ra, rb = ca * cm + cb * sm, cb * cm - ca * sm  # in q1 - θm
        coef[i, :, 0] = ck + ra
        coef[i, :, 1] = 2.0 * rb * tau
        coef[i, :, 2] = (ck - ra) * tau2
    lvx, lvy, lzx, ls, q = np.einsum("fnj,jk->fnk", coef, _POWERS)
    hz = h[:, 2:3]
    e = lvx * lvx + lvy * lvy + (kin.d5 ** 2 - k) * (ls * ls)
    es = e * np.sqrt(lzx * lzx + (hz * hz) * (q * q))
    term = (2.0 * kin.d5) * ls * (hz * q * lvx - lvy * lzx)
    f = np.stack([es + term, es - term])
    return tau, theta_m, ls * ls * q, f[0] * f[1], f


def _bernstein_tables(n: int):
    """Nodes on [0, 1] (Chebyshev extrema, the ends moved in by :data:`END_NUDGE`), the map from
    values there to Bernstein coefficients of degree n, and the de Casteljau maps to the
    coefficients of the two halves."""
    nodes = 0.5 - 0.5 * np.cos(np.arange(n + 1) * np.pi / n)
    nodes[0], nodes[-1] = END_NUDGE, 1.0 - END_NUDGE
    basis = np.array([[math.comb(n, j) * t ** j * (1.0 - t) ** (n - j) for j in range(n + 1)] for t in nodes])
    left = np.zeros((n + 1, n + 1))
    right = np.zeros((n + 1, n + 1))
    for i in range(n + 1):
        for j in range(i + 1):
            left[i, j] = math.comb(i, j) / 2.0 ** i
        for j in range(i, n + 1):
            right[i, j] = math.comb(n - i, j - i) / 2.0 ** (n - i)
    return nodes, np.linalg.inv(basis), left, right


#: Degree of the elbow polynomial in t (:func:`_node_values`) and its Bernstein tables; its
#: nodes ν in [0, 1] and ξ = 2ν - 1 in [-1, 1].
_DEGREE = 12
_NODES, _FROM_VALUES, _LEFT_HALF, _RIGHT_HALF = _bernstein_tables(_DEGREE)
_XI = 2.0 * _NODES - 1.0
_POWERS = np.stack([np.ones_like(_XI), _XI, _XI * _XI])


def _isolate(coef: np.ndarray, a: np.ndarray, b: np.ndarray):
    """Isolating intervals of the real roots of Bernstein polynomials ``coef`` (n, d+1) over [a, b] (parameter).

    Descartes' rule for the Bernstein basis: a polynomial has at most as many roots in the
    interval as its coefficients have sign changes (and the same parity). Intervals with
    none are dropped, with one kept, with more split in two (de Casteljau) until their
    width is below :data:`ROOT_TOLERANCE`, where they are kept as a cluster. A zero
    coefficient counts as positive, which can only add sign changes.

    Returns:
        ``(item, ta, tb, cluster)``: per interval the index of its polynomial, its ends (in the
        parameter) and whether it is a cluster (may hold several roots) rather than isolating one.
    """
    item = np.arange(len(coef))
    lo, hi = a.astype(float).copy(), b.astype(float).copy()
    found: tuple[list[np.ndarray], ...] = ([], [], [], [])
    while len(item):
        neg = coef < 0.0
        changes = np.count_nonzero(neg[:, 1:] != neg[:, :-1], axis=1)
        tiny = np.abs(hi - lo) <= ROOT_TOLERANCE
        keep = (changes == 1) | ((changes > 1) & tiny)
        for bucket, value in zip(found, (item[keep], lo[keep], hi[keep], (changes > 1)[keep])):
            bucket.append(value)
        split = (changes > 1) & ~tiny
        item, lo, hi, coef = item[split], lo[split], hi[split], coef[split]
        mid = 0.5 * (lo + hi)
        item = np.concatenate([item, item])
        lo, hi = np.concatenate([lo, mid]), np.concatenate([mid, hi])
        coef = np.concatenate([coef @ _LEFT_HALF.T, coef @ _RIGHT_HALF.T])
    return tuple(np.concatenate(bucket) if bucket else np.zeros(0) for bucket in found)


# -- from breakpoints to intervals ---------------------------------------------------------


def _pieces_to_intervals(points: np.ndarray, lo: float, hi: float, classify, causes: list[ArmCause]):
    """Intervals per cause from candidate breakpoints (M, n) [m] and a piece classifier.

    The breakpoints on the rail cut it into pieces; ``classify(x)`` takes one interior point
    per piece (M, P) and returns the cause code (:data:`_CODES`, 0 for none) of each piece.
    Runs of pieces of one cause are one interval; a run that starts (ends) at the rail's
    end starts at -inf (ends at +inf).
    """
    m = len(points)
    with np.errstate(invalid="ignore"):
        pts = np.where((points > lo) & (points < hi), points, np.nan)
        if pts.shape[1] == 2:  # the common case (the hole's ends): order without a sort
            a, b = pts[:, 0], pts[:, 1]
            pts = np.stack([np.fmin(a, b), np.where(np.isnan(a) | np.isnan(b), np.nan, np.fmax(a, b))], axis=1)
        else:
            pts = np.sort(pts, axis=1)
        if pts.shape[1] > 1:  # breakpoints closer than BREAK_TOLERANCE are one
            dup = pts[:, 1:] - pts[:, :-1] <= BREAK_TOLERANCE
            if dup.any():
                pts[:, 1:][dup] = np.nan
                pts = np.sort(pts, axis=1)
    # the breakpoints and pieces as rows ((n + 1, M) for pieces), so that every step runs along the samples
    pts = np.ascontiguousarray(pts.T)
    count = np.count_nonzero(np.isfinite(pts), axis=0)
    n = int(count.max(initial=0))
    pts = pts[:n]
    j = np.arange(n + 1)[:, None]
    last = j == count[None, :]
    valid = j <= count[None, :]
    left = np.empty((n + 1, m))
    left[0], left[1:] = lo, pts
    right = np.empty((n + 1, m))
    right[:n], right[n] = pts, hi
    right[last] = hi
    with np.errstate(invalid="ignore"):
        probe = 0.5 * (left + right)
        if not math.isfinite(lo) or not math.isfinite(hi):
            probe = np.where(np.isinf(left), np.where(np.isinf(right), 0.0, right - 1.0),
                             np.where(np.isinf(right), left + 1.0, probe))
    code = np.where(valid, classify(np.where(valid, probe, 0.0).T).T, 0)
    # a sliver (e.g. between a wrist singularity and a root of D² - K next to it) takes its left
    # neighbour's cause, so that it neither makes an interval nor splits one
    sliver = valid & (right - left <= SLIVER)
    sliver[0] = False
    for col in np.flatnonzero(sliver.any(axis=1)):
        code[col] = np.where(sliver[col], code[col - 1], code[col])
    prev = np.zeros_like(code)
    prev[1:] = code[:-1]
    nxt = np.zeros_like(code)
    nxt[:-1] = code[1:]
    rs, cs = np.nonzero(((code > 0) & (code != prev)).T)  # run starts, sample by sample, left to right
    re, ce = np.nonzero(((code > 0) & (code != nxt)).T)  # their ends, in the same order
    kind = code[cs, rs]
    lower = np.where(cs == 0, -math.inf, left[cs, rs])
    upper = np.where(ce == count[re], math.inf, right[ce, re])
    lowers, uppers, labels = [], [], []
    for cause in causes:
        sel = np.flatnonzero(kind == _CODES[cause])
        r = rs[sel]
        rank = np.arange(len(r)) - np.searchsorted(r, r)
        width = int(rank.max(initial=-1)) + 1
        lo_c = np.full((m, width), np.nan)
        hi_c = np.full((m, width), np.nan)
        lo_c[r, rank], hi_c[r, rank] = lower[sel], upper[sel]
        lowers.append(lo_c)
        uppers.append(hi_c)
        labels += [cause] * width
    return np.concatenate(lowers, axis=1), np.concatenate(uppers, axis=1), tuple(labels)


# -- arms without the UR structure -------------------------------------------------------------


@dataclass(frozen=True)
class ReachSphere:
    """A ball in the arm base that holds the flange origin at every configuration.

    Attributes:
        centre: Joint 1's origin in the arm base [m], (3,).
        radius: Sum of the lengths of the placements from joint 2 to the flange frame, plus
            the travel of any prismatic joint [m] (inf when a joint type is not understood).
    """

    centre: np.ndarray
    radius: float


def reach_sphere(robot: Robot) -> ReachSphere:
    """The outer reach ball of ``robot``'s flange around joint 1's origin.

    The flange origin is ``o1 + R1 (t2 + R2 (t3 + ... + R6 t_f))`` with ``t_j`` the placement
    of joint j in its parent joint and ``t_f`` the flange frame's placement in its joint;
    rotations keep lengths, so ``|P - o1| <= |t2| + ... + |t6| + |t_f|`` (a prismatic joint
    adds its largest travel). Sound for any arm, tight when the links are stretched in one
    line.
    """
    model = robot.model
    frame = model.frames[robot.flange_id]
    radius = float(np.linalg.norm(frame.placement.translation))
    joint = int(frame.parentJoint)
    while joint > 1:
        kind = model.joints[joint].shortname()
        radius += float(np.linalg.norm(model.jointPlacements[joint].translation))
        if kind.startswith("JointModelP"):
            idx = model.joints[joint].idx_q
            radius += max(abs(float(model.lowerPositionLimit[idx])), abs(float(model.upperPositionLimit[idx])))
        elif not kind.startswith("JointModelR"):
            radius = math.inf
        joint = int(model.parents[joint])
    if joint == 1 and not model.joints[1].shortname().startswith(("JointModelR", "JointModelP")):
        radius = math.inf
    centre = model.jointPlacements[1].translation.copy() if joint == 1 else np.zeros(3)
    return ReachSphere(centre, radius)


def _sphere_intervals(robot: Robot, flange_world, lo: float, hi: float) -> ArmIntervals:
    """Rays of cart positions that put the flange outside :func:`reach_sphere` (OUTER_REACH)."""
    poses = np.asarray(flange_world, dtype=float)
    if poses.ndim != 3 or poses.shape[1:] != (4, 4) or not np.all(np.isfinite(poses)):
        raise ValueError(f"flange poses must be finite and of shape (M, 4, 4), got {poses.shape}")
    sphere = reach_sphere(robot)
    m = len(poses)
    lower = np.full((m, 2), np.nan)
    upper = np.full((m, 2), np.nan)
    if math.isfinite(sphere.radius):
        centre = robot.mount.act(sphere.centre)  # world, cart at 0
        rel = poses[:, :3, 3] - centre
        h2 = sphere.radius ** 2 - rel[:, 1] ** 2 - rel[:, 2] ** 2
        with np.errstate(invalid="ignore"):
            half = np.sqrt(np.where(h2 >= 0.0, h2, np.nan))
        a, b = rel[:, 0] - half, rel[:, 0] + half  # the reachable cart positions [a, b]
        nowhere = h2 < 0.0
        lower[:, 0], upper[:, 0] = -math.inf, np.where(nowhere, math.inf, a)
        lower[:, 1], upper[:, 1] = b, math.inf
        # exact on the rail: ends beyond it become infinite, intervals that miss it vanish
        lower[:, 1] = np.where(lower[:, 1] <= lo, -math.inf, lower[:, 1])
        upper[:, 0] = np.where(upper[:, 0] >= hi, math.inf, upper[:, 0])
        miss0 = upper[:, 0] <= lo
        lower[miss0, 0] = upper[miss0, 0] = np.nan
        miss1 = nowhere | (lower[:, 1] >= hi)
        lower[miss1, 1] = upper[miss1, 1] = np.nan
    return ArmIntervals(lower, upper, (ArmCause.OUTER_REACH,) * 2, (lo, hi), None)
