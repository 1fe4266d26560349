"""The figures (cobotplan.outputs.plots): they are drawn, and what they draw is the plan's, checked against
computations made here; mostly on a planar cart (``cart.axes: [x, y]``), and the paper's comparison, a multi-segment
plan and the corridor of a one-axis plan.

- The view from above: joint 1's axis is the carriage path plus ``axis_xy``; P's path is the forward
  kinematics of the plan's rows; the disks sit on P with radius r_C + margin.
- x(t) and y(t): the forbidden slice is compared with a brute-force scan of the disk at the other
  axis's value; the laws keep out of it and inside their travel.
- The law of a refused segment is drawn dashed on both axes; a failing write leaves no file.

The programs are tests/data/two_axes/ (tests/data/two_axes/generate.py).
"""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest
from conftest import PROGRAMS
from matplotlib.patches import Circle
from typer.testing import CliRunner

from cobotplan.cli import app
from cobotplan.compare import compare_program
from cobotplan.outputs import plots
from cobotplan.plan import plan_program
from cobotplan.program import load_program
from cobotplan.verify import Bounds

ROOT = Path(__file__).resolve().parent.parent
DATA = ROOT / "tests" / "data" / "two_axes"
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
runner = CliRunner()


@pytest.fixture(scope="module")
def near():
    """The base overtakes the flange on the near side, then carries the arm on (two segments)."""
    plan = plan_program(load_program(DATA / "overtake_near.yaml"))
    assert plan.ok and plan.robot.axes == 2
    return plan


#: The mount's offset on the carriage in the shifted case [m]: joint 1's axis is then off the carriage's origin.
MOUNT_OFFSET = (0.15, -0.1)


@pytest.fixture(scope="module", params=["as taught", "mount offset"])
def drawn(request, tmp_path_factory):
    """(plan, its cart-law figure) of the near overtake, with the arm mounted at the carriage's origin or
    off it (the same law relative to the carriage; every world position shifted by the offset)."""
    program = DATA / "overtake_near.yaml"
    if request.param == "mount offset":
        mx, my = MOUNT_OFFSET
        mounted = f"robot: {{model: ur10, mount: {{xyz: [{mx}, {my}, 0]}}}}"
        text = program.read_text().replace("robot: {model: ur10}", mounted)
        program = tmp_path_factory.mktemp("mounted") / "overtake_mounted.yaml"
        program.write_text(text)
    plan = plan_program(load_program(program))
    assert plan.ok
    assert np.allclose(plan.robot.axis_xy, MOUNT_OFFSET if request.param == "mount offset" else (0.0, 0.0))
    return plan, plots.cart_law_figure(plan)


def _axes(fig, ylabel: str):
    return next(ax for ax in fig.axes if ax.get_ylabel() == ylabel)


def _lines(ax, gid: str):
    return [line for line in ax.get_lines() if line.get_gid() == gid]


def _xy(line) -> np.ndarray:
    return np.column_stack([np.asarray(line.get_xdata(), float), np.asarray(line.get_ydata(), float)])


# -- the figures are written -----------------------------------------------------------------------------------


def test_plot_plan_writes_the_two_axis_figures(near, tmp_path):
    paths = plots.plot_plan(near, tmp_path / "out")
    assert [p.name for p in paths] == ["overtake-near-corridor-cart-law.png", "overtake-near-corridor-joints.png"]
    for p in paths:
        assert p.read_bytes()[:8] == PNG_MAGIC and p.stat().st_size > 20_000
    assert sorted(x.name for x in (tmp_path / "out").iterdir()) == sorted(p.name for p in paths)  # no temporary files


def test_plan_plot_on_the_command_line(tmp_path):
    result = runner.invoke(app, ["plan", str(DATA / "planar_try.yaml"), "--plot", str(tmp_path)])
    assert result.exit_code == 0, result.output
    for name in ("planar-try-corridor-cart-law.png", "planar-try-corridor-joints.png"):
        assert f"wrote {tmp_path / name}" in result.output
        assert (tmp_path / name).read_bytes()[:8] == PNG_MAGIC


