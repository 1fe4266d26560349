"""A 3-D replay of a motion of the cart-mounted arm: one self-contained HTML fragment, built on meshcat.

The scene is meshcat's (https://github.com/meshcat-dev/meshcat-python): its viewer bundle
(three.js included) is inlined, and the scene is a list of meshcat commands (set_object,
set_transform, set_property, set_animation) packed with msgpack, the same data meshcat's
static-HTML export embeds. They are recorded in-process on a recording window, through
scene nodes that send the commands meshcat's ``Visualizer`` sends (:class:`_Node`), so no
server, port or network is involved (nor meshcat's server-side imports), and decoded by the
page synchronously, so nothing is fetched either.

Scene graph (meshcat paths under ``/meshcat/cobotplan``, shifted so that the scene's middle
is the viewer's origin): ``rail_x`` (and ``rail_y``, which rides along x with the carriage
as a gantry's bridge does, its position animated), ``path`` (the taught path),
``waypoints/<i>``, and ``cart``, whose position is animated; under it the
``cylinder`` of radius r_C around joint 1's axis, the ``carriage`` and ``arm`` (the mount),
then one node per arm joint, nested as the kinematic tree and named after the link the
joint moves (``shoulder_link``, ...), whose rotation is animated. The robot is drawn with
the meshes of its URDF (pinocchio's ``GeometryModel``), or, for an arm without meshes, with
cylinders along its links.

meshcat is imported only here, and this module only by the ``report`` command, so the other
commands' start-up does not change.
"""

from __future__ import annotations

import base64
import functools
import html
import json
import types
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..robot import Robot

#: Frames per second of the replay [1/s].
FRAME_RATE = 30.0
#: Most points of the taught path drawn (evenly picked, ends kept).
PATH_POINTS = 2000
#: World direction of each cart axis name.
CART_AXES = {"x": (1.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0)}
#: Which of the URDF's meshes are drawn: ``visual`` or the lighter ``collision`` ones.
MESHES = ("visual", "collision")
#: Radius [m] of the links drawn for an arm without meshes.
LINK_RADIUS = 0.04
#: Colours (0xRRGGBB).
ROBOT_COLOR = 0xB0B7C0
CART_COLOR = 0x556270
RAIL_COLOR = 0x8A8F98
CYLINDER_COLOR = 0xE4572E
PATH_COLOR = 0x1F77B4
WAYPOINT_COLOR = 0x2CA02C
FLANGE_COLOR = 0xD95F02
#: Playback speeds offered (times real time).
SPEEDS = (0.25, 0.5, 1, 2, 5, 10, 20, 50)
#: Default playback length [s] the speed is chosen for.
PLAYBACK_SECONDS = 20.0
#: Camera: direction from the scene's centre (world) and distance in scene spans.
CAMERA_DIRECTION = np.array([0.6, -1.0, 0.8])
CAMERA_DISTANCE = 1.1
ROOT = "cobotplan"


@dataclass(frozen=True)
class Marker:
    """A named point of the scene (a waypoint): position [m] in the world, optional time [s]."""

    name: str
    position: tuple[float, float, float]
    time: float | None = None


@dataclass(frozen=True)
class Replay:
    """The replay as HTML.

    Attributes:
        fragment: A ``<div>`` and its ``<script>`` elements; needs :attr:`library` once on the page, before it.
        library: The ``<script>`` element with meshcat's viewer bundle (three.js included).
        element_id: The fragment's element id (``window.cobotplanReplays[element_id]`` controls it).
        frames: Number of animation frames.
        duration: Replay length [s].
        nodes: The scene paths of the robot's link nodes, in model order (arm joints 1..6).
        cart_path: The scene path of the cart node.
    """

    fragment: str
    library: str
    element_id: str
    frames: int
    duration: float
    nodes: tuple[str, ...]
    cart_path: str

    def document(self, title: str = "cobotplan replay") -> str:
        """A complete HTML page holding only the replay."""
        return (f"<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>{html.escape(title)}"
                f"</title><style>{STYLE}</style></head><body>\n{self.library}\n{self.fragment}\n</body></html>\n")


