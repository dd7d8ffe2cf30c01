"""The ideal response of the target impedance (eq. 10) with the same wall (one source).

``ë = −K_d ė − K_p e − M_m⁻¹ F_e(x_d − e, ẋ_d − ė, t)`` on the position axes; on orientation
axes (no contact moment) ``ë = −K_d ė − K_p e``: the trajectory a perfect impedance controller
would give, integrated by RK4 on the plant's grid, to compare the robot against. It does not
depend on the robot, so it is computed a chunk of samples at a time.

A scene (geometric contact, ``SCENE``) has no force law to evaluate at the ideal state: its
ideal response is the target impedance driven by the contact wrench the plant measured,
``ë = −K_d ė − K_p e − M_m⁻¹ F_e[k]`` on every task row (``F_e`` of sample ``k`` held over
the period), computed after the chunk's samples ran: the response a perfect impedance
controller would give under the same contact force, so ``x − x_ideal`` measures how far the
robot is from the target impedance, as against a wall.
"""

from __future__ import annotations

import numpy as np

from rtdic.law.impedance import target_error_acceleration
from rtdic.sim.buffers import (
    F_EID,
    F_FE,
    F_XD,
    F_XID,
    I_HAS_WALL,
    I_M,
    I_NSAMPLES,
    I_NSUB,
    log_row,
    loop_views,
)
from rtdic.sim.contact import SCENE, ContactParams, wall_force
from rtdic.views import borrowed

KERNEL_SOURCE = True  # rtdic.jit compiles this module's functions from this one source

#: Inlined by the compiled backend into :func:`ideal_chunk` (see rtdic.jit.compile).
INLINE = ("ideal_acceleration",)


def ideal_acceleration(kp: np.ndarray, kd: np.ndarray, inv_mm: np.ndarray, c: ContactParams,
                       wall: bool, G: np.ndarray, i: int, j: int, e: np.ndarray, ed: np.ndarray,
                       scratch: np.ndarray, fe: np.ndarray, out: np.ndarray) -> None:
    """``ë`` of the ideal response at grid point ``j`` of row ``i`` (eq. 10 with the wall).

    For a scene, the measured contact wrench ``fe`` of the sample instead of a wall.
    """
    target_error_acceleration(e, ed, kp, kd, out)
    if c.kind == SCENE:
        for r in range(out.shape[0]):
            out[r] -= inv_mm[r] * fe[r]
        return
    if not wall:
        return
    p = c.axes.shape[0]
    for r in range(p):  # the ideal position and velocity x_d − e, ẋ_d − ė
        scratch[0, r] = G[3, i, j, r] - e[r]
        scratch[1, r] = G[4, i, j, r] - ed[r]
    wall_force(c, scratch[0, :p], scratch[1, :p], G[0, i, j], G[1, i, j], scratch[2, :p])
    for r in range(p):
        out[r] -= inv_mm[r] * scratch[2, r]


def ideal_chunk(k0: int, k1: int, W: np.ndarray, iw: np.ndarray, LOG: np.ndarray,
                G: np.ndarray) -> None:
    """The ideal response for samples ``k0 … k1−1``: writes ``e_ideal``, ``x_ideal = x_d − e``.

    Advances the ideal state ``(e, ė)`` held in ``W`` (RK4, the plant's step).
    """
    lv = loop_views(W, iw)
    LOG, G, W, iw = borrowed(LOG), borrowed(G), borrowed(W), borrowed(iw)
    m, n, dt = iw[I_M], iw[I_NSUB], lv.scal[1]
    e, ed, tmp = lv.e_id, lv.ed_id, lv.tmp
    a1, a2, a3, a4, ue, ued = tmp[0], tmp[1], tmp[2], tmp[3], tmp[4], tmp[6]
    wall = iw[I_HAS_WALL] == 1
    for k in range(k0, k1):
        i = k - k0
        eid, xid = log_row(LOG, lv.log, F_EID, k), log_row(LOG, lv.log, F_XID, k)
        xd, fe = log_row(LOG, lv.log, F_XD, k), log_row(LOG, lv.log, F_FE, k)
        for r in range(m):
            eid[r] = e[r]
            xid[r] = xd[r] - e[r]
        if k == iw[I_NSAMPLES] - 1:
            break
        for step in range(n):
            for stage in range(4):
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
                ideal_acceleration(lv.kp, lv.kd, lv.inv_mm, lv.contact, wall, G, i,
                                   2 * step + (stage + 1) // 2, ue, ued, lv.scratch, fe,
                                   tmp[stage])
            for r in range(m):
                e[r] = e[r] + dt * ed[r] + dt * dt / 6.0 * (a1[r] + a2[r] + a3[r])
                ed[r] = ed[r] + dt / 6.0 * (a1[r] + 2 * a2[r] + 2 * a3[r] + a4[r])
