"""The taught waypoints as the pendant shows them and joints for a pose (cobotplan.teach, through `cobotplan poses`
and `cobotplan ik`). Their text is in test_outputs_teach.py, the commands' options and usage errors in
test_cli_ik.py.

The references are written here from published data and first principles, not from
cobotplan's model: UR's DH table and a standard-DH chain (tests/published_ur.py), the
frames of example-robot-data's URDFs through pinocchio, scipy's rotations.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yaml
from props import si_program
from published_ur import ALPHA, PUBLISHED_DH, dh_forward
from scipy.spatial.transform import Rotation
from typer.testing import CliRunner

from cobotplan.cli import app
from cobotplan.program import load_program
from cobotplan.robot import Robot, load_robot, mount_placement
from cobotplan.teach import configuration

ROOT = Path(__file__).resolve().parent.parent
UR10E = ROOT / "programs" / "ur10e_tool_mm_deg.yaml"
RZ_PI = np.diag([-1.0, -1.0, 1.0, 1.0])  # base_link -> the DH base (the controller's base frame)
runner = CliRunner()

#: Mounts as (xyz [m], rpy [rad]): upright and turned, and hanging.
MOUNTS = [([0.1, -0.4, 0.5], [0.0, 0.0, 0.7]), ([0.0, 0.3, 1.8], [math.pi, 0.0, -0.4])]
#: TCPs as (xyz [m], rpy [rad]).
TCPS = [([0.0, 0.0, 0.15], [0.0, 0.0, 0.0]), ([0.04, -0.03, 0.15], [0.3, -0.5, 1.2])]


def invoke(args):
    result = runner.invoke(app, [str(a) for a in args])
    assert result.exception is None or isinstance(result.exception, SystemExit), result.output
    return result


def placement(xyz, rpy) -> np.ndarray:
    """4x4 with R = Rz(yaw) Ry(pitch) Rx(roll), from scipy."""
    out = np.eye(4)
    out[:3, :3] = Rotation.from_euler("ZYX", rpy[::-1]).as_matrix()
    out[:3, 3] = xyz
    return out


def carriage(x: float, y: float = 0.0) -> np.ndarray:
    out = np.eye(4)
    out[:2, 3] = x, y
    return out


def euler_matrix(phi, theta, psi) -> np.ndarray:
    """The format's R = Rz(phi) Ry(theta) Rx(psi)."""
    return Rotation.from_euler("ZYX", [phi, theta, psi]).as_matrix()


def world_values(T: np.ndarray) -> list[float]:
    """[x, y, z, phi, theta, psi] of a 4x4 pose, from scipy."""
    return [*T[:3, 3], *Rotation.from_matrix(T[:3, :3]).as_euler("ZYX")]


def csv_of(values) -> str:
    return ",".join(repr(float(v)) for v in values)


def wrapped(a, b) -> np.ndarray:
    d = np.asarray(a, float) - np.asarray(b, float)
    return (d + np.pi) % (2 * np.pi) - np.pi


def program_text(model: str, mount, tcp, waypoints: list[list[float]], mm_deg: bool, axes: int = 1) -> str:
    """A program for ``model`` with waypoints given in SI (cart [m], arm [rad]), written in
    SI or in mm and degrees."""
    length = 1000.0 if mm_deg else 1.0
    angle = 180.0 / math.pi if mm_deg else 1.0

    def lengths(values):
        return [float(v) * length for v in values]

    def angles(values):
        return [float(v) * angle for v in values]

    data = {
        "version": 1, "name": f"{model}-poses",
        "robot": {"model": model, "mount": {"xyz": lengths(mount[0]), "rpy": angles(mount[1])}},
        "cart": {"limits": [lengths([-1.0, 3.0]), lengths([-1.0, 3.0])], "axes": ["x", "y"]} if axes == 2
        else {"limits": lengths([-1.0, 3.0])},
        "singularity": {"radius": 0.1 * length},
        "planner": {"step": 0.1},
        "waypoints": [],
    }
    if mm_deg:
        data["units"] = {"length": "mm", "angle": "deg"}
    if tcp is not None:
        data["robot"]["tcp"] = {"xyz": lengths(tcp[0]), "rpy": angles(tcp[1])}
    for k, q in enumerate(waypoints):
        wp = {"name": f"W{k}", "joints": lengths(q[:axes]) + angles(q[axes:])}
        if k:
            wp.update(move="line", duration=1.0)
        data["waypoints"].append(wp)
    return yaml.safe_dump(data, sort_keys=False)


