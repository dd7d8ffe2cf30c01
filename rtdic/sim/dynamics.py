"""The compiled plant's dynamics: Featherstone's ABA for chains of 1-DoF joints (one source).

The twin of Pinocchio's ``aba`` (registered in :mod:`rtdic.jit.twins` and compared with it on
random states): the same equations in Pinocchio's conventions (spatial vectors
``[linear; angular]`` in each joint's local frame, armature included), for fixed-base kinematic
trees whose joints are all 1-DoF revolute or prismatic (``nq == nv``), with an external wrench
at the end-effector frame given ``LOCAL_WORLD_ALIGNED`` (world axes, at the frame origin).

Explicit scalar loops throughout, indexing the per-joint arrays directly (``w.X[i, r, c]``)
rather than through per-joint views: numba keeps a reference-count update for most views made
in a loop. The functions of the engine interface (:mod:`rtdic.sim.engine`) are at the end.
"""

from __future__ import annotations

import math
from typing import NamedTuple  # noqa: I001

import numpy as np

from typing import TYPE_CHECKING

from rtdic.errors import RtdicError
from rtdic.jit.borrow import block

if TYPE_CHECKING:
    from rtdic.model.robot import Robot

#: Pinocchio joint short names handled here, with their joint type and fixed axis.
ALIGNED_JOINTS = {
    "JointModelRX": (0, (1.0, 0.0, 0.0)),
    "JointModelRY": (0, (0.0, 1.0, 0.0)),
    "JointModelRZ": (0, (0.0, 0.0, 1.0)),
    "JointModelPX": (1, (1.0, 0.0, 0.0)),
    "JointModelPY": (1, (0.0, 1.0, 0.0)),
    "JointModelPZ": (1, (0.0, 0.0, 1.0)),
}
UNALIGNED_JOINTS = {"JointModelRevoluteUnaligned": 0, "JointModelPrismaticUnaligned": 1}


class ChainModel(NamedTuple):
    """Arrays of a fixed-base tree of 1-DoF joints (index 0 is the universe, unused).

    Attributes:
        parents: parent joint of each joint, shape ``(nj,)``.
        prismatic: 1 for a prismatic joint, 0 for a revolute one, ``(nj,)``.
        idx_v: index of each joint's velocity in ``v``, ``(nj,)``.
        axis: joint axis (unit) in the joint frame, ``(nj, 3)``.
        rotation: rotation of ``jointPlacements`` (joint frame in its parent's), ``(nj, 3, 3)``.
        translation: translation of ``jointPlacements`` [m], ``(nj, 3)``.
        inertia: spatial inertia of each body about its joint origin, ``[linear; angular]``
            rows, built from mass [kg], lever [m] and rotational inertia [kg·m²], ``(nj, 6, 6)``.
        armature: rotor inertia added to each joint [kg·m² | kg], ``(nv,)``.
        gravity: gravity ``[linear; angular]`` in the world [m/s² | rad/s²], ``(6,)``.
        ee_joint: the end-effector frame's parent joint.
        ee_translation: the end-effector frame origin in its parent joint's frame [m], ``(3,)``.
    """

    parents: np.ndarray
    prismatic: np.ndarray
    idx_v: np.ndarray
    axis: np.ndarray
    rotation: np.ndarray
    translation: np.ndarray
    inertia: np.ndarray
    armature: np.ndarray
    gravity: np.ndarray
    ee_joint: int
    ee_translation: np.ndarray

    @classmethod
    def from_robot(cls, robot: Robot) -> ChainModel:
        """Extract the arrays from ``robot.model`` and its end-effector frame.

        Raises:
            RtdicError: if a joint is not a 1-DoF revolute or prismatic joint.
        """
        model = robot.model
        nj = model.njoints
        prismatic = np.zeros(nj, dtype=np.int64)
        axis = np.zeros((nj, 3))
        for i in range(1, nj):
            joint = model.joints[i]
            kind = joint.shortname()
            if kind in ALIGNED_JOINTS:
                prismatic[i], axis[i] = ALIGNED_JOINTS[kind][0], ALIGNED_JOINTS[kind][1]
            elif kind in UNALIGNED_JOINTS:
                prismatic[i] = UNALIGNED_JOINTS[kind]
                axis[i] = np.asarray(joint.extract().axis, dtype=float)
            else:
                raise RtdicError(
                    f"{robot.name}: joint {model.names[i]!r} is a {kind} (nq = {joint.nq}, "
                    f"nv = {joint.nv}); the compiled plant models only 1-DoF revolute or prismatic "
                    f"joints (RX/RY/RZ, RevoluteUnaligned, PX/PY/PZ, PrismaticUnaligned)"
                )
        inertia = np.zeros((nj, 6, 6))
        for i in range(1, nj):
            inertia[i] = spatial_inertia(
                model.inertias[i].mass, np.asarray(model.inertias[i].lever),
                np.asarray(model.inertias[i].inertia),
            )
        frame = model.frames[robot.frame_id]
        arrays = cls(
            parents=np.array(model.parents, dtype=np.int64),
            prismatic=prismatic,
            idx_v=np.array([0] + [model.joints[i].idx_v for i in range(1, nj)], dtype=np.int64),
            axis=axis,
            rotation=np.array([np.asarray(p.rotation) for p in model.jointPlacements]),
            translation=np.array([np.asarray(p.translation) for p in model.jointPlacements]),
            inertia=inertia,
            armature=np.array(model.armature, dtype=float),
            gravity=np.array(model.gravity.vector, dtype=float),
            ee_joint=int(frame.parentJoint),
            ee_translation=np.array(frame.placement.translation, dtype=float),
        )
        for a in arrays:
            if isinstance(a, np.ndarray):
                a.flags.writeable = False
        return arrays


