"""The program's schema (cobotplan.program.schema): frozen models, defaults, ``robot.tcp``, the e-series names,
the wrist and elbow bands, one and two cart axes and their per-axis views, models built in Python and the rules
they enforce, ``interval_count`` (the samples of a segment), and a schema that needs neither pinocchio nor numpy."""

from __future__ import annotations

import math

import numpy as np
import pytest
from program_texts import (
    BASE,
    P1,
    P2,
    ROOT,
    XY,
    edit,
    load_text,
    write,
)
from pydantic import ValidationError

from cobotplan.program import (
    CartSpec,
    Mount,
    Placement,
    PlannerSpec,
    Program,
    RobotSpec,
    SingularitySpec,
    Waypoint,
    load_program,
)
from cobotplan.program.schema import interval_count
from cobotplan.robot import check_against_robot, robot_for
from cobotplan.robot.dh import DH_MODELS as E_SERIES_MODELS


@pytest.fixture(scope="module")
def ur10(tmp_path_factory):
    path = write(tmp_path_factory.mktemp("robot"), BASE)
    return robot_for(load_program(path))


def test_models_are_frozen(tmp_path):
    p = load_program(write(tmp_path, BASE))
    with pytest.raises(ValidationError):
        p.name = "other"
    with pytest.raises(ValidationError):
        p.waypoints[0].name = "other"


def test_defaults_and_display_name_from_stem(tmp_path):
    text = edit("name: paper-ur10-line\n", "")
    text = edit("  flange: tool0\n  mount:\n    xyz: [0.0, 0.0, 0.0]\n    rpy: [0.0, 0.0, 0.0]\n", "", text)
    text = edit("  max_velocity: 0.5\n  max_acceleration: 1.0\n", "", text)
    text = edit("  margin: 0.0\n", "", text)
    text = edit("  method: corridor\n", "", text)
    text = edit("  alpha: 0.01\n", "", text)
    text = edit("    timing: linear\n", "", text)
    p = load_program(write(tmp_path, text, "cell-7.yaml"))
    assert p.name is None and p.display_name == "cell-7"
    assert p.units.is_si
    assert p.robot.flange == "tool0" and p.robot.mount == Mount(xyz=(0, 0, 0), rpy=(0, 0, 0)) and p.robot.tcp is None
    assert p.cart.axes == ("x",)
    assert p.cart.max_velocity is None and p.cart.max_acceleration is None
    assert p.singularity.margin == 0.0 and p.singularity.wrist == 0.0 and p.singularity.elbow == 0.0
    assert p.planner.method is None and p.planner.alpha == 0.01
    assert p.waypoints[1].timing is None and p.waypoints[1].timing_law == "quintic"


# -- robot: tcp and models -----------------------------------------------------------------


def test_tcp_is_read_like_the_mount(tmp_path):
    tcp = "  flange: tool0\n  tcp: {xyz: [0, 0, 0.15], rpy: [0, 0, 0.5]}\n"
    p = load_text(tmp_path, edit("  flange: tool0\n", tcp))
    assert p.robot.tcp == Placement(xyz=(0.0, 0.0, 0.15), rpy=(0.0, 0.0, 0.5))
    p = load_text(tmp_path, edit("  flange: tool0\n", "  flange: tool0\n  tcp: {xyz: [0, 0, 0.15]}\n"))
    assert p.robot.tcp == Placement(xyz=(0.0, 0.0, 0.15))


@pytest.mark.parametrize("model", E_SERIES_MODELS)
def test_e_series_names_are_accepted(tmp_path, model):
    assert E_SERIES_MODELS == ("ur3e", "ur5e", "ur10e", "ur16e", "ur20", "ur30")
    assert load_text(tmp_path, edit("model: ur10", f"model: {model}")).robot.model == model


# -- singularity bands ---------------------------------------------------------------------


@pytest.mark.parametrize("text, wrist, elbow", [
    ("  wrist: 0.17\n  elbow: 0.2\n", 0.17, 0.2),
    ("  wrist: 0\n", 0.0, 0.0),
    ("  elbow: 1.57\n", 0.0, 1.57),
])
def test_wrist_and_elbow_bands(tmp_path, ur10, text, wrist, elbow):
    p = load_text(tmp_path, edit("  margin: 0.0\n", "  margin: 0.0\n" + text))
    assert (p.singularity.wrist, p.singularity.elbow) == (wrist, elbow)
    check_against_robot(p, ur10)  # a UR arm takes the bands