def write(tmp_path: Path, text: str, name: str = "prog.yaml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def poses_json(path: Path) -> dict:
    result = invoke(["poses", path, "--json"])
    assert result.exit_code == 0, result.output
    return json.loads(result.stdout)


def ik_json(*args) -> dict:
    result = invoke(["ik", *args, "--json"])
    assert result.exit_code == 0, result.output
    return json.loads(result.stdout)


# -- the published DH chain, frame by frame ---------------------------------------------------


def dh_frames(dh, q) -> list[np.ndarray]:
    """Frames 0..6 of the standard DH chain of UR's table (frame 0 the DH base)."""
    d1, a2, a3, d4, d5, d6 = dh
    a = (0.0, a2, a3, 0.0, 0.0, 0.0)
    d = (d1, 0.0, 0.0, d4, d5, d6)
    frames = [np.eye(4)]
    for i in range(6):
        ct, st, ca, sa = math.cos(q[i]), math.sin(q[i]), math.cos(ALPHA[i]), math.sin(ALPHA[i])
        A = np.array([[ct, -st * ca, st * sa, a[i] * ct], [st, ct * ca, -ct * sa, a[i] * st],
                      [0.0, sa, ca, d[i]], [0.0, 0.0, 0.0, 1.0]])
        frames.append(frames[-1] @ A)
    return frames


def reference_flags(dh, q) -> dict | None:
    """Shoulder, elbow and wrist as the documentation defines them, from the DH frames; None
    near a flag's singularity (the test then skips the configuration)."""
    f = dh_frames(dh, q)
    wrist_centre, shoulder_axis = f[5][:3, 3], f[1][:3, 2]
    towards = wrist_centre[:2] / np.linalg.norm(wrist_centre[:2])
    side = towards[0] * shoulder_axis[1] - towards[1] * shoulder_axis[0]  # > 0: the offset is on the left
    s, e, w = f[1][:3, 3], f[2][:3, 3], f[3][:3, 3]
    perp = np.cross(shoulder_axis, w - s)
    if abs(perp[2]) < 1e-3 * np.linalg.norm(perp) or abs(math.sin(q[2])) < 1e-3 or abs(side) < 1e-3:
        return None
    perp = perp if perp[2] > 0 else -perp
    return {"shoulder": "left" if side > 0 else "right", "elbow": "up" if (e - s) @ perp > 0 else "down",
            "wrist": "noflip" if math.sin(q[4]) > 0 else "flip"}


def test_the_frame_by_frame_chain_is_the_published_forward_kinematics():
    q = np.random.default_rng(30).uniform(-np.pi, np.pi, 6)
    for dh in PUBLISHED_DH.values():
        assert np.abs(dh_frames(dh, q)[-1] - dh_forward(dh, q)).max() < 1e-12


# -- poses -------------------------------------------------------------------------------------


@pytest.mark.parametrize("mm_deg", [False, True], ids=["si", "mm_deg"])
@pytest.mark.parametrize("name", list(PUBLISHED_DH))
def test_poses_json_is_the_published_dh_kinematics(tmp_path, name, mm_deg):
    """World pose, pendant pose, clearance and flags of every waypoint, against UR's table."""
    rng = np.random.default_rng(31 + list(PUBLISHED_DH).index(name))
    dh = PUBLISHED_DH[name]
    checked = 0
    for mount in MOUNTS:
        for tcp in (None, *TCPS):
            waypoints = [[rng.uniform(0, 2), *rng.uniform(-np.pi, np.pi, 6)] for _ in range(4)]
            path = write(tmp_path, program_text(name, mount, tcp, waypoints, mm_deg))
            doc = poses_json(path)
            assert doc["program"] == f"{name}-poses" and doc["model"] == name
            assert [w["name"] for w in doc["waypoints"]] == [f"W{k}" for k in range(4)]
            tool = np.eye(4) if tcp is None else placement(*tcp)
            for got, q7 in zip(doc["waypoints"], waypoints):
                assert set(got) >= {"name", "tcp_world", "tcp_base_pendant", "clearance"}
                q = np.array(q7[1:])
                flange_dh = dh_forward(dh, q)
                tcp_dh = flange_dh @ tool
                pendant = np.array(got["tcp_base_pendant"])
                assert np.abs(pendant[:3] - tcp_dh[:3, 3] * 1000.0).max() < 1e-8  # mm
                assert np.linalg.norm(pendant[3:]) <= np.pi + 1e-12
                assert np.abs(Rotation.from_rotvec(pendant[3:]).as_matrix() - tcp_dh[:3, :3]).max() < 1e-9
                base = carriage(q7[0]) @ placement(*mount) @ RZ_PI
                world = base @ tcp_dh
                pose = np.array(got["tcp_world"])
                assert np.abs(pose[:3] - world[:3, 3]).max() < 1e-9
                assert np.abs(euler_matrix(*pose[3:]) - world[:3, :3]).max() < 1e-9
                flange = base @ flange_dh
                axis = base[:2, 3]  # joint 1 turns about the DH base's z axis
                assert got["clearance"] == pytest.approx(np.hypot(*(flange[:2, 3] - axis)), abs=1e-9)
                ref = reference_flags(dh, q)
                if ref is not None:
                    checked += 1
                    assert got["configuration"] == ref
                    bits = 4 * (ref["shoulder"] == "left") + 2 * (ref["wrist"] == "flip") + int(math.sin(q[2]) < 0)
                    assert got["branch"] == bits
                assert got["within_limits"] is True and got["joints"] == pytest.approx(q7, abs=1e-12)
    assert checked >= 20


@pytest.mark.parametrize("name", ["ur3", "ur5", "ur10"])
def test_flags_are_the_physical_arm_of_the_urdf(name):
    """On example-robot-data's URDFs (their real link offsets): the shoulder joint's sideways
    offset, and the elbow against the line shoulder -> wrist 1, in base_link (z up)."""
    robot = load_robot(name, None, "tool0", pin.SE3.Identity())
    m, d = robot.model, robot.model.createData()
    rng = np.random.default_rng(32)
    seen = set()
    for q in rng.uniform(-np.pi, np.pi, (300, 6)):
        jac = pin.computeJointJacobians(m, d, q)
        o = [d.oMi[i].translation for i in range(7)]
        lift_axis = jac[3:, 1]  # joint 2's axis in base_link (the URDFs turn about their y)
        wrist = o[6]  # wrist 3's origin: the wrist centre, d6 behind the flange on joint 6's axis
        towards = wrist[:2] / np.linalg.norm(wrist[:2])
        side = towards[0] * o[2][1] - towards[1] * o[2][0]  # the shoulder joint's origin beside the base axis
        perp = np.cross(lift_axis, o[4] - o[2])
        if abs(perp[2]) < 1e-2 * np.linalg.norm(perp) or abs(math.sin(q[2])) < 1e-2 or abs(side) < 1e-2:
            continue
        perp = perp if perp[2] > 0 else -perp
        conf = configuration(robot, q)
        assert conf.shoulder == ("left" if side > 0 else "right")
        assert conf.elbow == ("up" if (o[3] - o[2]) @ perp > 0 else "down")
        assert conf.wrist == ("noflip" if math.sin(q[4]) > 0 else "flip")
        seen.add(str(conf))
    assert len(seen) == 8  # every combination occurs


def _not_a_ur_arm() -> pin.Model:
    """A 6R arm of another structure: joint 1 about z, then y, y, x, y, x."""
    model = pin.Model()
    parent = 0
    for k, (joint, offset) in enumerate(zip(
            (pin.JointModelRZ, pin.JointModelRY, pin.JointModelRY, pin.JointModelRX, pin.JointModelRY,
             pin.JointModelRX),
            ([0, 0, 0.3], [0.05, 0, 0.1], [0.4, 0, 0], [0.3, 0.02, 0], [0.1, 0, 0], [0.08, 0, 0]))):
        parent = model.addJoint(parent, joint(), pin.SE3(np.eye(3), np.array(offset, float)), f"j{k + 1}",
                                np.array([10.0]), np.array([3.0]), np.array([-6.0]), np.array([6.0]))
    model.addFrame(pin.Frame("tool0", parent, 0, pin.SE3(np.eye(3), np.array([0.05, 0, 0])), pin.FrameType.OP_FRAME))
    return model


def test_flags_are_singular_on_the_singularity_and_absent_without_the_ur_structure():
    robot = load_robot("ur10e", None, "tool0", pin.SE3.Identity())
    assert configuration(robot, [0.3, -1.2, 0.0, -1.0, 0.7, 0.1]).elbow == "singular"
    assert configuration(robot, [0.3, -1.2, 1.0, -1.0, 0.0, 0.1]).wrist == "singular"
    assert configuration(robot, [0.3, -1.2, 1.0, -1.0, -0.7, 0.1]).wrist == "flip"
    other = Robot("other", _not_a_ur_arm(), "tool0", pin.SE3.Identity())
    assert other.analytic is None and configuration(other, np.zeros(6)) is None


def test_poses_of_an_arm_without_the_ur_structure_have_no_flags_and_the_model_base():
    from cobotplan.teach import program_poses

    prog = load_program(UR10E)
    other = Robot("other", _not_a_ur_arm(), "tool0", pin.SE3.Identity(), mount_placement([0, 0, 0.15], [0, 0, 0]))
    result = program_poses(prog, other)
    m, d = other.model, other.model.createData()
    for got, q7 in zip(result.waypoints, (w.joints for w in prog.waypoints)):
        doc = got.as_json()
        assert doc["configuration"] is None and doc["branch"] is None
        pin.framesForwardKinematics(m, d, np.array(q7[1:]))
        tcp = d.oMf[m.getFrameId("tool0")].homogeneous @ placement([0, 0, 0.15], [0, 0, 0])
        assert np.abs(np.array(doc["tcp_base_pendant"][:3]) - tcp[:3, 3] * 1000).max() < 1e-9  # no Rz(pi)


def test_poses_of_a_two_axis_cart_measure_from_the_moved_axis(tmp_path):
    waypoints = [[0.4, -0.3, 0.2, -1.3, 1.6, -1.9, 1.1, 0.3], [1.1, 0.25, -0.5, -1.1, 1.2, -1.5, 1.5, 0.2]]
    mount = MOUNTS[0]
    path = write(tmp_path, program_text("ur5e", mount, TCPS[0], waypoints, True, axes=2))
    doc = poses_json(path)
    for got, q8 in zip(doc["waypoints"], waypoints):
        base = carriage(q8[0], q8[1]) @ placement(*mount) @ RZ_PI
        flange = base @ dh_forward(PUBLISHED_DH["ur5e"], q8[2:])
        assert got["clearance"] == pytest.approx(np.hypot(*(flange[:2, 3] - base[:2, 3])), abs=1e-9)
        assert np.abs(np.array(got["tcp_world"][:3]) - (flange @ placement(*TCPS[0]))[:3, 3]).max() < 1e-9


def test_poses_marks_joints_outside_the_limits(tmp_path):
    text = UR10E.read_text().replace("[500, -70.76,", "[500, -370.76,")
    result = invoke(["poses", write(tmp_path, text)])
    assert result.exit_code == 0
    assert "OUTSIDE" in result.stderr
    assert ("warning: waypoint 'A': its joints are outside the model's limits (cobotplan check says which)"
            in " ".join(result.stderr.split()))
    doc = poses_json(tmp_path / "prog.yaml")
    assert [w["within_limits"] for w in doc["waypoints"]] == [False, True]


@pytest.mark.parametrize("old, new, words", [
    ("pose: [0.75, -0.4, 0.25,", "pose: [0.76, -0.4, 0.25,", "disagrees with the forward kinematics of its joints"),
    ("via: [0.52, 0.0, 0.22]", "via: [0.7, 0.0, 0.2]", "is collinear with the flange positions"),
])
def test_poses_refuses_what_check_and_plan_refuse(tmp_path, old, new, words):
    """A recorded pose off its joints' forward kinematics, or an arc's via on its chord, make the program
    invalid for every command: poses says so as check does (exit 2), located at the same field."""
    text = (ROOT / "programs" / "ur5_arc.yaml").read_text()
    assert old in text
    path = write(tmp_path, text.replace(old, new))
    shown, checked = invoke(["poses", path]), invoke(["check", path])
    assert shown.exit_code == checked.exit_code == 2, shown.output
    errors = [line for line in shown.stderr.splitlines() if line.startswith("error: ")]
    assert len(errors) == 1 and words in errors[0]
    assert errors[0] in checked.stderr.splitlines()


# -- world and pendant, both ways --------------------------------------------------------------


def _written_world(pose_si, mm_deg: bool) -> list[float]:
    return [v * 1000.0 for v in pose_si[:3]] + [math.degrees(v) for v in pose_si[3:]] if mm_deg else list(pose_si)


@pytest.mark.parametrize("program", ["ur10e_tool_mm_deg.yaml", "paper_ur10_line.yaml", "ur10_inverted.yaml",
                                     "ur5_arc.yaml", "ur3_line.yaml"])
def test_poses_then_ik_gives_back_the_taught_joints(program):
    """What poses shows, typed into ik (world or pendant form) with the waypoint's cart, lists
    the taught joints under poses' branch, and chooses them with --near."""
    path = ROOT / "programs" / program
    prog = load_program(path)
    mm_deg = prog.units.length == "mm"
    doc = poses_json(path)
    for got, wp in zip(doc["waypoints"], prog.waypoints):
        cart = wp.joints[0] * (1000.0 if mm_deg else 1.0)
        common = ["--program", path, "--cart", repr(cart), "--near", wp.name]
        by_world = ik_json(*common, "--world", csv_of(_written_world(got["tcp_world"], mm_deg)))
        by_pendant = ik_json(*common, "--pendant", csv_of(got["tcp_base_pendant"]))
        for res in (by_world, by_pendant):
            chosen = next(b for b in res["branches"] if b["branch"] == res["chosen"])
            assert res["chosen"] == got["branch"]
            assert np.abs(np.array(chosen["joints"]) - wp.joints[1:]).max() < 1e-9
            assert chosen["configuration"] == got["configuration"]
            assert res["clearance"] == pytest.approx(got["clearance"], abs=1e-9)
            assert res["tcp_base_pendant"] == pytest.approx(got["tcp_base_pendant"], abs=1e-7)
        for a, b in zip(by_world["branches"], by_pendant["branches"]):
            assert a["reachable"] == b["reachable"]
            if a["reachable"]:
                assert np.abs(np.array(a["joints"]) - b["joints"]).max() < 1e-9


# -- ik ----------------------------------------------------------------------------------------


def _fk_world(robot, tcp: pin.SE3, cart: float, q) -> np.ndarray:
    """The TCP in the world by pinocchio's FK of the model's tool0 frame."""
    m, d = robot.model, robot.model.createData()
    pin.framesForwardKinematics(m, d, np.asarray(q, float))
    carriage_frame = pin.SE3(np.eye(3), np.array([cart, 0.0, 0.0]))
    return (carriage_frame * robot.mount * d.oMf[m.getFrameId("tool0")] * tcp).homogeneous


@pytest.mark.parametrize("name", ["ur3", "ur5", "ur10", *PUBLISHED_DH])
def test_ik_branches_reproduce_the_pose_and_are_distinct(name):
    rng = np.random.default_rng(33)
    mount, tcp = MOUNTS[1], TCPS[1]
    robot = load_robot(name, None, "tool0", mount_placement(*mount))
    tool = mount_placement(*tcp)
    full = 0
    for _ in range(6):
        q, cart = rng.uniform(-np.pi, np.pi, 6), float(rng.uniform(-1, 2))
        target = _fk_world(robot, tool, cart, q)
        res = ik_json("--model", name, "--mount", csv_of([*mount[0], *mount[1]]), "--tcp", csv_of([*tcp[0], *tcp[1]]),
                      "--cart", repr(cart), "--world", csv_of(world_values(target)))
        assert res["method"] == "analytic" and len(res["branches"]) == 8
        assert [b["branch"] for b in res["branches"]] == list(range(8))
        found = [np.array(b["joints"]) for b in res["branches"] if b["reachable"]]
        full += len(found) == 8
        for b, joints in zip([b for b in res["branches"] if b["reachable"]], found):
            fk = _fk_world(robot, tool, cart, joints)
            assert np.abs(fk[:3, 3] - target[:3, 3]).max() < 1e-9
            assert np.abs(fk[:3, :3] - target[:3, :3]).max() < 1e-9
            lower, upper = robot.model.lowerPositionLimit, robot.model.upperPositionLimit
            assert b["within_limits"] == bool(np.all(joints >= lower - 1e-9) and np.all(joints <= upper + 1e-9))
            assert b["configuration"] is not None
        for i in range(len(found)):
            for j in range(i):
                assert np.abs(wrapped(found[i], found[j])).max() > 1e-3
        assert min(np.abs(wrapped(f, q)).max() for f in found) < 1e-9  # the joints the pose came from
        assert len({json.dumps(b["configuration"]) for b in res["branches"] if b["reachable"]}) == len(found)
    assert full >= 1


def test_ik_chooses_the_branch_nearest_near_and_unwraps_toward_it():
    robot = load_robot("ur10e", None, "tool0", pin.SE3.Identity())
    q = np.array([0.4, -1.3, 1.7, -1.9, -1.5, 0.2])
    target = _fk_world(robot, pin.SE3.Identity(), 0.0, q)
    turns = np.array([-2 * np.pi, 0.0, 0.0, 0.0, 0.0, -2 * np.pi])  # a turn away on joints 1 and 6, inside +-2 pi
    near = q + turns + [0.0, 0.05, -0.05, 0.0, 0.0, 0.0]
    res = ik_json("--model", "ur10e", "--cart", "0", "--world", csv_of(world_values(target)), "--near", csv_of(near))
    chosen = next(b for b in res["branches"] if b["branch"] == res["chosen"])
    assert np.abs(np.array(chosen["joints"]) - (q + turns)).max() < 1e-9
    assert chosen["distance"] == pytest.approx(np.linalg.norm([0.05, 0.05]), abs=1e-9)
    assert all(b["distance"] >= chosen["distance"] for b in res["branches"] if b["reachable"])
    plain = ik_json("--model", "ur10e", "--cart", "0", "--world", csv_of(world_values(target)))
    first = next(b for b in plain["branches"] if b["reachable"] and b["within_limits"])
    assert plain["chosen"] == first["branch"]
    assert all(abs(v) <= np.pi + 1e-12 for b in plain["branches"] if b["reachable"] for v in b["joints"])
    asked = ik_json("--model", "ur10e", "--cart", "0", "--world", csv_of(world_values(target)), "--branch", "5")
    assert asked["chosen"] == 5


def test_the_tcp_moves_the_target_of_the_flange():
    """The joints for a TCP pose P with the tool T are those for the flange at P T^-1 without it."""
    rng = np.random.default_rng(34)
    robot = load_robot("ur10e", None, "tool0", pin.SE3.Identity())
    for tcp in TCPS:
        tool = mount_placement(*tcp)
        for q in rng.uniform(-np.pi, np.pi, (4, 6)):
            pose = pin.SE3(_fk_world(robot, tool, 0.0, q))
            flange = pose * tool.inverse()
            with_tool = ik_json("--model", "ur10e", "--tcp", csv_of([*tcp[0], *tcp[1]]), "--cart", "0",
                                "--world", csv_of(world_values(pose.homogeneous)))
            without = ik_json("--model", "ur10e", "--cart", "0", "--world", csv_of(world_values(flange.homogeneous)))
            for a, b in zip(with_tool["branches"], without["branches"]):
                assert a["reachable"] == b["reachable"]
                if a["reachable"]:
                    assert np.abs(np.array(a["joints"]) - b["joints"]).max() < 1e-9


def test_ik_in_mm_and_degrees_is_the_si_program_scaled(tmp_path):
    si = write(tmp_path, yaml.safe_dump(si_program(UR10E), sort_keys=False), "si.yaml")
    world_mm_deg = [1000, 235, 1367, 159.774, -2.0318, -26.1109]
    world_si = [v / 1000 for v in world_mm_deg[:3]] + [math.radians(v) for v in world_mm_deg[3:]]
    a = invoke(["ik", "--program", UR10E, "--cart", "1100", "--world", csv_of(world_mm_deg), "--near", "B"])
    b = invoke(["ik", "--program", si, "--cart", "1.1", "--world", csv_of(world_si), "--near", "B"])
    assert a.exit_code == b.exit_code == 0
    line_mm = yaml.safe_load(a.stdout)[0]["joints"]
    line_si = yaml.safe_load(b.stdout)[0]["joints"]
    assert line_mm[0] == 1100 and line_si[0] == 1.1
    assert np.abs(np.radians(line_mm[1:]) - line_si[1:]).max() < 1e-8  # 6 and 9 decimals
    ja = ik_json("--program", UR10E, "--cart", "1100", "--world", csv_of(world_mm_deg), "--near", "B")
    jb = ik_json("--program", si, "--cart", "1.1", "--world", csv_of(world_si), "--near", "B")
    for x, y in zip(ja["branches"], jb["branches"]):
        assert x["reachable"] == y["reachable"]
        if x["reachable"]:
            assert np.abs(np.array(x["joints"]) - y["joints"]).max() < 1e-9
    assert "joints q1..q6 deg" in a.stderr and "joints q1..q6 rad" in b.stderr
    near_b = csv_of(np.degrees(load_program(UR10E).arm_joints[1]))
    with_model = invoke(["ik", "--model", "ur10e", "--units", "mm,deg", "--tcp", "0,0,150,0,0,0", "--cart", "1100",
                         "--world", csv_of(world_mm_deg), "--near", near_b])
    assert with_model.exit_code == 0 and yaml.safe_load(with_model.stdout) == yaml.safe_load(a.stdout)


def test_a_flange_inside_the_singular_cylinder_is_warned():
    res = invoke(["ik", "--program", UR10E, "--cart", "650", "--world", "712,55,1567,90,-2,-26"])
    assert res.exit_code == 0
    assert ("warning: the flange is 141.018 mm from joint 1's axis, within singularity.radius + margin (210 mm): a "
            "waypoint here makes its segments infeasible; move the cart") in " ".join(res.stderr.split())


def test_clik_for_a_flange_without_the_closed_form(tmp_path):
    """ur10 with flange ee_link (tool0 turned): no closed form; CLIK from --near lands on one of
    the closed-form branches of the same pose for tool0."""
    robot = load_robot("ur10", None, "ee_link", pin.SE3.Identity())
    assert robot.analytic is None
    q = np.array([0.3, -1.4, 1.5, -1.7, -1.4, 0.4])
    m, d = robot.model, robot.model.createData()
    pin.framesForwardKinematics(m, d, q)
    target = d.oMf[m.getFrameId("ee_link")].homogeneous
    near = q + 0.2
    res = ik_json("--model", "ur10", "--flange", "ee_link", "--cart", "0", "--world", csv_of(world_values(target)),
                  "--near", csv_of(near))
    assert res["method"] == "clik" and len(res["branches"]) == 1 and res["chosen"] == 0
    joints = np.array(res["branches"][0]["joints"])
    pin.framesForwardKinematics(m, d, joints)
    fk = d.oMf[m.getFrameId("ee_link")].homogeneous
    assert np.abs(fk - target).max() < 1e-9
    assert np.abs(wrapped(joints, q)).max() < 1e-7  # the branch near the start
    closed = ik_json("--model", "ur10", "--cart", "0", "--world",
                     csv_of(world_values(d.oMf[m.getFrameId("tool0")].homogeneous)))
    assert min(np.abs(wrapped(joints, b["joints"])).max() for b in closed["branches"] if b["reachable"]) < 1e-7
    missing = invoke(["ik", "--model", "ur10", "--flange", "ee_link", "--cart", "0", "--world",
                      csv_of(world_values(target))])
    assert missing.exit_code == 2
    assert missing.stderr.strip() == ("error: --near: the closed-form IK does not fit ur10 with flange ee_link, and "
                                      "CLIK needs joints to start from (give --near with six joints in rad near the "
                                      "pose)")
