"""The planar cart law (cobotplan.cart.planar) on two cart axes; its spline rows are in test_cart_spline.py and
the free directions round the flange in test_cart_winding.py.

Every law is judged by properties computed here, independently of the planner: on a dense
grid the flange's distance from joint 1's axis (the axis moved by the carriage in x and y),
the travel box, each axis's speed (the law's own velocity) and acceleration (finite
differences of it), the taught carriage positions at the waypoints, and the arm's
closed-form IK of the taught branch along the law, unwrapped from the taught start: it must
exist at every row and end at the taught joints (joint 1 included, so the base went round
the flange the way the taught joints say).

The cost is checked against an independent reference: a dynamic programme over a grid of
carriage positions per time sample, with the lift of ρ's angle in its state (see
:func:`grid_dp`).
"""

from __future__ import annotations

import dataclasses
import math
import re
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from cobotplan.cart import CartProblem
from cobotplan.cart import corridor as one_axis
from cobotplan.cart.arm import branch_of
from cobotplan.cart.planar import solve
from cobotplan.findings import Finding, Reason
from cobotplan.motion import segment_motion
from cobotplan.robot import load_robot, mount_placement
from cobotplan.robot.model import Robot, base_targets
from cobotplan.robot.ur import wrap_angle

R_C = 0.2
#: Tool pointing straight down (world -z).
DOWN = pin.rpy.rpyToMatrix(math.pi, 0.0, 0.0)
#: A UR10 configuration with the tool down: its closed-form branch is the taught one.
REFERENCE_ARM = np.array([0.0, -1.6, 2.4, -2.37, -math.pi / 2, 0.0])
MOUNTS = {"upright": ([0.0, 0.0, 0.0], [0.0, 0.0, 0.0]), "inverted": ([0.0, 0.0, 1.0], [math.pi, 0.0, 0.0])}


def _robot(axes: int, mount: str = "upright") -> Robot:
    return load_robot("ur10", None, "tool0", mount_placement(*MOUNTS[mount]), axes=axes)


@pytest.fixture(scope="module")
def ur10() -> Robot:
    return _robot(2)


# -- the arm along a law, by its own closed-form IK --------------------------------------------------------


def branch_joints(robot: Robot, carts: np.ndarray, positions: np.ndarray, rotations: np.ndarray, q_start: np.ndarray,
                  branch: int) -> np.ndarray:
    """The arm's joints (N, 6) [rad] of closed-form branch ``branch`` for the flange poses with the carriage at
    ``carts`` (N, 2), each unwrapped to the previous row from ``q_start`` (NaN rows where the branch has no
    solution)."""
    shifted = np.array(positions, float)
    shifted[:, :2] -= carts
    sols = robot.analytic.solve(base_targets(robot, shifted, rotations, np.zeros(len(carts))))[:, branch]
    out = np.empty_like(sols)
    previous = np.asarray(q_start, float)
    for i, s in enumerate(sols):
        out[i] = previous + wrap_angle(s - previous)
        previous = out[i]
    return out


@dataclasses.dataclass(frozen=True)
class Case:
    problem: CartProblem
    qa: np.ndarray
    qb: np.ndarray
    lift: float  # ρ's angle change of the taught class [rad]

    @property
    def motion(self):
        return self.problem.motions[0]


