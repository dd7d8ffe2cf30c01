"""The proposed robust TDE impedance controller (eq. 12–23) and its TDIC baseline (Δa = 0).

Discrete-time realisation at sample ``k`` (period ``T``, delay ``h = d T``):

1. ``e = x_d − x`` (orientation: ``log3(R_d Rᵀ)``), ``ė = ẋ_d − J q̇``.
2. GFTE filter (eq. 13) integrated exactly for ``F_e`` held over the period:
   ``e_f[k+1] = φ e_f[k] + (1−φ)/Γ2 · M_m⁻¹F_e[k]``, ``φ = exp(−Γ2 T)``, ``e_f[0] = 0``;
   ``ė_f[k] = −Γ2 e_f[k] + M_m⁻¹ F_e[k]``.
3. ``α = ė + Γ1 e + e_f`` (eq. 12); surface ``s = α − α[0] + Γ2 ∫α`` (eq. 15 rewritten with
   eq. 14, no measured acceleration), ``∫α`` by the trapezoidal rule.
4. ``a = ẍ_d + Γ1 ė + ė_f + Γ2 α`` (eq. 20).
5. TDE (eq. 18): ``N̂ = F_u[k−d] − M̄_x ẍ̂(t−h)``, ``ẍ̂`` from
   :class:`~rtdic.estimation.AccelerationEstimator`. With the position estimator, whose
   central difference spans the hold intervals of ``F_u[k−d−1]`` and ``F_u[k−d]``, the input
   paired with it is their mean (exact for ZOH input; the bare ``F_u[k−d]`` would leave an
   echo ``(F_u[k−d] − F_u[k−d−1])/2`` in ``N̂``). Start-up: ``N̂ = 0`` until the history
   holds ``F_u[k−d]`` and the samples the estimator needs (the first ``d`` samples for the
   velocity estimator, ``d + 1`` for the position one).
6. ``Δa`` from :class:`~rtdic.robust.SuperTwisting` (proposed) or ``0`` (TDIC).
7. ``F_u = M̄_x(a + Δa) + N̂`` (eq. 19), ``τ = Jᵀ F_u`` (eq. 23) plus, for a redundant task,
   the null-space posture term projected with the Moore–Penrose inverse (no mass matrix).
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from rtdic.controllers import kernel as kn
from rtdic.controllers.base import Controller, NullSpaceGains
from rtdic.controllers.gains import GfteGains, Sampling, TargetImpedance, as_spd_matrix
from rtdic.errors import ParameterError
from rtdic.estimation import AccelerationEstimator, DelayBuffer
from rtdic.robot import Robot
from rtdic.robust import StaGains, SuperTwisting
from rtdic.task_space import Reference


class TdeImpedanceController(Controller):
    """Robust artificial-delay impedance control (``sta`` given) or TDIC (``sta=None``).

    Args:
        robot: the controller's robot model (only kinematics are used: no M, C or g).
        impedance: target impedance (its ``M_m`` scales ``F_e`` in eq. 13).
        sampling: control period and delay.
        m_bar: ``M̄_x`` (eq. 16) as a diagonal (scalar/vector) or a full SPD matrix.
        gains: ``Γ1, Γ2``; ``None`` factors them from ``impedance``.
        sta: super-twisting gains; ``None`` gives TDIC (``Δa = 0``).
        estimator: ``"velocity_difference"`` or ``"position_difference"``.
        cutoff_hz: optional low-pass cutoff of the acceleration estimate [Hz].
        nullspace: null-space gains for redundant tasks.
        name: label for logs.
        compiled: use the compiled step of :mod:`rtdic.controllers.kernel` (the default; the
            NumPy :meth:`step_reference` is used when ``False`` or when the robot has joints
            with ``nq ≠ nv``). Both compute the same law; a test checks they agree.
    """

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
        compiled: bool = True,
    ):
        super().__init__(robot, sampling.period, nullspace, name)
        self.compiled = bool(compiled) and robot.nq == robot.nv
        m = self.dim
        if impedance.dim != m:
            raise ParameterError(f"impedance has {impedance.dim} axes, the task has {m}")
        self.type_name = "rtdic" if sta is not None else "tdic"
        self.name = name or self.type_name
        self.impedance = impedance
        self.sampling = sampling
        self.gains = gains if gains is not None else GfteGains.from_impedance(impedance)
        if self.gains.gamma1.size != m:
            raise ParameterError(f"gamma1/gamma2 have {self.gains.gamma1.size} axes, task has {m}")
        self.m_bar = as_spd_matrix(m_bar, m, "m_bar")
        self.robust = SuperTwisting(sta, m, sampling.period) if sta is not None else None
        self.estimator = AccelerationEstimator(
            estimator, sampling.period, sampling.delay_steps, m, cutoff_hz
        )
        T, g2 = sampling.period, self.gains.gamma2
        self._phi = np.exp(-g2 * T)
        self._ef_gain = (1.0 - self._phi) / g2
        self._inv_mm = 1.0 / impedance.M_m
        self._fu = DelayBuffer(sampling.delay_steps + 1, m)
        # the position estimator's central difference spans the hold intervals of F_u[k−d−1]
        # and F_u[k−d]: pairing it with their mean keeps N̂ exact for ZOH input
        self._fu_mean = estimator == "position_difference"
        self._alloc()

    def _alloc(self) -> None:
        m = self.dim
        self.e_f = np.zeros(m)
        self.int_alpha = np.zeros(m)
        self.alpha0 = np.zeros(m)
        self._alpha_prev = np.zeros(m)
        self.N_hat = np.zeros(m)
        self.F_u = np.zeros(m)
        self._zero = np.zeros(m)
        self._prev_placement: pin.SE3 | None = None
        if self.compiled:
            self._alloc_compiled()

    def _alloc_compiled(self) -> None:
        """Preallocated state of the compiled step (see :mod:`rtdic.controllers.kernel`)."""
        m, d, robot = self.dim, self.sampling.delay_steps, self.robot
        npos, nv = robot.task.n_position, robot.nv
        blocks, total = kn.packed_sizes(m, nv, npos, d)
        self._W = np.zeros(total)
        views: dict[str, np.ndarray] = {}
        o = 0
        for name, shape in blocks:
            size = int(np.prod(shape))
            views[name] = self._W[o : o + size].reshape(shape)
            o += size
        self._I = np.zeros(kn.I_ROWS + m + npos, dtype=np.int64)
        self._I[kn.I_ROWS : kn.I_ROWS + m] = robot.task.rows
        self._I[kn.I_ROWS + m :] = robot.task.axes
        self._meta = np.array([m, nv, npos, d, int(robot.task.orientation)], dtype=np.int64)
        self._ist = self._I[kn.I_IST : kn.I_IST + 7]
        self._st = views["st"]
        self._fu_buf, self._u_buf = views["fu_buf"], views["u_buf"]
        self._prm = views["prm"]
        self._prm[:] = np.vstack([
            self.gains.gamma1, self.gains.gamma2, self._phi, self._ef_gain, self._inv_mm
        ])
        views["m_bar"][:] = self.m_bar
        sta = self.robust.gains if self.robust is not None else None
        cfg = views["cfg"]
        cfg[kn.PERIOD] = self.period
        cfg[kn.DELAY] = d
        cfg[kn.HAS_STA] = 1.0 if sta is not None else 0.0
        cfg[kn.POSITION_EST] = 1.0 if self.estimator.kind == "position_difference" else 0.0
        cfg[kn.BETA] = self.estimator._beta
        if sta is not None:
            cfg[[kn.G01, kn.G02, kn.G11, kn.G12, kn.EPS]] = [
                sta.gamma01, sta.gamma02, sta.gamma11, sta.gamma12, sta.epsilon
            ]
        ns = self.nullspace
        redundant = robot.is_redundant and ns is not None
        cfg[kn.REDUNDANT] = 1.0 if redundant else 0.0
        cfg[kn.FU_MEAN] = 1.0 if self._fu_mean else 0.0
        self._cfg = cfg
        if redundant:
            views["ns_k"][:] = ns.stiffness  # type: ignore[union-attr]
            views["ns_d"][:] = ns.damping  # type: ignore[union-attr]
        self._posture_view = views["posture"]
        self._posture_view[:] = self._posture
        views["prev_R"][:] = np.eye(3)
        self._eye3 = np.eye(3)
        self._qshape, self._vshape = (robot.nq,), (robot.nv,)
        self._view_data, self._p_view, self._R_view = _frame_views(robot)
        st = self._st
        self._signals = {
            "e": st[kn.E], "e_dot": st[kn.E_DOT], "x": st[kn.X], "xdot": st[kn.XDOT],
            "alpha": st[kn.ALPHA], "s": st[kn.S], "e_f": st[kn.E_F_USED], "a": st[kn.A],
            "delta_a": st[kn.DELTA_A], "N_hat": st[kn.N_HAT], "xddot_delayed": st[kn.XDD],
            "F_u": st[kn.F_U], "y": st[kn.Y], "lambda1": cfg[kn.LAMBDA1 : kn.LAMBDA1 + 1],
            "lambda2": cfg[kn.LAMBDA2 : kn.LAMBDA2 + 1],
        }

    def reset(self, q: np.ndarray, v: np.ndarray) -> None:
        """Zero ``e_f``, ``∫α``, ``y`` and the delay buffers."""
        super().reset(q, v)
        self._alloc()
        self._fu.clear()
        self.estimator.reset()
        if self.robust is not None:
            self.robust.reset()

    def step(
        self, t: float, q: np.ndarray, v: np.ndarray, f_e: np.ndarray, ref: Reference
    ) -> np.ndarray:
        """Joint torques of eq. (23) for this sample."""
        if not self.compiled:
            return self.step_reference(t, q, v, f_e, ref)
        self._tick(t)
        self._check_inputs(f_e, ref)
        robot = self.robot
        if q.shape != self._qshape or v.shape != self._vshape:
            robot.check_state(q, v)
        data = robot.data
        if data is not self._view_data:
            self._view_data, self._p_view, self._R_view = _frame_views(robot)
        J6 = pin.computeFrameJacobian(robot.model, data, q, robot.frame_id, pin.LOCAL_WORLD_ALIGNED)
        tau = np.empty(self._vshape)
        kn.tde_step_packed(
            J6, self._p_view, self._R_view, v, q, f_e, ref.x, ref.xdot, ref.xddot,
            self._eye3 if ref.rotation is None else ref.rotation, self._W, self._I, self._meta,
            tau,
        )
        return tau

    def step_reference(
        self, t: float, q: np.ndarray, v: np.ndarray, f_e: np.ndarray, ref: Reference
    ) -> np.ndarray:
        """The NumPy implementation of :meth:`step` (the reference the compiled one matches)."""
        self._tick(t)
        self._check_inputs(f_e, ref)
        robot, task, g1, g2 = self.robot, self.robot.task, self.gains.gamma1, self.gains.gamma2
        kin = robot.kinematics(q, v)
        e = task.error(ref, kin.placement)
        e_dot = ref.xdot - kin.xdot
        f_scaled = self._inv_mm * f_e
        e_f = self.e_f
        e_f_dot = f_scaled - g2 * e_f
        alpha = e_dot + g1 * e + e_f
        if self._k == 0:
            self.alpha0 = alpha.copy()
        else:
            self.int_alpha += 0.5 * self.period * (alpha + self._alpha_prev)
        s = alpha - self.alpha0 + g2 * self.int_alpha
        a = ref.xddot + g1 * e_dot + e_f_dot + g2 * alpha

        dx = None
        if self._prev_placement is not None and self.estimator.kind == "position_difference":
            dx = _displacement(task.axes, task.orientation, kin.placement, self._prev_placement)
        self.estimator.push(kin.xdot, dx)
        xdd_delayed = self.estimator.estimate()
        d = self.sampling.delay_steps
        if self._fu_mean and self.estimator.ready and self._fu.has(d):
            fu_delayed = 0.5 * (self._fu.ago(d - 1) + self._fu.ago(d))
            self.N_hat = fu_delayed - self.m_bar @ xdd_delayed
        elif not self._fu_mean and self.estimator.ready and self._fu.has(d - 1):
            self.N_hat = self._fu.ago(d - 1) - self.m_bar @ xdd_delayed
        else:
            self.N_hat = self._zero.copy()

        if self.robust is not None:
            theta_norm = math.sqrt(float(e @ e + e_dot @ e_dot))
            delta_a = self.robust.step(s, theta_norm)
        else:
            delta_a = self._zero
        self.F_u = self.m_bar @ (a + delta_a) + self.N_hat
        tau = kin.J.T @ self.F_u
        tau_null = self._nullspace_torque(q, v, kin.J)
        if tau_null is not None:
            tau = tau + tau_null

        self._signals = {
            "e": e, "e_dot": e_dot, "x": kin.x, "xdot": kin.xdot, "alpha": alpha, "s": s,
            "e_f": e_f.copy(), "a": a, "delta_a": delta_a, "N_hat": self.N_hat,
            "xddot_delayed": xdd_delayed.copy(), "F_u": self.F_u,
            "y": self.robust.y.copy() if self.robust is not None else self._zero,
            "lambda1": self.robust.lambda1 if self.robust is not None else 0.0,
            "lambda2": self.robust.lambda2 if self.robust is not None else 0.0,
        }
        # advance the controller's own states to the next sample
        self.e_f = self._phi * e_f + self._ef_gain * f_scaled
        self._alpha_prev = alpha
        self._fu.push(self.F_u)
        if self.estimator.kind == "position_difference":
            self._prev_placement = kin.placement
        return tau


def _frame_views(robot: Robot) -> tuple[pin.Data, np.ndarray, np.ndarray]:
    """``robot.data`` with views of its end-effector translation and rotation.

    ``data.oMf[i].translation`` and ``.rotation`` are NumPy views of the ``Data``'s own memory
    (Pinocchio never reallocates ``oMf``), refreshed by every Pinocchio call that updates the
    frame: reading them costs nothing, unlike a copy of ``oMf[i]`` per step. The ``Data`` is
    returned with them so that the caller keeps it alive and notices a replaced one.
    """
    placement = robot.data.oMf[robot.frame_id]
    return robot.data, placement.translation, placement.rotation


def _displacement(
    axes: tuple[int, ...], orientation: bool, new: pin.SE3, old: pin.SE3
) -> np.ndarray:
    """Task displacement ``new ⊖ old``: position difference, then ``log3(R_new R_oldᵀ)``."""
    dp = new.translation[list(axes)] - old.translation[list(axes)]
    if not orientation:
        return np.asarray(dp)
    return np.concatenate([dp, pin.log3(new.rotation @ old.rotation.T)])
