"""Small dense linear algebra of the task-space matrices (at most 6×6, symmetric).

numba's ``np.linalg`` (LAPACK through SciPy) allocates workspace and dispatches per call; on
the matrices of rtdic's hot paths plain loops are faster, measured in one session on this
machine (medians): the Panda's proposed step 4.2 µs with :func:`gram_solve` against 5.9 µs with
``np.linalg.solve``; ``cartesian_model`` on the two-link arm 15.4 µs with :func:`spd_inverse`
and :func:`symmetric_eigenvalues` against 21.7 µs with ``np.linalg.inv`` and ``eigvalsh``.

* :func:`matmul`, :func:`matvec` — products without BLAS calls;
* :func:`cholesky`, :func:`cholesky_solve`, :func:`spd_solve`, :func:`spd_inverse` — SPD
  factorisation, solves and inverse;
* :func:`symmetric_eigenvalues` — cyclic Jacobi rotations, eigenvalues ascending (accurate for
  the small eigenvalues of SPD matrices, which the condition number needs);
* :func:`gram_solve` — ``(J Jᵀ)⁻¹ J b`` of the null-space projection.
"""

from __future__ import annotations

import math

import numpy as np

KERNEL_SOURCE = True  # rtdic.jit compiles this module's functions from this one source


def gram_solve(J6: np.ndarray, rows: np.ndarray, b: np.ndarray, out: np.ndarray) -> bool:
    """``out = (J Jᵀ)⁻¹ J b`` with ``J`` the ``rows`` of ``J6`` (Cholesky of ``J Jᵀ``).

    Returns ``False`` (and NaN in ``out``) when ``J Jᵀ`` is not positive definite (a singular
    task Jacobian), so that the NaN torques stop the run.
    """
    m, n = rows.shape[0], b.shape[0]
    gram, rhs = np.empty((m, m)), np.empty(m)
    for i in range(m):
        acc = 0.0
        for j in range(n):
            acc += J6[rows[i], j] * b[j]
        rhs[i] = acc
        for k in range(m):
            acc = 0.0
            for j in range(n):
                acc += J6[rows[i], j] * J6[rows[k], j]
            gram[i, k] = acc
    if spd_solve(gram, rhs, out):
        return True
    for r in range(m):
        out[r] = math.nan
    return False


def matmul(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """``A B``."""
    out = np.empty((A.shape[0], B.shape[1]))
    for i in range(A.shape[0]):
        for j in range(B.shape[1]):
            acc = 0.0
            for k in range(A.shape[1]):
                acc += A[i, k] * B[k, j]
            out[i, j] = acc
    return out


def matvec(A: np.ndarray, x: np.ndarray) -> np.ndarray:
    """``A x``."""
    out = np.empty(A.shape[0])
    for i in range(A.shape[0]):
        acc = 0.0
        for k in range(A.shape[1]):
            acc += A[i, k] * x[k]
        out[i] = acc
    return out


def cholesky(A: np.ndarray, L: np.ndarray) -> bool:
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


def cholesky_solve(L: np.ndarray, b: np.ndarray, out: np.ndarray) -> None:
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


def spd_solve(A: np.ndarray, b: np.ndarray, out: np.ndarray) -> bool:
    """``out = A⁻¹ b`` for an SPD ``A``; ``False`` (``out`` untouched) if ``A`` is not SPD."""
    L = np.empty_like(A)
    if not cholesky(A, L):
        return False
    cholesky_solve(L, b, out)
    return True


def spd_inverse(A: np.ndarray, out: np.ndarray) -> bool:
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


def symmetric_eigenvalues(A: np.ndarray, out: np.ndarray) -> None:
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
