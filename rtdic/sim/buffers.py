"""The closed loop's packed buffers, each layout declared once (:class:`~rtdic.views.Layout`).

``W`` (floats: the contact, the loop's parameters, the ideal state and the scratch of the
plant's stages), ``iw`` (integers: the sizes and switches, the tables of ``W``, of ``iw`` itself
and of the fused chunks' scratch, the task axes and rows, the log's layout, the configuration
layout), and the scratch of :mod:`rtdic.sim.fused`. :func:`loop_buffers` allocates them for
given sizes; :func:`loop_views` cuts ``W`` and ``iw`` where their tables say.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from rtdic.sim.contact import ContactParams
from rtdic.views import Layout, block

KERNEL_SOURCE = True  # rtdic.jit compiles this module's functions from this one source

#: Log fields the loop writes, in the order of their offsets in ``iw``.
FIELDS = ("t", "q", "v", "tau", "x", "x_d", "x_ideal", "e", "e_dot", "e_ideal", "xddot", "eta",
          "F_e", "F_e_measured", "d_x", "x_e", "s", "nullspace_drift")
(F_T, F_Q, F_V, F_TAU, F_X, F_XD, F_XID, F_E, F_EDOT, F_EID, F_XDD, F_ETA, F_FE, F_FM, F_DX,
 F_XE, F_S, F_DRIFT) = range(len(FIELDS))

#: Scalar entries at the head of ``iw``.
INT_FIELDS = ("nv", "nq", "m", "npos", "orientation", "kind", "damped", "unilateral",
              "integrator", "n_sub", "n_samples", "redundant", "has_wall", "friction")
(I_NV, I_NQ, I_M, I_NPOS, I_ORIENT, I_KIND, I_DAMPED, I_UNILATERAL, I_INTEGRATOR, I_NSUB,
 I_NSAMPLES, I_REDUNDANT, I_HAS_WALL, I_FRICTION) = range(len(INT_FIELDS))

#: The float buffer ``W`` (``p`` position axes, ``m`` task axes); see :class:`LoopViews`.
LOOP_W = Layout(
    ("stiffness", ("p",)), ("damping", ("p",)), ("direction", ("p",)), ("normal", (3,)),
    ("plane", (2,)), ("scal", (4,)), ("kp", ("m",)), ("kd", ("m",)), ("inv_mm", ("m",)),
    ("R_d", (3, 3)), ("q0", ("nq",)), ("s_int", ("m",)), ("eta_prev", ("m",)), ("e_id", ("m",)),
    ("ed_id", ("m",)), ("q_stage", (3, "nq")), ("v_stage", (3, "nv")), ("a_stage", (4, "nv")),
    ("dq", ("nv",)), ("tmp", (8, "m")), ("p", (3,)), ("R", (3, 3)), ("vel", (6,)),
    ("acc6", (6,)), ("wrench", (6,)), ("scratch", (3, 3)), ("J6", (6, "nv")),
    ("friction", (4, "nv")),
)
(W_STIFFNESS, W_DAMPING, W_DIRECTION, W_NORMAL, W_PLANE, W_SCAL, W_KP, W_KD, W_INV_MM, W_R_D,
 W_Q0, W_S_INT, W_ETA_PREV, W_E_ID, W_ED_ID, W_Q_STAGE, W_V_STAGE, W_A_STAGE, W_DQ, W_TMP, W_P,
 W_R, W_VEL, W_ACC6, W_WRENCH, W_SCRATCH, W_J6, W_FRICTION) = LOOP_W.indices(
    "stiffness", "damping", "direction", "normal", "plane", "scal", "kp", "kd", "inv_mm", "R_d",
    "q0", "s_int", "eta_prev", "e_id", "ed_id", "q_stage", "v_stage", "a_stage", "dq", "tmp", "p",
    "R", "vel", "acc6", "wrench", "scratch", "J6", "friction")

#: The scratch of a fused chunk (:mod:`rtdic.sim.fused`): the controller's frame position,
#: rotation, velocity and Jacobian, the torque, the posture error; for the model-based law
#: the nominal ``M``, ``M⁻¹``, ``C q̇ + g`` and ``J̇ q̇``.
FUSED_SCRATCH = Layout(("p", (3,)), ("R", (3, 3)), ("vel", (6,)), ("J6", (6, "nv")),
                       ("tau", ("nv",)), ("perr", ("nv",)), ("M", ("nv", "nv")),
                       ("Minv", ("nv", "nv")), ("nle", ("nv",)), ("jdv6", (6,)))
(S_P, S_R, S_VEL, S_J6, S_TAU, S_PERR, S_M, S_MINV, S_NLE, S_JDV6) = FUSED_SCRATCH.indices(
    "p", "R", "vel", "J6", "tau", "perr", "M", "Minv", "nle", "jdv6")

N_W, N_S, N_I = len(LOOP_W.fields), len(FUSED_SCRATCH.fields), 8  # N_I: the fields of LOOP_I
#: The integer buffer ``iw``: the scalars, the tables of ``W``, of the fused scratch and of
#: ``iw``, the contact's axes, the task rows, the log layout (offset, −1 if absent, and width of
#: each field in ``LOG``), the configuration layout (:func:`rtdic.sim.chain.joint_layout`).
LOOP_I = Layout(("head", (len(INT_FIELDS),)), ("w_table", (N_W, 3)), ("s_table", (N_S, 3)),
                ("i_table", (N_I, 3)), ("axes", ("p",)), ("rows", ("m",)),
                ("log", (2, len(FIELDS))), ("dofs", (2, "nv")))
I_HEAD, I_W_TABLE, I_S_TABLE, I_I_TABLE, I_AXES, I_ROWS, I_LOG, I_DOFS = LOOP_I.indices(
    "head", "w_table", "s_table", "i_table", "axes", "rows", "log", "dofs")
TABLE_W = len(INT_FIELDS)  # where the tables lie in iw
TABLE_S, TABLE_I = TABLE_W + 3 * N_W, TABLE_W + 3 * (N_W + N_S)

#: Inlined by the compiled backend into their callers (see rtdic.jit.compile).
INLINE = ("loop_views", "log_layout", "log_row", "scratch_views")


class LoopViews(NamedTuple):
    """Named views of ``W`` and ``iw`` (see :func:`loop_views`)."""

    contact: ContactParams
    rows: np.ndarray  # task rows of a 6-row LOCAL_WORLD_ALIGNED vector (m,)
    log: np.ndarray  # (2, len(FIELDS)): offset (−1 if absent) and width of each field in LOG
    scal: np.ndarray  # T, dt, max_torque, max_velocity
    kp: np.ndarray
    kd: np.ndarray
    inv_mm: np.ndarray
    R_d: np.ndarray  # desired orientation (pose tasks) (3, 3)
    q0: np.ndarray  # initial configuration (null-space drift)
    s_int: np.ndarray  # ∫η dt
    eta_prev: np.ndarray
    e_id: np.ndarray  # ideal impedance state
    ed_id: np.ndarray
    q_stage: np.ndarray  # RK4 stage configurations (3, nq)
    v_stage: np.ndarray  # RK4 stage velocities (3, nv)
    a_stage: np.ndarray  # stage accelerations (4, nv)
    dq: np.ndarray  # tangent-space scratch (nv,)
    tmp: np.ndarray  # task-space scratch (8, m)
    p: np.ndarray  # frame position (3,)
    R: np.ndarray  # frame rotation (3, 3)
    vel: np.ndarray  # frame velocity [v; ω] (6,)
    acc6: np.ndarray  # frame classical acceleration (6,)
    wrench: np.ndarray  # external wrench (6,)
    scratch: np.ndarray  # (3, 3)
    J6: np.ndarray  # frame Jacobian (6, nv)
    friction: np.ndarray  # joint friction (4, nv): d, F, v_s (rtdic.sim.friction), net torque
    dofs: np.ndarray  # the configuration layout (2, nv) (rtdic.sim.chain.joint_layout)


def loop_buffers(nv: int, nq: int, m: int, p: int) -> tuple[np.ndarray, np.ndarray]:
    """Zeroed ``W`` and ``iw`` with the tables in ``iw`` (the rest for the caller to fill)."""
    sizes = dict(nv=nv, nq=nq, m=m, p=p)
    ti = LOOP_I.table(**sizes)
    iw = np.zeros(LOOP_I.size(**sizes), dtype=np.int64)
    views = LOOP_I.views(iw, ti)
    views["w_table"][:], views["s_table"][:] = LOOP_W.table(**sizes), FUSED_SCRATCH.table(nv=nv)
    views["i_table"][:] = ti
    return np.zeros(LOOP_W.size(**sizes)), iw


class ScratchViews(NamedTuple):
    """Named views of a fused chunk's scratch (the fields of :data:`FUSED_SCRATCH`)."""

    p: np.ndarray
    R: np.ndarray
    vel: np.ndarray
    J6: np.ndarray
    tau: np.ndarray
    perr: np.ndarray
    M: np.ndarray
    Minv: np.ndarray
    nle: np.ndarray
    jdv6: np.ndarray


