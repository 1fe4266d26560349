"""cobotplan.linalg: numpy.linalg's det, solve, eigvalsh and thin SVD at LAPACK's cost, bit for bit numpy.linalg's own
results, on the matrices its callers pass (6x6 and 6x7 Jacobians, C- or Fortran-ordered, column subsets) and
through the public functions when numpy's gufuncs are not found."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cobotplan import linalg


def _matrices(rng, shape):
    a = rng.normal(size=shape)
    wide = rng.normal(size=(shape[0], shape[1] + 2))
    return [a, np.asfortranarray(a), wide[:, [0, 2, 3, 4, 5, 7][:shape[1]]]]  # C, Fortran, a strided subset


@pytest.mark.parametrize("public", [False, True])
def test_det_solve_svd_eigvalsh_are_numpys_bit_for_bit(public, monkeypatch):
    if public:  # numpy laid out otherwise: the public functions
        for name in ("_DET", "_SOLVE1", "_SVD", "_EIGVALSH"):
            monkeypatch.setattr(linalg, name, None)
    rng = np.random.default_rng(7)
    for _ in range(20):
        for a in _matrices(rng, (6, 6)):
            b = rng.normal(size=6)
            assert linalg.det(a) == float(np.linalg.det(a))
            assert np.array_equal(linalg.solve(a, b), np.linalg.solve(a, b))
            normal = a @ a.T  # symmetric, as the redundant scheme's J Jᵀ
            assert np.array_equal(linalg.eigvalsh(normal), np.linalg.eigvalsh(normal))
        for a in _matrices(rng, (6, 7)) + _matrices(rng, (6, 6)):
            for got, expected in zip(linalg.svd(a), np.linalg.svd(a, full_matrices=False)):
                assert got.shape == expected.shape and np.array_equal(got, expected)
    u, s, vt = linalg.svd(np.diag([3.0, 2.0, 1.0]))
    assert np.array_equal(s, [3.0, 2.0, 1.0]) and np.allclose(u @ np.diag(s) @ vt, np.diag([3.0, 2.0, 1.0]))
    assert linalg.det(np.diag([2.0, 3.0])) == pytest.approx(6.0)
    assert np.array_equal(linalg.eigvalsh(np.diag([3.0, 1.0, 2.0])), [1.0, 2.0, 3.0])
    assert np.allclose(linalg.solve(np.diag([2.0, 4.0]), np.array([1.0, 1.0])), [0.5, 0.25])


def test_max_abs_is_numpys_on_any_mix_of_special_values():
    rng = np.random.default_rng(5)
    specials = [0.0, -0.0, 1e-300, -2.5, 3.0, np.inf, -np.inf, np.nan, 1e308, -1e308]
    vectors = [rng.normal(size=n) * 10.0 ** rng.integers(-5, 5) for n in (1, 6, 7, 8) for _ in range(50)]
    vectors += [np.array(rng.choice(specials, size=n)) for n in (1, 2, 6, 7) for _ in range(400)]
    for v in vectors:
        expected = float(np.abs(v).max())
        got = linalg.max_abs(v)
        assert (got == expected and math.copysign(1.0, got) == math.copysign(1.0, expected)) or \
            (np.isnan(got) and np.isnan(expected)), v


def test_scipy_compiled_loads_one_module_without_its_package():
    """The compiled module is scipy's own (the one its package would import); a name scipy has not is None.
    In a fresh process scipy.optimize stays unimported."""
    import subprocess
    import sys

    assert linalg.scipy_compiled("optimize", "_no_such_module") is None
    assert linalg.scipy_compiled("no_such_package", "_lbfgsb") is None
    code = ("import sys; from cobotplan.linalg import scipy_compiled; m = scipy_compiled('optimize', '_lbfgsb'); "
            "print(hasattr(m, 'setulb'), 'scipy.optimize' in sys.modules, scipy_compiled('optimize', '_lbfgsb') is m); "
            "import scipy.optimize._lbfgsb as public; print(public is m)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert out == ["True", "False", "True", "True"]
