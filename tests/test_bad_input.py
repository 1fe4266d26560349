"""Bad input never crashes, never executes, never half-writes.

One table, :data:`CASES`, holds every claim about a bad program: an input and the
exact located messages ``FILE:LINE:COL: field.path: what (hint)`` it must give.
Each case runs through the reader (``load_program``, then the robot checks that
``plan`` and ``check`` make) and through the CLI (``plan`` and ``check`` via typer's
CliRunner on ``cobotplan.cli.app``): exit code 2, exactly those ``error:`` lines,
nothing written. Positions are found in the input text (``at``), not taken from
the output. Claims that need a computed input (forward kinematics, a URDF file,
a patched reader) use the same harness, :func:`refused`.

The rest: outputs that cannot be written, usage errors, determinism, and a real
``python -m cobotplan`` subprocess to prove, through ``main()``, that the exit
codes are right and no traceback reaches stderr.

Exit codes: 0 success, 1 findings, 2 invalid input or usage, 3 internal error.

The bad programs are made from ``tests/data/bad/base_valid.yaml`` (:data:`BASE`,
UR10, two waypoints, a 2 s line sampled every 0.02 s) and :data:`FULL` (the
same with every optional key of the first format version), which both plan with
exit 0.
"""

from __future__ import annotations

import errno
import json
import math
import os
import re
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from typer.testing import CliRunner

import cobotplan.outputs.files as export_mod
from cobotplan.cli import app
from cobotplan.errors import InputError
from cobotplan.program import load_program
from cobotplan.program import source as prog
from cobotplan.robot import check_against_robot, robot_for, se3_to_pose
from cobotplan.robot.dh import DH_MODELS as E_SERIES_MODELS
from cobotplan.robot.model import _erd_urdf

DATA = Path(__file__).resolve().parent / "data" / "bad"
BASE_PATH = DATA / "base_valid.yaml"
BASE = BASE_PATH.read_text(encoding="utf-8")
FULL = """\
version: 1
name: small
robot:
  model: ur10
  flange: tool0
  mount:
    xyz: [0.0, 0.0, 0.0]
    rpy: [0.0, 0.0, 0.0]
cart:
  limits: [0.0, 1.0]
  max_velocity: 0.5
  max_acceleration: 1.0
singularity:
  radius: 0.2
  margin: 0.0
planner:
  method: corridor
  step: 0.02
  alpha: 0.01
waypoints:
  - name: P1
    joints: [0.5, -1.235, -1.7272, 0.7, -1.0, 1.5951, -0.0311]
  - name: P2
    joints: [0.52, -1.10, -1.7272, 0.7, -1.0, 1.5951, -0.0311]
    move: line
    duration: 2
    timing: linear
"""
P1 = [0.5, -1.235, -1.7272, 0.7, -1.0, 1.5951, -0.0311]
P2 = [0.52, -1.10, -1.7272, 0.7, -1.0, 1.5951, -0.0311]
ROOT = Path(__file__).resolve().parent.parent

#: Generous sanity bound for one bad input through one command (the requirement says 2 s).
SECONDS = 5.0
COMMANDS = ("plan", "check")
CHANNELS = ("load_program", "plan", "check")

# The help texts of the fields, in SI, as the format page states them.
JOINTS = "give 7 numbers: q0 in m then 6 arm joints in rad"
JOINTS_XY = "give 8 numbers: cart x and y in m, then 6 arm joints in rad"
RADIUS = "the cylinder radius r_C in m, > 0"
DURATION = "the segment's duration in s, > 0"
STEP = "the sample period in s, > 0"
LIMITS = "give [lower, upper] in m with lower < upper"
LIMITS_XY = "give one [lower, upper] in m per axis, in the order of cart.axes"
SPEED = "a speed in m/s, > 0; leave it out for no limit"
SPEED_XY = "a speed in m/s, > 0, for every axis or one per axis; leave it out for no limit"
ACCELERATION = "an acceleration in m/s^2, > 0; leave it out for no limit"
POSE = "give 6 numbers: x, y, z in m then phi, theta, psi in rad, R = Rz(phi) Ry(theta) Rx(psi)"
WRIST = "the wrist band in rad, |sin q5| >= sin(wrist): at least 0, below 1.5708 rad, default 0"
ELBOW = "the elbow band in rad, |sin q3| >= sin(elbow): at least 0, below 1.5708 rad, default 0"
AXES = "[x] for a rail, or [x, y] for a planar cart or a gantry; default [x]"
TOP_KEYS = "version, name, units, robot, cart, singularity, planner, waypoints"
ROBOT_KEYS = "model, urdf, flange, mount, tcp"
WAYPOINT_KEYS = "name, joints, pose, move, via, duration, timing"
SINGULARITY_KEYS = "radius, margin, wrist, elbow"
MM = "lengths are read in m: if this program's lengths are in mm, add 'units: {length: mm}'"
DEG = "angles are read in rad: if this program's angles are in degrees, add 'units: {angle: deg}'"
ANCHORS = "write the value out in full; anchors and aliases are not supported"
NO_TAG = "remove the tag; plain numbers, text, lists and mappings are enough"
RANGE = "is out of the supported range [-1e+06, 1e+06]"
TAB = "YAML syntax error: a tab character at {}; YAML indents with spaces (replace the tab with spaces)"

runner = CliRunner()


# -- helpers -------------------------------------------------------------------------------


def edit(old: str, new: str, text: str = BASE) -> str:
    """``text`` with the single occurrence of ``old`` replaced by ``new``."""
    assert text.count(old) == 1, f"{old!r} must occur exactly once"
    return text.replace(old, new)


def edits(text: str, *pairs: tuple[str, str]) -> str:
    for old, new in pairs:
        text = edit(old, new, text)
    return text


def at(text: str | bytes, needle: str) -> str:
    """``LINE:COL`` (1-based) of ``needle`` in ``text``; ``'a|b'`` is the position of ``b`` in ``ab``."""
    if isinstance(text, bytes):
        text = text.decode("utf-8", errors="replace")
    before, bar, after = needle.partition("|")
    offset = text.index(before + after) + (len(before) if bar else 0)
    line = text.count("\n", 0, offset) + 1
    return f"{line}:{offset - (text.rfind(chr(10), 0, offset) + 1) + 1}"


def write(tmp_path: Path, content: str | bytes, name: str = "prog.yaml") -> Path:
    path = tmp_path / name
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        path.write_text(content, encoding="utf-8")
    return path


def invoke(args: list[str]):
    """Run the CLI in-process; no exception other than the exit may escape."""
    started = time.perf_counter()
    result = runner.invoke(app, args)
    elapsed = time.perf_counter() - started
    assert result.exception is None or isinstance(result.exception, SystemExit), (
        f"uncaught {type(result.exception).__name__}: {result.exception}\n{result.output}")
    assert "Traceback" not in result.output
    assert elapsed < SECONDS, f"{args} took {elapsed:.2f} s"
    return result


def run(command: str, program: Path, tmp_path: Path, *extra: str):
    """``plan PROGRAM -o OUT`` or ``check PROGRAM``; returns (result, OUT)."""
    out = tmp_path / "out.csv"
    if command == "plan":
        return invoke(["plan", str(program), "-o", str(out), *extra]), out
    return invoke(["check", str(program), *extra]), out


def error_lines(result) -> list[str]:
    return [line for line in result.output.splitlines() if line.startswith("error: ")]


def read(path: Path):
    """What plan and check do before planning: read the program, load its robot, check it."""
    program = load_program(path)
    check_against_robot(program, robot_for(program))
    return program


def refused(channel: str, path: Path, tmp_path: Path, expected: list[str]) -> None:
    """``path`` is refused through ``channel`` with exactly the ``expected`` problems.

    Through the reader: an InputError whose problems read ``expected``. Through
    ``plan``/``check``: exit 2, exactly ``error: `` + each expected line, and for plan
    nothing written.
    """
    if channel == "load_program":
        with pytest.raises(InputError) as info:
            read(path)
        assert [str(p) for p in info.value.problems] == expected
        return
    result, out = run(channel, path, tmp_path)
    assert result.exit_code == 2, result.output
    assert error_lines(result) == [f"error: {line}" for line in expected], result.output
    assert not out.exists()
    assert list(tmp_path.glob(".out.csv.*")) == [] and list(tmp_path.glob("*.tmp")) == []


@dataclass(frozen=True)
class Case:
    """A bad program and its expected problems ``(where, text)``.

    ``where`` is a needle for :func:`at`, a literal ``'LINE:COL'``, or None for a problem
    about the whole file; ``text`` may name the program's folder as ``{dir}``.
    """

    id: str
    content: str | bytes
    problems: tuple[tuple[str | None, str], ...]

    def expected(self, path: Path) -> list[str]:
        out = []
        for where, text in self.problems:
            text = text.replace("{dir}", str(path.parent))
            if where is None:
                out.append(f"{path}: {text}")
            else:
                pos = where if re.fullmatch(r"\d+:\d+", where) else at(self.content, where)
                out.append(f"{path}:{pos}: {text}")
        return out


def case_in(base: str, id: str, old: str, new: str, *problems: tuple[str | None, str]) -> Case:
    """The ``base`` program with ``old`` replaced by ``new``, and its expected problems."""
    return Case(id, edit(old, new, base), problems)


def case(id: str, old: str, new: str, *problems: tuple[str | None, str]) -> Case:
    return case_in(BASE, id, old, new, *problems)


def whole(id: str, content: str | bytes, *problems: tuple[str | None, str]) -> Case:
    return Case(id, content, problems)


def _known_models() -> str:
    from example_robot_data.robots_loader import ROBOTS

    return ", ".join(sorted({*E_SERIES_MODELS, *(k for k, v in ROBOTS.items() if getattr(v, "urdf_filename", ""))}))


def _ur10_frames() -> str:
    model = pin.buildModelFromUrdf(str(_erd_urdf("ur10")))
    return ", ".join(f.name for f in model.frames)


