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
from rtdic.views import borrowed

KERNEL_SOURCE = True  # rtdic.jit compiles this module's functions from this one source

#: Rows of the signal/state matrix ``st`` (each of length ``m``), see :class:`TdeSignals
#: <rtdic.controllers.signals.TdeSignals>` for units.
STATE_ROWS = ("e_f", "int_alpha", "alpha0", "alpha_prev", "y", "N_hat", "F_u", "delta_a", "s",
              "alpha", "e", "e_dot", "a", "xddot_delayed", "x", "xdot", "e_f_used")
(E_F, INT_ALPHA, ALPHA0, ALPHA_PREV, Y, N_HAT, F_U, DELTA_A, S, ALPHA, E, E_DOT, A, XDD, X,
 XDOT, E_F_USED) = range(len(STATE_ROWS))

#: Entries of the configuration block ``cfg`` (λ1, λ2 are written by each step).
CFG_FIELDS = ("period", "delay_steps", "has_sta", "position_estimator", "beta", "gamma01",
              "gamma02", "gamma11", "gamma12", "epsilon", "redundant", "fu_mean", "sta_implicit",
              "lambda1", "lambda2")
(PERIOD, DELAY, HAS_STA, POSITION_EST, BETA, G01, G02, G11, G12, EPS, REDUNDANT, FU_MEAN,
 STA_IMPLICIT, LAMBDA1, LAMBDA2) = range(len(CFG_FIELDS))

#: Rows of the parameter block ``prm``: Γ1, Γ2, φ, (1−φ)/Γ2, M_m⁻¹ (see :func:`gfte_sample`).
PRM_ROWS = 5

#: Entries of ``meta``: task size, joints, position axes, delay in samples, pose task flag.
META_M, META_NV, META_NPOS, META_D, META_ORIENT = range(5)

#: Inlined by the compiled backend into :func:`tde_step` (see rtdic.jit.compile).
INLINE = ("tde_views", "save_step", "restore_step")



def tde_sizes(m: int, nv: int, d: int) -> tuple[int, int]:
    """Lengths of the float buffer ``W`` and of the integer buffer ``iw`` (with ``npos``)."""
    nf = len(STATE_ROWS) * m + 2 * (d + 1) * m + PRM_ROWS * m + m * m + len(CFG_FIELDS) \
        + 2 * nv + 3 + 9 + _backup_size(m)
    return nf, 2 * len(IST_FIELDS) + m + 3


def _backup_size(m: int) -> int:
    """Floats one step overwrites: ``st``, one slot of each delay line, ``prev_p, prev_R``, λ."""
    return len(STATE_ROWS) * m + 2 * m + 12 + 2


def tde_views(W: np.ndarray, iw: np.ndarray, meta: np.ndarray):  # noqa: ANN201 - a tuple of views
    """Named views of the packed buffers.

    Returns ``st, fu_buf, u_buf, prm, m_bar, cfg, ns_k, ns_d, prev_p, prev_R, ist, rows, axes,
    backup, ist_backup`` (the last two hold what :func:`save_step` saves).
    """
    m, nv, npos, d = meta[META_M], meta[META_NV], meta[META_NPOS], meta[META_D]
    n = len(STATE_ROWS)
    o = 0
    st = W[o:o + n * m].reshape((n, m))
    o += n * m
    fu_buf = W[o:o + (d + 1) * m].reshape((d + 1, m))
    o += (d + 1) * m
    u_buf = W[o:o + (d + 1) * m].reshape((d + 1, m))
    o += (d + 1) * m
    prm = W[o:o + PRM_ROWS * m].reshape((PRM_ROWS, m))
    o += PRM_ROWS * m
    m_bar = W[o:o + m * m].reshape((m, m))
    o += m * m
    cfg = W[o:o + len(CFG_FIELDS)]
    o += len(CFG_FIELDS)
    ns_k = W[o:o + nv]
    ns_d = W[o + nv:o + 2 * nv]
    o += 2 * nv
    prev_p = W[o:o + 3]
    prev_R = W[o + 3:o + 12].reshape((3, 3))
    o += 12
    backup = W[o:o + _backup_size(m)]
    ni = len(IST_FIELDS)
    ist = iw[0:ni]
    rows = iw[ni:ni + m]
    axes = iw[ni + m:ni + m + npos]
    ist_backup = iw[ni + m + npos:2 * ni + m + npos]
    return (st, fu_buf, u_buf, prm, m_bar, cfg, ns_k, ns_d, prev_p, prev_R, ist, rows, axes,
            backup, ist_backup)


