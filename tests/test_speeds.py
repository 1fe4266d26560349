"""Joint-speed rows (cobotplan.speeds): where no wider berth slows the arm's joints enough, the
corridor's law keeps rows on their speeds, linearised around the law before."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from props import check_trajectory, read_csv
from typer.testing import CliRunner

import cobotplan.plan as plan_module
from cobotplan.cart.qp import Rows
from cobotplan.cart.spline import HermiteSpline, PlanarSpline, pair_rows
from cobotplan.cli import app
from cobotplan.ik import BaseTargets
from cobotplan.ik import solve as solve_ik
from cobotplan.plan import plan_program
from cobotplan.program import load_program
from cobotplan.speeds import SPEED_MARGIN, WATCHED, joint_speed_rows

runner = CliRunner()
DATA = Path(__file__).resolve().parent / "data"
FAST_TURN = DATA / "edge" / "fast_turn.yaml"
FAST_TURN_XY = DATA / "two_axes" / "fast_turn_xy.yaml"
HUNG_FAST_LINE = DATA / "edge" / "hung_fast_line.yaml"
FAST_CROSS = DATA / "edge" / "fast_cross.yaml"


def _with_duration(tmp_path: Path, seconds: float) -> Path:
    path = tmp_path / f"fast_turn_{seconds:g}.yaml"
    path.write_text(FAST_TURN.read_text().replace("duration: 1.8", f"duration: {seconds:g}"))
    return path


def _planned_rows(path: Path, tmp_path: Path) -> tuple[dict, np.ndarray]:
    """Plan ``path`` to a CSV, assert the tests' own checks on it (FK on the taught primitive, the
    taught joints at the waypoints, clearance, every joint's speed between rows within the model's
    limit); its figures and rows."""
    out = tmp_path / f"{path.stem}.csv"
    result = runner.invoke(app, ["plan", str(path), "-o", str(out)])
    assert result.exit_code == 0, result.output
    figures = check_trajectory(path, out)
    assert figures["max_joint_speed_ratio"] <= 1.0
    return figures, read_csv(out)[1]


def _without_rows(path: Path, tmp_path: Path, monkeypatch) -> str:
    """What ``plan`` says of ``path`` with no rounds of joint-speed rows (it must refuse)."""
    monkeypatch.setattr(plan_module, "SPEED_ROUNDS", 0)
    result = runner.invoke(app, ["plan", str(path), "-o", str(tmp_path / "without.csv")])
    assert result.exit_code == 1
    return result.output


def _cart_accelerations(rows: np.ndarray, axes: int) -> np.ndarray:
    """Each cart axis's second differences over the rows' uniform step², at rest before and after."""
    t, cart = rows[:, 0], rows[:, 1:1 + axes]
    dt = t[1] - t[0]
    assert np.allclose(np.diff(t), dt)
    padded = np.vstack([cart[:1], cart, cart[-1:]])
    return np.abs(np.diff(padded, n=2, axis=0)) / dt**2


def test_a_turn_no_wider_berth_slows_plans_with_rows_on_the_joints_speeds(tmp_path, monkeypatch):
    """fast_turn: the CSV passes the tests' own checks; without the rows the same program is refused
    on shoulder_pan_joint's speed."""
    _, rows = _planned_rows(FAST_TURN, tmp_path)
    assert abs(rows[-1, 2] - rows[0, 2]) > 2.3  # joint 1 turns 2.37 rad in 1.8 s
    assert "shoulder_pan_joint moves at 1.11 times its speed limit" in _without_rows(FAST_TURN, tmp_path, monkeypatch)


def test_the_hung_arm_s_fast_line_plans_within_the_cart_s_limits(tmp_path, monkeypatch):
    """hung_fast_line (an independent checker's program: it built a law with joint 1 at 1.83 rad/s of
    2.094): the CSV passes the tests' own checks, the cart keeps 1.0 m/s and 5.0 m/s²."""
    figures, rows = _planned_rows(HUNG_FAST_LINE, tmp_path)
    assert figures["max_cart_speed"] <= 1.0
    assert _cart_accelerations(rows, 1).max() <= 5.0 * (1 + 1e-6)
    first = rows[:, 0] <= 1.8
    assert abs(rows[first][-1, 2] - rows[0, 2]) > 2.8  # joint 1 turns 2.83 rad in the 1.8 s line
    assert "shoulder_pan_joint moves at 1.19 times its speed limit" in _without_rows(HUNG_FAST_LINE, tmp_path,
                                                                                       monkeypatch)


