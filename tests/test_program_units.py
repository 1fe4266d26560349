"""Units (cobotplan.program.units and the reader's conversion to SI): a program in mm and deg loads to the same SI
program as its SI twin, field by field, and plans to the same CSV; exact where the decimal is exact; values are
shown as written; bands in degrees."""

from __future__ import annotations

import copy
import math

import pytest
import yaml
from program_texts import (
    SI_DATA,
    SMALL,
    edit,
    in_units,
    load_text,
    write,
)
from typer.testing import CliRunner

from cobotplan.cli import app
from cobotplan.program import (
    Units,
)

runner = CliRunner()


def assert_same_numbers(a, b, where="") -> None:
    """Two dumps agree field by field: same keys and texts, numbers within 1e-12 relative."""
    if isinstance(a, dict):
        assert a.keys() == b.keys(), where
        for key in a:
            assert_same_numbers(a[key], b[key], f"{where}.{key}")
    elif isinstance(a, (list, tuple)):
        assert len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b)):
            assert_same_numbers(x, y, f"{where}[{i}]")
    elif isinstance(a, float):
        assert isinstance(b, float) and math.isclose(a, b, rel_tol=1e-12, abs_tol=1e-15), f"{where}: {a} != {b}"
    else:
        assert a == b, where


@pytest.mark.parametrize("length, angle", [("mm", "deg"), ("mm", "rad"), ("m", "deg"), ("m", "rad")])
def test_a_program_in_other_units_loads_to_its_si_twin(tmp_path, length, angle):
    si = load_text(tmp_path, yaml.safe_dump(SI_DATA), "si.yaml")
    other = load_text(tmp_path, yaml.safe_dump(in_units(SI_DATA, length, angle)), "other.yaml")
    assert other.units == Units(length=length, angle=angle)
    assert si.units == Units()
    dump_si, dump_other = si.model_dump(exclude={"units"}), other.model_dump(exclude={"units"})
    assert_same_numbers(dump_si, dump_other)
    assert other.warnings == ()


def test_units_convert_exactly_where_the_decimal_is_exact(tmp_path):
    text = edit("version: 1\n", "version: 1\nunits: {length: mm, angle: deg}\n", SMALL)
    text = text.replace("limits: [0.0, 1.0]", "limits: [0, 1500]").replace("[0.5, -1.235", "[500, 90")
    p = load_text(tmp_path, text)
    assert p.cart.limits == (0.0, 1.5) and p.cart.travel == ((0.0, 1.5),)
    assert p.waypoints[0].joints[:2] == (0.5, math.pi / 2)
    assert p.planner.step == 0.02 and p.waypoints[1].duration == 2.0  # times stay in s


def test_units_are_shown_as_written():
    mm = Units(length="mm", angle="deg")
    assert mm.show(0.5, "length") == "500 mm" and mm.show(math.pi / 2, "angle") == "90 deg"
    assert mm.show(0.25, "velocity") == "250 mm/s" and mm.show(2.0, "acceleration") == "2000 mm/s^2"
    assert mm.show(1.5, "time") == "1.5 s"
    assert Units().show(0.5, "length") == "0.5 m" and Units().show_list((0.0, 1.5), "length") == "[0, 1.5] m"


def test_program_in_mm_and_deg_plans_to_the_csv_of_its_si_twin(tmp_path):
    si = write(tmp_path, SMALL, "si.yaml")
    data = yaml.safe_load(SMALL)
    twin = copy.deepcopy(data)
    twin["units"] = {"length": "mm", "angle": "deg"}
    twin["cart"]["limits"] = [v * 1000 for v in data["cart"]["limits"]]
    twin["singularity"]["radius"] = data["singularity"]["radius"] * 1000
    for wp, src in zip(twin["waypoints"], data["waypoints"]):
        wp["joints"] = [src["joints"][0] * 1000] + [math.degrees(v) for v in src["joints"][1:]]
    other = write(tmp_path, yaml.safe_dump(twin), "twin.yaml")
    csvs = []
    for path in (si, other):
        out = tmp_path / f"{path.stem}.csv"
        result = runner.invoke(app, ["plan", str(path), "-o", str(out)])
        assert result.exit_code == 0, result.output
        csvs.append(out.read_bytes())
    assert csvs[0] == csvs[1]


def test_bands_in_degrees(tmp_path):
    p = load_text(tmp_path, edit("version: 1\n", "version: 1\nunits: {angle: deg}\n",
                                 edit("  margin: 0.0\n", "  margin: 0.0\n  wrist: 10\n  elbow: 89.9\n")))
    assert p.singularity.wrist == pytest.approx(math.radians(10), rel=1e-15)
    assert p.singularity.elbow == pytest.approx(math.radians(89.9), rel=1e-15)
