"""PNG figures in the style of the paper's Figs. 2-9 (matplotlib, imported only here, Agg backend).

- :func:`plot_comparison`: the region in the (t, x_C) plane with each method's cart law
  (Figs. 2 and 5), the variational iterates from the linear and from the rail initial
  guess (Figs. 3 and 9), and per method the joints against their taught targets (Figs. 6-8).
- :func:`plot_plan`: the same region + cart law (:func:`cart_law_figure`) and joints figures
  for one plan.
- :func:`segment_region_figure`, :func:`segment_clearance_figure`, :func:`segment_speed_figure`:
  one segment's region with the chosen corridor and the cart law, its clearance (and the
  wrist and elbow measures) against their bounds, its joint speeds against their limits;
  they return figures (:func:`png_bytes` renders one) for the HTML report.

On a planar cart (two axes, x and y) the region in (t, x_C) does not apply: the cart-law
figures show instead, from above, the flange P's path, joint 1's axis (the carriage's path
plus ``axis_xy``), the disk of radius r_C + margin round P at a number of instants and the
axis's travel box; and each axis over time against its corridor, the slice of its travel the
disk forbids given the other axis's law (:func:`forbidden_slice`). The variational iterates
(a one-axis law) are not drawn.

Multi-segment programs are drawn on the program's time axis (segment times are absolute),
with the region of each segment. Every file is written to a temporary name in the target
folder and renamed into place, so a failure never leaves a partial PNG behind.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from functools import partial
from pathlib import Path

import numpy as np

from ..cart import Guess, SegmentLaw
from ..cart.region import region
from ..findings import Reason
from ..plan import Plan, SegmentPlan
from ..verify import Bounds
from .files import Staging

#: The paper's colours: light orange region, dark orange cart law, blue initial guess.
REGION_COLOR = "#fdd49e"
REGION_EDGE = "#f4a460"
LAW_COLOR = "#d95f02"
GUESS_COLOR = "#1f77b4"
#: Joint colours q0..q6 (matplotlib's default cycle).
JOINT_COLORS = ("C0", "C1", "C2", "C3", "C4", "C5", "C6")
#: Colours of the cart axes x, y of a planar cart (x as the rail's q0).
CART_COLORS = ("C0", "C9")
#: Names of the cart axes, in the order of the rows' cart columns.
AXIS_NAMES = ("x", "y")
#: Iterates drawn per initial guess (besides the guess and the final law).
ITERATES_DRAWN = 8
#: Resolution of the written PNGs [dots per inch].
DPI = 110
#: The corridor the cart law keeps to (light green), the failing instant (red), a law drawn only to show a failure.
CORRIDOR_COLOR = "#c7e9c0"
FAIL_COLOR = "#c0392b"
DIAGNOSTIC_COLOR = "0.45"


def _matplotlib():
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    return Figure


#: Characters of the program's name kept in the figures' file names.
NAME_CHARS = 80


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "-", text).strip("-")[:NAME_CHARS].strip("-") or "program"


def _png(fig, handle) -> None:
    fig.savefig(handle, format="png", dpi=DPI)


def _write_all(figures: list[tuple[object, Path]], staging: Staging) -> list[Path]:
    """Stage every (figure, path) as PNG (the staging's commit writes them); the paths."""
    for fig, path in figures:
        staging.binary(path, partial(_png, fig))
    return [path for _, path in figures]


# -- drawing helpers ----------------------------------------------------------------------


def _cart(rows: np.ndarray, axes: int) -> np.ndarray:
    """The cart columns of ``rows`` as :class:`~cobotplan.robot.Robot` takes them: (N,) on one axis, (N, axes)."""
    return rows[:, 0] if axes == 1 else rows[:, :axes]


def _draw_region(ax, plan: Plan, label: bool = True) -> None:
    """Fill λ⁻..λ⁺ of every segment (radius r_C) in light orange."""
    r_c = float(plan.program.singularity.radius)
    first = True
    for seg in plan.segments:
        reg = region(seg.motion, plan.robot.axis_xy, r_c)
        for a, b in reg.runs():
            idx = slice(a, b + 1)
            ax.fill_between(reg.times[idx], reg.lower[idx], reg.upper[idx], color=REGION_COLOR,
                            edgecolor=REGION_EDGE, linewidth=0.6,
                            label=(f"non-admissible region (r_C = {r_c:g} m)" if label and first else None))
            first = False
    for seg in plan.segments:
        ax.axvline(seg.motion.t0, color="0.85", linewidth=0.6, zorder=0)


def _draw_taught_cart(ax, plan: Plan) -> None:
    t = [plan.segments[0].motion.t0] + [s.motion.t1 for s in plan.segments]
    q0 = [float(plan.segments[0].motion.q_start[0])] + [float(s.motion.q_end[0]) for s in plan.segments]
    ax.plot(t, q0, "o", color="k", markersize=4, label="taught cart positions", zorder=5)


def _draw_cart_law(ax, plan: Plan, color=LAW_COLOR, label: str | None = None, **kw) -> None:
    first = True
    for seg in plan.segments:
        if seg.joints is None:
            continue
        ax.plot(seg.motion.times, seg.joints[:, 0], color=color, linewidth=kw.get("linewidth", 1.8),
                label=(label if first else None), linestyle=kw.get("linestyle", "-"))
        first = False


def _rail_limits(ax, plan: Plan) -> None:
    lo, hi = plan.program.cart.travel[0]  # one axis here
    pad = 0.05 * (hi - lo)
    ax.set_ylim(lo - pad, hi + pad)
    for y in (lo, hi):
        ax.axhline(y, color="0.6", linewidth=0.8, linestyle=":")


def _status(plan: Plan) -> str:
    return "ok" if plan.ok else "rejected: " + ", ".join(sorted({str(s.reason) for s in plan.segments if s.reason}))


def _region_figure(plans: list[Plan], title: str):
    """One panel per plan: region, the plan's cart law, taught cart positions (Figs. 2 and 5)."""
    Figure = _matplotlib()
    fig = Figure(figsize=(9.0, 2.4 * len(plans) + 0.8), layout="constrained")
    axes = fig.subplots(len(plans), 1, sharex=True, squeeze=False)[:, 0]
    for ax, plan in zip(axes, plans):
        _draw_region(ax, plan)
        _draw_cart_law(ax, plan, label=f"cart law x_C(t), {plan.method}")
        _draw_taught_cart(ax, plan)
        _rail_limits(ax, plan)
        ax.set_ylabel("x_C [m]")
        ax.set_title(f"{plan.method} ({_status(plan)})", fontsize=10, loc="left")
        ax.legend(loc="upper left", fontsize=7, framealpha=0.85)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("t [s]")
    fig.suptitle(title)
    return fig


def _joints_figure(plan: Plan, title: str):
    """Cart (m, top) and arm joints (rad, bottom) against the taught targets, dashed (Figs. 6-8)."""
    Figure = _matplotlib()
    fig = Figure(figsize=(9.0, 6.0), layout="constrained")
    top, bottom = fig.subplots(2, 1, sharex=True, height_ratios=(1, 2.4))
    k = plan.robot.axes
    carts = ("q0 cart",) if k == 1 else plan.robot.cart_names
    names = carts + tuple(f"q{i} {n}" for i, n in enumerate(plan.robot.joint_names, start=1))
    colors = JOINT_COLORS[:1] + CART_COLORS[1:k] + JOINT_COLORS[1:]
    for j in range(k + 6):
        ax = top if j < k else bottom
        color = colors[j]
        first = True
        for seg in plan.segments:
            m = seg.motion
            if seg.joints is not None:
                ax.plot(m.times, seg.joints[:, j], color=color, linewidth=1.6, label=names[j] if first else None)
            ax.plot([m.t0, m.t1], [m.q_end[j], m.q_end[j]], color=color, linestyle="--", linewidth=1.0)
            first = False
    for seg in plan.segments:
        for ax in (top, bottom):
            ax.axvline(seg.motion.t1, color="0.8", linewidth=0.6, zorder=0)
    top.set_ylabel("cart q0 [m]" if k == 1 else "cart " + ", ".join(AXIS_NAMES[:k]) + " [m]")
    bottom.set_ylabel("arm joints q1..q6 [rad]")
    bottom.set_xlabel("t [s]")
    from matplotlib.lines import Line2D

    for ax, where in ((top, {"loc": "best"}), (bottom, {"loc": "center left", "bbox_to_anchor": (1.0, 0.5)})):
        handles, labels = ax.get_legend_handles_labels()
        handles.append(Line2D([], [], color="0.3", linestyle="--", linewidth=1.0))
        labels.append("taught target at segment end")
        ax.legend(handles, labels, fontsize=7, **where)
    for ax in (top, bottom):
        ax.grid(alpha=0.3)
    fig.suptitle(title)
    return fig


@dataclass(frozen=True)
class IterateRun:
    """The variational iterates of one segment from one initial guess.

    Attributes:
        segment: The segment (its motion gives the times).
        iterations: Iteration number of each kept iterate (0 is the initial guess).
        iterates: The kept iterates x_C [m], one full sample vector each.
        law: The final cart law (its samples).
        total: L-BFGS-B's iterations to it.
        converged: Whether L-BFGS-B converged.
    """

    segment: SegmentPlan
    iterations: tuple[int, ...]
    iterates: tuple[np.ndarray, ...]
    law: SegmentLaw
    total: int
    converged: bool


def variational_iterates(plan: Plan, guess: str, keep: int = 400,
                         max_iterations: int | None = None) -> list[IterateRun]:
    """Re-run the variational law of every feasible segment of ``plan`` from initial guess
    ``guess`` (``linear``: Fig. 3, ``rail``: Fig. 9, or ``admissible``), recording iterates
    through ``variational_law``'s callback. Set up as the planner does: sides for the taught
    winding, density on r_C + margin + DENSITY_PAD, the program's alpha and rail.

    Args:
        keep: About how many iterates to keep (every k-th, k doubling as needed).
        max_iterations: Iteration cap passed to ``variational_law`` (None: its default).
    """
    from ..cart.variational import setup, variational_law
    from ..findings import Finding

    program = plan.program
    extra = {} if max_iterations is None else {"max_iterations": int(max_iterations)}
    out = []
    for seg in plan.segments:
        m = seg.motion
        if len(m.times) < 3 or seg.cart is None:  # refused before any cart law
            continue
        ready = setup(seg.problem.replace(guess=Guess(guess)))
        if isinstance(ready, Finding):
            continue
        density, start = ready
        numbers, iterates = [0], [np.array(start, dtype=float)]
        state = {"count": 0, "stride": 1}

        def collect(x, numbers=numbers, iterates=iterates, state=state):
            state["count"] += 1
            if state["count"] % state["stride"] == 0:
                numbers.append(state["count"])
                iterates.append(np.array(x, dtype=float))
                if len(iterates) > keep:  # keep the guess and every other multiple of the stride
                    state["stride"] *= 2
                    kept = [i for i, n in enumerate(numbers) if n % state["stride"] == 0]
                    numbers[:] = [numbers[i] for i in kept]
                    iterates[:] = [iterates[i] for i in kept]

        law, total, converged, _ = variational_law(m, density, start, program.planner.alpha, seg.problem.rail,
                                                   callback=collect, **extra)
        out.append(IterateRun(seg, tuple(numbers), tuple(iterates), law, total, converged))
    return out


def _iterates_figure(plan: Plan, title: str, max_iterations: int | None = None):
    """Two panels: iterates from the linear guess (Fig. 3) and from the rail guess (Fig. 9)."""
    import matplotlib
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize

    Figure = _matplotlib()
    cmap = matplotlib.colormaps["viridis"]
    fig = Figure(figsize=(9.5, 6.6), layout="constrained")
    axes = fig.subplots(2, 1, sharex=True)
    for ax, guess, caption in ((axes[0], "linear", "the linear-in-time initial guess (Fig. 3)"),
                               (axes[1], "rail", "the admissible-by-construction rail initial guess (Fig. 9)")):
        _draw_region(ax, plan)
        runs = variational_iterates(plan, guess, max_iterations=max_iterations)
        total = max((r.total for r in runs), default=0)
        every = max(1, -(-total // ITERATES_DRAWN))  # ceil: about ITERATES_DRAWN iterates drawn
        norm = Normalize(0, max(total, 1))
        for s, run in enumerate(runs):
            t, first = run.segment.motion.times, s == 0
            ax.plot(t, run.iterates[0], color=GUESS_COLOR, linewidth=1.4, label="initial guess" if first else None)
            # every k-th kept iterate (k a multiple of the keeping stride)
            stride = run.iterations[1] if len(run.iterations) > 1 else 1
            k = max(stride, -(-every // stride) * stride)
            drawn = [(n, x) for n, x in zip(run.iterations[1:], run.iterates[1:]) if n % k == 0]
            for j, (n, x) in enumerate(drawn):
                ax.plot(t, x, color=cmap(norm(n)), linewidth=0.8, alpha=0.9,
                        label=(f"every {k}th iterate (colour: iteration)" if first and j == 0 else None))
            status = "converged" if run.converged else "stopped"
            ax.plot(t, run.law.positions, color=LAW_COLOR, linewidth=3.0,
                    label=(f"final law, iteration {run.total} ({status})" if first else None))
        _draw_taught_cart(ax, plan)
        _rail_limits(ax, plan)
        ax.set_ylabel("x_C [m]")
        ax.set_title(f"L-BFGS-B iterates on (10) from {caption}", fontsize=10, loc="left")
        ax.legend(loc="upper left", fontsize=7, framealpha=0.85)
        ax.grid(alpha=0.3)
        fig.colorbar(ScalarMappable(norm=norm, cmap=cmap), ax=ax, label="iteration", pad=0.01)
    axes[-1].set_xlabel("t [s]")
    fig.suptitle(title)
    return fig


# -- two cart axes ------------------------------------------------------------------------

#: Instants at which the (x, y) figure draws the disk round P (evenly in time over the drawn segments).
DISK_INSTANTS = 24
#: Opacity of each drawn disk's face (they overlap into the area the disk sweeps) and edge.
DISK_ALPHA = 0.16
DISK_EDGE_ALPHA = 0.75


@dataclass(frozen=True)
class CartView:
    """One segment as the two-axis figures draw it.

    Attributes:
        segment: The segment.
        rows: Rows at the segment's samples whose first two columns are the cart's x and y [m]
            (the plan's (n+1, 2 + 6), or a cart law alone), or None: only the flange and the
            taught positions are drawn.
        shown_only: The rows are not the plan's but a law that only shows why the segment
            fails (drawn dashed, grey).
    """

    segment: SegmentPlan
    rows: np.ndarray | None
    shown_only: bool = False


def disk_centres(plan: Plan, motion) -> np.ndarray:
    """The centre of the disk the carriage must keep out of, in cart coordinates (n+1, 2) [m]:
    P's xy less joint 1's axis with the cart at 0 (the axis is at ``axis_xy`` + cart)."""
    return motion.positions[:, :2] - plan.robot.axis_xy


def forbidden_slice(centre_own: np.ndarray, centre_other: np.ndarray, other: np.ndarray,
                    radius: float) -> tuple[np.ndarray, np.ndarray]:
    """The interval [m] of one cart axis that the disk of ``radius`` [m] round ``centre``
    forbids at each instant, the other axis being at ``other`` [m]: (c_own - s, c_own + s) with
    s = sqrt(radius² - (c_other - other)²) where |c_other - other| < radius, NaN where the disk
    leaves the axis free. Returns (lower, upper), each (N,)."""
    d = np.asarray(centre_other, dtype=float) - np.asarray(other, dtype=float)
    inside = np.abs(d) < radius
    s = np.full(d.shape, np.nan)
    s[inside] = np.sqrt(radius * radius - d[inside] ** 2)
    own = np.asarray(centre_own, dtype=float)
    return own - s, own + s


def _waypoints_of(views: list[CartView]) -> list[tuple[str, float, np.ndarray, np.ndarray]]:
    """(name, t [s], taught configuration, P [m]) of the views' waypoints, each once, in order."""
    out, seen = [], set()
    for v in views:
        m = v.segment.motion
        for name, t, q, p in ((m.start_name, m.t0, m.q_start, m.positions[0]),
                              (m.end_name, m.t1, m.q_end, m.positions[-1])):
            if (name, t) not in seen:
                seen.add((name, t))
                out.append((name, float(t), q, p))
    return out


def disk_instants(views: list[CartView], count: int = DISK_INSTANTS) -> list[tuple[CartView, int]]:
    """(view, sample index) of ``count`` instants evenly in time over the views' segments,
    each the nearest sample of the segment that holds it."""
    t0, t1 = views[0].segment.motion.t0, views[-1].segment.motion.t1
    out = []
    for t in np.linspace(t0, t1, count):
        view = next((v for v in views if v.segment.motion.t0 <= t <= v.segment.motion.t1), views[-1])
        out.append((view, int(np.argmin(np.abs(view.segment.motion.times - t)))))
    return out


def _draw_plane(ax, plan: Plan, views: list[CartView], colorbar: bool = True) -> None:
    """The view from above in the world's (x, y): P's path, joint 1's axis (the carriage's path
    plus ``axis_xy``), the disk of radius r_C + margin round P at :data:`DISK_INSTANTS` instants
    (edges and the axis's position then coloured by time), the axis's travel box, the waypoints."""
    import matplotlib
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize, to_rgba
    from matplotlib.patches import Circle, Rectangle

    bounds = Bounds.of(plan.program)
    keep = bounds.clearance
    axis_xy = plan.robot.axis_xy
    (x_lo, x_hi), (y_lo, y_hi) = bounds.travel[:2]
    ax.add_patch(Rectangle((x_lo + axis_xy[0], y_lo + axis_xy[1]), x_hi - x_lo, y_hi - y_lo, fill=False,
                           edgecolor="0.45", linestyle=":", linewidth=1.0, label="travel of joint 1's axis"))
    cmap = matplotlib.colormaps["viridis"]
    t0, t1 = views[0].segment.motion.t0, views[-1].segment.motion.t1
    norm = Normalize(t0, max(t1, t0 + 1e-9))
    marks = []
    for n, (view, i) in enumerate(disk_instants(views)):
        m = view.segment.motion
        colour = cmap(norm(m.times[i]))
        ax.add_patch(Circle(tuple(m.positions[i, :2]), keep, facecolor=to_rgba(REGION_COLOR, DISK_ALPHA),
                            edgecolor=to_rgba(colour, DISK_EDGE_ALPHA), linewidth=0.7,
                            label=(f"disk round P, r_C + margin = {keep:g} m"
                                   if n == 0 else None)))
        if view.rows is not None and np.all(np.isfinite(view.rows[i, :2])):
            marks.append((*(view.rows[i, :2] + axis_xy), m.times[i]))
    first_p, first_law = True, True
    for v in views:
        p = v.segment.motion.positions
        ax.plot(p[:, 0], p[:, 1], color=GUESS_COLOR, linewidth=1.6, gid="flange-path",
                label="flange P" if first_p else None)
        first_p = False
        if v.rows is None:
            continue
        base = v.rows[:, :2] + axis_xy
        label = "joint 1's axis, cart linear (shown only)" if v.shown_only else f"joint 1's axis, {plan.method}"
        ax.plot(base[:, 0], base[:, 1], color=DIAGNOSTIC_COLOR if v.shown_only else LAW_COLOR,
                linestyle="--" if v.shown_only else "-", linewidth=1.8, gid="base-path",
                label=label if first_law else None)
        first_law = False
    if marks:
        mx, my, mt = np.array(marks).T
        ax.scatter(mx, my, c=mt, cmap=cmap, norm=norm, s=16, edgecolors="k", linewidths=0.4, zorder=4,
                   label="joint 1's axis at the disks' instants")
    taught = _waypoints_of(views)
    bx = [float(q[0]) + axis_xy[0] for _, _, q, _ in taught]
    by = [float(q[1]) + axis_xy[1] for _, _, q, _ in taught]
    for (name, _, _, p), x, y in zip(taught, bx, by):
        ax.plot([x, p[0]], [y, p[1]], color="0.55", linewidth=0.7, linestyle=":")
        ax.annotate(name, (x, y), xytext=(4, -10), textcoords="offset points", fontsize=8, fontweight="bold")
        ax.annotate(name, (p[0], p[1]), xytext=(4, 4), textcoords="offset points", fontsize=8, color=GUESS_COLOR)
    ax.plot(bx, by, "o", color="k", markersize=4, linestyle="none", gid="taught-base", zorder=5,
            label="taught base (joint 1's axis)")
    ax.plot([p[0] for *_, p in taught], [p[1] for *_, p in taught], "x", color="k", markersize=5, linestyle="none",
            gid="taught-flange", zorder=5, label="taught flange")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m] (world)")
    ax.set_ylabel("y [m] (world)")
    ax.grid(alpha=0.3)
    if colorbar:  # a short horizontal bar inside the panel's top right corner
        bar = ax.figure.colorbar(ScalarMappable(norm=norm, cmap=cmap), cax=ax.inset_axes((0.58, 0.93, 0.38, 0.025)),
                                 orientation="horizontal")
        bar.set_label("t [s]", fontsize=7, labelpad=1)
        bar.ax.tick_params(labelsize=6.5, length=2, pad=1)


def _draw_axis(ax, plan: Plan, views: list[CartView], axis: int, failing: float | None = None,
               reason=None) -> None:
    """Cart axis ``axis`` (0: x, 1: y) over time against its corridor: its travel, the slice of
    it the disk round P forbids given the other axis's law (r_C + margin filled, r_C dashed),
    the free interval the law keeps to (light green), the law, the taught values."""
    bounds = Bounds.of(plan.program)
    keep, r_c = bounds.clearance, float(plan.program.singularity.radius)
    travel = bounds.travel[axis]
    name = AXIS_NAMES[axis]
    first = True
    for v in views:
        if v.rows is None:
            continue
        m = v.segment.motion
        cart = v.rows[:, :2]
        c = disk_centres(plan, m)
        lower, upper = forbidden_slice(c[:, axis], c[:, 1 - axis], cart[:, 1 - axis], keep)
        present = np.isfinite(lower)
        ax.fill_between(m.times, np.nan_to_num(lower), np.nan_to_num(upper), where=present, color=REGION_COLOR,
                        linewidth=0, label=f"forbidden by the disk ({keep:g} m), given the other axis" if first
                        else None)
        for edge, part in ((lower, "lower"), (upper, "upper")):
            ax.plot(m.times, edge, color=REGION_EDGE, linewidth=0.8, gid=f"forbidden-{name}-{part}")
        if keep > r_c:
            inner = forbidden_slice(c[:, axis], c[:, 1 - axis], cart[:, 1 - axis], r_c)
            for k, edge in enumerate(inner):
                ax.plot(m.times, edge, color=REGION_EDGE, linewidth=0.8, linestyle="--",
                        label=f"r_C = {r_c:g} m" if first and k == 0 else None)
        if not v.shown_only:
            lo, hi = _free_interval(present, lower, upper, cart[:, axis], travel)
            ax.fill_between(m.times, lo, hi, color=CORRIDOR_COLOR, alpha=0.55, linewidth=0, zorder=0,
                            label="corridor kept" if first else None)
        ax.plot(m.times, cart[:, axis], color=DIAGNOSTIC_COLOR if v.shown_only else LAW_COLOR,
                linestyle="--" if v.shown_only else "-", linewidth=1.4 if v.shown_only else 1.8, gid=f"law-{name}",
                label=("cart linear (shown only)" if v.shown_only else f"cart law, {plan.method}") if first else None)
        first = False
    taught = _waypoints_of(views)
    ax.plot([t for _, t, _, _ in taught], [float(q[axis]) for _, _, q, _ in taught], "o", color="k", markersize=4,
            linestyle="none", gid=f"taught-{name}", zorder=5, label="taught values")
    for t in {v.segment.motion.t0 for v in views[1:]}:
        ax.axvline(t, color="0.8", linewidth=0.6, zorder=0)
    _mark_failure(ax, failing, reason)
    lo_r, hi_r = travel
    pad = 0.05 * (hi_r - lo_r)
    ax.set_ylim(lo_r - pad, hi_r + pad)
    for y in travel:
        ax.axhline(y, color="0.6", linewidth=0.8, linestyle=":")
    ax.set_xlim(views[0].segment.motion.t0, views[-1].segment.motion.t1)
    ax.set_ylabel(f"cart {name} [m]")
    ax.grid(alpha=0.3)


def _two_axis_panels(fig, spec, plan: Plan, views: list[CartView], failing: float | None = None,
                     reason=None, wspace: float | None = None):
    """The view from above (left) and x(t), y(t) (right, sharing t) in ``spec``; returns the
    three axes (their legend is the caller's: :func:`_legend_entries`)."""
    inner = spec.subgridspec(2, 2, width_ratios=(1.0, 1.2), wspace=wspace)
    plane = fig.add_subplot(inner[:, 0])
    x_ax = fig.add_subplot(inner[0, 1])
    y_ax = fig.add_subplot(inner[1, 1], sharex=x_ax)
    _draw_plane(plane, plan, views)
    for ax, axis in ((x_ax, 0), (y_ax, 1)):
        _draw_axis(ax, plan, views, axis, failing, reason)
    x_ax.tick_params(labelbottom=False)
    y_ax.set_xlabel("t [s]")
    return plane, x_ax, y_ax


def _legend_entries(*axes) -> tuple[list, list[str]]:
    """The labelled artists of ``axes``, each label once (x and y label theirs alike)."""
    handles, labels = [], []
    for ax in axes:
        for h, label in zip(*ax.get_legend_handles_labels()):
            if label not in labels:
                handles.append(h)
                labels.append(label)
    return handles, labels


def _two_axis_figure(plans: list[Plan], title: str):
    """Per plan one row: the base's and the flange's paths from above, x(t) and y(t) against their corridors."""
    Figure = _matplotlib()
    fig = Figure(figsize=(13.0, 5.6 * len(plans) + 1.0), layout="constrained")
    specs = fig.add_gridspec(len(plans), 1)
    for k, plan in enumerate(plans):
        plane, x_ax, y_ax = _two_axis_panels(fig, specs[k, 0], plan, [CartView(s, s.joints) for s in plan.segments])
        plane.set_title(f"{plan.method} ({_status(plan)}): from above", fontsize=10, loc="left")
        x_ax.set_title("each cart axis against its corridor", fontsize=10, loc="left")
        if len(plans) > 1:  # each row its own (the methods' labels differ)
            plane.legend(*_legend_entries(plane), loc="upper center", bbox_to_anchor=(0.5, -0.12), ncol=2, fontsize=7)
            y_ax.legend(*_legend_entries(y_ax), loc="upper center", bbox_to_anchor=(0.5, -0.25), ncol=3, fontsize=7)
        else:
            fig.legend(*_legend_entries(plane, y_ax), loc="outside lower center", ncol=4, fontsize=7.5)
    fig.suptitle(title)
    return fig


def _segment_two_axis_figure(plan: Plan, seg: SegmentPlan, cart: np.ndarray | None, failing: float | None):
    """:func:`segment_region_figure` on two axes: the segment from above, x(t) and y(t)."""
    Figure = _matplotlib()
    fig = Figure(figsize=(8.6, 6.0))
    fig.subplots_adjust(left=0.085, right=0.975, top=0.93, bottom=0.27)
    fig.suptitle(f"{seg.label}: base, flange and the cart's corridors ({plan.method})", fontsize=10, x=0.01,
                 ha="left")
    rows, shown = seg.joints, False
    if rows is None and cart is not None:
        rows, shown = np.asarray(cart, dtype=float).reshape(len(seg.motion.times), -1), True
    plane, _, y_ax = _two_axis_panels(fig, fig.add_gridspec(1, 1)[0, 0], plan, [CartView(seg, rows, shown)], failing,
                                      seg.reason, wspace=0.3)
    fig.legend(*_legend_entries(plane, y_ax), loc="lower center", bbox_to_anchor=(0.5, 0.005), ncol=3, fontsize=7)
    return fig


# -- one segment, for the report ----------------------------------------------------------


def _segment_axes(title: str, panels: int = 1, height: float = 2.6, legend_right: bool = False):
    """A figure of ``panels`` stacked axes sharing t, with fixed margins (a layout engine
    would draw every figure twice); ``legend_right`` leaves room for legends on the right."""
    Figure = _matplotlib()
    total = height * panels + 0.75
    fig = Figure(figsize=(8.6, total))
    axes = fig.subplots(panels, 1, sharex=True, squeeze=False)[:, 0]
    fig.subplots_adjust(left=0.08, right=0.76 if legend_right else 0.98, top=1 - 0.4 / total, bottom=0.5 / total,
                        hspace=0.12)
    fig.suptitle(title, fontsize=10, x=0.01, ha="left")
    return fig, axes


def _pixel_samples(x: np.ndarray, series, span: tuple[float, float], pixels: tuple[float, float]) -> np.ndarray:
    """Indices of the samples that draw as all of them do on the pixel columns of an axes:
    per column, its first and last sample and the lowest and highest of every one of
    ``series`` (M4 decimation: a line through them inks the same pixels, to within one pixel
    and antialiasing), and both ends of
    every run of values that are not finite (the gaps stay). All of them when there are few
    samples per column.

    Args:
        x: Increasing abscissae, shape (N,).
        series: Ordinates drawn against x (each of shape (N,)).
        span: The x range the axes show.
        pixels: The axes' left edge and width in device pixels (:func:`_pixels`).
    """
    n = len(x)
    left, width = pixels
    if n <= 4 * width:
        return np.arange(n)
    lo, hi = span
    col = np.floor(left + (np.asarray(x, dtype=float) - lo) / max(hi - lo, 1e-300) * width).astype(np.int64)
    new = np.flatnonzero(np.r_[True, col[1:] != col[:-1]])
    keep = [new, np.r_[new[1:] - 1, n - 1]]
    counts = np.diff(np.r_[new, n])
    for y in series:
        y = np.asarray(y, dtype=float)
        finite = np.isfinite(y)
        order = np.lexsort((np.where(finite, y, np.inf), col))  # by column, then value (gaps last)
        highest = np.cumsum(counts) - 1 - np.add.reduceat((~finite[order]).astype(np.int64), new)
        keep += [order[new], order[np.maximum(highest, new)]]
        change = np.flatnonzero(finite[1:] != finite[:-1])
        keep += [change, change + 1]
    return np.unique(np.concatenate(keep))


def _pixels(fig, ax) -> tuple[float, float]:
    """The axes' left edge and width in device pixels at :data:`DPI`."""
    box = ax.get_position()
    return box.x0 * fig.get_figwidth() * DPI, box.width * fig.get_figwidth() * DPI


def _mark_failure(ax, failing: float | None, reason: Reason | None) -> None:
    if failing is not None:
        ax.axvline(failing, color=FAIL_COLOR, linewidth=1.2, linestyle="-.",
                   label=f"failing instant ({reason})" if reason else "failing instant")


def _free_interval(present: np.ndarray, lower: np.ndarray, upper: np.ndarray, cart: np.ndarray,
                   rail: tuple[float, float]) -> tuple[np.ndarray, np.ndarray]:
    """Per sample, the part of ``rail`` [m] outside the forbidden interval (lower, upper) (where
    ``present``) on the side that holds ``cart``: (lower, upper) edges."""
    lo = np.full(len(cart), float(rail[0]))
    hi = np.full(len(cart), float(rail[1]))
    below = present & (cart <= 0.5 * (np.nan_to_num(lower) + np.nan_to_num(upper)))
    hi[below] = lower[below]
    above = present & ~below
    lo[above] = upper[above]
    return lo, hi


def corridor(reg, cart: np.ndarray, rail: tuple[float, float]) -> tuple[np.ndarray, np.ndarray]:
    """The corridor [m] a cart law ``cart`` keeps to: per sample, the free interval of the rail
    (outside the region ``reg``'s forbidden interval) that holds x_C: (lower, upper) edges."""
    return _free_interval(reg.present, reg.lower, reg.upper, cart, rail)


def segment_region_figure(plan: Plan, seg: SegmentPlan, cart: np.ndarray | None = None,
                          failing: float | None = None):
    """The segment's region in (t, x_C): r_C (light orange) and r_C + margin (edge), the
    corridor the cart law keeps to (light green), the law (dark orange), the taught cart
    positions and the rail (Figs. 2 and 5 for one segment).

    On two cart axes: the segment from above and x(t), y(t) against their corridors
    (:func:`_segment_two_axis_figure`).

    Args:
        cart: A cart law [m] to draw dashed instead, when the segment has none (a law
            that only shows why it fails, e.g. linear in time): (n+1,), or (n+1, 2) on two axes.
        failing: The failing instant [s] to mark, if any.
    """
    if plan.robot.axes > 1:
        return _segment_two_axis_figure(plan, seg, cart, failing)
    program, m = plan.program, seg.motion
    rail = (float(program.cart.travel[0][0]), float(program.cart.travel[0][1]))
    fig, (ax,) = _segment_axes(f"{seg.label}: region and cart law ({plan.method})", height=3.0, legend_right=True)
    r_c = float(program.singularity.radius)
    keep = Bounds.of(program).clearance
    reg = region(m, plan.robot.axis_xy, r_c)
    span, pixels = (m.t0, m.t1), _pixels(fig, ax)

    def on_pixels(a: int, b: int, *series) -> np.ndarray:  # samples a..b that draw as all of them
        return a + _pixel_samples(m.times[a:b + 1], [y[a:b + 1] for y in series], span, pixels)

    for a, b in reg.runs():
        idx = on_pixels(a, b, reg.lower, reg.upper)
        ax.fill_between(m.times[idx], reg.lower[idx], reg.upper[idx], color=REGION_COLOR, edgecolor=REGION_EDGE,
                        linewidth=0.6, label=f"non-admissible, r_C = {r_c:g} m" if a == reg.runs()[0][0]
                        else None)
    if keep > r_c:
        wide = region(m, plan.robot.axis_xy, keep)
        for a, b in wide.runs():
            idx = on_pixels(a, b, wide.lower, wide.upper)
            for edge in (wide.lower[idx], wide.upper[idx]):
                ax.plot(m.times[idx], edge, color=REGION_EDGE, linewidth=0.8, linestyle="--")
    law = seg.joints[:, 0] if seg.joints is not None else None
    last = len(m.times) - 1
    if law is not None:
        lo, hi = corridor(region(m, plan.robot.axis_xy, keep), law, rail)
        idx = on_pixels(0, last, lo, hi, law)
        ax.fill_between(m.times[idx], lo[idx], hi[idx], color=CORRIDOR_COLOR, alpha=0.55, linewidth=0, zorder=0,
                        label="corridor kept")
        ax.plot(m.times[idx], law[idx], color=LAW_COLOR, linewidth=1.8, label=f"cart law, {plan.method}")
    elif cart is not None:
        idx = on_pixels(0, last, cart)
        ax.plot(m.times[idx], cart[idx], color=DIAGNOSTIC_COLOR, linewidth=1.4, linestyle="--",
                label="cart linear (shown only)")
    ax.plot([m.t0, m.t1], [m.q_start[0], m.q_end[0]], "o", color="k", markersize=4, label="taught cart",
            zorder=5)
    _mark_failure(ax, failing, seg.reason)
    lo_r, hi_r = rail
    pad = 0.05 * (hi_r - lo_r)
    ax.set_ylim(lo_r - pad, hi_r + pad)
    for y in rail:
        ax.axhline(y, color="0.6", linewidth=0.8, linestyle=":")
    ax.set_xlim(m.t0, m.t1)
    ax.set_ylabel("x_C [m]")
    ax.set_xlabel("t [s]")
    ax.legend(loc="center left", bbox_to_anchor=(1.0, 0.5), fontsize=7)
    ax.grid(alpha=0.3)
    return fig


def segment_clearance_figure(plan: Plan, seg: SegmentPlan, rows: np.ndarray | None,
                             failing: float | None = None, bands: tuple[float, float] = (0.0, 0.0),
                             warn_sin: float | None = None):
    """The flange's distance from joint 1's axis over time against r_C and r_C + margin; for
    arms with the UR structure, below it |sin q5| (wrist) and |sin q3| (elbow) against
    sin(band) of their bands and the warning level ``warn_sin``.

    Args:
        rows: The segment's rows (n+1, axes + 6) [m, rad] (its plan's, or a law that only shows
            a failure); None draws the bounds alone.
        bands: (wrist, elbow) bands [rad] (0: not constrained).
    """
    program, m, robot = plan.program, seg.motion, plan.robot
    ur = robot.analytic is not None
    k = robot.axes
    fig, axes = _segment_axes(f"{seg.label}: clearance" + (", wrist and elbow" if ur else ""),
                              panels=2 if ur else 1, height=2.1, legend_right=True)
    ax = axes[0]
    r_c, keep = float(program.singularity.radius), Bounds.of(program).clearance
    span, pixels = (m.t0, m.t1), _pixels(fig, ax)
    if rows is not None:
        finite = np.all(np.isfinite(rows), axis=1)
        clear = np.full(len(rows), np.nan)
        if finite.any():
            clear[finite] = robot.clearance(robot.flange_positions_world(rows[finite]), _cart(rows[finite], k))
        idx = _pixel_samples(m.times, [clear], span, pixels)
        ax.plot(m.times[idx], clear[idx], color=GUESS_COLOR, linewidth=1.5, label="flange to joint 1's axis")
    ax.axhline(r_c, color=FAIL_COLOR, linewidth=1.0, label=f"r_C = {r_c:g} m")
    if keep > r_c:
        ax.axhline(keep, color=FAIL_COLOR, linewidth=1.0, linestyle="--", label=f"r_C + margin = {keep:g} m")
    ax.set_ylim(bottom=0.0)
    ax.set_ylabel("clearance [m]")
    if ur:
        ax = axes[1]
        if rows is not None:
            wrist, elbow = np.abs(np.sin(rows[:, k + 4])), np.abs(np.sin(rows[:, k + 2]))
            idx = _pixel_samples(m.times, [wrist, elbow], span, pixels)
            ax.plot(m.times[idx], wrist[idx], color="C4", linewidth=1.3, label="wrist |sin q5|")
            ax.plot(m.times[idx], elbow[idx], color="C2", linewidth=1.3, label="elbow |sin q3|")
        for band, name, color in zip(bands, ("wrist", "elbow"), ("C4", "C2")):
            if band > 0:
                ax.axhline(np.sin(band), color=color, linestyle="--", linewidth=1.0,
                           label=f"{name} band sin({band:g})")
        if warn_sin is not None:
            ax.axhline(warn_sin, color="0.4", linestyle=":", linewidth=1.0, label=f"warning level {warn_sin:g}")
        ax.set_ylim(0.0, 1.05)
        ax.set_ylabel("|sin q|")
    for ax in axes:
        _mark_failure(ax, failing, seg.reason)
        ax.set_xlim(m.t0, m.t1)
        ax.legend(loc="center left", bbox_to_anchor=(1.0, 0.5), fontsize=7)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("t [s]")
    return fig


#: Smallest speed ratio shown on the (logarithmic) speed axis.
SPEED_RATIO_FLOOR = 1e-3
_SUPERSCRIPTS = str.maketrans("-0123456789", "\u207b\u2070\u00b9\u00b2\u00b3\u2074\u2075\u2076\u2077\u2078\u2079")


def _power_of_ten_formatter():
    """Tick labels 10⁻³, 10⁰, ... of a logarithmic axis in plain text (superscript digits):
    what matplotlib's default shows, without its mathtext parser (a large part of a figure's
    first rendering)."""
    import math

    from matplotlib.ticker import FuncFormatter

    def label(value, _position):
        if not value > 0:
            return ""
        power = math.log10(value)
        return "10" + str(round(power)).translate(_SUPERSCRIPTS) if abs(power - round(power)) < 1e-9 else ""

    return FuncFormatter(label)


def segment_speed_figure(plan: Plan, seg: SegmentPlan, rows: np.ndarray | None, failing: float | None = None):
    """Each arm joint's speed, and each cart axis's when it has a limit, as a fraction of its
    limit (logarithmic axis from :data:`SPEED_RATIO_FLOOR`, so slow motions keep their shape)."""
    m, robot = seg.motion, plan.robot
    k = robot.axes
    fig, (ax,) = _segment_axes(f"{seg.label}: joint speeds against their limits", height=2.6, legend_right=True)
    top = 1.0
    if rows is not None and len(rows) > 1:
        dt = np.diff(m.times)
        speeds = np.abs(np.diff(rows, axis=0)) / dt[:, None]
        mid = 0.5 * (m.times[1:] + m.times[:-1])
        limits = Bounds.of(plan.program).velocity_limits
        ratio = speeds[:, k:] / robot.velocity_limit
        drawn = [(a, speeds[:, a] / float(vmax)) for a, vmax in enumerate(limits[:k]) if vmax]
        shown = np.maximum(ratio, SPEED_RATIO_FLOOR)
        idx = _pixel_samples(mid, [c for _, c in drawn] + list(shown.T), (m.t0, m.t1), _pixels(fig, ax))
        for a, cart_ratio in drawn:
            ax.plot(mid[idx], cart_ratio[idx], color=CART_COLORS[a], linewidth=1.2,
                    linestyle="-" if k == 1 else "--", label=robot.cart_names[a])
        for j, name in enumerate(robot.joint_names):
            ax.plot(mid[idx], shown[idx, j], color=JOINT_COLORS[j + 1], linewidth=1.2, label=name)
        if np.isfinite(ratio).any():
            top = max(top, float(np.nanmax(ratio)))
    ax.axhline(1.0, color="k", linewidth=1.0, linestyle="--", label="limit")
    _mark_failure(ax, failing, seg.reason)
    ax.set_xlim(m.t0, m.t1)
    ax.set_yscale("log")
    ax.yaxis.set_major_formatter(_power_of_ten_formatter())
    ax.set_ylim(SPEED_RATIO_FLOOR, 2.0 * top)
    ax.set_ylabel("speed / limit")
    ax.set_xlabel("t [s]")
    ax.legend(loc="center left", bbox_to_anchor=(1.0, 0.5), fontsize=7)
    ax.grid(alpha=0.3)
    return fig


def png_bytes(fig, dpi: int = DPI) -> bytes:
    """The figure rendered as PNG."""
    import io

    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=dpi)
    return buffer.getvalue()


# -- public -------------------------------------------------------------------------------


def plot_comparison(comparison, out_dir, max_iterations: int | None = None,
                    staging: Staging | None = None) -> list[Path]:
    """Write the comparison's figures as PNGs into ``out_dir`` (created if missing), all or none;
    into ``staging`` when given (its commit writes them).

    Files (NAME = the program's name):
        NAME-cart-laws.png: region and each method's cart law (Figs. 2 and 5).
        NAME-variational-iterates.png: iterates from the linear and the rail guess (Figs. 3
            and 9), when ``variational`` was compared.
        NAME-joints-METHOD.png: joints against their taught targets per method (Figs. 6-8).

    Args:
        comparison: A :class:`~cobotplan.compare.Comparison`.
        out_dir: Folder for the PNGs.
        max_iterations: Iteration cap for the re-run variational iterates (None: the
            planner's default; the rail guess can need thousands, i.e. seconds).
        staging: The command's outputs, written together (None: these figures alone).

    Returns:
        The written paths, in that order.
    """
    if staging is None:
        with Staging() as own:
            plot_comparison(comparison, out_dir, max_iterations, own)
            return own.commit()
    out = staging.folder(Path(out_dir))
    name = _slug(comparison.program.display_name)
    plans = [r.plan for r in comparison.methods if r.plan is not None]
    planar = bool(plans) and plans[0].robot.axes > 1
    draw = _two_axis_figure if planar else _region_figure
    figures = [(draw(plans, f"{comparison.program.display_name}: cart laws and the singular region"),
                out / f"{name}-cart-laws.png")]
    # the iterates are the one-axis law's x_C samples
    variational = None if planar else next((p for p in plans if p.method == "variational"), None)
    if variational is not None:
        figures.append((_iterates_figure(variational, f"{comparison.program.display_name}: variational approach, "
                                                      f"alpha = {variational.program.planner.alpha:g}", max_iterations),
                        out / f"{name}-variational-iterates.png"))
    for plan in plans:
        figures.append((_joints_figure(plan, f"{comparison.program.display_name}: joints, {plan.method} approach"),
                        out / f"{name}-joints-{_slug(plan.method)}.png"))
    return _write_all(figures, staging)


def cart_law_figure(plan: Plan):
    """The figure of NAME-METHOD-cart-law.png: on one axis the region in (t, x_C) with the cart
    law; on two, the base's and the flange's paths from above with the disk round P, and x(t),
    y(t) against their corridors."""
    title = f"{plan.program.display_name}: {plan.method} approach"
    if plan.robot.axes > 1:
        return _two_axis_figure([plan], f"{title}, the cart's two axes round the singular disk")
    return _region_figure([plan], f"{title}, cart law and the singular region")


def plot_plan(plan: Plan, out_dir, staging: Staging | None = None) -> list[Path]:
    """Write NAME-METHOD-cart-law.png (region + cart law) and NAME-METHOD-joints.png into ``out_dir``
    (created if missing), both or neither; into ``staging`` when given (its commit writes them).

    On two cart axes the cart-law figure shows the base's and the flange's paths from above with
    the disk round P, and x(t), y(t) against their corridors (:func:`_two_axis_figure`).
    """
    if staging is None:
        with Staging() as own:
            plot_plan(plan, out_dir, own)
            return own.commit()
    out = staging.folder(Path(out_dir))
    name, method = _slug(plan.program.display_name), _slug(plan.method)
    title = f"{plan.program.display_name}: {plan.method} approach"
    return _write_all([
        (cart_law_figure(plan), out / f"{name}-{method}-cart-law.png"),
        (_joints_figure(plan, f"{title}, joints"), out / f"{name}-{method}-joints.png"),
    ], staging)
