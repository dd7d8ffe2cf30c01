"""One sample of the proposed law (eq. 12–23) and of TDIC (``Δa = 0``), composed.

:func:`tde_step` is the whole controller step as one function over arrays: the task error,
the GFTE and surface (:mod:`rtdic.law.gfte`), the delayed acceleration and the TDE
(:mod:`rtdic.law.tde`), the super-twisting term (:mod:`rtdic.law.sta`), the command and the
null-space term (:mod:`rtdic.law.command`). Every backend runs this source: compiled by
:mod:`rtdic.jit`, or as plain Python.

The state lives in one float buffer ``W`` and one integer buffer ``iw`` (few arguments keep a
compiled call cheap); :func:`tde_views` cuts them into named views, for the law and for the
controller that owns them, so the layout has one source too.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from rtdic.law.command import add_nullspace_moore_penrose, joint_torque, posture_torque, task_force
from rtdic.law.gfte import gfte_sample
from rtdic.law.guard import (
    BAD_INPUT,
    BAD_RESULT,
    BAD_SHAPE,
    OK,
    bounded_matrix,
    bounded_rows,
    bounded_vector,
    finite_matrix,
    finite_vector,
    rotation_matrix,
)
from rtdic.law.rotation import task_coordinates, task_error
from rtdic.law.sta import sta_gains, super_twisting, super_twisting_implicit, theta_norm
from rtdic.law.tde import (
    FU_HEAD,
    HAS_PREV,
    IST_FIELDS,
    U_HEAD,
    K,
    delayed_acceleration,
    push_command,
    push_velocity_sample,
    tde_estimate,
)
from rtdic.views import Layout, block, borrowed

KERNEL_SOURCE = True  # rtdic.jit compiles this module's functions from this one source

#: Rows of the signal/state matrix ``st`` (each of length ``m``), see :class:`TdeSignals
#: <rtdic.controllers.signals.TdeSignals>` for units.
STATE_ROWS = ("e_f", "int_alpha", "alpha0", "alpha_prev", "y", "N_hat", "F_u", "delta_a", "s",
              "alpha", "e", "e_dot", "a", "xddot_delayed", "x", "xdot", "e_f_used")
(E_F, INT_ALPHA, ALPHA0, ALPHA_PREV, Y, N_HAT, F_U, DELTA_A, S, ALPHA, E, E_DOT, A, XDD, X,
 XDOT, E_F_USED) = range(len(STATE_ROWS))

#: Entries of the configuration block ``cfg``.
CFG_FIELDS = ("period", "delay_steps", "has_sta", "position_estimator", "beta", "gamma01",
              "gamma02", "gamma11", "gamma12", "epsilon", "redundant", "fu_mean", "sta_implicit")
(PERIOD, DELAY, HAS_STA, POSITION_EST, BETA, G01, G02, G11, G12, EPS, REDUNDANT, FU_MEAN,
 STA_IMPLICIT) = range(len(CFG_FIELDS))

#: Rows of the parameter block ``prm``: Γ1, Γ2, φ, (1−φ)/Γ2, M_m⁻¹ (see :func:`gfte_sample`).
PRM_ROWS = 5

#: What one step overwrites besides one slot of each delay line, laid out as one region: the
#: signals and state ``st``, the gains λ1, λ2 of eq. (22), the previous frame pose.
STEP_FIELDS = (("st", (len(STATE_ROWS), "m")), ("lambdas", (2,)), ("prev_p", (3,)),
               ("prev_R", (3, 3)))
_STEP = Layout(*STEP_FIELDS)

#: The float buffer ``W``: the step's region (first), what :func:`save_step` saves (that region,
#: the two delay-line slots), the delay lines of ``F_u`` and of ``u`` (``d + 1`` slots each),
#: the parameters, ``M̄_x``, the configuration and the null-space gains.
TDE_W = Layout(*STEP_FIELDS, ("saved_step", ("step",)), ("saved_slots", (2, "m")),
               ("fu_buf", ("slots", "m")), ("u_buf", ("slots", "m")), ("prm", (PRM_ROWS, "m")),
               ("m_bar", ("m", "m")), ("cfg", (len(CFG_FIELDS),)), ("ns_k", ("nv",)),
               ("ns_d", ("nv",)))
(W_ST, W_LAMBDAS, W_PREV_P, W_PREV_R, W_SAVED_STEP, W_SAVED_SLOTS, W_FU_BUF, W_U_BUF, W_PRM,
 W_M_BAR, W_CFG, W_NS_K, W_NS_D) = TDE_W.indices(
    "st", "lambdas", "prev_p", "prev_R", "saved_step", "saved_slots", "fu_buf", "u_buf", "prm",
    "m_bar", "cfg", "ns_k", "ns_d")

#: The integer buffer ``iw``: the integer state, its saved copy, the task rows and position axes.
TDE_I = Layout(("ist", (len(IST_FIELDS),)), ("saved_ist", (len(IST_FIELDS),)), ("rows", ("m",)),
               ("axes", ("npos",)))
I_IST, I_SAVED_IST, I_ROWS, I_AXES = TDE_I.indices("ist", "saved_ist", "rows", "axes")

#: Entries at the head of ``meta``: task size, joints, position axes, delay in samples, pose
#: task flag; then the tables of ``W`` and of ``iw`` (:meth:`~rtdic.views.Layout.table`).
META_FIELDS = ("m", "nv", "npos", "d", "orientation")
META_M, META_NV, META_NPOS, META_D, META_ORIENT = range(len(META_FIELDS))
N_W, N_I = len(TDE_W.fields), len(TDE_I.fields)
META_W = len(META_FIELDS)
META_I = META_W + 3 * N_W

#: Inlined by the compiled backend into :func:`tde_step` (see rtdic.jit.compile).
INLINE = ("tde_views", "save_step", "restore_step")


class TdeViews(NamedTuple):
    """Named views of the packed buffers (the fields of :data:`TDE_W` and :data:`TDE_I`)."""

    step: np.ndarray  # the region of STEP_FIELDS, as one vector
    saved_step: np.ndarray
    saved_slots: np.ndarray  # (2, m): the F_u and u slots the next pushes overwrite
    st: np.ndarray  # (len(STATE_ROWS), m)
    lambdas: np.ndarray  # λ1, λ2 of the last step
    prev_p: np.ndarray
    prev_R: np.ndarray
    fu_buf: np.ndarray  # (d + 1, m)
    u_buf: np.ndarray  # (d + 1, m)
    prm: np.ndarray  # (PRM_ROWS, m)
    m_bar: np.ndarray  # (m, m)
    cfg: np.ndarray
    ns_k: np.ndarray
    ns_d: np.ndarray
    ist: np.ndarray  # IST_FIELDS
    saved_ist: np.ndarray
    rows: np.ndarray  # task rows of a 6-row vector (m,)
    axes: np.ndarray  # position axes (npos,)


def tde_buffers(m: int, nv: int, npos: int, d: int,
                orientation: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Zeroed ``W``, ``iw`` and the filled ``meta`` for a task of ``m`` axes and delay ``d``."""
    sizes = dict(m=m, nv=nv, npos=npos, slots=d + 1, step=_STEP.size(m=m))
    tw, ti = TDE_W.table(**sizes), TDE_I.table(**sizes)
    meta = np.concatenate([[m, nv, npos, d, int(orientation)], tw.ravel(), ti.ravel()])
    return (np.zeros(TDE_W.size(**sizes)), np.zeros(TDE_I.size(**sizes), dtype=np.int64),
            meta.astype(np.int64))


