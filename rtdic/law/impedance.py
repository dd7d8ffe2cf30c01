"""The target impedance (eq. 10) and the impedance error ``η`` (eq. 11).

``M_m(ẍ−ẍ_d) + D_m(ẋ−ẋ_d) + K_m(x−x_d) = F_e``; with ``e = x_d − x``, ``K_p = M_m⁻¹K_m``,
``K_d = M_m⁻¹D_m``: ``η = ë + K_d ė + K_p e + M_m⁻¹F_e`` is zero exactly when the robot realises
the target impedance.
"""

from __future__ import annotations

import numpy as np

KERNEL_SOURCE = True  # rtdic.jit compiles this module's functions from this one source

#: Inlined by the compiled backend into their callers (see rtdic.jit.compile).
INLINE = ("impedance_error", "target_error_acceleration")


def impedance_error(
    xddot_d: np.ndarray, xddot: np.ndarray, e_dot: np.ndarray, e: np.ndarray, f_e: np.ndarray,
    kp: np.ndarray, kd: np.ndarray, inv_mm: np.ndarray, out: np.ndarray,
) -> None:
    """``η = (ẍ_d − ẍ) + K_d ė + K_p e + M_m⁻¹F_e`` [m/s² | rad/s²] (eq. 11) into ``out``."""
    for r in range(out.shape[0]):
        out[r] = (xddot_d[r] - xddot[r]) + kd[r] * e_dot[r] + kp[r] * e[r] + inv_mm[r] * f_e[r]


def target_error_acceleration(
    e: np.ndarray, e_dot: np.ndarray, kp: np.ndarray, kd: np.ndarray, out: np.ndarray
) -> None:
    """``ë = −K_d ė − K_p e`` of the target impedance without contact (eq. 10) into ``out``."""
    for r in range(out.shape[0]):
        out[r] = -kd[r] * e_dot[r] - kp[r] * e[r]