MM_PROGRAM = edit("version: 1\n", "version: 1\nunits: {length: mm}\n")
DEG_PROGRAM = edit("version: 1\n", "version: 1\nunits: {angle: deg}\n")
MM_DEG_PROGRAM = edit("version: 1\n", "version: 1\nunits: {length: mm, angle: deg}\n")
XY_PROGRAM = edits(BASE, ("limits: [0.0, 1.0]", "axes: [x, y]\n  limits: [[0.0, 1.0], [-0.4, 0.4]]"),
                   ("[0.5, -1.235", "[0.5, 0.1, -1.235"), ("[0.52, -1.10", "[0.52, 0.2, -1.10"))

CASES = [
    # -- keys ------------------------------------------------------------------------------
    case("unknown-key", "  step: 0.02", "  step: 0.02\n  stepp: 1",
         ("stepp", "planner.stepp: unknown key 'stepp'; did you mean 'step'? (allowed keys: method, step, alpha)")),
    case_in(FULL, "unknown-key-robot", "  flange: tool0", "  flang: tool0",
        ("flang", f"robot.flang: unknown key 'flang'; did you mean 'flange'? (allowed keys: {ROBOT_KEYS})")),
    case("unknown-waypoint-key", "    timing: linear", "    speed: 3",
         ("speed", f"waypoints[1].speed: waypoint 'P2': unknown key 'speed' (allowed keys: {WAYPOINT_KEYS})")),
    whole("unknown-top-key", BASE + "comment: hello\n",
          ("19:1", f"comment: unknown key 'comment' (allowed keys: {TOP_KEYS})")),
    case("misspelt-section", "singularity:", "singularty:",
         ("1:1", f"singularity: missing required key 'singularity' (keys {SINGULARITY_KEYS})"),
         ("singularty", f"singularty: unknown key 'singularty'; did you mean 'singularity'? "
                        f"(allowed keys: {TOP_KEYS})")),
    case("key-in-capitals", "  radius: 0.2", "  Radius: 0.2",
         ("singularity", f"singularity.radius: missing required key 'radius' ({RADIUS})"),
         ("Radius", f"singularity.Radius: unknown key 'Radius'; did you mean 'radius'? "
                    f"(allowed keys: {SINGULARITY_KEYS})")),
    case("missing-key", "    duration: 2\n", "",
         ("name: P2", "waypoints[1].duration: waypoint 'P2': missing 'duration' of the segment that ends here "
                      "(add 'duration: SECONDS', > 0)")),
    case_in(FULL, "missing-step", "  step: 0.02\n", "",
        ("planner", f"planner.step: missing required key 'step' ({STEP})")),
    case("missing-section", "singularity:\n  radius: 0.2\n", "",
         ("1:1", f"singularity: missing required key 'singularity' (keys {SINGULARITY_KEYS})")),
    case("missing-version", "version: 1\n", "",
         ("1:1", "version: missing required key 'version' (write 'version: 1')")),
    *[case(f"version-{v}", "version: 1", f"version: {v}",
           ("1:10", f"version: unsupported version {shown} (this cobotplan reads 'version: 1', a whole number)"))
      for v, shown in (("2", "2"), ("true", "true"), ("1.0", "1.0"), ('"1"', "'1'"))],
    # -- counts ----------------------------------------------------------------------------
    case("six-joints", "[0.52, -1.10, -1.7272, 0.7, -1.0, 1.5951, -0.0311]",
         "[0.52, -1.10, -1.7272, 0.7, -1.0, 1.5951]",
         ("[0.52", f"waypoints[1].joints: waypoint 'P2': has 6 values, too few ({JOINTS})")),
    case("eight-joints", "[0.52, -1.10, -1.7272, 0.7, -1.0, 1.5951, -0.0311]",
         "[0.52, -1.10, -1.7272, 0.7, -1.0, 1.5951, -0.0311, 0.0]",
         ("[0.52", f"waypoints[1].joints: waypoint 'P2': has 8 values, too many ({JOINTS})")),
    case_in(FULL, "two-xyz", "xyz: [0.0, 0.0, 0.0]", "xyz: [0.0, 0.0]",
        ("[0.0, 0.0]", "robot.mount.xyz: has 2 values, too few (give 3 numbers x, y, z in m)")),
    case("three-pose", "    move: line", "    pose: [1, 2, 3]\n    move: line",
         ("[1, 2", f"waypoints[1].pose: waypoint 'P2': has 3 values, too few ({POSE})")),
    case("one-waypoint", BASE[BASE.index("  - name: P2"):], "",
         ("- name: P1", "waypoints: has 1 waypoint, at least 2 are needed (a list of at least 2 waypoints)")),
    # -- types -----------------------------------------------------------------------------
    case("off-for-number", "radius: 0.2", "radius: off",
         ("off", f"singularity.radius: expected a number, got 'off' ({RADIUS})")),
    case_in(FULL, "boolean-for-number", "max_velocity: 0.5", "max_velocity: TRUE",
        ("TRUE", f"cart.max_velocity: expected a number, got true ({SPEED})")),
    case("quoted-step", "step: 0.02", 'step: "0.02"',
         ('"0.02"', f"planner.step: expected a number, got '0.02' ({STEP})")),
    case("quoted-radius", "radius: 0.2", 'radius: "0.2"',
         ('"0.2"', f"singularity.radius: expected a number, got '0.2' ({RADIUS})")),
    case("list-for-number", "duration: 2", "duration: [2]",
         ("[2]", f"waypoints[1].duration: waypoint 'P2': expected a number, got a list of 1 ({DURATION})")),
    case("text-joint", "[0.5, -1.235, -1.7272", "[0.5, -1.235, abc",
         ("abc", f"waypoints[0].joints[2]: waypoint 'P1': expected a number, got 'abc' ({JOINTS})")),
    case("number-for-name", "name: P2", "name: 2",
         ("2\n    joints: [0.52", "waypoints[1].name: expected text, got 2 "
                                 "(a unique text label, e.g. P1; put it in quotes if it looks like a number "
                                 "or true/false)")),
    case("empty-name", "name: P2", 'name: ""',
         ('""', "waypoints[1].name: must not be empty (a unique text label, e.g. P1)")),
    case("text-for-mapping", "robot:\n  model: ur10\n", "robot: ur10\n",
         ("ur10", f"robot: expected a mapping, got 'ur10' (allowed keys: {ROBOT_KEYS})")),
    case("number-for-mapping", "robot:\n  model: ur10\n", "robot: 10\n",
         ("10\n", f"robot: expected a mapping, got 10 (allowed keys: {ROBOT_KEYS})")),
    whole("waypoints-not-a-list", BASE[:BASE.index("waypoints:")] + "waypoints: P1\n",
          ("P1", "waypoints: expected a list, got 'P1' (a list of at least 2 waypoints)")),
    whole("waypoint-not-a-mapping", BASE + "  - P3\n",
          ("19:5", f"waypoints[2]: expected a mapping, got 'P3' (allowed keys: {WAYPOINT_KEYS})")),
    *[case(f"yaml11-{v}", "duration: 2", f"duration: {v}",
           (f"duration: |{v}", f"waypoints[1].duration: waypoint 'P2': expected a number, got '{v}' ({DURATION})"))
      for v in ("yes", "on", "off", "y", "0x10", "0o10", "1_000", "1:30", "2024-06-11", "NaN", "inf", "1,5")],
    # -- choices ---------------------------------------------------------------------------
    case("move-circle", "move: line", "move: circle",
         ("circle", "waypoints[1].move: waypoint 'P2': 'circle' is not allowed (line or arc)")),
    case("move-typo", "move: line", "move: lin",
         ("lin\n", "waypoints[1].move: waypoint 'P2': 'lin' is not allowed; did you mean 'line'? (line or arc)")),
    case("timing-cubic", "timing: linear", "timing: cubic",
         ("cubic", "waypoints[1].timing: waypoint 'P2': 'cubic' is not allowed "
                   "(one of linear, quintic, trapezoidal; default quintic)")),
    case_in(FULL, "method-fast", "method: corridor", "method: fast",
        ("fast", "planner.method: 'fast' is not allowed "
                 "(one of linear, variational, corridor, redundant; or leave it out)")),
    case_in(FULL, "method-typo", "method: corridor", "method: coridor",
        ("coridor", "planner.method: 'coridor' is not allowed; did you mean 'corridor'? "
                    "(one of linear, variational, corridor, redundant; or leave it out)")),
    # -- values ----------------------------------------------------------------------------
    case("zero-radius", "radius: 0.2", "radius: 0",
         ("radius: |0", f"singularity.radius: must be > 0, got 0 m ({RADIUS})")),
    case("negative-radius", "radius: 0.2", "radius: -1",
         ("-1", f"singularity.radius: must be > 0, got -1 m ({RADIUS})")),
    case_in(FULL, "negative-margin", "margin: 0.0", "margin: -0.1",
        ("-0.1", "singularity.margin: must be >= 0, got -0.1 m (extra clearance in m, >= 0, default 0)")),
    case("negative-step", "step: 0.02", "step: -1", ("-1", f"planner.step: must be > 0, got -1 s ({STEP})")),
    case_in(FULL, "zero-alpha", "alpha: 0.01", "alpha: 0",
        ("alpha: |0", "planner.alpha: must be > 0, got 0 "
                      "(the weight of the variational functional, > 0, default 0.01)")),
    case_in(FULL, "zero-speed", "max_velocity: 0.5", "max_velocity: 0",
        ("max_velocity: |0", f"cart.max_velocity: must be > 0, got 0 m/s ({SPEED})")),
    case_in(FULL, "negative-acceleration", "max_acceleration: 1.0", "max_acceleration: -2",
        ("-2", f"cart.max_acceleration: must be > 0, got -2 m/s^2 ({ACCELERATION})")),
    case("zero-duration", "duration: 2", "duration: 0",
         ("0\n    timing", f"waypoints[1].duration: waypoint 'P2': must be > 0, got 0 s ({DURATION})")),
    case("equal-limits", "limits: [0.0, 1.0]", "limits: [1.0, 1.0]",
         ("[1.0", f"cart.limits: lower limit 1 m is not below upper limit 1 m ({LIMITS})")),
    case("reversed-limits", "limits: [0.0, 1.0]", "limits: [1.0, 0.0]",
         ("[1.0", f"cart.limits: lower limit 1 m is not below upper limit 0 m ({LIMITS})")),
    case("q0-outside-the-rail", "limits: [0.0, 1.0]", "limits: [0.51, 1.0]",
         ("0.5, -1.235", "waypoints[0].joints[0]: waypoint 'P1': q0 = 0.5 m is outside cart.limits [0.51, 1] m "
                         "(teach q0 inside the rail travel, or widen cart.limits)")),
    case("model-and-urdf", "  model: ur10\n", "  model: ur10\n  urdf: arm.urdf\n",
         ("arm.urdf", "robot.urdf: both 'model' and 'urdf' are given (give exactly one of 'model' and 'urdf')")),
    case_in(FULL, "neither-model-nor-urdf", "  model: ur10\n", "",
        ("robot", "robot: neither 'model' nor 'urdf' is given "
                  "(give exactly one, e.g. 'model: ur10' or 'urdf: cells/arm.urdf')")),
    case("duplicate-names", "name: P2", "name: P1",
         ("P1\n    joints: [0.52", "waypoints[1].name: waypoint 'P1': the name 'P1' is already used by waypoints[0] "
                                 "(waypoint names must be unique)")),
    *[case(f"first-waypoint-has-{key}", "  - name: P1\n", f"  - name: P1\n    {key}: {value}\n",
           (f"{key}: |{value}", f"waypoints[0].{key}: waypoint 'P1': the first waypoint is the start and has no "
                                f"'{key}' (remove '{key}' here; later waypoints say how they are reached)"))
      for key, value in (("move", "line"), ("duration", "5"), ("timing", "quintic"), ("via", "[1, 0, 1]"))],
    case("no-move", "    move: line\n", "",
         ("name: P2", "waypoints[1].move: waypoint 'P2': missing 'move' (how this waypoint is reached from the "
                      "previous one) (add 'move: line' or 'move: arc')")),
    case("arc-without-via", "move: line", "move: arc",
         ("name: P2", "waypoints[1].via: waypoint 'P2': an arc needs 'via', a point on the arc "
                      "(add 'via: [x, y, z]' in m, world frame)")),
    case("line-with-via", "    move: line\n", "    move: line\n    via: [1, 0, 1]\n",
         ("[1, 0, 1]", "waypoints[1].via: waypoint 'P2': a line has no 'via' (remove 'via', or use 'move: arc')")),
    Case("every-problem-is-reported",
         edits(FULL, ("radius: 0.2", "radius: -1"), ("step: 0.02", "step: off"), ("  flange: tool0", "  flang: tool0")),
         (("flang", f"robot.flang: unknown key 'flang'; did you mean 'flange'? (allowed keys: {ROBOT_KEYS})"),
          ("-1", f"singularity.radius: must be > 0, got -1 m ({RADIUS})"),
          ("off", f"planner.step: expected a number, got 'off' ({STEP})"))),
    # -- numbers ---------------------------------------------------------------------------
    *[case(f"non-finite-{v}", "[0.5, -1.235,", f"[0.5, {v},",
           (f"[0.5, |{v}", f"waypoints[0].joints[1]: waypoint 'P1': expected a finite number, got {shown} ({JOINTS})"))
      for v, shown in ((".nan", "nan"), (".NaN", "nan"), (".inf", "inf"), ("-.Inf", "-inf"), ("1e999", "inf"),
                       ("9" * 400, "inf"))],
    case("non-finite-duration", "duration: 2", "duration: .inf",
         (".inf", f"waypoints[1].duration: waypoint 'P2': expected a finite number, got inf ({DURATION})")),
    case("huge-radius", "radius: 0.2", "radius: 1e300",
         ("1e300", f"singularity.radius: 1e+300 {RANGE} ({RADIUS}; no cell needs a larger number)")),
    case("huge-duration", "duration: 2", "duration: 1e7",
         ("1e7", f"waypoints[1].duration: waypoint 'P2': 1e+07 {RANGE} ({DURATION}; no cell needs a larger number)")),
    case("huge-limit", "limits: [0.0, 1.0]", "limits: [-1e9, 1.0]",
         ("-1e9", f"cart.limits[0]: -1e+09 {RANGE} ({LIMITS}; no cell needs a larger number)")),
    case("huge-mount", "  model: ur10\n", "  model: ur10\n  mount:\n    xyz: [0, 0, 2e6]\n",
         ("2e6", f"robot.mount.xyz[2]: 2e+06 {RANGE} (give 3 numbers x, y, z in m; no cell needs a larger number)")),
    case("huge-pose", "duration: 2", "duration: 2\n    pose: [0, 0, 0, 0, 0, 1e20]",
         ("1e20", f"waypoints[1].pose[5]: waypoint 'P2': 1e+20 {RANGE} ({POSE}; no cell needs a larger number)")),
    case("huge-integer", "radius: 0.2", "radius: 100000000000000000000000",
         ("1000", f"singularity.radius: 1e+23 {RANGE} ({RADIUS}; no cell needs a larger number)")),
    case("huge-negative", "duration: 2", "duration: -2000000",
         ("-2000000", f"waypoints[1].duration: waypoint 'P2': -2e+06 {RANGE} "
                      f"({DURATION}; no cell needs a larger number)")),
    case("too-many-rows", "step: 0.02", "step: 1e-6",
         ("1e-6", "planner.step: step 1e-06 s needs more than 1000000 trajectory rows (segment to 'P2' alone needs "
                  "more than 1000000) (raise planner.step or shorten the durations: at most 1000000 rows in all, "
                  "a row every step)")),
    case("too-short-duration", "duration: 2", "duration: 1e-300",
         ("1e-300", f"waypoints[1].duration: waypoint 'P2': must be at least 1e-06 s, got 1e-300 s ({DURATION})")),
    case("too-short-step", "step: 0.02", "step: 5e-324",
         ("5e-324", f"planner.step: must be at least 1e-06 s, got 4.94066e-324 s ({STEP})")),
    # -- units -----------------------------------------------------------------------------
    case("unknown-length-unit", "version: 1\n", "version: 1\nunits: {length: cm}\n",
         ("cm", "units.length: 'cm' is not allowed (m or mm; default m)")),
    case("angle-unit-typo", "version: 1\n", "version: 1\nunits: {angle: degrees}\n",
         ("degrees", "units.angle: 'degrees' is not allowed; did you mean 'deg'? (rad or deg; default rad)")),
    case("units-key-typo", "version: 1\n", "version: 1\nunits: {lenght: mm}\n",
         ("lenght", "units.lenght: unknown key 'lenght'; did you mean 'length'? (allowed keys: length, angle)")),
    case("units-not-a-mapping", "version: 1\n", "version: 1\nunits: mm\n",
         ("mm", "units: expected a mapping, got 'mm' (allowed keys: length, angle)")),
    case_in(MM_PROGRAM, "mm-negative-radius", "radius: 0.2", "radius: -2",
        ("-2", "singularity.radius: must be > 0, got -2 mm (the cylinder radius r_C in mm, > 0)")),
    case_in(MM_PROGRAM, "mm-reversed-limits", "limits: [0.0, 1.0]", "limits: [1000, 0]",
        ("[1000", "cart.limits: lower limit 1000 mm is not below upper limit 0 mm "
                  "(give [lower, upper] in mm with lower < upper)")),
    case_in(MM_PROGRAM, "mm-q0-outside-the-rail", "limits: [0.0, 1.0]", "limits: [600, 1000]",
        ("0.5, -1.235", "waypoints[0].joints[0]: waypoint 'P1': q0 = 0.5 mm is outside cart.limits [600, 1000] mm "
                        "(teach q0 inside the rail travel, or widen cart.limits)"),
        ("0.52, -1.10", "waypoints[1].joints[0]: waypoint 'P2': q0 = 0.52 mm is outside cart.limits [600, 1000] mm "
                        "(teach q0 inside the rail travel, or widen cart.limits)")),
    case_in(MM_DEG_PROGRAM, "mm-deg-six-joints", ", 1.5951, -0.0311]\n    move", ", 1.5951]\n    move",
        ("[0.52", "waypoints[1].joints: waypoint 'P2': has 6 values, too few "
                  "(give 7 numbers: q0 in mm then 6 arm joints in deg)")),
    case_in(MM_PROGRAM, "mm-arc-without-via", "move: line", "move: arc",
        ("name: P2", "waypoints[1].via: waypoint 'P2': an arc needs 'via', a point on the arc "
                     "(add 'via: [x, y, z]' in mm, world frame)")),
    case_in(MM_PROGRAM, "mm-speed", "limits: [0.0, 1.0]", "limits: [0.0, 1000]\n  max_velocity: -250",
        ("-250", "cart.max_velocity: must be > 0, got -250 mm/s (a speed in mm/s, > 0; leave it out for no limit)")),
    case_in(DEG_PROGRAM, "deg-wrist-over-90", "radius: 0.2", "radius: 0.2\n  wrist: 100",
        ("100", "singularity.wrist: must be < 90 deg, got 100 deg "
                "(the wrist band in deg, |sin q5| >= sin(wrist): at least 0, below 90 deg, default 0)")),
    case_in(DEG_PROGRAM, "deg-joint-outside-its-limits", "-1.7272, 0.7, -1.0, 1.5951, -0.0311]\n  - name: P2",
            "-1.7272, 200, -1.0, 1.5951, -0.0311]\n  - name: P2",
            ("200", "waypoints[0].joints[3]: waypoint 'P1': elbow_joint = 200 deg is outside the model's limits "
                     "[-180, 180] deg (teach a value inside the joint limits)")),
    # -- units hints: values read in m or rad that cannot be meant ------------------------
    case("radius-in-mm", "radius: 0.2", "radius: 200",
         ("200", f"singularity.radius: 200 m is beyond the reach of any arm (more than 10 m) ({MM})")),
    case_in(FULL, "margin-in-mm", "margin: 0.0", "margin: 50",
        ("50", f"singularity.margin: 50 m is beyond the reach of any arm (more than 10 m) ({MM})")),
    case("rail-in-mm", "limits: [0.0, 1.0]", "limits: [0, 1500]",
         ("1500", f"cart.limits[1]: 1500 m is more than 1000 m from the world origin: no cell is that large ({MM})")),
    case("tcp-in-mm", "  model: ur10\n", "  model: ur10\n  tcp: {xyz: [0, 0, 150]}\n",
         ("150", f"robot.tcp.xyz[2]: 150 m is beyond the reach of any arm (more than 10 m) ({MM})")),
    case("mount-in-mm", "  model: ur10\n", "  model: ur10\n  mount: {xyz: [0, 0, 500]}\n",
         ("500", f"robot.mount.xyz[2]: 500 m puts the arm base more than 100 m from its carriage: "
                 f"no cell is that large ({MM})")),
    case_in(FULL, "speed-in-mm", "max_velocity: 0.5", "max_velocity: 250",
        ("250", f"cart.max_velocity: 250 m/s is faster than any cart (more than 100 m/s) ({MM})")),
    case_in(FULL, "acceleration-in-mm", "max_acceleration: 1.0", "max_acceleration: 2000",
        ("2000", f"cart.max_acceleration: 2000 m/s^2 is more than any cart accelerates (more than 1000 m/s^2) ({MM})")),
    case("via-in-mm", "    move: line\n", "    move: arc\n    via: [950, -100, 1355]\n",
         ("1355", f"waypoints[1].via[2]: waypoint 'P2': 1355 m is more than 1000 m from the world origin: "
                  f"no cell is that large ({MM})")),
    case("pose-in-mm", "    move: line", "    pose: [1200, 0, 900, 0, 0, 0]\n    move: line",
         ("1200", f"waypoints[1].pose[0]: waypoint 'P2': 1200 m is more than 1000 m from the world origin: "
                  f"no cell is that large ({MM})")),
    case("wrist-at-a-rounded-right-angle", "radius: 0.2", "radius: 0.2\n  wrist: 1.5708",
         ("wrist: |1.5708", f"singularity.wrist: must be < {math.pi / 2!r} rad, got 1.5708 rad ({WRIST}; {DEG})")),
    case("wrist-in-deg", "radius: 0.2", "radius: 0.2\n  wrist: 10",
         ("wrist: |10", f"singularity.wrist: must be < 1.5708 rad, got 10 rad ({WRIST}; {DEG})")),
    case("joint-in-deg", "[0.5, -1.235,", "[0.5, -70.8,",
         ("-70.8", "waypoints[0].joints[1]: waypoint 'P1': shoulder_pan_joint = -70.8 rad is outside the model's "
                   f"limits [-6.28319, 6.28319] rad (teach a value inside the joint limits; {DEG})")),
    # -- tcp, wrist, elbow -----------------------------------------------------------------
    case("tcp-two-numbers", "  model: ur10\n", "  model: ur10\n  tcp: {xyz: [0, 0]}\n",
         ("[0, 0]", "robot.tcp.xyz: has 2 values, too few (give 3 numbers x, y, z in m)")),
    case("tcp-not-a-mapping", "  model: ur10\n", "  model: ur10\n  tcp: 0.15\n",
         ("0.15", "robot.tcp: expected a mapping, got 0.15 (allowed keys: xyz, rpy)")),
    case("tcp-key-typo", "  model: ur10\n", "  model: ur10\n  tcp: {xyz: [0, 0, 0.1], rpx: [0, 0, 0]}\n",
         ("rpx", "robot.tcp.rpx: unknown key 'rpx'; did you mean 'rpy'? (allowed keys: xyz, rpy)")),
    case("negative-wrist", "radius: 0.2", "radius: 0.2\n  wrist: -0.1",
         ("-0.1", f"singularity.wrist: must be >= 0, got -0.1 rad ({WRIST})")),
    case("elbow-at-a-right-angle", "radius: 0.2", "radius: 0.2\n  elbow: 1.5707963267948966",
         ("1.57", f"singularity.elbow: must be < 1.5708 rad, got 1.5708 rad ({ELBOW}; {DEG})")),
    case("elbow-text", "radius: 0.2", "radius: 0.2\n  elbow: wide",
         ("wide", f"singularity.elbow: expected a number, got 'wide' ({ELBOW})")),
    # -- cart axes -------------------------------------------------------------------------
    case("axes-y-alone", "limits: [0.0, 1.0]", "axes: [y]\n  limits: [0.0, 1.0]",
         ("[y]", "cart.axes: [y] is not allowed (give [x] for a rail, or [x, y] for a planar cart or a gantry)")),
    case("axes-z", "limits: [0.0, 1.0]", "axes: [x, z]\n  limits: [0.0, 1.0]",
         ("z]", f"cart.axes[1]: 'z' is not allowed ({AXES})")),
    case("axes-text", "limits: [0.0, 1.0]", "axes: xy\n  limits: [0.0, 1.0]",
         ("xy", f"cart.axes: expected a list, got 'xy' ({AXES})")),
    case("axes-three", "limits: [0.0, 1.0]", "axes: [x, y, x]\n  limits: [0.0, 1.0]",
         ("[x, y, x]", "cart.axes: [x, y, x] is not allowed "
                       "(give [x] for a rail, or [x, y] for a planar cart or a gantry)")),
    case_in(XY_PROGRAM, "xy-with-one-interval", "limits: [[0.0, 1.0], [-0.4, 0.4]]", "limits: [0.0, 1.0]",
        ("[0.0", "cart.limits: with axes [x, y] give one [lower, upper] per axis "
                 "(e.g. [[lower, upper], [lower, upper]] in m, in the order of cart.axes)")),
    case("x-with-intervals", "limits: [0.0, 1.0]", "limits: [[0.0, 1.0], [-0.4, 0.4]]",
         ("[[", "cart.limits: one [lower, upper] per axis needs 'axes: [x, y]' "
                "(with one axis give [lower, upper] in m)")),
    case_in(XY_PROGRAM, "xy-three-intervals", "[-0.4, 0.4]]", "[-0.4, 0.4], [0, 1]]",
        ("[[", "cart.limits: has 3 values, too many (give one [lower, upper] in m per axis of cart.axes)")),
    case_in(XY_PROGRAM, "xy-reversed-y", "[-0.4, 0.4]]", "[0.4, -0.4]]",
        ("[0.4", f"cart.limits[1]: lower limit 0.4 m is not below upper limit -0.4 m ({LIMITS})")),
    case_in(XY_PROGRAM, "xy-text-limit", "[-0.4, 0.4]]", "[-0.4, a]]",
        ("a]]", f"cart.limits[1][1]: expected a number, got 'a' ({LIMITS_XY})")),
    case_in(XY_PROGRAM, "xy-one-speed-of-two", "[-0.4, 0.4]]", "[-0.4, 0.4]]\n  max_velocity: [0.3]",
        ("[0.3]", "cart.max_velocity: has 1 value, too few "
                  "(give one number for every axis, or one per axis of cart.axes)")),
    case_in(XY_PROGRAM, "xy-negative-speed", "[-0.4, 0.4]]", "[-0.4, 0.4]]\n  max_velocity: [0.3, -1]",
        ("-1]", f"cart.max_velocity[1]: must be > 0, got -1 m/s ({SPEED_XY})")),
    case("x-with-two-speeds", "limits: [0.0, 1.0]", "limits: [0.0, 1.0]\n  max_velocity: [0.3, 0.2]",
         ("[0.3", "cart.max_velocity: one number per axis needs 'axes: [x, y]' (with one axis give one number)")),
    case_in(XY_PROGRAM, "xy-seven-joints", "[0.5, 0.1, -1.235", "[0.5, -1.235",
        ("[0.5, -1.235", f"waypoints[0].joints: waypoint 'P1': has 7 values, too few ({JOINTS_XY})")),
    case_in(XY_PROGRAM, "xy-nine-joints", "[0.5, 0.1, -1.235", "[0.5, 0.1, 0.0, -1.235",
        ("[0.5, 0.1, 0.0", f"waypoints[0].joints: waypoint 'P1': has 9 values, too many ({JOINTS_XY})")),
    case_in(XY_PROGRAM, "xy-y-outside-its-travel", "[0.52, 0.2, -1.10", "[0.52, 0.5, -1.10",
        ("0.5, -1.10", "waypoints[1].joints[1]: waypoint 'P2': cart y = 0.5 m is outside cart.limits[1] "
                       "[-0.4, 0.4] m (teach cart y inside the travel of that axis, or widen cart.limits[1])")),
    case_in(XY_PROGRAM, "xy-x-outside-its-travel", "[0.5, 0.1, -1.235", "[1.5, 0.1, -1.235",
        ("1.5, 0.1", "waypoints[0].joints[0]: waypoint 'P1': cart x = 1.5 m is outside cart.limits[0] "
                     "[0, 1] m (teach cart x inside the travel of that axis, or widen cart.limits[0])")),
    # -- the robot -------------------------------------------------------------------------
    case("joint-outside-its-limits", "-1.7272, 0.7, -1.0, 1.5951, -0.0311]\n  - name: P2",
         "-1.7272, 3.5, -1.0, 1.5951, -0.0311]\n  - name: P2",
         ("3.5", "waypoints[0].joints[3]: waypoint 'P1': elbow_joint = 3.5 rad is outside the model's limits "
                 "[-3.14159, 3.14159] rad (teach a value inside the joint limits)")),
    case("unknown-model", "model: ur10", "model: ur99",
         ("ur99", f"robot.model: unknown model 'ur99' (known: {_known_models()})")),
    case("model-typo", "model: ur10", "model: ur1O",
         ("ur1O", f"robot.model: unknown model 'ur1O'; did you mean 'ur10'? (known: {_known_models()})")),
    case("unknown-frame", "  model: ur10\n", "  model: ur10\n  flange: nozzle\n",
         ("nozzle", f"robot.flange: no frame 'nozzle' in the model (frames: {_ur10_frames()})")),
    case("missing-urdf", "model: ur10", "urdf: cells/arm.urdf",
         ("cells/", "robot.urdf: no URDF file at '{dir}/cells/arm.urdf'")),
    case("tilted-mount", "  model: ur10\n", "  model: ur10\n  mount:\n    rpy: [0.5, 0.0, 0.0]\n",
         ("rpy", "robot.mount: joint 1's axis is tilted 28.6 deg from world z; only upright (rpy [0, 0, yaw]) or "
                 "inverted (rpy [pi, 0, yaw]) mounts are supported")),
    case("inverted-mount-written-short", "  model: ur10\n", "  model: ur10\n  mount:\n    rpy: [3.14159, 0.0, 0.0]\n",
         ("rpy", "robot.mount: joint 1's axis is tilted 0.000152 deg from world z; only upright (rpy [0, 0, yaw]) "
                 "or inverted (rpy [pi, 0, yaw]) mounts are supported (write the roll as pi to full precision "
                 "(3.141592653589793))")),
    case("upright-mount-nearly", "  model: ur10\n", "  model: ur10\n  mount:\n    rpy: [0.0, 0.0005, 0.0]\n",
         ("rpy", "robot.mount: joint 1's axis is tilted 0.0286 deg from world z; only upright (rpy [0, 0, yaw]) "
                 "or inverted (rpy [pi, 0, yaw]) mounts are supported (write the pitch as 0)")),
    case_in(DEG_PROGRAM, "inverted-mount-nearly-in-degrees", "  model: ur10\n",
            "  model: ur10\n  mount:\n    rpy: [180.001, 0.0, 0.0]\n",
            ("rpy", "robot.mount: joint 1's axis is tilted 0.001 deg from world z; only upright (rpy [0, 0, yaw]) "
                    "or inverted (rpy [pi, 0, yaw]) mounts are supported (write the roll as 180)")),
    # -- YAML ------------------------------------------------------------------------------
    case_in(edit("joints: [0.5, -1.235", "joints: &q [0.5, -1.235"), "anchor-and-alias",
            "joints: [0.52, -1.10, -1.7272, 0.7, -1.0, 1.5951, -0.0311]", "joints: *q",
            ("&q", f"waypoints[0].joints: anchor '&q' is not allowed ({ANCHORS})"),
            ("*q", f"waypoints[1].joints: alias '*q' is not allowed ({ANCHORS})")),
    case("merge-key", "robot:\n  model: ur10\n", "base: &b {model: ur10}\nrobot:\n  <<: *b\n",
         ("&b", f"base: anchor '&b' is not allowed ({ANCHORS})"),
         ("*b", f"robot.<<: alias '*b' is not allowed ({ANCHORS})")),
    case("duplicate-key", "    duration: 2\n", "    duration: 2\n    duration: 3\n",
         ("duration: 3", "waypoints[1].duration: duplicate key 'duration' (first given on line 17) "
                         "(give each key once)")),
    case("duplicate-key-in-flow", "robot:\n  model: ur10\n", "robot: {model: ur10, model: ur5}\n",
         ("model: ur5", "robot.model: duplicate key 'model' (first given on line 3) (give each key once)")),
    whole("duplicate-top-level-key", BASE + "version: 1\n",
          ("19:1", "version: duplicate key 'version' (first given on line 1) (give each key once)")),
    *[case(f"tag-{i}", "name: P1", f"name: {tag} ['touch pwned']",
           (tag, f"waypoints[0].name: the YAML tag '{shown}' is not allowed ({NO_TAG})"))
      for i, (tag, shown) in enumerate((
          ("!!python/name:os.system", "tag:yaml.org,2002:python/name:os.system"),
          ("!!python/object/new:os.system", "tag:yaml.org,2002:python/object/new:os.system"),
          ("!<tag:yaml.org,2002:python/object/apply:os.system>", "tag:yaml.org,2002:python/object/apply:os.system"),
          ("!!binary", "tag:yaml.org,2002:binary"), ("!custom", "!custom")))],
    whole("tag-directive", "%TAG !p! tag:yaml.org,2002:python/\n---\n"
          + edit("name: small", "name: !p!object/apply:os.system ['true']"),
          ("!p!object", "name: the YAML tag 'tag:yaml.org,2002:python/object/apply:os.system' is not allowed "
                        f"({NO_TAG})")),
    case("bad-int", "duration: 2", "duration: !!int 0x10",
         ("!!int", "waypoints[1].duration: '0x10' is not a valid int (remove the tag or fix the value)")),
    *[case(f"tab-{name}", old, new, (where, TAB.format(at(edit(old, new), where))))
      for name, old, new, where in (
          ("indent", "robot:\n  model: ur10", "robot:\n\tmodel: ur10", "\tmodel"),
          ("after-spaces", "robot:\n  model: ur10", "robot:\n  \tmodel: ur10", "\tmodel"),
          ("list-item", "  - name: P2", "  -\tname: P2", "\tname: P2"),
          ("deeper-line", "  radius: 0.2\n", "  radius: 0.2\n\tmargin: 0.1\n", "\tmargin"),
          ("comment", "robot:\n", "robot:\n\t# the arm\n", "\t# the"))],
    Case("second-document", (DATA / "second_document.yaml").read_text(), (
        ("19:1", "YAML syntax error: expected a single document in the stream, but found another document (a program "
                 "is a single YAML document; remove the '---' line that starts another one and what follows it)"),)),
    *[whole(f"deep-nesting-{depth}", "version: " + "[" * depth + "]" * depth + "\n",
            # the root mapping is level 1; 200000 passes libyaml's own nesting limit (PyYAML >= 6.0.3)
            (f"1:{len('version: ') + prog.MAX_DEPTH}", "the YAML is nested too deeply (a program needs only a few "
                                                       f"levels of nesting; at most {prog.MAX_DEPTH} are read)"))
      for depth in (100, 200000)],
    # -- the file --------------------------------------------------------------------------
    *[whole(f"empty-{name}", content, (None, "the file is empty (a program starts with 'version: 1')"))
      for name, content in (("nothing", ""), ("blank", "\n\n  \n"), ("comment", "# just a comment\n"),
                            ("doc-start", "---\n"), ("doc-start-end", "--- \n...\n"))],
    *[whole(f"not-a-mapping-{name}", content, ("1:1", f"the program must be a mapping of keys, got {got} "
                                                      f"(top-level keys: {TOP_KEYS})"))
      for name, content, got in (("list", (DATA / "not_a_mapping.yaml").read_text(), "a list of 2"),
                                 ("text", "just words\n", "'just words'"), ("null", "~\n", "nothing (null)"),
                                 ("number", "42\n", "42"), ("quoted", '"version: 1"\n', "'version: 1'"))],
    whole("nul-byte", b"version: 1\nna\x00me: x\n",
          ("2:3", "the file has binary content (a NUL byte) (a program is a UTF-8 YAML text file)")),
    whole("utf16", (DATA / "utf16.yaml").read_bytes(),
          ("1:1", "the file is UTF-16 text, not UTF-8 (save the program as UTF-8)")),
    whole("latin-1", edit("name: small", "name: caf\xe9").encode("latin-1"),
          ("2:10", "the file is not UTF-8 text (byte 0xe9) (save the program as UTF-8)")),
    case("control-character", "name: small", "name: sm\x1ball",
         ("2:9", "the file has a non-printable character (U+001B) (a program is a plain YAML text file)")),
    case("control-character-after-non-ascii", "name: small", "name: éé\x07",
         ("2:9", "the file has a non-printable character (U+0007) (a program is a plain YAML text file)")),
]


