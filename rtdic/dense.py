"""Small dense linear algebra for the compiled kernels, without SciPy.

numba compiles ``np.linalg`` and the ``@`` operator to SciPy's BLAS and LAPACK, which rtdic does
not depend on (a kernel using them does not compile without SciPy). The task-space matrices of
the kernels are at most 6×6 and symmetric positive definite, so plain loops suffice:

* :func:`cholesky` and :func:`cholesky_solve` — ``A = L Lᵀ`` and ``A x = b``;
* :func:`spd_inverse` — ``A⁻¹`` from the Cholesky factor;
* :func:`symmetric_eigenvalues` — cyclic Jacobi rotations, eigenvalues in ascending order
  (for condition numbers; Jacobi is accurate for the small eigenvalues of SPD matrices).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

_JIT = {"cache": True, "error_model": "numpy"}


@njit(**_JIT)
def cholesky(A: np.ndarray, L: np.ndarray) -> bool:  # pragma: no cover - compiled
    """Lower Cholesky factor of the SPD ``A`` into ``L``; ``False`` if ``A`` is not SPD."""
    n = A.shape[0]
    for i in range(n):
        for j in range(i + 1):
            s = A[i, j]
            for k in range(j):
                s -= L[i, k] * L[j, k]
            if i == j:
                if not s > 0.0:
                    return False
                L[i, i] = math.sqrt(s)
            else:
                L[i, j] = s / L[j, j]
        for j in range(i + 1, n):
            L[i, j] = 0.0
    return True


@njit(**_JIT)
def cholesky_solve(L: np.ndarray, b: np.ndarray, out: np.ndarray) -> None:  # pragma: no cover
    """``out = A⁻¹ b`` from the Cholesky factor ``L`` of ``A`` (forward, back substitution)."""
    n = L.shape[0]
    for i in range(n):
        s = b[i]
        for k in range(i):
            s -= L[i, k] * out[k]
        out[i] = s / L[i, i]
    for i in range(n - 1, -1, -1):
        s = out[i]
        for k in range(i + 1, n):
            s -= L[k, i] * out[k]
        out[i] = s / L[i, i]


@njit(**_JIT)
def spd_solve(A: np.ndarray, b: np.ndarray, out: np.ndarray) -> bool:  # pragma: no cover
    """``out = A⁻¹ b`` for an SPD ``A``; ``False`` (``out`` untouched) if ``A`` is not SPD."""
    L = np.empty_like(A)
    if not cholesky(A, L):
        return False
    cholesky_solve(L, b, out)
    return True


@njit(**_JIT)
def spd_inverse(A: np.ndarray, out: np.ndarray) -> bool:  # pragma: no cover - compiled
    """``out = A⁻¹`` for an SPD ``A``, column by column; ``False`` if ``A`` is not SPD."""
    n = A.shape[0]
    L = np.empty((n, n))
    if not cholesky(A, L):
        return False
    e, col = np.zeros(n), np.empty(n)
    for j in range(n):
        e[j] = 1.0
        cholesky_solve(L, e, col)
        e[j] = 0.0
        for i in range(n):
            out[i, j] = col[i]
    return True


@njit(**_JIT)
def symmetric_eigenvalues(A: np.ndarray, out: np.ndarray) -> None:  # pragma: no cover
    """Eigenvalues of the symmetric ``A`` (not modified) into ``out``, ascending (Jacobi)."""
    n = A.shape[0]
    a = A.copy()
    for _sweep in range(100):
        off = 0.0
        scale = 0.0
        for i in range(n):
            scale += a[i, i] * a[i, i]
            for j in range(i + 1, n):
                off += a[i, j] * a[i, j]
        if off <= 1e-36 * scale or off == 0.0:
            break
        for p in range(n - 1):
            for r in range(p + 1, n):
                apr = a[p, r]
                if apr == 0.0:
                    continue
                theta = 0.5 * (a[r, r] - a[p, p]) / apr
                t = 1.0 / (abs(theta) + math.sqrt(theta * theta + 1.0))
                if theta < 0.0:
                    t = -t
                c = 1.0 / math.sqrt(t * t + 1.0)
                s = t * c
                for k in range(n):  # a ← a Jᵀ on columns p, r, then J a on rows p, r
                    akp, akr = a[k, p], a[k, r]
                    a[k, p] = c * akp - s * akr
                    a[k, r] = s * akp + c * akr
                for k in range(n):
                    apk, ark = a[p, k], a[r, k]
                    a[p, k] = c * apk - s * ark
                    a[r, k] = s * apk + c * ark
    for i in range(n):
        out[i] = a[i, i]
    out.sort()
