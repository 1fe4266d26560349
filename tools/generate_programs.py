"""Taught programs, generated: the examples in ``programs/`` and seeded families of test programs.

    python tools/generate_programs.py programs [NAME ...]       # rebuild programs/ (or only these stems)
    python tools/generate_programs.py families OUT [--per-kind N] [--seed S] [--kind K ...]
    python tools/generate_programs.py issue11 [OUT]                 # tests/data/issue11/

Every program is "taught" the way an operator's recording would come out: the first
waypoint's arm joints are a closed-form IK solution of a chosen flange pose with the cart
at a chosen position (the branch nearest a reference configuration); every later
waypoint's joints are where the arm arrives when it is followed continuously along the
segment's motion law with a chosen cart law. Joints are rounded to 6 decimals (a half
turn keeps every digit, so that the rotation is exactly pi), so the taught pose is the
forward kinematics of the rounded joints.

``programs``: the hand-written specs below. The cart law that teaches a segment is the
linear one clipped to a channel of the admissible set, the channel passing each blob on the
cheaper side unless the spec forces one. Each program is judged by the reference
(tests/reference): a feasible one must come with an accepted proof trajectory, an
infeasible one must be refused for the expected reason; otherwise nothing is written.
The planar examples (two cart axes, which the reference does not model) are taught along
a witness carriage path in x and y and proved by it instead (see their section).

``families``: for each kind of :data:`KINDS`, ``per_kind`` programs, alternately feasible
and infeasible by construction, deterministic from the seed. A feasible program is built
with a witness cart law that the reference's checker accepts; an infeasible one has a
reason that follows from its construction (see each family's docstring). Nothing here
imports cobotplan: the kinematics, the motion law and the checker are the reference's.
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
from scipy.interpolate import CubicSpline
from scipy.spatial.transform import Rotation

ROOT = Path(__file__).resolve().parent.parent
PROGRAMS = ROOT / "programs"
sys.path.insert(0, str(ROOT / "tests"))

from reference import law as law_mod  # noqa: E402
from reference.admissible import locate, region  # noqa: E402
from reference.checker import Check, check  # noqa: E402
from reference.kinematics import BRANCHES, Arm, make_arm, unwrap_next, wrap  # noqa: E402
from reference.motion import Segment, timing  # noqa: E402
from reference.program import Program, read_program  # noqa: E402
from reference.verdict import follow, judge, sample_times  # noqa: E402

DECIMALS = 6
TWO_PI = 2 * math.pi
INVERTED = (math.pi, 0.0, 0.0)
#: Samples per second when a segment is taught along a cart law.
TEACH_RATE = 100


def tool_down(yaw_deg: float = 0.0) -> np.ndarray:
    """World orientation with the tool's z axis pointing down, turned ``yaw_deg`` about world z."""
    return Rotation.from_euler("z", yaw_deg, degrees=True).as_matrix() @ np.diag([1.0, -1.0, -1.0])


def tool_horizontal(yaw_deg: float = 0.0) -> np.ndarray:
    """World orientation with the tool's z axis horizontal along world x turned ``yaw_deg`` about world z,
    its x axis pointing down."""
    return Rotation.from_euler("ZY", [yaw_deg, 90.0], degrees=True).as_matrix()


def tool_leaning(lean_deg: float, yaw_deg: float = 0.0) -> np.ndarray:
    """The tool pointing down (:func:`tool_down`), its z axis leaning ``lean_deg`` towards world +x, then the
    whole turned ``yaw_deg`` about world z."""
    return Rotation.from_euler("ZY", [yaw_deg, -lean_deg], degrees=True).as_matrix() @ np.diag([1.0, -1.0, -1.0])


def homogeneous(rot: np.ndarray, xyz) -> np.ndarray:
    out = np.eye(4)
    out[:3, :3] = rot
    out[:3, 3] = np.asarray(xyz, float)
    return out


@dataclass
class WP:
    """One waypoint to teach: cart q0 [m] and the flange's world pose (xyz [m], rot), or arm joints."""

    name: str
    q0: float
    xyz: tuple[float, float, float] | None = None
    rot: np.ndarray = field(default_factory=tool_down)
    move: str | None = None
    duration: float | None = None
    timing: str | None = None  # None: leave the key out (the format's default, quintic)
    via: tuple[float, float, float] | None = None
    side: str | None = None  # "below" | "above": the side the cart passes a blob of the segment ending here
    pose: bool = False  # write a `pose:` recorded from FK of the rounded joints
    comment: str = ""
    arm: tuple[float, ...] | None = None  # taught arm joints, given instead of taught
    turn: int | None = None  # half turn: +1 or -1, the sense (about the start's rotation axis) to teach along
    shift: tuple[float, ...] | None = None  # added to the taught joints [rad] (a turn off, for winding)


@dataclass
class Spec:
    name: str
    header: str
    model: str
    rail: tuple[float, float]
    radius: float
    step: float
    waypoints: list[WP]
    reference: tuple[float, ...] = (-1.2, -1.6, 1.6, -1.57, -1.57, 0.0)  # arm joints the first IK is chosen near
    mount_xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)
    mount_rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    max_velocity: float | None = None
    max_acceleration: float | None = None
    margin: float | None = None
    wrist: float | None = None
    elbow: float | None = None
    infeasible: bool = False
    reason: str | None = None  # the expected reason of an infeasible program
    cart_law: Callable[[np.ndarray], np.ndarray] | None = None  # witness cart law x(t) [m] over the program
    exact: bool = False  # write every digit of the joints
    kind: str = "example"
    extra: dict = field(default_factory=dict)


# -- kinematics helpers -------------------------------------------------------------------


def arm_of(spec: Spec) -> Arm:
    return make_arm(spec.model, spec.mount_xyz, spec.mount_rpy)


def ik_solutions(arm: Arm, q0: float, pose: np.ndarray) -> np.ndarray:
    """All closed-form IK solutions (k, 6) of a world flange pose with the cart at q0."""
    sols = [arm.solve(pose[None], np.array([q0]), b) for b in BRANCHES]
    return np.array([s.q[0] for s in sols if s.exists[0]])


class Unteachable(AssertionError):
    """The design cannot be taught (a pose out of reach, a joint out of its limits): draw again."""


