"""The taught program's schema (format version 1): pydantic models and their rules, no I/O.

The format is the public contract in ``man/program-format.md``. Every value is
checked here (types, ranges, cross-field rules). Reading the YAML and the source
map are :mod:`cobotplan.program.source`; turning pydantic's errors into located
messages is :mod:`cobotplan.program.messages`; the declared units are
:mod:`cobotplan.program.units`.

Units
-----
Every number a model holds is SI (m, rad, s). A file written in mm or deg is
converted by the reader before validation; the validation context
``{"units": Units}`` only says how rule messages show values (as the user wrote
them). A model built in Python is SI, whatever its ``units`` field says.

Field-path convention
---------------------
Fields are written as dotted paths with list indices in brackets, e.g.
``waypoints[1].joints[0]``. Indices are **0-based, exactly as in the YAML
list** (``waypoints[0]`` is the first waypoint, ``joints[0]`` is q0). When a
problem is inside a waypoint whose name is known, the message starts with
``waypoint 'NAME': `` so that the user does not have to count. Line and
column are 1-based and point at the offending value; an unknown or duplicate
key points at the key; a missing key points at its parent's key (or, for a
list item, at the start of that item).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, Literal

from pydantic import (
    AfterValidator,
    AllowInfNan,
    BaseModel,
    ConfigDict,
    Discriminator,
    Field,
    PrivateAttr,
    Strict,
    Tag,
    ValidationInfo,
    field_validator,
    model_validator,
)
from pydantic_core import PydanticCustomError

from ..errors import InputProblem
from ..options import METHODS
from .units import SI, Units

if TYPE_CHECKING:
    from .source import SourceMap

#: The accepted ``cart.axes``: a rail along world x, or a planar cart / gantry in x and y.
CART_AXES = (("x",), ("x", "y"))
#: Joints of the arm after the cart values in a waypoint's ``joints``.
ARM_JOINTS = 6
#: Largest magnitude of any number as written in a program (m or mm, rad or deg, s ...). Far
#: beyond any cell, and small enough that squares and products of a few values stay finite.
MAX_MAGNITUDE = 1e6
#: Most trajectory rows a program may need (sum over segments of ceil(duration / step),
#: plus the first row). About 2.5 kB of memory per row while planning.
MAX_ROWS = 1_000_000
#: Shortest accepted planner.step and segment duration [s]; shorter ones overflow the
#: planner's finite differences (1/dt^2) and no controller samples that fast.
MIN_TIME = 1e-6
#: Most waypoints a program may have (a 1 MiB file holds about 9000 written out in full).
MAX_WAYPOINTS = 10_000
#: A duration/step ratio within this of an integer counts as that integer.
INTEGER_RATIO_TOLERANCE = 1e-9
#: Upper bound (exclusive) of ``singularity.wrist`` and ``singularity.elbow`` [rad].
MAX_BAND = math.pi / 2

Loc = tuple[str | int, ...]


def interval_count(duration: float, step: float) -> int:
    """n = ceil(duration / step), a ratio within 1e-9 of an integer counting as that integer."""
    ratio = duration / step
    nearest = round(ratio)
    if abs(ratio - nearest) <= INTEGER_RATIO_TOLERANCE:
        return max(1, int(nearest))
    return max(1, math.ceil(ratio))


def field_path(loc: Iterable[str | int]) -> str:
    """``('waypoints', 1, 'joints', 0)`` -> ``'waypoints[1].joints[0]'``."""
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += f".{part}" if out else str(part)
    return out


def count_text(n: int, few: bool) -> str:
    """``'has 6 values, too few'``: the message of a list of the wrong length."""
    return f"has {n} value{'' if n == 1 else 's'}, too {'few' if few else 'many'}"


def declared_axes(data: Any) -> int:
    """Cart values per waypoint that raw program data declares: 2 for ``cart.axes: [x, y]``, else 1."""
    cart = data.get("cart") if isinstance(data, dict) else None
    axes = cart.get("axes") if isinstance(cart, dict) else None
    return 2 if isinstance(axes, list) and len(axes) == 2 else 1


def _units(info: ValidationInfo) -> Units:
    """The units rule messages show values in: the context's, else SI."""
    context = info.context
    units = context.get("units") if isinstance(context, dict) else None
    return units if isinstance(units, Units) else SI


# ---------------------------------------------------------------------------------------
# Value types
# ---------------------------------------------------------------------------------------


