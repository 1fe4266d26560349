"""UR arms built from the DH parameters Universal Robots publish (the e-series models).

example-robot-data ships URDFs for the CB-series (``ur3``, ``ur5``, ``ur10``) only; the
e-series arms ``ur3e``, ``ur5e``, ``ur10e``, ``ur16e`` and ``ur20``, ``ur30`` are built
here as pinocchio models from their DH lengths (:data:`~.ur.UR_DH`) and data-sheet
limits, with the conventions of the CB-series URDFs, so that swapping ``ur10`` for
``ur10e`` keeps the frames:

* the model's base (universe) frame is ``base_link``: the DH base turned by Rz(pi)
  (frame ``base``, the controller's base frame, is there too);
* ``tool0`` is the DH flange; ``ee_link`` has the same origin and the URDFs' orientation
  (x along the tool axis);
* the joints are ``shoulder_pan_joint``, ``shoulder_lift_joint``, ``elbow_joint``,
  ``wrist_1_joint``, ``wrist_2_joint``, ``wrist_3_joint``, with the DH angles (no zero
  offsets, no sign flips).

Every joint turns about its own z axis; joint i sits where the standard DH chain
``A_i = Rz(q_i) Tz(d_i) Tx(a_i) Rx(alpha_i)`` puts its axis, which is the layout of UR's
own ROS 2 description (Universal_Robots_ROS2_Description, ``default_kinematics.yaml``).
The bodies carry no inertia: only kinematics is computed on these models.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from .ur import UR_DH

#: Arm joint names, base to flange (as in example-robot-data's UR URDFs).
JOINT_NAMES = ("shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint",
               "wrist_1_joint", "wrist_2_joint", "wrist_3_joint")

#: Joint speed limits [deg/s] from the manufacturer's data sheets ("Technical
#: specifications", joint ranges and speeds; the same figures are in UR's ROS 2
#: description, Universal_Robots_ROS2_Description config/<model>/joint_limits.yaml, which
#: cites the e-Series user manuals 5.8 (UR3e, UR5e, UR10e, UR16e) and the UR20 manual 5.14):
#:
#: ======  ====  ========  =====  =======  =======  =======
#: model   base  shoulder  elbow  wrist 1  wrist 2  wrist 3
#: ======  ====  ========  =====  =======  =======  =======
#: UR3e    180   180       180    360      360      360
#: UR5e    180   180       180    180      180      180
#: UR10e   120   120       180    180      180      180
#: UR16e   120   120       180    180      180      180
#: UR20    120   120       150    210      210      210
#: UR30    120   120       150    210      210      210
#: ======  ====  ========  =====  =======  =======  =======
SPEED_LIMITS_DEG_S: dict[str, tuple[float, float, float, float, float, float]] = {
    "ur3e": (180.0, 180.0, 180.0, 360.0, 360.0, 360.0),
    "ur5e": (180.0, 180.0, 180.0, 180.0, 180.0, 180.0),
    "ur10e": (120.0, 120.0, 180.0, 180.0, 180.0, 180.0),
    "ur16e": (120.0, 120.0, 180.0, 180.0, 180.0, 180.0),
    "ur20": (120.0, 120.0, 150.0, 210.0, 210.0, 210.0),
    "ur30": (120.0, 120.0, 150.0, 210.0, 210.0, 210.0),
}

#: The CB-series arms' joint speed limits [deg/s] from their data sheets (the user manuals UR3/CB3,
#: UR5/CB3 and UR10/CB3 3.13, as UR's ROS 2 description's config/<model>/joint_limits.yaml cites them).
#: They replace the speeds of example-robot-data's URDFs of these arms (2.16 and 3.15 rad/s, which
#: are not the data sheets': the UR10's base would be allowed 3 % more than it has), for every
#: variant of their names (``ur5_limited``, ``ur5_gripper``).
CB_SPEED_LIMITS_DEG_S: dict[str, tuple[float, float, float, float, float, float]] = {
    "ur3": (180.0, 180.0, 180.0, 360.0, 360.0, 360.0),
    "ur5": (180.0, 180.0, 180.0, 180.0, 180.0, 180.0),
    "ur10": (120.0, 120.0, 180.0, 180.0, 180.0, 180.0),
}

#: Joint position ranges [deg], +-value, from the same data sheets: +-360 deg for every
#: joint, except the UR3e's wrist 3, which the data sheet gives as infinite rotation.
POSITION_LIMITS_DEG: dict[str, tuple[float, float, float, float, float, float]] = {
    "ur3e": (360.0, 360.0, 360.0, 360.0, 360.0, np.inf),
    "ur5e": (360.0,) * 6,
    "ur10e": (360.0,) * 6,
    "ur16e": (360.0,) * 6,
    "ur20": (360.0,) * 6,
    "ur30": (360.0,) * 6,
}

#: The models this module builds.
DH_MODELS: tuple[str, ...] = tuple(SPEED_LIMITS_DEG_S)

# Exact rotations (no cos(pi/2) = 6e-17 rounding in the placements).
_RZ_PI = np.diag([-1.0, -1.0, 1.0])
_RX_HALF_PI = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
#: ``ee_link`` in ``tool0``: Rx(pi/2) Rz(pi/2), as in the CB-series URDFs (x along the tool axis).
_EE_IN_TOOL0 = np.array([[0.0, -1.0, 0.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]])


def joint_placements(d1: float, a2: float, a3: float, d4: float, d5: float,
                     d6: float) -> tuple[pin.SE3, ...]:
    """Placements of the six joints in their parents for UR DH lengths [m].

    The DH chain regrouped as ``Rz(pi) Tz(d1) Rz(q1) [Rx(pi/2)] Rz(q2) [Tx(a2)] Rz(q3)
    [Tx(a3) Tz(d4)] Rz(q4) [Rx(pi/2) Tz(d5)] Rz(q5) [Rx(-pi/2) Tz(d6)] Rz(q6)`` (``Rz(q)``
    and ``Tz(d)`` commute), so that the placement of joint 1 is ``base_link -> DH base``
    followed by ``Tz(d1)`` and the frame of joint 6 is the DH flange.
    """
    e = np.eye(3)
    return (
        pin.SE3(_RZ_PI, np.array([0.0, 0.0, d1])),
        pin.SE3(_RX_HALF_PI, np.zeros(3)),
        pin.SE3(e, np.array([a2, 0.0, 0.0])),
        pin.SE3(e, np.array([a3, 0.0, d4])),
        pin.SE3(_RX_HALF_PI, np.array([0.0, -d5, 0.0])),
        pin.SE3(_RX_HALF_PI.T, np.array([0.0, d6, 0.0])),
    )


def build_dh_model(name: str) -> pin.Model:
    """The pinocchio model of UR arm ``name`` (a key of :data:`DH_MODELS`).

    Joint limits: :data:`POSITION_LIMITS_DEG` and :data:`SPEED_LIMITS_DEG_S` in rad and
    rad/s; see :func:`model_from_dh` for the frames.

    Raises:
        KeyError: ``name`` is not one of :data:`DH_MODELS`.
    """
    if name not in SPEED_LIMITS_DEG_S:
        raise KeyError(f"no DH-built model '{name}' (known: {', '.join(DH_MODELS)})")
    return model_from_dh(name, UR_DH[name], np.radians(SPEED_LIMITS_DEG_S[name]),
                         np.radians(POSITION_LIMITS_DEG[name]))


def model_from_dh(name: str, dh, velocity_limit, position_limit) -> pin.Model:
    """A UR-structured pinocchio model from DH lengths ``dh`` = (d1, a2, a3, d4, d5, d6) [m].

    Args:
        name: The model's name.
        dh: The six DH lengths [m].
        velocity_limit: Six joint speed limits [rad/s].
        position_limit: Six joint ranges [rad]: joint k may take ``[-limit, +limit]``.

    No effort limit (infinite), no inertia. Frames: ``base_link`` (the universe), ``base``
    (the DH base, Rz(pi) in ``base_link``), one frame per joint, ``tool0`` (the DH flange)
    and ``ee_link`` (``tool0`` turned so that x is the tool axis).
    """
    speed = np.asarray(velocity_limit, dtype=float).reshape(6)
    reach = np.asarray(position_limit, dtype=float).reshape(6)
    model = pin.Model()
    model.name = name
    body = pin.FrameType.BODY
    base_link = model.addFrame(pin.Frame("base_link", 0, 0, pin.SE3.Identity(), body))
    model.addFrame(pin.Frame("base", 0, base_link, pin.SE3(_RZ_PI, np.zeros(3)), body))
    parent, frame = 0, base_link
    for k, (jname, placement) in enumerate(zip(JOINT_NAMES, joint_placements(*map(float, dh)))):
        parent = model.addJoint(parent, pin.JointModelRZ(), placement, jname,
                                np.array([np.inf]), speed[k:k + 1], -reach[k:k + 1], reach[k:k + 1])
        frame = model.addJointFrame(parent, frame)
    tool0 = model.addFrame(pin.Frame("tool0", parent, frame, pin.SE3.Identity(), body))
    model.addFrame(pin.Frame("ee_link", parent, tool0, pin.SE3(_EE_IN_TOOL0, np.zeros(3)), body))
    return model
