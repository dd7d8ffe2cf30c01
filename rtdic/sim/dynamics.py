"""The compiled plant engine: the engine interface of :mod:`rtdic.sim.engine` on the chain ABA.

The twin of :class:`~rtdic.sim.engine.PinocchioEngine` (registered in :mod:`rtdic.twins`
and compared with it on random states): Pinocchio's conventions (spatial vectors
``[linear; angular]`` in each joint's local frame, armature included), for fixed-base kinematic
trees whose joints are all 1-DoF revolute, continuous (``q = (cos θ, sin θ)``, ``nq = 2``,
``nv = 1``) or prismatic, with an external wrench at the end-effector frame given
``LOCAL_WORLD_ALIGNED`` (world axes, at the frame origin).
The engine is a :class:`~rtdic.sim.chain.ChainHandle` (two packed buffers); the data layout is
:mod:`rtdic.sim.chain`, the ABA passes :mod:`rtdic.sim.aba`.
"""

from __future__ import annotations

import numpy as np

from rtdic.law.linalg import spd_inverse
from rtdic.sim.aba import (
    apply_wrench,
    bias_pass,
    dynamics_passes,
    ee_acceleration,
    ee_state,
    kinematics_pass,
    mass_matrix_pass,
)
from rtdic.sim.chain import (
    ALIGNED_JOINTS,
    CONTINUOUS_JOINTS,
    UNALIGNED_JOINTS,
    ChainEngine,
    ChainHandle,
    ChainModel,
    Work,
    chain_engine,
    chain_sizes,
    joint_difference,
    joint_integrate,
    new_work,
    pack_chain,
    spatial_inertia,
)
from rtdic.views import borrowed

KERNEL_SOURCE = True  # rtdic.jit compiles this module's functions from this one source

__all__ = ["ALIGNED_JOINTS", "CONTINUOUS_JOINTS", "UNALIGNED_JOINTS", "ChainEngine", "ChainHandle",
           "ChainModel", "Work", "chain_advance", "chain_difference", "chain_engine",
           "chain_forward_dynamics", "chain_frame_acceleration", "chain_frame_jacobian",
           "chain_integrate", "chain_kinematics", "chain_measured_wrench", "chain_model_terms",
           "chain_sizes", "new_work", "open_chain", "pack_chain", "spatial_inertia"]


#: Inlined by the compiled backend into its callers (see rtdic.jit.compile); the others are
#: compiled once each (with the ABA passes inlined) and called with a handle and a few arrays.
INLINE = ("chain_integrate", "chain_difference")


def chain_kinematics(h: ChainHandle, q: np.ndarray, v: np.ndarray, p: np.ndarray,
                     R: np.ndarray, vel: np.ndarray) -> None:
    """ABA pass 1 at ``(q, v)``; the frame's world position, rotation and velocity ``[v; ω]``."""
    ce = chain_engine(h.EW, h.EI)
    kinematics_pass(ce.model, q, v, ce.work)
    ee_state(ce.model, ce.work)
    cw, Rf, jj = ce.work, ce.ee_rotation, ce.model.ee_joint
    for a in range(3):
        p[a] = cw.ee[0, a]
        vel[a] = cw.ee[1, a]
        for b in range(3):  # world rotation of the frame: oR_joint · R_frame
            R[a, b] = (cw.oR[jj, a, 0] * Rf[0, b] + cw.oR[jj, a, 1] * Rf[1, b]
                       + cw.oR[jj, a, 2] * Rf[2, b])
        vel[3 + a] = (cw.oR[jj, a, 0] * cw.vel[jj, 3] + cw.oR[jj, a, 1] * cw.vel[jj, 4]
                      + cw.oR[jj, a, 2] * cw.vel[jj, 5])


def chain_forward_dynamics(h: ChainHandle, tau: np.ndarray, wrench: np.ndarray,
                           qdd: np.ndarray) -> None:
    """ABA passes 2–3 after :func:`chain_kinematics`: ``q̈`` under ``τ + Jᵀ wrench``."""
    ce = chain_engine(h.EW, h.EI)
    cw = ce.work
    for a in range(6):
        cw.wrench[a] = wrench[a]
    apply_wrench(ce.model, cw)
    dynamics_passes(ce.model, tau, cw, qdd)


def chain_frame_acceleration(h: ChainHandle, qdd: np.ndarray, out: np.ndarray) -> None:
    """The frame's classical acceleration ``[p̈; ω̇]`` (world) after the forward dynamics."""
    ce = chain_engine(h.EW, h.EI)
    ee_acceleration(ce.model, ce.work, ce.a6, out)


