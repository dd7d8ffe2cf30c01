"""The commanded task force and joint torques (eq. 19, 23) and the null-space posture term.

``F_u = M̄_x(a + Δa) + N̂`` (eq. 19), ``τ = Jᵀ F_u`` (eq. 23). For a redundant task a posture
torque ``τ0 = K_n(q_n ⊖ q) − D_n q̇`` is added through the projector ``I − Jᵀ J♯ᵀ``, with the
Moore–Penrose inverse ``J♯ = Jᵀ(J Jᵀ)⁻¹`` (TDE controllers: no mass matrix) or the dynamically
consistent ``J̄ = M⁻¹Jᵀ M_x`` (model-based controller).
"""

from __future__ import annotations

import numpy as np

from rtdic.law.linalg import gram_solve

KERNEL_SOURCE = True  # rtdic.jit compiles this module's functions from this one source

#: Inlined by the compiled backend into the step that calls them (see rtdic.jit.compile).
INLINE = ("task_force", "joint_torque", "posture_torque", "add_nullspace_moore_penrose",
          "add_nullspace_dynamically_consistent")


def task_force(
    m_bar: np.ndarray, a: np.ndarray, delta_a: np.ndarray, N_hat: np.ndarray, F_u: np.ndarray
) -> None:
    """``F_u = M̄_x(a + Δa) + N̂`` [N | N·m] (eq. 19)."""
    m = a.shape[0]
    for i in range(m):
        acc = 0.0
        for j in range(m):
            acc += m_bar[i, j] * (a[j] + delta_a[j])
        F_u[i] = acc + N_hat[i]


def joint_torque(J6: np.ndarray, rows: np.ndarray, F_u: np.ndarray, tau: np.ndarray) -> None:
    """``τ = Jᵀ F_u`` [N·m] (eq. 23), ``J`` the ``rows`` of the 6-row frame Jacobian."""
    for j in range(tau.shape[0]):
        acc = 0.0
        for i in range(rows.shape[0]):
            acc += J6[rows[i], j] * F_u[i]
        tau[j] = acc


def posture_torque(
    stiffness: np.ndarray, damping: np.ndarray, posture_error: np.ndarray, v: np.ndarray,
    out: np.ndarray,
) -> None:
    """``τ0 = K_n (q_n ⊖ q) − D_n q̇`` [N·m], ``posture_error = q_n ⊖ q`` [rad]."""
    for j in range(v.shape[0]):
        out[j] = stiffness[j] * posture_error[j] - damping[j] * v[j]


def add_nullspace_moore_penrose(
    J6: np.ndarray, rows: np.ndarray, tau0: np.ndarray, tau: np.ndarray
) -> None:
    """``τ += τ0 − Jᵀ (J Jᵀ)⁻¹ J τ0`` (Moore–Penrose null-space projection).

    A singular ``J Jᵀ`` gives NaN torques (the run stops with a reason).
    """
    m, nv = rows.shape[0], tau0.shape[0]
    lam = np.empty(m)
    gram_solve(J6, rows, tau0, lam)
    for j in range(nv):
        acc = 0.0
        for i in range(m):
            acc += J6[rows[i], j] * lam[i]
        tau[j] += tau0[j] - acc


def add_nullspace_dynamically_consistent(
    J: np.ndarray, J_bar: np.ndarray, tau0: np.ndarray, tau: np.ndarray
) -> None:
    """``τ += τ0 − Jᵀ J̄ᵀ τ0`` (dynamically consistent null-space projection)."""
    m, nv = J.shape[0], tau0.shape[0]
    jb = np.empty(m)
    for i in range(m):
        acc = 0.0
        for j in range(nv):
            acc += J_bar[j, i] * tau0[j]
        jb[i] = acc
    for j in range(nv):
        acc = 0.0
        for i in range(m):
            acc += J[i, j] * jb[i]
        tau[j] += tau0[j] - acc