def nearest(sols: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """The solution nearest ``ref`` in wrapped distance, unwrapped next to it."""
    if len(sols) == 0:
        raise Unteachable("no IK solution")
    d = np.linalg.norm(wrap(sols - ref), axis=1)
    s = sols[int(np.argmin(d))]
    return s + TWO_PI * np.round((ref - s) / TWO_PI)


def rounded(q, decimals: int | None = DECIMALS) -> np.ndarray:
    q = np.asarray(q, float)
    return q.copy() + 0.0 if decimals is None else np.round(q, decimals) + 0.0


def context(spec: Spec, waypoints=()) -> Program:
    """The spec as a reference Program (waypoints as given)."""
    return Program(spec.name, spec.model, tuple(spec.mount_xyz), tuple(spec.mount_rpy), tuple(spec.rail),
                   spec.max_velocity, spec.max_acceleration, spec.radius, spec.margin or 0.0, spec.wrist or 0.0,
                   spec.elbow or 0.0, spec.step, tuple(waypoints))


def design_segment(arm: Arm, index: int, t0: float, q_start: np.ndarray, wp: WP) -> Segment:
    """The motion law from the taught start to the waypoint's designed pose."""
    start = arm.forward(q_start)
    end = homogeneous(wp.rot, wp.xyz)
    rel = Rotation.from_matrix(start[:3, :3].T @ end[:3, :3]).as_rotvec()
    angle = float(np.linalg.norm(rel))
    if wp.turn is not None and abs(angle - math.pi) < 1e-6:  # a half turn: teach along the chosen sense
        axis = rel / angle
        rel = axis * math.pi * wp.turn * (1.0 if axis[2] >= 0 else -1.0)  # sense about the start's tool z
    return Segment(index, t0, float(wp.duration), wp.timing or "quintic", wp.move, start, end,
                   None if wp.via is None else np.asarray(wp.via, float), np.asarray(rel, float))


def teach_times(seg: Segment) -> np.ndarray:
    n = max(40, int(math.ceil(seg.duration * TEACH_RATE)))
    return seg.t0 + seg.duration * np.arange(n + 1) / n


def channel_law(spec: Spec, arm: Arm, branch, seg: Segment, times, xa, xb, side) -> list[np.ndarray]:
    """Cart laws (clipped linear) through each channel of the segment's admissible set, cheapest first
    (least squared deviation from the linear law), or the ones passing their blob on ``side``."""
    reg = region(context(spec), arm, branch, seg, times)
    final = reg.final
    start, end = locate(final[0], xa), locate(final[-1], xb)
    if start is None or end is None:
        return []
    paths, _ = law_mod.channels(final, start, end, 32)
    laws = []
    lin = np.linspace(xa, xb, len(times))
    axis = arm.axis_xy
    rel_x = reg.poses[:, 0, 3] - axis[0]
    dy = np.abs(reg.poses[:, 1, 3] - axis[1])
    closest = int(np.argmin(dy))
    for path in paths:
        lo, hi = law_mod.channel_bounds(final, path)
        if np.any(lo > hi):
            continue
        x = np.clip(lin, lo, hi)
        x[0], x[-1] = xa, xb
        passes = "above" if x[closest] > rel_x[closest] else "below"
        if side is None or side == passes:
            laws.append((float(np.sum((x - lin) ** 2)), x))
    return [x for _, x in sorted(laws, key=lambda c: c[0])]


def taught_joints(spec: Spec, arm: Arm, verbose: bool = False) -> list[np.ndarray]:
    """Taught 7-vectors per waypoint (see the module docstring)."""
    decimals = None if spec.exact else DECIMALS
    wps = spec.waypoints
    first = wps[0]
    if first.arm is not None:
        out = [rounded([first.q0, *first.arm], decimals)]
    else:
        arm_q = nearest(ik_solutions(arm, first.q0, homogeneous(first.rot, first.xyz)), np.array(spec.reference))
        out = [rounded(np.concatenate(([first.q0], arm_q)), decimals)]
    branch = arm.branch_of(out[0])
    t0 = 0.0
    for j in range(1, len(wps)):
        a, b = wps[j - 1], wps[j]
        qa = out[-1]
        if b.arm is not None:
            q = np.array([b.q0, *b.arm], float)
            if b.shift is not None:
                q[1:] += np.asarray(b.shift, float)
            out.append(rounded(q, decimals))
            t0 += b.duration
            continue
        seg = design_segment(arm, j - 1, t0, qa, b)
        if spec.cart_law is not None:
            times = teach_times(seg)
            laws = [np.asarray(spec.cart_law(times), float)]
        else:  # the arrival depends on the channel only: a coarser grid will do
            n = max(40, int(math.ceil(seg.duration / 0.05)))
            times = seg.t0 + seg.duration * np.arange(n + 1) / n
            laws = channel_law(spec, arm, branch, seg, times, qa[0], b.q0, b.side)
        end = None
        for cart in laws:
            q = follow(arm, branch, seg, False, times, cart, qa[1:])
            if q is not None:
                end = q[-1]
                break
        if end is None:  # no law to follow (an infeasible design): the taught branch nearest the start
            if spec.reason not in ("reach", "wrist", "elbow", "crossing", "end-inside"):
                raise Unteachable(f"{b.name}: the arm cannot follow the segment")
            sol = arm.solve(seg.end[None], np.array([b.q0]), branch)
            if not sol.exists[0]:
                sol_q = nearest(ik_solutions(arm, b.q0, seg.end), qa[1:])
            else:
                sol_q = unwrap_next(qa[1:], sol.q[0])
            end = sol_q
        q = np.concatenate(([b.q0], end))
        if b.shift is not None:
            q[1:] += np.asarray(b.shift, float)
        out.append(rounded(q, decimals))
        if verbose:
            print(f"  {a.name} -> {b.name}: joint 1 {qa[1]:+.3f} -> {out[-1][1]:+.3f}, "
                  f"joint 6 {qa[6]:+.3f} -> {out[-1][6]:+.3f}")
        t0 += b.duration
    return out


# -- YAML ------------------------------------------------------------------------------


def fnum(v: float, decimals: int | None = DECIMALS) -> str:
    if decimals is None:
        s = repr(float(v))
        return "0.0" if s == "-0.0" else s
    s = f"{v:.{decimals}f}".rstrip("0")
    if s.endswith("."):
        s += "0"
    return "0.0" if s in ("-0.0", "-0") else s


def flist(vals, decimals: int | None = DECIMALS) -> str:
    return "[" + ", ".join(fnum(float(v), decimals) for v in vals) + "]"


def zyx_pose(arm: Arm, q: np.ndarray) -> list[float]:
    """[x, y, z, phi, theta, psi] of the flange, R = Rz(phi) Ry(theta) Rx(psi) (scipy, intrinsic ZYX)."""
    m = arm.forward(q)
    phi, theta, psi = Rotation.from_matrix(m[:3, :3]).as_euler("ZYX")
    return [*map(float, m[:3, 3]), float(phi), float(theta), float(psi)]


def to_yaml(spec: Spec, arm: Arm, joints: list[np.ndarray], generator_note: str) -> str:
    lines = [f"# {line}".rstrip() for line in spec.header.strip().splitlines()]
    lines += [f"# {generator_note}", "version: 1", f"name: {spec.name.replace('_', '-')}", "robot:",
              f"  model: {spec.model}", "  flange: tool0"]
    if any(spec.mount_xyz) or any(spec.mount_rpy):
        lines += ["  mount:", f"    xyz: {flist(spec.mount_xyz)}",
                  "    rpy: [" + ", ".join(repr(float(v)) for v in spec.mount_rpy) + "]"]
    lines += ["cart:", f"  limits: {flist(spec.rail)}"]
    if spec.max_velocity is not None:
        lines.append(f"  max_velocity: {fnum(spec.max_velocity)}")
    if spec.max_acceleration is not None:
        lines.append(f"  max_acceleration: {fnum(spec.max_acceleration)}")
    lines += ["singularity:", f"  radius: {fnum(spec.radius)}"]
    for key in ("margin", "wrist", "elbow"):
        if getattr(spec, key) is not None:
            lines.append(f"  {key}: {fnum(getattr(spec, key))}")
    lines += ["planner:", f"  step: {fnum(spec.step)}", "waypoints:"]
    decimals = None if spec.exact else DECIMALS
    for wp, q in zip(spec.waypoints, joints):
        if wp.comment:
            lines.append(f"  # {wp.comment}")
        lines += [f"  - name: {wp.name}", f"    joints: {flist(q, decimals)}"]
        if wp.pose:
            lines.append(f"    pose: {flist(zyx_pose(arm, q))}")
        if wp.move:
            lines += [f"    move: {wp.move}"]
            if wp.via is not None:
                lines.append(f"    via: {flist(wp.via)}")
            lines.append(f"    duration: {fnum(wp.duration)}")
            if wp.timing:
                lines.append(f"    timing: {wp.timing}")
    return "\n".join(lines) + "\n"


# -- generated programs -------------------------------------------------------------------


@dataclass(frozen=True)
class Generated:
    """A generated program: its YAML text and what its construction says about it."""

    name: str
    kind: str
    text: str
    feasible: bool  # by construction
    reason: str | None  # by construction, when infeasible
    extra: dict = field(default_factory=dict)

    def write(self, folder: Path) -> Path:
        path = Path(folder) / f"{self.name}.yaml"
        path.write_text(self.text)
        return path


def build(spec: Spec, note: str = "Generated by tools/generate_programs.py (taught joints from IK along each "
                                  "motion).", verbose: bool = False) -> str:
    arm = arm_of(spec)
    joints = taught_joints(spec, arm, verbose)
    for q in joints:
        assert np.all(q[1:] >= arm.lower) and np.all(q[1:] <= arm.upper), f"{spec.name}: limits {q}"
        assert spec.rail[0] <= q[0] <= spec.rail[1], f"{spec.name}: rail {q[0]}"
    return to_yaml(spec, arm, joints, note)


def program_of(text: str, name: str = "program") -> Program:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / f"{name}.yaml"
        path.write_text(text)
        return read_program(path)


def witness_check(spec: Spec, text: str) -> Check:
    """The reference's checker on the spec's witness cart law, the arm followed along it."""
    program = program_of(text, spec.name)
    arm = arm_of(spec)
    from reference.motion import segments

    segs = segments(program, arm)
    branch = arm.branch_of(program.waypoints[0].joints)
    times_all, rows = [np.zeros(1)], [program.waypoints[0].joints[None]]
    for j, seg in enumerate(segs):
        times = sample_times(program, j, 0.02)
        x = np.asarray(spec.cart_law(times), float)
        best = None
        for flip in seg.flips:
            q = follow(arm, branch, seg, flip, times, x, rows[-1][-1, 1:])
            if q is not None and (best is None or np.max(np.abs(q[-1] - program.waypoints[j + 1].joints[1:]))
                                  < np.max(np.abs(best[-1] - program.waypoints[j + 1].joints[1:]))):
                best = q
        if best is None:
            return Check((f"reach: the witness loses the arm in segment {j + 1}",))
        times_all.append(times[1:])
        rows.append(np.column_stack((x[1:], best[1:])))
    return check(program, np.concatenate(times_all), np.vstack(rows))


def through(times: np.ndarray, values: np.ndarray, base: Callable[[np.ndarray], np.ndarray]):
    """``base`` corrected by a piecewise-linear term so that it passes exactly through (times, values)."""
    times, values = np.asarray(times, float), np.asarray(values, float)
    offsets = values - base(times)

    def law(t):
        t = np.asarray(t, float)
        return base(t) + np.interp(t, times, offsets)

    return law


# -- the examples in programs/ ---------------------------------------------------------------


def cruise(x0: float, speed: float, ramp: float, total: float) -> Callable[[np.ndarray], np.ndarray]:
    """One trapezoidal speed profile x(t) [m] from rest at x0 to rest at ``total`` [s]: ``ramp`` [s] up to
    ``speed`` [m/s], cruise, ``ramp`` down."""
    accel = speed / ramp

    def law(t):
        t = np.asarray(t, float)
        up, down = np.clip(t, 0, ramp), np.clip(t - (total - ramp), 0, ramp)
        return x0 + 0.5 * accel * up**2 + speed * np.clip(t - ramp, 0, total - 2 * ramp) + speed * down \
            - 0.5 * accel * down**2

    return law



def example_specs() -> list[Spec]:
    out = []
    out.append(Spec(
        name="ur10_multi_segment",
        header="""
UR10 on a 1.2 m rail, four segments mixing line and arc moves and all three timing
laws (quintic, trapezoidal, linear), with the tool turning about the vertical.
Segment 2 (P2 -> P3, an arc) sweeps the flange across joint 1's axis close in
front of the cart: with the cart moved linearly it would enter the r_C = 0.2 m
cylinder, so the cart must back away (pass the blob below). Segment 4's arc
crosses y = 0 again, but 0.65 m ahead of the cart: a blob that the cart passes below
without having to move for it. Segments 1 and 3 have no blob at all.""",
        model="ur10", rail=(0.0, 1.2), radius=0.2, step=0.02,
        reference=(-1.2, -1.6, 1.6, -1.57, -1.57, 0.0),
        waypoints=[
            WP("P1", 0.30, (0.95, -0.55, 0.35), tool_down(0)),
            WP("P2", 0.40, (0.90, -0.35, 0.30), tool_down(15), move="line", duration=8, timing="quintic"),
            WP("P3", 0.55, (0.75, 0.40, 0.30), tool_down(-20), move="arc", via=(0.60, 0.0, 0.32),
               duration=20, timing="trapezoidal"),
            WP("P4", 0.60, (1.00, 0.50, 0.40), tool_down(0), move="line", duration=10, timing="linear"),
            WP("P5", 0.50, (1.05, -0.30, 0.35), tool_down(10), move="arc", via=(1.20, 0.10, 0.38),
               duration=12),
        ]))
    out.append(Spec(
        name="ur5_arc",
        header="""
UR5 (model ur5) on a 1 m rail, r_C = 0.15 m. Segment 2 is an arc through a via
point that swings the flange around in front of the cart from one side of joint
1's axis to the other; the cart has to give way. Waypoints A and C carry a
recorded `pose:` (ZYX Euler angles, from the forward kinematics of their rounded
joints), so the pose check of the format is exercised on a feasible program.""",
        model="ur5", rail=(0.0, 1.0), radius=0.15, step=0.02,
        reference=(-1.0, -1.6, 1.6, -1.57, -1.57, 0.0),
        waypoints=[
            WP("A", 0.40, (0.75, -0.40, 0.25), tool_down(0), pose=True),
            WP("B", 0.45, (0.70, -0.30, 0.20), tool_down(0), move="line", duration=6, timing="quintic"),
            WP("C", 0.45, (0.70, 0.30, 0.20), tool_down(30), move="arc", via=(0.52, 0.0, 0.22),
               duration=18, timing="trapezoidal", pose=True),
        ]))
    out.append(Spec(
        name="ur10_inverted",
        header="""
UR10 hanging upside down (mount rpy [pi, 0, 0], base 1.6 m above the rail) over a
table, on a 1.2 m rail. Joint 1's axis points down (world -z), so joint 1 turns the
opposite way to the flange's azimuth about world z: in segment 2 the flange sweeps
from -y to +y in front of the axis (counterclockwise seen from above) and joint 1
decreases by about 2.37 rad. Segment 2 draws that line on the table (z = 0.55 m)
just in front of the axis, so the cart must dodge.""",
        model="ur10", rail=(0.0, 1.2), radius=0.2, step=0.025,
        mount_xyz=(0.0, 0.0, 1.6), mount_rpy=INVERTED,
        reference=(1.2, -1.6, 1.6, -1.57, -1.57, 0.0),
        waypoints=[
            WP("T1", 0.40, (0.95, -0.50, 0.60), tool_down(0)),
            WP("T2", 0.45, (0.80, -0.40, 0.55), tool_down(0), move="line", duration=6),
            WP("T3", 0.55, (0.60, 0.45, 0.55), tool_down(-25), move="line", duration=25, timing="linear"),
            WP("T4", 0.50, (0.90, 0.50, 0.65), tool_down(0), move="line", duration=6, timing="trapezoidal"),
        ]))
    out.append(Spec(
        name="ur10_tight_cart",
        header="""
UR10, paper-like sweep across the front of joint 1's axis, but fast (6 s,
trapezoidal timing, flange up to 0.21 m/s) and with tight cart limits:
max_velocity 0.06 m/s and max_acceleration 0.12 m/s^2. Without limits the corridor
law would move the cart at about 0.064 m/s and accelerate at about 0.14 m/s^2 in
segment 1; with them both limits are reached (with 0.1 m/s^2, 0.05 m/s still plans,
the cart passing S2 moving; getting round the region needs 0.0495 m/s). The CSV's cart
speed and per-segment acceleration stay within them.""",
        model="ur10", rail=(0.0, 1.0), radius=0.2, step=0.02,
        max_velocity=0.06, max_acceleration=0.12,
        reference=(-1.2, -1.6, 1.6, -1.57, -1.57, 0.0),
        waypoints=[
            WP("S1", 0.50, (0.58, -0.50, 0.30), tool_down(0)),
            WP("S2", 0.55, (0.63, 0.50, 0.30), tool_down(0), move="line", duration=6, timing="trapezoidal"),
            WP("S3", 0.45, (0.75, 0.25, 0.40), tool_down(0), move="arc", via=(0.80, 0.40, 0.35), duration=8,
               timing="trapezoidal"),
        ]))
    out.append(Spec(
        name="ur10_cable_turn",
        header="""
UR10, r_C = 0.2 m. In segment 2 (C2 -> C3) the flange moves along y from -0.35 m
to +0.35 m relative to joint 1's axis, 0.1 m ahead of the cart, which is taught at
0.5 m at both ends: the region is an interior blob (absent at both ends), so both
sides are geometrically possible. Passing below (cart backs off behind the flange)
is the cheap side and turns joint 1 by about +148 deg; passing above (cart runs
ahead, the flange goes round behind the axis) turns it by about -212 deg. C3 is
taught with joint 1 and joint 6 one full turn away from the cheap side's values
(a cable routing choice), so only the costlier side (above) reaches it.
tests/test_pipeline_programs.py plans the same program with the cheap side's end joints
too and checks that the two plans pass the blob on opposite sides.""",
        model="ur10", rail=(0.0, 1.2), radius=0.2, step=0.02,
        reference=(-1.2, -1.6, 1.6, -1.57, -1.57, 0.0),
        waypoints=[
            WP("C1", 0.50, (0.65, -0.50, 0.35), tool_down(0)),
            WP("C2", 0.50, (0.60, -0.35, 0.30), tool_down(0), move="line", duration=5, timing="quintic"),
            WP("C3", 0.50, (0.60, 0.35, 0.30), tool_down(0), move="line", duration=20, timing="quintic",
               side="above", comment="taught on the costlier side: joint 1 and joint 6 one turn off the cheap side"),
        ]))
    out.append(Spec(
        name="ur3_line",
        header="""
UR3 (the small arm, 0.5 m reach) on a 0.6 m rail, r_C = 0.15 m (above the UR3's
shoulder offset d4 = 0.112 m). Two lines: the second passes 5 cm in front of
joint 1's axis, so the cart must dodge; the first approaches at constant speed.""",
        model="ur3", rail=(0.0, 0.6), radius=0.15, step=0.02,
        reference=(-1.2, -1.6, 1.6, -1.57, -1.57, 0.0),
        waypoints=[
            WP("U1", 0.20, (0.55, -0.25, 0.20), tool_down(0)),
            WP("U2", 0.25, (0.50, -0.22, 0.15), tool_down(0), move="line", duration=5, timing="linear"),
            WP("U3", 0.30, (0.35, 0.22, 0.15), tool_down(20), move="line", duration=15, timing="quintic"),
        ]))
    out.append(Spec(
        name="ur10_wrist_band",
        header="""
UR10 with a horizontal tool (its z axis along the rail, turned 10 deg towards the arm: a
nozzle pointing along a fixture beside the rail), carried 0.7 m along x in 10 s with
quintic timing, the cart taught 0.7 m apart at both ends and the arm at the same joints
(q5 = 0.3018 rad). singularity.wrist = 0.25 rad: |sin q5| >= sin(0.25) = 0.2474. With
the tool horizontal the cart moves q5 through joint 1: a cart moved linearly from 0.2 to
0.9 m runs ahead of the slow-starting flange and turns the arm until axes 4 and 6 nearly
align, least |sin q5| 0.1636 at t = 2.40 s (`cobotplan plan --method linear` refuses it);
the corridor holds the cart back along the band's edge, least |sin q5| 0.2480.""",
        model="ur10", rail=(0.0, 1.2), radius=0.2, step=0.02, wrist=0.25,
        waypoints=[
            WP("A", 0.20, (0.55, -0.75, 0.35), tool_horizontal(-10)),
            WP("B", 0.90, (1.25, -0.75, 0.35), tool_horizontal(-10), move="line", duration=10, timing="quintic"),
        ]))
    out.append(Spec(
        name="ur5_elbow_stretch",
        header="""
UR5 wiping a curved edge at the far end of its reach: an arc in front of the cart, tool
down, from (0.5, -0.35) via (0.895, 0) to (0.5, 0.35) m relative to the cart's position,
taught at 0.3 m at both ends, in 10 s with trapezoidal timing. singularity.elbow =
0.45 rad: |sin q3| >= sin(0.45) = 0.4350. A cart held at 0.3 m (the linear law, both
ends being taught there) stretches the arm at the apex to |sin q3| = 0.0640 (q3 = 3.7
deg); the corridor moves the cart 20.6 mm towards the apex and keeps |sin q3| >= 0.4350.""",
        model="ur5", rail=(0.0, 1.0), radius=0.15, step=0.02, elbow=0.45,
        reference=(-1.0, -1.6, 1.6, -1.57, -1.57, 0.0),
        waypoints=[
            WP("A", 0.30, (0.80, -0.35, 0.20), tool_down(0)),
            WP("B", 0.30, (0.80, 0.35, 0.20), tool_down(0), move="arc", via=(1.195, 0.0, 0.20), duration=10,
               timing="trapezoidal"),
        ]))
    bead = [0.0, 6.0, 14.0, 20.0]  # waypoint times [s]
    cart = cruise(0.2, 0.09, 1.5, bead[-1])
    stops = [round(float(v), 4) for v in cart(np.array(bead))]
    out.append(Spec(
        name="ur10_tight_acceleration",
        header="""
UR10 laying a 1.8 m bead along the rail: the flange moves along x at a constant 0.09 m/s
through three collinear linear-timed lines (6, 8 and 6 s), the cart taught at 0.2,
0.6725, 1.3925 and 1.865 m (0.0788, 0.09 and 0.0788 m/s on average). max_velocity
0.1 m/s, max_acceleration 0.07 m/s^2: from rest to rest the cart covers at most 0.457 m
in 6 s and 0.657 m in 8 s, less than each segment needs, so it cannot stop at S1 or S2.
The cart law passes them at 0.0899 m/s (measured from the CSV) and rests only at the
program's ends; per-segment linear laws would jump 0.01125 m/s at each. Linear timing
starts and stops the flange with a jump at S0 and S3, which the arm takes (a warning).""",
        model="ur10", rail=(0.0, 2.0), radius=0.2, step=0.02, max_velocity=0.1, max_acceleration=0.07,
        cart_law=through(bead, stops, cart),
        waypoints=[WP("S0", stops[0], (0.8, -0.6, 0.3), tool_down(0))] + [
            WP(f"S{j}", stops[j], (0.8 + 0.09 * bead[j], -0.6, 0.3), tool_down(0), move="line",
               duration=bead[j] - bead[j - 1], timing="linear") for j in (1, 2, 3)]))
    out.append(Spec(
        name="ur3_inner_reach",
        header="""
UR3 on a 0.5 m rail, r_C = 0.09 m: below the UR3's d4 = 0.112 m, the inner reach hole
round joint 1's axis that the wrist centre W = P - d6 z6 cannot enter. An arc in front
of the cart, the cart taught at 0.4 m at both ends, the tool leaning 30 deg forward
(away from the axis at the apex), so W is 0.041 m nearer the axis there than the
flange. With the cart held at 0.4 m the flange stays 0.130 m from the axis, outside r_C
and even d4, but the wrist centre comes 0.089 m from it, inside the hole, and the arm
cannot follow (`cobotplan plan --method linear` fails); the corridor backs the cart
away by 24.3 mm and keeps W at least 0.1134 m from the axis (the flange 0.154 m). That
is 1 mm outside the hole, where the two shoulder solutions meet: joint 1 turns fastest
there (1.46 rad/s) and `cobotplan check` warns of a near-singular configuration.""",
        model="ur3", rail=(0.1, 0.6), radius=0.09, step=0.02,
        waypoints=[
            WP("A", 0.40, (0.66, -0.17, 0.25), tool_leaning(30)),
            WP("B", 0.40, (0.66, 0.17, 0.25), tool_leaning(30), move="arc", via=(0.53, 0.0, 0.25), duration=10,
               timing="quintic"),
        ]))
    out.append(Spec(
        name="infeasible_endpoint_inside",
        header="""
Deliberately infeasible (paper section 3): waypoint E2 puts the flange 0.18 m from
joint 1's axis, inside the r_C = 0.2 m cylinder. No cart law can help: segment 1
ends inside (end-inside) and segment 2 starts inside (start-inside). The planner
must refuse with exit code 1 and write nothing.""",
        model="ur10", rail=(0.0, 1.0), radius=0.2, step=0.02, infeasible=True, reason="end-inside",
        reference=(-1.2, -1.6, 1.6, -1.57, -1.57, 0.0),
        waypoints=[
            WP("E1", 0.40, (0.90, -0.40, 0.30), tool_down(0)),
            WP("E2", 0.50, (0.60, -0.15, 0.30), tool_down(0), move="line", duration=10),
            WP("E3", 0.50, (0.90, 0.40, 0.30), tool_down(0), move="line", duration=10),
        ]))
    out.append(Spec(
        name="infeasible_crossing",
        header="""
Deliberately infeasible (paper section 3): along the line X1 -> X2 the flange stays
at y = 0.1 m, within r_C = 0.2 m of the plane through joint 1's axis, so the region
is present for the whole segment; the cart starts below it (flange 0.45 m ahead of
the axis) and ends above it (flange 0.45 m behind). The cart cannot get round:
verdict crossing, exit code 1, nothing written.""",
        model="ur10", rail=(0.0, 1.2), radius=0.2, step=0.02, infeasible=True, reason="crossing",
        reference=(-1.2, -1.6, 1.6, -1.57, -1.57, 0.0),
        waypoints=[
            WP("X1", 0.30, (0.75, 0.10, 0.30), tool_down(0)),
            WP("X2", 0.90, (0.45, 0.10, 0.30), tool_down(0), move="line", duration=20, timing="linear"),
        ]))
    return out


# -- the planar examples in programs/: two cart axes -------------------------------------------
#
# The reference judges one axis only, so a planar example is proved by its construction: a
# witness carriage path (x(t), y(t)) that keeps the flange outside the cylinder and, where the
# example is feasible, inside the travel, along which the arm's taught branch (the reference's
# closed-form IK) exists at every sample; the taught joints are where the arm arrives along it,
# so they name the witness's way round the flange. The speed and acceleration limits are not the
# witness's to keep: tests/test_pipeline_programs_planar.py checks cobotplan's CSV against them.


@dataclass
class PlanarWP:
    """One waypoint on two cart axes: the carriage (x, y) [m] and the flange's world pose (xyz [m], rot)."""

    name: str
    cart: tuple[float, float]
    xyz: tuple[float, float, float]
    rot: np.ndarray = field(default_factory=tool_down)
    move: str | None = None
    duration: float | None = None
    timing: str | None = None
    via: tuple[float, float, float] | None = None
    comment: str = ""


#: A witness carriage path of one segment: (segment, times [s], start and end carriage (2,) [m], joint 1's axis
#: (x, y) [m] with the carriage at (0, 0)) -> carriage positions (N, 2) [m].
Witness = Callable[[Segment, np.ndarray, np.ndarray, np.ndarray, np.ndarray], np.ndarray]


@dataclass
class PlanarSpec:
    name: str
    header: str
    model: str
    travel: tuple[tuple[float, float], tuple[float, float]]
    radius: float
    step: float
    waypoints: list[PlanarWP]
    witnesses: list[Witness]  # one per segment
    reference: tuple[float, ...] = (-1.2, -1.6, 1.6, -1.57, -1.57, 0.0)
    mount_xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)
    mount_rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    max_velocity: tuple[float, float] | None = None
    max_acceleration: tuple[float, float] | None = None
    infeasible: bool = False  # the witness may leave the travel (what makes it infeasible)
    elbow: float | None = None  # singularity.elbow [rad]


