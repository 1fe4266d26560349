"""The comparison of the four methods (cobotplan.compare): the paper's (§4, Figs. 5-8) on its own case, the JSON
contract and the table; on a two-axis cart (``cart.axes: [x, y]``) the four methods, their figures recomputed from
the rows (speeds per axis against each axis's own limit, the path length in the plane), and the metamorphic case:
the paper's program with a y axis whose travel is [-1e-3, 1e-3] m around the taught y = 0 gives the one-axis
program's answer, within the tolerances stated at each test. The figures of a comparison are in
test_outputs_plots.py, the methods' own laws in test_cart_*.py."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import PROGRAMS
from two_axes import DEMO, Y_TIGHT, two_axis_twin

from cobotplan.bounds import WAYPOINT_TOLERANCE
from cobotplan.compare import compare_program, compare_table
from cobotplan.errors import InputError
from cobotplan.findings import Reason
from cobotplan.program import load_program

KEYS = {"method", "min_clearance", "avoids_singularity", "max_waypoint_error", "reaches_taught", "within_limits",
        "max_path_error", "max_joint_speed_ratio", "cart_travel", "seconds"}


@pytest.fixture(scope="module")
def paper():
    return compare_program(load_program(PROGRAMS / "paper_ur10_line.yaml"))


# -- the paper's verdicts ---------------------------------------------------------------------


def test_linear_enters_the_singular_region(paper):
    linear = paper.result("linear")
    assert not linear.avoids_singularity
    assert linear.min_clearance < paper.radius


def test_redundant_avoids_the_region_but_misses_the_taught_joints(paper):
    """Fig. 5c and Fig. 7: the cart keeps the flange out of the cylinder, P2's joints are not reached."""
    red = paper.result("redundant")
    assert red.avoids_singularity
    assert red.min_clearance > 0.2
    assert not red.reaches_taught
    assert red.max_waypoint_error > 0.1  # not a near miss: a different configuration
    assert red.max_path_error < 1e-4  # it does follow the taught line
    seg = red.plan.segments[0]
    assert np.all(np.isfinite(seg.joints))
    assert abs(seg.joints[-1, 0] - seg.motion.q_end[0]) > 0.1  # the cart ends far from its taught 0.75 m


@pytest.mark.parametrize("method", ["variational", "corridor"])
def test_variational_and_corridor_do_both(paper, method):
    r = paper.result(method)
    assert r.avoids_singularity
    assert r.reaches_taught
    assert r.max_waypoint_error <= WAYPOINT_TOLERANCE
    assert r.max_path_error < 1e-6


def test_figures_are_the_rows_own(paper):
    """Every figure recomputed here from the rows, independently of the measurement code."""
    vmax = paper.program.cart.max_velocity
    for r in paper.methods:
        assert r.complete
        seg = r.plan.segments[0]
        q, t = seg.joints, seg.motion.times
        speeds = np.abs(np.diff(q, axis=0)) / np.diff(t)[:, None]
        ratio = float((speeds[:, 1:] / r.plan.robot.velocity_limit).max())
        if vmax:
            ratio = max(ratio, float(speeds[:, 0].max()) / vmax)
        assert r.max_joint_speed_ratio == pytest.approx(ratio, rel=1e-12)
        assert r.cart_travel == pytest.approx(float(np.abs(np.diff(q[:, 0])).sum()), rel=1e-12)
        assert r.max_waypoint_error == pytest.approx(
            max(np.abs(q[0] - seg.motion.q_start).max(), np.abs(q[-1] - seg.motion.q_end).max()), abs=1e-15)
        assert 0.0 < r.seconds <= paper.seconds
    assert paper.result("corridor").cart_travel == pytest.approx(0.25, abs=1e-6)  # monotone law


# -- JSON and table ---------------------------------------------------------------------------


