"""The super-twisting robust term with state-dependent gains (eq. 21–22).

``Δa = λ1 s/‖s‖^½ − y``, ``ẏ = −λ2 s/‖s‖``, ``λ_i = 2(γ0i + γ1i‖Θ‖)``, ``Θ = [e; ė]``.

Well defined at ``s → 0`` (a documented choice): ``s/‖s‖^½`` is exactly 0 at ``s = 0`` (its
limit); the unit vector ``s/‖s‖`` is computed as ``s / max(‖s‖, ε)``, linear inside a ball of
radius ``ε``. ``y`` is integrated by forward Euler at the control period:
``y[k+1] = y[k] − T λ2 s/‖s‖`` (the explicit realisation).
"""

from __future__ import annotations

import math

import numpy as np

#: Inlined by the compiled backend into the step that calls them (see rtdic.jit.compile).
INLINE = ("sta_gains", "theta_norm", "super_twisting")


def sta_gains(
    gamma01: float, gamma02: float, gamma11: float, gamma12: float, theta_norm: float
) -> tuple[float, float]:
    """``λ1 = 2(γ01 + γ11‖Θ‖)``, ``λ2 = 2(γ02 + γ12‖Θ‖)`` (eq. 22)."""
    return 2.0 * (gamma01 + gamma11 * theta_norm), 2.0 * (gamma02 + gamma12 * theta_norm)


def theta_norm(e: np.ndarray, e_dot: np.ndarray) -> float:
    """``‖Θ‖ = ‖[e; ė]‖`` (eq. 22)."""
    acc = 0.0
    for i in range(e.shape[0]):
        acc += e[i] * e[i]
    acc2 = 0.0
    for i in range(e_dot.shape[0]):
        acc2 += e_dot[i] * e_dot[i]
    return math.sqrt(acc + acc2)


def super_twisting(
    s: np.ndarray, lambda1: float, lambda2: float, epsilon: float, T: float, y: np.ndarray,
    delta_a: np.ndarray,
) -> None:
    """``Δa`` of eq. (21) into ``delta_a`` [m/s²]; then ``y`` advanced one period (eq. 21).

    Args:
        s: the surface [m/s].
        lambda1: ``λ1`` of eq. (22).
        lambda2: ``λ2`` of eq. (22).
        epsilon: radius of the linear zone of ``s/‖s‖`` [m/s].
        T: control period [s].
        y: the integral state ``y[k]`` in, ``y[k+1]`` out [m/s²].
        delta_a: ``Δa[k]``, written.
    """
    ss = 0.0
    for i in range(s.shape[0]):
        ss += s[i] * s[i]
    norm = math.sqrt(ss)
    coef = T * lambda2 / max(norm, epsilon)
    for i in range(s.shape[0]):
        half = s[i] / math.sqrt(norm) if norm > 0.0 else 0.0
        delta_a[i] = lambda1 * half - y[i]
        y[i] -= coef * s[i]
