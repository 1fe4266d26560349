"""Located messages: pydantic's errors and the reader's findings as ``FILE:LINE:COL: field: message (hint)``.

Every message names the field, says what is wrong and what would be right; the
hint tables below hold the "what would be right" of every field, in the
program's own units. A value is quoted as the user wrote it, with its unit.
Unknown keys, choices and model names get a "did you mean" from :func:`did_you_mean`.

Units hints
-----------
A program read in m and rad may have been written in mm or deg (the teach
pendant shows those). The rule, applied by :func:`unit_findings` after the
schema passed and by the robot checks:

- a length no cell can have is an **error** with a hint to declare
  ``units: {length: mm}``: a singularity radius or margin or a tool offset over
  10 m (no arm reaches that far), a mount offset over 100 m, a rail limit or a
  ``via``/``pose`` position over 1000 m from the world origin, a cart speed over
  100 m/s, an acceleration over 1000 m/s^2;
- a length a cell could have but hardly ever has is a located **warning** with
  the same hint: over 2 m (the reach of the largest UR arms), 10 m, 100 m,
  10 m/s and 100 m/s^2 for the same groups;
- an angle of more than a full turn in a ``pose`` or an ``rpy`` is a warning
  with a hint to declare ``units: {angle: deg}``; a ``wrist``/``elbow`` over its
  range that would fit in degrees gets that hint in its error, and so does an arm
  joint outside the model's limits whose value is more than a turn but would fit
  in degrees (:func:`degrees_hint`, used by the robot checks).

Programs in mm or deg are not second-guessed.
"""

from __future__ import annotations

import difflib
import math
import re
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ValidationError

from ..errors import InputError, InputProblem
from .schema import (
    MAX_BAND,
    MAX_MAGNITUDE,
    MIN_TIME,
    ONE_AXIS,
    PER_AXIS,
    CartSpec,
    Loc,
    Placement,
    PlannerSpec,
    Program,
    RobotSpec,
    SingularitySpec,
    Waypoint,
    count_text,
    declared_axes,
)
from .units import SI, Quantity, Units, quantity_at

#: Most problems listed one by one (YAML-level, schema or robot checks), then a count of the rest.
MAX_YAML_PROBLEMS = 50
#: Longest text of a value quoted back in a message [characters].
MAX_QUOTED = 40
#: Similarity (difflib ratio) from which a known name is offered as "did you mean".
SUGGESTION_CUTOFF = 0.6

#: Hint of a length read in m that looks like mm.
MM_HINT = "lengths are read in m: if this program's lengths are in mm, add 'units: {length: mm}'"
#: Hint of an angle read in rad that looks like degrees.
DEG_HINT = "angles are read in rad: if this program's angles are in degrees, add 'units: {angle: deg}'"
#: Lengths [m] read in m above which a value looks like mm: (warning above, error above).
LENGTH_BOUNDS: dict[str, tuple[float, float]] = {"reach": (2.0, 10.0), "mount": (10.0, 100.0),
                                                 "travel": (100.0, 1000.0)}
#: Cart rates read in m above which they look like mm: (warning above, error above) [m/s, m/s^2].
RATE_BOUNDS: dict[str, tuple[float, float]] = {"velocity": (10.0, 100.0), "acceleration": (100.0, 1000.0)}
#: One turn [rad]: an angle beyond it, read in rad, looks like degrees.
TURN = 2 * math.pi


def quote(text: str, limit: int = MAX_QUOTED) -> str:
    """``text`` in quotes, cut to ``limit`` characters (with its length) when longer."""
    return f"'{text}'" if len(text) <= limit else f"'{text[:limit]}...' ({len(text)} characters)"


def did_you_mean(word: str, choices: Iterable[str]) -> str:
    """``"; did you mean 'flange'?"`` for the known name closest to ``word``, or ``""``.

    Words of fewer than three letters get no suggestion (``cm`` is not ``m``).
    """
    if len(word) < 3:
        return ""
    choices = list(choices)
    lowered = {c.lower(): c for c in choices}
    close = difflib.get_close_matches(word.lower(), list(lowered), n=1, cutoff=SUGGESTION_CUTOFF)
    return f"; did you mean '{lowered[close[0]]}'?" if close and lowered[close[0]] != word else ""