def loop_fields(W: np.ndarray, iw: np.ndarray) -> tuple[dict[str, np.ndarray],
                                                        dict[str, np.ndarray]]:
    """Every field of ``W`` and of ``iw`` as a named view (Python side: for packing)."""
    return (LOOP_W.views(W, block(iw, TABLE_W, (N_W, 3))),
            LOOP_I.views(iw, block(iw, TABLE_I, (N_I, 3))))


def scratch_views(scratch: np.ndarray, iw: np.ndarray) -> ScratchViews:
    """Cut a fused chunk's scratch where the table in the loop's ``iw`` says."""
    t = block(iw, TABLE_S, (N_S, 3))
    return ScratchViews(
        block(scratch, t[S_P, 0], (t[S_P, 1],)), block(scratch, t[S_R, 0], (t[S_R, 1], t[S_R, 2])),
        block(scratch, t[S_VEL, 0], (t[S_VEL, 1],)),
        block(scratch, t[S_J6, 0], (t[S_J6, 1], t[S_J6, 2])),
        block(scratch, t[S_TAU, 0], (t[S_TAU, 1],)), block(scratch, t[S_PERR, 0], (t[S_PERR, 1],)),
        block(scratch, t[S_M, 0], (t[S_M, 1], t[S_M, 2])),
        block(scratch, t[S_MINV, 0], (t[S_MINV, 1], t[S_MINV, 2])),
        block(scratch, t[S_NLE, 0], (t[S_NLE, 1],)), block(scratch, t[S_JDV6, 0], (t[S_JDV6, 1],)),
    )


