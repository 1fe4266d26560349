"""The HTML report of a plan: one self-contained page (no network) that shows the plan.

Sections: the program at a glance (robot, mount, tcp, rail, bands; per segment the verdict,
reason, hints and warnings of ``check``), the 3-D replay (:mod:`.replay`), then per segment
the paper-style figures (:mod:`.plots`) embedded as PNG data URIs: the region in (t, x_C)
with the corridor and the cart law, the clearance (and wrist/elbow measures) against their
bounds, and the joint speeds against their limits.

An infeasible segment has no cart law: it is shown with the cart linear in time between its
taught positions and the arm's inverse kinematics along it (:func:`shown_rows`), marked as
shown only, and the replay opens at the first failing instant.
"""

from __future__ import annotations

import base64
import html
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from .. import __version__
from ..plan import Plan, SegmentPlan
from ..threshold import quote
from ..verify import Bounds

if TYPE_CHECKING:
    from ..check import ProgramCheck, SegmentCheck

#: Marker of the page, for tools that look for it.
GENERATOR = f"cobotplan {__version__}"


@dataclass(frozen=True)
class SegmentView:
    """What the report shows of one segment.

    Attributes:
        plan: The segment's plan with the report's method.
        check: ``check``'s verdict on it (hints, warnings), or None.
        rows: Rows (n+1, axes + 6) drawn and replayed: the plan's, or, when it has none, the
            cart linear in time with the arm's IK (may hold NaN where the IK has no solution).
        shown_only: True when ``rows`` are not the plan's (the segment has no usable law).
        failing: The failing instant [s], or None for a segment that is fine.
    """

    plan: SegmentPlan
    check: SegmentCheck | None
    rows: np.ndarray
    shown_only: bool
    failing: float | None

    @property
    def ok(self) -> bool:
        return self.plan.ok and (self.check is None or self.check.feasible)


def shown_rows(plan: Plan, seg: SegmentPlan) -> np.ndarray:
    """Rows (n+1, axes + 6) that show a segment without a usable law: every cart axis linear in
    time between its taught positions, the arm by inverse kinematics on the shifted poses."""
    from ..cart.linear import segment_law
    from ..ik import base_targets, solve

    m = seg.motion
    cart = segment_law(seg.problem).positions
    ik = solve(plan.robot, base_targets(plan.robot, m.positions, m.rotations, cart), m.arm_start)
    return np.column_stack([cart, ik.joints])


def failing_instant(plan: Plan, seg: SegmentPlan, rows: np.ndarray | None) -> float | None:
    """When the segment fails [s]: the verdict's time, else the worst row for the reason
    (least clearance, fastest joint), else its start; None when it does not fail."""
    finding = seg.finding
    if finding is None:
        return None
    reason = finding.reason.value
    m = seg.motion
    if finding.time is not None:
        return float(finding.time)
    if reason == "start-inside":
        return float(m.t0)
    if reason == "end-inside":
        return float(m.t1)
    if rows is None or not np.isfinite(rows).any():
        return float(m.t0)
    finite = np.all(np.isfinite(rows), axis=1)
    k = plan.robot.axes
    if reason in ("joint-limits", "cart-limits") and len(rows) > 1:
        speeds = np.abs(np.diff(rows, axis=0)) / np.diff(m.times)[:, None]
        ratio = np.nan_to_num(speeds[:, k:] / plan.robot.velocity_limit, nan=0.0)
        limits = np.array([v if v else np.inf for v in Bounds.of(plan.program).velocity_limits], dtype=float)
        if reason == "cart-limits" and np.isfinite(limits).any():
            ratio = np.nan_to_num(speeds[:, :k] / limits, nan=0.0)
        return float(m.times[int(np.argmax(ratio.max(axis=1)))])
    if reason == "unreachable" and not finite.all():
        return float(m.times[int(np.argmin(finite))])
    cart = rows[:, 0] if k == 1 else rows[:, :k]
    clear = plan.robot.clearance(m.positions, cart)  # the taught path against the cart
    return float(m.times[int(np.nanargmin(clear))])


def segment_views(plan: Plan, checked: ProgramCheck | None = None) -> list[SegmentView]:
    """One :class:`SegmentView` per segment of ``plan`` (``checked``: a ``ProgramCheck``)."""
    checks = {s.index: s for s in checked.segments} if checked is not None and checked.valid else {}
    out = []
    for seg in plan.segments:
        rows = seg.joints
        shown = rows is None
        if rows is None:
            rows = shown_rows(plan, seg)
        out.append(SegmentView(seg, checks.get(seg.motion.index), rows, shown, failing_instant(plan, seg, rows)))
    return out


