"""The MuJoCo plant engine of the compiled loop: the engine interface on MuJoCo's C functions.

The compiled twin of :class:`~rtdic.sim.mujoco_engine.MujocoEngine` (registered in
:mod:`rtdic.jit.twins`, compared with it on random states by ``tests/sim/test_mujoco_engine.py``):
the same MuJoCo passes on the same ``mjModel``/``mjData``, called by address through
:mod:`rtdic.jit.ccall`, so the closed loop (:mod:`rtdic.sim.interval`), the fused loop
(:mod:`rtdic.sim.fused`) and MuJoCo's own integrators run in one compiled call per chunk with no
Python between MuJoCo's passes.

The engine handed to the kernels is the pair ``(ptr, arrays)`` that
:meth:`~rtdic.sim.mujoco_engine.MujocoEngine.compiled_engine` builds: ``ptr`` the int64 table
:data:`PTR_FIELDS` (function addresses, the model's and data's addresses, the site and bodies),
``arrays`` views of ``mjData``'s own arrays (:data:`ARRAY_FIELDS`); ``EW`` holds the Jacobian
scratch. Joints are hinges and slides (``nq == nv``), which :class:`MujocoEngine` checks.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from rtdic.jit.borrow import block, borrowed
from rtdic.jit.ccall import call_md, call_md_i, call_md_jac, call_md_jacdot

#: The int64 table of a compiled MuJoCo engine: MuJoCo functions' addresses, then objects.
PTR_FIELDS = ("fwd_position", "fwd_velocity", "fwd_actuation", "fwd_acceleration",
              "fwd_constraint", "rne_post_constraint", "jac_site", "jac_dot", "integrator",
              "rk_order", "model", "data", "site", "body", "root")
(FN_FWD_POSITION, FN_FWD_VELOCITY, FN_FWD_ACTUATION, FN_FWD_ACCELERATION, FN_FWD_CONSTRAINT,
 FN_RNE_POST, FN_JAC_SITE, FN_JAC_DOT, FN_INTEGRATOR, P_RK_ORDER, P_MODEL, P_DATA, P_SITE,
 P_BODY, P_ROOT) = range(len(PTR_FIELDS))

#: The ``mjData`` arrays a compiled MuJoCo engine reads and writes (flattened views).
ARRAY_FIELDS = ("qpos", "qvel", "qacc", "qfrc_applied", "site_xpos", "site_xmat", "cfrc_ext",
                "subtree_com")

#: Inlined into the callers (see rtdic.jit.compile).
INLINE = ("mujoco_integrate",)


class MujocoHandle(NamedTuple):
    """A compiled MuJoCo engine: the table, ``mjData``'s arrays and the Jacobian scratch."""

    ptr: np.ndarray  # int64 (PTR_FIELDS)
    qpos: np.ndarray
    qvel: np.ndarray
    qacc: np.ndarray
    qfrc_applied: np.ndarray
    site_xpos: np.ndarray  # (3 nsite,)
    site_xmat: np.ndarray  # (9 nsite,)
    cfrc_ext: np.ndarray  # (6 nbody,) [torque; force] about the root's subtree com
    subtree_com: np.ndarray  # (3 nbody,)
    jac: np.ndarray  # the site's Jacobian [jacp; jacr] (6, nv) at the last kinematics
    jdot: np.ndarray  # its time derivative (6, nv)


def open_mujoco(engine: tuple[np.ndarray, tuple[np.ndarray, ...]], EW: np.ndarray,
                EI: np.ndarray) -> MujocoHandle:
    """The compiled ``open_engine`` of a MuJoCo plant (``EW``: ``12 nv`` floats of scratch)."""
    ptr, arrays = engine
    nv = arrays[1].shape[0]
    return MujocoHandle(borrowed(ptr), borrowed(arrays[0]), borrowed(arrays[1]),
                        borrowed(arrays[2]), borrowed(arrays[3]), borrowed(arrays[4]),
                        borrowed(arrays[5]), borrowed(arrays[6]), borrowed(arrays[7]),
                        block(EW, 0, (6, nv)), block(EW, 6 * nv, (6, nv)))


def mujoco_kinematics(h: MujocoHandle, q: np.ndarray, v: np.ndarray, p: np.ndarray,
                      R: np.ndarray, vel: np.ndarray) -> None:
    """``mj_fwdPosition``, ``mj_fwdVelocity`` at ``(q, v)``; the site's pose and ``[v; ω]``."""
    m, d, s = h.ptr[P_MODEL], h.ptr[P_DATA], h.ptr[P_SITE]
    nv = h.qvel.shape[0]
    for j in range(nv):
        h.qpos[j] = q[j]
        h.qvel[j] = v[j]
    call_md(h.ptr[FN_FWD_POSITION], m, d)
    call_md(h.ptr[FN_FWD_VELOCITY], m, d)
    for a in range(3):
        p[a] = h.site_xpos[3 * s + a]
        for b in range(3):
            R[a, b] = h.site_xmat[9 * s + 3 * a + b]
    call_md_jac(h.ptr[FN_JAC_SITE], m, d, h.jac, s)
    for r in range(6):
        acc = 0.0
        for j in range(nv):
            acc += h.jac[r, j] * v[j]
        vel[r] = acc