def spatial_inertia(mass: float, lever: np.ndarray, inertia_com: np.ndarray) -> np.ndarray:
    """``[[m I, −m [c]×], [m [c]×, I_c − m [c]×²]]`` about the joint origin (Pinocchio's)."""
    cx = np.array([[0.0, -lever[2], lever[1]], [lever[2], 0.0, -lever[0]],
                   [-lever[1], lever[0], 0.0]])
    out = np.zeros((6, 6))
    out[:3, :3] = mass * np.eye(3)
    out[:3, 3:] = -mass * cx
    out[3:, :3] = mass * cx
    out[3:, 3:] = inertia_com - mass * cx @ cx
    return out



class _Work(NamedTuple):
    """Scratch arrays of the forward dynamics (allocated once per call of a kernel)."""

    X: np.ndarray  # motion transform parent -> joint, [[Rᵀ, −Rᵀ[p]×], [0, Rᵀ]] (nj, 6, 6)
    oR: np.ndarray  # oMi rotation (nj, 3, 3)
    op: np.ndarray  # oMi translation (nj, 3)
    vel: np.ndarray  # spatial velocity, local (nj, 6)
    acc: np.ndarray  # velocity-product, then spatial acceleration; acc[0] = −g (nj, 6)
    pA: np.ndarray  # articulated bias force (nj, 6)
    Ia: np.ndarray  # articulated inertia (nj, 6, 6)
    U: np.ndarray  # Ia S (nj, 6)
    Dinv: np.ndarray  # 1 / (Sᵀ Ia S + armature) (nj,)
    u: np.ndarray  # τ − Sᵀ pA (nj,)
    mat: np.ndarray  # 6×6 scratch (3, 6, 6)
    vec: np.ndarray  # 6-vector scratch (4, 6)
    ee: np.ndarray  # EE world position, then world linear velocity (2, 3)
    wrench: np.ndarray  # external wrench at the EE, LOCAL_WORLD_ALIGNED (6,)


def new_work(nj: int) -> _Work:
    """Scratch arrays for a tree of ``nj`` joints."""
    return _Work(np.zeros((nj, 6, 6)), np.zeros((nj, 3, 3)), np.zeros((nj, 3)),
                 np.zeros((nj, 6)), np.zeros((nj, 6)), np.zeros((nj, 6)), np.zeros((nj, 6, 6)),
                 np.zeros((nj, 6)), np.zeros(nj), np.zeros(nj), np.zeros((3, 6, 6)),
                 np.zeros((4, 6)), np.zeros((2, 3)), np.zeros(6))