# -- page ---------------------------------------------------------------------------------


def _e(value) -> str:
    return html.escape(str(value))


def _num(value, spec: str = ".4g") -> str:
    return "-" if value is None or (isinstance(value, float) and not math.isfinite(value)) else format(value, spec)


def _png(fig, alt: str) -> str:
    from .plots import png_bytes

    data = base64.b64encode(png_bytes(fig)).decode("ascii")
    return f'<img class="figure" alt="{_e(alt)}" src="data:image/png;base64,{data}">'


def _placement(units, part) -> str:
    """A mount or TCP (xyz, rpy) as the program writes it: ``'xyz [0, 0, 150] mm, rpy [0, 0, 0] deg'``."""
    return f"xyz {units.show_list(part.xyz, 'length', '.4g')}, rpy {units.show_list(part.rpy, 'angle', '.4g')}"


def _glance(plan: Plan) -> str:
    program, robot = plan.program, plan.robot
    spec, cart, sing, units = program.robot, program.cart, program.singularity, program.units
    rows = [("robot", f"{robot.name} (flange {spec.flange}, {len(robot.joint_names)} joints)"),
            ("mount", _placement(units, spec.mount))]
    tcp = getattr(spec, "tcp", None)
    if tcp is not None:
        rows.append(("tcp", _placement(units, tcp)))
    bounds = Bounds.of(program)
    for name, axis, travel, v, a in zip(robot.cart_names, cart.axes, bounds.travel, bounds.velocity_limits,
                                        bounds.acceleration_limits):
        limits = [f"max velocity {units.show(v, 'velocity')}" if v else "no speed limit",
                  f"max acceleration {units.show(a, 'acceleration')}" if a else "no acceleration limit"]
        if len(robot.cart_names) == 1:
            rows.append(("rail", f"{units.show_list(travel, 'length', '.4g')} along x; {', '.join(limits)}"))
        else:  # one row per axis, named as the CSV's columns
            rows.append((name, f"travel {units.show_list(travel, 'length', '.4g')} along world {axis}; "
                         f"{', '.join(limits)}"))
    bands = [f"r_C {units.show(sing.radius, 'length')}, margin {units.show(sing.margin, 'length')} "
             f"(kept: {units.show(bounds.clearance, 'length')})"]
    for name in ("wrist", "elbow"):
        value = getattr(sing, name, None)
        if value:
            bands.append(f"{name} {units.show(value, 'angle')}")
    rows.append(("bands", "; ".join(bands)))
    rows.append(("planner", f"method {plan.method}, step {program.planner.step:.6g} s, "
                 f"{len(plan.segments)} segment{'s' if len(plan.segments) != 1 else ''}, "
                 f"{program.times[-1]:g} s"))
    body = "".join(f"<tr><th>{_e(k)}</th><td>{_e(v)}</td></tr>" for k, v in rows)
    return f'<table class="glance">{body}</table>'


def _status(view: SegmentView, method: str) -> tuple[str, str]:
    """(css class, text) of a segment's verdict."""
    seg, check = view.plan, view.check
    if check is not None and not check.feasible:
        return "bad", f"infeasible: {check.reason}"
    if not seg.ok:
        return "bad", f"{method} failed: {seg.reason}"
    return "good", "feasible"


def _notes(view: SegmentView) -> list[tuple[str, str]]:
    """(kind, text) lines: the reason's detail, the plan's failures, hints, warnings."""
    out = []
    check = view.check
    if check is not None and check.detail and not check.feasible:
        out.append(("reason", check.detail))
    for finding in view.plan.findings:
        if check is None or finding.message != check.detail:
            out.append(("reason", finding.message))
    if check is not None:
        out += [("hint", h) for h in check.hints] + [("warning", w) for w in check.warnings]
    return out