def overtake(robot: Robot, side: str, travel, velocity=(None, None), acceleration=(None, None), y_flange=0.05,
             duration=10.0, start=(0.4, 0.0), end=(1.4, 0.0), flange_x=(0.8, 1.0), z=0.3,
             timing="linear", rotation=DOWN) -> Case:
    """The flange moves 0.2 m along x (tool down unless ``rotation`` says otherwise) while the base goes from
    0.4 m behind it to 0.4 m ahead: one axis would have to cross the cylinder. The taught end joints are those
    the arm reaches along a path round the flange on ``side`` (``near``: ρ's angle changes by less than π, the
    base passes on the flange's -y side; ``far``: the other way round), computed with the closed-form IK."""
    kin = robot.analytic
    branch = int(branch_of(kin, REFERENCE_ARM))
    ca, cb = np.array(start, float), np.array(end, float)
    s = np.linspace(0.0, 1.0, 400)
    flange = np.column_stack([flange_x[0] + (flange_x[1] - flange_x[0]) * s, np.full_like(s, y_flange),
                              np.full_like(s, z)])
    rho_a, rho_b = flange[0, :2] - ca, flange[-1, :2] - cb
    th_a, th_b = math.atan2(rho_a[1], rho_a[0]), math.atan2(rho_b[1], rho_b[0])
    lift = math.remainder(th_b - th_a, 2 * math.pi)
    if side == "far":
        lift -= math.copysign(2 * math.pi, lift)
    theta = th_a + lift * s
    radius = np.interp(s, [0, 1], [np.linalg.norm(rho_a), np.linalg.norm(rho_b)])
    bases = flange[:, :2] - radius[:, None] * np.column_stack([np.cos(theta), np.sin(theta)])
    rotations = np.broadcast_to(rotation, (len(s), 3, 3))
    guess = branch_joints(robot, bases[:1], flange[:1], rotations[:1], REFERENCE_ARM, branch)[0]
    arm = branch_joints(robot, bases, flange, rotations, guess, branch)
    assert np.all(np.isfinite(arm)), "the scenario's path round the flange must be reachable"
    qa, qb = np.r_[ca, arm[0]], np.r_[cb, arm[-1]]
    motion = segment_motion(1, "A", "B", qa, qb, robot.flange_in_world(qa), robot.flange_in_world(qb), "line", None,
                            timing, 0.0, duration, 0.01)
    assert np.allclose(motion.positions[[0, -1]], flange[[0, -1]], atol=1e-9)
    return Case(CartProblem(robot, (motion,), travel, velocity, acceleration, R_C), qa, qb, lift)


def check_law(problem: CartProblem, law, rests=()) -> list[dict]:
    """Assert the physical properties of every segment's law; per segment its dense samples."""
    robot = problem.robot
    (x_lo, x_hi), (y_lo, y_hi) = problem.travel
    out = []
    for motion, seg in zip(problem.motions, law.segments):
        assert not isinstance(seg, Finding), seg.message
        # the taught carriage positions at both ends, exactly
        assert np.array_equal(seg.positions[0], motion.q_start[:2])
        assert np.array_equal(seg.positions[-1], motion.q_end[:2])
        ends = seg.at(np.array([motion.t0, motion.t1]))[0]
        assert np.array_equal(ends, np.array([motion.q_start[:2], motion.q_end[:2]]))
        t = np.linspace(motion.t0, motion.t1, 40 * int(math.ceil(motion.duration / 0.05)) + 1)
        c, v = seg.at(t)
        # clearance at and between the constraint samples
        rel = motion.position_at(t)[:, :2] - robot.axis_xy - c
        clearance = np.hypot(rel[:, 0], rel[:, 1])
        assert clearance.min() > problem.clearance - 1e-9
        # the travel box
        assert np.all((c[:, 0] >= x_lo - 1e-9) & (c[:, 0] <= x_hi + 1e-9))
        assert np.all((c[:, 1] >= y_lo - 1e-9) & (c[:, 1] <= y_hi + 1e-9))
        # each axis's speed and acceleration
        acc = np.diff(v, axis=0) / np.diff(t)[:, None]
        for axis in (0, 1):
            vmax, amax = problem.velocity_limits[axis], problem.acceleration_limits[axis]
            if vmax:
                assert np.max(np.abs(v[:, axis])) <= vmax * (1 + 1e-9) + 1e-12
            if amax:
                assert np.max(np.abs(acc[:, axis])) <= amax + 1e-6
        # the arm along the rows: its closed-form branch exists and ends at the taught joints
        kin = robot.analytic
        branch = int(branch_of(kin, motion.q_start[2:]))
        joints = branch_joints(robot, seg.positions, motion.positions, motion.rotations, motion.q_start[2:], branch)
        assert np.all(np.isfinite(joints)), "the arm has no solution in its branch somewhere along the law"
        assert np.max(np.abs(joints[-1] - motion.q_end[2:])) < 1e-6
        out.append({"t": t, "cart": c, "velocity": v, "clearance": clearance, "rel": rel})
    for j in range(len(problem.motions) - 1):  # position and speed continuous across the waypoints
        a, b = law.segments[j], law.segments[j + 1]
        t = problem.motions[j].t1
        (pa, va), (pb, vb) = a.at(np.array([t])), b.at(np.array([t]))
        assert np.allclose(pa, pb, atol=1e-12) and np.allclose(va, vb, atol=1e-9)
    for j in rests:  # the carriage at rest at waypoint j (0-based)
        motion = problem.motions[min(j, len(problem.motions) - 1)]
        seg = law.segments[min(j, len(problem.motions) - 1)]
        t = motion.t0 if j < len(problem.motions) else motion.t1
        assert np.allclose(seg.at(np.array([t]))[1], 0.0, atol=1e-12)
    return out


