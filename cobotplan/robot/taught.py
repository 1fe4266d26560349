"""The taught program held against its robot: the model it names and the checks that need it.

:func:`robot_for` loads the program's robot (mount and tool from the program);
:func:`check_against_robot` checks the taught joints against the model's limits,
recorded poses against forward kinematics, arc vias against the TCP
positions (the flange's without a TCP), and the wrist and elbow bands against the arm's
structure.
Values in messages are shown in the program's units.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np
import pinocchio as pin

from ..errors import InputError, InputProblem, RobotModelError
from ..program import Program
from ..program.messages import capped, degrees_hint

#: Largest accepted distance between a recorded pose and forward kinematics [m].
POSE_POSITION_TOLERANCE = 1e-3
#: Largest accepted rotation angle between a recorded pose and forward kinematics [rad].
POSE_ROTATION_TOLERANCE = 1e-3
#: Length scale below which an arc's via counts as collinear or coincident [m].
ARC_DEGENERACY_TOLERANCE = 1e-6


def pose_to_se3(pose: Iterable[float]) -> pin.SE3:
    """[x, y, z, phi, theta, psi] (R = Rz(phi) Ry(theta) Rx(psi)) -> SE3."""
    x, y, z, phi, theta, psi = map(float, pose)
    return pin.SE3(pin.rpy.rpyToMatrix(psi, theta, phi), np.array([x, y, z]))


def se3_to_pose(placement: pin.SE3) -> tuple[float, ...]:
    """SE3 -> [x, y, z, phi, theta, psi] with R = Rz(phi) Ry(theta) Rx(psi)."""
    roll, pitch, yaw = pin.rpy.matrixToRpy(placement.rotation)
    x, y, z = placement.translation
    return (float(x), float(y), float(z), float(yaw), float(pitch), float(roll))


def _fmt(values: Iterable[float]) -> str:
    return "[" + ", ".join(f"{v:.6g}" for v in values) + "]"


def _shown(program: Program, position: Iterable[float]) -> str:
    """A world position [m] in the program's length unit: ``'[x, y, z] mm'``."""
    units = program.units
    return _fmt(units.from_si(v, "length") for v in position) + f" {units.name('length')}"


def _shown_pose(program: Program, pose: Iterable[float]) -> str:
    """[x, y, z, phi, theta, psi] (SI) in the program's units: ``'[...] (mm, deg)'``."""
    units = program.units
    values = list(pose)
    written = [units.from_si(v, "length") for v in values[:3]] + [units.from_si(v, "angle") for v in values[3:]]
    return f"{_fmt(written)} ({units.name('length')}, {units.name('angle')})"


def _tcp_in_world(robot, cart: tuple[float, ...], arm) -> pin.SE3:
    """The TCP (the flange without a TCP) in the world with the carriage at ``cart`` (x, or x and y) [m]:
    the taught primitives and recorded poses are the TCP's."""
    if len(cart) == 1:
        return robot.tcp_in_world(np.concatenate((cart, arm)))
    offset = pin.SE3(np.eye(3), np.array([0.0, float(cart[1]), 0.0]))
    return offset * robot.base_in_world(float(cart[0])) * robot.tcp_in_base(arm)


