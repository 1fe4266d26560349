"""The replay builder (cobotplan.outputs.replay): its animated nodes compose to pinocchio's forward kinematics,
frames interpolate the rows, the carriage moves in x and y on two cart axes, the meshes come from the URDF (or
links are drawn), the cylinder has radius r_C on joint 1's axis, and data that does not fit is refused."""

from __future__ import annotations

import base64
import json
import re
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import umsgpack
from conftest import PROGRAMS
from test_outputs_report import _Page
from typer.testing import CliRunner

from cobotplan.cli import app
from cobotplan.outputs import replay as rp

runner = CliRunner()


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


def test_a_replay_alone_is_a_complete_page(ur10):
    times, rows = _rows(ur10, 11)
    replay = rp.replay(ur10, times, rows, 0.2, np.zeros((0, 3)), element_id="alone")
    page = replay.document("just the replay")
    assert page.startswith("<!DOCTYPE html>") and "<title>just the replay</title>" in page
    assert page.index(replay.library) < page.index(replay.fragment)
    assert 'id="alone"' in replay.fragment and replay.frames == 61 and replay.duration == pytest.approx(2.0)


# -- the replay of a URDF arm in a report ---------------------------------------------------------------------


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
