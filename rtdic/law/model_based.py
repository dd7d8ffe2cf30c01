"""Model-based Cartesian impedance control: the classical baseline that needs the model.

``F_u = M_x ẍ* + c_x + g_x − F_e`` with ``ẍ* = ẍ_d + K_d ė + K_p e + M_m⁻¹ F_e`` (the target
impedance's acceleration, eq. 10–11), ``τ = Jᵀ F_u``. With Pinocchio's ``M⁻¹``, ``J``, ``J̇ q̇``
and ``n = C q̇ + g`` the bias is exact: ``c_x + g_x = J̄ᵀ n − M_x J̇ q̇``. For a redundant task the
posture term is projected with the dynamically consistent inverse.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from rtdic.law.cartesian import symmetric_from_upper, task_inertia
from rtdic.law.command import add_nullspace_dynamically_consistent, posture_torque
from rtdic.law.guard import (
    BAD_INPUT,
    BAD_RESULT,
    BAD_SHAPE,
    bounded_matrix,
    bounded_rows,
    bounded_vector,
    finite_vector,
    rotation_matrix,
)
from rtdic.law.rotation import task_coordinates, task_error
from rtdic.views import Layout, block, borrowed

KERNEL_SOURCE = True  # rtdic.jit compiles this module's functions from this one source

#: Rows of the signal block (each of length ``m``).
SIGNAL_ROWS = ("e", "e_dot", "x", "xdot", "a", "F_u")
E, E_DOT, X, XDOT, A, F_U = range(len(SIGNAL_ROWS))

#: Entries of the configuration block ``cfg``: the limit of ``cond(J M⁻¹ Jᵀ)``, the redundancy
#: flag.
CFG_FIELDS = ("cond_limit", "redundant")
COND_LIMIT, REDUNDANT = range(len(CFG_FIELDS))

#: The float buffer ``W``: target stiffness, damping and inverse inertia, null-space gains, the
#: signals, the configuration.
MODEL_BASED_W = Layout(("kp", ("m",)), ("kd", ("m",)), ("inv_mm", ("m",)), ("ns_k", ("nv",)),
                       ("ns_d", ("nv",)), ("sig", (len(SIGNAL_ROWS), "m")),
                       ("cfg", (len(CFG_FIELDS),)))
W_KP, W_KD, W_INV_MM, W_NS_K, W_NS_D, W_SIG, W_CFG = MODEL_BASED_W.indices(
    "kp", "kd", "inv_mm", "ns_k", "ns_d", "sig", "cfg")

#: Sizes at the head of ``iw``: task size, joints, position axes, pose task flag.
HEAD_FIELDS = ("m", "nv", "npos", "orientation")
H_M, H_NV, H_NPOS, H_ORIENT = range(len(HEAD_FIELDS))
N_W, N_I = len(MODEL_BASED_W.fields), 5  # N_I: the fields of MODEL_BASED_I
#: The integer buffer ``iw``: the sizes, the tables of ``W`` and of ``iw`` itself
#: (:meth:`~rtdic.views.Layout.table`), the task rows and position axes.
MODEL_BASED_I = Layout(("head", (len(HEAD_FIELDS),)), ("w_table", (N_W, 3)),
                       ("i_table", (N_I, 3)), ("rows", ("m",)), ("axes", ("npos",)))
I_HEAD, I_W_TABLE, I_I_TABLE, I_ROWS, I_AXES = MODEL_BASED_I.indices(
    "head", "w_table", "i_table", "rows", "axes")
TABLE_W, TABLE_I = len(HEAD_FIELDS), len(HEAD_FIELDS) + 3 * N_W  # where the tables lie in iw

#: Inlined by the compiled backend into its callers (see rtdic.jit.compile).
INLINE = ("model_based_views",)


class ModelBasedViews(NamedTuple):
    """Named views of the packed buffers (the fields of :data:`MODEL_BASED_W`, ``_I``)."""

    kp: np.ndarray
    kd: np.ndarray
    inv_mm: np.ndarray
    ns_k: np.ndarray
    ns_d: np.ndarray
    sig: np.ndarray  # (len(SIGNAL_ROWS), m)
    cfg: np.ndarray
    rows: np.ndarray  # task rows of a 6-row vector (m,)
    axes: np.ndarray  # position axes (npos,)


def model_based_buffers(m: int, nv: int, npos: int,
                        orientation: bool) -> tuple[np.ndarray, np.ndarray]:
    """Zeroed ``W`` and ``iw`` with its sizes and tables, for a task of ``m`` axes."""
    sizes = dict(m=m, nv=nv, npos=npos)
    ti = MODEL_BASED_I.table(**sizes)
    iw = np.zeros(MODEL_BASED_I.size(**sizes), dtype=np.int64)
    views = MODEL_BASED_I.views(iw, ti)
    views["head"][:] = m, nv, npos, int(orientation)
    views["w_table"][:], views["i_table"][:] = MODEL_BASED_W.table(**sizes), ti
    return np.zeros(MODEL_BASED_W.size(**sizes)), iw


def model_based_views(W: np.ndarray, iw: np.ndarray) -> ModelBasedViews:
    """Named views of the packed buffers, cut where the tables in ``iw`` say."""
    tw, ti = block(iw, TABLE_W, (N_W, 3)), block(iw, TABLE_I, (N_I, 3))
    return ModelBasedViews(
        block(W, tw[W_KP, 0], (tw[W_KP, 1],)), block(W, tw[W_KD, 0], (tw[W_KD, 1],)),
        block(W, tw[W_INV_MM, 0], (tw[W_INV_MM, 1],)), block(W, tw[W_NS_K, 0], (tw[W_NS_K, 1],)),
        block(W, tw[W_NS_D, 0], (tw[W_NS_D, 1],)),
        block(W, tw[W_SIG, 0], (tw[W_SIG, 1], tw[W_SIG, 2])),
        block(W, tw[W_CFG, 0], (tw[W_CFG, 1],)),
        block(iw, ti[I_ROWS, 0], (ti[I_ROWS, 1],)), block(iw, ti[I_AXES, 0], (ti[I_AXES, 1],)),
    )


def impedance_acceleration(
    x_dd_d: float, kd: float, e_dot: float, kp: float, e: float, inv_mm: float, f_e: float
) -> float:
    """``ẍ* = ẍ_d + K_d ė + K_p e + M_m⁻¹F_e`` on one axis (eq. 10–11) [m/s² | rad/s²]."""
    return x_dd_d + kd * e_dot + kp * e + inv_mm * f_e


def model_based_step(
    Minv_upper: np.ndarray, J6: np.ndarray, jdv6: np.ndarray, nle: np.ndarray, p: np.ndarray,
    R: np.ndarray, v: np.ndarray, q: np.ndarray, posture_error: np.ndarray, f_e: np.ndarray,
    x_d: np.ndarray, xdot_d: np.ndarray, xddot_d: np.ndarray, R_d: np.ndarray, W: np.ndarray,
    iw: np.ndarray, tau: np.ndarray,
) -> float:
    """One sample of the model-based law; writes ``tau`` and the signals, returns the condition.

    The nominal model enters as ``M⁻¹`` (upper triangle read), the frame Jacobian ``J6``, its
    drift acceleration ``jdv6 = J̇ q̇`` (``LOCAL_WORLD_ALIGNED``, classical, 6,) and
    ``nle = C q̇ + g``: from Pinocchio per sample, or from the chain in the fused loop
    (:func:`rtdic.sim.dynamics.chain_model_terms`).

    ``W`` and ``iw`` are laid out as :data:`MODEL_BASED_W` and :data:`MODEL_BASED_I` say
    (:func:`model_based_buffers`, :func:`model_based_views`). Returns ``cond(J M⁻¹ Jᵀ)`` (``tau``
    untouched when it exceeds the limit), or a :mod:`~rtdic.law.guard` status negated: −1
    (``BAD_INPUT``, an input not finite), −3 (``BAD_SHAPE``, an input of the wrong length;
    nothing written in either case) or −2 (``BAD_RESULT``, the torques overflowed). The law
    keeps no state between samples.
    """
    Minv_upper, J6, jdv6, nle = borrowed(Minv_upper), borrowed(J6), borrowed(jdv6), borrowed(nle)
    p, R = borrowed(p), borrowed(R)
    v, q, posture_error, f_e = borrowed(v), borrowed(q), borrowed(posture_error), borrowed(f_e)
    x_d, xdot_d, xddot_d, R_d = borrowed(x_d), borrowed(xdot_d), borrowed(xddot_d), borrowed(R_d)
    W, iw, tau = borrowed(W), borrowed(iw), borrowed(tau)
    lv = model_based_views(W, iw)
    m, nv, orientation = iw[H_M], iw[H_NV], iw[H_ORIENT] == 1
    rows, axes, kp, kd, inv_mm, sig = lv.rows, lv.axes, lv.kp, lv.kd, lv.inv_mm, lv.sig
    cond_limit, redundant = lv.cfg[COND_LIMIT], lv.cfg[REDUNDANT] > 0.0
    if not (v.shape[0] == nv and nle.shape[0] == nv and jdv6.shape[0] == 6 and f_e.shape[0] == m
            and x_d.shape[0] == m and xdot_d.shape[0] == m and xddot_d.shape[0] == m
            and R_d.shape[0] == 3 and R_d.shape[1] == 3):
        return -float(BAD_SHAPE)
    if not (bounded_vector(q) and bounded_vector(v) and bounded_matrix(Minv_upper)
            and bounded_rows(J6, rows) and bounded_vector(jdv6) and bounded_vector(nle)
            and bounded_vector(p) and bounded_matrix(R) and bounded_vector(f_e)
            and bounded_vector(x_d) and bounded_vector(xdot_d) and bounded_vector(xddot_d)
            and (not orientation or rotation_matrix(R_d))
            and (not redundant or bounded_vector(posture_error))):
        return -float(BAD_INPUT)
    J = J6[rows]
    M_x, J_bar, condition = task_inertia(symmetric_from_upper(Minv_upper), J, cond_limit)
    if not condition <= cond_limit:
        return condition
    task_coordinates(p, R, axes, orientation, sig[X])
    task_error(p, R, x_d, R_d, axes, orientation, sig[E])
    jdv = np.empty(m)
    for i in range(m):
        acc = 0.0
        for j in range(nv):
            acc += J[i, j] * v[j]
        sig[XDOT, i] = acc
        jdv[i] = jdv6[rows[i]]
        sig[E_DOT, i] = xdot_d[i] - acc
        sig[A, i] = impedance_acceleration(xddot_d[i], kd[i], sig[E_DOT, i], kp[i], sig[E, i],
                                           inv_mm[i], f_e[i])
    for i in range(m):  # F_u = M_x a + (J̄ᵀ n − M_x J̇ q̇) − F_e, the bias being c_x + g_x
        acc, bias = 0.0, 0.0
        for r in range(m):
            acc += M_x[i, r] * sig[A, r]
            bias -= M_x[i, r] * jdv[r]
        for j in range(nv):
            bias += J_bar[j, i] * nle[j]
        sig[F_U, i] = acc + bias - f_e[i]
    for j in range(nv):
        acc = 0.0
        for i in range(m):
            acc += J[i, j] * sig[F_U, i]
        tau[j] = acc
    if redundant:
        tau0 = np.empty(nv)
        posture_torque(lv.ns_k, lv.ns_d, posture_error, v, tau0)
        add_nullspace_dynamically_consistent(J, J_bar, tau0, tau)
    if not finite_vector(tau):
        return -float(BAD_RESULT)
    return condition

