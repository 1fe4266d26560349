"""The choices a user names on the command line or in ``planner``: one Enum each, defined once.

This module imports nothing heavy, so the command line can offer the choices without
loading the planner.
"""

from __future__ import annotations

from enum import StrEnum


class Method(StrEnum):
    """Cart-law methods (``planner.method`` and ``--method``), the default first."""

    CORRIDOR = "corridor"
    VARIATIONAL = "variational"
    LINEAR = "linear"
    REDUNDANT = "redundant"


#: The method names, the default first.
METHODS = tuple(m.value for m in Method)


class Guess(StrEnum):
    """Initial guesses of the variational method (``--initial-guess``), the default first."""

    ADMISSIBLE = "admissible"
    LINEAR = "linear"
    RAIL = "rail"


class Units(StrEnum):
    """Units of a written CSV: ``si`` (s, m, rad) or ``deg`` (s, mm, deg)."""

    SI = "si"
    DEG = "deg"