def _kinematics(m: ChainModel, q: np.ndarray, v: np.ndarray, w: _Work) -> None:
    """ABA pass 1: placements, velocities, velocity-product accelerations, bias forces."""
    for r in range(3):
        w.op[0, r] = 0.0
        for c in range(3):
            w.oR[0, r, c] = 1.0 if r == c else 0.0
    for r in range(6):
        w.vel[0, r] = 0.0
    R, rj, p, sv, iv = w.mat[0], w.mat[1], w.vec[0], w.vec[1], w.vec[2]
    for i in range(1, m.parents.shape[0]):
        par, k = m.parents[i], m.idx_v[i]
        # liMi = jointPlacement · M_joint(q): rotation R, translation p
        if m.prismatic[i]:
            for r in range(3):
                for c in range(3):
                    R[r, c] = m.rotation[i, r, c]
                p[r] = m.translation[i, r] + (m.rotation[i, r, 0] * m.axis[i, 0]
                                              + m.rotation[i, r, 1] * m.axis[i, 1]
                                              + m.rotation[i, r, 2] * m.axis[i, 2]) * q[k]
        else:  # Rodrigues: cos I + sin [a]× + (1 − cos) a aᵀ
            s, co = math.sin(q[k]), math.cos(q[k])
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
                    R[r, c] = (m.rotation[i, r, 0] * rj[0, c] + m.rotation[i, r, 1] * rj[1, c]
                               + m.rotation[i, r, 2] * rj[2, c])
                p[r] = m.translation[i, r]
        for r in range(3):
            for c in range(3):
                w.X[i, r, c] = R[c, r]
                w.X[i, 3 + r, 3 + c] = R[c, r]
                w.X[i, 3 + r, c] = 0.0
            w.X[i, r, 3] = R[2, r] * p[1] - R[1, r] * p[2]
            w.X[i, r, 4] = R[0, r] * p[2] - R[2, r] * p[0]
            w.X[i, r, 5] = R[1, r] * p[0] - R[0, r] * p[1]
        for r in range(3):
            t = w.op[par, r]
            for c in range(3):
                w.oR[i, r, c] = (w.oR[par, r, 0] * R[0, c] + w.oR[par, r, 1] * R[1, c]
                                 + w.oR[par, r, 2] * R[2, c])
                t += w.oR[par, r, c] * p[c]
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


def _ee_state(m: ChainModel, w: _Work) -> None:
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


def _apply_wrench(m: ChainModel, w: _Work) -> None:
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


def _dynamics(m: ChainModel, tau: np.ndarray, w: _Work, qdd: np.ndarray) -> None:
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


def _ee_acceleration(mdl: ChainModel, oR: np.ndarray, op: np.ndarray, acc: np.ndarray,
                     vel: np.ndarray, a: np.ndarray,
                     out: np.ndarray) -> None:
    """World classical acceleration ``[p̈; ω̇]`` of the frame after a forward-dynamics pass.

    ``acc`` (the ABA's ``work.acc``) then holds the spatial accelerations plus the transported
    ``−g`` of the root (the ABA's gravity trick); adding ``X_{0→j} g`` back gives Pinocchio's
    ``data.a``, and the classical acceleration of the frame origin ``p_f`` is
    ``a + α × p_f + ω × (v + ω × p_f)``. ``a`` is scratch.
    """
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




# ------------------------------------------------------------------- the engine interface
class ChainEngine(NamedTuple):
    """The compiled plant engine: model arrays, scratch and the frame's fixed rotation.

    Attributes:
        model: the chain's arrays.
        work: scratch of the ABA.
        ee_rotation: rotation of the end-effector frame in its parent joint's frame ``(3, 3)``.
        chain: 1 for the joints that move the end effector, ``(nj,)``.
        a6: 6-vector scratch.
    """

    model: ChainModel
    work: _Work
    ee_rotation: np.ndarray
    chain: np.ndarray
    a6: np.ndarray


def chain_kinematics(eng: ChainEngine, q: np.ndarray, v: np.ndarray, p: np.ndarray,
                     R: np.ndarray, vel: np.ndarray) -> None:
    """ABA pass 1 at ``(q, v)``; the frame's world position, rotation and velocity ``[v; ω]``."""
    m, w = eng.model, eng.work
    _kinematics(m, q, v, w)
    _ee_state(m, w)
    j = m.ee_joint
    for r in range(3):
        p[r] = w.ee[0, r]
        vel[r] = w.ee[1, r]
        for c in range(3):  # world rotation of the frame: oR_joint · R_frame
            R[r, c] = (w.oR[j, r, 0] * eng.ee_rotation[0, c] + w.oR[j, r, 1] * eng.ee_rotation[1, c]
                       + w.oR[j, r, 2] * eng.ee_rotation[2, c])
        vel[3 + r] = (w.oR[j, r, 0] * w.vel[j, 3] + w.oR[j, r, 1] * w.vel[j, 4]
                      + w.oR[j, r, 2] * w.vel[j, 5])


def chain_forward_dynamics(eng: ChainEngine, tau: np.ndarray, wrench: np.ndarray,
                           qdd: np.ndarray) -> None:
    """ABA passes 2–3 after :func:`chain_kinematics`: ``q̈`` under ``τ + Jᵀ wrench``."""
    w = eng.work
    for r in range(6):
        w.wrench[r] = wrench[r]
    _apply_wrench(eng.model, w)
    _dynamics(eng.model, tau, w, qdd)


