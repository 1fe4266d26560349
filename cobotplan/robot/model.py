"""The cart-mounted arm on pinocchio.

World frame: origin at the rail's zero, x along the rail, z up. The carriage
frame is the world translated by (q0, 0, 0); the arm base is the carriage frame
composed with the mount. ``q7 = [q0 (m), q1..q6 (rad)]``.

Two points of the arm's end matter: the flange (the origin P of ``robot.flange``), which
must stay outside the cylinder around joint 1's axis, and the tool centre point (TCP,
``Robot.tcp`` in the flange frame), which follows the taught path. The closed-form IK
solves for the flange; :meth:`Robot.tcp_to_flange` turns a TCP target into the flange
target it needs.
"""

from __future__ import annotations

import os
from contextlib import contextmanager
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..errors import RobotModelError
from .dh import CB_SPEED_LIMITS_DEG_S, DH_MODELS, JOINT_NAMES, build_dh_model

#: Largest tilt of the joint-1 axis from world z that still counts as vertical [rad].
AXIS_TILT_TOLERANCE = 1e-6


#: Rows from which :meth:`Robot.flange_poses_world` uses the closed-form FK of a UR arm (it agrees
#: with pinocchio's to ~1e-11: the CB URDFs write pi/2 with 12 digits).
VECTORISED_ROWS = 1000

#: Names whose example-robot-data loader points at another robot's URDF
#: (example-robot-data 5.0 maps "ur3" to the UR5 loader): the file to use instead.
URDF_OVERRIDES = {"ur3": "ur3_robot.urdf"}


def known_models() -> tuple[str, ...]:
    """Every name ``load_robot(model=...)`` accepts, sorted: example-robot-data's arms
    (those with a URDF) and the DH-built UR models (:data:`~.dh.DH_MODELS`)."""
    from example_robot_data.robots_loader import ROBOTS

    erd = (k for k, v in ROBOTS.items() if getattr(v, "urdf_filename", ""))
    return tuple(sorted({*erd, *DH_MODELS}))


def _erd_urdf(name: str) -> Path:
    """Path of the URDF that example-robot-data ships for robot ``name``."""
    from example_robot_data.robots_loader import ROBOTS, getModelPath

    loader = ROBOTS.get(name)
    if name in URDF_OVERRIDES and loader is not None:
        rel = Path(loader.path) / loader.urdf_subpath / URDF_OVERRIDES[name]
        path = Path(getModelPath(str(rel))) / rel
        if path.is_file():
            return path
    if loader is None or not getattr(loader, "urdf_filename", ""):
        from ..program.messages import did_you_mean

        known = known_models()
        raise RobotModelError(
            "robot.model", f"unknown model '{name}'{did_you_mean(name, known)} (known: {', '.join(known)})"
        )
    rel = Path(loader.path) / loader.urdf_subpath / loader.urdf_filename
    return Path(getModelPath(str(rel))) / rel


def axis_distance(x_rel, y_rel, cart) -> np.ndarray:
    """Distance [m] of points from joint 1's axis: the points' (x, y) relative to the axis with
    the cart at 0 [m], and the cart position(s) [m]: (N,) along x, or (N, 2) in x and y (the
    axis moves with the cart)."""
    cart = np.asarray(cart, dtype=float)
    if cart.ndim == 2:
        return np.hypot(np.asarray(x_rel, dtype=float) - cart[:, 0], np.asarray(y_rel, dtype=float) - cart[:, 1])
    return np.hypot(np.asarray(x_rel, dtype=float) - cart, y_rel)


def base_targets(robot: Robot, positions: np.ndarray, rotations: np.ndarray, cart: np.ndarray) -> np.ndarray:
    """Eq. (9): world flange poses (positions (N, 3) [m], rotations (N, 3, 3)) shifted by the
    cart positions ``cart`` ((N,) along x, or (N, 2) in x and y) [m] and expressed in the
    arm's base; (N, 4, 4)."""
    mount_inv = robot.mount.inverse()
    r_inv, p_inv = mount_inv.rotation, mount_inv.translation
    shifted = np.array(positions, dtype=float)
    cart = np.asarray(cart, dtype=float)
    if cart.ndim == 2:
        shifted[:, :cart.shape[1]] -= cart
    else:
        shifted[:, 0] -= cart
    out = np.zeros((len(shifted), 4, 4))
    if np.array_equal(r_inv, np.eye(3)):  # the mount only shifts the base
        out[:, :3, :3] = rotations
        out[:, :3, 3] = shifted + p_inv
    else:
        out[:, :3, :3] = np.matmul(r_inv, rotations)
        out[:, :3, 3] = np.matmul(r_inv, shifted[:, :, None])[:, :, 0] + p_inv
    out[:, 3, 3] = 1.0
    return out


