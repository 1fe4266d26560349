"""`cobotplan check`: verdicts, max_radius and hints against an independent geometric computation."""

import json
import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from props import _joint1_origin, flange_world, robot_of
from typer.testing import CliRunner

from cobotplan.cli import app

runner = CliRunner()


def variant(paper_program: Path, tmp_path: Path, name: str, **changes) -> Path:
    """The paper program with some values changed (radius, limits, joints)."""
    data = yaml.safe_load(paper_program.read_text())
    if "radius" in changes:
        data["singularity"]["radius"] = changes["radius"]
    if "limits" in changes:
        data["cart"]["limits"] = changes["limits"]
    if "end_joints" in changes:
        data["waypoints"][1]["joints"] = changes["end_joints"]
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def geometry(program: Path) -> dict:
    """Independent figures: flange distances from the axis at the ends, max |y|, cart sides."""
    data = yaml.safe_load(program.read_text())
    robot = robot_of(data, program.parent)
    axis = robot.mount.act(_joint1_origin(robot))
    qa, qb = (np.array(w["joints"], float) for w in data["waypoints"])
    pa, pb = flange_world(robot, qa).translation, flange_world(robot, qb).translation
    s = np.linspace(0, 1, 2001)
    line = pa + s[:, None] * (pb - pa)
    rel_a = pa[:2] - [qa[0] + axis[0], axis[1]]
    rel_b = pb[:2] - [qb[0] + axis[0], axis[1]]
    d0, d1 = np.hypot(*rel_a), np.hypot(*rel_b)
    ymax = float(np.max(np.abs(line[:, 1] - axis[1])))
    opposite = np.sign(rel_a[0]) != np.sign(rel_b[0])
    return {"d0": d0, "d1": d1, "Y": ymax, "opposite": opposite,
            "max_radius": min(d0, d1, ymax) if opposite else min(d0, d1)}


def run_json(*paths):
    result = runner.invoke(app, ["check", *map(str, paths), "--json"])
    return result, json.loads(result.stdout)


@pytest.mark.parametrize("radius, reason", [(0.2, None), (0.305, "crossing"), (0.35, "start-inside")])
def test_verdicts_follow_the_geometry(paper_program, tmp_path, radius, reason):
    path = variant(paper_program, tmp_path, f"r{radius}", radius=radius)
    g = geometry(path)
    # the expected verdict from the paper's tests, computed here
    if radius >= g["d0"]:
        expected = "start-inside"
    elif radius >= g["d1"]:
        expected = "end-inside"
    elif g["opposite"] and radius > g["Y"]:
        expected = "crossing"
    else:
        expected = None
    assert expected == reason  # the parametrisation exercises each case
    result, doc = run_json(path)
    seg = doc["programs"][0]["segments"][0]
    assert seg["reason"] == expected
    assert seg["feasible"] is (expected is None)
    assert abs(seg["max_radius"] - g["max_radius"]) < 1e-3
    assert result.exit_code == (0 if expected is None else 1)
    if expected:
        assert seg["hints"], "an infeasible segment always gets hints"


def test_start_inside_hint_gives_cart_positions_that_clear_the_waypoint(paper_program, tmp_path):
    path = variant(paper_program, tmp_path, "inside", radius=0.35)
    _, doc = run_json(path)
    hint = doc["programs"][0]["segments"][0]["hints"][0]
    assert "'P1'" in hint
    bound = float(hint.split("q0 < ")[1].split(" m")[0])
    data = yaml.safe_load(path.read_text())
    robot = robot_of(data, path.parent)
    p = flange_world(robot, np.array(data["waypoints"][0]["joints"], float)).translation
    # a cart just below the bound puts the same flange position outside the cylinder
    for q0 in (bound - 1e-3, max(0.0, bound - 0.2)):
        assert math.hypot(p[0] - q0, p[1]) > 0.35
    assert math.hypot(p[0] - (bound + 1e-3), p[1]) < 0.35


