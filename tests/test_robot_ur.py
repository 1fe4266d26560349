"""Closed-form UR inverse kinematics (cobotplan.robot.ur) checked against pinocchio's FK."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from cobotplan.robot import load_robot, mount_placement
from cobotplan.robot.model import _erd_urdf
from cobotplan.robot.ur import URKinematics, fit, pose_errors, wrap_angle

TOL = 1e-9  # m and rad
TWO_PI = 2.0 * np.pi

# example-robot-data's loader table maps "ur3" to the UR5 URDF, so the real UR3 URDF is
# also loaded by path ("ur3_urdf"). The e-series models are built from UR's DH table.
CB_ROBOTS = ["ur3", "ur5", "ur10", "ur3_urdf"]
E_SERIES = ["ur3e", "ur5e", "ur10e", "ur16e", "ur20", "ur30"]
ROBOTS = CB_ROBOTS + E_SERIES

#: A 150 mm tool along the flange's z axis, and one offset and turned every way.
TCP_150 = pin.SE3(np.eye(3), np.array([0.0, 0.0, 0.15]))
TCP_SKEW = pin.SE3(pin.rpy.rpyToMatrix(0.3, -0.5, 1.2), np.array([0.04, -0.03, 0.15]))


def _load(name: str, flange: str = "tool0", tcp: pin.SE3 | None = None):
    mount = mount_placement([0, 0, 0], [0, 0, 0])
    if name == "ur3_urdf":
        path = _erd_urdf("ur5").with_name("ur3_robot.urdf")
        return load_robot(None, str(path), flange, mount, tcp=tcp)
    return load_robot(name, None, flange, mount, tcp=tcp)


@pytest.fixture(scope="module", params=ROBOTS)
def robot(request):
    return _load(request.param)


@pytest.fixture(scope="module")
def kin(robot) -> URKinematics:
    k = fit(robot.model, robot.flange_id)
    assert k is not None
    return k


def _pin_fk(robot, qs) -> np.ndarray:
    return np.array([robot.flange_in_base(q).homogeneous for q in qs])


def _random_q(n: int, seed: int, span: float = np.pi) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-span, span, (n, 6))


def _line_poses(T0: np.ndarray, dp, rotvec, n: int) -> np.ndarray:
    """Straight line from T0 by dp [m], orientation slerped from R0 to R0 exp(rotvec)."""
    s = np.linspace(0.0, 1.0, n)
    out = np.repeat(T0[None], n, axis=0)
    for i, si in enumerate(s):
        out[i, :3, :3] = T0[:3, :3] @ pin.exp3(si * np.asarray(rotvec, dtype=float))
        out[i, :3, 3] = T0[:3, 3] + si * np.asarray(dp, dtype=float)
    return out


# -- fit -------------------------------------------------------------------------------


def test_fit_is_deterministic_and_reproduces_the_model(robot):
    """The fit is a pure function of the model (no timing claim: speed lives in benchmarks/)."""
    k = fit(robot.model, robot.flange_id)
    assert isinstance(k, URKinematics)
    again = fit(robot.model, robot.flange_id)
    assert again.dh == k.dh
    q = np.random.default_rng(7).uniform(-np.pi, np.pi, (20, 6))
    for row, pose in zip(q, k.forward(q)):
        np.testing.assert_allclose(pose, robot.flange_in_base(row).homogeneous, atol=1e-12)


@pytest.mark.parametrize("name", CB_ROBOTS)
def test_dh_parameters_match_urdf_geometry(name):
    """DH lengths against the joint placements of the pinocchio model (UR URDF layout)."""
    robot = _load(name)
    kin = fit(robot.model, robot.flange_id)
    jp = [robot.model.jointPlacements[i].translation for i in range(7)]
    tool = robot.model.frames[robot.flange_id].placement.translation
    assert kin.d1 == pytest.approx(jp[1][2], abs=1e-12)
    assert kin.a2 == pytest.approx(-jp[3][2], abs=1e-12)
    assert kin.a3 == pytest.approx(-jp[4][2], abs=1e-12)
    assert kin.d4 == pytest.approx(jp[2][1] + jp[3][1] + jp[5][1], abs=1e-12)
    assert kin.d5 == pytest.approx(jp[6][2], abs=1e-12)
    assert kin.d6 == pytest.approx(tool[1], abs=1e-12)


def test_model_ur3_loads_the_ur3_urdf():
    """example-robot-data's table maps "ur3" to the UR5 URDF; cobotplan loads the real UR3."""
    assert fit(_load("ur3").model, _load("ur3").flange_id).name == "ur3"
    assert fit(_load("ur3_urdf").model, _load("ur3_urdf").flange_id).name == "ur3"


