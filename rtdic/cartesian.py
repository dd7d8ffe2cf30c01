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
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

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

    Six Pinocchio calls: ``computeAllTerms`` (M, kinematics, joint Jacobians),
    ``computeJointJacobiansTimeVariation``, ``computeCoriolisMatrix``,
    ``computeGeneralizedGravity``, ``computeMinverse`` and ``updateFramePlacement``; no
    pseudo-inverse (the only inverse is of the small, SPD ``J M⁻¹ Jᵀ``).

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
