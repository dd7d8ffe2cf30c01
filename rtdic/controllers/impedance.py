"""Model-based Cartesian impedance control: the classical baseline that needs the model.

The law is :func:`rtdic.law.model_based.model_based_step`; this class owns its buffers and
feeds it, per sample, what Pinocchio computes from the controller's *nominal* model: ``M⁻¹``,
the frame Jacobian and its time variation, and the nonlinear effects ``n = C q̇ + g``
(``c_x + g_x = J̄ᵀ n − M_x J̇ q̇`` exactly). With a perfect model and no disturbance the closed
loop is exactly the target impedance; any model error (payload, mass scale) shows up as
impedance error, which is what the comparison with the TDE controllers is for.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from rtdic.controllers.base import Controller, LawBuffers
from rtdic.controllers.gains import Sampling, TargetImpedance
from rtdic.controllers.nullspace import NullSpaceGains
from rtdic.controllers.signals import ImpedanceSignals
from rtdic.errors import ParameterError, SingularityError
from rtdic.jit import Backend, kernel
from rtdic.law import model_based as law
from rtdic.law.guard import OK
from rtdic.model.cartesian import jacobian6
from rtdic.model.robot import Robot

#: The law's kernel (public: the background warm-up compiles it with the fused loop's types).
MODEL_BASED_STEP = kernel(law.model_based_step)


class ModelBasedImpedanceController(Controller):
    """Classical impedance control with the nominal Cartesian model.

    Args:
        robot: the nominal model (may differ from the plant).
        impedance: target impedance ``M_m, D_m, K_m``.
        sampling: control period (the delay is unused).
        nullspace: null-space gains for redundant tasks.
        name: label for logs.
        backend: ``"auto"`` (compiled), ``"compiled"`` or ``"python"`` (the same law,
            uncompiled).
    """

    type_name = "impedance"
    FUSED_LAW = "model_based"

    def __init__(
        self,
        robot: Robot,
        impedance: TargetImpedance,
        sampling: Sampling,
        *,
        nullspace: NullSpaceGains | None = None,
        name: str | None = None,
        backend: Backend = "auto",
    ):
        super().__init__(robot, sampling.period, nullspace, name)
        if impedance.dim != self.dim:
            raise ParameterError(f"impedance has {impedance.dim} axes, the task has {self.dim}")
        self.impedance = impedance
        self.sampling = sampling
        self._use_kernel(MODEL_BASED_STEP, backend)
        m, nv, task = self.dim, robot.nv, robot.task
        self._W, self._iw = law.model_based_buffers(m, nv, task.n_position, task.orientation)
        lv = law.model_based_views(self._W, self._iw)
        lv.kp[:], lv.kd[:], lv.inv_mm[:] = impedance.K_p, impedance.K_d, 1.0 / impedance.M_m
        if self._redundant:
            ns = self.nullspace
            lv.ns_k[:], lv.ns_d[:] = ns.stiffness, ns.damping  # type: ignore[union-attr]
        lv.cfg[law.COND_LIMIT] = robot.cond_limit
        lv.cfg[law.REDUNDANT] = 1.0 if self._redundant else 0.0
        lv.rows[:], lv.axes[:] = task.rows, task.axes
        sig = lv.sig
        self._signals = ImpedanceSignals(*(sig[i] for i in range(len(law.SIGNAL_ROWS))))
        placement = robot.data.oMf[robot.frame_id]  # views of Data (see tde._frame_views)
        self._view_data, self._p_view, self._R_view = robot.data, placement.translation, \
            placement.rotation

    def law_buffers(self) -> LawBuffers:
        """The law's buffers (a loop that runs the law itself, :mod:`rtdic.sim.fused`)."""
        return LawBuffers(self._W, self._iw, np.zeros(0, dtype=np.int64),
                          np.asarray(self._posture, float), self._redundant,
                          None if self._pose_task else self._eye3)

    @property
    def signals(self) -> ImpedanceSignals:
        """The signals of the last step (views of the controller's buffer)."""
        return self._signals

    def _compute(
        self, q: np.ndarray, v: np.ndarray, f_e: np.ndarray, x: np.ndarray, xdot: np.ndarray,
        xddot: np.ndarray, R_d: np.ndarray, tau: np.ndarray,
    ) -> int:
        """Joint torques ``Jᵀ F_u`` (+ null-space term) for this sample."""
        robot = self.robot
        model, data, fid = robot.model, robot.data, robot.frame_id
        if data is not self._view_data:
            placement = data.oMf[fid]
            self._view_data, self._p_view, self._R_view = data, placement.translation, \
                placement.rotation
        Minv = pin.computeMinverse(model, data, q)
        nle = pin.nonLinearEffects(model, data, q, v)
        pin.computeJointJacobiansTimeVariation(model, data, q, v)
        pin.updateFramePlacement(model, data, fid)
        J6 = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
        Jdot6 = pin.getFrameJacobianTimeVariation(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
        if J6.ndim == 1:  # a 1-DoF robot: Pinocchio returns 6×1 matrices as vectors
            J6, Jdot6 = jacobian6(J6), jacobian6(Jdot6)
        if self._redundant:
            self._posture_error(q, self._perr)
        with np.errstate(over="ignore", invalid="ignore"):  # the law refuses what overflows
            jdv6 = Jdot6 @ v
        condition = self._step_fn(
            Minv, J6, jdv6, nle, self._p_view, self._R_view, v, q, self._perr, f_e, x, xdot,
            xddot, R_d, self._W, self._iw, tau,
        )
        if condition < 0.0:  # a guard status, negated
            return int(-condition)
        if not condition <= robot.cond_limit:
            raise SingularityError(condition, robot.cond_limit)
        return OK