@pytest.mark.parametrize("name", CB_ROBOTS)
@pytest.mark.parametrize("frame", ["ee_link", "wrist_2_link", "wrist_3_link", "base"])
def test_fit_rejects_frames_other_than_the_flange(name, frame):
    r = _load(name, flange=frame)
    if frame == "ee_link":  # same origin as tool0 but a different orientation
        tool0 = _load(name).flange_in_base(np.zeros(6)).homogeneous
        assert not np.allclose(r.flange_in_base(np.zeros(6)).homogeneous, tool0)
    assert fit(r.model, r.flange_id) is None


def test_fit_rejects_a_tool_offset_and_a_perturbed_arm():
    r = _load("ur10")
    m = r.model.copy()
    flange = m.frames[r.flange_id]
    tcp = flange.placement * pin.SE3(np.eye(3), np.array([0.0, 0.0, 0.05]))
    fid = m.addFrame(pin.Frame("tcp", flange.parentJoint, r.flange_id, tcp, pin.FrameType.OP_FRAME))
    assert fit(m, fid) is None
    m2 = r.model.copy()
    m2.jointPlacements[5] = m2.jointPlacements[5] * pin.SE3(np.eye(3), np.array([0, 1e-6, 0]))
    assert fit(m2, r.flange_id) is None


def test_fit_rejects_non_ur_models():
    panda = pin.buildModelFromUrdf(str(_erd_urdf("panda")))
    assert fit(panda, panda.nframes - 1) is None
    assert fit(_load("ur10").model, 10_000) is None


def test_fit_absorbs_a_base_offset_and_ik_still_exact():
    r = _load("ur5")
    m = r.model.copy()
    offset = pin.SE3(pin.rpy.rpyToMatrix(0.0, 0.0, 0.7), np.array([0.1, -0.2, 0.3]))
    m.jointPlacements[1] = offset * m.jointPlacements[1]
    k = fit(m, r.flange_id)
    assert k is not None and k.name == "ur5"
    d = m.createData()
    qs = _random_q(50, 3)
    T = []
    for q in qs:
        pin.forwardKinematics(m, d, q)
        T.append(pin.updateFramePlacement(m, d, r.flange_id).homogeneous)
    T = np.array(T)
    sols = k.solve(T)
    ok = np.isfinite(sols[..., 0])
    dp, dr = pose_errors(k.forward(sols[ok]), np.repeat(T[:, None], 8, axis=1)[ok])
    assert dp.max() < TOL and dr.max() < TOL


@pytest.mark.parametrize("name", E_SERIES)
@pytest.mark.parametrize("frame", ["ee_link", "base", "base_link", "wrist_1_joint", "wrist_2_joint"])
def test_fit_rejects_other_frames_of_the_dh_models(name, frame):
    r = _load(name, flange=frame)
    assert fit(r.model, r.flange_id) is None
    # joint 6's frame is the DH flange, as tool0 is
    assert fit(r.model, r.model.getFrameId("wrist_3_joint")).name == name


@pytest.mark.parametrize("name", ROBOTS)
def test_fit_names_the_model(name):
    r = _load(name)
    assert fit(r.model, r.flange_id).name == name.removesuffix("_urdf")


# -- forward / solve -------------------------------------------------------------------


def test_forward_matches_pinocchio(robot, kin):
    qs = _random_q(200, 1, span=TWO_PI)
    dp, dr = pose_errors(kin.forward(qs), _pin_fk(robot, qs))
    assert dp.max() < TOL and dr.max() < TOL


def test_every_solution_reaches_the_target(robot, kin):
    qs = _random_q(300, 2)
    T = _pin_fk(robot, qs)
    sols = kin.solve(T)
    assert sols.shape == (300, 8, 6)
    ok = np.all(np.isfinite(sols), axis=2)
    assert ok.any(axis=1).all()  # FK poses are reachable
    assert np.all(np.isnan(sols[~ok]))  # a branch is either complete or all NaN
    assert np.all((sols[ok] > -np.pi) & (sols[ok] <= np.pi))
    target = np.repeat(T[:, None], 8, axis=1)[ok]
    for fk in (kin.forward(sols[ok]), _pin_fk(robot, sols[ok])):
        dp, dr = pose_errors(fk, target)
        assert dp.max() < TOL and dr.max() < TOL


