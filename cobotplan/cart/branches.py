"""Which side of each blob the cart passes: the winding the taught joints require.

Passing a blob above instead of below changes how far the flange turns around
joint 1's axis by ``blob.winding`` full turns, and joint 1 follows the flange.
The taught joints fix that total turn, so they fix the sum of the windings of
the blobs passed above. Among the side choices that give it, and that the rail
allows, we take the cheapest by a dynamic programme over blobs whose state is
the winding accumulated so far: O(blobs × windings), no enumeration.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..motion import SegmentMotion
from ..robot import Robot
from .region import ABOVE, BELOW, Blob, Region

#: Largest disagreement [rad] between the taught and the geometric turn that is still
#: explained by whole turns (anything larger means the arm's wrist geometry moved a lot).
TURN_RESIDUAL_TOLERANCE = 0.5


@dataclass(frozen=True)
class SideChoice:
    """Sides of the blobs of one segment.

    Attributes:
        sides: BELOW or ABOVE per blob, in time order.
        found: False when no side choice gives the taught winding within the rail.
        required_turns: Extra whole turns (above vs. the reference) the taught joints need.
        detail: Evidence when ``found`` is False.
        reachable: Extra turns that some allowed side choice gives (for hints).
    """

    sides: tuple[int, ...]
    found: bool
    required_turns: int
    detail: str = ""
    reachable: tuple[int, ...] = ()


def azimuth_in_link1(robot: Robot, q_arm: np.ndarray) -> float:
    """Azimuth [rad] of the flange about joint 1's axis, measured in joint 1's own frame."""
    m, d = robot.model, robot.data
    s = pin.computeJointJacobians(m, d, np.asarray(q_arm, dtype=float))[3:, 0]  # axis, base frame
    p = d.oMi[1].actInv(pin.updateFramePlacement(m, d, robot.flange_id).translation)
    a = d.oMi[1].rotation.T @ s  # the axis in joint 1's frame
    a = a / np.linalg.norm(a)
    ref = np.array([1.0, 0.0, 0.0]) if abs(a[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = ref - (ref @ a) * a
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(a, e1)
    return math.atan2(float(p @ e2), float(p @ e1))


def taught_turn(robot: Robot, motion: SegmentMotion) -> float:
    """Change [rad] of the flange's world azimuth about the axis that the taught joints imply
    (for arms without the closed-form kinematics), on one cart axis or two."""
    qa, qb = motion.q_start[motion.axes:], motion.q_end[motion.axes:]
    beta = azimuth_in_link1(robot, qb) - azimuth_in_link1(robot, qa)
    beta = math.remainder(beta, 2 * math.pi)
    sign = 1.0 if robot.axis_direction_world[2] > 0 else -1.0
    return sign * (float(qb[0] - qa[0]) + beta)


def reference_law(reg: Region, blobs: list[Blob], cart_start: float, cart_end: float,
                  sides: tuple[int, ...] | None = None, pad: float | None = None) -> np.ndarray:
    """Linear cart law pushed out of every blob to its side (forced side, else ``sides``, else below)."""
    n = len(reg.times)
    x = np.linspace(cart_start, cart_end, n)
    pad = 1e-3 * reg.radius if pad is None else pad
    for b, blob in enumerate(blobs):
        side = blob.forced if blob.forced is not None else (sides[b] if sides else BELOW)
        idx = blob.span
        if side == BELOW:
            x[idx] = np.minimum(x[idx], reg.lower[idx] - pad)
        else:
            x[idx] = np.maximum(x[idx], reg.upper[idx] + pad)
    x[0], x[-1] = cart_start, cart_end
    return x


def corridor_bounds(reg: Region, blobs: list[Blob], sides: tuple[int, ...],
                    rail: tuple[float, float]) -> tuple[np.ndarray, np.ndarray]:
    """Per-sample admissible interval [lo, hi] [m] for the chosen sides."""
    n1 = len(reg.times)
    lo, hi = np.full(n1, float(rail[0])), np.full(n1, float(rail[1]))
    for blob, side in zip(blobs, sides):
        idx = blob.span
        if side == BELOW:
            hi[idx] = np.minimum(hi[idx], reg.lower[idx])
        else:
            lo[idx] = np.maximum(lo[idx], reg.upper[idx])
    return lo, hi


def side_cost(reg: Region, blob: Blob, side: int, cart_start: float, cart_end: float) -> float:
    """Cost proxy [m²·s] of passing ``blob`` on ``side``: squared push of the linear law out of it."""
    n = len(reg.times)
    idx = blob.span
    lin = np.linspace(cart_start, cart_end, n)[idx]
    push = lin - reg.lower[idx] if side == BELOW else reg.upper[idx] - lin
    dt = reg.times[1] - reg.times[0]
    return float(np.sum(np.maximum(push, 0.0) ** 2) * dt)


def choose_sides(robot: Robot, motion: SegmentMotion, reg: Region, blobs: list[Blob],
                 rail: tuple[float, float], allowed: list[tuple[bool, bool]] | None = None,
                 turns: int | None = None) -> SideChoice:
    """The cheapest sides that give the taught winding and fit the rail (or ``allowed``).

    Args:
        allowed: Per blob, whether (below, above) are usable; defaults to the rail test.
        turns: Extra turns to realise instead of the taught ones (to explore alternatives).
    """
    cart_start, cart_end = float(motion.q_start[0]), float(motion.q_end[0])
    if allowed is None:
        allowed = [(reg.fits_rail(blob, BELOW, rail), reg.fits_rail(blob, ABOVE, rail)) for blob in blobs]
    reference = reference_law(reg, blobs, cart_start, cart_end)
    need = taught_turn(robot, motion) - reg.azimuth_change(reference)
    residual = abs(need - 2 * math.pi * round(need / (2 * math.pi)))
    if turns is None:
        turns = round(need / (2 * math.pi))
    elif residual > TURN_RESIDUAL_TOLERANCE:
        residual = 0.0  # an explicit request: the taught joints do not matter
    if residual > TURN_RESIDUAL_TOLERANCE:
        return SideChoice(tuple(BELOW for _ in blobs), False, turns,
                          f"the taught joints turn the arm {math.degrees(residual):.0f} deg away from any "
                          "whole number of turns the flange's path allows")
    # Dynamic programme: state = turns accumulated by free blobs passed above.
    best: dict[int, tuple[float, tuple[int, ...]]] = {0: (0.0, ())}
    for b, blob in enumerate(blobs):
        options = [blob.forced] if blob.forced is not None else [BELOW, ABOVE]
        nxt: dict[int, tuple[float, tuple[int, ...]]] = {}
        for side in options:
            if not allowed[b][side] and blob.forced is None:
                continue
            gain = blob.winding if (side == ABOVE and blob.forced is None) else 0
            cost = side_cost(reg, blob, side, cart_start, cart_end)
            for w, (c, path) in best.items():
                key, total = w + gain, c + cost
                if key not in nxt or total < nxt[key][0]:
                    nxt[key] = (total, path + (side,))
        best = nxt
    if turns in best:
        return SideChoice(best[turns][1], True, turns)
    reachable = tuple(sorted(best))
    return SideChoice(tuple(BELOW for _ in blobs), False, turns,
                      f"the taught joints need the arm to turn {turns:+d} extra time(s) around joint 1, "
                      f"the sides the rail allows give {', '.join(f'{w:+d}' for w in reachable) or 'none'}",
                      reachable)
