"""ROS 2 export (cobotplan.outputs.ros2): the FollowJointTrajectory goal read back with
yaml.safe_load, the bag read back with sqlite3 and a CDR decoder written here (independent of
rosbags, which wrote it), and both re-interpolated with a quintic solved here from its six
boundary conditions, held against the dense rows by pinocchio's forward kinematics at every row.

With two cart axes (tests/data/two_axes/planar_xy.yaml) the goal's joints are the two rails then the arm's; each
point is a row (positions and velocities exactly), its velocities the rows' finite differences within
P * max|acceleration| (twice the Taylor bound), and the controller's quintic keeps each cart axis within 0.1 mm, the
joints within 1e-3 rad, the flange within 0.1 mm in the carriage frame.
"""

from __future__ import annotations

import sqlite3
import struct
from fractions import Fraction
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yaml
from conftest import at_rate
from two_axes import carriage_flange, planned, world_flange

from cobotplan.outputs import ros2 as ros2_mod
from cobotplan.outputs.decimate import Bound, Decimation, Deviation
from cobotplan.outputs.ros2 import (
    DEFAULT_TOPIC,
    TooManyPoints,
    goal_yaml,
    jtc_quintic,
    nanoseconds,
    ros2_trajectory,
    write_bag,
)

PROGRAMS = Path(__file__).resolve().parent.parent / "programs"
PAPER = PROGRAMS / "paper_ur10_line.yaml"
RATE = 125.0
FLANGE_BOUND, JOINT_BOUND, CART_BOUND = 1e-4, 1e-3, 1e-4
ARM = ("shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint", "wrist_2_joint", "wrist_3_joint")


@pytest.fixture(scope="module")
def trajectory(paper, paper_plan):
    return ros2_trajectory(paper.trajectory, paper.velocities, paper_plan.robot)


# -- independent readers and interpolation ----------------------------------------------------------


def quintic_coefficients(p0, v0, a0, p1, v1, a1, T):
    """c (6,) with x(t) = sum c_i t^i meeting position, velocity and acceleration at t = 0 and T."""
    m = np.array([[1, 0, 0, 0, 0, 0], [0, 1, 0, 0, 0, 0], [0, 0, 2, 0, 0, 0],
                  [1, T, T**2, T**3, T**4, T**5], [0, 1, 2 * T, 3 * T**2, 4 * T**3, 5 * T**4],
                  [0, 0, 2, 6 * T, 12 * T**2, 20 * T**3]], dtype=float)
    return np.linalg.solve(m, np.array([p0, v0, a0, p1, v1, a1], dtype=float))


def sample(points: list[dict], at_ns: np.ndarray) -> np.ndarray:
    """The controller's positions at times ``at_ns`` [ns]: the quintic of the segment that holds each
    (t0 <= t < t1), the last point from its time on."""
    times = np.array([p["ns"] for p in points])
    out = np.empty((len(at_ns), len(points[0]["positions"])))
    seg = np.searchsorted(times, at_ns, side="right") - 1
    for k in np.unique(seg):
        idx = np.flatnonzero(seg == k)
        if k >= len(points) - 1:
            out[idx] = points[-1]["positions"]
            continue
        a, b = points[k], points[k + 1]
        T = (b["ns"] - a["ns"]) * 1e-9
        t = (at_ns[idx] - a["ns"]) * 1e-9
        for j in range(out.shape[1]):
            c = quintic_coefficients(a["positions"][j], a["velocities"][j], a["accelerations"][j],
                                     b["positions"][j], b["velocities"][j], b["accelerations"][j], T)
            out[idx, j] = np.polynomial.polynomial.polyval(t, c)
    return out


def flange_positions(robot, arm: np.ndarray) -> np.ndarray:
    model, data = robot.model, robot.model.createData()
    fid = model.getFrameId(robot.flange)
    out = np.empty((len(arm), 3))
    for k, q in enumerate(arm):
        pin.framesForwardKinematics(model, data, np.asarray(q, dtype=float))
        out[k] = data.oMf[fid].translation
    return out