def mujoco_forward_dynamics(h: MujocoHandle, tau: np.ndarray, wrench: np.ndarray,
                            qdd: np.ndarray) -> None:
    """``q̈`` (MuJoCo's constraint forces included) under ``qfrc_applied = τ + Jᵀ wrench``."""
    m, d = h.ptr[P_MODEL], h.ptr[P_DATA]
    nv = h.qvel.shape[0]
    for j in range(nv):
        acc = tau[j]
        for r in range(6):
            acc += h.jac[r, j] * wrench[r]
        h.qfrc_applied[j] = acc
    call_md(h.ptr[FN_FWD_ACTUATION], m, d)
    call_md(h.ptr[FN_FWD_ACCELERATION], m, d)
    call_md(h.ptr[FN_FWD_CONSTRAINT], m, d)
    for j in range(nv):
        qdd[j] = h.qacc[j]


def mujoco_frame_acceleration(h: MujocoHandle, qdd: np.ndarray, out: np.ndarray) -> None:
    """The site's classical acceleration ``J q̈ + J̇ q̇`` (``mj_jacDot``)."""
    s = h.ptr[P_SITE]
    call_md_jacdot(h.ptr[FN_JAC_DOT], h.ptr[P_MODEL], h.ptr[P_DATA], h.jdot,
                   block(h.site_xpos, 3 * s, (3,)), h.ptr[P_BODY])
    for r in range(6):
        acc = 0.0
        for j in range(qdd.shape[0]):
            acc += h.jac[r, j] * qdd[j] + h.jdot[r, j] * h.qvel[j]
        out[r] = acc


def mujoco_frame_jacobian(h: MujocoHandle, J6: np.ndarray) -> None:
    """The site's Jacobian ``[jacp; jacr]`` (world axes) at the last kinematics."""
    for r in range(6):
        for j in range(J6.shape[1]):
            J6[r, j] = h.jac[r, j]


def mujoco_integrate(h: MujocoHandle, q: np.ndarray, dq: np.ndarray, out: np.ndarray) -> None:
    """``out = q + dq`` (hinge and slide joints)."""
    for k in range(q.shape[0]):
        out[k] = q[k] + dq[k]


def mujoco_contact_wrench(h: MujocoHandle, out: np.ndarray) -> None:
    """The contact wrench on the tool's body, ``[f; moment about the site]`` (world axes).

    ``mj_rnePostConstraint``'s ``cfrc_ext`` of the body, ``[torque; force]`` about its tree's
    subtree centre of mass, moved to the site. The tool is the only geom of its body (the
    robot's own geoms are stripped), so this is the sum over the tool's contacts.
    """
    call_md(h.ptr[FN_RNE_POST], h.ptr[P_MODEL], h.ptr[P_DATA])
    b, c, s = h.ptr[P_BODY], h.ptr[P_ROOT], h.ptr[P_SITE]
    f0, f1, f2 = h.cfrc_ext[6 * b + 3], h.cfrc_ext[6 * b + 4], h.cfrc_ext[6 * b + 5]
    r0 = h.subtree_com[3 * c] - h.site_xpos[3 * s]
    r1 = h.subtree_com[3 * c + 1] - h.site_xpos[3 * s + 1]
    r2 = h.subtree_com[3 * c + 2] - h.site_xpos[3 * s + 2]
    out[0], out[1], out[2] = f0, f1, f2
    out[3] = h.cfrc_ext[6 * b] + r1 * f2 - r2 * f1
    out[4] = h.cfrc_ext[6 * b + 1] + r2 * f0 - r0 * f2
    out[5] = h.cfrc_ext[6 * b + 2] + r0 * f1 - r1 * f0


def mujoco_advance(h: MujocoHandle, q: np.ndarray, v: np.ndarray) -> None:
    """One step of MuJoCo's integrator from the last forward pass; the new ``(q, v)``.

    ``mj_Euler``, ``mj_implicit`` or ``mj_RungeKutta(4)``: what ``mj_step`` does after its
    ``mj_forward``, which :func:`mujoco_kinematics` and :func:`mujoco_forward_dynamics` were.
    """
    m, d = h.ptr[P_MODEL], h.ptr[P_DATA]
    if h.ptr[P_RK_ORDER] > 0:
        call_md_i(h.ptr[FN_INTEGRATOR], m, d, h.ptr[P_RK_ORDER])
    else:
        call_md(h.ptr[FN_INTEGRATOR], m, d)
    for j in range(v.shape[0]):
        q[j] = h.qpos[j]
        v[j] = h.qvel[j]