def test_on_a_carriage_too(tmp_path, monkeypatch):
    """fast_turn_xy: the carriage's law keeps every joint within its speed limit and each axis within
    its acceleration limit (second differences of the rows, at rest before and after); without the
    rows it is refused on shoulder_pan_joint's speed."""
    _, rows = _planned_rows(FAST_TURN_XY, tmp_path)
    assert _cart_accelerations(rows, 2).max() <= 8.0 * (1 + 1e-6)
    assert abs(rows[-1, 3] - rows[0, 3]) > 2.9  # joint 1 turns 2.92 rad in 1.6 s
    assert "shoulder_pan_joint moves at 1.10 times its speed limit" in _without_rows(FAST_TURN_XY, tmp_path,
                                                                                       monkeypatch)


def test_a_crossing_that_sheds_half_its_excess_a_round_plans(tmp_path, monkeypatch):
    """fast_cross (an independent checker's program): wrist_3_joint at 1.84 times its limit before the
    rounds, which can ask only half the excess at a time and need more than eight; the CSV passes
    the tests' own checks."""
    _, rows = _planned_rows(FAST_CROSS, tmp_path)
    assert abs(rows[-1, 7] - rows[0, 7]) > 2.6  # wrist_3_joint turns 2.65 rad in 0.94 s
    assert "wrist_3_joint moves at 1.84 times its speed limit" in _without_rows(FAST_CROSS, tmp_path, monkeypatch)


def _between_rows_warning(plan) -> float | None:
    """The peak ratio a plan's between-rows warning quotes, or None without one."""
    import re

    warned = [w for _, w in plan.warnings if w.startswith("between rows ")]
    assert len(warned) <= 1
    return float(re.search(r"up to ([0-9.]+) times", warned[0]).group(1)) if warned else None


@pytest.mark.parametrize("changes, rows_below", [({}, 1.0),
                                                 ({"step: 0.01": "step: 0.2", "duration: 0.94": "duration: 1.11"},
                                                  plan_module.SETTLED)])
def test_joints_over_their_limits_between_rows_are_warned_of_and_a_finer_rate_agrees(tmp_path, changes,
                                                                                       rows_below):
    """fast_cross plans with its joints within their limits at the rows (as taught, within 1 % of them;
    at planner.step 0.2 s and 1.11 s, farther); between rows they go over, which plan warns of.
    Resampled at 1000 Hz (the rate's own IK, its rows measured by their differences) the plan is
    refused on a joint's speed at the ratio the warning measures, within 2e-4. fast_turn (0.98 at the
    rows, measured between them too) is not warned of, and plans at 1000 Hz."""
    text = FAST_CROSS.read_text()
    for old, new in changes.items():
        assert old in text
        text = text.replace(old, new)
    path = tmp_path / "fast_cross.yaml"
    path.write_text(text)
    plan = plan_program(load_program(path))
    assert plan.ok and max(s.measurement.max_joint_speed_ratio for s in plan.segments) <= rows_below
    assert _between_rows_warning(plan) is not None
    ratio = float(plan_module.between_rows(plan.robot, plan.segments[0])[0].max())
    assert 1.0 < ratio < 1.02
    fine = plan_program(load_program(path), rate_hz=1000.0)
    assert not fine.ok and fine.rate is not None
    assert any(f.reason.value == "joint-limits" and f.message.startswith(("shoulder_pan_joint moves at ",
                                                                          "wrist_3_joint moves at "))
               for f in fine.rate.findings)
    assert max(m.max_joint_speed_ratio for m in fine.rate.measurements) == pytest.approx(ratio, abs=2e-4)
    turn = plan_program(load_program(FAST_TURN), rate_hz=1000.0)
    assert plan_module.between_rows(turn.robot, turn.segments[0]) is not None
    assert turn.ok and _between_rows_warning(turn) is None