# ---------------------------------------------------------------------------------------
# Field help, in the program's units: {L} length, {A} angle, {V} speed, {C} acceleration,
# {B} the largest wrist/elbow band.
# ---------------------------------------------------------------------------------------

_TOP_HINTS: dict[tuple[str, ...], str] = {
    ("version",): "write 'version: 1'",
    ("name",): "a text label; defaults to the file's stem",
    ("units",): "keys length (m or mm) and angle (rad or deg)",
    ("units", "length"): "m or mm; default m",
    ("units", "angle"): "rad or deg; default rad",
    ("robot",): "keys model or urdf, flange, mount, tcp",
    ("robot", "model"): "an example-robot-data name such as ur3, ur5, ur10, or an e-series arm such as ur10e",
    ("robot", "urdf"): "a URDF path, relative to this file",
    ("robot", "flange"): "the name of a frame of the model, e.g. tool0",
    ("robot", "mount"): "keys xyz ({L}) and rpy ({A})",
    ("robot", "mount", "xyz"): "give 3 numbers x, y, z in {L}",
    ("robot", "mount", "rpy"): "give 3 numbers roll, pitch, yaw in {A}",
    ("robot", "tcp"): "keys xyz ({L}) and rpy ({A}): the tool centre point in the flange frame",
    ("robot", "tcp", "xyz"): "give 3 numbers x, y, z in {L}",
    ("robot", "tcp", "rpy"): "give 3 numbers roll, pitch, yaw in {A}",
    ("cart",): "keys axes, limits, max_velocity, max_acceleration",
    ("cart", "axes"): "[x] for a rail, or [x, y] for a planar cart or a gantry; default [x]",
    ("singularity",): "keys radius, margin, wrist, elbow",
    ("singularity", "radius"): "the cylinder radius r_C in {L}, > 0",
    ("singularity", "margin"): "extra clearance in {L}, >= 0, default 0",
    ("singularity", "wrist"): "the wrist band in {A}, |sin q5| >= sin(wrist): at least 0, below {B}, default 0",
    ("singularity", "elbow"): "the elbow band in {A}, |sin q3| >= sin(elbow): at least 0, below {B}, default 0",
    ("planner",): "keys method, step, alpha",
    ("planner", "method"): "one of linear, variational, corridor, redundant; or leave it out",
    ("planner", "step"): "the sample period in s, > 0",
    ("planner", "alpha"): "the weight of the variational functional, > 0, default 0.01",
    ("waypoints",): "a list of at least 2 waypoints",
}
#: Help that depends on the number of cart axes: (one axis, two axes).
_AXES_HINTS: dict[tuple[str, ...], tuple[str, str]] = {
    ("cart", "limits"): ("give [lower, upper] in {L} with lower < upper",
                         "give one [lower, upper] in {L} per axis, in the order of cart.axes"),
    ("cart", "max_velocity"): ("a speed in {V}, > 0; leave it out for no limit",
                               "a speed in {V}, > 0, for every axis or one per axis; leave it out for no limit"),
    ("cart", "max_acceleration"): ("an acceleration in {C}, > 0; leave it out for no limit",
                                   "an acceleration in {C}, > 0, for every axis or one per axis; "
                                   "leave it out for no limit"),
    ("waypoints", "#", "joints"): ("give 7 numbers: q0 in {L} then 6 arm joints in {A}",
                                   "give 8 numbers: cart x and y in {L}, then 6 arm joints in {A}"),
}
_WAYPOINT_HINTS: dict[str, str] = {
    "": "a mapping with keys name, joints and, after the first, move and duration",
    "name": "a unique text label, e.g. P1",
    "pose": "give 6 numbers: x, y, z in {L} then phi, theta, psi in {A}, R = Rz(phi) Ry(theta) Rx(psi)",
    "move": "line or arc",
    "via": "give 3 numbers x, y, z in {L}, world frame: a point on the arc",
    "duration": "the segment's duration in s, > 0",
    "timing": "one of linear, quintic, trapezoidal; default quintic",
}
_MODELS: dict[tuple[str, ...], type[BaseModel]] = {
    (): Program,
    ("units",): Units,
    ("robot",): RobotSpec,
    ("robot", "mount"): Placement,
    ("robot", "tcp"): Placement,
    ("cart",): CartSpec,
    ("singularity",): SingularitySpec,
    ("planner",): PlannerSpec,
    ("waypoints", "#"): Waypoint,
}