def planar_forward(arm: Arm, q8) -> np.ndarray:
    """World pose (4, 4) of ``tool0`` for q8 = (x, y, q1..q6): the carriage is the world translated by (x, y, 0)."""
    q8 = np.asarray(q8, float)
    out = arm.forward(np.r_[q8[0], q8[2:]])
    out[1, 3] += q8[1]
    return out


def planar_solve(arm: Arm, poses: np.ndarray, cart: np.ndarray, branch):
    """The branch's IK of world flange poses (N, 4, 4) with the carriage at ``cart`` (N, 2) [m]."""
    shifted = np.array(poses, float)
    shifted[:, 1, 3] -= cart[:, 1]
    return arm.solve(shifted, cart[:, 0], branch)


def _rest_to_rest(tau: np.ndarray) -> np.ndarray:
    return timing("quintic", tau)


def round_the_flange(way: str) -> Witness:
    """The carriage going round the flange at a distance interpolated between its taught ends' (rho = P_xy - axis_xy,
    the flange seen from joint 1's axis, its angle turning from rest to rest): ``near`` the direct way (rho's angle
    turns by less than pi), ``far`` the other way round."""

    def path(seg: Segment, t: np.ndarray, start: np.ndarray, end: np.ndarray, axis_xy: np.ndarray) -> np.ndarray:
        p = seg.poses(t)[:, :2, 3] - axis_xy
        rho_a, rho_b = p[0] - start, p[-1] - end
        th_a, th_b = math.atan2(rho_a[1], rho_a[0]), math.atan2(rho_b[1], rho_b[0])
        lift = math.remainder(th_b - th_a, TWO_PI)
        if way == "far":
            lift -= math.copysign(TWO_PI, lift)
        s = _rest_to_rest((t - seg.t0) / seg.duration)
        theta = th_a + lift * s
        r = np.linalg.norm(rho_a) + (np.linalg.norm(rho_b) - np.linalg.norm(rho_a)) * s
        cart = p - r[:, None] * np.column_stack([np.cos(theta), np.sin(theta)])
        cart[0], cart[-1] = start, end
        return cart

    return path


