"""The TDE condition of the paper, ``Ω = ‖M_x⁻¹ M̄_x − I‖ < 1`` (eq. 30), and its radius ``ρ``.

Beside the paper's spectral norm ``Ω``, the spectral radius ``ρ = max_i |1 − μ_i| ≤ Ω`` of the
same matrix, ``μ_i`` the (real, positive) eigenvalues of ``M_x⁻¹ M̄_x`` (of ``M̄_x v = μ M_x v``).
With slowly varying dynamics the TDE's acceleration error obeys
``ε[k] = (I − M_x⁻¹ M̄_x) ε[k−d]``, so ``ρ`` is its contraction factor per delay; ``ρ < 1`` iff
``0 < M̄_x < 2 M_x``, whatever the units of the task coordinates.

The same recursion is the TDE's *lag*: it answers a change of the robust term (or of the
dynamics) like a first-order filter with pole ``1 − μ_i`` per delay ``h``, the time constant
``τ_i = −h / ln|1 − μ_i|`` (``≈ h/μ_i`` for small ``μ_i``). :func:`tde_lag_constant` gives the
slowest, ``−h / ln ρ``. A robust term much faster than ``τ`` excites a limit cycle
(super-twisting against parasitic first-order dynamics; see README, "The robust term").
"""

from __future__ import annotations

import numpy as np


def tde_condition_numbers(M_x: np.ndarray, m_bar: np.ndarray) -> tuple[float, float]:
    """``(Ω, ρ)`` at one state for the Cartesian inertia ``M_x`` and ``M̄_x``."""
    m = M_x.shape[0]
    omega = float(np.linalg.norm(np.linalg.solve(M_x, m_bar) - np.eye(m), 2))
    # μ of M̄ v = μ M_x v through the symmetric form L⁻¹ M̄ L⁻ᵀ, M_x = L Lᵀ
    L_inv = np.linalg.inv(np.linalg.cholesky(M_x))
    mu = np.linalg.eigvalsh(L_inv @ m_bar @ L_inv.T)
    return omega, float(np.max(np.abs(1.0 - mu)))


def tde_lag_constant(rho: float, delay: float) -> float:
    """The slowest time constant ``−h / ln ρ`` [s] of the TDE's lag (``inf`` for ``ρ ≥ 1``)."""
    if rho <= 0.0:
        return 0.0
    if rho >= 1.0:
        return float("inf")
    return -delay / float(np.log(rho))
