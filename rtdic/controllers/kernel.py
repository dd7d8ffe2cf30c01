"""A compiled (numba) step of the TDE impedance law, numerically the same as the Python one.

:class:`~rtdic.controllers.tde.TdeImpedanceController` keeps its readable NumPy ``step`` as the
reference implementation and, by default, calls :func:`tde_step` instead: one Pinocchio call
(``computeFrameJacobian``) and one compiled call per sample, all history in preallocated
arrays. The arithmetic follows the reference line by line (same operations in the same order),
so both give the same torques up to floating-point rounding; a test checks the closed loop.

State layout (rows of ``st``, each of length ``m``): see the ``_ROW`` constants below.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from rtdic.borrow import block, borrowed
from rtdic.dense import spd_solve

# rows of the float state array ``st``
E_F, INT_ALPHA, ALPHA0, ALPHA_PREV, Y, N_HAT, F_U, DELTA_A, S, ALPHA, E, E_DOT, A, XDD, X, XDOT, \
    E_F_USED, EST = range(18)
N_ROWS = 18
# entries of the integer state ``ist``
K, FU_HEAD, FU_COUNT, U_HEAD, U_COUNT, FILTERED, HAS_PREV = range(7)
# entries of the configuration ``cfg``
PERIOD, DELAY, HAS_STA, POSITION_EST, BETA, G01, G02, G11, G12, EPS, REDUNDANT, FU_MEAN, \
    LAMBDA1, LAMBDA2 = range(14)
N_CFG = 14


_EPS = float(np.finfo(float).eps)
_PREC = _EPS ** (1.0 / 3.0)  # Pinocchio's TaylorSeriesExpansion<double>::precision<2>()


@njit(cache=True)
def log3(R: np.ndarray, out: np.ndarray) -> None:  # pragma: no cover - compiled
    """Rotation vector of ``R`` into ``out``: Pinocchio's ``log3``, step for step.

    As ``pinocchio::log3_impl`` (Pinocchio 3–4): ``R`` is re-orthonormalised, the nominal branch
    is ``θ / sin θ · unskew(R)`` (a series near θ = 0) and, within ``ε^(1/3)`` of θ = π, the
    axis comes from the largest diagonal entry (a quaternion-like formula), so that the
    compiled controllers and simulator log the same orientation as :func:`pinocchio.log3`.
    """
    n0 = math.sqrt(R[0, 0] * R[0, 0] + R[1, 0] * R[1, 0] + R[2, 0] * R[2, 0])
    n1 = math.sqrt(R[0, 1] * R[0, 1] + R[1, 1] * R[1, 1] + R[2, 1] * R[2, 1])
    Rn = np.empty((3, 3))
    for i in range(3):
        Rn[i, 0] = R[i, 0] / n0
        Rn[i, 1] = R[i, 1] / n1
    Rn[0, 2] = Rn[1, 0] * Rn[2, 1] - Rn[2, 0] * Rn[1, 1]  # col2 = col0 × col1
    Rn[1, 2] = Rn[2, 0] * Rn[0, 1] - Rn[0, 0] * Rn[2, 1]
    Rn[2, 2] = Rn[0, 0] * Rn[1, 1] - Rn[1, 0] * Rn[0, 1]
    Rn[0, 0] = Rn[1, 1] * Rn[2, 2] - Rn[2, 1] * Rn[1, 2]  # col0 = col1 × col2
    Rn[1, 0] = Rn[2, 1] * Rn[0, 2] - Rn[0, 1] * Rn[2, 2]
    Rn[2, 0] = Rn[0, 1] * Rn[1, 2] - Rn[1, 1] * Rn[0, 2]
    tr = Rn[0, 0] + Rn[1, 1] + Rn[2, 2]
    cos_value = (tr - 1.0) / 2.0
    if cos_value < -1.0 + _PREC:  # θ near π
        v0, v1, v2 = 2.0 * Rn[0, 0] - tr + 1.0, 2.0 * Rn[1, 1] - tr + 1.0, 2.0 * Rn[2, 2] - tr + 1.0
        if v0 >= v1:
            i0, val = (0, v0) if v0 >= v2 else (2, v2)
        else:
            i0, val = (1, v1) if v1 >= v2 else (2, v2)
        i1, i2 = (i0 + 1) % 3, (i0 + 2) % 3
        s = math.sqrt(val + _EPS + _EPS * _EPS) * (1.0 if Rn[i2, i1] >= Rn[i1, i2] else -1.0)
        out[i0] = s / 2.0
        out[i1] = 1.0 / (2.0 * s) * (Rn[i1, i0] + Rn[i0, i1])
        out[i2] = 1.0 / (2.0 * s) * (Rn[i2, i0] + Rn[i0, i2])
        w = 1.0 / (2.0 * s) * (Rn[i2, i1] - Rn[i1, i2])
        norm = math.sqrt(out[0] * out[0] + out[1] * out[1] + out[2] * out[2])
        angle = 2.0 * math.atan2(norm, w)
        for i in range(3):
            out[i] = angle * (out[i] / norm)
        return
    acos_expansion = math.sqrt(2.0 * (1.0 - cos_value) + _EPS * _EPS)
    if tr > 3.0 - _PREC:
        theta = acos_expansion
    elif tr >= -1.0 + _PREC:
        theta = math.acos(cos_value)
    else:
        theta = math.pi - acos_expansion
    a0 = 0.5 * (Rn[2, 1] - Rn[1, 2])
    a1 = 0.5 * (Rn[0, 2] - Rn[2, 0])
    a2 = 0.5 * (Rn[1, 0] - Rn[0, 1])
    if theta >= _PREC:
        t = theta / math.sin(theta)
    else:
        nsq = a0 * a0 + a1 * a1 + a2 * a2
        t = 1.0 + nsq / 6.0 + nsq * nsq * 3.0 / 40.0
    out[0] = t * a0
    out[1] = t * a1
    out[2] = t * a2


@njit(cache=True, inline="always")
def tde_step(  # noqa: PLR0913 - a flat signature keeps numba's dispatch cheap
    J6, rows, p, R, v, q, f_e, xr, xrd, xrdd, Rd, axes, orient,
    st, ist, fu_buf, u_buf, prm, m_bar, cfg, ns_k, ns_d, posture, prev_p, prev_R, tau,
):  # pragma: no cover - compiled; equivalence with the Python step is tested
    """One sample of eq. (12)–(23); writes ``tau`` and advances the state in place."""
    m = rows.shape[0]
    nv = v.shape[0]
    npos = axes.shape[0]
    T = cfg[PERIOD]
    d = int(cfg[DELAY])
    k = ist[K]
    # task coordinates, velocity, errors
    rot = np.empty(3)
    for i in range(npos):
        st[X, i] = p[axes[i]]
        st[E, i] = xr[i] - p[axes[i]]
    if orient:
        log3(R, rot)
        for i in range(3):
            st[X, npos + i] = rot[i]
        RdRt = np.empty((3, 3))
        for i in range(3):
            for j in range(3):
                acc = 0.0
                for c in range(3):
                    acc += Rd[i, c] * R[j, c]
                RdRt[i, j] = acc
        log3(RdRt, rot)
        for i in range(3):
            st[E, npos + i] = rot[i]
    for i in range(m):
        acc = 0.0
        for j in range(nv):
            acc += J6[rows[i], j] * v[j]
        st[XDOT, i] = acc
        st[E_DOT, i] = xrd[i] - acc
    g1 = prm[0]
    g2 = prm[1]
    # GFTE, surface, auxiliary control
    for i in range(m):
        f_scaled = prm[4, i] * f_e[i]
        ef = st[E_F, i]
        ef_dot = f_scaled - g2[i] * ef
        alpha = st[E_DOT, i] + g1[i] * st[E, i] + ef
        if k == 0:
            st[ALPHA0, i] = alpha
        else:
            st[INT_ALPHA, i] += 0.5 * T * (alpha + st[ALPHA_PREV, i])
        st[S, i] = alpha - st[ALPHA0, i] + g2[i] * st[INT_ALPHA, i]
        st[A, i] = xrdd[i] + g1[i] * st[E_DOT, i] + ef_dot + g2[i] * alpha
        st[ALPHA, i] = alpha
        st[E_F_USED, i] = ef
        st[E_F, i] = prm[2, i] * ef + prm[3, i] * f_scaled  # next sample's e_f
    # acceleration estimator: velocity sequence u_j
    usize = u_buf.shape[0]
    push = True
    if cfg[POSITION_EST] > 0.0:
        if ist[HAS_PREV] == 0:
            push = False
        else:
            uh = (ist[U_HEAD] + 1) % usize
            for i in range(npos):
                u_buf[uh, i] = (p[axes[i]] - prev_p[axes[i]]) / T
            if orient:
                RRt = np.empty((3, 3))
                for i in range(3):
                    for j in range(3):
                        acc = 0.0
                        for c in range(3):
                            acc += R[i, c] * prev_R[j, c]
                        RRt[i, j] = acc
                log3(RRt, rot)
                for i in range(3):
                    u_buf[uh, npos + i] = rot[i] / T
    else:
        uh = (ist[U_HEAD] + 1) % usize
        for i in range(m):
            u_buf[uh, i] = st[XDOT, i]
    if push:
        ist[U_HEAD] = uh
        ist[U_COUNT] += 1
    ready = d < min(ist[U_COUNT], usize)
    if ready:
        i1 = (ist[U_HEAD] - (d - 1)) % usize
        i0 = (ist[U_HEAD] - d) % usize
        for i in range(m):
            raw = (u_buf[i1, i] - u_buf[i0, i]) / T
            if ist[FILTERED] == 1:
                st[EST, i] += cfg[BETA] * (raw - st[EST, i])
            else:
                st[EST, i] = raw
        ist[FILTERED] = 1
    for i in range(m):
        st[XDD, i] = st[EST, i]
    # TDE (eq. 18)
    fsize = fu_buf.shape[0]
    fcount = min(ist[FU_COUNT], fsize)
    fu_mean = cfg[FU_MEAN] > 0.0
    use = (fu_mean and ready and d < fcount) or ((not fu_mean) and ready and d - 1 < fcount)
    for i in range(m):
        if use:
            acc = 0.0
            for j in range(m):
                acc += m_bar[i, j] * st[XDD, j]
            fd = fu_buf[(ist[FU_HEAD] - (d - 1)) % fsize, i]
            if fu_mean:
                fd = 0.5 * (fd + fu_buf[(ist[FU_HEAD] - d) % fsize, i])
            st[N_HAT, i] = fd - acc
        else:
            st[N_HAT, i] = 0.0
    # super-twisting (eq. 21-22)
    if cfg[HAS_STA] > 0.0:
        th = 0.0
        for i in range(m):
            th += st[E, i] * st[E, i]
        th2 = 0.0
        for i in range(m):
            th2 += st[E_DOT, i] * st[E_DOT, i]
        theta_norm = math.sqrt(th + th2)
        lam1 = 2.0 * (cfg[G01] + cfg[G11] * theta_norm)
        lam2 = 2.0 * (cfg[G02] + cfg[G12] * theta_norm)
        cfg[LAMBDA1] = lam1
        cfg[LAMBDA2] = lam2
        ss = 0.0
        for i in range(m):
            ss += st[S, i] * st[S, i]
        norm = math.sqrt(ss)
        coef = T * lam2 / max(norm, cfg[EPS])
        for i in range(m):
            half = st[S, i] / math.sqrt(norm) if norm > 0.0 else 0.0
            st[DELTA_A, i] = lam1 * half - st[Y, i]
            st[Y, i] -= coef * st[S, i]
    # F_u (eq. 19) and torques (eq. 23)
    for i in range(m):
        acc = 0.0
        for j in range(m):
            acc += m_bar[i, j] * (st[A, j] + st[DELTA_A, j])
        st[F_U, i] = acc + st[N_HAT, i]
    for j in range(nv):
        acc = 0.0
        for i in range(m):
            acc += J6[rows[i], j] * st[F_U, i]
        tau[j] = acc
    if cfg[REDUNDANT] > 0.0:  # τ += τ0 − Jᵀ (J Jᵀ)⁻¹ J τ0 (Moore–Penrose projection)
        tau0 = np.empty(nv)
        for j in range(nv):
            tau0[j] = ns_k[j] * (posture[j] - q[j]) - ns_d[j] * v[j]
        jjt, rhs, lam = np.empty((m, m)), np.empty(m), np.empty(m)
        for i in range(m):
            acc = 0.0
            for j in range(nv):
                acc += J6[rows[i], j] * tau0[j]
            rhs[i] = acc
            for r in range(m):
                acc = 0.0
                for j in range(nv):
                    acc += J6[rows[i], j] * J6[rows[r], j]
                jjt[i, r] = acc
        if not spd_solve(jjt, rhs, lam):
            lam[:] = np.nan  # a singular task Jacobian: NaN torques stop the run
        for j in range(nv):
            acc = 0.0
            for i in range(m):
                acc += J6[rows[i], j] * lam[i]
            tau[j] += tau0[j] - acc
    # history
    fh = (ist[FU_HEAD] + 1) % fsize
    for i in range(m):
        fu_buf[fh, i] = st[F_U, i]
    ist[FU_HEAD] = fh
    ist[FU_COUNT] += 1
    for i in range(m):
        st[ALPHA_PREV, i] = st[ALPHA, i]
    if cfg[POSITION_EST] > 0.0:
        for i in range(3):
            prev_p[i] = p[i]
            for j in range(3):
                prev_R[i, j] = R[i, j]
        ist[HAS_PREV] = 1
    ist[K] = k + 1


# packed layout: one float buffer and one integer buffer, so a step passes few arguments
# (numba's dispatch costs ~0.2 µs per argument)
I_IST, I_ROWS = 0, 7
META_M, META_NV, META_NPOS, META_D, META_ORIENT = range(5)


def packed_sizes(m: int, nv: int, npos: int, d: int) -> tuple[list[tuple[str, tuple]], int]:
    """Names, shapes and the total length of the float buffer's blocks."""
    blocks = [
        ("st", (N_ROWS, m)), ("fu_buf", (d + 1, m)), ("u_buf", (d + 1, m)), ("prm", (5, m)),
        ("m_bar", (m, m)), ("cfg", (N_CFG,)), ("ns_k", (nv,)), ("ns_d", (nv,)),
        ("posture", (nv,)), ("prev_p", (3,)), ("prev_R", (3, 3)),
    ]
    total = sum(int(np.prod(s)) for _, s in blocks)
    return blocks, total


