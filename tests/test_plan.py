"""The plan (cobotplan.plan): rows at a controller rate (``plan_program(..., rate_hz=)``, ``plan --rate``), the
joining of segments at their waypoint rows, and the progress a plan reports (the cart law, then per segment its
inverse kinematics and its measurement, and again at a rate, so that a long single segment moves the bar too).

The cart law and the motion law are defined at every t, so the rows at a rate are the
plan on another grid. They are checked independently, in the manner of :mod:`props`: forward
kinematics of every row with pinocchio, the taught primitive and timing law recomputed
from the YAML text, clearance from joint 1's axis, taught joints at the rows that fall
on waypoint times, joint limits and speeds, the rail.
"""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yaml
from props import PATH_TOLERANCE, WAYPOINT_TOLERANCE, _joint1_origin, expected_position, flange_world, robot_of, s_of
from scipy.spatial.transform import Rotation, Slerp

from cobotplan.outputs.csv import NUMBER_RELATIVE_ERROR, csv_text
from cobotplan.plan import join_segments, plan_program
from cobotplan.program import load_program

PROGRAMS = Path(__file__).resolve().parent.parent / "programs"
PAPER = PROGRAMS / "paper_ur10_line.yaml"
MULTI = PROGRAMS / "ur10_multi_segment.yaml"
TIGHT = PROGRAMS / "ur10_tight_cart.yaml"
#: A rate whose period (7/300 s) divides neither the paper's 200 s nor 8 s or 38 s.
ODD_RATE = 300.0 / 7.0


def worst(plan, attr, pick=max):
    """A figure over every segment's measurement at the rate."""
    return pick(getattr(m, attr) for m in plan.rate.measurements)


def parse_csv(text: str) -> tuple[list[str], np.ndarray]:
    rows = list(csv.reader(io.StringIO(text)))
    return rows[0], np.array([[float(v) for v in r] for r in rows[1:]])


def waypoint_times(program: dict) -> np.ndarray:
    return np.concatenate(([0.0], np.cumsum([w["duration"] for w in program["waypoints"][1:]])))


def check_rows(program_path: Path, t: np.ndarray, q: np.ndarray) -> dict:
    """props-style checks of rows (t, q) of a resampled trajectory; returns measured figures."""
    program = yaml.safe_load(program_path.read_text())
    robot = robot_of(program, program_path.parent)
    assert t[0] == 0.0 and np.all(np.diff(t) > 0), "times start at 0 and strictly increase"
    wps = program["waypoints"]
    times = waypoint_times(program)
    radius = program["singularity"]["radius"]
    lo, hi = program["cart"]["limits"]
    axis = robot.mount.act(_joint1_origin(robot))
    figures = {"min_clearance": math.inf, "max_path_error": 0.0, "max_rotation_error": 0.0,
               "waypoint_rows": 0}
    for j, tj in enumerate(times):
        on = np.flatnonzero(np.abs(t - tj) <= 1e-9 * max(1.0, tj))
        for k in on:
            err = float(np.max(np.abs(q[k] - np.array(wps[j]["joints"]))))
            assert err <= WAYPOINT_TOLERANCE, f"row at waypoint {wps[j]['name']}: {err:.3g} from taught"
            figures["waypoint_rows"] += 1
    model, data = robot.model, robot.model.createData()
    fid = model.getFrameId(robot.flange)
    poses = [flange_world(robot, np.array(w["joints"], float)) for w in wps]
    for j in range(1, len(wps)):
        sel = (t >= times[j - 1] - 1e-9) & (t <= times[j] + 1e-9)
        if not sel.any():
            continue
        tau = (t[sel] - times[j - 1]) / (times[j] - times[j - 1])
        s = s_of(wps[j].get("timing", "quintic"), tau)
        want_p = expected_position(wps[j]["move"], poses[j - 1].translation, poses[j].translation,
                                   wps[j].get("via"), s)
        slerp = Slerp([0, 1], Rotation.from_matrix([poses[j - 1].rotation, poses[j].rotation]))
        want_r = slerp(s).as_matrix()
        got_p, got_r = [], []
        for row in q[sel]:
            pin.framesForwardKinematics(model, data, row[1:])
            pose = pin.SE3(np.eye(3), np.array([row[0], 0, 0])) * robot.mount * data.oMf[fid]
            got_p.append(pose.translation.copy())
            got_r.append(pose.rotation.copy())
        got_p, got_r = np.array(got_p), np.array(got_r)
        pos_err = float(np.linalg.norm(got_p - want_p, axis=1).max())
        rot_err = float(Rotation.from_matrix(np.swapaxes(got_r, 1, 2) @ want_r).magnitude().max())
        assert pos_err <= PATH_TOLERANCE, f"segment {j}: flange {pos_err * 1e3:.3f} mm off the motion law"
        assert rot_err <= 1e-3, f"segment {j}: orientation {rot_err:.2e} rad off the slerp"
        clearance = np.hypot(got_p[:, 0] - q[sel, 0] - axis[0], got_p[:, 1] - axis[1])
        assert clearance.min() > radius, f"segment {j}: flange {clearance.min():.5f} m from joint 1's axis"
        figures["min_clearance"] = min(figures["min_clearance"], float(clearance.min()))
        figures["max_path_error"] = max(figures["max_path_error"], pos_err)
        figures["max_rotation_error"] = max(figures["max_rotation_error"], rot_err)
    assert q[:, 0].min() >= lo - 1e-12 and q[:, 0].max() <= hi + 1e-12, "cart inside the rail"
    assert np.all(q[:, 1:] >= robot.lower - 1e-9) and np.all(q[:, 1:] <= robot.upper + 1e-9)
    speed = np.abs(np.diff(q, axis=0)) / np.diff(t)[:, None]
    ratio = speed[:, 1:] / np.array(robot.model.velocityLimit)
    assert ratio.max() <= 1.0 + 1e-9, "arm joint speeds within the model's limits"
    vmax = program["cart"].get("max_velocity")
    if vmax:
        assert speed[:, 0].max() <= vmax * (1 + 1e-6), "cart speed within max_velocity"
    figures["max_joint_speed_ratio"] = float(ratio.max())
    figures["rows"] = len(t)
    return figures


