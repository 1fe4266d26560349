"""The HTML report (cobotplan.outputs.report, through ``cobotplan report``): the page's structure, size, figures,
verdicts and hints, and where its replay opens; on one cart axis and on two (it names both axes and replays the
carriage in x and y; the linear law of an infeasible segment is checked against its closed form). Without a
browser: test_outputs_report_browser.py opens the page; the replay's scene is in test_outputs_replay.py, the
command's exit codes and write in test_cli_report.py."""

from __future__ import annotations

import base64
import json
import re
import subprocess
import sys
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import umsgpack
from typer.testing import CliRunner

from cobotplan.check import check_file
from cobotplan.cli import app
from cobotplan.plan import plan_program
from cobotplan.program import load_program

ROOT = Path(__file__).resolve().parent.parent
PROGRAMS = ROOT / "programs"
runner = CliRunner()
#: The issue's bound on the paper case's report [bytes].
PAPER_REPORT_LIMIT = 5_000_000


class _Page(HTMLParser):
    """Tags and attributes of a page, and the text of its JSON data blocks."""

    def __init__(self, text: str):
        super().__init__()
        self.tags: list[tuple[str, dict]] = []
        self.data: dict[str, str] = {}
        self._data_id = None
        self.feed(text)

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        self.tags.append((tag, attrs))
        if tag == "script" and attrs.get("type") == "application/json":
            self._data_id = attrs.get("id")

    def handle_data(self, data):
        if self._data_id is not None:
            self.data[self._data_id] = self.data.get(self._data_id, "") + data

    def handle_endtag(self, tag):
        if tag == "script":
            self._data_id = None

    def all(self, tag: str) -> list[dict]:
        return [a for t, a in self.tags if t == tag]

    def config(self) -> dict:
        return json.loads(self.data["cobotplan-replay-data"])


def _report(tmp_path_factory, program: str, *args: str, code: int) -> tuple[Path, str]:
    out = tmp_path_factory.mktemp("report") / (Path(program).stem + ".html")
    result = runner.invoke(app, ["report", str(PROGRAMS / program), "-o", str(out), *args])
    assert result.exit_code == code, result.output
    return out, result.output


@pytest.fixture(scope="module")
def paper(tmp_path_factory):
    return _report(tmp_path_factory, "paper_ur10_line.yaml", code=0)


@pytest.fixture(scope="module")
def crossing(tmp_path_factory):
    return _report(tmp_path_factory, "infeasible_crossing.yaml", code=1)


@pytest.fixture(scope="module")
def endpoint(tmp_path_factory):
    return _report(tmp_path_factory, "infeasible_endpoint_inside.yaml", code=1)


@pytest.fixture(scope="module")
def multi(tmp_path_factory):
    return _report(tmp_path_factory, "ur10_multi_segment.yaml", code=0)


# -- the page -----------------------------------------------------------------------------


def test_the_paper_report_is_one_self_contained_file_within_the_size_limit(paper):
    out, output = paper
    text = out.read_text(encoding="utf-8")
    size = out.stat().st_size
    assert size <= PAPER_REPORT_LIMIT
    assert f"wrote {out} ({size / 1e6:.2f} MB)" in output
    assert text.startswith("<!DOCTYPE html>") and text.rstrip().endswith("</html>")
    page = _Page(text)
    # nothing to fetch: no script, stylesheet, image or frame from elsewhere
    assert all("src" not in a for a in page.all("script"))
    assert page.all("link") == [] and page.all("iframe") == []
    assert all(a["src"].startswith("data:image/png;base64,") for a in page.all("img"))
    assert not re.search(r"""(?:src|href)\s*=\s*["']?(?:https?:)?//""", text)
    assert "MeshCat" in text  # meshcat's viewer bundle is inlined, once
    assert sum(1 for a in page.all("script") if not a) >= 2
    assert text.count("var MeshCat") + text.count("MeshCat=") >= 1