def test_json_has_exactly_the_documented_keys(paper):
    doc = paper.as_json()
    assert set(doc) == {"program", "methods"}
    assert doc["program"] == "paper-ur10-line"
    assert [m["method"] for m in doc["methods"]] == ["linear", "redundant", "variational", "corridor"]
    for m in doc["methods"]:
        assert set(m) == KEYS
        assert isinstance(m["avoids_singularity"], bool) and isinstance(m["reaches_taught"], bool)
        assert isinstance(m["within_limits"], bool)
        for key in KEYS - {"method", "avoids_singularity", "reaches_taught", "within_limits"}:
            assert isinstance(m[key], float)
    text = json.dumps(doc, allow_nan=False)
    assert json.loads(text) == doc


def test_infeasible_geometry_gives_null_figures():
    cmp = compare_program(PROGRAMS / "infeasible_endpoint_inside.yaml", methods=("linear", "redundant"))
    for r in cmp.methods:
        assert not r.complete and not r.avoids_singularity and not r.reaches_taught
        assert math.isnan(r.min_clearance)
    doc = cmp.as_json()
    json.dumps(doc, allow_nan=False)
    assert all(m["min_clearance"] is None and m["cart_travel"] is None for m in doc["methods"])
    assert all(set(m) == KEYS for m in doc["methods"])


def test_unknown_method_is_an_input_error():
    with pytest.raises(InputError, match="unknown method 'spline'"):
        compare_program(PROGRAMS / "paper_ur10_line.yaml", methods=("linear", "spline"))


def test_table_has_one_row_per_method_and_units(paper):
    from rich.console import Console

    table = compare_table(paper)
    assert table.row_count == 4
    headers = [c.header for c in table.columns]
    assert "min clearance m" in headers and "cart travel m" in headers and "time s" in headers
    console = Console(width=200, record=True)
    console.print(table)
    text = console.export_text()
    for method in ("linear", "redundant", "variational", "corridor"):
        assert method in text


# -- two cart axes: the comparison on a demo program -----------------------------------------------------------


METHODS = ("linear", "redundant", "variational", "corridor")


@pytest.fixture(scope="module")
def demo_path(tmp_path_factory):
    path = tmp_path_factory.mktemp("two_axes") / "planar_try.yaml"
    path.write_text(DEMO)
    return path


@pytest.fixture(scope="module")
def demo(demo_path):
    return compare_program(load_program(demo_path))


@pytest.fixture(scope="module")
def paper_pair(tmp_path_factory):
    """The paper's program and its two-axis twin with y held in [-1e-3, 1e-3] m, compared."""
    twin = two_axis_twin(PROGRAMS / "paper_ur10_line.yaml", tmp_path_factory.mktemp("twin") / "twin.yaml")
    return (compare_program(load_program(PROGRAMS / "paper_ur10_line.yaml")),
            compare_program(load_program(twin)))


def test_demo_runs_all_four_methods(demo):
    assert [r.method for r in demo.methods] == list(METHODS)
    for r in demo.methods:
        assert r.complete, r.findings
        assert r.cart_names == ("cart_x", "cart_y")
        assert all(math.isfinite(v) for v in (r.min_clearance, r.max_joint_speed_ratio, r.cart_travel))
    for method in ("linear", "variational", "corridor"):
        r = demo.result(method)
        assert r.avoids_singularity and r.reaches_taught and r.max_waypoint_error <= WAYPOINT_TOLERANCE


def test_demo_figures_are_the_rows_own(demo):
    """Each axis's speed over its own limit (0.3 and 0.2 m/s), the arm's over its limits, and the path
    length of the carriage in the plane, recomputed from the rows."""
    limits = np.array([0.3, 0.2])
    for r in demo.methods:
        seg = r.plan.segments[0]
        q, t = seg.joints, seg.motion.times
        assert q.shape[1] == 8
        speeds = np.abs(np.diff(q, axis=0)) / np.diff(t)[:, None]
        axis_ratio = speeds[:, :2].max(axis=0) / limits
        arm_ratio = float((speeds[:, 2:] / r.plan.robot.velocity_limit).max())
        assert r.cart_speed_ratios == pytest.approx(tuple(axis_ratio), rel=1e-12)
        assert r.max_joint_speed_ratio == pytest.approx(max(arm_ratio, *axis_ratio), rel=1e-12)
        steps = np.diff(q[:, :2], axis=0)
        assert r.cart_travel == pytest.approx(float(np.hypot(steps[:, 0], steps[:, 1]).sum()), rel=1e-12)
        assert r.max_waypoint_error == pytest.approx(
            max(np.abs(q[0] - seg.motion.q_start).max(), np.abs(q[-1] - seg.motion.q_end).max()), abs=1e-15)
    # the redundant scheme moves y (the null space pulls it to the middle of its travel): a real second axis
    assert demo.result("redundant").cart_speed_ratios[1] > 0.01