def test_rail_blocked_on_the_imposed_side(paper_program, tmp_path):
    path = variant(paper_program, tmp_path, "rail", radius=0.25, limits=[0.5, 1.0])
    result, doc = run_json(path)
    seg = doc["programs"][0]["segments"][0]
    assert result.exit_code == 1 and seg["reason"] == "rail"
    assert "cart.limits[0] below" in seg["hints"][0]


def test_winding_taught_a_turn_away_is_reported(paper_program, tmp_path):
    end = [0.75, 1.235 - 2 * math.pi, -1.7272, 0.7, -1.0, 1.5951, -0.0311]
    path = variant(paper_program, tmp_path, "turn", end_joints=end)
    result, doc = run_json(path)
    seg = doc["programs"][0]["segments"][0]
    assert result.exit_code == 1 and seg["reason"] == "winding"
    assert "'P2'" in seg["hints"][0]


def test_cart_limits_reason_names_the_speed_needed(paper_program, tmp_path):
    data = yaml.safe_load(paper_program.read_text())
    data["cart"]["max_velocity"] = 1e-4
    path = tmp_path / "slow.yaml"
    path.write_text(yaml.safe_dump(data))
    result, doc = run_json(path)
    seg = doc["programs"][0]["segments"][0]
    assert result.exit_code == 1 and seg["reason"] == "cart-limits"
    assert "m/s" in seg["hints"][0]


