"""The six classes that held-out programs found, one small named program each (tests/data/issue11/).

What the independent reference finds on each program is in test_reference.py. Here cobotplan is
held against the same classes, as a user would run it (the CLI in-process), on those programs
and on a second one where useful (the hanging variants in tests/data/issue11/, and variants
written here by editing the YAML), every figure measured independently from the CSV
(tests/props.py, pinocchio) or from the YAML.

The programs are written by ``python tools/generate_programs.py issue11``.
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest
import yaml
from props import check_trajectory, flange_world, read_csv, robot_of
from reference.kinematics import DH, make_arm
from reference.motion import segments
from reference.program import read_program
from test_pipeline_programs import REACH_MARGIN, wrist_centres
from typer.testing import CliRunner

from cobotplan.cli import app

DATA = Path(__file__).resolve().parent / "data" / "issue11"


# -- what cobotplan does on each class ----------------------------------------------------

runner = CliRunner()
ACC_TOLERANCE = 1e-6  # m/s^2, solver slack on the cart's acceleration limit
#: Of a quantity sampled every row, the most its row-to-row change may differ at a waypoint row from its
#: neighbouring rows' changes for it to count as continuous there [m/s or rad/s] (step 0.02 s).
CONTINUITY = 1e-3


def invoke(*args: str):
    result = runner.invoke(app, list(args))
    assert result.exception is None or isinstance(result.exception, SystemExit), (
        f"{type(result.exception).__name__}: {result.exception}\n{result.output}")
    return result


def plan(path: Path, out: Path):
    result = invoke("plan", str(path), "-o", str(out))
    assert result.exit_code == 0, result.output
    check_trajectory(path, out)
    return result


def check_json(path: Path) -> dict:
    """``cobotplan check --json`` on one program: its document."""
    result = invoke("check", str(path), "--json")
    assert result.exit_code in (0, 1), result.output
    (doc,) = json.loads(result.stdout)["programs"]
    return doc


def variant(path: Path, folder: Path, name: str, edit) -> Path:
    """The program at ``path`` with ``edit(doc)`` applied, written to ``folder``."""
    doc = yaml.safe_load(path.read_text())
    edit(doc)
    out = folder / f"{name}.yaml"
    out.write_text(yaml.safe_dump(doc, sort_keys=False))
    return out


def waypoint_rows(doc: dict, t: np.ndarray) -> list[int]:
    """Row index of each waypoint time."""
    times = np.concatenate(([0.0], np.cumsum([w["duration"] for w in doc["waypoints"][1:]])))
    rows = [int(np.argmin(np.abs(t - tj))) for tj in times]
    assert np.allclose(t[rows], times, atol=1e-9)
    return rows


def jumps(t: np.ndarray, q: np.ndarray, k: int) -> np.ndarray:
    """At row k, per column: how much the row-to-row speed change there exceeds its neighbours' mean, [m/s or
    rad/s]; a speed that is continuous at row k gives about 0, a jump gives its size."""
    v = np.diff(q, axis=0) / np.diff(t)[:, None]
    dv = np.diff(v, axis=0)  # dv[k - 1]: the change at row k
    return dv[k - 1] - 0.5 * (dv[k - 2] + dv[k])


@pytest.mark.parametrize("name", ["reach_hole", "reach_hole_hanging"])
def test_cobotplan_keeps_the_wrist_centre_out_of_the_reach_hole(name, tmp_path):
    """r_C + margin below d4: cobotplan plans, on the taught path, and every row keeps the wrist centre
    d4 + 1 mm from joint 1's axis, by pinocchio's forward kinematics of the CSV's joints."""
    path = DATA / f"{name}.yaml"
    program = read_program(path)
    d4 = DH["ur3"][3]
    assert program.model == "ur3" and program.clearance < d4
    out = tmp_path / f"{name}.csv"
    plan(path, out)
    wrist, flange = wrist_centres(path, out)
    assert wrist.min() >= d4 + REACH_MARGIN - 1e-6, wrist.min() - d4
    assert flange.min() > program.clearance
    # the cart moved for it: with the cart held at its taught position the arm loses the arc
    arm = make_arm(program.model, program.mount_xyz, program.mount_rpy)
    seg = segments(program, arm)[0]
    t = np.linspace(0, seg.duration, 401)
    held = arm.solve(seg.poses(t), np.full(len(t), program.waypoints[0].joints[0]),
                     arm.branch_of(program.waypoints[0].joints))
    assert not held.exists.all()