def chain_frame_jacobian(h: ChainHandle, J6: np.ndarray) -> None:
    """The frame's ``LOCAL_WORLD_ALIGNED`` Jacobian ``(6, nv)`` after :func:`chain_kinematics`."""
    eng = chain_engine(h.EW, h.EI)
    mdl, w = eng.model, eng.work
    for r in range(6):
        for k in range(J6.shape[1]):
            J6[r, k] = 0.0
    for i in range(1, mdl.parents.shape[0]):
        if eng.chain[i] == 0:
            continue
        k = mdl.idx_v[i]
        a0 = w.oR[i, 0, 0] * mdl.axis[i, 0] + w.oR[i, 0, 1] * mdl.axis[i, 1] \
            + w.oR[i, 0, 2] * mdl.axis[i, 2]
        a1 = w.oR[i, 1, 0] * mdl.axis[i, 0] + w.oR[i, 1, 1] * mdl.axis[i, 1] \
            + w.oR[i, 1, 2] * mdl.axis[i, 2]
        a2 = w.oR[i, 2, 0] * mdl.axis[i, 0] + w.oR[i, 2, 1] * mdl.axis[i, 1] \
            + w.oR[i, 2, 2] * mdl.axis[i, 2]
        if mdl.prismatic[i]:
            J6[0, k], J6[1, k], J6[2, k] = a0, a1, a2
        else:  # the column of a revolute joint: [a × (p_ee − p_i); a]
            d0, d1, d2 = w.ee[0, 0] - w.op[i, 0], w.ee[0, 1] - w.op[i, 1], w.ee[0, 2] - w.op[i, 2]
            J6[0, k] = a1 * d2 - a2 * d1
            J6[1, k] = a2 * d0 - a0 * d2
            J6[2, k] = a0 * d1 - a1 * d0
            J6[3, k], J6[4, k], J6[5, k] = a0, a1, a2


def chain_model_terms(h: ChainHandle, M: np.ndarray, Minv: np.ndarray, nle: np.ndarray,
                      jdv6: np.ndarray) -> bool:
    """The nominal model's terms after :func:`chain_kinematics` at ``(q, q̇)``.

    ``M⁻¹`` (full, symmetric; ``M`` the joint-space inertia, written), ``nle = C q̇ + g`` and
    the frame's drift acceleration ``J̇ q̇`` (``LOCAL_WORLD_ALIGNED``, classical, 6,): what the
    model-based law reads from Pinocchio's ``computeMinverse``, ``nonLinearEffects`` and
    ``getFrameJacobianTimeVariation``. False when ``M`` is not positive definite.
    """
    ce = chain_engine(h.EW, h.EI)
    mass_matrix_pass(ce.model, ce.work, M)
    bias_pass(ce.model, ce.work, nle)
    ee_acceleration(ce.model, ce.work, ce.a6, jdv6)
    return spd_inverse(M, Minv)


def chain_integrate(h: ChainHandle, q: np.ndarray, dq: np.ndarray, out: np.ndarray) -> None:
    """``out = q ⊕ dq`` on the chain's configuration layout (:func:`joint_integrate`)."""
    joint_integrate(chain_engine(h.EW, h.EI).model.dofs, q, dq, out)


def chain_difference(h: ChainHandle, q0: np.ndarray, q1: np.ndarray, out: np.ndarray) -> None:
    """``out = q1 ⊖ q0`` ``(nv,)`` on the chain's configuration layout (``joint_difference``)."""
    joint_difference(chain_engine(h.EW, h.EI).model.dofs, q0, q1, out)


def chain_contact_wrench(h: ChainHandle, out: np.ndarray) -> None:
    """Zero: the chain ABA has no geometric contact (walls are external force laws)."""
    for k in range(out.shape[0]):
        out[k] = 0.0


def chain_measured_wrench(h: ChainHandle, contact: np.ndarray, out: np.ndarray) -> None:
    """``contact``: no sensor (and no geometric contact: walls are external force laws)."""
    for k in range(out.shape[0]):
        out[k] = contact[k]


def chain_advance(h: ChainHandle, q: np.ndarray, v: np.ndarray) -> None:
    """NaN: the chain ABA has no integrator of its own (the plant refuses ``mujoco_*``)."""
    for k in range(q.shape[0]):
        q[k] = np.nan


def open_chain(engine: int, EW: np.ndarray, EI: np.ndarray) -> ChainHandle:
    """The compiled ``open_engine``: the handle of the packed buffers (``engine`` is unused)."""
    return ChainHandle(borrowed(EW), borrowed(EI))
