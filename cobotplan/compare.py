"""Side-by-side comparison of the cart-law methods on one program (paper §4, Figs. 5-8).

:func:`compare_program` prepares the program once (its robot and sampled motions,
:func:`~cobotplan.plan.prepare`), plans it per method with :func:`~cobotplan.plan.plan_prepared`
(no planning is re-implemented here) and
measures each method's produced rows against the paper's three requirements
(§2.3): the flange on the taught path, the taught joints at every waypoint, and
the flange outside the cylinder of radius r_C around joint 1's axis.

On a two-axis cart (``cart.axes: [x, y]``) each axis's speed is held against its own
limit, the cart's travel is the length of its path in the (x, y) plane, and the figures
and headers that concern the cart name its axes (``cart_x``, ``cart_y``).

Every figure is recomputed from the rows (``SegmentPlan.joints``), which exist
even when a segment failed verification. When a segment has no rows (the
geometry is infeasible, or the method found no cart law) the row figures of
that method are unknown: NaN in Python, ``null`` in JSON, and it neither
avoids the singularity nor reaches the taught joints.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

from .bounds import WAYPOINT_TOLERANCE
from .errors import InputError, InputProblem
from .findings import Reason
from .plan import METHODS, Plan, plan_prepared, prepare
from .program import Program

if TYPE_CHECKING:  # rich is imported where the table is made
    from rich.console import JustifyMethod

#: Methods compared by default, in the paper's order of presentation plus ours.
DEFAULT_METHODS = ("linear", "redundant", "variational", "corridor")

_NAN = float("nan")
#: Findings on the rows that say they break a limit: the cart's travel, its speed or acceleration, a joint's.
LIMIT_REASONS = frozenset({Reason.RAIL, Reason.CART_LIMITS, Reason.JOINT_LIMITS})


@dataclass(frozen=True)
class MethodResult:
    """Figures of one method on one program, measured on its rows.

    Attributes:
        method: Method name.
        min_clearance: Smallest flange distance from joint 1's axis over all rows [m] (NaN: no rows).
        avoids_singularity: Every row has clearance > r_C (False when some segment has no rows).
        max_waypoint_error: Largest |q - q_taught| over all joints and waypoints [m or rad].
        reaches_taught: ``max_waypoint_error`` ≤ :data:`~cobotplan.bounds.WAYPOINT_TOLERANCE`.
        max_path_error: Largest flange distance from the taught primitive [m].
        max_joint_speed_ratio: Largest joint speed over its limit (arm joints; each cart axis
            against its own ``cart.max_velocity`` when the program gives one) [-].
        cart_travel: Length of the cart's path through the rows [m]: Σ|Δq0| on one axis, the
            path length Σ|Δ(x, y)| in the plane on two.
        seconds: Planning time of the method [s] (``Plan.seconds``, model loading excluded).
        complete: Every segment has rows.
        findings: The planner's own findings (why segments were not accepted).
        plan: The full plan (for plots; not part of the JSON).
        cart_names: The cart's axes as the CSV names them: ``("cart",)`` or ``("cart_x", "cart_y")``.
        cart_speed_ratios: Per cart axis, its largest speed over its own limit [-] (NaN where the
            axis has no limit or a segment has no rows).
        within_limits: Every segment has rows and none breaks the cart's travel, speed or
            acceleration limits or a joint's limits (the planner's measurement of the rows).
    """

    method: str
    min_clearance: float
    avoids_singularity: bool
    max_waypoint_error: float
    reaches_taught: bool
    max_path_error: float
    max_joint_speed_ratio: float
    cart_travel: float
    seconds: float
    complete: bool = True
    findings: tuple[str, ...] = ()
    plan: Plan | None = field(default=None, repr=False, compare=False)
    cart_names: tuple[str, ...] = ("cart",)
    cart_speed_ratios: tuple[float, ...] = (_NAN,)
    within_limits: bool = True

    def as_json(self) -> dict:
        """The JSON figures (NaN -> None); on two axes also ``cart_speed_ratios``, per axis name."""
        doc: dict[str, object] = {
            "method": self.method,
            "min_clearance": _json_float(self.min_clearance),
            "avoids_singularity": bool(self.avoids_singularity),
            "max_waypoint_error": _json_float(self.max_waypoint_error),
            "reaches_taught": bool(self.reaches_taught),
            "within_limits": bool(self.within_limits),
            "max_path_error": _json_float(self.max_path_error),
            "max_joint_speed_ratio": _json_float(self.max_joint_speed_ratio),
            "cart_travel": _json_float(self.cart_travel),
            "seconds": _json_float(self.seconds),
        }
        if len(self.cart_names) > 1:
            doc["cart_speed_ratios"] = {name: _json_float(r)
                                        for name, r in zip(self.cart_names, self.cart_speed_ratios)}
        return doc


@dataclass(frozen=True)
class Comparison:
    """All methods on one program.

    Attributes:
        program: The taught program.
        radius: r_C [m], the radius the clearance is judged against.
        methods: One result per method, in the order asked.
        seconds: Wall time of the whole comparison [s] (model loading included).
    """

    program: Program
    radius: float
    methods: tuple[MethodResult, ...]
    seconds: float = 0.0

    def result(self, method: str) -> MethodResult:
        """The result of ``method``.

        Raises:
            KeyError: the method was not compared.
        """
        for r in self.methods:
            if r.method == method:
                return r
        raise KeyError(f"method '{method}' was not compared (compared: "
                       f"{', '.join(r.method for r in self.methods)})")

    def as_json(self) -> dict:
        """``{"program": name, "methods": [...]}``; serialisable with ``allow_nan=False``."""
        return {"program": self.program.display_name, "methods": [r.as_json() for r in self.methods]}


def _json_float(value: float) -> float | None:
    value = float(value)
    return value if math.isfinite(value) else None


def measure_plan(plan: Plan, radius: float,
                 cart_max_velocity: float | tuple[float | None, ...] | None = None) -> MethodResult:
    """The comparison figures of one plan, from the measurement of its rows
    (:func:`cobotplan.verify.measure`).

    Args:
        radius: r_C [m]; a row avoids the singularity when its clearance is larger.
        cart_max_velocity: The cart's speed limits [m/s], per axis (``cart.velocity_limits``;
            None for an axis without one), or one number for a one-axis cart, or None to leave
            the cart out of the joint-speed ratio. Each axis is held against its own limit.
    """
    names = plan.robot.cart_names
    limits = _per_axis_limits(cart_max_velocity, len(names))
    found = [seg.measurement for seg in plan.segments]
    if not found or any(m is None or len(m.times) == 0 for m in found):
        return MethodResult(plan.method, _NAN, False, _NAN, False, _NAN, _NAN, _NAN, plan.seconds, False,
                            _messages(plan), plan, names, (_NAN,) * len(names), within_limits=False)
    measured = [m for m in found if m is not None]  # all of them, as just checked
    ratios = [m.max_joint_speed_ratio for m in measured]
    axis_ratios = tuple(max(float(m.cart_speeds[a]) / limit for m in measured) if limit else _NAN
                        for a, limit in enumerate(limits))
    for a, limit in enumerate(limits):
        if limit:
            ratios += [float(m.cart_speeds[a]) / limit for m in measured]
    min_clearance = min(m.min_clearance for m in measured)
    max_waypoint = max(m.waypoint_error for m in measured)
    return MethodResult(
        method=plan.method,
        min_clearance=min_clearance,
        avoids_singularity=bool(min_clearance > radius),
        max_waypoint_error=max_waypoint,
        reaches_taught=bool(max_waypoint <= WAYPOINT_TOLERANCE),
        max_path_error=max(m.max_path_error for m in measured),
        max_joint_speed_ratio=max(ratios),
        cart_travel=sum(m.cart_travel for m in measured),
        seconds=plan.seconds,
        complete=True,
        findings=_messages(plan),
        plan=plan,
        cart_names=names,
        cart_speed_ratios=axis_ratios,
        within_limits=not any(f.reason in LIMIT_REASONS for f in plan.findings),
    )


def _per_axis_limits(limits: float | tuple[float | None, ...] | None, axes: int) -> tuple[float | None, ...]:
    """Speed limits [m/s] per axis from one number, one per axis, or None."""
    if limits is None or isinstance(limits, (int, float)):
        return (limits,) * axes
    limits = tuple(limits)
    if len(limits) != axes:
        raise ValueError(f"{len(limits)} cart speed limit(s) for {axes} cart axis/axes")
    return limits


def _messages(plan: Plan) -> tuple[str, ...]:
    return tuple(f"{plan.label(f)}: {f.message}" for f in plan.findings)


def compare_program(program: Program | str | Path, methods=DEFAULT_METHODS) -> Comparison:
    """Plan ``program`` with each of ``methods`` and measure the rows of each.

    Args:
        program: A loaded program, or the path of a program file.
        methods: Method names (see :data:`cobotplan.plan.METHODS`).

    Raises:
        InputError: an unknown method, or the program does not fit its robot (or cannot be read).
    """
    methods = tuple(methods)
    unknown = [m for m in methods if m not in METHODS]
    if unknown or not methods:
        what = f"unknown method '{unknown[0]}'" if unknown else "no method to compare"
        raise InputError([InputProblem(Path("--methods"), 0, 0, "", what, f"use some of {', '.join(METHODS)}")])
    if not isinstance(program, Program):
        from .program import load_program

        program = load_program(Path(program))
    started = time.perf_counter()
    radius = float(program.singularity.radius)
    limits = program.cart.velocity_limits
    robot, motions = prepare(program)  # the same robot and samples for every method
    results = tuple(measure_plan(plan_prepared(program, robot, motions, m), radius, limits) for m in methods)
    return Comparison(program, radius, results, time.perf_counter() - started)


def _fmt(value: float, spec: str) -> str:
    return "-" if not math.isfinite(value) else format(value, spec)


def compare_table(comparison: Comparison):
    """A :class:`rich.table.Table`, one row per method, units in the headers (on two axes the
    cart's column names its axes: its travel is the length of its path in the plane)."""
    from rich.table import Table

    r_c = comparison.radius
    from rich.markup import escape

    units = comparison.program.units
    table = Table(title=escape(f"{comparison.program.display_name}: methods compared (r_C = "
                               f"{units.show(r_c, 'length')})"),
                  title_justify="left")
    names = comparison.methods[0].cart_names if comparison.methods else ("cart",)
    planar = len(names) > 1
    columns: list[tuple[str, JustifyMethod]] = [
        ("method", "left"), (f"min clearance {units.length}", "right"), ("avoids r_C", "center"),
        ("waypoint err m|rad", "right"), ("reaches taught", "center"), ("in limits", "center"),
        ("path err mm", "right"), ("joint speed / limit", "right")]
    if planar:  # each axis against its own limit
        columns += [(f"{name} speed / limit", "right") for name in names]
    columns += [(f"cart travel {units.length}" if not planar else f"{','.join(names)} path {units.length}", "right"),
                ("time s", "right")]
    for col, just in columns:
        table.add_column(col, justify=just)
    for r in comparison.methods:
        per_axis = [_fmt(v, ".3g") for v in r.cart_speed_ratios] if planar else []
        table.add_row(
            r.method,
            _fmt(units.from_si(r.min_clearance, "length"), units.spec("length", ".4f")),
            "yes" if r.avoids_singularity else "NO",
            _fmt(r.max_waypoint_error, ".3g"),
            "yes" if r.reaches_taught else "NO",
            "yes" if r.within_limits else "NO",
            _fmt(r.max_path_error * 1e3, ".3g"),
            _fmt(r.max_joint_speed_ratio, ".3g"),
            *per_axis,
            _fmt(units.from_si(r.cart_travel, "length"), units.spec("length", ".4f")),
            _fmt(r.seconds, ".3f"),
        )
    return table
