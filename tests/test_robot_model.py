"""The robot model (cobotplan.robot.model) with a tool centre point: Robot.tcp, its poses (one and vectorised),
TCP <-> flange targets, and the refusal of a TCP that is not a finite rigid transform."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from cobotplan.errors import RobotModelError
from cobotplan.robot import load_robot, mount_placement
from cobotplan.robot.ur import pose_errors

TCP = pin.SE3(pin.rpy.rpyToMatrix(0.3, -0.5, 1.2), np.array([0.04, -0.03, 0.15]))
MOUNTS = {
    "upright": mount_placement([0.1, -0.4, 0.5], [0, 0, 0.7]),
    "inverted": mount_placement([0.0, 0.3, 1.8], [np.pi, 0, -0.4]),
}
TOL = 1e-12


def _load(name, flange="tool0", tcp=None, mount="upright"):
    return load_robot(name, None, flange, MOUNTS[mount], tcp=tcp)


def _rows(n, seed):
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.uniform(-1.0, 2.0, n), rng.uniform(-2 * np.pi, 2 * np.pi, (n, 6))])


def _tcp_frame_fk(robot, tcp, q7) -> np.ndarray:
    """The TCP as a pinocchio frame on the flange's joint (independent of Robot's composition)."""
    m = robot.model.copy()
    flange = m.frames[robot.flange_id]
    fid = m.addFrame(pin.Frame("tcp", flange.parentJoint, robot.flange_id, flange.placement * tcp,
                               pin.FrameType.OP_FRAME))
    d = m.createData()
    pin.framesForwardKinematics(m, d, np.asarray(q7[1:], float))
    base = pin.SE3(np.eye(3), np.array([q7[0], 0.0, 0.0])) * robot.mount
    return (base * d.oMf[fid]).homogeneous


@pytest.mark.parametrize("mount", MOUNTS)
@pytest.mark.parametrize("name", ["ur10", "ur10e", "ur3e"])
def test_tcp_in_world_is_a_frame_on_the_flange(name, mount):
    robot = _load(name, tcp=TCP, mount=mount)
    assert robot.has_tcp and np.array_equal(robot.tcp.homogeneous, TCP.homogeneous)
    for q7 in _rows(30, 1):
        ref = _tcp_frame_fk(robot, TCP, q7)
        assert np.abs(robot.tcp_in_world(q7).homogeneous - ref).max() < TOL
        base = robot.base_in_world(q7[0]).actInv(robot.tcp_in_world(q7)).homogeneous
        assert np.abs(robot.tcp_in_base(q7[1:]).homogeneous - base).max() < TOL


@pytest.mark.parametrize("n", [7, 1500])  # pinocchio row by row; the closed form above 1000 rows
@pytest.mark.parametrize("flange", ["tool0", "ee_link"])  # ee_link: no closed form, pinocchio always
@pytest.mark.parametrize("name", ["ur5", "ur16e"])
def test_vectorised_tcp_poses_match_one_by_one(name, flange, n):
    robot = _load(name, flange=flange, tcp=TCP, mount="inverted")
    assert (robot.analytic is None) == (flange == "ee_link")
    # the CB URDFs write pi/2 with 12 digits: their FK differs from the closed form by ~1e-11
    tol = 1e-9 if robot.analytic is not None and n > 1000 else TOL
    rows = _rows(n, 2)
    one = np.array([robot.tcp_in_world(q).homogeneous for q in rows])
    poses = robot.tcp_poses_world(rows)
    assert poses.shape == (n, 4, 4)
    dp, dr = pose_errors(poses, one)
    assert dp.max() < tol and dr.max() < tol
    assert np.abs(robot.tcp_positions_world(rows) - one[:, :3, 3]).max() < tol
    flange_one = np.array([robot.flange_in_world(q).homogeneous for q in rows])
    dp, dr = pose_errors(robot.flange_poses_world(rows), flange_one)
    assert dp.max() < tol and dr.max() < tol
    assert np.abs(robot.flange_poses_world(rows)[:, :3, 3] - robot.flange_positions_world(rows)).max() < TOL


@pytest.mark.parametrize("name", ["ur10", "ur20"])
def test_the_flange_stays_the_point_p(name):
    """A TCP moves the tool tip, not P: flange positions and clearance are those without a TCP."""
    plain, tooled = _load(name), _load(name, tcp=TCP)
    rows = _rows(1200, 3)
    assert np.array_equal(plain.flange_positions_world(rows), tooled.flange_positions_world(rows))
    assert np.array_equal(plain.flange_in_world(rows[0]).homogeneous, tooled.flange_in_world(rows[0]).homogeneous)
    assert not np.allclose(tooled.tcp_positions_world(rows), tooled.flange_positions_world(rows))


@pytest.mark.parametrize("name", ["ur3", "ur5e"])
def test_without_a_tcp_the_tcp_is_the_flange_bit_for_bit(name):
    for robot in (_load(name), _load(name, tcp=pin.SE3.Identity())):
        assert not robot.has_tcp
        rows = _rows(1100, 4)
        assert np.array_equal(robot.tcp_positions_world(rows), robot.flange_positions_world(rows))
        assert np.array_equal(robot.tcp_poses_world(rows[:5]), robot.flange_poses_world(rows[:5]))
        q = rows[0]
        assert np.array_equal(robot.tcp_in_world(q).homogeneous, robot.flange_in_world(q).homogeneous)
        T = robot.flange_poses_world(rows[:3])
        assert np.array_equal(robot.tcp_to_flange(T), T) and robot.tcp_to_flange(T) is not T


@pytest.mark.parametrize("name", ["ur10", "ur30"])
def test_tcp_target_to_flange_target(name):
    robot = _load(name, tcp=TCP)
    rows = _rows(20, 5)
    tcp_world = robot.tcp_poses_world(rows)
    flange_world = robot.flange_poses_world(rows)
    # arrays (N, 4, 4), a single 4x4, and pin.SE3: T_flange = T_tcp tcp^-1, in any frame
    dp, dr = pose_errors(robot.tcp_to_flange(tcp_world), flange_world)
    assert dp.max() < TOL and dr.max() < TOL
    assert np.abs(robot.tcp_to_flange(tcp_world[0]) - flange_world[0]).max() < TOL
    for q7 in rows[:5]:
        se3 = robot.tcp_to_flange(robot.tcp_in_world(q7))
        assert isinstance(se3, pin.SE3)
        assert np.abs(se3.homogeneous - robot.flange_in_world(q7).homogeneous).max() < TOL
        in_base = robot.tcp_to_flange(robot.tcp_in_base(q7[1:]))
        assert np.abs(in_base.homogeneous - robot.flange_in_base(q7[1:]).homogeneous).max() < TOL
    back = robot.flange_to_tcp(robot.tcp_to_flange(tcp_world))
    dp, dr = pose_errors(back, tcp_world)
    assert dp.max() < TOL and dr.max() < TOL
    # the flange is 0.15 m behind a TCP 0.15 m along z (and to the side by x, y)
    assert np.linalg.norm(tcp_world[:, :3, 3] - flange_world[:, :3, 3], axis=1) == pytest.approx(
        np.full(20, np.linalg.norm(TCP.translation)), abs=TOL)


def test_bad_poses_and_a_bad_tcp_are_refused():
    robot = _load("ur10e", tcp=TCP)
    with pytest.raises(ValueError, match=r"shape \(\.\.\., 4, 4\)"):
        robot.tcp_to_flange(np.zeros((3, 3)))
    with pytest.raises(RobotModelError) as info:
        _load("ur10e", tcp=np.eye(4))
    assert info.value.field == "robot.tcp" and "finite rigid transform" in info.value.message
    bad = pin.SE3.Identity()
    bad.translation = np.array([np.nan, 0.0, 0.0])
    with pytest.raises(RobotModelError):
        _load("ur10", tcp=bad)


def test_the_robot_keeps_its_own_copy_of_the_tcp():
    tcp = pin.SE3(np.eye(3), np.array([0.0, 0.0, 0.15]))
    robot = _load("ur5e", tcp=tcp)
    tcp.translation = np.array([0.0, 0.0, 0.5])
    assert robot.tcp.translation[2] == 0.15


@pytest.mark.parametrize("rpy", [(0.0, 0.0, 0.0), (0.0, 0.0, 0.7), (np.pi, 0.0, -0.4)])
def test_world_poses_and_base_targets_invert_each_other(rpy):
    """flange_poses_world (vectorised, a mount without rotation taken as a shift only) against
    pinocchio one by one, and base_targets / BaseTargets taking them back to the arm's base."""
    from cobotplan.robot.model import BaseTargets, base_targets

    robot = load_robot("ur10", None, "tool0", mount_placement([0.1, -0.4, 0.5], rpy))
    rows = _rows(1500, 4)
    world = robot.flange_poses_world(rows)
    one = np.array([robot.flange_in_world(q).homogeneous for q in rows])
    dp, dr = pose_errors(world, one)
    assert dp.max() < 1e-9 and dr.max() < 1e-9  # the CB URDF's pi/2 in 12 digits: ~1e-11
    base = np.array([robot.flange_in_base(q[1:]).homogeneous for q in rows])
    targets = base_targets(robot, world[:, :3, 3], world[:, :3, :3], rows[:, 0])
    dp, dr = pose_errors(targets, base)
    assert dp.max() < 1e-9 and dr.max() < 1e-9
    lazy = BaseTargets(robot, world[:, :3, 3], world[:, :3, :3], rows[:, 0])
    assert len(lazy) == len(rows)
    for part in (slice(0, 7), slice(700, 1500), slice(None)):
        np.testing.assert_array_equal(lazy[part], targets[part])
    np.testing.assert_array_equal(lazy[-1], targets[-1])


