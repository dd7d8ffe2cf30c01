"""The compiled plant's data: a chain's arrays, the ABA's scratch, and their packed layout.

A :class:`ChainModel` holds the arrays of a fixed-base tree of 1-DoF joints; :func:`pack_chain`
writes it (with the scratch :class:`Work`) into one float and one integer buffer, and
:func:`chain_engine` cuts them back into views (borrowed, no reference counts). Compiled code
passes the two buffers as a :class:`ChainHandle`: passing two arrays to a compiled call is far
cheaper than passing the tuples of ~30 views.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, NamedTuple

import numpy as np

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


#: Inlined by the compiled backend into the engine functions (see rtdic.jit.compile): the
#: views a function does not use then cost nothing.
INLINE = ("chain_engine",)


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
class Work(NamedTuple):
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


def new_work(nj: int) -> Work:
    """Scratch arrays for a tree of ``nj`` joints."""
    return Work(np.zeros((nj, 6, 6)), np.zeros((nj, 3, 3)), np.zeros((nj, 3)),
                 np.zeros((nj, 6)), np.zeros((nj, 6)), np.zeros((nj, 6)), np.zeros((nj, 6, 6)),
                 np.zeros((nj, 6)), np.zeros(nj), np.zeros(nj), np.zeros((3, 6, 6)),
                 np.zeros((4, 6)), np.zeros((2, 3)), np.zeros(6))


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


class ChainHandle(NamedTuple):
    """What the compiled loop passes around as its engine: the two packed buffers.

    Each engine function opens the views itself (:func:`chain_engine`, a few nanoseconds):
    a compiled call passing two arrays is far cheaper than one passing the tuple of ~30 views.
    """

    EW: np.ndarray
    EI: np.ndarray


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
