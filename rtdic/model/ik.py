"""Initial states: inverse kinematics onto ``x_d(0)`` and the matching joint velocity."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from rtdic.errors import RtdicError
from rtdic.model.robot import Robot
from rtdic.model.task_space import Reference
from rtdic.validation import as_real_array, check_finite


def solve_ik(
    robot: Robot,
    ref: Reference,
    q_start: np.ndarray | None = None,
    *,
    tol: float = 1e-10,
    max_iter: int = 500,
    damping: float = 1e-6,
) -> np.ndarray:
    """Damped least-squares IK: a ``q`` whose task coordinates equal ``ref`` (to ``tol``).

    Starts from ``q_start`` (default ``robot.q_neutral``); for redundant robots the step is the
    minimum-norm one, so the solution stays near the start.

    Raises:
        RtdicError: when the target is not reached (out of reach or a singular path).
    """
    q = robot.q_neutral.copy() if q_start is None else as_real_array(q_start, (robot.nq,),
                                                                      "q_start").copy()
    check_finite(q, "q_start")
    task = robot.task
    err = np.inf
    for _ in range(max_iter):
        kin = robot.kinematics(q, np.zeros(robot.nv))
        e = task.error(ref, kin.placement)
        err = float(np.linalg.norm(e))
        if err < tol:
            return q
        J = kin.J
        step = J.T @ np.linalg.solve(J @ J.T + damping * np.eye(task.dim), e)
        scale = min(1.0, 0.5 / max(float(np.linalg.norm(step)), 1e-12))
        q = pin.integrate(robot.model, q, scale * step)
    raise RtdicError(
        f"inverse kinematics did not reach x_d(0) = {ref.x.tolist()} (residual {err:.3g}); "
        "the point may be out of reach: give initial.q explicitly"
    )


def task_velocity_to_joint(robot: Robot, q: np.ndarray, xdot: np.ndarray) -> np.ndarray:
    """The minimum-norm joint velocity with ``J(q) v = ẋ``.

    Raises:
        ParameterError, DimensionError: ``q`` or ``xdot`` not finite real arrays of the
            model's and the task's sizes.
    """
    J = robot.kinematics(q, np.zeros(robot.nv)).J
    xdot = as_real_array(xdot, (robot.task.dim,), "xdot")
    check_finite(xdot, "xdot")
    return J.T @ np.linalg.solve(J @ J.T, xdot)
