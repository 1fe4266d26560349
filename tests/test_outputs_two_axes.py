"""Every export on a program with two cart axes (``cart.axes: [x, y]``).

The program (tests/data/two_axes/planar_xy.yaml) moves the carriage in x (0.5 -> 1.1 m) and in
y (0.1 -> -0.15 -> 0.05 m) over two line segments, 16 s. Its exports are read back with the
readers of test_urscript.py (a URScript reader that runs the script) and test_ros2.py (YAML,
a CDR decoder for the bag, a quintic solved from its boundary conditions), and held against
the plan's rows at the rate:

- URScript: the knots read from the script, interpolated by the module's ``hermite`` (and the
  script's own servoj calls), with the cart CSV's two columns, give configurations whose
  flange, by pinocchio's forward kinematics of the whole chain (``robot.model7``: the two
  prismatic axes, then the arm), is within 0.1 mm of the rows' flange, every arm joint within
  1e-3 rad, the cart exact;
- ROS 2: the goal's and the bag's joints are the two rails then the arm's; each point is a
  row (positions and velocities exactly), its velocities the rows' finite differences within
  P * max|acceleration| (twice the Taylor bound), and the controller's quintic keeps each cart axis
  within 0.1 mm, the joints within 1e-3 rad, the flange within 0.1 mm in the carriage frame;
- the CSV at a rate with velocities, in SI and in mm/deg;
- a count of cart joint names that is not the number of axes: the exact message, exit 2,
  nothing written.
"""

from __future__ import annotations

import csv
import io
from fractions import Fraction
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from test_outputs_ros2 import Cdr, points_of_goal, read_bag, sample
from test_outputs_urscript import knots_of, run_script, servoj_targets
from typer.testing import CliRunner

from cobotplan.cli import app
from cobotplan.outputs.csv import csv_text
from cobotplan.outputs.decimate import Reference
from cobotplan.outputs.ros2 import goal_yaml, ros2_trajectory
from cobotplan.outputs.urscript import cart_csv_text, hermite, urscript_export
from cobotplan.plan import plan_program
from cobotplan.program import load_program

PROGRAM = Path(__file__).resolve().parent / "data" / "two_axes" / "planar_xy.yaml"
ONE_AXIS = Path(__file__).resolve().parent.parent / "programs" / "ur3_line.yaml"
FLANGE_BOUND, JOINT_BOUND, CART_BOUND = 1e-4, 1e-3, 1e-4
ARM = ("shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint", "wrist_2_joint", "wrist_3_joint")

_PLANS: dict[float, object] = {}


def planned(rate: float):
    """The program planned at ``rate`` [Hz] with exact velocities (cached per rate)."""
    if rate not in _PLANS:
        result = plan_program(load_program(PROGRAM), rate_hz=rate, velocities=True)
        assert result.ok, result.findings
        _PLANS[rate] = result
    return _PLANS[rate]


def world_flange(robot, rows: np.ndarray) -> np.ndarray:
    """Flange origins in the world (N, 3) [m] by pinocchio's FK of the whole chain ``robot.model7``."""
    model = robot.model7
    data = model.createData()
    assert model.nq == 8 and [model.names[i] for i in (1, 2)] == ["cart_x", "cart_y"]
    fid = model.getFrameId(robot.flange)
    out = np.empty((len(rows), 3))
    for k, q in enumerate(np.asarray(rows, dtype=float)):
        pin.framesForwardKinematics(model, data, q)
        out[k] = data.oMf[fid].translation
    return out


def carriage_flange(robot, arm: np.ndarray) -> np.ndarray:
    """Flange origins (N, 3) [m] in the arm's base frame by pinocchio's FK of the arm alone."""
    model, data = robot.model, robot.model.createData()
    fid = model.getFrameId(robot.flange)
    out = np.empty((len(arm), 3))
    for k, q in enumerate(np.asarray(arm, dtype=float)):
        pin.framesForwardKinematics(model, data, q)
        out[k] = data.oMf[fid].translation
    return out


def read_csv(text: str) -> tuple[list[str], np.ndarray]:
    rows = list(csv.reader(io.StringIO(text)))
    return rows[0], np.array([[float(v) for v in r] for r in rows[1:]])