#: The meshcat modules the scene is built from (``meshcat.path``, ``.commands``, ``.geometry``, ``.animation``).
_SCENE_MODULES = ("path", "commands", "geometry", "animation")


@functools.cache
def _meshcat() -> types.SimpleNamespace:
    """meshcat's scene modules (``path``, ``commands``, ``geometry``, ``animation``) and its
    viewer folder (``viewer``).

    meshcat's package ``__init__`` also imports its live viewer's side (``Visualizer`` with
    zmq, tornado, IPython and PIL), which a static page does not use and which costs several
    times the scene modules' start-up. When meshcat is not imported yet, the scene modules are
    loaded under the package's spec without running its ``__init__``, and the package entry is
    dropped again, so that a later ``import meshcat`` gets the whole package (reusing them).
    """
    import importlib
    import importlib.util
    import sys

    if "meshcat" in sys.modules:
        package = sys.modules["meshcat"]
        modules = {name: importlib.import_module(f"meshcat.{name}") for name in _SCENE_MODULES}
    else:
        spec = importlib.util.find_spec("meshcat")
        if spec is None or not spec.submodule_search_locations:
            raise ImportError("meshcat is not installed")
        package = importlib.util.module_from_spec(spec)  # its __init__ not run
        sys.modules["meshcat"] = package
        try:
            modules = {name: importlib.import_module(f"meshcat.{name}") for name in _SCENE_MODULES}
        finally:
            if sys.modules.get("meshcat") is package:
                del sys.modules["meshcat"]
    folder = Path(next(iter(package.__path__)))
    return types.SimpleNamespace(**modules, viewer=folder / "viewer")


def viewer_library() -> str:
    """meshcat's viewer bundle as one inline ``<script>`` element."""
    source = (_meshcat().viewer / "dist" / "main.min.js").read_text(encoding="utf-8")
    return "<script>" + source.replace("</script", "<\\/script") + "</script>"


class _Recorder:
    """A meshcat window that keeps every command, packed as meshcat's server would send it."""

    def __init__(self):
        self.commands: list[bytes] = []

    def send(self, command) -> None:
        import umsgpack

        self.commands.append(umsgpack.packb(command.lower()))


class _Node:
    """A path of the meshcat scene on a :class:`_Recorder`: what meshcat's ``Visualizer`` does
    on a live viewer (``node[name]``, ``set_object``, ``set_transform``, ``set_property``,
    ``set_animation``), with the same commands."""

    __slots__ = ("window", "path")

    def __init__(self, window: _Recorder, path):
        self.window, self.path = window, path

    def __getitem__(self, name: str) -> _Node:
        return _Node(self.window, self.path.append(name))

    def set_object(self, geometry, material=None) -> None:
        self.window.send(_meshcat().commands.SetObject(geometry, material, self.path))

    def set_transform(self, matrix: np.ndarray) -> None:
        self.window.send(_meshcat().commands.SetTransform(matrix, self.path))

    def set_property(self, key: str, value) -> None:
        self.window.send(_meshcat().commands.SetProperty(key, value, self.path))

    def set_animation(self, animation, play: bool = True, repetitions: int = 1) -> None:
        self.window.send(_meshcat().commands.SetAnimation(animation, play=play, repetitions=repetitions))


class _Track:
    """A three.js keyframe track with its times and values as typed arrays (compact)."""

    def __init__(self, name: str, jstype: str, frames: np.ndarray, values: np.ndarray):
        self.name, self.jstype = name, jstype
        self.frames = np.asarray(frames, dtype=np.float32)
        self.values = np.ascontiguousarray(values, dtype=np.float32)

    def lower(self) -> dict:
        import umsgpack

        return {"name": "." + self.name, "type": self.jstype,
                "times": umsgpack.Ext(0x17, self.frames.tobytes()),
                "values": umsgpack.Ext(0x17, self.values.tobytes())}