def tde_views(W: np.ndarray, iw: np.ndarray, meta: np.ndarray) -> TdeViews:
    """Named views of the packed buffers, cut where the tables in ``meta`` say."""
    tw, ti = block(meta, META_W, (N_W, 3)), block(meta, META_I, (N_I, 3))
    return TdeViews(
        block(W, tw[W_ST, 0], (tw[W_SAVED_STEP, 1],)),
        block(W, tw[W_SAVED_STEP, 0], (tw[W_SAVED_STEP, 1],)),
        block(W, tw[W_SAVED_SLOTS, 0], (tw[W_SAVED_SLOTS, 1], tw[W_SAVED_SLOTS, 2])),
        block(W, tw[W_ST, 0], (tw[W_ST, 1], tw[W_ST, 2])),
        block(W, tw[W_LAMBDAS, 0], (tw[W_LAMBDAS, 1],)),
        block(W, tw[W_PREV_P, 0], (tw[W_PREV_P, 1],)),
        block(W, tw[W_PREV_R, 0], (tw[W_PREV_R, 1], tw[W_PREV_R, 2])),
        block(W, tw[W_FU_BUF, 0], (tw[W_FU_BUF, 1], tw[W_FU_BUF, 2])),
        block(W, tw[W_U_BUF, 0], (tw[W_U_BUF, 1], tw[W_U_BUF, 2])),
        block(W, tw[W_PRM, 0], (tw[W_PRM, 1], tw[W_PRM, 2])),
        block(W, tw[W_M_BAR, 0], (tw[W_M_BAR, 1], tw[W_M_BAR, 2])),
        block(W, tw[W_CFG, 0], (tw[W_CFG, 1],)),
        block(W, tw[W_NS_K, 0], (tw[W_NS_K, 1],)),
        block(W, tw[W_NS_D, 0], (tw[W_NS_D, 1],)),
        block(iw, ti[I_IST, 0], (ti[I_IST, 1],)),
        block(iw, ti[I_SAVED_IST, 0], (ti[I_SAVED_IST, 1],)),
        block(iw, ti[I_ROWS, 0], (ti[I_ROWS, 1],)),
        block(iw, ti[I_AXES, 0], (ti[I_AXES, 1],)),
    )