def test_the_paper_replay_has_30_frames_a_second_over_200_s(paper):
    out, _ = paper
    config = _Page(out.read_text()).config()
    assert config["duration"] == pytest.approx(200.0) and config["fps"] == 30.0
    assert config["start"] == 0.0  # feasible: the replay opens at the start
    commands = [umsgpack.unpackb(base64.b64decode(c)) for c in config["commands"]]
    animation = next(c for c in commands if c["type"] == "set_animation")
    cart = next(a for a in animation["animations"] if a["path"] == "/meshcat/cobotplan/cart")
    times = np.frombuffer(cart["clip"]["tracks"][0]["times"].data, dtype=np.float32)
    values = np.frombuffer(cart["clip"]["tracks"][0]["values"].data, dtype=np.float32).reshape(-1, 3)
    assert len(times) == 6001 and times[-1] == 6000.0 and cart["clip"]["fps"] == 30.0
    plan = plan_program(load_program(PROGRAMS / "paper_ur10_line.yaml"))
    expected = np.interp(np.arange(6001) / 30.0, plan.trajectory.times, plan.trajectory.joints[:, 0])
    assert np.max(np.abs(values[:, 0] - expected)) < 1e-6 and np.all(values[:, 1:] == 0.0)
    assert len(animation["animations"]) == 7  # the cart and the six arm joints


def test_three_png_figures_per_segment(multi, paper):
    for out, _ in (paper, multi):
        text = out.read_text()
        segments = len(re.findall(r'<section class="segment" id="segment-\d+">', text))
        images = _Page(text).all("img")
        assert len(images) == 3 * segments
        for img in images:
            png = base64.b64decode(img["src"].split(",", 1)[1])
            assert png[:8] == b"\x89PNG\r\n\x1a\n"
            width, height = int.from_bytes(png[16:20], "big"), int.from_bytes(png[20:24], "big")
            assert 600 < width < 1200 and 150 < height < 900
    program = load_program(PROGRAMS / "ur10_multi_segment.yaml")
    assert len(re.findall(r'<section class="segment"', multi[0].read_text())) == len(program.waypoints) - 1


def test_the_glance_names_robot_mount_rail_and_bands(paper):
    text = paper[0].read_text()
    program = load_program(PROGRAMS / "paper_ur10_line.yaml")
    assert "ur10 (flange tool0, 6 joints)" in text
    assert "xyz [0, 0, 0] m, rpy [0, 0, 0] rad" in text
    assert "[0, 1] m along x" in text
    assert f"r_C {program.singularity.radius:g} m, margin 0 m" in text
    assert 'id="summary">every segment is feasible<' in text


def test_the_glance_and_facts_of_a_program_in_mm_and_deg_are_in_mm_and_deg(tmp_path_factory):
    """ur10e_tool_mm_deg: the values the program writes come back as it writes them (the tool 150 mm, the
    rail [0, 1500] mm, the limits in mm/s and mm/s^2, r_C and its margin), and so do the segment's figures."""
    out, _ = _report(tmp_path_factory, "ur10e_tool_mm_deg.yaml", code=0)
    text = out.read_text()
    assert "xyz [0, 0, 150] mm, rpy [0, 0, 0] deg" in text
    assert "[0, 1500] mm along x; max velocity 250 mm/s, max acceleration 500 mm/s^2" in text
    assert "r_C 200 mm, margin 10 mm (kept: 210 mm)" in text
    plan = plan_program(load_program(PROGRAMS / "ur10e_tool_mm_deg.yaml"))
    least = plan.segments[0].measurement.min_clearance
    assert f"least clearance {least * 1000:.1f} mm at" in text
    assert re.search(r"max r_C [0-9.]+ mm", text) and " m at t" not in text


def test_an_infeasible_report_carries_checks_verdict_hints_and_opens_at_the_failure(crossing):
    out, output = crossing
    text = out.read_text()
    checked = check_file(PROGRAMS / "infeasible_crossing.yaml")
    seg = checked.segments[0]
    assert not seg.feasible and seg.reason == "crossing"
    assert "infeasible: crossing" in text
    for line in (seg.detail, *seg.hints):
        assert line and _escape(line) in text
    assert "1 of 1 segment has findings" in text
    assert "No usable cart law" in text and "failed:" in output
    # the replay opens where the cart, linear in time, passes closest to joint 1's axis
    plan = plan_program(load_program(PROGRAMS / "infeasible_crossing.yaml"))
    m = plan.segments[0].motion
    cart = np.interp(m.times, [m.t0, m.t1], [m.q_start[0], m.q_end[0]])
    gap = np.hypot(m.positions[:, 0] - cart - plan.robot.axis_xy[0], m.positions[:, 1] - plan.robot.axis_xy[1])
    config = _Page(text).config()
    assert config["start"] == pytest.approx(m.times[int(np.argmin(gap))] - m.t0, abs=1e-12)
    assert f"first failing instant, t = {m.times[int(np.argmin(gap))]:.2f} s" in text


