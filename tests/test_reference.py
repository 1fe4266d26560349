"""The independent reference (tests/reference) held against computations of its own parts.

Kinematics against pinocchio, the admissible set against closed-form geometry, the law
against analytic bounds, the checker against trajectories broken on purpose, and the
verdicts against the examples in programs/ and against the six classes that held-out programs
found (tests/data/issue11/, written by ``python tools/generate_programs.py issue11``): feasible
with a proof trajectory that the reference's checker accepts, or refused for the stated reason,
and the numbers that make the class. Nothing here imports cobotplan.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from reference import law
from reference.admissible import CART_GRID, clearance, conditions, connected, region
from reference.checker import check
from reference.kinematics import BRANCHES, DH, dh_forward, make_arm, wrap
from reference.motion import segments, timing
from reference.program import Unsupported, read_program
from reference.verdict import follow, judge, sample_times

PROGRAMS = Path(__file__).resolve().parent.parent / "programs"
MOUNTS = [((0.0, 0.0, 0.0), (0.0, 0.0, 0.0)), ((0.1, -0.2, 1.5), (math.pi, 0.0, 0.4))]


# -- kinematics ------------------------------------------------------------------------------


@pytest.mark.parametrize("model", sorted(DH))
@pytest.mark.parametrize("mount", MOUNTS, ids=["upright", "hanging"])
def test_closed_form_ik_reproduces_every_configuration_once(model, mount):
    """Every random configuration is the solution of exactly one branch of its own FK pose,
    and every branch's solution has that pose (pinocchio's forward kinematics)."""
    arm = make_arm(model, *mount)
    rng = np.random.default_rng(1)
    q = np.column_stack([rng.uniform(-1, 1, 300), rng.uniform(-math.pi, math.pi, (300, 6))])
    poses = arm.forward_many(q)
    hits = np.zeros(len(q), int)
    for branch in BRANCHES:
        sol = arm.solve(poses, q[:, 0], branch)
        ok = sol.exists
        back = arm.forward_many(np.column_stack([q[ok, 0], sol.q[ok]]))
        assert np.abs(back - poses[ok]).max() < 1e-9
        same = np.zeros(len(q), bool)
        same[ok] = np.max(np.abs(wrap(sol.q[ok] - q[ok, 1:])), axis=1) < 1e-7
        hits += same
    assert np.all(hits == 1)


@pytest.mark.parametrize("model", sorted(DH))
def test_dh_table_is_the_urdf(model):
    """UR's published DH lengths reproduce example-robot-data's URDF (base_link = Rz(pi) DH base)."""
    arm = make_arm(model)
    rng = np.random.default_rng(2)
    for q in rng.uniform(-3, 3, (50, 6)):
        want = arm.forward(np.concatenate(([0.0], q)))
        got = np.diag([-1.0, -1.0, 1.0, 1.0]) @ dh_forward(q, DH[model])
        assert np.abs(want - got).max() < 1e-9


def test_ur3_is_not_the_ur5():
    """example-robot-data's "ur3" loader points at the UR5's file; the reference loads the UR3's."""
    q = np.array([0.0, 0.3, -1.2, 1.0, -1.4, 1.2, 0.5])
    assert np.linalg.norm(make_arm("ur3").forward(q)[:3, 3] - make_arm("ur5").forward(q)[:3, 3]) > 0.1
    assert abs(make_arm("ur3").model.jointPlacements[1].translation[2] - DH["ur3"][0]) < 1e-6


def test_branch_of_names_the_taught_configuration():
    arm = make_arm("ur10")
    q = np.array([0.5, -1.2, -1.6, 1.6, -1.57, -1.57, 0.0])
    s1, s5, s3 = arm.branch_of(q)
    assert s3 == np.sign(math.sin(q[3])) and s5 == np.sign(math.sin(q[5]))
    flipped = arm.solve(arm.forward(q)[None], q[:1], (-s1, s5, s3)).q[0]
    assert arm.branch_of(np.concatenate(([0.5], flipped)))[0] == -s1


# -- motion ------------------------------------------------------------------------------------