def _slots(ist: np.ndarray, fsize: int, usize: int) -> tuple[int, int]:
    """The delay-line slots the next push overwrites."""
    return (ist[FU_HEAD] + 1) % fsize, (ist[U_HEAD] + 1) % usize


def save_step(lv: TdeViews) -> None:
    """Save what one step overwrites (the step's region, two delay-line slots, ``ist``)."""
    step, saved, slots, ist = lv.step, lv.saved_step, lv.saved_slots, lv.ist
    f, u = _slots(ist, lv.fu_buf.shape[0], lv.u_buf.shape[0])
    for i in range(step.shape[0]):
        saved[i] = step[i]
    for i in range(slots.shape[1]):
        slots[0, i], slots[1, i] = lv.fu_buf[f, i], lv.u_buf[u, i]
    for i in range(ist.shape[0]):
        lv.saved_ist[i] = ist[i]


def restore_step(lv: TdeViews) -> None:
    """Undo a step: the state as :func:`save_step` saved it."""
    step, saved, slots, ist = lv.step, lv.saved_step, lv.saved_slots, lv.ist
    for i in range(ist.shape[0]):
        ist[i] = lv.saved_ist[i]
    f, u = _slots(ist, lv.fu_buf.shape[0], lv.u_buf.shape[0])
    for i in range(step.shape[0]):
        step[i] = saved[i]
    for i in range(slots.shape[1]):
        lv.fu_buf[f, i], lv.u_buf[u, i] = slots[0, i], slots[1, i]


