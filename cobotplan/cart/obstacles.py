"""What the arm adds to the corridor: its own forbidden cart intervals, and the turn the taught joints fix.

For UR-structured arms (the closed-form kinematics exists), the taught branch's IK must
exist and keep clear of the arm's reach limits and, when asked, of the wrist and elbow
bands: :mod:`.arm` gives those forbidden cart intervals per sample. The turn a cart law
must realise is joint 1's own: the closed-form shoulder angle of the taught branch along
the law, against the taught q1's change. For other arms only the flange's cylinder
applies, and the turn is the flange's azimuth about joint 1's axis against the turn the
taught joints imply.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..findings import Finding, Reason
from ..motion import SegmentMotion
from ..program.units import say
from .branches import taught_turn

if TYPE_CHECKING:  # .arm is imported where it is used
    from .arm import ArmGeometry, ArmIntervals


@dataclass(frozen=True)
class ArmObstacles:
    """Forbidden cart intervals [m] per sample (M, K) from the arm, each column with its cause.

    ``lazy``: the arm's intervals when they hold the inner reach hole only (the cheap part); a
    law planned with them is then checked against the other conditions by :func:`violated`.
    ``margin``: the reach hole's margin beyond d4 [m] they were computed with.
    ``geometry``: the taught branch's :class:`~.arm.ArmGeometry` at the samples (UR arms).
    """

    lower: np.ndarray
    upper: np.ndarray
    causes: tuple[Reason, ...]
    lazy: ArmIntervals | None = None
    margin: float = 0.0
    geometry: ArmGeometry | None = None


#: Extra distance [m] the wrist centre keeps from the inner reach hole's edge, where the two
#: shoulder branches meet and the IK is singular.
REACH_MARGIN = 1e-3
#: The reason each of the arm's causes is reported under.
_REASONS = {"shoulder-reach": Reason.REACH, "elbow-reach": Reason.REACH, "outer-reach": Reason.REACH,
            "wrist": Reason.WRIST, "elbow": Reason.ELBOW}


def _flange_poses(motion: SegmentMotion, times: np.ndarray) -> np.ndarray:
    positions, rotations = motion.pose_at(times)
    flange = np.zeros((len(times), 4, 4))
    flange[:, :3, :3], flange[:, :3, 3], flange[:, 3, 3] = rotations, positions, 1.0
    return flange


def arm_obstacles(problem, j: int, times: np.ndarray, full: bool = True) -> ArmObstacles | Finding:
    """The arm's forbidden intervals on segment ``j``'s constraint grid (:func:`.arm.forbidden_intervals`),
    or the finding that a taught waypoint of the segment is itself inside the wrist or elbow band.

    ``full=False`` (UR arms): the inner reach hole only, the rest to be checked on the law
    (:func:`violated`); the elbow's reach and the bands seldom bind, and their roots cost most.
    """
    from . import arm

    motion, robot = problem.motions[j], problem.robot
    kin = robot.analytic
    for key, joint, reason in (("wrist", 4, Reason.WRIST), ("elbow", 2, Reason.ELBOW)):
        band = getattr(problem, key)
        if band <= 0 or kin is None:
            continue
        for name, q in ((motion.start_name, motion.q_start), (motion.end_name, motion.q_end)):
            value = abs(math.sin(float(q[1 + joint])))
            if value < math.sin(band):
                return Finding(motion.index, reason,
                               f"{reason}: waypoint '{name}' is taught with |sin q{joint + 1}| = {value:.4f}, "
                               f"inside the {key} band (|sin q{joint + 1}| >= sin({say(band, 'angle')}) = "
                               f"{math.sin(band):.4f})",
                               motion.t0 if q is motion.q_start else motion.t1)
    branch = None if kin is None else int(arm.branch_of(kin, motion.q_start[1:]))
    # the wider berth the planner keeps from the axis for joint speeds applies to the reach hole too
    margin = REACH_MARGIN + problem.segment(j).keep_radius - problem.clearance
    lazy = not full and kin is not None
    found = arm.forbidden_intervals(robot, _flange_poses(motion, times), branch, problem.wrist, problem.elbow,
                                    reach_margin=margin, rail=problem.rail, hole_only=lazy)
    return ArmObstacles(*_dilated(found.lower, found.upper), tuple(_REASONS[str(c)] for c in found.causes) * 3,
                        found if lazy else None, margin, found.geometry)


def violated(obstacles: ArmObstacles, problem, x: np.ndarray) -> bool:
    """Whether cart positions ``x`` (M,) [m] at the samples break a condition that lazy obstacles
    left out (the elbow's reach, the bands): each sample is held against its own and its
    neighbours' positions, as the dilated intervals are."""
    from . import arm

    if obstacles.lazy is None:
        return False
    x = np.asarray(x, dtype=float)
    near = np.column_stack([x, np.r_[x[:1], x[:-1]], np.r_[x[1:], x[-1:]]])
    codes = arm.classify(obstacles.lazy, near, problem.wrist, problem.elbow, obstacles.margin)
    return bool(np.any(codes >= 2))


def _dilated(lower: np.ndarray, upper: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each sample's forbidden set joined with its neighbours' (the boundaries move between samples)."""
    def shifted(a: np.ndarray, by: int) -> np.ndarray:
        out = np.roll(a, by, axis=0)
        out[0 if by > 0 else -1] = a[0 if by > 0 else -1]
        return out

    return (np.column_stack([lower, shifted(lower, 1), shifted(lower, -1)]),
            np.column_stack([upper, shifted(upper, 1), shifted(upper, -1)]))


def turn_measure(problem, j: int, times: np.ndarray, geometry=None):
    """``(angle, taught)``: ``angle(k, x)`` joint 1's wrapped angle at samples k of ``times`` for
    cart positions x, and the change of it [rad] the taught joints imply. ``geometry``: the taught
    branch's geometry at ``times`` when already known (UR arms)."""
    from . import arm

    motion, robot = problem.motions[j], problem.robot
    kin = robot.analytic
    if kin is None:
        positions = motion.pose_at(times)[0]
        x_rel = positions[:, 0] - robot.axis_xy[0]
        y_rel = positions[:, 1] - robot.axis_xy[1]

        def azimuth(k, x):
            return np.arctan2(y_rel[k], x_rel[k] - x)

        return azimuth, taught_turn(robot, motion)
    if geometry is None:
        geometry = arm.arm_geometry(robot, _flange_poses(motion, times), int(arm.branch_of(kin, motion.q_start[1:])))

    def angle(k, x):
        return geometry.shoulder_angle(np.asarray(x, dtype=float), samples=np.asarray(k))

    return angle, float(motion.q_end[1] - motion.q_start[1])
