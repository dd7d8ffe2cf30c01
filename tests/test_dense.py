"""Tests of rtdic.dense (small linear algebra without SciPy) and the kernels using it."""

import inspect

import numpy as np
import pytest

from rtdic import cartesian, dense, fastloop, fastplant
from rtdic.controllers import impedance, kernel


@pytest.mark.parametrize("n", [1, 2, 3, 6])
def test_eigenvalues_inverse_and_solve_match_numpy(n):
    """Jacobi eigenvalues, Cholesky inverse and solve equal NumPy's on random SPD matrices."""
    rng = np.random.default_rng(n)
    for _ in range(30):
        X = rng.normal(size=(n, n))
        A = X @ X.T + 1e-2 * np.eye(n)
        eig, inv, x = np.empty(n), np.empty((n, n)), np.empty(n)
        dense.symmetric_eigenvalues(A, eig)
        expected = np.linalg.eigvalsh(A)
        np.testing.assert_allclose(eig, expected, rtol=1e-12, atol=1e-14 * expected[-1])
        assert dense.spd_inverse(A, inv)
        np.testing.assert_allclose(inv @ A, np.eye(n), atol=1e-10 * np.linalg.cond(A))
        b = rng.normal(size=n)
        assert dense.spd_solve(A, b, x)
        np.testing.assert_allclose(A @ x, b, atol=1e-10 * np.linalg.cond(A) * np.abs(b).max())


def test_not_positive_definite_is_reported():
    """A singular or indefinite matrix makes the Cholesky routines return False."""
    out = np.empty((2, 2))
    assert not dense.spd_inverse(np.array([[1.0, 2.0], [2.0, 1.0]]), out)
    assert not dense.spd_solve(np.zeros((2, 2)), np.ones(2), np.empty(2))


@pytest.mark.parametrize("module", [dense, fastplant, fastloop, cartesian, kernel, impedance])
def test_compiled_kernels_need_no_scipy(module):
    """No compiled function uses np.linalg or @ (numba maps both to SciPy's BLAS/LAPACK)."""
    kernels = [obj for obj in vars(module).values() if hasattr(obj, "py_func")]
    assert kernels
    for fn in kernels:
        source = inspect.getsource(fn.py_func)
        code = "\n".join(line.split("#")[0] for line in source.splitlines()[1:])
        body = code.split('"""')[-1] if '"""' in code else code
        assert "linalg" not in body, fn.__name__
        assert " @ " not in body, fn.__name__