def sidestep(dip: float) -> Witness:
    """x from its start to its end and y out to ``dip`` [m] and back, each from rest to rest (a gantry's sidestep)."""

    def path(seg: Segment, t: np.ndarray, start: np.ndarray, end: np.ndarray, axis_xy: np.ndarray) -> np.ndarray:
        tau = np.clip((t - seg.t0) / seg.duration, 0.0, 1.0)
        s = _rest_to_rest(tau)
        cart = start + s[:, None] * (end - start)
        cart[:, 1] += (dip - cart[:, 1]) * np.sin(np.pi * tau) ** 2
        return cart

    return path


def planar_segment(arm: Arm, index: int, t0: float, q_start: np.ndarray, wp: PlanarWP) -> Segment:
    start = planar_forward(arm, q_start)
    end = homogeneous(wp.rot, wp.xyz)
    rel = Rotation.from_matrix(start[:3, :3].T @ end[:3, :3]).as_rotvec()
    return Segment(index, t0, float(wp.duration), wp.timing or "quintic", wp.move, start, end,
                   None if wp.via is None else np.asarray(wp.via, float), np.asarray(rel, float))


@dataclass(frozen=True)
class PlanarProof:
    """What a planar example's witnesses show (per segment), measured on the teaching grid."""

    joints: list[np.ndarray]  # taught (x, y, q1..q6) per waypoint, rounded
    min_clearance: float  # [m] of the flange from joint 1's axis along the witnesses
    inside_travel: bool  # the witnesses keep to the travel box
    y_range: tuple[float, float]  # [m] the witnesses' least and largest y
    joint1_turns: tuple[float, ...]  # [rad] per segment


def planar_taught(spec: PlanarSpec, arm: Arm) -> PlanarProof:
    """Taught joints per waypoint: the first by IK nearest ``spec.reference``, each later one where the arm arrives
    along the segment's witness carriage path (the reference's closed-form IK of the first's branch, followed at
    TEACH_RATE and unwrapped)."""
    first = spec.waypoints[0]
    c0 = np.asarray(first.cart, float)
    pose = homogeneous(first.rot, first.xyz)
    pose[1, 3] -= c0[1]
    arm_q = nearest(ik_solutions(arm, c0[0], pose), np.array(spec.reference))
    joints = [rounded(np.r_[c0, arm_q])]
    branch = arm.branch_of(np.r_[joints[0][0], joints[0][2:]])  # y moves the whole arm, not its configuration
    (x_lo, x_hi), (y_lo, y_hi) = spec.travel
    clearance, inside, ys, turns = np.inf, True, [], []
    t0 = 0.0
    for j in range(1, len(spec.waypoints)):
        wp = spec.waypoints[j]
        qa = joints[-1]
        seg = planar_segment(arm, j - 1, t0, qa, wp)
        times = teach_times(seg)
        start, end = qa[:2], np.asarray(wp.cart, float)
        cart = spec.witnesses[j - 1](seg, times, start, end, arm.axis_xy)
        ik = planar_solve(arm, seg.poses(times), cart, branch)
        if not ik.exists.all():
            raise Unteachable(f"{spec.name}: the arm loses its branch along the witness of {wp.name}")
        steps = wrap(np.diff(ik.q, axis=0))
        largest = float(np.abs(steps).max())
        assert largest < 0.2, f"{spec.name}: the teaching grid is too coarse ({largest:.3f} rad)"
        q = unwrap_next(qa[2:], ik.q[0]) + np.vstack([np.zeros(6), np.cumsum(steps, axis=0)])
        assert np.all(q >= arm.lower) and np.all(q <= arm.upper), f"{spec.name}: joint limits along {wp.name}"
        rho = seg.poses(times)[:, :2, 3] - arm.axis_xy - cart
        clearance = min(clearance, float(np.hypot(rho[:, 0], rho[:, 1]).min()))
        inside &= bool(np.all((cart[:, 0] >= x_lo) & (cart[:, 0] <= x_hi) & (cart[:, 1] >= y_lo)
                              & (cart[:, 1] <= y_hi)))
        ys += [float(cart[:, 1].min()), float(cart[:, 1].max())]
        turns.append(float(q[-1, 0] - q[0, 0]))
        joints.append(rounded(np.r_[end, q[-1]]))
        t0 += wp.duration
    return PlanarProof(joints, clearance, inside, (min(ys), max(ys)), tuple(turns))


def planar_yaml(spec: PlanarSpec, joints: list[np.ndarray], generator_note: str) -> str:
    lines = [f"# {line}".rstrip() for line in spec.header.strip().splitlines()]
    lines += [f"# {generator_note}", "version: 1", f"name: {spec.name.replace('_', '-')}", "robot:",
              f"  model: {spec.model}", "  flange: tool0"]
    if any(spec.mount_xyz) or any(spec.mount_rpy):
        lines += ["  mount:", f"    xyz: {flist(spec.mount_xyz)}",
                  "    rpy: [" + ", ".join(repr(float(v)) for v in spec.mount_rpy) + "]"]
    lines += ["cart:", "  axes: [x, y]", "  limits: [" + ", ".join(flist(axis) for axis in spec.travel) + "]"]
    if spec.max_velocity is not None:
        lines.append(f"  max_velocity: {flist(spec.max_velocity)}")
    if spec.max_acceleration is not None:
        lines.append(f"  max_acceleration: {flist(spec.max_acceleration)}")
    lines += ["singularity:", f"  radius: {fnum(spec.radius)}"]
    if spec.elbow is not None:
        lines.append(f"  elbow: {fnum(spec.elbow)}")
    lines += ["planner:", f"  step: {fnum(spec.step)}", "waypoints:"]
    for wp, q in zip(spec.waypoints, joints):
        if wp.comment:
            lines.append(f"  # {wp.comment}")
        lines += [f"  - name: {wp.name}", f"    joints: {flist(q)}"]
        if wp.move:
            lines.append(f"    move: {wp.move}")
            if wp.via is not None:
                lines.append(f"    via: {flist(wp.via)}")
            lines.append(f"    duration: {fnum(wp.duration)}")
            if wp.timing:
                lines.append(f"    timing: {wp.timing}")
    return "\n".join(lines) + "\n"


def planar_text(spec: PlanarSpec, verbose: bool = False) -> str:
    """The YAML of a planar example; a feasible one's witnesses must keep r_C and the travel."""
    arm = arm_of(spec)
    proof = planar_taught(spec, arm)
    if verbose:
        turns = ", ".join(f"{t:+.4f}" for t in proof.joint1_turns)
        print(f"  witness: min clearance {proof.min_clearance:.4f} m, y in [{proof.y_range[0]:.4f}, "
              f"{proof.y_range[1]:.4f}] m, {'inside' if proof.inside_travel else 'outside'} the travel; "
              f"joint 1 turns {turns} rad")
    assert proof.min_clearance > spec.radius, (spec.name, proof.min_clearance)
    assert proof.inside_travel or spec.infeasible, spec.name
    return planar_yaml(spec, proof.joints, "Generated by tools/generate_programs.py (taught joints from IK along a "
                       "witness carriage path).")


def planar_specs() -> list[PlanarSpec]:
    """The planar examples (see each header)."""
    out = []
    out.append(PlanarSpec(
        name="planar_ur10_round_the_flange",
        header="""
UR10 on a planar cart (cart.axes [x, y], travel [0, 2] x [-0.5, 0.5] m), r_C = 0.2 m. The flange
draws a 0.3 m line along x, tool down, 5 cm beside the rail's line (y = 0.05 m), while the carriage
takes the base from 0.45 m behind it to 0.45 m ahead (taught at (0.4, 0) and (1.6, 0) m, 12 s,
quintic): the base overtakes the flange. No single axis can: the flange passes within 0.05 m of
the line the base runs on, so every rail law enters the cylinder (the one-axis twin, the same arm
joints and x: crossing, max r_C 0.05 m). With y the base goes round the flange on its -y side, the
direct way: as its x passes the flange's it must be more than r_C from it, at y < 0.05 - 0.2 =
-0.15 m. Measured from the CSV: cart_y down to -0.1500 m (at t = 6 s, 0.2000 m from the flange),
at most 0.113 m/s in x and 0.032 m/s in y; joint 1 turns +2.920 rad, as rho's angle (the flange seen
from joint 1's axis) does, less than pi. max r_C 0.4528 m, the flange's distance at the taught
ends.""",
        model="ur10", travel=((0.0, 2.0), (-0.5, 0.5)), radius=0.2, step=0.02,
        max_velocity=(0.25, 0.15), max_acceleration=(0.5, 0.5),
        waypoints=[PlanarWP("A", (0.4, 0.0), (0.85, 0.05, 0.3)),
                   PlanarWP("B", (1.6, 0.0), (1.15, 0.05, 0.3), move="line", duration=12, timing="quintic")],
        witnesses=[round_the_flange("near")]))

    def far_side(name: str, y_travel: tuple[float, float], header: str, infeasible: bool = False) -> PlanarSpec:
        return PlanarSpec(
            name=name, header=header, model="ur5", travel=((0.0, 1.6), y_travel), radius=0.15, step=0.02,
            reference=(-1.0, -1.6, 1.6, -1.57, -1.57, 0.0), max_velocity=(0.25, 0.15), max_acceleration=(0.5, 0.5),
            infeasible=infeasible,
            waypoints=[PlanarWP("A", (0.35, 0.0), (0.7, -0.04, 0.2)),
                       PlanarWP("B", (1.25, 0.0), (0.9, -0.04, 0.2), move="line", duration=12, timing="quintic",
                                comment="taught after the long way round: joint 1 +3.369 rad, the direct way "
                                        "-2.914")],
            witnesses=[round_the_flange("far")])

    out.append(far_side("planar_ur5_costlier_way_round", (-0.4, 0.4), """
UR5 on a planar cart (travel [0, 1.6] x [-0.4, 0.4] m), r_C = 0.15 m. As in
planar_ur10_round_the_flange the base overtakes the flange (a 0.2 m line at y = -0.04 m, the base
taught at (0.35, 0) and (1.25, 0) m, 12 s), but B is taught after the long way round, say for the
dress pack: joint 1 has turned +3.369 rad, as rho's angle (the flange seen from joint 1's axis) does
going anticlockwise, pi + 0.23 rad. The direct way, clockwise with the base on the flange's +y side,
turns joint 1 by -2.914 rad and arrives with joint 1 and wrist 3 one turn (2 pi) from the taught
values. So the plan goes the costlier way: the base passes on the flange's -y side, 0.150 m from it,
down to cart_y = -0.190 m, for an integral of |v|^2 dt of 0.0844 m^2/s and 0.986 m of carriage path,
against 0.0748 m^2/s and 0.929 m for the direct way (the same program with B's joint 1 and wrist 3 a
turn lower, which tests/test_pipeline_programs_planar.py plans: it goes clockwise). Measured from the CSVs."""))
    out.append(PlanarSpec(
        name="planar_ur10_gantry_narrow_y",
        header="""
UR10 on a gantry whose y axis travels only +-5 cm (cart.limits [[0, 2], [-0.05, 0.05]] m, y at most
0.05 m/s and 0.2 m/s^2), r_C = 0.2 m. The flange draws a 0.2 m line along x 0.17 m beside the rail's
line while the base overtakes it (taught at (0.4, 0) and (1.4, 0) m, 10 s, quintic). 0.17 m is
inside r_C: on one axis (max r_C 0.17 m), or with y held within +-0.1 mm (0.1701 m), a crossing. As
its x passes the flange's the base must be more than r_C from it, at y < 0.17 - 0.2 = -0.03 m: a
small sidestep is all it takes. The plan uses 30.1 mm of the 50 mm (cart_y down to -0.0301 m, at
most 0.0074 m/s in y, measured from the CSV); with +-29 mm of y travel it is a crossing, with +-31 mm
it plans. max r_C 0.22 m (0.17 + 0.05).""",
        model="ur10", travel=((0.0, 2.0), (-0.05, 0.05)), radius=0.2, step=0.02,
        max_velocity=(0.3, 0.05), max_acceleration=(0.4, 0.2),
        waypoints=[PlanarWP("A", (0.4, 0.0), (0.8, 0.17, 0.3)),
                   PlanarWP("B", (1.4, 0.0), (1.0, 0.17, 0.3), move="line", duration=10, timing="quintic")],
        witnesses=[sidestep(-0.05)]))
    out.append(far_side("infeasible_planar_winding", (-0.15, 0.4), """
Deliberately infeasible: planar_ur5_costlier_way_round with the y travel cut to [-0.15, 0.4] m. The
taught joint 1 asks for the long way round (+3.369 rad), past the flange on its -y side: as its x
passes the flange's the base must be more than r_C = 0.15 m from it, at y < -0.04 - 0.15 = -0.19 m,
beyond the travel. `cobotplan check` exits 1 with winding and the hint to re-teach B with joints
[1.2500, 0.0000, -3.3428, -1.7644, 2.3719, -2.1783, -1.5708, -4.9136], what the arm reaches the direct
way (joint 1 and wrist 3 a turn below the taught values); so re-taught, the program plans. So it does
with the y travel widened to -0.195 m (not to -0.185 m).""", infeasible=True))
    out.append(PlanarSpec(
        name="planar_ur10_keep_in_reach",
        header="""
UR10 on a planar cart (travel [0, 2] x [-0.5, 0.5] m), r_C = 0.2 m, singularity.elbow = 0.3 rad. The
flange, tool down, draws an arc away from the rail's line, from (0.5, 0.6, 0.3) via (1.0, 1.4, 0.3) to
(1.5, 0.6, 0.3) m, while the base goes from (0.3, 0) to (1.7, 0) m (12 s, quintic). At the apex the
flange is beyond the arm's reach from every point of the rail's line: the one-axis twin is reach (at
t = 4.855 s), and so is a law that only checks the elbow (at t = 4.834 s, the carriage at (0.8515, 0)
m). The two-axis law keeps the elbow's span within its band: the carriage steps towards the flange,
cart_y up to 0.133 m at t = 6 s, where |sin q3| = 0.2956 >= sin(0.3) = 0.2955 (the span within 4 um of
its bound, measured by pinocchio's FK of the rows), at most 0.127 m/s in x and 0.026 m/s in y. With the
y travel cut to 0.132 m it is elbow (every carriage position puts q3 in the band), to 0.134 m it plans.
Measured from the CSV.""",
        model="ur10", travel=((0.0, 2.0), (-0.5, 0.5)), radius=0.2, step=0.02, elbow=0.3,
        max_velocity=(0.3, 0.2), max_acceleration=(0.5, 0.5),
        waypoints=[PlanarWP("A", (0.3, 0.0), (0.5, 0.6, 0.3)),
                   PlanarWP("B", (1.7, 0.0), (1.5, 0.6, 0.3), move="arc", via=(1.0, 1.4, 0.3), duration=12,
                            timing="quintic")],
        witnesses=[sidestep(0.45)]))
    return out


