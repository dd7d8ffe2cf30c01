"""One control interval of the closed loop, and the measurement of a sample (one source).

Per control sample :func:`rtdic.sim.loop.simulate` calls ``controller.step``, then :func:`interval`:

1. checks the torque (NaN or above ``max_torque`` stops the run before row ``k`` is logged);
2. evaluates the plant's first integrator stage at ``(q_k, v_k, τ_k)``, which *is* the true
   acceleration ``q̈(t_k)``; from it the frame's classical acceleration, ``η`` (eq. 11) and
   ``∫η dt``; logs row ``k``;
3. integrates the remaining stages and plant steps with ``τ_k`` held (ZOH; RK4, semi-implicit
   or explicit Euler), the wall and the disturbance on the half-step grid ``t + j dt/2``, the
   joints' friction (:mod:`rtdic.sim.friction`) at every stage's velocity; or (``mujoco_*``)
   one stage per plant step here and the engine's own step (:func:`rtdic.sim.engine.advance`);
4. stops on a NaN state or a joint faster than ``max_velocity``; else measures sample
   ``k + 1`` (:func:`measure`: task coordinates, errors, contact force, measured force with
   its pre-drawn noise, disturbance, wall location, null-space drift) into the log, whose rows
   the controller then reads.

The robot enters only through :mod:`rtdic.sim.engine` (compiled, the chain ABA; in plain
Python, Pinocchio) and its configuration layout (``q ⊖ q0``, :mod:`rtdic.sim.chain`). The
buffers: ``W``/``iw`` (parameters and scratch, :mod:`rtdic.sim.buffers`), ``LOG``
(every logged field, rows of samples), ``G`` (exogenous inputs on the half-step grid), ``RF``
(reference velocity and acceleration per sample).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from rtdic.law.impedance import impedance_error
from rtdic.law.linalg import gram_solve
from rtdic.law.rotation import task_coordinates, task_error
from rtdic.sim.buffers import (
    F_DRIFT,
    F_DX,
    F_E,
    F_EDOT,
    F_ETA,
    F_FE,
    F_FM,
    F_Q,
    F_S,
    F_T,
    F_TAU,
    F_V,
    F_X,
    F_XD,
    F_XDD,
    F_XE,
    I_FRICTION,
    I_HAS_WALL,
    I_INTEGRATOR,
    I_M,
    I_NPOS,
    I_NSAMPLES,
    I_NSUB,
    I_NV,
    I_ORIENT,
    I_REDUNDANT,
    log_row,
    loop_views,
)
from rtdic.sim.chain import joint_difference
from rtdic.sim.contact import SCENE, ContactParams, external_wrench, wall_force
from rtdic.sim.engine import (
    advance,
    contact_wrench,
    forward_dynamics,
    frame_acceleration,
    frame_jacobian,
    integrate,
    kinematics,
    measured_wrench,
    open_engine,
)
from rtdic.sim.friction import friction_torque
from rtdic.views import borrowed

KERNEL_SOURCE = True  # rtdic.jit compiles this module's functions from this one source

#: Return codes of :func:`interval`.
OK, BAD_TORQUE, NAN_STATE, FAST_JOINT = range(4)

#: Inlined by the compiled backend into :func:`interval` (see rtdic.jit.compile).
INLINE = ("log_sample", "stage_state", "integrate_step")

#: Integrator codes: rtdic's own (stages evaluated here), the engine's own from :data:`NATIVE`.
INTEGRATOR_CODES = {"rk4": 0, "semi_implicit_euler": 1, "euler": 2, "mujoco_rk4": 3,
                    "mujoco_implicitfast": 4, "mujoco_euler": 5}
NATIVE = 3

def measure(eng: Any, W: np.ndarray, iw: np.ndarray, k: int, i: int, LOG: np.ndarray,
            G: np.ndarray, RF: np.ndarray) -> None:
    """Log row ``k`` from ``(q_k, v_k)``: ``t, x, e, ė, F_e, F_e_measured, d_x, x_e``, drift.

    ``G`` is ``(6, rows, 2n+1, m)``: wall, its velocity, disturbance, reference position, its
    velocity (position blocks in the first ``p`` columns), zeros; ``i`` is ``k``'s row.
    """
    lv = loop_views(W, iw)
    m, p = iw[I_M], iw[I_NPOS]
    orientation = iw[I_ORIENT] == 1
    q, v = log_row(LOG, lv.log, F_Q, k), log_row(LOG, lv.log, F_V, k)
    kinematics(eng, q, v, lv.p, lv.R, lv.vel)
    LOG[lv.log[0, F_T] + k] = k * lv.scal[0]
    x, e, ed = log_row(LOG, lv.log, F_X, k), log_row(LOG, lv.log, F_E, k), \
        log_row(LOG, lv.log, F_EDOT, k)
    xd, xd_dot = log_row(LOG, lv.log, F_XD, k), RF[i, 0]
    axes = lv.contact.axes
    task_coordinates(lv.p, lv.R, axes, orientation, x)
    task_error(lv.p, lv.R, xd, lv.R_d, axes, orientation, e)
    for r in range(m):
        ed[r] = xd_dot[r] - lv.vel[lv.rows[r]]
    fe, fm = log_row(LOG, lv.log, F_FE, k), log_row(LOG, lv.log, F_FM, k)
    xe, xe_dot, d = G[0, i, 0], G[1, i, 0], G[2, i, 0]
    sc = lv.scratch
    for r in range(p):
        sc[0, r], sc[1, r] = lv.p[axes[r]], lv.vel[axes[r]]
    if lv.contact.kind == SCENE:  # the engine's contact wrench on the tool, all task rows
        scene_wrench(eng, W, iw, k, i, LOG, G, q, v, lv.acc6)
        measured_wrench(eng, lv.acc6, lv.wrench)  # the contact's, or a wrist sensor's reading
        for r in range(m):  # measured: noise (pre-filled) on the force rows, + the reading
            fe[r] = lv.acc6[lv.rows[r]]
            fm[r] = fm[r] + lv.wrench[lv.rows[r]] if r < p else lv.wrench[lv.rows[r]]
    else:
        wall_force(lv.contact, sc[0, :p], sc[1, :p], xe[:p], xe_dot[:p], sc[2, :p])
        for r in range(m):  # the measured force: noise (pre-filled) + F_e, no measured moment
            fe[r] = sc[2, r] if r < p else 0.0
            fm[r] = fm[r] + fe[r] if r < p else 0.0
    dx, xe_log = log_row(LOG, lv.log, F_DX, k), log_row(LOG, lv.log, F_XE, k)
    for r in range(m):
        dx[r] = d[r]
    for r in range(p):
        xe_log[r] = xe[r] if iw[I_HAS_WALL] == 1 else 0.0
    if iw[I_REDUNDANT] == 1:
        frame_jacobian(eng, lv.J6)
        LOG[lv.log[0, F_DRIFT] + k] = nullspace_drift(lv.J6, lv.rows, lv.dofs, q, lv.q0, lv.dq)


def scene_wrench(eng: Any, W: np.ndarray, iw: np.ndarray, k: int, i: int, LOG: np.ndarray,
                 G: np.ndarray, q: np.ndarray, v: np.ndarray, out: np.ndarray) -> None:
    """The engine's contact wrench on the tool (world ``[f; moment]``) at sample ``k``.

    What a wrist sensor reads at ``t_k``: the contact at ``(q_k, v_k)`` under the torque held
    over the previous period, ``τ_{k−1}`` (zero at ``k = 0``), with the joint friction and the
    disturbance as in every stage (:func:`stage_acceleration`).
    """
    lv = loop_views(W, iw)
    tau = lv.a_stage[2]
    if k > 0:
        tau = log_row(LOG, lv.log, F_TAU, k - 1)
    else:
        for j in range(tau.shape[0]):
            tau[j] = 0.0
    stage_acceleration(eng, lv.contact, lv.p, lv.R, lv.vel, lv.scratch, lv.wrench, q, v, tau,
                       G, i, i - i, lv.a_stage[3], iw[I_FRICTION] == 1, lv.friction)
    # (i - i: the half-step index 0 typed as interval's, not the literal 0, which numba would
    # compile as a second specialisation of stage_acceleration, ~10 s of a cold start)
    contact_wrench(eng, out)


def nullspace_drift(J6: np.ndarray, rows: np.ndarray, dofs: np.ndarray, q: np.ndarray,
                    q0: np.ndarray, dq: np.ndarray) -> float:
    """:func:`nullspace_norm` of ``dq = q ⊖ q0`` [rad]: the posture error the task cannot see."""
    joint_difference(dofs, q0, q, dq)
    return nullspace_norm(J6, rows, dq)


def nullspace_norm(J6: np.ndarray, rows: np.ndarray, dq: np.ndarray) -> float:
    """``‖dq − Jᵀ (J Jᵀ)⁻¹ J dq‖``: the part of the joint motion ``dq`` in the task's null space.

    ``J`` is the task's ``rows`` of ``J6``; NaN where ``J Jᵀ`` is singular.
    """
    nv, m = dq.shape[0], rows.shape[0]
    lam = np.empty(m)
    if not gram_solve(J6, rows, dq, lam):
        return math.nan
    total = 0.0
    for j in range(nv):
        acc = dq[j]
        for a in range(m):
            acc -= J6[rows[a], j] * lam[a]
        total += acc * acc
    return math.sqrt(total)


def log_sample(k: int, tau: np.ndarray, s: np.ndarray, has_s: bool, xddot_d: np.ndarray,
               acc6: np.ndarray, LOG: np.ndarray, log: np.ndarray, rows: np.ndarray,
               kp: np.ndarray, kd: np.ndarray, inv_mm: np.ndarray, s_int: np.ndarray,
               eta_prev: np.ndarray, T: float) -> None:
    """``τ``, ``ẍ`` (from the frame acceleration ``acc6``), ``η`` (eq. 11), ``∫η dt`` and ``s``.

    Plain arrays rather than :class:`LoopViews`: a compiled call is cheap only with few arguments.
    """
    m, nv = rows.shape[0], tau.shape[0]
    xdd, eta = log_row(LOG, log, F_XDD, k), log_row(LOG, log, F_ETA, k)
    e, ed, fe = log_row(LOG, log, F_E, k), log_row(LOG, log, F_EDOT, k), log_row(LOG, log, F_FE, k)
    for r in range(m):
        xdd[r] = acc6[rows[r]]
    impedance_error(xddot_d, xdd, ed, e, fe, kp, kd, inv_mm, eta)
    for r in range(m):
        if k > 0:
            s_int[r] += 0.5 * T * (eta[r] + eta_prev[r])
        eta_prev[r] = eta[r]
    tr, sr = log_row(LOG, log, F_TAU, k), log_row(LOG, log, F_S, k)
    for j in range(nv):
        tr[j] = tau[j]
    for r in range(m):
        sr[r] = s[r] if has_s else s_int[r]


def stage_acceleration(eng: Any, c: ContactParams, p: np.ndarray, R: np.ndarray,
                       vel: np.ndarray, scratch: np.ndarray, wrench: np.ndarray, q: np.ndarray,
                       v: np.ndarray, tau: np.ndarray, G: np.ndarray, i: int, j: int,
                       qdd: np.ndarray, has_friction: bool, fr: np.ndarray) -> None:
    """``q̈`` under ``τ + τ_f(q̇) + Jᵀ(F_e − d_x)`` at ``(q, v)``, exogenous inputs at ``j``.

    ``p, R, vel, scratch, wrench`` are the frame and contact scratch of :class:`LoopViews`;
    ``fr`` its ``friction`` block, the joint friction ``τ_f`` (:mod:`rtdic.sim.friction`)
    applied when ``has_friction`` (else ``τ`` goes to the dynamics untouched).
    """
    kinematics(eng, q, v, p, R, vel)
    external_wrench(c, p, vel[:3], G[0, i, j], G[1, i, j], G[2, i, j], scratch, wrench)
    applied = tau
    if has_friction:
        friction_torque(fr[0], fr[1], fr[2], v, tau, fr[3])
        applied = fr[3]
    forward_dynamics(eng, applied, wrench, qdd)  # one call site: its passes compiled once


def interval(k: int, i: int, tau: np.ndarray, s: np.ndarray, has_s: bool, W: np.ndarray,
             iw: np.ndarray, LOG: np.ndarray, G: np.ndarray, RF: np.ndarray, engine: Any,
             EW: np.ndarray, EI: np.ndarray) -> int:
    """Sample ``k`` (row ``i`` of the chunk) after the controller gave ``τ_k``.

    Returns :data:`OK` or the reason to stop (:data:`BAD_TORQUE` before anything of row ``k``
    is logged; :data:`NAN_STATE`, :data:`FAST_JOINT` after row ``k`` and the plant steps).
    ``k = −1`` only measures sample 0.
    """
    eng = open_engine(engine, EW, EI)
    lv = loop_views(W, iw)
    LOG, G, RF, tau, s = borrowed(LOG), borrowed(G), borrowed(RF), borrowed(tau), borrowed(s)
    W, iw = borrowed(W), borrowed(iw)
    if k < 0:
        measure(eng, W, iw, k + 1, i, LOG, G, RF)  # not the literals 0, 0: one compilation
        return OK
    nv, dt, integrator = iw[I_NV], lv.scal[1], iw[I_INTEGRATOR]
    big = 0.0
    for j in range(nv):
        if not math.isfinite(tau[j]):
            return BAD_TORQUE
        big = max(big, abs(tau[j]))
    if big > lv.scal[2]:
        return BAD_TORQUE
    last = k == iw[I_NSAMPLES] - 1
    q, v = log_row(LOG, lv.log, F_Q, k), log_row(LOG, lv.log, F_V, k)
    qn, vn = q, v  # the last sample only evaluates the first stage, in place
    if not last:
        qn, vn = log_row(LOG, lv.log, F_Q, k + 1), log_row(LOG, lv.log, F_V, k + 1)
        for j in range(q.shape[0]):
            qn[j] = q[j]
        for j in range(nv):
            vn[j] = v[j]
    n_steps, n_stages = (1, 1) if last else (iw[I_NSUB], 4 if integrator == 0 else 1)
    for step in range(n_steps):  # (the engine's own integrators: one stage, then advance)
        for stage in range(n_stages):
            qs, vs, half = stage_state(eng, stage, dt, qn, vn, lv.q_stage, lv.v_stage,
                                       lv.a_stage, lv.dq)
            stage_acceleration(eng, lv.contact, lv.p, lv.R, lv.vel, lv.scratch, lv.wrench, qs,
                               vs, tau, G, i, 2 * step + half, lv.a_stage[stage],
                               iw[I_FRICTION] == 1, lv.friction)
            if step == 0 and stage == 0:  # the pass at (q_k, v_k, τ_k): the true q̈(t_k)
                frame_acceleration(eng, lv.a_stage[0], lv.acc6)
                log_sample(k, tau, s, has_s, RF[i, 1], lv.acc6, LOG, lv.log, lv.rows, lv.kp,
                           lv.kd, lv.inv_mm, lv.s_int, lv.eta_prev, lv.scal[0])
        if not last:
            integrate_step(eng, integrator, dt, qn, vn, lv.v_stage, lv.a_stage, lv.dq)
    if last:
        return OK
    fast = False
    for j in range(qn.shape[0]):
        if not math.isfinite(qn[j]):
            return NAN_STATE
    for j in range(nv):
        if not math.isfinite(vn[j]):
            return NAN_STATE
        fast = fast or abs(vn[j]) > lv.scal[3]
    if fast:
        return FAST_JOINT
    measure(eng, W, iw, k + 1, i + 1, LOG, G, RF)
    return OK


def stage_state(eng: Any, stage: int, dt: float, q: np.ndarray, v: np.ndarray,
                q_stage: np.ndarray, v_stage: np.ndarray, a_stage: np.ndarray,
                dq: np.ndarray) -> tuple[np.ndarray, np.ndarray, int]:
    """The state at which RK4 stage ``stage`` (0–3) is evaluated, and its half-step offset.

    Stage ``s`` is written to row ``s − 1`` of ``q_stage``, ``v_stage`` from the previous
    stage's acceleration ``a_stage[s − 1]``; ``dq`` is scratch.
    """
    if stage == 0:
        return q, v, 0
    h = 0.5 * dt if stage < 3 else dt
    qp = v if stage == 1 else v_stage[stage - 2]  # the previous stage's velocity
    vp = a_stage[stage - 1]
    qs, vs = q_stage[stage - 1], v_stage[stage - 1]
    for j in range(v.shape[0]):
        dq[j] = h * qp[j]
        vs[j] = v[j] + h * vp[j]
    integrate(eng, q, dq, qs)
    return qs, vs, 1 if stage < 3 else 2


def integrate_step(eng: Any, integrator: int, dt: float, q: np.ndarray, v: np.ndarray,
                   v_stage: np.ndarray, a: np.ndarray, dq: np.ndarray) -> None:
    """Combine the stage accelerations ``a`` into the new ``(q, v)``, in place.

    For the engine's own integrators (codes from :data:`NATIVE`), the engine integrates from
    the one stage just evaluated at ``(q, v)``, with its forces held over the step.
    """
    nv = v.shape[0]
    if integrator >= NATIVE:
        advance(eng, q, v)
        return
    if integrator == 0:  # RK4
        h6 = dt / 6.0
        v2, v3, v4 = v_stage[0], v_stage[1], v_stage[2]
        for j in range(nv):
            dq[j] = h6 * (v[j] + 2.0 * v2[j] + 2.0 * v3[j] + v4[j])
            v[j] = v[j] + h6 * (a[0, j] + 2.0 * a[1, j] + 2.0 * a[2, j] + a[3, j])
    elif integrator == 1:  # semi-implicit Euler
        for j in range(nv):
            v[j] = v[j] + dt * a[0, j]
            dq[j] = dt * v[j]
    else:  # explicit Euler
        for j in range(nv):
            dq[j] = dt * v[j]
            v[j] = v[j] + dt * a[0, j]
    integrate(eng, q, dq, q)


def plant_steps(q: np.ndarray, v: np.ndarray, tau: np.ndarray, W: np.ndarray, iw: np.ndarray,
                G: np.ndarray, engine: Any, EW: np.ndarray, EI: np.ndarray) -> None:
    """The plant alone: ``iw[I_NSUB]`` steps with ``τ`` held, ``(q, v)`` advanced in place.

    The stages and the integrator of :func:`interval`, with the exogenous inputs of row 0 of
    ``G`` (:func:`rtdic.sim.loop.advance`).
    """
    eng = open_engine(engine, EW, EI)
    lv = loop_views(W, iw)
    q, v, tau, G = borrowed(q), borrowed(v), borrowed(tau), borrowed(G)
    dt, integrator = lv.scal[1], iw[I_INTEGRATOR]
    n_stages = 4 if integrator == 0 else 1
    for step in range(iw[I_NSUB]):
        for stage in range(n_stages):
            qs, vs, half = stage_state(eng, stage, dt, q, v, lv.q_stage, lv.v_stage, lv.a_stage,
                                       lv.dq)
            stage_acceleration(eng, lv.contact, lv.p, lv.R, lv.vel, lv.scratch, lv.wrench, qs,
                               vs, tau, G, 0, 2 * step + half, lv.a_stage[stage],
                               iw[I_FRICTION] == 1, lv.friction)
        integrate_step(eng, integrator, dt, q, v, lv.v_stage, lv.a_stage, lv.dq)