def test_several_files_and_invalid_input(paper_program, tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("version: 2\n")
    result, doc = run_json(paper_program, bad)
    assert result.exit_code == 2
    assert [p["valid"] for p in doc["programs"]] == [True, False]
    assert doc["programs"][1]["errors"] and "bad.yaml" in doc["programs"][1]["errors"][0]
    assert doc["programs"][0]["feasible"] is True


def test_json_shape(paper_program):
    result, doc = run_json(paper_program)
    assert result.exit_code == 0
    program = doc["programs"][0]
    assert set(program) == {"path", "name", "valid", "errors", "feasible", "segments"}
    assert set(program["segments"][0]) == {"index", "from", "to", "feasible", "reason", "max_radius",
                                           "hints", "warnings"}
    assert program["segments"][0]["index"] == 1


def test_check_writes_nothing(paper_program, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert runner.invoke(app, ["check", str(paper_program)]).exit_code == 0
    assert list(tmp_path.iterdir()) == []


def test_arc_out_of_reach_is_reported(tmp_path):
    """An arc whose via lies 1.3 m up, beyond the UR5's reach from anywhere on the rail."""
    source = Path(__file__).resolve().parent.parent / "programs" / "ur5_arc.yaml"
    data = yaml.safe_load(source.read_text())
    data["waypoints"][2]["via"] = [0.6, 0.0, 1.3]
    path = tmp_path / "high.yaml"
    path.write_text(yaml.safe_dump(data))
    result, doc = run_json(path)
    segs = doc["programs"][0]["segments"]
    assert result.exit_code == 1
    assert segs[0]["feasible"] and segs[1]["reason"] == "reach"
    assert "'B'" in segs[1]["hints"][0] and "'C'" in segs[1]["hints"][0]


def test_joint_limits_are_reported(paper_program, tmp_path):
    """wrist_3 taught a turn up (6.252 rad, inside ±2π) is driven past 2π along the line."""
    data = yaml.safe_load(paper_program.read_text())
    for w in data["waypoints"]:
        w["joints"][6] += 2 * math.pi
    path = tmp_path / "limit.yaml"
    path.write_text(yaml.safe_dump(data))
    result, doc = run_json(path)
    seg = doc["programs"][0]["segments"][0]
    assert result.exit_code == 1 and seg["reason"] == "joint-limits"


def test_wrist_singularity_is_a_warning_not_a_failure(paper_program, tmp_path):
    """q5 = 0.03 rad at both waypoints: the wrist is near-singular along the line."""
    data = yaml.safe_load(paper_program.read_text())
    for w in data["waypoints"]:
        w["joints"][5] = 0.03
    path = tmp_path / "wrist.yaml"
    path.write_text(yaml.safe_dump(data))
    result, doc = run_json(path)
    seg = doc["programs"][0]["segments"][0]
    assert result.exit_code == 0 and seg["feasible"]
    warning = next(w for w in seg["warnings"] if w.startswith("wrist singularity"))
    assert "t = " in warning
    sigma = float(warning.rsplit(" ", 1)[1])
    assert 0 < sigma < 0.02


def test_elbow_singularity_is_named(paper_program, tmp_path):
    """q3 = -0.05 rad: the arm is nearly stretched, yet reaches the line from the moving cart.

    (At q3 = +0.05 rad it cannot: the line leaves the arm's reach between the waypoints, and
    the reason is ``reach``, as the independent reference in tests/reference also finds.)
    """
    data = yaml.safe_load(paper_program.read_text())
    for w in data["waypoints"]:
        w["joints"][3] = -0.05
    path = tmp_path / "elbow.yaml"
    path.write_text(yaml.safe_dump(data))
    _, doc = run_json(path)
    seg = doc["programs"][0]["segments"][0]
    assert seg["feasible"]
    warning = next(w for w in seg["warnings"] if w.startswith("elbow singularity"))
    assert 0 < float(warning.rsplit(" ", 1)[1]) < 0.002


# -- the arm's own reach: hints and warnings, against pinocchio's wrist centre ----------------

PROGRAMS = Path(__file__).resolve().parent.parent / "programs"


def wrist_centre_gap(program_path: Path, rows: np.ndarray) -> np.ndarray:
    """Per configuration (cart, q1..q6), the wrist centre's distance from joint 1's axis less d4 [m]:
    the wrist centre is the origin of pinocchio's ``wrist_3_link`` (axes 5 and 6 meet there), d4 the
    offset of joint 1's axis to the wrist's plane (the ``shoulder_pan`` to ``wrist_1`` y offsets)."""
    import pinocchio as pin

    data = yaml.safe_load(program_path.read_text())
    robot = robot_of(data, program_path.parent)
    model, pdata = robot.model, robot.model.createData()
    wrist = model.getFrameId("wrist_3_link")
    out = []
    for q in rows:
        pin.forwardKinematics(model, pdata, q[1:])
        pin.updateFramePlacements(model, pdata)
        w = pdata.oMf[wrist].translation  # in the arm's base; joint 1's axis is its z axis
        out.append(math.hypot(w[0], w[1]))
    # d4: at any configuration, the wrist centre's distance from joint 1's axis seen along the arm's plane
    pin.forwardKinematics(model, pdata, np.zeros(6))
    pin.updateFramePlacements(model, pdata)
    d4 = abs(float(pdata.oMf[wrist].translation[1]))
    return np.array(out) - d4


def test_the_shoulder_singularity_is_named_where_the_wrist_centre_nears_the_axis(tmp_path):
    """ur3_inner_reach keeps the wrist centre just beyond d4: check names the shoulder singularity,
    at a time where the planned rows (pinocchio's wrist centre) are within 1 cm of d4."""
    path = PROGRAMS / "ur3_inner_reach.yaml"
    _, doc = run_json(path)
    seg = doc["programs"][0]["segments"][0]
    warning = next(w for w in seg["warnings"] if w.startswith("shoulder singularity"))
    t = float(warning.split("t = ")[1].split(" s")[0])
    out = tmp_path / "rows.csv"
    assert runner.invoke(app, ["plan", str(path), "-o", str(out)]).exit_code == 0
    rows = np.loadtxt(out, delimiter=",", skiprows=1)
    k = int(np.argmin(np.abs(rows[:, 0] - t)))
    gap = wrist_centre_gap(path, rows[k:k + 1, 1:])[0]
    assert 0.0 < gap < 0.01


def test_a_reach_failure_names_the_cart_positions_off_the_rail(tmp_path):
    """ur5_elbow_stretch with its via 5 cm farther out and the rail cut at 0.31 m: out of reach on the
    rail. The hint's cart interval is off the rail, and there the closed-form IK in the taught
    configuration exists (the solver's own branch at the hint's time)."""
    from cobotplan.cart.arm import branch_of
    from cobotplan.plan import prepare
    from cobotplan.program import load_program
    from cobotplan.robot.model import base_targets

    data = yaml.safe_load((PROGRAMS / "ur5_elbow_stretch.yaml").read_text())
    data["singularity"].pop("elbow")
    data["waypoints"][1]["via"][0] += 0.05
    data["cart"]["limits"] = [0.0, 0.31]
    path = tmp_path / "far.yaml"
    path.write_text(yaml.safe_dump(data))
    _, doc = run_json(path)
    seg = doc["programs"][0]["segments"][0]
    assert seg["reason"] == "reach"
    hint = seg["hints"][0]
    t = float(hint.split("at t = ")[1].split(" s")[0])
    lo, hi = (float(v) for v in hint.split("with the cart at [")[1].split("]")[0].split(", "))
    assert 0.31 <= lo < hi
    robot, motions = prepare(load_program(path))
    motion = motions[0]
    branch = int(branch_of(robot.analytic, motion.arm_start))
    positions, rotations = motion.pose_at(np.array([t, t]))
    inside = robot.analytic.solve(base_targets(robot, positions, rotations, np.array([lo + 1e-3, hi - 1e-3])))
    assert np.isfinite(inside[:, branch]).all()
    outside = robot.analytic.solve(base_targets(robot, positions[:1], rotations[:1], np.array([lo - 0.02])))
    assert not np.isfinite(outside[:, branch]).all()  # short of the interval the arm does not reach


def test_a_crossing_s_only_hint_reads_as_a_sentence(tmp_path):
    """The apex arc at r_C = 0.305 is a crossing with no re-teach on either side within the rail: its
    only hint, to shrink the radius, starts with its verb (after other hints it reads "or shrink")."""
    data = yaml.safe_load((Path(__file__).parent / "data" / "issue11" / "apex_between_rows.yaml").read_text())
    data["singularity"]["radius"] = 0.305
    path = tmp_path / "apex.yaml"
    path.write_text(yaml.safe_dump(data))
    _, doc = run_json(path)
    seg = doc["programs"][0]["segments"][0]
    assert seg["reason"] == "crossing"
    assert seg["hints"][0].startswith("shrink singularity.radius below ")


@pytest.mark.parametrize("name", ["paper_ur10_line.yaml", "infeasible_crossing.yaml", "ur10_multi_segment.yaml",
                                  "infeasible_endpoint_inside.yaml"])
def test_check_s_verdict_from_the_report_s_corridor_plan_is_check_file_s(name):
    from cobotplan.check import check_file, check_plan
    from cobotplan.plan import plan_program
    from cobotplan.program import load_program

    plan = plan_program(load_program(PROGRAMS / name))
    assert plan.method == "corridor"
    assert check_plan(plan, PROGRAMS / name) == check_file(PROGRAMS / name)


def test_check_plan_refuses_a_plan_of_another_method():
    from cobotplan.check import check_plan
    from cobotplan.plan import plan_program
    from cobotplan.program import load_program

    plan = plan_program(load_program(PROGRAMS / "paper_ur10_line.yaml"), "linear")
    with pytest.raises(ValueError, match="check needs a corridor plan at the planner's grid, got linear"):
        check_plan(plan)


MM_DEG = Path(__file__).resolve().parent.parent / "programs" / "ur10e_tool_mm_deg.yaml"


def _mm_deg_variant(tmp_path: Path, old: str, new: str) -> Path:
    text = MM_DEG.read_text()
    assert old in text
    path = tmp_path / f"mm_deg_{len(list(tmp_path.iterdir()))}.yaml"
    path.write_text(text.replace(old, new))
    return path


def test_hints_quote_the_program_s_own_units_and_the_values_they_quote_pass(tmp_path):
    """A program in mm and deg gets its hints in mm and deg (the contract: messages quote values as the
    program writes them); the radius and the band a hint quotes, written back into the program, pass."""
    inside = _mm_deg_variant(tmp_path, "  radius: 200\n", "  radius: 400\n")
    _, doc = run_json(inside)
    hints = doc["programs"][0]["segments"][0]["hints"]
    assert hints[0].startswith("re-teach waypoint 'A' with the cart at q0 < ")
    assert "within the rail [0, 1500] mm" in hints[0]
    cart = float(hints[0].split("q0 < ")[1].split(" mm")[0])
    assert 100 < cart < 1500  # millimetres, not metres
    radius = hints[-1].removeprefix("or shrink singularity.radius below ")
    assert radius.endswith(" mm")
    shrunk = _mm_deg_variant(tmp_path, "  radius: 200\n", f"  radius: {radius.split()[0]}\n")
    _, doc = run_json(shrunk)
    assert doc["programs"][0]["segments"][0]["feasible"], doc
    band = _mm_deg_variant(tmp_path, "  radius: 200\n", "  radius: 200\n  wrist: 89.9\n")
    _, doc = run_json(band)
    hint = next(h for s in doc["programs"][0]["segments"] for h in s["hints"] if "singularity.wrist" in h)
    largest, was = hint.removeprefix("or set singularity.wrist to at most ").split(" (from ")
    assert was == "89.9 deg)" and largest.endswith(" deg")
    assert 10 < float(largest.split()[0]) < 89.9  # degrees, not radians
    passing = _mm_deg_variant(tmp_path, "  radius: 200\n", f"  radius: 200\n  wrist: {largest.split()[0]}\n")
    _, doc = run_json(passing)
    assert all(s["feasible"] for s in doc["programs"][0]["segments"]), doc


def test_a_two_axis_hint_writes_the_travel_box_whole():
    path = Path(__file__).resolve().parent / "data" / "two_axes" / "overtake_crossing.yaml"
    _, doc = run_json(path)
    hints = [h for s in doc["programs"][0]["segments"] for h in s["hints"] if "widen cart.limits" in h]
    assert hints and all("(now the travel [0, 2] x [-0.01, 0.01] m)" in h for h in hints), hints


@pytest.mark.parametrize("where", ["global", "command"])
def test_quiet_check_prints_the_findings_alone(where):
    """-q prints only errors and findings: a line per refused segment with its finding, nothing for a
    feasible program, and the exit codes of the verdicts."""
    from cobotplan.check import check_file

    programs = Path(__file__).resolve().parent.parent / "programs"
    refused, feasible = programs / "infeasible_crossing.yaml", programs / "paper_ur10_line.yaml"
    args = ["-q", "check"] if where == "global" else ["check", "-q"]
    result = runner.invoke(app, [*args, str(refused), str(feasible)])
    assert result.exit_code == 1
    expected = [f"failed: {refused}: segment {s.index} ({s.start} -> {s.end}): {s.detail}"
                for s in check_file(refused).segments if not s.feasible]
    assert len(expected) == 1 and "crossing:" in expected[0]
    assert result.output.splitlines() == expected
    alone = runner.invoke(app, [*args, str(feasible)])
    assert alone.exit_code == 0 and alone.output == ""


def test_a_hint_does_not_trade_one_segment_s_refusal_for_another_s():
    """tight_y: every segment is refused on cart-limits. A y speed limit of 2327 mm/s gives segment 1 a law but
    refuses segment 2 as a winding: it is no value to quote; an x limit of 399.7 mm/s plans them all."""
    from cobotplan.cart import SegmentLaw
    from cobotplan.check import _law, _passes
    from cobotplan.findings import Reason
    from cobotplan.plan import plan_program
    from cobotplan.program import load_program

    plan = plan_program(load_program(Path(__file__).resolve().parent / "data" / "two_axes" / "tight_y.yaml"))
    assert [s.reason for s in plan.segments] == [Reason.CART_LIMITS] * 3
    traded = _law(plan, velocity_limits=(0.3, 2.327))
    assert isinstance(traded.segments[0], SegmentLaw) and traded.segments[1].reason == Reason.WINDING
    assert not _passes(plan, 0, velocity_limits=(0.3, 2.327))
    assert all(_passes(plan, j, velocity_limits=(0.3997, 0.2)) for j in range(3))
    assert _law(plan, velocity_limits=(0.3997, 0.2)).ok