def test_the_original_configuration_is_among_the_solutions(robot, kin):
    qs = _random_q(300, 4, span=TWO_PI)
    # exact DH poses: the recovered joints are limited only by rounding and conditioning
    def recovery_error(T):
        diff = np.abs(wrap_angle(kin.solve(T) - qs[:, None])).max(axis=2)
        return np.nanmin(diff, axis=1).max()

    assert recovery_error(kin.forward(qs)) < TOL
    # pinocchio's poses differ from exact DH by ~1e-11 (the URDF writes pi/2 with 12
    # digits); near-singular samples amplify that in joint space
    assert recovery_error(_pin_fk(robot, qs)) < 1e-6


@pytest.mark.parametrize("q5", [0.0, 1e-13, -1e-13, np.pi, 1e-7])
def test_wrist_singular_poses_give_finite_exact_solutions(robot, kin, q5):
    qs = _random_q(200, 5)
    qs[:, 4] = q5
    T = _pin_fk(robot, qs)
    sols = kin.solve(T, q6_ref=qs[:, 5])
    ok = np.all(np.isfinite(sols), axis=2)
    assert ok.any(axis=1).all()
    dp, dr = pose_errors(_pin_fk(robot, sols[ok]), np.repeat(T[:, None], 8, axis=1)[ok])
    assert dp.max() < TOL and dr.max() < TOL
    # default q6_ref: the same branches reachable (q6 moved off 0 where the elbow needs it)
    sols0 = kin.solve(T)
    assert np.all(np.isfinite(sols0[..., 0]) == np.isfinite(sols[..., 0]))
    ok0 = np.isfinite(sols0[..., 0])
    dp, dr = pose_errors(_pin_fk(robot, sols0[ok0]), np.repeat(T[:, None], 8, axis=1)[ok0])
    assert dp.max() < TOL and dr.max() < TOL


@pytest.mark.parametrize("tcp", [None, TCP_150, TCP_SKEW], ids=["flange", "tcp150", "tcp_skew"])
@pytest.mark.parametrize("name", ROBOTS)
def test_all_eight_branches_reproduce_tcp_poses(name, tcp):
    """IK for the flange target of a TCP pose (T_tcp tcp^-1): every branch puts the TCP back.

    The poses are pinocchio's FK of the TCP frame at random joints; the check is
    pinocchio's FK of each solution's TCP. Where all 8 branches reach (most poses), all 8
    are checked; the original joints are among the solutions.
    """
    robot = _load(name, tcp=tcp)
    kin = robot.analytic
    qs = _random_q(300, 7)
    T_tcp = np.array([robot.tcp_in_base(q).homogeneous for q in qs])
    sols = kin.solve(robot.tcp_to_flange(T_tcp))
    ok = np.all(np.isfinite(sols), axis=2)
    full = ok.all(axis=1)
    assert full.mean() > 0.6 and ok.any(axis=1).all()
    fk = np.array([robot.tcp_in_base(q).homogeneous for q in sols[ok]])
    dp, dr = pose_errors(fk, np.repeat(T_tcp[:, None], 8, axis=1)[ok])
    assert dp.max() < TOL and dr.max() < TOL
    recovered = np.nanmin(np.abs(wrap_angle(sols - qs[:, None])).max(axis=2), axis=1)
    assert recovered.max() < 1e-6


def test_unreachable_poses_are_nan_and_do_not_raise(kin):
    far = np.eye(4)[None].repeat(2, axis=0)
    far[0, :3, 3] = [5.0, 0.0, 0.0]  # beyond reach
    far[1, :3, 3] = [0.0, 0.0, 0.0]  # wrist centre on joint 1's axis: inside the d4 cylinder
    far[1, :3, :3] = np.diag([1.0, -1.0, -1.0])
    sols = kin.solve(far)
    assert sols.shape == (2, 8, 6) and np.all(np.isnan(sols))
    assert np.all(np.isnan(kin.solve(np.full((1, 4, 4), np.nan))))