def test_case_ids_are_unique():
    assert len({c.id for c in CASES}) == len(CASES)


@pytest.mark.parametrize("base", [BASE, FULL, XY_PROGRAM, MM_DEG_PROGRAM], ids=["base", "full", "xy", "mm-deg"])
def test_the_bases_load(tmp_path, base):
    """Every case is a small edit of one of these valid programs, which load without a warning."""
    assert read(write(tmp_path, base)).warnings == ()


@pytest.mark.parametrize("base", [BASE, FULL], ids=["base", "full"])
def test_the_bases_plan_and_check(tmp_path, base):
    path = write(tmp_path, base)
    result, out = run("plan", path, tmp_path)
    assert result.exit_code == 0, result.output
    assert out.read_text().startswith("t,cart,shoulder_pan_joint,")
    assert len(out.read_text().splitlines()) == 1 + 101
    result, _ = run("check", path, tmp_path)
    assert result.exit_code == 0, result.output


@pytest.mark.parametrize("channel", CHANNELS)
@pytest.mark.parametrize("bad", CASES, ids=[c.id for c in CASES])
def test_bad_program(tmp_path, channel, bad):
    path = write(tmp_path, bad.content)
    refused(channel, path, tmp_path, bad.expected(path))


# -- claims with a computed input ----------------------------------------------------------