# -- cart axes -----------------------------------------------------------------------------


def test_one_axis_forms_are_unchanged(tmp_path):
    p = load_text(tmp_path, BASE)
    c = p.cart
    assert c.axes == ("x",) and c.axis_count == 1 and p.cart_axes_count == 1
    assert c.limits == (0.0, 1.0) and c.max_velocity == 0.5 and c.max_acceleration == 1.0
    assert c.travel == ((0.0, 1.0),)
    assert c.velocity_limits == (0.5,) and c.acceleration_limits == (1.0,)
    assert p.cart_positions == ((0.5,), (0.75,))
    assert p.arm_joints == (tuple(P1[1:]), tuple(P2[1:]))
    explicit = load_text(tmp_path, edit("  limits: [0.0, 1.0]", "  axes: [x]\n  limits: [0.0, 1.0]"), "x.yaml")
    assert explicit.cart == c


def test_two_axes(tmp_path):
    p = load_text(tmp_path, XY)
    c = p.cart
    assert c.axes == ("x", "y") and c.axis_count == 2 and p.cart_axes_count == 2
    assert c.limits == ((0.0, 1.0), (-0.4, 0.4)) and c.travel == ((0.0, 1.0), (-0.4, 0.4))
    assert c.velocity_limits == (0.3, 0.3) and c.acceleration_limits == (None, None)
    assert p.cart_positions == ((0.5, 0.1), (0.75, -0.2))
    assert p.arm_joints == (tuple(P1[1:]), tuple(P2[1:]))
    assert [len(w.joints) for w in p.waypoints] == [8, 8]


def test_two_axes_with_rates_per_axis(tmp_path):
    p = load_text(tmp_path, edit("  max_velocity: 0.3\n", "  max_velocity: [0.3, 0.2]\n  max_acceleration: [1, 0.5]\n",
                                 XY))
    assert p.cart.velocity_limits == (0.3, 0.2) and p.cart.acceleration_limits == (1.0, 0.5)
    in_mm = (XY.replace("[[0.0, 1.0], [-0.4, 0.4]]", "[[0, 1000], [-400, 400]]")
             .replace("[0.50, 0.1,", "[500, 100,").replace("[0.75, -0.2,", "[750, -200,")
             .replace("max_velocity: 0.3", "max_velocity: [300, 200]"))
    mm = edit("version: 1\n", "version: 1\nunits: {length: mm}\n", in_mm)
    q = load_text(tmp_path, mm, "mm.yaml")
    assert q.cart.travel == ((0.0, 1.0), (-0.4, 0.4)) and q.cart.velocity_limits == (0.3, 0.2)
    assert q.cart_positions == ((0.5, 0.1), (0.75, -0.2))


# -- models built in Python ----------------------------------------------------------------


def test_models_reject_non_finite_and_bad_rules_in_python():
    with pytest.raises(ValidationError):
        SingularitySpec(radius=math.nan)
    with pytest.raises(ValidationError):
        SingularitySpec(radius=0.2, wrist=math.pi / 2)
    with pytest.raises(ValidationError):
        SingularitySpec(radius=0.2, elbow=-0.1)
    with pytest.raises(ValidationError):
        CartSpec(limits=(1.0, 0.0))
    with pytest.raises(ValidationError):
        CartSpec(axes=("x", "y"), limits=(0.0, 1.0))
    with pytest.raises(ValidationError):
        CartSpec(limits=((0.0, 1.0), (0.0, 1.0)))
    with pytest.raises(ValidationError):
        CartSpec(axes=("y",), limits=(0.0, 1.0))
    with pytest.raises(ValidationError):
        CartSpec(axes=("x", "y"), limits=((0.0, 1.0), (0.0, 1.0)), max_velocity=(1.0, 2.0, 3.0))
    with pytest.raises(ValidationError):
        RobotSpec()
    with pytest.raises(ValidationError):
        Waypoint(name="P", joints=(0.0,) * 6)
    with pytest.raises(ValidationError):
        Waypoint(name="P", joints=(0.0,) * 9)
    with pytest.raises(ValidationError):
        Waypoint(name="P", joints=(0.0,) * 7, move="arc", duration=1.0)
    common = dict(version=1, robot=RobotSpec(model="ur10"), singularity=SingularitySpec(radius=0.2),
                  planner=PlannerSpec(step=0.1))
    with pytest.raises(ValidationError, match="already used"):
        Program(**common, cart=CartSpec(limits=(0, 1)),
                waypoints=(Waypoint(name="A", joints=(0.5,) * 7),
                           Waypoint(name="A", joints=(0.5,) * 7, move="line", duration=1)))
    with pytest.raises(ValidationError, match="has 7 values, too few"):
        Program(**common, cart=CartSpec(axes=("x", "y"), limits=((0, 1), (0, 1))),
                waypoints=(Waypoint(name="A", joints=(0.5,) * 7),
                           Waypoint(name="B", joints=(0.5,) * 8, move="line", duration=1)))