def test_plot_comparison_draws_a_row_per_method_on_two_axes(near, tmp_path):
    """One row (from above, x(t), y(t)) per method's plan; the variational iterates (a one-axis law) are not drawn."""
    from types import SimpleNamespace

    linear = plan_program(near.program, "linear")
    # one way round P needs the corridor; past B the linear law only steps the cart's speed there
    assert not linear.segments[0].ok
    assert {f.reason.value for f in linear.segments[1].findings} <= {"cart-limits"}
    comparison = SimpleNamespace(program=near.program, methods=[SimpleNamespace(plan=p) for p in (linear, near)])
    paths = plots.plot_comparison(comparison, tmp_path)
    assert [p.name for p in paths] == ["overtake-near-cart-laws.png", "overtake-near-joints-linear.png",
                                       "overtake-near-joints-corridor.png"]
    assert all(p.read_bytes()[:8] == PNG_MAGIC for p in paths)
    fig = plots._two_axis_figure([linear, near], "compared")
    planes = [ax for ax in fig.axes if ax.get_ylabel() == "y [m] (world)"]
    assert len(planes) == 2
    assert [len(_lines(ax, "base-path")) for ax in planes] == [2, 2]  # each segment with rows, refused or not
    for line, seg in zip(_lines(planes[0], "base-path"), linear.segments):
        assert np.array_equal(_xy(line), seg.joints[:, :2])


def test_a_one_axis_plan_keeps_its_region_figure():
    plan = plan_program(load_program(ROOT / "programs" / "ur10_multi_segment.yaml"))
    fig = plots.cart_law_figure(plan)
    assert [ax.get_ylabel() for ax in fig.axes] == ["x_C [m]"]
    assert not any(line.get_gid() for ax in fig.axes for line in ax.get_lines())


# -- the view from above ---------------------------------------------------------------------------------------


def test_the_base_path_is_the_carriage_path_plus_joint_1s_axis(drawn):
    near, figure = drawn
    plane = _axes(figure, "y [m] (world)")
    axis_xy = near.robot.axis_xy
    bases, flanges = _lines(plane, "base-path"), _lines(plane, "flange-path")
    assert len(bases) == len(flanges) == len(near.segments) == 2
    keep = Bounds.of(near.program).clearance
    for seg, base, flange in zip(near.segments, bases, flanges):
        assert np.array_equal(_xy(base), seg.joints[:, :2] + axis_xy)
        # P's path is where the plan's rows put the flange (forward kinematics)
        assert np.allclose(_xy(flange), near.robot.flange_positions_world(seg.joints)[:, :2], atol=1e-6)
        # the base keeps r_C + margin from P at every sample
        assert np.min(np.linalg.norm(_xy(base) - _xy(flange), axis=1)) >= keep - 1e-9
    # it does step sideways round the flange: the base leaves y = 0 by more than the flange's offset from it
    assert np.min(_xy(bases[0])[:, 1] - axis_xy[1]) < -0.1
    taught = [np.asarray(w.joints[:2]) + axis_xy for w in near.program.waypoints]
    assert np.allclose(_xy(_lines(plane, "taught-base")[0]), taught, atol=0)
    names = {t.get_text() for t in plane.texts}
    assert names == {"A", "B", "C"}


def test_the_disks_sit_on_p_with_radius_r_c_plus_margin(drawn):
    near, figure = drawn
    plane = _axes(figure, "y [m] (world)")
    disks = [p for p in plane.patches if isinstance(p, Circle)]
    assert len(disks) == plots.DISK_INSTANTS
    keep = Bounds.of(near.program).clearance
    assert keep == pytest.approx(0.21)
    samples = np.vstack([s.motion.positions[:, :2] for s in near.segments])
    for disk in disks:
        assert disk.get_radius() == keep
        assert np.min(np.linalg.norm(samples - np.asarray(disk.get_center()), axis=1)) < 1e-12
    # the first and the last at the program's ends
    first, last = near.segments[0].motion.positions[0, :2], near.segments[-1].motion.positions[-1, :2]
    assert np.array_equal(disks[0].get_center(), first) and np.array_equal(disks[-1].get_center(), last)


# -- each axis against its corridor ----------------------------------------------------------------------------


def _brute_force_slice(own_world: float, other_world: float, p_own: float, p_other: float, radius: float,
                       axis_offset: float, grid: float = 1e-5) -> tuple[float, float]:
    """The cart values u [m] of one axis whose joint-1 axis (u + axis_offset, other_world) lies within ``radius``
    of P, by scanning a grid round P: (min, max), NaN when none."""
    u = np.arange(p_own - axis_offset - 1.0, p_own - axis_offset + 1.0, grid)
    inside = np.hypot(u + axis_offset - p_own, other_world - p_other) < radius
    return (float(u[inside].min()), float(u[inside].max())) if inside.any() else (math.nan, math.nan)