def test_bad_shapes_raise_value_error(kin):
    with pytest.raises(ValueError):
        kin.solve(np.eye(4))
    with pytest.raises(ValueError):
        kin.forward(np.zeros(6))
    with pytest.raises(ValueError):
        kin.track(np.eye(4)[None], np.zeros(5))
    with pytest.raises(ValueError):
        kin.track(np.zeros((0, 4, 4)), np.zeros(6))
    with pytest.raises(ValueError):
        kin.track(np.zeros((3, 3, 4)), np.zeros(6))


# -- track -----------------------------------------------------------------------------

Q0 = np.array([0.3, -1.2, 1.5, -1.9, -1.57, 0.4])


def _check_track(robot, kin, T, q_start, max_joint_step):
    q, max_step = kin.track(T, q_start)
    assert q.shape == (len(T), 6)
    assert np.all(np.isfinite(q))
    assert np.abs(q[0] - q_start).max() < 1e-9
    steps = np.abs(np.diff(q, axis=0))
    assert max_step == pytest.approx(steps.max(), abs=1e-15)
    assert max_step < max_joint_step
    dp, dr = pose_errors(_pin_fk(robot, q), T)
    assert dp.max() < TOL and dr.max() < TOL
    return q


@pytest.mark.parametrize("shift", [np.zeros(6), np.array([TWO_PI, 0, 0, 0, 0, 0]),
                                   np.array([TWO_PI, 0, -TWO_PI, 0, 0, 2 * TWO_PI])])
@pytest.mark.parametrize("rotvec", [(0.0, 0.0, 0.0), (0.1, -0.2, 0.3)])
def test_track_straight_line(robot, kin, shift, rotvec):
    T0 = robot.flange_in_base(Q0).homogeneous
    inward = -T0[:3, 3] * np.array([1.0, 1.0, 0.0])
    for dp in ((0.0, 0.0, -0.2), 0.2 * inward / np.linalg.norm(inward)):
        T = _line_poses(T0, dp, rotvec, 101)
        assert np.isfinite(kin.solve(T)[..., 0]).any(axis=1).all(), "test path must be reachable"
        q_start = Q0 + shift
        q = _check_track(robot, kin, T, q_start, max_joint_step=0.05)
        # the same branch all along, and the 2*pi offsets of q_start kept
        assert np.all(np.abs(q - q_start) < np.pi)