@pytest.mark.parametrize("law_name", ["linear", "quintic", "trapezoidal"])
def test_timing_laws(law_name):
    tau = np.linspace(0, 1, 100001)
    s = timing(law_name, tau)
    assert s[0] == 0.0 and abs(s[-1] - 1.0) < 1e-12 and np.all(np.diff(s) >= 0)
    speed = np.diff(s) / np.diff(tau)
    if law_name == "quintic":
        assert speed[0] < 1e-3 and speed[-1] < 1e-3
    if law_name == "trapezoidal":  # constant speed 1 / 0.8 between the 20 % ramps
        mid = (tau[1:] > 0.25) & (tau[1:] < 0.75)
        assert np.allclose(speed[mid], 1 / 0.8, atol=1e-6)


def test_arc_passes_through_its_via_and_keeps_its_radius():
    program = read_program(PROGRAMS / "ur5_arc.yaml")
    arm = make_arm(program.model)
    seg = segments(program, arm)[1]
    s = np.linspace(0, 1, 2001)
    p = seg.positions(s)
    assert np.linalg.norm(p[0] - seg.start[:3, 3]) < 1e-12 and np.linalg.norm(p[-1] - seg.end[:3, 3]) < 1e-9
    assert np.min(np.linalg.norm(p - seg.via, axis=1)) < 1e-3
    radii = np.linalg.norm(p - p.mean(axis=0), axis=1)
    assert np.ptp(np.linalg.norm(p - _centre(seg.start[:3, 3], seg.via, seg.end[:3, 3]), axis=1)) < 1e-9
    assert radii.max() > 0


def _centre(a, b, c):
    n = np.cross(b - a, c - a)
    m = np.array([2 * (b - a), 2 * (c - a), n])
    return np.linalg.solve(m, np.array([b @ b - a @ a, c @ c - a @ a, n @ a]))


def test_half_turn_has_two_geodesics_to_the_same_end():
    program = read_program(Path(__file__).parent / "data" / "issue11" / "exact_half_turn.yaml")
    arm = make_arm(program.model)
    seg = segments(program, arm)[0]
    assert seg.half_turn and seg.flips == (False, True)
    ends = [seg.rotations(np.array([1.0]), flip)[0] for flip in (False, True)]
    mids = [seg.rotations(np.array([0.5]), flip)[0] for flip in (False, True)]
    assert np.abs(ends[0] - ends[1]).max() < 1e-9 and np.abs(ends[0] - seg.end[:3, :3]).max() < 1e-9
    assert np.abs(mids[0] - mids[1]).max() > 1.0  # a quarter turn either way: opposite


# -- the admissible set ------------------------------------------------------------------------


def test_crossing_layer_is_the_papers_interval():
    """With the rail ignored, the forbidden cart interval is x_P -+ sqrt(r^2 - y_P^2) (paper eq. 6)."""
    program = read_program(PROGRAMS / "paper_ur10_line.yaml")
    arm = make_arm(program.model)
    seg = segments(program, arm)[0]
    times = np.linspace(0, seg.duration, 41)
    reg = region(program, arm, arm.branch_of(program.waypoints[0].joints), seg, times)
    for k, ivs in enumerate(reg.layers["crossing"]):
        x, y = reg.poses[k, 0, 3], reg.poses[k, 1, 3]
        if abs(y) >= program.clearance:
            assert len(ivs) == 1
        else:
            half = math.sqrt(program.clearance**2 - y * y)
            assert abs(ivs[0][1] - (x - half)) < 1e-12 and abs(ivs[1][0] - (x + half)) < 1e-12


def test_reach_hole_boundary_is_d4_from_the_axis():
    """A tool-down flange has its wrist centre straight above it, so the reach layer's boundary is
    where the flange is d4 from joint 1's axis (no IK at all inside): a closed-form circle."""
    program = read_program(Path(__file__).parent / "data" / "issue11" / "reach_hole.yaml")
    arm = make_arm(program.model)
    seg = segments(program, arm)[0]
    times = np.linspace(0, seg.duration, 21)
    reg = region(program, arm, arm.branch_of(program.waypoints[0].joints), seg, times)
    d4 = DH["ur3"][3]
    checked = 0
    for k, ivs in enumerate(reg.layers["reach"]):
        x, y = reg.poses[k, 0, 3] - arm.axis_xy[0], reg.poses[k, 1, 3] - arm.axis_xy[1]
        if abs(y) < d4:
            hole = (x - math.sqrt(d4 * d4 - y * y), x + math.sqrt(d4 * d4 - y * y))
            ends = ivs.ravel()
            inner = [e for e in ends if program.rail[0] < e < program.rail[1]]
            assert any(abs(e - hole[0]) < 1e-6 for e in inner) or any(abs(e - hole[1]) < 1e-6 for e in inner)
            checked += 1
    assert checked >= 5