@pytest.mark.parametrize("name", ["no_forced_stop", "no_forced_stop_hanging"])
def test_cobotplan_passes_interior_waypoints_at_speed(name, tmp_path):
    """Constant arm joints, linear-timed lines and an acceleration limit: cobotplan plans, passes every
    interior waypoint at speed (at least half the slower neighbouring segment's average), keeps |a| within
    max_acceleration everywhere, across the waypoints included, and rests only at the program's ends."""
    path = DATA / f"{name}.yaml"
    doc = yaml.safe_load(path.read_text())
    vmax, amax = doc["cart"]["max_velocity"], doc["cart"]["max_acceleration"]
    out = tmp_path / f"{name}.csv"
    plan(path, out)  # checks max_velocity on every interval
    _, rows = read_csv(out)
    t, x = rows[:, 0], rows[:, 1]
    v = np.diff(x) / np.diff(t)
    a = np.diff(v) / np.diff(t)[1:]
    assert np.abs(v).max() <= vmax * (1 + 1e-6) and np.abs(a).max() <= amax + ACC_TOLERANCE
    dt = t[1] - t[0]
    assert max(abs(v[0]), abs(v[-1])) <= (amax + ACC_TOLERANCE) * dt  # from rest, to rest
    assert np.all(v > 0)  # and never at rest in between
    wps = doc["waypoints"]
    average = [(b["joints"][0] - a_["joints"][0]) / b["duration"] for a_, b in zip(wps, wps[1:])]
    for j, k in enumerate(waypoint_rows(doc, t)[1:-1]):
        slower = min(average[j], average[j + 1])
        assert slower > 0 and min(v[k - 1], v[k]) >= 0.5 * slower, (wps[j + 1]["name"], v[k - 1], v[k])


def test_cobotplan_keeps_speeds_continuous_on_collinear_lines(tmp_path):
    """Three collinear linear-timed lines at the same flange speed, no acceleration limit: the cart's speed
    and every arm joint's are continuous at the interior waypoints (the change there is the neighbouring
    rows'), where per-segment linear cart laws would jump 0.0375 and 0.05 m/s; no warning names them."""
    path = DATA / "no_speed_jumps.yaml"
    doc = yaml.safe_load(path.read_text())
    out = tmp_path / "jumps.csv"
    result = plan(path, out)
    _, rows = read_csv(out)
    t, q = rows[:, 0], rows[:, 1:]
    q0 = np.array([w["joints"][0] for w in doc["waypoints"]])
    linear = np.diff(q0) / np.array([w["duration"] for w in doc["waypoints"][1:]])
    np.testing.assert_allclose(np.abs(np.diff(linear)), [0.0375, 0.05], atol=1e-9)
    for k in waypoint_rows(doc, t)[1:-1]:
        assert np.abs(jumps(t, q, k)).max() <= CONTINUITY, (t[k], jumps(t, q, k))
    for w in doc["waypoints"][1:-1]:
        assert f"at waypoint {w['name']} " not in result.output, result.output


def test_cobotplan_names_the_jump_the_flange_makes(tmp_path):
    """The same lines with the middle one slowed (5 s instead of 4: 0.04 m/s instead of 0.05): the flange's
    own timing now jumps at L1 and L2. The cart's speed stays continuous; the arm takes the jump, and the
    warning gives it: the joint it names jumps by the warned rad/s in the CSV."""
    path = variant(DATA / "no_speed_jumps.yaml", tmp_path, "corner",
                   lambda doc: doc["waypoints"][2].update(duration=5.0))
    doc = yaml.safe_load(path.read_text())
    out = tmp_path / "corner.csv"
    result = plan(path, out)
    header, rows = read_csv(out)
    t, q = rows[:, 0], rows[:, 1:]
    for w, k in zip(doc["waypoints"][1:-1], waypoint_rows(doc, t)[1:-1]):
        found = re.search(rf"at waypoint {w['name']} \(t = {t[k]:g} s\) the taught timing makes the flange's "
                          r"velocity jump: (\w+) changes speed by ([0-9.]+) rad/s in no time", result.output)
        assert found, result.output
        joint, size = found.group(1), float(found.group(2))
        jump = jumps(t, q, k)
        assert abs(jump[0]) <= CONTINUITY, "the cart's speed is continuous"
        measured = abs(jump[header.index(joint) - 1])
        assert measured == pytest.approx(size, rel=0.05, abs=5e-4), (joint, measured, size)
        assert measured == pytest.approx(np.abs(jump[1:]).max(), rel=1e-6)  # it names the largest
        assert size > 10 * CONTINUITY


