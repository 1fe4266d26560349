"""The controllers' interpolation keeps the plan's clearance and bands: the URScript loop's targets and
joint_trajectory_controller's quintic, replayed by this file's own readers and measured by pinocchio's
forward kinematics, stay at least r_C + margin from joint 1's axis and outside the wrist band at every
controller period; without ``keep`` the same bound of 0.1 mm lets them into the cylinder."""

from __future__ import annotations

import math
from fractions import Fraction
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from conftest import at_rate
from test_outputs_ros2 import points_of_goal, sample
from test_outputs_urscript import run_script, servoj_targets
from typer.testing import CliRunner

from cobotplan.cli import app
from cobotplan.outputs.decimate import Reference
from cobotplan.outputs.ros2 import goal_yaml, ros2_trajectory
from cobotplan.outputs.urscript import urscript_export
from cobotplan.plan import plan_program
from cobotplan.program import load_program
from cobotplan.verify import Bounds

PROGRAMS = Path(__file__).resolve().parent.parent / "programs"


def axis_clearance(robot, arm: np.ndarray) -> np.ndarray:
    """Distance [m] of the flange from joint 1's axis (the z axis of joint 1's frame), per row of arm joints."""
    model, data = robot.model, robot.model.createData()
    assert model.joints[1].shortname() == "JointModelRZ"
    fid = model.getFrameId(robot.flange)
    out = np.empty(len(arm))
    for k, q in enumerate(arm):
        pin.framesForwardKinematics(model, data, np.asarray(q, dtype=float))
        joint1 = data.oMi[1]
        rel = data.oMf[fid].translation - joint1.translation
        axis = joint1.rotation[:, 2]
        out[k] = np.linalg.norm(rel - rel.dot(axis) * axis)
    return out


@pytest.fixture(scope="module")
def paper_125(paper_plan):
    return at_rate(paper_plan, 125.0)


def test_the_script_s_targets_keep_the_plan_s_clearance(paper_plan, paper_125):
    keep = Bounds.of(paper_plan.program)
    traj, robot = paper_125.trajectory, paper_plan.robot
    own = axis_clearance(robot, traj.joints[:, 1:])
    assert own.min() > keep.clearance  # the plan keeps it at its rows ...
    assert own.min() - keep.clearance < 2e-5  # ... by a few micrometres: far less than the 0.1 mm bound
    loose = urscript_export(traj, paper_125.velocities, robot, 1 / 125, "paper")
    kept = urscript_export(traj, paper_125.velocities, robot, 1 / 125, "paper", keep=keep)
    targets, _ = servoj_targets(run_script(loose.text))
    assert axis_clearance(robot, targets).min() < keep.clearance - 5e-5  # the bound alone lets them in
    for float32 in (False, True):
        targets, _ = servoj_targets(run_script(kept.text, float32=float32))
        assert len(targets) == len(traj.times) - 1
        assert axis_clearance(robot, targets).min() >= keep.clearance
    assert len(kept.knots.rows) > len(loose.knots.rows)
    assert kept.decimation.deviation.clearance >= keep.clearance
    assert kept.controller_deviation.unkept_row == -1


def test_the_goal_s_quintic_keeps_the_plan_s_clearance(paper_plan, paper_125):
    keep = Bounds.of(paper_plan.program)
    traj, robot = paper_125.trajectory, paper_plan.robot
    at = np.array([round(Fraction(float(t)) * 10**9) for t in traj.times], dtype=np.int64)
    for given, inside in ((None, True), (keep, False)):
        goal = ros2_trajectory(traj, paper_125.velocities, robot, keep=given)
        _, points = points_of_goal(goal_yaml(goal))
        clearance = axis_clearance(robot, sample(points, at)[:, 1:])
        assert (clearance.min() < keep.clearance) == inside, clearance.min()