def test_check_s_least_duration_keeps_the_joints_within_between_rows_too(tmp_path):
    """check on fast_cross (feasible, warned of between rows): a hint with the shortest duration found
    that keeps the joints within between rows; at that duration the plan has no warning, and at
    1000 Hz it plans."""
    import json
    import re

    result = runner.invoke(app, ["check", str(FAST_CROSS), "--json"])
    assert result.exit_code == 0
    seg = json.loads(result.stdout)["programs"][0]["segments"][0]
    hint = next(h for h in seg["hints"] if h.startswith("lengthen the segment to 'B': with duration: "))
    assert hint.endswith(" s the joints stay within their speed limits between rows too (the shortest found; near "
                         "it a longer one may not be, so plan the one you choose)")
    least = float(re.search(r"duration: ([0-9.]+) s", hint).group(1))
    assert 0.94 < least < 0.96
    path = tmp_path / "fast_cross_least.yaml"
    path.write_text(FAST_CROSS.read_text().replace("duration: 0.94", f"duration: {least}"))
    assert _between_rows_warning(plan_program(load_program(path))) is None
    assert plan_program(load_program(path), rate_hz=1000.0).ok


def test_the_rounds_end_once_they_stop_improving(tmp_path, monkeypatch):
    """Rounds that find a law no better than the best plan so far (here: each round's law is the one
    from before the rounds) end after STALLED_ROUNDS of them, not at SPEED_ROUNDS, and the plan kept
    is the one from before."""
    rounds = []
    keep = plan_module._keep_joint_speeds

    def unchanged(program, robot, problem, segments, steps):
        def again(*args):
            rounds.append(args[2].rows)
            return segments
        monkeypatch.setattr(plan_module, "_planned", again)
        return keep(program, robot, problem, segments, steps)

    monkeypatch.setattr(plan_module, "_keep_joint_speeds", unchanged)
    plan = plan_program(load_program(_with_duration(tmp_path, 1.2)))
    assert len(rounds) == plan_module.STALLED_ROUNDS < plan_module.SPEED_ROUNDS
    assert all(r[0] is not None for r in rounds)  # each round asked rows of the segment
    assert plan.segments[0].reason.value == "joint-limits" and plan.problem.rows in (None, (None,))


def test_a_segment_shorter_than_any_law_allows_keeps_its_joint_speed_finding(tmp_path):
    """At 1.2 s joint 1 would average 1.97 rad/s of its 2.094. Widening alone leaves it at 1.68 times its
    limit; the rounds bring its peak down but not under, and the refusal is the joint's speed (not a
    round's cart-limits that found no law)."""
    plan = plan_program(load_program(_with_duration(tmp_path, 1.2)))
    seg = plan.segments[0]
    assert not plan.ok and seg.reason.value == "joint-limits"
    assert 1.0 < seg.measurement.max_joint_speed_ratio < 1.3
    assert seg.detail.startswith("shoulder_pan_joint moves at ")


def test_the_rounds_keep_the_cart_at_rest_where_it_rested(tmp_path):
    """fast_turn_and_back: the cart rests at T3 before the rounds; a round that could pass T3 only by
    moving there is refused, so the plan never warns that the cart passes it."""
    plan = plan_program(load_program(DATA / "edge" / "fast_turn_and_back.yaml"))
    assert not [w for _, w in plan.warnings if "the cart passes at" in w]
    assert plan.segments[0].reason.value == "joint-limits"
    for seg in plan.segments:
        if seg.cart is not None and seg.motion.index == 1:
            assert abs(float(seg.cart.at(np.array([seg.motion.t1]))[1][0])) <= 1e-9


def test_solving_the_plan_s_problem_again_gives_its_law():
    """plan.problem carries the rows the law was planned with: solving it again gives the same law."""
    from cobotplan.cart import solve

    plan = plan_program(load_program(FAST_TURN))
    assert plan.ok and plan.problem.rows[0] is not None
    again = solve(plan.problem, "corridor")
    np.testing.assert_array_equal(again.segments[0].positions, plan.segments[0].cart.positions)