def test_cobotplan_max_radius_and_verdict_do_not_depend_on_the_step(tmp_path):
    """The arc whose apex falls between rows, checked at planner.step 0.02, 0.5 and 1.8 s: max_radius is
    the apex's distance from the plane through joint 1's axis (0.3 m, from the via) within 1 mm at every
    step, and the verdicts at r_C = 0.28 (feasible) and 0.305 (crossing) are the same at every step."""
    path = DATA / "apex_between_rows.yaml"
    doc = yaml.safe_load(path.read_text())
    apex = abs(doc["waypoints"][1]["via"][1])  # the arc is symmetric about its via; the axis is at y = 0
    assert apex == pytest.approx(0.3, abs=1e-12)
    radii = []
    for step in (0.02, 0.5, 1.8):
        for radius, feasible in ((0.28, True), (0.305, False)):
            def edit(d, step=step, radius=radius):
                d["planner"]["step"], d["singularity"]["radius"] = step, radius
            (seg,) = check_json(variant(path, tmp_path, f"apex-{step}-{radius}", edit))["segments"]
            assert seg["feasible"] is feasible and seg["reason"] == (None if feasible else "crossing"), seg
            radii.append(seg["max_radius"])
    assert max(radii) - min(radii) <= 1e-3 and abs(np.mean(radii) - apex) <= 1e-3, radii
    plan(path, tmp_path / "apex.csv")  # step 1.8 s, r_C = 0.28 m: plans


@pytest.mark.parametrize("end", [-math.pi, math.pi])
def test_cobotplan_follows_the_taught_half_turn(end, tmp_path):
    """A rotation of exactly pi, wrist_3 taught from 0 to -pi (and to +pi): cobotplan plans, turns wrist_3
    one way only, and arrives at the taught joints (check_trajectory: within 1e-6 at every waypoint)."""
    def edit(doc):
        doc["waypoints"][1]["joints"][6] = end

    path = variant(DATA / "exact_half_turn.yaml", tmp_path, "half", edit)
    out = tmp_path / "half.csv"
    plan(path, out)
    _, rows = read_csv(out)
    wrist3 = rows[:, 7]
    assert wrist3[0] == 0.0 and wrist3[-1] == pytest.approx(end, abs=1e-9)
    assert np.all(np.sign(end) * np.diff(wrist3) >= -1e-12)
    assert np.abs(rows[:, 1:7] - rows[0, 1:7]).max() <= 1e-6  # only wrist_3 moves


def test_cobotplan_max_radius_keeps_the_margin(tmp_path):
    """Radius 0.2 m, margin 0.03 m, waypoint B 0.215 m from the axis: end-inside and start-inside with the
    exact message; max_radius is |B| - margin = 0.185 m, the largest singularity.radius that passes with
    the margin unchanged (bisection with cobotplan check confirms it within 1 mm); the hint says below it."""
    path = DATA / "margin_waypoint.yaml"
    doc = yaml.safe_load(path.read_text())
    margin = doc["singularity"]["margin"]
    robot = robot_of(doc, path.parent)
    b = np.array(doc["waypoints"][1]["joints"])
    distance = float(np.hypot(*(flange_world(robot, b).translation[:2] - [b[0], 0.0])))
    assert distance == pytest.approx(0.215, abs=1e-6)
    result = invoke("plan", str(path), "-o", str(tmp_path / "never.csv"))
    assert result.exit_code == 1 and not (tmp_path / "never.csv").exists()
    for label, where in (("segment 1 (A -> B): end-inside", "last"), ("segment 2 (B -> C): start-inside", "first")):
        assert (f"failed: {label}: the flange at the segment's {where} waypoint is {distance:.4f} m from joint 1's "
                f"axis (needs more than {doc['singularity']['radius'] + margin:.4f} m)") in result.output
    segs = check_json(path)["segments"]
    assert [s["reason"] for s in segs] == ["end-inside", "start-inside"]
    for s in segs:
        assert s["max_radius"] == pytest.approx(distance - margin, abs=1e-6)
        # the hint quotes the planner's own boundary, which keeps a hair more than the geometry's for the
        # motion between samples: at most max_radius, and it passes (below)
        (shrink,) = [h for h in s["hints"] if "singularity.radius" in h]
        quoted = float(shrink.removeprefix("or shrink singularity.radius below ").removesuffix(" m"))
        assert s["max_radius"] - 1e-3 <= quoted <= s["max_radius"]
    passing = check_json(variant(path, tmp_path, "quoted", lambda d: d["singularity"].update(radius=quoted)))
    assert passing["feasible"], passing
    lo, hi = 0.1, doc["singularity"]["radius"]
    while hi - lo > 2e-4:
        mid = 0.5 * (lo + hi)
        ok = check_json(variant(path, tmp_path, "bisect", lambda d, r=mid: d["singularity"].update(radius=r)))
        lo, hi = (mid, hi) if ok["feasible"] else (lo, mid)
    assert abs(lo - segs[0]["max_radius"]) <= 1e-3 and abs(hi - segs[0]["max_radius"]) <= 1e-3, (lo, hi)
