"""The taught program held against the robot model (cobotplan.robot.taught): ``robot_for`` builds the model; the
checks accept the paper program, recorded poses that match forward kinematics (within the tolerance), the pose
convention R = Rz(phi) Ry(theta) Rx(psi), a valid arc via, a twin in mm and deg, two-axis poses with the carriage
in x and y, and poses recorded as a TCP's. The refusals and their exact messages are in test_bad_input.py."""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yaml
from program_texts import (
    BASE,
    P1,
    P2,
    SI_DATA,
    XY,
    edit,
    fk_pose,
    floats,
    in_units,
    load_text,
    write,
)

from cobotplan.errors import InputError
from cobotplan.program import (
    load_program,
)
from cobotplan.robot import check_against_robot, load_robot, mount_placement, pose_to_se3, robot_for, se3_to_pose


@pytest.fixture(scope="module")
def ur10(tmp_path_factory):
    path = write(tmp_path_factory.mktemp("robot"), BASE)
    return robot_for(load_program(path))


def test_robot_checks_accept_a_twin_in_mm_and_deg(tmp_path, ur10):
    data = copy.deepcopy(SI_DATA)
    del data["robot"]["tcp"]
    data["robot"]["mount"] = {"xyz": [0.0, 0.0, 0.0], "rpy": [0.0, 0.0, 0.0]}
    for wp, q in zip(data["waypoints"], (P1, [0.52, -1.1, -1.7272, 0.7, -1.0, 1.5951, -0.0311])):
        wp["pose"] = fk_pose(ur10, q)
    a, b = (ur10.flange_in_world(w["joints"]).translation for w in data["waypoints"])
    data["waypoints"][1]["via"] = [float(v) for v in (a + b) / 2 + np.array([0.0, 0.0, 0.05])]
    twin = load_text(tmp_path, yaml.safe_dump(in_units(data, "mm", "deg"), default_flow_style=None))
    robot = robot_for(twin)
    check_against_robot(twin, robot)


def test_two_axis_poses_are_checked_with_the_carriage_in_x_and_y(tmp_path, ur10):
    """The recorded pose of a two-axis waypoint is its flange with the carriage at (qx, qy, 0)."""
    arm = P2[1:]
    flange = pin.SE3(np.eye(3), np.array([0.75, -0.2, 0.0])) * ur10.mount * ur10.flange_in_base(arm)
    good = list(se3_to_pose(flange))
    p = load_text(tmp_path, edit("    move: line", f"    pose: {floats(good)}\n    move: line", XY))
    check_against_robot(p, ur10)
    without_y = list(se3_to_pose(ur10.flange_in_world([0.75, *arm])))
    p = load_text(tmp_path, edit("    move: line", f"    pose: {floats(without_y)}\n    move: line", XY), "bad.yaml")
    with pytest.raises(Exception, match=r"waypoint 'P2': the recorded pose .* by 200\.000 mm"):
        check_against_robot(p, ur10)


def test_robot_for_builds_the_model(ur10):
    assert ur10.joint_names[0] == "shoulder_pan_joint"
    assert len(ur10.joint_names) == 6


def test_base_program_fits_the_robot(tmp_path, ur10):
    check_against_robot(load_program(write(tmp_path, BASE)), ur10)


def test_matching_pose_is_accepted(tmp_path, ur10):
    text = edit("    move: line", f"    pose: {floats(fk_pose(ur10, P2))}\n    move: line")
    text = edit("    joints: [0.50", f"    pose: {floats(fk_pose(ur10, P1))}\n    joints: [0.50", text)
    p = load_program(write(tmp_path, text))
    assert [w.pose for w in p.waypoints] == [tuple(fk_pose(ur10, P1)), tuple(fk_pose(ur10, P2))]  # read as written
    check_against_robot(p, ur10)
    # each pose is held against its own waypoint's joints: swapped, both are refused
    swapped = load_program(write(tmp_path, text.replace(floats(fk_pose(ur10, P1)), "FIRST")
                                 .replace(floats(fk_pose(ur10, P2)), floats(fk_pose(ur10, P1)))
                                 .replace("FIRST", floats(fk_pose(ur10, P2))), "swapped.yaml"))
    with pytest.raises(InputError) as info:
        check_against_robot(swapped, ur10)
    assert [p.field for p in info.value.problems] == ["waypoints[0].pose", "waypoints[1].pose"]