def cost(law, problem) -> float:
    """∫ |ċ|² dt [m²/s] of the law (trapezoid on a fine grid)."""
    total = 0.0
    for motion, seg in zip(problem.motions, law.segments):
        t = np.linspace(motion.t0, motion.t1, 20001)
        v = seg.at(t)[1]
        total += float(np.trapezoid(np.sum(v**2, axis=1), t))
    return total


def overtaking_side(case: Case, data: dict) -> float:
    """The carriage's y minus the flange's at the instant the carriage's x passes the flange's [m]."""
    rel = data["rel"]
    k = int(np.flatnonzero(np.diff(np.sign(rel[:, 0])) != 0)[0])
    return -float(rel[k, 1])  # rel = P - axis - c; the axis is at the carriage


# -- laws -------------------------------------------------------------------------------------------------------


def test_one_axis_must_cross_two_go_round(ur10):
    """The base overtakes the flange, which stays 5 cm off the rail's line: one axis must cross the cylinder
    (the paper's 'crossing'), two go round it by a sideways step on the near side."""
    case = overtake(ur10, "near", ((0.0, 2.0), (-0.5, 0.5)), velocity=(0.25, 0.1), acceleration=(0.5, 0.5))
    rail_robot = _robot(1)
    m = case.motion
    m1 = dataclasses.replace(m, q_start=np.delete(m.q_start, 1), q_end=np.delete(m.q_end, 1))
    single = one_axis.solve(CartProblem(rail_robot, (m1,), ((0.0, 2.0),), (0.25,), (0.5,), R_C)).segments[0]
    assert isinstance(single, Finding) and single.reason == Reason.CROSSING
    law = solve(case.problem)
    data = check_law(case.problem, law, rests=(0, 1))
    side = overtaking_side(case, data[0])
    assert side <= -R_C + 1e-9  # it passed on the flange's -y side, at least r_C beside it
    assert data[0]["cart"][:, 1].max() <= 1e-9


@pytest.mark.parametrize("mount", ["upright", "inverted"])
def test_the_taught_joint_1_can_ask_for_the_costlier_way_round(mount):
    """Taught joints reached by going round the far side (ρ's angle turning the long way) make the law go
    round that side, at a higher cost than the near side's law; under an inverted mount too (joint 1 then
    turns the other way with ρ's angle)."""
    robot = _robot(2, mount)
    travel = ((0.0, 2.0), (-0.5, 0.5))
    near, far = (overtake(robot, side, travel, velocity=(0.3, 0.15)) for side in ("near", "far"))
    assert abs(far.qb[2] - near.qb[2]) == pytest.approx(2 * math.pi, abs=0.05)  # a turn of joint 1 apart
    law_near, law_far = solve(near.problem), solve(far.problem)
    data_near, data_far = check_law(near.problem, law_near)[0], check_law(far.problem, law_far)[0]
    assert overtaking_side(near, data_near) <= -R_C + 1e-9
    assert overtaking_side(far, data_far) >= R_C - 1e-9
    assert cost(law_far, far.problem) > cost(law_near, near.problem) * 1.05


