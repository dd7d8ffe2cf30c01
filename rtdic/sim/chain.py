"""The compiled plant's data: a chain's arrays, the ABA's scratch, and their packed layout.

A :class:`ChainModel` holds the arrays of a fixed-base tree of 1-DoF joints (revolute,
continuous, prismatic); :func:`pack_chain` writes it (with the scratch :class:`Work`) into one
float and one integer buffer, and :func:`chain_engine` cuts them back into views (borrowed, no
reference counts). Compiled code passes the two buffers as a :class:`ChainHandle`: passing two
arrays to a compiled call is far cheaper than passing the tuples of ~30 views.

The configuration layout (:func:`joint_layout`) says where each velocity coordinate sits in
``q``: a coordinate of its own, or the ``(cos θ, sin θ)`` pair of a continuous joint
(Pinocchio's ``JointModelRUBX/Y/Z`` and ``RevoluteUnboundedUnaligned``: ``nq = 2``, ``nv = 1``).
:func:`joint_integrate` (``q ⊕ v``) and :func:`joint_difference` (``q1 ⊖ q0``) read it: the
twins of ``pinocchio.integrate`` and ``pinocchio.difference``, data-driven (one compiled
signature for every robot).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

from rtdic.errors import RtdicError
from rtdic.views import block

KERNEL_SOURCE = True  # rtdic.jit compiles this module's functions from this one source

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
#: Continuous (unbounded revolute) joints, ``q = (cos θ, sin θ)``, and their fixed axis
#: (``None``: the joint's own, read from its motion subspace).
CONTINUOUS_JOINTS = {
    "JointModelRUBX": (1.0, 0.0, 0.0),
    "JointModelRUBY": (0.0, 1.0, 0.0),
    "JointModelRUBZ": (0.0, 0.0, 1.0),
    "JointModelRevoluteUnboundedUnaligned": None,
}
#: What the compiled chain models (for messages).
MODELLED = ("revolute (RX/RY/RZ, RevoluteUnaligned), continuous (RUBX/RUBY/RUBZ, "
            "RevoluteUnboundedUnaligned) and prismatic (PX/PY/PZ, PrismaticUnaligned) joints")

#: How a velocity coordinate sits in ``q`` (row 0 of :func:`joint_layout`): a coordinate of its
#: own (every joint with ``nq == nv``), the ``(cos, sin)`` pair of a continuous joint, or a
#: joint the layout does not model (spherical, planar, free flyer: ``q1 ⊖ q0`` is NaN there).
PLAIN, CIRCLE, OTHER = 0, 1, 2

#: Inlined by the compiled backend into the engine functions (see rtdic.jit.compile): the
#: views a function does not use then cost nothing.
INLINE = ("chain_engine",)


class ChainModel(NamedTuple):
    """Arrays of a fixed-base tree of 1-DoF joints (index 0 is the universe, unused).

    A continuous joint is a revolute one whose angle is given as ``(cos θ, sin θ)`` in ``q``
    (``dofs``).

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
        dofs: the configuration layout, ``(2, nv)`` (:func:`joint_layout`).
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
    dofs: np.ndarray

    @classmethod
    def from_robot(cls, robot: Robot) -> ChainModel:
        """Extract the arrays from ``robot.model`` and its end-effector frame.

        Raises:
            RtdicError: if a joint is not a revolute, continuous or prismatic joint.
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
            elif kind in CONTINUOUS_JOINTS:
                fixed = CONTINUOUS_JOINTS[kind]
                if fixed is not None:
                    axis[i] = fixed
                else:  # (the bindings give no axis: the motion subspace is [0; axis])
                    jd = joint.createData()
                    joint.calc(jd, np.array([1.0, 0.0]))
                    axis[i] = np.asarray(jd.S, dtype=float).reshape(6)[3:]
            else:
                raise RtdicError(
                    f"{robot.name}: joint {model.names[i]!r} is a {kind} (nq = {joint.nq}, "
                    f"nv = {joint.nv}), not modelled by the compiled chain (it models {MODELLED})"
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
            dofs=joint_layout(model),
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


def joint_layout(model: Any) -> np.ndarray:
    """The configuration layout of a Pinocchio model, ``(2, nv)``.

    Row 0: each velocity coordinate's kind (:data:`PLAIN`, :data:`CIRCLE`, :data:`OTHER`);
    row 1: the index of its (first) configuration coordinate in ``q``.
    """
    out = np.zeros((2, model.nv), dtype=np.int64)
    for joint in list(model.joints)[1:]:
        plain, circle = joint.nq == joint.nv, joint.shortname() in CONTINUOUS_JOINTS
        for r in range(joint.nv):
            out[0, joint.idx_v + r] = PLAIN if plain else CIRCLE if circle else OTHER
            out[1, joint.idx_v + r] = joint.idx_q + r
    return out


def joint_integrate(dofs: np.ndarray, q: np.ndarray, dq: np.ndarray, out: np.ndarray) -> None:
    """``out = q ⊕ dq`` (``pinocchio.integrate``; ``out`` may be ``q``).

    ``q + dq`` coordinate-wise; a continuous joint's ``(c, s)`` rotated by the angle ``dq``
    and renormalised to first order, ``× (3 − (c² + s²)) / 2``, as Pinocchio's SO(2) does.
    """
    for k in range(dofs.shape[1]):
        a = dofs[1, k]
        if dofs[0, k] == CIRCLE:
            ca, sa = q[a], q[a + 1]
            sw, cw = math.sin(dq[k]), math.cos(dq[k])
            c, s = cw * ca - sw * sa, sw * ca + cw * sa
            f = (3.0 - (c * c + s * s)) / 2.0
            out[a], out[a + 1] = c * f, s * f
        elif dofs[0, k] == PLAIN:
            out[a] = q[a] + dq[k]
        else:
            out[a] = math.nan


def joint_difference(dofs: np.ndarray, q0: np.ndarray, q1: np.ndarray, out: np.ndarray) -> None:
    """``out = q1 ⊖ q0`` (``pinocchio.difference``), in the tangent space ``(nv,)``.

    ``q1 − q0`` coordinate-wise; for a continuous joint the angle of the relative rotation
    ``R0ᵀ R1`` (:func:`circle_log`); NaN for a joint of kind :data:`OTHER`.
    """
    for k in range(dofs.shape[1]):
        a = dofs[1, k]
        if dofs[0, k] == CIRCLE:
            out[k] = circle_log(q0[a] * q1[a] + q0[a + 1] * q1[a + 1],
                                q0[a] * q1[a + 1] - q0[a + 1] * q1[a])
        elif dofs[0, k] == PLAIN:
            out[k] = q1[a] - q0[a]
        else:
            out[k] = math.nan


def circle_log(c: float, s: float) -> float:
    """The angle of ``[[c, −s], [s, c]]`` in ``[−π, π]``, as Pinocchio's ``SO(2)::log``.

    Its branches: ``asin(s)`` near the identity (``2c > 2 − 10⁻²``), ``± acos(c)`` by the sign
    of ``s`` elsewhere, clamped where round-off leaves ``|c| > 1``.
    """
    tr = c + c
    if tr > 2.0:
        return 0.0
    if tr < -2.0:
        return math.pi if s >= 0.0 else -math.pi
    if tr > 2.0 - 1e-2:
        return math.asin(s)
    return math.acos(c) if s >= 0.0 else -math.acos(c)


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
    return 51 * nj + nv + 18 + 110 * nj + 144 + 6, 4 * nj + 3 + 2 * nv


def chain_engine(EW: np.ndarray, EI: np.ndarray) -> ChainEngine:
    """The engine's views of its packed buffers (written by :func:`pack_chain`; borrowed).

    ``EI``: ``nj, nv``, parents, prismatic, ``idx_v``, chain (each ``(nj,)``), the EE joint,
    the configuration layout ``(2, nv)``.
    """
    nj, nv = EI[0], EI[1]
    parents, prismatic = block(EI, 2, (nj,)), block(EI, 2 + nj, (nj,))
    idx_v, chain = block(EI, 2 + 2 * nj, (nj,)), block(EI, 2 + 3 * nj, (nj,))
    axis, rotation = block(EW, 0, (nj, 3)), block(EW, 3 * nj, (nj, 3, 3))
    translation, inertia = block(EW, 12 * nj, (nj, 3)), block(EW, 15 * nj, (nj, 6, 6))
    o = 51 * nj
    armature, gravity = block(EW, o, (nv,)), block(EW, o + nv, (6,))
    ee_translation, ee_rotation = block(EW, o + nv + 6, (3,)), block(EW, o + nv + 9, (3, 3))
    o += nv + 18
    model = ChainModel(parents, prismatic, idx_v, axis, rotation, translation, inertia,
                       armature, gravity, EI[2 + 4 * nj], ee_translation,
                       block(EI, 3 + 4 * nj, (2, nv)))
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
    EI = np.concatenate([[nj, nv], model.parents, model.prismatic, model.idx_v, chain,
                         [model.ee_joint], model.dofs.ravel()]).astype(np.int64)
    nf, _ = chain_sizes(nj, nv)
    EW = np.zeros(nf)
    head = np.concatenate([model.axis.ravel(), model.rotation.ravel(), model.translation.ravel(),
                           model.inertia.ravel(), model.armature, model.gravity,
                           model.ee_translation, np.asarray(ee_rotation, float).ravel()])
    EW[: head.size] = head
    return EW, EI
