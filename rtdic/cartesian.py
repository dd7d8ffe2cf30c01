"""The analytical Cartesian (operational-space) model, eq. (5)–(7) of the paper.

For a task Jacobian ``J`` (m×n, full row rank, m ≤ n) and joint dynamics
``M q̈ + C q̇ + g = τ``::

    M_x = (J M⁻¹ Jᵀ)⁻¹                  J̄ = M⁻¹ Jᵀ M_x   (dynamically consistent inverse)
    C_x = J̄ᵀ C J̄ − M_x J̇ J̄            g_x = J̄ᵀ g
    c_x = J̄ᵀ C q̇ − M_x J̇ q̇             (the Coriolis force vector, with the full q̇)

so that ``M_x ẍ + c_x + g_x = J̄ᵀ τ`` holds exactly for the joint dynamics. For square ``J``,
``J̄ = J⁻¹`` and these are eq. (5)–(7) with the correction of eq. (6) (``C_x = J⁻ᵀ C J⁻¹ −
M_x J̇ J⁻¹``) and ``C_x ẋ = c_x``. For redundant ``J`` the matrix form holds, ``C_x ẋ = c_x``,
only when the null-space velocity ``(I − J̄ J) q̇`` is zero; ``c_x`` is exact always.

Singularities are reported, not hidden: when ``cond(J M⁻¹ Jᵀ)`` exceeds ``robot.cond_limit``,
:class:`~rtdic.errors.SingularityError` is raised (the inverse would be numerical garbage).

:func:`cartesian_model` does the linear algebra after the Pinocchio calls in one compiled
kernel (about twenty small NumPy operations cost more than the Pinocchio calls themselves);
:func:`cartesian_model_reference` is the NumPy version it is tested against.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin
from numba import njit

from rtdic.borrow import borrowed
from rtdic.dense import spd_inverse, symmetric_eigenvalues
from rtdic.errors import SingularityError

if TYPE_CHECKING:
    from rtdic.robot import Robot


@dataclass(frozen=True)
class CartesianModel:
    """Cartesian model of a robot at one state ``(q, v)``.

    Attributes:
        x: task coordinates ``(m,)`` [m | rad].
        xdot: task velocity ``J q̇`` ``(m,)`` [m/s | rad/s].
        J: task Jacobian ``(m, n)``.
        Jdot: its time derivative ``(m, n)``.
        M_x: Cartesian inertia ``(m, m)`` [kg | kg·m²].
        C_x: Cartesian Coriolis matrix ``(m, m)``.
        g_x: Cartesian gravity force ``(m,)`` [N | N·m].
        c_x: Coriolis force vector ``(m,)`` computed with the full ``q̇``.
        J_bar: dynamically consistent generalized inverse ``M⁻¹ Jᵀ M_x`` ``(n, m)``.
        M: joint inertia ``(n, n)``.
        C: joint Coriolis matrix ``(n, n)`` (Pinocchio's, ``Ṁ − 2C`` skew-symmetric).
        g: joint gravity torques ``(n,)``.
        condition: condition number of ``J M⁻¹ Jᵀ``.
        placement: end-effector placement in the world.
    """

    x: np.ndarray
    xdot: np.ndarray
    J: np.ndarray
    Jdot: np.ndarray
    M_x: np.ndarray
    C_x: np.ndarray
    g_x: np.ndarray
    c_x: np.ndarray
    J_bar: np.ndarray
    M: np.ndarray
    C: np.ndarray
    g: np.ndarray
    condition: float
    placement: pin.SE3


def _symmetric(upper: np.ndarray) -> np.ndarray:
    """Full symmetric matrix from one whose upper triangle is valid (Pinocchio's M, M⁻¹)."""
    return np.triu(upper) + np.triu(upper, 1).T


def cartesian_model(robot: Robot, q: np.ndarray, v: np.ndarray) -> CartesianModel:
    """Compute the Cartesian model of ``robot`` at ``(q, v)`` with one reused ``Data``.

    Pinocchio gives ``M`` (``crba``), the kinematics with ``J`` and ``J̇``
    (``computeJointJacobiansTimeVariation``), ``C``, ``g`` and ``M⁻¹``; one compiled kernel
    does the rest. No pseudo-inverse: the only inverse is of the small, SPD ``J M⁻¹ Jᵀ``
    (Cholesky), whose eigenvalues (Jacobi) give the condition number. Equal to
    :func:`cartesian_model_reference` to rounding.

    Raises:
        DimensionError: for a wrong-length ``q`` or ``v``.
        RtdicError: for NaN or infinite ``q`` or ``v``.
        SingularityError: when ``cond(J M⁻¹ Jᵀ)`` exceeds ``robot.cond_limit``.
    """
    model, data, fid = robot.model, robot.data, robot.frame_id
    if not (isinstance(q, np.ndarray) and isinstance(v, np.ndarray) and q.dtype == np.float64
            and v.dtype == np.float64 and q.shape == (model.nq,) and v.shape == (model.nv,)):
        robot.check_state(q, v)
        q, v = np.asarray(q, dtype=float), np.asarray(v, dtype=float)
    pin.crba(model, data, q)
    pin.computeJointJacobiansTimeVariation(model, data, q, v)
    placement = pin.updateFramePlacement(model, data, fid)
    J6 = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
    Jdot6 = pin.getFrameJacobianTimeVariation(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
    C = pin.computeCoriolisMatrix(model, data, q, v)
    g = pin.computeGeneralizedGravity(model, data, q)
    Minv = pin.computeMinverse(model, data, q)
    out = _cartesian_kernel(data.M, Minv, C, g, J6, Jdot6, robot.task.rows, q, v,
                            robot.cond_limit)
    M, C, g, J, Jdot, M_x, J_bar, C_x, c_x, g_x, xdot, condition = out
    if condition < 0.0:  # the kernel's flag for a non-finite state
        robot.check_state(q, v)
    if not condition <= robot.cond_limit:
        raise SingularityError(condition, robot.cond_limit)
    return CartesianModel(
        x=robot.task.coordinates(placement), xdot=xdot, J=J, Jdot=Jdot, M_x=M_x, C_x=C_x,
        g_x=g_x, c_x=c_x, J_bar=J_bar, M=M, C=C, g=g, condition=condition,
        placement=placement.copy(),
    )


def cartesian_model_reference(robot: Robot, q: np.ndarray, v: np.ndarray) -> CartesianModel:
    """The NumPy implementation of :func:`cartesian_model` (the reference it is tested against).

    Six Pinocchio calls: ``computeAllTerms`` (M, kinematics, joint Jacobians),
    ``computeJointJacobiansTimeVariation``, ``computeCoriolisMatrix``,
    ``computeGeneralizedGravity``, ``computeMinverse`` and ``updateFramePlacement``, then NumPy.

    Raises:
        DimensionError: for a wrong-length ``q`` or ``v``.
        SingularityError: when ``cond(J M⁻¹ Jᵀ)`` exceeds ``robot.cond_limit``.
    """
    robot.check_state(q, v)
    model, data, fid, rows = robot.model, robot.data, robot.frame_id, robot.task.rows
    pin.computeAllTerms(model, data, q, v)
    pin.computeJointJacobiansTimeVariation(model, data, q, v)
    placement = pin.updateFramePlacement(model, data, fid)
    J = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)[rows]
    Jdot = pin.getFrameJacobianTimeVariation(model, data, fid, pin.LOCAL_WORLD_ALIGNED)[rows]
    M = _symmetric(data.M)
    C = pin.computeCoriolisMatrix(model, data, q, v).copy()
    g = pin.computeGeneralizedGravity(model, data, q).copy()
    Minv = _symmetric(pin.computeMinverse(model, data, q))

    lam_inv = J @ Minv @ J.T
    eig = np.linalg.eigvalsh(lam_inv)
    condition = float(eig[-1] / eig[0]) if eig[0] > 0 else float("inf")
    if not condition <= robot.cond_limit:
        raise SingularityError(condition, robot.cond_limit)
    M_x = np.linalg.inv(lam_inv)
    M_x = 0.5 * (M_x + M_x.T)
    J_bar = Minv @ J.T @ M_x
    JbT = J_bar.T
    C_x = JbT @ C @ J_bar - M_x @ Jdot @ J_bar
    c_x = JbT @ (C @ v) - M_x @ (Jdot @ v)
    g_x = JbT @ g
    return CartesianModel(
        x=robot.task.coordinates(placement),
        xdot=J @ v,
        J=J,
        Jdot=Jdot,
        M_x=M_x,
        C_x=C_x,
        g_x=g_x,
        c_x=c_x,
        J_bar=J_bar,
        M=M,
        C=C,
        g=g,
        condition=condition,
        placement=placement.copy(),
    )


# ------------------------------------------------------------------------------ compiled kernel
# Plain loops: numba's ``@`` and ``np.linalg`` need SciPy's BLAS and LAPACK (see rtdic.dense).
_JIT = {"cache": True, "error_model": "numpy"}


@njit(**_JIT, inline="always")
def _matmul(A: np.ndarray, B: np.ndarray) -> np.ndarray:  # pragma: no cover - compiled
    """``A B``."""
    out = np.empty((A.shape[0], B.shape[1]))
    for i in range(A.shape[0]):
        for j in range(B.shape[1]):
            acc = 0.0
            for k in range(A.shape[1]):
                acc += A[i, k] * B[k, j]
            out[i, j] = acc
    return out


@njit(**_JIT, inline="always")
def _matvec(A: np.ndarray, x: np.ndarray) -> np.ndarray:  # pragma: no cover - compiled
    """``A x``."""
    out = np.empty(A.shape[0])
    for i in range(A.shape[0]):
        acc = 0.0
        for k in range(A.shape[1]):
            acc += A[i, k] * x[k]
        out[i] = acc
    return out


@njit(**_JIT, inline="always")
def _from_upper(A: np.ndarray) -> np.ndarray:  # pragma: no cover - compiled
    """Full symmetric matrix from the upper triangle of ``A`` (as :func:`_symmetric`)."""
    n = A.shape[0]
    out = np.empty((n, n))
    for i in range(n):
        for j in range(i, n):
            out[i, j] = A[i, j]
            out[j, i] = A[i, j]
    return out


@njit(**_JIT)
def task_inertia(
    Minv: np.ndarray, J: np.ndarray, cond_limit: float
) -> tuple[np.ndarray, np.ndarray, float]:  # pragma: no cover - compiled
    """``M_x = (J M⁻¹ Jᵀ)⁻¹`` (symmetrised), ``J̄ = M⁻¹ Jᵀ M_x`` and ``cond(J M⁻¹ Jᵀ)``.

    Args:
        Minv: the full symmetric ``M⁻¹`` ``(n, n)``.
        J: the task Jacobian ``(m, n)``.
        cond_limit: the largest accepted condition number; beyond it (or for NaN) ``M_x`` and
            ``J̄`` are returned as NaN.
    """
    m, n = J.shape
    lam_inv = _matmul(_matmul(J, Minv), J.T)
    eig = np.empty(m)
    symmetric_eigenvalues(lam_inv, eig)
    condition = eig[m - 1] / eig[0] if eig[0] > 0.0 else math.inf
    M_x = np.full((m, m), np.nan)
    if not condition <= cond_limit:
        return M_x, np.full((n, m), np.nan), condition
    inv = np.empty((m, m))
    if not spd_inverse(lam_inv, inv):
        return M_x, np.full((n, m), np.nan), math.inf
    for i in range(m):
        for j in range(m):
            M_x[i, j] = 0.5 * (inv[i, j] + inv[j, i])
    return M_x, _matmul(_matmul(Minv, J.T), M_x), condition


@njit(**_JIT)
def _cartesian_kernel(M_upper, Minv_upper, C_in, g_in, J6, Jdot6, rows, q, v,
                      cond_limit):  # pragma: no cover - compiled; equal to the reference
    """Everything of :func:`cartesian_model` after the Pinocchio calls, in one call.

    Returns ``(M, C, g, J, Jdot, M_x, J̄, C_x, c_x, g_x, ẋ, condition)``; ``condition`` is −1
    for a non-finite ``q`` or ``v`` and above ``cond_limit`` (or NaN) for a singular task, and
    then the task-space arrays are NaN.
    """
    # the caller keeps every argument alive: views without reference counts (rtdic.borrow)
    M_upper, Minv_upper, C_in, g_in = borrowed(M_upper), borrowed(Minv_upper), \
        borrowed(C_in), borrowed(g_in)
    J6, Jdot6, rows, q, v = borrowed(J6), borrowed(Jdot6), borrowed(rows), borrowed(q), \
        borrowed(v)
    n, m = v.shape[0], rows.shape[0]
    finite = True
    for i in range(q.shape[0]):
        finite = finite and math.isfinite(q[i])
    for i in range(n):
        finite = finite and math.isfinite(v[i])
    M, Minv = _from_upper(M_upper), _from_upper(Minv_upper)
    C, g = C_in.copy(), g_in.copy()
    J, Jdot = np.empty((m, n)), np.empty((m, n))
    for i in range(m):
        for j in range(n):
            J[i, j] = J6[rows[i], j]
            Jdot[i, j] = Jdot6[rows[i], j]
    xdot = _matvec(J, v)
    M_x, J_bar, condition = task_inertia(Minv, J, cond_limit)
    if not finite:
        condition = -1.0
    JbT = J_bar.T.copy()
    C_x = _matmul(_matmul(JbT, C), J_bar) - _matmul(_matmul(M_x, Jdot), J_bar)
    c_x = _matvec(JbT, _matvec(C, v)) - _matvec(M_x, _matvec(Jdot, v))
    g_x = _matvec(JbT, g)
    return M, C, g, J, Jdot, M_x, J_bar, C_x, c_x, g_x, xdot, condition