@pytest.fixture(scope="module")
def ur10():
    return robot_for(load_program(BASE_PATH))


def _floats(values) -> str:
    return "[" + ", ".join(repr(float(v)) for v in values) + "]"


def _g(values) -> str:
    return "[" + ", ".join(f"{v:.6g}" for v in values) + "]"


@pytest.mark.parametrize("channel", CHANNELS)
def test_pose_that_disagrees_with_forward_kinematics(tmp_path, channel, ur10):
    good = list(se3_to_pose(ur10.flange_in_world(P2)))
    pose = list(good)
    pose[2] += 5e-3
    text = edit("    move: line", f"    pose: {_floats(pose)}\n    move: line")
    path = write(tmp_path, text)
    refused(channel, path, tmp_path, [
        f"{path}:{at(text, 'pose: |[')}: waypoints[1].pose: waypoint 'P2': the recorded pose {_g(pose)} (m, rad) "
        f"disagrees with the forward kinematics of its joints {_g(good)} (m, rad) by 5.000 mm and 0.000 mrad "
        "(allowed: 1 mm and 1 mrad; re-record the pose, or remove it to use the forward kinematics)"])


@pytest.mark.parametrize("channel", CHANNELS)
def test_pose_mismatch_in_mm_and_deg(tmp_path, channel, ur10):
    """The pose is quoted as written: x, y, z in mm, the angles in degrees; the deviation in mm and mrad."""
    good = list(se3_to_pose(ur10.flange_in_world(P2)))
    written = [v * 1000 for v in good[:3]] + [float(np.degrees(v)) for v in good[3:]]
    written[4] += np.degrees(5e-3)
    joints = [P2[0] * 1000, *np.degrees(P2[1:])]
    start = [P1[0] * 1000, *np.degrees(P1[1:])]
    text = edits(MM_DEG_PROGRAM, ("[0.52, -1.10, -1.7272, 0.7, -1.0, 1.5951, -0.0311]", _floats(joints)),
                 ("[0.5, -1.235, -1.7272, 0.7, -1.0, 1.5951, -0.0311]", _floats(start)),
                 ("limits: [0.0, 1.0]", "limits: [0, 1000]"), ("radius: 0.2", "radius: 200"),
                 ("    move: line", f"    pose: {_floats(written)}\n    move: line"))
    path = write(tmp_path, text)
    fk = [v * 1000 for v in good[:3]] + [float(np.degrees(v)) for v in good[3:]]
    refused(channel, path, tmp_path, [
        f"{path}:{at(text, 'pose: |[')}: waypoints[1].pose: waypoint 'P2': the recorded pose {_g(written)} "
        f"(mm, deg) disagrees with the forward kinematics of its joints {_g(fk)} (mm, deg) by 0.000 mm and "
        "5.000 mrad (allowed: 1 mm and 1 mrad; re-record the pose, or remove it to use the forward kinematics)"])


