"""Model-based Cartesian impedance control: the classical baseline that needs the model.

``F_u = M_x ẍ* + c_x + g_x − F_e`` with ``ẍ* = ẍ_d + K_d ė + K_p e + M_m⁻¹ F_e`` (the target
impedance's acceleration, eq. 10–11) and ``M_x, c_x, g_x`` from the controller's *nominal*
robot model (:mod:`rtdic.cartesian`). With a perfect model and no disturbance the closed loop is
exactly the target impedance; any model error (payload, mass scale) shows up as impedance error,
which is what the comparison with the TDE controllers is for. For a redundant task the posture
term is projected with the dynamically consistent inverse.
"""

from __future__ import annotations

import numpy as np

from rtdic.controllers.base import Controller, NullSpaceGains
from rtdic.controllers.gains import Sampling, TargetImpedance
from rtdic.errors import ParameterError
from rtdic.robot import Robot
from rtdic.task_space import Reference


class ModelBasedImpedanceController(Controller):
    """Classical impedance control with the nominal Cartesian model.

    Args:
        robot: the nominal model (may differ from the plant).
        impedance: target impedance ``M_m, D_m, K_m``.
        sampling: control period (the delay is unused).
        nullspace: null-space gains for redundant tasks.
        name: label for logs.
    """

    type_name = "impedance"

    def __init__(
        self,
        robot: Robot,
        impedance: TargetImpedance,
        sampling: Sampling,
        *,
        nullspace: NullSpaceGains | None = None,
        name: str | None = None,
    ):
        super().__init__(robot, sampling.period, nullspace, name)
        if impedance.dim != self.dim:
            raise ParameterError(f"impedance has {impedance.dim} axes, the task has {self.dim}")
        self.impedance = impedance
        self.sampling = sampling
        self._kp, self._kd, self._inv_mm = impedance.K_p, impedance.K_d, 1.0 / impedance.M_m

    def step(
        self, t: float, q: np.ndarray, v: np.ndarray, f_e: np.ndarray, ref: Reference
    ) -> np.ndarray:
        """Joint torques ``Jᵀ F_u`` (+ null-space term) for this sample."""
        self._tick(t)
        self._check_inputs(f_e, ref)
        cm = self.robot.cartesian_model(q, v)
        e = self.robot.task.error(ref, cm.placement)
        e_dot = ref.xdot - cm.xdot
        a = ref.xddot + self._kd * e_dot + self._kp * e + self._inv_mm * f_e
        F_u = cm.M_x @ a + cm.c_x + cm.g_x - f_e
        tau = cm.J.T @ F_u
        tau_null = self._nullspace_torque(q, v, cm.J, cm.J_bar.T)
        if tau_null is not None:
            tau = tau + tau_null
        self._signals = {"e": e, "e_dot": e_dot, "x": cm.x, "xdot": cm.xdot, "a": a, "F_u": F_u}
        return tau
