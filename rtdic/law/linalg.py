"""Small dense linear algebra of the null-space terms: Cholesky solves of ``J Jᵀ`` (m ≤ 6).

numba's ``np.linalg.solve`` (LAPACK through SciPy) allocates and dispatches per call; for the
6×6 ``J Jᵀ`` of the null-space projection a Cholesky in plain loops is faster (Panda proposed
step: 4.2 µs with it, 5.9 µs with ``np.linalg.solve``, measured in one session). The Cartesian
model keeps ``np.linalg`` (``eigvalsh``, ``inv``): it is off the controllers' hot path.
"""

from __future__ import annotations

import math

import numpy as np


def gram_solve(J6: np.ndarray, rows: np.ndarray, b: np.ndarray, out: np.ndarray) -> bool:
    """``out = (J Jᵀ)⁻¹ J b`` with ``J`` the ``rows`` of ``J6`` (Cholesky of ``J Jᵀ``).

    Returns ``False`` (and NaN in ``out``) when ``J Jᵀ`` is not positive definite (a singular
    task Jacobian), so that the NaN torques stop the run.
    """
    m, n = rows.shape[0], b.shape[0]
    L = np.zeros((m, m))
    rhs = np.empty(m)
    for i in range(m):
        acc = 0.0
        for j in range(n):
            acc += J6[rows[i], j] * b[j]
        rhs[i] = acc
    for i in range(m):  # L Lᵀ = J Jᵀ, row by row
        for k in range(i + 1):
            s = 0.0
            for j in range(n):
                s += J6[rows[i], j] * J6[rows[k], j]
            for c in range(k):
                s -= L[i, c] * L[k, c]
            if i == k:
                if not s > 0.0:
                    for r in range(m):
                        out[r] = math.nan
                    return False
                L[i, i] = math.sqrt(s)
            else:
                L[i, k] = s / L[k, k]
    for i in range(m):  # forward, then back substitution
        s = rhs[i]
        for c in range(i):
            s -= L[i, c] * out[c]
        out[i] = s / L[i, i]
    for i in range(m - 1, -1, -1):
        s = out[i]
        for c in range(i + 1, m):
            s -= L[c, i] * out[c]
        out[i] = s / L[i, i]
    return True
