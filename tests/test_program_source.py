"""Tests of cobotplan.program: what the reader makes of valid programs.

Bad programs and their exact messages are one table in ``test_bad_input.py``.
Here: the paper program and the format page's example load to the values
written; the YAML dialect; defaults; units (a program in mm and deg loads to the
same SI program as its SI twin, field by field, and plans to the same CSV);
``robot.tcp``; the e-series names; the wrist and elbow bands; one and two cart
axes; the located warnings and how the CLI prints them; models built in Python;
the source map; the robot checks that accept.
"""

from __future__ import annotations

import copy
import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yaml
from pydantic import ValidationError
from typer.testing import CliRunner

from cobotplan.cli import app
from cobotplan.errors import InputProblem
from cobotplan.robot.dh import DH_MODELS as E_SERIES_MODELS
from cobotplan.program import (
    CartSpec,
    Mount,
    Placement,
    PlannerSpec,
    Program,
    RobotSpec,
    SingularitySpec,
    SourceMap,
    Units,
    Waypoint,
    load_program,
)
from cobotplan.robot import check_against_robot, pose_to_se3, robot_for, se3_to_pose

ROOT = Path(__file__).resolve().parent.parent

# Line numbers are part of the assertions below: keep this text as it is.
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

runner = CliRunner()


# -- helpers -------------------------------------------------------------------------------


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


@pytest.fixture(scope="module")
def ur10(tmp_path_factory):
    path = write(tmp_path_factory.mktemp("robot"), BASE)
    return robot_for(load_program(path))


def floats(values) -> str:
    return "[" + ", ".join(repr(float(v)) for v in values) + "]"


def fk_pose(robot, q7) -> list[float]:
    m = robot.flange_in_world(q7)
    roll, pitch, yaw = pin.rpy.matrixToRpy(m.rotation)
    return [*map(float, m.translation), float(yaw), float(pitch), float(roll)]


# -- valid programs ------------------------------------------------------------------------


def test_base_program_loads(tmp_path):
    path = write(tmp_path, BASE)
    p = load_program(path)
    assert isinstance(p, Program)
    assert p.path == path
    assert p.display_name == "paper-ur10-line"
    assert p.version == 1
    assert p.units == Units(length="m", angle="rad")
    assert p.robot == RobotSpec(model="ur10", flange="tool0", mount=Mount())
    assert p.robot.tcp is None
    assert p.cart == CartSpec(limits=(0.0, 1.0), max_velocity=0.5, max_acceleration=1.0)
    assert p.singularity == SingularitySpec(radius=0.2, margin=0.0)
    assert p.singularity.wrist == 0.0 and p.singularity.elbow == 0.0
    assert p.planner == PlannerSpec(method="corridor", step=0.03947, alpha=0.01)
    assert [w.name for w in p.waypoints] == ["P1", "P2"]
    assert p.waypoints[0].joints == tuple(P1)
    assert p.waypoints[1].move == "line"
    assert p.waypoints[1].duration == 200.0 and isinstance(p.waypoints[1].duration, float)
    assert p.waypoints[1].timing_law == "linear"
    assert p.times == (0.0, 200.0)
    assert p.warnings == ()


def test_models_are_frozen(tmp_path):
    p = load_program(write(tmp_path, BASE))
    with pytest.raises(ValidationError):
        p.name = "other"
    with pytest.raises(ValidationError):
        p.waypoints[0].name = "other"


def test_example_of_the_format_page_loads_and_fits_the_robot(tmp_path, ur10):
    p = load_program(write(tmp_path, EXAMPLE))
    assert p.times == (0.0, 200.0, 215.0)
    assert [w.timing_law for w in p.waypoints] == ["quintic", "linear", "quintic"]
    assert p.waypoints[2].via == (0.95, -0.10, 1.3554)
    check_against_robot(p, ur10)


def test_the_example_on_the_format_page_is_this_example(tmp_path, ur10):
    page = (ROOT / "man" / "program-format.md").read_text()
    block = page.split("```yaml\n", 1)[1].split("```", 1)[0]
    on_page = load_program(write(tmp_path, block, "page.yaml"))
    assert on_page.model_dump() == load_program(write(tmp_path, EXAMPLE)).model_dump()
    check_against_robot(on_page, ur10)


