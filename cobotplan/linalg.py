"""numpy.linalg's det, solve, eigvalsh and thin SVD of one small float64 matrix, at LAPACK's own cost.

``numpy.linalg.det``, ``solve`` and ``svd`` check and convert their input and set up an error
state on every call, which costs more than LAPACK's work on the 6x6 or 6x7 Jacobians that
CLIK (:mod:`cobotplan.ik`) and the redundant scheme (:mod:`cobotplan.cart.redundant`) factor
once per Newton step or sample, thousands of times a segment. These functions call the
compiled routines those functions call (numpy's LAPACK gufuncs), so their results are the
same bit for bit; should numpy lay them out otherwise, the public functions are used.

For finite input only (which is what those callers pass): where numpy.linalg raises
``LinAlgError`` (a singular matrix, an SVD that does not converge) these give inf or NaN.

:func:`max_abs` is ``float(np.abs(v).max())`` for the few joints of one step, without numpy's
reductions. :func:`scipy_compiled` loads one of scipy's compiled modules without the Python
package around it, whose import can cost tenths of a second (``scipy.optimize`` for
L-BFGS-B's routine).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

_DET: Any = None
_SOLVE1: Any = None
_SVD: Any = None
_EIGVALSH: Any = None
try:  # the gufuncs numpy.linalg.det / solve (one right-hand side) / svd (thin) / eigvalsh (lower) call
    from numpy.linalg import _umath_linalg

    _DET, _SOLVE1, _SVD = _umath_linalg.det, _umath_linalg.solve1, _umath_linalg.svd_s
    _EIGVALSH = _umath_linalg.eigvalsh_lo
except (ImportError, AttributeError):  # another numpy layout: the public functions
    pass

__all__ = ["det", "eigvalsh", "max_abs", "scipy_compiled", "solve", "svd"]


def det(a: np.ndarray) -> float:
    """The determinant of the float64 (n, n) matrix ``a`` (``numpy.linalg.det``)."""
    if _DET is None:
        return float(np.linalg.det(a))
    return float(_DET(a, signature="d->d"))


def solve(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """x with a x = b for the float64 (n, n) matrix ``a`` and vector ``b`` (n,) (``numpy.linalg.solve``)."""
    if _SOLVE1 is None:
        return np.linalg.solve(a, b)
    return _SOLVE1(a, b, signature="dd->d")


def eigvalsh(a: np.ndarray) -> np.ndarray:
    """The eigenvalues, ascending, of the symmetric float64 (n, n) matrix ``a`` from its lower
    triangle (``numpy.linalg.eigvalsh``)."""
    if _EIGVALSH is None:
        return np.linalg.eigvalsh(a)
    return _EIGVALSH(a, signature="d->d")


def max_abs(v: np.ndarray) -> float:
    """max |v_i| of a short float vector (``float(np.abs(v).max())``: NaN when some v_i is), by
    Python's min and max on its list, which on the 6 to 8 joints of one step cost a fifth of
    numpy's reductions."""
    values = v.tolist()
    largest = max(max(values), -min(values))
    total = sum(values)
    if total != total and any(x != x for x in values):  # a NaN (the sum is NaN for inf - inf too)
        return math.nan
    return largest + 0.0  # 0.0, not -0.0, for a vector of zeros (as numpy's abs gives)


def svd(a: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """U, σ (descending), Vᵀ of the float64 (m, n) matrix ``a``, thin (``numpy.linalg.svd(a,
    full_matrices=False)``)."""
    if _SVD is None:
        u, s, vt = np.linalg.svd(a, full_matrices=False)
        return u, s, vt
    u, s, vt = _SVD(a, signature="d->ddd")
    return u, s, vt


def scipy_compiled(package: str, stem: str):
    """scipy's compiled module ``scipy.<package>.<stem>`` (e.g. ``"optimize", "_lbfgsb"``), loaded on
    its own: ``scipy.<package>`` is not imported. None when scipy lays its files out otherwise."""
    import importlib.machinery
    import importlib.util
    import sys
    from pathlib import Path

    name = f"scipy.{package}.{stem}"
    module = sys.modules.get(name)
    if module is not None:
        return module
    try:
        import scipy

        folder = Path(scipy.__file__).parent / package
        path = next(folder / f"{stem}{suffix}" for suffix in importlib.machinery.EXTENSION_SUFFIXES
                    if (folder / f"{stem}{suffix}").is_file())
        loader = importlib.machinery.ExtensionFileLoader(name, str(path))
        spec = importlib.util.spec_from_file_location(name, path, loader=loader)
        if spec is None:
            return None
        module = importlib.util.module_from_spec(spec)
        loader.exec_module(module)
    except (ImportError, StopIteration, OSError):
        return None
    return module
