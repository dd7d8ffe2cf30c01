"""The analytical Cartesian (operational-space) model at one state, eq. (5)–(7).

Pinocchio gives ``M`` (``crba``), the kinematics with ``J`` and ``J̇``
(``computeJointJacobiansTimeVariation``), ``C``, ``g`` and ``M⁻¹`` on the robot's reused
``Data``; :func:`rtdic.law.cartesian.cartesian_terms` (the equations, one source) does the rest,
compiled or as plain NumPy (``backend``).

Singularities are reported, not hidden: when ``cond(J M⁻¹ Jᵀ)`` exceeds ``robot.cond_limit``,
:class:`~rtdic.errors.SingularityError` is raised (the inverse would be numerical garbage).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from rtdic.errors import SingularityError
from rtdic.jit import Backend, choose_backend, kernel
from rtdic.law.cartesian import cartesian_terms

if TYPE_CHECKING:
    from rtdic.model.robot import Robot

_CARTESIAN_TERMS = kernel(cartesian_terms)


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


def cartesian_model(
    robot: Robot, q: np.ndarray, v: np.ndarray, backend: Backend = "auto"
) -> CartesianModel:
    """Compute the Cartesian model of ``robot`` at ``(q, v)`` with one reused ``Data``.

    Args:
        robot: the robot.
        q: joint configuration ``(nq,)``.
        v: joint velocity ``(nv,)`` [rad/s | m/s].
        backend: ``"auto"``/``"compiled"`` (the compiled kernel) or ``"python"`` (the same
            function as NumPy code; nothing is compiled).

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
    used = choose_backend(backend, "cartesian_model").used
    pin.crba(model, data, q)
    pin.computeJointJacobiansTimeVariation(model, data, q, v)
    placement = pin.updateFramePlacement(model, data, fid)
    J6 = jacobian6(pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED))
    Jdot6 = jacobian6(pin.getFrameJacobianTimeVariation(model, data, fid,
                                                         pin.LOCAL_WORLD_ALIGNED))
    C = pin.computeCoriolisMatrix(model, data, q, v)
    g = pin.computeGeneralizedGravity(model, data, q)
    Minv = pin.computeMinverse(model, data, q)
    terms = _CARTESIAN_TERMS if used == "compiled" else _CARTESIAN_TERMS.python
    out = terms(data.M, Minv, C, g, J6, Jdot6, robot.task.rows, q, v, robot.cond_limit)
    M, C, g, J, Jdot, M_x, J_bar, C_x, c_x, g_x, xdot, condition = out
    if condition < 0.0:  # the flag for a non-finite state
        robot.check_state(q, v)
    if not condition <= robot.cond_limit:
        raise SingularityError(condition, robot.cond_limit)
    return CartesianModel(
        x=robot.task.coordinates(placement), xdot=xdot, J=J, Jdot=Jdot, M_x=M_x, C_x=C_x,
        g_x=g_x, c_x=c_x, J_bar=J_bar, M=M, C=C, g=g, condition=float(condition),
        placement=placement.copy(),
    )


def jacobian6(J: np.ndarray) -> np.ndarray:
    """A frame Jacobian as ``(6, nv)``: Pinocchio returns a 6×1 one (a 1-DoF robot) as ``(6,)``."""
    return J if J.ndim == 2 else J.reshape(6, 1)