def test_defaults_and_display_name_from_stem(tmp_path):
    text = edit("name: paper-ur10-line\n", "")
    text = edit("  flange: tool0\n  mount:\n    xyz: [0.0, 0.0, 0.0]\n    rpy: [0.0, 0.0, 0.0]\n", "", text)
    text = edit("  max_velocity: 0.5\n  max_acceleration: 1.0\n", "", text)
    text = edit("  margin: 0.0\n", "", text)
    text = edit("  method: corridor\n", "", text)
    text = edit("  alpha: 0.01\n", "", text)
    text = edit("    timing: linear\n", "", text)
    p = load_program(write(tmp_path, text, "cell-7.yaml"))
    assert p.name is None and p.display_name == "cell-7"
    assert p.units.is_si
    assert p.robot.flange == "tool0" and p.robot.mount == Mount(xyz=(0, 0, 0), rpy=(0, 0, 0)) and p.robot.tcp is None
    assert p.cart.axes == ("x",)
    assert p.cart.max_velocity is None and p.cart.max_acceleration is None
    assert p.singularity.margin == 0.0 and p.singularity.wrist == 0.0 and p.singularity.elbow == 0.0
    assert p.planner.method is None and p.planner.alpha == 0.01
    assert p.waypoints[1].timing is None and p.waypoints[1].timing_law == "quintic"


def test_every_program_in_programs_loads_without_warnings():
    paths = sorted((ROOT / "programs").glob("*.yaml"))
    assert paths
    for path in paths:
        p = load_program(path)
        assert p.warnings == (), (path, p.warnings)


def test_exponent_floats_without_a_dot_are_floats(tmp_path):
    text = edit("step: 0.03947", "step: 1e-3")
    text = edit("xyz: [0.0, 0.0, 0.0]", "xyz: [-2e+0, 5E-1, +.5]", text)
    text = edit("duration: 200", "duration: 2e2", text)
    p = load_program(write(tmp_path, text))
    assert p.planner.step == pytest.approx(1e-3) and isinstance(p.planner.step, float)
    assert p.robot.mount.xyz == (-2.0, 0.5, 0.5)
    assert p.waypoints[1].duration == 200.0


def test_yaml11_booleans_stay_strings(tmp_path):
    text = edit("name: P1", "name: off")
    text = edit("name: P2", "name: Yes", text)
    text = edit("name: paper-ur10-line", "name: on", text)
    p = load_program(write(tmp_path, text))
    assert [w.name for w in p.waypoints] == ["off", "Yes"]
    assert p.name == "on"


def test_leading_zero_integer_is_decimal(tmp_path):
    p = load_program(write(tmp_path, edit("duration: 200", "duration: 010")))
    assert p.waypoints[1].duration == 10.0


def test_quoted_numeric_name_and_standard_tags(tmp_path):
    text = edit("name: P1", 'name: "1"')
    text = edit("name: P2", "name: !!str 2", text)
    text = edit("step: 0.03947", "step: !!float 1e-3", text)
    p = load_program(write(tmp_path, text))
    assert [w.name for w in p.waypoints] == ["1", "2"]
    assert p.planner.step == pytest.approx(1e-3)


def test_utf8_bom_is_accepted(tmp_path):
    p = load_program(write(tmp_path, b"\xef\xbb\xbf" + BASE.encode()))
    assert p.display_name == "paper-ur10-line"


def test_tabs_inside_quotes_are_text(tmp_path):
    p = load_program(write(tmp_path, edit("name: paper-ur10-line", 'name: "paper\tline"')))
    assert p.name == "paper\tline"