@pytest.mark.parametrize("side", ["near", "far"])
def test_an_arm_without_closed_form_kinematics_winds_by_the_flange_azimuth(ur10, side):
    """With the flange frame ``ee_link`` (at tool0's origin, turned) the closed-form kinematics does not apply:
    the class comes from the flange's azimuth that the taught joints imply. ρ's angle along the law turns as
    along the path the taught joints were made on; the law keeps its clearance and travel."""
    arm = load_robot("ur10", None, "ee_link", mount_placement(*MOUNTS["upright"]), axes=2)
    assert arm.analytic is None
    case = overtake(ur10, side, ((0.0, 2.0), (-0.5, 0.5)), velocity=(0.3, 0.15))
    pa, pb = arm.flange_in_world(case.qa), arm.flange_in_world(case.qb)
    assert np.allclose(pa.translation, ur10.flange_in_world(case.qa).translation, atol=1e-12)
    m = segment_motion(1, "A", "B", case.qa, case.qb, pa, pb, "line", None, "linear", 0.0, 10.0, 0.01)
    problem = case.problem.replace(robot=arm, motions=(m,))
    law = solve(problem).segments[0]
    assert not isinstance(law, Finding), law.message
    t = np.linspace(m.t0, m.t1, 20001)
    rel = m.position_at(t)[:, :2] - arm.axis_xy - law.at(t)[0]
    assert np.hypot(rel[:, 0], rel[:, 1]).min() > R_C - 1e-9
    turned = np.unwrap(np.arctan2(rel[:, 1], rel[:, 0]))
    assert turned[-1] - turned[0] == pytest.approx(case.lift, abs=1e-6)
    assert np.all(np.abs(law.at(t)[0][:, 1]) <= 0.5 + 1e-9)


@pytest.mark.parametrize("tool_y, binds", [(1.0, "wrist"), (-1.0, "flange")])
def test_the_wrist_centre_keeps_out_of_the_reach_hole(ur10, tool_y, binds):
    """A horizontal tool along ±y: pointing +y it puts the wrist centre W = P - d6·z6 between the flange and
    the base passing on the -y side, and the base keeps d4 (+ margin) from W, farther from the flange than its
    cylinder asks; pointing -y, W is on the far side and the cylinder binds. Measured from the poses."""
    rotation = pin.rpy.rpyToMatrix(-tool_y * math.pi / 2, 0.0, 0.0)
    assert np.allclose(rotation[:, 2], [0.0, tool_y, 0.0])
    case = overtake(ur10, "near", ((0.0, 2.0), (-0.6, 0.6)), velocity=(0.3, 0.15), z=0.5, rotation=rotation)
    law = solve(case.problem)
    data = check_law(case.problem, law)[0]
    m, seg = case.motion, law.segments[0]
    d4, d6 = ur10.analytic.d4, ur10.analytic.d6
    wrist = m.positions[:, :2] - d6 * m.rotations[:, :2, 2] - ur10.axis_xy - seg.positions
    to_wrist = np.hypot(wrist[:, 0], wrist[:, 1])
    assert to_wrist.min() > d4
    if binds == "wrist":
        assert to_wrist.min() < d4 + 2e-3 and data["clearance"].min() > R_C + 0.03
        assert overtaking_side(case, data) < -R_C - 0.03
    else:
        assert data["clearance"].min() < R_C + 1e-3 and to_wrist.min() > d4 + 0.05


def test_a_way_round_outside_the_arms_reach_is_reach(ur10):
    """The paper's line with the flange 1.35 m high (the arm nearly stretched upwards) and joint 1 taught a
    turn away: going round the flange leaves the arm's reach for a quarter of the circle, whatever the
    distance; the finding is 'reach', at a time and a carriage position where the branch has no IK."""
    qa = np.array([0.50, 0.0, -1.235, -1.7272, 0.7000, -1.0000, 1.5951, -0.0311])
    qb = np.array([0.75, 0.0, 1.235 - 2 * math.pi, -1.7272, 0.7000, -1.0000, 1.5951, -0.0311])
    m = segment_motion(1, "P1", "P2", qa, qb, ur10.flange_in_world(qa), ur10.flange_in_world(qb), "line", None,
                       "linear", 0.0, 20.0, 0.02)
    found = solve(CartProblem(ur10, (m,), ((0.0, 1.0), (-0.4, 0.4)), (None, None), (None, None), R_C)).segments[0]
    assert isinstance(found, Finding) and found.reason == Reason.REACH, getattr(found, "message", "a law")
    x, y = map(float, re.search(r"carriage at \(([-0-9.]+), ([-0-9.]+)\)", found.message).groups())
    positions, rotations = m.pose_at(np.array([found.time]))
    positions[:, :2] -= [x, y]
    sols = ur10.analytic.solve(base_targets(ur10, positions, rotations, np.zeros(1)))[0]
    assert np.all(np.isnan(sols[int(branch_of(ur10.analytic, qa[2:]))]))