def example_text(spec: Spec, verbose: bool = False) -> str:
    """The YAML of one of the examples in programs/ (the infeasible ones from IK solutions only)."""
    arm = arm_of(spec)
    if not spec.infeasible:
        return build(spec, verbose=verbose)
    joints = []
    ref = np.array(spec.reference)
    for wp in spec.waypoints:
        ref = nearest(ik_solutions(arm, wp.q0, homogeneous(wp.rot, wp.xyz)), ref)
        q = np.where((ref < arm.lower) | (ref > arm.upper), wrap(ref), ref)
        joints.append(rounded(np.concatenate(([wp.q0], q))))
    return to_yaml(spec, arm, joints, "Generated by tools/generate_programs.py (taught joints from IK along "
                   "each motion).")


def write_examples(names: list[str]) -> int:
    PROGRAMS.mkdir(exist_ok=True)
    for spec in example_specs():
        if names and spec.name not in names:
            continue
        print(f"{spec.name}:")
        text = example_text(spec, verbose=True)
        verdict = judge(program_of(text, spec.name))
        if spec.infeasible:
            assert not verdict.feasible and verdict.reason == spec.reason, (spec.name, verdict.reason)
            print(f"  refused by the reference: {verdict.reason} ({verdict.segments[0].detail})")
        else:
            assert verdict.feasible, (spec.name, verdict.reason, verdict.notes)
            fig = verdict.proof.check.figures
            print(f"  reference proof: min clearance {fig['min_clearance']:.4f} m, cart |v| <= "
                  f"{fig['max_cart_speed']:.4f} m/s, joint speed ratio {fig['max_joint_speed_ratio']:.2f}, "
                  f"{verdict.seconds:.2f} s")
        path = PROGRAMS / f"{spec.name}.yaml"
        path.write_text(text)
        print(f"  wrote {path.relative_to(ROOT)}")
    for spec in planar_specs():
        if names and spec.name not in names:
            continue
        print(f"{spec.name}:")
        text = planar_text(spec, verbose=True)
        path = PROGRAMS / f"{spec.name}.yaml"
        path.write_text(text)
        print(f"  wrote {path.relative_to(ROOT)}")
    return 0


# -- the families ----------------------------------------------------------------------------
#
# Every family function takes (rng, feasible) and returns a Spec, or None when the draw does not
# make a clean case (then the caller draws again from the same stream).

KINDS = ("reach", "acceleration", "collinear", "coarse-arc", "half-turn", "margin", "wrist", "elbow")
#: (model, inverted) cycled through by the families that cover every arm and mount.
ARMS = (("ur3", False), ("ur5", False), ("ur10", False), ("ur3", True), ("ur5", True), ("ur10", True))
#: Base height [m] of an inverted arm above the rail, and a comfortable flange height under it.
HANG = {"ur3": (0.9, 0.45), "ur5": (1.2, 0.6), "ur10": (1.6, 0.6)}
#: Reach [m] used to place flanges: (near, far) horizontal distance from joint 1's axis.
REACH = {"ur3": (0.18, 0.38), "ur5": (0.25, 0.6), "ur10": (0.35, 0.9)}
#: Flange height [m] over an upright arm's base for tool-down poses.
HEIGHT = {"ur3": 0.15, "ur5": 0.2, "ur10": 0.3}
REFERENCE = (-1.2, -1.6, 1.6, -1.57, -1.57, 0.0)
REFERENCE_INVERTED = (1.2, -1.6, 1.6, -1.57, -1.57, 0.0)


def r3(v: float) -> float:
    """A length rounded to 0.1 mm (so that it is written exactly)."""
    return round(float(v), 4)


def _mount(model: str, inverted: bool):
    if inverted:
        return (0.0, 0.0, HANG[model][0]), INVERTED
    return (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)


def _table_z(model: str, inverted: bool) -> float:
    return HANG[model][0] - HANG[model][1] if inverted else HEIGHT[model]


def smooth_step(t, t0, t1):
    """Quintic step from 0 (t <= t0) to 1 (t >= t1), at rest at both ends."""
    tau = np.clip((np.asarray(t, float) - t0) / (t1 - t0), 0.0, 1.0)
    return tau**3 * (10 - 15 * tau + 6 * tau**2)


def family_reach(rng, feasible: bool) -> Spec | None:
    """UR3 arcs round joint 1's axis with r_C + margin below the arm's inner reach (d4 = 0.112 m).

    The arc's closest approach to the axis, with the cart held at its taught position, is
    between r_C + margin and d4: outside the cylinder, inside the hole the arm cannot reach.
    Feasible: the cart backs away during the arc (witness: a sin^2 bump), keeping the wrist
    centre beyond d4. Infeasible (``reach``): the rail holds the cart within 4 mm, so no cart
    position at the closest approach is reachable, while every one clears the cylinder.
    """
    inverted = bool(rng.integers(2))
    d4 = 0.11235
    radius = r3(rng.uniform(0.05, 0.08))
    margin = float(rng.choice([0.0, 0.005]))
    closest = r3(rng.uniform(radius + margin + 0.012, d4 - 0.012))
    c = r3(rng.uniform(0.35, 0.55))
    z = _table_z("ur3", inverted)
    mount_xyz, mount_rpy = _mount("ur3", inverted)
    far_x, far_y = rng.uniform(0.2, 0.28), rng.uniform(0.12, 0.2) * (1 if rng.integers(2) else -1)
    yaw = float(rng.uniform(-40, 40))
    duration = float(rng.choice([8, 10, 12, 15]))
    timing_law = str(rng.choice(["quintic", "trapezoidal", "linear"]))
    a = (c + far_x, far_y, z)
    b = (c + far_x + rng.uniform(-0.03, 0.03), -far_y, z)
    via = (c + closest, rng.uniform(-0.01, 0.01), z)
    # the circle through a, via, b: its closest point to the axis may lie off the via
    if feasible:
        dodge = (d4 + 0.03 - closest) + rng.uniform(0.0, 0.03)
        rail = (r3(c - dodge - 0.08), r3(c + 0.1))

        def cart(t):
            tau = np.clip(np.asarray(t, float) / duration, 0, 1)
            return c - dodge * np.sin(np.pi * tau) ** 2
    else:
        rail = (r3(c - 0.004), r3(c + 0.004))
        cart = None
    return Spec(
        name="", kind="reach", model="ur3", rail=rail, radius=radius, margin=margin, step=0.02,
        mount_xyz=mount_xyz, mount_rpy=mount_rpy, cart_law=cart, infeasible=not feasible,
        reason=None if feasible else "reach",
        reference=REFERENCE_INVERTED if inverted else REFERENCE,
        header=f"""
Reach hole: a UR3 {'hanging' if inverted else 'upright'} arc round joint 1's axis, r_C + margin =
{radius + margin:.4f} m, below the arm's inner reach d4 = {d4} m. With the cart held at {c} m the arc
comes {closest:.4f} m from the axis: outside the cylinder, inside the reach hole.
{'Feasible: the cart backs away during the arc.' if feasible else
 'Infeasible (reach): the rail holds the cart within 4 mm.'}""",
        waypoints=[WP("A", c, a, tool_down(yaw)),
                   WP("B", c, b, tool_down(yaw + rng.uniform(-20, 20)), move="arc", via=via,
                      duration=duration, timing=timing_law)])


def _constant_arm_config(rng, model: str, inverted: bool) -> tuple[float, ...]:
    """A comfortable tool-down arm configuration with the flange well away from joint 1's axis."""
    near, far = REACH[model]
    arm = make_arm(model, *_mount(model, inverted))
    for _ in range(50):
        rho = rng.uniform(0.55 * near + 0.45 * far, far)
        ang = rng.uniform(-0.8, 0.8)
        xyz = (rho * math.cos(ang), rho * math.sin(ang), _table_z(model, inverted))
        sols = ik_solutions(arm, 0.0, homogeneous(tool_down(rng.uniform(-30, 30)), xyz))
        if len(sols):
            q = nearest(sols, np.array(REFERENCE_INVERTED if inverted else REFERENCE))
            if abs(math.sin(q[2])) > 0.3 and abs(math.sin(q[4])) > 0.5:
                return tuple(float(v) for v in rounded(q))
    raise RuntimeError("no comfortable configuration")


def rest_to_rest(duration: float, vmax: float, amax: float) -> float:
    """The longest distance [m] a cart covers from rest to rest in ``duration`` within the limits."""
    if duration >= 2 * vmax / amax:
        return vmax * (duration - vmax / amax)
    return amax * duration**2 / 4


