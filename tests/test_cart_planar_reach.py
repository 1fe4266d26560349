"""The elbow on two cart axes (cobotplan.cart.arm.span_bounds and its use by cobotplan.cart.planar).

The bounds say where the wrist centre may be, seen from joint 1's axis, for the elbow to keep within the arm's
reach and out of its band whatever joint 1's angle: they are held against the reference's closed-form IK
(tests/reference, written from UR's DH table) over random arm configurations and random carriage positions,
for every branch, arm and mount. Sound everywhere (a position they accept is admissible), exact for a
vertical tool (they are the boundary itself), and not empty-handed (they accept most admissible positions).
On a law, every iterate of the convex-concave procedure keeps the wrist centre within its outer disk.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
from reference.kinematics import make_arm

from cobotplan.cart import CartProblem, planar
from cobotplan.cart.arm import arm_geometry, branch_of, elbow_thresholds, span_bounds
from cobotplan.cart.obstacles import REACH_MARGIN
from cobotplan.findings import Finding
from cobotplan.motion import segment_motion
from cobotplan.robot import load_robot, mount_placement
from cobotplan.robot.ur import wrap_angle

MOUNTS = {"upright": ([0.0, 0.0, 0.0], [0.0, 0.0, 0.0]), "inverted": ([0.0, 0.0, 1.0], [math.pi, 0.0, 0.0])}


def _configurations(model: str, mount: str, n: int, seed: int, vertical: bool):
    """Random arm configurations with the carriage at random (x, y): the cobotplan robot, the reference arm, the
    rows q8 (n, 8) and the world flange poses (n, 4, 4). ``vertical``: q5 = ±π/2 and q2 + q3 + q4 = -π/2 (mod π),
    which points the tool straight down or up."""
    rng = np.random.default_rng(seed)
    robot = load_robot(model, None, "tool0", mount_placement(*MOUNTS[mount]), axes=2)
    arm = make_arm(model, *MOUNTS[mount])
    q = rng.uniform(-math.pi, math.pi, (n, 6))
    q[:, 2] = rng.choice([-1.0, 1.0], n) * rng.uniform(0.05, 3.0, n)  # away from q3 = 0 and pi
    if vertical:
        q[:, 4] = rng.choice([-0.5, 0.5], n) * math.pi
        q[:, 3] = -0.5 * math.pi - q[:, 1] - q[:, 2] + rng.choice([0.0, math.pi], n)
    carts = rng.uniform(-1.0, 1.0, (n, 2))
    q8 = np.column_stack([carts, q])
    poses = np.array([robot.flange_in_world(row).homogeneous for row in q8])
    return robot, arm, q8, poses


def _reference(arm, robot, q8, poses, carts):
    """The reference's IK of the taught branch of each row at the carriage positions ``carts`` (n, k, 2): exists,
    |sin q3|, cos q3 and the wrist centre's distance from joint 1's axis, each (n, k)."""
    n, k = carts.shape[:2]
    out = {key: np.empty((n, k)) for key in ("sin3", "cos3", "r5")}
    out["exists"] = np.empty((n, k), bool)
    for i in range(n):
        branch = arm.branch_of(np.r_[q8[i, 0], q8[i, 2:]])
        shifted = np.repeat(poses[i][None], k, axis=0)
        shifted[:, 1, 3] -= carts[i, :, 1]
        ik = arm.solve(shifted, carts[i, :, 0], branch)
        out["exists"][i], out["sin3"][i], out["r5"][i] = ik.exists, ik.sin3, ik.r5
        out["cos3"][i] = np.cos(ik.q[:, 2])
    return out


def _bounds(robot, q8, poses, band: float):
    """cobotplan's bounds per row (the taught branch, the flange poses with the carriage at 0)."""
    kin = robot.analytic
    inner, outer = [], []
    for row, pose in zip(q8, poses):
        shifted = pose.copy()
        shifted[:2, 3] -= row[:2]
        geom = arm_geometry(robot, shifted[None], int(branch_of(kin, row[2:])))
        reach_hi, reach_lo = elbow_thresholds(kin, 0.0)
        stretch = (math.sqrt(reach_hi) - REACH_MARGIN) ** 2
        fold = (math.sqrt(reach_lo) + REACH_MARGIN) ** 2
        if band > 0:
            band_hi, band_lo = elbow_thresholds(kin, band)
            stretch, fold = min(stretch, band_hi), max(fold, band_lo)
        found = span_bounds(geom, stretch, fold)
        inner.append(found.inner[0])
        outer.append(found.outer[0])
    return np.array(inner), np.array(outer)