def check_against_robot(program: Program, robot, limits: bool = True) -> None:
    """Check the taught data against the robot model.

    Problems: arm joints outside the model's limits (with a units hint when the
    value looks like degrees; not with ``limits=False``, for a command that shows
    them instead), a recorded ``pose`` that disagrees with forward
    kinematics by more than 1 mm or 1 mrad, an arc whose ``via`` is collinear
    with or coincident with its end positions, a ``singularity.wrist`` or
    ``elbow`` band on an arm without the UR kinematic structure.

    Raises:
        InputError: with every such problem, located.
    """
    problems: list[InputProblem] = []
    units = program.units
    lower, upper = np.asarray(robot.lower, float), np.asarray(robot.upper, float)
    names = robot.joint_names
    point = "TCP" if robot.has_tcp else "flange"
    eps = 1e-9
    n = program.cart_axes_count
    positions = []
    for i, (wp, cart, arm) in enumerate(zip(program.waypoints, program.cart_positions, program.arm_joints)):
        q = np.asarray(arm, dtype=float)
        for k in range(len(names)):
            v = q[k]
            if limits and not (lower[k] - eps <= v <= upper[k] + eps):
                hint = "teach a value inside the joint limits"
                degrees = degrees_hint(float(v), float(lower[k]), float(upper[k]), units)
                problems.append(program.problem(
                    ("waypoints", i, "joints", n + k),
                    f"{names[k]} = {units.show(float(v), 'angle')} is outside the model's limits "
                    f"[{units.from_si(float(lower[k]), 'angle'):.6g}, {units.from_si(float(upper[k]), 'angle'):.6g}] "
                    f"{units.name('angle')}",
                    f"{hint}; {degrees}" if degrees else hint))
        fk = _tcp_in_world(robot, cart, q)
        positions.append(np.array(fk.translation, dtype=float))
        if wp.pose is not None:
            given = pose_to_se3(wp.pose)
            dist = float(np.linalg.norm(given.translation - fk.translation))
            angle = float(np.linalg.norm(pin.log3(given.rotation.T @ fk.rotation)))
            if dist > POSE_POSITION_TOLERANCE or angle > POSE_ROTATION_TOLERANCE:
                problems.append(program.problem(
                    ("waypoints", i, "pose"),
                    f"the recorded pose {_shown_pose(program, wp.pose)} disagrees with the forward kinematics "
                    f"of its joints {_shown_pose(program, se3_to_pose(fk))} by {dist * 1e3:.3f} mm and "
                    f"{angle * 1e3:.3f} mrad",
                    "allowed: 1 mm and 1 mrad; re-record the pose, or remove it to use the "
                    "forward kinematics"))
    for i, wp in enumerate(program.waypoints):
        if i == 0 or wp.move != "arc" or wp.via is None:
            continue
        a, b, v = positions[i - 1], positions[i], np.asarray(wp.via, dtype=float)
        tol = ARC_DEGENERACY_TOLERANCE
        loc = ("waypoints", i, "via")
        hint = "give a point on the intended arc, off the straight line between its ends"
        if np.linalg.norm(v - a) < tol or np.linalg.norm(v - b) < tol:
            end = program.waypoints[i - 1].name if np.linalg.norm(v - a) < tol else wp.name
            problems.append(program.problem(
                loc, f"via {_shown(program, v)} coincides with the {point} position of waypoint '{end}' "
                "(no unique circle)", hint))
            continue
        chord = b - a
        length = float(np.linalg.norm(chord))
        if length < tol:
            problems.append(program.problem(
                loc, f"the arc's ends coincide at {_shown(program, a)} (no unique circle)",
                "an arc needs two different end positions; use a line or move an end"))
            continue
        dist = float(np.linalg.norm(np.cross(v - a, chord))) / length
        if dist < tol:
            problems.append(program.problem(
                loc, f"via {_shown(program, v)} is collinear with the {point} positions {_shown(program, a)} and "
                f"{_shown(program, b)} (no unique circle; {units.show(dist, 'length')} from the line)", hint))
    bands = [key for key in ("wrist", "elbow") if key in program.singularity.model_fields_set]  # set, even to 0
    if bands and robot.analytic is None:
        for key in bands:
            problems.append(program.problem(
                ("singularity", key),
                f"the {key} band needs an arm with the UR kinematic structure, and '{robot.name}' has not",
                f"remove singularity.{key}: only the shoulder's radius applies to this arm"))
    if problems:
        raise capped(program.path, problems)


def robot_for(program: Program):
    """The program's :class:`~cobotplan.robot.Robot` (URDF paths relative to the program file).

    Raises:
        InputError: a located problem at the robot field the model error names.
    """
    from .model import load_robot, mount_placement

    spec = program.robot
    tcp = None if spec.tcp is None else mount_placement(spec.tcp.xyz, spec.tcp.rpy)
    try:
        return load_robot(spec.model, spec.urdf, spec.flange,
                          mount_placement(spec.mount.xyz, spec.mount.rpy),
                          base_dir=program.path.parent, tcp=tcp, axes=program.cart_axes_count)
    except RobotModelError as exc:
        loc = tuple(p for p in exc.field.split(".") if p)
        hint = _mount_hint(program) if exc.field == "robot.mount" else ""
        raise InputError([program.source.problem(loc, exc.message, hint)]) from None


#: A roll or pitch this close [rad] (0.06 deg) to 0 or ±pi without being it is an upright or inverted mount
#: written short (3.14159 for pi).
WRITTEN_SHORT = 1e-3


def _mount_hint(program: Program) -> str:
    """How to write a mount's roll and pitch that miss 0 or ±pi by a little (in the program's angle
    unit), or "" when they miss by more."""
    units = program.units
    fixes = []
    for name, value in zip(("roll", "pitch"), program.robot.mount.rpy[:2]):
        for exact in (0.0, math.pi, -math.pi):
            if value != exact and abs(value - exact) < WRITTEN_SHORT:
                if exact and units.angle == "rad":
                    shown = f"{'-' if exact < 0 else ''}pi to full precision ({exact!r})"
                else:
                    shown = units.show(exact, "angle").split()[0]
                fixes.append(f"write the {name} as {shown}")
    return "; ".join(fixes)

