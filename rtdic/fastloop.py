"""The compiled closed loop: the default path of :func:`rtdic.simulation.simulate`.

Per control sample the Python loop does only what must stay Python — build the
:class:`~rtdic.task_space.Reference` and call ``controller.step`` (any object with that method,
so the interface stays plant-independent) — and then one compiled call, :func:`_interval`,
does everything else for the sample:

1. the torque checks of the reference loop;
2. the plant's first integrator stage at ``(q_k, v_k, τ_k)``, which *is* the true acceleration
   ``q̈(t_k)`` that ``η`` needs (no extra ABA), with the frame's classical acceleration from the
   same pass; ``η`` (eq. 11) and ``∫η dt``; the log row ``k``;
3. the remaining integrator stages, exactly those of :func:`rtdic.fastplant.fast_advance`;
4. the measurement at ``t_{k+1}`` (task coordinates, errors, contact force, null-space drift),
   written straight into the preallocated log, whose arrays the controller then reads as views.

The reference ``x_d, ẋ_d, ẍ_d``, the wall and the disturbance on the half-step grid, the
force noise and the ideal impedance response (:func:`_ideal_chunk`, which does not depend on
the robot) are computed vectorised, :data:`CHUNK` samples at a time, so memory is the log plus
a constant. Nothing of the law is skipped: the per-sample loop of
``simulate(..., reference=True)`` is the plain reference, and a test checks that both give the
same trajectories.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
from numba import njit

from rtdic.borrow import block, borrowed, borrowed_readonly
from rtdic.controllers.kernel import log3
from rtdic.dense import spd_solve
from rtdic.errors import DimensionError
from rtdic.fastplant import (
    INTEGRATOR_CODES,
    ContactParams,
    FastPlantModel,
    _contact_wrench,
    _Work,
    integrate_step,
    kinematics_body,
    rk_stage_state,
    stage_body,
)
from rtdic.task_space import Reference

if TYPE_CHECKING:
    from rtdic.controllers.base import Controller
    from rtdic.controllers.gains import TargetImpedance
    from rtdic.simulation import Plant
    from rtdic.trajectory import TaskTrajectory

#: Log fields the compiled loop writes, in the order of their offsets in the integer buffer.
FIELDS = ("t", "q", "v", "tau", "x", "x_d", "x_ideal", "e", "e_dot", "e_ideal", "xddot", "eta",
          "F_e", "F_e_measured", "d_x", "x_e", "s", "nullspace_drift")
(_T, _Q, _V, _TAU, _X, _XD, _XID, _E, _EDOT, _EID, _XDD, _ETA, _FE, _FM, _DX, _XE, _S,
 _DRIFT) = range(len(FIELDS))

#: Samples whose reference, wall, disturbance and ideal response are computed at once.
CHUNK = 1024

#: Return codes of :func:`_interval`.
OK, BAD_TORQUE, NAN_STATE, FAST_JOINT = range(4)

# scalar entries of the integer buffer
(_NJ, _NV, _NQ, _M, _NPOS, _ORIENT, _EE_JOINT, _KIND, _DAMPED, _UNILATERAL, _INTEGRATOR,
 _NSUB, _NSAMPLES, _REDUNDANT, _HAS_WALL, _STRIDE) = range(16)
_NI = 16

_JIT = {"cache": True, "error_model": "numpy"}
_INLINE = {**_JIT, "inline": "always"}


class _Loop(NamedTuple):
    """Views of the packed buffers inside the kernels (never crosses into Python)."""

    model: FastPlantModel
    contact: ContactParams
    work: _Work
    ee_rotation: np.ndarray  # frame rotation in its parent joint's frame (3, 3)
    rows: np.ndarray  # task rows of a 6-row LOCAL_WORLD_ALIGNED vector (m,)
    chain: np.ndarray  # 1 for the joints that move the end effector (nj,)
    log: np.ndarray  # offset in the log buffer (row 0, −1 if absent) and width (row 1) of
    # each field of FIELDS
    scal: np.ndarray  # T, dt, max_torque, max_velocity
    kp: np.ndarray
    kd: np.ndarray
    inv_mm: np.ndarray
    Rd: np.ndarray  # desired orientation (pose tasks) (3, 3)
    q0: np.ndarray  # initial configuration (null-space drift)
    s_int: np.ndarray  # ∫η dt
    eta_prev: np.ndarray
    e_id: np.ndarray  # ideal impedance state
    ed_id: np.ndarray
    stages: np.ndarray  # RK4 stage states and accelerations (10, nv)
    tmp: np.ndarray  # task-space scratch (8, m)
    ee6: np.ndarray  # (2, 3) scratch for contact evaluations
    w6: np.ndarray  # 6-vector scratch
    acc6: np.ndarray  # the frame's classical acceleration (6,)
    rot3: np.ndarray  # 3×3 scratch (2, 3, 3)


@njit(**_INLINE)
def _unpack(W: np.ndarray, iw: np.ndarray) -> _Loop:  # pragma: no cover - compiled
    """Views of ``W`` and ``iw`` in the order :func:`_pack` wrote them (borrowed blocks)."""
    nj, nv, nq, m, p = iw[_NJ], iw[_NV], iw[_NQ], iw[_M], iw[_NPOS]
    o = _NI
    # the model typed read-only, as FastPlantModel's own arrays: one compiled stage_body
    parents = borrowed_readonly(block(iw, o, (nj,)))
    prismatic = borrowed_readonly(block(iw, o + nj, (nj,)))
    idx_v = borrowed_readonly(block(iw, o + 2 * nj, (nj,)))
    o += 3 * nj
    axes, rows, chain = block(iw, o, (p,)), block(iw, o + p, (m,)), block(iw, o + p + m, (nj,))
    o += p + m + nj
    log = block(iw, o, (2, len(FIELDS)))
    f = 0
    axis = borrowed_readonly(block(W, f, (nj, 3)))
    rotation = borrowed_readonly(block(W, f + 3 * nj, (nj, 3, 3)))
    translation = borrowed_readonly(block(W, f + 12 * nj, (nj, 3)))
    inertia = borrowed_readonly(block(W, f + 15 * nj, (nj, 6, 6)))
    f += 51 * nj
    armature = borrowed_readonly(block(W, f, (nv,)))
    gravity = borrowed_readonly(block(W, f + nv, (6,)))
    ee_translation = borrowed_readonly(block(W, f + nv + 6, (3,)))
    ee_rotation = block(W, f + nv + 9, (3, 3))
    f += nv + 18
    model = FastPlantModel(parents, prismatic, idx_v, axis, rotation, translation, inertia,
                           armature, gravity, iw[_EE_JOINT], ee_translation)
    contact = ContactParams(iw[_KIND], axes, iw[_ORIENT] == 1, block(W, f, (p,)),
                            block(W, f + p, (p,)), block(W, f + 2 * p, (p,)), iw[_DAMPED] == 1,
                            iw[_UNILATERAL] == 1, block(W, f + 3 * p, (3,)), W[f + 3 * p + 3],
                            W[f + 3 * p + 4])
    f += 3 * p + 5
    scal = block(W, f, (4,))
    kp, kd, inv_mm = block(W, f + 4, (m,)), block(W, f + 4 + m, (m,)), \
        block(W, f + 4 + 2 * m, (m,))
    f += 4 + 3 * m
    Rd, q0 = block(W, f, (3, 3)), block(W, f + 9, (nq,))
    f += 9 + nq
    s_int, eta_prev = block(W, f, (m,)), block(W, f + m, (m,))
    e_id, ed_id = block(W, f + 2 * m, (m,)), block(W, f + 3 * m, (m,))
    f += 4 * m
    work = _Work(
        block(W, f, (nj, 6, 6)), block(W, f + 36 * nj, (nj, 3, 3)), block(W, f + 45 * nj, (nj, 3)),
        block(W, f + 48 * nj, (nj, 6)), block(W, f + 54 * nj, (nj, 6)),
        block(W, f + 60 * nj, (nj, 6)), block(W, f + 66 * nj, (nj, 6, 6)),
        block(W, f + 102 * nj, (nj, 6)), block(W, f + 108 * nj, (nj,)),
        block(W, f + 109 * nj, (nj,)), block(W, f + 110 * nj, (3, 6, 6)),
        block(W, f + 110 * nj + 108, (4, 6)), block(W, f + 110 * nj + 132, (2, 3)),
        block(W, f + 110 * nj + 138, (6,)),
    )
    f += 110 * nj + 144
    stages, tmp = block(W, f, (10, nv)), block(W, f + 10 * nv, (8, m))
    f += 10 * nv + 8 * m
    ee6, w6, acc6 = block(W, f, (2, 3)), block(W, f + 6, (6,)), block(W, f + 12, (6,))
    rot3 = block(W, f + 18, (2, 3, 3))
    return _Loop(model, contact, work, ee_rotation, rows, chain, log, scal, kp, kd,
                 inv_mm, Rd, q0, s_int, eta_prev, e_id, ed_id, stages, tmp, ee6, w6, acc6, rot3)


def _float_size(nj: int, nv: int, nq: int, m: int, p: int) -> int:
    """Length of the float buffer :func:`_unpack` reads."""
    return (51 * nj + nv + 18) + (3 * p + 5) + (4 + 3 * m) + (9 + nq) + 4 * m \
        + (110 * nj + 144) + 10 * nv + 8 * m + 36


@njit(**_INLINE)
def _row(LOG: np.ndarray, log: np.ndarray, field: int, k: int) -> np.ndarray:  # pragma: no cover
    """Row ``k`` of a log field (a view); ``log`` is :attr:`_Loop.log`."""
    o, w = log[0, field], log[1, field]
    return LOG[o + k * w : o + (k + 1) * w]


@njit(**_INLINE)
def _grids(G: np.ndarray, i: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # pragma: no cover
    """Wall location, its velocity and the disturbance on the half-step grid of sample ``i``.

    ``G`` is ``(6, rows, 2n+1, m)``: wall, its velocity, disturbance, reference position, its
    velocity (position blocks use the first ``p`` columns), zeros (no disturbance).
    """
    return G[0, i], G[1, i], G[2, i]


@njit(**_INLINE)
def _task_force(lp: _Loop, iw: np.ndarray, G: np.ndarray, i: int, j: int,
                out: np.ndarray) -> None:  # pragma: no cover - compiled
    """Contact force in task coordinates at the end-effector state in ``lp.ee6``, grid ``j``."""
    m, p = iw[_M], iw[_NPOS]
    _contact_wrench(lp.contact, lp.ee6, G[0, i], G[1, i], G[5, i], j, lp.w6)  # no disturbance
    for r in range(m):
        out[r] = lp.w6[lp.contact.axes[r]] if r < p else 0.0


@njit(**_JIT)
def _measure_body(lp: _Loop, iw: np.ndarray, k: int, i: int, LOG: np.ndarray, G: np.ndarray,
                  RF: np.ndarray) -> None:  # pragma: no cover - compiled; equivalence tested
    """Log row ``k`` from ``(q_k, v_k)``: ``t, x, e, ė, F_e, F_e_measured, d_x, x_e``, drift."""
    mdl, w = lp.model, lp.work
    m, p, nv = iw[_M], iw[_NPOS], iw[_NV]
    q, v = _row(LOG, lp.log, _Q, k), _row(LOG, lp.log, _V, k)
    kinematics_body(mdl, q, v, w)
    LOG[lp.log[0, _T] + k] = k * lp.scal[0]
    x, e, ed = _row(LOG, lp.log, _X, k), _row(LOG, lp.log, _E, k), _row(LOG, lp.log, _EDOT, k)
    xd, xd_dot = _row(LOG, lp.log, _XD, k), RF[i, 0]
    axes = lp.contact.axes
    for r in range(p):
        x[r] = w.ee[0, axes[r]]
        e[r] = xd[r] - w.ee[0, axes[r]]
        ed[r] = xd_dot[r] - w.ee[1, axes[r]]
    if iw[_ORIENT] == 1:
        R, RdRt, rot, j = lp.rot3[0], lp.rot3[1], lp.w6[:3], mdl.ee_joint
        for r in range(3):  # world rotation of the frame: oR_joint · R_frame
            for c in range(3):
                R[r, c] = (w.oR[j, r, 0] * lp.ee_rotation[0, c]
                           + w.oR[j, r, 1] * lp.ee_rotation[1, c]
                           + w.oR[j, r, 2] * lp.ee_rotation[2, c])
        log3(R, rot)
        for r in range(3):
            x[p + r] = rot[r]
        for r in range(3):
            for c in range(3):
                RdRt[r, c] = lp.Rd[r, 0] * R[c, 0] + lp.Rd[r, 1] * R[c, 1] + lp.Rd[r, 2] * R[c, 2]
        log3(RdRt, rot)
        for r in range(3):
            e[p + r] = rot[r]
        for r in range(3):
            ed[p + r] = xd_dot[p + r] - (w.oR[j, r, 0] * w.vel[j, 3] + w.oR[j, r, 1] * w.vel[j, 4]
                                         + w.oR[j, r, 2] * w.vel[j, 5])
    for r in range(3):
        lp.ee6[0, r], lp.ee6[1, r] = w.ee[0, r], w.ee[1, r]
    fe, fm = _row(LOG, lp.log, _FE, k), _row(LOG, lp.log, _FM, k)
    xe, _, d = _grids(G, i)
    _task_force(lp, iw, G, i, 0, fe)
    for r in range(m):  # the measured force: noise (pre-filled) + F_e, no measured moment
        fm[r] = fm[r] + fe[r] if r < p else 0.0
    dx, xe_log = _row(LOG, lp.log, _DX, k), _row(LOG, lp.log, _XE, k)
    for r in range(m):
        dx[r] = d[0, r]
    for r in range(p):
        xe_log[r] = xe[0, r] if iw[_HAS_WALL] == 1 else 0.0
    if iw[_REDUNDANT] == 1:
        LOG[lp.log[0, _DRIFT] + k] = _nullspace_drift(lp, q, nv, m)


@njit(**_INLINE)
def _nullspace_drift(lp: _Loop, q: np.ndarray, nv: int, m: int) -> float:  # pragma: no cover
    """``‖dq − Jᵀ (J Jᵀ)⁻¹ J dq‖``, ``dq = q − q0``, ``J`` from the kinematics in ``lp.work``."""
    mdl, w = lp.model, lp.work
    J6 = np.zeros((6, nv))
    for i in range(1, mdl.parents.shape[0]):
        if lp.chain[i] == 0:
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
    dq = np.empty(nv)
    for j in range(nv):
        dq[j] = q[j] - lp.q0[j]
    jjt, jdq, lam = np.empty((m, m)), np.empty(m), np.empty(m)
    for a in range(m):
        acc = 0.0
        for j in range(nv):
            acc += J6[lp.rows[a], j] * dq[j]
        jdq[a] = acc
        for b in range(m):
            acc = 0.0
            for j in range(nv):
                acc += J6[lp.rows[a], j] * J6[lp.rows[b], j]
            jjt[a, b] = acc
    if not spd_solve(jjt, jdq, lam):
        return math.nan
    total = 0.0
    for j in range(nv):
        acc = dq[j]
        for a in range(m):
            acc -= J6[lp.rows[a], j] * lam[a]
        total += acc * acc
    return math.sqrt(total)


@njit(**_INLINE)
def _ee_acceleration(mdl: FastPlantModel, oR: np.ndarray, op: np.ndarray, acc: np.ndarray,
                     vel: np.ndarray, a: np.ndarray,
                     out: np.ndarray) -> None:  # pragma: no cover - compiled
    """World classical acceleration ``[p̈; ω̇]`` of the frame after a forward-dynamics pass.

    ``acc`` (the ABA's ``work.acc``) then holds the spatial accelerations plus the transported
    ``−g`` of the root (the ABA's gravity trick); adding ``X_{0→j} g`` back gives Pinocchio's
    ``data.a``, and the classical acceleration of the frame origin ``p_f`` is
    ``a + α × p_f + ω × (v + ω × p_f)``. ``a`` is scratch.
    """
    j, pf, g = mdl.ee_joint, mdl.ee_translation, mdl.gravity
    gl0 = g[0] - (op[j, 1] * g[5] - op[j, 2] * g[4])  # linear part of g at the joint
    gl1 = g[1] - (op[j, 2] * g[3] - op[j, 0] * g[5])
    gl2 = g[2] - (op[j, 0] * g[4] - op[j, 1] * g[3])
    for r in range(3):
        a[r] = acc[j, r] + oR[j, 0, r] * gl0 + oR[j, 1, r] * gl1 + oR[j, 2, r] * gl2
        a[3 + r] = acc[j, 3 + r] + oR[j, 0, r] * g[3] + oR[j, 1, r] * g[4] + oR[j, 2, r] * g[5]
    wx, wy, wz = vel[j, 3], vel[j, 4], vel[j, 5]
    vp0 = vel[j, 0] + wy * pf[2] - wz * pf[1]
    vp1 = vel[j, 1] + wz * pf[0] - wx * pf[2]
    vp2 = vel[j, 2] + wx * pf[1] - wy * pf[0]
    ap0 = a[0] + a[4] * pf[2] - a[5] * pf[1] + wy * vp2 - wz * vp1
    ap1 = a[1] + a[5] * pf[0] - a[3] * pf[2] + wz * vp0 - wx * vp2
    ap2 = a[2] + a[3] * pf[1] - a[4] * pf[0] + wx * vp1 - wy * vp0
    for r in range(3):
        out[r] = oR[j, r, 0] * ap0 + oR[j, r, 1] * ap1 + oR[j, r, 2] * ap2
        out[3 + r] = oR[j, r, 0] * a[3] + oR[j, r, 1] * a[4] + oR[j, r, 2] * a[5]


@njit(**_JIT)
def _interval(k: int, i: int, tau: np.ndarray, s: np.ndarray, has_s: bool, W: np.ndarray,
              iw: np.ndarray, LOG: np.ndarray, G: np.ndarray,
              RF: np.ndarray) -> int:  # pragma: no cover - compiled; equivalence tested
    """Sample ``k`` (local index ``i`` of the chunk) after the controller gave ``τ_k``.

    Returns :data:`OK` or the reason to stop (:data:`BAD_TORQUE` before anything of row ``k``
    is logged; :data:`NAN_STATE`, :data:`FAST_JOINT` after row ``k`` and the plant steps).
    ``k = −1`` only measures sample 0 (one kernel keeps the compile time down).
    """
    lp = _unpack(W, iw)
    iw, LOG, G, RF = borrowed(iw), borrowed(LOG), borrowed(G), borrowed(RF)
    tau, s = borrowed(tau), borrowed(s)
    if k < 0:
        _measure_body(lp, iw, 0, 0, LOG, G, RF)
        return OK
    mdl, c, w, st = lp.model, lp.contact, lp.work, lp.stages
    nv, dt, integrator = iw[_NV], lp.scal[1], iw[_INTEGRATOR]
    big = 0.0
    for j in range(nv):
        if not math.isfinite(tau[j]):
            return BAD_TORQUE
        big = max(big, abs(tau[j]))
    if big > lp.scal[2]:
        return BAD_TORQUE
    last = k == iw[_NSAMPLES] - 1
    q, v = _row(LOG, lp.log, _Q, k), _row(LOG, lp.log, _V, k)
    qn, vn = q, v  # the last sample only evaluates the first stage, in place
    if not last:
        qn, vn = _row(LOG, lp.log, _Q, k + 1), _row(LOG, lp.log, _V, k + 1)
        for j in range(nv):
            qn[j], vn[j] = q[j], v[j]
    xe, xe_dot, d = _grids(G, i)
    n_steps, n_stages = (1, 1) if last else (iw[_NSUB], 4 if integrator == 0 else 1)
    for step in range(n_steps):  # the plant, as fastplant.fast_advance
        for stage in range(n_stages):  # one call site: the ABA is inlined once
            qs, vs, half = rk_stage_state(stage, dt, qn, vn, st)
            stage_body(mdl, c, qs, vs, tau, xe, xe_dot, d, 2 * step + half, w, st[6 + stage])
            if step == 0 and stage == 0:  # the pass at (q_k, v_k, τ_k): the true q̈(t_k)
                _ee_acceleration(mdl, w.oR, w.op, w.acc, w.vel, lp.w6, lp.acc6)
                _log_sample(k, tau, s, has_s, RF[i, 1], lp.acc6, LOG, lp.log, lp.rows, lp.kp,
                            lp.kd, lp.inv_mm, lp.s_int, lp.eta_prev, lp.scal[0])
        if not last:
            integrate_step(integrator, dt, qn, vn, st)
    if last:
        return OK
    fast = False
    for j in range(nv):
        if not (math.isfinite(qn[j]) and math.isfinite(vn[j])):
            return NAN_STATE
        fast = fast or abs(vn[j]) > lp.scal[3]
    if fast:
        return FAST_JOINT
    _measure_body(lp, iw, k + 1, i + 1, LOG, G, RF)
    return OK


@njit(**_INLINE)
def _log_sample(k: int, tau: np.ndarray, s: np.ndarray, has_s: bool, xdd_ref: np.ndarray,
                acc6: np.ndarray, LOG: np.ndarray, log: np.ndarray, rows: np.ndarray,
                kp: np.ndarray, kd: np.ndarray, inv_mm: np.ndarray, s_int: np.ndarray,
                eta_prev: np.ndarray, T: float) -> None:  # pragma: no cover - compiled
    """``τ``, ``ẍ``, ``η`` (eq. 11), ``∫η dt`` and ``s`` of row ``k``.

    ``acc6`` is the frame's classical acceleration under ``τ_k``; plain arrays, see
    :func:`_ideal_rhs`.
    """
    m, nv = rows.shape[0], tau.shape[0]
    xdd, eta = _row(LOG, log, _XDD, k), _row(LOG, log, _ETA, k)
    e, ed, fe = _row(LOG, log, _E, k), _row(LOG, log, _EDOT, k), _row(LOG, log, _FE, k)
    for r in range(m):
        xdd[r] = acc6[rows[r]]
        eta[r] = (xdd_ref[r] - xdd[r]) + kd[r] * ed[r] + kp[r] * e[r] + inv_mm[r] * fe[r]
        if k > 0:
            s_int[r] += 0.5 * T * (eta[r] + eta_prev[r])
        eta_prev[r] = eta[r]
    tr, sr = _row(LOG, log, _TAU, k), _row(LOG, log, _S, k)
    for j in range(nv):
        tr[j] = tau[j]
    for r in range(m):
        sr[r] = s[r] if has_s else s_int[r]


@njit(**_INLINE)
def _ideal_rhs(kp: np.ndarray, kd: np.ndarray, inv_mm: np.ndarray, c: ContactParams,
               wall: bool, G: np.ndarray, i: int, j: int, e: np.ndarray, ed: np.ndarray,
               ee6: np.ndarray, w6: np.ndarray, out: np.ndarray) -> None:  # pragma: no cover
    """``ë = −K_d ė − K_p e − M_m⁻¹ F_e(x_d − e, ẋ_d − ė)`` at grid point ``j``.

    The wall acts on the position axes only. (Plain arrays, not the whole :class:`_Loop`:
    every inlined use of that large tuple costs a copy.)
    """
    m, p = e.shape[0], c.axes.shape[0]
    for r in range(m):
        out[r] = -kd[r] * ed[r] - kp[r] * e[r]
    if not wall:
        return
    for r in range(p):  # the ideal position and velocity x_d − e, ẋ_d − ė
        ee6[0, c.axes[r]] = G[3, i, j, r] - e[r]
        ee6[1, c.axes[r]] = G[4, i, j, r] - ed[r]
    _contact_wrench(c, ee6, G[0, i], G[1, i], G[5, i], j, w6)  # G[5]: no disturbance
    for r in range(p):
        out[r] -= inv_mm[r] * w6[c.axes[r]]


@njit(**_JIT)
def _ideal_chunk(k0: int, k1: int, W: np.ndarray, iw: np.ndarray, LOG: np.ndarray,
                 G: np.ndarray) -> None:  # pragma: no cover - compiled; equivalence tested
    """The ideal impedance response for samples ``k0 … k1−1``, as ``IdealImpedance.advance``.

    Writes ``e_ideal`` and ``x_ideal = x_d − e_ideal`` and advances the state in ``W``.
    """
    lp = _unpack(W, iw)
    iw, LOG, G = borrowed(iw), borrowed(LOG), borrowed(G)
    m, n, dt = iw[_M], iw[_NSUB], lp.scal[1]
    e, ed, tmp = lp.e_id, lp.ed_id, lp.tmp
    a1, a2, a3, a4, ue, ued = tmp[0], tmp[1], tmp[2], tmp[3], tmp[4], tmp[6]
    kp, kd, inv_mm, c, ee6, w6 = lp.kp, lp.kd, lp.inv_mm, lp.contact, lp.ee6, lp.w6
    wall = iw[_HAS_WALL] == 1
    for k in range(k0, k1):
        i = k - k0
        eid, xid = _row(LOG, lp.log, _EID, k), _row(LOG, lp.log, _XID, k)
        xd = _row(LOG, lp.log, _XD, k)
        for r in range(m):
            eid[r] = e[r]
            xid[r] = xd[r] - e[r]
        if k == iw[_NSAMPLES] - 1:
            break
        for step in range(n):
            for stage in range(4):  # RK4 as IdealImpedance.advance; one call site of the rhs
                if stage == 0:
                    for r in range(m):
                        ue[r], ued[r] = e[r], ed[r]
                elif stage == 1:
                    for r in range(m):
                        ue[r], ued[r] = e[r] + 0.5 * dt * ed[r], ed[r] + 0.5 * dt * a1[r]
                elif stage == 2:
                    for r in range(m):
                        ue[r] = e[r] + 0.5 * dt * (ed[r] + 0.5 * dt * a1[r])
                        ued[r] = ed[r] + 0.5 * dt * a2[r]
                else:
                    for r in range(m):
                        ue[r] = e[r] + dt * (ed[r] + 0.5 * dt * a2[r])
                        ued[r] = ed[r] + dt * a3[r]
                _ideal_rhs(kp, kd, inv_mm, c, wall, G, i, 2 * step + (stage + 1) // 2, ue, ued,
                           ee6, w6, tmp[stage])
            for r in range(m):
                e[r] = e[r] + dt * ed[r] + dt * dt / 6.0 * (a1[r] + a2[r] + a3[r])
                ed[r] = ed[r] + dt / 6.0 * (a1[r] + 2 * a2[r] + 2 * a3[r] + a4[r])


# ------------------------------------------------------------------------------ Python driver
def supported(plant: Plant, fields: dict[str, tuple[int, ...]]) -> bool:
    """Whether the compiled loop can run this plant and log exactly these fields."""
    required = set(FIELDS) - {"nullspace_drift"}
    return plant.fast_plant is not None and required <= set(fields) <= set(FIELDS)


def _pack(plant: Plant, impedance: TargetImpedance, trajectory: TaskTrajectory,
          q0: np.ndarray, T: float, n_samples: int, n_sub: int, log_off: np.ndarray,
          log_w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The float and integer buffers of :func:`_unpack`."""
    robot, task, settings = plant.robot, plant.robot.task, plant.settings
    fast = plant.fast_plant
    assert fast is not None  # checked by supported()
    mdl, c = fast.model, fast.contact
    nj, nv, nq, m, p = robot.model.njoints, robot.nv, robot.nq, task.dim, task.n_position
    chain = np.zeros(nj, dtype=np.int64)
    j = mdl.ee_joint
    while j > 0:
        chain[j], j = 1, mdl.parents[j]
    frame = robot.model.frames[robot.frame_id]
    ints = np.concatenate([
        [nj, nv, nq, m, p, int(task.orientation), mdl.ee_joint, c.kind, int(c.damped),
         int(c.unilateral), INTEGRATOR_CODES[settings.integrator], n_sub, n_samples,
         int(log_off[_DRIFT] >= 0), int(plant.environment.location is not None), 2 * n_sub + 1],
        mdl.parents, mdl.prismatic.astype(np.int64), mdl.idx_v, c.axes, task.rows, chain,
        log_off, log_w,
    ]).astype(np.int64)
    rd = np.eye(3) if trajectory.rotation is None else trajectory.rotation
    floats = np.concatenate([
        mdl.axis.ravel(), mdl.rotation.ravel(), mdl.translation.ravel(), mdl.inertia.ravel(),
        mdl.armature, mdl.gravity, mdl.ee_translation,
        np.asarray(frame.placement.rotation, dtype=float).ravel(),
        c.stiffness, c.damping, c.direction, c.normal, [c.plane_stiffness, c.plane_damping],
        [T, settings.dt, settings.max_torque, settings.max_velocity],
        impedance.K_p, impedance.K_d, 1.0 / impedance.M_m, np.asarray(rd, dtype=float).ravel(),
        q0, np.zeros(_float_size(nj, nv, nq, m, p) - (51 * nj + nv + 18) - (3 * p + 5)
                     - (4 + 3 * m) - (9 + nq)),
    ]).astype(float)
    return floats, ints


class _Chunks:
    """The vectorised inputs of one chunk of samples (wall, disturbance, reference, noise)."""

    def __init__(self, plant: Plant, trajectory: TaskTrajectory, T: float, n_sub: int,
                 n_samples: int, xd_log: np.ndarray, fm_log: np.ndarray):
        self.plant, self.trajectory = plant, trajectory
        self.T, self.n_sub, self.n_samples = T, n_sub, n_samples
        self.xd_log, self.fm_log = xd_log, fm_log
        self.offsets = 0.5 * plant.settings.dt * np.arange(2 * n_sub + 1)
        self.rng = np.random.default_rng(plant.settings.seed)
        self.G: np.ndarray | None = None
        self.RF: np.ndarray | None = None
        self.filled = 0  # log rows of x_d and the noise written so far

    def make(self, k0: int, k1: int) -> tuple[np.ndarray, np.ndarray]:
        """``G`` ``(6, rows, 2n+1, m)`` (see :func:`_grids`) and ``RF`` ``(rows, 2, m)``.

        ``RF`` holds ``ẋ_d, ẍ_d``; the rows are samples ``k0 … k1`` (``k1`` included when it
        exists: the last interval measures it).
        """
        plant, traj, task = self.plant, self.trajectory, self.plant.robot.task
        p, m = task.n_position, task.dim
        k_end = min(k1 + 1, self.n_samples)
        ks = np.arange(k0, k_end)
        t = ks * self.T
        ts = (t[:, None] + self.offsets[None, :]).ravel()
        rows, stride = k_end - k0, 2 * self.n_sub + 1
        G = np.zeros((6, rows, stride, m))
        loc = plant.environment.location
        if loc is not None:
            xe, xe_dot, _ = loc.sample_many(ts)
            G[0, :, :, :p] = xe.reshape(rows, stride, p)
            G[1, :, :, :p] = xe_dot.reshape(rows, stride, p)
        G[2] = plant.disturbance.many(ts).reshape(rows, stride, m)
        xd, xd_dot, _ = traj.path.sample_many(ts)
        G[3, :, :, :p] = xd.reshape(rows, stride, p)
        G[4, :, :, :p] = xd_dot.reshape(rows, stride, p)
        x, xdot, xddot = traj.sample_many(t)
        RF = np.empty((rows, 2, m))
        RF[:, 0], RF[:, 1] = xdot, xddot
        if self.G is not None and self.RF is not None and k0 > 0:
            # sample k0 was measured with the previous chunk's last row: keep it bit for bit
            G[:, 0], RF[0] = self.G[:, -1], self.RF[-1]
        # rows measured in this chunk (sample k1 is measured by the last interval), in order,
        # so that the noise is the reference loop's sequence of draws
        new = slice(self.filled, k_end)
        self.xd_log[new] = x[self.filled - k0 :]
        noise = plant.settings.force_noise_std
        count = k_end - self.filled
        self.fm_log[new] = self.rng.normal(0.0, noise, (count, m)) if noise > 0 else 0.0
        self.filled = k_end
        self.G, self.RF = G, RF
        return G, RF


def run(
    plant: Plant, controller: Controller, trajectory: TaskTrajectory, impedance: TargetImpedance,
    n_samples: int, n_sub: int, q0: np.ndarray, v0: np.ndarray,
    shapes: dict[str, tuple[int, ...]], progress: Callable[[float], None] | None = None,
) -> tuple[dict[str, np.ndarray], bool, str]:
    """The closed loop of :func:`rtdic.simulation.simulate` with the compiled interval.

    Args:
        plant: a plant with a compiled model (:func:`supported`).
        controller: any controller; it has been reset.
        trajectory: the reference.
        impedance: target impedance for ``η`` and the ideal response.
        n_samples: number of control samples.
        n_sub: plant steps per control period.
        q0: initial configuration.
        v0: initial velocity.
        shapes: the log fields and their per-sample shapes (a subset of :data:`FIELDS`).
        progress: called with the fraction done, about 100 times.

    Returns:
        ``(arrays, diverged, reason)``, the arrays truncated after a divergence.
    """
    T = controller.period
    robot = plant.robot
    nv, m = robot.nv, robot.task.dim
    sizes = {k: int(np.prod(s, dtype=np.int64)) for k, s in shapes.items()}
    log_off = np.full(len(FIELDS), -1, dtype=np.int64)
    log_w = np.zeros(len(FIELDS), dtype=np.int64)
    LOG = np.full(n_samples * sum(sizes.values()), np.nan)
    arrays: dict[str, np.ndarray] = {}
    o = 0
    for key, shape in shapes.items():
        f = FIELDS.index(key)
        log_off[f], log_w[f] = o, sizes[key]
        arrays[key] = LOG[o : o + n_samples * sizes[key]].reshape(n_samples, *shape)
        o += n_samples * sizes[key]
    W, iw = _pack(plant, impedance, trajectory, q0, T, n_samples, n_sub, log_off, log_w)
    Q, V, FM, XD = arrays["q"], arrays["v"], arrays["F_e_measured"], arrays["x_d"]
    Q[0], V[0] = q0, v0
    dummy = np.zeros(max(m, nv))
    chunks = _Chunks(plant, trajectory, T, n_sub, n_samples, XD, FM)
    k0, k1 = 0, min(CHUNK, n_samples)
    G, RF = chunks.make(k0, k1)
    _interval(-1, 0, dummy, dummy, False, W, iw, LOG, G, RF)  # measures sample 0
    lp_e, lp_ed = _state_views(W, iw)
    lp_e[:], lp_ed[:] = arrays["e"][0], arrays["e_dot"][0]
    _ideal_chunk(k0, k1, W, iw, LOG, G)
    rotation, vshape, sshape = trajectory.rotation, (nv,), (m,)
    step, every = controller.step, max(1, n_samples // 100)
    diverged, reason, k_done = False, "", -1
    for k in range(n_samples):
        if k == k1:
            k0, k1 = k1, min(k1 + CHUNK, n_samples)
            G, RF = chunks.make(k0, k1)
            _ideal_chunk(k0, k1, W, iw, LOG, G)
        if k == k0:  # the chunk's inputs as row views, made in one pass
            rows = zip(Q[k0:k1], V[k0:k1], FM[k0:k1], XD[k0:k1], RF[:, 0], RF[:, 1],
                       strict=False)
            inputs = [(q, v, f, Reference(x, xd, xdd, rotation)) for q, v, f, x, xd, xdd in rows]
        i = k - k0
        t = k * T
        q, v, f, ref = inputs[i]
        try:
            tau = step(t, q, v, f, ref)
        except ArithmeticError as err:  # e.g. a singular Cartesian model
            diverged, reason = True, f"t = {t:.4f} s: controller failed: {err}"
            break
        if type(tau) is not np.ndarray or tau.dtype != np.float64 or tau.shape != vshape:
            tau = _torque(tau, nv)
        s = controller.signals.get("s")
        if s is None:
            code = _interval(k, i, tau, dummy, False, W, iw, LOG, G, RF)
        else:
            if type(s) is not np.ndarray or s.dtype != np.float64 or s.shape != sshape:
                s = np.ascontiguousarray(np.broadcast_to(np.asarray(s, dtype=float), sshape))
            code = _interval(k, i, tau, s, True, W, iw, LOG, G, RF)
        if code == BAD_TORQUE:
            diverged, reason = True, f"t = {t:.4f} s: torque is NaN or exceeds the limit"
            break
        k_done = k
        if progress is not None and k % every == 0:
            progress(k / n_samples)
        if code == OK:
            continue
        diverged = True
        reason = (f"t = {t + T:.4f} s: state became NaN" if code == NAN_STATE
                  else f"t = {t + T:.4f} s: joint speed exceeds the limit")
        break
    if diverged:
        arrays = {key: a[: k_done + 1] for key, a in arrays.items()}
    return arrays, diverged, reason


def _state_views(W: np.ndarray, iw: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Views of the ideal impedance state ``(e, ė)`` in ``W`` (the layout of :func:`_unpack`)."""
    nj, nv, nq, m, p = (int(iw[x]) for x in (_NJ, _NV, _NQ, _M, _NPOS))
    o = (51 * nj + nv + 18) + (3 * p + 5) + (4 + 3 * m) + (9 + nq) + 2 * m
    return W[o : o + m], W[o + m : o + 2 * m]


def _torque(tau: object, nv: int) -> np.ndarray:
    """A controller's torque as a float ``(nv,)`` array, or :class:`DimensionError`."""
    arr = np.ascontiguousarray(tau, dtype=float)
    if arr.shape != (nv,):
        raise DimensionError("tau", (nv,), arr.shape)
    return arr