def test_per_axis_views_of_a_cart_built_in_python():
    c = CartSpec(axes=("x", "y"), limits=((0, 2), (-0.4, 0.4)), max_velocity=(0.3, 0.2), max_acceleration=0.5)
    assert c.travel == ((0.0, 2.0), (-0.4, 0.4))
    assert c.velocity_limits == (0.3, 0.2) and c.acceleration_limits == (0.5, 0.5)
    one = CartSpec(limits=(0, 1))
    assert one.travel == ((0.0, 1.0),) and one.velocity_limits == (None,)


def test_program_built_in_python_has_a_placeholder_source():
    p = Program(version=1, robot=RobotSpec(model="ur10"), cart=CartSpec(limits=(0, 1)),
                singularity=SingularitySpec(radius=0.2), planner=PlannerSpec(step=0.1),
                waypoints=(Waypoint(name="A", joints=(0.5,) * 7),
                           Waypoint(name="B", joints=(0.5,) * 7, move="line", duration=2),
                           Waypoint(name="C", joints=(0.5,) * 7, move="line", duration=3)))
    assert p.times == (0.0, 2.0, 5.0)
    assert p.display_name == p.path.stem == "<memory>"
    assert p.source.locate(("waypoints", 1)) == (0, 0)
    assert p.warnings == () and p.units.is_si


def test_the_schema_needs_neither_pinocchio_nor_numpy():
    import subprocess
    import sys

    code = ("import sys; import cobotplan.program; "
            "bad = sorted(m for m in sys.modules if m.split('.')[0] in ('pinocchio', 'numpy')); print(bad)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, check=True)
    assert out.stdout.strip() == "[]"


# -- interval_count: the samples of a segment ---------------------------------------------


@pytest.mark.parametrize(
    "duration, step, expected",
    [
        (200.0, 200.0 / 5067, 5067),  # the paper's M = 5068 samples
        (200.0, 0.03947108742845865, 5067),  # the value written in programs/paper_ur10_line.yaml
        (1.0, 0.1, 10),  # 1/0.1 is not exactly 10 in binary
        (0.3, 0.1, 3),  # 0.3/0.1 = 2.9999999999999996
        (0.7, 0.1, 7),  # 0.7/0.1 = 6.999999999999999
        (10.0, 3.0, 4),
        (1.0, 0.3, 4),
        (10.0, 1.0, 10),
        (10.0 + 1e-6, 1.0, 11),  # clearly above an integer: ceil
        (15.0, 15.0 / (750 + 5e-7), 751),  # 5e-7 above 750: the tolerance is 1e-9 of the ratio's units, absolute
        (15.0, 15.0 / (750 + 5e-10), 750),
        (10.0 - 1e-6, 1.0, 10),
        (0.05, 1.0, 1),  # shorter than one step: one interval
        (1e-12, 1.0, 1),
    ],
)
def test_interval_count(duration, step, expected):
    assert interval_count(duration, step) == expected


def test_interval_count_properties():
    """n = ceil(d/s) up to the integer tolerance: spacing ≤ step, and n - 1 would be too few."""
    rng = np.random.default_rng(2)
    for _ in range(500):
        step = float(rng.uniform(0.001, 1.0))
        duration = float(rng.uniform(0.01, 300.0))
        n = interval_count(duration, step)
        ratio = duration / step
        assert n >= 1
        assert duration / n <= step * (1 + 1e-9 / n)
        if n > 1:
            assert duration / (n - 1) > step
        if abs(ratio - round(ratio)) > 1e-9:
            assert n == math.ceil(ratio)


def test_interval_count_exact_multiples():
    for n in (1, 2, 7, 100, 5067, 123456):
        for step in (0.01, 0.03947108742845865, 1.0 / 3.0, 0.1):
            assert interval_count(n * step, step) == n
