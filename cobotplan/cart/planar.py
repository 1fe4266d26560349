r"""The corridor law with two cart axes: the base goes round the flange on the side the taught joints say.

The carriage moves in x and y; joint 1's axis moves with it. Think in ρ = P_xy - axis_xy,
the flange seen from the axis: ρ = centre(t) - c(t), c = (x, y) the carriage, centre(t)
the flange relative to the axis with the carriage at (0, 0). The law keeps

* ρ outside the disk of radius r_C + margin (the shoulder singularity) and, for UR arms,
  the wrist centre W = P - d6·z6 outside the disk of radius d4 round the axis (the reach
  hole, where the two shoulder branches meet: the arm cannot change branch without
  entering it);
* for UR arms, the wrist centre's distance r = |W_xy - axis_xy| within the disk where the elbow keeps within
  the arm's reach and out of its band (the elbow's span D from joint 2 to joint 4 at most a2 + a3 less
  :data:`.obstacles.REACH_MARGIN`, or the band's, on the stretched side), and beyond the disk where it does on
  the folded side (a larger hole); joint 1's angle out of the wrist band; see *The elbow* and *The wrist
  band* below;
* c inside the box of axis travel, which in ρ moves with the flange;
* each axis within its speed and acceleration limits; the taught carriage position at every
  waypoint; position and speed continuous across interior waypoints; rest where the flange
  rests (and at the program's ends when an axis has an acceleration limit) unless the limits
  admit no such law, exactly as the one-axis corridor (:mod:`.corridor`).

**Winding.** With one axis the base passes the flange below or above; with two it may go
round it any number of times. Joint 1 turns with ρ's angle (plus a term of |ρ| alone), so
the taught joint 1 at both ends fixes how many times. Seen from above, the base overtaking
a flange that moves to the right::

               n = -1: the other way round (joint 1 turns a further -2π)
             .- - - - - - - - - - - - - - - - - - -.
            '                                       '
     start o             .---.                       o end      o: the base
            '.          (  P  )  --> P moves        .'
              '- - - - - -`---'- - - - - - - - - - '
               n = 0: the direct way, ρ's angle turns by less than π

    unwrapped change of ρ's angle = wrap(θ_end - θ_start) + 2π n,
    n: the class whose joint-1 turn is the taught q1_end - q1_start.

:mod:`.winding` finds the classes the box allows (a programme over the free directions of
ρ and their lifts) and the directions a class keeps to. Joint 1's turn along a class is
measured, for UR arms, with the closed-form shoulder angle (:meth:`.arm.ArmGeometry.shoulder_angle`
with the base offset in x and y) on a path of that class; for other arms it is the flange's
azimuth about the axis. The class whose turn is the taught one is planned; if the box does
not allow it the finding is ``winding``, with the turns it does allow.

**Inside a class** the problem is convex but for the disks. Each disk row is replaced by its
tangent half-plane at the current iterate, u_k·ρ(t_k) >= R with u_k = ρ_k / |ρ_k| (every
point of that half-plane is truly outside the disk, and the iterate itself satisfies it), and
the QP (one C1 cubic Hermite spline per axis on the knots of :mod:`.corridor`, the unknowns
interleaved per knot so every row is a window of at most eight: :mod:`.spline`, :mod:`.qp`)
is solved again at the new iterate until the law moves less than :data:`CCP_TOLERANCE`
(the convex-concave procedure: the cost never rises, every iterate is admissible, and a
half-plane keeps ρ within 90° of its iterate's direction, so the class never changes). The
first iterate is a path of the class: the guide angle clipped into the class's directions,
at the distance of the linear law clipped into the admissible part of that ray.

**The elbow.** In the arm plane joint 2 sees the wrist centre at (s·t, W_z - d1), t = sqrt(r² - d4²), and
joint 4's axis d5 from it along a direction e that turns with joint 1 when the tool is not vertical.
:func:`.arm.span_bounds` bounds r, for every e joint 1 can give, so that D stays in the range
:func:`elbow_limits` asks for: r <= outer (a disk round W's xy, convex in c) and r >= inner (the outside of
one, which joins the reach hole's disk). They are sufficient conditions, exact for a vertical tool and some
millimetres to centimetres short of the true boundary for a tilted one (the check at the samples,
``_arm_check``, has the last word; where the bound finds no reach at all a sample is not steered, as on
the paper's line, whose wrist centre is 1.15 m above the shoulder with the tool tilted 26°, and the check
decides). Seen from above, in the carriage's plane::

             . - ~ ~ ~ - .        the carriage c inside the outer disk round W's xy (radius outer:
          .'      ___      '.     the elbow in reach, out of its band) and outside the hole round
         /      /     \      \    it (d4 and its margins, or the folded side's inner bound); the
        |      |   W   |    c |   rows: a polygon inside the outer disk, its vertices on the circle
         \      \ ___ /      /    at the angles :data:`FAN` (1° to 60°, finer near it) from the
          '.               .'     iterate's direction seen from W, closed by the cone of the two
             ' - ~ ~ ~ - '        outermost at W

The outer disk is convex, so its rows are an *inner* polygon: every vertex lies on the circle, so the
polygon lies in the disk, and the iterate lies on the segment from W to the vertex in its own direction, so
in the polygon. So every iterate keeps the elbow in reach (the first one, a path of the class clipped into
the disk along its rays, wherever that ray meets the disk), the previous iterate is feasible for the next
program and the cost never rises, as with the half-planes of the disks. A vertex at the iterate would stop
a law that rides the circle from sliding along it; the chords next to it are a degree long, so it can slide
(to within a degree of the circle's normal). Rows are added only where needed: at samples within
:data:`OUTER_BAND` of the circle at the iterate, and where a program's law leaves the disk (that law is not
accepted: the program is solved again with the polygon there too, at the same iterate). Where the whole box
lies in the disk there is nothing to add; where no carriage position in the box is within the disk, the
finding is ``reach`` (or ``elbow``) when the closed-form IK at the nearest one confirms it.

The bounds fall short of the truth for a tilted tool, so, as the one-axis corridor first plans with the
reach hole alone, the law is first planned without them and checked; the segments the check finds out of
reach or in a band (``reach``, ``elbow``, ``wrist``) are planned again with them and the wrist band's rows
(:func:`solve`). A program
the law plans without them keeps its law exactly.

Between constraint samples the law is checked by :func:`clearance_between`: per sub-interval
the exact distance of the chord of ρ from the axis less a bound on the path's bow (h²/8 times
a bound on |ρ̈|: the spline's acceleration is linear on a piece, the flange's is measured);
where it dips the rows keep more clearance and the law is solved again. The box holds on the
whole law (every piece's Bézier control points lie in it) and the speed and acceleration
limits on every piece (:mod:`.spline`). The elbow's bounds are proved between the samples by
:func:`elbow_between` (the chord of ρ_w, its bow, and each bound evaluated on the same grid), and the
outer rows or the hole's keep more margin where it dips.

**The wrist band** (|sin q5| >= sin(wrist)) is a condition on joint 1's angle alone: cos q5 = z6 · z1 =
h sin(q1 - ψ), so q1 - ψ must stay within β = asin(cos(wrist) / h) of 0 or π (:class:`WristBand`). The
carriage positions of one q1 = θ are a half-line tangent to the d4 circle round W (ρ_w · z1(θ) = d4,
s ρ_w · x1(θ) >= 0), and within the half-plane s ρ_w · x1(θ) >= 0 its line separates the angles below θ
from those above. So per sample, for each edge of the allowed arc that holds the iterate's q1 (less a
margin: the edges' move to the neighbouring samples and :data:`WRIST_PAD`) and is within
:data:`WRIST_ZONE` of it, the rows are that edge's line on the iterate's side and the half-plane where it
separates: every point of them keeps q1 on the allowed side of the edge, and the iterate is one of them.
These rows come with the elbow's bounds, in the second pass, and only where the program sets
``singularity.wrist``. An iterate whose law still enters the band at a sample (an edge beyond the zone)
ends the pass; between samples the band is checked on a grid four times finer (:func:`wrist_between`), and
the margin grows where the law enters it. A wrist band through which the first pass's law went is thus
steered; the check at the samples (``wrist``) has the last word.

**Findings**, per segment: ``start-inside``/``end-inside`` (a taught base leaves the flange
within r_C + margin), ``rail`` (at some instant the disk covers every corner of the box),
``crossing`` (no path inside the box joins the taught ends: the disk cuts the box in two
with the ends on opposite sides), ``reach`` (the wrist centre's disk blocks the way, or no carriage
position in the box keeps the elbow in reach at some instant, or the law leaves the arm's reach where the
bound did not steer it: the closed-form IK of the taught branch at every constraint sample), ``winding``
(the box does not allow the taught class: the turns it allows), ``cart-limits`` (the axis and a value of
its limit that passes), ``elbow`` (no carriage position keeps q3 out of its band at some instant, or the
law enters it where not steered) and ``wrist`` (the law enters its band: checked like the reach).
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass

import numpy as np

from ..findings import Finding, Reason
from ..motion import SegmentMotion
from ..program.units import Quantity, say, say_span, say_xy
from ..robot.model import base_targets
from ..robot.ur import wrap_angle
from ..threshold import boundary
from . import corridor as one_axis
from .arm import arm_geometry, branch_of, elbow_thresholds, span_bounds
from .branches import taught_turn
from .components import TURN_RESIDUAL_TOLERANCE
from .corridor import FEASIBILITY_TOLERANCE, KNOT_SPACING, REST_TIMINGS, SOLVER_TOLERANCE, planning_radius
from .obstacles import REACH_MARGIN
from .problem import CartLaw, CartProblem, SegmentLaw
from .qp import BandedQP, Rows
from .qp import solve as solve_qp
from .spline import (
    PlanarSpline,
    acceleration_rows,
    control_point_rows,
    interleave,
    interleave_band,
    objective_band,
    pair_rows,
    planar_unknown_count,
    planar_value_rows,
    speed_rows,
)
from .winding import MAX_TURNS, TWO_PI, classes, corridor, exit_radius, free_arcs, ray_box

#: The law's largest move [m] at the constraint samples between two iterates that ends the iteration.
CCP_TOLERANCE = 1e-5
#: Most convex programs per run of segments.
CCP_ITERATIONS = 30
#: Interior-point iterations allowed per convex program (a feasible one takes 10 to 30), and per
#: program of the search for the limit that stops a law (:func:`_limits_finding`).
PROGRAM_ITERATIONS = 60
HINT_ITERATIONS = 40
#: Samples of the path of each class along which joint 1's turn is measured.
TURN_SAMPLES = 256
#: Sub-intervals per constraint interval of the check between samples.
BETWEEN_SUBSTEPS = 2
#: Names of the axes, in the order of ``cart.axes``.
AXES = ("x", "y")


# -- one segment's geometry on its constraint grid ----------------------------------------------


@dataclass(frozen=True)
class Geometry:
    """One segment on its constraint grid, in the frame of joint 1's axis with the carriage at (0, 0).

    Attributes:
        motion: The segment.
        times: Constraint sample times [s] (M,).
        centre: P_xy - axis_xy [m] (M, 2): ρ = centre - c for carriage position c.
        radius: Radius [m] the rows keep ρ outside of (M,).
        wrist: W_xy - axis_xy [m] (M, 2) for UR arms, else None.
        wrist_radius: Radius [m] the rows keep the wrist centre outside of (M,), or None.
        start, end: The taught carriage positions [m] (2,).
        keep: The clearance [m] the law must keep from the axis between samples.
        reach: The wrist centre's least distance [m] from the axis between samples (d4), or 0.
        turn: Joint 1's turn [rad] the taught joints ask for.
        n: The class planned (whole turns round the flange beyond the direct way).
        initial: The first iterate [m] (M, 2) at the samples.
        outer: Radius [m] the rows keep the wrist centre within (the elbow's reach and its band on the
            stretched side, :func:`.arm.span_bounds`) (M,), or None (not steered: other arms, or a
            sample where the bound finds no reach, left to the check).
        outer_bound: The bound itself [m] at the samples (M,), or None.
        inner_bound: The elbow's folded side's bound [m] the wrist centre keeps beyond (M,; 0 where none), held
            in ``wrist_radius`` with the hole's margins, or None.
        band: The wrist band (:class:`WristBand`) when it is steered, or None.
    """

    motion: SegmentMotion
    times: np.ndarray
    centre: np.ndarray
    radius: np.ndarray
    wrist: np.ndarray | None
    wrist_radius: np.ndarray | None
    start: np.ndarray
    end: np.ndarray
    keep: float
    reach: float
    turn: float
    n: int
    initial: np.ndarray
    outer: np.ndarray | None = None
    outer_bound: np.ndarray | None = None
    inner_bound: np.ndarray | None = None
    band: WristBand | None = None


def _limits(problem) -> tuple[tuple[float | None, float | None], tuple[float | None, float | None]]:
    return tuple(problem.velocity_limits), tuple(problem.acceleration_limits)


def _wrist_centres(robot, positions: np.ndarray, rotations: np.ndarray) -> np.ndarray:
    """The UR wrist centres W = p - d6·z6 of the DH flange (N, 3) [m] for world flange poses."""
    kin = robot.analytic
    tool_inv = np.linalg.inv(kin.tool)
    p = positions + rotations @ tool_inv[:3, 3]
    z = rotations @ tool_inv[:3, 2]
    return p - kin.d6 * z


def _admit_ends(distance_start: np.ndarray, distance_end: np.ndarray, radius: np.ndarray, floor: float) -> np.ndarray:
    """Radii with the leading (trailing) samples where the taught start (end) lies inside ``radius`` but
    beyond ``floor`` reduced to its distance: the base may stay at a taught end while that is admissible."""
    radius = radius.copy()
    for d, order in ((distance_start, slice(None)), (distance_end, slice(None, None, -1))):
        r, dd = radius[order], d[order]
        inside = dd < r
        run = np.cumprod(inside & (dd > floor)).astype(bool)
        r[run] = dd[run] * (1.0 - 1e-12)
        radius[order] = r
    return radius


#: Angle [rad] the wrist band's edges are kept from, beyond the edges' own move to the neighbouring samples.
WRIST_PAD = 2e-3
#: An edge of the band gets its rows at a sample where the iterate's joint 1 is closer to it than this [rad]
#: (and the iterate lies where the edge's line separates the angles on either side).
WRIST_ZONE = 0.5 * math.pi - 0.1


@dataclass(frozen=True)
class WristBand:
    """The wrist band of the taught branch at the constraint samples, as joint 1's angles (DH base frame).

    cos q5 = z6 · z1 = h sin(q1 - ψ) (h = |z6_xy|, ψ its angle), so |sin q5| >= sin(wrist) is q1 - ψ within β =
    asin(cos(wrist) / h) of 0 or of π (no band where h <= cos(wrist)). The carriage positions c of one q1 = θ
    are the half-line ρ · z1(θ) = d4, s ρ · x1(θ) >= 0 (ρ = W_xy - c in the DH base, s the shoulder sign):
    within the half-plane s ρ · x1(θ) >= 0 that line separates the q1 below θ from those above (the sign of
    s (ρ · z1(θ) - d4) is that of θ - q1).

    Attributes:
        wrist: W_xy with the carriage at (0, 0) [m] (M, 2), DH base.
        rail: The world's x and y axes in the DH base's xy (2, 2): ρ = wrist - cart @ rail.
        psi, beta: ψ and β [rad] (M,); beta NaN where there is no band.
        margin: Angle [rad] the rows keep from the edges (M,).
        shoulder: s per sample (M,).
        d4: The shoulder offset [m].
        cos_band: cos(wrist).
    """

    wrist: np.ndarray
    rail: np.ndarray
    psi: np.ndarray
    beta: np.ndarray
    margin: np.ndarray
    shoulder: np.ndarray
    d4: float
    cos_band: float

    @staticmethod
    def of(robot, flange: np.ndarray, branch: int, band: float, extra: float) -> WristBand | None:
        """The band at world flange poses (M, 4, 4) with the carriage at (0, 0), or None (no band asked)."""
        if band <= 0.0:
            return None
        kin = robot.analytic
        geom = arm_geometry(robot, flange, branch)
        rot = (robot.mount.homogeneous @ kin.base)[:3, :3]
        rail = np.array([rot[0, :2], rot[1, :2]])  # world x and y in the DH base
        z6 = geom.tool_axis
        h = np.hypot(z6[:, 0], z6[:, 1])
        psi = np.arctan2(z6[:, 1], z6[:, 0])
        cos_band = math.cos(band)
        with np.errstate(invalid="ignore"):
            beta = np.where(h > cos_band, np.arcsin(np.minimum(cos_band / h, 1.0)), np.nan)
        move = np.abs(wrap_angle(np.diff(psi))) + np.abs(np.nan_to_num(np.diff(beta)))
        near = np.maximum(np.r_[move[:1], move], np.r_[move, move[-1:]]) if len(move) else np.zeros(len(psi))
        return WristBand(geom.wrist_centre[:, :2].copy(), rail, psi, beta, near + WRIST_PAD + extra,
                         np.full(len(psi), geom.shoulder_sign), kin.d4, cos_band)

    def join(self, other: WristBand) -> WristBand:
        return WristBand(np.concatenate([self.wrist, other.wrist]), self.rail, np.r_[self.psi, other.psi],
                         np.r_[self.beta, other.beta], np.r_[self.margin, other.margin],
                         np.r_[self.shoulder, other.shoulder], self.d4, self.cos_band)

    def rho(self, cart: np.ndarray) -> np.ndarray:
        return self.wrist - cart @ self.rail

    def joint1(self, cart: np.ndarray) -> np.ndarray:
        """q1 [rad] of the branch at carriage positions ``cart`` (M, 2) (NaN inside the reach hole)."""
        rho = self.rho(cart)
        r2 = np.sum(rho * rho, axis=1)
        with np.errstate(invalid="ignore"):
            vx = self.shoulder * np.sqrt(r2 - self.d4**2)
        return np.arctan2(vx * rho[:, 1] + self.d4 * rho[:, 0], vx * rho[:, 0] - self.d4 * rho[:, 1])

    def inside(self, cart: np.ndarray) -> np.ndarray:
        """Samples where carriage positions ``cart`` (M, 2) put q5 inside the band (|cos q5| > cos(wrist))."""
        h = self.cos_band / np.sin(np.where(np.isnan(self.beta), 0.5 * math.pi, self.beta))  # |z6_xy|
        with np.errstate(invalid="ignore"):
            return ~np.isnan(self.beta) & (np.abs(h * np.sin(self.joint1(cart) - self.psi)) > self.cos_band)

    def rows(self, knots: np.ndarray, times: np.ndarray, cart: np.ndarray) -> list[Rows]:
        """At the iterate ``cart`` (M, 2), per sample and per edge of the allowed arc that holds its q1 (less the
        margin) near enough: the edge's line on the iterate's side and the half-plane where it separates."""
        q1 = self.joint1(cart)
        rho = self.rho(cart)
        delta = wrap_angle(q1 - self.psi)
        with np.errstate(invalid="ignore"):
            centre = np.where(np.abs(delta) <= self.beta, self.psi,
                              np.where(np.abs(wrap_angle(delta - math.pi)) <= self.beta, self.psi + math.pi, np.nan))
        half = self.beta - self.margin
        a_rows, b_rows, idx = [], [], []
        for edge, allowed in ((centre + half, 1.0), (centre - half, -1.0)):  # the upper edge: q1 below it
            with np.errstate(invalid="ignore"):
                x1 = np.column_stack([np.cos(edge), np.sin(edge)])
                z1 = np.column_stack([np.sin(edge), -np.cos(edge)])
                side = self.shoulder * (np.sum(rho * z1, axis=1) - self.d4) * allowed  # >= 0 where allowed
                ahead = self.shoulder * np.sum(rho * x1, axis=1)
                use = (half > 0.0) & (np.abs(wrap_angle(edge - q1)) < WRIST_ZONE) & (side >= 0.0) & (ahead >= 0.0)
            k = np.flatnonzero(use)
            # allowed · s · (ρ · z1 - d4) >= 0 and s ρ · x1 >= 0, with ρ = wrist - cart @ rail
            for normal, offset in ((allowed * self.shoulder[k, None] * z1[k], allowed * self.shoulder[k] * self.d4),
                                   (self.shoulder[k, None] * x1[k], np.zeros(len(k)))):
                a_rows.append(normal)
                b_rows.append(offset)
                idx.append(k)
        if not idx or not sum(len(k) for k in idx):
            return []
        normal, offset, k = np.concatenate(a_rows), np.concatenate(b_rows), np.concatenate(idx)
        # n · (W - R c) >= b  <=>  (R n) · c <= n · W - b
        along = normal @ self.rail.T
        hi = np.sum(normal * self.wrist[k], axis=1) - offset
        return [planar_value_rows(knots, times[k], along[:, 0], along[:, 1], np.full(len(k), -np.inf), hi)]


def _admit_ends_outer(distance_start: np.ndarray, distance_end: np.ndarray, radius: np.ndarray) -> np.ndarray:
    """Outer radii with the leading (trailing) samples where the taught start (end) lies beyond ``radius``
    raised to its distance: the bound is sufficient, not necessary, and a taught end is reached (the check on
    the law's samples, :func:`_arm_check`, has the last word)."""
    radius = radius.copy()
    for d, order in ((distance_start, slice(None)), (distance_end, slice(None, None, -1))):
        r, dd = radius[order], d[order]
        run = np.cumprod(dd > r).astype(bool)
        r[run] = dd[run] * (1.0 + 1e-12)
        radius[order] = r
    return radius


def elbow_limits(problem, kin) -> tuple[float, float]:
    """(stretch, fold) [m²]: the range of the elbow's D² the law keeps (:func:`.arm.elbow_thresholds`): within
    the arm's reach, less :data:`.obstacles.REACH_MARGIN` on either side, and out of the elbow band when the
    program asks for one."""
    reach_hi, reach_lo = elbow_thresholds(kin, 0.0)
    stretch = (math.sqrt(reach_hi) - REACH_MARGIN) ** 2
    fold = (math.sqrt(reach_lo) + REACH_MARGIN) ** 2
    band = float(getattr(problem, "elbow", 0.0) or 0.0)
    if band > 0.0:
        band_hi, band_lo = elbow_thresholds(kin, band)
        stretch, fold = min(stretch, band_hi), max(fold, band_lo)
    return stretch, fold


def _segment_finding(motion: SegmentMotion, reason: Reason, text: str, t: float | None = None,
                     turns: tuple[int, ...] = ()) -> Finding:
    return Finding(motion.index, reason, f"{reason}: {text}", t, turns)


def shoulder_angles(robot, positions: np.ndarray, rotations: np.ndarray, cart: np.ndarray, branch: int) -> np.ndarray:
    """Joint 1's wrapped angle [rad] on ``shoulder`` branch for world flange poses with the carriage at
    ``cart`` (N, 2) [m] in the taught ``branch`` (:func:`.arm.branch_of`): the closed-form shoulder angle
    (:meth:`.arm.ArmGeometry.shoulder_angle`) with the base offset in x and y."""
    shifted = np.array(positions, dtype=float)
    shifted[:, :2] -= cart
    flange = np.zeros((len(shifted), 4, 4))
    flange[:, :3, :3], flange[:, :3, 3], flange[:, 3, 3] = rotations, shifted, 1.0
    return arm_geometry(robot, flange, branch).shoulder_angle(np.zeros(len(shifted)))


def _beyond_reach(problem, motion: SegmentMotion, times: np.ndarray, wrist: np.ndarray, bound: np.ndarray,
                  branch: int) -> np.ndarray | Finding:
    """Where no carriage position in the travel puts the wrist centre within the outer ``bound`` [m] (M,): the
    finding ``reach`` (or ``elbow`` when only the band is left) when the closed-form IK of the taught branch at
    the travel's point nearest the wrist centre confirms it at the first such sample; else the samples where
    the bound (sufficient, not necessary) is to be left to the check (True)."""
    robot = problem.robot
    kin = robot.analytic
    (x_lo, x_hi), (y_lo, y_hi) = problem.travel
    nearest = np.clip(wrist, [x_lo, y_lo], [x_hi, y_hi])
    far = np.linalg.norm(wrist - nearest, axis=1) > bound
    if not far.any():
        return far
    k = np.flatnonzero(far)
    positions, rotations = motion.pose_at(times[k])
    positions[:, :2] -= nearest[k]
    sols = kin.solve(base_targets(robot, positions, rotations, np.zeros(len(k))))[:, branch]
    band = float(getattr(problem, "elbow", 0.0) or 0.0)
    unreachable = ~np.all(np.isfinite(sols), axis=1)
    with np.errstate(invalid="ignore"):
        banded = np.abs(np.sin(sols[:, 2])) < math.sin(band) if band > 0 else np.zeros(len(k), bool)
    bad = np.flatnonzero(unreachable | banded)
    if bad.size:
        i = int(bad[0])
        t, c, d = float(times[k[i]]), nearest[k[i]], float(np.linalg.norm(wrist[k[i]] - nearest[k[i]]))
        excess = d - float(bound[k[i]])
        travel = _box(x_lo, x_hi, y_lo, y_hi)
        if unreachable[i]:
            return _segment_finding(motion, Reason.REACH, f"at t = {t:.3f} s the flange is out of the arm's reach from "
                                    f"every carriage position in the travel {travel}: the nearest to the wrist centre, "
                                    f"{_xy(c)}, puts it {say(d, 'length', '.4f')} from joint 1's axis", t)
        return _segment_finding(motion, Reason.ELBOW, f"at t = {t:.3f} s every carriage position in the travel "
                                f"{travel} puts q3 inside the elbow band: the nearest to the wrist centre, {_xy(c)}, "
                                f"puts it {say(d, 'length', '.4f')} from joint 1's axis, "
                                f"{say(excess, 'length', '.5f')} beyond "
                                f"the distance within which the elbow keeps |sin q3| >= sin({say(band, 'angle')})", t)
    return far


def _class_turns(robot, motion: SegmentMotion, start: np.ndarray, end: np.ndarray, theta_start: float,
                 lifts: np.ndarray, radius: float) -> np.ndarray:
    """Joint 1's turn [rad] along a path of each lift (ρ's unwrapped angle change [rad]): out from the
    taught start along its ray to ``radius`` (beyond both disks at every instant), round the flange at that
    distance, in to the taught end. The disks' union is star-shaped about ρ = 0, so this path is in the
    class of every admissible path with the same lift, and joint 1 turns the same along both."""
    kin = robot.analytic
    shoulder = int(branch_of(kin, motion.q_start[2:]))
    t = np.linspace(motion.t0, motion.t1, TURN_SAMPLES)
    positions, rotations = motion.pose_at(t)
    centre = positions[:, :2] - robot.axis_xy
    legs = 16
    out = []
    rho_start = centre[0] - start
    rho_end = centre[-1] - end
    for lift in lifts:
        s = (t - t[0]) / (t[-1] - t[0])
        theta = theta_start + lift * s
        theta_end = theta[-1]
        r_out = np.linspace(np.linalg.norm(rho_start), radius, legs)
        r_in = np.linspace(radius, np.linalg.norm(rho_end), legs)
        rho = np.concatenate([
            r_out[:, None] * [math.cos(theta_start), math.sin(theta_start)],
            radius * np.column_stack([np.cos(theta[1:-1]), np.sin(theta[1:-1])]),
            r_in[:, None] * [math.cos(theta_end), math.sin(theta_end)],
        ])
        idx = np.concatenate([np.zeros(legs, int), np.arange(1, len(t) - 1), np.full(legs, len(t) - 1)])
        cart = centre[idx] - rho
        cart[0], cart[-1] = start, end
        q1 = shoulder_angles(robot, positions[idx], rotations[idx], cart, shoulder)
        out.append(float(np.sum(np.angle(np.exp(1j * np.diff(q1))))))
    return np.array(out)


def _geometry(problem, j: int, extra: float, extra_wrist: float, extra_outer: float = 0.0,
              elbow: bool = False, extra_band: float = 0.0) -> Geometry | Finding:
    """Segment ``j``'s geometry, class and first iterate, or the finding that says why it has none; ``elbow``:
    with the elbow's bounds (UR arms)."""
    motion, robot = problem.motions[j], problem.robot
    times = problem.grids[j]
    (x_lo, x_hi), (y_lo, y_hi) = problem.travel
    box_c_lo, box_c_hi = np.array([x_lo, y_lo], float), np.array([x_hi, y_hi], float)
    start = np.asarray(motion.q_start[:2], float)
    end = np.asarray(motion.q_end[:2], float)
    keep_j = None if problem.keep is None else problem.keep[j]
    keep = problem.clearance if keep_j is None else max(float(keep_j), problem.clearance)
    positions, rotations = motion.pose_at(times)
    centre = positions[:, :2] - np.asarray(robot.axis_xy, float)
    # -- the taught ends ------------------------------------------------------------------
    for k, c, reason, where in ((0, start, Reason.START_INSIDE, "first"), (-1, end, Reason.END_INSIDE, "last")):
        d = float(np.linalg.norm(centre[k] - c))
        if d <= problem.clearance:
            return _segment_finding(motion, reason, f"the flange at the segment's {where} waypoint is "
                                    f"{say(d, 'length', '.4f')} from joint 1's axis (needs more than "
                                    f"{say(problem.clearance, 'length', '.4f')})", float(times[k]))
        if np.any(c < box_c_lo - 1e-12) or np.any(c > box_c_hi + 1e-12):
            name = motion.start_name if k == 0 else motion.end_name
            return _segment_finding(motion, Reason.RAIL, f"waypoint '{name}' is taught at the carriage position "
                                    f"{_xy(c)}, outside the travel {_box(x_lo, x_hi, y_lo, y_hi)}", float(times[k]))
    if robot.analytic is not None:  # a taught waypoint inside the wrist or elbow band
        for key, joint, reason in (("wrist", 4, Reason.WRIST), ("elbow", 2, Reason.ELBOW)):
            band = float(getattr(problem, key, 0.0) or 0.0)
            for name, q, t in ((motion.start_name, motion.q_start, motion.t0),
                               (motion.end_name, motion.q_end, motion.t1)):
                value = abs(math.sin(float(q[2 + joint])))
                if band > 0 and value < math.sin(band):
                    return _segment_finding(motion, reason, f"waypoint '{name}' is taught with |sin q{joint + 1}| = "
                                            f"{value:.4f}, inside the {key} band (|sin q{joint + 1}| >= "
                                            f"sin({say(band, 'angle')}) = {math.sin(band):.4f})", t)
    # -- the rail: the disk covers every corner of the box ---------------------------------------
    corners = np.array([[x, y] for x in (x_lo, x_hi) for y in (y_lo, y_hi)])
    corner_distance = np.linalg.norm(centre[:, None, :] - corners[None], axis=2)
    covered = np.flatnonzero(np.all(corner_distance <= problem.clearance, axis=1))
    if covered.size:
        k = int(covered[0])
        return _segment_finding(motion, Reason.RAIL, f"at t = {times[k]:.3f} s the singular region (radius "
                                f"{say(problem.clearance, 'length', '.4f')} round the flange, at {_xy(centre[k])}) "
                                f"covers every corner of the travel {_box(x_lo, x_hi, y_lo, y_hi)}: no carriage "
                                "position is admissible", float(times[k]))
    # -- radii at the samples ------------------------------------------------------------
    step, dt = problem.flange_steps[j]
    (vx, vy), _ = _limits(problem)
    speed = math.hypot(problem.pad_speed(j, vx), problem.pad_speed(j, vy))
    radius = np.full(len(times), planning_radius(step, keep, speed, dt) + extra)
    d_start = np.linalg.norm(centre - start, axis=1)
    d_end = np.linalg.norm(centre - end, axis=1)
    radius = _admit_ends(d_start, d_end, radius, keep)
    wrist = wrist_radius = None
    reach = 0.0
    offset = offset_radius = None
    outer = outer_bound = inner_bound = wrist_band = None
    if robot.analytic is not None:
        kin = robot.analytic
        wrist = _wrist_centres(robot, positions, rotations)[:, :2] - np.asarray(robot.axis_xy, float)
        reach = kin.d4
        w_step = float(np.max(np.linalg.norm(np.diff(wrist, axis=0), axis=1), initial=0.0))
        margin = REACH_MARGIN + keep - problem.clearance + extra_wrist
        wrist_radius = np.full(len(times), planning_radius(w_step, kin.d4 + margin, speed, dt))
        wrist_radius = _admit_ends(np.linalg.norm(wrist - start, axis=1), np.linalg.norm(wrist - end, axis=1),
                                   wrist_radius, kin.d4)
    if robot.analytic is not None and elbow:
        assert wrist is not None and wrist_radius is not None
        kin = robot.analytic
        branch = int(branch_of(kin, motion.q_start[2:]))
        flange = np.zeros((len(times), 4, 4))
        flange[:, :3, :3], flange[:, :3, 3], flange[:, 3, 3] = rotations, positions, 1.0
        span = span_bounds(arm_geometry(robot, flange, branch), *elbow_limits(problem, kin))
        wrist_band = WristBand.of(robot, flange, branch, float(getattr(problem, "wrist", 0.0) or 0.0), extra_band)
        d_w_start, d_w_end = np.linalg.norm(wrist - start, axis=1), np.linalg.norm(wrist - end, axis=1)
        if np.any(span.inner > 0.0):  # the elbow's folded side: a larger hole, as the hole is
            inner_bound = span.inner
            fold = np.array([planning_radius(w_step, r + margin, speed, dt) if r > 0.0 else 0.0 for r in span.inner])
            wrist_radius = _admit_ends(d_w_start, d_w_end, np.maximum(wrist_radius, fold), kin.d4)
        if np.any(np.isfinite(span.outer)):  # where the bound finds no reach, the check has the last word
            outer_bound = np.where(np.isfinite(span.outer), span.outer, np.inf)
            chord = w_step + speed * dt
            dilated = np.minimum(outer_bound, np.minimum(np.r_[outer_bound[:1], outer_bound[:-1]],
                                                         np.r_[outer_bound[1:], outer_bound[-1:]]))
            outer = _admit_ends_outer(d_w_start, d_w_end, dilated - 1e-6 - 1e-3 * chord - extra_outer)
            beyond = _beyond_reach(problem, motion, times, wrist, outer_bound, branch)
            if isinstance(beyond, Finding):
                return beyond
            outer_bound, outer = np.where(beyond, np.inf, outer_bound), np.where(beyond, np.inf, outer)
    if wrist is not None:
        offset, offset_radius = centre - wrist, wrist_radius
    # -- the classes -------------------------------------------------------------------------
    box_lo, box_hi = centre - box_c_hi, centre - box_c_lo
    arcs = free_arcs(box_lo, box_hi, radius, offset, offset_radius)
    empty = np.flatnonzero(arcs.count == 0)
    if empty.size:
        k = int(empty[0])
        if np.all(corner_distance[k] <= radius[k]):
            return _segment_finding(motion, Reason.RAIL, f"at t = {times[k]:.3f} s the region round the flange "
                                    f"covers every corner of the travel {_box(x_lo, x_hi, y_lo, y_hi)}",
                                    float(times[k]))
        assert wrist_radius is not None  # the flange's disk alone leaves a free direction unless it covers the box
        return _segment_finding(motion, Reason.REACH, f"at t = {times[k]:.3f} s every carriage position in the travel "
                                f"puts the flange within {say(radius[k], 'length', '.4f')} or the wrist centre within "
                                f"{say(wrist_radius[k], 'length', '.4f')} of joint 1's axis", float(times[k]))
    rho_start, rho_end = centre[0] - start, centre[-1] - end
    theta_start = math.atan2(rho_start[1], rho_start[0])
    theta_end = math.atan2(rho_end[1], rho_end[0])
    found = classes(arcs, theta_start, theta_end)
    if found is None:  # a taught end that the inflated wrist disk holds
        return _segment_finding(motion, Reason.REACH, "a taught end puts the wrist centre within the reach margin of "
                                "joint 1's axis", float(times[0]))
    if not found.turns:
        assert found.stuck is not None  # set when no class joins the ends
        return _no_class(problem, motion, times, found.stuck, box_lo, box_hi, radius, offset is not None)
    extra_turns = 0 if problem.turns is None or problem.turns[j] is None else int(problem.turns[j])
    ns = np.arange(-MAX_TURNS, MAX_TURNS + 1)
    lifts = np.array([found.lift(int(n)) for n in ns])
    if robot.analytic is not None:
        assert offset is not None and offset_radius is not None  # the wrist centre's disk of a UR arm
        far = float(np.max(np.maximum(radius, np.linalg.norm(offset, axis=1) + offset_radius))) * 1.5 + 0.05
        turns_of = _class_turns(robot, motion, start, end, found.theta_start, lifts, far)
        taught = float(motion.q_end[2] - motion.q_start[2])
    else:
        turns_of = lifts
        taught = taught_turn(robot, motion)
    want = taught + TWO_PI * extra_turns
    pick = int(np.argmin(np.abs(turns_of - want)))
    n = int(ns[pick])
    reachable = tuple(int(round((turns_of[int(m) + MAX_TURNS] - taught) / TWO_PI)) for m in found.turns)
    if abs(turns_of[pick] - want) > TURN_RESIDUAL_TOLERANCE:
        whole = min(abs(math.remainder(v - want, TWO_PI)) for v in turns_of)
        return _segment_finding(motion, Reason.WINDING, f"the taught joints turn joint 1 {math.degrees(whole):.0f} deg "
                                "away from any whole number of turns the base can make round the flange",
                                None, reachable)
    if n not in found.turns:
        need = round((want - taught) / TWO_PI)
        given = ", ".join(f"{w:+d}" for w in reachable) or "none"
        side = ("the base would have to wind round the flange " + (f"{abs(n)} more time(s) " if n else "")
                + ("anticlockwise" if n > 0 else "clockwise" if n < 0 else "the direct way"))
        return _segment_finding(motion, Reason.WINDING, f"the taught joint 1 needs the class with {n:+d} turn(s) round "
                                f"the flange ({side}), which the travel {_box(x_lo, x_hi, y_lo, y_hi)} "
                                f"does not leave room for; the base paths it allows give {given} extra turn(s) of "
                                f"joint 1" + (f" (asked for {need:+d})" if need else ""), None, reachable)
    # -- the first iterate: a path of the class ---------------------------------------------------
    s = (times - times[0]) / (times[-1] - times[0])
    guide = found.theta_start + found.lift(n) * s
    lo, hi = corridor(found, n, guide)
    pad = np.minimum(1e-3, 0.25 * (hi - lo))
    theta = np.clip(guide, lo + pad, hi - pad)
    theta[0], theta[-1] = found.theta_start, found.theta_start + found.lift(n)
    u = np.column_stack([np.cos(theta), np.sin(theta)])
    entry, leave = ray_box(box_lo, box_hi, u[:, None, :])
    entry, leave = entry[:, 0], leave[:, 0]
    if offset is None or offset_radius is None:  # both None or both given
        exit_ = radius
    else:
        exit_ = exit_radius(u[:, None, :], radius, offset, offset_radius)[:, 0]
    linear = start + np.outer(s, end - start)
    low = np.maximum(entry, exit_ * (1.0 + 1e-9) + 1e-9)
    if outer is not None:  # the wrist centre within the outer radius: an interval of r on the ray (ρ_w = ρ - offset)
        assert offset is not None
        proj = np.einsum("ij,ij->i", u, offset)
        disc = proj**2 - np.sum(offset**2, axis=1) + (outer * (1.0 - 1e-9)) ** 2
        root = np.sqrt(np.maximum(disc, 0.0))
        fits = (disc > 0.0) & (proj + root > low) & (proj - root < leave)
        low = np.where(fits, np.maximum(low, proj - root), low)
        leave = np.where(fits, np.minimum(leave, proj + root), leave)
    r = np.clip(np.linalg.norm(centre - linear, axis=1), low, np.maximum(leave, low))
    r = np.where(low > leave, 0.5 * (entry + leave), r)
    initial = centre - r[:, None] * u
    initial[0], initial[-1] = start, end
    return Geometry(motion, times, centre, radius, wrist, wrist_radius, start, end, keep, reach, want, n, initial,
                    outer, outer_bound, inner_bound, wrist_band)


def _no_class(problem, motion: SegmentMotion, times: np.ndarray, stuck: int, box_lo: np.ndarray,
              box_hi: np.ndarray, radius: np.ndarray, with_wrist: bool) -> Finding:
    """No path inside the travel joins the taught ends: ``crossing`` (the flange's region splits the
    travel), or ``reach`` when only the wrist centre's disk does."""
    (x_lo, x_hi), (y_lo, y_hi) = problem.travel
    t = float(times[stuck])
    where = (f"at t = {t:.3f} s it cuts the travel in two" if stuck < len(times) - 1 else
             "it cuts the travel in two with the taught positions on opposite sides")
    if with_wrist:
        rho_s = box_lo[0] + np.array([x_hi, y_hi]) - motion.q_start[:2]
        rho_e = box_lo[-1] + np.array([x_hi, y_hi]) - motion.q_end[:2]
        alone = classes(free_arcs(box_lo, box_hi, radius), math.atan2(rho_s[1], rho_s[0]),
                        math.atan2(rho_e[1], rho_e[0]))
        if alone is not None and alone.turns:
            return _segment_finding(motion, Reason.REACH, "no carriage path inside the travel "
                                    f"{_box(x_lo, x_hi, y_lo, y_hi)} joins the taught positions while keeping the "
                                    f"wrist centre out of the arm's reach hole (at t = {t:.3f} s it blocks the way)", t)
    return _segment_finding(motion, Reason.CROSSING, "no carriage path inside the travel "
                            f"{_box(x_lo, x_hi, y_lo, y_hi)} joins the taught positions "
                            f"{_xy(motion.q_start, unit=False)} and {_xy(motion.q_end)} without entering the region "
                            f"round the flange ({where})",
                            t if stuck < len(times) - 1 else None)


#: Bisection steps of :func:`max_radius` (the answer is within 2^-n of the taught ends' nearer distance).
RADIUS_BISECTIONS = 40


def max_radius(problem: CartProblem, j: int) -> float:
    """The largest radius [m] round the flange (r_C + margin) with which segment ``j`` passes the
    geometric tests on its constraint grid: both taught ends outside the disk, free carriage
    positions inside the travel at every sample, and a carriage path inside the travel that joins
    the taught ends (the two-axis ``start-inside``, ``end-inside``, ``rail`` and ``crossing``), by
    bisection (a smaller disk leaves more room, so the tests pass below one radius only)."""
    motion, times = problem.motions[j], problem.grids[j]
    (x_lo, x_hi), (y_lo, y_hi) = problem.travel
    positions, _ = motion.pose_at(times)
    centre = positions[:, :2] - np.asarray(problem.robot.axis_xy, float)
    start, end = np.asarray(motion.q_start[:2], float), np.asarray(motion.q_end[:2], float)
    box_lo, box_hi = centre - np.array([x_hi, y_hi]), centre - np.array([x_lo, y_lo])
    rho_start, rho_end = centre[0] - start, centre[-1] - end
    theta_start, theta_end = math.atan2(rho_start[1], rho_start[0]), math.atan2(rho_end[1], rho_end[0])

    def passes(radius: float) -> bool:
        arcs = free_arcs(box_lo, box_hi, np.full(len(times), radius))
        if np.any(arcs.count == 0):
            return False
        found = classes(arcs, theta_start, theta_end)
        return found is not None and bool(found.turns)

    low, high = 0.0, float(min(np.linalg.norm(rho_start), np.linalg.norm(rho_end)))
    if passes(high * (1.0 - 1e-12)):
        return high
    return boundary(passes, low, high, RADIUS_BISECTIONS)


def _xy(q, unit: bool = True) -> str:
    """A carriage position (x, y) [m] in the program's units, with the unit unless not ``unit``."""
    text = say_xy(q)
    return text if unit else text.rsplit(" ", 1)[0]


def _box(x_lo: float, x_hi: float, y_lo: float, y_hi: float) -> str:
    """The carriage's travel [m] in the program's units: ``'[0, 1500] x [-400, 400] mm'``."""
    return f"{say_span(x_lo, x_hi).rsplit(' ', 1)[0]} x {say_span(y_lo, y_hi)}"


# -- the whole program: runs of segments and their spline ----------------------------------------


def _rests(problem) -> list[bool]:
    """Per waypoint, whether the carriage rests there (as :mod:`.corridor`: where the flange rests on
    both sides, where the limits allow, and at the program's ends when an axis has an acceleration
    limit)."""
    motions = problem.motions
    ends = any(a is not None for a in problem.acceleration_limits)
    rest = [ends or motions[0].timing_law in REST_TIMINGS]
    for a, b in zip(motions[:-1], motions[1:]):
        rest.append(a.timing_law in REST_TIMINGS and b.timing_law in REST_TIMINGS)
    rest.append(ends or motions[-1].timing_law in REST_TIMINGS)
    return rest


@dataclass
class _Run:
    """One run's QP data that does not change between iterates."""

    knots: np.ndarray
    times: np.ndarray
    centre: np.ndarray
    radius: np.ndarray
    wrist: np.ndarray | None
    wrist_radius: np.ndarray | None
    near: np.ndarray
    near_wrist: np.ndarray | None
    hessian: np.ndarray
    fixed: np.ndarray
    z_fixed: np.ndarray
    box_rows: tuple[Rows, ...]
    initial: np.ndarray
    outer: np.ndarray | None = None
    near_outer: np.ndarray | None = None
    band: WristBand | None = None


def _box_distance(centre: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Distance [m] of points (M, 2) from the box lo <= c <= hi."""
    return np.linalg.norm(centre - np.clip(centre, lo, hi), axis=1)


def _prepare_run(problem, run: list[int], geometry: dict[int, Geometry], rest: list[bool], spacing: float) -> _Run:
    motions = [problem.motions[j] for j in run]
    parts = [one_axis._knots(m, spacing) for m in motions]
    knots = np.concatenate([parts[0]] + [p[1:] for p in parts[1:]])
    n = planar_unknown_count(knots)
    offsets = np.cumsum([0] + [len(p) - 1 for p in parts])
    z_fixed = np.zeros(n)
    fixed = []
    for w, k in enumerate(offsets):
        c = motions[w].q_start[:2] if w < len(motions) else motions[-1].q_end[:2]
        for axis in (0, 1):
            z_fixed[4 * k + 2 * axis] = float(c[axis])
            fixed.append(4 * k + 2 * axis)
            if rest[run[0] + w]:
                fixed.append(4 * k + 2 * axis + 1)
    geos = [geometry[j] for j in run]
    times = np.concatenate([g.times for g in geos])
    centre = np.concatenate([g.centre for g in geos])
    radius = np.concatenate([g.radius for g in geos])
    (x_lo, x_hi), (y_lo, y_hi) = problem.travel
    lo_c, hi_c = np.array([x_lo, y_lo], float), np.array([x_hi, y_hi], float)
    near = _box_distance(centre, lo_c, hi_c) < radius  # the disk reaches into the box: a row
    wrist = wrist_radius = near_wrist = None
    if geos[0].wrist is not None:
        wrist = np.concatenate([g.wrist for g in geos])
        wrist_radius = np.concatenate([g.wrist_radius for g in geos])
        inside_p = np.linalg.norm(centre - wrist, axis=1) + wrist_radius <= radius  # the wrist disk within the other
        near_wrist = (_box_distance(wrist, lo_c, hi_c) < wrist_radius) & ~inside_p
    rows: list[Rows] = []
    for axis, (lo, hi) in enumerate(problem.travel):
        rows += [interleave(r, axis, n) for r in control_point_rows(knots, lo, hi)]
    rows += [pair_rows(knots, r.times, r.weights, r.lo, r.hi)
             for r in (problem.rows[j] for j in run if problem.rows) if r is not None]
    travel = max(float(np.linalg.norm(motions[-1].q_end[:2] - motions[0].q_start[:2])), 1e-2)
    kappa = (len(knots) - 1) / travel**2 / max(float(knots[-1] - knots[0]), 1e-9)
    hessian = kappa * interleave_band(objective_band(knots, one_axis.SMOOTHING_TIME))
    initial = np.concatenate([g.initial for g in geos])
    outer = near_outer = None
    if wrist is not None and any(g.outer is not None for g in geos):
        outer = np.concatenate([g.outer if g.outer is not None else np.full(len(g.times), np.inf) for g in geos])
        corners = np.array([[x, y] for x in (x_lo, x_hi) for y in (y_lo, y_hi)])
        farthest = np.max(np.linalg.norm(wrist[:, None, :] - corners[None], axis=2), axis=1)
        near_outer = farthest > outer  # the disk does not hold the whole box: a row may bind
    bands = [g.band for g in geos]
    band = None
    if any(b is not None for b in bands):
        first = next(b for b in bands if b is not None)
        for g, b in zip(geos, bands):
            m = len(g.times)
            b = b if b is not None else dataclasses.replace(  # a segment without the band: no rows
                first, wrist=np.zeros((m, 2)), psi=np.zeros(m), beta=np.full(m, np.nan), margin=np.zeros(m),
                shoulder=np.ones(m))
            band = b if band is None else band.join(b)
    return _Run(knots, times, centre, radius, wrist, wrist_radius, near, near_wrist, hessian,
                np.array(sorted(set(fixed))), z_fixed, tuple(rows), initial, outer, near_outer, band)


def _limit_rows(data: _Run, velocity, acceleration) -> list[Rows]:
    n = planar_unknown_count(data.knots)
    rows = []
    for axis in (0, 1):
        if velocity[axis]:
            rows += [interleave(r, axis, n) for r in speed_rows(data.knots, velocity[axis])]
        if acceleration[axis]:
            rows += [interleave(r, axis, n) for r in acceleration_rows(data.knots, acceleration[axis])]
    return rows


def _disk_rows(data: _Run, cart: np.ndarray) -> list[Rows]:
    """The disks' tangent half-planes at the iterate ``cart`` (M, 2): u·c(t) <= u·centre - R."""
    rows = []
    for centre, radius, near in ((data.centre, data.radius, data.near), (data.wrist, data.wrist_radius,
                                                                       data.near_wrist)):
        if centre is None or radius is None or near is None or not near.any():  # the wrist's: all or none
            continue
        rho = centre[near] - cart[near]
        u = rho / np.linalg.norm(rho, axis=1)[:, None]
        bound = np.einsum("ij,ij->i", u, centre[near]) - radius[near]
        rows.append(planar_value_rows(data.knots, data.times[near], u[:, 0], u[:, 1], np.full(len(u), -np.inf), bound))
    return rows


#: The polygon that stands for the outer disk at a sample: its vertices on the circle at these angles [rad]
#: from the iterate's direction (finer near it, so that a law on the circle can slide along it), closed by the
#: cone of the two outermost.
FAN = np.radians([-60.0, -20.0, -5.0, -1.0, 0.0, 1.0, 5.0, 20.0, 60.0])
#: Samples within this distance [m] of the outer circle (or beyond it) at the iterate get its rows from the
#: start; the others when a program's law leaves the disk there (and is then solved again).
OUTER_BAND = 0.05
#: Most programs solved again per iterate for outer rows the law showed were needed.
OUTER_ROUNDS = 6


def _outer_rows(data: _Run, cart: np.ndarray, active: np.ndarray) -> list[Rows]:
    """Per active sample, the polygon inside the disk |W_xy - c| <= outer that holds the iterate ``cart`` (M, 2):
    vertices on the circle at :data:`FAN` from the iterate's direction θ0 and the origin of ρ_w = W_xy - c;
    a chord from φ_i to φ_(i+1) is n·ρ_w <= R cos((φ_(i+1) - φ_i) / 2), n at the chord's middle angle, the
    cone's edges m·ρ_w <= 0. Every vertex lies in the disk, so the polygon does (convexity); the iterate lies
    on the segment from the origin to the vertex at θ0."""
    if data.outer is None or data.wrist is None or not active.any():
        return []
    k = np.flatnonzero(active)
    rho = data.wrist[k] - cart[k]
    theta0 = np.arctan2(rho[:, 1], rho[:, 0])
    radius = data.outer[k]
    normals, bounds = [], []
    for a, b in zip(FAN[:-1], FAN[1:]):
        normals.append(theta0 + 0.5 * (a + b))
        bounds.append(radius * math.cos(0.5 * (b - a)))
    for edge, turn in ((FAN[-1], 0.5 * math.pi), (FAN[0], -0.5 * math.pi)):
        normals.append(theta0 + edge + turn)
        bounds.append(np.zeros(len(k)))
    angle = np.concatenate(normals)
    bound = np.concatenate(bounds)
    n = np.column_stack([np.cos(angle), np.sin(angle)])
    wrist = np.tile(data.wrist[k], (len(normals), 1))
    t = np.tile(data.times[k], len(normals))
    lo = np.einsum("ij,ij->i", n, wrist) - bound  # n·(W - c) <= bound  <=>  n·c >= n·W - bound
    return [planar_value_rows(data.knots, t, n[:, 0], n[:, 1], lo, np.full(len(lo), np.inf))]


def _outside(data: _Run, cart: np.ndarray, band: float = 0.0) -> np.ndarray:
    """Samples where the wrist centre is beyond the outer radius less ``band`` [m] (False where not steered)."""
    if data.outer is None or data.wrist is None or data.near_outer is None:
        return np.zeros(len(cart), bool)
    return data.near_outer & (np.linalg.norm(data.wrist - cart, axis=1) > data.outer - band)


def _start_point(data: _Run, cart: np.ndarray) -> np.ndarray:
    """QP unknowns interpolating the samples ``cart`` (values and slopes at the knots)."""
    n = planar_unknown_count(data.knots)
    z = np.empty(n)
    for axis in (0, 1):
        at = np.interp(data.knots, data.times, cart[:, axis])
        z[2 * axis::4] = at
        z[2 * axis + 1::4] = np.gradient(at, data.knots)
    return z


def _merged(families: list[Rows]) -> tuple[Rows, ...]:
    """The row families joined by window width (fewer, longer families: the same QP, cheaper to solve)."""
    by_width: dict[int, list[Rows]] = {}
    for rows in families:
        by_width.setdefault(rows.width, []).append(rows)
    return tuple(Rows(np.concatenate([r.first for r in group]), np.concatenate([r.weights for r in group]),
                      np.concatenate([r.lo for r in group]), np.concatenate([r.hi for r in group]))
                 for _, group in sorted(by_width.items()))


@dataclass(frozen=True)
class _Solved:
    spline: PlanarSpline | None
    iterations: int
    programs: int
    converged: bool


def _solve_run(data: _Run, velocity, acceleration, max_programs: int = CCP_ITERATIONS,
               max_iterations: int = PROGRAM_ITERATIONS) -> _Solved:
    """The convex-concave iteration on one run; spline None when the first program is infeasible."""
    static = list(data.box_rows) + _limit_rows(data, velocity, acceleration)
    cart = data.initial
    z = _start_point(data, cart)
    spline, iterations, converged = None, 0, False
    active = _outside(data, cart, OUTER_BAND)
    programs = 0
    for _program in range(max_programs):
        disks = _disk_rows(data, cart)
        if data.band is not None:
            disks += data.band.rows(data.knots, data.times, cart)
        for _round in range(OUTER_ROUNDS):
            qp = BandedQP(data.hessian, _merged(static + disks + _outer_rows(data, cart, active)), data.fixed,
                          data.z_fixed)
            result = solve_qp(qp, z, tol=SOLVER_TOLERANCE, max_iterations=max_iterations)
            iterations += result.iterations
            programs += 1
            if not (np.all(np.isfinite(result.x)) and result.max_violation <= FEASIBILITY_TOLERANCE):
                return _Solved(spline, iterations, programs, False)
            trial = result.x
            trial[data.fixed] = data.z_fixed[data.fixed]
            candidate = PlanarSpline.from_unknowns(data.knots, trial)
            new = candidate.at(data.times)[0]
            if data.band is not None and np.any(data.band.inside(new)):  # out of the rows' reach: no iterate
                return _Solved(spline, iterations, programs, False)
            missed = _outside(data, new) & ~active
            if not missed.any():
                break
            grown = missed.copy()  # the samples it left the disk at and their neighbours get rows
            grown[1:] |= missed[:-1]
            grown[:-1] |= missed[1:]
            active |= grown
        else:  # the law keeps leaving the disk somewhere: no admissible iterate
            return _Solved(spline, iterations, programs, False)
        z, spline = trial, candidate
        moved = float(np.max(np.abs(new - cart)))
        cart = new
        if moved <= CCP_TOLERANCE:
            converged = True
            break
        active |= _outside(data, cart, OUTER_BAND)
    return _Solved(spline, iterations, programs, converged)


# -- proofs on the result ----------------------------------------------------------------------


def clearance_between(times: np.ndarray, point_at, cart_at, cart_acceleration: float,
                      substeps: int = BETWEEN_SUBSTEPS) -> np.ndarray:
    """Per constraint interval, a lower bound [m] on the distance of a point from joint 1's axis
    between the samples ``times`` [s].

    ``point_at(t)`` gives the point (the flange, or the wrist centre) relative to the axis with the
    carriage at (0, 0) (N, 2) [m]; ``cart_at(t)`` the carriage (N, 2) [m], whose acceleration is at
    most ``cart_acceleration`` [m/s²] in norm. Each interval is cut into ``substeps`` sub-intervals
    of length h; along each, ρ = point - cart stays within h²/8 · max|ρ̈| of its chord, and the chord's
    exact distance from the origin less that bound is the bound. max|ρ̈| is the carriage's bound plus
    the point's own acceleration, measured by second differences on a grid twice as fine (times 1.5,
    plus a floor) .
    """
    times = np.asarray(times, float)
    n = len(times) - 1
    if n < 1:
        return np.zeros(0)
    sub = max(1, substeps)
    frac = np.arange(2 * sub * n + 1) / (2 * sub)
    t = np.interp(frac, np.arange(n + 1), times)
    point = point_at(t)
    rho = point - cart_at(t)
    h = np.repeat(np.diff(times) / sub, sub)
    a, b = rho[0:-1:2], rho[2::2]
    d = b - a
    length2 = np.maximum(np.sum(d * d, axis=1), 1e-300)
    lam = np.clip(-np.sum(a * d, axis=1) / length2, 0.0, 1.0)
    chord = np.linalg.norm(a + lam[:, None] * d, axis=1)
    half = 0.5 * h
    second = np.linalg.norm(point[0:-2:2] - 2.0 * point[1:-1:2] + point[2::2], axis=1) / half**2
    accel = 1.5 * second + cart_acceleration + 1e-6
    bound = chord - h**2 / 8.0 * accel
    return bound.reshape(n, sub).min(axis=1)


def elbow_between(problem, geo: Geometry, cart_at, cart_acceleration: float,
                  substeps: int = BETWEEN_SUBSTEPS) -> tuple[np.ndarray, np.ndarray]:
    """Per constraint interval of segment ``geo``, lower bounds [m] on how far within the outer bound and beyond
    the inner one (:func:`.arm.span_bounds`) the wrist centre stays between the samples (negative: it may cross
    it); +inf where a bound is not steered (none, or next to a sample where a taught end's distance stands for
    it: :func:`_admit_ends_outer`, :func:`_admit_ends`).

    The grid is :func:`clearance_between`'s. Along a sub-interval ρ_w = W_xy - c stays within h²/8 · max|ρ̈_w|
    of its chord, whose largest distance from the axis is at one of its ends (the norm is convex) and whose
    least is the chord's exact distance; each bound is evaluated at the sub-interval's ends and middle, and
    moved by 1.5 times its second difference there.
    """
    robot, motion = problem.robot, geo.motion
    times = geo.times
    n = len(times) - 1
    if n < 1 or (geo.outer is None and geo.inner_bound is None):
        return np.full(max(n, 0), np.inf), np.full(max(n, 0), np.inf)
    sub = max(1, substeps)
    frac = np.arange(2 * sub * n + 1) / (2 * sub)
    t = np.interp(frac, np.arange(n + 1), times)
    positions, rotations = motion.pose_at(t)
    point = _wrist_centres(robot, positions, rotations)[:, :2] - np.asarray(robot.axis_xy, float)
    rho = point - cart_at(t)
    distance = np.linalg.norm(rho, axis=1)
    h = np.repeat(np.diff(times) / sub, sub)
    half = 0.5 * h
    second = np.linalg.norm(point[0:-2:2] - 2.0 * point[1:-1:2] + point[2::2], axis=1) / half**2
    bow = h**2 / 8.0 * (1.5 * second + cart_acceleration + 1e-6)
    a, b = rho[0:-1:2], rho[2::2]
    d = b - a
    lam = np.clip(-np.sum(a * d, axis=1) / np.maximum(np.sum(d * d, axis=1), 1e-300), 0.0, 1.0)
    nearest = np.linalg.norm(a + lam[:, None] * d, axis=1) - bow
    farthest = np.maximum(distance[0:-1:2], distance[2::2]) + bow
    flange = np.zeros((len(t), 4, 4))
    flange[:, :3, :3], flange[:, :3, 3], flange[:, 3, 3] = rotations, positions, 1.0
    branch = int(branch_of(robot.analytic, motion.q_start[2:]))
    bounds = span_bounds(arm_geometry(robot, flange, branch), *elbow_limits(problem, robot.analytic))

    def moved(values: np.ndarray, sign: float) -> np.ndarray:
        p, m, q = values[0:-1:2], values[1:-1:2], values[2::2]
        edge = np.maximum(np.maximum(p, m), q) if sign > 0 else np.minimum(np.minimum(p, m), q)
        return edge + sign * 1.5 * np.abs(p - 2.0 * m + q)

    def per_interval(margin: np.ndarray, skip: np.ndarray) -> np.ndarray:
        per = margin.reshape(n, sub).min(axis=1)
        per[skip[:-1] | skip[1:]] = np.inf
        return np.where(np.isnan(per), np.inf, per)  # no bound there: left to the check at the samples

    within = beyond = np.full(n, np.inf)
    if geo.outer is not None and geo.outer_bound is not None:
        within = per_interval(moved(bounds.outer, -1.0) - farthest, geo.outer > geo.outer_bound)
    if geo.inner_bound is not None and geo.wrist_radius is not None:
        skip = (geo.inner_bound <= 0.0) | (geo.wrist_radius < geo.inner_bound)
        beyond = per_interval(nearest - moved(bounds.inner, 1.0), skip)
    return within, beyond


def wrist_between(problem, geo: Geometry, cart_at, substeps: int = 2 * BETWEEN_SUBSTEPS) -> bool:
    """Whether the law enters the wrist band between the constraint samples of segment ``geo``, on a grid
    ``substeps`` times finer (exact there; the band's edges move smoothly with the flange's orientation)."""
    assert geo.band is not None
    robot, motion = problem.robot, geo.motion
    times = geo.times
    n = len(times) - 1
    if n < 1:
        return False
    t = np.interp(np.arange(substeps * n + 1) / substeps, np.arange(n + 1), times)
    positions, rotations = motion.pose_at(t)
    flange = np.zeros((len(t), 4, 4))
    flange[:, :3, :3], flange[:, :3, 3], flange[:, 3, 3] = rotations, positions, 1.0
    band = WristBand.of(robot, flange, int(branch_of(robot.analytic, motion.q_start[2:])), problem.wrist, 0.0)
    return band is not None and bool(np.any(band.inside(cart_at(t))))


def _spline_acceleration_bound(spline: PlanarSpline) -> float:
    """max |c̈| [m/s²] of the law: c̈ is linear on a piece, so its ends bound it."""
    k = spline.knots
    starts = spline.acceleration(k[:-1])
    ends = np.column_stack([_piece_end_acc(spline.x), _piece_end_acc(spline.y)])
    return float(max(np.max(np.linalg.norm(starts, axis=1)), np.max(np.linalg.norm(ends, axis=1))))


def _piece_end_acc(s) -> np.ndarray:
    h = np.diff(s.knots)
    p0, p1, m0, m1 = s.values[:-1], s.values[1:], s.slopes[:-1], s.slopes[1:]
    return (6 * p0 + 2 * h * m0 - 6 * p1 + 4 * h * m1) / h**2


def joint1_turn(robot, motion: SegmentMotion, times: np.ndarray, cart: np.ndarray) -> float:
    """Joint 1's turn [rad] along the carriage positions ``cart`` (M, 2) [m] at ``times`` [s]: the
    closed-form shoulder angle's unwrapped change for UR arms, the flange's azimuth about the axis else."""
    positions, rotations = motion.pose_at(times)
    if robot.analytic is not None:
        q1 = shoulder_angles(robot, positions, rotations, cart, int(branch_of(robot.analytic, motion.q_start[2:])))
    else:
        rho = positions[:, :2] - np.asarray(robot.axis_xy, float) - cart
        q1 = np.arctan2(rho[:, 1], rho[:, 0])
    return float(np.sum(np.angle(np.exp(1j * np.diff(q1)))))


def _arm_check(problem, geo: Geometry, cart: np.ndarray) -> Finding | None:
    """For UR arms: the taught branch's closed-form IK exists at every constraint sample (reach) and keeps
    out of the wrist and elbow bands."""
    robot = problem.robot
    kin = robot.analytic
    if kin is None:
        return None
    from . import arm

    motion = geo.motion
    positions, rotations = motion.pose_at(geo.times)
    branch = int(arm.branch_of(kin, motion.q_start[2:]))
    shifted = positions.copy()
    shifted[:, :2] -= cart
    sols = kin.solve(base_targets(robot, shifted, rotations, np.zeros(len(cart))))[:, branch]
    bad = np.flatnonzero(~np.all(np.isfinite(sols), axis=1))
    if bad.size:
        k = int(bad[0])
        return _segment_finding(motion, Reason.REACH, f"at t = {geo.times[k]:.3f} s the flange is out of the arm's "
                                f"reach from the carriage at {_xy(cart[k])}", float(geo.times[k]))
    for key, joint, reason in (("wrist", 4, Reason.WRIST), ("elbow", 2, Reason.ELBOW)):
        band = float(getattr(problem, key, 0.0) or 0.0)
        if band <= 0:
            continue
        inside = np.flatnonzero(np.abs(np.sin(sols[:, joint])) < math.sin(band))
        if inside.size:
            k = int(inside[0])
            return _segment_finding(motion, reason, f"at t = {geo.times[k]:.3f} s the base path puts q{joint + 1} "
                                    f"inside the {key} band (|sin q{joint + 1}| = {abs(math.sin(sols[k, joint])):.4f})",
                                    float(geo.times[k]))
    return None


# -- the law ---------------------------------------------------------------------------------


#: The reasons of the arm's own conditions, on which a law planned without the elbow's bounds and the wrist
#: band's rows is planned again with them.
ARM_REASONS = (Reason.REACH, Reason.ELBOW, Reason.WRIST)


def solve(problem: CartProblem) -> CartLaw:
    """The corridor law with two cart axes (see the module docstring).

    The law is first planned without the elbow's bounds (they are sufficient conditions, short of the truth
    for tilted tools) and the wrist band's rows, as the one-axis corridor first plans with the reach hole
    alone; segments whose law the check then finds out of the arm's reach or in a band are planned again
    with them. A segment that this second law cannot plan for another reason keeps the first finding.
    """
    started = time.perf_counter()
    count = len(problem.motions)
    out, iterations, programs, converged = _plan(problem, [False] * count)
    steer = [isinstance(s, Finding) and s.reason in ARM_REASONS for s in out]
    if problem.robot.analytic is not None and any(steer):
        first = out
        out, more, more_programs, converged = _plan(problem, steer)
        iterations, programs = iterations + more, programs + more_programs
        out = [a if steer[j] and isinstance(b, Finding) and b.reason not in ARM_REASONS else b
               for j, (a, b) in enumerate(zip(first, out))]
    segments = tuple(s if s is not None else _generic_limits(problem, j) for j, s in enumerate(out))
    note = f"{programs} convex program(s)"
    return CartLaw("corridor", segments, time.perf_counter() - started, iterations, converged, note)


def _plan(problem: CartProblem, elbow: list[bool]) -> tuple[list[SegmentLaw | Finding | None], int, int, bool]:
    """Per segment its law or finding, the interior-point iterations and convex programs, and whether every run
    converged; ``elbow``: per segment, with the elbow's bounds."""
    count = len(problem.motions)
    extra, extra_wrist, extra_outer, extra_band = [0.0] * count, [0.0] * count, [0.0] * count, [0.0] * count
    rest = _rests(problem)
    velocity, acceleration = _limits(problem)
    iterations, programs, converged_all = 0, 0, True
    out: list[SegmentLaw | Finding | None] = [None] * count
    trials = one_axis.RestTrials(rest)
    budget, rounds = one_axis.BETWEEN_ROUNDS, 0  # rounds; each change of the rests adds one
    while rounds < budget:
        rounds += 1
        geometry: dict[int, Geometry] = {}
        out = [None] * count
        for j in range(count):
            g = _geometry(problem, j, extra[j], extra_wrist[j], extra_outer[j], elbow[j], extra_band[j])
            if isinstance(g, Finding):
                out[j] = g
            else:
                geometry[j] = g
        runs, current = [], []
        for j in range(count):
            if j in geometry:
                current.append(j)
            if current and (j not in geometry or rest[j + 1] or j == count - 1):
                runs.append(current)
                current = []
        dipped = False
        for run in runs:
            solved, spacing, data = None, KNOT_SPACING, None
            for _refine in range(one_axis.REFINEMENTS + 1):
                data = _prepare_run(problem, run, geometry, rest, spacing)
                solved = _solve_run(data, velocity, acceleration)
                iterations += solved.iterations
                programs += solved.programs
                if solved.spline is not None:
                    break
                spacing /= 2
            assert solved is not None and data is not None
            if solved.spline is None:
                finding = (_limits_finding(problem, run, data, velocity, acceleration) if problem.explain
                           else _generic_limits(problem, run[0]))
                for j in run:
                    out[j] = dataclasses.replace(finding, segment=problem.motions[j].index)
                # try passing the run's resting ends moving (the one-axis corridor's trials)
                changed = trials.failed(run, count)
                budget += int(changed)
                dipped = dipped or changed
                continue
            converged_all &= solved.converged
            spline = solved.spline
            amax = _spline_acceleration_bound(spline)
            for j in run:
                geo = geometry[j]
                m = geo.motion
                cart = spline.at(geo.times)[0]
                cart[0], cart[-1] = geo.start, geo.end

                def flange(t, m=m):
                    return m.position_at(t)[:, :2] - np.asarray(problem.robot.axis_xy, float)

                def cart_at(t, s=spline):
                    return s.at(t)[0]

                between = clearance_between(geo.times, flange, cart_at, amax)
                if float(between.min(initial=np.inf)) <= geo.keep:
                    extra[j] += geo.keep - float(between.min()) + 1e-6
                    dipped = True
                if geo.wrist is not None:
                    def wrist_at(t, m=m):
                        p, r = m.pose_at(t)
                        return _wrist_centres(problem.robot, p, r)[:, :2] - np.asarray(problem.robot.axis_xy, float)

                    between_w = clearance_between(geo.times, wrist_at, cart_at, amax)
                    if float(between_w.min(initial=np.inf)) <= geo.reach:
                        extra_wrist[j] += geo.reach - float(between_w.min()) + 1e-6
                        dipped = True
                within, beyond = (float(v.min(initial=np.inf)) for v in elbow_between(problem, geo, cart_at, amax))
                if within <= 0.0:
                    extra_outer[j] += 1e-6 - within
                    dipped = True
                if beyond <= 0.0:
                    extra_wrist[j] += 1e-6 - beyond
                    dipped = True
                if geo.band is not None and wrist_between(problem, geo, cart_at):
                    extra_band[j] += WRIST_PAD
                    dipped = True
                turn = joint1_turn(problem.robot, m, geo.times, cart)
                if abs(turn - geo.turn) > TURN_RESIDUAL_TOLERANCE:
                    out[j] = _segment_finding(m, Reason.WINDING, "the base path turns joint 1 by "
                                              f"{say(turn, 'angle', '.3f')}, the taught joints by "
                                              f"{say(geo.turn, 'angle', '.3f')}")
                    continue
                checked = _arm_check(problem, geo, cart)
                if checked is not None:
                    out[j] = checked
                    continue
                positions = spline.at(m.times)[0]
                positions[0], positions[-1] = geo.start, geo.end
                out[j] = SegmentLaw(m, positions, spline=spline,
                                    note=f"class {geo.n:+d}, {solved.programs} convex program(s)")
        if not dipped:
            break
    return out, iterations, programs, converged_all


# -- when the limits admit no law ------------------------------------------------------------


def _describe(velocity, acceleration) -> str:
    parts = []
    kinds: tuple[tuple[str, tuple, Quantity], ...] = (("cart.max_velocity", velocity, "velocity"),
                                                      ("cart.max_acceleration", acceleration, "acceleration"))
    for name, values, quantity in kinds:
        given = [f"{AXES[a]} {say(v, quantity)}" for a, v in enumerate(values) if v]
        if given:
            parts.append(f"{name} ({', '.join(given)})")
    return " and ".join(parts) or "the travel"


def _generic_limits(problem, j: int) -> Finding:
    motion = problem.motions[j]
    velocity, acceleration = _limits(problem)
    return _segment_finding(motion, Reason.CART_LIMITS, f"no base law within {_describe(velocity, acceleration)} keeps "
                            f"to the admissible region the taught joints require between {motion.start_name} and "
                            f"{motion.end_name}")


def _feasible(data: _Run, velocity, acceleration) -> PlanarSpline | None:
    """A law of the first convex program (every later one is feasible too), or None."""
    return _solve_run(data, velocity, acceleration, max_programs=1, max_iterations=HINT_ITERATIONS).spline


def _measured(spline: PlanarSpline, kind: str, axis: int) -> float:
    """The law's largest speed [m/s] or acceleration [m/s²] along ``axis`` (on a fine grid)."""
    t = np.linspace(spline.knots[0], spline.knots[-1], 20 * len(spline.knots))
    if kind == "velocity":
        return float(np.max(np.abs(spline.at(t)[1][:, axis])))
    return float(np.max(np.abs(spline.acceleration(t)[:, axis])))


def _limits_finding(problem, run: list[int], data: _Run, velocity, acceleration) -> Finding:
    """Which limit stops the law.

    Each limit is relaxed on its own; the law found without it needs some value of it, and the limit
    that needs the smallest increase (and passes the first convex program with it) is named.
    """
    motion = problem.motions[run[0]]
    lead = _generic_limits(problem, run[0])
    limited = [(kind, axis) for kind, values in (("velocity", velocity), ("acceleration", acceleration))
               for axis in (0, 1) if values[axis]]
    if not limited or _feasible(data, (None, None), (None, None)) is None:
        return lead

    def with_value(kind, axis, value):
        v, a = list(velocity), list(acceleration)
        (v if kind == "velocity" else a)[axis] = value
        return tuple(v), tuple(a)

    best = None
    for kind, axis in limited:
        relaxed = _feasible(data, *with_value(kind, axis, None))
        if relaxed is None:
            continue
        current = (velocity if kind == "velocity" else acceleration)[axis]
        need = max(_measured(relaxed, kind, axis), current) * (1.0 + 1e-6)
        if best is None or need / current < best[2] / best[3]:
            best = (kind, axis, need, current)
    if best is None:
        return lead
    kind, axis, high, current = best
    if _feasible(data, *with_value(kind, axis, high)) is None:  # the measure on a fine grid fell short
        return lead
    key = "max_velocity" if kind == "velocity" else "max_acceleration"
    quantity: Quantity = "velocity" if kind == "velocity" else "acceleration"
    segments = ", ".join(f"{problem.motions[j].start_name} -> {problem.motions[j].end_name}" for j in run)
    # ``high`` passes the first convex program only: a higher limit pads the samples more (its law may then
    # need more still), so the finding names the limit and leaves its value to check's hints, which plan it
    return _segment_finding(motion, Reason.CART_LIMITS, f"the {AXES[axis]} axis needs more {kind} to keep to the "
                            f"admissible region the taught joints require ({segments}) than cart.{key} "
                            f"{say(current, quantity)} for {AXES[axis]} allows ('cobotplan check' looks for a value "
                            "that plans)")