@pytest.mark.parametrize("axis", [0, 1])
def test_the_forbidden_slice_is_the_disk_s_chord_at_the_other_axis(drawn, axis):
    near, figure = drawn
    ax = _axes(figure, f"cart {'xy'[axis]} [m]")
    name = "xy"[axis]
    lowers, uppers = _lines(ax, f"forbidden-{name}-lower"), _lines(ax, f"forbidden-{name}-upper")
    assert len(lowers) == len(uppers) == 2
    keep = Bounds.of(near.program).clearance
    axis_xy = near.robot.axis_xy
    present = absent = 0
    for seg, lower, upper in zip(near.segments, lowers, uppers):
        t = seg.motion.times
        assert np.array_equal(lower.get_xdata(), t) and np.array_equal(upper.get_xdata(), t)
        lo, hi = np.asarray(lower.get_ydata(), float), np.asarray(upper.get_ydata(), float)
        p = near.robot.flange_positions_world(seg.joints)
        for k in range(0, len(t), 10):
            other_world = seg.joints[k, 1 - axis] + axis_xy[1 - axis]
            a, b = _brute_force_slice(seg.joints[k, axis], other_world, p[k, axis], p[k, 1 - axis], keep, axis_xy[axis])
            if math.isnan(a):
                assert math.isnan(lo[k]) and math.isnan(hi[k]), (seg.label, t[k])
                absent += 1
            else:
                assert lo[k] == pytest.approx(a, abs=2e-5) and hi[k] == pytest.approx(b, abs=2e-5), (seg.label, t[k])
                present += 1
    assert present > 10 and (axis == 0 or absent > 10)  # y is free while the base is far from P in x


@pytest.mark.parametrize("axis", [0, 1])
def test_each_law_keeps_out_of_its_slice_and_inside_its_travel(drawn, axis):
    near, figure = drawn
    name = "xy"[axis]
    ax = _axes(figure, f"cart {name} [m]")
    laws = _lines(ax, f"law-{name}")
    lo_travel, hi_travel = near.program.cart.travel[axis]
    for seg, law, lower, upper in zip(near.segments, laws, _lines(ax, f"forbidden-{name}-lower"),
                                      _lines(ax, f"forbidden-{name}-upper")):
        x = np.asarray(law.get_ydata(), float)
        assert np.array_equal(law.get_xdata(), seg.motion.times) and np.array_equal(x, seg.joints[:, axis])
        lo, hi = np.asarray(lower.get_ydata(), float), np.asarray(upper.get_ydata(), float)
        there = np.isfinite(lo)
        assert np.all((x[there] <= lo[there] + 1e-9) | (x[there] >= hi[there] - 1e-9))
        assert np.all((x >= lo_travel - 1e-12) & (x <= hi_travel + 1e-12))
    taught = _xy(_lines(ax, f"taught-{name}")[0])
    assert np.allclose(taught, [(t, w.joints[axis]) for t, w in zip(near.program.times, near.program.waypoints)],
                       atol=0)


def test_forbidden_slice_by_hand():
    lower, upper = plots.forbidden_slice(np.array([1.0, 1.0, 1.0]), np.zeros(3), np.array([0.3, 0.5, -0.4]), 0.5)
    assert np.allclose(lower[[0, 2]], [0.6, 0.7]) and np.allclose(upper[[0, 2]], [1.4, 1.3])
    assert math.isnan(lower[1]) and math.isnan(upper[1])  # tangent: nothing forbidden


def test_the_joints_figure_puts_both_cart_axes_on_top(near):
    fig = plots._joints_figure(near, "joints")
    top, bottom = fig.axes[:2]
    labelled = {line.get_label(): line for line in top.get_lines() if not line.get_label().startswith("_")}
    assert set(labelled) == {"cart_x", "cart_y"}
    seg = near.segments[0]
    for k, name in enumerate(("cart_x", "cart_y")):
        assert np.array_equal(labelled[name].get_ydata(), seg.joints[:, k])
    arm = {line.get_label(): line for line in bottom.get_lines() if not line.get_label().startswith("_")}
    for j, name in enumerate(near.robot.joint_names, start=1):
        assert np.array_equal(arm[f"q{j} {name}"].get_ydata(), seg.joints[:, 1 + j])


# -- the report's per-segment figures --------------------------------------------------------------------------


def test_the_clearance_figure_measures_from_the_moved_axis(near):
    seg = near.segments[0]
    fig = plots.segment_clearance_figure(near, seg, seg.joints)
    line = next(li for li in fig.axes[0].get_lines() if li.get_label() == "flange to joint 1's axis")
    p = near.robot.flange_positions_world(seg.joints)
    expected = np.hypot(*(p[:, :2] - near.robot.axis_xy - seg.joints[:, :2]).T)
    assert np.allclose(line.get_ydata(), expected, atol=1e-12)
    assert expected.min() >= Bounds.of(near.program).clearance - 1e-9 and expected.min() < 0.22
    wrist = next(li for li in fig.axes[1].get_lines() if li.get_label() == "wrist |sin q5|")
    assert np.allclose(wrist.get_ydata(), np.abs(np.sin(seg.joints[:, 6])))