def tde_step(
    J6: np.ndarray, p: np.ndarray, R: np.ndarray, q: np.ndarray, v: np.ndarray,
    posture_error: np.ndarray, f_e: np.ndarray, x_d: np.ndarray, xdot_d: np.ndarray,
    xddot_d: np.ndarray, R_d: np.ndarray, W: np.ndarray, iw: np.ndarray, meta: np.ndarray,
    tau: np.ndarray,
) -> int:
    """One sample of eq. (12)–(23): writes ``tau`` [N·m] and advances the state in place.

    Returns a :mod:`~rtdic.law.guard` status: ``OK``; ``BAD_SHAPE`` when an input has the wrong
    length, ``BAD_INPUT`` when one is not finite or beyond the guard's bound (nothing written
    in either case); ``BAD_RESULT`` when the torques or the state overflowed (the state
    restored as it was).

    Args:
        J6: the end-effector frame's ``LOCAL_WORLD_ALIGNED`` Jacobian ``(6, nv)``.
        p: the frame's world position [m] ``(3,)`` (read only: may be a view of Pinocchio).
        R: the frame's world rotation ``(3, 3)``.
        q: joint configuration (only checked: the kinematics above were computed from it).
        v: joint velocities [rad/s | m/s].
        posture_error: ``q_n ⊖ q`` [rad | m] for the null-space term (read when redundant).
        f_e: measured interaction force in task coordinates [N | N·m].
        x_d: reference task coordinates [m | rad]; ``xdot_d``, ``xddot_d`` its derivatives.
        xdot_d: reference velocity [m/s | rad/s].
        xddot_d: reference acceleration [m/s² | rad/s²].
        R_d: reference orientation (pose tasks) ``(3, 3)``.
        W: the float state (see :func:`tde_views`).
        iw: the integer state.
        meta: sizes (see ``META_*``).
        tau: joint torques, written.
    """
    # arguments the caller holds for the whole step: compiled, views without reference counts
    # (a step makes some forty views of its buffers; counting them cost as much as the
    # arithmetic of a small arm)
    J6, p, R, q, v, posture_error, f_e = borrowed(J6), borrowed(p), borrowed(R), borrowed(q), \
        borrowed(v), borrowed(posture_error), borrowed(f_e)
    x_d, xdot_d, xddot_d, R_d, tau = borrowed(x_d), borrowed(xdot_d), borrowed(xddot_d), \
        borrowed(R_d), borrowed(tau)
    lv = tde_views(borrowed(W), borrowed(iw), borrowed(meta))
    st, fu_buf, u_buf, prm, m_bar, cfg = lv.st, lv.fu_buf, lv.u_buf, lv.prm, lv.m_bar, lv.cfg
    prev_p, prev_R, ist, rows, axes = lv.prev_p, lv.prev_R, lv.ist, lv.rows, lv.axes
    m, nv = rows.shape[0], v.shape[0]
    orientation = meta[META_ORIENT] == 1
    if not (v.shape[0] == meta[META_NV] and f_e.shape[0] == m and x_d.shape[0] == m
            and xdot_d.shape[0] == m and xddot_d.shape[0] == m and R_d.shape[0] == 3
            and R_d.shape[1] == 3):
        return BAD_SHAPE
    if not (bounded_vector(q) and bounded_rows(J6, rows) and bounded_vector(p) and bounded_matrix(R)
            and bounded_vector(v) and bounded_vector(f_e) and bounded_vector(x_d)
            and bounded_vector(xdot_d) and bounded_vector(xddot_d)
            and (not orientation or rotation_matrix(R_d))
            and (cfg[REDUNDANT] == 0.0 or bounded_vector(posture_error))):
        return BAD_INPUT
    save_step(lv)
    T, d, k = cfg[PERIOD], int(cfg[DELAY]), ist[K]
    # task coordinates, error, velocity
    x, e, xdot, e_dot = st[X], st[E], st[XDOT], st[E_DOT]
    task_coordinates(p, R, axes, orientation, x)
    task_error(p, R, x_d, R_d, axes, orientation, e)
    for i in range(m):
        acc = 0.0
        for j in range(nv):
            acc += J6[rows[i], j] * v[j]
        xdot[i] = acc
        e_dot[i] = xdot_d[i] - acc
    # GFTE, surface and auxiliary command (eq. 12–15, 20)
    gfte_sample(k, T, e, e_dot, f_e, xddot_d, prm, st[E_F], st[INT_ALPHA], st[ALPHA0],
                st[ALPHA_PREV], st[ALPHA], st[E_F_USED], st[S], st[A])
    # delayed acceleration and TDE (eq. 16–18)
    position_estimator = cfg[POSITION_EST] > 0.0
    push_velocity_sample(position_estimator, T, xdot, p, R, prev_p, prev_R, axes, orientation,
                         u_buf, ist)
    ready = delayed_acceleration(d, T, cfg[BETA], u_buf, ist, st[XDD])
    tde_estimate(d, ready, cfg[FU_MEAN] > 0.0, m_bar, st[XDD], fu_buf, ist, st[N_HAT])
    # robust term (eq. 21–22); TDIC keeps Δa = 0
    if cfg[HAS_STA] > 0.0:
        lam1, lam2 = sta_gains(cfg[G01], cfg[G02], cfg[G11], cfg[G12], theta_norm(e, e_dot))
        lv.lambdas[0], lv.lambdas[1] = lam1, lam2
        if cfg[STA_IMPLICIT] > 0.0:
            super_twisting_implicit(st[S], lam1, lam2, T, st[Y], st[DELTA_A])
        else:
            super_twisting(st[S], lam1, lam2, cfg[EPS], T, st[Y], st[DELTA_A])
    # command and torques (eq. 19, 23), null-space posture term
    task_force(m_bar, st[A], st[DELTA_A], st[N_HAT], st[F_U])
    joint_torque(J6, rows, st[F_U], tau)
    if cfg[REDUNDANT] > 0.0:
        tau0 = np.empty(nv)
        posture_torque(lv.ns_k, lv.ns_d, posture_error, v, tau0)
        add_nullspace_moore_penrose(J6, rows, tau0, tau)
    # history for the next sample
    push_command(st[F_U], fu_buf, ist)
    for i in range(m):
        st[ALPHA_PREV, i] = st[ALPHA, i]
    if position_estimator:
        for i in range(3):
            prev_p[i] = p[i]
            for j in range(3):
                prev_R[i, j] = R[i, j]
        ist[HAS_PREV] = 1
    ist[K] = k + 1
    if not (finite_vector(tau) and finite_matrix(st)):
        restore_step(lv)
        return BAD_RESULT
    return OK