def test_interval_ends_are_the_true_boundaries():
    """Just inside every refined end the point is admissible, just outside it is not."""
    program = read_program(PROGRAMS / "ur3_line.yaml")
    arm = make_arm(program.model)
    seg = segments(program, arm)[1]
    times = np.linspace(seg.t0, seg.t1, 31)
    branch = arm.branch_of(program.waypoints[1].joints)
    reg = region(program, arm, branch, seg, times)
    for k, ivs in enumerate(reg.final):
        for a, b in ivs:
            for x, inside in ((a + 1e-7, True), (b - 1e-7, True), (a - 1e-6, False), (b + 1e-6, False)):
                if program.rail[0] <= x <= program.rail[1] and not (x < a and a == program.rail[0]):
                    ok = conditions(program, arm, branch, reg.poses[k:k + 1], np.array([x]))["elbow"][0]
                    assert ok == inside, (k, a, b, x)


def test_grid_agrees_with_pointwise_evaluation():
    """The intervals hold exactly the grid points the conditions admit (brute force, no refinement)."""
    program = read_program(PROGRAMS / "ur10_tight_cart.yaml")
    arm = make_arm(program.model)
    seg = segments(program, arm)[0]
    times = np.linspace(seg.t0, seg.t1, 13)
    branch = arm.branch_of(program.waypoints[0].joints)
    reg = region(program, arm, branch, seg, times)
    xs = np.linspace(*program.rail, 501)
    for k in range(len(times)):
        ok = conditions(program, arm, branch, np.repeat(reg.poses[k:k + 1], len(xs), 0), xs)["elbow"]
        held = np.array([any(a - 1e-9 <= x <= b + 1e-9 for a, b in reg.final[k]) for x in xs])
        assert np.array_equal(ok, held)
    assert CART_GRID <= 0.002


def test_connected_follows_chains_of_overlapping_intervals():
    layer = [np.array([[0.0, 1.0]]), np.array([[0.0, 0.4], [0.6, 1.0]]), np.array([[0.7, 1.0]])]
    assert connected(layer, 0.2, 0.8)  # 0.2 -> [0.6, 1] overlaps [0, 1] -> 0.8
    assert not connected([np.array([[0.0, 0.4], [0.6, 1.0]])] * 3, 0.2, 0.8)


# -- the law -------------------------------------------------------------------------------------


def test_law_rest_to_rest_distance_matches_the_bang_bang_bound():
    """From rest to rest in T with |v| <= V, |a| <= A the cart covers at most V (T - V / A)."""
    t = np.linspace(0, 10, 1001)
    vmax, amax = 0.115, 0.1
    reach = vmax * (10 - vmax / amax)
    for distance, feasible in ((reach - 0.003, True), (reach + 0.003, False)):
        x = law.solve(t, np.full_like(t, -1.0), np.full_like(t, 3.0), {0: 0.0, 1000: distance}, vmax, amax,
                      (True, True))
        assert (x is not None) == feasible
        if x is not None:
            v = np.diff(x) / np.diff(t)
            assert np.abs(v).max() <= vmax * (1 + 1e-7) and np.abs(np.diff(v)).max() / 0.01 <= amax * (1 + 1e-6)


def test_law_keeps_speed_continuous_through_a_fixed_waypoint():
    """Without a limit the law is the least-peak-acceleration one: through (0, 0), (5, 0.5), (10, 0.6)
    the speed is continuous at t = 5."""
    t = np.linspace(0, 10, 201)
    x = law.solve(t, np.full_like(t, -1.0), np.full_like(t, 2.0), {0: 0.0, 100: 0.5, 200: 0.6},
                  continuity=(100,))
    v = np.diff(x) / np.diff(t)
    assert abs(v[100] - v[99]) <= law.CONTINUITY_ACCELERATION * 0.05 + 1e-9
    assert abs(v[100] - v[99]) < 0.01