def test_gantry_with_a_narrow_y_travel(ur10):
    """A gantry whose y axis travels only ±5 cm: the flange 17 cm off the rail's line is overtaken with a
    sideways step of at least 3 cm, y within its travel, both axes within their limits, at rest at both ends."""
    case = overtake(ur10, "near", ((0.0, 2.0), (-0.05, 0.05)), velocity=(0.3, 0.05), acceleration=(0.4, 0.2),
                    y_flange=0.17, timing="quintic")
    law = solve(case.problem)
    data = check_law(case.problem, law, rests=(0, 1))[0]
    assert data["cart"][:, 1].min() <= 0.17 - R_C + 1e-9
    assert overtaking_side(case, data) <= -R_C + 1e-9


def test_a_tight_travel_leaves_one_class_only(ur10):
    """With y up to 0.2 m the far side (which needs y >= 0.25) has no room: the taught joints that ask for it
    give 'winding' with the turn the travel allows, and that turn, asked for, gives a law whose joint 1 ends a
    turn away from the taught one (and wrist 3 too: with the tool held down it turns with joint 1)."""
    travel = ((0.0, 2.0), (-0.5, 0.2))
    far = overtake(ur10, "far", travel)
    found = solve(far.problem).segments[0]
    assert isinstance(found, Finding) and found.reason == Reason.WINDING
    assert len(found.turns) == 1 and abs(found.turns[0]) == 1
    other = far.problem.replace(turns=(found.turns[0],))
    law = solve(other).segments[0]
    assert not isinstance(law, Finding)
    m = far.motion
    joints = branch_joints(ur10, law.positions, m.positions, m.rotations, m.q_start[2:],
                           int(branch_of(ur10.analytic, m.q_start[2:])))
    assert joints[-1, 0] - far.qb[2] == pytest.approx(2 * math.pi * found.turns[0], abs=1e-6)
    assert np.max(np.abs(joints[-1, 1:5] - far.qb[3:7])) < 1e-6
    assert abs(joints[-1, 5] - far.qb[7]) == pytest.approx(2 * math.pi, abs=1e-6)


def _rail_case(ur10):
    """The flange passes right over a small travel box: at that instant the cylinder covers all of it."""
    return overtake(ur10, "near", ((0.3, 0.5), (-0.05, 0.05)), start=(0.4, 0.0), end=(0.4, 0.0), flange_x=(0.8, 0.0))


@pytest.mark.parametrize("name, build, reason, words", [
    ("crossing", lambda r: overtake(r, "near", ((0.0, 2.0), (-0.01, 0.01))), Reason.CROSSING, "cuts the travel"),
    ("rail", _rail_case, Reason.RAIL, "covers every corner"),
    ("start-inside", lambda r: overtake(r, "near", ((0.0, 2.0), (-0.5, 0.5)), start=(0.62, 0.0)),
     Reason.START_INSIDE, "first waypoint"),
    ("far-side-too-tight", lambda r: overtake(r, "far", ((0.0, 2.0), (-0.5, 0.2))), Reason.WINDING,
     "does not leave room"),
])
def test_infeasible_programs_say_why(ur10, name, build, reason, words):
    case = build(ur10)
    found = solve(case.problem).segments[0]
    assert isinstance(found, Finding) and found.reason == reason, getattr(found, "message", "a law")
    assert found.message.startswith(f"{reason}: ") and words in found.message