def test_an_endpoint_inside_opens_at_the_taught_waypoint(endpoint):
    out, _ = endpoint
    text = out.read_text()
    program = load_program(PROGRAMS / "infeasible_endpoint_inside.yaml")
    assert "infeasible: end-inside" in text and "infeasible: start-inside" in text
    config = _Page(text).config()
    assert config["start"] == pytest.approx(program.times[1])  # segment 1 fails at its end, E2
    assert [name for name, _ in config["marks"]] == [w.name for w in program.waypoints]


def _escape(text: str) -> str:
    import html

    return html.escape(text)


# -- two cart axes (tests/data/two_axes/) -----------------------------------------------------------------------


DATA = ROOT / "tests" / "data" / "two_axes"


@pytest.fixture(scope="module")
def near():
    """The base overtakes the flange on the near side, then carries the arm on (two segments)."""
    plan = plan_program(load_program(DATA / "overtake_near.yaml"))
    assert plan.ok and plan.robot.axes == 2
    return plan


def _cart_track(config: dict) -> tuple[np.ndarray, dict]:
    commands = [umsgpack.unpackb(base64.b64decode(c)) for c in config["commands"]]
    animation = next(c for c in commands if c["type"] == "set_animation")
    tracks = {a["path"]: a["clip"]["tracks"][0] for a in animation["animations"]}
    values = {p: np.frombuffer(t["values"].data, dtype=np.float32).reshape(-1, 3) for p, t in tracks.items()
              if t["name"] == ".position"}
    return values["/meshcat/cobotplan/cart"], values


def test_the_report_of_a_two_axis_plan_names_both_axes_and_replays_x_and_y(near, tmp_path):
    out = tmp_path / "near.html"
    result = runner.invoke(app, ["report", str(DATA / "overtake_near.yaml"), "-o", str(out)])
    assert result.exit_code == 0, result.output
    size = out.stat().st_size
    assert size <= PAPER_REPORT_LIMIT
    text = out.read_text(encoding="utf-8")
    rows = dict(re.findall(r"<tr><th>([^<]+)</th><td>([^<]*)</td></tr>", text))
    assert rows["cart_x"] == "travel [0, 2] m along world x; max velocity 0.25 m/s, max acceleration 0.5 m/s^2"
    assert rows["cart_y"] == "travel [-0.5, 0.5] m along world y; max velocity 0.1 m/s, max acceleration 0.5 m/s^2"
    assert "rail" not in rows
    assert "The robot on its planar cart (cart_x and cart_y)" in text
    y = near.segments[0].joints[:, 1]
    assert "cart_x 0.4 &rarr; 1.4 m (within [0.4, 1.4])" in text
    assert f"cart_y 0 &rarr; 0 m (within [{y.min():.4g}, 0])" in text and y.min() < -0.1
    page = _Page(text)
    assert len(page.all("img")) == 3 * len(near.segments)
    # the carriage moves in x and y: the cart's track is the rows' cart columns at the frame times
    config = page.config()
    cart, positions = _cart_track(config)
    frames = np.minimum(np.arange(len(cart)) / config["fps"], config["duration"])
    traj = near.trajectory
    for k in (0, 1):
        assert np.allclose(cart[:, k], np.interp(frames, traj.times, traj.joints[:, k]), atol=1e-6)
    assert np.all(cart[:, 2] == 0.0) and np.ptp(cart[:, 1]) > 0.1
    # the y rail rides along x with the carriage
    rail_y = positions["/meshcat/cobotplan/rail_y"]
    assert np.allclose(rail_y[:, 0], cart[:, 0] + near.robot.mount.translation[0], atol=1e-6)
    assert np.all(rail_y[:, 1] == rail_y[0, 1])


def test_an_infeasible_two_axis_report_shows_the_linear_law_and_opens_at_the_failure(tmp_path):
    program = DATA / "overtake_crossing.yaml"
    plan = plan_program(load_program(program))
    seg = plan.segments[0]
    assert seg.reason.value == "crossing"
    out = tmp_path / "crossing.html"
    result = runner.invoke(app, ["report", str(program), "-o", str(out)])
    assert result.exit_code == 1, result.output
    text = out.read_text(encoding="utf-8")
    assert "No usable cart law" in text and "infeasible: crossing" in text
    assert out.stat().st_size <= PAPER_REPORT_LIMIT
    config = _Page(text).config()
    # it opens where the cart, linear in time, comes nearest to the flange
    m = seg.motion
    cart = np.column_stack([0.4 + 0.1 * m.times, np.zeros_like(m.times)])
    nearest = m.times[np.argmin(np.linalg.norm(m.positions[:, :2] - plan.robot.axis_xy - cart, axis=1))]
    assert config["start"] == pytest.approx(nearest) and 4.0 < nearest < 6.0
    cart, _ = _cart_track(config)
    t = np.minimum(np.arange(len(cart)) / config["fps"], config["duration"])
    # the cart linear in time between its taught positions (0.4, 0) and (1.4, 0) over 10 s
    assert np.allclose(cart[:, 0], 0.4 + 0.1 * t, atol=1e-6) and np.allclose(cart[:, 1], 0.0, atol=1e-7)