# -- units ---------------------------------------------------------------------------------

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
    """``data`` written in other units: every length and angle converted by hand, field by field."""
    out = copy.deepcopy(data)
    mm = 1000.0 if length == "mm" else 1.0

    def deg(values):
        return [math.degrees(v) for v in values] if angle == "deg" else list(values)

    def lengths(values):
        return [v * mm for v in values]

    out["units"] = {"length": length, "angle": angle}
    for key in ("mount", "tcp"):
        if key not in data["robot"]:
            continue
        out["robot"][key] = {"xyz": lengths(data["robot"][key]["xyz"]), "rpy": deg(data["robot"][key]["rpy"])}
    c = data["cart"]
    out["cart"] = {"limits": lengths(c["limits"]), "max_velocity": c["max_velocity"] * mm,
                   "max_acceleration": c["max_acceleration"] * mm}
    s = data["singularity"]
    out["singularity"] = {"radius": s["radius"] * mm, "margin": s["margin"] * mm,
                          "wrist": deg([s["wrist"]])[0], "elbow": deg([s["elbow"]])[0]}
    for wp, src in zip(out["waypoints"], data["waypoints"]):
        wp["joints"] = lengths(src["joints"][:1]) + deg(src["joints"][1:])
        if "pose" in src:
            wp["pose"] = lengths(src["pose"][:3]) + deg(src["pose"][3:])
        if "via" in src:
            wp["via"] = lengths(src["via"])
    return out


def assert_same_numbers(a, b, where="") -> None:
    """Two dumps agree field by field: same keys and texts, numbers within 1e-12 relative."""
    if isinstance(a, dict):
        assert a.keys() == b.keys(), where
        for key in a:
            assert_same_numbers(a[key], b[key], f"{where}.{key}")
    elif isinstance(a, (list, tuple)):
        assert len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b)):
            assert_same_numbers(x, y, f"{where}[{i}]")
    elif isinstance(a, float):
        assert isinstance(b, float) and math.isclose(a, b, rel_tol=1e-12, abs_tol=1e-15), f"{where}: {a} != {b}"
    else:
        assert a == b, where


@pytest.mark.parametrize("length, angle", [("mm", "deg"), ("mm", "rad"), ("m", "deg"), ("m", "rad")])
def test_a_program_in_other_units_loads_to_its_si_twin(tmp_path, length, angle):
    si = load_text(tmp_path, yaml.safe_dump(SI_DATA), "si.yaml")
    other = load_text(tmp_path, yaml.safe_dump(in_units(SI_DATA, length, angle)), "other.yaml")
    assert other.units == Units(length=length, angle=angle)
    assert si.units == Units()
    dump_si, dump_other = si.model_dump(exclude={"units"}), other.model_dump(exclude={"units"})
    assert_same_numbers(dump_si, dump_other)
    assert other.warnings == ()


def test_units_convert_exactly_where_the_decimal_is_exact(tmp_path):
    text = edit("version: 1\n", "version: 1\nunits: {length: mm, angle: deg}\n", SMALL)
    text = text.replace("limits: [0.0, 1.0]", "limits: [0, 1500]").replace("[0.5, -1.235", "[500, 90")
    p = load_text(tmp_path, text)
    assert p.cart.limits == (0.0, 1.5) and p.cart.travel == ((0.0, 1.5),)
    assert p.waypoints[0].joints[:2] == (0.5, math.pi / 2)
    assert p.planner.step == 0.02 and p.waypoints[1].duration == 2.0  # times stay in s


def test_units_are_shown_as_written():
    mm = Units(length="mm", angle="deg")
    assert mm.show(0.5, "length") == "500 mm" and mm.show(math.pi / 2, "angle") == "90 deg"
    assert mm.show(0.25, "velocity") == "250 mm/s" and mm.show(2.0, "acceleration") == "2000 mm/s^2"
    assert mm.show(1.5, "time") == "1.5 s"
    assert Units().show(0.5, "length") == "0.5 m" and Units().show_list((0.0, 1.5), "length") == "[0, 1.5] m"