def test_a_waypoint_taught_in_the_wrist_band_is_wrist(ur10):
    """The paper's waypoints have q5 = 1.5951 rad (|sin q5| = 0.99961): inside a wrist band of 1.55 rad
    (sin = 0.99978), so the segment is refused at its first waypoint before any law is planned."""
    qa = np.array([0.50, 0.0, -1.235, -1.7272, 0.7000, -1.0000, 1.5951, -0.0311])
    qb = np.array([0.75, 0.0, 1.235, -1.7272, 0.7000, -1.0000, 1.5951, -0.0311])
    assert abs(math.sin(qa[6])) < math.sin(1.55)
    m = segment_motion(1, "P1", "P2", qa, qb, ur10.flange_in_world(qa), ur10.flange_in_world(qb), "line", None,
                       "linear", 0.0, 20.0, 0.02)
    problem = CartProblem(ur10, (m,), ((0.0, 1.0), (-0.4, 0.4)), (None, None), (None, None), R_C, wrist=1.55)
    found = solve(problem).segments[0]
    assert isinstance(found, Finding) and found.reason == Reason.WRIST and "waypoint 'P1'" in found.message
    assert found.time == 0.0


def test_a_slow_y_axis_is_named(ur10):
    """y at 0.02 m/s cannot step aside in time: 'cart-limits' names the y axis and its limit, and a faster y
    gives a law (that keeps every property) well before x would need to change."""
    case = overtake(ur10, "near", ((0.0, 2.0), (-0.5, 0.5)), velocity=(0.3, 0.02), duration=6.0)
    found = solve(case.problem).segments[0]
    assert isinstance(found, Finding) and found.reason == Reason.CART_LIMITS
    assert "the y axis needs more velocity" in found.message and "cart.max_velocity 0.02 m/s for y" in found.message
    for speed in (0.04, 0.08, 0.16):
        passing = case.problem.replace(velocity_limits=(0.3, speed))
        law = solve(passing)
        if law.ok:
            break
    check_law(passing, law)


def test_a_finding_not_explained_keeps_its_reason_without_the_search_that_names_the_limit(ur10, monkeypatch):
    """explain=False (check's hint searches): the slow y axis's segment is still refused on cart-limits,
    with the generic message instead of the axis's name, and no convex program of the search that
    names it is solved."""
    import cobotplan.cart.planar as planar

    searched = []
    feasible = planar._feasible
    monkeypatch.setattr(planar, "_feasible", lambda *args: searched.append(1) or feasible(*args))
    case = overtake(ur10, "near", ((0.0, 2.0), (-0.5, 0.5)), velocity=(0.3, 0.02), duration=6.0)
    explained = solve(case.problem)
    assert searched
    searched.clear()
    found = solve(case.problem.replace(explain=False)).segments[0]
    assert isinstance(found, Finding) and found.reason == explained.segments[0].reason == Reason.CART_LIMITS
    assert "needs more" not in found.message and "no base law within" in found.message
    assert not searched


def test_multi_segment_program_is_continuous_and_rests_only_where_the_flange_rests(ur10):
    """Two segments, the second carrying the arm on along x with its joints fixed: position and speed
    continuous at the interior waypoint (the flange moves through it), at rest at the program's ends
    (acceleration limits)."""
    case = overtake(ur10, "near", ((0.0, 2.0), (-0.5, 0.5)), velocity=(0.3, 0.15), acceleration=(0.5, 0.5))
    m1 = case.motion
    qc = case.qb + np.r_[0.4, 0.0, np.zeros(6)]
    on = segment_motion(2, "B", "C", case.qb, qc, ur10.flange_in_world(case.qb), ur10.flange_in_world(qc), "line",
                        None, "linear", m1.t1, 8.0, 0.01)
    problem = case.problem.replace(motions=(m1, on))
    law = solve(problem)
    data = check_law(problem, law, rests=(0, 2))
    assert np.max(np.abs(data[0]["velocity"][-1])) > 1e-3  # moving through B


# -- against the one-axis corridor -------------------------------------------------------------------------------


