"""The boundary of a monotone test, by bisection: the largest radius, the least limit or the
least duration that still passes (the numbers the hints and ``max_radius`` quote)."""

from __future__ import annotations

from collections.abc import Callable
from decimal import ROUND_CEILING, ROUND_FLOOR, Decimal


def boundary(passes: Callable[[float], object], good: float, bad: float, steps: int) -> float:
    """The value nearest the boundary on the passing side, after ``steps`` halvings of [good, bad].

    ``passes(good)`` holds and ``passes(bad)`` does not (either may be the larger); the test is
    taken to change once between them. The result passes and lies within
    ``|bad - good| / 2**steps`` of the boundary.
    """
    for _ in range(steps):
        mid = 0.5 * (good + bad)
        if passes(mid):
            good = mid
        else:
            bad = mid
    return good


def quote(value: float, digits: int, up: bool, significant: bool = False) -> str:
    """``value`` written with ``digits`` decimals (``significant``: significant digits, as ``.4g``),
    rounded toward the passing side: up for an "at least" bound, down for an "at most" one, so
    that the number a hint quotes passes too (rounding to nearest can step past the boundary).
    The rounding is done on the float's exact decimal value."""
    exact = Decimal(value)
    if not exact.is_finite():
        return format(value, f".{digits}g" if significant else f".{digits}f")
    exponent = exact.adjusted() - digits + 1 if significant and exact else -digits
    rounded = exact.quantize(Decimal(1).scaleb(exponent), rounding=ROUND_CEILING if up else ROUND_FLOOR)
    # a float's %g of at most ``digits`` significant digits writes that decimal exactly
    return format(float(rounded), f".{digits}g") if significant else format(rounded, f".{digits}f")
