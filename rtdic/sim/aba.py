"""Featherstone's articulated-body algorithm in Pinocchio's conventions (one source).

The passes of the compiled plant's forward dynamics for chains and trees of 1-DoF joints
(:class:`~rtdic.sim.chain.ChainModel`: revolute, continuous, prismatic): pass 1 (placements,
velocities, bias terms), the end-effector state, an external wrench at the end effector,
passes 2–3 (articulated inertias, accelerations) and the frame's classical acceleration; and,
for the model-based controller's nominal model, the nonlinear effects (RNEA at ``q̈ = 0``) and
the joint-space inertia (CRBA).
Explicit scalar loops throughout, indexing the per-joint arrays directly (``w.X[i, r, c]``)
rather than through per-joint views, which numba would reference-count.
"""

from __future__ import annotations

import math

import numpy as np

from rtdic.sim.chain import CIRCLE, ChainModel, Work

KERNEL_SOURCE = True  # rtdic.jit compiles this module's functions from this one source

#: Inlined by the compiled backend into the engine functions (see rtdic.jit.compile).
INLINE = ("kinematics_pass", "ee_state", "apply_wrench", "dynamics_passes", "ee_acceleration",
          "bias_pass", "mass_matrix_pass")


def kinematics_pass(m: ChainModel, q: np.ndarray, v: np.ndarray, w: Work) -> None:
    """ABA pass 1: placements, velocities, velocity-product accelerations, bias forces."""
    for r in range(3):
        w.op[0, r] = 0.0
        for c in range(3):
            w.oR[0, r, c] = 1.0 if r == c else 0.0
    for r in range(6):
        w.vel[0, r] = 0.0
    Rj, rj, pj, sv, iv = w.mat[0], w.mat[1], w.vec[0], w.vec[1], w.vec[2]
    for i in range(1, m.parents.shape[0]):
        par, k = m.parents[i], m.idx_v[i]
        iq = m.dofs[1, k]  # the joint's coordinate in q
        # liMi = jointPlacement · M_joint(q): rotation Rj, translation pj
        if m.prismatic[i]:
            for r in range(3):
                for c in range(3):
                    Rj[r, c] = m.rotation[i, r, c]
                pj[r] = m.translation[i, r] + (m.rotation[i, r, 0] * m.axis[i, 0]
                                              + m.rotation[i, r, 1] * m.axis[i, 1]
                                              + m.rotation[i, r, 2] * m.axis[i, 2]) * q[iq]
        else:  # Rodrigues: cos I + sin [a]× + (1 − cos) a aᵀ; continuous: (cos, sin) in q
            if m.dofs[0, k] == CIRCLE:
                co, s = q[iq], q[iq + 1]
            else:
                s, co = math.sin(q[iq]), math.cos(q[iq])
            for r in range(3):
                for c in range(3):
                    rj[r, c] = (1.0 - co) * m.axis[i, r] * m.axis[i, c]
                rj[r, r] += co
            rj[0, 1] -= s * m.axis[i, 2]
            rj[0, 2] += s * m.axis[i, 1]
            rj[1, 0] += s * m.axis[i, 2]
            rj[1, 2] -= s * m.axis[i, 0]
            rj[2, 0] -= s * m.axis[i, 1]
            rj[2, 1] += s * m.axis[i, 0]
            for r in range(3):
                for c in range(3):
                    Rj[r, c] = (m.rotation[i, r, 0] * rj[0, c] + m.rotation[i, r, 1] * rj[1, c]
                               + m.rotation[i, r, 2] * rj[2, c])
                pj[r] = m.translation[i, r]
        for r in range(3):
            for c in range(3):
                w.X[i, r, c] = Rj[c, r]
                w.X[i, 3 + r, 3 + c] = Rj[c, r]
                w.X[i, 3 + r, c] = 0.0
            w.X[i, r, 3] = Rj[2, r] * pj[1] - Rj[1, r] * pj[2]
            w.X[i, r, 4] = Rj[0, r] * pj[2] - Rj[2, r] * pj[0]
            w.X[i, r, 5] = Rj[1, r] * pj[0] - Rj[0, r] * pj[1]
        for r in range(3):
            t = w.op[par, r]
            for c in range(3):
                w.oR[i, r, c] = (w.oR[par, r, 0] * Rj[0, c] + w.oR[par, r, 1] * Rj[1, c]
                                 + w.oR[par, r, 2] * Rj[2, c])
                t += w.oR[par, r, c] * pj[c]
            w.op[i, r] = t
        # spatial velocity X v_parent + S q̇
        off = 0 if m.prismatic[i] else 3
        for r in range(6):
            sv[r] = 0.0
        for r in range(3):
            sv[off + r] = m.axis[i, r] * v[k]
        for r in range(6):  # X[s, c] = 0 for s >= 3 > c
            t = 0.0
            for c in range(0 if r < 3 else 3, 6):
                t += w.X[i, r, c] * w.vel[par, c]
            w.vel[i, r] = t
        for r in range(3):
            w.vel[i, off + r] += sv[off + r]
        a0, a1, a2 = w.vel[i, 0], w.vel[i, 1], w.vel[i, 2]
        a3, a4, a5 = w.vel[i, 3], w.vel[i, 4], w.vel[i, 5]
        # velocity-product acceleration v × (S q̇), motions [v; ω]
        w.acc[i, 0] = a4 * sv[2] - a5 * sv[1] + a1 * sv[5] - a2 * sv[4]
        w.acc[i, 1] = a5 * sv[0] - a3 * sv[2] + a2 * sv[3] - a0 * sv[5]
        w.acc[i, 2] = a3 * sv[1] - a4 * sv[0] + a0 * sv[4] - a1 * sv[3]
        w.acc[i, 3] = a4 * sv[5] - a5 * sv[4]
        w.acc[i, 4] = a5 * sv[3] - a3 * sv[5]
        w.acc[i, 5] = a3 * sv[4] - a4 * sv[3]
        for r in range(6):
            t = 0.0
            for c in range(6):
                w.Ia[i, r, c] = m.inertia[i, r, c]
                t += m.inertia[i, r, c] * w.vel[i, c]
            iv[r] = t
        # bias force v ×* (I v), forces [f; n]: [ω×f; ω×n + v×f]
        w.pA[i, 0] = a4 * iv[2] - a5 * iv[1]
        w.pA[i, 1] = a5 * iv[0] - a3 * iv[2]
        w.pA[i, 2] = a3 * iv[1] - a4 * iv[0]
        w.pA[i, 3] = a4 * iv[5] - a5 * iv[4] + a1 * iv[2] - a2 * iv[1]
        w.pA[i, 4] = a5 * iv[3] - a3 * iv[5] + a2 * iv[0] - a0 * iv[2]
        w.pA[i, 5] = a3 * iv[4] - a4 * iv[3] + a0 * iv[1] - a1 * iv[0]


