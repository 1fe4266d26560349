"""`cobotplan plan` end to end, through typer's CliRunner."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import PROGRAMS
from props import check_trajectory
from test_outputs_csv import parse_csv
from two_axes import PLANAR_XY, planned
from typer.testing import CliRunner

from cobotplan.cli import app
from cobotplan.outputs.csv import NUMBER_RELATIVE_ERROR

runner = CliRunner()


def test_paper_plan_default_method(paper_program, tmp_path):
    out = tmp_path / "paper.csv"
    result = runner.invoke(app, ["plan", str(paper_program), "-o", str(out)])
    assert result.exit_code == 0, result.output
    figures = check_trajectory(paper_program, out)
    assert figures["rows"] == 5068
    assert figures["min_clearance"] > 0.2


def test_paper_linear_fails_and_writes_nothing(paper_program, tmp_path):
    out = tmp_path / "linear.csv"
    result = runner.invoke(app, ["plan", str(paper_program), "-o", str(out), "--method", "linear"])
    assert result.exit_code == 1
    assert "segment 1 (P1 -> P2): the linear cart law enters the singular region: at t = " in result.output
    assert not out.exists()


def test_failed_plan_leaves_existing_output_untouched(paper_program, tmp_path):
    out = tmp_path / "keep.csv"
    out.write_text("previous contents\n")
    result = runner.invoke(app, ["plan", str(paper_program), "-o", str(out), "--method", "linear"])
    assert result.exit_code == 1
    assert out.read_text() == "previous contents\n"
    assert [p.name for p in tmp_path.iterdir()] == ["keep.csv"]


def test_output_in_missing_folder_is_input_error(paper_program, tmp_path):
    out = tmp_path / "missing" / "x.csv"
    result = runner.invoke(app, ["plan", str(paper_program), "-o", str(out)])
    assert result.exit_code == 2
    assert "does not exist" in result.output
    assert not out.parent.exists()


def test_unknown_method_is_usage_error(paper_program):
    result = runner.invoke(app, ["plan", str(paper_program), "--method", "teleport"])
    assert result.exit_code == 2
    assert "'teleport' is not one of 'corridor', 'variational', 'linear', 'redundant'" in result.output


def test_csv_is_deterministic(paper_program, tmp_path):
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    for out in (a, b):
        assert runner.invoke(app, ["plan", str(paper_program), "-o", str(out)]).exit_code == 0
    assert a.read_bytes() == b.read_bytes()


def test_wider_berth_keeps_joint_speeds_within_limits(tmp_path, monkeypatch):
    """ur5_fast_pass: at the least clearance shoulder_pan would be too fast; the plan keeps
    every joint within its speed limit (checked on the CSV) by passing farther away. Without the
    wider berth, rows on the joints' speeds keep them within too; without either it is refused."""
    from cobotplan.plan import plan_program, plan_segment, prepare
    from cobotplan.program import load_program

    path = PROGRAMS / "ur5_fast_pass.yaml"
    out = tmp_path / "fast.csv"
    assert runner.invoke(app, ["plan", str(path), "-o", str(out)]).exit_code == 0
    figures = check_trajectory(path, out)
    assert figures["max_joint_speed_ratio"] <= 1.0
    program = load_program(path)
    robot, motions = prepare(program)
    import cobotplan.plan as plan_module

    monkeypatch.setattr(plan_module, "SPEED_RETRIES", 0)
    rows_only = plan_program(program)
    assert rows_only.ok and rows_only.segments[0].measurement.max_joint_speed_ratio <= 1.0
    assert rows_only.problem.keep is None and rows_only.problem.rows[0] is not None  # no wider berth: rows
    monkeypatch.setattr(plan_module, "SPEED_ROUNDS", 0)
    tight = plan_segment(program, robot, motions[0], "corridor")
    assert tight.reason.value == "joint-limits" and tight.measurement.max_joint_speed_ratio > 1.0


EDGE = Path(__file__).resolve().parent / "data" / "edge"


