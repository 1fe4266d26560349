"""The units a program is written in (``units: {length, angle}``) and their conversion to SI.

A program's numbers are read in its declared units: every length in ``length``
(m or mm), every angle in ``angle`` (rad or deg); times are always in s. The
loaded :class:`~cobotplan.program.Program` holds SI values (m, rad, s)
everywhere, and keeps the declared :class:`Units` so that messages and commands
can show values the way the user wrote them.

Which field holds which quantity is defined once, here, by :func:`quantity_at`.

Messages quote values as the program wrote them. The planner works in SI and phrases its
findings and warnings with :func:`say` (and :func:`say_span`, :func:`say_xy`), which show an
SI value in the units of the program being planned: the stage entries run inside
:func:`shown_in` with the program's units, the way ``numpy.printoptions`` sets how arrays
print. Outside it, values show in SI.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from contextvars import ContextVar
from typing import Literal

from pydantic import BaseModel, ConfigDict

#: The physical quantity of a number in a program.
Quantity = Literal["length", "angle", "velocity", "acceleration", "time", "turn_rate"]

#: Written length units and how many of them make one metre.
PER_METRE = {"m": 1.0, "mm": 1000.0}

#: Decimals fewer than SI's that a written unit needs for the same resolution (1e-4 m is 0.1 mm;
#: 1e-4 rad is 0.006 deg).
FEWER_DECIMALS = {"mm": 3, "deg": 1}


class Units(BaseModel):
    """The program's declared units; SI (m, rad) when the program has no ``units``."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    length: Literal["m", "mm"] = "m"
    angle: Literal["rad", "deg"] = "rad"

    @property
    def is_si(self) -> bool:
        """True for m and rad: the written numbers are the SI values."""
        return self.length == "m" and self.angle == "rad"

    def name(self, quantity: Quantity) -> str:
        """The written unit of ``quantity``: ``mm``, ``mm/s``, ``mm/s^2``, ``deg``, ``deg/s``, ``s`` ..."""
        if quantity == "angle":
            return self.angle
        if quantity == "turn_rate":
            return self.angle + "/s"
        if quantity == "time":
            return "s"
        return self.length + {"length": "", "velocity": "/s", "acceleration": "/s^2"}[quantity]

    def to_si(self, value: float, quantity: Quantity) -> float:
        """A written value -> SI (m, rad, m/s, m/s^2, rad/s, s)."""
        if quantity in ("angle", "turn_rate"):
            return math.radians(value) if self.angle == "deg" else value
        if quantity == "time" or self.length == "m":
            return value
        return value / PER_METRE[self.length]

    def from_si(self, value: float, quantity: Quantity) -> float:
        """An SI value -> the written units (the inverse of :meth:`to_si`)."""
        if quantity in ("angle", "turn_rate"):
            return math.degrees(value) if self.angle == "deg" else value
        if quantity == "time" or self.length == "m":
            return value
        return value * PER_METRE[self.length]

    def decimals(self, quantity: Quantity, si_decimals: int) -> int:
        """Decimals of a written value of ``quantity`` with the resolution of ``si_decimals`` in SI
        (4 in m is 1 in mm: :data:`FEWER_DECIMALS`)."""
        return max(0, si_decimals - FEWER_DECIMALS.get(self.name(quantity).split("/")[0], 0))

    def spec(self, quantity: Quantity, spec: str) -> str:
        """The format spec for written values of ``quantity`` that matches ``spec`` for SI ones: a
        fixed-point one (``.4f``) keeps its resolution (:meth:`decimals`); others (``g``, ``.3e``)
        stay as they are."""
        fixed = re.fullmatch(r"([^.]*)\.(\d+)f", spec)
        if not fixed:
            return spec
        return f"{fixed[1]}.{self.decimals(quantity, int(fixed[2]))}f"

    def number(self, value: float, quantity: Quantity, spec: str = "g") -> str:
        """An SI value in the written units, without its unit, formatted as :meth:`spec` says."""
        return format(self.from_si(float(value), quantity), self.spec(quantity, spec))

    def show(self, value: float, quantity: Quantity) -> str:
        """An SI value as the user writes it, with its unit: ``'500 mm'``, ``'90 deg'``."""
        return f"{self.from_si(value, quantity):g} {self.name(quantity)}"

    def show_list(self, values: Sequence[float], quantity: Quantity, spec: str = "g") -> str:
        """SI values as the user writes them (:meth:`number`): ``'[0, 1500] mm'``."""
        return "[" + ", ".join(self.number(v, quantity, spec) for v in values) + f"] {self.name(quantity)}"


#: SI: what a program without ``units`` is written in.
SI = Units()

_SHOWN: ContextVar[Units] = ContextVar("cobotplan_shown_units", default=SI)


@contextmanager
def shown_in(units: Units) -> Iterator[None]:
    """Within the block, :func:`say` shows values in ``units`` (the program being planned)."""
    token = _SHOWN.set(units)
    try:
        yield
    finally:
        _SHOWN.reset(token)


def shown() -> Units:
    """The units :func:`say` shows values in here (SI outside :func:`shown_in`)."""
    return _SHOWN.get()


def say(value: float, quantity: Quantity, spec: str = "g") -> str:
    """An SI value as the program being planned writes it, with its unit: ``'308.4 mm'`` for
    ``say(0.30840, "length", ".4f")`` in a mm program, ``'0.3084 m'`` in SI (:meth:`Units.number`)."""
    units = _SHOWN.get()
    return f"{units.number(value, quantity, spec)} {units.name(quantity)}"


def say_span(low: float, high: float, quantity: Quantity = "length", spec: str = "g") -> str:
    """A range of SI values as the program writes it: ``'[0, 1500] mm'``."""
    return _SHOWN.get().show_list((low, high), quantity, spec)


def say_xy(xy: Sequence[float], spec: str = ".4f") -> str:
    """A carriage position (x, y) [m] as the program writes it: ``'(512.3, -40.0) mm'``."""
    units = _SHOWN.get()
    return "(" + ", ".join(units.number(float(v), "length", spec) for v in xy[:2]) + f") {units.length}"


def quantity_at(loc: Sequence[str | int], cart_axes: int = 1) -> Quantity | None:
    """The quantity of the number at field path ``loc`` (None for a pure number or text).

    ``loc`` may point into a list (``('cart', 'limits', 1, 0)``); ``cart_axes`` is the
    number of cart values at the start of a waypoint's ``joints``.
    """
    match tuple(loc):
        case ("robot", "mount" | "tcp", "xyz", *_):
            return "length"
        case ("robot", "mount" | "tcp", "rpy", *_):
            return "angle"
        case ("cart", "limits", *_):
            return "length"
        case ("cart", "max_velocity", *_):
            return "velocity"
        case ("cart", "max_acceleration", *_):
            return "acceleration"
        case ("singularity", "radius" | "margin"):
            return "length"
        case ("singularity", "wrist" | "elbow"):
            return "angle"
        case ("planner", "step") | ("waypoints", int(), "duration"):
            return "time"
        case ("waypoints", int(), "joints", int() as k):
            return "length" if k < cart_axes else "angle"
        case ("waypoints", int(), "pose", int() as k):
            return "length" if k < 3 else "angle"
        case ("waypoints", int(), "via", *_):
            return "length"
    return None