def taught_end(path: Path):
    return yaml.safe_load(path.read_text())["waypoints"][-1]["joints"]


# -- the grid ----------------------------------------------------------------------------


@pytest.mark.parametrize("path, end", [(PAPER, 200.0), (MULTI, 50.0)], ids=["paper", "multi"])
def test_500hz_rows_are_exactly_on_the_grid(resampled, path, end):
    r = resampled(path, 500.0)
    t = r.trajectory.times
    k = np.arange(len(t))
    assert len(t) == round(end * 500) + 1
    assert np.all(np.abs(t - k / 500) < 1e-12)
    assert t[0] == 0.0 and t[-1] == end
    assert np.all(np.diff(t) > 0)
    assert np.allclose(np.diff(t), 0.002, rtol=0, atol=1e-12)
    assert r.ok, r.findings
    assert r.rate.waypoint_times_between_rows == ()
    assert sum(len(m.times) for m in r.rate.measurements) == len(t) + len(r.segments) - 1  # waypoint rows shared


@pytest.mark.parametrize("path", [PAPER, MULTI], ids=["paper", "multi"])
def test_500hz_rows_keep_the_plan_properties(resampled, path):
    r = resampled(path, 500.0)
    header, rows = parse_csv(csv_text(r.trajectory))
    assert header == r.trajectory.header
    np.testing.assert_array_equal(rows[:, 0], r.trajectory.times)  # the CSV round-trips
    np.testing.assert_allclose(rows[:, 1:], r.trajectory.joints, rtol=NUMBER_RELATIVE_ERROR, atol=0)
    figures = check_rows(path, rows[:, 0], rows[:, 1:])
    program = yaml.safe_load(path.read_text())
    assert figures["waypoint_rows"] == len(program["waypoints"])  # every waypoint on the grid
    assert figures["min_clearance"] > program["singularity"]["radius"]
    # the module's own figures agree with the independent ones
    assert worst(r, "min_clearance", min) == pytest.approx(figures["min_clearance"], abs=1e-9)
    # (speeds differenced from 12-digit rows 2 ms apart: ~1e-11 rad / 2 ms off, a relative 1e-6 at most)
    assert worst(r, "max_joint_speed_ratio") == pytest.approx(figures["max_joint_speed_ratio"], rel=1e-6)
    assert figures["max_path_error"] < 1e-9 and worst(r, "max_timing_error") < 1e-9


def test_waypoint_rows_are_the_taught_joints(resampled, plans):
    r = resampled(MULTI, 500.0)
    program = plans(MULTI).program
    assert r.trajectory.waypoint_rows == (0, 4000, 14000, 19000, 25000)
    for row, w in zip(r.trajectory.waypoint_rows, program.waypoints):
        np.testing.assert_array_equal(r.trajectory.joints[row], np.array(w.joints))
    # each waypoint time once, no time twice
    assert len(np.unique(r.trajectory.times)) == len(r.trajectory.times)


