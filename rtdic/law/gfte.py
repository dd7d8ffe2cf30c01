"""The generalized filtered tracking error, the integral surface and ``a`` (eq. 12–15, 20).

At sample ``k`` (period ``T``), with ``e``, ``ė`` measured and ``F_e`` held over the period:

* filter (eq. 13) integrated exactly for ZOH input:
  ``e_f[k+1] = φ e_f[k] + (1−φ)/Γ2 · M_m⁻¹F_e[k]``, ``φ = exp(−Γ2 T)``, ``e_f[0] = 0``,
  ``ė_f[k] = −Γ2 e_f[k] + M_m⁻¹F_e[k]``;
* ``α = ė + Γ1 e + e_f`` (eq. 12);
* ``s = α − α[0] + Γ2 ∫α`` (eq. 15 with eq. 14: no measured acceleration), ``∫α`` trapezoidal;
* ``a = ẍ_d + Γ1 ė + ė_f + Γ2 α`` (eq. 20).

All gains are diagonal (one value per task axis).
"""

from __future__ import annotations

import numpy as np

KERNEL_SOURCE = True  # rtdic.jit compiles this module's functions from this one source

#: Inlined by the compiled backend into the step that calls them (see rtdic.jit.compile).
INLINE = ("gfte_sample",)


def filter_coefficients(gamma2: np.ndarray, period: float) -> tuple[np.ndarray, np.ndarray]:
    """``φ = exp(−Γ2 T)`` and ``(1 − φ)/Γ2`` [s] of the exact ZOH step of eq. (13)."""
    phi = np.exp(-gamma2 * period)
    return phi, (1.0 - phi) / gamma2


def gfte_sample(
    k: int, T: float, e: np.ndarray, e_dot: np.ndarray, f_e: np.ndarray, xddot_d: np.ndarray,
    prm: np.ndarray, e_f: np.ndarray, int_alpha: np.ndarray, alpha0: np.ndarray,
    alpha_prev: np.ndarray, alpha: np.ndarray, e_f_used: np.ndarray, s: np.ndarray,
    a: np.ndarray,
) -> None:
    """One sample of eq. (12)–(15), (20); advances ``e_f`` and ``∫α`` in place.

    Args:
        k: sample index (``k = 0`` sets ``α[0]``).
        T: control period [s].
        e: task error ``x_d − x`` [m | rad].
        e_dot: its rate ``ẋ_d − ẋ`` [m/s | rad/s].
        f_e: measured interaction force [N | N·m].
        xddot_d: reference acceleration [m/s² | rad/s²].
        prm: rows ``Γ1, Γ2`` [1/s], ``φ``, ``(1−φ)/Γ2`` [s], ``M_m⁻¹`` [1/kg].
        e_f: filter state, ``e_f[k]`` in, ``e_f[k+1]`` out [m/s].
        int_alpha: ``∫α`` [m], advanced to ``t_k``.
        alpha0: ``α[0]`` [m/s].
        alpha_prev: ``α[k−1]`` (read; the caller stores ``α[k]`` after the step).
        alpha: ``α[k]`` [m/s], written.
        e_f_used: ``e_f[k]`` [m/s], written (the value this sample used).
        s: the surface ``s[k]`` [m/s], written.
        a: the auxiliary command ``a[k]`` [m/s²], written.
    """
    g1, g2, phi, ef_gain, inv_mm = prm[0], prm[1], prm[2], prm[3], prm[4]
    for i in range(e.shape[0]):
        f_scaled = inv_mm[i] * f_e[i]  # M_m⁻¹ F_e [m/s²]
        ef = e_f[i]
        ef_dot = f_scaled - g2[i] * ef
        alpha_i = e_dot[i] + g1[i] * e[i] + ef
        if k == 0:
            alpha0[i] = alpha_i
        else:
            int_alpha[i] += 0.5 * T * (alpha_i + alpha_prev[i])
        s[i] = alpha_i - alpha0[i] + g2[i] * int_alpha[i]
        a[i] = xddot_d[i] + g1[i] * e_dot[i] + ef_dot + g2[i] * alpha_i
        alpha[i] = alpha_i
        e_f_used[i] = ef
        e_f[i] = phi[i] * ef + ef_gain[i] * f_scaled  # e_f[k+1]
