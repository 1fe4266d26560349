"""Rich tables and JSON documents for the commands' reports."""

from __future__ import annotations

from typing import TYPE_CHECKING

from rich.markup import escape
from rich.table import Table

from ..plan import Plan
from ..threshold import quote

if TYPE_CHECKING:
    from rich.console import JustifyMethod


def _fmt(value: float, spec: str = ".4f") -> str:
    return "-" if value != value else format(value, spec)  # NaN -> "-"


def plan_table(plan: Plan, verbose: bool = False) -> Table:
    """Per-segment summary: method, clearance (in the program's length unit), end joint error,
    samples, time, status (``verbose``: also the cart solver's iterations and the IK method)."""
    units = plan.program.units
    table = Table(title=escape(f"{plan.program.display_name}: {plan.method} on {plan.robot.name}"),
                  title_justify="left")
    columns: tuple[tuple[str, JustifyMethod], ...] = (
        ("seg", "right"), ("from -> to", "left"), ("method", "left"), (f"min clearance {units.length}", "right"),
        (f"between rows {units.length}", "right"), ("end joint err", "right"), ("path err mm", "right"),
        ("samples", "right"), ("solve s", "right"), ("status", "left")) + ((("solver", "left"),) if verbose else ())
    for col, just in columns:
        table.add_column(col, justify=just)
    for seg in plan.segments:
        m = seg.measurement
        status = "ok" if seg.ok else (str(seg.reason) if seg.joints is None else "FAILED")
        table.add_row(
            str(seg.motion.index), escape(f"{seg.motion.start_name} -> {seg.motion.end_name}"), plan.method,
            _clearance(units, m.min_clearance) if m else "-", _clearance(units, m.min_clearance_between) if m else "-",
            _fmt(m.end_joint_error, ".1e") if m else "-",
            _fmt(m.max_path_error * 1e3, ".4f") if m else "-",
            str(len(seg.motion.times)), _fmt(seg.seconds, ".3f"), status,
            *((_solver(seg),) if verbose else ()),
        )
    return table


def _clearance(units, value: float) -> str:
    """A clearance [m] to a micrometre, in the program's length unit."""
    return "-" if value != value else units.number(value, "length", ".6f")


def _solver(seg) -> str:
    parts = []
    if seg.cart is not None and seg.cart.note:
        parts.append(f"cart: {seg.cart.note}")
    if seg.ik is not None:
        parts.append(f"IK {seg.ik.method} {seg.ik.seconds * 1e3:.1f} ms")
    return "; ".join(parts) or "-"


def check_table(result) -> Table:
    """Per-segment verdicts of ``check`` for one program (max r_C in the program's length unit)."""
    units = result.units
    table = Table(title=escape(f"{result.path}: {result.name}"), title_justify="left")
    for col in ("seg", "from -> to", "feasible", "reason", f"max r_C {units.length}", "hints and warnings"):
        table.add_column(col)
    for s in result.segments:
        notes = [*s.hints, *(f"warning: {w}" for w in s.warnings)]
        if s.detail and not s.feasible:
            notes.insert(0, s.detail)
        radius = quote(units.from_si(s.max_radius, "length"), units.decimals("length", 4), up=False)
        table.add_row(str(s.index), escape(f"{s.start} -> {s.end}"), "yes" if s.feasible else "NO",
                      s.reason or "-", radius, escape("\n".join(notes)) or "-")
    return table