def test_the_program_moves_both_axes():
    """The cases below mean something only if the carriage really moves in x and in y."""
    result = planned(125.0)
    traj = result.trajectory
    assert traj.cart_names == ("cart_x", "cart_y") and traj.joints.shape == (2001, 8)
    assert result.robot.axes == 2
    assert np.ptp(traj.joints[:, 0]) > 0.5 and np.ptp(traj.joints[:, 1]) > 0.2
    # the whole chain's FK is the robot's own world FK (both axes translate the carriage)
    np.testing.assert_allclose(world_flange(result.robot, traj.joints[::50]),
                               result.robot.flange_positions_world(traj.joints[::50]), rtol=0, atol=1e-12)


# -- URScript and the cart CSV ----------------------------------------------------------------------------


@pytest.mark.parametrize("rate", [125.0, 500.0])
def test_urscript_knots_and_cart_csv_rebuild_the_rows(rate):
    result = planned(rate)
    traj, vel, robot = result.trajectory, result.rate.velocities, result.robot
    period = 1.0 / rate
    export = urscript_export(traj, vel, robot, period, "planar_xy")
    delay = 0.1
    header, cart_rows = read_csv(cart_csv_text(traj, delay))
    assert header == ["t", "cart_x", "cart_y"]
    n = len(traj.times)
    assert cart_rows.shape == (n, 3)
    np.testing.assert_allclose(cart_rows[:, 0] - delay, traj.times, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(cart_rows[:, 1:], traj.joints[:, :2])  # every row, exactly

    # the knots as written in the script, through the module's interpolation contract
    u, q, v = knots_of(export.text)
    assert u[0] == 0 and u[-1] == n - 1 and np.all(np.diff(u) > 0)
    rows = np.arange(n, dtype=float)
    i = np.clip(np.searchsorted(u, rows, side="left") - 1, 0, len(u) - 2)
    arm = hermite(u[i, None], u[i + 1, None], q[i], q[i + 1], v[i], v[i + 1], rows[:, None], period)
    rebuilt = np.column_stack([cart_rows[:, 1:], arm])
    joint_err = np.abs(arm - traj.joints[:, 2:]).max()
    flange_err = np.linalg.norm(world_flange(robot, rebuilt) - world_flange(robot, traj.joints), axis=1).max()
    assert joint_err <= JOINT_BOUND and flange_err <= FLANGE_BOUND, (joint_err, flange_err)
    assert flange_err > 0.5 * FLANGE_BOUND  # few knots: the bound is used
    # the script's own loop sends those targets: servoj call j is the row j
    targets, _ = servoj_targets(run_script(export.text))
    assert len(targets) == n - 1 == export.servoj_calls
    np.testing.assert_allclose(targets, arm[1:], rtol=0, atol=1e-12)
    # the check needs the y column: with y held at its first value the flange is far off
    held = rebuilt.copy()
    held[:, 1] = rebuilt[0, 1]
    assert np.linalg.norm(world_flange(robot, held) - world_flange(robot, traj.joints), axis=1).max() > 0.1
    print(f"two axes at {rate:g} Hz: {len(u)} knots, {len(export.text.encode())} bytes, flange "
          f"{flange_err * 1000:.4f} mm (world, both axes), joints {joint_err:.2e} rad")


def test_cart_csv_is_the_trajectory_csv_columns():
    traj = planned(125.0).trajectory
    cart = list(csv.reader(io.StringIO(cart_csv_text(traj))))
    full = list(csv.reader(io.StringIO(csv_text(traj))))
    assert full[0][:3] == cart[0] == ["t", "cart_x", "cart_y"]
    assert [r[:3] for r in full[1:]] == cart[1:]  # the same text, row by row


def test_the_reference_takes_the_robot_cart_axes():
    result = planned(125.0)
    with pytest.raises(ValueError, match="the robot has 2 cart axes, the rows 1 cart columns"):
        Reference(result.robot, result.trajectory.joints[:, 1:], 1, cart=True)


# -- ROS 2 --------------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def goal():
    result = planned(125.0)
    return result, ros2_trajectory(result.trajectory, result.rate.velocities, result.robot)


def test_ros2_goal_has_both_rails_and_the_rows(goal):
    result, tr = goal
    traj, vel, robot = result.trajectory, result.rate.velocities, result.robot
    names, points = points_of_goal(goal_yaml(tr))
    assert names == ["rail_x", "rail_y", *ARM]
    period_ns = 8_000_000
    t, rows = traj.times, traj.joints
    period = 1.0 / 125.0
    # Taylor: a difference quotient over h <= P of a velocity with |dv/dt| <= L is within L P / 2 of v;
    # L is estimated by the rows' largest |dv/dt| (an interval's mean, not its sup), hence P L
    sup_acc = np.abs(np.diff(vel, axis=0) / np.diff(t)[:, None]).max(axis=0)
    tolerance = period * sup_acc + 1e-12
    for p in points:
        k, rest = divmod(p["ns"], period_ns)
        assert rest == 0
        assert len(p["positions"]) == len(p["velocities"]) == len(p["accelerations"]) == 8
        assert p["positions"] == rows[k].tolist() and p["velocities"] == vel[k].tolist()
        lo, hi = max(k - 1, 0), min(k + 1, len(t) - 1)
        difference = (rows[hi] - rows[lo]) / (t[hi] - t[lo])
        assert np.all(np.abs(difference - np.array(p["velocities"])) <= tolerance), (k, difference, p["velocities"])
    assert {0, *traj.waypoint_rows} <= {p["ns"] // period_ns for p in points}
    # both rails move in the goal itself
    positions = np.array([p["positions"] for p in points])
    assert np.ptp(positions[:, 0]) > 0.5 and np.ptp(positions[:, 1]) > 0.2
    assert np.abs(np.array([p["velocities"] for p in points])[:, :2]).max() > 0.01
    assert np.abs(np.array([p["accelerations"] for p in points])[:, :2]).max() > 0.01
    # the controller's quintic at every row: each rail, the joints and the flange
    at = np.array([round(Fraction(float(x)) * 10**9) for x in t], dtype=np.int64)
    got = sample(points, at)
    cart_err = np.abs(got[:, :2] - rows[:, :2]).max(axis=0)
    joint_err = np.abs(got[:, 2:] - rows[:, 2:]).max()
    flange_err = np.linalg.norm(carriage_flange(robot, got[:, 2:]) - carriage_flange(robot, rows[:, 2:]),
                                axis=1).max()
    assert np.all(cart_err <= CART_BOUND) and joint_err <= JOINT_BOUND and flange_err <= FLANGE_BOUND
    world_err = np.linalg.norm(world_flange(robot, got) - world_flange(robot, rows), axis=1).max()
    assert world_err <= FLANGE_BOUND + np.hypot(*cart_err) + 1e-12
    print(f"two-axis goal at 125 Hz: {len(points)} points, cart x {cart_err[0] * 1000:.4f} mm, y "
          f"{cart_err[1] * 1000:.4f} mm, joints {joint_err:.2e} rad, flange {flange_err * 1000:.4f} mm "
          f"(world {world_err * 1000:.4f} mm)")


def test_ros2_cart_joint_names_are_checked(goal):
    result, _ = goal
    traj, vel, robot = result.trajectory, result.rate.velocities, result.robot
    tr = ros2_trajectory(traj, vel, robot, cart_joint_names=("gantry_x", "gantry_y"))
    assert tr.joint_names[:2] == ("gantry_x", "gantry_y")
    count = "the trajectory has 2 cart columns: give one cart joint name per column, "
    for bad, message in ((("rail",), count + "got 1 (rail)"), (("a", "b", "c"), count + "got 3 (a, b, c)"),
                         (("rail", "rail"), "joint names must differ: rail, rail, " + ", ".join(ARM))):
        with pytest.raises(ValueError) as info:
            ros2_trajectory(traj, vel, robot, cart_joint_names=bad)
        assert str(info.value) == message


# -- the command line ----------------------------------------------------------------------------------------


def test_export_writes_every_output_with_two_rails(tmp_path):
    result = CliRunner().invoke(app, ["export", str(PROGRAM), "--urscript", str(tmp_path / "p.script"),
                                      "--ros2", str(tmp_path / "goal.yaml"), "--rosbag", str(tmp_path / "bag"),
                                      "--rate", "125"])
    assert result.exit_code == 0, result.output
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bag", "goal.yaml", "p.cart.csv", "p.script"]
    header, cart = read_csv((tmp_path / "p.cart.csv").read_text())
    assert header == ["t", "cart_x", "cart_y"] and cart.shape == (2001, 3)
    names, points = points_of_goal((tmp_path / "goal.yaml").read_text())
    assert names == ["rail_x", "rail_y", *ARM]
    _, rows = read_bag(tmp_path / "bag")
    message = Cdr(bytes(rows[0][3])).joint_trajectory()
    assert message["joint_names"] == names
    assert message["points"] == [dict(p, effort=[]) for p in points]
    named = CliRunner().invoke(app, ["-q", "export", str(PROGRAM), "--ros2", str(tmp_path / "named.yaml"),
                                     "--rail-joint", "gantry_x, gantry_y"])
    assert named.exit_code == 0, named.output
    assert points_of_goal((tmp_path / "named.yaml").read_text())[0][:2] == ["gantry_x", "gantry_y"]


@pytest.mark.parametrize(("program", "names", "message"), [
    (PROGRAM, "rail", "error: --rail-joint: the trajectory has 2 cart columns: give one cart joint name per column, "
                      "got 1 (rail) (give 2 names separated by commas, e.g. --rail-joint rail_x,rail_y)"),
    (PROGRAM, "a,b,c", "error: --rail-joint: the trajectory has 2 cart columns: give one cart joint name per column, "
                       "got 3 (a, b, c) (give 2 names separated by commas, e.g. --rail-joint rail_x,rail_y)"),
    (PROGRAM, "rail_x,rail_x", "error: --rail-joint: joint names must differ: rail_x, rail_x, " + ", ".join(ARM)
     + " (give joint names that differ from each other and from the arm's)"),
    (ONE_AXIS, "rail_x,rail_y", "error: --rail-joint: the trajectory has 1 cart column: give one cart joint name per "
                                "column, got 2 (rail_x, rail_y) (give one name, e.g. --rail-joint rail)"),
    (PROGRAM, "rail_x,", "error: --rail-joint: joint name '' is not a ROS name (a letter, then letters, digits or "
                         "'_') (e.g. --rail-joint rail, or --rail-joint rail_x,rail_y on two cart axes)"),
])
def test_a_wrong_count_of_cart_joint_names_is_a_usage_error(tmp_path, program, names, message):
    result = CliRunner().invoke(app, ["-q", "export", str(program), "--urscript", str(tmp_path / "p.script"),
                                      "--ros2", str(tmp_path / "goal.yaml"), "--rosbag", str(tmp_path / "bag"),
                                      "--rail-joint", names])
    assert result.exit_code == 2, result.output
    assert result.output.strip().splitlines()[-1] == message
    assert "Traceback" not in result.output and isinstance(result.exception, SystemExit)  # an exit, not a crash
    assert list(tmp_path.iterdir()) == []  # nothing written, not even the URScript program


# -- the CSV at a rate ----------------------------------------------------------------------------------------


@pytest.mark.parametrize("units", ["si", "deg"])
def test_csv_with_velocities_has_both_cart_columns(units):
    result = planned(125.0)
    traj, vel = result.trajectory, result.rate.velocities
    header, table = read_csv(csv_text(traj, vel, units))
    if units == "si":
        names = ["cart_x", "cart_y", *ARM]
        scale = np.ones(8)
    else:
        names = ["cart_x_mm", "cart_y_mm", *(f"{n}_deg" for n in ARM)]
        scale = np.r_[1000.0, 1000.0, np.full(6, 180.0 / np.pi)]
    assert header == ["t", *names, *(f"{n}_vel" for n in names)]
    np.testing.assert_array_equal(table[:, 0], traj.times)
    np.testing.assert_array_equal(table[:, 1:9], traj.joints * scale)
    np.testing.assert_array_equal(table[:, 9:], (vel + 0.0) * scale)
    if units == "deg":  # the y axis in mm too: 0.1 m is 100 mm at the start
        assert table[0, 1:3].tolist() == [500.0, 100.0]


def test_plan_command_writes_two_cart_columns_in_mm(tmp_path):
    out = tmp_path / "r.csv"
    result = CliRunner().invoke(app, ["-q", "plan", str(PROGRAM), "--rate", "125", "--velocities", "--units", "deg",
                                      "-o", str(out)])
    assert result.exit_code == 0, result.output
    header, table = read_csv(out.read_text())
    assert header[:3] == ["t", "cart_x_mm", "cart_y_mm"] and header[9:11] == ["cart_x_mm_vel", "cart_y_mm_vel"]
    assert len(header) == table.shape[1] == 17
    traj = planned(125.0).trajectory
    np.testing.assert_array_equal(table[:, 1:3], traj.joints[:, :2] * 1000.0)