@pytest.mark.parametrize("channel", CHANNELS)
@pytest.mark.parametrize("t", [0.3, 1.7, -0.4])
def test_collinear_arc_via(tmp_path, channel, ur10, t):
    a = ur10.flange_in_world(P1).translation
    b = ur10.flange_in_world(P2).translation
    via = a + t * (b - a)
    text = edit("    move: line\n", f"    move: arc\n    via: {_floats(via)}\n")
    path = write(tmp_path, text)
    dist = np.linalg.norm(np.cross(via - a, b - a)) / np.linalg.norm(b - a)
    refused(channel, path, tmp_path, [
        f"{path}:{at(text, 'via: |[')}: waypoints[1].via: waypoint 'P2': via {_g(via)} m is collinear with the flange "
        f"positions {_g(a)} m and {_g(b)} m (no unique circle; {dist:g} m from the line) "
        "(give a point on the intended arc, off the straight line between its ends)"])


@pytest.mark.parametrize("channel", CHANNELS)
@pytest.mark.parametrize("end, name", [(0, "P1"), (1, "P2")])
def test_arc_via_on_an_end(tmp_path, channel, ur10, end, name):
    via = ur10.flange_in_world((P1, P2)[end]).translation + np.array([3e-7, 0.0, 0.0])
    text = edit("    move: line\n", f"    move: arc\n    via: {_floats(via)}\n")
    path = write(tmp_path, text)
    refused(channel, path, tmp_path, [
        f"{path}:{at(text, 'via: |[')}: waypoints[1].via: waypoint 'P2': via {_g(via)} m coincides with the flange "
        f"position of waypoint '{name}' (no unique circle) "
        "(give a point on the intended arc, off the straight line between its ends)"])