def test_the_wrist_band_is_kept_by_both_controllers():
    plan = plan_program(load_program(PROGRAMS / "ur10_wrist_band.yaml"))
    assert plan.ok
    keep = Bounds.of(plan.program)
    assert keep.wrist > 0
    r = at_rate(plan, 125.0)
    kept = urscript_export(r.trajectory, r.velocities, plan.robot, 1 / 125, "wrist", keep=keep)
    targets, _ = servoj_targets(run_script(kept.text, float32=True))
    assert np.abs(np.sin(targets[:, 4])).min() >= math.sin(keep.wrist)
    goal = ros2_trajectory(r.trajectory, r.velocities, plan.robot, keep=keep)
    _, points = points_of_goal(goal_yaml(goal))
    at = np.array([round(Fraction(float(t)) * 10**9) for t in r.trajectory.times], dtype=np.int64)
    assert np.abs(np.sin(sample(points, at)[:, 1 + 4])).min() >= math.sin(keep.wrist)


def test_a_row_that_keeps_less_is_its_own_floor(paper_plan, paper_125):
    """Rows of a refused plan may come nearer than r_C + margin: the interpolation must not come nearer still."""
    traj, robot = paper_125.trajectory, paper_plan.robot
    keep = Bounds.of(paper_plan.program)
    stricter = Bounds(keep.clearance + 0.05, keep.travel, keep.velocity_limits, keep.acceleration_limits)
    reference = Reference(robot, traj.joints, 1, cart=False, keep=stricter)
    own = axis_clearance(robot, traj.joints[:, 1:])
    np.testing.assert_allclose(reference.clearance_own, own, rtol=0, atol=1e-9)
    rows = np.arange(len(traj.times))
    exact = reference.measure(rows, traj.joints[:, 1:])
    assert exact.unkept_row == -1 and exact.flange == 0.0
    nearer = traj.joints[:, 1:].copy()
    k = int(np.argmin(own))
    nearer[k, 0] += 1e-3  # joint 1 moves the flange round its axis, not nearer: kept
    assert reference.measure(rows, nearer).unkept_row == -1
    nearer[k, 2] += 1e-3 * np.sign(nearer[k, 2])  # bending the elbow moves it: nearer or farther
    measured = reference.measure(rows, nearer)
    assert (measured.unkept_row == k) == (axis_clearance(robot, nearer[k:k + 1, :])[0] < own[k])


def test_export_says_how_near_the_axis_the_flange_comes(tmp_path):
    script = tmp_path / "paper.script"
    result = CliRunner().invoke(app, ["export", str(PROGRAMS / "paper_ur10_line.yaml"), "--urscript", str(script)])
    assert result.exit_code == 0, result.output
    line = next(x for x in result.output.splitlines() if x.startswith("wrote"))
    least = float(line.split("flange at least ")[1].split(" m")[0])
    assert 0.2 <= least < 0.2 + 2e-5
    assert "flange at least" in script.read_text()


def _feasible_programs() -> list[Path]:
    return sorted(p for p in PROGRAMS.glob("*.yaml") if not p.name.startswith("infeasible"))


@pytest.mark.parametrize("program", _feasible_programs(), ids=lambda p: p.stem)
def test_every_shipped_program_exports_keeping_its_clearance_and_bands(program):
    """Both controllers' outputs of every program that plans: within the bound, and as clear of the
    singularities as the rows, even where a row keeps only a hair more than a band (ur5_elbow_stretch:
    2e-6 over its elbow band, less than the margin the search keeps for 32-bit arithmetic)."""
    plan = plan_program(load_program(program))
    assert plan.ok, plan.findings
    keep = Bounds.of(plan.program)
    r = at_rate(plan, 125.0)
    arm = r.trajectory.joints[:, plan.robot.axes:]
    script = urscript_export(r.trajectory, r.velocities, plan.robot, 1 / 125, "p", keep=keep)
    goal = ros2_trajectory(r.trajectory, r.velocities, plan.robot, keep=keep)
    for deviation in (script.decimation.deviation, script.controller_deviation, goal.decimation.deviation):
        assert deviation.unkept_row == -1
        assert deviation.clearance >= min(keep.clearance, float(axis_clearance(plan.robot, arm).min())) - 1e-9