# -- what the paper report replays, against the CSV's rows --------------------------------


def _world_links(config: dict, robot, frame: int) -> tuple[np.ndarray, list[pin.SE3]]:
    """The cart's position and each link node's world pose at ``frame``, composed from the
    report's animation tracks (cart position, then each joint's quaternion on its placement)."""
    commands = [umsgpack.unpackb(base64.b64decode(c)) for c in config["commands"]]
    animation = next(c for c in commands if c["type"] == "set_animation")
    tracks = {a["path"]: {t["name"]: np.frombuffer(t["values"].data, dtype=np.float32) for t in a["clip"]["tracks"]}
              for a in animation["animations"]}
    cart = tracks["/" + "/".join(config["cart"])][".position"].reshape(-1, 3)[frame].astype(float)
    world, poses = pin.SE3(np.eye(3), cart) * robot.mount, []
    for j, link in enumerate(config["links"], start=1):
        x, y, z, w = tracks["/" + "/".join(link)][".quaternion"].reshape(-1, 4)[frame].astype(float)
        world = world * pin.SE3(pin.Quaternion(w, x, y, z).normalized().matrix(),
                                robot.model.jointPlacements[j].translation)
        poses.append(world)
    return cart, poses


def test_the_paper_replay_puts_the_cart_and_every_link_where_the_csv_rows_put_them(paper, tmp_path):
    """At frames spread over the 200 s, the cart and the link frames composed from the
    report's tracks agree within 1 mm (and 1 mrad) with the forward kinematics of the rows
    that ``cobotplan plan`` writes to CSV, interpolated at the frame's time."""
    csv = tmp_path / "paper.csv"
    result = runner.invoke(app, ["plan", str(PROGRAMS / "paper_ur10_line.yaml"), "-q", "-o", str(csv)])
    assert result.exit_code == 0, result.output
    table = np.loadtxt(csv, delimiter=",", skiprows=1)
    times, rows = table[:, 0], table[:, 1:]
    config = _Page(paper[0].read_text()).config()
    robot = plan_program(load_program(PROGRAMS / "paper_ur10_line.yaml")).robot
    data = robot.model.createData()
    for frame in (0, 1, 1234, 3000, 4567, 6000):
        t = frame / config["fps"]
        row = np.array([np.interp(t, times, rows[:, c]) for c in range(rows.shape[1])])
        cart, poses = _world_links(config, robot, frame)
        assert abs(cart[0] - row[0]) < 1e-3 and np.all(cart[1:] == 0.0)
        pin.forwardKinematics(robot.model, data, row[1:])
        for j, pose in enumerate(poses, start=1):
            expected = robot.base_in_world(row[0]) * data.oMi[j]
            assert np.linalg.norm(pose.translation - expected.translation) < 1e-3, (frame, j)
            assert np.linalg.norm(pin.log3(pose.rotation.T @ expected.rotation)) < 1e-3, (frame, j)
        # the flange, by the robot's own forward kinematics of the row, is where the last link puts it
        flange = poses[-1] * robot.model.frames[robot.flange_id].placement
        assert np.linalg.norm(flange.translation - robot.flange_in_world(row).translation) < 1e-3, frame


def test_the_report_loads_meshcat_s_scene_modules_only_and_meshcat_stays_whole():
    code = ("import sys; from cobotplan.outputs import replay as rp; from cobotplan.robot import load_robot; "
            "import numpy as np, pinocchio as pin; robot = load_robot('ur10', None, 'tool0', pin.SE3.Identity()); "
            "rp.replay(robot, np.linspace(0, 1, 5), np.zeros((5, 7)), 0.2, np.zeros((0, 3))); "
            "print(sorted(m for m in ('meshcat', 'meshcat.visualizer', 'zmq', 'IPython', 'tornado', 'scipy.spatial') "
            "if m in sys.modules)); import meshcat; print(meshcat.Visualizer.__name__, "
            "meshcat.geometry is rp._meshcat().geometry)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split("\n")[:2] == ["[]", "Visualizer True"], out.stdout + out.stderr
