"""Rotations: ``log3`` and the orientation error ``log3(R_d Rᵀ)`` of pose tasks.

Written in the array subset that numba compiles; every backend runs this source. Pinocchio's
:func:`pinocchio.log3` (used by :class:`~rtdic.model.task_space.TaskSpace`) is its registered
twin (:mod:`rtdic.twins`).
"""

from __future__ import annotations

import math

import numpy as np

KERNEL_SOURCE = True  # rtdic.jit compiles this module's functions from this one source

_EPS = float(np.finfo(np.float64).eps)
_PREC = _EPS ** (1.0 / 3.0)  # Pinocchio's TaylorSeriesExpansion<double>::precision<2>()


#: Inlined by the compiled backend into the step that calls them (see rtdic.jit.compile).
INLINE = ("relative_rotation", "orientation_error", "task_coordinates", "task_error")


def log3(R: np.ndarray, out: np.ndarray) -> None:
    """Rotation vector of ``R`` into ``out`` [rad]: Pinocchio's ``log3``, step for step.

    As ``pinocchio::log3_impl`` (Pinocchio 3–4): ``R`` is re-orthonormalised, the nominal branch
    is ``θ / sin θ · unskew(R)`` (a series near θ = 0) and, within ``ε^(1/3)`` of θ = π, the
    axis comes from the largest diagonal entry (a quaternion-like formula).

    Args:
        R: a rotation matrix ``(3, 3)``.
        out: the rotation vector ``(3,)``, written.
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


def relative_rotation(A: np.ndarray, B: np.ndarray, out: np.ndarray) -> None:
    """``out = A Bᵀ`` for rotations ``(3, 3)``."""
    for i in range(3):
        for j in range(3):
            out[i, j] = A[i, 0] * B[j, 0] + A[i, 1] * B[j, 1] + A[i, 2] * B[j, 2]


def orientation_error(R_d: np.ndarray, R: np.ndarray, out: np.ndarray) -> None:
    """``out = log3(R_d Rᵀ)`` [rad]: the orientation error of a pose task, world axes."""
    RdRt = np.empty((3, 3))
    relative_rotation(R_d, R, RdRt)
    log3(RdRt, out)


def task_coordinates(
    p: np.ndarray, R: np.ndarray, axes: np.ndarray, orientation: bool, out: np.ndarray
) -> None:
    """Task coordinates of a frame: ``p[axes]``, then ``log3(R)`` for a pose task [m | rad]."""
    npos = axes.shape[0]
    for i in range(npos):
        out[i] = p[axes[i]]
    if orientation:
        log3(R, out[npos:])


def task_error(
    p: np.ndarray, R: np.ndarray, x_d: np.ndarray, R_d: np.ndarray, axes: np.ndarray,
    orientation: bool, out: np.ndarray,
) -> None:
    """Task error ``e = x_d − x`` [m | rad]; orientation part ``log3(R_d Rᵀ)``."""
    npos = axes.shape[0]
    for i in range(npos):
        out[i] = x_d[i] - p[axes[i]]
    if orientation:
        orientation_error(R_d, R, out[npos:])
