"""ROS 2 export: a FollowJointTrajectory goal (YAML) and the same JointTrajectory as a ROS 2 bag.

The UR ROS 2 driver and MoveIt take ``trajectory_msgs/msg/JointTrajectory`` through
the ``control_msgs/action/FollowJointTrajectory`` action of ros2_controllers'
joint_trajectory_controller (JTC). The cart is a named prismatic joint in m per cart
axis, listed before the arm joints: by default ``rail`` on one axis, ``rail_x`` and ``rail_y``
(world x, then y) on a planar cart or gantry (:func:`default_cart_joint_names`). Each
point holds the positions, velocities and accelerations of every rail and arm joint.

Points: a subset of the dense rows (rows at the controller period with their exact
velocities, the plan at a rate), with positions, velocities and
accelerations (central differences of the exact velocities in time, one-sided at the
ends). Given all three, JTC's ``spline`` interpolation is quintic between two points:
:func:`jtc_quintic` is its formula (ros2_controllers, joint_trajectory_controller
``Trajectory::interpolate_between_points``), with the segment's duration and the time
into it taken from whole nanoseconds as the controller does. The points are chosen by
:func:`cobotplan.outputs.decimate.decimate` so that this quintic stays within the bound
(flange 0.1 mm, joints 1e-3 rad, each cart axis 0.1 mm by default) of every dense row, by forward
kinematics, and are at most ``max_points`` (default 1000: some drivers cap a trajectory
at 100 or 1,000 points); :class:`TooManyPoints` says how many the bound needs.

``time_from_start`` is each point's row time rounded to the nanosecond, converted one by
one from the exact binary value of the row time (integer arithmetic, no accumulation),
so rows at k / rate get k * 10^9 / rate ns exactly whenever that is whole.

JTC's own checks: the first point is the first row (time 0: no interpolation from the
current state, so start the goal with the arm and cart at rest there); a plan that ends
moving (``timing: linear``) has a last point with non-zero velocity, which JTC refuses
unless ``allow_nonzero_velocity_at_trajectory_end`` is true.

The bag (:func:`write_bag`) holds one JointTrajectory message on a topic (default
:data:`DEFAULT_TOPIC`, the topic a JTC named joint_trajectory_controller listens to),
written with the ``rosbags`` library: rosbag2 format version 8, sqlite3 storage, no ROS
install needed.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path
from typing import Literal

import numpy as np

from ..plan import Trajectory
from ..program.units import SI
from ..robot import Robot
from ..verify import Bounds
from .decimate import DEFAULT_BOUND, Bound, Decimation, Reference, decimate
from .files import Staging

DEFAULT_MAX_POINTS = 1000
#: Default ROS joint names of the cart's axes: one rail, or two (x, then y).
DEFAULT_RAIL_JOINTS = ("rail",)
DEFAULT_PLANAR_JOINTS = ("rail_x", "rail_y")
DEFAULT_TOPIC = "/joint_trajectory_controller/joint_trajectory"
MESSAGE_TYPE = "trajectory_msgs/msg/JointTrajectory"
#: rosbag2 metadata version written (rosbags writes 8 or 9; 8 is read by more releases).
BAG_VERSION: Literal[8] = 8
NANOSECONDS = 10**9

_NAME = re.compile(r"[A-Za-z][A-Za-z0-9_]*\Z")
_TOPIC = re.compile(r"/?[A-Za-z_][A-Za-z0-9_]*(/[A-Za-z_][A-Za-z0-9_]*)*\Z")


class TooManyPoints(ValueError):
    """The bound needs more points than allowed; ``needed`` is how many it needs."""

    def __init__(self, needed: int, max_points: int, message: str):
        super().__init__(message)
        self.needed = needed
        self.max_points = max_points


# -- option checks ---------------------------------------------------------------------------------


def check_max_points(max_points: int) -> None:
    """Raise ValueError unless ``max_points`` is a whole number >= 2."""
    if isinstance(max_points, bool) or not isinstance(max_points, int) or max_points < 2:
        raise ValueError(f"max_points must be a whole number >= 2 (the first and the last row), got {max_points!r}")


def check_joint_name(name: str) -> None:
    """Raise ValueError unless ``name`` is a ROS name (a letter, then letters, digits or '_')."""
    if not _NAME.match(name or ""):
        raise ValueError(f"joint name {name!r} is not a ROS name (a letter, then letters, digits or '_')")


def default_cart_joint_names(n_cart: int) -> tuple[str, ...]:
    """The default ROS joint names of ``n_cart`` cart axes: ``rail``, or ``rail_x`` and ``rail_y``."""
    if n_cart == 1:
        return DEFAULT_RAIL_JOINTS
    if n_cart == 2:
        return DEFAULT_PLANAR_JOINTS
    raise ValueError(f"the cart has one or two axes, got {n_cart}")


def check_cart_joint_names(names: tuple[str, ...], n_cart: int, arm_names: tuple[str, ...]) -> None:
    """Raise ValueError unless there is one ROS name per cart column, all different from each other and the arm's."""
    if len(names) != n_cart:
        columns = "1 cart column" if n_cart == 1 else f"{n_cart} cart columns"
        given = f" ({', '.join(names)})" if names else ""
        raise ValueError(f"the trajectory has {columns}: give one cart joint name per column, got {len(names)}{given}")
    for name in names:
        check_joint_name(name)
    if len(set(names + arm_names)) != len(names) + len(arm_names):
        raise ValueError(f"joint names must differ: {', '.join(names + arm_names)}")


