"""The seeded program generator (tools/generate_programs.py) against the reference.

Every generated program is judged by the reference (tests/reference); its verdict must
be the one the program was built for: feasible programs come with a witness law that the
reference's checker accepted at generation, and the reference must find a law of its own
(whose proof the checker accepts); infeasible ones must be refused for the reason of their
construction. How many programs per kind: ``COBOTPLAN_REFERENCE_PER_KIND`` (see the
README's test section). Nothing here imports cobotplan.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from reference import law, suite
from reference.kinematics import make_arm
from reference.motion import segments
from reference.verdict import judge

gp = suite.generate_programs  # tools/generate_programs.py

ROOT = Path(__file__).resolve().parent.parent
NAMES = [g.name for g in suite.generated()]


def _by_name(name: str) -> gp.Generated:
    return next(g for g in suite.generated() if g.name == name)


def _kind(kind: str) -> list[gp.Generated]:
    return [g for g in suite.generated() if g.kind == kind]


def test_every_kind_feasible_and_infeasible():
    for kind in gp.KINDS:
        programs = _kind(kind)
        assert len(programs) == suite.per_kind()
        assert sum(g.feasible for g in programs) == (suite.per_kind() + 1) // 2
        assert {g.reason for g in programs if not g.feasible} <= set(
            ("reach", "cart-limits", "crossing", "winding", "end-inside", "wrist", "elbow"))


def test_bands_cover_every_arm_upright_and_hanging():
    seen = {(k, yaml.safe_load(g.text)["robot"]["model"], "mount" in yaml.safe_load(g.text)["robot"])
            for k in ("wrist", "elbow") for g in (gp.generate(k, i) for i in range(40))}
    for kind in ("wrist", "elbow"):
        for model in ("ur3", "ur5", "ur10"):
            for hanging in (False, True):
                assert (kind, model, hanging) in seen


def test_generation_is_deterministic():
    for kind in gp.KINDS:
        assert gp.generate(kind, 3).text == gp.generate(kind, 3).text
        assert gp.generate(kind, 3, seed=1).text != gp.generate(kind, 3).text


@pytest.mark.parametrize("name", NAMES)
def test_generated_program_follows_the_format(name):
    doc = yaml.safe_load(_by_name(name).text)
    assert doc["version"] == 1 and set(doc) <= {"version", "name", "robot", "cart", "singularity", "planner",
                                                "waypoints"}
    program = suite.program(name)
    arm = make_arm(program.model, program.mount_xyz, program.mount_rpy)
    wps = doc["waypoints"]
    assert len(wps) >= 2 and not set(wps[0]) & {"move", "duration", "timing", "via"}
    for w in wps[1:]:
        assert w["move"] in ("line", "arc") and w["duration"] > 0 and (w["move"] == "arc") == ("via" in w)
    lo, hi = doc["cart"]["limits"]
    for w in program.waypoints:
        assert lo <= w.joints[0] <= hi
        assert np.all(w.joints[1:] >= arm.lower) and np.all(w.joints[1:] <= arm.upper)


@pytest.mark.parametrize("name", NAMES)
def test_reference_agrees_with_the_construction(name):
    g = _by_name(name)
    verdict = suite.verdict(name)
    assert verdict.feasible == g.feasible, (verdict.reason, verdict.notes, [s.detail for s in verdict.segments])
    if g.feasible:
        assert verdict.proof.check.ok, verdict.proof.check.failures
        assert verdict.proof.check.figures["min_clearance"] >= suite.program(name).clearance
    else:
        assert verdict.reason == g.reason, [s.detail for s in verdict.segments]


def test_coarse_arcs_hide_their_apex_between_rows():
    """At every row of the format's grid the flange is within r_C + margin of the plane through
    joint 1's axis (a judge of rows alone sees a crossing), but not at the apex."""
    for g in _kind("coarse-arc"):
        program = suite.program(g.name)
        arm = make_arm(program.model, program.mount_xyz, program.mount_rpy)
        seg = segments(program, arm)[0]
        rows = seg.poses(program.row_times())
        assert np.all(np.abs(rows[:, 1, 3] - arm.axis_xy[1]) < program.clearance)
        apex = seg.poses(np.array([seg.duration / 2]))[0]
        assert abs(apex[1, 3] - arm.axis_xy[1]) == pytest.approx(g.extra["rho"], abs=1e-9)
        assert (g.extra["rho"] > program.clearance) == g.feasible


