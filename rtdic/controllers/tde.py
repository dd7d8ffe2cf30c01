"""The proposed robust TDE impedance controller (eq. 12–23) and its TDIC baseline (``Δa = 0``).

The law is :func:`rtdic.law.proposed.tde_step` (its docstring and those of the modules it calls
give the discrete-time realisation); this class validates the parameters once, owns the state
buffers the law advances, and runs the law on the chosen backend: ``"compiled"`` (the kernel
that :mod:`rtdic.jit` compiles from that function) or ``"python"`` (the same function,
uncompiled). Per sample: one Pinocchio call (``computeFrameJacobian``) and one call of the law.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from rtdic.controllers.base import Controller, LawBuffers
from rtdic.controllers.gains import GfteGains, Sampling, StaGains, TargetImpedance
from rtdic.controllers.nullspace import NullSpaceGains
from rtdic.controllers.signals import TdeSignals
from rtdic.errors import ParameterError, shown
from rtdic.jit import Backend, kernel
from rtdic.law import proposed as law
from rtdic.law.gfte import filter_coefficients
from rtdic.law.tde import ESTIMATORS, FU_HEAD, lowpass_coefficient
from rtdic.model.cartesian import jacobian6
from rtdic.model.robot import Robot
from rtdic.validation import as_spd_matrix

#: The law's kernel (public: :mod:`rtdic.experiments.experiment.warmup` compiles it in the
#: background).
TDE_STEP = kernel(law.tde_step)


class TdeImpedanceController(Controller):
    """Robust artificial-delay impedance control (``sta`` given) or TDIC (``sta=None``).

    Args:
        robot: the controller's robot model (only kinematics are used: no M, C or g).
        impedance: target impedance (its ``M_m`` scales ``F_e`` in eq. 13).
        sampling: control period and delay.
        m_bar: ``M̄_x`` (eq. 16) as a diagonal (scalar/vector) or a full SPD matrix
            [kg | kg·m²].
        gains: ``Γ1, Γ2``; ``None`` factors them from ``impedance``.
        sta: super-twisting gains; ``None`` gives TDIC (``Δa = 0``).
        estimator: ``"velocity_difference"`` or ``"position_difference"``.
        cutoff_hz: optional low-pass cutoff of the acceleration estimate [Hz].
        nullspace: null-space gains for redundant tasks.
        name: label for logs.
        backend: ``"auto"`` (compiled; the law applies to every robot), ``"compiled"`` or
            ``"python"`` (the same law, uncompiled).
    """

    #: ``"rtdic"`` (the proposed law); an instance without ``sta`` is ``"tdic"``.
    type_name = "rtdic"
    FUSED_LAW = "tde"

    def __init__(
        self,
        robot: Robot,
        impedance: TargetImpedance,
        sampling: Sampling,
        m_bar: object,
        gains: GfteGains | None = None,
        sta: StaGains | None = None,
        *,
        estimator: str = "velocity_difference",
        cutoff_hz: float | None = None,
        nullspace: NullSpaceGains | None = None,
        name: str | None = None,
        backend: Backend = "auto",
    ):
        super().__init__(robot, sampling.period, nullspace, name)
        m = self.dim
        if impedance.dim != m:
            raise ParameterError(f"impedance has {impedance.dim} axes, the task has {m}")
        if estimator not in ESTIMATORS:
            raise ParameterError(
                f"unknown acceleration estimator {shown(estimator)}; use one of {ESTIMATORS}"
            )
        if cutoff_hz is not None and not cutoff_hz > 0:
            raise ParameterError(f"estimator cutoff must be > 0 Hz, got {cutoff_hz}")
        self.type_name = "rtdic" if sta is not None else "tdic"
        self.name = name or self.type_name
        self.impedance = impedance
        self.sampling = sampling
        self.gains = gains if gains is not None else GfteGains.from_impedance(impedance)
        if self.gains.gamma1.size != m:
            raise ParameterError(f"gamma1/gamma2 have {self.gains.gamma1.size} axes, task has {m}")
        self.m_bar = as_spd_matrix(m_bar, m, "m_bar")
        self.sta = sta
        self.estimator = estimator
        self.cutoff_hz = cutoff_hz
        self._use_kernel(TDE_STEP, backend)
        self._allocate()

    # ------------------------------------------------------------------------- state buffers
    def _allocate(self) -> None:
        """The law's buffers (:func:`rtdic.law.proposed.tde_views`) and the signal record."""
        robot, m, d = self.robot, self.dim, self.sampling.delay_steps
        task, nv = robot.task, robot.nv
        self._W, self._iw, self._meta = law.tde_buffers(m, nv, task.n_position, d,
                                                         task.orientation)
        lv = self._views = law.tde_views(self._W, self._iw, self._meta)
        self._st, self._fu_buf, self._ist = lv.st, lv.fu_buf, lv.ist
        prm, cfg, rows, axes = lv.prm, lv.cfg, lv.rows, lv.axes
        rows[:], axes[:] = task.rows, task.axes
        phi, ef_gain = filter_coefficients(self.gains.gamma2, self.period)
        prm[:] = np.vstack([self.gains.gamma1, self.gains.gamma2, phi, ef_gain,
                            1.0 / self.impedance.M_m])
        lv.m_bar[:] = self.m_bar
        cfg[law.PERIOD], cfg[law.DELAY] = self.period, d
        cfg[law.POSITION_EST] = 1.0 if self.estimator == "position_difference" else 0.0
        cfg[law.FU_MEAN] = cfg[law.POSITION_EST]  # the mean of two inputs pairs with it
        cfg[law.BETA] = lowpass_coefficient(
            np.inf if self.cutoff_hz is None else self.cutoff_hz, self.period
        )
        if self.sta is not None:
            g = self.sta
            cfg[law.HAS_STA] = 1.0
            cfg[[law.G01, law.G02, law.G11, law.G12, law.EPS]] = [
                g.gamma01, g.gamma02, g.gamma11, g.gamma12, g.epsilon
            ]
            cfg[law.STA_IMPLICIT] = 1.0 if g.discretization == "implicit" else 0.0
        cfg[law.REDUNDANT] = 1.0 if self._redundant else 0.0
        if self._redundant:
            lv.ns_k[:], lv.ns_d[:] = self.nullspace.stiffness, self.nullspace.damping  # type: ignore[union-attr]
        lv.prev_R[:] = np.eye(3)
        st = self._st
        self._signals = TdeSignals(
            e=st[law.E], e_dot=st[law.E_DOT], x=st[law.X], xdot=st[law.XDOT],
            alpha=st[law.ALPHA], s=st[law.S], e_f=st[law.E_F_USED], a=st[law.A],
            delta_a=st[law.DELTA_A], N_hat=st[law.N_HAT], xddot_delayed=st[law.XDD],
            F_u=st[law.F_U], y=st[law.Y], lambda1=lv.lambdas[0:1],
            lambda2=lv.lambdas[1:2],
        )
        self._view_data, self._p_view, self._R_view = _frame_views(robot)

    @property
    def signals(self) -> TdeSignals:
        """The signals of the last step (views of the state the law advances)."""
        return self._signals

    @property
    def e_f(self) -> np.ndarray:
        """GFTE filter state for the next sample (eq. 13) [m/s | rad/s] (a read-only copy)."""
        return self._st[law.E_F].copy()

    @property
    def int_alpha(self) -> np.ndarray:
        """``∫α`` up to the last sample [m | rad] (a copy)."""
        return self._st[law.INT_ALPHA].copy()

    @property
    def N_hat(self) -> np.ndarray:
        """TDE of the last step (eq. 18) [N | N·m] (a copy)."""
        return self._st[law.N_HAT].copy()

    @property
    def F_u(self) -> np.ndarray:
        """Commanded task force of the last step (eq. 19) [N | N·m] (a copy)."""
        return self._st[law.F_U].copy()

    # ------------------------------------------------------------------------------- driving
    def reset(self, q: np.ndarray, v: np.ndarray) -> None:
        """Zero ``e_f``, ``∫α``, ``y``, the delay lines and the estimator."""
        super().reset(q, v)
        lv = self._views
        for state in (lv.st, lv.lambdas, lv.fu_buf, lv.u_buf, lv.ist):
            state[:] = 0

    def applied_torque(self, q: np.ndarray, tau: np.ndarray) -> None:
        """The robot got ``tau`` [N·m], not this step's torque (a limit acted on it).

        TDE assumes it knows the force it applied ``h`` ago (eq. 18): the delay line's newest
        entry becomes the task force of ``tau``, ``F = (J Jᵀ)⁻¹ J τ`` (the part of ``τ`` that
        ``Jᵀ F`` spans; the null-space term drops out), with ``J`` at ``q``. Without it a
        saturated or rate-limited law winds up. Call it right after :meth:`step`.
        """
        robot = self.robot
        J6 = pin.computeFrameJacobian(robot.model, robot.data, np.asarray(q, float),
                                      robot.frame_id, pin.LOCAL_WORLD_ALIGNED)
        J = jacobian6(J6)[robot.task.rows]
        self._fu_buf[self._ist[FU_HEAD]] = np.linalg.solve(J @ J.T, J @ tau)

    def law_buffers(self) -> LawBuffers:
        """The law's buffers (views: a loop that runs the law advances this controller)."""
        return LawBuffers(self._W, self._iw, self._meta, np.asarray(self._posture, float),
                          self._redundant, None if self._pose_task else self._eye3)

    def _compute(
        self, q: np.ndarray, v: np.ndarray, f_e: np.ndarray, x: np.ndarray, xdot: np.ndarray,
        xddot: np.ndarray, R_d: np.ndarray, tau: np.ndarray,
    ) -> int:
        """Joint torques of eq. (23) for this sample (the law refuses non-finite input)."""
        robot = self.robot
        data = robot.data
        if data is not self._view_data:
            self._view_data, self._p_view, self._R_view = _frame_views(robot)
        J6 = pin.computeFrameJacobian(robot.model, data, q, robot.frame_id, pin.LOCAL_WORLD_ALIGNED)
        if J6.ndim == 1:  # a 1-DoF robot: Pinocchio returns a 6×1 matrix as a vector
            J6 = jacobian6(J6)
        if self._redundant:
            self._posture_error(q, self._perr)
        return self._step_fn(J6, self._p_view, self._R_view, q, v, self._perr, f_e, x, xdot,
                             xddot, R_d, self._W, self._iw, self._meta, tau)


def _frame_views(robot: Robot) -> tuple[pin.Data, np.ndarray, np.ndarray]:
    """``robot.data`` with views of its end-effector translation and rotation.

    ``data.oMf[i].translation`` and ``.rotation`` are NumPy views of the ``Data``'s own memory
    (Pinocchio never reallocates ``oMf``), refreshed by every Pinocchio call that updates the
    frame: reading them costs nothing. The ``Data`` is returned with them so that the caller
    keeps it alive and notices a replaced one.
    """
    placement = robot.data.oMf[robot.frame_id]
    return robot.data, placement.translation, placement.rotation