def ee_state(m: ChainModel, w: Work) -> None:
    """World position and linear velocity of the end-effector frame origin into ``w.ee``."""
    j, pf = m.ee_joint, m.ee_translation
    lin0 = w.vel[j, 0] + w.vel[j, 4] * pf[2] - w.vel[j, 5] * pf[1]
    lin1 = w.vel[j, 1] + w.vel[j, 5] * pf[0] - w.vel[j, 3] * pf[2]
    lin2 = w.vel[j, 2] + w.vel[j, 3] * pf[1] - w.vel[j, 4] * pf[0]
    for r in range(3):
        t = w.op[j, r]
        for c in range(3):
            t += w.oR[j, r, c] * pf[c]
        w.ee[0, r] = t
        t = 0.0
        t += w.oR[j, r, 0] * lin0
        t += w.oR[j, r, 1] * lin1
        t += w.oR[j, r, 2] * lin2
        w.ee[1, r] = t


def apply_wrench(m: ChainModel, w: Work) -> None:
    """Subtract ``w.wrench`` (world axes, at the EE origin) from the EE joint's bias force."""
    j, pf, fw, f = m.ee_joint, m.ee_translation, w.wrench, w.vec[3]
    if j == 0:
        return
    for r in range(6):  # rotate into the joint frame: [oRᵀ F; oRᵀ M]
        b = 3 if r >= 3 else 0
        f[r] = (w.oR[j, 0, r - b] * fw[b] + w.oR[j, 1, r - b] * fw[b + 1]
                + w.oR[j, 2, r - b] * fw[b + 2])
    f[3] += pf[1] * f[2] - pf[2] * f[1]  # moment about the joint origin: + p_f × f
    f[4] += pf[2] * f[0] - pf[0] * f[2]
    f[5] += pf[0] * f[1] - pf[1] * f[0]
    for r in range(6):
        w.pA[j, r] -= f[r]