def _segment_table(plan: Plan, views: Sequence[SegmentView]) -> str:
    head = ("<tr><th>seg</th><th>from &rarr; to</th><th>move</th><th>duration s</th><th>verdict</th>"
            "<th>reason, hints and warnings</th></tr>")
    body = []
    for v in views:
        m = v.plan.motion
        cls, text = _status(v, plan.method)
        notes = "".join(f'<li class="{k}"><b>{k}:</b> {_e(t)}</li>' for k, t in _notes(v))
        move = plan.program.waypoints[m.index].move or "-"
        body.append(f'<tr><td><a href="#segment-{m.index}">{m.index}</a></td><td>{_e(m.start_name)} &rarr; '
                    f'{_e(m.end_name)}</td><td>{_e(move)}</td><td>{m.duration:g}</td>'
                    f'<td class="{cls}">{_e(text)}</td><td>{f"<ul>{notes}</ul>" if notes else "-"}</td></tr>')
    return f'<table class="segments">{head}{"".join(body)}</table>'


def _segment_section(plan: Plan, view: SegmentView, replay_id: str) -> str:
    from ..check import NEAR_SINGULAR_SIN
    from .plots import segment_clearance_figure, segment_region_figure, segment_speed_figure

    seg, m = view.plan, view.plan.motion
    cls, text = _status(view, plan.method)
    sing = plan.program.singularity
    bands = (float(getattr(sing, "wrist", 0.0) or 0.0), float(getattr(sing, "elbow", 0.0) or 0.0))
    k = plan.robot.axes
    cart = (view.rows[:, 0] if k == 1 else view.rows[:, :k]) if view.shown_only else None
    figures = [
        _png(segment_region_figure(plan, seg, cart, view.failing), f"{seg.label}: region and cart law"),
        _png(segment_clearance_figure(plan, seg, view.rows, view.failing, bands, NEAR_SINGULAR_SIN),
             f"{seg.label}: clearance"),
        _png(segment_speed_figure(plan, seg, view.rows, view.failing), f"{seg.label}: joint speeds"),
    ]
    at = view.failing if view.failing is not None else m.t0
    units = plan.program.units
    facts = [f"{m.t0:g} s &rarr; {m.t1:g} s", f"{len(m.times)} samples"]
    if seg.measurement is not None:
        mm = seg.measurement
        facts += [f"least clearance {units.number(mm.min_clearance, 'length', '.4f')} {units.length} at "
                  f"t = {mm.min_clearance_time:.2f} s",
                  f"fastest joint {_e(mm.fastest_joint)} at {mm.max_joint_speed_ratio:.2f} of its limit"]
    if k > 1:  # where each cart axis goes
        for a, name in enumerate(plan.robot.cart_names):
            x = np.round(view.rows[:, a][np.isfinite(view.rows[:, a])], 6) + 0.0  # no -0 nor 1e-15 shown
            facts.append(f"{name} {units.number(m.q_start[a], 'length', '.4g')} &rarr; "
                         f"{units.number(m.q_end[a], 'length', '.4g')} {units.length}"
                         + (f" (within [{units.number(x.min(), 'length', '.4g')}, "
                            f"{units.number(x.max(), 'length', '.4g')}])" if len(x) else ""))
    if view.check is not None:  # rounded down, as check's table shows it
        radius = quote(units.from_si(view.check.max_radius, "length"), units.decimals("length", 4), up=False)
        facts.append(f"max r_C {radius} {units.length}")
    shown = ('<p class="note">No usable cart law: the figures and the replay show the cart linear in time '
             "between its taught positions and the arm's inverse kinematics along it.</p>"
             if view.shown_only else "")
    notes = "".join(f'<li class="{k}"><b>{k}:</b> {_e(t)}</li>' for k, t in _notes(view))
    return (f'<section class="segment" id="segment-{m.index}"><h2>{_e(seg.label)} '
            f'<span class="{cls}">{_e(text)}</span></h2>'
            f'<p>{" &middot; ".join(facts)} &middot; <button type="button" class="seek" data-replay="{replay_id}" '
            f'data-time="{at:.6f}">show in the replay at t = {at:.2f} s</button></p>'
            f'{shown}{f"<ul>{notes}</ul>" if notes else ""}{"".join(figures)}</section>')