def check_topic(topic: str) -> None:
    """Raise ValueError unless ``topic`` is a ROS topic name (e.g. /arm_controller/joint_trajectory)."""
    if not _TOPIC.match(topic or "") or "__" in topic:
        raise ValueError(f"topic {topic!r} is not a ROS topic name (names of letters, digits and '_' "
                         "separated by '/', e.g. /joint_trajectory_controller/joint_trajectory)")


# -- the controller's interpolation ---------------------------------------------------------------


def jtc_quintic(p0, v0, a0, p1, v1, a1, duration, elapsed):
    """joint_trajectory_controller's position on a quintic segment (its coefficients and sum, in its order).

    Args:
        p0, v0, a0, p1, v1, a1: Positions, velocities and accelerations at both points.
        duration: The segment's duration T [s] (> 0).
        elapsed: Time into the segment t [s], in [0, T].
    """
    T1 = duration
    T2 = T1 * T1
    T3 = T2 * T1
    T4 = T3 * T1
    T5 = T4 * T1
    c0 = p0
    c1 = v0
    c2 = 0.5 * a0
    c3 = (-20.0 * p0 + 20.0 * p1 - 3.0 * a0 * T2 + a1 * T2 - 12.0 * v0 * T1 - 8.0 * v1 * T1) / (2.0 * T3)
    c4 = (30.0 * p0 - 30.0 * p1 + 3.0 * a0 * T2 - 2.0 * a1 * T2 + 16.0 * v0 * T1 + 14.0 * v1 * T1) / (2.0 * T4)
    c5 = (-12.0 * p0 + 12.0 * p1 - a0 * T2 + a1 * T2 - 6.0 * v0 * T1 - 6.0 * v1 * T1) / (2.0 * T5)
    t1 = elapsed
    t2 = t1 * t1
    t3 = t2 * t1
    t4 = t3 * t1
    t5 = t4 * t1
    return c0 + t1 * c1 + t2 * c2 + t3 * c3 + t4 * c4 + t5 * c5


def nanoseconds(times: np.ndarray) -> np.ndarray:
    """Row times [s] rounded to whole nanoseconds (half to even), each from its exact binary value (int64).

    The product t * 10^9 in floating point is within a millionth of a nanosecond of the
    exact one for t below 10^6 s; only where it lies within 10^-3 ns of a half is the
    exact rational product rounded instead, so the result is that of exact arithmetic.
    """
    t = np.asarray(times, dtype=float)
    if np.any(np.abs(t) >= 1e6):
        raise ValueError("row times must be below 10^6 s")
    x = t * NANOSECONDS
    out = np.rint(x)
    for k in np.flatnonzero(np.abs(np.abs(x - np.floor(x)) - 0.5) < 1e-3).tolist():
        out[k] = round(Fraction(float(t[k])) * NANOSECONDS)
    return out.astype(np.int64)