# -- URDFs that cannot be used: what is wrong, from the file itself ------------------------------------------------


def _urdf_program(tmp_path, urdf_text: str):
    from pathlib import Path

    paper = (Path(__file__).resolve().parent.parent / "programs" / "paper_ur10_line.yaml").read_text()
    assert "  model: ur10\n" in paper
    (tmp_path / "arm.urdf").write_text(urdf_text)
    path = tmp_path / "prog.yaml"
    path.write_text(paper.replace("  model: ur10\n", "  urdf: arm.urdf\n"))
    return path


def _ur10_urdf() -> str:
    from cobotplan.robot.model import _erd_urdf

    return _erd_urdf("ur10").read_text()


def test_a_broken_urdf_is_one_message_with_the_parser_s_words_and_nothing_else_on_stderr(tmp_path):
    import subprocess
    import sys

    path = _urdf_program(tmp_path, _ur10_urdf()[:5000])  # cut inside an element
    done = subprocess.run([sys.executable, "-m", "cobotplan", "check", str(path)], capture_output=True, text=True)
    assert done.returncode == 2
    lines = done.stderr.splitlines()
    assert len(lines) == 1, done.stderr  # the parser's own output does not leak past the message
    assert lines[0].startswith(f"error: {path}:") and "robot.urdf: cannot read URDF '" in lines[0]
    said = lines[0].split("(the URDF parser says: ")[1]
    assert said.startswith("Error") and " line " in said  # urdfdom's own words, whose form varies by version


