"""Time-delay estimation of the unknown dynamics (eq. 16–18) and the delayed acceleration.

The controller runs at ``t_k = k T`` with ZOH torque; with ``h = d T`` (``d ≥ 1``) the TDE
``N̂ = F_u[k−d] − M̄_x ẍ̂(t−h)`` (eq. 18) needs ``F_u[k−d]`` and an estimate of ``ẍ`` around
``t_{k−d}``. Both estimators form a *velocity sequence* ``u_j`` in a ring buffer of ``d + 1``
samples and return ``(u[k−d+1] − u[k−d]) / T``:

* ``velocity_difference`` (default): ``u_j = ẋ_j = J(q_j) q̇_j`` measured. The estimate is the
  mean acceleration over ``[t_{k−d}, t_{k−d+1}]``, exactly the interval over which ``F_u[k−d]``
  was held.
* ``position_difference``: ``u_j = (x_j ⊖ x_{j−1}) / T`` from measured positions (orientation
  ``log3(R_j R_{j−1}ᵀ)``), i.e. the central second difference at ``t_{k−d}``. Its interval spans
  the hold intervals of ``F_u[k−d−1]`` and ``F_u[k−d]``: pairing it with their mean keeps
  ``N̂`` exact for ZOH input.

Optionally low-pass filtered: ``ẍ̂ ← ẍ̂ + β(raw − ẍ̂)``, ``β = 1 − exp(−2π f_c T)`` (exact ZOH
first-order filter). Start-up: ``N̂ = 0`` until the buffers hold what eq. (18) needs.

Integer state ``ist`` (see :data:`IST_FIELDS`): sample count, ring-buffer heads and counts.
"""

from __future__ import annotations

import math

import numpy as np

from rtdic.law.rotation import log3, relative_rotation

KERNEL_SOURCE = True  # rtdic.jit compiles this module's functions from this one source

#: Entries of the integer state of the TDE law.
IST_FIELDS = ("k", "fu_head", "fu_count", "u_head", "u_count", "filtered", "has_prev")
K, FU_HEAD, FU_COUNT, U_HEAD, U_COUNT, FILTERED, HAS_PREV = range(len(IST_FIELDS))

#: Acceleration estimators (``estimator`` of the TDE controllers).
ESTIMATORS = ("velocity_difference", "position_difference")


#: Inlined by the compiled backend into the step that calls them (see rtdic.jit.compile).
INLINE = ("push_velocity_sample", "delayed_acceleration", "tde_estimate", "push_command")


def lowpass_coefficient(cutoff_hz: float, period: float) -> float:
    """``β = 1 − exp(−2π f_c T)`` of the first-order filter; 1 (no filter) for ``f_c = inf``."""
    if math.isinf(cutoff_hz):
        return 1.0
    return 1.0 - math.exp(-2.0 * math.pi * cutoff_hz * period)


def push_velocity_sample(
    position_estimator: bool, T: float, xdot: np.ndarray, p: np.ndarray, R: np.ndarray,
    prev_p: np.ndarray, prev_R: np.ndarray, axes: np.ndarray, orientation: bool,
    u_buf: np.ndarray, ist: np.ndarray,
) -> None:
    """Append this sample's ``u_j`` to the ring buffer (nothing at the first position sample)."""
    usize = u_buf.shape[0]
    npos = axes.shape[0]
    if position_estimator:
        if ist[HAS_PREV] == 0:
            return
        head = (ist[U_HEAD] + 1) % usize
        for i in range(npos):
            u_buf[head, i] = (p[axes[i]] - prev_p[axes[i]]) / T
        if orientation:
            RRt, rot = np.empty((3, 3)), np.empty(3)
            relative_rotation(R, prev_R, RRt)
            log3(RRt, rot)
            for i in range(3):
                u_buf[head, npos + i] = rot[i] / T
    else:
        head = (ist[U_HEAD] + 1) % usize
        for i in range(xdot.shape[0]):
            u_buf[head, i] = xdot[i]
    ist[U_HEAD] = head
    ist[U_COUNT] += 1


def delayed_acceleration(
    d: int, T: float, beta: float, u_buf: np.ndarray, ist: np.ndarray, estimate: np.ndarray
) -> bool:
    """``ẍ̂(t − dT) = (u[k−d+1] − u[k−d]) / T`` (low-pass filtered) into ``estimate``.

    Returns whether the buffer holds enough samples (``estimate`` is unchanged otherwise).
    """
    usize = u_buf.shape[0]
    if not d < min(ist[U_COUNT], usize):
        return False
    i1 = (ist[U_HEAD] - (d - 1)) % usize
    i0 = (ist[U_HEAD] - d) % usize
    for i in range(estimate.shape[0]):
        raw = (u_buf[i1, i] - u_buf[i0, i]) / T
        if ist[FILTERED] == 1:
            estimate[i] += beta * (raw - estimate[i])
        else:
            estimate[i] = raw
    ist[FILTERED] = 1
    return True


def tde_estimate(
    d: int, ready: bool, fu_mean: bool, m_bar: np.ndarray, xddot_delayed: np.ndarray,
    fu_buf: np.ndarray, ist: np.ndarray, N_hat: np.ndarray,
) -> None:
    """``N̂ = F_u[k−d] − M̄_x ẍ̂(t−h)`` (eq. 18) into ``N_hat`` [N | N·m]; zero at start-up.

    ``fu_mean`` pairs the mean of ``F_u[k−d−1], F_u[k−d]`` with the position estimator.
    """
    m = N_hat.shape[0]
    fsize = fu_buf.shape[0]
    fcount = min(ist[FU_COUNT], fsize)
    use = ready and ((fu_mean and d < fcount) or ((not fu_mean) and d - 1 < fcount))
    for i in range(m):
        if not use:
            N_hat[i] = 0.0
            continue
        acc = 0.0
        for j in range(m):
            acc += m_bar[i, j] * xddot_delayed[j]
        fd = fu_buf[(ist[FU_HEAD] - (d - 1)) % fsize, i]
        if fu_mean:
            fd = 0.5 * (fd + fu_buf[(ist[FU_HEAD] - d) % fsize, i])
        N_hat[i] = fd - acc


def push_command(F_u: np.ndarray, fu_buf: np.ndarray, ist: np.ndarray) -> None:
    """Append this sample's ``F_u`` to the delay line of eq. (18)."""
    head = (ist[FU_HEAD] + 1) % fu_buf.shape[0]
    for i in range(F_u.shape[0]):
        fu_buf[head, i] = F_u[i]
    ist[FU_HEAD] = head
    ist[FU_COUNT] += 1
