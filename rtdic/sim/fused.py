"""A chunk of closed-loop samples of rtdic's own controllers in one compiled call.

The closed loop of :mod:`rtdic.sim.loop` calls ``controller.step`` from Python once per sample
and then :func:`rtdic.sim.interval.interval`: two compiled calls, the Python driver and
Pinocchio's ``computeFrameJacobian`` per sample cost about as much as the plant and the law
themselves. For a :class:`~rtdic.controllers.tde.TdeImpedanceController` whose law runs
compiled, on a compiled plant, :func:`tde_chunk` runs the same two functions for many samples
in one call: per sample ``k`` it computes the frame's position, rotation and Jacobian at
``q_k`` on the *controller's* nominal model (the chain kinematics of
:mod:`rtdic.sim.dynamics`, the registered twin of Pinocchio's; the plant's model is not used),
the posture error ``q_n ⊖ q`` of the null-space term (the chain's
:func:`~rtdic.sim.dynamics.chain_difference`, the twin of ``pinocchio.difference``), then the
law :func:`rtdic.law.proposed.tde_step` on the logged measurement and reference of row ``k``,
then :func:`~rtdic.sim.interval.interval`.
:func:`model_based_chunk` does the same for the model-based law
(:func:`rtdic.law.model_based.model_based_step`), whose nominal ``M⁻¹``, ``C q̇ + g`` and
``J̇ q̇`` come from the same chain (:func:`~rtdic.sim.dynamics.chain_model_terms`, the
registered twin of Pinocchio's ``computeMinverse``, ``nonLinearEffects`` and Jacobian time
variation). Nothing else differs from the per-sample loop: the same law state, the same log,
the same stopping rules. It stops at the first sample that the law refuses or at which the interval
stops, and says which (the Python driver then handles that sample as the per-sample loop does).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from rtdic.law.guard import OK as LAW_OK
from rtdic.law.model_based import COND_LIMIT, model_based_step, model_based_views
from rtdic.law.proposed import S, tde_step, tde_views
from rtdic.sim.buffers import F_FM, F_Q, F_V, F_XD, I_NSAMPLES, log_layout, log_row, scratch_views
from rtdic.sim.dynamics import (
    chain_difference,
    chain_frame_jacobian,
    chain_kinematics,
    chain_model_terms,
    open_chain,
)
from rtdic.sim.interval import BAD_TORQUE, OK, interval
from rtdic.views import borrowed

KERNEL_SOURCE = True  # rtdic.jit compiles this module's functions from this one source

#: How :func:`tde_chunk` ended (``out[1]``): every sample done, the law refused sample
#: ``out[0]``, or the interval of sample ``out[0]`` returned the stop code ``out[2]``.
DONE, LAW_REFUSED, STOPPED = 0, 1, 2


#: Inlined by the compiled backend into the chunks (see rtdic.jit.compile).
INLINE = ("controller_frame",)


def controller_frame(ctrl: Any, q: np.ndarray, v: np.ndarray, posture: np.ndarray,
                     redundant: bool, p: np.ndarray, R: np.ndarray, vel: np.ndarray,
                     J6: np.ndarray, perr: np.ndarray) -> None:
    """The frame on the controller's chain at ``(q, v)``: pose, velocity, J, ``q_n ⊖ q``."""
    chain_kinematics(ctrl, q, v, p, R, vel)
    chain_frame_jacobian(ctrl, J6)
    if redundant:
        chain_difference(ctrl, q, posture, perr)