def _in_range(value: float) -> float:
    if abs(value) > MAX_MAGNITUDE:
        raise PydanticCustomError("out_of_range", "out of range", {"value": value})
    return value


#: A finite float of magnitude <= MAX_MAGNITUDE; ints are accepted, strings and booleans are not.
Real = Annotated[float, Strict(), AllowInfNan(False), AfterValidator(_in_range)]
Positive = Annotated[Real, Field(gt=0)]
NonNegative = Annotated[Real, Field(ge=0)]
#: A singularity band [rad]: 0 <= value < pi/2.
Band = Annotated[NonNegative, Field(lt=MAX_BAND)]


def _long_enough(value: float) -> float:
    if value < MIN_TIME:
        raise PydanticCustomError("too_short_time", "too short", {"value": value})
    return value


#: A time [s] of at least MIN_TIME.
Time = Annotated[Positive, AfterValidator(_long_enough)]
Vec3 = tuple[Real, Real, Real]
Pose6 = tuple[Real, Real, Real, Real, Real, Real]
Name = Annotated[str, Field(min_length=1)]
Interval = tuple[Real, Real]

#: Tags of the two forms of a per-axis cart value; pydantic puts them in an error's location
#: after the field (``cart.limits.<tag>[1]``), and the messages leave them out.
ONE_AXIS, PER_AXIS = "one axis", "per axis"


def _limits_form(value: Any) -> str:
    nested = isinstance(value, (list, tuple)) and any(isinstance(v, (list, tuple)) for v in value)
    return PER_AXIS if nested else ONE_AXIS


def _rate_form(value: Any) -> str:
    return PER_AXIS if isinstance(value, (list, tuple)) else ONE_AXIS


#: ``[lower, upper]`` for one axis, or one such pair per axis [m].
Limits = Annotated[Annotated[Interval, Tag(ONE_AXIS)] | Annotated[tuple[Interval, ...], Tag(PER_AXIS)],
                   Discriminator(_limits_form)]
#: One positive number for every axis, or one per axis [m/s or m/s^2].
Rate = Annotated[Annotated[Positive, Tag(ONE_AXIS)] | Annotated[tuple[Positive, ...], Tag(PER_AXIS)],
                 Discriminator(_rate_form)]

_CONFIG = ConfigDict(extra="forbid", frozen=True)


def _rule_error(issues: list[tuple[Loc, str, str]]) -> PydanticCustomError:
    """One pydantic error carrying several located rule violations.

    ``issues`` are ``(sub_loc, message, hint)`` relative to the validated
    object (an empty hint: the field's own help); the messages unfold them into
    separate problems.
    """
    summary = "; ".join(f"{field_path(loc) or 'here'}: {msg}" for loc, msg, _ in issues)
    return PydanticCustomError("program_rule", "{summary}",
                               {"summary": summary, "issues": tuple(issues)})


# ---------------------------------------------------------------------------------------
# Models
# ---------------------------------------------------------------------------------------


class Placement(BaseModel):
    """A rigid placement: xyz [m], then rpy [rad] with R = Rz(yaw) Ry(pitch) Rx(roll).

    ``robot.mount`` is the arm base in the carriage frame, ``robot.tcp`` the tool
    centre point in the flange frame.
    """

    model_config = _CONFIG

    xyz: Vec3 = (0.0, 0.0, 0.0)
    rpy: Vec3 = (0.0, 0.0, 0.0)


#: The arm base in the carriage frame (the name the format's first version used).
Mount = Placement


class RobotSpec(BaseModel):
    """The arm: a ``model`` name or a ``urdf`` path (exactly one), the flange, mount and tool.

    ``model`` is any example-robot-data name or a UR e-series name (see :mod:`cobotplan.robot.dh`); the
    robot loader refuses other names. ``tcp`` None: the tool centre point is the flange.
    """

    model_config = _CONFIG

    model: Name | None = None
    urdf: Name | None = None
    flange: Name = "tool0"
    mount: Placement = Placement()
    tcp: Placement | None = None

    @model_validator(mode="after")
    def _one_source(self) -> RobotSpec:
        if self.model is not None and self.urdf is not None:
            raise _rule_error([(("urdf",), "both 'model' and 'urdf' are given",
                                "give exactly one of 'model' and 'urdf'")])
        if self.model is None and self.urdf is None:
            raise _rule_error([((), "neither 'model' nor 'urdf' is given",
                                "give exactly one, e.g. 'model: ur10' or 'urdf: cells/arm.urdf'")])
        return self


