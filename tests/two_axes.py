"""Two-cart-axis programs (``cart.axes: [x, y]``) shared by the tests: a small demo program, and the one-axis
programs' twins with a y axis."""

from __future__ import annotations

import yaml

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