@dataclass(frozen=True)
class Ros2Trajectory:
    """The JointTrajectory's points and what they were chosen from.

    Attributes:
        joint_names: Cart joints then arm joints.
        time_from_start: Each point's time [ns] (int64).
        positions, velocities, accelerations: (K, columns) [m or rad, per s, per s^2].
        decimation: The points' rows and their deviation, measured on every dense row.
    """

    joint_names: tuple[str, ...]
    time_from_start: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray
    accelerations: np.ndarray
    decimation: Decimation

    @property
    def points(self) -> int:
        return len(self.time_from_start)

    @property
    def ends_moving(self) -> bool:
        """Whether the last point's velocity is not zero (JTC refuses it by default)."""
        return bool(np.any(self.velocities[-1] != 0.0))


def _accelerations(times: np.ndarray, velocities: np.ndarray) -> np.ndarray:
    if len(times) < 3:
        return np.zeros_like(velocities)
    return np.gradient(velocities, times, axis=0, edge_order=2) + 0.0


def ros2_trajectory(traj: Trajectory, velocities: np.ndarray, robot: Robot,
                    cart_joint_names: tuple[str, ...] | None = None,
                    max_points: int = DEFAULT_MAX_POINTS, bound: Bound = DEFAULT_BOUND,
                    keep: Bounds | None = None) -> Ros2Trajectory:
    """Points of ``traj`` for joint_trajectory_controller, within ``bound`` under its quintic (module docstring).

    Args:
        traj: Dense rows (at the controller period), times strictly increasing.
        velocities: Their time derivatives (N, columns) [m/s, rad/s].
        robot: The arm, for the forward kinematics of the bound.
        cart_joint_names: One ROS joint name per cart column (prismatic, m); default
            :func:`default_cart_joint_names` (``rail``, or ``rail_x``, ``rail_y``).
        max_points: Most points allowed (>= 2).
        bound: The largest deviation of the interpolation from the rows.
        keep: The program's bounds: the interpolation keeps their clearance from joint 1's
            axis and their wrist and elbow bands too (:class:`~.decimate.Reference`); None:
            only the deviation bound.

    Raises:
        ValueError: a name is not a ROS name or there is not one per cart column, the
            shapes do not match, values are not finite, or times do not increase by at
            least a nanosecond.
        TooManyPoints: the bound needs more than ``max_points`` points (``needed`` says how many).
    """
    check_max_points(max_points)
    times = np.asarray(traj.times, dtype=float)
    joints = np.asarray(traj.joints, dtype=float)
    rates = np.asarray(velocities, dtype=float)
    n_cart = joints.shape[1] - len(traj.joint_names)
    names = default_cart_joint_names(n_cart) if cart_joint_names is None else tuple(cart_joint_names)
    check_cart_joint_names(names, n_cart, tuple(traj.joint_names))
    if rates.shape != joints.shape:
        raise ValueError(f"velocities must have the rows' shape {joints.shape}, got {rates.shape}")
    if not (np.all(np.isfinite(joints)) and np.all(np.isfinite(times)) and np.all(np.isfinite(rates))):
        raise ValueError("the trajectory has non-finite values")
    ns = nanoseconds(times)
    if len(ns) < 2 or ns[0] != 0 or np.any(np.diff(ns) <= 0):
        raise ValueError("row times must start at 0 and increase by at least a nanosecond")
    acc = _accelerations(times, rates)

    def interpolant(a, b, rows):
        duration = ((ns[b] - ns[a]) / NANOSECONDS)[:, None]
        elapsed = ((ns[rows] - ns[a]) / NANOSECONDS)[:, None]
        return jtc_quintic(joints[a], rates[a], acc[a], joints[b], rates[b], acc[b], duration, elapsed)

    reference = Reference(robot, joints, n_cart, cart=True, keep=keep)
    decimation = decimate(reference, interpolant, bound, required=traj.waypoint_rows)
    rows = decimation.knots
    if len(rows) > max_points:
        raise TooManyPoints(len(rows), max_points,
                            f"the bound (flange {bound.flange * 1000:g} mm, joints {bound.joint:g} rad, cart "
                            f"{bound.cart * 1000:g} mm) needs {len(rows)} points, more than max_points = {max_points}")
    return Ros2Trajectory(names + tuple(traj.joint_names), ns[rows], joints[rows], rates[rows], acc[rows],
                          decimation)