def loop_views(W: np.ndarray, iw: np.ndarray) -> LoopViews:
    """Cut the packed buffers into :class:`LoopViews` (one source for packing and kernels)."""
    t, ti = block(iw, TABLE_W, (N_W, 3)), block(iw, TABLE_I, (N_I, 3))
    axes = block(iw, ti[I_AXES, 0], (ti[I_AXES, 1],))
    contact = ContactParams(iw[I_KIND], axes, iw[I_ORIENT] == 1,
                            block(W, t[W_STIFFNESS, 0], (t[W_STIFFNESS, 1],)),
                            block(W, t[W_DAMPING, 0], (t[W_DAMPING, 1],)),
                            block(W, t[W_DIRECTION, 0], (t[W_DIRECTION, 1],)),
                            iw[I_DAMPED] == 1, iw[I_UNILATERAL] == 1,
                            block(W, t[W_NORMAL, 0], (t[W_NORMAL, 1],)), W[t[W_PLANE, 0]],
                            W[t[W_PLANE, 0] + 1])
    return LoopViews(
        contact, block(iw, ti[I_ROWS, 0], (ti[I_ROWS, 1],)), log_layout(iw),
        block(W, t[W_SCAL, 0], (t[W_SCAL, 1],)), block(W, t[W_KP, 0], (t[W_KP, 1],)),
        block(W, t[W_KD, 0], (t[W_KD, 1],)), block(W, t[W_INV_MM, 0], (t[W_INV_MM, 1],)),
        block(W, t[W_R_D, 0], (t[W_R_D, 1], t[W_R_D, 2])), block(W, t[W_Q0, 0], (t[W_Q0, 1],)),
        block(W, t[W_S_INT, 0], (t[W_S_INT, 1],)),
        block(W, t[W_ETA_PREV, 0], (t[W_ETA_PREV, 1],)),
        block(W, t[W_E_ID, 0], (t[W_E_ID, 1],)), block(W, t[W_ED_ID, 0], (t[W_ED_ID, 1],)),
        block(W, t[W_Q_STAGE, 0], (t[W_Q_STAGE, 1], t[W_Q_STAGE, 2])),
        block(W, t[W_V_STAGE, 0], (t[W_V_STAGE, 1], t[W_V_STAGE, 2])),
        block(W, t[W_A_STAGE, 0], (t[W_A_STAGE, 1], t[W_A_STAGE, 2])),
        block(W, t[W_DQ, 0], (t[W_DQ, 1],)), block(W, t[W_TMP, 0], (t[W_TMP, 1], t[W_TMP, 2])),
        block(W, t[W_P, 0], (t[W_P, 1],)), block(W, t[W_R, 0], (t[W_R, 1], t[W_R, 2])),
        block(W, t[W_VEL, 0], (t[W_VEL, 1],)), block(W, t[W_ACC6, 0], (t[W_ACC6, 1],)),
        block(W, t[W_WRENCH, 0], (t[W_WRENCH, 1],)),
        block(W, t[W_SCRATCH, 0], (t[W_SCRATCH, 1], t[W_SCRATCH, 2])),
        block(W, t[W_J6, 0], (t[W_J6, 1], t[W_J6, 2])),
        block(W, t[W_FRICTION, 0], (t[W_FRICTION, 1], t[W_FRICTION, 2])),
        block(iw, ti[I_DOFS, 0], (ti[I_DOFS, 1], ti[I_DOFS, 2])),
    )


def log_layout(iw: np.ndarray) -> np.ndarray:
    """``(2, len(FIELDS))``: each log field's offset in ``LOG`` (−1 if absent) and width."""
    ti = block(iw, TABLE_I, (N_I, 3))
    return block(iw, ti[I_LOG, 0], (ti[I_LOG, 1], ti[I_LOG, 2]))


def log_row(LOG: np.ndarray, log: np.ndarray, field: int, k: int) -> np.ndarray:
    """Row ``k`` of a log field (a view)."""
    o, w = log[0, field], log[1, field]
    return LOG[o + k * w:o + (k + 1) * w]