def family_acceleration(rng, feasible: bool) -> Spec | None:
    """Constant arm joints, the cart carrying the flange through interior waypoints at speed.

    Linear-timed lines: the flange moves with the taught cart positions. Feasible: the
    witness is one trapezoidal speed profile over the whole program, from rest to rest,
    that passes the interior waypoints at its cruise speed; the limits are 5-30 % above
    its speed and acceleration, and stopping at an interior waypoint would not fit in them.
    Infeasible (``cart-limits``): two segments with average speeds v1, v2 and an acceleration
    limit below 2 |v1 - v2| / (D1 + D2): the speed at the waypoint between them would have to
    be both >= v1 - A D1 / 2 and <= v2 + A D2 / 2 (whatever the rule at the program's ends).
    """
    model, inverted = ARMS[int(rng.integers(len(ARMS)))]
    model = "ur10" if model == "ur3" else model
    arm_q = _constant_arm_config(rng, model, inverted)
    n_seg = int(rng.choice([2, 3]))
    x0 = 0.1
    if feasible:
        vc = rng.uniform(0.06, 0.12)
        ta = rng.uniform(0.8, 2.0)
        ac = vc / ta
        total = rng.uniform(8.0, 13.0)
        durations = np.diff(np.concatenate(([0.0], np.sort(rng.uniform(0.25, 0.75, n_seg - 1)), [1.0])) * total)
        durations = np.maximum(np.round(durations, 1), 2.5)
        total = float(durations.sum())
        cuts = np.concatenate(([0.0], np.cumsum(durations)))

        def trapezoid(t):
            t = np.asarray(t, float)
            up = np.clip(t, 0, ta)
            down = np.clip(t - (total - ta), 0, ta)
            return x0 + 0.5 * ac * up**2 + vc * np.clip(t - ta, 0, total - 2 * ta) + vc * down - 0.5 * ac * down**2

        q0 = np.round(trapezoid(cuts), DECIMALS)
        cart = through(cuts, q0, trapezoid)
        vmax, amax = vc * rng.uniform(1.05, 1.3), ac * rng.uniform(1.05, 1.3)
        length = float(q0[-1] - q0[0])
        if not any(d > rest_to_rest(float(t), vmax, amax) for d, t in zip(np.diff(q0), durations)):
            return None  # stopping at the waypoints would fit: not the case this family is about
        desc = (f"Feasible: one trapezoidal profile (cruise {vc:.4f} m/s, ramps {ta:.2f} s) carries the cart "
                "through the interior waypoints without stopping.")
    else:
        n_seg = 2
        durations = np.round(rng.uniform(3.0, 6.0, 2), 1)
        speeds = rng.uniform(0.02, 0.12, 2)
        if abs(speeds[0] - speeds[1]) < 0.04:
            return None
        q0 = np.round(x0 + np.concatenate(([0.0], np.cumsum(speeds * durations))), DECIMALS)
        speeds = np.diff(q0) / durations
        bound = 2 * abs(speeds[0] - speeds[1]) / durations.sum()
        amax = bound * rng.uniform(0.3, 0.8)
        vmax = 1.3 * float(speeds.max())
        cart = None
        length = float(q0[-1] - q0[0])
        desc = (f"Infeasible (cart-limits): average speeds {speeds[0]:.4f} and {speeds[1]:.4f} m/s need an "
                f"acceleration of at least {bound:.4f} m/s^2 across the waypoint; max_acceleration is "
                f"{amax:.4f}.")
    base = make_arm(model, *_mount(model, inverted)).forward(np.array([0.0, *arm_q]))
    wps = [WP("W0", float(q0[0]), arm=arm_q)]
    for j in range(n_seg):
        wps.append(WP(f"W{j + 1}", float(q0[j + 1]), arm=arm_q, move="line", duration=float(durations[j]),
                      timing="linear"))
    return Spec(
        name="", kind="acceleration", model=model, rail=(0.0, r3(x0 + length + 0.2)), radius=0.15, step=0.02,
        mount_xyz=_mount(model, inverted)[0], mount_rpy=_mount(model, inverted)[1],
        max_velocity=round(float(vmax), 5), max_acceleration=round(float(amax), 5), cart_law=cart,
        infeasible=not feasible, reason=None if feasible else "cart-limits",
        header=f"""
Tight acceleration through waypoints: a {model} {'hanging' if inverted else 'upright'} with constant arm
joints (flange {float(np.hypot(*base[:2, 3])):.3f} m from joint 1's axis), the cart carrying the flange
{length:.3f} m in {n_seg} linear-timed lines.
{desc}""",
        waypoints=wps)


def family_collinear(rng, feasible: bool) -> Spec | None:
    """Several collinear linear-timed lines at the same flange speed, no acceleration limit.

    The flange moves along one straight line at constant speed through 3-4 segments; the
    taught cart positions are not linear in time, so per-segment linear cart laws would jump
    in speed at every interior waypoint. Feasible: the witness is a C2 cubic spline through
    the taught cart positions (continuous speed). Infeasible (``cart-limits``): max_velocity
    below the average cart speed of one segment (mean value theorem).
    """
    model, inverted = ARMS[int(rng.integers(len(ARMS)))]
    near, far = REACH[model]
    arm = make_arm(model, *_mount(model, inverted))
    n_seg = int(rng.choice([3, 4]))
    speed = rng.uniform(0.02, 0.05)
    duration = float(rng.choice([3, 4, 5]))
    length = speed * duration * n_seg
    ang = rng.uniform(-np.pi, np.pi)
    direction = np.array([math.cos(ang), math.sin(ang), 0.0])
    mid_r = 0.5 * (near + far)
    centre = np.array([rng.uniform(0.6, 1.0) * mid_r, rng.uniform(-0.3, 0.3) * mid_r, _table_z(model, inverted)])
    c = 0.5
    start = centre - 0.5 * length * direction
    times = duration * np.arange(n_seg + 1)
    q0 = np.round(c + np.cumsum(np.concatenate(([0.0], rng.uniform(-0.06, 0.06, n_seg)))), DECIMALS)
    if np.max(np.abs(np.diff(q0) / duration)) < 0.005:
        return None
    spline = CubicSpline(times, q0, bc_type="natural")
    peak = float(np.max(np.abs(spline(np.linspace(0, times[-1], 400), 1))))
    yaw = float(rng.uniform(-40, 40))
    wps = []
    for j in range(n_seg + 1):
        xyz = tuple(float(v) for v in (start + direction * length * j / n_seg + np.array([c, 0, 0])))
        wp = WP(f"L{j}", float(q0[j]), xyz, tool_down(yaw))
        if j:
            wp.move, wp.duration, wp.timing = "line", duration, "linear"
        wps.append(wp)
    dist = float(np.min(np.hypot(*(np.array([w.xyz[:2] for w in wps]) - [[c, 0]]).T)))
    if dist < 0.2:
        return None
    if feasible:
        vmax = round(peak * rng.uniform(1.1, 1.5), 5) if rng.integers(2) else None
        desc = f"Feasible: a cubic spline through the taught cart positions (peak {peak:.4f} m/s)."
    else:
        need = float(np.max(np.abs(np.diff(q0))) / duration)
        vmax = round(need * rng.uniform(0.5, 0.9), 5)
        desc = f"Infeasible (cart-limits): one segment needs an average cart speed of {need:.4f} m/s."
    del arm
    return Spec(
        name="", kind="collinear", model=model, rail=(0.2, 0.8), radius=0.12, step=0.02,
        mount_xyz=_mount(model, inverted)[0], mount_rpy=_mount(model, inverted)[1],
        max_velocity=vmax, cart_law=spline, infeasible=not feasible,
        reason=None if feasible else "cart-limits", reference=REFERENCE_INVERTED if inverted else REFERENCE,
        header=f"""
Collinear linear timing: a {model} {'hanging' if inverted else 'upright'}, {n_seg} collinear linear-timed lines
at {speed:.4f} m/s, no max_acceleration; the taught cart positions are not linear in time.
{desc}""",
        waypoints=wps)


def family_coarse_arc(rng, feasible: bool) -> Spec | None:
    """An arc round joint 1's axis with a coarse planner.step whose apex falls between rows.

    The flange swings on a circle of radius rho centred on the axis (with the cart at c), from
    ahead of the axis to behind it over the side. The cart starts behind the flange and ends
    ahead of it, so it must change sides while the flange is out at the apex. Rows (an odd
    number of intervals) straddle the apex, and at every row the flange is within r_C + margin
    of the plane through the axis. Feasible: r_C + margin lies between the rows' largest
    distance and rho (witness: the cart crosses while the flange is out). Infeasible
    (``crossing``): r_C + margin > rho, the region spans the whole segment.
    """
    model, inverted = ARMS[int(rng.integers(len(ARMS)))]
    model = "ur5" if model == "ur3" else model
    rho = r3(rng.uniform(0.25, 0.4))
    theta0 = rng.uniform(0.25, 0.6)
    step = float(rng.choice([1.0, 1.2, 1.5, 1.8, 2.0]))
    n = int(rng.choice([3, 5, 7]))
    duration = round(step * (n - 0.5), 3)
    n = math.ceil(duration / step)
    if n % 2 == 0:
        return None
    timing_law = str(rng.choice(["linear", "quintic"]))
    s_rows = timing(timing_law, np.arange(n + 1) / n)
    angles = theta0 + (np.pi - 2 * theta0) * s_rows
    row_max = float(np.max(rho * np.sin(angles)))
    if rho - row_max < 0.012:
        return None
    if feasible:
        need = r3(rng.uniform(row_max + 0.003, rho - 0.006))
    else:
        need = r3(rng.uniform(rho + 0.004, rho + 0.03))
    margin = float(rng.choice([0.0, 0.01]))
    radius = r3(need - margin)
    c = 0.6
    e = r3(rng.uniform(0.06, 0.15))
    side = 1 if rng.integers(2) else -1
    z = _table_z(model, inverted)
    arm = make_arm(model, *_mount(model, inverted))
    ax = arm.axis_xy

    def point(th):
        return (float(c + ax[0] + rho * math.cos(th)), float(ax[1] + side * rho * math.sin(th)), z)

    yaw = float(rng.uniform(-30, 30))
    a, via, b = point(theta0), point(math.pi / 2), point(math.pi - theta0)
    t_apex = duration / 2

    # the cart crosses while the flange is out (beyond r_C + margin from the plane through the axis)
    out_angle = float(np.arcsin(min(need, rho - 0.004) / rho))
    s_in = max(0.0, (out_angle - theta0) / (np.pi - 2 * theta0))
    ts = np.linspace(0, duration, 20001)
    ss = timing(timing_law, ts / duration)
    t_in, t_out = float(np.interp(s_in, ss, ts)), float(np.interp(1 - s_in, ss, ts))
    pad = 0.2 * (t_out - t_in)

    def cart(t):
        return (c - e) + 2 * e * smooth_step(t, t_in + pad, t_out - pad)

    return Spec(
        name="", kind="coarse-arc", model=model, rail=(r3(c - e - 0.05), r3(c + e + 0.05)), radius=radius,
        margin=margin, step=step, mount_xyz=_mount(model, inverted)[0], mount_rpy=_mount(model, inverted)[1],
        cart_law=cart, infeasible=not feasible, reason=None if feasible else "crossing",
        reference=REFERENCE_INVERTED if inverted else REFERENCE,
        header=f"""
Coarse steps on an arc: a {model} {'hanging' if inverted else 'upright'}, the flange on a circle of radius {rho}
m round joint 1's axis, planner.step {step} s with the apex (t = {t_apex:g} s) between rows; the rows come
{row_max:.4f} m from the plane through the axis at most. r_C + margin = {need:.4f} m.
{'Feasible: the cart changes sides while the flange is out at the apex.' if feasible else
 'Infeasible (crossing): the region spans the whole segment.'}""",
        waypoints=[WP("A", c - e, a, tool_down(yaw)),
                   WP("B", c + e, b, tool_down(yaw + side * 90), move="arc", via=via, duration=duration,
                      timing=timing_law)],
        extra={"rho": rho, "row_max": row_max})