def assert_bound(robot, points, traj, flange=FLANGE_BOUND, joint=JOINT_BOUND, cart=CART_BOUND):
    """Re-interpolate ``points`` at every dense row time and hold them against the rows."""
    at = np.array([round(Fraction(float(t)) * 10**9) for t in traj.times], dtype=np.int64)
    got = sample(points, at)
    dense = traj.joints
    cart_err = np.abs(got[:, 0] - dense[:, 0]).max()
    joint_err = np.abs(got[:, 1:] - dense[:, 1:]).max()
    flange_err = np.linalg.norm(flange_positions(robot, got[:, 1:]) - flange_positions(robot, dense[:, 1:]),
                                axis=1).max()
    assert cart_err <= cart and joint_err <= joint and flange_err <= flange, (cart_err, joint_err, flange_err)
    return flange_err, joint_err, cart_err


def points_of_goal(text: str) -> tuple[list[str], list[dict]]:
    goal = yaml.safe_load(text)
    assert set(goal) == {"trajectory"} and set(goal["trajectory"]) == {"joint_names", "points"}
    points = []
    for p in goal["trajectory"]["points"]:
        assert set(p) == {"positions", "velocities", "accelerations", "time_from_start"}
        tfs = p["time_from_start"]
        assert set(tfs) == {"sec", "nanosec"} and isinstance(tfs["sec"], int) and isinstance(tfs["nanosec"], int)
        assert 0 <= tfs["nanosec"] < 10**9
        for key in ("positions", "velocities", "accelerations"):
            assert all(isinstance(x, float) for x in p[key]), key
        points.append({"positions": p["positions"], "velocities": p["velocities"],
                       "accelerations": p["accelerations"], "ns": tfs["sec"] * 10**9 + tfs["nanosec"]})
    return goal["trajectory"]["joint_names"], points


class Cdr:
    """Little-endian CDR (XCDR1) reader for the fields of trajectory_msgs/msg/JointTrajectory."""

    def __init__(self, data: bytes):
        assert data[:4] == b"\x00\x01\x00\x00", data[:4]  # CDR_LE, no options
        self.data, self.pos = data[4:], 0

    def align(self, n):
        self.pos += (-self.pos) % n

    def unpack(self, fmt, size):
        self.align(size)
        (value,) = struct.unpack_from("<" + fmt, self.data, self.pos)
        self.pos += size
        return value

    def string(self):
        n = self.unpack("I", 4)
        raw = self.data[self.pos:self.pos + n]
        self.pos += n
        assert raw.endswith(b"\x00")
        return raw[:-1].decode()

    def doubles(self):
        n = self.unpack("I", 4)
        if n == 0:
            return []
        self.align(8)
        out = list(struct.unpack_from(f"<{n}d", self.data, self.pos))
        self.pos += 8 * n
        return out

    def joint_trajectory(self):
        sec, nanosec = self.unpack("i", 4), self.unpack("I", 4)
        frame = self.string()
        names = [self.string() for _ in range(self.unpack("I", 4))]
        points = []
        for _ in range(self.unpack("I", 4)):
            pos, vel, acc, eff = self.doubles(), self.doubles(), self.doubles(), self.doubles()
            s, ns = self.unpack("i", 4), self.unpack("I", 4)
            points.append({"positions": pos, "velocities": vel, "accelerations": acc, "effort": eff,
                           "ns": s * 10**9 + ns})
        assert self.pos == len(self.data) or not any(self.data[self.pos:])  # nothing but padding left
        return {"stamp": (sec, nanosec), "frame_id": frame, "joint_names": names, "points": points}