def test_law_stays_in_its_channel():
    t = np.linspace(0, 4, 81)
    lo = np.where((t > 1) & (t < 3), 0.3, 0.0)
    x = law.solve(t, lo, np.full_like(t, 1.0), {0: 0.0, 80: 0.0})
    assert x is not None and np.all(x >= lo - 1e-9) and x.max() >= 0.3 - 1e-9


# -- the checker ---------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def tight_proof():
    program = read_program(PROGRAMS / "ur10_tight_cart.yaml")
    verdict = judge(program)
    assert verdict.feasible
    return program, verdict.proof


def test_checker_accepts_the_proof(tight_proof):
    program, proof = tight_proof
    assert check(program, proof.times, proof.joints).ok


def test_checker_rejects_broken_trajectories(tight_proof):
    program, proof = tight_proof
    t, q = proof.times, proof.joints
    k = len(t) // 3

    def kinds(joints, times=t, prog=program):
        return check(prog, times, joints).kinds()

    moved = q.copy()
    moved[-1, 1] += 1e-4
    assert "waypoint" in kinds(moved)
    bumped = q.copy()
    bumped[k, 0] += 0.01  # the cart moves, the arm does not follow: the flange leaves the path
    assert {"path", "continuity"} <= kinds(bumped)
    turned = q.copy()
    turned[k:, 2] += 2 * math.pi  # a whole turn of joint 2 between two rows
    assert "continuity" in kinds(turned)
    assert "cart-limits" in kinds(q, prog=dataclasses.replace(program, max_velocity=0.03))
    assert "cart-limits" in kinds(q, prog=dataclasses.replace(program, max_acceleration=0.01))
    assert "clearance" in kinds(q, prog=dataclasses.replace(program, radius=0.4))
    assert "rail" in kinds(q, prog=dataclasses.replace(program, rail=(0.48, 1.0)))
    assert "elbow" in kinds(q, prog=dataclasses.replace(program, elbow=1.4))  # |q3| reaches 2.1 rad


def test_checker_rejects_a_speed_jump_at_a_waypoint():
    program = read_program(PROGRAMS / "ur3_line.yaml")
    proof = judge(program).proof
    t, q = proof.times, proof.joints.copy()
    arm = make_arm(program.model)
    segs = segments(program, arm)
    # replace the cart law by the linear one of each segment (a speed jump at U2), arm followed
    rows, branch = [q[:1]], arm.branch_of(program.waypoints[0].joints)
    for j, seg in enumerate(segs):
        grid = t[(t >= seg.t0 - 1e-9) & (t <= seg.t1 + 1e-9)]
        x = np.linspace(program.waypoints[j].joints[0], program.waypoints[j + 1].joints[0], len(grid))
        joints = follow(arm, branch, seg, False, grid, x, rows[-1][-1, 1:])
        if joints is None:
            pytest.skip("the linear law loses the arm")
        rows.append(np.column_stack((x[1:], joints[1:])))
    result = check(program, t, np.vstack(rows))
    assert any("jumps" in f for f in result.failures), result.failures


# -- verdicts on the examples ----------------------------------------------------------------------

EXPECTED = {"infeasible_crossing": "crossing", "infeasible_endpoint_inside": "end-inside"}


@pytest.mark.parametrize("path", sorted(p for p in PROGRAMS.glob("*.yaml") if p.stem != "paper_ur10_line"),
                         ids=lambda p: p.stem)
def test_reference_on_the_examples(path):
    try:
        program = read_program(path)
    except Unsupported as exc:  # units, tools and e-series arms are tested against published data elsewhere
        pytest.skip(str(exc))
    verdict = judge(program)
    if path.stem in EXPECTED:
        assert not verdict.feasible and verdict.reason == EXPECTED[path.stem]
    else:
        assert verdict.feasible, (verdict.reason, verdict.notes)
        assert verdict.proof.check.ok and check(program, verdict.proof.times, verdict.proof.joints).ok
        assert verdict.proof.check.figures["min_clearance"] >= program.clearance