def _too_fast(monkeypatch):
    """fast_turn's law before the rounds (shoulder_pan_joint at 1.11 times its limit) and its rows."""
    monkeypatch.setattr(plan_module, "SPEED_ROUNDS", 0)
    plan = plan_program(load_program(FAST_TURN))
    seg = plan.segments[0]
    assert seg.reason.value == "joint-limits" and seg.joints is not None
    return plan.robot, seg.motion, seg.joints


def test_the_rows_are_the_first_order_change_of_the_joints_between_samples(monkeypatch):
    """Around a law x̄, move the cart by ε·bump(t) and solve the IK again: each watched joint's change
    between samples differs from the rows' linear prediction by O(ε²) (a quarter when ε halves). At x̄
    the rows of a joint over its limit hold exactly where it keeps within (1 - margin) of it, and
    those of a joint within its limit everywhere."""
    robot, motion, joints = _too_fast(monkeypatch)
    cart, arm = joints[:, 0], joints[:, 1:]
    rows = joint_speed_rows(robot, motion, arm, cart)
    assert rows is not None
    dt = np.diff(motion.times)
    limit = robot.velocity_limit
    chords = np.diff(arm, axis=0)
    peaks = np.max(np.abs(chords) / dt[:, None], axis=0) / limit
    watched = [k for k in range(6) if peaks[k] >= WATCHED]
    assert 0 in watched and peaks[0] > 1.1  # shoulder_pan_joint, too fast
    n = len(cart)
    assert len(rows.lo) == n + len(watched) * (n - 1)
    offset = 0.5 * (rows.lo + rows.hi)
    for b, k in enumerate(watched):
        sl = slice(n + b * (n - 1), n + (b + 1) * (n - 1))
        value = rows.weights[sl, 0, 0] * cart[:-1] + rows.weights[sl, 1, 0] * cart[1:]
        holds = (rows.lo[sl] <= value) & (value <= rows.hi[sl])
        within = np.abs(chords[:, k]) <= (1 - SPEED_MARGIN) * limit[k] * dt + 1e-12 if peaks[k] > 1 else True
        assert np.array_equal(holds, np.broadcast_to(within, holds.shape)), k
    u = (motion.times - motion.t0) / motion.duration
    bump = np.sin(np.pi * u) ** 2
    errors = []
    for eps in (4e-3, 2e-3):
        moved = cart + eps * bump
        ik = solve_ik(robot, BaseTargets(robot, motion.positions, motion.rotations, moved), motion.arm_start)
        got = np.diff(ik.joints, axis=0)
        worst = 0.0
        for b, k in enumerate(watched):
            sl = slice(n + b * (n - 1), n + (b + 1) * (n - 1))
            predicted = rows.weights[sl, 0, 0] * moved[:-1] + rows.weights[sl, 1, 0] * moved[1:] - offset[sl]
            worst = max(worst, float(np.max(np.abs(predicted - got[:, k]))))
            first_order = float(np.max(np.abs(got[:, k] - chords[:, k])))
            assert first_order > 10 * worst  # the change is there, and the rows capture it
        errors.append(worst)
    assert errors[1] == pytest.approx(errors[0] / 4, rel=0.3)


def test_pair_rows_weigh_the_law_at_two_times():
    """Each row is w1·x(t1) + w2·x(t2) of the spline, scaled, for times within one piece, across
    pieces, on the last piece and at the knots."""
    rng = np.random.default_rng(3)
    knots = np.array([0.0, 0.2, 0.45, 0.6, 1.0])
    spline = HermiteSpline(knots, rng.normal(size=5), rng.normal(size=5))
    z = np.empty(10)
    z[0::2], z[1::2] = spline.values, spline.slopes
    t1 = np.array([0.05, 0.1, 0.5, 0.7, 0.0, 0.2, 0.9])
    t2 = np.array([0.15, 0.5, 0.62, 1.0, 0.0, 0.45, 0.95])
    weights = rng.normal(size=(7, 2))
    rows = pair_rows(knots, np.column_stack([t1, t2]), weights[:, :, None], -np.ones(7), np.ones(7))
    assert isinstance(rows, Rows) and rows.width == 8  # (0.1, 0.5): from piece 0 to piece 2
    want = weights[:, 0] * spline.value(t1) + weights[:, 1] * spline.value(t2)
    np.testing.assert_allclose(rows.apply(z) / rows.hi, want, rtol=1e-12, atol=1e-12)
    assert np.allclose(np.max(np.abs(rows.weights), axis=1), 1.0)