@pytest.mark.parametrize("channel", CHANNELS)
def test_robot_problems_are_all_reported(tmp_path, channel, ur10):
    q1 = [0.5, -1.235, -1.7272, 3.5, *P1[4:]]
    a = ur10.flange_in_world(q1).translation
    b = ur10.flange_in_world(P2).translation
    text = edits(BASE, ("    move: line\n", f"    move: arc\n    via: {_floats((a + b) / 2)}\n"),
                 ("-1.7272, 0.7, -1.0, 1.5951, -0.0311]\n  - name: P2",
                  "-1.7272, 3.5, -1.0, 1.5951, -0.0311]\n  - name: P2"))
    path = write(tmp_path, text)
    if channel == "load_program":
        with pytest.raises(InputError) as info:
            read(path)
        assert [p.field for p in info.value.problems] == ["waypoints[0].joints[3]", "waypoints[1].via"]
        return
    result, _ = run(channel, path, tmp_path)
    assert result.exit_code == 2
    assert [line.split(": ")[2] for line in error_lines(result)] == ["waypoints[0].joints[3]", "waypoints[1].via"]


def _twisted_ur10(folder: Path) -> Path:
    """A six-joint arm without the UR structure: the UR10 with its forearm twisted about z."""
    text = _erd_urdf("ur10").read_text()
    old = '<origin rpy="0.0 0.0 0.0" xyz="0.0 -0.1719 0.612"/>'
    assert text.count(old) == 1
    (folder / "cells").mkdir(exist_ok=True)
    path = folder / "cells" / "twisted.urdf"
    path.write_text(text.replace(old, '<origin rpy="0.0 0.0 0.3" xyz="0.0 -0.1719 0.612"/>'))
    return path


@pytest.mark.parametrize("channel", CHANNELS)
def test_wrist_and_elbow_bands_need_the_ur_structure(tmp_path, channel):
    _twisted_ur10(tmp_path)
    text = edits(BASE, ("model: ur10", "urdf: cells/twisted.urdf"),
                 ("radius: 0.2", "radius: 0.2\n  wrist: 0.1\n  elbow: 0.2"))
    path = write(tmp_path, text)
    assert robot_for(load_program(path)).analytic is None
    refused(channel, path, tmp_path, [
        f"{path}:{at(text, 'wrist: |0.1')}: singularity.wrist: the wrist band needs an arm with the UR kinematic "
        "structure, and 'cells/twisted.urdf' has not (remove singularity.wrist: only the shoulder's radius applies "
        "to this arm)",
        f"{path}:{at(text, 'elbow: |0.2')}: singularity.elbow: the elbow band needs an arm with the UR kinematic "
        "structure, and 'cells/twisted.urdf' has not (remove singularity.elbow: only the shoulder's radius applies "
        "to this arm)"])


def test_bands_are_accepted_on_ur_arms_and_refused_on_others_even_at_zero(tmp_path):
    """The contract: the bands apply to arms with the UR structure, and set on another arm they are an
    input error; a band left out is 0 (not constrained) on any arm."""
    _twisted_ur10(tmp_path)
    ur_program = write(tmp_path, edit("radius: 0.2", "radius: 0.2\n  wrist: 0.1\n  elbow: 0.2"))
    assert read(ur_program).singularity.wrist == 0.1
    twisted = edits(BASE, ("model: ur10", "urdf: cells/twisted.urdf"), ("radius: 0.2", "radius: 0.2\n  wrist: 0"))
    path = write(tmp_path, twisted, "twisted.yaml")
    with pytest.raises(InputError) as info:
        read(path)
    assert [str(p) for p in info.value.problems] == [
        f"{path}:{at(twisted, 'wrist: |0')}: singularity.wrist: the wrist band needs an arm with the UR kinematic "
        "structure, and 'cells/twisted.urdf' has not (remove singularity.wrist: only the shoulder's radius applies "
        "to this arm)"]
    plain = edits(BASE, ("model: ur10", "urdf: cells/twisted.urdf"))
    assert read(write(tmp_path, plain, "plain.yaml")).singularity.wrist == 0.0


@pytest.mark.parametrize("channel", CHANNELS)
def test_python_tag_is_rejected_and_not_executed(tmp_path, channel):
    marker = tmp_path / "pwned"
    text = edit("name: small", f"name: !!python/object/apply:os.system ['touch {marker}']")
    path = write(tmp_path, text)
    refused(channel, path, tmp_path, [
        f"{path}:2:7: name: the YAML tag 'tag:yaml.org,2002:python/object/apply:os.system' is not allowed ({NO_TAG})"])
    assert not marker.exists()


@pytest.mark.parametrize("channel", CHANNELS)
def test_alias_bomb_is_rejected_quickly(tmp_path, channel):
    path = DATA / "alias_bomb.yaml"
    started = time.perf_counter()
    if channel == "load_program":
        with pytest.raises(InputError) as info:
            load_program(path)
        lines = [str(p) for p in info.value.problems]
    else:
        result, _ = run(channel, path, tmp_path)
        assert result.exit_code == 2
        lines = [line.removeprefix("error: ") for line in error_lines(result)]
    assert time.perf_counter() - started < SECONDS
    # 9 anchors and 72 aliases: the first 50 in file order, then a count of the rest
    assert len(lines) == prog.MAX_YAML_PROBLEMS + 1
    assert lines[0] == f"{path}:1:4: a: anchor '&a' is not allowed ({ANCHORS})"
    assert lines[-1] == f"{path}: 31 more problems of the same kinds are not shown"


@pytest.mark.parametrize("channel", CHANNELS)
def test_binary_garbage(tmp_path, channel):
    data = (DATA / "garbage.yaml").read_bytes()
    nul, newline = data.index(b"\x00"), b"\n"
    where = f"{data.count(newline, 0, nul) + 1}:{nul - (data.rfind(newline, 0, nul) + 1) + 1}"
    path = DATA / "garbage.yaml"
    refused(channel, path, tmp_path,
            [f"{path}:{where}: the file has binary content (a NUL byte) (a program is a UTF-8 YAML text file)"])


# -- the file ------------------------------------------------------------------------------


@pytest.mark.parametrize("channel", CHANNELS)
def test_missing_program(tmp_path, channel):
    path = tmp_path / "nope.yaml"
    refused(channel, path, tmp_path, [f"{path}: no such file (check the program path)"])


@pytest.mark.parametrize("channel", CHANNELS)
def test_program_that_is_a_directory(tmp_path, channel):
    folder = tmp_path / "prog.yaml"
    folder.mkdir()
    refused(channel, folder, tmp_path,
            [f"{folder}: is a directory, not a program file (give the path of a .yaml program)"])


@pytest.mark.parametrize("channel", CHANNELS)
def test_program_that_is_not_a_regular_file(tmp_path, channel):
    fifo = tmp_path / "prog.yaml"
    os.mkfifo(fifo)
    refused(channel, fifo, tmp_path, [f"{fifo}: is not a regular file (give the path of a .yaml program)"])


@pytest.mark.parametrize("channel", CHANNELS)
def test_unreadable_program(tmp_path, channel, monkeypatch):
    path = write(tmp_path, BASE)

    def denied(_path):
        raise PermissionError(errno.EACCES, "Permission denied")

    monkeypatch.setattr(prog, "_read_bytes", denied)
    refused(channel, path, tmp_path, [f"{path}: cannot read the file: Permission denied (check its permissions)"])