def robot_geometry(robot: Robot, urdf: Path | None = None, meshes: str = "visual") -> pin.GeometryModel | None:
    """The URDF's visual (or collision) geometry for ``robot.model``, or None when there is none.

    Args:
        urdf: The URDF the arm was built from (default: example-robot-data's URDF for
            ``robot.name``, when it names one of its robots).
        meshes: ``visual`` or ``collision`` (the lighter meshes).
    """
    if meshes not in MESHES:
        raise ValueError(f"unknown meshes '{meshes}' (use {' or '.join(MESHES)})")
    if urdf is None:
        from ..errors import RobotModelError
        from ..robot.model import _erd_urdf

        try:
            urdf = _erd_urdf(robot.name)
        except (RobotModelError, ImportError, OSError):
            return None
    urdf = Path(urdf).resolve()
    if not urdf.is_file():
        return None
    kind = pin.GeometryType.VISUAL if meshes == "visual" else pin.GeometryType.COLLISION
    try:  # every ancestor folder may hold the package a package:// URI names
        geometry = pin.buildGeomFromUrdf(robot.model, str(urdf), kind, package_dirs=[str(p) for p in urdf.parents])
    except (ValueError, RuntimeError):
        return None
    return geometry if len(geometry.geometryObjects) else None


# -- scene --------------------------------------------------------------------------------


def _link_names(model: pin.Model) -> list[str]:
    """Scene node name per joint 1..njoints-1: the link the joint moves, else the joint's name."""
    names = []
    for j in range(1, model.njoints):
        body = next((f.name for f in model.frames if f.parentJoint == j and f.type == pin.FrameType.BODY), None)
        names.append(body or model.names[j])
    return names


def _homogeneous(placement: pin.SE3, scale=(1.0, 1.0, 1.0)) -> np.ndarray:
    out = placement.homogeneous.copy()
    out[:3, :3] = out[:3, :3] @ np.diag(np.asarray(scale, dtype=float))
    return out


def _translation(xyz) -> np.ndarray:
    out = np.eye(4)
    out[:3, 3] = xyz
    return out


def _segment_transform(a, b) -> np.ndarray:
    """Pose of a three.js cylinder (axis y, centred) that spans the points a -> b."""
    d = np.asarray(b, float) - np.asarray(a, float)
    rot = pin.Quaternion.FromTwoVectors(np.array([0.0, 1.0, 0.0]), d / np.linalg.norm(d)).matrix()
    return pin.SE3(rot, 0.5 * (np.asarray(a, float) + np.asarray(b, float))).homogeneous


def _mesh(geometry_object: pin.GeometryObject):
    """meshcat geometry of one pinocchio geometry object (meshes and basic shapes), or None."""
    mg = _meshcat().geometry
    geo = geometry_object.geometry
    kind = type(geo).__name__
    if hasattr(geo, "num_tris") and hasattr(geo, "vertices"):
        vertices = np.asarray(geo.vertices(), dtype=np.float32)  # the loader applied meshScale
        tris = [geo.tri_indices(k) for k in range(geo.num_tris)]
        faces = np.array([(f[0], f[1], f[2]) for f in tris], dtype=np.uint32)
        return mg.TriangularMeshGeometry(vertices, faces.reshape(-1, 3)) if len(faces) else None
    if kind == "Box":
        return mg.Box(list(2.0 * np.asarray(geo.halfSide)))
    if kind == "Sphere":
        return mg.Sphere(float(geo.radius))
    if kind in ("Cylinder", "Capsule"):
        return mg.Cylinder(2.0 * float(geo.halfLength), float(geo.radius))
    return None


def _joint_axis(model: pin.Model, j: int) -> np.ndarray:
    """Direction of joint ``j``'s motion in its own frame (revolute: the axis; prismatic: the slide)."""
    data = model.createData()
    q = pin.neutral(model)
    pin.computeJointJacobians(model, data, q)
    jac = pin.getJointJacobian(model, data, j, pin.ReferenceFrame.LOCAL)[:, model.idx_vs[j]]
    v = jac[3:] if np.linalg.norm(jac[3:]) > 1e-12 else jac[:3]
    return v / np.linalg.norm(v)


