"""The redundant scheme (cobotplan.cart.redundant): damped and finite through singular Jacobians, and on two cart
axes its rows, by forward kinematics, on the motion law and each axis within its travel."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
from conftest import PROGRAMS
from two_axes import DEMO, two_axis_twin

from cobotplan.cart.redundant import redundant_segment
from cobotplan.compare import compare_program
from cobotplan.plan import prepare
from cobotplan.program import load_program


def test_damped_pseudo_inverse_is_finite_for_singular_jacobians():
    from cobotplan.cart.redundant import damped_pinv

    rng = np.random.default_rng(0)
    rank_deficient = rng.normal(size=(6, 7))
    rank_deficient[5] = rank_deficient[4]
    for jac in (np.zeros((6, 7)), rank_deficient, rng.normal(size=(6, 7))):
        pinv, projector, _ = damped_pinv(jac)
        assert np.all(np.isfinite(pinv)) and np.all(np.isfinite(projector))
    assert damped_pinv(np.zeros((6, 7)))[2]  # damped


def test_damped_step_is_the_svd_pseudo_inverses_step():
    """eq. (11)'s step without the SVD (Jᵀ (J Jᵀ + λ² I)⁻¹) is J⁺ task + (I - J⁺J) gradient with the SVD's
    damped J⁺, on full-rank, nearly and exactly rank-deficient and zero Jacobians of a rail (6x7), a two-axis
    cart (6x8) and a held axis (6x6), on both sides of the damping threshold."""
    from cobotplan.cart.redundant import DAMPING_THRESHOLD, damped_pinv, damped_step

    rng = np.random.default_rng(3)
    jacobians = [np.zeros((6, 7)), np.zeros((6, 8)), rng.normal(size=(6, 6))]
    for columns in (6, 7, 8) * 20:  # a held axis, a rail, a two-axis cart
        u, _, vt = np.linalg.svd(rng.normal(size=(6, columns)), full_matrices=False)
        sigma = np.sort(rng.uniform(0.1, 2.0, 6))[::-1]
        sigma[-1] = DAMPING_THRESHOLD * rng.choice([0.0, 1e-6, 0.5, 0.999, 1.001, 2.0])  # damped or not
        jacobians.append(u @ np.diag(sigma) @ vt)
    seen = set()
    for jac in jacobians:
        task, gradient = rng.normal(size=6), rng.normal(size=jac.shape[1])
        pinv, projector, damped = damped_pinv(jac)
        step, step_damped = damped_step(jac, task, gradient)
        assert step_damped == damped
        assert np.allclose(step, pinv @ task + projector @ gradient, rtol=0, atol=1e-11 * (1 + np.abs(step).max()))
        seen.add(damped)
    assert seen == {True, False}


def test_redundant_segment_through_a_singular_start_never_crashes():
    """Stretched elbow and a wrist singularity at the start: damped, finite, never raises."""
    from cobotplan.cart.redundant import redundant_segment
    from cobotplan.motion import segment_motion
    from cobotplan.plan import prepare

    program = load_program(PROGRAMS / "paper_ur10_line.yaml")
    robot, _ = prepare(program)
    qa = np.array([0.5, 0.3, -1.0, 0.0, -1.0, 0.0, 0.0])  # elbow straight, wrist 2 at 0
    qb = np.array([0.6, 0.5, -0.9, 0.3, -1.2, 0.4, 0.2])
    pa, pb = robot.flange_in_world(qa), robot.flange_in_world(qb)
    motion = segment_motion(1, "A", "B", qa, qb, pa, pb, "line", None, "quintic", 0.0, 4.0, 0.02)
    law = redundant_segment(robot, motion, (0.0, 1.0))
    assert law.arm.shape == (len(motion.times), 6) and law.positions.shape == (len(motion.times),)
    assert np.all(np.isfinite(law.arm)) and np.all(np.isfinite(law.positions))
    assert math.isfinite(law.arm_error)
    damped = int(law.note.split("; ")[-1].split()[0])  # "... ; N damped step(s)"
    assert damped > 0
    assert np.all((law.positions >= 0.0) & (law.positions <= 1.0))


# -- two cart axes ---------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def demo_path(tmp_path_factory):
    path = tmp_path_factory.mktemp("two_axes") / "planar_try.yaml"
    path.write_text(DEMO)
    return path


@pytest.fixture(scope="module")
def demo(demo_path):
    return compare_program(load_program(demo_path))


@pytest.fixture(scope="module")
def short_twin(tmp_path_factory):
    """A 40 s version of the paper's segment on two axes (y in [-1e-3, 1e-3] m): its problem and motion."""
    path = two_axis_twin(PROGRAMS / "paper_ur10_line.yaml", tmp_path_factory.mktemp("short") / "short.yaml",
                         duration=40, step=0.04)
    program = load_program(path)
    robot, motions = prepare(program)
    return program, robot, motions


def _fk_errors(robot, motion, law):
    rows = np.column_stack([law.positions, law.arm])
    poses = robot.flange_poses_world(rows)
    log = [float(np.linalg.norm(pin.log6(pin.SE3(p[:3, :3], p[:3, 3]).actInv(d)).vector))
           for p, d in zip(poses, motion.poses())]
    return np.array(log), np.linalg.norm(poses[:, :3, 3] - motion.positions, axis=1)