@pytest.mark.parametrize("program", ["paper_ur10_line", "ur10_tight_cart", "ur5_fast_pass"])
def test_y_held_within_a_millimetre_gives_the_one_axis_law(program):
    """Metamorphic: the one-axis program planned with two axes whose y travel is ±1 mm (same speed and
    acceleration limits on both) gives the one-axis corridor's law within 3 mm."""
    from cobotplan.plan import prepare, problem_for
    from cobotplan.program import load_program

    prog = load_program(f"programs/{program}.yaml")
    robot, motions = prepare(prog)
    one = problem_for(prog, robot, motions)
    single = one_axis.solve(one)
    robot2 = Robot(robot.name, robot.model, robot.flange, robot.mount, robot.tcp, axes=2)
    planar_motions = tuple(dataclasses.replace(m, q_start=np.insert(m.q_start, 1, 0.0),
                                               q_end=np.insert(m.q_end, 1, 0.0)) for m in motions)
    v, a = one.max_velocity, one.max_acceleration
    two = CartProblem(robot2, planar_motions, (one.rail, (-1e-3, 1e-3)), (v, v), (a, a), one.clearance)
    planar = solve(two)
    check_law(two, planar)
    for s1, s2 in zip(single.segments, planar.segments):
        assert not isinstance(s1, Finding), s1.message
        assert np.max(np.abs(s2.positions[:, 0] - s1.positions)) < 3e-3
        assert np.max(np.abs(s2.positions[:, 1])) <= 1e-3 + 1e-9


# -- against a grid dynamic programme ----------------------------------------------------------------------------

#: The reference's grid [m], time samples and the tolerance on its cost.
GRID = 0.01
STEPS = 20


def grid_dp(times: np.ndarray, centre: np.ndarray, radius: float, travel, velocity, start, end, lift: float) -> float:
    """Least Σ |c_(k+1) - c_k|² / Δt over paths on a grid of carriage positions (spacing GRID) at ``times``,
    outside |centre_k - c| <= radius at every sample, inside the travel, with |Δx| <= vx Δt and |Δy| <= vy Δt,
    from ``start`` to ``end``, whose ρ = centre - c turns by ``lift`` [rad]; inf when there is none.

    The state is (grid cell, lift index): the unwrapped angle of ρ is its principal angle plus 2π times the
    index. Each step moves the time first (ρ moves with the flange), then x, then y (the cost and the speed
    bound are separable), each move adding the wrapped change of ρ's angle: between admissible cells a move
    is a few centimetres long, far from ρ = 0, so the sum is the true change.
    """
    (x0, x1), (y0, y1) = travel
    xs = x0 + GRID * np.arange(int(round((x1 - x0) / GRID)) + 1)
    ys = y0 + GRID * np.arange(int(round((y1 - y0) / GRID)) + 1)
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    lifts = 9
    mid = lifts // 2

    def angle(k):
        return np.arctan2(centre[k, 1] - Y, centre[k, 0] - X)

    def moved(value, a, b):
        """``value`` with its lift index carried along a short move whose principal angle goes from a to b."""
        jump = np.rint((a + np.angle(np.exp(1j * (b - a))) - b) / (2 * math.pi)).astype(int)
        out = np.full_like(value, np.inf)
        for j in (-1, 0, 1):
            shifted = np.roll(value, j, axis=0)
            if j > 0:
                shifted[:j] = np.inf
            elif j < 0:
                shifted[j:] = np.inf
            out = np.where((jump == j)[None], np.minimum(out, shifted), out)
        return out

    value = np.full((lifts, len(xs), len(ys)), np.inf)
    value[mid, int(round((start[0] - x0) / GRID)), int(round((start[1] - y0) / GRID))] = 0.0
    for k in range(len(times) - 1):
        dt = times[k + 1] - times[k]
        value = moved(value, angle(k), angle(k + 1))
        here = angle(k + 1)
        for axis in (0, 1):
            reach = min(int(math.floor(velocity[axis] * dt / GRID + 1e-9)), value.shape[1 + axis] - 1)
            best = value.copy()
            for s in range(1, reach + 1):
                for sign in (1, -1):
                    cand = moved(np.roll(value, sign * s, axis=1 + axis), np.roll(here, sign * s, axis=axis), here)
                    cand += (s * GRID) ** 2 / dt
                    cut = [slice(None)] * 3
                    cut[1 + axis] = slice(0, s) if sign > 0 else slice(-s, None)
                    cand[tuple(cut)] = np.inf
                    best = np.minimum(best, cand)
            value = best
        value[:, np.hypot(centre[k + 1, 0] - X, centre[k + 1, 1] - Y) <= radius] = np.inf
    th_start = math.atan2(centre[0, 1] - start[1], centre[0, 0] - start[0])
    th_end = math.atan2(centre[-1, 1] - end[1], centre[-1, 0] - end[0])
    index = mid + int(round((th_start + lift - th_end) / (2 * math.pi)))
    return float(value[index, int(round((end[0] - x0) / GRID)), int(round((end[1] - y0) / GRID))])