def tde_chunk(k0: int, ks: int, k1: int, W: np.ndarray, iw: np.ndarray, LOG: np.ndarray,
              G: np.ndarray, RF: np.ndarray, engine: Any, EW: np.ndarray, EI: np.ndarray,
              CW: np.ndarray, CI: np.ndarray, LW: np.ndarray, Liw: np.ndarray, meta: np.ndarray,
              R_d: np.ndarray, posture: np.ndarray, redundant: bool, scratch: np.ndarray,
              out: np.ndarray) -> None:
    """Samples ``ks … k1 − 1`` of the chunk starting at ``k0`` (its row 0).

    Args:
        k0: the chunk's first sample (row 0 of ``G`` and ``RF``).
        ks: the first sample to run (``k0 ≤ ks``).
        k1: one past the last sample to run.
        W: the loop's float buffer (:func:`~rtdic.sim.buffers.loop_views`).
        iw: the loop's integer buffer.
        LOG: the log (its rows of sample ``k`` are the measurement the law reads).
        G: the chunk's exogenous inputs on the half-step grid.
        RF: the chunk's reference velocity and acceleration per sample.
        engine: the plant's engine; ``EW``, ``EI`` its packed buffers.
        EW: the plant engine's float buffer.
        EI: the plant engine's integer buffer.
        CW: the float buffer of the controller's nominal chain (:func:`pack_chain`).
        CI: its integer buffer.
        LW: the law's float state (:func:`tde_views`).
        Liw: the law's integer state.
        meta: the law's sizes.
        R_d: the reference orientation ``(3, 3)`` (identity for position tasks).
        posture: the null-space posture ``q_n`` (read when ``redundant``).
        redundant: whether the law's null-space term runs.
        scratch: the chunk's scratch (:data:`~rtdic.sim.buffers.FUSED_SCRATCH`, whose table
            the loop's ``iw`` holds).
        out: ``[last sample done, how it ended (DONE, LAW_REFUSED, STOPPED), code]``.
    """
    W, iw, LOG, G, RF = borrowed(W), borrowed(iw), borrowed(LOG), borrowed(G), borrowed(RF)
    LW, Liw, meta, R_d = borrowed(LW), borrowed(Liw), borrowed(meta), borrowed(R_d)
    posture, scratch, out = borrowed(posture), borrowed(scratch), borrowed(out)
    ctrl = open_chain(k0 - k0, CW, CI)  # 0, not a literal: open_chain's one specialisation
    log, sv = log_layout(iw), scratch_views(scratch, iw)
    p, R, vel, J6, tau, perr = sv.p, sv.R, sv.vel, sv.J6, sv.tau, sv.perr
    s = tde_views(LW, Liw, meta).st[S]
    has_s = k0 >= 0  # True, typed bool (not a literal): the interval kernel's own signature
    out[0], out[1], out[2] = ks - 1, DONE, 0
    for k in range(ks, min(k1, iw[I_NSAMPLES])):
        i = k - k0
        q, v = log_row(LOG, log, F_Q, k), log_row(LOG, log, F_V, k)
        controller_frame(ctrl, q, v, posture, redundant, p, R, vel, J6, perr)
        status = tde_step(J6, p, R, q, v, perr, log_row(LOG, log, F_FM, k),
                          log_row(LOG, log, F_XD, k), RF[i, 0], RF[i, 1], R_d, LW, Liw, meta,
                          tau)
        if status != LAW_OK:
            out[1], out[2] = LAW_REFUSED, status
            return
        code = interval(k, i, tau, s, has_s, W, iw, LOG, G, RF, engine, EW, EI)
        if code != OK:
            out[0], out[1], out[2] = k if code != BAD_TORQUE else k - 1, STOPPED, code
            return
        out[0] = k


def model_based_chunk(k0: int, ks: int, k1: int, W: np.ndarray, iw: np.ndarray,
                      LOG: np.ndarray, G: np.ndarray, RF: np.ndarray, engine: Any,
                      EW: np.ndarray, EI: np.ndarray, CW: np.ndarray, CI: np.ndarray,
                      LW: np.ndarray, Liw: np.ndarray, R_d: np.ndarray, posture: np.ndarray,
                      redundant: bool, scratch: np.ndarray, out: np.ndarray) -> None:
    """:func:`tde_chunk` for the model-based law (``LW``, ``Liw``: its ``W``, ``iw``).

    ``scratch``: as for :func:`tde_chunk` (its ``M``, ``M⁻¹``, ``nle``, ``J̇ q̇`` used). The law
    refuses a sample (``LAW_REFUSED``, the Python driver then raises as :meth:`step` does) on a
    guard status, a condition number above the limit or a nominal ``M`` that is not positive
    definite.
    """
    W, iw, LOG, G, RF = borrowed(W), borrowed(iw), borrowed(LOG), borrowed(G), borrowed(RF)
    LW, Liw, R_d = borrowed(LW), borrowed(Liw), borrowed(R_d)
    posture, scratch, out = borrowed(posture), borrowed(scratch), borrowed(out)
    ctrl = open_chain(k0 - k0, CW, CI)
    log, sv = log_layout(iw), scratch_views(scratch, iw)
    p, R, vel, J6, tau, perr = sv.p, sv.R, sv.vel, sv.J6, sv.tau, sv.perr
    M, Minv, nle, jdv6 = sv.M, sv.Minv, sv.nle, sv.jdv6
    cond_limit = model_based_views(LW, Liw).cfg[COND_LIMIT]
    has_s = k0 < 0  # False, typed bool: the interval's own signature (the law has no surface)
    out[0], out[1], out[2] = ks - 1, DONE, 0
    for k in range(ks, min(k1, iw[I_NSAMPLES])):
        i = k - k0
        q, v = log_row(LOG, log, F_Q, k), log_row(LOG, log, F_V, k)
        controller_frame(ctrl, q, v, posture, redundant, p, R, vel, J6, perr)
        if not chain_model_terms(ctrl, M, Minv, nle, jdv6):
            out[1], out[2] = LAW_REFUSED, 0
            return
        condition = model_based_step(Minv, J6, jdv6, nle, p, R, v, q, perr,
                                     log_row(LOG, log, F_FM, k), log_row(LOG, log, F_XD, k),
                                     RF[i, 0], RF[i, 1], R_d, LW, Liw, tau)
        if not (condition >= 0.0 and condition <= cond_limit):
            out[1], out[2] = LAW_REFUSED, 0
            return
        code = interval(k, i, tau, perr, has_s, W, iw, LOG, G, RF, engine, EW, EI)
        if code != OK:
            out[0], out[1], out[2] = k if code != BAD_TORQUE else k - 1, STOPPED, code
            return
        out[0] = k