def dynamics_passes(m: ChainModel, tau: np.ndarray, w: Work, qdd: np.ndarray) -> None:
    """ABA passes 2 (articulated inertias, backward) and 3 (accelerations, forward)."""
    nj = m.parents.shape[0]
    ia_a, t6, pa = w.mat[0], w.mat[1], w.vec[0]
    # locals, not namedtuple fields, in the loops (each field access may cost a refcount)
    parents, idx_v, prismatic, axis, armature = m.parents, m.idx_v, m.prismatic, m.axis, \
        m.armature
    Ia, U, X, pA, acc, Dinv, u = w.Ia, w.U, w.X, w.pA, w.acc, w.Dinv, w.u
    for i in range(nj - 1, 0, -1):
        par, k, off = parents[i], idx_v[i], 0 if prismatic[i] else 3
        x0, x1, x2 = axis[i, 0], axis[i, 1], axis[i, 2]
        for r in range(6):
            U[i, r] = Ia[i, r, off] * x0 + Ia[i, r, off + 1] * x1 + Ia[i, r, off + 2] * x2
        d = x0 * U[i, off] + x1 * U[i, off + 1] + x2 * U[i, off + 2] + armature[k]
        Dinv[i] = 1.0 / d
        u[i] = tau[k] - (x0 * pA[i, off] + x1 * pA[i, off + 1] + x2 * pA[i, off + 2])
        if par == 0:
            continue
        dinv = Dinv[i]
        ud = u[i] * dinv
        for r in range(6):
            for c in range(6):
                ia_a[r, c] = Ia[i, r, c] - U[i, r] * dinv * U[i, c]
        for r in range(6):
            t = pA[i, r] + U[i, r] * ud
            for c in range(6):
                t += ia_a[r, c] * acc[i, c]
            pa[r] = t
        for r in range(6):  # t6 = Ia_a X (X[s, c] = 0 for s >= 3 > c)
            for c in range(6):
                t = 0.0
                for s in range(3 if c < 3 else 6):
                    t += ia_a[r, s] * X[i, s, c]
                t6[r, c] = t
        for r in range(6):  # Ia_par += Xᵀ Ia_a X (symmetric), pA_par += Xᵀ pa
            lo = 3 if r < 3 else 6
            for c in range(r, 6):
                t = 0.0
                for s in range(lo):
                    t += X[i, s, r] * t6[s, c]
                Ia[par, r, c] += t
                if c != r:
                    Ia[par, c, r] += t
            t = pA[par, r]
            for s in range(lo):
                t += X[i, s, r] * pa[s]
            pA[par, r] = t
    for r in range(6):
        acc[0, r] = -m.gravity[r]
    for i in range(1, nj):
        par, k, off = parents[i], idx_v[i], 0 if prismatic[i] else 3
        for r in range(6):  # a = c + X a_parent (acc[i] holds the velocity product c)
            t = acc[i, r]
            for c in range(0 if r < 3 else 3, 6):
                t += X[i, r, c] * acc[par, c]
            acc[i, r] = t
        ua = 0.0
        for r in range(6):
            ua += U[i, r] * acc[i, r]
        qdd[k] = Dinv[i] * (u[i] - ua)
        for r in range(3):
            acc[i, off + r] += axis[i, r] * qdd[k]


def ee_acceleration(mdl: ChainModel, w: Work, a: np.ndarray, out: np.ndarray) -> None:
    """World classical acceleration ``[p̈; ω̇]`` of the frame after a forward-dynamics pass.

    ``acc`` (the ABA's ``work.acc``) then holds the spatial accelerations plus the transported
    ``−g`` of the root (the ABA's gravity trick); adding ``X_{0→j} g`` back gives Pinocchio's
    ``data.a``, and the classical acceleration of the frame origin ``p_f`` is
    ``a + α × p_f + ω × (v + ω × p_f)``. ``a`` is 6-vector scratch.
    """
    oR, op, acc, vel = w.oR, w.op, w.acc, w.vel
    j, pf, g = mdl.ee_joint, mdl.ee_translation, mdl.gravity
    gl0 = g[0] - (op[j, 1] * g[5] - op[j, 2] * g[4])  # linear part of g at the joint
    gl1 = g[1] - (op[j, 2] * g[3] - op[j, 0] * g[5])
    gl2 = g[2] - (op[j, 0] * g[4] - op[j, 1] * g[3])
    for r in range(3):
        a[r] = acc[j, r] + oR[j, 0, r] * gl0 + oR[j, 1, r] * gl1 + oR[j, 2, r] * gl2
        a[3 + r] = acc[j, 3 + r] + oR[j, 0, r] * g[3] + oR[j, 1, r] * g[4] + oR[j, 2, r] * g[5]
    wx, wy, wz = vel[j, 3], vel[j, 4], vel[j, 5]
    vp0 = vel[j, 0] + wy * pf[2] - wz * pf[1]
    vp1 = vel[j, 1] + wz * pf[0] - wx * pf[2]
    vp2 = vel[j, 2] + wx * pf[1] - wy * pf[0]
    ap0 = a[0] + a[4] * pf[2] - a[5] * pf[1] + wy * vp2 - wz * vp1
    ap1 = a[1] + a[5] * pf[0] - a[3] * pf[2] + wz * vp0 - wx * vp2
    ap2 = a[2] + a[3] * pf[1] - a[4] * pf[0] + wx * vp1 - wy * vp0
    for r in range(3):
        out[r] = oR[j, r, 0] * ap0 + oR[j, r, 1] * ap1 + oR[j, r, 2] * ap2
        out[3 + r] = oR[j, r, 0] * a[3] + oR[j, r, 1] * a[4] + oR[j, r, 2] * a[5]