def report_html(plan: Plan, checked: ProgramCheck | None = None, fps: float | None = None) -> str:
    """The whole report page for ``plan`` and ``check``'s verdicts ``checked`` (a ``ProgramCheck``)."""
    from . import replay as rp

    program, robot = plan.program, plan.robot
    views = segment_views(plan, checked)
    times, rows = [], []
    for k, v in enumerate(views):
        skip = 1 if k else 0  # a waypoint's row is shared by the two segments it joins
        times.append(v.plan.motion.times[skip:])
        rows.append(v.rows[skip:])
    failing = [v.failing for v in views if v.failing is not None]
    urdf = program.path.parent / program.robot.urdf if program.robot.urdf else None
    geometry = rp.robot_geometry(robot, urdf, meshes="collision") or rp.robot_geometry(robot, urdf, meshes="visual")
    markers = []
    for w, t in zip(program.waypoints, program.times):
        x, y, z = (float(v) for v in robot.flange_in_world(w.joints).translation)
        markers.append(rp.Marker(w.name, (x, y, z), t))
    limits = np.asarray(program.cart.limits, dtype=float).reshape(-1, 2)  # one (lower, upper) per cart axis
    rail = [(float(lo), float(hi)) for lo, hi in limits]
    replay = rp.replay(robot, np.concatenate(times), np.vstack(rows), float(program.singularity.radius),
                       np.vstack([v.plan.motion.positions for v in views]), markers,
                       cart_axes=tuple(getattr(program.cart, "axes", None) or ("x",)), rail=rail,
                       start_time=failing[0] if failing else None, fps=fps or rp.FRAME_RATE, geometry=geometry)
    bad = [v for v in views if not v.ok]
    summary = ("every segment is feasible" if not bad else
               f"{len(bad)} of {len(views)} segment{'s' if len(views) != 1 else ''} "
               f"{'has' if len(bad) == 1 else 'have'} findings")
    opening = (f"The replay opens at the first failing instant, t = {failing[0]:.2f} s." if failing else "")
    sections = "".join(_segment_section(plan, v, replay.element_id) for v in views)
    title = f"{program.display_name}: {plan.method} on {robot.name}"
    carriage = "rail" if robot.axes == 1 else "planar cart (" + " and ".join(robot.cart_names) + ")"
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><meta name="generator" content="{_e(GENERATOR)}">
<meta name="viewport" content="width=device-width, initial-scale=1">
<title>{_e(title)}</title><style>{STYLE}{rp.STYLE}</style></head>
<body><main>
<header><h1>{_e(program.display_name)}</h1>
<p class="{'good' if not bad else 'bad'} summary" id="summary">{_e(summary)}</p>
<p class="meta">{_e(program.path)} &middot; method {_e(plan.method)} &middot; {_e(GENERATOR)}</p></header>
<section id="glance"><h2>The program at a glance</h2>{_glance(plan)}{_segment_table(plan, views)}</section>
<section id="replay"><h2>Replay</h2><p>The robot on its {carriage}, the cylinder of radius r_C around joint 1's axis
(it moves with the cart), the taught path (blue) and the waypoints (green). Drag to turn the view, scroll to
zoom. {_e(opening)}</p>
{replay.library}
{replay.fragment}</section>
{sections}
</main>
<script>
document.querySelectorAll("button.seek").forEach((button) => button.addEventListener("click", () => {{
  const replay = window.cobotplanReplays && window.cobotplanReplays[button.dataset.replay];
  if (!replay) return;
  replay.pause();
  replay.seek(Number(button.dataset.time) - {float(times[0][0])!r});
  document.getElementById(button.dataset.replay).scrollIntoView({{behavior: "smooth", block: "center"}});
}}));
</script>
</body></html>
"""


STYLE = """
body{margin:0;background:#fafbfc;color:#1d2330;font:14px/1.5 system-ui,-apple-system,"Segoe UI",sans-serif}
main{max-width:1100px;margin:0 auto;padding:16px 20px 40px}
h1{font-size:22px;margin:8px 0 4px}h2{font-size:17px;margin:26px 0 8px}
.meta{color:#667;font-size:12px;margin:0}
.summary{font-weight:600;margin:4px 0}
.good{color:#1e7b34}.bad{color:#b3261e}
h2 .good,h2 .bad{font-size:14px;margin-left:8px}
table{border-collapse:collapse;margin:8px 0;background:#fff;width:100%}
th,td{border:1px solid #dde;padding:4px 8px;text-align:left;vertical-align:top}
table.glance th{width:8em;background:#f3f4f7}
table.segments th{background:#f3f4f7}
td ul,section ul{margin:0;padding-left:18px}
li.reason{color:#b3261e}li.warning{color:#8a5a00}
.note{background:#fff4e5;border-left:3px solid #f0a030;padding:6px 10px}
img.figure{display:block;max-width:100%;margin:10px 0;background:#fff;border:1px solid #eef}
button.seek{font-size:12px}
"""