def _generic(loc: Loc) -> tuple[str, ...]:
    """Field path with list indices of waypoints replaced by '#'."""
    return tuple("#" if isinstance(p, int) else p for p in loc)


def _fill(template: str, units: Units) -> str:
    for token, text in (("{L}", units.name("length")), ("{A}", units.name("angle")),
                        ("{V}", units.name("velocity")), ("{C}", units.name("acceleration")),
                        ("{B}", units.show(MAX_BAND, "angle"))):
        template = template.replace(token, text)
    return template


def hint_for(loc: Loc, units: Units = SI, axes: int = 1) -> str:
    """The field's help text in ``units``; an element (``joints[3]``) gets its list's help."""
    loc = tuple(loc)
    while loc and isinstance(loc[-1], int) and not (len(loc) == 2 and loc[0] == "waypoints"):
        loc = loc[:-1]
    g = _generic(loc)
    if g in _AXES_HINTS:
        return _fill(_AXES_HINTS[g][axes > 1], units)
    if len(g) >= 2 and g[:2] == ("waypoints", "#"):
        return _fill(_WAYPOINT_HINTS.get(g[2] if len(g) > 2 else "", ""), units)
    return _fill(_TOP_HINTS.get(g, ""), units)


def _keys(loc: Loc) -> tuple[str, ...]:
    model = _MODELS.get(_generic(loc))
    return tuple(model.model_fields) if model is not None else ()


def allowed_keys(loc: Loc) -> str:
    """The keys the mapping at ``loc`` takes, comma-separated (empty when unknown)."""
    return ", ".join(_keys(loc))


def describe(value: Any) -> str:
    """A value as a message quotes it."""
    if value is None:
        return "nothing (null)"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return quote(value) if value else "empty text"
    if isinstance(value, (int, float)):
        return f"{value:g}" if isinstance(value, float) else str(value)
    if isinstance(value, dict):
        return "a mapping"
    if isinstance(value, list):
        return f"a list of {len(value)}"
    return repr(value)


def _written(data: Any, loc: Loc, default: Any) -> Any:
    """The value at ``loc`` in the data as read from the file (before the SI conversion)."""
    node = data
    for part in loc:
        if isinstance(part, int) and isinstance(node, list) and 0 <= part < len(node):
            node = node[part]
        elif isinstance(part, str) and isinstance(node, dict) and part in node:
            node = node[part]
        else:
            return default
    return node


def _number(value: Any, quantity: Quantity | None, units: Units) -> str:
    """A number as the user wrote it, with its unit when it has one."""
    text = describe(value)
    if quantity is not None and isinstance(value, (int, float)) and not isinstance(value, bool):
        return f"{text} {units.name(quantity)}"
    return text


def _without_tags(loc: Loc) -> Loc:
    """The location without the tags pydantic adds after a per-axis cart field."""
    out: list[str | int] = []
    for part in loc:
        if part in (ONE_AXIS, PER_AXIS) and out and out[-1] in ("limits", "max_velocity", "max_acceleration"):
            continue
        out.append(part)
    return tuple(out)


_COMPARISONS = {"greater_than": ">", "greater_than_equal": ">=", "less_than": "<", "less_than_equal": "<="}


def _satisfies(value: float, op: str, bound: float) -> bool:
    return {">": value > bound, ">=": value >= bound, "<": value < bound, "<=": value <= bound}[op]


