"""Blob sides (cobotplan.cart.branches): winding of real UR10 geometry, the DP against brute force,
and the physical meaning of the chosen side (the arm arrives at the taught joints).
"""

from __future__ import annotations

import itertools
import math
from types import SimpleNamespace

import numpy as np
import pinocchio as pin
import pytest

from cobotplan.cart import branches as sides
from cobotplan.cart.region import ABOVE, BELOW, Blob, region
from cobotplan.ik import base_targets
from cobotplan.ik import solve as solve_ik
from cobotplan.motion import segment_motion
from cobotplan.robot import load_robot, mount_placement

R_C = 0.2
CART0 = 0.5
DOWN = np.diag([1.0, -1.0, -1.0])  # flange z pointing down, constant along the line
RAIL = (-1.0, 2.0)


@pytest.fixture(scope="module")
def ur10():
    return load_robot("ur10", None, "tool0", mount_placement([0, 0, 0], [0, 0, 0]))


def _ik_pose(robot, p, cart, q_ref):
    """Analytic IK solution of world pose (DOWN, p) nearest to q_ref (branch choice only)."""
    tb = robot.world_to_base(pin.SE3(DOWN, np.asarray(p, float)), cart).homogeneous
    sols = robot.analytic.solve(tb[None])[0]
    d = np.linalg.norm(np.angle(np.exp(1j * (sols - q_ref))), axis=1)
    q = sols[np.nanargmin(d)]
    return q + 2 * np.pi * np.round((q_ref - q) / (2 * np.pi))


@pytest.fixture(scope="module")
def crossing(ur10):
    """A UR10 line whose flange y crosses joint 1's axis line (y from -0.45 to +0.45)
    in the middle of the segment, cart taught at 0.5 m at both ends.

    The taught end joints are produced here by IK along two smooth cart laws, one passing
    the blob below and one above: physically different arrivals at the same pose.
    """
    q_nominal = np.array([0.0, -1.2, 1.5, -1.9, -1.57, 2 * np.pi - 3.0])
    pa, pb = [0.75, -0.45, 0.4], [0.70, 0.45, 0.4]
    qa = np.r_[CART0, _ik_pose(ur10, pa, CART0, q_nominal)]
    pose_a, pose_b = ur10.flange_in_world(qa), pin.SE3(DOWN, np.array(pb))
    probe = segment_motion(1, "A", "B", qa, qa, pose_a, pose_b, "line", None, "quintic", 0.0, 20.0, 0.05)
    reg = region(probe, ur10.axis_xy, R_C)
    tau = (probe.times - probe.t0) / probe.duration
    laws = {ABOVE: CART0 + 0.55 * np.sin(np.pi * tau) ** 2, BELOW: CART0 - 0.35 * np.sin(np.pi * tau) ** 2}
    ends = {}
    for side, law in laws.items():
        assert not reg.inside(law).any()
        ik = solve_ik(ur10, base_targets(ur10, probe.positions, probe.rotations, law), qa[1:])
        assert ik.max_pose_error < 1e-9
        ends[side] = np.r_[CART0, ik.joints[-1]]
    motions = {side: segment_motion(1, "A", "B", qa, q_end, pose_a, pose_b, "line", None, "quintic",
                                    0.0, 20.0, 0.05) for side, q_end in ends.items()}
    return SimpleNamespace(qa=qa, ends=ends, motions=motions, reg=reg, laws=laws)


# -- winding on real geometry ------------------------------------------------------------


def test_crossing_line_has_one_free_blob_of_winding_minus_one(crossing):
    reg = crossing.reg
    assert reg.y_rel[0] < -R_C and reg.y_rel[-1] > R_C  # starts and ends clear, crosses y = 0
    blobs = reg.blobs(CART0, CART0)
    assert len(blobs) == 1
    (blob,) = blobs
    assert blob.forced is None
    # y increasing: above = through azimuth π (-π), below = through 0 (+π): winding -1
    assert blob.winding == -1
    # the two smooth laws really differ by one turn of the flange around the axis
    turn = reg.azimuth_change(crossing.laws[ABOVE]) - reg.azimuth_change(crossing.laws[BELOW])
    assert turn == pytest.approx(2 * math.pi * blob.winding, abs=1e-9)