@pytest.mark.parametrize("n", [81, 80])
def test_track_across_the_wrist_singularity(robot, kin, n):
    """A joint path with q5 crossing 0 (at a sample for odd n, between two for even n).

    The followed branch (sign of sin q5) must be swapped there; the only continuous
    answer is the joint path itself.
    """
    s = np.linspace(0.0, 1.0, n)[:, None]
    qa = np.array([0.2, -1.3, 1.4, -1.0, 0.4, 0.3])
    qb = np.array([0.4, -1.1, 1.2, -0.8, -0.4, 0.6])
    qs = qa + s * (qb - qa)
    assert n % 2 == 0 or qs[n // 2, 4] == pytest.approx(0.0, abs=1e-15)
    T = _pin_fk(robot, qs)
    step = np.abs(np.diff(qs, axis=0)).max()
    q = _check_track(robot, kin, T, qa, max_joint_step=1.5 * step)
    # away from the singular sample the continuous solution is unique: the joint path;
    # at it only q2..q4 + q6 are constrained and track keeps q6 from the previous row
    regular = np.abs(qs[:, 4]) > 1e-6
    assert np.abs(q - qs)[regular].max() < 1e-6
    if (~regular).any():
        assert np.abs(q - qs)[~regular].max() < 3 * step
        assert np.abs(q[~regular, 5] - q[np.nonzero(~regular)[0] - 1, 5]).max() < 1e-12


def test_track_along_a_singular_stretch(robot, kin):
    """q5 = 0 on every sample: q6 is free at each pose; the result must stay continuous."""
    n = 201
    s = np.linspace(0.0, 1.0, n)[:, None]
    qa = np.array([0.2, -1.3, 1.4, -1.0, 0.0, 0.3])
    qb = np.array([0.6, -1.1, 1.2, -0.6, 0.0, 1.3])
    qs = qa + s * (qb - qa)
    T = _pin_fk(robot, qs)
    step = np.abs(np.diff(qs, axis=0)).max()
    _check_track(robot, kin, T, qa, max_joint_step=5 * step)


def test_track_start_pose_not_exactly_q_start(robot, kin):
    T0 = robot.flange_in_base(Q0).homogeneous
    T = _line_poses(T0, (0.0, 0.0, -0.1), (0.0, 0.0, 0.0), 21)
    q, max_step = kin.track(T, Q0 + 0.01)
    assert np.all(np.isfinite(q)) and max_step < 0.05
    assert np.abs(q[0] - Q0).max() < 1e-6  # the IK solution nearest to the seed
    dp, dr = pose_errors(_pin_fk(robot, q), T)
    assert dp.max() < TOL and dr.max() < TOL


def test_track_nan_rows_from_the_first_unreachable_pose(robot, kin):
    T0 = robot.flange_in_base(Q0).homogeneous
    outward = T0[:3, 3] * np.array([1.0, 1.0, 0.0])
    T = _line_poses(T0, 3.0 * outward / np.linalg.norm(outward), (0.0, 0.0, 0.0), 61)
    reach = np.isfinite(kin.solve(T)[..., 0]).any(axis=1)
    first = int(np.argmin(reach))
    assert 0 < first < len(T) and not reach[first]
    q, max_step = kin.track(T, Q0)
    assert np.all(np.isnan(q[first:]))
    assert np.all(np.isfinite(q[:first]))
    assert np.isfinite(max_step)
    dp, dr = pose_errors(_pin_fk(robot, q[:first]), T[:first])
    assert dp.max() < TOL and dr.max() < TOL


# -- one branch, and the forward kinematics written out -------------------------------------


def _dh_product(kin: URKinematics, q: np.ndarray) -> np.ndarray:
    """T_dh(q) as the product A_1 ... A_6 of the standard DH transforms Rz(q) Tz(d) Tx(a) Rx(alpha)."""
    a = (0.0, kin.a2, kin.a3, 0.0, 0.0, 0.0)
    d = (kin.d1, 0.0, 0.0, kin.d4, kin.d5, kin.d6)
    alpha = (np.pi / 2, 0.0, 0.0, np.pi / 2, -np.pi / 2, 0.0)
    out = np.eye(4)
    for i in range(6):
        rz = pin.SE3(pin.rpy.rpyToMatrix(0.0, 0.0, q[i]), np.zeros(3))
        tz = pin.SE3(np.eye(3), np.array([a[i], 0.0, d[i]]))
        rx = pin.SE3(pin.rpy.rpyToMatrix(alpha[i], 0.0, 0.0), np.zeros(3))
        out = out @ (rz * tz * rx).homogeneous
    return out


@pytest.mark.parametrize("name", ["ur3", "ur10", "ur5e", "ur20"])
def test_forward_dh_is_the_product_of_the_six_dh_transforms(name):
    kin = URKinematics.named(name)
    qs = _random_q(300, 7, span=2 * TWO_PI)
    ours = kin.forward_dh(qs)
    np.testing.assert_allclose(ours, np.array([_dh_product(kin, q) for q in qs]), atol=1e-14, rtol=0)
    np.testing.assert_array_equal(ours[:, 3], np.tile([0.0, 0.0, 0.0, 1.0], (len(qs), 1)))


def test_one_branch_is_the_eight_solutions_column(robot, kin):
    """_solve(branch=b) is column b of the eight solutions and their |sin q5|, to the bit, on poses of
    every kind: ordinary, at and next to the wrist singularity (q6 from the reference), out of reach."""
    qs = _random_q(400, 11)
    qs[:60, 4] = 0.0
    qs[60:120, 4] = 3e-11
    qs[120:160, 4] = np.pi
    T = _pin_fk(robot, qs)
    T[160:200, :3, 3] *= 4.0  # beyond the arm's reach
    T[200:240, :2, 3] *= 1e-3  # the wrist centre on joint 1's axis
    ref = np.random.default_rng(3).uniform(-np.pi, np.pi, len(T))
    for q6_ref, singular in ((None, 1e-10), (ref, 1e-6)):
        sols, s5 = kin._solve(T, q6_ref, singular)
        for b in range(8):
            one, s5_one = kin._solve(T, q6_ref, singular, branch=b)
            np.testing.assert_array_equal(one, sols[:, b])
            np.testing.assert_array_equal(s5_one, s5[:, b])
