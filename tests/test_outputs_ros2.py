"""ROS 2 export (cobotplan.outputs.ros2): the FollowJointTrajectory goal read back with
yaml.safe_load, the bag read back with sqlite3 and a CDR decoder written here (independent of
rosbags, which wrote it), and both re-interpolated with a quintic solved here from its six
boundary conditions, held against the dense rows by pinocchio's forward kinematics at every row.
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

from cobotplan.outputs import ros2 as ros2_mod
from cobotplan.outputs.decimate import Bound, Decimation, Deviation, Reference, decimate, deviation
from cobotplan.outputs.ros2 import (
    DEFAULT_TOPIC,
    TooManyPoints,
    goal_yaml,
    jtc_quintic,
    nanoseconds,
    ros2_trajectory,
    write_bag,
)
from cobotplan.plan import plan_program
from cobotplan.program import load_program

PROGRAMS = Path(__file__).resolve().parent.parent / "programs"
PAPER = PROGRAMS / "paper_ur10_line.yaml"
RATE = 125.0
FLANGE_BOUND, JOINT_BOUND, CART_BOUND = 1e-4, 1e-3, 1e-4
ARM = ("shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint", "wrist_2_joint", "wrist_3_joint")


@pytest.fixture(scope="module")
def paper_plan():
    return plan_program(load_program(PAPER))


@pytest.fixture(scope="module")
def paper(paper_plan):
    r = at_rate(paper_plan, RATE, velocities=True)
    assert r.ok, r.failures
    return r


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


# -- the decimation against brute force ------------------------------------------------------------------


def test_greedy_knots_are_the_fewest_and_the_search_is_n_log_n(paper, paper_plan):
    """On smooth rows under linear interpolation, the greedy count equals the least count that dynamic
    programming finds over every segment (each measured by brute force);
    the rows the search measures grow like N log N."""
    traj = paper.trajectory
    rows = traj.joints[::100][:150]  # 150 rows of the paper case, 0.8 s apart
    ref = Reference(paper_plan.robot, rows, 1, cart=True)
    measured = []

    def linear(a, b, at):
        measured.append(len(at))
        w = ((at - a) / (b - a))[:, None]
        return rows[a] + (rows[b] - rows[a]) * w

    bound = Bound(flange=2e-5, joint=2e-4, cart=2e-5)
    result = decimate(ref, linear, bound)
    n = len(rows)
    ok = np.zeros((n, n), dtype=bool)
    for a in range(n):
        for b in range(a + 1, n):
            at = np.arange(a, b + 1)
            got = rows[a] + (rows[b] - rows[a]) * ((at - a) / (b - a))[:, None]
            err_j = np.abs(got - rows[at]).max(axis=0)
            if err_j[1:].max() <= bound.joint and err_j[0] <= bound.cart:
                f = np.linalg.norm(ref.flange_of(got[:, 1:]) - ref.flange[at], axis=1).max()
                ok[a, b] = f <= bound.flange
    fewest = np.full(n, np.inf)
    fewest[0] = 1
    for b in range(1, n):
        for a in range(b):
            if ok[a, b]:
                fewest[b] = min(fewest[b], fewest[a] + 1)
    assert len(result.knots) == fewest[-1] > 10
    again = deviation(ref, linear, result.knots)
    assert again == result.deviation and again.within(bound)
    # N log N: the rows measured by the search, on the full 25,001 rows
    measured.clear()
    full = traj.joints
    ref = Reference(paper_plan.robot, full, 1, cart=True)

    def linear_full(a, b, at):
        measured.append(len(at))
        return full[a] + (full[b] - full[a]) * ((at - a) / (b - a))[:, None]

    decimate(ref, linear_full, bound)
    assert sum(measured) < 4 * len(full) * np.log2(len(full))


# -- the command line ------------------------------------------------------------------------------------


def test_export_writes_every_output(tmp_path):
    from typer.testing import CliRunner

    from cobotplan.cli import app

    out = tmp_path
    result = CliRunner().invoke(app, ["export", str(PAPER), "--urscript", str(out / "p.script"), "--ros2",
                                      str(out / "goal.yaml"), "--rosbag", str(out / "bag"), "--rate", "125",
                                      "--rail-joint", "linear_axis", "--topic", "/rail_arm/joint_trajectory"])
    assert result.exit_code == 0, result.output
    assert sorted(p.name for p in out.iterdir()) == ["bag", "goal.yaml", "p.cart.csv", "p.script"]
    size = (out / "p.script").stat().st_size
    assert size < 100_000
    assert f"{size} bytes" in result.output and "wrote" in result.output
    assert "allow_nonzero_velocity_at_trajectory_end" in result.output  # the paper case ends moving
    names, points = points_of_goal((out / "goal.yaml").read_text())
    assert names[0] == "linear_axis" and len(points) <= 1000
    _, rows = read_bag(out / "bag")
    assert rows[0][0] == "/rail_arm/joint_trajectory"
    assert Cdr(bytes(rows[0][3])).joint_trajectory()["points"] == [dict(p, effort=[]) for p in points]
    cart = np.loadtxt(out / "p.cart.csv", delimiter=",", skiprows=1)
    assert cart[0, 0] == 0.1 and abs(cart[-1, 0] - 200.1) < 1e-9  # t + the lookahead time (default 0.1 s)
    script = (out / "p.script").read_text()
    assert "lookahead_time=0.1, gain=300)" in script and "t=0.008," in script


@pytest.mark.parametrize(("args", "option", "words"), [
    (["--gain", "50"], "--gain", "gain must be in [100, 2000]"),
    (["--lookahead", "0.5"], "--lookahead", "lookahead_time must be in [0.03, 0.2]"),
    (["--servoj-t", "0.003"], "--servoj-t", "whole number of controller periods"),
    (["--start-output", "9"], "--start-output", "0..7"),
    (["--start-output", "x"], "--start-output", "not an output number"),
    (["--cart-delay", "2"], "--cart-delay", "cart delay must be in [0, 1]"),
    (["--max-points", "1"], "--max-points", "max_points must be a whole number >= 2"),
    (["--max-points", "3"], "--max-points", "points, more than max_points = 3 (use --max-points "),
    (["--rail-joint", "2x"], "--rail-joint", "not a ROS name"),
    (["--rail-joint", "elbow_joint"], "--rail-joint", "must differ"),
    (["--topic", "a b"], "--topic", "not a ROS topic name"),
])
def test_export_option_errors_are_usage_errors(tmp_path, args, option, words):
    from typer.testing import CliRunner

    from cobotplan.cli import app

    goal = tmp_path / "goal.yaml"
    result = CliRunner().invoke(app, ["export", str(PAPER), "--urscript", str(tmp_path / "p.script"),
                                      "--ros2", str(goal), *args])
    assert result.exit_code == 2, result.output
    assert f"error: {option}: " in result.output and words in result.output, result.output
    assert list(tmp_path.iterdir()) == []  # nothing written


def test_export_rate_must_be_positive(tmp_path):
    from typer.testing import CliRunner

    from cobotplan.cli import app

    result = CliRunner().invoke(app, ["export", str(PAPER), "--ros2", str(tmp_path / "goal.yaml"), "--rate", "-5"])
    assert result.exit_code == 2
    assert "Invalid value for '--rate': the rate must be a positive number of Hz, got -5" in result.output
    assert list(tmp_path.iterdir()) == []


def test_export_output_errors(tmp_path):
    from typer.testing import CliRunner

    from cobotplan.cli import app

    runner = CliRunner()
    result = runner.invoke(app, ["export", str(PAPER)])
    assert result.exit_code == 2 and "--urscript: nothing to export" in result.output
    result = runner.invoke(app, ["export", str(PAPER), "--ros2", str(tmp_path / "g.yaml"),
                                 "--cart-csv", str(tmp_path / "c.csv")])
    assert result.exit_code == 2 and "--cart-csv: the cart CSV goes with the URScript program" in result.output
    (tmp_path / "bag").mkdir()
    result = runner.invoke(app, ["export", str(PAPER), "--rosbag", str(tmp_path / "bag")])
    assert result.exit_code == 2 and "exists" in result.output
    assert [p.name for p in tmp_path.iterdir()] == ["bag"] and not any((tmp_path / "bag").iterdir())


def test_export_help_gives_defaults_and_ranges():
    from typer.testing import CliRunner

    from cobotplan.cli import app

    text = " ".join(CliRunner().invoke(app, ["export", "--help"], terminal_width=200).output.split())
    for words in ("--servoj-t", "up to 0.2 s", "(default: one period)", "--lookahead", "0.03..0.2",
                  "default: 0.1", "--gain", "100..2000", "default: 300", "--start-output", "0..7", "'none'",
                  "--cart-delay", "0..1", "(default: the lookahead time)", "--max-points", ">= 2", "default: 1000",
                  "--ros2", "--rosbag", "--rail-joint", "default: rail", "--topic"):
        assert words in text, words
