"""The YAML reader with its source map (cobotplan.program.source): what it makes of valid programs.

Bad programs and their exact messages are one table in ``test_bad_input.py``.
Here: the paper program and the format page's example load to the values
written; every program in programs/ loads without warnings; the YAML dialect
(exponent floats, YAML 1.1 booleans and octals, tags, a BOM, tabs in quotes);
the source map. The schema's rules are in test_program_schema.py, units in
test_program_units.py, the located warnings in test_program_messages.py.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from program_texts import (
    BASE,
    EXAMPLE,
    P1,
    ROOT,
    edit,
    write,
)

from cobotplan.program import (
    CartSpec,
    Mount,
    PlannerSpec,
    Program,
    RobotSpec,
    SingularitySpec,
    SourceMap,
    Units,
    load_program,
)
from cobotplan.robot import check_against_robot, robot_for

# -- helpers -------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def ur10(tmp_path_factory):
    path = write(tmp_path_factory.mktemp("robot"), BASE)
    return robot_for(load_program(path))


# -- valid programs ------------------------------------------------------------------------


def test_base_program_loads(tmp_path):
    path = write(tmp_path, BASE)
    p = load_program(path)
    assert isinstance(p, Program)
    assert p.path == path
    assert p.display_name == "paper-ur10-line"
    assert p.version == 1
    assert p.units == Units(length="m", angle="rad")
    assert p.robot == RobotSpec(model="ur10", flange="tool0", mount=Mount())
    assert p.robot.tcp is None
    assert p.cart == CartSpec(limits=(0.0, 1.0), max_velocity=0.5, max_acceleration=1.0)
    assert p.singularity == SingularitySpec(radius=0.2, margin=0.0)
    assert p.singularity.wrist == 0.0 and p.singularity.elbow == 0.0
    assert p.planner == PlannerSpec(method="corridor", step=0.03947, alpha=0.01)
    assert [w.name for w in p.waypoints] == ["P1", "P2"]
    assert p.waypoints[0].joints == tuple(P1)
    assert p.waypoints[1].move == "line"
    assert p.waypoints[1].duration == 200.0 and isinstance(p.waypoints[1].duration, float)
    assert p.waypoints[1].timing_law == "linear"
    assert p.times == (0.0, 200.0)
    assert p.warnings == ()


def test_example_of_the_format_page_loads_and_fits_the_robot(tmp_path, ur10):
    p = load_program(write(tmp_path, EXAMPLE))
    assert p.times == (0.0, 200.0, 215.0)
    assert [w.timing_law for w in p.waypoints] == ["quintic", "linear", "quintic"]
    assert p.waypoints[2].via == (0.95, -0.10, 1.3554)
    check_against_robot(p, ur10)


def test_the_example_on_the_format_page_is_this_example(tmp_path, ur10):
    page = (ROOT / "man" / "program-format.md").read_text()
    block = page.split("```yaml\n", 1)[1].split("```", 1)[0]
    on_page = load_program(write(tmp_path, block, "page.yaml"))
    assert on_page.model_dump() == load_program(write(tmp_path, EXAMPLE)).model_dump()
    check_against_robot(on_page, ur10)


def test_every_program_in_programs_loads_without_warnings():
    paths = sorted((ROOT / "programs").glob("*.yaml"))
    assert paths
    for path in paths:
        p = load_program(path)
        assert p.warnings == (), (path, p.warnings)


def test_exponent_floats_without_a_dot_are_floats(tmp_path):
    text = edit("step: 0.03947", "step: 1e-3")
    text = edit("xyz: [0.0, 0.0, 0.0]", "xyz: [-2e+0, 5E-1, +.5]", text)
    text = edit("duration: 200", "duration: 2e2", text)
    p = load_program(write(tmp_path, text))
    assert p.planner.step == pytest.approx(1e-3) and isinstance(p.planner.step, float)
    assert p.robot.mount.xyz == (-2.0, 0.5, 0.5)
    assert p.waypoints[1].duration == 200.0


def test_yaml11_booleans_stay_strings(tmp_path):
    text = edit("name: P1", "name: off")
    text = edit("name: P2", "name: Yes", text)
    text = edit("name: paper-ur10-line", "name: on", text)
    p = load_program(write(tmp_path, text))
    assert [w.name for w in p.waypoints] == ["off", "Yes"]
    assert p.name == "on"


def test_leading_zero_integer_is_decimal(tmp_path):
    p = load_program(write(tmp_path, edit("duration: 200", "duration: 010")))
    assert p.waypoints[1].duration == 10.0


def test_quoted_numeric_name_and_standard_tags(tmp_path):
    text = edit("name: P1", 'name: "1"')
    text = edit("name: P2", "name: !!str 2", text)
    text = edit("step: 0.03947", "step: !!float 1e-3", text)
    p = load_program(write(tmp_path, text))
    assert [w.name for w in p.waypoints] == ["1", "2"]
    assert p.planner.step == pytest.approx(1e-3)


def test_utf8_bom_is_accepted(tmp_path):
    p = load_program(write(tmp_path, b"\xef\xbb\xbf" + BASE.encode()))
    assert p.display_name == "paper-ur10-line"


def test_tabs_inside_quotes_are_text(tmp_path):
    p = load_program(write(tmp_path, edit("name: paper-ur10-line", 'name: "paper\tline"')))
    assert p.name == "paper\tline"


# -- the source map ----------------------------------------------------------------------


def test_source_map_falls_back_to_nearest_parent():
    sm = SourceMap(Path("x.yaml"), {(): (1, 1), ("cart",): (10, 3), ("cart", "limits"): (10, 11)},
                   {("cart",): (9, 1), ("cart", "limits"): (10, 3)})
    assert sm.locate(("cart", "limits")) == (10, 11)
    assert sm.locate(("cart", "limits"), key=True) == (10, 3)
    assert sm.locate(("cart", "limits", 5)) == (10, 3)
    assert sm.locate(("cart", "max_velocity")) == (9, 1)
    assert sm.locate(("planner", "step")) == (1, 1)
    assert str(sm.problem(("cart", "limits", 0), "bad", "good")) == "x.yaml:10:3: cart.limits[0]: bad (good)"
