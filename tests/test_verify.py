"""The measurement of rows (cobotplan.verify): the arm measured at the rows from the rows alone, between dense rows
only where it can matter, and rows that leave the taught configuration are a reach failure (the linear law on
ur3_inner_reach, through ``plan``, against pinocchio's wrist centre)."""

from pathlib import Path

import numpy as np
import yaml
from typer.testing import CliRunner

from cobotplan import verify
from cobotplan.cli import app
from cobotplan.plan import plan_program
from cobotplan.program import load_program

PROGRAMS = Path(__file__).resolve().parent.parent / "programs"


def planned(path: Path, tmp_path: Path | None = None, step: float | None = None):
    if step is not None:
        data = yaml.safe_load(path.read_text())
        data["planner"]["step"] = step
        path = tmp_path / path.name
        path.write_text(yaml.safe_dump(data))
    plan = plan_program(load_program(path))
    assert plan.ok
    return plan


def test_the_arm_at_the_rows_agrees_with_the_taught_branch_at_the_motion_law():
    """|sin q5|, |sin q3| and the wrist centre's reach gap from the rows' forward kinematics equal the
    closed-form geometry of the taught branch at the motion law's poses with the rows' cart."""
    for name in ("ur10_wrist_band", "ur5_elbow_stretch", "ur3_inner_reach", "ur10_inverted"):
        plan = planned(PROGRAMS / f"{name}.yaml")
        robot = plan.robot
        for seg in plan.segments:
            rows, motion = seg.joints, seg.motion
            values, gap, lost = verify.arm_at_rows(robot, motion, robot.flange_poses_world(rows), rows)
            geometry, x = verify.branch_geometry(robot, motion, motion.times, verify.cart_columns(rows))
            np.testing.assert_allclose(values[:, 0], geometry.wrist_sine(x), atol=1e-9)
            np.testing.assert_allclose(values[:, 1], geometry.elbow_sine(x), atol=1e-9)
            np.testing.assert_allclose(gap, geometry.shoulder_distance(x) - robot.analytic.d4, atol=1e-9)
            assert not lost.any()


def test_between_dense_rows_only_the_intervals_near_a_band_are_sampled(tmp_path):
    """At 20,000 row intervals the check between rows samples only the intervals near the wrist band:
    there it equals the full check, and elsewhere it stays far above the band, as the full check does."""
    plan = planned(PROGRAMS / "ur10_wrist_band.yaml", tmp_path, step=5e-4)
    robot, seg = plan.robot, plan.segments[0]
    rows, motion, law = seg.joints, seg.motion, seg.cart
    assert (len(rows) - 1) * verify.ARM_SUBSTEPS > verify.ARM_POINTS
    band = float(load_program(PROGRAMS / "ur10_wrist_band.yaml").singularity.wrist)
    values, gap, _ = verify.arm_at_rows(robot, motion, robot.flange_poses_world(rows), rows)
    sines = (np.sin(band), 0.0)
    cart_at = lambda t: law.at(t)[0]  # noqa: E731
    pruned = verify._arm_between(robot, motion, motion.times, rows, cart_at, (values, gap), sines)
    full = verify._arm_between(robot, motion, motion.times, rows, cart_at)
    near = verify._near(gap, 0.0) | verify._near(values[:, 0], sines[0]) | verify._near(values[:, 1], 0.0)
    assert 0 < near.sum() < 0.5 * len(near)  # the band binds somewhere, and most intervals are far from it
    np.testing.assert_array_equal(pruned[near], full[near])
    far = ~near
    assert np.all(full[far, 0] > sines[0] + verify.ARM_NEAR_PAD / 2)
    assert np.all(np.abs(pruned[far] - full[far]) <= np.abs(np.diff(values, axis=0))[far] + 1e-12)
    assert pruned[:, 0].min() == full[:, 0].min()


# -- rows that leave the taught configuration, through plan ----------------------------------------------------


runner = CliRunner()