@pytest.mark.parametrize("model, mount", [("ur10", "upright"), ("ur5", "inverted"), ("ur3", "upright")])
@pytest.mark.parametrize("band", [0.0, 0.3])
@pytest.mark.parametrize("vertical", [False, True])
def test_the_bounds_are_sound_and_cover_most_of_the_admissible_set(model, mount, band, vertical):
    robot, arm, q8, poses = _configurations(model, mount, 60, 7, vertical)
    inner, outer = _bounds(robot, q8, poses, band)
    # carriage positions round each row's own: the wrist centre at many distances from joint 1's axis
    rng = np.random.default_rng(3)
    carts = q8[:, None, :2] + rng.uniform(-1.2, 1.2, (len(q8), 400, 2))
    ref = _reference(arm, robot, q8, poses, carts)
    d1, a2, a3, d4, d5, d6 = arm.dh
    stretched, folded = np.abs(a2) + np.abs(a3) - REACH_MARGIN, abs(np.abs(a2) - np.abs(a3)) + REACH_MARGIN
    with np.errstate(invalid="ignore"):
        span = np.sqrt(a2 * a2 + a3 * a3 + 2 * a2 * a3 * ref["cos3"])  # the elbow triangle's side
        # admissible: the branch exists, the span within the reach less its margin, q3 out of the band
        admissible = ref["exists"] & (span <= stretched) & (span >= folded) & (ref["sin3"] >= math.sin(band))
    r = ref["r5"]
    accepted = (r >= inner[:, None]) & (r <= outer[:, None]) & (r > d4)
    assert accepted.sum() > 1000
    assert not np.any(accepted & ~admissible), "a position the bounds accept is not admissible"
    if vertical:  # the bounds are the boundary (the folded side's beyond the inner bound only)
        assert np.all(accepted[admissible & (r > d4 + 1e-6) & (r >= inner[:, None])])
    else:
        assert accepted.sum() >= 0.6 * (admissible & (r > d4)).sum()


def test_for_a_vertical_tool_the_outer_bound_is_the_boundary():
    """Tool down: just inside the outer bound the elbow keeps its band, just outside it does not."""
    robot, arm, q8, poses = _configurations("ur10", "upright", 40, 11, True)
    band = 0.3
    _, outer = _bounds(robot, q8, poses, band)
    ok = np.isfinite(outer)
    assert ok.sum() > 20
    q8, poses, outer = q8[ok], poses[ok], outer[ok]
    # along the ray from the wrist centre through the row's carriage, the carriage where the wrist centre is at
    # the bound's distance times (1 -+ 1e-6)
    kin = robot.analytic
    w_world = poses[:, :3, 3] - kin.d6 * poses[:, :3, 2]
    joint1 = np.array(robot.axis_xy, float)
    rel = w_world[:, :2] - joint1 - q8[:, :2]
    u = rel / np.linalg.norm(rel, axis=1)[:, None]
    for factor, inside in ((1 - 1e-6, True), (1 + 1e-6, False)):
        carts = (w_world[:, :2] - joint1 - factor * outer[:, None] * u)[:, None, :]
        ref = _reference(arm, robot, q8, poses, carts)
        np.testing.assert_allclose(ref["r5"][:, 0], factor * outer, rtol=1e-9)
        keeps = ref["exists"][:, 0] & (ref["sin3"][:, 0] >= math.sin(band))
        assert np.all(keeps == inside)