def test_a_continuous_joint_is_named_with_its_coordinates(tmp_path):
    from typer.testing import CliRunner

    from cobotplan.cli import app

    text = _ur10_urdf()
    old = 'name="shoulder_pan_joint" type="revolute"'
    assert old in text
    path = _urdf_program(tmp_path, text.replace(old, 'name="shoulder_pan_joint" type="continuous"'))
    result = CliRunner().invoke(app, ["check", str(path)])
    assert result.exit_code == 2
    assert ("robot: the arm must have 6 joints of one coordinate each (revolute or prismatic, with limits); this "
            "model has 6 joint(s) and 7 coordinates: shoulder_pan_joint (continuous: 2 coordinates), "
            "shoulder_lift_joint (revolute), elbow_joint (revolute)") in " ".join(result.output.split())


def test_limits_no_value_satisfies_are_the_urdf_s_fault(tmp_path):
    import re

    from typer.testing import CliRunner

    from cobotplan.cli import app

    text = _ur10_urdf()
    joint = re.search(r'<joint name="elbow_joint".*?</joint>', text, flags=re.S).group(0)
    swapped = re.sub(r'lower="[^"]*"', 'lower="1"', re.sub(r'upper="[^"]*"', 'upper="-1"', joint))
    path = _urdf_program(tmp_path, text.replace(joint, swapped))
    result = CliRunner().invoke(app, ["check", str(path)])
    assert result.exit_code == 2
    assert ("robot: joint elbow_joint has its lower limit 1 above its upper limit -1 in the model: no value "
            "satisfies them (fix the URDF's <limit>)") in " ".join(result.output.split())
    assert "waypoints[" not in result.output  # not blamed on the taught joints
