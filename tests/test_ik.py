"""Inverse kinematics on the cart-shifted pose (cobotplan.ik): eq. (9), CLIK against the
closed-form UR solution, forward-kinematics check of the rows, behaviour at the wrist
singularity and out of reach.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from cobotplan.ik import base_targets, clik, solve
from cobotplan.robot import load_robot, mount_placement

MOUNTS = {
    "upright": ([0.0, 0.0, 0.0], [0.0, 0.0, 0.0]),
    "inverted": ([0.1, -0.05, 1.8], [math.pi, 0.0, 0.0]),
    "yawed": ([0.0, 0.2, 0.3], [0.0, 0.0, 0.7]),
}


@pytest.fixture(scope="module", params=list(MOUNTS))
def robot(request):
    xyz, rpy = MOUNTS[request.param]
    return load_robot("ur10", None, "tool0", mount_placement(xyz, rpy))


@pytest.fixture(scope="module")
def ur10():
    return load_robot("ur10", None, "tool0", mount_placement([0, 0, 0], [0, 0, 0]))


def _fk_errors(robot, joints, targets):
    """Pose error (norm of the SE(3) log) of each row's FK against its base-frame target."""
    return np.array([np.linalg.norm(pin.log6(robot.flange_in_base(q).actInv(pin.SE3(t))).vector)
                     for q, t in zip(joints, targets)])


def _world_line(robot, q7_start, dp, rotvec, n):
    """Straight flange line in the world from FK(q7_start) by dp [m], orientation slerped by rotvec."""
    start = robot.flange_in_world(q7_start)
    s = np.linspace(0.0, 1.0, n)
    positions = start.translation + s[:, None] * np.asarray(dp, float)
    rotations = np.array([start.rotation @ pin.exp3(si * np.asarray(rotvec, float)) for si in s])
    return positions, rotations


# -- eq. (9) --------------------------------------------------------------------------------


def test_base_targets_is_the_world_pose_seen_from_the_shifted_base(robot):
    rng = np.random.default_rng(0)
    n = 20
    positions = rng.uniform(-1, 1, (n, 3))
    rotations = np.array([pin.exp3(rng.normal(size=3)) for _ in range(n)])
    cart = rng.uniform(-0.5, 1.5, n)
    targets = base_targets(robot, positions, rotations, cart)
    for k in range(n):
        base = pin.SE3(np.eye(3), np.array([cart[k], 0.0, 0.0])) * robot.mount  # world <- base
        want = base.inverse() * pin.SE3(rotations[k], positions[k])
        assert np.allclose(targets[k], want.homogeneous, atol=1e-12)
        # and composing back: base pose times target = world pose
        assert np.allclose((base * pin.SE3(targets[k])).homogeneous,
                           pin.SE3(rotations[k], positions[k]).homogeneous, atol=1e-12)


def test_base_targets_does_not_modify_its_inputs(ur10):
    positions = np.array([[0.5, 0.1, 0.3], [0.6, 0.2, 0.4]])
    rotations = np.array([np.eye(3), np.eye(3)])
    before = positions.copy()
    base_targets(ur10, positions, rotations, np.array([0.3, 0.4]))
    assert np.array_equal(positions, before)


# -- CLIK against the closed form ------------------------------------------------------------


def _line_cases():
    rng = np.random.default_rng(1)
    cases = []
    q_nominal = np.array([0.0, -1.2, 1.5, -1.9, -1.57, 0.3])
    for _ in range(5):
        q = q_nominal + rng.uniform(-0.4, 0.4, 6)
        dp = rng.uniform(-0.15, 0.15, 3)
        rotvec = rng.uniform(-0.3, 0.3, 3)
        c0 = float(rng.uniform(0.0, 1.0))
        cart = (c0, c0 + float(rng.uniform(-0.1, 0.1)))
        cases.append((q, dp, rotvec, cart))
    # the paper's taught start configuration (flange near joint 1's axis)
    cases.append((np.array([-1.235, -1.7272, 0.7000, -1.0000, 1.5951, -0.0311]),
                  [0.05, -0.08, 0.0], [0.0, 0.0, 0.2], (0.5, 0.55)))
    return cases