def _translate(err: Mapping[str, Any], data: Any, units: Units, axes: int) -> list[tuple[Loc, str, str, bool]]:
    """One pydantic error -> ``(loc, message, hint, at_key)`` items."""
    loc: Loc = _without_tags(tuple(err["loc"]))
    kind = err["type"]
    ctx = err.get("ctx") or {}
    value = _written(data, loc, err.get("input"))
    quantity = quantity_at(loc, axes)
    hint = hint_for(loc, units, axes)
    if kind == "program_rule":
        # A rule about a whole mapping (no sub-field) points at that mapping's key; a rule
        # without its own hint gets the field's help.
        return [(loc + tuple(sub), msg, h or hint_for(loc + tuple(sub), units, axes), not sub)
                for sub, msg, h in ctx["issues"]]
    if kind == "missing":
        if loc and isinstance(loc[-1], int):  # a fixed-size tuple that is too short
            parent = loc[:-1]
            given = _written(data, parent, None)
            n = len(given) if isinstance(given, list) else 0
            return [(parent, count_text(n, True), hint, False)]
        return [(loc, f"missing required key '{loc[-1]}'", hint, False)]
    if kind == "extra_forbidden":
        key = str(loc[-1])
        allowed = _keys(loc[:-1])
        return [(loc, f"unknown key {quote(key)}{did_you_mean(key, allowed)}",
                 f"allowed keys: {', '.join(allowed)}" if allowed else "", True)]
    if kind in ("too_short", "too_long"):
        n = len(value) if isinstance(value, (list, tuple)) else ctx.get("actual_length", 0)
        if (kind == "too_short" and n >= ctx.get("min_length", 0)) or \
                (kind == "too_long" and n <= ctx.get("max_length", n)):
            return []  # pydantic counts only the valid items; the invalid ones are reported
        if loc == ("waypoints",):
            return [(loc, f"has {n} waypoint{'s' if n != 1 else ''}, at least 2 are needed", hint, False)]
        return [(loc, count_text(n, kind == "too_short"), hint, False)]
    if kind in ("float_type", "float_parsing", "int_type"):
        return [(loc, f"expected a number, got {describe(value)}", hint, False)]
    if kind == "finite_number":
        return [(loc, f"expected a finite number, got {describe(value)}", hint, False)]
    if kind == "too_short_time":
        return [(loc, f"must be at least {MIN_TIME:g} s, got {_number(value, 'time', units)}", hint, False)]
    if kind == "out_of_range":
        shown = describe(ctx.get("value", value))
        return [(loc, f"{shown} is out of the supported range [-{MAX_MAGNITUDE:g}, {MAX_MAGNITUDE:g}]",
                 f"{hint}; no cell needs a larger number" if hint else
                 "no cell needs a larger number", False)]
    if kind in _COMPARISONS:
        op = _COMPARISONS[kind]
        bound = float(next(iter(ctx.values())))
        shown = f"{bound:g}" if quantity is None or bound == 0 else units.show(bound, quantity)
        if quantity == "angle" and units.angle == "rad" and isinstance(value, (int, float)) \
                and _satisfies(math.radians(value), op, bound):
            hint = f"{hint}; {DEG_HINT}" if hint else DEG_HINT
        got = _number(value, quantity, units)
        limit = bound if quantity is None else units.from_si(bound, quantity)
        if got == shown and isinstance(value, (int, float)) and not isinstance(value, bool) and value != limit:
            # rounding shows the two alike (1.5708 < 1.5708): show them to the digit they differ at
            unit = "" if quantity is None else f" {units.name(quantity)}"
            shown, got = f"{limit!r}{unit}", f"{float(value)!r}{unit}"
        return [(loc, f"must be {op} {shown}, got {got}", hint, False)]
    if kind in ("tuple_type", "list_type"):
        return [(loc, f"expected a list, got {describe(value)}", hint, False)]
    if kind in ("model_type", "model_attributes_type", "dict_type"):
        allowed_text = allowed_keys(loc)
        return [(loc, f"expected a mapping, got {describe(value)}",
                 f"allowed keys: {allowed_text}" if allowed_text else hint, False)]
    if kind in ("string_type",):
        return [(loc, f"expected text, got {describe(value)}",
                 f"{hint}; put it in quotes if it looks like a number or true/false" if hint
                 else "put it in quotes", False)]
    if kind == "string_too_short":
        return [(loc, "must not be empty", hint, False)]
    if kind == "literal_error":
        expected = str(ctx.get("expected", ""))
        guess = did_you_mean(value, re.findall(r"'([^']*)'", expected)) if isinstance(value, str) else ""
        return [(loc, f"{describe(value)} is not allowed{guess}", hint or f"expected {expected}", False)]
    if kind == "unsupported_version":
        shown = repr(value) if isinstance(value, float) else describe(value)  # 1.0, not 1
        return [(loc, f"unsupported version {shown}", "this cobotplan reads 'version: 1', a whole number", False)]
    message = str(err.get("msg", "invalid value"))
    for prefix in ("Value error, ", "Assertion failed, "):
        message = message.removeprefix(prefix)
    return [(loc, message, hint, False)]


