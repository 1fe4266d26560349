"""The boundary of a monotone test: the largest radius, the least limit or the least duration that
still passes (the numbers the hints and ``max_radius`` quote), by bisection, or by false position
where the test also says by how much it passes or fails."""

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


def crossing(excess: Callable[[float], float | None], good: float, bad: float, at_good: float,
             at_bad: float, tolerance: float, most: int) -> float | None:
    """The value nearest the boundary on the passing side, where ``excess`` (<= 0: passes) changes sign.

    ``excess(good) = at_good <= 0 < at_bad = excess(bad)``, ``good`` and ``bad`` in either order,
    ``excess`` taken to be near linear between them. The Illinois variant of false position: each
    trial is where the line through the bracket's ends crosses zero, the end kept twice in a row has
    its value halved, and a trial is kept a tenth of the bracket away from either end, so the bracket
    shrinks by at least that. It ends once the bracket is within ``tolerance`` times ``good``, or
    after ``most`` trials; None as soon as ``excess`` gives None (it cannot tell).
    """
    kept = 0  # +1: the passing end was kept last time, -1: the failing end
    for _ in range(most):
        width = bad - good
        if abs(width) <= tolerance * abs(good):
            break
        share = min(max(at_good / (at_good - at_bad), 0.1), 0.9)
        trial = good + share * width
        value = excess(trial)
        if value is None:
            return None
        if value <= 0:
            good, at_good = trial, value
            at_bad = at_bad / 2 if kept == -1 else at_bad
            kept = -1
        else:
            bad, at_bad = trial, value
            at_good = at_good / 2 if kept == 1 else at_good
            kept = 1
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