def test_rows_that_leave_the_taught_configuration_are_a_reach_failure():
    """The linear cart law on ur3_inner_reach drives the wrist centre into joint 1's reach hole: the
    refusal says when, at the rows, and pinocchio's wrist centre with the cart on that law agrees."""
    path = PROGRAMS / "ur3_inner_reach.yaml"
    result = runner.invoke(app, ["plan", str(path), "--method", "linear"])
    line = next(x for x in result.output.splitlines() if "taught configuration" in x)
    assert result.exit_code == 1 and "the rows change configuration there" in line
    t0, t1 = (float(v) for v in line.split("from t = ")[1].split(" s")[0].split(" to "))
    data = yaml.safe_load(path.read_text())
    assert data["waypoints"][1]["joints"][0] == data["waypoints"][0]["joints"][0]  # the linear law holds the cart
    assert 0.0 < t0 < t1 < data["waypoints"][1]["duration"]
    # the wrist centre W = P - d6 z6 of the flange on its motion law (d6: pinocchio's wrist_3_link to
    # tool0), the cart held: inside d4 from t0 to t1, outside just before and after
    import pinocchio as pin

    from cobotplan.plan import prepare
    from cobotplan.program import load_program

    robot, motions = prepare(load_program(path))
    model, pdata = robot.model, robot.model.createData()
    pin.forwardKinematics(model, pdata, np.zeros(6))
    pin.updateFramePlacements(model, pdata)
    wrist, tool = pdata.oMf[model.getFrameId("wrist_3_link")], pdata.oMf[model.getFrameId(robot.flange)]
    d6 = float(np.linalg.norm(wrist.actInv(tool.translation)))
    step = motions[0].dt
    times = np.array([t0 - step, t0, 0.5 * (t0 + t1), t1, t1 + step])
    positions, rotations = motions[0].pose_at(times)
    w = positions - d6 * rotations[:, :, 2]
    axis = robot.base_in_world([data["waypoints"][0]["joints"][0]]).translation  # joint 1's axis: the base's z
    d4 = abs(float(wrist.translation[1]))
    inside = np.hypot(w[:, 0] - axis[0], w[:, 1] - axis[1]) < d4
    assert list(inside) == [False, True, True, True, False]


def _fields(m: verify.Measurement) -> dict:
    return {k: getattr(m, k) for k in verify.Measurement.__dataclass_fields__}


def _assert_same(a: verify.Measurement, b: verify.Measurement) -> None:
    for (key, x), y in zip(_fields(a).items(), _fields(b).values()):
        if isinstance(x, verify.Neighbours):
            np.testing.assert_equal((x.before, x.previous, x.rest), (y.before, y.previous, y.rest), err_msg=key)
        elif isinstance(x, np.ndarray) or isinstance(y, np.ndarray):
            np.testing.assert_array_equal(x, y, err_msg=key)
        else:
            assert x == y or (x != x and y != y), key  # NaN residuals equal too


def test_measuring_in_chunks_gives_the_same_figures(monkeypatch):
    """The rows' figures computed a few rows at a time (and the clearance between them a few intervals
    at a time) are those computed at once, to the bit, on the planner's grid and on another grid."""
    for name in ("ur5_arc", "ur10_multi_segment", "ur10_wrist_band"):
        plan = planned(PROGRAMS / f"{name}.yaml")
        robot, segments = plan.robot, plan.segments
        for j, seg in enumerate(segments):
            motion, rows = seg.motion, seg.joints
            previous = None if j == 0 else (float(segments[j - 1].motion.times[-2]), segments[j - 1].joints[-2])
            rest = (j == 0, j == len(segments) - 1)
            kw = dict(previous=previous, cart_at=lambda t, law=seg.cart: law.at(t)[0], rest=rest, bands=(0.1, 0.1))
            whole = verify.measure(robot, motion, motion.times, rows, 1e-12, **kw)
            other = motion.times.copy()  # not the motion's own grid: the law's poses are recomputed
            poses = motion.pose_at(other)
            whole_other = verify.measure(robot, motion, other, rows, 1e-12, **kw)
            given = verify.measure(robot, motion, other, rows, 1e-12, law_poses=poses, **kw)
            with monkeypatch.context() as patch:
                patch.setattr(verify, "MEASURE_CHUNK", 7)
                _assert_same(verify.measure(robot, motion, motion.times, rows, 1e-12, **kw), whole)
                _assert_same(verify.measure(robot, motion, other, rows, 1e-12, **kw), whole_other)
            _assert_same(given, whole_other)
            for m in (whole, whole_other):  # the peaks kept are those of the speeds and accelerations
                np.testing.assert_array_equal(m.speed_peaks, np.abs(m.speeds).max(axis=0, initial=0.0))
                acc = m.accelerations
                if len(acc):
                    np.testing.assert_array_equal(m.acceleration_peaks, np.abs(acc).max(axis=0))
                    np.testing.assert_array_equal(m.acceleration_peak_rows, np.abs(acc).argmax(axis=0))
                assert len(m.acceleration_times) == len(acc)
            np.testing.assert_allclose(whole_other.timing_error, whole.timing_error, rtol=0, atol=1e-12)


