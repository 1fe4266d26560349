"""The decimation of dense rows into knots (cobotplan.outputs.decimate): on smooth rows the greedy knots are the
fewest that meet the bound (against dynamic programming over every segment, each measured by brute force) and the
search measures O(N log N) rows; the reference rows carry the robot's cart axes."""

from __future__ import annotations

import numpy as np
import pytest
from two_axes import planned

from cobotplan.outputs.decimate import Bound, Reference, decimate, deviation

# -- the decimation against brute force (the paper program at 125 Hz) ------------------------------------------



def test_greedy_knots_are_the_fewest_and_the_search_is_n_log_n(paper, paper_plan):
    """On smooth rows under linear interpolation, the greedy count equals the least count that dynamic
    programming finds over every segment (each measured by brute force);
    the rows the search measures grow like N log N."""
    traj = paper.trajectory
    rows = traj.joints[::100][:150]  # 150 rows of the paper case, 0.8 s apart
    ref = Reference(paper_plan.robot, rows, 1, cart=True)
    measured = []

    def linear(a, b, at):
        measured.append(len(at))
        w = ((at - a) / (b - a))[:, None]
        return rows[a] + (rows[b] - rows[a]) * w

    bound = Bound(flange=2e-5, joint=2e-4, cart=2e-5)
    result = decimate(ref, linear, bound)
    n = len(rows)
    ok = np.zeros((n, n), dtype=bool)
    for a in range(n):
        for b in range(a + 1, n):
            at = np.arange(a, b + 1)
            got = rows[a] + (rows[b] - rows[a]) * ((at - a) / (b - a))[:, None]
            err_j = np.abs(got - rows[at]).max(axis=0)
            if err_j[1:].max() <= bound.joint and err_j[0] <= bound.cart:
                f = np.linalg.norm(ref.flange_of(got[:, 1:]) - ref.flange[at], axis=1).max()
                ok[a, b] = f <= bound.flange
    fewest = np.full(n, np.inf)
    fewest[0] = 1
    for b in range(1, n):
        for a in range(b):
            if ok[a, b]:
                fewest[b] = min(fewest[b], fewest[a] + 1)
    assert len(result.knots) == fewest[-1] > 10
    again = deviation(ref, linear, result.knots)
    assert again == result.deviation and again.within(bound)
    # N log N: the rows measured by the search, on the full 25,001 rows
    measured.clear()
    full = traj.joints
    ref = Reference(paper_plan.robot, full, 1, cart=True)

    def linear_full(a, b, at):
        measured.append(len(at))
        return full[a] + (full[b] - full[a]) * ((at - a) / (b - a))[:, None]

    decimate(ref, linear_full, bound)
    assert sum(measured) < 4 * len(full) * np.log2(len(full))


# -- two cart axes ---------------------------------------------------------------------------------------------


def test_the_reference_takes_the_robot_cart_axes():
    result = planned(125.0)
    with pytest.raises(ValueError, match="the robot has 2 cart axes, the rows 1 cart columns"):
        Reference(result.robot, result.trajectory.joints[:, 1:], 1, cart=True)