def test_rate_dividing_the_duration_ends_on_the_grid(resampled):
    """7 Hz on the 200 s paper program: 200 s is 1400 periods, the last row is row 1400."""
    r = resampled(PAPER, 7.0)
    t = r.trajectory.times
    assert len(t) == 1401 and t[-1] == 200.0
    assert np.all(np.abs(t - np.arange(len(t)) / 7.0) < 1e-12)
    assert r.ok, r.findings
    check_rows(PAPER, t, r.trajectory.joints)


def test_rate_not_dividing_the_duration_ends_exactly_at_the_end(resampled):
    """Period 7/300 s: 200 s is 8571.43 periods; rows k/rate up to k = 8571, then one at 200."""
    r = resampled(PAPER, ODD_RATE)
    t = r.trajectory.times
    assert len(t) == 8573
    assert t[-1] == 200.0
    assert np.all(np.abs(t[:-1] - np.arange(len(t) - 1) / ODD_RATE) < 1e-12)
    assert 0 < t[-1] - t[-2] < 1.0 / ODD_RATE
    assert r.ok, r.findings
    np.testing.assert_array_equal(r.trajectory.joints[-1], np.array(taught_end(PAPER)))
    check_rows(PAPER, t, r.trajectory.joints)


def test_waypoint_times_between_rows_are_reported(resampled):
    """On the multi-segment program at 300/7 Hz, P2 (8 s) and P4 (38 s) fall between rows."""
    r = resampled(MULTI, ODD_RATE)
    program = yaml.safe_load(MULTI.read_text())
    times = waypoint_times(program)
    # the last waypoint is off the grid too (50 s = 2142.86 periods) but has the final row
    expected = tuple((w["name"], float(tj)) for w, tj in zip(program["waypoints"][:-1], times[:-1])
                     if abs(tj * ODD_RATE - round(tj * ODD_RATE)) > 1e-6)
    assert expected == (("P2", 8.0), ("P4", 38.0))
    assert r.rate.waypoint_times_between_rows == expected
    t = r.trajectory.times
    for name, tj in expected:
        assert not np.any(np.abs(t - tj) < 1e-9), f"no row at {name}"
        k = r.trajectory.waypoint_rows[[w["name"] for w in program["waypoints"]].index(name)]
        assert t[k - 1] < tj < t[k]  # documented: the first row after the waypoint
    # P3 (28 s = 1200 periods) and P5 (50 s, the end) have rows; P1 is row 0
    assert r.ok, r.findings
    figures = check_rows(MULTI, t, r.trajectory.joints)
    assert figures["waypoint_rows"] == 3
    assert len(t) == math.floor(50 * ODD_RATE + 1e-9) + 1 + 1  # the end is not on the grid either


def test_failed_plan_and_bad_rate_are_refused():
    program = load_program(PAPER)
    for bad in (0.0, -5.0, float("nan"), float("inf")):
        with pytest.raises(ValueError, match="rate_hz"):
            plan_program(program, rate_hz=bad)
    failed = plan_program(program, method="linear", rate_hz=125.0)
    assert not failed.ok and failed.rate is None and failed.trajectory is None


# -- the cart law between the planner's rows --------------------------------------------


def test_cart_law_at_any_time_keeps_the_acceleration_limit(resampled, plans):
    """At 500 Hz the cart follows the law's continuous form (a quadratic B-spline on the
    planned rows): its acceleration on the new rows stays within the program's limit, which
    rows interpolated linearly between the planned ones would break at every planned row."""
    amax = yaml.safe_load(TIGHT.read_text())["cart"]["max_acceleration"]
    r = resampled(TIGHT, 500.0)
    assert r.ok, r.findings
    t, x = r.trajectory.times, r.trajectory.joints[:, 0]
    v = np.diff(x) / np.diff(t)
    acc = np.abs(np.diff(v)) / (0.5 * (t[2:] - t[:-2]))
    assert acc.max() <= amax + 1e-6
    assert worst(r, "max_cart_acceleration") == pytest.approx(acc.max(), abs=1e-9)
    planned = plans(TIGHT).trajectory
    linear = np.interp(t, planned.times, planned.joints[:, 0])
    v_lin = np.diff(linear) / np.diff(t)
    assert (np.abs(np.diff(v_lin)) / (0.5 * (t[2:] - t[:-2]))).max() > 5 * amax
    check_rows(TIGHT, t, r.trajectory.joints)