@pytest.mark.parametrize("name", ["fast_cart", "start_just_outside"])
def test_edge_programs_plan(name, tmp_path):
    """fast_cart: no max_velocity means no cart speed limit (the law needs 1.09 m/s);
    start_just_outside: the flange starts 0.3 mm outside the cylinder and moves away, so
    the cart may stay where it was taught."""
    path = EDGE / f"{name}.yaml"
    out = tmp_path / "edge.csv"
    result = runner.invoke(app, ["plan", str(path), "-o", str(out)])
    assert result.exit_code == 0, result.output
    check_trajectory(path, out)


@pytest.mark.parametrize("method", ["corridor", "variational"])
def test_verbose_table_names_each_solver(paper_program, tmp_path, method):
    out = tmp_path / "v.csv"
    result = runner.invoke(app, ["plan", str(paper_program), "-o", str(out), "-v", "--method", method])
    assert result.exit_code == 0, result.output
    assert "solver" in result.output
    assert "IK analytic" in result.output
    assert out.exists()


def test_no_taught_timing_warning_where_the_flange_starts_and_stops_at_rest(tmp_path):
    """ur10_wrist_band's one segment is quintic: the flange rests at both ends, so its taught timing
    makes no velocity jump; the linear cart law, which starts and stops at speed, is not blamed on it."""
    program = PROGRAMS / "ur10_wrist_band.yaml"
    for method in ("linear", "corridor"):
        result = runner.invoke(app, ["plan", str(program), "-o", str(tmp_path / "w.csv"), "--method", method])
        assert "taught timing makes the flange's velocity jump" not in result.output, (method, result.output)
    paper = runner.invoke(app, ["plan", str(PROGRAMS / "paper_ur10_line.yaml"), "-o", str(tmp_path / "p.csv")])
    assert paper.output.count("taught timing makes the flange's velocity jump") == 2  # linear timing: it does


def test_plan_command_writes_two_cart_columns_in_mm(tmp_path):
    out = tmp_path / "r.csv"
    result = CliRunner().invoke(app, ["-q", "plan", str(PLANAR_XY), "--rate", "125", "--velocities", "--units", "deg",
                                      "-o", str(out)])
    assert result.exit_code == 0, result.output
    header, table = parse_csv(out.read_text())
    assert header[:3] == ["t", "cart_x_mm", "cart_y_mm"] and header[9:11] == ["cart_x_mm_vel", "cart_y_mm_vel"]
    assert len(header) == table.shape[1] == 17
    traj = planned(125.0).trajectory
    np.testing.assert_allclose(table[:, 1:3], traj.joints[:, :2] * 1000.0, rtol=NUMBER_RELATIVE_ERROR, atol=0)


#: Modules the paper's plan has no use for, each costing start-up time when imported.
UNUSED_BY_PLAN = ("numpy.random", "scipy.optimize", "scipy.spatial", "scipy.interpolate", "scipy.sparse",
                  "matplotlib", "meshcat", "umsgpack", "rosbags")


def test_plan_command_imports_none_of_the_modules_it_does_not_use_and_seldom_collects(tmp_path):
    out = tmp_path / "paper.csv"
    code = ("import gc, sys; from cobotplan.cli import main; "
            "before = sum(s['collections'] for s in gc.get_stats())\n"
            f"sys.argv = ['cobotplan', 'plan', {str(PROGRAMS / 'paper_ur10_line.yaml')!r}, '-q', '-o', {str(out)!r}]\n"
            "try:\n    main()\nexcept SystemExit as e:\n    assert not e.code, e.code\n"
            f"print(sorted(m for m in {UNUSED_BY_PLAN!r} if m in sys.modules))\n"
            "print(sum(s['collections'] for s in gc.get_stats()) - before)")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    unused, collections = done.stdout.split("\n")[:2]
    assert unused == "[]" and out.stat().st_size > 0
    # With Python's default thresholds the run collects some hundred times (most of its imports
    # come after the command is parsed); with the CLI's, a few times at most.
    assert int(collections) <= 10, collections
