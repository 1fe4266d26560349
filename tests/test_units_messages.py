"""Messages quote values as the program wrote them: a program in mm and deg is refused, warned and
hinted at with the words of its SI twin, every number in mm, mm/s, mm/s^2, deg or deg/s equal to the
twin's converted (to the digits printed), and no SI unit left; its tables head their lengths in mm.

The twin is written by hand, field by field (program_texts.in_units), and the comparison reads the printed words
only."""

from __future__ import annotations

import math
import re
from pathlib import Path

import pytest
import yaml
from program_texts import in_units
from typer.testing import CliRunner

from cobotplan.check import check_file
from cobotplan.cli import app

PROGRAMS = Path(__file__).resolve().parent.parent / "programs"
runner = CliRunner()


def edited(name: str, change=None) -> dict:
    data = yaml.safe_load((PROGRAMS / name).read_text())
    if change is not None:
        change(data)
    return data


def _set(path: tuple, value):
    def change(data):
        node = data
        for key in path[:-1]:
            node = node[key]
        node[path[-1]] = value
    return change


#: Refused and warned programs whose messages come from every stage that phrases values: the region's
#: verdicts, the corridor's limits, the arm's bands, the two-axis planner, the measured rows, the
#: warnings of a plan, and check's hints.
CASES = {
    "endpoint-inside": edited("infeasible_endpoint_inside.yaml"),
    "crossing": edited("infeasible_crossing.yaml"),
    "rail": edited("paper_ur10_line.yaml", lambda d: (_set(("cart", "limits"), [0.5, 1.0])(d),
                                                      _set(("singularity", "radius"), 0.25)(d))),
    "cart-speed": edited("paper_ur10_line.yaml", _set(("cart", "max_velocity"), 0.001)),
    "cart-acceleration": edited("paper_ur10_line.yaml", _set(("cart", "max_acceleration"), 1e-5)),
    "speed-jump": edited("paper_ur10_line.yaml"),
    "wrist": edited("ur10_wrist_band.yaml", _set(("singularity", "wrist"), 0.35)),
    "passing-rest": edited("ur5_arc.yaml", _set(("cart", "max_acceleration"), 0.005)),
    "planar-winding": edited("infeasible_planar_winding.yaml"),
    "planar-crossing": edited("planar_ur10_gantry_narrow_y.yaml", _set(("cart", "limits"),
                                                                      [[0.0, 2.0], [-0.029, 0.029]])),
    "planar-elbow": edited("planar_ur10_keep_in_reach.yaml", _set(("cart", "limits"), [[0.0, 2.0], [-0.5, 0.132]])),
    "planar-speed": edited("planar_ur10_keep_in_reach.yaml", _set(("cart", "max_velocity"), [0.3, 0.001])),
}

NUMBER = r"-?\d+(?:\.\d*)?(?:e[-+]?\d+)?"
#: Written unit -> (its SI twin's unit, the factor from SI).
UNITS = {"mm/s^2": ("m/s^2", 1000.0), "mm/s": ("m/s", 1000.0), "mm": ("m", 1000.0), "deg/s": ("rad/s", None),
         "deg": ("rad", None), "s": ("s", 1.0)}
#: A number, then more numbers of a list or range, then its unit.
QUANTITY = re.compile(rf"({NUMBER})((?:(?:, |\.\.|\] x \[|\) and \()(?:{NUMBER}))*)([\])]*) "
                      r"(mm/s\^2|mm/s|mm|deg/s|deg|m/s\^2|m/s|m|rad/s|rad|s)(?![\w/])")


def _parts(text: str, axes: int, written: bool) -> tuple[str, list[tuple[str, str | None]]]:
    """``text`` with its numbers replaced by '#', and each number with the unit that follows it (None
    when none does: |sin q5| = 0.2474, a count). A waypoint's ``joints [...]`` are in the units its
    field is written in (mm and deg when ``written``): the cart's ``axes`` first, in the length unit,
    then the arm's, in the angle."""
    numbers: list[tuple[str, str | None]] = []

    def joints(m: re.Match) -> str:
        values = re.findall(NUMBER, m.group(1))
        units = [("mm" if written else "m") if k < axes else ("deg" if written else "rad") for k in range(len(values))]
        numbers.extend(zip(values, units))
        return "joints [" + ", ".join("#" for _ in values) + "]"

    text = re.sub(r"joints \[([^\]]*)\]", joints, text)

    def quantity(m: re.Match) -> str:
        values = re.findall(NUMBER, m.group(0)[: m.start(4) - m.start(0)])
        numbers.extend((v, m.group(4)) for v in values)
        unit = UNITS.get(m.group(4), (m.group(4),))[0]
        return re.sub(NUMBER, "#", m.group(0)[: m.start(4) - m.start(0)]) + "<" + unit + ">"

    marked = QUANTITY.sub(quantity, text)
    rest = []
    for piece in re.split(r"(<[^>]*>)", marked):
        if piece.startswith("<"):
            rest.append(piece)
            continue
        for v in re.findall(rf"(?<![\w.]){NUMBER}", piece):
            numbers.append((v, None))
        rest.append(re.sub(rf"(?<![\w.]){NUMBER}", "#", piece))
    return "".join(rest), numbers