DOWN = pin.rpy.rpyToMatrix(math.pi, 0.0, 0.0)


def test_every_iterate_keeps_the_wrist_centre_within_its_disk(monkeypatch):
    """The flange bulges away from the rail's line on an arc (tool down): the first iterate and each convex
    program's law that the procedure accepts keep, at every constraint sample, the wrist centre within the
    outer radius (the bound less its margins; not only within the rows' polygon, which lies inside it)."""
    robot = load_robot("ur10", None, "tool0", mount_placement(*MOUNTS["upright"]), axes=2)
    kin = robot.analytic
    arm = make_arm("ur10")
    # taught: the carriage at (0.3, 0) and (1.7, 0) with the flange at (0.5, 0.6, 0.3) and (1.5, 0.6, 0.3)
    qs = []
    for cart, xyz in (((0.3, 0.0), (0.5, 0.6, 0.3)), ((1.7, 0.0), (1.5, 0.6, 0.3))):
        pose = np.eye(4)
        pose[:3, :3], pose[:3, 3] = DOWN, xyz
        pose[1, 3] -= cart[1]
        ik = arm.solve(pose[None], np.array([cart[0]]), (1, 1, 1))
        assert ik.exists[0]
        qs.append(np.r_[cart, ik.q[0]])
    qa, qb = qs
    qb[2:] = qa[2:] + (qb[2:] - qa[2:] + math.pi) % (2 * math.pi) - math.pi
    motion = segment_motion(1, "A", "B", qa, qb, robot.flange_in_world(qa), robot.flange_in_world(qb), "arc",
                            np.array([1.0, 1.4, 0.3]), "quintic", 0.0, 12.0, 0.02)
    problem = CartProblem(robot, (motion,), ((0.0, 2.0), (-0.5, 0.5)), (0.3, 0.2), (0.5, 0.5), 0.2, elbow=0.3)
    seen = []
    original = planar._disk_rows

    def recording(data, cart):
        seen.append((data, np.array(cart)))
        return original(data, cart)

    monkeypatch.setattr(planar, "_disk_rows", recording)
    law = planar.solve(problem)
    (segment,) = law.segments
    assert not isinstance(segment, Finding), segment.message
    # planned first without the elbow's bounds (the check then finds the law out of reach), then with them
    steered = [(data, cart) for data, cart in seen if data.outer is not None]
    assert len(steered) >= 2 and len(steered) < len(seen)
    for data, cart in steered:
        within = np.linalg.norm(data.wrist - cart, axis=1)
        assert np.all(within <= data.outer + 1e-12)
    # the law: the wrist centre comes to its bound (the elbow binds) and the carriage leaves the rail's line
    final = segment.positions
    assert final[:, 1].max() > 0.1
    times = problem.grids[0]
    positions, rotations = motion.pose_at(times)
    cart = segment.at(times)[0]
    sols = kin.solve(robot_targets(robot, positions, rotations, cart))[:, int(branch_of(kin, qa[2:]))]
    assert np.all(np.isfinite(sols))
    assert np.abs(np.sin(sols[:, 2])).min() >= math.sin(0.3)
    assert np.abs(np.sin(sols[:, 2])).min() < math.sin(0.3) + 1e-3


def robot_targets(robot, positions, rotations, cart):
    """The arm's targets for world flange poses with the carriage at ``cart`` (N, 2) [m]."""
    from cobotplan.robot.model import base_targets

    shifted = np.array(positions, float)
    shifted[:, :2] -= cart
    return base_targets(robot, shifted, rotations, np.zeros(len(cart)))