@njit(cache=True)
def tde_step_packed(J6, p, R, v, q, f_e, xr, xrd, xrdd, Rd, W, iw, meta, tau):  # pragma: no cover
    """:func:`tde_step` with its state in one float buffer ``W`` and one int buffer ``iw``.

    ``p`` and ``R`` are the end-effector frame's world position and rotation (read, not kept:
    they may be views of Pinocchio's ``Data``).
    """
    W, iw, J6, p, R, v, q = borrowed(W), borrowed(iw), borrowed(J6), borrowed(p), borrowed(R), \
        borrowed(v), borrowed(q)
    f_e, xr, xrd, xrdd, Rd, tau = borrowed(f_e), borrowed(xr), borrowed(xrd), borrowed(xrdd), \
        borrowed(Rd), borrowed(tau)
    m, nv, npos, d = meta[META_M], meta[META_NV], meta[META_NPOS], meta[META_D]
    o = 0
    st = block(W, o, (N_ROWS, m))
    o += N_ROWS * m
    fu_buf = block(W, o, (d + 1, m))
    o += (d + 1) * m
    u_buf = block(W, o, (d + 1, m))
    o += (d + 1) * m
    prm = block(W, o, (5, m))
    o += 5 * m
    m_bar = block(W, o, (m, m))
    o += m * m
    cfg = W[o:o + N_CFG]
    o += N_CFG
    ns_k = W[o:o + nv]
    o += nv
    ns_d = W[o:o + nv]
    o += nv
    posture = W[o:o + nv]
    o += nv
    prev_p = W[o:o + 3]
    o += 3
    prev_R = block(W, o, (3, 3))
    ist = iw[I_IST:I_IST + 7]
    rows = iw[I_ROWS:I_ROWS + m]
    axes = iw[I_ROWS + m:I_ROWS + m + npos]
    tde_step(J6, rows, p, R, v, q, f_e, xr, xrd, xrdd, Rd, axes, meta[META_ORIENT] == 1,
             st, ist, fu_buf, u_buf, prm, m_bar, cfg, ns_k, ns_d, posture, prev_p, prev_R, tau)