def test_cable_turn_both_sides_and_a_wrong_turn():
    """The cable turn is taught on the costlier side; the cheap side's end joints (one turn of
    joints 1 and 6 away) are feasible too; one turn of joint 1 alone is a winding."""
    program = read_program(PROGRAMS / "ur10_cable_turn.yaml")
    last = program.waypoints[-1]
    cheap = dataclasses.replace(last, joints=last.joints + 2 * math.pi * np.array([0, 1, 0, 0, 0, 0, 1]))
    only_one = dataclasses.replace(last, joints=last.joints + 2 * math.pi * np.array([0, 1, 0, 0, 0, 0, 0]))
    assert judge(dataclasses.replace(program, waypoints=(*program.waypoints[:-1], cheap))).feasible
    verdict = judge(dataclasses.replace(program, waypoints=(*program.waypoints[:-1], only_one)))
    assert not verdict.feasible and verdict.reason == "winding"


def test_unsupported_parts_are_refused(tmp_path):
    text = (PROGRAMS / "ur3_line.yaml").read_text().replace("version: 1", "version: 1\nunits: {length: mm}")
    path = tmp_path / "mm.yaml"
    path.write_text(text)
    with pytest.raises(Unsupported):
        read_program(path)


def test_sample_times_refine_the_format_rows():
    coarse = read_program(Path(__file__).parent / "data" / "issue11" / "apex_between_rows.yaml")
    grid = sample_times(coarse, 0, 0.05)
    assert np.max(np.diff(grid)) <= 0.05 + 1e-12
    assert all(np.min(np.abs(grid - r)) < 1e-9 for r in coarse.row_times())  # every row is a sample
    fine = read_program(PROGRAMS / "ur10_tight_cart.yaml")  # rows every 0.02 s: a grid of its own
    grid = sample_times(fine, 0, 0.05)
    assert len(grid) - 1 >= 40 and np.max(np.diff(grid)) <= 0.05 + 1e-12


def test_clearance_is_the_distance_to_the_moving_axis():
    arm = make_arm("ur10", (0.05, -0.1, 0.0))
    pose = np.eye(4)
    pose[:3, 3] = [1.0, 0.3, 0.2]
    assert abs(clearance(arm, pose[None], np.array([0.45]))[0] - math.hypot(0.5, 0.4)) < 1e-12


# -- the six classes that held-out programs found (tests/data/issue11/) -------------------------------------------


DATA = Path(__file__).resolve().parent / "data" / "issue11"


def feasible(program):
    verdict = judge(program)
    assert verdict.feasible, (verdict.reason, verdict.notes, [s.detail for s in verdict.segments])
    assert verdict.proof.check.ok and check(program, verdict.proof.times, verdict.proof.joints).ok
    return verdict.proof


def speeds_at_waypoints(program, proof):
    """Cart speed [m/s] just before and just after each interior waypoint of the proof."""
    t, x = proof.times, proof.joints[:, 0]
    out = []
    for tj in program.times[1:-1]:
        k = int(np.argmin(np.abs(t - tj)))
        out.append(((x[k] - x[k - 1]) / (t[k] - t[k - 1]), (x[k + 1] - x[k]) / (t[k + 1] - t[k])))
    return out


def test_reach_hole():
    """1. UR3 arc with r_C = 0.08 m below the inner reach hole: the cart that stays put loses the arm;
    one that backs away keeps the wrist centre beyond d4 and the flange beyond 0.11 m."""
    program = read_program(DATA / "reach_hole.yaml")
    d4 = DH["ur3"][3]
    assert program.clearance < d4
    arm = make_arm(program.model)
    seg = segments(program, arm)[0]
    t = np.linspace(0, seg.duration, 401)
    held = arm.solve(seg.poses(t), np.full(len(t), program.waypoints[0].joints[0]),
                     arm.branch_of(program.waypoints[0].joints))
    assert not held.exists.all()  # the cart held at its taught position: out of reach mid-arc
    proof = feasible(program)
    assert proof.check.figures["min_clearance"] > d4
    assert proof.check.figures["max_cart_speed"] <= program.max_velocity


def test_no_forced_stop():
    """2. Constant arm joints, 0.1 -> 0.6 -> 1.1 m in two linear 5 s lines, v <= 0.115, a <= 0.1:
    stopping at the middle waypoint does not fit; a law passing it at speed does."""
    program = read_program(DATA / "no_forced_stop.yaml")
    assert all(np.array_equal(w.joints[1:], program.waypoints[0].joints[1:]) for w in program.waypoints)
    t = np.linspace(0, 5, 501)
    stop = law.solve(t, np.full_like(t, -1.0), np.full_like(t, 2.0), {0: 0.1, 500: 0.6},
                     program.max_velocity, program.max_acceleration, (True, True))
    assert stop is None
    proof = feasible(program)
    (before, after), = speeds_at_waypoints(program, proof)
    assert min(before, after) > 0.08 and abs(after - before) < 0.01