def _draw_robot(vis, model: pin.Model, geometry: pin.GeometryModel | None, node_paths: list[str],
                flange_frame: int) -> None:
    """Meshes (or cylinders along the links) under the joint nodes, and the flange marker."""
    mg = _meshcat().geometry
    material = mg.MeshPhongMaterial(color=ROBOT_COLOR, reflectivity=0.3)
    parent_path = ["arm"] + node_paths  # joint 0 (universe) is the mounted base
    drawn = False
    if geometry is not None:
        for k, obj in enumerate(geometry.geometryObjects):
            shape = _mesh(obj)
            if shape is None:
                continue
            color = np.asarray(obj.meshColor, dtype=float)
            mat = material
            if obj.overrideMaterial or np.any(np.abs(color[:3] - 0.9) > 1e-6):  # a colour the URDF gives
                rgb = np.clip(color[:3], 0, 1) * 255
                mat = mg.MeshPhongMaterial(color=int(rgb[0]) << 16 | int(rgb[1]) << 8 | int(rgb[2]),
                                           reflectivity=0.3)
            node = vis[f"{parent_path[obj.parentJoint]}/{obj.name or f'geometry_{k}'}"]
            node.set_object(shape, mat)
            node.set_transform(_homogeneous(obj.placement))
            drawn = True
    if not drawn:  # cylinders along the links and at the joints
        for j in range(1, model.njoints):
            axis = _joint_axis(model, j)
            here = vis[f"{parent_path[j]}/joint"]
            here.set_object(mg.Cylinder(3.0 * LINK_RADIUS, 1.25 * LINK_RADIUS), material)
            here.set_transform(_segment_transform(-1.5 * LINK_RADIUS * axis, 1.5 * LINK_RADIUS * axis))
        for j in range(1, model.njoints):
            start = np.zeros(3)
            end = model.jointPlacements[j].translation
            if np.linalg.norm(end - start) > 1e-6:
                link = vis[f"{parent_path[model.parents[j]]}/link_to_{node_paths[j - 1].rsplit('/', 1)[-1]}"]
                link.set_object(mg.Cylinder(float(np.linalg.norm(end)), LINK_RADIUS), material)
                link.set_transform(_segment_transform(start, end))
        frame = model.frames[flange_frame]
        end = frame.placement.translation
        if np.linalg.norm(end) > 1e-6:
            link = vis[f"{parent_path[frame.parentJoint]}/link_to_flange"]
            link.set_object(mg.Cylinder(float(np.linalg.norm(end)), 0.8 * LINK_RADIUS), material)
            link.set_transform(_segment_transform(np.zeros(3), end))
    frame = model.frames[flange_frame]
    flange = vis[f"{parent_path[frame.parentJoint]}/flange"]
    flange.set_object(mg.Sphere(0.02), mg.MeshPhongMaterial(color=FLANGE_COLOR))
    flange.set_transform(_homogeneous(frame.placement))


def _frames(times: np.ndarray, rows: np.ndarray, fps: float) -> tuple[np.ndarray, np.ndarray]:
    """Rows interpolated linearly at ``fps`` from times[0] to times[-1] (the last frame clamped to it);
    a row that is not finite holds the last finite one."""
    rows = np.array(rows, dtype=float)
    good = np.all(np.isfinite(rows), axis=1)
    if not good.any():
        raise ValueError("no finite row to replay")
    first = int(np.argmax(good))
    rows[:first] = rows[first]
    for k in np.flatnonzero(~good):
        if k > first:
            rows[k] = rows[k - 1]
    duration = float(times[-1] - times[0])
    count = int(np.floor(duration * fps + 1e-9)) + 1
    t = np.minimum(np.arange(count + (1 if (count - 1) / fps < duration - 1e-9 else 0)) / fps, duration)
    out = np.column_stack([np.interp(t, times - times[0], rows[:, c]) for c in range(rows.shape[1])])
    return t, out


#: pinocchio joint types whose placement is the model's joint placement times a turn about
#: (``R``) or a slide along (``P``) one fixed axis of the joint frame.
_REVOLUTE = ("JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned")
_PRISMATIC = ("JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned")