def _waypoint_names(data: Any) -> dict[int, str]:
    names: dict[int, str] = {}
    wps = data.get("waypoints") if isinstance(data, dict) else None
    if isinstance(wps, list):
        for i, wp in enumerate(wps):
            if isinstance(wp, dict) and isinstance(wp.get("name"), str) and wp["name"]:
                names[i] = wp["name"]
    return names


def validation_problems(exc: ValidationError, source, data: Any, units: Units = SI) -> list[InputProblem]:
    """Pydantic's errors as located problems in file order.

    Args:
        exc: The error of validating the program.
        source: The :class:`~cobotplan.program.source.SourceMap` of the file.
        data: The program as read from the file, in its own units (values are quoted from it).
        units: The units the program declares.
    """
    names = _waypoint_names(data)
    axes = declared_axes(data)
    problems: list[InputProblem] = []
    seen: set[tuple[Loc, str]] = set()
    for err in exc.errors(include_url=False):
        for loc, message, hint, at_key in _translate(err, data, units, axes):
            if (loc, message) in seen:
                continue
            seen.add((loc, message))
            if len(loc) >= 2 and loc[0] == "waypoints" and isinstance(loc[1], int) and loc[1] in names:
                message = f"waypoint '{names[loc[1]]}': {message}"
            problems.append(source.problem(loc, message, hint, key=at_key))
    problems.sort(key=lambda p: (p.line, p.column))
    return problems


# ---------------------------------------------------------------------------------------
# Units hints
# ---------------------------------------------------------------------------------------


def degrees_hint(value: float, lower: float, upper: float, units: Units) -> str:
    """:data:`DEG_HINT` when an arm joint ``value`` read in rad is more than a turn and would
    fit in ``[lower, upper]`` [rad] as degrees; else ``""``."""
    if units.angle != "rad" or abs(value) <= TURN or not lower <= math.radians(value) <= upper:
        return ""
    return DEG_HINT


_LENGTH_TEXT = {
    "reach": ("is beyond the reach of the largest UR arms (more than {w:g} m)",
              "is beyond the reach of any arm (more than {e:g} m)"),
    "mount": ("puts the arm base more than {w:g} m from its carriage",
              "puts the arm base more than {e:g} m from its carriage: no cell is that large"),
    "travel": ("is more than {w:g} m from the world origin",
               "is more than {e:g} m from the world origin: no cell is that large"),
    "velocity": ("is very fast for a cart (more than {w:g} m/s)", "is faster than any cart (more than {e:g} m/s)"),
    "acceleration": ("is a very high acceleration for a cart (more than {w:g} m/s^2)",
                     "is more than any cart accelerates (more than {e:g} m/s^2)"),
}


def _largest(loc: Loc, values: Iterable[float], first: int = 0) -> tuple[Loc, float]:
    """The element of ``values`` with the largest magnitude, and its location ``loc[first + k]``."""
    items = list(values)
    k = max(range(len(items)), key=lambda i: abs(items[i]))
    return loc + (first + k,), items[k]