def test_the_two_arrivals_differ_by_a_turn_of_joints_1_and_6(crossing):
    d = crossing.ends[ABOVE] - crossing.ends[BELOW]
    assert d[1] == pytest.approx(-2 * math.pi, abs=1e-6)  # joint 1 follows the flange
    assert d[6] == pytest.approx(-2 * math.pi, abs=1e-6)  # constant world orientation: joint 6 unwinds it
    assert np.allclose(d[[0, 2, 3, 4, 5]], 0.0, atol=1e-6)


def test_dip_blob_has_no_winding(ur10):
    """An arc whose flange y dips into |y| < r_C and leaves on the same side of the axis line."""
    q_nominal = np.array([0.0, -1.2, 1.5, -1.9, -1.57, 0.0])
    pa, via, pb = [0.85, -0.45, 0.4], [0.70, -0.08, 0.4], [0.55, -0.45, 0.4]
    qa = np.r_[CART0, _ik_pose(ur10, pa, CART0, q_nominal)]
    qb = np.r_[CART0, _ik_pose(ur10, pb, CART0, qa[1:])]
    motion = segment_motion(1, "A", "B", qa, qb, ur10.flange_in_world(qa), ur10.flange_in_world(qb),
                            "arc", via, "linear", 0.0, 10.0, 0.02)
    reg = region(motion, ur10.axis_xy, R_C)
    assert np.all(reg.y_rel < 0) and reg.y_rel.max() > -R_C
    (blob,) = reg.blobs(CART0, CART0)
    assert blob.forced is None and blob.winding == 0


# -- the chosen side reaches the taught joints --------------------------------------------


@pytest.mark.parametrize("side", [BELOW, ABOVE])
def test_choose_sides_picks_the_side_the_taught_joints_require(ur10, crossing, side):
    motion = crossing.motions[side]
    reg = region(motion, ur10.axis_xy, R_C)
    blobs = reg.blobs(CART0, CART0)
    choice = sides.choose_sides(ur10, motion, reg, blobs, RAIL)
    assert choice.found
    assert choice.sides == (side,)
    assert choice.required_turns == (blobs[0].winding if side == ABOVE else 0)
    # physical check: IK along other smooth cart laws (not the ones that produced the taught
    # joints) arrives at the taught joints on the chosen side only; on the other side joints
    # 1 and 6 end a whole turn away. (The reference law itself jumps at the blob's edges,
    # too fast for the arm to keep its branch, so it is not used for this.)
    tau = (motion.times - motion.t0) / motion.duration
    for trial, amplitude in ((BELOW, -0.3), (BELOW, -0.42), (ABOVE, 0.5), (ABOVE, 0.62)):
        law = CART0 + amplitude * np.sin(np.pi * tau) ** 4 * (1.5 - tau)
        assert not reg.inside(law).any()
        ik = solve_ik(ur10, base_targets(ur10, motion.positions, motion.rotations, law), motion.q_start[1:])
        assert ik.max_pose_error < 1e-8
        err = ik.joints[-1] - motion.q_end[1:]
        if trial == side:
            assert np.max(np.abs(err)) < 1e-6
        else:
            assert abs(err[0]) == pytest.approx(2 * math.pi, abs=1e-6)
            assert abs(err[5]) == pytest.approx(2 * math.pi, abs=1e-6)


def test_choose_sides_reports_a_side_the_rail_forbids(ur10, crossing):
    motion = crossing.motions[ABOVE]
    reg = region(motion, ur10.axis_xy, R_C)
    blobs = reg.blobs(CART0, CART0)
    top = float(np.nanmax(reg.upper))
    choice = sides.choose_sides(ur10, motion, reg, blobs, (-1.0, top - 1e-3))  # above blocked
    assert not choice.found and choice.detail
    assert choice.required_turns == -1
    # the same through ``allowed``
    choice = sides.choose_sides(ur10, motion, reg, blobs, RAIL, allowed=[(True, False)])
    assert not choice.found
    # and the below side stays fine for the other taught end
    motion = crossing.motions[BELOW]
    assert sides.choose_sides(ur10, motion, reg, blobs, (-1.0, top - 1e-3)).sides == (BELOW,)


