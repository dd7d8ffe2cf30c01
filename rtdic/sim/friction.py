"""Joint friction of the plant: viscous damping and regularised Coulomb friction (one source).

The torque each joint's friction adds to the plant, at every integrator stage::

    τ_f = −d ∘ q̇ − F ∘ tanh(q̇ / v_s)

with ``d`` the URDF's ``<dynamics damping>`` [N·m·s/rad | N·s/m] and ``F`` its
``<dynamics friction>`` [N·m | N] (Pinocchio's ``model.damping`` and ``model.friction``). The
sign function of ideal Coulomb friction is replaced by ``tanh(q̇/v_s)``: a step in the
acceleration would make the integrator's stages ill-posed at ``q̇ = 0`` (RK4 assumes a smooth
right-hand side), and the smooth law keeps the run deterministic and the two engines equal. It
has no stiction: below ``v_s`` (``plant.friction_velocity``, [rad/s | m/s]) the friction is
viscous with slope ``F/v_s``, so a joint held still creeps under a load below ``F``.

The terms are explicit, so they are *stiff* when ``d + F/v_s`` is large against the joint's
inertia: :func:`friction_stiffness` gives ``κ = dt · λ_max(M⁻¹ diag(d + F/v_s))``, which must stay
inside the integrator's real-axis stability bound (:data:`STABILITY_LIMIT`);
:class:`~rtdic.sim.plant.Plant` checks it and chooses ``v_s`` when asked to (``auto``).
"""

from __future__ import annotations

import math

import numpy as np

KERNEL_SOURCE = True  # rtdic.jit compiles this module's functions from this one source

#: Inlined by the compiled backend into its callers (see rtdic.jit.compile).
INLINE = ("friction_torque",)

#: Largest ``dt·λ`` for which each integrator keeps ``v̇ = −λ v`` stable (RK4: the real-axis
#: boundary of its stability region, 2.785; explicit and semi-implicit Euler: 2). MuJoCo's own
#: integrators get the friction held over each plant step (an explicit Euler term): 2.
STABILITY_LIMIT = {"rk4": 2.785, "semi_implicit_euler": 2.0, "euler": 2.0, "mujoco_rk4": 2.0,
                   "mujoco_implicitfast": 2.0, "mujoco_euler": 2.0}


def friction_torque(damping: np.ndarray, coulomb: np.ndarray, velocity_scale: np.ndarray,
                    v: np.ndarray, tau: np.ndarray, out: np.ndarray) -> None:
    """``out = τ − d∘q̇ − F∘tanh(q̇/v_s)``: the joint torque after the joints' friction.

    Args:
        damping: viscous damping ``d`` per joint [N·m·s/rad | N·s/m], ``(nv,)``.
        coulomb: Coulomb friction ``F`` per joint [N·m | N], ``(nv,)``.
        velocity_scale: regularisation velocity ``v_s`` per joint [rad/s | m/s], > 0, ``(nv,)``.
        v: joint velocities ``q̇`` [rad/s | m/s], ``(nv,)``.
        tau: the applied joint torque [N·m | N], ``(nv,)``.
        out: the net torque, written, ``(nv,)`` (may not alias ``tau``).
    """
    for j in range(v.shape[0]):
        out[j] = tau[j] - damping[j] * v[j] - coulomb[j] * math.tanh(v[j] / velocity_scale[j])


def friction_stiffness(inv_mass: np.ndarray, damping: np.ndarray, coulomb: np.ndarray,
                       velocity_scale: float, dt: float) -> float:
    """``κ = dt · λ_max(M⁻¹ diag(d + F/v_s))``: the friction's stiffness per integrator step.

    ``d + F/v_s`` is the largest slope of ``−τ_f`` in ``q̇`` (at ``q̇ = 0``); ``λ`` are the real,
    non-negative eigenvalues of the linearised ``q̈ = −M⁻¹ diag(·) q̇`` (computed from the
    symmetric ``S M⁻¹ S``, ``S = diag(·)^½``).

    Args:
        inv_mass: ``M(q)⁻¹`` at a configuration [1/(kg m²)], ``(nv, nv)``.
        damping: ``d`` per joint, ``(nv,)``.
        coulomb: ``F`` per joint, ``(nv,)``.
        velocity_scale: ``v_s`` [rad/s | m/s], > 0 (``inf``: damping only).
        dt: integrator step [s].
    """
    s = np.sqrt(damping + coulomb / velocity_scale)
    return float(dt * np.linalg.eigvalsh(s[:, None] * inv_mass * s[None, :]).max())