@pytest.mark.skipif(not hasattr(os, "geteuid") or os.geteuid() == 0, reason="root reads anything")
def test_unreadable_file_real_permissions(tmp_path):
    path = write(tmp_path, BASE)
    path.chmod(0)
    try:
        refused("load_program", path, tmp_path, [f"{path}: cannot read the file: Permission denied "
                                                 "(check its permissions)"])
    finally:
        path.chmod(0o644)


@pytest.mark.parametrize("channel", CHANNELS)
def test_program_under_a_file(tmp_path, channel):
    file = write(tmp_path, BASE, "cell.yaml")
    refused(channel, file / "prog.yaml", tmp_path, [f"{file / 'prog.yaml'}: cannot access the file: Not a directory"])


@pytest.mark.parametrize("channel", CHANNELS)
def test_file_over_one_mib_is_rejected_before_parsing(tmp_path, channel, monkeypatch):
    path = write(tmp_path, BASE + ("#" * 1023 + "\n") * 2048)  # 2 MiB
    size = path.stat().st_size
    assert size > 2 * 1024 * 1024

    def forbidden(*_a, **_k):
        raise AssertionError("a file over the size limit was read or parsed")

    monkeypatch.setattr(prog, "_read_bytes", forbidden)
    monkeypatch.setattr(prog, "_compose", forbidden)
    refused(channel, path, tmp_path, [f"{path}: the file is {size} bytes, too large for a program "
                                      "(the limit is 1 MiB = 1048576 bytes)"])


@pytest.mark.parametrize("channel", CHANNELS)
def test_file_that_grows_past_the_limit_while_read(tmp_path, channel, monkeypatch):
    path = write(tmp_path, BASE)
    monkeypatch.setattr(prog, "_read_bytes", lambda _p: b"#" * (prog.MAX_PROGRAM_BYTES + 1))
    refused(channel, path, tmp_path,
            [f"{path}: the file is too large for a program (the limit is 1 MiB = 1048576 bytes)"])


def test_file_of_exactly_one_mib_is_read(tmp_path):
    pad = 1024 * 1024 - len(BASE.encode()) - 1
    path = write(tmp_path, BASE + "#" * pad + "\n")
    assert path.stat().st_size == 1024 * 1024
    assert load_program(path).display_name == "small"


# -- YAML the two parsers word differently: located, worded by the parser --------------------


@pytest.mark.parametrize("channel", CHANNELS)
@pytest.mark.parametrize("old, new, needle, fragment", [
    ("limits: [0.0, 1.0]", "limits: [0.0, 1.", "1.\n", "expected ',' or ']'"),
    ("  model: ur10", "  model: ur10\n   flange: tool0", "flange", "mapping values are not allowed"),
    ("    move: line", "     move: line", "move", "did not find expected key"),
    ('name: small', 'name: "small', '"small', "found unexpected end of stream"),
], ids=["bracket", "indent", "indent-2", "quote"])
def test_yaml_syntax_errors_are_located(tmp_path, channel, old, new, needle, fragment):
    text = edit(old, new)
    path = write(tmp_path, text)
    if channel == "load_program":
        with pytest.raises(InputError) as info:
            load_program(path)
        lines = [str(p) for p in info.value.problems]
    else:
        result, _ = run(channel, path, tmp_path)
        assert result.exit_code == 2
        lines = [line.removeprefix("error: ") for line in error_lines(result)]
    assert len(lines) == 1 and lines[0].startswith(f"{path}:"), lines
    line_no = int(lines[0][len(f"{path}:"):].split(":")[0])
    assert line_no >= int(at(text, needle).split(":")[0]), lines[0]
    assert ": YAML syntax error: " in lines[0] and fragment in lines[0], lines[0]
    assert lines[0].endswith("(check indentation, the ':' after each key and matching brackets and quotes)")


@pytest.mark.parametrize("command", COMMANDS)
def test_pure_python_yaml_reader_gives_the_same_messages(tmp_path, command, monkeypatch):
    """Without libyaml, PyYAML's own parser feeds the same reader: same located messages."""
    texts = [
        edit("joints: [0.5, -1.235", "joints: &q [0.5, -1.235"),
        edit("name: small", "name: !!python/object/apply:os.system ['true']"),
        edit("    duration: 2\n", "    duration: 2\n    duration: 3\n"),
        edit("name: small", "name: éé\x07"),
        edit("radius: 0.2", "radius: .inf"),
        "version: " + "[" * 5000 + "]" * 5000 + "\n",
        BASE + "---\nversion: 1\n",
        "",
        edit("robot:\n  model: ur10", "robot:\n\tmodel: ur10"),
        edit("  - name: P2", "  -\tname: P2"),
        edit("  radius: 0.2\n", "  radius: 0.2\n\tmargin: 0.1\n"),
        edit("robot:\n", "robot:\n\t# the arm\n"),
        edit("  step: 0.02", "  stepp: 0.02"),
        edit("radius: 0.2", "radius: -2", MM_PROGRAM),
        edit("radius: 0.2", "radius: 200"),
    ]
    paths = [write(tmp_path, text, f"p{i}.yaml") for i, text in enumerate(texts)]
    with_c = [error_lines(run(command, p, tmp_path)[0]) for p in paths]
    monkeypatch.setattr(prog, "_CParser", None)
    for path, expected in zip(paths, with_c):
        result, _ = run(command, path, tmp_path)
        assert result.exit_code == 2, path.read_text()
        assert error_lines(result) == expected and expected


# -- valid YAML that YAML 1.1 would read otherwise -----------------------------------------


@pytest.mark.parametrize("command", COMMANDS)
def test_yaml11_booleans_and_dates_are_names(tmp_path, command):
    text = edit("name: P1", "name: off")
    text = edit("name: P2", "name: 2024-06-11", text)
    text = edit("name: small", "name: yes", text)
    result, out = run(command, write(tmp_path, text), tmp_path)
    assert result.exit_code == 0, result.output
    assert "off -> 2024-06-11" in result.output


@pytest.mark.parametrize("command", COMMANDS)
def test_leading_zero_is_decimal_not_octal(tmp_path, command):
    result, out = run(command, write(tmp_path, edit("duration: 2", "duration: 010")), tmp_path)
    assert result.exit_code == 0, result.output
    if command == "plan":
        assert len(out.read_text().splitlines()) == 1 + 501  # 10 s, not 8 s


# -- pathological sizes within 1 MiB: refused quickly, without reading them -----------------

BIG_CASES = {
    "long-list": ("waypoints:\n  - name: P1\n    joints: [", "waypoints:\n  - name: P1\n    joints: ["
                  + "0.5, " * 200000, "[0.5, 0.5",
                  f"waypoints[0].joints: has {200000 + 7} values, far too many ({JOINTS})"),
    "many-keys": ("planner:\n", "planner:\n" + "".join(f"  k{i}: 0\n" for i in range(60000)), "k0",
                  "planner: has 60001 keys, far too many (allowed keys: method, step, alpha)"),
    "many-waypoints": ("waypoints:\n", "waypoints:\n" + "  - {}\n" * 140000, "- {}",
                       "waypoints: has 140002 waypoints, more than the 10000 a program may have "
                       "(split the program into several files)"),
}


@pytest.mark.parametrize("channel", CHANNELS)
@pytest.mark.parametrize("big", list(BIG_CASES), ids=list(BIG_CASES))
def test_huge_collections_are_refused_quickly(tmp_path, channel, big):
    old, new, needle, message = BIG_CASES[big]
    text = edit(old, new)
    assert len(text.encode()) < prog.MAX_PROGRAM_BYTES
    path = write(tmp_path, text)
    started = time.perf_counter()
    refused(channel, path, tmp_path, [f"{path}:{at(text, needle)}: {message}"])
    assert time.perf_counter() - started < SECONDS


@pytest.mark.parametrize("command", COMMANDS)
def test_thousands_of_broken_waypoints_are_reported_briefly(tmp_path, command):
    text = BASE + "  - {name: 1, joints: x, speed: 3}\n" * 9000
    path = write(tmp_path, text)
    result, _ = run(command, path, tmp_path)
    assert result.exit_code == 2
    lines = error_lines(result)
    assert len(lines) == prog.MAX_YAML_PROBLEMS + 1
    assert lines[0] == (f"error: {path}:19:12: waypoints[2].name: expected text, got 1 (a unique text label, e.g. P1; "
                        "put it in quotes if it looks like a number or true/false)")
    # each broken waypoint has 3 problems (name, joints, speed); the reader stops validating
    # after the one that takes the count past SCREEN_PROBLEMS
    assert lines[-1].endswith(f"waypoints[{2 + prog.SCREEN_PROBLEMS // 3 + 1}] and after are not checked")


# -- outputs -------------------------------------------------------------------------------


def _plan_to(tmp_path: Path, out: Path, program: Path = BASE_PATH):
    return invoke(["plan", str(program), "-o", str(out)])


def _leftovers(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.endswith(".tmp"))


def test_output_in_a_missing_folder(tmp_path):
    out = tmp_path / "missing" / "out.csv"
    result = _plan_to(tmp_path, out)
    assert result.exit_code == 2
    assert f"error: {out}: cannot write the output: folder '{out.parent}' does not exist" in result.output
    assert not out.parent.exists()


def test_output_under_a_file(tmp_path):
    existing = tmp_path / "existing.csv"
    existing.write_text("keep\n")
    out = existing / "out.csv"
    result = _plan_to(tmp_path, out)
    assert result.exit_code == 2
    assert f"error: {out}: cannot write the output: '{existing}' is not a folder (choose another output path)" \
        in result.output
    assert existing.read_text() == "keep\n"


def test_output_that_is_a_directory(tmp_path):
    out = tmp_path / "out.csv"
    out.mkdir()
    result = _plan_to(tmp_path, out)
    assert result.exit_code == 2
    assert f"error: {out}: cannot write the output: " in result.output
    assert "is a directory" in result.output
    assert out.is_dir() and list(out.iterdir()) == []


def test_output_in_an_unwritable_folder(tmp_path, monkeypatch):
    out = tmp_path / "out.csv"
    out.write_text("previous\n")
    real_access = os.access
    monkeypatch.setattr(os, "access", lambda p, mode, **k: False if Path(p) == tmp_path else real_access(p, mode, **k))
    result = _plan_to(tmp_path, out)
    assert result.exit_code == 2
    assert f"error: {out}: cannot write the output: folder '{tmp_path}' is not writable" in result.output
    assert out.read_text() == "previous\n"
    assert _leftovers(tmp_path) == []