def test_pair_rows_on_a_carriage_weigh_both_axes_at_two_times():
    """On two axes' interleaved unknowns: Σ_axis w1·c_axis(t1) + w2·c_axis(t2) of the planar spline."""
    rng = np.random.default_rng(5)
    knots = np.array([0.0, 0.3, 0.5, 1.0])
    spline = PlanarSpline(HermiteSpline(knots, rng.normal(size=4), rng.normal(size=4)),
                          HermiteSpline(knots, rng.normal(size=4), rng.normal(size=4)))
    z = np.empty(16)
    z[0::4], z[1::4], z[2::4], z[3::4] = spline.x.values, spline.x.slopes, spline.y.values, spline.y.slopes
    assert np.allclose(PlanarSpline.from_unknowns(knots, z).at(np.array([0.4]))[0], spline.at(np.array([0.4]))[0])
    t = np.array([[0.1, 0.2], [0.25, 0.35], [0.0, 1.0], [0.6, 0.6], [0.5, 0.9]])
    weights = rng.normal(size=(5, 2, 2))
    rows = pair_rows(knots, t, weights, -np.ones(5), np.ones(5))
    at1, at2 = spline.at(t[:, 0])[0], spline.at(t[:, 1])[0]
    want = np.einsum("ia,ia->i", weights[:, 0], at1) + np.einsum("ia,ia->i", weights[:, 1], at2)
    np.testing.assert_allclose(rows.apply(z) / rows.hi, want, rtol=1e-12, atol=1e-12)


def test_check_s_least_duration_for_a_segment_too_fast_plans(tmp_path):
    """check on fast_turn at 1.4 s: refused on shoulder_pan_joint's speed, with the shortest duration found
    that lets the rounds keep it within its limit, at the rows and between them; that duration plans
    (checked on the CSV) with no warning, and check passes
    the planned fast_turn itself (its hints solve without the plan's joint-speed rows)."""
    import json
    import re

    path = _with_duration(tmp_path, 1.4)
    result = runner.invoke(app, ["check", str(path), "--json"])
    assert result.exit_code == 1
    seg = json.loads(result.stdout)["programs"][0]["segments"][0]
    assert seg["reason"] == "joint-limits"
    hint = next(h for h in seg["hints"] if h.startswith("lengthen the segment to 'T3': with duration: "))
    least = float(re.search(r"duration: ([0-9.]+) s", hint).group(1))
    assert hint.endswith("or re-teach the waypoints farther from joint 1's axis")  # joint 1 is the fast one
    assert 1.4 < least < 1.8
    _planned_rows(_with_duration(tmp_path, least), tmp_path)
    assert _between_rows_warning(plan_program(load_program(_with_duration(tmp_path, least)))) is None
    assert runner.invoke(app, ["check", str(FAST_TURN)]).exit_code == 0


@pytest.mark.parametrize("ratio, shown", [(1.003, "1.0030"), (1.0049, "1.0049"), (1.114, "1.11"), (1.26, "1.26")])
def test_a_joint_just_over_its_limit_is_not_said_to_move_at_1_00_times_it(ratio, shown):
    """The joint-speed finding prints the ratio to the digits that show it over 1."""
    import dataclasses

    from cobotplan.verify import Bounds, findings

    plan = plan_program(load_program(FAST_TURN))
    seg = plan.segments[0]
    m = seg.measurement
    peak = float(np.max(m.speed_peaks[m.axes:]))
    k = int(np.argmax(m.speed_peaks[m.axes:]))
    limits = np.full(6, np.inf)
    limits[k] = peak / ratio
    found = findings(dataclasses.replace(m, speed_limit=limits), Bounds.of(plan.program), plan.robot, seg.motion,
                     "corridor")
    assert [f.message for f in found] == [f"{plan.robot.joint_names[k]} moves at {shown} times its speed limit"]
