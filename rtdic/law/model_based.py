"""Model-based Cartesian impedance control: the classical baseline that needs the model.

``F_u = M_x ẍ* + c_x + g_x − F_e`` with ``ẍ* = ẍ_d + K_d ė + K_p e + M_m⁻¹ F_e`` (the target
impedance's acceleration, eq. 10–11), ``τ = Jᵀ F_u``. With Pinocchio's ``M⁻¹``, ``J``, ``J̇ q̇``
and ``n = C q̇ + g`` the bias is exact: ``c_x + g_x = J̄ᵀ n − M_x J̇ q̇``. For a redundant task the
posture term is projected with the dynamically consistent inverse.
"""

from __future__ import annotations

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
from rtdic.views import borrowed

KERNEL_SOURCE = True  # rtdic.jit compiles this module's functions from this one source

#: Rows of the signal block (each of length ``m``).
SIGNAL_ROWS = ("e", "e_dot", "x", "xdot", "a", "F_u")
E, E_DOT, X, XDOT, A, F_U = range(len(SIGNAL_ROWS))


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

    ``W`` holds ``K_p, K_d, M_m⁻¹`` (m each), ``K_n, D_n`` (nv each), the signal rows
    (:data:`SIGNAL_ROWS`), ``cond_limit`` and the redundancy flag; ``iw`` holds ``m, nv, npos,
    pose flag``, the task rows and the position axes. Returns ``cond(J M⁻¹ Jᵀ)`` (``tau``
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
    m, nv, npos, orientation = iw[0], iw[1], iw[2], iw[3] == 1
    rows, axes = iw[4:4 + m], iw[4 + m:4 + m + npos]
    kp, kd, inv_mm = W[0:m], W[m:2 * m], W[2 * m:3 * m]
    o = 3 * m
    ns_k, ns_d = W[o:o + nv], W[o + nv:o + 2 * nv]
    o += 2 * nv
    sig = W[o:o + len(SIGNAL_ROWS) * m].reshape((len(SIGNAL_ROWS), m))
    cond_limit, redundant = W[W.shape[0] - 2], W[W.shape[0] - 1] > 0.0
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
        posture_torque(ns_k, ns_d, posture_error, v, tau0)
        add_nullspace_dynamically_consistent(J, J_bar, tau0, tau)
    if not finite_vector(tau):
        return -float(BAD_RESULT)
    return condition


def model_based_sizes(m: int, nv: int) -> tuple[int, int]:
    """Lengths of ``W`` and ``iw`` of :func:`model_based_step` (``iw`` with three axes)."""
    return 3 * m + 2 * nv + len(SIGNAL_ROWS) * m + 2, 4 + m + 3  # iw: with up to 3 axes