class BaseTargets:
    """:func:`base_targets` of a whole motion, computed a slice at a time: ``targets[a:b]`` is the
    (b - a, 4, 4) stack of those samples, ``len(targets)`` the number of samples (a long segment's
    stack is never held whole; an IK that takes slices of an array takes these the same way)."""

    def __init__(self, robot: Robot, positions: np.ndarray, rotations: np.ndarray, cart: np.ndarray):
        self.robot, self.positions, self.rotations = robot, positions, rotations
        self.cart = np.asarray(cart, dtype=float)

    def __len__(self) -> int:
        return len(self.positions)

    def __getitem__(self, index):
        if isinstance(index, slice):
            return base_targets(self.robot, self.positions[index], self.rotations[index], self.cart[index])
        k = range(len(self))[index]
        return base_targets(self.robot, self.positions[k:k + 1], self.rotations[k:k + 1], self.cart[k:k + 1])[0]


def mount_placement(xyz, rpy) -> pin.SE3:
    """Arm base in the carriage frame: R = Rz(yaw) Ry(pitch) Rx(roll), then xyz [m]."""
    return pin.SE3(pin.rpy.rpyToMatrix(*map(float, rpy)), np.asarray(xyz, dtype=float))


@dataclass(frozen=True, eq=False)
class Robot:
    """A fixed 6-axis arm (pinocchio model) on a cart that moves along world x (and y).

    A configuration is ``[cart..., q1..q6]``: one cart value per axis [m] (x, or x then y),
    then the arm's joints [rad]; the carriage frame is the world translated by the cart.

    Attributes:
        name: Model name or URDF path as given in the program.
        model: Pinocchio model of the arm alone (6 joints).
        flange: Name of the frame whose origin is the point P.
        mount: Arm base in the carriage frame.
        tcp: Tool centre point in the flange frame (translation [m]); identity = the flange.
        axes: Number of cart axes: 1 (a rail along x) or 2 (a planar cart or gantry in x and y).
    """

    name: str
    model: pin.Model
    flange: str
    mount: pin.SE3
    tcp: pin.SE3 = field(default_factory=pin.SE3.Identity)
    axes: int = 1
    data: pin.Data = field(init=False, repr=False)
    flange_id: int = field(init=False)
    has_tcp: bool = field(init=False)

    def __post_init__(self):
        if self.model.nq != 6 or self.model.nv != 6:
            joints = [f"{self.model.names[i]} ({_joint_kind(self.model.joints[i])})"
                      for i in range(1, self.model.njoints)]
            raise RobotModelError(
                "robot", f"the arm must have 6 joints of one coordinate each (revolute or prismatic, with limits); "
                f"this model has {len(joints)} joint(s) and {self.model.nq} coordinates: {', '.join(joints) or 'none'}"
            )
        lower, upper = self.model.lowerPositionLimit, self.model.upperPositionLimit
        for i in range(6):
            if lower[i] > upper[i]:
                raise RobotModelError(
                    "robot", f"joint {self.model.names[i + 1]} has its lower limit {lower[i]:g} above its upper "
                    f"limit {upper[i]:g} in the model: no value satisfies them (fix the URDF's <limit>)")
        if not self.model.existFrame(self.flange):
            names = [f.name for f in self.model.frames]
            raise RobotModelError(
                "robot.flange", f"no frame '{self.flange}' in the model (frames: {', '.join(names)})"
            )
        if not isinstance(self.tcp, pin.SE3) or not np.all(np.isfinite(self.tcp.homogeneous)):
            raise RobotModelError("robot.tcp", f"the TCP must be a finite rigid transform, got {self.tcp!r}")
        object.__setattr__(self, "tcp", self.tcp.copy())
        object.__setattr__(self, "has_tcp", not np.array_equal(self.tcp.homogeneous, np.eye(4)))
        object.__setattr__(self, "data", self.model.createData())
        object.__setattr__(self, "flange_id", self.model.getFrameId(self.flange))
        axis = self.axis_direction_world
        tilt = float(np.arccos(min(1.0, abs(axis[2]))))
        if tilt > AXIS_TILT_TOLERANCE:
            raise RobotModelError(
                "robot.mount",
                f"joint 1's axis is tilted {np.degrees(tilt):.3g} deg from world z; "
                "only upright (rpy [0, 0, yaw]) or inverted (rpy [pi, 0, yaw]) mounts are supported",
            )

    # -- description -----------------------------------------------------------------

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Arm joint names in model order."""
        return tuple(self.model.names[i] for i in range(1, self.model.njoints))

    @property
    def cart_names(self) -> tuple[str, ...]:
        """Names of the cart axes, as the CSV's columns: ``cart`` on a rail, ``cart_x``, ``cart_y``
        on a planar cart (the joint names of :attr:`model7`)."""
        return ("cart",) if self.axes == 1 else tuple(f"cart_{a}" for a in "xy"[:self.axes])

    @property
    def lower(self) -> np.ndarray:
        """Lower arm joint limits [rad]."""
        return np.array(self.model.lowerPositionLimit, dtype=float)

    @property
    def upper(self) -> np.ndarray:
        """Upper arm joint limits [rad]."""
        return np.array(self.model.upperPositionLimit, dtype=float)

    @property
    def velocity_limit(self) -> np.ndarray:
        """Arm joint speed limits [rad/s] (inf where the model gives none)."""
        v = np.array(self.model.velocityLimit, dtype=float)
        return np.where(v > 0, v, np.inf)

    @cached_property
    def _axis(self) -> tuple[np.ndarray, np.ndarray]:
        q = pin.neutral(self.model)
        pin.computeJointJacobians(self.model, self.data, q)
        jac = pin.getJointJacobian(self.model, self.data, 1, pin.ReferenceFrame.WORLD)
        omega = self.mount.rotation @ jac[3:, 0]
        origin = self.mount.act(self.data.oMi[1].translation)
        return omega / np.linalg.norm(omega), origin

    @property
    def axis_direction_world(self) -> np.ndarray:
        """Unit direction of joint 1's axis in the world frame."""
        return self._axis[0]

    @property
    def axis_xy(self) -> np.ndarray:
        """(x, y) of joint 1's axis in the world frame with the cart at q0 = 0 [m]."""
        return self._axis[1][:2].copy()

    # -- kinematics ------------------------------------------------------------------

    def flange_in_base(self, q_arm) -> pin.SE3:
        """Flange pose in the arm base frame for arm joints ``q_arm`` [rad]."""
        pin.forwardKinematics(self.model, self.data, np.asarray(q_arm, dtype=float))
        return pin.updateFramePlacement(self.model, self.data, self.flange_id).copy()

    def carriage(self, cart) -> np.ndarray:
        """The carriage's translation in the world (3,) [m] for cart values ``cart`` (x, or x and y)."""
        values = np.atleast_1d(np.asarray(cart, dtype=float))
        out = np.zeros(3)
        out[:len(values)] = values
        return out

    def base_in_world(self, cart) -> pin.SE3:
        """Arm base pose in the world for cart values ``cart`` [m] (x, or x and y)."""
        return pin.SE3(np.eye(3), self.carriage(cart)) * self.mount

    def flange_in_world(self, q7) -> pin.SE3:
        """Flange pose in the world for the full configuration ``q7`` (cart values, then the arm)."""
        q7 = np.asarray(q7, dtype=float)
        k = self.axes
        return self.base_in_world(q7[:k]) * self.flange_in_base(q7[k:])

    def flange_positions_world(self, q7_rows) -> np.ndarray:
        """Flange origins in the world [m], shape (N, 3), for configurations of shape (N, axes + 6)."""
        return self.flange_poses_world(q7_rows)[:, :3, 3]

    def flange_poses_world(self, q7_rows, in_base: np.ndarray | None = None) -> np.ndarray:
        """Flange poses in the world, shape (N, 4, 4) [m], for configurations of shape (N, axes + 6).

        ``in_base``: the flange poses of these rows in the arm's base (N, 4, 4), when already
        known (the closed-form IK computes them); they are then only carried to the world.
        """
        rows = np.asarray(q7_rows, dtype=float)
        k = self.axes
        if in_base is not None:
            base = np.asarray(in_base, dtype=float)
        elif self.analytic is not None and len(rows) > VECTORISED_ROWS:  # vectorised, equal to pinocchio's FK
            base = self.analytic.forward(rows[:, k:])
        else:
            base = np.empty((len(rows), 4, 4))
            m, d, fid = self.model, self.data, self.flange_id
            for i, q in enumerate(rows):
                pin.forwardKinematics(m, d, q[k:])
                base[i] = pin.updateFramePlacement(m, d, fid).homogeneous
        rot = self.mount.rotation
        out = np.empty_like(base)
        out[:, 3] = base[:, 3]
        if self._upright:  # the mount only shifts the base
            out[:, :3] = base[:, :3]
        else:
            out[:, :3] = np.matmul(rot, base[:, :3])
        out[:, :3, 3] += self.mount.translation
        out[:, :k, 3] += rows[:, :k]
        return out

    @cached_property
    def _upright(self) -> bool:
        """Whether the mount's rotation is exactly the identity (its poses are then only shifted)."""
        return bool(np.array_equal(self.mount.rotation, np.eye(3)))

    # -- the tool centre point ------------------------------------------------------------

    def tcp_in_base(self, q_arm) -> pin.SE3:
        """TCP pose in the arm base frame for arm joints ``q_arm`` [rad]."""
        flange = self.flange_in_base(q_arm)
        return flange * self.tcp if self.has_tcp else flange

    def tcp_in_world(self, q7) -> pin.SE3:
        """TCP pose in the world for the full configuration ``q7``."""
        flange = self.flange_in_world(q7)
        return flange * self.tcp if self.has_tcp else flange

    def tcp_poses_world(self, q7_rows) -> np.ndarray:
        """TCP poses in the world, shape (N, 4, 4) [m], for configurations of shape (N, 7)."""
        poses = self.flange_poses_world(q7_rows)
        return poses @ self.tcp.homogeneous if self.has_tcp else poses

    def tcp_positions_world(self, q7_rows) -> np.ndarray:
        """TCP positions in the world [m], shape (N, 3), for configurations of shape (N, 7).

        Without a TCP these are :meth:`flange_positions_world`.
        """
        if not self.has_tcp:
            return self.flange_positions_world(q7_rows)
        return self.tcp_poses_world(q7_rows)[:, :3, 3]

    def tcp_to_flange(self, pose):
        """The flange pose that puts the TCP at ``pose``: ``pose * tcp^-1``.

        ``pose`` is a ``pin.SE3`` or an array of 4x4 poses (..., 4, 4), in any frame (world
        or arm base: the TCP offset acts in the flange frame); the result has the same
        type and frame. Without a TCP the pose is returned unchanged (as a copy).
        """
        return self._right_multiply(pose, self.tcp.inverse())

    def flange_to_tcp(self, pose):
        """The TCP pose of a flange at ``pose``: ``pose * tcp`` (``pin.SE3`` or (..., 4, 4))."""
        return self._right_multiply(pose, self.tcp)

    def _right_multiply(self, pose, offset: pin.SE3):
        if isinstance(pose, pin.SE3):
            return pose * offset if self.has_tcp else pose.copy()
        poses = np.array(pose, dtype=float)
        if poses.ndim < 2 or poses.shape[-2:] != (4, 4):
            raise ValueError(f"poses must be a pin.SE3 or of shape (..., 4, 4), got {poses.shape}")
        return poses @ offset.homogeneous if self.has_tcp else poses

    # -- the arm base ------------------------------------------------------------------

    def world_to_base(self, pose_world: pin.SE3, cart) -> pin.SE3:
        """Eq. (9): the world pose expressed in the arm base with the cart at ``cart`` [m]."""
        return self.base_in_world(cart).actInv(pose_world)

    def clearance(self, positions_world: np.ndarray, cart: np.ndarray) -> np.ndarray:
        """Distance [m] of flange positions (N, 3) from joint 1's axis with the cart at ``cart``
        ((N,) along x, or (N, 2) in x and y)."""
        p = np.asarray(positions_world, dtype=float)
        return axis_distance(p[:, 0] - self.axis_xy[0], p[:, 1] - self.axis_xy[1], cart)

    @cached_property
    def analytic(self):
        """Closed-form UR kinematics of this arm and flange (``ur_ik.URKinematics``), or None."""
        from .ur import fit

        return fit(self.model, self.flange_id)

    @cached_property
    def model7(self) -> pin.Model:
        """The whole chain: one prismatic joint per cart axis (along world x, then y) carrying the
        mounted arm; configurations ``[cart..., q1..q6]`` (7 or 8 joints)."""
        full = pin.Model()
        parent = 0
        for axis, joint in zip("xy", (pin.JointModelPX(), pin.JointModelPY())[:self.axes]):
            parent = full.addJoint(parent, joint, pin.SE3.Identity(), self.cart_names["xy".index(axis)])
            full.appendBodyToJoint(parent, pin.Inertia.Zero(), pin.SE3.Identity())
        full.addFrame(pin.Frame("carriage", parent, 0, pin.SE3.Identity(), pin.FrameType.OP_FRAME))
        return pin.appendModel(full, self.model, full.getFrameId("carriage"), self.mount)