def read_bag(path: Path) -> tuple[dict, list[tuple[str, str, int, bytes]]]:
    meta = yaml.safe_load((path / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    (db,) = meta["relative_file_paths"]
    with sqlite3.connect(f"file:{path / db}?mode=ro", uri=True) as con:
        rows = con.execute("SELECT topics.name, topics.type, messages.timestamp, messages.data FROM messages "
                           "JOIN topics ON messages.topic_id = topics.id ORDER BY messages.timestamp").fetchall()
    return meta, rows


# -- the goal ------------------------------------------------------------------------------------------


def test_goal_reads_back_and_meets_the_bound(trajectory, paper, paper_plan):
    names, points = points_of_goal(goal_yaml(trajectory))
    assert names == ["rail", *ARM]
    assert 2 <= len(points) <= 1000
    traj = paper.trajectory
    # each point is a dense row: its time is k * 8 ms exactly, its values the row's (round trip)
    for p in points:
        k, rest = divmod(p["ns"], 8_000_000)
        assert rest == 0
        assert p["positions"] == traj.joints[k].tolist()
        assert p["velocities"] == paper.velocities[k].tolist()
    assert points[0]["ns"] == 0 and points[-1]["ns"] == 200 * 10**9
    flange, joint, cart = assert_bound(paper_plan.robot, points, traj)
    print(f"paper goal at {RATE:g} Hz: {len(points)} points, flange {flange * 1000:.4f} mm, joints {joint:.2e} rad, "
          f"cart {cart * 1000:.4f} mm")
    assert max(flange / FLANGE_BOUND, cart / CART_BOUND) > 0.5  # few points: the bound is used


def test_goal_at_500_hz(paper_plan):
    r = at_rate(paper_plan, 500.0, velocities=True)
    tr = ros2_trajectory(r.trajectory, r.velocities, paper_plan.robot)
    _, points = points_of_goal(goal_yaml(tr))
    assert all(p["ns"] % 2_000_000 == 0 for p in points)
    flange, joint, cart = assert_bound(paper_plan.robot, points, r.trajectory)
    print(f"paper goal at 500 Hz: {len(points)} points, flange {flange * 1000:.4f} mm, joints {joint:.2e} rad, "
          f"cart {cart * 1000:.4f} mm")


def test_jtc_quintic_is_the_boundary_value_quintic():
    rng = np.random.default_rng(3)
    for _ in range(20):
        p0, v0, a0, p1, v1, a1 = rng.normal(size=6)
        T = rng.uniform(0.01, 30.0)
        t = np.linspace(0.0, T, 11)
        c = quintic_coefficients(p0, v0, a0, p1, v1, a1, T)
        np.testing.assert_allclose(jtc_quintic(p0, v0, a0, p1, v1, a1, T, t),
                                   np.polynomial.polynomial.polyval(t, c), rtol=1e-9, atol=1e-9)


def test_time_from_start_is_exact_to_the_nanosecond():
    for rate in (125.0, 500.0, 300.0 / 7.0, 1000.0 / 3.0):
        k = np.arange(200_001)
        times = k / rate
        want = [round(Fraction(float(t)) * 10**9) for t in times[::997]]
        got = nanoseconds(times)
        assert got[::997].tolist() == want
        if float(rate).is_integer() and 10**9 % int(rate) == 0:
            assert got.tolist() == (k * (10**9 // int(rate))).tolist()
    # exact halves of a nanosecond round to even, as exact arithmetic does
    assert nanoseconds(np.array([2.5e-9, 3.5e-9, 0.0])).tolist() == [round(Fraction(2.5e-9) * 10**9),
                                                                        round(Fraction(3.5e-9) * 10**9), 0]


def test_rail_joint_name_and_checks(paper, paper_plan):
    traj, vel, robot = paper.trajectory, paper.velocities, paper_plan.robot
    tr = ros2_trajectory(traj, vel, robot, cart_joint_names=("linear_axis_x",))
    names, _ = points_of_goal(goal_yaml(tr))
    assert names[0] == "linear_axis_x"
    for bad, words in ((("rail", "axis_y"), "1 cart column"), (("2rail",), "not a ROS name"),
                       (("shoulder_pan_joint",), "must differ"), (("",), "not a ROS name")):
        with pytest.raises(ValueError, match=words):
            ros2_trajectory(traj, vel, robot, cart_joint_names=bad)
    for bad in (1, 0, 2.5, True):
        with pytest.raises(ValueError, match="max_points"):
            ros2_trajectory(traj, vel, robot, max_points=bad)


def test_too_few_points_says_how_many_are_needed(trajectory, paper, paper_plan):
    traj, vel, robot = paper.trajectory, paper.velocities, paper_plan.robot
    needed = trajectory.points
    with pytest.raises(TooManyPoints, match=f"needs {needed} points, more than max_points = {needed - 1}") as info:
        ros2_trajectory(traj, vel, robot, max_points=needed - 1)
    assert info.value.needed == needed
    assert ros2_trajectory(traj, vel, robot, max_points=needed).points == needed
    # a tighter bound needs more points; the goal then meets that bound
    tight = Bound(flange=1e-6, joint=1e-5, cart=1e-6)
    more = ros2_trajectory(traj, vel, robot, bound=tight)
    assert more.points > needed
    _, points = points_of_goal(goal_yaml(more))
    assert_bound(robot, points, traj, tight.flange, tight.joint, tight.cart)


def test_goal_floats_read_back_exactly():
    """Numbers that YAML 1.1 would read as strings or round (1e-05, subnormals, -0.0) come back bit for bit."""
    values = np.array([[1e-05, -2.5e-300, 1.5e20, 0.1 + 0.2, -0.0, 5e-324, 123456789.125]])
    dev = Deviation(0.0, 0, 0.0, 0, 0.0, 0)
    tr = ros2_mod.Ros2Trajectory(tuple("abcdefg"), np.array([1_500_000_001]), values, values, values,
                                 Decimation(np.array([0]), dev))
    names, points = points_of_goal(goal_yaml(tr))
    assert names == list("abcdefg") and points[0]["ns"] == 1_500_000_001
    for key in ("positions", "velocities", "accelerations"):
        assert [struct.pack("<d", x) for x in points[0][key]] == [struct.pack("<d", x + 0.0) for x in values[0]]


# -- the bag ---------------------------------------------------------------------------------------------


def test_bag_reads_back_as_the_goal(trajectory, paper, paper_plan, tmp_path):
    bag = tmp_path / "paper_bag"
    write_bag(trajectory, bag)
    assert sorted(p.name for p in bag.iterdir()) == ["metadata.yaml", "paper_bag.db3"]
    assert [p.name for p in tmp_path.iterdir()] == ["paper_bag"]  # no temporary folder left
    meta, rows = read_bag(bag)
    assert meta["storage_identifier"] == "sqlite3" and meta["message_count"] == 1
    (topic,) = meta["topics_with_message_count"]
    assert topic["topic_metadata"]["name"] == DEFAULT_TOPIC
    assert topic["topic_metadata"]["type"] == "trajectory_msgs/msg/JointTrajectory"
    assert topic["topic_metadata"]["serialization_format"] == "cdr"
    ((name, msgtype, stamp, data),) = rows
    assert (name, msgtype, stamp) == (DEFAULT_TOPIC, "trajectory_msgs/msg/JointTrajectory", 0)
    msg = Cdr(bytes(data)).joint_trajectory()
    assert msg["stamp"] == (0, 0) and msg["frame_id"] == ""
    names, points = points_of_goal(goal_yaml(trajectory))
    assert msg["joint_names"] == names
    assert len(msg["points"]) == len(points)
    for a, b in zip(msg["points"], points):
        assert a["effort"] == []
        assert {k: a[k] for k in b} == b  # bit for bit the goal's numbers and times
    assert_bound(paper_plan.robot, msg["points"], paper.trajectory)


def test_bag_topic_and_refusals(trajectory, tmp_path, monkeypatch):
    bag = tmp_path / "b"
    write_bag(trajectory, bag, topic="/rail_arm_controller/joint_trajectory")
    _, rows = read_bag(bag)
    assert rows[0][0] == "/rail_arm_controller/joint_trajectory"
    with pytest.raises(FileExistsError):
        write_bag(trajectory, bag)
    for bad in ("no spaces", "/a//b", "/9x", "", "/a/"):
        with pytest.raises(ValueError, match="topic"):
            write_bag(trajectory, tmp_path / "c", topic=bad)
    # a failure while writing leaves nothing behind
    from rosbags.rosbag2 import Writer

    def boom(*args, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(Writer, "write", boom)
    with pytest.raises(OSError):
        write_bag(trajectory, tmp_path / "d")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["b"]


# -- two cart axes (tests/data/two_axes/planar_xy.yaml) ---------------------------------------------------------


@pytest.fixture(scope="module")
def goal():
    result = planned(125.0)
    return result, ros2_trajectory(result.trajectory, result.rate.velocities, result.robot)


def test_ros2_goal_has_both_rails_and_the_rows(goal):
    result, tr = goal
    traj, vel, robot = result.trajectory, result.rate.velocities, result.robot
    names, points = points_of_goal(goal_yaml(tr))
    assert names == ["rail_x", "rail_y", *ARM]
    period_ns = 8_000_000
    t, rows = traj.times, traj.joints
    period = 1.0 / 125.0
    # Taylor: a difference quotient over h <= P of a velocity with |dv/dt| <= L is within L P / 2 of v;
    # L is estimated by the rows' largest |dv/dt| (an interval's mean, not its sup), hence P L
    sup_acc = np.abs(np.diff(vel, axis=0) / np.diff(t)[:, None]).max(axis=0)
    tolerance = period * sup_acc + 1e-12
    for p in points:
        k, rest = divmod(p["ns"], period_ns)
        assert rest == 0
        assert len(p["positions"]) == len(p["velocities"]) == len(p["accelerations"]) == 8
        assert p["positions"] == rows[k].tolist() and p["velocities"] == vel[k].tolist()
        lo, hi = max(k - 1, 0), min(k + 1, len(t) - 1)
        difference = (rows[hi] - rows[lo]) / (t[hi] - t[lo])
        assert np.all(np.abs(difference - np.array(p["velocities"])) <= tolerance), (k, difference, p["velocities"])
    assert {0, *traj.waypoint_rows} <= {p["ns"] // period_ns for p in points}
    # both rails move in the goal itself
    positions = np.array([p["positions"] for p in points])
    assert np.ptp(positions[:, 0]) > 0.5 and np.ptp(positions[:, 1]) > 0.2
    assert np.abs(np.array([p["velocities"] for p in points])[:, :2]).max() > 0.01
    assert np.abs(np.array([p["accelerations"] for p in points])[:, :2]).max() > 0.01
    # the controller's quintic at every row: each rail, the joints and the flange
    at = np.array([round(Fraction(float(x)) * 10**9) for x in t], dtype=np.int64)
    got = sample(points, at)
    cart_err = np.abs(got[:, :2] - rows[:, :2]).max(axis=0)
    joint_err = np.abs(got[:, 2:] - rows[:, 2:]).max()
    flange_err = np.linalg.norm(carriage_flange(robot, got[:, 2:]) - carriage_flange(robot, rows[:, 2:]),
                                axis=1).max()
    assert np.all(cart_err <= CART_BOUND) and joint_err <= JOINT_BOUND and flange_err <= FLANGE_BOUND
    world_err = np.linalg.norm(world_flange(robot, got) - world_flange(robot, rows), axis=1).max()
    assert world_err <= FLANGE_BOUND + np.hypot(*cart_err) + 1e-12
    print(f"two-axis goal at 125 Hz: {len(points)} points, cart x {cart_err[0] * 1000:.4f} mm, y "
          f"{cart_err[1] * 1000:.4f} mm, joints {joint_err:.2e} rad, flange {flange_err * 1000:.4f} mm "
          f"(world {world_err * 1000:.4f} mm)")


def test_ros2_cart_joint_names_are_checked(goal):
    result, _ = goal
    traj, vel, robot = result.trajectory, result.rate.velocities, result.robot
    tr = ros2_trajectory(traj, vel, robot, cart_joint_names=("gantry_x", "gantry_y"))
    assert tr.joint_names[:2] == ("gantry_x", "gantry_y")
    count = "the trajectory has 2 cart columns: give one cart joint name per column, "
    for bad, message in ((("rail",), count + "got 1 (rail)"), (("a", "b", "c"), count + "got 3 (a, b, c)"),
                         (("rail", "rail"), "joint names must differ: rail, rail, " + ", ".join(ARM))):
        with pytest.raises(ValueError) as info:
            ros2_trajectory(traj, vel, robot, cart_joint_names=bad)
        assert str(info.value) == message