def test_output_where_the_system_refuses_files(tmp_path):
    out = Path("/proc/cobotplan-test-out.csv")  # writable for os.access as root, but no file can be made
    result = _plan_to(tmp_path, out)
    assert result.exit_code == 2, result.output
    assert f"error: {out}: cannot write the output: " in result.output
    assert not out.exists()


@pytest.mark.parametrize("failing", ["fsync", "replace", "write"])
def test_failure_while_writing_leaves_the_target_unchanged(tmp_path, monkeypatch, failing):
    out = tmp_path / "out.csv"
    out.write_text("previous contents\n")

    def disk_full(*_a, **_k):
        raise OSError(errno.ENOSPC, "No space left on device")

    if failing == "write":
        real_fdopen = os.fdopen

        class Full:
            def __init__(self, handle):
                self.handle = handle

            def __enter__(self):
                return self

            def __exit__(self, *exc):
                self.handle.close()

            def fileno(self):
                return self.handle.fileno()

            def write(self, text):
                self.handle.write(text[: len(text) // 2])
                self.handle.flush()
                disk_full()

        monkeypatch.setattr(export_mod.os, "fdopen", lambda *a, **k: Full(real_fdopen(*a, **k)))
    else:
        monkeypatch.setattr(export_mod.os, failing, disk_full)
    result = _plan_to(tmp_path, out)
    assert result.exit_code == 2, result.output
    assert f"error: {out}: cannot write the output: No space left on device" in result.output
    assert out.read_text() == "previous contents\n"
    assert _leftovers(tmp_path) == []
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.csv"]


def test_unexpected_failure_while_writing_leaves_the_target_unchanged(tmp_path, monkeypatch):
    out = tmp_path / "out.csv"
    out.write_text("previous contents\n")

    def boom(*_a, **_k):
        raise RuntimeError("boom")

    monkeypatch.setattr(export_mod.os, "fsync", boom)
    result = runner.invoke(app, ["plan", str(BASE_PATH), "-o", str(out)])
    # main() turns the escaping RuntimeError into exit 3 (see the subprocess tests below)
    assert isinstance(result.exception, RuntimeError) or result.exit_code == 3, result.output
    assert out.read_text() == "previous contents\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.csv"]


@pytest.mark.parametrize("how", ["input-error", "findings"])
def test_failed_run_leaves_existing_output_untouched(tmp_path, how):
    out = tmp_path / "out.csv"
    out.write_text("previous contents\n")
    text = edit("radius: 0.2", "radius: -1") if how == "input-error" else edit("radius: 0.2", "radius: 0.35")
    program = write(tmp_path, text)
    result = _plan_to(tmp_path, out, program)
    assert result.exit_code == (2 if how == "input-error" else 1), result.output
    assert out.read_text() == "previous contents\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.csv", "prog.yaml"]


def test_successful_run_replaces_the_output(tmp_path):
    out = tmp_path / "out.csv"
    out.write_text("previous contents\n")
    assert _plan_to(tmp_path, out).exit_code == 0
    assert out.read_text().startswith("t,cart,")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.csv"]


# -- usage ---------------------------------------------------------------------------------


@pytest.mark.parametrize("args, fragment", [
    (["plan"], "Missing argument"),
    (["check"], "Missing argument"),
    (["plan", str(BASE_PATH), "--bogus"], "No such option"),
    (["check", str(BASE_PATH), "--method", "linear"], "No such option"),
    (["frobnicate"], "No such command"),
    (["plan", str(BASE_PATH), "--method", "teleport"],
     "'teleport' is not one of 'corridor', 'variational', 'linear', 'redundant'"),
])
def test_usage_errors_exit_2(args, fragment):
    result = invoke(args)
    assert result.exit_code == 2
    assert fragment in result.output


def test_unknown_initial_guess_is_a_usage_error():
    result = runner.invoke(app, ["plan", str(BASE_PATH), "--method", "variational", "--initial-guess", "bogus"])
    assert result.exit_code == 2 and "'bogus' is not one of 'admissible', 'linear', 'rail'" in result.output


@pytest.mark.parametrize("command", COMMANDS)
def test_markup_like_text_in_a_program(tmp_path, command):
    text = edit("name: P1", 'name: "[/]"')
    text = edit("name: P2", 'name: "[/]"', text)
    path = write(tmp_path, text)
    result = runner.invoke(app, [command, str(path)])
    assert result.exception is None or isinstance(result.exception, SystemExit)
    assert result.exit_code == 2 and "the name '[/]' is already used" in result.output


# -- determinism ---------------------------------------------------------------------------


def test_plan_and_check_json_are_deterministic_in_process(tmp_path):
    outputs = []
    for i in range(2):
        out = tmp_path / f"run{i}.csv"
        assert _plan_to(tmp_path, out).exit_code == 0
        outputs.append(out.read_bytes())
    assert outputs[0] == outputs[1]
    docs = [invoke(["check", str(BASE_PATH), "--json"]).stdout for _ in range(2)]
    assert docs[0] == docs[1]
    json.loads(docs[0])


# -- through a real process: main(), exit codes, no traceback -------------------------------


def cobotplan(*args: str, env: dict | None = None, code: str | None = None) -> subprocess.CompletedProcess:
    """``python -m cobotplan ARGS`` (or ``python -c CODE ARGS``) with a clean environment."""
    full_env = {**os.environ, "NO_COLOR": "1", **(env or {})}
    cmd = [sys.executable, "-c", code, *args] if code else [sys.executable, "-m", "cobotplan", *args]
    return subprocess.run(cmd, capture_output=True, text=True, env=full_env, cwd=ROOT, timeout=120)


@pytest.mark.parametrize("command", COMMANDS)
def test_subprocess_bad_inputs(tmp_path, command):
    marker = tmp_path / "pwned"
    cases = {
        "tag": edit("name: small", f"name: !!python/object/apply:os.system ['touch {marker}']"),
        "nan": edit("radius: 0.2", "radius: .nan"),
    }
    paths = [write(tmp_path, text, f"{name}.yaml") for name, text in cases.items()]
    paths += [DATA / "alias_bomb.yaml", DATA / "garbage.yaml", tmp_path / "missing.yaml"]
    args = [command, *map(str, paths)] if command == "check" else None
    runs = [cobotplan(*args)] if args else [cobotplan("plan", str(p), "-o", str(tmp_path / "o.csv")) for p in paths]
    for proc in runs:
        assert proc.returncode == 2, proc.stderr
        assert "Traceback" not in proc.stderr + proc.stdout
        assert "error: " in proc.stderr
    stderr = "".join(p.stderr for p in runs)
    assert f"{paths[0]}:2:7: name: the YAML tag" in stderr
    assert f"{paths[1]}:8:11: singularity.radius: expected a finite number, got nan" in stderr
    assert f"{paths[4]}: no such file" in stderr
    assert not marker.exists()
    assert not (tmp_path / "o.csv").exists()


def test_subprocess_success_and_findings(tmp_path):
    out = tmp_path / "o.csv"
    ok = cobotplan("plan", str(BASE_PATH), "-o", str(out))
    assert ok.returncode == 0, ok.stderr
    assert out.exists()
    infeasible = write(tmp_path, edit("radius: 0.2", "radius: 0.35"))
    proc = cobotplan("check", str(infeasible))
    assert proc.returncode == 1, proc.stderr
    assert "Traceback" not in proc.stderr + proc.stdout


_CRASH = """
import sys
import cobotplan.plan
def boom(*a, **k):
    raise RuntimeError("boom")
cobotplan.plan.plan_program = boom
from cobotplan.cli import main
sys.argv = ["cobotplan", *sys.argv[1:]]
main()
"""


def test_subprocess_internal_error_is_exit_3_without_traceback(tmp_path):
    proc = cobotplan("plan", str(BASE_PATH), code=_CRASH)
    assert proc.returncode == 3
    assert "internal error: RuntimeError: boom" in proc.stderr
    assert "please report" in proc.stderr and "--debug" in proc.stderr
    assert "Traceback" not in proc.stderr + proc.stdout


def test_subprocess_internal_error_with_debug_shows_the_traceback(tmp_path):
    proc = cobotplan("plan", str(BASE_PATH), "--debug", code=_CRASH)
    assert proc.returncode not in (0, 2)
    assert "Traceback" in proc.stderr and "RuntimeError: boom" in proc.stderr


def test_subprocess_internal_error_with_debug_is_still_exit_3(tmp_path):
    assert cobotplan("plan", str(BASE_PATH), "--debug", code=_CRASH).returncode == 3


_WRITE_CRASH = """
import os, sys
def boom(*a, **k):
    raise RuntimeError("disk on fire")
os.fsync = boom
from cobotplan.cli import main
sys.argv = ["cobotplan", *sys.argv[1:]]
main()
"""


def test_subprocess_crash_while_writing_leaves_no_trace(tmp_path):
    out = tmp_path / "out.csv"
    out.write_text("previous contents\n")
    proc = cobotplan("plan", str(BASE_PATH), "-o", str(out), code=_WRITE_CRASH)
    assert proc.returncode == 3, proc.stderr
    assert "Traceback" not in proc.stderr
    assert out.read_text() == "previous contents\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.csv"]


def test_subprocess_outputs_are_byte_identical_across_runs(tmp_path):
    csvs, docs = [], []
    for seed in ("1", "2"):
        out = tmp_path / f"run{seed}.csv"
        env = {"PYTHONHASHSEED": seed}
        proc = cobotplan("plan", str(BASE_PATH), "-o", str(out), env=env)
        assert proc.returncode == 0, proc.stderr
        csvs.append(out.read_bytes())
        proc = cobotplan("check", str(BASE_PATH), "--json", env=env)
        assert proc.returncode == 0, proc.stderr
        docs.append(proc.stdout)
    assert csvs[0] == csvs[1]
    assert docs[0] == docs[1]
    assert json.loads(docs[0])["programs"][0]["feasible"] is True
    assert np.isfinite(json.loads(docs[0])["programs"][0]["segments"][0]["max_radius"])