def _slots(ist: np.ndarray, fsize: int, usize: int) -> tuple[int, int]:
    """The delay-line slots the next push overwrites."""
    return (ist[FU_HEAD] + 1) % fsize, (ist[U_HEAD] + 1) % usize


def save_step(st: np.ndarray, fu_buf: np.ndarray, u_buf: np.ndarray, prev_p: np.ndarray,
              prev_R: np.ndarray, cfg: np.ndarray, ist: np.ndarray, backup: np.ndarray,
              ist_backup: np.ndarray) -> None:
    """Save everything one step overwrites into ``backup``/``ist_backup`` (see :mod:`.guard`)."""
    n, m = st.shape[0], st.shape[1]
    f, u = _slots(ist, fu_buf.shape[0], u_buf.shape[0])
    o = 0
    for r in range(n):
        for i in range(m):
            backup[o] = st[r, i]
            o += 1
    for i in range(m):
        backup[o], backup[o + m] = fu_buf[f, i], u_buf[u, i]
        o += 1
    o += m
    for i in range(3):
        backup[o + i] = prev_p[i]
        for j in range(3):
            backup[o + 3 + 3 * i + j] = prev_R[i, j]
    backup[o + 12], backup[o + 13] = cfg[LAMBDA1], cfg[LAMBDA2]
    for i in range(ist.shape[0]):
        ist_backup[i] = ist[i]


def restore_step(st: np.ndarray, fu_buf: np.ndarray, u_buf: np.ndarray, prev_p: np.ndarray,
                 prev_R: np.ndarray, cfg: np.ndarray, ist: np.ndarray, backup: np.ndarray,
                 ist_backup: np.ndarray) -> None:
    """Undo a step: the state as :func:`save_step` saved it."""
    for i in range(ist.shape[0]):
        ist[i] = ist_backup[i]
    n, m = st.shape[0], st.shape[1]
    f, u = _slots(ist, fu_buf.shape[0], u_buf.shape[0])
    o = 0
    for r in range(n):
        for i in range(m):
            st[r, i] = backup[o]
            o += 1
    for i in range(m):
        fu_buf[f, i], u_buf[u, i] = backup[o], backup[o + m]
        o += 1
    o += m
    for i in range(3):
        prev_p[i] = backup[o + i]
        for j in range(3):
            prev_R[i, j] = backup[o + 3 + 3 * i + j]
    cfg[LAMBDA1], cfg[LAMBDA2] = backup[o + 12], backup[o + 13]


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
    (st, fu_buf, u_buf, prm, m_bar, cfg, ns_k, ns_d, prev_p, prev_R, ist, rows, axes, backup,
     ist_backup) = tde_views(borrowed(W), borrowed(iw), borrowed(meta))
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
    save_step(st, fu_buf, u_buf, prev_p, prev_R, cfg, ist, backup, ist_backup)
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
        cfg[LAMBDA1], cfg[LAMBDA2] = lam1, lam2
        if cfg[STA_IMPLICIT] > 0.0:
            super_twisting_implicit(st[S], lam1, lam2, T, st[Y], st[DELTA_A])
        else:
            super_twisting(st[S], lam1, lam2, cfg[EPS], T, st[Y], st[DELTA_A])
    # command and torques (eq. 19, 23), null-space posture term
    task_force(m_bar, st[A], st[DELTA_A], st[N_HAT], st[F_U])
    joint_torque(J6, rows, st[F_U], tau)
    if cfg[REDUNDANT] > 0.0:
        tau0 = np.empty(nv)
        posture_torque(ns_k, ns_d, posture_error, v, tau0)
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
        restore_step(st, fu_buf, u_buf, prev_p, prev_R, cfg, ist, backup, ist_backup)
        return BAD_RESULT
    return OK
