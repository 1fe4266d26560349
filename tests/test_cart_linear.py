"""The linear cart law (cobotplan.cart.linear): the taught cart positions joined at constant speed."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pinocchio as pin
import pytest

from cobotplan.cart import CartProblem
from cobotplan.cart import solve as solve_cart
from cobotplan.motion import segment_motion


def _crossing_motion(law="quintic", duration=8.0, step=0.05, cart=(0.2, 0.3), t0=0.0):
    """Flange line crossing y = 0 at x ≈ 0.6 (axis at the origin), identity orientation."""
    pose0 = pin.SE3(np.eye(3), np.array([0.6, -0.5, 0.5]))
    pose1 = pin.SE3(np.eye(3), np.array([0.55, 0.5, 0.5]))
    q0 = np.r_[cart[0], np.zeros(6)]
    q1 = np.r_[cart[1], np.zeros(6)]
    return segment_motion(1, "A", "B", q0, q1, pose0, pose1, "line", None, law, t0, duration, step)


@pytest.mark.parametrize("t0, duration, step", [(0.0, 200.0, 200.0 / 5067), (3.3, 7.0, 0.3)])
def test_linear_law(t0, duration, step):
    motion = _crossing_motion("quintic", duration=duration, step=step, cart=(0.5, 0.75), t0=t0)
    law = solve_cart(CartProblem(SimpleNamespace(axis_xy=np.zeros(2)), (motion,), ((-9.0, 9.0),), (None,), (None,),
                                 0.2), "linear")
    assert law.method == "linear"
    x = law.segments[0].positions
    assert x[0] == 0.5 and x[-1] == 0.75
    want = 0.5 + (motion.times - t0) / duration * 0.25
    assert np.allclose(x, want, atol=1e-14)
    assert np.allclose(np.diff(x, 2), 0.0, atol=1e-13)  # constant speed
    assert np.allclose(np.diff(x) / np.diff(motion.times), 0.25 / duration, rtol=1e-6)