def test_feasible_acceleration_programs_cannot_stop_at_their_waypoints():
    """A cart that stops at every waypoint would need more than the limits give: the law must pass
    an interior waypoint at speed."""
    for g in _kind("acceleration"):
        if not g.feasible:
            continue
        program = suite.program(g.name)
        stuck = []
        for a, b in zip(program.waypoints[:-1], program.waypoints[1:]):
            t = np.linspace(0, b.duration, 201)
            x = law.solve(t, np.full_like(t, -10.0), np.full_like(t, 10.0), {0: a.joints[0], 200: b.joints[0]},
                          program.max_velocity, program.max_acceleration, (True, True))
            stuck.append(x is None)
        assert any(stuck), g.name


def test_collinear_cart_is_not_linear_in_time():
    for g in _kind("collinear"):
        program = suite.program(g.name)
        speeds = [(b.joints[0] - a.joints[0]) / b.duration for a, b in zip(program.waypoints, program.waypoints[1:])]
        assert max(abs(np.diff(speeds))) > 1e-3
        flange = [make_arm(program.model, program.mount_xyz, program.mount_rpy).forward(w.joints)[:3, 3]
                  for w in program.waypoints]
        steps = np.diff(flange, axis=0)
        assert np.allclose(steps, steps[0], atol=1e-5)  # collinear, same length, same duration: same speed


def test_exact_half_turns_are_exact():
    exact = 0
    for g in _kind("half-turn"):
        program = suite.program(g.name)
        seg = segments(program, make_arm(program.model, program.mount_xyz, program.mount_rpy))[0]
        if g.feasible or "an exact half turn" in g.text:
            assert abs(np.linalg.norm(seg.rotation) - math.pi) < 1e-7
            assert seg.half_turn
            exact += 1
        else:  # a rotation of pi - eps taught the long way round
            assert not seg.half_turn
    assert exact >= (suite.per_kind() + 1) // 2


def test_margin_waypoint_decides():
    for g in _kind("margin"):
        program = suite.program(g.name)
        arm = make_arm(program.model, program.mount_xyz, program.mount_rpy)
        b = program.waypoints[1]
        pose = arm.forward(b.joints)
        d = math.hypot(pose[0, 3] - b.joints[0] - arm.axis_xy[0], pose[1, 3] - arm.axis_xy[1])
        assert program.radius < d and (d > program.clearance) == g.feasible
        assert g.extra["max_radius"] == pytest.approx(d - program.margin, abs=1e-5)


def test_wrist_band_rejects_the_proof_when_tightened():
    g = next(g for g in _kind("wrist") if g.feasible)
    program = suite.program(g.name)
    proof = suite.verdict(g.name).proof
    low = proof.check.figures["min_sin5"]
    from reference.checker import check

    assert check(program, proof.times, proof.joints).ok
    tight = dataclasses.replace(program, wrist=math.asin(min(1.0, low + 0.01)))
    assert "wrist" in check(tight, proof.times, proof.joints).kinds()
    taught = min(abs(math.sin(w.joints[5])) for w in program.waypoints)
    assert judge(dataclasses.replace(program, wrist=math.asin(taught) + 1e-3)).reason == "wrist"


def test_examples_in_programs_are_reproduced():
    """``tools/generate_programs.py programs`` writes programs/ as they are (up to the line naming the
    generator)."""
    def body(text):
        return [line for line in text.splitlines() if not line.startswith("# Generated by")]

    for spec in gp.example_specs():
        path = ROOT / "programs" / f"{spec.name}.yaml"
        assert body(gp.example_text(spec)) == body(path.read_text()), spec.name
