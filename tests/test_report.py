"""``cobotplan report``: the page's structure, figures, verdicts, exit codes and atomic write, and the
replay builder's scene and frames (without a browser; tests/test_report_browser.py opens the page)."""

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
from cobotplan.outputs import replay as rp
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


# -- exit codes and the write -------------------------------------------------------------


def test_a_plan_that_fails_with_the_chosen_method_exits_1_with_the_report_written(tmp_path):
    out = tmp_path / "linear.html"
    result = runner.invoke(app, ["report", str(PROGRAMS / "paper_ur10_line.yaml"), "-o", str(out), "-m", "linear"])
    assert result.exit_code == 1, result.output
    text = out.read_text()
    plan = plan_program(load_program(PROGRAMS / "paper_ur10_line.yaml"), "linear")
    assert not plan.ok
    assert f"linear failed: {plan.segments[0].reason}" in text
    for finding in plan.findings:
        assert _escape(finding.message) in text
        assert f"{plan.label(finding)}: {finding.message}" in result.output.replace("\n", " ")


def test_bad_input_exits_2_and_writes_nothing(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text((PROGRAMS / "paper_ur10_line.yaml").read_text().replace("radius: 0.2", "radius: -0.2"))
    out = tmp_path / "r.html"
    out.write_text("previous")
    result = runner.invoke(app, ["report", str(bad), "-o", str(out)])
    assert result.exit_code == 2 and "error:" in result.output and "radius" in result.output
    assert out.read_text() == "previous"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.yaml", "r.html"]


@pytest.mark.parametrize("args, message", [
    (["-o", "{tmp}/missing/r.html"], "folder '{tmp}/missing' does not exist"),
    (["-o", "{tmp}"], "it is a directory"),
    (["-o", "{tmp}/r.html", "--method", "teleport"],
     "'teleport' is not one of 'corridor', 'variational', 'linear', 'redundant'"),
])
def test_usage_errors_exit_2(tmp_path, args, message):
    args = [a.format(tmp=tmp_path) for a in args]
    result = runner.invoke(app, ["report", str(PROGRAMS / "paper_ur10_line.yaml"), *args])
    assert result.exit_code == 2 and message.format(tmp=tmp_path) in result.output
    assert list(tmp_path.iterdir()) == []


def test_the_write_is_atomic(tmp_path, monkeypatch):
    import cobotplan.outputs.csv as csv_module

    out = tmp_path / "r.html"
    out.write_text("previous")
    real = csv_module.os.replace

    def refuse(src, dst):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(csv_module.os, "replace", refuse)
    result = runner.invoke(app, ["report", str(PROGRAMS / "ur3_line.yaml"), "-o", str(out)])
    monkeypatch.setattr(csv_module.os, "replace", real)
    assert result.exit_code == 2 and "No space left on device" in result.output
    assert out.read_text() == "previous" and [p.name for p in tmp_path.iterdir()] == ["r.html"]


def test_other_commands_do_not_import_the_report_s_libraries():
    code = ("import sys, cobotplan.cli, cobotplan.plan, cobotplan.check; "
            "print(sorted(m for m in ('meshcat', 'matplotlib', 'umsgpack') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


# -- the replay builder -------------------------------------------------------------------


@pytest.fixture(scope="module")
def ur10():
    from cobotplan.robot import load_robot

    return load_robot("ur10", None, "tool0", pin.SE3.Identity())


def _commands(replay: rp.Replay) -> list[dict]:
    data = re.search(r'<script type="application/json" id="[^"]+">(.*?)</script>', replay.fragment, re.S).group(1)
    return [umsgpack.unpackb(base64.b64decode(c)) for c in json.loads(data)["commands"]]


def _tracks(commands: list[dict]) -> dict[str, dict[str, np.ndarray]]:
    animation = next(c for c in commands if c["type"] == "set_animation")
    out = {}
    for a in animation["animations"]:
        out[a["path"]] = {t["name"]: np.frombuffer(t["values"].data, dtype=np.float32) for t in a["clip"]["tracks"]}
    return out


def _rows(robot, count: int, seed: int = 0, cart_axes: int = 1) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    times = np.linspace(0.0, 2.0, count)
    arm = np.cumsum(rng.normal(0.0, 0.2, (count, 6)), axis=0)
    cart = np.column_stack([np.linspace(0.1, 0.6, count), np.linspace(-0.2, 0.3, count)])[:, :cart_axes]
    return times, np.column_stack([cart, arm])


def test_the_link_nodes_replay_pinocchio_s_forward_kinematics(ur10):
    """Composing the animated nodes (cart, mount, each joint's placement) gives pinocchio's
    joint placements in the world, frame by frame."""
    times, rows = _rows(ur10, 61)
    replay = rp.replay(ur10, times, rows, 0.2, np.zeros((0, 3)), fps=30.0)
    tracks = _tracks(_commands(replay))
    assert list(tracks) == [replay.cart_path, *replay.nodes]
    data = ur10.model.createData()
    for f in (0, 17, 60):  # frames fall on the rows here (61 rows over 2 s at 30 fps)
        pin.forwardKinematics(ur10.model, data, rows[f, 1:])
        world = pin.SE3(np.eye(3), tracks[replay.cart_path][".position"].reshape(-1, 3)[f].astype(float)) * ur10.mount
        for j, path in enumerate(replay.nodes, start=1):
            x, y, z, w = tracks[path][".quaternion"].reshape(-1, 4)[f].astype(float)
            step = pin.SE3(pin.Quaternion(w, x, y, z).normalized().matrix(), ur10.model.jointPlacements[j].translation)
            world = world * step
            expected = ur10.base_in_world(rows[f, 0]) * data.oMi[j]
            assert np.allclose(world.homogeneous, expected.homogeneous, atol=2e-6), (f, path)


def test_frames_interpolate_the_rows_and_hold_rows_that_are_not_finite():
    times = np.array([0.0, 0.5, 1.0, 1.05])
    rows = np.array([[0.0, 0.0], [1.0, 10.0], [np.nan, np.nan], [2.0, 20.0]])
    t, frames = rp._frames(times, rows, 10.0)
    assert np.allclose(t, [0, .1, .2, .3, .4, .5, .6, .7, .8, .9, 1.0, 1.05])
    assert np.allclose(frames[:6, 0], t[:6] * 2.0)
    assert np.allclose(frames[6:11, 0], 1.0)  # the NaN row holds its predecessor
    assert frames[-1, 0] == 2.0


def test_two_cart_axes_move_the_carriage_in_x_and_y(ur10):
    times, rows = _rows(ur10, 61, cart_axes=2)
    replay = rp.replay(ur10, times, rows, 0.2, np.zeros((0, 3)), cart_axes=("x", "y"), fps=30.0)
    cart = _tracks(_commands(replay))[replay.cart_path][".position"].reshape(-1, 3)
    assert np.allclose(cart[:, 0], rows[:, 0], atol=1e-6) and np.allclose(cart[:, 1], rows[:, 1], atol=1e-6)
    assert np.all(cart[:, 2] == 0.0)
    paths = [c["path"] for c in _commands(replay) if c["type"] == "set_object"]
    assert "/meshcat/cobotplan/rail_x" in paths and "/meshcat/cobotplan/rail_y" in paths


def test_meshes_come_from_the_urdf_and_an_arm_without_them_gets_links(ur10):
    times, rows = _rows(ur10, 11)
    geometry = rp.robot_geometry(ur10, meshes="collision")
    assert geometry is not None and len(geometry.geometryObjects) >= 7
    with_meshes = _commands(rp.replay(ur10, times, rows, 0.2, np.zeros((0, 3)), geometry=geometry))
    plain = rp.replay(ur10, times, rows, 0.2, np.zeros((0, 3)), geometry=None)
    bare = _commands(plain)

    def objects(commands, node):
        return [c for c in commands if c["type"] == "set_object" and c["path"].startswith(node + "/")
                and c["path"].count("/") == node.count("/") + 1]

    for node in plain.nodes:
        meshes = [c["object"]["geometries"][0] for c in objects(with_meshes, node)]
        assert any(g["type"] == "BufferGeometry" for g in meshes), node
        shapes = [c["object"]["geometries"][0]["type"] for c in objects(bare, node)]
        assert "CylinderGeometry" in shapes, node
    # every mesh of the URDF is drawn, under the node of its parent joint
    mesh_paths = {c["path"].rsplit("/", 1)[-1] for c in with_meshes if c["type"] == "set_object"}
    assert {o.name for o in geometry.geometryObjects} <= mesh_paths


def test_the_cylinder_has_radius_r_c_on_joint_1_s_axis(ur10):
    times, rows = _rows(ur10, 11)
    commands = _commands(rp.replay(ur10, times, rows, 0.37, np.array([[0.5, 0.1, 0.2], [0.6, 0.1, 1.4]])))
    cylinder = next(c for c in commands if c["type"] == "set_object" and c["path"].endswith("/cart/cylinder"))
    assert cylinder["object"]["geometries"][0]["radiusTop"] == 0.37
    pose = next(c for c in commands if c["type"] == "set_transform" and c["path"].endswith("/cart/cylinder"))
    matrix = np.array(pose["matrix"]).reshape(4, 4).T
    assert np.allclose(matrix[:2, 3], ur10.axis_xy) and np.allclose(matrix[:3, 1], [0, 0, 1])
    assert cylinder["object"]["geometries"][0]["height"] > 1.2  # spans the path's heights


@pytest.mark.parametrize("kwargs, message", [
    ({"rows": np.zeros((5, 6))}, "rows must have shape (5, 7)"),
    ({"cart_axes": ("z",)}, "cart axes must be distinct names among x, y"),
    ({"times": np.array([0.0, 1.0, 1.0, 2.0, 3.0])}, "times must be increasing"),
])
def test_the_builder_refuses_data_that_does_not_fit(ur10, kwargs, message):
    args = {"times": np.linspace(0, 1, 5), "rows": np.zeros((5, 7)), "cart_axes": ("x",)} | kwargs
    with pytest.raises(ValueError, match=re.escape(message)):
        rp.replay(ur10, args["times"], args["rows"], 0.2, np.zeros((0, 3)), cart_axes=args["cart_axes"])


def test_start_time_is_clipped_to_the_replay(ur10):
    times, rows = _rows(ur10, 11)
    for start, expected in ((-5.0, 0.0), (1.25, 1.25), (99.0, 2.0)):
        replay = rp.replay(ur10, times + 3.0, rows, 0.2, np.zeros((0, 3)), start_time=start + 3.0)
        data = re.search(r'<script type="application/json" id="[^"]+">(.*?)</script>', replay.fragment, re.S)
        assert json.loads(data.group(1))["start"] == pytest.approx(expected)


def test_the_corridor_holds_the_law_and_its_edges_are_the_region_s(paper_program):
    from cobotplan.cart.region import region
    from cobotplan.outputs.plots import corridor
    from cobotplan.verify import Bounds

    plan = plan_program(load_program(paper_program))
    seg = plan.segments[0]
    reg = region(seg.motion, plan.robot.axis_xy, Bounds.of(plan.program).clearance)
    law = seg.joints[:, 0]
    lo, hi = corridor(reg, law, (0.0, 1.0))
    assert np.all(lo <= law + 1e-12) and np.all(law <= hi + 1e-12)
    inside = reg.present
    assert inside.any() and (~inside).any()
    assert np.all((hi[inside] == reg.lower[inside]) | (lo[inside] == reg.upper[inside]))
    assert np.all(lo[~inside] == 0.0) and np.all(hi[~inside] == 1.0)


def _urdf_program(tmp_path: Path, urdf: Path) -> Path:
    text = (PROGRAMS / "paper_ur10_line.yaml").read_text()
    text = text.replace("  model: ur10\n", f"  urdf: {urdf}\n").replace("step: 0.03947108742845865", "step: 0.5")
    program = tmp_path / "urdf_line.yaml"
    program.write_text(text)
    return program


def test_a_urdf_arm_is_drawn_with_its_meshes_or_with_links_when_they_cannot_be_found(tmp_path):
    from cobotplan.robot.model import _erd_urdf

    shipped = _erd_urdf("ur10")
    copied = tmp_path / "ur10_copy.urdf"  # its package:// meshes cannot be found from here
    copied.write_text(shipped.read_text())
    for urdf, kind in ((shipped, "BufferGeometry"), (copied, "CylinderGeometry")):
        program = _urdf_program(tmp_path, urdf)
        out = tmp_path / f"{urdf.stem}.html"
        result = runner.invoke(app, ["report", str(program), "-o", str(out)])
        assert result.exit_code == 0, result.output
        config = _Page(out.read_text()).config()
        commands = [umsgpack.unpackb(base64.b64decode(c)) for c in config["commands"]]
        shoulder = "/" + "/".join(config["links"][0])
        kinds = {c["object"]["geometries"][0]["type"] for c in commands
                 if c["type"] == "set_object" and c["path"].startswith(shoulder + "/")
                 and c["path"].count("/") == shoulder.count("/") + 1}
        assert kind in kinds, (urdf, kinds)


def test_a_replay_alone_is_a_complete_page(ur10):
    times, rows = _rows(ur10, 11)
    replay = rp.replay(ur10, times, rows, 0.2, np.zeros((0, 3)), element_id="alone")
    page = replay.document("just the replay")
    assert page.startswith("<!DOCTYPE html>") and "<title>just the replay</title>" in page
    assert page.index(replay.library) < page.index(replay.fragment)
    assert 'id="alone"' in replay.fragment and replay.frames == 61 and replay.duration == pytest.approx(2.0)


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


def test_a_revolute_track_is_continuous_and_of_unit_length(ur10):
    """The quaternion tracks are linear in cos(q/2), sin(q/2): unit length, and no sign flip
    between frames (three.js interpolates neighbouring keys), even over several turns."""
    count = 301
    arm = np.outer(np.linspace(0.0, 1.0, count), [3 * np.pi, -2 * np.pi, 1.0, 7.0, -4.0, 12.0])
    pos, quat = rp._joint_tracks(ur10.model, arm)
    assert np.allclose(np.linalg.norm(quat, axis=2), 1.0, atol=1e-12)
    assert np.all(np.sum(quat[1:] * quat[:-1], axis=2) > 0.99)
    for f in (0, 150, 300):  # pinocchio's liMi, frame by frame
        data = ur10.model.createData()
        pin.forwardKinematics(ur10.model, data, arm[f])
        for j in range(6):
            x, y, z, w = quat[f, j]
            assert np.allclose(pin.Quaternion(w, x, y, z).matrix(), data.liMi[j + 1].rotation, atol=1e-12)
            assert np.allclose(pos[f, j], data.liMi[j + 1].translation, atol=1e-12)


def test_the_report_loads_meshcat_s_scene_modules_only_and_meshcat_stays_whole():
    code = ("import sys; from cobotplan.outputs import replay as rp; from cobotplan.robot import load_robot; "
            "import numpy as np, pinocchio as pin; robot = load_robot('ur10', None, 'tool0', pin.SE3.Identity()); "
            "rp.replay(robot, np.linspace(0, 1, 5), np.zeros((5, 7)), 0.2, np.zeros((0, 3))); "
            "print(sorted(m for m in ('meshcat', 'meshcat.visualizer', 'zmq', 'IPython', 'tornado', 'scipy.spatial') "
            "if m in sys.modules)); import meshcat; print(meshcat.Visualizer.__name__, "
            "meshcat.geometry is rp._meshcat().geometry)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split("\n")[:2] == ["[]", "Visualizer True"], out.stdout + out.stderr


@pytest.mark.parametrize("name", ["paper_ur10_line.yaml", "infeasible_crossing.yaml", "ur10_multi_segment.yaml",
                                  "infeasible_endpoint_inside.yaml"])
def test_check_s_verdict_from_the_report_s_corridor_plan_is_check_file_s(name):
    from cobotplan.check import check_plan

    plan = plan_program(load_program(PROGRAMS / name))
    assert plan.method == "corridor"
    assert check_plan(plan, PROGRAMS / name) == check_file(PROGRAMS / name)


def test_check_plan_refuses_a_plan_of_another_method():
    from cobotplan.check import check_plan

    plan = plan_program(load_program(PROGRAMS / "paper_ur10_line.yaml"), "linear")
    with pytest.raises(ValueError, match="check needs a corridor plan at the planner's grid, got linear"):
        check_plan(plan)