def _per_axis(value: float | tuple[float, ...] | None, count: int) -> tuple[float | None, ...]:
    if isinstance(value, tuple):
        return value
    return (value,) * count


class CartSpec(BaseModel):
    """The linear axes: ``axes`` and, per axis, travel [m], speed [m/s] and acceleration [m/s^2] limits.

    With one axis (``axes: [x]``, the default), ``limits`` is ``(lower, upper)`` and
    ``max_velocity`` / ``max_acceleration`` are numbers or None, exactly as in the
    format's first version. With ``axes: [x, y]``, ``limits`` is one ``(lower, upper)``
    per axis and each rate is one number for every axis or one per axis. Code that
    handles any number of axes uses :attr:`travel`, :attr:`velocity_limits` and
    :attr:`acceleration_limits`, which are per axis in both cases.
    """

    model_config = _CONFIG

    axes: tuple[Literal["x", "y"], ...] = ("x",)
    limits: Limits
    max_velocity: Rate | None = None
    max_acceleration: Rate | None = None

    @property
    def axis_count(self) -> int:
        """Number of cart axes (cart values at the start of each waypoint's ``joints``)."""
        return len(self.axes)

    @property
    def travel(self) -> tuple[tuple[float, float], ...]:
        """(lower, upper) travel of each axis [m], in the order of :attr:`axes`."""
        limits: Any = self.limits
        return (limits,) if not isinstance(limits[0], tuple) else limits

    @property
    def velocity_limits(self) -> tuple[float | None, ...]:
        """Speed limit of each axis [m/s]; None: no limit."""
        return _per_axis(self.max_velocity, self.axis_count)

    @property
    def acceleration_limits(self) -> tuple[float | None, ...]:
        """Acceleration limit of each axis [m/s^2]; None: no limit."""
        return _per_axis(self.max_acceleration, self.axis_count)

    @model_validator(mode="after")
    def _per_axis_rules(self, info: ValidationInfo) -> CartSpec:
        units = _units(info)
        length = units.name("length")
        if self.axes not in CART_AXES:
            raise _rule_error([(("axes",), f"[{', '.join(self.axes)}] is not allowed",
                                "give [x] for a rail, or [x, y] for a planar cart or a gantry")])
        issues: list[tuple[Loc, str, str]] = []
        n = self.axis_count
        limits: Any = self.limits
        per_axis = isinstance(limits[0], tuple)
        if n == 1 and per_axis:
            issues.append((("limits",), "one [lower, upper] per axis needs 'axes: [x, y]'",
                           f"with one axis give [lower, upper] in {length}"))
        elif n > 1 and not per_axis:
            issues.append((("limits",), f"with axes [{', '.join(self.axes)}] give one [lower, upper] per axis",
                           f"e.g. [[lower, upper], [lower, upper]] in {length}, in the order of cart.axes"))
        elif per_axis and len(limits) != n:
            issues.append((("limits",), count_text(len(limits), len(limits) < n),
                           f"give one [lower, upper] in {length} per axis of cart.axes"))
        else:
            for k, (lo, hi) in enumerate(self.travel):
                if not lo < hi:
                    issues.append((("limits", k) if per_axis else ("limits",),
                                   f"lower limit {units.show(lo, 'length')} is not below upper limit "
                                   f"{units.show(hi, 'length')}",
                                   f"give [lower, upper] in {length} with lower < upper"))
        for key in ("max_velocity", "max_acceleration"):
            value = getattr(self, key)
            if not isinstance(value, tuple):
                continue
            if n == 1:
                issues.append(((key,), "one number per axis needs 'axes: [x, y]'",
                               "with one axis give one number"))
            elif len(value) != n:
                issues.append(((key,), count_text(len(value), len(value) < n),
                               "give one number for every axis, or one per axis of cart.axes"))
        if issues:
            raise _rule_error(issues)
        return self


class SingularitySpec(BaseModel):
    """The three singularities of a UR arm.

    ``radius`` r_C [m] and ``margin`` [m]: the flange stays outside the cylinder of
    radius r_C (plus the margin the planner keeps) around joint 1's axis.
    ``wrist`` and ``elbow`` [rad], 0 <= value < pi/2, default 0 (not constrained):
    |sin q5| >= sin(wrist) and |sin q3| >= sin(elbow) at every instant; only arms
    with the UR kinematic structure take a non-zero value (a robot check).
    """

    model_config = _CONFIG

    radius: Positive
    margin: NonNegative = 0.0
    wrist: Band = 0.0
    elbow: Band = 0.0


