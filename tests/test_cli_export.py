"""``cobotplan export``: every output written from one command, the exact usage errors of its options (exit 2,
nothing written) and its help; on the paper program and on a program with two cart axes
(tests/data/two_axes/planar_xy.yaml), read back with the readers of test_outputs_ros2.py and test_outputs_csv.py."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from conftest import PROGRAMS
from test_outputs_csv import parse_csv
from test_outputs_ros2 import ARM, Cdr, points_of_goal, read_bag
from two_axes import PLANAR_XY
from typer.testing import CliRunner

from cobotplan.cli import app

# -- the paper program --------------------------------------------------------------------------------------


PAPER = PROGRAMS / "paper_ur10_line.yaml"


def test_export_writes_every_output(tmp_path):
    from typer.testing import CliRunner

    from cobotplan.cli import app

    out = tmp_path
    result = CliRunner().invoke(app, ["export", str(PAPER), "--urscript", str(out / "p.script"), "--ros2",
                                      str(out / "goal.yaml"), "--rosbag", str(out / "bag"), "--rate", "125",
                                      "--rail-joint", "linear_axis", "--topic", "/rail_arm/joint_trajectory"])
    assert result.exit_code == 0, result.output
    assert sorted(p.name for p in out.iterdir()) == ["bag", "goal.yaml", "p.cart.csv", "p.script"]
    size = (out / "p.script").stat().st_size
    assert size < 100_000
    assert f"{size} bytes" in result.output and "wrote" in result.output
    assert "allow_nonzero_velocity_at_trajectory_end" in result.output  # the paper case ends moving
    names, points = points_of_goal((out / "goal.yaml").read_text())
    assert names[0] == "linear_axis" and len(points) <= 1000
    _, rows = read_bag(out / "bag")
    assert rows[0][0] == "/rail_arm/joint_trajectory"
    assert Cdr(bytes(rows[0][3])).joint_trajectory()["points"] == [dict(p, effort=[]) for p in points]
    cart = np.loadtxt(out / "p.cart.csv", delimiter=",", skiprows=1)
    assert cart[0, 0] == 0.1 and abs(cart[-1, 0] - 200.1) < 1e-9  # t + the lookahead time (default 0.1 s)
    script = (out / "p.script").read_text()
    assert "lookahead_time=0.1, gain=300)" in script and "t=0.008," in script


@pytest.mark.parametrize(("args", "option", "words"), [
    (["--gain", "50"], "--gain", "gain must be in [100, 2000]"),
    (["--lookahead", "0.5"], "--lookahead", "lookahead_time must be in [0.03, 0.2]"),
    (["--servoj-t", "0.003"], "--servoj-t", "whole number of controller periods"),
    (["--start-output", "9"], "--start-output", "0..7"),
    (["--start-output", "x"], "--start-output", "not an output number"),
    (["--cart-delay", "2"], "--cart-delay", "cart delay must be in [0, 1]"),
    (["--max-points", "1"], "--max-points", "max_points must be a whole number >= 2"),
    (["--max-points", "3"], "--max-points", "points, more than max_points = 3 (use --max-points "),
    (["--rail-joint", "2x"], "--rail-joint", "not a ROS name"),
    (["--rail-joint", "elbow_joint"], "--rail-joint", "must differ"),
    (["--topic", "a b"], "--topic", "not a ROS topic name"),
])
def test_export_option_errors_are_usage_errors(tmp_path, args, option, words):
    from typer.testing import CliRunner

    from cobotplan.cli import app

    goal = tmp_path / "goal.yaml"
    result = CliRunner().invoke(app, ["export", str(PAPER), "--urscript", str(tmp_path / "p.script"),
                                      "--ros2", str(goal), "--rosbag", str(tmp_path / "bag"), *args])
    assert result.exit_code == 2, result.output
    assert f"error: {option}: " in result.output and words in result.output, result.output
    assert list(tmp_path.iterdir()) == []  # nothing written


@pytest.mark.parametrize(("args", "message"), [
    (["--ros2", "g.yaml", "--servoj-t", "0.016"], "--servoj-t: it goes with the URScript program (add --urscript "
                                                  "OUT, or leave it out)"),
    (["--ros2", "g.yaml", "--gain", "300"], "--gain: it goes with the URScript program (add --urscript OUT, or "
                                            "leave it out)"),
    (["--urscript", "p.script", "--max-points", "50"], "--max-points: it goes with the ROS 2 trajectory (add "
                                                       "--ros2 or --rosbag OUT, or leave it out)"),
    (["--ros2", "g.yaml", "--topic", "/a"], "--topic: it goes with the ROS 2 bag (add --rosbag OUT, or leave it "
                                            "out)"),
    ([], "export: nothing to export (give --urscript, --ros2 or --rosbag (or several))"),
    (["--urscript", "p.script", "--rate", "4"], "--rate: at 4 Hz the controller period (0.25 s) is longer than "
                                                "servoj's t may be (0.2 s) (give the controller's rate, e.g. --rate "
                                                "125 (CB3) or --rate 500 (e-series))"),
])
def test_an_option_of_another_output_or_a_rate_servoj_cannot_take_is_refused(tmp_path, monkeypatch, args, message):
    monkeypatch.chdir(tmp_path)
    result = CliRunner().invoke(app, ["export", str(PAPER), *args])
    assert result.exit_code == 2, result.output
    assert result.output == f"error: {message}\n"
    assert list(tmp_path.iterdir()) == []


def test_a_ros2_export_at_a_low_rate_is_not_held_to_servoj(tmp_path):
    result = CliRunner().invoke(app, ["-q", "export", str(PAPER), "--ros2", str(tmp_path / "g.yaml"), "--rate", "4"])
    assert result.exit_code == 0, result.output
    assert (tmp_path / "g.yaml").read_text().startswith("# FollowJointTrajectory goal")


def test_export_rate_must_be_positive(tmp_path):
    from typer.testing import CliRunner

    from cobotplan.cli import app

    result = CliRunner().invoke(app, ["export", str(PAPER), "--ros2", str(tmp_path / "goal.yaml"), "--rate", "-5"])
    assert result.exit_code == 2
    assert "Invalid value for '--rate': the rate must be a positive number of Hz, got -5" in result.output
    assert list(tmp_path.iterdir()) == []


def test_export_output_errors(tmp_path):
    from typer.testing import CliRunner

    from cobotplan.cli import app

    runner = CliRunner()
    result = runner.invoke(app, ["export", str(PAPER)])
    assert result.exit_code == 2 and "export: nothing to export" in result.output
    result = runner.invoke(app, ["export", str(PAPER), "--ros2", str(tmp_path / "g.yaml"),
                                 "--cart-csv", str(tmp_path / "c.csv")])
    assert result.exit_code == 2 and "--cart-csv: the cart CSV goes with the URScript program" in result.output
    (tmp_path / "bag").mkdir()
    result = runner.invoke(app, ["export", str(PAPER), "--rosbag", str(tmp_path / "bag")])
    assert result.exit_code == 2 and "exists" in result.output
    assert [p.name for p in tmp_path.iterdir()] == ["bag"] and not any((tmp_path / "bag").iterdir())


def test_export_help_gives_defaults_and_ranges():
    from typer.testing import CliRunner

    from cobotplan.cli import app

    text = " ".join(CliRunner().invoke(app, ["export", "--help"], terminal_width=200).output.split())
    for words in ("--servoj-t", "up to 0.2 s", "(default: one period)", "--lookahead", "0.03..0.2",
                  "default: 0.1", "--gain", "100..2000", "default: 300", "--start-output", "0..7", "'none'",
                  "--cart-delay", "0..1", "(default: the lookahead time)", "--max-points", ">= 2", "default: 1000",
                  "--ros2", "--rosbag", "--rail-joint", "default: rail", "--topic"):
        assert words in text, words


# -- two cart axes ---------------------------------------------------------------------------------------------


ONE_AXIS = Path(__file__).resolve().parent.parent / "programs" / "ur3_line.yaml"


def test_export_writes_every_output_with_two_rails(tmp_path):
    result = CliRunner().invoke(app, ["export", str(PLANAR_XY), "--urscript", str(tmp_path / "p.script"),
                                      "--ros2", str(tmp_path / "goal.yaml"), "--rosbag", str(tmp_path / "bag"),
                                      "--rate", "125"])
    assert result.exit_code == 0, result.output
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bag", "goal.yaml", "p.cart.csv", "p.script"]
    header, cart = parse_csv((tmp_path / "p.cart.csv").read_text())
    assert header == ["t", "cart_x", "cart_y"] and cart.shape == (2001, 3)
    names, points = points_of_goal((tmp_path / "goal.yaml").read_text())
    assert names == ["rail_x", "rail_y", *ARM]
    _, rows = read_bag(tmp_path / "bag")
    message = Cdr(bytes(rows[0][3])).joint_trajectory()
    assert message["joint_names"] == names
    assert message["points"] == [dict(p, effort=[]) for p in points]
    named = CliRunner().invoke(app, ["-q", "export", str(PLANAR_XY), "--ros2", str(tmp_path / "named.yaml"),
                                     "--rail-joint", "gantry_x, gantry_y"])
    assert named.exit_code == 0, named.output
    assert points_of_goal((tmp_path / "named.yaml").read_text())[0][:2] == ["gantry_x", "gantry_y"]


@pytest.mark.parametrize(("program", "names", "message"), [
    (PLANAR_XY, "rail", "error: --rail-joint: the trajectory has 2 cart columns: give one cart joint name per column, "
                      "got 1 (rail) (give 2 names separated by commas, e.g. --rail-joint rail_x,rail_y)"),
    (PLANAR_XY, "a,b,c", "error: --rail-joint: the trajectory has 2 cart columns: give one cart joint name per column, "
                       "got 3 (a, b, c) (give 2 names separated by commas, e.g. --rail-joint rail_x,rail_y)"),
    (PLANAR_XY, "rail_x,rail_x", "error: --rail-joint: joint names must differ: rail_x, rail_x, " + ", ".join(ARM)
     + " (give joint names that differ from each other and from the arm's)"),
    (ONE_AXIS, "rail_x,rail_y", "error: --rail-joint: the trajectory has 1 cart column: give one cart joint name per "
                                "column, got 2 (rail_x, rail_y) (give one name, e.g. --rail-joint rail)"),
    (PLANAR_XY, "rail_x,", "error: --rail-joint: joint name '' is not a ROS name (a letter, then letters, digits or "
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


def test_a_wrong_count_of_cart_joint_names_fails_before_planning(tmp_path):
    result = CliRunner().invoke(app, ["export", str(PLANAR_XY), "--ros2", str(tmp_path / "goal.yaml"),
                                      "--rail-joint", "gantry"])
    assert result.exit_code == 2, result.output
    assert "from -> to" not in result.output  # no plan table: the count is checked on the loaded program
    assert result.output.strip().splitlines()[-1].startswith("error: --rail-joint: the trajectory has 2 cart columns")