def test_the_speed_figure_has_each_cart_axis_over_its_own_limit(near):
    seg = near.segments[0]
    fig = plots.segment_speed_figure(near, seg, seg.joints)
    lines = {li.get_label(): li for li in fig.axes[0].get_lines()}
    dt = np.diff(seg.motion.times)
    for k, (name, vmax) in enumerate((("cart_x", 0.25), ("cart_y", 0.1))):
        assert np.allclose(lines[name].get_ydata(), np.abs(np.diff(seg.joints[:, k])) / dt / vmax)
        assert max(lines[name].get_ydata()) <= 1.0 + 1e-6


# -- the law of a refused segment, shown only ------------------------------------------------------------------


def test_the_shown_only_law_is_drawn_dashed_on_both_axes(tmp_path):
    from cobotplan.outputs.report import segment_views

    plan = plan_program(load_program(DATA / "overtake_crossing.yaml"))
    (view,) = segment_views(plan)
    assert view.shown_only
    fig = plots.segment_region_figure(plan, view.plan, view.rows[:, :2], view.failing)
    for axis, name in enumerate("xy"):
        (law,) = _lines(_axes(fig, f"cart {name} [m]"), f"law-{name}")
        assert law.get_linestyle() == "--" and np.array_equal(law.get_ydata(), view.rows[:, axis])
    (base,) = _lines(_axes(fig, "y [m] (world)"), "base-path")
    assert np.array_equal(_xy(base), view.rows[:, :2] + plan.robot.axis_xy)


# -- the two-axis test programs are their generator's (tests/data/two_axes/generate.py) ------------------------------


def test_the_test_programs_are_the_generator_s():
    spec = importlib.util.spec_from_file_location("two_axes_generate", DATA / "generate.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    for variant in module.VARIANTS:
        assert (DATA / f"overtake_{variant}.yaml").read_text() == module.program_text(variant), variant
    near_b, far_b = (load_program(DATA / f"overtake_{v}.yaml").waypoints[1].joints for v in ("near", "far"))
    assert abs(far_b[2] - near_b[2]) == pytest.approx(2 * math.pi, abs=0.05)  # the far side: a turn of joint 1 more


# -- the paper's comparison and a multi-segment plan (one cart axis) ---------------------------------------------


@pytest.fixture(scope="module")
def paper():
    return compare_program(load_program(PROGRAMS / "paper_ur10_line.yaml"))


def _is_png(path) -> bool:
    with open(path, "rb") as fh:
        return fh.read(8) == PNG_MAGIC


def test_plot_comparison_writes_the_papers_figures(paper, tmp_path):
    from cobotplan.outputs.plots import plot_comparison

    paths = plot_comparison(paper, tmp_path, max_iterations=150)  # capped: the rail guess needs thousands
    names = [p.name for p in paths]
    assert names == ["paper-ur10-line-cart-laws.png", "paper-ur10-line-variational-iterates.png",
                     "paper-ur10-line-joints-linear.png", "paper-ur10-line-joints-redundant.png",
                     "paper-ur10-line-joints-variational.png", "paper-ur10-line-joints-corridor.png"]
    for p in paths:
        assert p.is_file() and _is_png(p)
        assert p.stat().st_size > 20_000
    assert sorted(x.name for x in tmp_path.iterdir()) == sorted(names)  # no temporary files left


def test_plot_plan_multi_segment(tmp_path):
    from cobotplan.outputs.plots import plot_plan
    from cobotplan.plan import plan_program

    plan = plan_program(load_program(PROGRAMS / "ur10_multi_segment.yaml"), "corridor")
    paths = plot_plan(plan, tmp_path / "new" / "folder")
    assert [p.name for p in paths] == ["ur10-multi-segment-corridor-cart-law.png",
                                       "ur10-multi-segment-corridor-joints.png"]
    assert all(_is_png(p) and p.stat().st_size > 10_000 for p in paths)


def test_a_failing_plot_leaves_no_file(paper, tmp_path, monkeypatch):
    from matplotlib.figure import Figure

    from cobotplan.outputs.plots import plot_plan

    calls = {"n": 0}
    original = Figure.savefig

    def flaky(self, fh, *args, **kwargs):
        calls["n"] += 1
        if calls["n"] == 2:
            fh.write(b"\x89PNG partial")
            raise OSError("disk full")
        return original(self, fh, *args, **kwargs)

    monkeypatch.setattr(Figure, "savefig", flaky)
    with pytest.raises(OSError, match="disk full"):
        plot_plan(paper.result("corridor").plan, tmp_path)
    assert list(tmp_path.iterdir()) == []


# -- the corridor of a one-axis plan ---------------------------------------------------------------------------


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