def test_program_in_mm_and_deg_plans_to_the_csv_of_its_si_twin(tmp_path):
    si = write(tmp_path, SMALL, "si.yaml")
    data = yaml.safe_load(SMALL)
    twin = copy.deepcopy(data)
    twin["units"] = {"length": "mm", "angle": "deg"}
    twin["cart"]["limits"] = [v * 1000 for v in data["cart"]["limits"]]
    twin["singularity"]["radius"] = data["singularity"]["radius"] * 1000
    for wp, src in zip(twin["waypoints"], data["waypoints"]):
        wp["joints"] = [src["joints"][0] * 1000] + [math.degrees(v) for v in src["joints"][1:]]
    other = write(tmp_path, yaml.safe_dump(twin), "twin.yaml")
    csvs = []
    for path in (si, other):
        out = tmp_path / f"{path.stem}.csv"
        result = runner.invoke(app, ["plan", str(path), "-o", str(out)])
        assert result.exit_code == 0, result.output
        csvs.append(out.read_bytes())
    assert csvs[0] == csvs[1]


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


# -- robot: tcp and models -----------------------------------------------------------------


def test_tcp_is_read_like_the_mount(tmp_path):
    tcp = "  flange: tool0\n  tcp: {xyz: [0, 0, 0.15], rpy: [0, 0, 0.5]}\n"
    p = load_text(tmp_path, edit("  flange: tool0\n", tcp))
    assert p.robot.tcp == Placement(xyz=(0.0, 0.0, 0.15), rpy=(0.0, 0.0, 0.5))
    p = load_text(tmp_path, edit("  flange: tool0\n", "  flange: tool0\n  tcp: {xyz: [0, 0, 0.15]}\n"))
    assert p.robot.tcp == Placement(xyz=(0.0, 0.0, 0.15))


@pytest.mark.parametrize("model", E_SERIES_MODELS)
def test_e_series_names_are_accepted(tmp_path, model):
    assert E_SERIES_MODELS == ("ur3e", "ur5e", "ur10e", "ur16e", "ur20", "ur30")
    assert load_text(tmp_path, edit("model: ur10", f"model: {model}")).robot.model == model


# -- singularity bands ---------------------------------------------------------------------


@pytest.mark.parametrize("text, wrist, elbow", [
    ("  wrist: 0.17\n  elbow: 0.2\n", 0.17, 0.2),
    ("  wrist: 0\n", 0.0, 0.0),
    ("  elbow: 1.57\n", 0.0, 1.57),
])
def test_wrist_and_elbow_bands(tmp_path, ur10, text, wrist, elbow):
    p = load_text(tmp_path, edit("  margin: 0.0\n", "  margin: 0.0\n" + text))
    assert (p.singularity.wrist, p.singularity.elbow) == (wrist, elbow)
    check_against_robot(p, ur10)  # a UR arm takes the bands


def test_bands_in_degrees(tmp_path):
    p = load_text(tmp_path, edit("version: 1\n", "version: 1\nunits: {angle: deg}\n",
                                 edit("  margin: 0.0\n", "  margin: 0.0\n  wrist: 10\n  elbow: 89.9\n")))
    assert p.singularity.wrist == pytest.approx(math.radians(10), rel=1e-15)
    assert p.singularity.elbow == pytest.approx(math.radians(89.9), rel=1e-15)


# -- cart axes -----------------------------------------------------------------------------


def test_one_axis_forms_are_unchanged(tmp_path):
    p = load_text(tmp_path, BASE)
    c = p.cart
    assert c.axes == ("x",) and c.axis_count == 1 and p.cart_axes_count == 1
    assert c.limits == (0.0, 1.0) and c.max_velocity == 0.5 and c.max_acceleration == 1.0
    assert c.travel == ((0.0, 1.0),)
    assert c.velocity_limits == (0.5,) and c.acceleration_limits == (1.0,)
    assert p.cart_positions == ((0.5,), (0.75,))
    assert p.arm_joints == (tuple(P1[1:]), tuple(P2[1:]))
    explicit = load_text(tmp_path, edit("  limits: [0.0, 1.0]", "  axes: [x]\n  limits: [0.0, 1.0]"), "x.yaml")
    assert explicit.cart == c