def bias_pass(m: ChainModel, w: Work, nle: np.ndarray) -> None:
    """RNEA at ``q̈ = 0`` after pass 1: ``nle = C(q, q̇) q̇ + g(q)`` (Pinocchio's nonLinearEffects).

    Leaves in ``w.acc`` the spatial accelerations at ``q̈ = 0`` with the root's ``−g`` (as
    :func:`dynamics_passes` does), from which :func:`ee_acceleration` gives ``J̇ q̇``; ``w.pA``
    becomes the joint forces.
    """
    nj = m.parents.shape[0]
    parents, idx_v, prismatic, axis, X, acc, pA = m.parents, m.idx_v, m.prismatic, m.axis, \
        w.X, w.acc, w.pA
    for r in range(6):
        acc[0, r] = -m.gravity[r]
    for i in range(1, nj):  # a_i = c_i + X_i a_parent; f_i = I_i a_i + v_i ×* I_i v_i
        par = parents[i]
        for r in range(6):
            t = acc[i, r]
            for c in range(0 if r < 3 else 3, 6):
                t += X[i, r, c] * acc[par, c]
            acc[i, r] = t
        for r in range(6):
            t = pA[i, r]
            for c in range(6):
                t += m.inertia[i, r, c] * acc[i, c]
            pA[i, r] = t
    for i in range(nj - 1, 0, -1):  # τ_k = Sᵀ f_i; f_parent += X_iᵀ f_i
        par, k, off = parents[i], idx_v[i], 0 if prismatic[i] else 3
        nle[k] = axis[i, 0] * pA[i, off] + axis[i, 1] * pA[i, off + 1] \
            + axis[i, 2] * pA[i, off + 2]
        if par == 0:
            continue
        for r in range(6):
            t = pA[par, r]
            for s in range(3 if r < 3 else 6):
                t += X[i, s, r] * pA[i, s]
            pA[par, r] = t


def mass_matrix_pass(m: ChainModel, w: Work, M: np.ndarray) -> None:
    """CRBA after pass 1: the joint-space inertia ``M(q)`` (armature included), full.

    Composite inertias accumulate in ``w.Ia`` (pass 1 set it to the links' inertias).
    """
    nj = m.parents.shape[0]
    parents, idx_v, prismatic, axis, armature, X, Ic = m.parents, m.idx_v, m.prismatic, m.axis, \
        m.armature, w.X, w.Ia
    F, G, t6 = w.vec[0], w.vec[1], w.mat[1]
    for i in range(nj - 1, 0, -1):
        par, k, off = parents[i], idx_v[i], 0 if prismatic[i] else 3
        for r in range(6):  # F = Ic_i S_i
            F[r] = Ic[i, r, off] * axis[i, 0] + Ic[i, r, off + 1] * axis[i, 1] \
                + Ic[i, r, off + 2] * axis[i, 2]
        M[k, k] = axis[i, 0] * F[off] + axis[i, 1] * F[off + 1] + axis[i, 2] * F[off + 2] \
            + armature[k]
        j = i
        while parents[j] > 0:  # carry F up the support: F = X_jᵀ F, M[k, k_j] = S_jᵀ F
            for r in range(6):
                t = 0.0
                for s in range(3 if r < 3 else 6):
                    t += X[j, s, r] * F[s]
                G[r] = t
            for r in range(6):
                F[r] = G[r]
            j = parents[j]
            kj, oj = idx_v[j], 0 if prismatic[j] else 3
            e = axis[j, 0] * F[oj] + axis[j, 1] * F[oj + 1] + axis[j, 2] * F[oj + 2]
            M[k, kj] = e
            M[kj, k] = e
        if par == 0:
            continue
        for r in range(6):  # Ic_parent += X_iᵀ Ic_i X_i
            for c in range(6):
                t = 0.0
                for s in range(3 if c < 3 else 6):
                    t += Ic[i, r, s] * X[i, s, c]
                t6[r, c] = t
        for r in range(6):
            lo = 3 if r < 3 else 6
            for c in range(6):
                t = 0.0
                for s in range(lo):
                    t += X[i, s, r] * t6[s, c]
                Ic[par, r, c] += t