def family_half_turn(rng, feasible: bool) -> Spec | None:
    """A rotation of exactly pi about the tool axis, taught along one of the two equal geodesics.

    Pure (the flange's position fixed, only wrist 3 turns by +-pi) or with a short line and
    the cart moving. Feasible: either sense, the taught wrist 3 at start + pi or - pi.
    Infeasible (``winding``): a rotation of pi - eps taught the long way round (only the short
    geodesic is the motion law), or a half turn with joint 1 taught a full turn off.
    """
    model, inverted = ARMS[int(rng.integers(len(ARMS)))]
    arm_q = list(_constant_arm_config(rng, model, inverted))
    sense = 1 if rng.integers(2) else -1
    arm_q[5] = float(round(-sense * rng.uniform(0.0, 1.5), DECIMALS))
    pure = bool(rng.integers(2))
    c = r3(rng.uniform(0.4, 0.6))
    arm = make_arm(model, *_mount(model, inverted))
    start = arm.forward(np.array([c, *arm_q]))
    duration = float(rng.choice([2, 3, 5, 8]))
    wps = [WP("H0", c, arm=tuple(arm_q))]
    variant = "exact" if feasible else str(rng.choice(["short", "joint1"]))
    angle = math.pi if variant != "short" else math.pi - rng.uniform(0.05, 0.4)
    tool_turn = Rotation.from_rotvec([0, 0, sense * angle]).as_matrix()
    if pure:
        end_arm = list(arm_q)
        end_arm[5] += sense * angle if variant != "short" else -sense * (2 * math.pi - angle)
        end = WP("H1", c, arm=tuple(end_arm), move="line", duration=duration, timing="quintic")
    else:
        d = rng.uniform(-0.05, 0.05, 2)
        xyz = tuple(float(v) for v in start[:3, 3] + np.array([d[0] + 0.03, d[1], 0.0]))
        end = WP("H1", r3(c + 0.03), xyz, start[:3, :3] @ tool_turn, move="line", duration=duration,
                 timing="quintic", turn=sense if variant != "short" else None)
        if variant == "short":
            end.shift = (0, 0, 0, 0, 0, -sense * TWO_PI)
    if variant == "joint1":
        q1 = arm_q[0]
        end.shift = (-TWO_PI if q1 > 0 else TWO_PI, 0, 0, 0, 0, 0)
    wps.append(end)
    desc = {"exact": f"Feasible: taught along the {'+' if sense > 0 else '-'}pi sense.",
            "short": f"Infeasible (winding): a rotation of {angle:.4f} rad taught the long way round.",
            "joint1": "Infeasible (winding): an exact half turn with joint 1 taught a full turn off."}[variant]
    return Spec(
        name="", kind="half-turn", model=model, rail=(0.2, 0.8), radius=0.12, step=0.02,
        mount_xyz=_mount(model, inverted)[0], mount_rpy=_mount(model, inverted)[1],
        cart_law=(lambda t: c + 0.03 * timing("quintic", np.asarray(t) / duration)) if not pure else
        (lambda t: np.full(np.shape(t), c)),
        infeasible=not feasible, reason=None if feasible else "winding", exact=True,
        reference=REFERENCE_INVERTED if inverted else REFERENCE,
        header=f"""
Half turn: a {model} {'hanging' if inverted else 'upright'} turns the tool by {'exactly pi' if variant != 'short'
 else f'{angle:.4f} rad'} about its axis {'in place' if pure else 'along a short line'}.
Joints are written with every digit so that the rotation is exactly pi.
{desc}""",
        waypoints=wps)


def family_margin(rng, feasible: bool) -> Spec | None:
    """A middle waypoint between r_C and r_C + margin from joint 1's axis (or just beyond).

    The flange approaches the middle waypoint B along lines that move away from the axis, and
    the cart stays put, so B is the closest point. Feasible: B beyond r_C + margin (witness:
    the cart held). Infeasible (``end-inside`` of segment 1): r_C < |B| < r_C + margin. The
    largest r_C that passes with the margin unchanged is |B| - margin (``extra``).
    """
    model, inverted = ARMS[int(rng.integers(len(ARMS)))]
    arm = make_arm(model, *_mount(model, inverted))
    ax = arm.axis_xy
    radius = r3(rng.uniform(0.12, 0.22))
    margin = r3(rng.uniform(0.01, 0.05))
    if feasible:
        d_b = r3(rng.uniform(radius + margin + 0.005, radius + margin + 0.03))
    else:
        d_b = r3(rng.uniform(radius + 0.002, radius + margin - 0.002))
    c = r3(rng.uniform(0.4, 0.6))
    beta = rng.uniform(-1.0, 1.0)
    z = _table_z(model, inverted)
    o = np.array([c + ax[0], ax[1]])
    bxy = o + d_b * np.array([math.cos(beta), math.sin(beta)])
    out = []
    for _ in range(2):
        gamma = beta + rng.uniform(-0.9, 0.9)
        length = rng.uniform(0.12, 0.25)
        out.append(bxy + length * np.array([math.cos(gamma), math.sin(gamma)]))
    yaw = float(rng.uniform(-30, 30))
    wps = [WP("A", c, (*out[0], z), tool_down(yaw)),
           WP("B", c, (*bxy, z), tool_down(yaw), move="line", duration=float(rng.choice([4, 6, 8])),
              timing=str(rng.choice(["quintic", "linear"]))),
           WP("C", c, (*out[1], z), tool_down(yaw), move="line", duration=float(rng.choice([4, 6, 8])))]
    return Spec(
        name="", kind="margin", model=model, rail=(0.2, 0.8), radius=radius, margin=margin, step=0.02,
        mount_xyz=_mount(model, inverted)[0], mount_rpy=_mount(model, inverted)[1],
        cart_law=lambda t: np.full(np.shape(t), c), infeasible=not feasible,
        reason=None if feasible else "end-inside", reference=REFERENCE_INVERTED if inverted else REFERENCE,
        header=f"""
Margin: a {model} {'hanging' if inverted else 'upright'}, radius {radius}, margin {margin}; waypoint B is
{d_b} m from joint 1's axis, the closest point of the path.
{'Feasible: B is beyond r_C + margin.' if feasible else
 'Infeasible (end-inside): B is between r_C and r_C + margin.'} The largest r_C that passes with this margin
is {d_b - margin:.4f} m.""",
        waypoints=wps, extra={"max_radius": round(d_b - margin, 6)})


def _band_config(rng, model: str, inverted: bool, which: str, band: float, slack: float):
    """Arm joints near the wrist (q5) or elbow (q3) band: |q| = band + slack, the rest comfortable."""
    arm = make_arm(model, *_mount(model, inverted))
    for _ in range(200):
        q = np.array([rng.uniform(-1.5, 1.5) + (math.pi if inverted and rng.integers(2) else 0.0),
                      rng.uniform(-2.0, -1.0), rng.choice([-1, 1]) * rng.uniform(0.9, 2.0),
                      rng.uniform(-2.5, 0.5), rng.choice([-1, 1]) * rng.uniform(0.8, 2.2), rng.uniform(-2.0, 2.0)])
        if which == "wrist":
            q[4] = rng.choice([-1, 1]) * (band + slack)
        else:  # the arm stretched out near the horizontal
            q[2] = rng.choice([-1, 1]) * (band + slack)
            q[1] = rng.uniform(-0.5, 0.2) - (math.pi if rng.integers(2) else 0.0)
        q = rounded(q)
        pose = arm.forward(np.array([0.5, *q]))
        rho = float(np.hypot(*(pose[:2, 3] - arm.axis_xy - [0.5, 0])))
        height = pose[2, 3] - arm.mount[2, 3]
        if rho < 0.22 or abs(height) > 0.5 * sum(REACH[model]):
            continue
        return tuple(float(v) for v in q)
    return None


def _band_family(rng, feasible: bool, which: str) -> Spec | None:
    index = int(rng.integers(len(ARMS)))
    model, inverted = ARMS[index]
    band = r3(rng.uniform(0.06, 0.25))
    name = "wrist" if which == "wrist" else "elbow"
    c = 0.45
    variant = "follow" if feasible else str(rng.choice(["taught", "across" if which == "wrist" else "beyond"]))
    if variant == "taught":
        q = _band_config(rng, model, inverted, which, band, -rng.uniform(0.01, 0.04))
    else:
        q = _band_config(rng, model, inverted, which, band, rng.uniform(0.01, 0.04))
    if q is None:
        return None
    arm = make_arm(model, *_mount(model, inverted))
    duration = float(rng.choice([4, 6, 8]))
    if variant in ("follow", "taught"):
        delta = r3(rng.choice([-1, 1]) * rng.uniform(0.2, 0.4))
        q0b = r3(c + delta)

        def cart(t):
            return c + delta * timing("quintic", np.asarray(t, float) / duration)

        wps = [WP("A", c, arm=q), WP("B", q0b, arm=q, move="line", duration=duration, timing="quintic")]
        rail = (r3(min(c, q0b) - 0.1), r3(max(c, q0b) + 0.1))
        desc = ("Feasible: the cart follows the flange (its quintic timing), so the arm holds its taught "
                "configuration; a linear cart law would lag and lead it by up to 14 % of the stroke."
                if variant == "follow" else f"Infeasible ({name}): the taught configuration is inside the band.")
    elif variant == "beyond":
        # the flange reaches out sideways (away from the rail) so far that no cart position relieves the elbow
        band = r3(rng.uniform(0.25, 0.4))
        q = _band_config(rng, model, inverted, which, band, rng.uniform(0.25, 0.5))
        if q is None:
            return None
        pose = arm.forward(np.array([c, *q]))
        branch = arm.branch_of(np.array([c, *q]))
        out = np.array([0.0, 1.0 if pose[1, 3] >= arm.axis_xy[1] else -1.0, 0.0])
        xs = np.linspace(c - 0.6, c + 0.6, 601)
        reach = None
        for length in np.arange(0.01, 0.6, 0.005):
            v = pose.copy()
            v[:3, 3] += length * out
            sol = arm.solve(np.repeat(v[None], len(xs), 0), xs, branch)
            if not sol.exists.any():
                break
            if sol.sin3[sol.exists].max() < math.sin(band) - 0.01:
                if np.count_nonzero(sol.exists) * (xs[1] - xs[0]) >= 0.04:  # a wide reachable interval
                    reach = length
                break
        if reach is None:
            return None
        via = tuple(float(v) for v in pose[:3, 3] + reach * out + np.array([0.025, 0.0, 0.0]))
        q0b = r3(c + 0.05)
        wps = [WP("A", c, arm=q), WP("B", q0b, arm=q, move="arc", via=via, duration=duration, timing="quintic")]
        rail = (r3(c - 0.6), r3(c + 0.6))
        cart = None
        desc = (f"Infeasible ({name}): the arc reaches {reach:.3f} m out from the rail's side, where every cart "
                "position puts the elbow inside the band (or out of reach).")
    else:
        # the flange fixed, the cart moving past the band: any law must cross it
        pose = arm.forward(np.array([c, *q]))
        direction = 1 if rng.integers(2) else -1
        xs = c + direction * np.linspace(0.0, 0.6, 1201)
        sol = arm.solve(np.repeat(pose[None], len(xs), 0), xs, arm.branch_of(np.array([c, *q])))
        value = sol.sin5 if which == "wrist" else sol.sin3
        clear = np.hypot(pose[0, 3] - xs - arm.axis_xy[0], pose[1, 3] - arm.axis_xy[1]) > 0.17
        inside = sol.exists & (value < math.sin(band) - 0.01)
        if not inside.any():
            return None
        first = int(np.flatnonzero(inside)[0])
        last = int(np.flatnonzero(inside)[-1])
        if not inside[first:last + 1].all():
            return None
        after = sol.exists[last + 1:] & (value[last + 1:] > math.sin(band) + 0.02)
        if not after.any():
            return None
        beyond = last + 1 + int(np.argmax(after))
        if not (sol.exists[:beyond + 1].all() and clear[:beyond + 1].all()):
            return None
        q0b = r3(xs[beyond])
        rail = (r3(min(c, q0b) - 0.1), r3(max(c, q0b) + 0.1))
        cart = None
        end = WP("B", q0b, tuple(pose[:3, 3]), pose[:3, :3], move="line", duration=duration, timing="quintic")
        wps = [WP("A", c, arm=q), end]
        band_lo, band_hi = sorted((float(xs[first]), float(xs[last])))
        desc = (f"Infeasible ({name}): the flange stays put while the cart goes from {c} to {q0b} m; between "
                f"{band_lo:.3f} and {band_hi:.3f} m the arm is inside the band.")
    return Spec(
        name="", kind=name, model=model, rail=rail, radius=0.12, step=0.02,
        mount_xyz=_mount(model, inverted)[0], mount_rpy=_mount(model, inverted)[1],
        wrist=band if which == "wrist" else None, elbow=band if which == "elbow" else None,
        cart_law=cart, infeasible=not feasible, reason=None if feasible else name,
        header=f"""
{name.capitalize()} band: a {model} {'hanging' if inverted else 'upright'} with singularity.{name} = {band} rad
(|sin q{5 if which == 'wrist' else 3}| >= sin({band})).
{desc}""",
        waypoints=wps)