XY = edit("  limits: [0.0, 1.0]\n  max_velocity: 0.5\n  max_acceleration: 1.0\n",
          "  axes: [x, y]\n  limits: [[0.0, 1.0], [-0.4, 0.4]]\n  max_velocity: 0.3\n")
XY = edit("[0.50, -1.235", "[0.50, 0.1, -1.235", XY)
XY = edit("[0.75, 1.235", "[0.75, -0.2, 1.235", XY)


def test_two_axes(tmp_path):
    p = load_text(tmp_path, XY)
    c = p.cart
    assert c.axes == ("x", "y") and c.axis_count == 2 and p.cart_axes_count == 2
    assert c.limits == ((0.0, 1.0), (-0.4, 0.4)) and c.travel == ((0.0, 1.0), (-0.4, 0.4))
    assert c.velocity_limits == (0.3, 0.3) and c.acceleration_limits == (None, None)
    assert p.cart_positions == ((0.5, 0.1), (0.75, -0.2))
    assert p.arm_joints == (tuple(P1[1:]), tuple(P2[1:]))
    assert [len(w.joints) for w in p.waypoints] == [8, 8]


def test_two_axes_with_rates_per_axis(tmp_path):
    p = load_text(tmp_path, edit("  max_velocity: 0.3\n", "  max_velocity: [0.3, 0.2]\n  max_acceleration: [1, 0.5]\n",
                                 XY))
    assert p.cart.velocity_limits == (0.3, 0.2) and p.cart.acceleration_limits == (1.0, 0.5)
    in_mm = (XY.replace("[[0.0, 1.0], [-0.4, 0.4]]", "[[0, 1000], [-400, 400]]")
             .replace("[0.50, 0.1,", "[500, 100,").replace("[0.75, -0.2,", "[750, -200,")
             .replace("max_velocity: 0.3", "max_velocity: [300, 200]"))
    mm = edit("version: 1\n", "version: 1\nunits: {length: mm}\n", in_mm)
    q = load_text(tmp_path, mm, "mm.yaml")
    assert q.cart.travel == ((0.0, 1.0), (-0.4, 0.4)) and q.cart.velocity_limits == (0.3, 0.2)
    assert q.cart_positions == ((0.5, 0.1), (0.75, -0.2))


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


# -- warnings ------------------------------------------------------------------------------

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


# -- models built in Python ----------------------------------------------------------------


def test_models_reject_non_finite_and_bad_rules_in_python():
    with pytest.raises(ValidationError):
        SingularitySpec(radius=math.nan)
    with pytest.raises(ValidationError):
        SingularitySpec(radius=0.2, wrist=math.pi / 2)
    with pytest.raises(ValidationError):
        SingularitySpec(radius=0.2, elbow=-0.1)
    with pytest.raises(ValidationError):
        CartSpec(limits=(1.0, 0.0))
    with pytest.raises(ValidationError):
        CartSpec(axes=("x", "y"), limits=(0.0, 1.0))
    with pytest.raises(ValidationError):
        CartSpec(limits=((0.0, 1.0), (0.0, 1.0)))
    with pytest.raises(ValidationError):
        CartSpec(axes=("y",), limits=(0.0, 1.0))
    with pytest.raises(ValidationError):
        CartSpec(axes=("x", "y"), limits=((0.0, 1.0), (0.0, 1.0)), max_velocity=(1.0, 2.0, 3.0))
    with pytest.raises(ValidationError):
        RobotSpec()
    with pytest.raises(ValidationError):
        Waypoint(name="P", joints=(0.0,) * 6)
    with pytest.raises(ValidationError):
        Waypoint(name="P", joints=(0.0,) * 9)
    with pytest.raises(ValidationError):
        Waypoint(name="P", joints=(0.0,) * 7, move="arc", duration=1.0)
    common = dict(version=1, robot=RobotSpec(model="ur10"), singularity=SingularitySpec(radius=0.2),
                  planner=PlannerSpec(step=0.1))
    with pytest.raises(ValidationError, match="already used"):
        Program(**common, cart=CartSpec(limits=(0, 1)),
                waypoints=(Waypoint(name="A", joints=(0.5,) * 7),
                           Waypoint(name="A", joints=(0.5,) * 7, move="line", duration=1)))
    with pytest.raises(ValidationError, match="has 7 values, too few"):
        Program(**common, cart=CartSpec(axes=("x", "y"), limits=((0, 1), (0, 1))),
                waypoints=(Waypoint(name="A", joints=(0.5,) * 7),
                           Waypoint(name="B", joints=(0.5,) * 8, move="line", duration=1)))


