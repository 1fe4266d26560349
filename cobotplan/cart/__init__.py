"""The cart-law stage: one problem (:class:`CartProblem`), one answer (:class:`CartLaw` or a
:class:`~cobotplan.findings.Finding`), one module per method, chosen by :func:`solve` (the corridor
on two axes: :mod:`.planar`).

Beside the laws: :mod:`.region` (the non-admissible region λ±(t) and the paper's
verdicts), :mod:`.branches` (which side of each piece of the region the taught joints
require) and :mod:`.qp` (the banded QP solver).
"""

from __future__ import annotations

import dataclasses
from importlib import import_module

from ..findings import Finding, Reason
from .problem import CartLaw, CartProblem, Guess, LawRows, SegmentLaw, SegmentProblem

#: Module of each method (imported when first used: the variational law needs scipy.optimize).
_MODULES = {"corridor": "corridor", "variational": "variational", "linear": "linear", "redundant": "redundant"}

#: Findings at the taught waypoints themselves, which no padding of the samples changes.
_UNPADDED = frozenset({Reason.START_INSIDE, Reason.END_INSIDE})

__all__ = ["CartLaw", "CartProblem", "Guess", "LawRows", "SegmentLaw", "SegmentProblem", "solve"]


def solve(problem: CartProblem, method: str) -> CartLaw:
    """The cart law of ``method`` for ``problem`` (per segment, its law or why it has none).

    Raises:
        ValueError: an unknown method (the program and the CLI accept only known ones).
    """
    if method not in _MODULES:
        raise ValueError(f"unknown method '{method}' (known: {', '.join(_MODULES)})")
    name = "planar" if method == "corridor" and problem.axes > 1 else _MODULES[method]
    module = import_module(f".{name}", __name__)
    law = module.solve(problem)
    if method != "corridor" or problem.loose or law.ok or not problem.loose_differs:
        return law
    # padded for speed limits far above the motion's, a feasible program can find no law; the paper's
    # verdicts (the taught ends, the crossing, the rail) do not depend on the padding
    if any(isinstance(s, Finding) and s is not v and s.reason not in _UNPADDED
           for s, v in zip(law.segments, problem.verdicts)):
        loose = module.solve(problem.replace(loose=True))
        if loose.ok:
            return dataclasses.replace(loose, seconds=law.seconds + loose.seconds,
                                       iterations=law.iterations + loose.iterations)
    return law
