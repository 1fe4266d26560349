"""Two-cart-axis programs (``cart.axes: [x, y]``) shared by the tests: a small demo program, the one-axis
programs' twins with a y axis, and tests/data/two_axes/planar_xy.yaml (the carriage moves in x, 0.5 -> 1.1 m, and
in y, 0.1 -> -0.15 -> 0.05 m, over two line segments, 16 s) planned at a rate, with the forward kinematics of its
rows."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import yaml

from cobotplan.plan import plan_program
from cobotplan.program import load_program

#: The tight y travel of the metamorphic twin [m].
Y_TIGHT = (-1e-3, 1e-3)


DEMO = """\
version: 1
name: planar-try
robot: {model: ur10}
cart:
  axes: [x, y]
  limits: [[0.0, 2.0], [-0.4, 0.4]]
  max_velocity: [0.3, 0.2]
singularity: {radius: 0.2}
planner: {step: 0.02}
waypoints:
  - name: A
    joints: [0.5, 0.1, -1.23, -1.73, 0.70, -1.00, 1.60, -0.03]
  - name: B
    joints: [0.7, 0.1, -1.0, -1.73, 0.70, -1.00, 1.60, -0.03]
    move: line
    duration: 10
"""


def two_axis_twin(source, path, y_limits=Y_TIGHT, **planner):
    """The one-axis program ``source`` with a y axis of travel ``y_limits`` and the taught y = 0 (same arm
    joints); ``duration`` and ``step`` replace the program's when given."""
    data = yaml.safe_load(source.read_text())
    data["name"] = data["name"] + "-xy"
    data["cart"]["axes"] = ["x", "y"]
    data["cart"]["limits"] = [list(data["cart"]["limits"]), list(y_limits)]
    for w in data["waypoints"]:
        w["joints"] = [w["joints"][0], 0.0, *w["joints"][1:]]
        if "duration" in w and "duration" in planner:
            w["duration"] = planner["duration"]
    if "step" in planner:
        data["planner"]["step"] = planner["step"]
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


# -- tests/data/two_axes/planar_xy.yaml: the carriage moves in x and in y -----------------------------------------


PLANAR_XY = Path(__file__).resolve().parent / "data" / "two_axes" / "planar_xy.yaml"


_PLANS: dict[float, object] = {}


def planned(rate: float):
    """The program planned at ``rate`` [Hz] with exact velocities (cached per rate)."""
    if rate not in _PLANS:
        result = plan_program(load_program(PLANAR_XY), rate_hz=rate, velocities=True)
        assert result.ok, result.findings
        _PLANS[rate] = result
    return _PLANS[rate]


def _flange_origins(model, flange: str, configurations: np.ndarray) -> np.ndarray:
    """Origins (N, 3) [m] of frame ``flange`` by pinocchio's FK of ``model`` at each configuration."""
    data, fid = model.createData(), model.getFrameId(flange)
    out = np.empty((len(configurations), 3))
    for k, q in enumerate(np.asarray(configurations, dtype=float)):
        pin.framesForwardKinematics(model, data, q)
        out[k] = data.oMf[fid].translation
    return out


def world_flange(robot, rows: np.ndarray) -> np.ndarray:
    """Flange origins in the world (N, 3) [m] by pinocchio's FK of the whole chain ``robot.model7``."""
    model = robot.model7
    assert model.nq == 8 and [model.names[i] for i in (1, 2)] == ["cart_x", "cart_y"]
    return _flange_origins(model, robot.flange, rows)


def carriage_flange(robot, arm: np.ndarray) -> np.ndarray:
    """Flange origins (N, 3) [m] in the arm's base frame by pinocchio's FK of the arm alone."""
    return _flange_origins(robot.model, robot.flange, arm)
