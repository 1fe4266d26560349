"""The e-series models against Universal Robots' published kinematics and data sheets.

The reference here is written from the published figures, not from the project's model:
an independent standard-DH forward kinematics (``A_i = Rz(q) Tz(d) Tx(a) Rx(alpha)``)
with UR's DH table, compared with the project's FK of every e-series model, in the DH
base frame (the controller's, which the pendant shows) and in ``base_link`` (the DH base
turned by Rz(pi), example-robot-data's convention).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from published_ur import DATA_SHEET_SPEED, PUBLISHED_DH, dh_forward

from cobotplan.errors import RobotModelError
from cobotplan.robot import controller_base, known_models, load_robot, mount_placement
from cobotplan.robot.dh import model_from_dh
from cobotplan.robot.model import _erd_urdf

E_SERIES = list(PUBLISHED_DH)
JOINTS = ("shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint", "wrist_2_joint",
          "wrist_3_joint")
RZ_PI = np.diag([-1.0, -1.0, 1.0, 1.0])
TOL = 1e-12  # m and rad: both sides are exact DH chains


def _load(name, flange="tool0", tcp=None):
    return load_robot(name, None, flange, mount_placement([0, 0, 0], [0, 0, 0]), tcp=tcp)


def _random_q(n, seed):
    return np.random.default_rng(seed).uniform(-2 * np.pi, 2 * np.pi, (n, 6))


@pytest.mark.parametrize("name", E_SERIES)
def test_fk_in_base_link_is_the_published_dh_turned_by_rz_pi(name):
    robot = _load(name)
    for q in _random_q(200, 11):
        ours = robot.flange_in_base(q).homogeneous
        ref = RZ_PI @ dh_forward(PUBLISHED_DH[name], q)
        assert np.abs(ours - ref).max() < TOL


@pytest.mark.parametrize("name", E_SERIES)
def test_fk_in_the_controller_base_is_the_published_dh(name):
    robot = _load(name)
    base = controller_base(robot)
    assert np.abs(base.homogeneous - RZ_PI).max() < TOL
    frame = robot.model.getFrameId("base")  # the URDFs' name for the DH base
    for q in _random_q(200, 12):
        ours = base.actInv(robot.flange_in_base(q)).homogeneous
        assert np.abs(ours - dh_forward(PUBLISHED_DH[name], q)).max() < TOL
        pin.framesForwardKinematics(robot.model, robot.data, q)
        in_base = robot.data.oMf[frame].actInv(robot.data.oMf[robot.flange_id]).homogeneous
        assert np.abs(in_base - dh_forward(PUBLISHED_DH[name], q)).max() < TOL


@pytest.mark.parametrize("name", E_SERIES)
def test_closed_form_kinematics_uses_the_published_table(name):
    kin = _load(name).analytic
    assert kin is not None and kin.name == name
    assert kin.dh == PUBLISHED_DH[name]
    assert np.abs(kin.base - RZ_PI).max() < TOL and np.array_equal(kin.tool, np.eye(4))
    qs = _random_q(100, 13)
    ref = np.array([RZ_PI @ dh_forward(PUBLISHED_DH[name], q) for q in qs])
    assert np.abs(kin.forward(qs) - ref).max() < TOL


@pytest.mark.parametrize("name", [*E_SERIES, "ur3", "ur5", "ur10", "ur3_limited", "ur5_gripper", "ur10_limited"])
def test_speed_limits_are_the_data_sheets(name):
    """The e-series and, in place of their URDFs' 2.16 and 3.15 rad/s, the CB-series and their variants."""
    robot = _load(name)
    sheet = np.radians(DATA_SHEET_SPEED[name.split("_")[0]])
    assert robot.velocity_limit == pytest.approx(sheet, rel=1e-12)
    assert robot.model.velocityLimit == pytest.approx(sheet, rel=1e-12)
    if name in ("ur10", "ur3"):  # the URDF gives shoulder_pan_joint 2.16 rad/s
        assert pin.buildModelFromUrdf(str(_erd_urdf(name))).velocityLimit[0] == pytest.approx(2.16)