@pytest.mark.parametrize("case", range(len(_line_cases())))
def test_clik_and_analytic_agree_along_a_line(robot, case):
    q_arm, dp, rotvec, (c0, c1) = _line_cases()[case]
    n = 150
    q7 = np.r_[c0, q_arm]
    positions, rotations = _world_line(robot, q7, dp, rotvec, n)
    cart = np.linspace(c0, c1, n)
    targets = base_targets(robot, positions, rotations, cart)
    assert np.isfinite(robot.analytic.solve(targets)[..., 0]).any(axis=1).all()  # test data: reachable
    a = solve(robot, targets, q_arm)
    c = clik(robot, targets, q_arm)
    assert a.method == "analytic", "the UR10 must take the closed-form path"
    assert c.method == "clik"
    for res in (a, c):
        assert res.joints.shape == (n, 6)
        assert np.array_equal(res.joints[0], q_arm)  # row 0 is the taught start, untouched
        assert np.all(np.isfinite(res.joints))
        errors = _fk_errors(robot, res.joints, targets)
        assert errors.max() < 1e-9  # every row reaches its target (pinocchio FK)
        assert res.max_pose_error < 1e-9
        # continuous: no branch swaps or 2π jumps between rows
        assert np.max(np.abs(np.diff(res.joints, axis=0))) < 0.1
    assert np.max(np.abs(a.joints - c.joints)) < 1e-8
    # the world flange of the 7-axis rows is the planned motion
    for k in (0, n // 2, n - 1):
        world = robot.flange_in_world(np.r_[cart[k], a.joints[k]])
        assert np.allclose(world.translation, positions[k], atol=1e-9)
        assert np.allclose(world.rotation, rotations[k], atol=1e-9)


def test_clik_and_analytic_agree_with_a_moving_cart_around_the_axis(ur10):
    """Cart moving 0.6 m while the flange crosses joint 1's axis line: joint 1 turns by a
    lot, the two solvers still agree."""
    q_arm = np.array([-1.38780983, -1.82307393, 2.23231937, -1.98004177, -1.57079633, 0.32457915])
    q7 = np.r_[0.5, q_arm]
    n = 400
    positions, rotations = _world_line(ur10, q7, [-0.05, 0.9, 0.0], [0, 0, 0], n)
    tau = np.linspace(0.0, 1.0, n)
    cart = 0.5 + 0.55 * np.sin(np.pi * tau) ** 2
    targets = base_targets(ur10, positions, rotations, cart)
    a, c = solve(ur10, targets, q_arm), clik(ur10, targets, q_arm)
    assert a.method == "analytic"
    assert np.max(np.abs(a.joints - c.joints)) < 1e-8
    assert abs(a.joints[-1, 0] - a.joints[0, 0]) > 2.0  # joint 1 really swings round
    assert _fk_errors(ur10, a.joints, targets).max() < 1e-9


# -- singularities and unreachable poses ----------------------------------------------------------


def _joint_path_through_wrist_singularity(robot, n=201):
    qa = np.array([0.3, -1.2, 1.4, -1.7, 0.3, 0.5])
    qb = np.array([0.6, -1.0, 1.2, -1.5, -0.3, 0.9])  # q5 crosses 0 exactly at the middle
    s = np.linspace(0.0, 1.0, n)
    qs = qa + s[:, None] * (qb - qa)
    targets = np.array([robot.flange_in_base(q).homogeneous for q in qs])
    return qs, targets


def test_clik_is_damped_and_finite_through_the_wrist_singularity(ur10):
    qs, targets = _joint_path_through_wrist_singularity(ur10)
    assert np.min(np.abs(qs[:, 4])) < 1e-12
    res = clik(ur10, targets, qs[0])
    assert np.all(np.isfinite(res.joints))
    assert res.damped_samples >= 1  # damping actually engaged
    errors = _fk_errors(ur10, res.joints, targets)
    assert np.all(np.isfinite(errors)) and errors.max() < 1e-8
    assert np.isfinite(res.max_pose_error) and res.max_pose_error < 1e-8
    # it follows the generating joint path (away from the singular sample it is unique)
    away = np.abs(qs[:, 4]) > 0.05
    assert np.max(np.abs(res.joints[away] - qs[away])) < 1e-6


def test_solve_is_finite_through_the_wrist_singularity(ur10):
    qs, targets = _joint_path_through_wrist_singularity(ur10)
    res = solve(ur10, targets, qs[0])
    assert np.all(np.isfinite(res.joints))
    assert _fk_errors(ur10, res.joints, targets).max() < 1e-8
    away = np.abs(qs[:, 4]) > 0.05
    assert np.max(np.abs(res.joints[away] - qs[away])) < 1e-6


def test_cartesian_line_grazing_the_wrist_singularity(ur10):
    """A straight line, constant orientation, through the pose of a configuration with q5 = 0."""
    q_mid = np.array([0.4, -1.1, 1.3, -1.6, 0.0, 0.7])
    mid = ur10.flange_in_base(q_mid)
    n = 201
    s = np.linspace(-1.0, 1.0, n)
    direction = np.array([0.05, 0.03, -0.02])
    targets = np.array([pin.SE3(mid.rotation, mid.translation + si * direction).homogeneous for si in s])
    # start from the nearest analytic solution at the first pose (branch of q_mid)
    sols = ur10.analytic.solve(targets[:1])[0]
    q0 = sols[np.nanargmin(np.linalg.norm(np.angle(np.exp(1j * (sols - q_mid))), axis=1))]
    for res in (clik(ur10, targets, q0), solve(ur10, targets, q0)):
        assert np.all(np.isfinite(res.joints)), res.method
        errors = _fk_errors(ur10, res.joints, targets)
        # damping trades accuracy for stability next to the singularity: still far below
        # the planner's 1e-6 'unreachable' threshold and its 0.5 mm path tolerance
        assert np.all(np.isfinite(errors)) and errors.max() < 1e-6, res.method
        assert res.max_pose_error == pytest.approx(errors.max(), rel=0.5, abs=1e-10)
        assert np.min(np.abs(np.sin(res.joints[:, 4]))) < 1e-3  # it did pass close to q5 = 0


def test_clik_out_of_reach_stays_finite_and_reports_the_error(ur10):
    qa = np.array([0.3, -1.2, 1.4, -1.7, 0.3, 0.5])
    start = ur10.flange_in_base(qa)
    n = 101
    targets = np.repeat(start.homogeneous[None], n, axis=0)
    targets[:, :3, 3] = start.translation + np.linspace(0.0, 1.0, n)[:, None] * np.array([2.0, 0.0, 0.0])
    reach = np.isfinite(ur10.analytic.solve(targets)).all(axis=2).any(axis=1)
    assert reach[0] and not reach[-1]
    for res, method in ((clik(ur10, targets, qa), "clik"), (solve(ur10, targets, qa), "analytic+clik")):
        assert res.method == method  # the closed form hands the poses it cannot reach to CLIK
        assert np.all(np.isfinite(res.joints))
        actual = _fk_errors(ur10, res.joints, targets)
        assert actual.max() > 0.5  # 2 m along x is far out of a UR10's reach
        assert res.max_pose_error == pytest.approx(actual.max(), rel=0.05)
        assert actual[:np.argmin(reach)].max() < 1e-9  # exact while the poses are in reach


def test_solve_crosses_the_reach_hole_with_clik_and_is_exact_on_both_sides(ur10):
    """A straight flange line through joint 1's axis: out of reach in the middle (the shoulder's
    hole), in reach before and after. The closed form's rows are exact on both sides, CLIK's
    rows across the hole are finite and off the pose by no more than the hole demands."""
    qa = np.array([0.3, -1.2, 1.4, -1.7, 0.3, 0.5])
    start = ur10.flange_in_base(qa)
    n = 401
    targets = np.repeat(start.homogeneous[None], n, axis=0)
    p0 = start.translation
    p1 = np.array([-p0[0], -p0[1], p0[2]])  # mirrored through the axis
    targets[:, :3, 3] = p0 + np.linspace(0.0, 1.0, n)[:, None] * (p1 - p0)
    reach = np.isfinite(ur10.analytic.solve(targets)).all(axis=2).any(axis=1)
    out = np.flatnonzero(~reach)
    assert reach[0] and reach[-1] and len(out) > 10 and np.all(np.diff(out) == 1)
    res = solve(ur10, targets, qa)
    assert res.method == "analytic+clik"
    errors = _fk_errors(ur10, res.joints, targets)
    assert np.all(np.isfinite(res.joints))
    assert errors[:out[0]].max() < 1e-9 and errors[out[-1] + 1:].max() < 1e-9
    assert errors[out].min() > 0  # the hole cannot be reached: CLIK's rows there miss it
    assert res.max_pose_error == pytest.approx(errors.max(), rel=0.05)


def test_a_doubt_hands_clik_the_rest_from_the_last_row_the_closed_form_vouches_for(monkeypatch):
    """The paper's line with the cart moving linearly: the flange crosses the shoulder's hole, then the
    closed form's followed solution jumps (the arm near its stretched elbow). CLIK is run across the
    hole and, from the last row before the jump, to the end; the rows between are the closed form's
    own, exact, and continuous."""
    from conftest import PROGRAMS

    import cobotplan.ik as ik
    from cobotplan.ik import ANALYTIC_MAX_STEP, BaseTargets
    from cobotplan.plan import plan_prepared, prepare
    from cobotplan.program import load_program
    from cobotplan.robot.ur import pose_errors

    program = load_program(PROGRAMS / "paper_ur10_line.yaml")
    robot, motions = prepare(program)
    law = plan_prepared(program, robot, motions, "linear").segments[0].cart
    motion = motions[0]
    targets = BaseTargets(robot, motion.positions, motion.rotations, law.positions)[:]
    analytic = robot.analytic
    reach = np.isfinite(analytic.solve(targets)).all(axis=2).any(axis=1)
    hole = np.flatnonzero(~reach)
    assert len(hole) > 100 and np.all(np.diff(hole) == 1) and hole[-1] < len(targets) - 100
    stretches = []
    real = ik.clik

    def recorded(robot_, stretch_targets, q_start, *args, **kwargs):
        first = int(np.flatnonzero((targets == stretch_targets[0]).all(axis=(1, 2)))[0])
        stretches.append((first, first + len(stretch_targets) - 1))
        return real(robot_, stretch_targets, q_start, *args, **kwargs)

    monkeypatch.setattr(ik, "clik", recorded)
    rows = ik.solve(robot, targets, motion.arm_start).joints
    after = hole[-1] + 1  # the first pose back in reach
    own = analytic.joints_along(targets[after:], rows[after])  # the closed form from its row there
    large = np.abs(np.diff(own, axis=0)).max(axis=1) > ANALYTIC_MAX_STEP
    assert large.any()  # the closed form's followed solution does jump
    jump = after + 1 + int(np.argmax(large))
    assert stretches == [(hole[0] - 1, after), (jump - 1, len(targets) - 1)]
    assert np.array_equal(rows[after:jump], own[:jump - after])
    dp, dr = pose_errors(analytic.forward(rows[after:jump]), targets[after:jump])
    assert max(dp.max(), dr.max()) < 1e-9 and np.abs(np.diff(rows[after:jump], axis=0)).max() <= ANALYTIC_MAX_STEP
