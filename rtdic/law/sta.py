"""The super-twisting robust term with state-dependent gains (eq. 21–22), explicit and implicit.

``Δa = λ1 s/‖s‖^½ − y``, ``ẏ = −λ2 s/‖s‖``, ``λ_i = 2(γ0i + γ1i‖Θ‖)``, ``Θ = [e; ė]``.

In the TDE closed loop with consistent gains the surface obeys ``ṡ = −Δa + ε(t)`` (``ε`` the TDE
error), the super-twisting normal form; sampled with ZOH at period ``T``,
``s[k+1] = s[k] − T Δa[k] + T δ[k]``. The gains ``λ_i`` are evaluated at the sample.

**Explicit** (:func:`super_twisting`, the paper's law sampled as written; the Table I configs):
``Δa[k] = λ1 s[k]/‖s[k]‖^½ − y[k]``, ``y[k+1] = y[k] − T λ2 s[k]/‖s[k]‖`` (forward Euler).
``s/‖s‖^½`` is exactly 0 at ``s = 0`` (its limit); the unit vector ``s/‖s‖`` is computed as
``s / max(‖s‖, ε)``, linear inside a ball of radius ``ε``. Sampled, a switching law
overshoots ``s = 0`` every sample: it chatters with an amplitude that grows with the gains
and ``T`` (numerical chattering).

**Implicit** (:func:`super_twisting_implicit`; Acary & Brogliato, Syst. Control Lett. 2010;
Brogliato, Polyakov & Efimov, IEEE TAC 2020, for the super-twisting algorithm): the control is
chosen so that the *predicted* surface ``s̃ = s[k] − T Δa[k]`` (the normal form with ``δ = 0``)
satisfies the backward-Euler relations, with the set-valued sign ``Sign(0)`` = the unit ball::

    Δa[k] = λ1 s̃/‖s̃‖^½ − y[k+1],      y[k+1] ∈ y[k] − T λ2 Sign(s̃).

With ``z = s[k] + T y[k]`` this is ``s̃ + T λ1 s̃/‖s̃‖^½ + T² λ2 Sign(s̃) ∋ z``: ``s̃`` is parallel to
``z`` (the vector law keeps the direction), and its solution is in closed form (no iteration):

* ``‖z‖ ≤ T² λ2``: ``s̃ = 0``, ``y[k+1] = y[k] − z/T``, ``Δa[k] = −y[k+1]`` (the sign takes the
  value ``z/(T² λ2)`` inside the ball);
* otherwise ``√‖s̃‖ = ρ``, the positive root of ``ρ² + T λ1 ρ + T² λ2 − ‖z‖ = 0``, computed as
  ``ρ = 2(‖z‖ − T²λ2) / (Tλ1 + √(T²λ1² + 4(‖z‖ − T²λ2)))`` (no cancellation);
  ``y[k+1] = y[k] − T λ2 ẑ``, ``Δa[k] = λ1 ρ ẑ − y[k+1]`` with ``ẑ = z/‖z‖``.

Cost: two square roots, one division and ``O(m)`` products per sample. No ``ε`` is needed. With
``δ = 0`` the predicted surface is the true one: ``s`` reaches 0 (to round-off) in finitely many
samples and stays, and ``y``, ``Δa`` reach 0: no numerical chattering. With a perturbation the
law settles, inside the ball, at the fixed point ``s[k] = T δ[k−1]``, ``y[k+1] = −δ[k−1]``,
``Δa[k] = δ[k−1]`` (it cancels the last sample's perturbation and cannot foresee the next):
steady ``|s| ≤ T max|δ|``, first order in ``T`` (``tests/law/test_sta_implicit.py``).
"""

from __future__ import annotations

import math

import numpy as np

KERNEL_SOURCE = True  # rtdic.jit compiles this module's functions from this one source

#: Inlined by the compiled backend into the step that calls them (see rtdic.jit.compile).
INLINE = ("sta_gains", "theta_norm", "super_twisting", "super_twisting_implicit")

#: Realisations of the robust term (``sta.discretization``).
DISCRETIZATIONS = ("explicit", "implicit")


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


def super_twisting_implicit(
    s: np.ndarray, lambda1: float, lambda2: float, T: float, y: np.ndarray, delta_a: np.ndarray,
) -> None:
    """``Δa[k]`` of the implicit realisation into ``delta_a``; ``y`` advanced to ``y[k+1]``.

    See the module docstring for the derivation. Arguments as :func:`super_twisting` (no
    ``ε``).
    """
    m = s.shape[0]
    zz = 0.0
    for i in range(m):
        zi = s[i] + T * y[i]
        zz += zi * zi
    nz = math.sqrt(zz)
    ball = T * T * lambda2
    if nz <= ball:  # s̃ = 0: the set-valued sign absorbs z
        for i in range(m):
            y_next = y[i] - (s[i] + T * y[i]) / T
            delta_a[i] = -y_next
            y[i] = y_next
        return
    excess = nz - ball
    rho = 2.0 * excess / (T * lambda1 + math.sqrt(T * T * lambda1 * lambda1 + 4.0 * excess))
    for i in range(m):
        zhat = (s[i] + T * y[i]) / nz
        y_next = y[i] - T * lambda2 * zhat
        delta_a[i] = lambda1 * rho * zhat - y_next
        y[i] = y_next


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