def _joint_tracks(model: pin.Model, arm: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per frame and arm joint: the joint's placement in its parent joint's frame (pinocchio's
    ``liMi``), translations (F, J, 3) and three.js quaternions x, y, z, w (F, J, 4).

    A revolute joint's rotation is its placement's quaternion p times the turn by q about its
    axis a, p (a sin(q/2), cos(q/2)) = cos(q/2) p + sin(q/2) p (a, 0): linear in cos(q/2) and
    sin(q/2), with the two quaternions p and p (a, 0) (the turn by pi) from pinocchio, so all
    frames are computed at once and the track is continuous (no sign flips between frames).
    """
    count, joints = len(arm), model.njoints - 1
    pos = np.empty((count, joints, 3))
    quat = np.empty((count, joints, 4))
    kinds = [model.joints[j].shortname() for j in range(1, model.njoints)]
    if all(k in _REVOLUTE + _PRISMATIC for k in kinds):  # vectorised: placement * motion(q)
        for j, kind in enumerate(kinds):
            placement = model.jointPlacements[j + 1]
            axis = _joint_axis(model, j + 1)
            q = arm[:, model.idx_qs[j + 1]]
            fixed = pin.Quaternion(placement.rotation)
            if kind in _REVOLUTE:
                half_turn = (fixed * pin.Quaternion(pin.AngleAxis(np.pi, axis))).coeffs()
                quat[:, j] = np.outer(np.cos(0.5 * q), fixed.coeffs()) + np.outer(np.sin(0.5 * q), half_turn)
                pos[:, j] = placement.translation
            else:
                quat[:, j] = fixed.coeffs()
                pos[:, j] = placement.translation + (q[:, None] * axis) @ placement.rotation.T
        return pos, quat
    data = model.createData()
    for f, q in enumerate(arm):
        pin.forwardKinematics(model, data, q)
        for j in range(joints):
            quat[f, j] = pin.Quaternion(data.liMi[j + 1].rotation).coeffs()
            pos[f, j] = data.liMi[j + 1].translation
    return pos, quat


def replay(robot: Robot, times, rows, radius: float, path_points, waypoints: Sequence[Marker] = (), *,
           cart_axes: Sequence[str] = ("x",), rail: Sequence[tuple[float, float]] | None = None,
           start_time: float | None = None, fps: float = FRAME_RATE, geometry: pin.GeometryModel | None = None,
           element_id: str = "cobotplan-replay", height_px: int = 460) -> Replay:
    """Build the replay of ``rows`` at ``times``.

    Args:
        robot: The cart-mounted arm (its model, mount, flange and joint 1's axis).
        times: Row times [s], shape (N,), increasing.
        rows: Configurations (N, k + 6): the k cart axes [m] (named by ``cart_axes``), then
            the arm joints [rad]. Rows that are not finite hold the previous one.
        radius: r_C [m], the cylinder drawn around joint 1's axis (it moves with the cart).
        path_points: The taught path in the world [m], shape (M, 3).
        waypoints: Points to mark (names, world positions, times).
        cart_axes: Names of the cart columns, ``x`` and/or ``y`` (world directions).
        rail: Travel limits [m] of each cart axis (drawn as the rail); default: the rows' range.
        start_time: Time [s] the replay opens at (e.g. a segment's failing instant); default times[0].
        fps: Frame rate [1/s].
        geometry: The robot's meshes (:func:`robot_geometry`); None draws cylinders along the links.
        element_id: HTML id of the fragment (one per page).
        height_px: Height of the 3-D pane [px].

    Raises:
        ValueError: shapes that do not fit, unknown cart axis names, no finite row.
    """
    meshcat = _meshcat()
    mg = meshcat.geometry
    Animation, AnimationClip = meshcat.animation.Animation, meshcat.animation.AnimationClip

    times = np.asarray(times, dtype=float)
    rows = np.asarray(rows, dtype=float)
    k = len(cart_axes)
    arm_count = robot.model.nq
    if rows.ndim != 2 or rows.shape != (len(times), k + arm_count):
        raise ValueError(f"rows must have shape ({len(times)}, {k + arm_count}), got {rows.shape}")
    if len(times) < 1 or (len(times) > 1 and np.any(np.diff(times) <= 0)):
        raise ValueError("times must be increasing")
    unknown = [a for a in cart_axes if a not in CART_AXES]
    if unknown or len(set(cart_axes)) != k:
        raise ValueError(f"cart axes must be distinct names among {', '.join(CART_AXES)}, got {list(cart_axes)}")
    path_points = np.asarray(path_points, dtype=float).reshape(-1, 3)
    if len(times) == 1:
        times, rows = np.array([times[0], times[0] + 1.0 / fps]), np.vstack([rows, rows])
    t, frame_rows = _frames(times, rows, fps)
    directions = np.array([CART_AXES[a] for a in cart_axes], dtype=float)  # (k, 3)
    cart_xyz = frame_rows[:, :k] @ directions  # (F, 3)
    arm = frame_rows[:, k:]

    recorder = _Recorder()
    vis = _Node(recorder, meshcat.path.Path(("meshcat", ROOT)))
    vis["/Background"].set_property("top_color", [0.97, 0.97, 0.98])
    vis["/Background"].set_property("bottom_color", [0.82, 0.85, 0.89])

    names = _link_names(robot.model)
    node_paths, paths = [], {0: "arm"}
    for j in range(1, robot.model.njoints):
        paths[j] = f"{paths[robot.model.parents[j]]}/{names[j - 1]}"
        node_paths.append(paths[j])

    # static parts in the world: rail, taught path, waypoints
    mount = robot.mount
    lows = [float(v) for v in (np.min(frame_rows[:, :k], axis=0))]
    highs = [float(v) for v in (np.max(frame_rows[:, :k], axis=0))]
    limits = [tuple(map(float, r)) for r in rail] if rail is not None else list(zip(lows, highs))
    base_z = float(mount.translation[2])
    below = -1.0 if mount.rotation[2, 2] > 0 else 1.0  # the carriage is on the side the base stands on
    plate_z = base_z + below * 0.02
    riding = {}  # rail node path -> its position per frame (F, 3): a rail carried by the axes before it
    for i, (axis_name, direction, (lo, hi)) in enumerate(zip(cart_axes, directions, limits)):
        length = hi - lo + 0.5
        size = np.where(direction > 0, length, 0.12)
        size[2] = 0.04
        centre = direction * (0.5 * (lo + hi)) + np.array([mount.translation[0], mount.translation[1], 0.0]) * \
            (1 - direction)
        centre[2] = plate_z + below * 0.04
        node = vis[f"rail_{axis_name}"]
        node.set_object(mg.Box(list(map(float, size))), mg.MeshPhongMaterial(color=RAIL_COLOR))
        carried = centre + frame_rows[:, :i] @ directions[:i]  # a gantry: the y rail rides on the x carriage
        node.set_transform(_translation(carried[0]))
        if i and np.ptp(carried, axis=0).max() > 0:
            riding[node.path] = carried
    if len(path_points) >= 2:
        keep = np.unique(np.linspace(0, len(path_points) - 1, min(len(path_points), PATH_POINTS)).round().astype(int))
        line = mg.Line(mg.PointsGeometry(path_points[keep].T.astype(np.float32)),
                       mg.LineBasicMaterial(color=PATH_COLOR, linewidth=2))
        vis["path"].set_object(line)
    for i, w in enumerate(waypoints):
        node = vis[f"waypoints/{i}"]
        node.set_object(mg.Sphere(0.025), mg.MeshPhongMaterial(color=WAYPOINT_COLOR))
        node.set_transform(_translation(w.position))

    # the cart and what it carries
    cart = vis["cart"]
    cart.set_transform(_translation(cart_xyz[0]))
    reach = float(np.max(np.abs(path_points[:, 2] - base_z))) if len(path_points) else 1.0
    z_lo = min(base_z - 0.1, float(path_points[:, 2].min()) if len(path_points) else base_z) - 0.15
    z_hi = max(base_z + 0.1, float(path_points[:, 2].max()) if len(path_points) else base_z + reach) + 0.15
    cylinder = vis["cart/cylinder"]
    cylinder.set_object(mg.Cylinder(z_hi - z_lo, float(radius)),
                        mg.MeshPhongMaterial(color=CYLINDER_COLOR, opacity=0.25, transparent=True, depthWrite=False))
    axis_xy = robot.axis_xy
    cylinder.set_transform(_segment_transform([axis_xy[0], axis_xy[1], z_lo], [axis_xy[0], axis_xy[1], z_hi]))
    plate = vis["cart/carriage"]
    plate.set_object(mg.Box([0.3, 0.3, 0.04]), mg.MeshPhongMaterial(color=CART_COLOR))
    plate.set_transform(_translation([mount.translation[0], mount.translation[1], plate_z]))
    vis["cart/arm"].set_transform(mount.homogeneous)
    _draw_robot(vis["cart"], robot.model, geometry, node_paths, robot.flange_id)

    # the animation: cart position, then each joint's placement in its parent's frame
    frames = np.arange(len(t), dtype=float)
    pos, quat = _joint_tracks(robot.model, arm)
    clips = {cart.path: AnimationClip(tracks={"position": _Track("position", "vector3", frames, cart_xyz)}, fps=fps)}
    for path, carried in riding.items():
        clips[path] = AnimationClip(tracks={"position": _Track("position", "vector3", frames, carried)}, fps=fps)
    for j, path in enumerate(node_paths):
        node = vis[f"cart/{path}"]
        node.set_transform(pin.SE3(pin.Quaternion(quat[0, j, 3], *quat[0, j, :3]).matrix(), pos[0, j]).homogeneous)
        tracks = {"quaternion": _Track("quaternion", "quaternion", frames, quat[:, j])}
        if np.ptp(pos[:, j], axis=0).max() > 1e-9:  # a prismatic joint
            tracks["position"] = _Track("position", "vector3", frames, pos[:, j])
        clips[node.path] = AnimationClip(tracks=tracks, fps=fps)
    vis.set_animation(Animation(clips=clips, default_framerate=fps), play=False)

    # camera: the viewer orbits about its origin, so the scene (with meshcat's world axes) is
    # shifted to put its middle there; the camera looks at it from the front and above. The
    # rail is the floor: meshcat's 20 m grid is hidden.
    points = np.vstack([cart_xyz + mount.translation, path_points]) if len(path_points) else cart_xyz
    centre = 0.5 * (points.min(axis=0) + points.max(axis=0))
    span = max(float(np.ptp(points, axis=0).max()), 1.0)
    for node in (vis, vis["/Axes"]):
        node.set_transform(_translation(-centre))
    vis["/Grid"].set_property("visible", False)
    eye = CAMERA_DIRECTION / np.linalg.norm(CAMERA_DIRECTION) * CAMERA_DISTANCE * span  # the camera's frame has y up
    vis["/Cameras/default/rotated/<object>"].set_property("position", [float(eye[0]), float(eye[2]), float(-eye[1])])

    duration = float(t[-1])
    start = 0.0 if start_time is None else float(np.clip(start_time - times[0], 0.0, duration))
    speed = min(SPEEDS, key=lambda s: abs(np.log(max(duration, 1e-3) / PLAYBACK_SECONDS / s)))
    config = {
        "id": element_id, "t0": float(times[0]), "duration": duration, "fps": float(fps), "start": start,
        "speed": speed, "speeds": list(SPEEDS), "cart": "/".join(["meshcat", ROOT, "cart"]).split("/"),
        "links": [["meshcat", ROOT, "cart", *p.split("/")] for p in node_paths],
        "marks": [[w.name, float(w.time - times[0])] for w in waypoints if w.time is not None],
        "commands": [base64.b64encode(c).decode("ascii") for c in recorder.commands],
    }
    fragment = _fragment(config, height_px)
    return Replay(fragment, viewer_library(), element_id, len(t), duration,
                  tuple(f"/meshcat/{ROOT}/cart/{p}" for p in node_paths), f"/meshcat/{ROOT}/cart")


STYLE = """
.cp-replay{font:13px/1.4 system-ui,sans-serif;border:1px solid #ccd;border-radius:6px;overflow:hidden}
.cp-replay-pane{position:relative;width:100%}
.cp-replay-canvas{width:100%;height:100%}
.cp-replay-bar{display:flex;gap:8px;align-items:center;padding:6px 8px;background:#f3f4f7;border-top:1px solid #ccd}
.cp-replay-bar input[type=range]{flex:1}
.cp-replay-bar output{min-width:8.5em;font-variant-numeric:tabular-nums}
.cp-replay-marks{position:relative;height:1.3em;margin:0 8px 4px 8px;font-size:11px;color:#556}
.cp-replay-marks span{position:absolute;transform:translateX(-50%);white-space:nowrap}
"""

_SCRIPT = """
(function () {
  const config = JSON.parse(document.getElementById(%(config_id)s).textContent);
  const root = document.getElementById(config.id);
  const canvas = root.querySelector(".cp-replay-canvas");
  const viewer = new MeshCat.Viewer(canvas);
  const resize = viewer.set_3d_pane_size.bind(viewer);
  viewer.set_3d_pane_size = (w, h) => resize(w === undefined ? canvas.clientWidth : w,
                                             h === undefined ? canvas.clientHeight : h);
  for (const text of config.commands) {
    const raw = atob(text), bytes = new Uint8Array(raw.length);
    for (let i = 0; i < raw.length; i++) bytes[i] = raw.charCodeAt(i);
    viewer.handle_command_bytearray(bytes);
  }
  viewer.set_3d_pane_size();
  const animator = viewer.animator;
  const slider = root.querySelector("input.cp-replay-time");
  const out = root.querySelector("output.cp-replay-now");
  const speed = root.querySelector("select.cp-replay-speed");
  const show = (time) => {
    slider.value = time;
    out.value = "t = " + (config.t0 + time).toFixed(2) + " s";
  };
  const seek = (time) => {
    time = Math.max(0, Math.min(config.duration, time));
    animator.seek(time);
    animator.display_progress(time);
    show(time);
  };
  const play = () => {
    if (Number(slider.value) >= config.duration - 0.5 / config.fps) seek(0);
    animator.mixer.timeScale = Number(speed.value);
    animator.play();
  };
  const pause = () => { animator.pause(); show(animator.time); };
  animator.play();   // the actions must be running for seek() to show a frame
  animator.pause();
  seek(config.start);
  root.querySelector("button.cp-replay-play").addEventListener("click", play);
  root.querySelector("button.cp-replay-pause").addEventListener("click", pause);
  slider.addEventListener("input", () => { animator.pause(); seek(Number(slider.value)); });
  speed.addEventListener("change", () => { animator.mixer.timeScale = Number(speed.value); });
  (function follow() {
    if (animator.playing) show(animator.time);
    requestAnimationFrame(follow);
  })();
  const find = (path) => {
    let node = viewer.scene_tree;
    for (const name of path) { node = node.children[name]; if (node === undefined) return null; }
    return node.object;
  };
  window.cobotplanReplays = window.cobotplanReplays || {};
  window.cobotplanReplays[config.id] = {viewer, seek, play, pause, find,
                                        time: () => animator.time, config: {cart: config.cart, links: config.links}};
})();
"""


def _fragment(config: dict, height_px: int) -> str:
    element_id = config["id"]
    config_id = f"{element_id}-data"
    marks = "".join(
        f'<span style="left:{100.0 * t / max(config["duration"], 1e-9):.3f}%">{html.escape(name)}</span>'
        for name, t in config["marks"])
    options = "".join(f'<option value="{s:g}"{" selected" if s == config["speed"] else ""}>{s:g}&times;</option>'
                      for s in config["speeds"])
    data = json.dumps(config, separators=(",", ":")).replace("</", "<\\/")
    step = 1.0 / config["fps"]
    return (
        f'<div class="cp-replay" id="{html.escape(element_id)}">'
        f'<div class="cp-replay-pane" style="height:{int(height_px)}px"><div class="cp-replay-canvas"></div></div>'
        '<div class="cp-replay-bar">'
        '<button type="button" class="cp-replay-play">&#9654; Play</button>'
        '<button type="button" class="cp-replay-pause">&#10073;&#10073; Pause</button>'
        f'<input class="cp-replay-time" type="range" min="0" max="{config["duration"]:.6f}" step="{step:.6f}"'
        f' value="{config["start"]:.6f}" aria-label="replay time">'
        f'<output class="cp-replay-now">t = {config["t0"] + config["start"]:.2f} s</output>'
        f'<label>speed <select class="cp-replay-speed" aria-label="playback speed">{options}</select></label>'
        f'</div><div class="cp-replay-marks">{marks}</div></div>\n'
        f'<script type="application/json" id="{html.escape(config_id)}">{data}</script>\n'
        f"<script>{_SCRIPT % {'config_id': json.dumps(config_id)}}</script>"
    )