def load_robot(model: str | None, urdf: str | None, flange: str, mount: pin.SE3,
               base_dir: Path | None = None, tcp: pin.SE3 | None = None, axes: int = 1) -> Robot:
    """Build the :class:`Robot` from a model name or a URDF path.

    Args:
        model: example-robot-data name (``ur3``, ``ur5``, ``ur10`` ...) or a UR e-series
            name built from UR's DH parameters (``ur3e``, ``ur5e``, ``ur10e``, ``ur16e``,
            ``ur20``, ``ur30``; see :mod:`.dh`), or None.
        urdf: URDF path, relative to ``base_dir`` when not absolute, or None.
        flange: Frame whose origin is the point P.
        mount: Arm base in the carriage frame.
        base_dir: Folder relative URDF paths are resolved against.
        tcp: Tool centre point in the flange frame (translation [m]); None = the flange.
        axes: Cart axes: 1 (x) or 2 (x and y).

    Raises:
        RobotModelError: unknown name, unreadable URDF, missing frame, tilted axis, bad TCP.
    """
    if (model is None) == (urdf is None):
        raise RobotModelError("robot", "give exactly one of 'model' and 'urdf'")
    tcp = pin.SE3.Identity() if tcp is None else tcp
    if model is not None and model in DH_MODELS:
        return Robot(model, build_dh_model(model), flange, mount, tcp, axes)
    if model is not None:
        path, label = _erd_urdf(model), model
    else:
        assert urdf is not None  # exactly one of model and urdf, checked above
        path = Path(urdf)
        if not path.is_absolute() and base_dir is not None:
            path = base_dir / path
        label = str(urdf)
        if not path.is_file():
            raise RobotModelError("robot.urdf", f"no URDF file at '{path}'")
    with _captured_stderr() as parser_said:
        try:
            arm = pin.buildModelFromUrdf(str(path))
        except Exception as exc:  # pinocchio raises plain RuntimeError/ValueError on bad XML
            error: Exception | None = exc
        else:
            error = None
    if error is not None:
        said = " ".join(parser_said().split())
        raise RobotModelError("robot.urdf", f"cannot read URDF '{path}': {error}"
                              + (f" (the URDF parser says: {said[:400]})" if said else "")) from None
    if model is not None:
        _data_sheet_speeds(model, arm)
    return Robot(label, arm, flange, mount, tcp, axes)