class PlannerSpec(BaseModel):
    """Planner choice and parameters: sample period ``step`` [s], functional weight ``alpha``."""

    model_config = _CONFIG

    method: Literal[METHODS] | None = None  # type: ignore[valid-type]
    step: Time
    alpha: Positive = 0.01


class Waypoint(BaseModel):
    """One taught configuration and how it is reached from the previous waypoint.

    ``joints`` holds the cart values [m] (one per cart axis) then the arm's 6
    joints [rad]; how many cart values is the program's rule (7 or 8 numbers here).
    ``pose`` is x, y, z [m] then phi, theta, psi [rad]; ``via`` is x, y, z [m].
    """

    model_config = _CONFIG

    name: Name
    joints: Annotated[tuple[Real, ...], Field(min_length=1 + ARM_JOINTS, max_length=2 + ARM_JOINTS)]
    pose: Pose6 | None = None
    move: Literal["line", "arc"] | None = None
    via: Vec3 | None = None
    duration: Time | None = None
    timing: Literal["linear", "quintic", "trapezoidal"] | None = None

    @property
    def timing_law(self) -> str:
        """The segment's timing law; ``quintic`` when ``timing`` is absent."""
        return self.timing or "quintic"

    @model_validator(mode="after")
    def _via_matches_move(self, info: ValidationInfo) -> Waypoint:
        if self.move == "arc" and self.via is None:
            raise _rule_error([(("via",), "an arc needs 'via', a point on the arc",
                                f"add 'via: [x, y, z]' in {_units(info).name('length')}, world frame")])
        if self.move == "line" and self.via is not None:
            raise _rule_error([(("via",), "a line has no 'via'",
                                "remove 'via', or use 'move: arc'")])
        return self


