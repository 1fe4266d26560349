"""cobotplan against the independent reference on every generated program (cobotplan as a black box).

For each program of tools/generate_programs.py (see tests/reference/suite.py for how many):

* ``cobotplan check --json`` says feasible if and only if the reference finds a feasible law;
* when both say feasible, ``cobotplan plan`` writes a CSV that the reference's checker accepts
  (path, taught joints, clearance and bands at and between rows, limits, speed continuity);
* when both say infeasible, the reference's reason is among cobotplan's, where the issue names
  the reason (:data:`NAMED_REASONS`);
* for the margin programs, cobotplan's max_radius is the largest radius that passes with the
  margin unchanged (within 1 mm).

The CLI entry point is the only part of cobotplan used. Until the whole-program law lands the
comparison is expected to fail: flip :data:`WHOLE_PROGRAM_LAW_MERGED` to make it strict.

The agreement table (per kind: programs, reference feasible, cobotplan feasible, agreements)::

    python tests/test_pipeline_reference.py            # COBOTPLAN_REFERENCE_PER_KIND programs per kind
"""

from __future__ import annotations

import json
import sys
import tempfile
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import pytest
from reference import suite
from reference.checker import check_csv
from typer.testing import CliRunner

from cobotplan.cli import app

#: Flip when the whole-program law of issue 11 is merged: the comparison must then pass.
WHOLE_PROGRAM_LAW_MERGED = True
pytestmark = pytest.mark.xfail(not WHOLE_PROGRAM_LAW_MERGED, strict=False,
                               reason="the whole-program law of issue 11 is not merged yet")

#: Reasons the issue names: where the reference gives one of these, cobotplan must give it too.
NAMED_REASONS = {"start-inside", "end-inside", "crossing", "rail", "cart-limits", "winding", "reach", "wrist",
                 "elbow"}
MAX_RADIUS_TOLERANCE = 1e-3  # m

runner = CliRunner()


@dataclass(frozen=True)
class Row:
    name: str
    kind: str
    reference_feasible: bool
    reference_reason: str | None
    valid: bool  # cobotplan read the program
    feasible: bool  # cobotplan's check
    reasons: tuple[str, ...]  # cobotplan's segment reasons
    csv_ok: bool | None  # the reference's checker on cobotplan's plan (both feasible)
    csv_failures: tuple[str, ...]
    radius_ok: bool | None  # margin programs
    detail: str

    @property
    def feasibility_agrees(self) -> bool:
        return self.feasible == self.reference_feasible

    @property
    def reason_agrees(self) -> bool | None:
        if self.feasible or self.reference_feasible or self.reference_reason not in NAMED_REASONS:
            return None
        return self.reference_reason in self.reasons

    @property
    def agrees(self) -> bool:
        return (self.feasibility_agrees and self.csv_ok is not False and self.reason_agrees is not False
                and self.radius_ok is not False)


@cache
def checked() -> dict:
    """cobotplan's check --json on every generated program, by name (one invocation)."""
    paths = [suite.path_of(g.name) for g in suite.generated()]
    result = runner.invoke(app, ["check", *map(str, paths), "--json"])
    assert result.exception is None or isinstance(result.exception, SystemExit), result.output
    doc = json.loads(result.stdout)
    return {Path(p["path"]).stem: p for p in doc["programs"]}


@cache
def row(name: str) -> Row:
    g = next(g for g in suite.generated() if g.name == name)
    verdict = suite.verdict(name)
    cp = checked()[name]
    valid, feasible = bool(cp["valid"]), bool(cp["feasible"])
    reasons = tuple(s["reason"] for s in cp.get("segments", []) if s["reason"])
    csv_ok, failures = None, ()
    if feasible and verdict.feasible:
        with tempfile.TemporaryDirectory() as tmp:
            out = Path(tmp) / f"{name}.csv"
            result = runner.invoke(app, ["plan", str(suite.path_of(name)), "-o", str(out)])
            if result.exit_code == 0 and out.exists():
                c = check_csv(suite.program(name), out)
                csv_ok, failures = c.ok, c.failures
            else:
                csv_ok, failures = False, (f"plan exited {result.exit_code}",)
    radius_ok = None
    if "max_radius" in g.extra and valid and cp["segments"]:
        radius_ok = abs(cp["segments"][0]["max_radius"] - g.extra["max_radius"]) <= MAX_RADIUS_TOLERANCE
    detail = ("; ".join(cp["errors"])[:200] if not valid else
              f"cobotplan {'feasible' if feasible else reasons}, reference "
              f"{'feasible' if verdict.feasible else verdict.reason}"
              + (f"; CSV: {failures[0]}" if failures else "")
              + (f"; max_radius {cp['segments'][0]['max_radius']:.4f} vs {g.extra['max_radius']:.4f}"
                 if radius_ok is False else ""))
    return Row(name, g.kind, verdict.feasible, verdict.reason, valid, feasible, reasons, csv_ok, failures,
               radius_ok, detail)


@pytest.mark.parametrize("name", [g.name for g in suite.generated()])
def test_cobotplan_agrees_with_the_reference(name):
    r = row(name)
    assert r.valid, r.detail
    assert r.feasibility_agrees, r.detail
    assert r.csv_ok is not False, r.detail
    assert r.reason_agrees is not False, r.detail
    assert r.radius_ok is not False, r.detail


def table(rows: list[Row]) -> str:
    """Markdown: per kind, programs, reference feasible, cobotplan feasible (invalid), agreements."""
    kinds = list(dict.fromkeys(r.kind for r in rows))
    head = ("| kind | programs | reference feasible | cobotplan feasible | cobotplan invalid | feasible iff "
            "| CSV accepted | reasons agree | max_radius agrees | all agree |")
    lines = [head, "|" + "---|" * 10]

    def frac(sel, key):
        vals = [key(r) for r in sel if key(r) is not None]
        return f"{sum(vals)}/{len(vals)}" if vals else "-"

    for kind in kinds + ["all"]:
        sel = rows if kind == "all" else [r for r in rows if r.kind == kind]
        lines.append(f"| {kind} | {len(sel)} | {sum(r.reference_feasible for r in sel)} | "
                     f"{sum(r.feasible for r in sel)} | {sum(not r.valid for r in sel)} | "
                     f"{sum(r.feasibility_agrees for r in sel)} | {frac(sel, lambda r: r.csv_ok)} | "
                     f"{frac(sel, lambda r: r.reason_agrees)} | {frac(sel, lambda r: r.radius_ok)} | "
                     f"{sum(r.agrees for r in sel)} |")
    return "\n".join(lines)


if __name__ == "__main__":
    rows = [row(g.name) for g in suite.generated()]
    print(table(rows))
    if "-v" in sys.argv:
        for r in rows:
            if not r.agrees:
                print(f"{r.name}: {r.detail}")
