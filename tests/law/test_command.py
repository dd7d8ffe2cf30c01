"""Tests of rtdic.law.command: F_u (eq. 19), τ = Jᵀ F_u (eq. 23) and the null-space terms."""

import numpy as np
import pytest

from rtdic.law.cartesian import task_inertia
from rtdic.law.command import (
    add_nullspace_dynamically_consistent,
    add_nullspace_moore_penrose,
    joint_torque,
    posture_torque,
    task_force,
)

ROWS = {"pose": np.arange(6, dtype=np.int64), "xyz": np.array([0, 1, 2], dtype=np.int64),
        "xz": np.array([0, 2], dtype=np.int64)}


def test_task_force_is_equation_19():
    """F_u = M̄_x (a + Δa) + N̂ with a full M̄_x."""
    rng = np.random.default_rng(0)
    m_bar = rng.normal(size=(3, 3))
    a, delta_a, n_hat = rng.normal(size=3), rng.normal(size=3), rng.normal(size=3)
    f_u = np.empty(3)
    task_force(m_bar, a, delta_a, n_hat, f_u)
    np.testing.assert_allclose(f_u, m_bar @ (a + delta_a) + n_hat, rtol=1e-14)


@pytest.mark.parametrize("task", ["pose", "xyz", "xz"])
def test_joint_torque_is_transposed_task_jacobian(task):
    """τ = Jᵀ F_u with J the task rows of the 6-row frame Jacobian (eq. 23)."""
    rng = np.random.default_rng(1)
    rows = ROWS[task]
    J6, f_u, tau = rng.normal(size=(6, 7)), rng.normal(size=rows.size), np.empty(7)
    joint_torque(J6, rows, f_u, tau)
    np.testing.assert_allclose(tau, J6[rows].T @ f_u, rtol=1e-14)


def test_posture_torque_is_spring_damper():
    """τ0 = K_n (q_n ⊖ q) − D_n q̇ per joint."""
    k, d = np.array([10.0, 5.0, 1.0]), np.array([2.0, 0.5, 0.0])
    err, v, out = np.array([0.1, -0.2, 0.3]), np.array([1.0, 2.0, -3.0]), np.empty(3)
    posture_torque(k, d, err, v, out)
    np.testing.assert_allclose(out, k * err - d * v, rtol=1e-15)


@pytest.mark.parametrize("task", ["pose", "xyz", "xz"])
def test_moore_penrose_projection(task):
    """τ += (I − J⁺J) τ0 (the solve of J Jᵀ equals the pseudo-inverse); J⁺ᵀ τ_null = 0."""
    rng = np.random.default_rng(2)
    rows = ROWS[task]
    for _ in range(20):
        J6, tau0, tau_in = rng.normal(size=(6, 7)), rng.normal(size=7), rng.normal(size=7)
        tau = tau_in.copy()
        add_nullspace_moore_penrose(J6, rows, tau0, tau)
        J = J6[rows]
        pinv = np.linalg.pinv(J)
        tau_null = tau - tau_in
        np.testing.assert_allclose(tau_null, tau0 - pinv @ J @ tau0, rtol=0, atol=1e-12)
        np.testing.assert_allclose(pinv.T @ tau_null, 0.0, atol=1e-12)
        assert np.linalg.norm(tau_null) > 1e-3  # a real null-space torque


def test_moore_penrose_projection_of_task_torque_is_zero():
    """A torque of the form Jᵀ f (task space) is removed entirely by the projector."""
    rng = np.random.default_rng(3)
    J6 = rng.normal(size=(6, 7))
    rows = ROWS["pose"]
    tau = np.zeros(7)
    add_nullspace_moore_penrose(J6, rows, J6.T @ rng.normal(size=6), tau)
    np.testing.assert_allclose(tau, 0.0, atol=1e-12)


@pytest.mark.parametrize("task", ["pose", "xyz"])
def test_dynamically_consistent_projection(task):
    """τ += (I − Jᵀ J̄ᵀ) τ0 with J̄ = M⁻¹ Jᵀ M_x: J̄ᵀ τ_null = 0 (no task acceleration)."""
    rng = np.random.default_rng(4)
    rows = ROWS[task]
    for _ in range(20):
        A = rng.normal(size=(7, 7))
        M = A @ A.T + 7 * np.eye(7)
        J = rng.normal(size=(6, 7))[rows]
        _, J_bar, condition = task_inertia(np.linalg.inv(M), J, 1e12)
        assert np.isfinite(condition)
        tau0, tau = rng.normal(size=7), np.zeros(7)
        add_nullspace_dynamically_consistent(J, J_bar, tau0, tau)
        scale = np.linalg.norm(J) * np.linalg.norm(J_bar) * np.linalg.norm(tau0)  # rounding
        np.testing.assert_allclose(tau, tau0 - J.T @ J_bar.T @ tau0, rtol=0, atol=1e-14 * scale)
        # J̄ᵀτ = (I − J̄ᵀJᵀ) J̄ᵀτ0: J̄ᵀJᵀ = M_x (J M⁻¹ Jᵀ) is I only to m·eps·cond(J M⁻¹ Jᵀ)
        # (the inversion in task_inertia), and forming τ and J̄ᵀτ rounds n·eps·‖J̄‖·scale
        # (measured on the worst draw, cond 6.6e3: 1.5 % of this bound)
        eps, m = np.finfo(float).eps, J.shape[0]
        bound = eps * np.linalg.norm(J_bar) * (m * condition * np.linalg.norm(tau0) + 7 * scale)
        np.testing.assert_allclose(J_bar.T @ tau, 0.0, atol=bound)
        np.testing.assert_allclose(J @ np.linalg.solve(M, tau), 0.0, atol=1e-14 * scale)
