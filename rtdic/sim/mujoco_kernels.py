"""The MuJoCo plant engine of the compiled loop: the engine interface on MuJoCo's C functions.

The compiled twin of :class:`~rtdic.sim.mujoco_engine.MujocoEngine` (registered in
:mod:`rtdic.twins`, compared with it on random states by ``tests/sim/test_mujoco_engine.py``):
the same MuJoCo passes on the same ``mjModel``/``mjData``, called by address through
:mod:`rtdic.jit.ccall`, so the closed loop (:mod:`rtdic.sim.interval`), the fused loop
(:mod:`rtdic.sim.fused`) and MuJoCo's own integrators run in one compiled call per chunk with no
Python between MuJoCo's passes.

The engine handed to the kernels is the pair ``(ptr, arrays)`` that
:meth:`~rtdic.sim.mujoco_engine.MujocoEngine.compiled_engine` builds: ``ptr`` the int64 table
:data:`PTR_FIELDS` (function addresses, the model's and data's addresses, the site and bodies),
``arrays`` views of ``mjData``'s own arrays (:data:`ARRAY_FIELDS`); ``EW`` holds the Jacobian
scratch. Joints are hinges and slides (``nq == nv``), which :class:`MujocoEngine` checks.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from rtdic.jit.ccall import call_md, call_md_i, call_md_jac, call_md_jacdot
from rtdic.views import block, borrowed

KERNEL_SOURCE = True  # rtdic.jit compiles this module's functions from this one source

#: The int64 table of a compiled MuJoCo engine: MuJoCo functions' addresses, then objects.
PTR_FIELDS = ("fwd_position", "fwd_velocity", "fwd_actuation", "fwd_acceleration",
              "fwd_constraint", "rne_post_constraint", "jac_site", "jac_dot", "integrator",
              "rk_order", "model", "data", "site", "body", "root", "sensor_site")
(FN_FWD_POSITION, FN_FWD_VELOCITY, FN_FWD_ACTUATION, FN_FWD_ACCELERATION, FN_FWD_CONSTRAINT,
 FN_RNE_POST, FN_JAC_SITE, FN_JAC_DOT, FN_INTEGRATOR, P_RK_ORDER, P_MODEL, P_DATA, P_SITE,
 P_BODY, P_ROOT, P_SENSOR_SITE) = range(len(PTR_FIELDS))

#: The ``mjData`` arrays a compiled MuJoCo engine reads and writes (flattened views).
ARRAY_FIELDS = ("qpos", "qvel", "qacc", "qfrc_applied", "site_xpos", "site_xmat", "cfrc_ext",
                "subtree_com", "xfrc_applied", "xipos", "cfrc_int")

#: The contact friction block (:func:`friction_wrench`, :func:`pressure_centre`), after the
#: Jacobian scratch in ``EW``: the law's parameters, the contact state of the last forward
#: pass (normal force, normal, centre of pressure from the frame point) and the friction
#: wrench applied in it.
FRICTION_FIELDS = ("mu", "v_s", "radius", "half_length", "F_n", "n_x", "n_y", "n_z", "r_x",
                   "r_y", "r_z", "f_x", "f_y", "f_z", "m_x", "m_y", "m_z")
FR_MU, FR_VS, FR_RADIUS, FR_HALF, FR_FN = range(5)
FR_N, FR_R, FR_W = 5, 8, 11  # the normal (3), the centre of pressure (3), the wrench (6)

#: The wrist sensor block after the friction block and two 6-vectors in ``EW``: on (1/0),
#: the compensated tool's mass [kg] and centre of mass (sensor frame), gravity (world).
SENSOR_FIELDS = ("wrist", "tool_mass", "com_x", "com_y", "com_z", "g_x", "g_y", "g_z")

#: Inlined into the callers (see rtdic.jit.compile).
INLINE = ("mujoco_integrate",)


def pressure_centre(normal: np.ndarray, R: np.ndarray, fr: np.ndarray) -> None:
    """The contact state of ``fr`` from the tool's frictionless contact wrench ``normal``.

    ``normal = [f; M]`` (world, moment about the frame point ``p``) is a pure normal force
    ``F_n n`` through the centre of pressure ``p + r``: ``F_n = |f|``, ``n = f / F_n``, the
    part of ``r`` normal to ``n`` is ``n × M / F_n``, and along ``n`` the point lies on the
    tool's surface (the sphere's or the capsule's, axis ``R[:, 2]``, centred on ``p``).
    """
    f0, f1, f2 = normal[0], normal[1], normal[2]
    F = math.sqrt(f0 * f0 + f1 * f1 + f2 * f2)
    fr[FR_FN] = F
    if not F > 0.0:
        return
    n0, n1, n2 = f0 / F, f1 / F, f2 / F
    m0, m1, m2 = normal[3], normal[4], normal[5]
    p0, p1, p2 = (n1 * m2 - n2 * m1) / F, (n2 * m0 - n0 * m2) / F, (n0 * m1 - n1 * m0) / F
    un = R[0, 2] * n0 + R[1, 2] * n1 + R[2, 2] * n2
    u0, u1, u2 = R[0, 2] - un * n0, R[1, 2] - un * n1, R[2, 2] - un * n2
    uu, half = u0 * u0 + u1 * u1 + u2 * u2, fr[FR_HALF]
    s = -half if un > 0.0 else half  # an end down (a sphere: half = 0)
    if uu > 1e-12:
        s = min(max((p0 * u0 + p1 * u1 + p2 * u2) / uu, -half), half)
    along = s * un - fr[FR_RADIUS]
    fr[FR_N], fr[FR_N + 1], fr[FR_N + 2] = n0, n1, n2
    fr[FR_R], fr[FR_R + 1], fr[FR_R + 2] = p0 + along * n0, p1 + along * n1, p2 + along * n2


def friction_wrench(fr: np.ndarray, vel: np.ndarray, out: np.ndarray) -> None:
    """Coulomb friction at the centre of pressure: ``out = [F_t; r × F_t]`` (world, at ``p``).

    ``F_t = −μ F_n tanh(|v_t|/v_s) v_t/|v_t|`` with ``v_t`` the tangential part of the tool's
    velocity at ``p + r`` (``vel = [v; ω]`` of the frame; the scene is fixed), from the contact
    state of the last forward pass (``fr``, :func:`pressure_centre`).
    """
    r0, r1, r2 = fr[FR_R], fr[FR_R + 1], fr[FR_R + 2]
    n0, n1, n2 = fr[FR_N], fr[FR_N + 1], fr[FR_N + 2]
    c0 = vel[0] + vel[4] * r2 - vel[5] * r1
    c1 = vel[1] + vel[5] * r0 - vel[3] * r2
    c2 = vel[2] + vel[3] * r1 - vel[4] * r0
    cn = c0 * n0 + c1 * n1 + c2 * n2
    t0, t1, t2 = c0 - cn * n0, c1 - cn * n1, c2 - cn * n2
    speed, vs = math.sqrt(t0 * t0 + t1 * t1 + t2 * t2), fr[FR_VS]
    x = speed / vs
    gain = fr[FR_MU] * fr[FR_FN] * (math.tanh(x) / speed if x > 1e-8 else 1.0 / vs)
    g0, g1, g2 = -gain * t0, -gain * t1, -gain * t2
    out[0], out[1], out[2] = g0, g1, g2
    out[3], out[4], out[5] = r1 * g2 - r2 * g1, r2 * g0 - r0 * g2, r0 * g1 - r1 * g0


def wrist_wrench(cint: np.ndarray, croot: np.ndarray, ps: np.ndarray, Rs: np.ndarray,
                 p: np.ndarray, sb: np.ndarray, out: np.ndarray) -> None:
    """A wrist sensor's reading, as the wrench at the frame point ``p``: ``[f; moment about p]``.

    ``cint``: MuJoCo's ``cfrc_int`` of the sensor's body, ``[torque about croot; force]`` that
    its parent exerts on its subtree. The sensor reads what the subtree exerts on the robot,
    ``f = −force`` with its moment about the sensor point ``ps``; the compensation removes the
    tool's weight ``m g`` at ``ps + Rs c`` (``sb``: :data:`SENSOR_FIELDS`). In static
    equilibrium the compensated reading is the contact wrench on the tool.
    """
    F0, F1, F2 = cint[3], cint[4], cint[5]
    d0, d1, d2 = croot[0] - ps[0], croot[1] - ps[1], croot[2] - ps[2]
    f0, f1, f2 = -F0, -F1, -F2
    m0 = -(cint[0] + d1 * F2 - d2 * F1)
    m1 = -(cint[1] + d2 * F0 - d0 * F2)
    m2 = -(cint[2] + d0 * F1 - d1 * F0)
    w0, w1, w2 = sb[1] * sb[5], sb[1] * sb[6], sb[1] * sb[7]  # the compensated weight m g
    c0 = Rs[0, 0] * sb[2] + Rs[0, 1] * sb[3] + Rs[0, 2] * sb[4]
    c1 = Rs[1, 0] * sb[2] + Rs[1, 1] * sb[3] + Rs[1, 2] * sb[4]
    c2 = Rs[2, 0] * sb[2] + Rs[2, 1] * sb[3] + Rs[2, 2] * sb[4]
    f0, f1, f2 = f0 - w0, f1 - w1, f2 - w2
    m0, m1, m2 = m0 - (c1 * w2 - c2 * w1), m1 - (c2 * w0 - c0 * w2), m2 - (c0 * w1 - c1 * w0)
    e0, e1, e2 = ps[0] - p[0], ps[1] - p[1], ps[2] - p[2]
    out[0], out[1], out[2] = f0, f1, f2
    out[3] = m0 + e1 * f2 - e2 * f1
    out[4] = m1 + e2 * f0 - e0 * f2
    out[5] = m2 + e0 * f1 - e1 * f0


def body_wrench(w: np.ndarray, p: np.ndarray, c: np.ndarray, out: np.ndarray) -> None:
    """``out = [f; torque about c]`` (MuJoCo's ``xfrc_applied``) of ``w = [f; moment about p]``."""
    d0, d1, d2 = p[0] - c[0], p[1] - c[1], p[2] - c[2]
    out[0], out[1], out[2] = w[0], w[1], w[2]
    out[3] = w[3] + d1 * w[2] - d2 * w[1]
    out[4] = w[4] + d2 * w[0] - d0 * w[2]
    out[5] = w[5] + d0 * w[1] - d1 * w[0]


class MujocoHandle(NamedTuple):
    """A compiled MuJoCo engine: the table, ``mjData``'s arrays and the Jacobian scratch."""

    ptr: np.ndarray  # int64 (PTR_FIELDS)
    qpos: np.ndarray
    qvel: np.ndarray
    qacc: np.ndarray
    qfrc_applied: np.ndarray
    site_xpos: np.ndarray  # (3 nsite,)
    site_xmat: np.ndarray  # (9 nsite,)
    cfrc_ext: np.ndarray  # (6 nbody,) [torque; force] about the root's subtree com
    subtree_com: np.ndarray  # (3 nbody,)
    xfrc_applied: np.ndarray  # (6 nbody,) [force; torque] at each body's centre of mass
    xipos: np.ndarray  # (3 nbody,) the bodies' centres of mass
    cfrc_int: np.ndarray  # (6 nbody,) [torque; force] of each body's parent on its subtree
    jac: np.ndarray  # the site's Jacobian [jacp; jacr] (6, nv) at the last kinematics
    jdot: np.ndarray  # its time derivative (6, nv)
    friction: np.ndarray  # the contact friction block (FRICTION_FIELDS)
    normal: np.ndarray  # scratch: the frictionless contact wrench (6,)
    vel: np.ndarray  # scratch: the frame velocity (6,)
    sensor: np.ndarray  # the wrist sensor block (SENSOR_FIELDS)


def open_mujoco(engine: tuple[np.ndarray, tuple[np.ndarray, ...]], EW: np.ndarray,
                EI: np.ndarray) -> MujocoHandle:
    """The compiled ``open_engine`` of a MuJoCo plant (``EW``: :func:`engine_floats` floats)."""
    ptr, arrays = engine
    nv = arrays[1].shape[0]
    nf = len(FRICTION_FIELDS)
    return MujocoHandle(borrowed(ptr), borrowed(arrays[0]), borrowed(arrays[1]),
                        borrowed(arrays[2]), borrowed(arrays[3]), borrowed(arrays[4]),
                        borrowed(arrays[5]), borrowed(arrays[6]), borrowed(arrays[7]),
                        borrowed(arrays[8]), borrowed(arrays[9]), borrowed(arrays[10]),
                        block(EW, 0, (6, nv)), block(EW, 6 * nv, (6, nv)),
                        block(EW, 12 * nv, (nf,)), block(EW, 12 * nv + nf, (6,)),
                        block(EW, 12 * nv + nf + 6, (6,)),
                        block(EW, 12 * nv + nf + 12, (len(SENSOR_FIELDS),)))


def engine_floats(nv: int) -> int:
    """Length of the compiled engine's ``EW``: Jacobians, the friction block, two 6-vectors."""
    return 12 * nv + len(FRICTION_FIELDS) + 12 + len(SENSOR_FIELDS)


def mujoco_kinematics(h: MujocoHandle, q: np.ndarray, v: np.ndarray, p: np.ndarray,
                      R: np.ndarray, vel: np.ndarray) -> None:
    """``mj_fwdPosition``, ``mj_fwdVelocity`` at ``(q, v)``; the site's pose and ``[v; ω]``."""
    m, d, s = h.ptr[P_MODEL], h.ptr[P_DATA], h.ptr[P_SITE]
    nv = h.qvel.shape[0]
    for j in range(nv):
        h.qpos[j] = q[j]
        h.qvel[j] = v[j]
    call_md(h.ptr[FN_FWD_POSITION], m, d)
    call_md(h.ptr[FN_FWD_VELOCITY], m, d)
    for a in range(3):
        p[a] = h.site_xpos[3 * s + a]
        for b in range(3):
            R[a, b] = h.site_xmat[9 * s + 3 * a + b]
    call_md_jac(h.ptr[FN_JAC_SITE], m, d, h.jac, s)
    for r in range(6):
        acc = 0.0
        for j in range(nv):
            acc += h.jac[r, j] * v[j]
        vel[r] = acc


def mujoco_forward_dynamics(h: MujocoHandle, tau: np.ndarray, wrench: np.ndarray,
                            qdd: np.ndarray) -> None:
    """``q̈`` (MuJoCo's constraint forces included) under ``qfrc_applied = τ + Jᵀ wrench``.

    With the Coulomb model, the friction acts on the tool's body (``xfrc_applied``, at its
    centre of mass), where MuJoCo's body-force bookkeeping (``cfrc_ext``, ``cfrc_int``) sees it.
    """
    m, d = h.ptr[P_MODEL], h.ptr[P_DATA]
    nv = h.qvel.shape[0]
    fr = h.friction
    coulomb = fr[FR_MU] > 0.0
    if coulomb:
        for r in range(6):
            acc = 0.0
            for j in range(nv):
                acc += h.jac[r, j] * h.qvel[j]
            h.vel[r] = acc
        friction_wrench(fr, h.vel, block(fr, FR_W, (6,)))
        b, s = h.ptr[P_BODY], h.ptr[P_SITE]
        body_wrench(block(fr, FR_W, (6,)), block(h.site_xpos, 3 * s, (3,)),
                    block(h.xipos, 3 * b, (3,)), block(h.xfrc_applied, 6 * b, (6,)))
    for j in range(nv):
        acc = tau[j]
        for r in range(6):
            acc += h.jac[r, j] * wrench[r]
        h.qfrc_applied[j] = acc
    call_md(h.ptr[FN_FWD_ACTUATION], m, d)
    call_md(h.ptr[FN_FWD_ACCELERATION], m, d)
    call_md(h.ptr[FN_FWD_CONSTRAINT], m, d)
    for j in range(nv):
        qdd[j] = h.qacc[j]
    if coulomb:  # the contact state that the next pass's friction uses (normal force alone)
        _body_contact_wrench(h, h.normal)
        for r in range(6):
            h.normal[r] -= fr[FR_W + r]
        s = h.ptr[P_SITE]
        pressure_centre(h.normal, block(h.site_xmat, 9 * s, (3, 3)), fr)


def mujoco_frame_acceleration(h: MujocoHandle, qdd: np.ndarray, out: np.ndarray) -> None:
    """The site's classical acceleration ``J q̈ + J̇ q̇`` (``mj_jacDot``)."""
    s = h.ptr[P_SITE]
    call_md_jacdot(h.ptr[FN_JAC_DOT], h.ptr[P_MODEL], h.ptr[P_DATA], h.jdot,
                   block(h.site_xpos, 3 * s, (3,)), h.ptr[P_BODY])
    for r in range(6):
        acc = 0.0
        for j in range(qdd.shape[0]):
            acc += h.jac[r, j] * qdd[j] + h.jdot[r, j] * h.qvel[j]
        out[r] = acc


def mujoco_frame_jacobian(h: MujocoHandle, J6: np.ndarray) -> None:
    """The site's Jacobian ``[jacp; jacr]`` (world axes) at the last kinematics."""
    for r in range(6):
        for j in range(J6.shape[1]):
            J6[r, j] = h.jac[r, j]


def mujoco_integrate(h: MujocoHandle, q: np.ndarray, dq: np.ndarray, out: np.ndarray) -> None:
    """``out = q + dq`` (hinge and slide joints)."""
    for k in range(q.shape[0]):
        out[k] = q[k] + dq[k]


def mujoco_contact_wrench(h: MujocoHandle, out: np.ndarray) -> None:
    """The contact wrench on the tool, ``[f; moment about the site]`` (world axes).

    MuJoCo's constraint wrench on the tool's body and, with the Coulomb model, the friction
    applied to it in the last forward pass (:func:`_body_contact_wrench`).
    """
    _body_contact_wrench(h, out)


def mujoco_measured_wrench(h: MujocoHandle, contact: np.ndarray, out: np.ndarray) -> None:
    """What the force measurement reads: ``contact`` (just read), or the wrist sensor's."""
    if h.sensor[0] == 0.0:
        for r in range(6):
            out[r] = contact[r]
        return
    call_md(h.ptr[FN_RNE_POST], h.ptr[P_MODEL], h.ptr[P_DATA])
    b, ss, s, c = h.ptr[P_BODY], h.ptr[P_SENSOR_SITE], h.ptr[P_SITE], h.ptr[P_ROOT]
    wrist_wrench(block(h.cfrc_int, 6 * b, (6,)), block(h.subtree_com, 3 * c, (3,)),
                 block(h.site_xpos, 3 * ss, (3,)), block(h.site_xmat, 9 * ss, (3, 3)),
                 block(h.site_xpos, 3 * s, (3,)), h.sensor, out)


def _body_contact_wrench(h: MujocoHandle, out: np.ndarray) -> None:
    """The external wrench on the tool's body, ``[f; moment about the site]`` (world).

    ``mj_rnePostConstraint``'s ``cfrc_ext`` of the body (its contacts and ``xfrc_applied``),
    ``[torque; force]`` about its tree's subtree centre of mass, moved to the site. The tool
    is the only geom of its body (the robot's own geoms are stripped).
    """
    call_md(h.ptr[FN_RNE_POST], h.ptr[P_MODEL], h.ptr[P_DATA])
    b, c, s = h.ptr[P_BODY], h.ptr[P_ROOT], h.ptr[P_SITE]
    f0, f1, f2 = h.cfrc_ext[6 * b + 3], h.cfrc_ext[6 * b + 4], h.cfrc_ext[6 * b + 5]
    r0 = h.subtree_com[3 * c] - h.site_xpos[3 * s]
    r1 = h.subtree_com[3 * c + 1] - h.site_xpos[3 * s + 1]
    r2 = h.subtree_com[3 * c + 2] - h.site_xpos[3 * s + 2]
    out[0], out[1], out[2] = f0, f1, f2
    out[3] = h.cfrc_ext[6 * b] + r1 * f2 - r2 * f1
    out[4] = h.cfrc_ext[6 * b + 1] + r2 * f0 - r0 * f2
    out[5] = h.cfrc_ext[6 * b + 2] + r0 * f1 - r1 * f0


def mujoco_advance(h: MujocoHandle, q: np.ndarray, v: np.ndarray) -> None:
    """One step of MuJoCo's integrator from the last forward pass; the new ``(q, v)``.

    ``mj_Euler``, ``mj_implicit`` or ``mj_RungeKutta(4)``: what ``mj_step`` does after its
    ``mj_forward``, which :func:`mujoco_kinematics` and :func:`mujoco_forward_dynamics` were.
    """
    m, d = h.ptr[P_MODEL], h.ptr[P_DATA]
    if h.ptr[P_RK_ORDER] > 0:
        call_md_i(h.ptr[FN_INTEGRATOR], m, d, h.ptr[P_RK_ORDER])
    else:
        call_md(h.ptr[FN_INTEGRATOR], m, d)
    for j in range(v.shape[0]):
        q[j] = h.qpos[j]
        v[j] = h.qvel[j]
