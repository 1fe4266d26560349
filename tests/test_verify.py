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