def test_cart_law_stays_close_to_the_plan(resampled, plans):
    """The rows at the rate and the planner's rows sample one law: between the planner's rows
    the law differs from their linear interpolation by at most h²/8 · max|ẍ| (measured here on
    the rate's own rows), and clearance is 1-Lipschitz in the cart, so the clearance at the
    new rows is the plan's between-rows clearance minus that."""
    r = resampled(MULTI, 500.0)
    plan = plans(MULTI)
    for seg, m in zip(plan.segments, r.rate.measurements):
        x, t = seg.joints[:, 0], seg.motion.times
        h = float(np.max(np.diff(t)))
        acc = np.abs(np.diff(m.rows[:, 0], 2)).max(initial=0.0) / (1.0 / 500.0) ** 2
        bound = h**2 / 8 * acc * 1.05 + 1e-12
        deviation = np.abs(m.rows[:, 0] - np.interp(m.times, t, x))
        assert deviation.max() <= bound
        assert m.min_clearance >= seg.measurement.min_clearance_between - bound - 1e-9


# -- velocities at the rate --------------------------------------------------------------------


def test_exact_velocities_match_the_rows(resampled):
    r = resampled(MULTI, 500.0, velocities=True)
    traj = r.trajectory
    grad = np.gradient(traj.joints, traj.times, axis=0)
    inner = np.ones(len(traj.times), bool)
    inner[list(traj.waypoint_rows)] = False  # velocity may jump at a waypoint (linear timing)
    assert np.abs(grad - r.rate.velocities)[inner].max() < 1e-4
    # the flange rests at a waypoint when the timings on both sides rest there (the first
    # and last by their one side); there, and only there, the cart rests too, so every
    # joint's velocity is exactly 0
    timings = [w.get("timing", "quintic") for w in yaml.safe_load(MULTI.read_text())["waypoints"][1:]]
    rests = [r_ in ("quintic", "trapezoidal") for r_ in timings]
    at_rest = [rests[0]] + [a and b for a, b in zip(rests[:-1], rests[1:])] + [rests[-1]]
    assert at_rest == [True, True, False, False, True]
    for k, still in zip(traj.waypoint_rows, at_rest):
        if still:
            assert np.all(r.rate.velocities[k] == 0.0)
        else:  # the cart passes at speed, continuous with the row before
            assert abs(r.rate.velocities[k, 0]) > 1e-4
            assert abs(r.rate.velocities[k, 0] - r.rate.velocities[k - 1, 0]) < 1e-3


# -- joining segments ------------------------------------------------------------------------


UR_JOINTS = ("shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint",
             "wrist_1_joint", "wrist_2_joint", "wrist_3_joint")


def test_join_segments_shares_each_waypoint_row_once():
    seg1_t = np.linspace(0.0, 2.0, 5)
    seg2_t = np.linspace(2.0, 5.0, 4)
    seg3_t = np.linspace(5.0, 5.5, 2)
    rng = np.random.default_rng(3)
    rows = []
    last = rng.normal(size=7)
    for t in (seg1_t, seg2_t, seg3_t):
        q = rng.normal(size=(len(t), 7))
        q[0] = last  # segments meet at the waypoint's configuration
        last = q[-1]
        rows.append((t, q))
    traj = join_segments(rows, UR_JOINTS)
    assert len(traj.times) == 5 + 4 + 2 - 2
    assert np.all(np.diff(traj.times) > 0)  # no time twice
    assert traj.waypoint_rows == (0, 4, 7, 8)
    assert [traj.times[k] for k in traj.waypoint_rows] == [0.0, 2.0, 5.0, 5.5]
    for (t, q), a, b in zip(rows, traj.waypoint_rows[:-1], traj.waypoint_rows[1:]):
        assert np.array_equal(traj.joints[a:b + 1], q)
        assert np.array_equal(traj.times[a:b + 1], t)


# -- progress: the cart law, then per segment its inverse kinematics and its measurement ------------------------


def record(path: Path, **options) -> list[tuple[int, int, str]]:
    calls: list[tuple[int, int, str]] = []
    plan = plan_program(load_program(path), progress=lambda done, total, label: calls.append((done, total, label)),
                        **options)
    assert plan.ok
    return calls


def test_a_single_segment_reports_each_stage():
    calls = record(PROGRAMS / "paper_ur10_line.yaml")
    assert [c[2] for c in calls] == ["segment 1: inverse kinematics", "segment 1: measuring", "planned"]
    assert [c[0] for c in calls] == [1, 2, 3] and {c[1] for c in calls} == {3}


def test_segments_and_a_rate_count_to_the_total():
    path = PROGRAMS / "ur10_multi_segment.yaml"
    segments = len(load_program(path).waypoints) - 1
    calls = record(path, rate_hz=125.0)
    total = 1 + 4 * segments
    assert calls[-1] == (total, total, "planned") and {c[1] for c in calls} == {total}
    done = [c[0] for c in calls]
    assert done == sorted(done) and len(done) == total  # no retry on this program: one pass, every step once
    assert sum("Hz" in c[2] for c in calls) == 2 * segments - 1