# -- the goal as YAML --------------------------------------------------------------------------------


def _yaml_float(x: float) -> str:
    """A float YAML 1.1 (PyYAML, ros2 CLI) reads back exactly: shortest round-trip, always with a '.'."""
    text = repr(float(x) + 0.0)
    if "e" in text and "." not in text:
        text = text.replace("e", ".0e")
    return text


def _flow(values) -> str:
    return "[" + ", ".join(_yaml_float(v) for v in values) + "]"


def goal_yaml(tr: Ros2Trajectory) -> str:
    """``control_msgs/action/FollowJointTrajectory`` goal: ``trajectory: {joint_names, points}`` as YAML."""
    lines = [
        "# FollowJointTrajectory goal written by cobotplan; send it with",
        "#   ros2 action send_goal /CONTROLLER/follow_joint_trajectory control_msgs/action/FollowJointTrajectory "
        '"$(cat GOAL.yaml)"',
        f"# {tr.points} points; positions in m (cart) and rad (arm), their derivatives per s and s^2.",
        f"# Under the controller's quintic they stay within {tr.decimation.deviation.describe(SI)} of the planned "
        "rows.",
        "trajectory:",
        "  joint_names: [" + ", ".join(tr.joint_names) + "]",
        "  points:",
    ]
    for k in range(tr.points):
        sec, nanosec = divmod(int(tr.time_from_start[k]), NANOSECONDS)
        lines.append(f"    - {{positions: {_flow(tr.positions[k])}, velocities: {_flow(tr.velocities[k])}, "
                     f"accelerations: {_flow(tr.accelerations[k])}, "
                     f"time_from_start: {{sec: {sec}, nanosec: {nanosec}}}}}")
    return "\n".join(lines) + "\n"


# -- the bag ---------------------------------------------------------------------------------------------


def _message(tr: Ros2Trajectory):
    """The JointTrajectory as a rosbags message and its type store."""
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)  # JointTrajectory is the same in every ROS 2 release
    types = store.types
    point = types["trajectory_msgs/msg/JointTrajectoryPoint"]
    duration = types["builtin_interfaces/msg/Duration"]
    header = types["std_msgs/msg/Header"](stamp=types["builtin_interfaces/msg/Time"](sec=0, nanosec=0),
                                           frame_id="")
    points = []
    for k in range(tr.points):
        sec, nanosec = divmod(int(tr.time_from_start[k]), NANOSECONDS)
        points.append(point(positions=np.array(tr.positions[k], dtype=np.float64),
                            velocities=np.array(tr.velocities[k], dtype=np.float64),
                            accelerations=np.array(tr.accelerations[k], dtype=np.float64),
                            effort=np.zeros(0, dtype=np.float64),
                            time_from_start=duration(sec=sec, nanosec=nanosec)))
    message = types[MESSAGE_TYPE](header=header, joint_names=list(tr.joint_names), points=points)
    return store, message


def write_bag(tr: Ros2Trajectory, path: Path, topic: str = DEFAULT_TOPIC, stamp_ns: int = 0,
              staging: Staging | None = None) -> None:
    """Write the JointTrajectory as a ROS 2 bag directory ``path``, all or nothing.

    The bag is written in a temporary folder beside ``path`` and renamed to it.

    Args:
        tr: The trajectory.
        path: The bag directory; it must not exist.
        topic: The topic (see :func:`check_topic`).
        stamp_ns: The message's bag timestamp [ns].
        staging: The command's outputs, written together (None: the bag alone, now).

    Raises:
        ValueError: bad topic; FileExistsError: ``path`` exists; OSError: the folder is not writable.
    """
    from rosbags.rosbag2 import Writer

    check_topic(topic)
    if staging is None:
        with Staging() as own:
            write_bag(tr, path, topic, stamp_ns, own)
            own.commit()
        return

    def fill(bag: Path) -> None:
        store, message = _message(tr)
        with Writer(bag, version=BAG_VERSION) as writer:
            connection = writer.add_connection(topic, MESSAGE_TYPE, typestore=store)
            writer.write(connection, int(stamp_ns), store.serialize_cdr(message, MESSAGE_TYPE))

    staging.tree(Path(path), fill)
