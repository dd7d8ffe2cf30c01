"""The analytical Cartesian (operational-space) model, eq. (5)–(7), as array functions.

For a task Jacobian ``J`` (m×n, full row rank, m ≤ n) and joint dynamics
``M q̈ + C q̇ + g = τ``::

    M_x = (J M⁻¹ Jᵀ)⁻¹                  J̄ = M⁻¹ Jᵀ M_x   (dynamically consistent inverse)
    C_x = J̄ᵀ C J̄ − M_x J̇ J̄            g_x = J̄ᵀ g
    c_x = J̄ᵀ C q̇ − M_x J̇ q̇             (the Coriolis force vector, with the full q̇)

so that ``M_x ẍ + c_x + g_x = J̄ᵀ τ`` holds exactly. For square ``J``, ``J̄ = J⁻¹`` and these
are eq. (5)–(7) with the correction of eq. (6). No pseudo-inverse: the only inverse is of the
small SPD ``J M⁻¹ Jᵀ`` (Cholesky), whose eigenvalues (Jacobi) give the condition number: the
small-matrix routines of :mod:`rtdic.law.linalg`, faster than ``np.linalg`` here.
"""

from __future__ import annotations

import math

import numpy as np

from rtdic.law.linalg import matmul, matvec, spd_inverse, symmetric_eigenvalues

KERNEL_SOURCE = True  # rtdic.jit compiles this module's functions from this one source


def symmetric_from_upper(A: np.ndarray) -> np.ndarray:
    """The full symmetric matrix whose upper triangle is that of ``A`` (Pinocchio's M, M⁻¹)."""
    n = A.shape[0]
    out = np.empty((n, n))
    for i in range(n):
        for j in range(i, n):
            out[i, j] = A[i, j]
            out[j, i] = A[i, j]
    return out


def task_inertia(
    Minv: np.ndarray, J: np.ndarray, cond_limit: float
) -> tuple[np.ndarray, np.ndarray, float]:
    """``M_x = (J M⁻¹ Jᵀ)⁻¹`` (symmetrised), ``J̄ = M⁻¹ Jᵀ M_x`` and ``cond(J M⁻¹ Jᵀ)``.

    Args:
        Minv: the full symmetric ``M⁻¹`` ``(n, n)``.
        J: the task Jacobian ``(m, n)``.
        cond_limit: the largest accepted condition number; beyond it (or for NaN) ``M_x`` and
            ``J̄`` are NaN.
    """
    m, n = J.shape
    JT = np.ascontiguousarray(J.T)
    lam_inv = matmul(matmul(J, Minv), JT)
    eig = np.empty(m)
    symmetric_eigenvalues(lam_inv, eig)
    condition = eig[m - 1] / eig[0] if eig[0] > 0.0 else math.inf
    nan_mx, nan_jbar = np.full((m, m), np.nan), np.full((n, m), np.nan)
    if not condition <= cond_limit:
        return nan_mx, nan_jbar, condition
    inv = np.empty((m, m))
    if not spd_inverse(lam_inv, inv):
        return nan_mx, nan_jbar, math.inf
    M_x = np.empty((m, m))
    for i in range(m):
        for j in range(m):
            M_x[i, j] = 0.5 * (inv[i, j] + inv[j, i])
    return M_x, matmul(matmul(Minv, JT), M_x), condition


def cartesian_terms(
    M_upper: np.ndarray, Minv_upper: np.ndarray, C: np.ndarray, g: np.ndarray, J6: np.ndarray,
    Jdot6: np.ndarray, rows: np.ndarray, q: np.ndarray, v: np.ndarray, cond_limit: float,
):  # noqa: ANN201 - a 12-tuple, named by rtdic.model.cartesian.CartesianModel
    """Everything of the Cartesian model after the Pinocchio calls.

    Returns ``(M, C, g, J, J̇, M_x, J̄, C_x, c_x, g_x, ẋ, condition)``; ``condition`` is −1 for a
    non-finite ``q`` or ``v`` and above ``cond_limit`` (or NaN) for a singular task, and then
    the task-space arrays are NaN.
    """
    finite = bool(np.all(np.isfinite(q))) and bool(np.all(np.isfinite(v)))
    M, Minv = symmetric_from_upper(M_upper), symmetric_from_upper(Minv_upper)
    C, g = np.ascontiguousarray(C), g.copy()
    m, n = rows.shape[0], v.shape[0]
    J, Jdot = np.empty((m, n)), np.empty((m, n))
    for i in range(m):
        for j in range(n):
            J[i, j] = J6[rows[i], j]
            Jdot[i, j] = Jdot6[rows[i], j]
    xdot = matvec(J, v)
    if finite:
        M_x, J_bar, condition = task_inertia(Minv, J, cond_limit)
    else:  # flag the state, the caller raises the typed error
        M_x, J_bar, condition = np.full((m, m), np.nan), np.full((n, m), np.nan), -1.0
    JbT = np.ascontiguousarray(J_bar.T)
    C_x = matmul(matmul(JbT, C), J_bar) - matmul(matmul(M_x, Jdot), J_bar)
    c_x = matvec(JbT, matvec(C, v)) - matvec(M_x, matvec(Jdot, v))
    g_x = matvec(JbT, g)
    return M, C.copy(), g, J, Jdot, M_x, J_bar, C_x, c_x, g_x, xdot, condition