def test_no_speed_jumps():
    """3. Three collinear linear-timed lines at the same flange speed, no acceleration limit: the
    per-segment linear laws would jump at each interior waypoint; the reference's law does not."""
    program = read_program(DATA / "no_speed_jumps.yaml")
    assert program.max_acceleration is None
    q0 = np.array([w.joints[0] for w in program.waypoints])
    linear = np.diff(q0) / np.array([w.duration for w in program.waypoints[1:]])
    assert np.min(np.abs(np.diff(linear))) >= 0.03
    proof = feasible(program)
    for before, after in speeds_at_waypoints(program, proof):
        assert abs(after - before) < 0.002


def test_apex_between_rows():
    """4. An arc with planner.step 1.8 s whose apex falls between rows: every row is within 0.2646 m
    of the plane through joint 1's axis, the apex 0.3 m. Feasible at r_C = 0.28 and 0.295, a
    crossing at 0.305: max_radius is 0.3 whatever the step."""
    program = read_program(DATA / "apex_between_rows.yaml")
    arm = make_arm(program.model)
    seg = segments(program, arm)[0]
    rows = seg.poses(program.row_times())
    assert len(rows) == 4 and np.max(np.abs(rows[:, 1, 3])) == pytest.approx(0.2646, abs=1e-4)
    assert abs(seg.poses(np.array([2.25]))[0, 1, 3]) == pytest.approx(0.3, abs=1e-9)
    feasible(program)
    feasible(dataclasses.replace(program, radius=0.295))
    verdict = judge(dataclasses.replace(program, radius=0.305))
    assert not verdict.feasible and verdict.reason == "crossing"


def test_exact_half_turn():
    """5. A rotation of exactly pi, wrist_3 taught from 0 to -pi: feasible along the -pi geodesic;
    the same program taught to +pi is feasible along the other one; a turn of pi - 0.1 taught the
    long way round is a winding."""
    program = read_program(DATA / "exact_half_turn.yaml")
    arm = make_arm(program.model)
    seg = segments(program, arm)[0]
    assert seg.half_turn
    proof = feasible(program)
    assert proof.joints[-1, 6] == pytest.approx(-math.pi, abs=1e-9)
    assert np.all(np.diff(proof.joints[:, 6]) <= 1e-12)  # wrist 3 turns one way, down to -pi
    last = program.waypoints[-1]
    for end, ok in ((math.pi, True), (-(2 * math.pi - (math.pi - 0.1)), False)):
        joints = last.joints.copy()
        joints[6] = end
        variant = dataclasses.replace(program, waypoints=(program.waypoints[0],
                                                          dataclasses.replace(last, joints=joints)))
        if ok:
            assert feasible(variant).joints[-1, 6] == pytest.approx(math.pi, abs=1e-9)
        else:
            short = dataclasses.replace(program, waypoints=(
                program.waypoints[0], dataclasses.replace(last, joints=np.concatenate((joints[:6], [math.pi - 0.1])))))
            assert judge(short).feasible  # the short way round is the motion law ...
            verdict = judge(variant)  # ... the long way is not
            assert not verdict.feasible and verdict.reason == "winding"


def test_margin_waypoint():
    """6. Radius 0.2 m, margin 0.03 m, waypoint B 0.215 m from the axis: end-inside (r_C + margin is
    what counts). The largest radius that passes with the margin unchanged is 0.185 m."""
    program = read_program(DATA / "margin_waypoint.yaml")
    arm = make_arm(program.model)
    b = program.waypoints[1]
    pose = arm.forward(b.joints)
    assert math.hypot(pose[0, 3] - b.joints[0], pose[1, 3]) == pytest.approx(0.215, abs=1e-6)
    verdict = judge(program)
    assert not verdict.feasible and verdict.reason == "end-inside"
    assert [s.reason for s in verdict.segments] == ["end-inside", "start-inside"]
    feasible(dataclasses.replace(program, radius=0.1845))
    assert judge(dataclasses.replace(program, radius=0.1855)).reason == "end-inside"