def _data_sheet_speeds(model: str, arm: pin.Model) -> None:
    """Give a CB-series arm (``ur3``, ``ur5``, ``ur10`` and their variants) its data sheet's joint speeds
    (:data:`.dh.CB_SPEED_LIMITS_DEG_S`) in place of its URDF's (in place)."""
    limits = CB_SPEED_LIMITS_DEG_S.get(model.split("_")[0])
    if limits is None:
        return
    speeds = np.array(arm.velocityLimit, dtype=float)
    for name, deg_s in zip(JOINT_NAMES, limits):
        if arm.existJointName(name):
            speeds[arm.joints[arm.getJointId(name)].idx_v] = np.radians(deg_s)
    arm.velocityLimit = speeds
    if hasattr(arm, "lowerVelocityLimit"):  # pinocchio >= 4 keeps the reverse bound too (as a magnitude)
        arm.lowerVelocityLimit = speeds


def _joint_kind(joint) -> str:
    """A joint model as a message names it: ``revolute``, ``continuous: 2 coordinates`` ..."""
    kind = joint.shortname()
    if joint.nq == 1:
        return "prismatic" if kind.startswith("JointModelP") else "revolute"
    if kind.startswith("JointModelRUB") or "Unbounded" in kind:
        return f"continuous: {joint.nq} coordinates"
    return f"{kind.removeprefix('JointModel')}: {joint.nq} coordinates"


@contextmanager
def _captured_stderr():
    """What native code writes on file descriptor 2 meanwhile (the URDF parser prints its errors
    there): kept from the terminal and given to the caller as text (a function that returns it)."""
    import sys
    import tempfile

    text = ""
    try:
        saved = os.dup(2)
    except OSError:  # no descriptor 2 to redirect: leave it
        yield lambda: text
        return
    with tempfile.TemporaryFile() as sink:
        sys.stderr.flush()
        os.dup2(sink.fileno(), 2)
        try:
            yield lambda: text
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            sink.seek(0)
            text = sink.read().decode("utf-8", "replace")
