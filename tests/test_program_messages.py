"""The located warnings (cobotplan.program.messages): values of a program read in m or rad that look like mm or
deg are warned at the value, with the exact message and hint; programs in mm get none; the CLI prints them (and
``-q`` does not). Bad programs and their exact error messages are one table in test_bad_input.py."""

from __future__ import annotations

import pytest
from program_texts import (
    SMALL,
    edit,
    load_text,
    write,
)
from typer.testing import CliRunner

from cobotplan.cli import app
from cobotplan.errors import InputProblem
from cobotplan.program import (
    load_program,
)

runner = CliRunner()


MM_HINT = "lengths are read in m: if this program's lengths are in mm, add 'units: {length: mm}'"


DEG_HINT = "angles are read in rad: if this program's angles are in degrees, add 'units: {angle: deg}'"


@pytest.mark.parametrize("old, new, where, field, message, hint", [
    ("limits: [0.0, 1.0]", "limits: [0.0, 500]", "10:17", "cart.limits[1]",
     "500 m is more than 100 m from the world origin", MM_HINT),
    ("radius: 0.2", "radius: 3", "14:11", "singularity.radius",
     "3 m is beyond the reach of the largest UR arms (more than 2 m)", MM_HINT),
    ("xyz: [0.0, 0.0, 0.0]", "xyz: [0.0, 0.0, 12]", "7:21", "robot.mount.xyz[2]",
     "12 m puts the arm base more than 10 m from its carriage", MM_HINT),
    ("max_velocity: 0.5", "max_velocity: 50", "11:17", "cart.max_velocity",
     "50 m/s is very fast for a cart (more than 10 m/s)", MM_HINT),
    ("max_acceleration: 1.0", "max_acceleration: 500", "12:21", "cart.max_acceleration",
     "500 m/s^2 is a very high acceleration for a cart (more than 100 m/s^2)", MM_HINT),
    ("rpy: [0.0, 0.0, 0.0]", "rpy: [0.0, 0.0, 90]", "8:21", "robot.mount.rpy[2]",
     "90 rad is more than a full turn", DEG_HINT),
    ("    move: line", "    pose: [0.5, 0.2, 0.9, 0, 180, 0]\n    move: line", "25:30", "waypoints[1].pose[4]",
     "waypoint 'P2': 180 rad is more than a full turn", DEG_HINT),
])
def test_values_that_look_like_mm_or_deg_are_located_warnings(tmp_path, old, new, where, field, message, hint):
    path = write(tmp_path, edit(old, new))
    p = load_program(path)
    line, col = map(int, where.split(":"))
    assert p.warnings == (InputProblem(path, line, col, field, message, hint),)


def test_programs_in_mm_get_no_mm_warnings(tmp_path):
    text = edit("version: 1\n", "version: 1\nunits: {length: mm}\n", SMALL)
    text = text.replace("limits: [0.0, 1.0]", "limits: [0, 50000]").replace("radius: 0.2", "radius: 200")
    assert load_text(tmp_path, text).warnings == ()


@pytest.mark.parametrize("command", ["plan", "check"])
def test_the_cli_prints_warnings(tmp_path, command):
    path = write(tmp_path, edit("limits: [0.0, 1.0]", "limits: [0.0, 500]", SMALL))
    args = ["plan", str(path), "-o", str(tmp_path / "out.csv")] if command == "plan" else ["check", str(path)]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    warning = (f"warning: {path}:6:17: cart.limits[1]: 500 m is more than 100 m from the world origin ({MM_HINT})")
    assert [line for line in result.output.splitlines() if line.startswith(f"warning: {path}")] == [warning]
    quiet = runner.invoke(app, ["-q", *args])
    assert quiet.exit_code == 0 and "warning:" not in quiet.output