def _length_items(program: Program) -> list[tuple[str, Loc, float]]:
    """(group, loc, SI value) of every length and rate the rule of the module docstring looks at."""
    out: list[tuple[str, Loc, float]] = []
    s, r, c = program.singularity, program.robot, program.cart
    out += [("reach", ("singularity", "radius"), s.radius), ("reach", ("singularity", "margin"), s.margin)]
    picks: list[tuple[str, tuple[Loc, float]]] = [("mount", _largest(("robot", "mount", "xyz"), r.mount.xyz))]
    if r.tcp is not None:
        picks.append(("reach", _largest(("robot", "tcp", "xyz"), r.tcp.xyz)))
    per_axis = c.axis_count > 1
    for k, pair in enumerate(c.travel):
        picks.append(("travel", _largest(("cart", "limits", k) if per_axis else ("cart", "limits"), pair)))
    for key, group in (("max_velocity", "velocity"), ("max_acceleration", "acceleration")):
        value = getattr(c, key)
        if isinstance(value, tuple):
            picks.append((group, _largest(("cart", key), value)))
        elif value is not None:
            out.append((group, ("cart", key), value))
    for i, wp in enumerate(program.waypoints):
        if wp.via is not None:
            picks.append(("travel", _largest(("waypoints", i, "via"), wp.via)))
        if wp.pose is not None:
            picks.append(("travel", _largest(("waypoints", i, "pose"), wp.pose[:3])))
    out += [(group, *pick) for group, pick in picks]
    return out


def _angle_items(program: Program) -> list[tuple[Loc, float]]:
    out = [_largest(("robot", "mount", "rpy"), program.robot.mount.rpy)]
    if program.robot.tcp is not None:
        out.append(_largest(("robot", "tcp", "rpy"), program.robot.tcp.rpy))
    for i, wp in enumerate(program.waypoints):
        if wp.pose is not None:
            out.append(_largest(("waypoints", i, "pose"), wp.pose[3:], first=3))
    return out


def unit_findings(program: Program) -> tuple[list[InputProblem], list[InputProblem]]:
    """(errors, warnings): the values of a program read in m or rad that look like mm or deg.

    The rule is the module docstring's; both lists are located at the values.
    """
    errors: list[InputProblem] = []
    warnings: list[InputProblem] = []
    if program.units.length == "m":
        for group, loc, value in _length_items(program):
            warn, error = LENGTH_BOUNDS.get(group) or RATE_BOUNDS[group]
            if abs(value) <= warn:
                continue
            unit = {"velocity": "m/s", "acceleration": "m/s^2"}.get(group, "m")
            text = _LENGTH_TEXT[group][abs(value) > error].format(w=warn, e=error)
            (errors if abs(value) > error else warnings).append(
                program.problem(loc, f"{value:g} {unit} {text}", MM_HINT))
    if program.units.angle == "rad":
        for loc, value in _angle_items(program):
            if abs(value) > TURN:
                warnings.append(program.problem(loc, f"{value:g} rad is more than a full turn", DEG_HINT))
    return errors, warnings


# ---------------------------------------------------------------------------------------
# Collections of problems
# ---------------------------------------------------------------------------------------


def capped(path: Path, problems: list[InputProblem], more: str = "") -> InputError:
    """The problems in file order, the first MAX_YAML_PROBLEMS of them, then a count of the rest.

    ``more`` says what was not even looked at (it is added to that last line).
    """
    shown = sorted(problems, key=lambda p: (p.line, p.column))
    notes = []
    if len(shown) > MAX_YAML_PROBLEMS:
        notes.append(f"{len(shown) - MAX_YAML_PROBLEMS} more problems of the same kinds are not shown")
        shown = shown[:MAX_YAML_PROBLEMS]
    if more:
        notes.append(more)
    if notes:
        shown.append(InputProblem(path, 0, 0, "", "; ".join(notes)))
    return InputError(shown)


def problem_at(path: Path, line: int, col: int, message: str, hint: str = "") -> InputError:
    """An :class:`InputError` with one problem about the file at (line, col)."""
    return InputError([InputProblem(path, line, col, "", message, hint)])