@pytest.mark.parametrize("side, velocity, travel", [
    ("near", (0.5, 0.5), ((0.3, 1.5), (-0.35, 0.35))),
    ("far", (0.3, 0.12), ((0.3, 1.5), (-0.35, 0.35))),
    ("near", (0.3, 0.03), ((0.3, 1.5), (-0.35, 0.35))),   # too slow sideways: neither finds a path
    ("far", (0.5, 0.5), ((0.3, 1.5), (-0.35, 0.2))),      # no room on the far side: neither finds a path
])
def test_grid_dynamic_programme_agrees(ur10, monkeypatch, side, velocity, travel):
    """The law and the grid programme agree on feasibility and, when feasible, on ∫|ċ|² dt.

    The law is planned with a small smoothing time (its objective is then ∫|ċ|² up to 0.02² ∫|c̈|²). The
    programme's cost differs from the continuous optimum by its grid: each of its STEPS moves is a whole
    number of cells, off the ideal move by at most GRID/2 per axis, which costs at most
    STEPS · GRID² / (2 Δt) more; and it sees the cylinder only at its STEPS + 1 samples (it may cut between
    them), which with the law's spline and smoothing accounts for the 2 % allowed below it. The limits are
    far enough from the threshold (0.03 m/s against the 0.053 m/s a law needs; the far side needs y >= 0.25 m)
    that the grid's rounding of the speed bound cannot change the verdict.
    """
    monkeypatch.setattr(one_axis, "SMOOTHING_TIME", 0.02)
    case = overtake(ur10, side, travel, velocity=velocity, duration=6.0)
    law = solve(case.problem)
    m = case.motion
    times = np.linspace(m.t0, m.t1, STEPS + 1)
    centre = m.position_at(times)[:, :2] - ur10.axis_xy
    reference = grid_dp(times, centre, R_C, travel, velocity, case.qa[:2], case.qb[:2], case.lift)
    found = law.segments[0]
    assert isinstance(found, Finding) == (not math.isfinite(reference)), getattr(found, "message", "a law")
    if math.isfinite(reference):
        check_law(case.problem, law)
        mine = cost(law, case.problem)
        dt = times[1] - times[0]
        assert -0.02 * mine <= reference - mine <= STEPS * GRID**2 / (2 * dt) + 0.02 * mine


@pytest.mark.parametrize("acceleration, passes", [(0.005, True), (0.01, False)])
def test_a_carriage_that_cannot_stop_where_the_flange_rests_passes_there_moving(acceleration, passes):
    """ur5_arc on two axes (y held within a millimetre) rests the flange at B: resting the carriage there too
    needs 4 (B - A) / T² = 0.00556 m/s² in segment 1, so under 0.005 it passes B moving (the one-axis
    corridor does the same), and under 0.01 it rests there."""
    from cobotplan.plan import prepare, problem_for
    from cobotplan.program import load_program

    prog = load_program(Path(__file__).resolve().parent.parent / "programs" / "ur5_arc.yaml")
    robot, motions = prepare(prog)
    one = problem_for(prog, robot, motions).replace(acceleration_limits=(acceleration,))
    robot2 = Robot(robot.name, robot.model, robot.flange, robot.mount, robot.tcp, axes=2)
    planar_motions = tuple(dataclasses.replace(m, q_start=np.insert(m.q_start, 1, 0.0),
                                               q_end=np.insert(m.q_end, 1, 0.0)) for m in motions)
    two = CartProblem(robot2, planar_motions, (one.rail, (-1e-3, 1e-3)), (None, None),
                      (acceleration, acceleration), one.clearance)
    for law in (one_axis.solve(one), solve(two)):
        first, second = law.segments
        assert not isinstance(first, Finding) and not isinstance(second, Finding), first
        speed = np.abs(np.atleast_1d(first.at(np.array([motions[0].t1]))[1][0])).max()
        assert (speed > 1e-3) == passes, speed
    check_law(two, law)