def test_demo_json_and_table_name_the_axes(demo):
    doc = demo.as_json()
    text = json.dumps(doc, allow_nan=False)
    assert json.loads(text) == doc
    for m, r in zip(doc["methods"], demo.methods):
        assert set(m) == KEYS | {"cart_speed_ratios"}
        assert list(m["cart_speed_ratios"]) == ["cart_x", "cart_y"]
        assert m["cart_speed_ratios"]["cart_y"] == pytest.approx(r.cart_speed_ratios[1], rel=1e-15)
    from rich.console import Console

    table = compare_table(demo)
    headers = [c.header for c in table.columns]
    assert "cart_x,cart_y path m" in headers
    assert "cart_x speed / limit" in headers and "cart_y speed / limit" in headers
    assert "cart travel m" not in headers
    console = Console(width=250, record=True)
    console.print(table)
    text = console.export_text()
    assert all(method in text for method in METHODS)


def test_one_axis_json_and_table_keep_their_columns():
    cmp = compare_program(PROGRAMS / "ur3_line.yaml", methods=("linear",))
    assert set(cmp.as_json()["methods"][0]) == KEYS
    headers = [c.header for c in compare_table(cmp).columns]
    assert "cart travel m" in headers and not any("cart_x" in h for h in headers)


def test_cli_compare_json_on_two_axes(demo_path):
    run = subprocess.run([sys.executable, "-m", "cobotplan", "compare", str(demo_path), "--json"],
                         capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    doc = json.loads(run.stdout)
    assert [m["method"] for m in doc["methods"]] == list(METHODS)
    assert "Traceback" not in run.stderr


# -- two cart axes, metamorphic: y held near 0 gives the one-axis answer --------------------------------------


def test_linear_on_the_tight_twin_is_the_one_axis_linear(paper_pair):
    """Taught y = 0 at both ends: the linear law's y is 0 throughout and the rows are the one-axis rows,
    so every figure agrees to rounding (measured: exactly)."""
    one, two = (c.result("linear") for c in paper_pair)
    q1, q2 = one.plan.segments[0].joints, two.plan.segments[0].joints
    assert np.all(q2[:, 1] == 0.0)
    np.testing.assert_allclose(q2[:, [0, *range(2, 8)]], q1, rtol=0, atol=1e-12)
    for key in ("min_clearance", "max_waypoint_error", "max_path_error", "max_joint_speed_ratio", "cart_travel"):
        assert getattr(two, key) == pytest.approx(getattr(one, key), rel=1e-12, abs=1e-15), key
    assert (two.avoids_singularity, two.reaches_taught) == (one.avoids_singularity, one.reaches_taught)


def test_variational_on_the_tight_twin_agrees_with_the_one_axis_law(paper_pair):
    """The two-axis law may use y's ±1 mm, and its density is the radial cone (not the one-axis tent),
    so it is not the one-axis law exactly. Tolerances (measured in brackets): the verdicts equal;
    min clearance within 1e-6 m (3e-11: both sit on the density's edge, r_C + 1 mm); path error
    within 1e-9 m (equal); joint speed ratio within 2 % (0.55 %); travel within 1 mm (0.04 mm);
    x at every row within 5 mm of the one-axis x (1.3 mm); y inside its travel."""
    one, two = (c.result("variational") for c in paper_pair)
    assert two.complete and two.avoids_singularity == one.avoids_singularity
    assert two.reaches_taught == one.reaches_taught is True
    assert two.min_clearance == pytest.approx(one.min_clearance, abs=1e-6)
    assert two.max_path_error == pytest.approx(one.max_path_error, abs=1e-9)
    assert two.max_waypoint_error <= WAYPOINT_TOLERANCE
    assert two.max_joint_speed_ratio == pytest.approx(one.max_joint_speed_ratio, rel=0.02)
    assert two.cart_travel == pytest.approx(one.cart_travel, abs=1e-3)
    q1, q2 = one.plan.segments[0].joints, two.plan.segments[0].joints
    assert float(np.max(np.abs(q2[:, 0] - q1[:, 0]))) < 5e-3
    assert np.all((q2[:, 1] >= Y_TIGHT[0]) & (q2[:, 1] <= Y_TIGHT[1]))


def test_corridor_and_redundant_on_the_tight_twin_keep_the_one_axis_verdicts(paper_pair):
    """Not part of the metamorphic claim for their numbers, but their verdicts carry over: the corridor
    does both, the redundant scheme avoids the region and misses the taught joints (Fig. 7)."""
    for method in ("corridor", "redundant"):
        one, two = (c.result(method) for c in paper_pair)
        assert (two.avoids_singularity, two.reaches_taught) == (one.avoids_singularity, one.reaches_taught)


# -- two cart axes: the taught ends --------------------------------------------------------------------------


def test_taught_ends_are_judged_at_the_taught_y(tmp_path):
    """The flange is 0.31 m from the axis at the taught (x, y) = (0.5, 0.2) but would be 0.11 m from it with
    the carriage at y = 0: the paper's methods plan the segment (no start-inside), as the corridor does."""
    path = tmp_path / "clear_at_taught_y.yaml"
    path.write_text(DEMO.replace("[0.5, 0.1, -1.23,", "[0.5, 0.2, -2.125,").replace("[0.7, 0.1, -1.0,",
                                                                                  "[0.7, 0.2, -1.9,"))
    cmp = compare_program(load_program(path))
    for r in cmp.methods:
        assert r.complete, (r.method, r.findings)
    robot = cmp.methods[0].plan.robot
    motion = cmp.methods[0].plan.segments[0].motion
    assert float(robot.clearance(motion.positions[:1], motion.q_start[None, :2])[0]) > 0.3
    assert cmp.result("linear").min_clearance > 0.3


def test_a_taught_end_inside_is_refused_on_two_axes(tmp_path):
    """The one-axis program whose waypoint E2 is 0.18 m from the axis, on two axes with y = 0: the same
    end-inside finding for the paper's methods."""
    path = two_axis_twin(PROGRAMS / "infeasible_endpoint_inside.yaml", tmp_path / "inside.yaml", (-0.4, 0.4))
    cmp = compare_program(load_program(path), methods=("linear", "redundant", "variational"))
    for r in cmp.methods:
        assert not r.complete
        reasons = {f.reason for f in r.plan.findings}
        assert Reason.END_INSIDE in reasons and Reason.START_INSIDE in reasons


def test_in_limits_is_false_for_a_method_whose_rows_break_the_cart_s_acceleration():
    """hung_pitch_yaw: every verdict of variational but 'in limits' is good; its rows' own second differences
    show the cart over cart.max_acceleration, and the corridor's keep it."""
    path = Path(__file__).resolve().parent / "data" / "edge" / "hung_pitch_yaw.yaml"
    result = compare_program(load_program(path), ("variational", "corridor"))
    limit = load_program(path).cart.max_acceleration
    for r in result.methods:
        assert r.avoids_singularity and r.reaches_taught
        # the whole program's rows, at rest before the first and after the last (the cart stands there)
        t = np.concatenate([seg.motion.times[1 if j else 0:] for j, seg in enumerate(r.plan.segments)])
        x = np.concatenate([seg.joints[1 if j else 0:, 0] for j, seg in enumerate(r.plan.segments)])
        dt = t[1] - t[0]
        t, x = np.concatenate(([t[0] - dt], t, [t[-1] + dt])), np.concatenate(([x[0]], x, [x[-1]]))
        accel = np.diff(np.diff(x) / np.diff(t)) / (0.5 * (t[2:] - t[:-2]))
        peak = float(np.abs(accel).max())
        assert r.within_limits == (peak <= limit * (1 + 1e-3)), (r.method, peak)
    assert not result.result("variational").within_limits and result.result("corridor").within_limits
    assert "in limits" in "".join(c.header for c in compare_table(result).columns)