def _reference_accelerations(times, rows, previous, rest):
    """The accelerations at the rows as second differences of the rows with their neighbours joined."""
    acc_t, acc_q = times, rows
    if previous is not None:
        acc_t, acc_q = np.concatenate(([previous[0]], times)), np.vstack([previous[1], rows])
    if len(times) > 1 and rest[0]:
        acc_t, acc_q = np.concatenate(([2.0 * times[0] - times[1]], acc_t)), np.vstack([rows[:1], acc_q])
    if len(times) > 1 and rest[1]:
        acc_t, acc_q = np.concatenate((acc_t, [2.0 * times[-1] - times[-2]])), np.vstack([acc_q, rows[-1:]])
    if len(acc_t) <= 2:
        return np.zeros((0, rows.shape[1])), np.zeros(0)
    v = np.diff(acc_q, axis=0) / np.diff(acc_t)[:, None]
    return np.diff(v, axis=0) / (0.5 * (acc_t[2:] - acc_t[:-2]))[:, None], acc_t[1:-1]


def test_accelerations_are_second_differences_with_the_neighbours():
    """The accelerations of any block of rows (with the previous row and the rests as neighbours) are
    those of the rows joined with their neighbours, to the bit; their peaks are numpy's max and argmax."""
    rng = np.random.default_rng(5)
    for n in (1, 2, 3, 10):
        times = np.cumsum(rng.uniform(0.01, 0.1, n)) + 1.0
        rows = rng.normal(size=(n, 7))
        for prev in (None, (0.5, rng.normal(size=7))):
            for rest in ((False, False), (True, False), (False, True), (True, True)):
                near = verify.Neighbours(None, prev, rest)
                want, want_t = _reference_accelerations(times, rows, prev, rest)
                count = near.count(n)
                assert count == len(want)
                got, got_t = verify._accelerations(times, rows, near, 0, count)
                np.testing.assert_array_equal(got, want)
                np.testing.assert_array_equal(got_t, want_t)
                np.testing.assert_array_equal(near.times(times)[1:-1], want_t)
                for size in (1, 2, 3):
                    blocks = [verify._accelerations(times, rows, near, a, min(a + size, count))[0]
                              for a in range(0, count, size)]
                    if blocks:
                        np.testing.assert_array_equal(np.concatenate(blocks), want)
                    peak, where = verify._peaks(blocks, 7)
                    if len(want):
                        np.testing.assert_array_equal(peak, np.abs(want).max(axis=0))
                        np.testing.assert_array_equal(where, np.abs(want).argmax(axis=0))
    table = rng.normal(size=(20, 3))
    table[[4, 9], 1] = np.nan
    table[[2, 12], 2] = 7.0  # a tie: the first row
    peak, where = verify._peaks([table[:5], table[5:13], table[13:]], 3)
    np.testing.assert_array_equal(peak, np.abs(table).max(axis=0))
    np.testing.assert_array_equal(where, np.abs(table).argmax(axis=0))


def test_speeds_of_any_block_are_the_differences_of_the_rows():
    rng = np.random.default_rng(8)
    rows = rng.normal(size=(9, 7))
    before = rng.normal(size=7)
    for first, joined in ((None, rows), (before, np.vstack([before, rows]))):
        t = np.cumsum(rng.uniform(0.01, 0.1, len(joined)))
        want = np.diff(joined, axis=0) / np.diff(t)[:, None]
        for size in (1, 2, 5, 20):
            got = np.concatenate([verify._speeds(t, rows, first, a, min(a + size, len(t) - 1))
                                  for a in range(0, len(t) - 1, size)])
            np.testing.assert_array_equal(got, want)


def test_a_joint_out_of_its_limits_is_quoted_at_its_farthest_and_from_when():
    """joint1_beyond_a_turn: the finding quotes the row where joint 1 is farthest beyond its limit (read
    from the rows here) and the first row out, and its time is when the joint leaves its limits."""
    import re

    from cobotplan.findings import Reason

    plan = plan_program(load_program(Path(__file__).resolve().parent / "data" / "edge" / "joint1_beyond_a_turn.yaml"))
    seg = plan.segments[0]
    (finding,) = [f for f in seg.findings if f.reason == Reason.JOINT_LIMITS]
    q1, t = seg.joints[:, 1], seg.motion.times
    upper = plan.robot.upper[0]
    k, first = int(np.argmax(q1)), int(np.flatnonzero(q1 > upper + 1e-9)[0])
    assert 0 < first < k
    found = re.fullmatch(r"shoulder_pan_joint reaches ([0-9.]+) rad at t = ([0-9.]+) s, outside its limits "
                         r"\[-6.2832, 6.2832\] rad \(from t = ([0-9.]+) s\)", finding.message)
    assert found, finding.message
    assert float(found.group(1)) == round(float(q1[k]), 4) and float(found.group(2)) == round(float(t[k]), 3)
    assert float(found.group(3)) == round(float(t[first]), 3) and finding.time == t[first]
