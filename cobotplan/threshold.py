"""The boundary of a monotone test, by bisection: the largest radius, the least limit or the
least duration that still passes (the numbers the hints and ``max_radius`` quote)."""

from __future__ import annotations

from collections.abc import Callable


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