@pytest.mark.parametrize("name", E_SERIES)
def test_position_limits_are_plus_minus_one_turn_but_the_ur3e_wrist_3(name):
    robot = _load(name)
    turn = np.full(6, 2 * np.pi)
    if name == "ur3e":  # the data sheet: wrist 3 turns without limit
        turn[5] = np.inf
    assert np.array_equal(robot.upper, turn) and np.array_equal(robot.lower, -turn)


@pytest.mark.parametrize("name", E_SERIES)
def test_names_and_frames_as_the_cb_series(name):
    robot = _load(name)
    assert robot.joint_names == JOINTS
    assert robot.name == name and robot.model.name == name
    for frame in ("base_link", "base", "tool0", "ee_link"):
        assert robot.model.existFrame(frame)
    # joint 1's axis is world z through the base origin, as on the CB-series
    assert np.allclose(robot.axis_direction_world, [0, 0, 1], atol=1e-15)
    assert np.allclose(robot.axis_xy, [0, 0], atol=1e-15)


@pytest.mark.parametrize("cb, e", [("ur3", "ur3e"), ("ur5", "ur5e"), ("ur10", "ur10e"), ("ur10", "ur20")])
def test_swapping_cb_for_e_series_keeps_the_frames(cb, e):
    """Same joints, same orientations of tool0, ee_link and base in base_link (only lengths differ)."""
    a, b = _load(cb), _load(e)
    assert a.joint_names == b.joint_names
    for q in _random_q(50, 14):
        for frame in ("tool0", "ee_link", "base"):
            fa, fb = a.model.getFrameId(frame), b.model.getFrameId(frame)
            pin.framesForwardKinematics(a.model, a.data, q)
            pin.framesForwardKinematics(b.model, b.data, q)
            dr = np.linalg.norm(pin.log3(a.data.oMf[fa].rotation.T @ b.data.oMf[fb].rotation))
            assert dr < 1e-10
        # and the tool0 position follows the published table of each
        assert np.abs(b.flange_in_base(q).translation
                      - (RZ_PI @ dh_forward(PUBLISHED_DH[e], q))[:3, 3]).max() < TOL


def test_the_dh_builder_reproduces_example_robot_data_ur10():
    """The builder fed the CB-series UR10 lengths gives the ERD URDF's frames (its convention)."""
    built = model_from_dh("ur10", (0.1273, -0.612, -0.5723, 0.163941, 0.1157, 0.0922),
                          np.ones(6), np.full(6, 2 * np.pi))
    erd = pin.buildModelFromUrdf(str(_erd_urdf("ur10")))
    db, de = built.createData(), erd.createData()
    for q in _random_q(100, 15):
        pin.framesForwardKinematics(built, db, q)
        pin.framesForwardKinematics(erd, de, q)
        for frame in ("tool0", "ee_link", "base", "base_link"):
            err = db.oMf[built.getFrameId(frame)].homogeneous - de.oMf[erd.getFrameId(frame)].homogeneous
            assert np.abs(err).max() < 1e-10  # the URDF writes pi/2 with 12 digits


def test_models_are_independent_objects():
    a, b = _load("ur10e"), _load("ur10e")
    assert a.model is not b.model
    a.model.velocityLimit[0] = 1.0
    assert b.velocity_limit[0] == pytest.approx(np.radians(120))


def test_unknown_model_lists_the_e_series():
    with pytest.raises(RobotModelError) as info:
        _load("ur10x")
    assert info.value.field == "robot.model"
    assert info.value.message.startswith("unknown model 'ur10x'; did you mean 'ur10'? (known: ")
    for name in (*E_SERIES, "ur3", "ur5", "ur10"):
        assert name in known_models()
        assert f" {name}," in info.value.message or f" {name})" in info.value.message


def test_missing_flange_frame_lists_the_dh_frames():
    with pytest.raises(RobotModelError) as info:
        _load("ur5e", flange="nozzle")
    assert info.value.field == "robot.flange"
    assert "no frame 'nozzle'" in info.value.message and "tool0" in info.value.message
