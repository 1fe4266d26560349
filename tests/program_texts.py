"""Program texts shared by the tests of cobotplan.program and of the robot checks: the paper program as YAML
(line numbers matter), the example of man/program-format.md, a small valid program, a program with every kind of
number the format has (in SI) and that program written in other units, the paper program on two cart axes, and the
helpers that edit, write and load them."""

from __future__ import annotations

import copy
import math
from pathlib import Path

import pinocchio as pin

from cobotplan.program import Program, load_program

ROOT = Path(__file__).resolve().parent.parent


# Line numbers are part of the assertions on BASE (test_program_*.py): keep this text as it is.
BASE = """\
version: 1
name: paper-ur10-line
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
  step: 0.03947
  alpha: 0.01
waypoints:
  - name: P1
    joints: [0.50, -1.235, -1.7272, 0.7, -1.0, 1.5951, -0.0311]
  - name: P2
    joints: [0.75, 1.235, -1.7272, 0.7, -1.0, 1.5951, -0.0311]
    move: line
    duration: 200
    timing: linear
"""


#: The example of program-format.md (three waypoints, line then arc).
EXAMPLE = """\
version: 1                      # required, must be 1
name: paper-ur10-line           # optional; defaults to the file's stem
robot:
  model: ur10                   # example-robot-data name: ur3, ur5, ur10 ...
  flange: tool0                 # frame whose origin is P; default tool0
  mount:                        # arm base in the carriage frame; default identity
    xyz: [0.0, 0.0, 0.0]        # m
    rpy: [0.0, 0.0, 0.0]        # rad
cart:
  limits: [0.0, 1.0]            # m, travel of q0, required, lower < upper
  max_velocity: 0.5             # m/s, optional (no limit when absent)
  max_acceleration: 1.0         # m/s^2, optional
singularity:
  radius: 0.2                   # r_C in m, required, > 0
  margin: 0.0                   # m, optional, default 0
planner:
  method: corridor              # optional
  step: 0.03947                 # s, required, > 0
  alpha: 0.01                   # optional, default 0.01
waypoints:                      # at least 2
  - name: P1                    # unique
    joints: [0.50, -1.235, -1.7272, 0.7000, -1.0000, 1.5951, -0.0311]
  - name: P2
    joints: [0.75, 1.235, -1.7272, 0.7000, -1.0000, 1.5951, -0.0311]
    move: line                  # how P2 is reached from P1: line | arc
    duration: 200               # s, > 0
    timing: linear              # linear | quintic | trapezoidal; default quintic
  - name: P3
    joints: [0.90, -0.20, -1.7272, 0.7000, -1.0000, 1.5951, -0.0311]
    move: arc
    via: [0.95, -0.10, 1.3554]  # m, world frame: a point on the arc between P2 and P3
    duration: 15
"""


P1 = [0.50, -1.235, -1.7272, 0.7, -1.0, 1.5951, -0.0311]


P2 = [0.75, 1.235, -1.7272, 0.7, -1.0, 1.5951, -0.0311]


SMALL = (ROOT / "tests" / "data" / "bad" / "base_valid.yaml").read_text()


def edit(old: str, new: str, text: str = BASE) -> str:
    """``text`` with the single occurrence of ``old`` replaced by ``new``."""
    assert text.count(old) == 1, f"{old!r} must occur exactly once"
    return text.replace(old, new)


def write(tmp_path: Path, text: str | bytes, name: str = "prog.yaml") -> Path:
    path = tmp_path / name
    if isinstance(text, bytes):
        path.write_bytes(text)
    else:
        path.write_text(text, encoding="utf-8")
    return path


def load_text(tmp_path: Path, text: str, name: str = "prog.yaml") -> Program:
    return load_program(write(tmp_path, text, name))


def floats(values) -> str:
    return "[" + ", ".join(repr(float(v)) for v in values) + "]"


def fk_pose(robot, q7) -> list[float]:
    m = robot.flange_in_world(q7)
    roll, pitch, yaw = pin.rpy.matrixToRpy(m.rotation)
    return [*map(float, m.translation), float(yaw), float(pitch), float(roll)]


#: A program with every kind of number the format has, in SI.
SI_DATA = {
    "version": 1,
    "name": "every-number",
    "robot": {"model": "ur10", "mount": {"xyz": [0.012, -0.034, 0.25], "rpy": [0.0, 0.0, 0.7]},
              "tcp": {"xyz": [0.0, 0.0, 0.15], "rpy": [0.1, -0.2, 0.3]}},
    "cart": {"limits": [0.05, 1.2345], "max_velocity": 0.35, "max_acceleration": 1.25},
    "singularity": {"radius": 0.2, "margin": 0.015, "wrist": 0.17, "elbow": 0.2},
    "planner": {"step": 0.02, "alpha": 0.01},
    "waypoints": [
        {"name": "A", "joints": [0.5, -1.235, -1.7272, 0.7, -1.0, 1.5951, -0.0311],
         "pose": [1.1, -0.3, 0.45, 0.5, -0.25, 3.0]},
        {"name": "B", "joints": [0.52, -1.1, -1.7272, 0.7, -1.0, 1.5951, -0.0311], "move": "arc",
         "via": [0.95, -0.1, 1.3554], "duration": 2.5, "timing": "trapezoidal"},
    ],
}


def in_units(data: dict, length: str, angle: str) -> dict:
    """``data`` written in other units: every length and angle converted by hand, field by field
    (the keys ``data`` has; lists of per-axis values included; ``cart.axes`` cart values first)."""
    out = copy.deepcopy(data)
    mm = 1000.0 if length == "mm" else 1.0
    axes = len(data.get("cart", {}).get("axes", ["x"]))

    def deg(values):
        return [math.degrees(v) for v in values] if angle == "deg" else list(values)

    def lengths(values):
        return [lengths(v) for v in values] if isinstance(values, list) else values * mm

    out["units"] = {"length": length, "angle": angle}
    for key in ("mount", "tcp"):
        if key in data["robot"]:
            part = data["robot"][key]
            out["robot"][key] = {"xyz": lengths(list(part.get("xyz", [0.0] * 3))),
                                 "rpy": deg(part.get("rpy", [0.0] * 3))}
    for key in ("limits", "max_velocity", "max_acceleration"):
        if data["cart"].get(key) is not None:
            out["cart"][key] = lengths(data["cart"][key])
    for key, convert in (("radius", lengths), ("margin", lengths), ("wrist", deg), ("elbow", deg)):
        if key in data["singularity"]:
            out["singularity"][key] = convert([data["singularity"][key]])[0]
    for wp, src in zip(out["waypoints"], data["waypoints"]):
        wp["joints"] = lengths(src["joints"][:axes]) + deg(src["joints"][axes:])
        if "pose" in src:
            wp["pose"] = lengths(src["pose"][:3]) + deg(src["pose"][3:])
        if "via" in src:
            wp["via"] = lengths(src["via"])
    return out


XY = edit("  limits: [0.0, 1.0]\n  max_velocity: 0.5\n  max_acceleration: 1.0\n",
          "  axes: [x, y]\n  limits: [[0.0, 1.0], [-0.4, 0.4]]\n  max_velocity: 0.3\n")
XY = edit("[0.50, -1.235", "[0.50, 0.1, -1.235", XY)
XY = edit("[0.75, 1.235", "[0.75, -0.2, 1.235", XY)