def test_per_axis_views_of_a_cart_built_in_python():
    c = CartSpec(axes=("x", "y"), limits=((0, 2), (-0.4, 0.4)), max_velocity=(0.3, 0.2), max_acceleration=0.5)
    assert c.travel == ((0.0, 2.0), (-0.4, 0.4))
    assert c.velocity_limits == (0.3, 0.2) and c.acceleration_limits == (0.5, 0.5)
    one = CartSpec(limits=(0, 1))
    assert one.travel == ((0.0, 1.0),) and one.velocity_limits == (None,)


def test_program_built_in_python_has_a_placeholder_source():
    p = Program(version=1, robot=RobotSpec(model="ur10"), cart=CartSpec(limits=(0, 1)),
                singularity=SingularitySpec(radius=0.2), planner=PlannerSpec(step=0.1),
                waypoints=(Waypoint(name="A", joints=(0.5,) * 7),
                           Waypoint(name="B", joints=(0.5,) * 7, move="line", duration=2),
                           Waypoint(name="C", joints=(0.5,) * 7, move="line", duration=3)))
    assert p.times == (0.0, 2.0, 5.0)
    assert p.display_name == p.path.stem == "<memory>"
    assert p.source.locate(("waypoints", 1)) == (0, 0)
    assert p.warnings == () and p.units.is_si


def test_source_map_falls_back_to_nearest_parent():
    sm = SourceMap(Path("x.yaml"), {(): (1, 1), ("cart",): (10, 3), ("cart", "limits"): (10, 11)},
                   {("cart",): (9, 1), ("cart", "limits"): (10, 3)})
    assert sm.locate(("cart", "limits")) == (10, 11)
    assert sm.locate(("cart", "limits"), key=True) == (10, 3)
    assert sm.locate(("cart", "limits", 5)) == (10, 3)
    assert sm.locate(("cart", "max_velocity")) == (9, 1)
    assert sm.locate(("planner", "step")) == (1, 1)
    assert str(sm.problem(("cart", "limits", 0), "bad", "good")) == "x.yaml:10:3: cart.limits[0]: bad (good)"


def test_the_schema_needs_neither_pinocchio_nor_numpy():
    import subprocess
    import sys

    code = ("import sys; import cobotplan.program; "
            "bad = sorted(m for m in sys.modules if m.split('.')[0] in ('pinocchio', 'numpy')); print(bad)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, check=True)
    assert out.stdout.strip() == "[]"


# -- checks against the robot model that accept ---------------------------------------------


def test_robot_for_builds_the_model(ur10):
    assert ur10.joint_names[0] == "shoulder_pan_joint"
    assert len(ur10.joint_names) == 6


def test_base_program_fits_the_robot(tmp_path, ur10):
    check_against_robot(load_program(write(tmp_path, BASE)), ur10)


def test_matching_pose_is_accepted(tmp_path, ur10):
    text = edit("    move: line", f"    pose: {floats(fk_pose(ur10, P2))}\n    move: line")
    text = edit("    joints: [0.50", f"    pose: {floats(fk_pose(ur10, P1))}\n    joints: [0.50", text)
    p = load_program(write(tmp_path, text))
    assert p.waypoints[0].pose is not None
    check_against_robot(p, ur10)


def test_pose_within_tolerance_is_accepted(tmp_path, ur10):
    pose = fk_pose(ur10, P2)
    pose[0] += 0.9e-3
    pose[3] += 0.9e-3
    p = load_program(write(tmp_path, edit("    move: line", f"    pose: {floats(pose)}\n    move: line")))
    check_against_robot(p, ur10)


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