def test_redundant_rows_track_the_motion_law(demo):
    """Forward kinematics of the rows (cart_x, cart_y, arm) against the motion law: the SE(3) error is the
    scheme's own ``arm_error`` (computed on ``Robot.model7``; the rows' kinematics here) and the flange
    within the documented 2e-4 m (measured 1.8e-6 m)."""
    seg = demo.result("redundant").plan.segments[0]
    law = seg.cart
    assert law.positions.shape == (len(seg.motion.times), 2)
    log, position = _fk_errors(demo.methods[0].plan.robot, seg.motion, law)
    assert float(log.max()) == pytest.approx(law.arm_error, abs=1e-10)  # the two models agree to ~1e-11
    assert float(position.max()) < 2e-4
    for a, (lo, hi) in enumerate(((0.0, 2.0), (-0.4, 0.4))):
        assert np.all((law.positions[:, a] >= lo) & (law.positions[:, a] <= hi))


def test_redundant_holds_each_axis_in_its_travel(short_twin):
    """With the travel wide the scheme takes x below 0.48 m and y above 5e-5 m; with travel
    ((0.48, 1), (-1e-3, 5e-5)) neither axis leaves it, and the rows still track the motion law."""
    _, robot, motions = short_twin
    motion = motions[0]
    free = redundant_segment(robot, motion, ((0.0, 1.0), (-1e-3, 1e-3)))
    assert free.positions[:, 0].min() < 0.48 and free.positions[:, 1].max() > 5e-5
    held = redundant_segment(robot, motion, ((0.48, 1.0), (-1e-3, 5e-5)))
    c = held.positions
    assert np.all((c[:, 0] >= 0.48) & (c[:, 0] <= 1.0))
    assert np.all((c[:, 1] >= -1e-3) & (c[:, 1] <= 5e-5))
    assert c[:, 0].min() < 0.481  # held at the limit, not short of it by much
    log, position = _fk_errors(robot, motion, held)
    assert float(log.max()) == pytest.approx(held.arm_error, abs=1e-10)  # the two models agree to ~1e-11
    assert float(position.max()) < 2e-4


def test_redundant_one_axis_travel_forms_agree():
    """On a rail the travel may be given as (lower, upper) or as ((lower, upper),): the same rows."""
    program = load_program(PROGRAMS / "ur3_line.yaml")
    robot, motions = prepare(program)
    a = redundant_segment(robot, motions[0], program.cart.travel[0])
    b = redundant_segment(robot, motions[0], program.cart.travel)
    np.testing.assert_array_equal(a.positions, b.positions)
    np.testing.assert_array_equal(a.arm, b.arm)


def _reference_rows(robot, motion, travel):
    """Eq. (11) written out as the module docstring states it, step by step (explicit Euler at the motion's
    samples; the damped pseudo-inverse as Jᵀ(JJᵀ + λ²I)⁻¹, λ² from the smallest singular value; steps
    scaled to MAX_STEP; no axis held: the travel here is never reached)."""
    from cobotplan.cart import redundant as r

    model = robot.model7
    data = model.createData()
    fid = model.getFrameId(robot.flange)
    q_min, q_max = r.joint_ranges(travel)
    poses = motion.poses()
    q = np.array(motion.q_start, dtype=float)
    rows = [q]
    for i in range(len(poses) - 1):
        h = motion.times[i + 1] - motion.times[i]
        jac = pin.computeFrameJacobian(model, data, q, fid, pin.ReferenceFrame.LOCAL)
        pin.framesForwardKinematics(model, data, q)
        offset = data.oMf[fid].actInv(poses[i])
        twist = offset.act(pin.log6(poses[i].actInv(poses[i + 1]))).vector / h
        task = twist + r.K_TASK * pin.log6(offset).vector
        smin = np.linalg.svd(jac, compute_uv=False)[-1]
        lam2 = r.DAMPING_MAX ** 2 * (1 - (smin / r.DAMPING_THRESHOLD) ** 2) if smin < r.DAMPING_THRESHOLD else 0.0
        pinv = jac.T @ np.linalg.inv(jac @ jac.T + lam2 * np.eye(6))
        grad = -(q - 0.5 * (q_min + q_max)) / (q_max - q_min) ** 2
        dq = h * (pinv @ task + r.K_NULL * (np.eye(len(q)) - pinv @ jac) @ grad)
        q = q + dq * min(1.0, r.MAX_STEP / np.max(np.abs(dq)))
        rows.append(q)
    return np.array(rows)


def _singular_start(robot):
    """A 4 s line from a stretched elbow with wrist 2 at 0 (damped steps)."""
    from cobotplan.motion import segment_motion

    qa = np.array([0.5, 0.3, -1.0, 0.0, -1.0, 0.0, 0.0])
    qb = np.array([0.6, 0.5, -0.9, 0.3, -1.2, 0.4, 0.2])
    pa, pb = robot.flange_in_world(qa), robot.flange_in_world(qb)
    return segment_motion(1, "A", "B", qa, qb, pa, pb, "line", None, "quintic", 0.0, 4.0, 0.02)


@pytest.mark.parametrize("name", ["ur3_line.yaml", "ur5_fast_pass.yaml", "singular start"])
def test_redundant_rows_are_eq11_written_out(name):
    """The scheme's rows are those of eq. (11) integrated independently, to rounding (1e-12)."""
    program = load_program(PROGRAMS / (name if name.endswith(".yaml") else "paper_ur10_line.yaml"))
    robot, motions = prepare(program)
    motions = motions[:2] if name.endswith(".yaml") else [_singular_start(robot)]
    travel = ((-10.0, 10.0),)  # never reached: no axis is held
    for motion in motions:
        law = redundant_segment(robot, motion, travel)
        expected = _reference_rows(robot, motion, travel)
        np.testing.assert_allclose(np.column_stack([law.positions, law.arm]), expected, rtol=0, atol=1e-12)
    if not name.endswith(".yaml"):
        assert int(law.note.split("; ")[-1].split()[0]) > 0  # damped steps were taken