def test_a_law_that_passes_without_the_elbows_bounds_is_planned_without_them(monkeypatch):
    """tests/data/two_axes/planar_xy.yaml (a tilted tool, its wrist centre high above the shoulder, where the
    bound on the elbow's span is far short of the truth) plans as before: its law never asks for the bounds."""
    from two_axes import PLANAR_XY

    from cobotplan.plan import plan_program
    from cobotplan.program import load_program

    def refuse(*args, **kwargs):
        raise AssertionError("the elbow's bounds were asked for")

    program = load_program(PLANAR_XY)
    monkeypatch.setattr(planar, "span_bounds", refuse)
    result = plan_program(program)
    assert result.ok, result.findings
    monkeypatch.undo()
    # and with them segment B -> C could not keep to the elbow's disk: the bound at some instant
    # leaves less than the law's own distance
    problem = result.problem
    geo = planar._geometry(problem, 1, 0.0, 0.0, 0.0, elbow=True)
    assert not isinstance(geo, Finding) and geo.outer_bound is not None
    law_distance = np.linalg.norm(geo.wrist - result_cart(result, problem, 1, geo.times), axis=1)
    assert np.any(law_distance > geo.outer_bound)


def result_cart(result, problem, j: int, times: np.ndarray) -> np.ndarray:
    """The plan's carriage (x, y) [m] at ``times`` of segment ``j``, interpolated from its rows."""
    rows = result.trajectory
    t, q = np.asarray(rows.times), np.asarray(rows.joints)
    return np.column_stack([np.interp(times, t, q[:, 0]), np.interp(times, t, q[:, 1])])


@pytest.mark.parametrize("model", ["ur10", "ur3"])
def test_a_band_edge_line_separates_joint_1_angles_where_the_wrist_band_rows_use_it(model):
    """The fact the wrist band's rows rest on, held against the reference's closed-form q1: for an angle θ, the
    carriage positions with q1 = θ are the half-line ρ · z1(θ) = d4, s ρ · x1(θ) >= 0 (ρ the wrist centre seen
    from joint 1's axis, DH base), and within s ρ · x1(θ) >= 0 the sign of s (ρ · z1(θ) - d4) is that of
    θ - q1 (wrapped)."""
    from reference.kinematics import DH, solve_branch

    dh = DH[model]
    d4, d6 = dh[3], dh[5]
    rng = np.random.default_rng(5)
    rho = rng.uniform(-1.0, 1.0, (20000, 2))
    rho = rho[np.hypot(rho[:, 0], rho[:, 1]) > d4 * 1.001]
    targets = np.tile(np.eye(4), (len(rho), 1, 1))
    targets[:, :3, :3] = np.diag([1.0, -1.0, -1.0])  # tool down: p = p5 + d6 z, z = -z_base
    targets[:, 0, 3], targets[:, 1, 3], targets[:, 2, 3] = rho[:, 0], rho[:, 1], 0.3 - d6
    checked = 0
    for s1 in (1, -1):
        q1 = solve_branch(targets, dh, (s1, 1, 1)).q[:, 0]
        ok = np.isfinite(q1)
        x1 = np.column_stack([np.cos(q1), np.sin(q1)])
        s = np.sign(np.sum(rho * x1, axis=1))[ok]  # the branch's shoulder sign: vx = ρ · x1(q1)
        assert np.all(s == s[0])
        for theta in rng.uniform(-math.pi, math.pi, 40):
            z1 = np.array([math.sin(theta), -math.cos(theta)])
            ahead = s[0] * rho[ok] @ np.array([math.cos(theta), math.sin(theta)]) >= 0.0
            side = s[0] * (rho[ok] @ z1 - d4)
            dq = wrap_angle(theta - q1[ok])
            sel = ahead & (np.abs(side) > 1e-9) & (np.abs(dq) > 1e-9)
            assert np.all(np.sign(side[sel]) == np.sign(dq[sel]))
            checked += int(sel.sum())
    assert checked > 100000
