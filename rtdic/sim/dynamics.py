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

from typing import (
    TYPE_CHECKING,
    NamedTuple,  # noqa: I001
)

import numpy as np

from rtdic.errors import RtdicError
from rtdic.jit.borrow import block
from rtdic.sim.aba import (
    Work,
    apply_wrench,
    dynamics_passes,
    ee_acceleration,
    ee_state,
    kinematics_pass,
)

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
    work: Work
    ee_rotation: np.ndarray
    chain: np.ndarray
    a6: np.ndarray


def chain_kinematics(eng: ChainEngine, q: np.ndarray, v: np.ndarray, p: np.ndarray,
                     R: np.ndarray, vel: np.ndarray) -> None:
    """ABA pass 1 at ``(q, v)``; the frame's world position, rotation and velocity ``[v; ω]``."""
    m, w = eng.model, eng.work
    kinematics_pass(m, q, v, w)
    ee_state(m, w)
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
    apply_wrench(eng.model, w)
    dynamics_passes(eng.model, tau, w, qdd)


def chain_frame_acceleration(eng: ChainEngine, qdd: np.ndarray, out: np.ndarray) -> None:
    """The frame's classical acceleration ``[p̈; ω̇]`` (world) after the forward dynamics."""
    w = eng.work
    ee_acceleration(eng.model, w.oR, w.op, w.acc, w.vel, eng.a6, out)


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
    work = Work(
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