def chain_frame_acceleration(eng: ChainEngine, qdd: np.ndarray, out: np.ndarray) -> None:
    """The frame's classical acceleration ``[p̈; ω̇]`` (world) after the forward dynamics."""
    w = eng.work
    _ee_acceleration(eng.model, w.oR, w.op, w.acc, w.vel, eng.a6, out)


def chain_frame_jacobian(eng: ChainEngine, J6: np.ndarray) -> None:
    """The frame's ``LOCAL_WORLD_ALIGNED`` Jacobian ``(6, nv)`` after :func:`chain_kinematics`."""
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


def chain_integrate(eng: ChainEngine, q: np.ndarray, dq: np.ndarray, out: np.ndarray) -> None:
    """``out = q ⊕ dq = q + dq`` (1-DoF joints)."""
    for k in range(q.shape[0]):
        out[k] = q[k] + dq[k]


def chain_sizes(nj: int, nv: int) -> tuple[int, int]:
    """Lengths of the float and integer buffers of :func:`chain_engine`."""
    return 51 * nj + nv + 18 + 110 * nj + 144 + 6, 4 * nj + 1


def chain_engine(EW: np.ndarray, EI: np.ndarray) -> ChainEngine:
    """The engine's views of its packed buffers (written by :func:`pack_chain`; borrowed)."""
    nj = EI.shape[0] // 4
    nv = EW.shape[0] - (51 * nj + 18 + 110 * nj + 144 + 6)
    parents, prismatic = block(EI, 0, (nj,)), block(EI, nj, (nj,))
    idx_v, chain = block(EI, 2 * nj, (nj,)), block(EI, 3 * nj, (nj,))
    axis, rotation = block(EW, 0, (nj, 3)), block(EW, 3 * nj, (nj, 3, 3))
    translation, inertia = block(EW, 12 * nj, (nj, 3)), block(EW, 15 * nj, (nj, 6, 6))
    o = 51 * nj
    armature, gravity = block(EW, o, (nv,)), block(EW, o + nv, (6,))
    ee_translation, ee_rotation = block(EW, o + nv + 6, (3,)), block(EW, o + nv + 9, (3, 3))
    o += nv + 18
    model = ChainModel(parents, prismatic, idx_v, axis, rotation, translation, inertia,
                       armature, gravity, EI[4 * nj], ee_translation)
    work = _Work(
        block(EW, o, (nj, 6, 6)), block(EW, o + 36 * nj, (nj, 3, 3)),
        block(EW, o + 45 * nj, (nj, 3)), block(EW, o + 48 * nj, (nj, 6)),
        block(EW, o + 54 * nj, (nj, 6)), block(EW, o + 60 * nj, (nj, 6)),
        block(EW, o + 66 * nj, (nj, 6, 6)), block(EW, o + 102 * nj, (nj, 6)),
        block(EW, o + 108 * nj, (nj,)), block(EW, o + 109 * nj, (nj,)),
        block(EW, o + 110 * nj, (3, 6, 6)), block(EW, o + 110 * nj + 108, (4, 6)),
        block(EW, o + 110 * nj + 132, (2, 3)), block(EW, o + 110 * nj + 138, (6,)),
    )
    o += 110 * nj + 144
    return ChainEngine(model, work, ee_rotation, chain, block(EW, o, (6,)))


def open_chain(engine: int, EW: np.ndarray, EI: np.ndarray) -> ChainEngine:
    """The compiled ``open_engine``: the chain of the packed buffers (``engine`` is unused)."""
    return chain_engine(EW, EI)


def pack_chain(model: ChainModel, ee_rotation: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The float and integer buffers that :func:`chain_engine` reads (Python side)."""
    nj, nv = model.parents.shape[0], model.armature.shape[0]
    chain = np.zeros(nj, dtype=np.int64)
    j = model.ee_joint
    while j > 0:
        chain[j], j = 1, model.parents[j]
    EI = np.concatenate([model.parents, model.prismatic, model.idx_v, chain,
                         [model.ee_joint]]).astype(np.int64)
    nf, _ = chain_sizes(nj, nv)
    EW = np.zeros(nf)
    head = np.concatenate([model.axis.ravel(), model.rotation.ravel(), model.translation.ravel(),
                           model.inertia.ravel(), model.armature, model.gravity,
                           model.ee_translation, np.asarray(ee_rotation, float).ravel()])
    EW[: head.size] = head
    return EW, EI
