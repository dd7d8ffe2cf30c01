"""A compiled plant step: numba forward dynamics, contact and integrators for simple arms.

:meth:`rtdic.simulation.Plant.advance` calls Pinocchio from Python at every integrator stage,
which costs tens of microseconds of interpreter overhead per stage. This module does the same
computation in one compiled call per control interval, for fixed-base kinematic trees whose
joints are all 1-DoF revolute or prismatic (``nq == nv``, so ``integrate(q, dq) = q + dq``):

* :func:`aba_ext` — Featherstone's articulated-body algorithm in Pinocchio's conventions
  (spatial vectors ``[linear; angular]`` in each joint's local frame, armature included) with
  an external wrench at the end-effector frame, given ``LOCAL_WORLD_ALIGNED`` (world axes, at
  the frame origin). It also returns the frame's world position and linear velocity, which the
  wall force needs at every stage.
* contact forces matching :meth:`SpringWall.force_from <rtdic.environment.SpringWall.force_from>`,
  :meth:`PlaneWall.force_from <rtdic.environment.PlaneWall.force_from>` and
  :class:`~rtdic.environment.NoContact`, on the task's position axes.
* :func:`fast_advance` — the RK4 / semi-implicit Euler / Euler steps of ``Plant.advance``, with
  the same stage times (grid indices ``j, j+1, j+1, j+2`` of the half-step samples).

:class:`FastPlant` bundles the three for :class:`~rtdic.simulation.Plant`; the Python path
stays the reference implementation, and :meth:`FastPlant.maybe` returns ``None`` (the caller
falls back to it) for anything this module does not model.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np
from numba import njit

from rtdic.borrow import borrowed
from rtdic.environment import Environment, NoContact, PlaneWall, SpringWall
from rtdic.errors import RtdicError
from rtdic.robot import Robot
from rtdic.task_space import TaskSpace

if TYPE_CHECKING:
    from rtdic.simulation import Exogenous

#: Pinocchio joint short names handled here, with their joint type and fixed axis.
_ALIGNED_JOINTS = {
    "JointModelRX": (0, (1.0, 0.0, 0.0)),
    "JointModelRY": (0, (0.0, 1.0, 0.0)),
    "JointModelRZ": (0, (0.0, 0.0, 1.0)),
    "JointModelPX": (1, (1.0, 0.0, 0.0)),
    "JointModelPY": (1, (0.0, 1.0, 0.0)),
    "JointModelPZ": (1, (0.0, 0.0, 1.0)),
}
_UNALIGNED_JOINTS = {"JointModelRevoluteUnaligned": 0, "JointModelPrismaticUnaligned": 1}

#: Integrator codes of :func:`fast_advance`.
INTEGRATOR_CODES = {"rk4": 0, "semi_implicit_euler": 1, "euler": 2}

_NO_CONTACT, _SPRING_WALL, _PLANE_WALL = 0, 1, 2


class FastPlantModel(NamedTuple):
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
    def from_robot(cls, robot: Robot) -> FastPlantModel:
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
            if kind in _ALIGNED_JOINTS:
                prismatic[i], axis[i] = _ALIGNED_JOINTS[kind][0], _ALIGNED_JOINTS[kind][1]
            elif kind in _UNALIGNED_JOINTS:
                prismatic[i] = _UNALIGNED_JOINTS[kind]
                axis[i] = np.asarray(joint.extract().axis, dtype=float)
            else:
                raise RtdicError(
                    f"{robot.name}: joint {model.names[i]!r} is a {kind} (nq = {joint.nq}, "
                    f"nv = {joint.nv}); the fast plant handles only 1-DoF revolute or prismatic "
                    f"joints (RX/RY/RZ, RevoluteUnaligned, PX/PY/PZ, PrismaticUnaligned)"
                )
        inertia = np.zeros((nj, 6, 6))
        for i in range(1, nj):
            inertia[i] = _spatial_inertia(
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


class ContactParams(NamedTuple):
    """A contact model in arrays, on the task's position axes (``p`` of them).

    Attributes:
        kind: 0 no contact, 1 spring wall, 2 plane wall.
        axes: world axis (0, 1, 2) of each task position coordinate, ``(p,)``.
        orientation: whether the task has three orientation rows after the position rows.
        stiffness: spring wall ``K_e`` per axis [N/m], ``(p,)``.
        damping: spring wall ``D_e`` per axis [N·s/m], ``(p,)``.
        direction: spring wall side per axis (+1: the wall fills ``x > x_e``), ``(p,)``.
        damped: whether any spring wall damping is non-zero.
        unilateral: push only when penetrated (both wall types).
        normal: plane wall outward unit normal in task-axis order, ``(3,)``.
        plane_stiffness: plane wall normal stiffness [N/m].
        plane_damping: plane wall normal damping [N·s/m].
    """

    kind: int
    axes: np.ndarray
    orientation: bool
    stiffness: np.ndarray
    damping: np.ndarray
    direction: np.ndarray
    damped: bool
    unilateral: bool
    normal: np.ndarray
    plane_stiffness: float
    plane_damping: float


def environment_params(env: Environment, task: TaskSpace) -> ContactParams:
    """The parameters of ``env`` for the compiled contact model, read once.

    Only the exact classes :class:`NoContact`, :class:`SpringWall` and :class:`PlaneWall` are
    accepted: a subclass may override ``force_from``.

    Raises:
        RtdicError: for another environment type or one whose size differs from the task's
            position axes, so that the caller can fall back to the Python plant.
    """
    p = task.n_position
    zeros = np.zeros(p)
    common: dict[str, Any] = {
        "axes": np.array(task.axes, dtype=np.int64), "orientation": task.orientation
    }
    if type(env) is NoContact:
        return ContactParams(_NO_CONTACT, stiffness=zeros, damping=zeros, direction=zeros,
                             damped=False, unilateral=False, normal=np.zeros(3),
                             plane_stiffness=0.0, plane_damping=0.0, **common)
    if type(env) is SpringWall:
        if env.dim != p:
            raise RtdicError(f"a spring wall over {env.dim} axes on a task with {p} position axes")
        damping = np.array(env.damping, dtype=float)
        return ContactParams(_SPRING_WALL, stiffness=np.array(env.stiffness, dtype=float),
                             damping=damping, direction=np.array(env.direction, dtype=float),
                             damped=bool(np.any(damping > 0)), unilateral=bool(env.unilateral),
                             normal=np.zeros(3), plane_stiffness=0.0, plane_damping=0.0,
                             **common)
    if type(env) is PlaneWall:
        if p != 3:
            raise RtdicError(f"a plane wall needs 3 task position axes, the task has {p}")
        return ContactParams(_PLANE_WALL, stiffness=zeros, damping=zeros, direction=zeros,
                             damped=False, unilateral=bool(env.unilateral),
                             normal=np.array(env.normal, dtype=float),
                             plane_stiffness=float(env.stiffness),
                             plane_damping=float(env.damping), **common)
    raise RtdicError(f"the fast plant has no model of environment {type(env).__name__}")


def _spatial_inertia(mass: float, lever: np.ndarray, inertia_com: np.ndarray) -> np.ndarray:
    """``[[m I, −m [c]×], [m [c]×, I_c − m [c]×²]]`` about the joint origin (Pinocchio's)."""
    cx = np.array([[0.0, -lever[2], lever[1]], [lever[2], 0.0, -lever[0]],
                   [-lever[1], lever[0], 0.0]])
    out = np.zeros((6, 6))
    out[:3, :3] = mass * np.eye(3)
    out[:3, 3:] = -mass * cx
    out[3:, :3] = mass * cx
    out[3:, 3:] = inertia_com - mass * cx @ cx
    return out


# ---------------------------------------------------------------------------- compiled kernels
# Explicit scalar loops throughout (numba compiles slice assignments slowly), indexing the
# per-joint arrays directly (``w.X[i, r, c]``) rather than through per-joint views
# (``X = w.X[i]``): numba keeps a reference-count update for most views created in a loop,
# which cost several times the arithmetic of a small arm's ABA. The helpers are inlined into
# the one stage function that every kernel shares (one compilation).
_JIT = {"cache": True, "error_model": "numpy"}  # numpy: 1/0 gives inf, as in Pinocchio
_INLINE = {**_JIT, "inline": "always"}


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


@njit(**_INLINE)
def _work(nj: int) -> _Work:
    """Allocate the scratch arrays for a tree of ``nj`` joints."""
    return _Work(np.zeros((nj, 6, 6)), np.zeros((nj, 3, 3)), np.zeros((nj, 3)),
                 np.zeros((nj, 6)), np.zeros((nj, 6)), np.zeros((nj, 6)), np.zeros((nj, 6, 6)),
                 np.zeros((nj, 6)), np.zeros(nj), np.zeros(nj), np.zeros((3, 6, 6)),
                 np.zeros((4, 6)), np.zeros((2, 3)), np.zeros(6))


@njit(**_INLINE)
def _kinematics(m: FastPlantModel, q: np.ndarray, v: np.ndarray, w: _Work) -> None:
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


@njit(**_INLINE)
def _ee_state(m: FastPlantModel, w: _Work) -> None:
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


@njit(**_INLINE)
def _apply_wrench(m: FastPlantModel, w: _Work) -> None:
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


@njit(**_INLINE)
def _dynamics(m: FastPlantModel, tau: np.ndarray, w: _Work, qdd: np.ndarray) -> None:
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


@njit(**_INLINE)
def _contact_wrench(
    c: ContactParams, ee: np.ndarray, xe: np.ndarray, xe_dot: np.ndarray, d: np.ndarray, j: int,
    out: np.ndarray,
) -> None:
    """``out = F − d`` in world axes at the EE, ``F`` the wall force on the position axes.

    ``xe``, ``xe_dot`` and ``d`` are grids (a row per sample time); row ``j`` is used.
    """
    npos = c.axes.shape[0]
    for r in range(6):
        out[r] = 0.0
    if c.kind == _SPRING_WALL:
        for k in range(npos):
            x, xdot = ee[0, c.axes[k]], ee[1, c.axes[k]]
            gap = xe[j, k] - x
            f = c.stiffness[k] * gap
            if c.damped:
                f -= c.damping[k] * (xdot - xe_dot[j, k])
            if c.unilateral and not (c.direction[k] * gap < 0.0 and c.direction[k] * f < 0.0):
                f = 0.0  # a unilateral wall pushes only where penetrated, never pulls
            out[c.axes[k]] = f
    elif c.kind == _PLANE_WALL:
        depth = rate = 0.0
        for k in range(npos):
            depth += c.normal[k] * (xe[j, k] - ee[0, c.axes[k]])
            rate += c.normal[k] * (xe_dot[j, k] - ee[1, c.axes[k]])
        mag = c.plane_stiffness * depth + c.plane_damping * rate
        if c.unilateral:
            mag = max(mag, 0.0) if depth > 0.0 else 0.0
        for k in range(npos):
            out[c.axes[k]] = mag * c.normal[k]
    for k in range(npos):
        out[c.axes[k]] -= d[j, k]
    if c.orientation:
        for r in range(3):
            out[3 + r] = -d[j, npos + r]


@njit(**_INLINE)
def stage_body(
    m: FastPlantModel, c: ContactParams, q: np.ndarray, v: np.ndarray, tau: np.ndarray,
    xe: np.ndarray, xe_dot: np.ndarray, d: np.ndarray, j: int, w: _Work, qdd: np.ndarray,
) -> None:
    """``q̈`` under ``τ + J_taskᵀ(F_e − d)`` into ``qdd``, the grids' row ``j`` (inlined).

    Each kernel calls it from one place (a loop over the integrator stages): every inlined copy
    costs numba several seconds of compile time, a call instead ~0.3 µs per stage.
    """
    _kinematics(m, q, v, w)
    _ee_state(m, w)
    _contact_wrench(c, w.ee, xe, xe_dot, d, j, w.wrench)
    _apply_wrench(m, w)
    _dynamics(m, tau, w, qdd)


@njit(**_INLINE)
def rk_stage_state(
    stage: int, dt: float, q: np.ndarray, v: np.ndarray, s: np.ndarray
) -> tuple[np.ndarray, np.ndarray, int]:
    """The state at which RK4 stage ``stage`` (0–3) is evaluated, and its half-step offset.

    ``s`` holds ``q2, v2, q3, v3, q4, v4, a1, a2, a3, a4`` in its rows; stages 1–3 are
    written there from the previous stages' accelerations.
    """
    nv = q.shape[0]
    if stage == 0:
        return q, v, 0
    h = 0.5 * dt if stage < 3 else dt
    qp, vp = (v, s[6]) if stage == 1 else ((s[1], s[7]) if stage == 2 else (s[3], s[8]))
    qs, vs = s[2 * stage - 2], s[2 * stage - 1]
    for k in range(nv):
        qs[k], vs[k] = q[k] + h * qp[k], v[k] + h * vp[k]
    return qs, vs, 1 if stage < 3 else 2


@njit(**_INLINE)
def integrate_step(
    integrator: int, dt: float, q: np.ndarray, v: np.ndarray, s: np.ndarray
) -> None:
    """Combine the stage accelerations ``s[6:]`` into the new ``(q, v)``, in place."""
    nv = q.shape[0]
    if integrator == 0:  # RK4
        h6 = dt / 6.0
        v2, v3, v4, a1, a2, a3, a4 = s[1], s[3], s[5], s[6], s[7], s[8], s[9]
        for k in range(nv):
            q[k] = q[k] + h6 * (v[k] + 2.0 * v2[k] + 2.0 * v3[k] + v4[k])
            v[k] = v[k] + h6 * (a1[k] + 2.0 * a2[k] + 2.0 * a3[k] + a4[k])
    elif integrator == 1:  # semi-implicit Euler
        for k in range(nv):
            v[k] = v[k] + dt * s[6, k]
            q[k] = q[k] + dt * v[k]
    else:  # explicit Euler
        for k in range(nv):
            q[k], v[k] = q[k] + dt * v[k], v[k] + dt * s[6, k]


@njit(**_JIT)
def kinematics_body(m: FastPlantModel, q: np.ndarray, v: np.ndarray, w: _Work) -> None:
    """ABA pass 1 and the end-effector state (``w.ee``) only: the measurement of a sample."""
    _kinematics(m, q, v, w)
    _ee_state(m, w)


@njit(**_JIT)
def aba_ext(
    m: FastPlantModel, q: np.ndarray, v: np.ndarray, tau: np.ndarray, wrench: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Forward dynamics with a wrench at the end-effector frame.

    Equals ``pin.aba(model, data, q, v, tau + Jᵀ wrench)`` with ``J`` the frame's
    ``LOCAL_WORLD_ALIGNED`` Jacobian.

    Args:
        m: the model arrays.
        q: joint positions [rad | m], shape ``(nv,)``.
        v: joint velocities [rad/s | m/s], shape ``(nv,)``.
        tau: joint torques [N·m | N], shape ``(nv,)``.
        wrench: ``[force [N]; moment [N·m]]`` on the end effector, world axes, at the frame
            origin, shape ``(6,)``.

    Returns:
        ``(q̈, p_ee, ṗ_ee)``: joint accelerations, the frame's world position [m] and linear
        velocity [m/s].
    """
    # the wrench enters as minus the disturbance of a pose task without contact: F − d = wrench
    zeros = np.zeros(3)
    pose = ContactParams(_NO_CONTACT, np.arange(3), True, zeros, zeros, zeros, False, False,
                         zeros, 0.0, 0.0)
    w = _work(m.parents.shape[0])
    qdd = np.zeros(q.shape[0])
    grid = np.zeros((1, 3))
    stage_body(m, pose, q, v, tau, grid, grid, -wrench.reshape((1, 6)), 0, w, qdd)
    p_ee, v_ee = np.zeros(3), np.zeros(3)
    for r in range(3):
        p_ee[r], v_ee[r] = w.ee[0, r], w.ee[1, r]
    return qdd, p_ee, v_ee


@njit(**_JIT)
def fast_advance(
    m: FastPlantModel, c: ContactParams, q0: np.ndarray, v0: np.ndarray, tau: np.ndarray,
    n: int, dt: float, integrator: int, xe: np.ndarray, xe_dot: np.ndarray, d_x: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """``n`` plant steps of ``dt`` with ``τ`` held, as :meth:`rtdic.simulation.Plant.advance`.

    Args:
        m: the model arrays.
        c: the contact model.
        q0: joint positions at the start [rad | m].
        v0: joint velocities at the start [rad/s | m/s].
        tau: held joint torques [N·m | N].
        n: number of steps.
        dt: step [s].
        integrator: a code of :data:`INTEGRATOR_CODES`.
        xe: wall location on the half-step grid ``t + j dt/2``, ``(2n+1, p)`` [m] (unused
            without contact).
        xe_dot: its velocity [m/s], same shape.
        d_x: task disturbance on the same grid, ``(2n+1, m)`` [N | N·m].

    Returns:
        ``(q, v)`` after the ``n`` steps.
    """
    nv = q0.shape[0]
    w = _work(m.parents.shape[0])
    s = np.zeros((10, nv))  # stage states and accelerations
    q, v = q0.copy(), v0.copy()
    _advance(m, c, q, v, tau, n, dt, integrator, xe, xe_dot, d_x, w, s)
    return q, v


@njit(**_JIT)
def _advance(m, c, q, v, tau, n, dt, integrator, xe, xe_dot, d_x, w,
             s):  # noqa: ANN001, ANN202 - the loop of fast_advance, on borrowed views
    """The steps of :func:`fast_advance`, ``(q, v)`` in place (all arguments borrowed)."""
    m, c, w = borrow_model(m), borrow_contact(c), borrow_work(w)
    q, v, tau, s = borrowed(q), borrowed(v), borrowed(tau), borrowed(s)
    xe, xe_dot, d_x = borrowed(xe), borrowed(xe_dot), borrowed(d_x)
    n_stages = 4 if integrator == 0 else 1
    for i in range(n):
        for stage in range(n_stages):  # one call site: the ABA is inlined once
            qs, vs, half = rk_stage_state(stage, dt, q, v, s)
            stage_body(m, c, qs, vs, tau, xe, xe_dot, d_x, 2 * i + half, w, s[6 + stage])
        integrate_step(integrator, dt, q, v, s)


@njit(**_INLINE)
def borrow_model(m: FastPlantModel) -> FastPlantModel:
    """``m`` with borrowed arrays (:mod:`rtdic.borrow`)."""
    return FastPlantModel(borrowed(m.parents), borrowed(m.prismatic), borrowed(m.idx_v),
                          borrowed(m.axis), borrowed(m.rotation), borrowed(m.translation),
                          borrowed(m.inertia), borrowed(m.armature), borrowed(m.gravity),
                          m.ee_joint, borrowed(m.ee_translation))


@njit(**_INLINE)
def borrow_contact(c: ContactParams) -> ContactParams:
    """``c`` with borrowed arrays."""
    return ContactParams(c.kind, borrowed(c.axes), c.orientation, borrowed(c.stiffness),
                         borrowed(c.damping), borrowed(c.direction), c.damped, c.unilateral,
                         borrowed(c.normal), c.plane_stiffness, c.plane_damping)


@njit(**_INLINE)
def borrow_work(w: _Work) -> _Work:
    """``w`` with borrowed arrays."""
    return _Work(borrowed(w.X), borrowed(w.oR), borrowed(w.op), borrowed(w.vel),
                 borrowed(w.acc), borrowed(w.pA), borrowed(w.Ia), borrowed(w.U),
                 borrowed(w.Dinv), borrowed(w.u), borrowed(w.mat), borrowed(w.vec),
                 borrowed(w.ee), borrowed(w.wrench))


# ------------------------------------------------------------------------------ Python facade
class FastPlant:
    """The compiled plant of one robot and environment (see the module docstring).

    Args:
        model: the robot's arrays.
        contact: the environment's parameters.
    """

    def __init__(self, model: FastPlantModel, contact: ContactParams):
        self.model = model
        self.contact = contact

    @classmethod
    def build(cls, robot: Robot, environment: Environment) -> FastPlant:
        """The compiled plant of ``robot`` in ``environment``, its kernel compiled or loaded.

        Loading the kernel from numba's cache takes a second or more once per process (many
        seconds to compile it the first time); it is paid here so that the first simulation's
        wall time does not include it.

        Raises:
            RtdicError: when the robot has a joint or the environment a type this module
                does not model.
        """
        plant = cls(FastPlantModel.from_robot(robot), environment_params(environment, robot.task))
        nv, p, m = robot.nv, robot.task.n_position, robot.task.dim
        zeros = np.zeros(nv)
        fast_advance(plant.model, plant.contact, zeros, zeros, zeros, 0, 1.0, 0,
                     np.zeros((1, p)), np.zeros((1, p)), np.zeros((1, m)))
        return plant

    @classmethod
    def maybe(cls, robot: Robot, environment: Environment) -> FastPlant | None:
        """Like :meth:`build`, but ``None`` instead of an error (the caller falls back)."""
        try:
            return cls.build(robot, environment)
        except RtdicError:
            return None

    def advance(
        self, q: np.ndarray, v: np.ndarray, tau: np.ndarray, n: int, exo: Exogenous, dt: float,
        integrator: str,
    ) -> tuple[np.ndarray, np.ndarray]:
        """``n`` steps of ``dt`` [s] with ``τ`` held; returns the new ``(q, v)``.

        Args:
            q: joint positions [rad | m].
            v: joint velocities [rad/s | m/s].
            tau: held joint torques [N·m | N].
            n: number of steps.
            exo: wall and disturbance samples on the half-step grid of the interval.
            dt: step [s].
            integrator: a name of :data:`INTEGRATOR_CODES`.
        """
        d_x = np.ascontiguousarray(exo.d_x, dtype=float)
        if exo.xe is None or exo.xe_dot is None:  # no wall: placeholders, never read
            xe = xe_dot = np.zeros((d_x.shape[0], self.contact.axes.shape[0]))
        else:
            xe = np.ascontiguousarray(exo.xe, dtype=float)
            xe_dot = np.ascontiguousarray(exo.xe_dot, dtype=float)
        return fast_advance(
            self.model, self.contact, np.ascontiguousarray(q, dtype=float),
            np.ascontiguousarray(v, dtype=float), np.ascontiguousarray(tau, dtype=float), int(n),
            float(dt), INTEGRATOR_CODES[integrator], xe, xe_dot, d_x,
        )