def test_taught_turn_matches_the_flange_azimuth_change(ur10, crossing):
    """taught_turn = change of the flange's world azimuth about the axis implied by the joints
    (mod whole turns it must equal the geometric change of the start/end positions)."""
    for side, motion in crossing.motions.items():
        turn = sides.taught_turn(ur10, motion)
        got = crossing.reg.azimuth_change(crossing.laws[side])
        assert turn == pytest.approx(got, abs=1e-6)


# -- reference law and side cost ------------------------------------------------------------


def _multi_blob_region(n=400, r=0.2, seed=0):
    """Flange x drifting, y oscillating across and near the axis line: several blobs."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 1.0, n)
    y = 0.35 * np.cos(2 * np.pi * (2.5 + rng.uniform(0, 1)) * t + rng.uniform(0, 6)) + rng.uniform(-0.15, 0.15)
    x = 0.4 + 0.3 * t + 0.05 * np.sin(7 * t)
    reg = region(SimpleNamespace(positions=np.column_stack([x, y, np.zeros(n)]), times=t * 10.0),
                 np.zeros(2), r)
    return reg


def test_reference_law_is_outside_every_blob_on_its_side():
    for seed in range(5):
        reg = _multi_blob_region(seed=seed)
        xs, xe = -0.5, 1.5
        blobs = reg.blobs(xs, xe)
        assert len(blobs) >= 2
        rng = np.random.default_rng(seed)
        chosen = tuple(int(v) for v in rng.integers(0, 2, len(blobs)))
        law = sides.reference_law(reg, blobs, xs, xe, chosen)
        lin = np.linspace(xs, xe, len(reg.times))
        assert law[0] == xs and law[-1] == xe
        assert not reg.inside(law).any()
        mask = np.zeros(len(law), bool)
        for blob, side in zip(blobs, chosen):
            side = blob.forced if blob.forced is not None else side
            sl = slice(blob.first, blob.last + 1)
            mask[sl] = True
            if side == BELOW:
                assert np.all(law[sl] <= reg.lower[sl])
                assert np.allclose(law[sl], np.minimum(lin[sl], reg.lower[sl] - 1e-3 * reg.radius))
            else:
                assert np.all(law[sl] >= reg.upper[sl])
        assert np.array_equal(law[~mask], lin[~mask])


def test_side_cost_is_the_squared_push_of_the_linear_law():
    reg = _multi_blob_region(seed=1)
    xs, xe = 0.0, 1.2
    dt = reg.times[1] - reg.times[0]
    lin = xs + (xe - xs) * np.arange(len(reg.times)) / (len(reg.times) - 1)
    for blob in reg.blobs(xs, xe):
        for side in (BELOW, ABOVE):
            want = 0.0
            for k in range(blob.first, blob.last + 1):
                push = lin[k] - reg.lower[k] if side == BELOW else reg.upper[k] - lin[k]
                want += max(push, 0.0) ** 2 * dt
            assert sides.side_cost(reg, blob, side, xs, xe) == pytest.approx(want, rel=1e-12, abs=1e-18)


# -- the dynamic programme against brute force ----------------------------------------------


def _brute_force(blobs, allowed, costs, turns):
    best = None
    for combo in itertools.product((BELOW, ABOVE), repeat=len(blobs)):
        ok, winding, cost = True, 0, 0.0
        for b, (blob, side) in enumerate(zip(blobs, combo)):
            if blob.forced is not None:
                if side != blob.forced:
                    ok = False
                    break
            elif not allowed[b][side]:
                ok = False
                break
            elif side == ABOVE:
                winding += blob.winding
            cost += costs[b][side]
        if ok and winding == turns and (best is None or cost < best[0]):
            best = (cost, combo)
    return best


def _run_dp(monkeypatch, blobs, allowed, costs, turns, residual=0.0):
    """choose_sides with the geometry stubbed: taught turn, azimuth of the reference, costs."""
    index = {blob.first: b for b, blob in enumerate(blobs)}
    monkeypatch.setattr(sides, "taught_turn", lambda robot, motion: 2 * math.pi * turns + residual)
    monkeypatch.setattr(sides, "side_cost", lambda reg, blob, side, a, b: costs[index[blob.first]][side])
    monkeypatch.setattr(sides, "reference_law", lambda reg, blobs, a, b, *args, **kw: np.zeros(3))
    reg = SimpleNamespace(azimuth_change=lambda cart: 0.0)
    motion = SimpleNamespace(q_start=np.zeros(7), q_end=np.zeros(7))
    return sides.choose_sides(None, motion, reg, blobs, RAIL, allowed)


def test_dp_matches_brute_force(monkeypatch):
    rng = np.random.default_rng(7)
    checked_found = checked_missing = 0
    for _trial in range(300):
        nb = int(rng.integers(0, 9))
        blobs = []
        for b in range(nb):
            forced = None
            if b == 0 and rng.random() < 0.25:
                forced = int(rng.integers(0, 2))
            if b == nb - 1 and rng.random() < 0.25:
                forced = int(rng.integers(0, 2))
            blobs.append(Blob(10 * b + 1, 10 * b + 5, int(rng.choice([-2, -1, -1, 0, 1, 1, 2])), forced))
        allowed = []
        for blob in blobs:
            a = (bool(rng.random() < 0.85), bool(rng.random() < 0.85))
            if blob.forced is not None:  # the forced side is usable (see the separate test)
                a = tuple(True if s == blob.forced else a[s] for s in (0, 1))
            allowed.append(a)
        costs = rng.exponential(1.0, (nb, 2))
        turns = int(rng.integers(-3, 4))
        choice = _run_dp(monkeypatch, blobs, allowed, costs, turns, residual=float(rng.uniform(-0.4, 0.4)))
        best = _brute_force(blobs, allowed, costs, turns)
        assert choice.required_turns == turns
        if best is None:
            assert not choice.found
            checked_missing += 1
        else:
            assert choice.found
            assert len(choice.sides) == nb
            got_cost = sum(costs[b][s] for b, s in enumerate(choice.sides))
            assert got_cost == pytest.approx(best[0], rel=1e-12)
            assert choice.sides == best[1]  # continuous random costs: the optimum is unique
            checked_found += 1
    assert checked_found > 50 and checked_missing > 20  # both outcomes exercised


def test_dp_explicit_turns_override_the_taught_ones(monkeypatch):
    """``turns=`` asks for another winding: the cheapest sides realising it, whatever the
    taught joints say (even a residual that would otherwise be rejected)."""
    rng = np.random.default_rng(8)
    for _trial in range(100):
        nb = int(rng.integers(1, 7))
        blobs = [Blob(10 * b + 1, 10 * b + 5, int(rng.choice([-1, 1, 0])), None) for b in range(nb)]
        allowed = [(True, bool(rng.random() < 0.8)) for _ in blobs]
        costs = rng.exponential(1.0, (nb, 2))
        want = int(rng.integers(-2, 3))
        index = {blob.first: b for b, blob in enumerate(blobs)}
        monkeypatch.setattr(sides, "taught_turn", lambda robot, motion: 2 * math.pi * 7 + 1.3)
        monkeypatch.setattr(sides, "side_cost",
                            lambda reg, blob, side, a, b, costs=costs, index=index: costs[index[blob.first]][side])
        monkeypatch.setattr(sides, "reference_law", lambda *args, **kw: np.zeros(3))
        reg = SimpleNamespace(azimuth_change=lambda cart: 0.0)
        motion = SimpleNamespace(q_start=np.zeros(7), q_end=np.zeros(7))
        choice = sides.choose_sides(None, motion, reg, blobs, RAIL, allowed, turns=want)
        best = _brute_force(blobs, allowed, costs, want)
        assert choice.required_turns == want
        assert choice.found == (best is not None)
        if best is not None:
            assert choice.sides == best[1]
        else:  # the hint lists what is reachable: every winding some allowed choice gives
            reach = {sum(b.winding for b, s in zip(blobs, combo) if s == ABOVE)
                     for combo in itertools.product((BELOW, ABOVE), repeat=nb)
                     if all(allowed[k][s] for k, s in enumerate(combo))}
            assert set(choice.reachable) == reach


def test_dp_rejects_a_turn_residual_far_from_whole_turns(monkeypatch):
    blobs = [Blob(1, 3, 1, None)]
    choice = _run_dp(monkeypatch, blobs, [(True, True)], np.ones((1, 2)), 1, residual=1.0)
    assert not choice.found and "deg" in choice.detail
    choice = _run_dp(monkeypatch, blobs, [(True, True)], np.ones((1, 2)), 1, residual=0.3)
    assert choice.found and choice.sides == (ABOVE,)


def test_dp_with_real_costs_on_synthetic_blobs(monkeypatch):
    """Real side_cost and reference law, taught turn stubbed to demand a given winding."""
    for seed in range(6):
        reg = _multi_blob_region(seed=seed)
        xs, xe = -0.3, 1.4
        blobs = reg.blobs(xs, xe)
        costs = np.array([[sides.side_cost(reg, b, s, xs, xe) for s in (BELOW, ABOVE)] for b in blobs])
        allowed = [(True, True)] * len(blobs)
        reference = sides.reference_law(reg, blobs, xs, xe)
        base = reg.azimuth_change(reference)
        for turns in range(-2, 3):
            monkeypatch.setattr(sides, "taught_turn", lambda robot, motion, t=turns, base=base: base + 2 * math.pi * t)
            motion = SimpleNamespace(q_start=np.r_[xs, np.zeros(6)], q_end=np.r_[xe, np.zeros(6)])
            choice = sides.choose_sides(None, motion, reg, blobs, RAIL, allowed)
            best = _brute_force(blobs, allowed, costs, turns)
            assert choice.found == (best is not None)
            if best is not None:
                assert choice.sides == best[1]
                # the chosen sides really produce the demanded turn
                law = sides.reference_law(reg, blobs, xs, xe, choice.sides)
                assert reg.azimuth_change(law) - base == pytest.approx(2 * math.pi * turns, abs=0.5)


def test_paper_case_forced_side_reaches_the_taught_joints(ur10):
    """The paper's §4 line (coarser step): the linear cart law crosses the region (Fig. 5b);
    the blob touches the start with the cart below it, so below is forced, and a corridor
    law on that side keeps clear and brings the arm to the taught joints."""
    from cobotplan.cart import CartProblem, solve
    from cobotplan.cart.branches import corridor_bounds

    qa = np.array([0.50, -1.235, -1.7272, 0.7000, -1.0000, 1.5951, -0.0311])
    qb = np.array([0.75, 1.235, -1.7272, 0.7000, -1.0000, 1.5951, -0.0311])
    motion = segment_motion(1, "P1", "P2", qa, qb, ur10.flange_in_world(qa), ur10.flange_in_world(qb),
                            "line", None, "linear", 0.0, 200.0, 0.2)
    reg = region(motion, ur10.axis_xy, R_C)
    problem = CartProblem(ur10, (motion,), ((0.0, 1.0),), (None,), (None,), R_C)
    linear = solve(problem, "linear").segments[0].positions
    clearance = np.hypot(reg.x_rel - linear, reg.y_rel)
    assert clearance.min() < R_C  # the paper's 'linear approach' enters the cylinder
    blobs = reg.blobs(0.5, 0.75)
    assert blobs[0].first == 0 and blobs[0].forced == BELOW
    assert 0.5 < reg.lower[0]  # independent: the taught cart is below λ⁻ at t = 0
    choice = sides.choose_sides(ur10, motion, reg, blobs, (0.0, 1.0))
    assert choice.found and choice.sides[0] == BELOW
    lo, hi = corridor_bounds(reg, blobs, choice.sides, (0.0, 1.0))
    assert np.all(lo < hi)
    law = solve(problem, "corridor").segments[0]  # the corridor law keeps to that side too
    assert np.all(law.positions[1:-1] <= hi[1:-1] + 1e-9)
    assert np.all(np.hypot(reg.x_rel - law.positions, reg.y_rel) >= R_C - 1e-9)
    ik = solve_ik(ur10, base_targets(ur10, motion.positions, motion.rotations, law.positions), qa[1:])
    assert ik.max_pose_error < 1e-9
    assert np.max(np.abs(ik.joints[-1] - qb[1:])) < 1e-6