def _decimals(text: str) -> float:
    """Half a unit in the last printed digit of ``text``."""
    mantissa, _, exponent = text.partition("e")
    places = len(mantissa.split(".")[1]) if "." in mantissa else 0
    return 0.5 * 10.0 ** (-places + (int(exponent) if exponent else 0))


def assert_same_message(si: str, written: str, axes: int = 1) -> None:
    skeleton_si, numbers_si = _parts(si, axes, False)
    skeleton_w, numbers_w = _parts(written, axes, True)
    assert skeleton_w == skeleton_si, f"\n{si}\n{written}"
    assert not re.search(r"\d (m|m/s|m/s\^2|rad|rad/s)(?![\w/])", written), written
    # the skeletons are equal, so both lists hold the same numbers in the same order (the quantities
    # first, then the numbers without a unit)
    assert len(numbers_si) == len(numbers_w)
    for (a, unit_a), (b, unit_b) in zip(numbers_si, numbers_w):
        if unit_b is None:
            assert unit_a is None and a == b, f"{a} != {b}\n{si}\n{written}"
            continue
        assert UNITS.get(unit_b, (None,))[0] == unit_a, f"{unit_a} vs {unit_b}\n{si}\n{written}"
        factor = UNITS[unit_b][1]
        expected = float(a) * factor if factor is not None else math.degrees(float(a))
        slack = _decimals(b) + _decimals(a) * (factor or math.degrees(1.0))
        assert abs(float(b) - expected) <= slack * 1.001 + 1e-12, f"{b} {unit_b} is not {a} {unit_a}\n{si}\n{written}"


def _messages(path: Path) -> list[str]:
    result = check_file(path)
    assert result.valid, result.errors
    out = []
    for s in result.segments:
        out += [s.detail or "", *s.hints, *s.warnings]
    return out


@pytest.mark.parametrize("case", sorted(CASES))
def test_messages_in_mm_and_deg_are_the_si_twin_s(tmp_path, case):
    data = CASES[case]
    si, written = tmp_path / "si.yaml", tmp_path / "written.yaml"
    si.write_text(yaml.safe_dump(data))
    written.write_text(yaml.safe_dump(in_units(data, "mm", "deg")))
    a, b = _messages(si), _messages(written)
    assert any(a), f"{case}: no message to compare"
    assert len(a) == len(b)
    axes = len(data["cart"].get("axes", ["x"]))
    for x, y in zip(a, b):
        assert_same_message(x, y, axes)


def test_the_comparison_can_fail():
    """The comparison refuses a number left in SI, a wrong conversion and changed words."""
    good = "the flange is 0.3084 m from joint 1's axis (needs more than 0.2000 m)"
    assert_same_message(good, "the flange is 308.4 mm from joint 1's axis (needs more than 200.0 mm)")
    for bad in ("the flange is 0.3084 m from joint 1's axis (needs more than 200.0 mm)",
                "the flange is 308.6 mm from joint 1's axis (needs more than 200.0 mm)",
                "the flange is 308.4 mm from joint 2's axis (needs more than 200.0 mm)"):
        with pytest.raises(AssertionError):
            assert_same_message(good, bad)


def test_tables_head_lengths_in_the_program_s_unit(tmp_path):
    written = tmp_path / "written.yaml"
    written.write_text(yaml.safe_dump(in_units(edited("paper_ur10_line.yaml"), "mm", "deg")))
    plan = runner.invoke(app, ["plan", str(written), "-o", str(tmp_path / "w.csv")], terminal_width=250)
    assert plan.exit_code == 0, plan.output
    row = next(line for line in plan.output.splitlines() if "P1 -> P2" in line)
    assert "min clearance mm" in plan.output and "between rows mm" in plan.output
    clearance = float(row.split("│")[4])
    si = check_file(PROGRAMS / "paper_ur10_line.yaml")
    check = runner.invoke(app, ["check", str(written)], terminal_width=250)
    assert "max r_C mm" in check.output, check.output
    radius = float(next(line for line in check.output.splitlines() if "P1 -> P2" in line).split("│")[5])
    assert abs(radius - si.segments[0].max_radius * 1000) <= 0.1
    assert 200.0 < clearance < 200.1  # the plan keeps r_C = 200 mm, by micrometres