class Program(BaseModel):
    """A taught program (format version 1), all values SI. Build it with :func:`load_program`.

    Beyond the format's keys: :attr:`cart_axes_count`, :attr:`cart_positions` and
    :attr:`arm_joints` split the waypoints' ``joints``; :attr:`units` are the units
    the file was written in (for display); :attr:`warnings` are the located warnings
    of the reader (values that look like another unit); :attr:`source` locates fields.
    """

    model_config = _CONFIG

    version: Literal[1]
    name: Name | None = None
    units: Units = SI
    robot: RobotSpec
    cart: CartSpec
    singularity: SingularitySpec
    planner: PlannerSpec
    waypoints: Annotated[tuple[Waypoint, ...], Field(min_length=2)]

    _source: SourceMap | None = PrivateAttr(default=None)
    _warnings: tuple[InputProblem, ...] = PrivateAttr(default=())

    @field_validator("version", mode="before")
    @classmethod
    def _exact_version(cls, value: Any) -> Any:
        # Literal[1] alone would accept true and 1.0.
        if isinstance(value, bool) or not isinstance(value, int) or value != 1:
            raise PydanticCustomError("unsupported_version", "unsupported version {value}",
                                      {"value": value})
        return value

    @field_validator("waypoints", mode="after")
    @classmethod
    def _waypoint_rules(cls, waypoints: tuple[Waypoint, ...], info: ValidationInfo):
        issues: list[tuple[Loc, str, str]] = []
        first_index: dict[str, int] = {}
        for i, wp in enumerate(waypoints):
            if wp.name in first_index:
                issues.append(((i, "name"), f"the name '{wp.name}' is already used by "
                               f"waypoints[{first_index[wp.name]}]", "waypoint names must be unique"))
            else:
                first_index[wp.name] = i
        start = waypoints[0]
        for key in ("move", "duration", "timing", "via"):
            if getattr(start, key) is not None:
                issues.append(((0, key), f"the first waypoint is the start and has no '{key}'",
                               f"remove '{key}' here; later waypoints say how they are reached"))
        for i, wp in enumerate(waypoints[1:], start=1):
            if wp.move is None:
                issues.append(((i, "move"), "missing 'move' (how this waypoint is reached "
                               "from the previous one)", "add 'move: line' or 'move: arc'"))
            if wp.duration is None:
                issues.append(((i, "duration"), "missing 'duration' of the segment "
                               "that ends here", "add 'duration: SECONDS', > 0"))
        cart = info.data.get("cart")
        if isinstance(cart, CartSpec):
            issues += _taught_cart_issues(waypoints, cart, _units(info))
        if issues:
            raise _rule_error(issues)
        return waypoints

    @model_validator(mode="after")
    def _row_budget(self) -> Program:
        step = self.planner.step
        rows, longest, longest_at = 1, 0, 1
        for i, wp in enumerate(self.waypoints[1:], start=1):
            duration = float(wp.duration or 0.0)
            n = interval_count(duration, step) if duration / step <= MAX_ROWS else MAX_ROWS + 1
            rows += n
            if n > longest:
                longest, longest_at = n, i
            if rows > MAX_ROWS:
                break
        if rows > MAX_ROWS:
            name = self.waypoints[longest_at].name
            raise _rule_error([(("planner", "step"), f"step {step:g} s needs more than {MAX_ROWS} "
                                f"trajectory rows (segment to '{name}' alone needs "
                                f"{'more than ' + str(MAX_ROWS) if longest > MAX_ROWS else longest})",
                                "raise planner.step or shorten the durations: at most "
                                f"{MAX_ROWS} rows in all, a row every step")])
        return self

    # -- derived ----------------------------------------------------------------------

    @property
    def cart_axes_count(self) -> int:
        """Number of cart axes: 1 (``axes: [x]``) or 2 (``axes: [x, y]``)."""
        return self.cart.axis_count

    @property
    def cart_positions(self) -> tuple[tuple[float, ...], ...]:
        """Each waypoint's taught cart values [m], one per cart axis."""
        n = self.cart_axes_count
        return tuple(wp.joints[:n] for wp in self.waypoints)

    @property
    def arm_joints(self) -> tuple[tuple[float, ...], ...]:
        """Each waypoint's taught arm joints [rad], in model order."""
        n = self.cart_axes_count
        return tuple(wp.joints[n:] for wp in self.waypoints)

    @property
    def source(self) -> SourceMap:
        """Where the program's values came from (file and YAML marks)."""
        if self._source is None:  # built in Python: no file, nothing is located
            from .source import SourceMap

            return SourceMap(Path("<memory>"))
        return self._source

    @property
    def warnings(self) -> tuple[InputProblem, ...]:
        """Located warnings of the reader: values that look like they are in other units."""
        return self._warnings

    @property
    def path(self) -> Path:
        """The program file (``<memory>`` for a program built in Python)."""
        return self.source.path

    @property
    def display_name(self) -> str:
        """``name``, or the file's stem when absent."""
        return self.name if self.name is not None else self.path.stem

    @property
    def times(self) -> tuple[float, ...]:
        """Waypoint times t_j [s]: 0.0, then the cumulative sums of the durations."""
        out = [0.0]
        for wp in self.waypoints[1:]:
            out.append(out[-1] + float(wp.duration or 0.0))
        return tuple(out)

    def problem(self, loc: Iterable[str | int], message: str, hint: str = "") -> InputProblem:
        """A located :class:`InputProblem` about field ``loc`` of this program.

        The message is prefixed with ``waypoint 'NAME': `` for waypoint fields.
        """
        loc = tuple(loc)
        if len(loc) >= 2 and loc[0] == "waypoints" and isinstance(loc[1], int) \
                and 0 <= loc[1] < len(self.waypoints):
            message = f"waypoint '{self.waypoints[loc[1]].name}': {message}"
        return self.source.problem(loc, message, hint)


def _taught_cart_issues(waypoints: tuple[Waypoint, ...], cart: CartSpec, units: Units) -> list[tuple[Loc, str, str]]:
    """Joints of the right length for the cart's axes, and every taught cart value inside its travel."""
    issues: list[tuple[Loc, str, str]] = []
    n = cart.axis_count
    per_axis = n > 1
    for i, wp in enumerate(waypoints):
        if len(wp.joints) != n + ARM_JOINTS:
            issues.append(((i, "joints"), count_text(len(wp.joints), len(wp.joints) < n + ARM_JOINTS), ""))
            continue
        for k, (lo, hi) in enumerate(cart.travel):
            q = wp.joints[k]
            if lo <= q <= hi:
                continue
            name = f"cart {cart.axes[k]}" if per_axis else "q0"
            field = f"cart.limits[{k}]" if per_axis else "cart.limits"
            issues.append(((i, "joints", k), f"{name} = {units.show(q, 'length')} is outside {field} "
                           f"{units.show_list((lo, hi), 'length')}",
                           f"teach {name} inside the {'travel of that axis' if per_axis else 'rail travel'}, "
                           f"or widen {field}"))
    return issues
