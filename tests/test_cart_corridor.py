"""The corridor law's speed feasibility (cobotplan.cart.corridor): ``speed_reachable`` against sequential
propagation and scipy's LP, ``speed_needed`` against the exact minimum step through the intervals."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import linprog

from cobotplan.cart.corridor import speed_needed, speed_reachable


def _d1_matrix(n1):
    return np.diff(np.eye(n1), axis=0)


def _propagate(lo, hi, xs, xe, step):
    """Sequential forward propagation of the reachable interval (brute force)."""
    lo, hi = lo.copy(), hi.copy()
    lo[0] = hi[0] = xs
    lo[-1] = hi[-1] = xe
    a, b = xs, xs
    for i in range(1, len(lo)):
        a, b = max(lo[i], a - step), min(hi[i], b + step)
        if a > b + 1e-12:
            return False, i
    return True, -1


def _exact_min_step(lo, hi, xs, xe):
    """Smallest Lipschitz step of a law through the intervals: max (lo_i - hi_j) / |i - j|."""
    lo, hi = lo.copy(), hi.copy()
    lo[0] = hi[0] = xs
    lo[-1] = hi[-1] = xe
    if np.any(lo > hi):
        return math.inf
    i, j = np.meshgrid(np.arange(len(lo)), np.arange(len(lo)), indexing="ij")
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(i != j, (lo[:, None] - hi[None, :]) / np.abs(i - j), -np.inf)
    return max(0.0, float(ratio.max()))


def _random_corridor(rng, n):
    centre = np.cumsum(rng.normal(scale=0.05, size=n))
    width = rng.uniform(0.0, 0.3, n)
    lo, hi = centre - width, centre + width
    if n < 3:
        return lo, hi, float(centre[0]), float(centre[-1])
    # a blob: a stretch where the corridor jumps up
    a = int(rng.integers(1, n - 1))
    b = min(n - 1, a + int(rng.integers(1, max(2, n // 3))))
    jump = rng.uniform(-1.0, 1.0)
    lo[a:b] += jump
    hi[a:b] += jump
    return lo, hi, float(centre[0]), float(centre[-1])


def test_speed_reachable_matches_sequential_propagation():
    rng = np.random.default_rng(10)
    outcomes = set()
    for _ in range(400):
        n = int(rng.integers(2, 80))
        lo, hi, xs, xe = _random_corridor(rng, n)
        step = float(rng.uniform(0.0, 0.3))
        lo_in, hi_in = lo.copy(), hi.copy()
        got = speed_reachable(lo, hi, xs, xe, step)
        want = _propagate(lo, hi, xs, xe, step)
        assert got == want
        outcomes.add(got[0])
        assert np.array_equal(lo, lo_in) and np.array_equal(hi, hi_in)  # inputs not modified
    assert outcomes == {True, False}


def test_speed_reachable_agrees_with_an_lp():
    """Independent existence check: the feasibility LP |x_{i+1} - x_i| <= step, lo <= x <= hi."""
    rng = np.random.default_rng(11)
    for _ in range(40):
        n = int(rng.integers(3, 30))
        lo, hi, xs, xe = _random_corridor(rng, n)
        step = float(rng.uniform(0.02, 0.3))
        d1 = _d1_matrix(n)
        bounds = [(xs, xs)] + [(lo[i], hi[i]) if lo[i] <= hi[i] else (hi[i], hi[i] - 1.0)
                               for i in range(1, n - 1)] + [(xe, xe)]
        if any(b[0] > b[1] for b in bounds):
            continue
        res = linprog(np.zeros(n), A_ub=np.vstack([d1, -d1]), b_ub=np.full(2 * (n - 1), step),
                      bounds=bounds, method="highs")
        ok, _ = speed_reachable(lo, hi, xs, xe, step)
        if abs(_exact_min_step(lo, hi, xs, xe) - step) > 1e-9:  # away from the threshold
            assert ok == (res.status == 0)


def test_speed_needed_matches_the_exact_minimum():
    rng = np.random.default_rng(12)
    for _ in range(150):
        n = int(rng.integers(2, 60))
        lo, hi, xs, xe = _random_corridor(rng, n)
        dt = float(rng.uniform(0.01, 0.2))
        want = _exact_min_step(lo, hi, xs, xe) / dt
        got = speed_needed(lo, hi, xs, xe, dt)
        if math.isinf(want):
            assert math.isinf(got)
            continue
        assert got == pytest.approx(want, rel=1e-9, abs=1e-12)
        # and it is the threshold of the brute-force propagation
        assert _propagate(lo, hi, xs, xe, got * dt * (1 + 1e-7) + 1e-13)[0]
        if want > 1e-9:
            assert not _propagate(lo, hi, xs, xe, want * dt * (1 - 1e-7))[0]


# -- a waypoint where the flange rests but the cart cannot -------------------------------------------------------


def _ur5_arc_with(max_acceleration: float, folder):
    from pathlib import Path

    from cobotplan.program import load_program

    text = (Path(__file__).resolve().parent.parent / "programs" / "ur5_arc.yaml").read_text()
    assert "  limits: [0.0, 1.0]\n" in text
    path = folder / f"ur5_arc_{max_acceleration:g}.yaml"
    path.write_text(text.replace("  limits: [0.0, 1.0]\n",
                                 f"  limits: [0.0, 1.0]\n  max_acceleration: {max_acceleration}\n"))
    return load_program(path)


def test_a_cart_that_cannot_stop_where_the_flange_rests_passes_there_moving(tmp_path):
    """ur5_arc rests the flange at B (quintic, then trapezoidal). From rest at A, a cart that also rests
    at B must cover B - A in the 6 s of segment 1 with at least 4 (B - A) / T² of acceleration (half the
    time speeding up, half slowing down); under a lower limit the law passes B moving, and the rows keep
    the limit, the taught joints at B and the flange at rest there."""
    from cobotplan.plan import plan_program

    program = _ur5_arc_with(0.005, tmp_path)
    a_wp, b_wp = program.waypoints[0], program.waypoints[1]
    duration = b_wp.duration
    rest_to_rest = 4 * abs(b_wp.joints[0] - a_wp.joints[0]) / duration**2
    assert rest_to_rest == pytest.approx(0.00556, abs=1e-5) and rest_to_rest > 0.005
    plan = plan_program(program)
    assert plan.ok, plan.findings
    traj = plan.trajectory
    k = int(np.flatnonzero(np.isclose(traj.times, duration, rtol=0, atol=1e-12))[0])
    np.testing.assert_array_equal(traj.joints[k], b_wp.joints)  # the taught joints at B, exactly
    speed = (traj.joints[k + 1, 0] - traj.joints[k - 1, 0]) / (traj.times[k + 1] - traj.times[k - 1])
    assert abs(speed) > 1e-3  # the cart passes B at speed ...
    arm = (traj.joints[k + 1, 1:] - traj.joints[k - 1, 1:]) / (traj.times[k + 1] - traj.times[k - 1])
    assert np.abs(arm).max() > 1e-3  # ... so the arm moves there too ...
    flange = plan.robot.flange_positions_world(traj.joints[k - 1:k + 2])
    cart_moves = abs(traj.joints[k + 1, 0] - traj.joints[k - 1, 0])
    assert np.linalg.norm(flange[2] - flange[0]) < 0.05 * cart_moves  # ... and the flange is (nearly) still
    # the cart's acceleration from its rows (second differences), from rest before A
    x, t = traj.joints[:, 0], traj.times
    accel = np.diff(np.diff(x) / np.diff(t)) / (0.5 * (t[2:] - t[:-2]))
    assert np.abs(accel).max() <= 0.005 * (1 + 1e-3)
    warning = [w for _, w in plan.warnings if "passes" in w]
    assert warning == [f"at waypoint B (t = 6 s) the flange rests but the cart passes at {abs(speed):.3g} m/s: no "
                       "cart law within the cart's limits stops there, so the arm moves to hold the flange still"]


def test_a_cart_that_rests_where_it_can_is_not_warned_about_and_a_lower_limit_is_refused(tmp_path):
    from cobotplan.findings import Reason
    from cobotplan.plan import plan_program

    plan = plan_program(_ur5_arc_with(0.01, tmp_path))
    assert plan.ok and not [w for _, w in plan.warnings if "passes" in w]
    assert plan.segments[0].cart.at(np.array([6.0]))[1][0] == 0.0 == plan.segments[1].cart.at(np.array([6.0]))[1][0]
    refused = plan_program(_ur5_arc_with(0.004, tmp_path))
    assert not refused.ok and {f.reason for f in refused.findings} == {Reason.CART_LIMITS}


def test_a_release_in_vain_leaves_the_findings_and_the_laws_as_they_were(tmp_path):
    """ur10_cable_turn under 0.005 m/s^2: segment 2 has no law, resting at C2 or passing it; the release is
    tried and taken back, so segment 1 keeps its law (the one it has alone) and only segment 2 is refused."""
    from pathlib import Path

    from cobotplan.cart import solve
    from cobotplan.findings import Finding, Reason
    from cobotplan.plan import plan_program
    from cobotplan.program import load_program

    text = (Path(__file__).resolve().parent.parent / "programs" / "ur10_cable_turn.yaml").read_text()
    assert "  limits: [0.0, 1.2]\n" in text
    path = tmp_path / "cable.yaml"
    path.write_text(text.replace("  limits: [0.0, 1.2]\n", "  limits: [0.0, 1.2]\n  max_acceleration: 0.005\n"))
    plan = plan_program(load_program(path))
    assert [(s.motion.index, s.reason) for s in plan.segments] == [(1, None), (2, Reason.CART_LIMITS)]
    alone = solve(plan.problem.replace(motions=plan.problem.motions[:1]), "corridor").segments[0]
    assert not isinstance(alone, Finding)
    np.testing.assert_array_equal(plan.segments[0].cart.positions, alone.positions)


# -- a speed limit far above what the motion needs ------------------------------------------------------------


@pytest.mark.parametrize("max_velocity", [None, 0.1, 25.0, 100.0])
def test_a_generous_speed_limit_plans_as_no_limit_does(tmp_path, max_velocity):
    """The paper's line at a 0.05 s step plans without a speed limit; so it must under any larger one (a
    limit only removes laws from what no limit allows). The samples are padded for the cart's speed between
    them, and 25 m/s over 0.05 s is 1.25 m: padded by the limit the flange's disk covered the taught cart
    positions and the program was refused as a crossing. The rows keep clear of r_C and within the limit."""
    from pathlib import Path

    from props import check_trajectory
    from typer.testing import CliRunner

    from cobotplan.cli import app

    text = (Path(__file__).resolve().parent.parent / "programs" / "paper_ur10_line.yaml").read_text()
    assert "  step: 0.03947108742845865\n" in text and "  limits: [0.0, 1.0]\n" in text
    text = text.replace("  step: 0.03947108742845865\n", "  step: 0.05\n")
    if max_velocity is not None:
        text = text.replace("  limits: [0.0, 1.0]\n", f"  limits: [0.0, 1.0]\n  max_velocity: {max_velocity}\n")
    path, out = tmp_path / "paper.yaml", tmp_path / "paper.csv"
    path.write_text(text)
    result = CliRunner().invoke(app, ["plan", str(path), "-o", str(out)])
    assert result.exit_code == 0, result.output
    figures = check_trajectory(path, out)
    assert figures["min_clearance"] > 0.2
    rows = np.loadtxt(out, delimiter=",", skiprows=1)
    speed = np.abs(np.diff(rows[:, 1]) / np.diff(rows[:, 0]))
    assert max_velocity is None or speed.max() <= max_velocity


@pytest.mark.parametrize("max_velocity", [None, "[0.25, 0.15]", "[25, 25]", "[100, 0.15]"])
def test_a_generous_speed_limit_plans_as_no_limit_does_on_two_axes(tmp_path, max_velocity):
    """The same on a carriage: planar_ur5_costlier_way_round plans without speed limits and with its own;
    padded for 25 m/s its law needed 55 m/s^2 of acceleration and the program was refused."""
    from pathlib import Path

    from props import check_trajectory
    from typer.testing import CliRunner

    from cobotplan.cli import app

    text = (Path(__file__).resolve().parent.parent / "programs" / "planar_ur5_costlier_way_round.yaml").read_text()
    assert "  max_velocity: [0.25, 0.15]\n" in text
    text = text.replace("  max_velocity: [0.25, 0.15]\n", "" if max_velocity is None else
                        f"  max_velocity: {max_velocity}\n")
    path, out = tmp_path / "carriage.yaml", tmp_path / "carriage.csv"
    path.write_text(text)
    result = CliRunner().invoke(app, ["plan", str(path), "-o", str(out)])
    assert result.exit_code == 0, result.output
    check_trajectory(path, out)
    rows = np.loadtxt(out, delimiter=",", skiprows=1)
    if max_velocity is not None:
        for axis, limit in enumerate(yaml_list(max_velocity)):
            assert np.abs(np.diff(rows[:, 1 + axis]) / np.diff(rows[:, 0])).max() <= limit


def yaml_list(text: str) -> list[float]:
    return [float(v) for v in text.strip("[]").split(",")]


@pytest.mark.parametrize("name", ["paper_ur10_line", "ur10e_tool_mm_deg", "ur5_arc", "planar_ur5_costlier_way_round"])
def test_a_program_that_has_a_law_at_once_keeps_it(name):
    """The loose retry is only for programs the limits' padding refuses: one whose law the method finds at
    once gets exactly that law (the rows of every program that planned before are unchanged)."""
    from pathlib import Path

    from cobotplan.cart import corridor, planar, solve
    from cobotplan.plan import prepare, problem_for
    from cobotplan.program import load_program

    program = load_program(Path(__file__).resolve().parent.parent / "programs" / f"{name}.yaml")
    robot, motions = prepare(program)
    problem = problem_for(program, robot, motions)
    direct = (planar if problem.axes > 1 else corridor).solve(problem)
    law = solve(problem, "corridor")
    assert direct.ok and law.ok
    for a, b in zip(law.segments, direct.segments):
        np.testing.assert_array_equal(a.positions, b.positions)