def test_pose_within_tolerance_is_accepted(tmp_path, ur10):
    """The tolerance is 1 mm and 1 mrad: 0.9 of both is accepted, 1.1 of either is refused, saying by how much."""
    pose = fk_pose(ur10, P2)
    pose[0] += 0.9e-3
    pose[3] += 0.9e-3
    p = load_program(write(tmp_path, edit("    move: line", f"    pose: {floats(pose)}\n    move: line")))
    check_against_robot(p, ur10)
    for k, by in ((0, "by 1.100 mm and 0.000 mrad"), (3, "by 0.000 mm and 1.100 mrad")):  # x, then phi about z
        over = fk_pose(ur10, P2)
        over[k] += 1.1e-3
        p = load_program(write(tmp_path, edit("    move: line", f"    pose: {floats(over)}\n    move: line"),
                               f"over{k}.yaml"))
        with pytest.raises(InputError) as info:
            check_against_robot(p, ur10)
        (problem,) = info.value.problems
        assert problem.field == "waypoints[1].pose" and by in problem.message, problem.message


def test_pose_convention_is_zyx_phi_theta_psi(ur10):
    m = ur10.flange_in_world(P1)
    x, y, z, phi, theta, psi = fk_pose(ur10, P1)
    rz = pin.AngleAxis(phi, np.array([0.0, 0.0, 1.0])).matrix()
    ry = pin.AngleAxis(theta, np.array([0.0, 1.0, 0.0])).matrix()
    rx = pin.AngleAxis(psi, np.array([1.0, 0.0, 0.0])).matrix()
    assert np.allclose(rz @ ry @ rx, m.rotation)
    assert np.allclose(pose_to_se3([x, y, z, phi, theta, psi]).homogeneous, m.homogeneous)
    assert np.allclose(se3_to_pose(m), [x, y, z, phi, theta, psi])


def test_valid_arc_via_is_accepted(tmp_path, ur10):
    a = ur10.flange_in_world(P1).translation
    b = ur10.flange_in_world(P2).translation
    via = (a + b) / 2 + np.array([0.0, 0.0, 0.05])
    path = write(tmp_path, edit("    move: line\n", f"    move: arc\n    via: {floats(via)}\n"))
    check_against_robot(load_program(path), ur10)


# -- the recorded poses of a robot with a TCP ------------------------------------------------


def test_recorded_poses_and_vias_are_held_against_the_tcp(tmp_path):
    """The taught primitives are paths of the TCP: a recorded pose is the TCP's forward kinematics."""
    source = Path(__file__).parents[1] / "programs" / "ur5_arc.yaml"
    program = load_program(source)
    plain = load_robot("ur5", None, "tool0", mount_placement([0, 0, 0], [0, 0, 0]))
    check_against_robot(program, plain)  # the recorded poses are the flange's
    tool = pin.SE3(np.eye(3), np.array([0.0, 0.0, 0.15]))
    tooled = load_robot("ur5", None, "tool0", mount_placement([0, 0, 0], [0, 0, 0]), tcp=tool)
    with pytest.raises(InputError) as info:
        check_against_robot(program, tooled)  # 150 mm off
    assert [p.field for p in info.value.problems] == ["waypoints[0].pose", "waypoints[2].pose"]
    assert all("by 150.000 mm" in p.message for p in info.value.problems)
    # recorded as the TCP's: accepted
    lines = source.read_text().splitlines()
    poses = iter(se3_to_pose(tooled.tcp_in_world(wp.joints)) for wp in program.waypoints if wp.pose is not None)
    for k, line in enumerate(lines):
        if line.startswith("    pose: "):
            lines[k] = "    pose: [" + ", ".join(f"{v:.9f}" for v in next(poses)) + "]"
    path = tmp_path / "tcp.yaml"
    path.write_text("\n".join(lines) + "\n")
    check_against_robot(load_program(path), tooled)