def family_wrist(rng, feasible: bool) -> Spec | None:
    """The wrist band (|sin q5| >= sin(wrist)) on every arm, upright and hanging.

    Feasible: the arm is taught just outside the band (|q5| = wrist + 0.01 to 0.04 rad) at two
    cart positions a stroke apart, the flange carried along x with quintic timing; the cart
    following the flange keeps the arm still (a cart moved linearly would enter the band:
    the cart moves q5 through joint 1 with a near-horizontal tool). Infeasible (``wrist``):
    the taught configuration inside the band, or the flange held while the cart is taught on
    the other side of the band (every cart law crosses it).
    """
    return _band_family(rng, feasible, "wrist")


def family_elbow(rng, feasible: bool) -> Spec | None:
    """The elbow band (|sin q3| >= sin(elbow)) on every arm, upright and hanging.

    As :func:`family_wrist`, with q3 (the arm near full stretch: the cart changes the
    shoulder-to-wrist distance); the second infeasible case is an arc reaching out sideways,
    away from the rail, so far that every cart position leaves the elbow inside the band.
    """
    return _band_family(rng, feasible, "elbow")


FAMILIES = {"reach": family_reach, "acceleration": family_acceleration, "collinear": family_collinear,
            "coarse-arc": family_coarse_arc, "half-turn": family_half_turn, "margin": family_margin,
            "wrist": family_wrist, "elbow": family_elbow}
#: Draws per program before a family gives up.
ATTEMPTS = 60


def generate(kind: str, index: int, seed: int = 0) -> Generated:
    """Program ``index`` of family ``kind``: feasible for even indices, infeasible for odd ones."""
    feasible = index % 2 == 0
    rng = np.random.default_rng([seed, KINDS.index(kind), index])
    family = FAMILIES[kind]
    for attempt in range(ATTEMPTS):
        spec = family(rng, feasible)
        if spec is None:
            continue
        spec = replace(spec, name=f"{kind}-{index:03d}")
        spec.header = spec.header.strip() + f"\nkind {kind}, index {index}, seed {seed}, draw {attempt}."
        try:
            text = build(spec, note="Generated by tools/generate_programs.py families (seeded).")
        except AssertionError:
            continue
        if feasible:
            verdict = witness_check(spec, text)
            if not verdict.ok:
                continue
        return Generated(spec.name, kind, text, feasible, spec.reason, dict(spec.extra))
    raise RuntimeError(f"{kind} {index}: no clean program in {ATTEMPTS} draws")


def generate_all(per_kind: int, seed: int = 0, kinds=KINDS) -> list[Generated]:
    return [generate(kind, i, seed) for kind in kinds for i in range(per_kind)]


# -- the six held-out classes of the whole-program issue, one small named program each ----------


def issue11_specs() -> list[Spec]:
    """One program per class of what held-out programs found (tests/data/issue11/)."""
    out = []
    d4 = 0.11235
    c = 0.45

    def dodge(t, duration=10.0, depth=0.06):
        return c - depth * np.sin(np.pi * np.clip(np.asarray(t, float) / duration, 0, 1)) ** 2

    out.append(Spec(
        name="reach_hole", kind="issue11", model="ur3", rail=(0.2, 0.7), radius=0.08, step=0.02,
        max_velocity=0.05, cart_law=dodge,
        header=f"""
Reach is not ignored: a UR3 arc with r_C = 0.08 m, below the arm's inner reach hole (d4 = {d4} m round
joint 1's axis). With the cart held at {c} m the arc passes 0.09 m from the axis, outside the cylinder but
where the arm cannot be; a cart law that backs away by 6 cm keeps the wrist beyond 0.13 m, within
max_velocity 0.05 m/s.""",
        waypoints=[WP("A", c, (c + 0.24, -0.16, 0.15), tool_down(10)),
                   WP("B", c, (c + 0.24, 0.16, 0.15), tool_down(-10), move="arc", via=(c + 0.09, 0.0, 0.15),
                      duration=10, timing="quintic")]))
    arm_q = (-0.3, -1.6, 1.6, -1.57, -1.57, 0.0)
    total, vc = 10.0, 0.115
    ta = total - 1.0 / vc
    ac = vc / ta

    def trapezoid(t):
        t = np.asarray(t, float)
        up, down = np.clip(t, 0, ta), np.clip(t - (total - ta), 0, ta)
        return 0.1 + 0.5 * ac * up**2 + vc * np.clip(t - ta, 0, total - 2 * ta) + vc * down - 0.5 * ac * down**2

    out.append(Spec(
        name="no_forced_stop", kind="issue11", model="ur10", rail=(0.0, 1.2), radius=0.2, step=0.02,
        max_velocity=0.115, max_acceleration=0.1, cart_law=through([0, 5, 10], [0.1, 0.6, 1.1], trapezoid),
        header=f"""
No forced stop: a UR10 with constant arm joints, the cart carrying the flange 0.1 -> 0.6 -> 1.1 m in two
linear-timed 5 s lines, max_velocity 0.115 m/s, max_acceleration 0.1 m/s^2. Stopping at the middle waypoint
does not fit in 5 s; one speed profile from rest to rest (cruise 0.115 m/s, ramps {ta:.3f} s at
{ac:.4f} m/s^2) passes it at speed.""",
        waypoints=[WP("S0", 0.1, arm=arm_q), WP("S1", 0.6, arm=arm_q, move="line", duration=5, timing="linear"),
                   WP("S2", 1.1, arm=arm_q, move="line", duration=5, timing="linear")]))
    cuts, q0s = [0.0, 4.0, 8.0, 12.0], [0.3, 0.5, 0.55, 0.8]
    out.append(Spec(
        name="no_speed_jumps", kind="issue11", model="ur10", rail=(0.1, 1.0), radius=0.2, step=0.02,
        cart_law=CubicSpline(cuts, q0s, bc_type="natural"),
        header="""
No speed jumps: a UR10 draws three collinear linear-timed lines at the same flange speed (0.05 m/s along y),
with no acceleration limit. The taught cart positions are not linear in time (0.05, 0.0125, 0.0625 m/s
between them): per-segment laws would jump in speed at both interior waypoints; a spline through them does
not.""",
        waypoints=[WP("L0", 0.3, (0.3 + 0.7, -0.3, 0.3), tool_down(0))] + [
            WP(f"L{j}", q0s[j], (q0s[0] + 0.7, -0.3 + 0.2 * j, 0.3), tool_down(0), move="line", duration=4,
               timing="linear") for j in (1, 2, 3)]))
    rho, theta0, e, cc = 0.3, 0.1, 0.1, 0.6
    dur = 4.5

    def apex(th):
        return (cc + rho * math.cos(th), rho * math.sin(th), 0.3)

    out.append(Spec(
        name="apex_between_rows", kind="issue11", model="ur10", rail=(0.4, 0.8), radius=0.28, step=1.8,
        cart_law=lambda t: (cc - e) + 2 * e * np.asarray(t, float) / dur,
        header=f"""
Between samples: a UR10 arc on a circle of radius {rho} m round joint 1's axis, planner.step 1.8 s (three
rows over 4.5 s), its apex between rows. At every row the flange is within 0.264 m of the plane through the
axis, so the rows alone would call the segment a crossing at r_C = 0.28 m; at the apex it is 0.3 m out, and
the cart, moving at constant speed, changes sides there. max_radius is 0.3.""",
        waypoints=[WP("A", cc - e, apex(theta0), tool_down(0)),
                   WP("B", cc + e, apex(math.pi - theta0), tool_down(90), move="arc", via=apex(math.pi / 2),
                      duration=dur, timing="linear")]))
    hq = (-0.4, -1.7, 1.9, -1.77, -1.5708, 0.0)
    out.append(Spec(
        name="exact_half_turn", kind="issue11", model="ur5", rail=(0.2, 0.8), radius=0.12, step=0.02,
        exact=True, cart_law=lambda t: np.full(np.shape(t), 0.5),
        header="""
An exact half turn: a UR5 turns its tool by exactly pi about the tool axis in place, taught with wrist_3
going from 0 to -pi. Both geodesics are equally short; the taught joints say which one is meant. Joints are
written with every digit so that the rotation is exactly pi.""",
        waypoints=[WP("H0", 0.5, arm=hq),
                   WP("H1", 0.5, arm=(*hq[:5], -math.pi), move="line", duration=4, timing="quintic")]))
    out.append(Spec(
        name="margin_waypoint", kind="issue11", model="ur10", rail=(0.2, 0.8), radius=0.2, margin=0.03,
        step=0.02, infeasible=True, reason="end-inside", cart_law=lambda t: np.full(np.shape(t), 0.5),
        header="""
Margin and hints: radius 0.2 m, margin 0.03 m, and waypoint B 0.215 m from joint 1's axis (between r_C and
r_C + margin): end-inside. The largest singularity.radius that passes with the margin unchanged is
0.185 m.""",
        waypoints=[WP("A", 0.5, (0.5 + 0.215 * math.cos(0.3) + 0.2, 0.215 * math.sin(0.3) + 0.05, 0.3), tool_down(0)),
                   WP("B", 0.5, (0.5 + 0.215 * math.cos(0.3), 0.215 * math.sin(0.3), 0.3), tool_down(0),
                      move="line", duration=5),
                   WP("C", 0.5, (0.5 + 0.215 * math.cos(0.3) + 0.15, 0.215 * math.sin(0.3) - 0.1, 0.3),
                      tool_down(0), move="line", duration=5)],
        extra={"max_radius": 0.185}))
    return out


#: Second programs of two of the classes, drawn from the families: (file stem, kind, index). Both hang the
#: arm from its mount, where the six above stand it upright.
ISSUE11_VARIANTS = (("reach_hole_hanging", "reach", 0), ("no_forced_stop_hanging", "acceleration", 0))


def write_issue11(folder: Path) -> int:
    folder.mkdir(parents=True, exist_ok=True)
    for spec in issue11_specs():
        text = build(spec, note="Generated by tools/generate_programs.py issue11.")
        if not spec.infeasible:
            assert witness_check(spec, text).ok, spec.name
        (folder / f"{spec.name}.yaml").write_text(text)
        print(f"wrote {folder / spec.name}.yaml")
    for stem, kind, index in ISSUE11_VARIANTS:
        program = generate(kind, index)
        assert program.feasible, stem
        (folder / f"{stem}.yaml").write_text(program.text)
        print(f"wrote {folder / stem}.yaml ({kind} {index})")
    return 0


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("programs", help="rebuild programs/ from the specs")
    p.add_argument("names", nargs="*")
    f = sub.add_parser("families", help="write seeded families of programs")
    f.add_argument("out", type=Path)
    f.add_argument("--per-kind", type=int, default=100)
    f.add_argument("--seed", type=int, default=0)
    f.add_argument("--kind", action="append", choices=KINDS)
    i = sub.add_parser("issue11", help="write the six held-out classes' programs")
    i.add_argument("out", type=Path, nargs="?", default=ROOT / "tests" / "data" / "issue11")
    args = parser.parse_args(argv)
    if args.command == "programs":
        return write_examples(args.names)
    if args.command == "issue11":
        return write_issue11(args.out)
    args.out.mkdir(parents=True, exist_ok=True)
    for kind in args.kind or KINDS:
        for i in range(args.per_kind):
            g = generate(kind, i, args.seed)
            g.write(args.out)
        print(f"{kind}: {args.per_kind} programs written to {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
