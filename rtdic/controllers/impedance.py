"""Model-based Cartesian impedance control: the classical baseline that needs the model.

``F_u = M_x ẍ* + c_x + g_x − F_e`` with ``ẍ* = ẍ_d + K_d ė + K_p e + M_m⁻¹ F_e`` (the target
impedance's acceleration, eq. 10–11) and ``M_x, c_x, g_x`` from the controller's *nominal*
robot model (:mod:`rtdic.cartesian`). With a perfect model and no disturbance the closed loop is
exactly the target impedance; any model error (payload, mass scale) shows up as impedance error,
which is what the comparison with the TDE controllers is for. For a redundant task the posture
term is projected with the dynamically consistent inverse.

The default (compiled) step needs only ``M⁻¹``, ``J``, ``J̇ q̇`` and the nonlinear effects
``n = C q̇ + g`` from Pinocchio, since ``c_x + g_x = J̄ᵀ n − M_x J̇ q̇`` exactly; one compiled call
does the rest. :meth:`ModelBasedImpedanceController.step_reference` builds the full
:class:`~rtdic.cartesian.CartesianModel` with NumPy and is the reference it is tested against.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
from numba import njit

from rtdic.borrow import borrowed
from rtdic.cartesian import task_inertia
from rtdic.controllers.base import Controller, NullSpaceGains
from rtdic.controllers.gains import Sampling, TargetImpedance
from rtdic.controllers.kernel import log3
from rtdic.errors import ParameterError, SingularityError
from rtdic.robot import Robot
from rtdic.task_space import Reference

# rows of the signal block of the packed state (each of length m)
_E, _E_DOT, _X, _XDOT, _A, _F_U = range(6)


class ModelBasedImpedanceController(Controller):
    """Classical impedance control with the nominal Cartesian model.

    Args:
        robot: the nominal model (may differ from the plant).
        impedance: target impedance ``M_m, D_m, K_m``.
        sampling: control period (the delay is unused).
        nullspace: null-space gains for redundant tasks.
        name: label for logs.
        compiled: use the compiled step (the default; :meth:`step_reference` is used when
            ``False`` or when the robot has joints with ``nq ≠ nv``).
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
        compiled: bool = True,
    ):
        super().__init__(robot, sampling.period, nullspace, name)
        if impedance.dim != self.dim:
            raise ParameterError(f"impedance has {impedance.dim} axes, the task has {self.dim}")
        self.impedance = impedance
        self.sampling = sampling
        self._kp, self._kd, self._inv_mm = impedance.K_p, impedance.K_d, 1.0 / impedance.M_m
        self.compiled = bool(compiled) and robot.nq == robot.nv
        if self.compiled:
            self._alloc_compiled()

    def _alloc_compiled(self) -> None:
        """Packed parameters and signals of the compiled step."""
        robot, m, nv = self.robot, self.dim, self.robot.nv
        self._W = np.zeros(3 * m + 3 * nv + 6 * m + 2)
        o = 3 * m
        self._W[:o] = np.concatenate([self._kp, self._kd, self._inv_mm])
        ns = self.nullspace
        redundant = robot.is_redundant and ns is not None
        if redundant:
            self._W[o : o + nv] = ns.stiffness  # type: ignore[union-attr]
            self._W[o + nv : o + 2 * nv] = ns.damping  # type: ignore[union-attr]
        self._posture_view = self._W[o + 2 * nv : o + 3 * nv]
        sig = self._W[o + 3 * nv : o + 3 * nv + 6 * m].reshape(6, m)
        self._W[-2:] = [robot.cond_limit, 1.0 if redundant else 0.0]
        self._I = np.array([m, nv, robot.task.n_position, int(robot.task.orientation),
                            *robot.task.rows, *robot.task.axes], dtype=np.int64)
        self._signals = {"e": sig[_E], "e_dot": sig[_E_DOT], "x": sig[_X], "xdot": sig[_XDOT],
                         "a": sig[_A], "F_u": sig[_F_U]}
        self._compiled_signals = self._signals
        self._qshape, self._vshape = (robot.nq,), (robot.nv,)
        self._eye3 = np.eye(3)
        placement = robot.data.oMf[robot.frame_id]  # views of Data (see tde._frame_views)
        self._view_data, self._p_view, self._R_view = (
            robot.data, placement.translation, placement.rotation
        )

    def reset(self, q: np.ndarray, v: np.ndarray) -> None:
        """Forget all history and hold the posture of ``q`` (or the configured one)."""
        super().reset(q, v)
        if self.compiled:
            self._posture_view[:] = self._posture
            self._signals = self._compiled_signals

    def step(
        self, t: float, q: np.ndarray, v: np.ndarray, f_e: np.ndarray, ref: Reference
    ) -> np.ndarray:
        """Joint torques ``Jᵀ F_u`` (+ null-space term) for this sample."""
        if not self.compiled:
            return self.step_reference(t, q, v, f_e, ref)
        self._tick(t)
        self._check_inputs(f_e, ref)
        robot = self.robot
        if q.shape != self._qshape or v.shape != self._vshape:
            robot.check_state(q, v)
        model, data, fid = robot.model, robot.data, robot.frame_id
        if data is not self._view_data:
            placement = data.oMf[fid]
            self._view_data, self._p_view, self._R_view = (
                data, placement.translation, placement.rotation
            )
        Minv = pin.computeMinverse(model, data, q)
        nle = pin.nonLinearEffects(model, data, q, v)
        pin.computeJointJacobiansTimeVariation(model, data, q, v)
        pin.updateFramePlacement(model, data, fid)
        J6 = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
        Jdot6 = pin.getFrameJacobianTimeVariation(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
        tau = np.empty(self._vshape)
        condition = _impedance_step(
            Minv, J6, Jdot6, nle, self._p_view, self._R_view, v, q, f_e, ref.x, ref.xdot,
            ref.xddot, self._eye3 if ref.rotation is None else ref.rotation, self._W, self._I,
            tau,
        )
        if condition < 0.0:  # non-finite state: the same error as the reference path
            robot.check_state(q, v)
        if not condition <= robot.cond_limit:
            raise SingularityError(condition, robot.cond_limit)
        return tau

    def step_reference(
        self, t: float, q: np.ndarray, v: np.ndarray, f_e: np.ndarray, ref: Reference
    ) -> np.ndarray:
        """The NumPy implementation of :meth:`step`, with the full Cartesian model."""
        from rtdic.cartesian import cartesian_model_reference

        self._tick(t)
        self._check_inputs(f_e, ref)
        cm = cartesian_model_reference(self.robot, q, v)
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


@njit(cache=True, error_model="numpy")
def _impedance_step(Minv_upper, J6, Jdot6, nle, p, R, v, q, f_e, xr, xrd, xrdd, Rd, W, iw,
                    tau):  # pragma: no cover - compiled; equivalence with the reference tested
    """One sample of the model-based law; writes ``tau`` and the signals, returns the condition.

    Returns ``cond(J M⁻¹ Jᵀ)`` (``tau`` untouched when it exceeds the limit) or −1 for a
    non-finite state.
    """
    # the caller keeps every argument alive: views without reference counts (rtdic.borrow)
    Minv_upper, J6, Jdot6, nle, p, R = borrowed(Minv_upper), borrowed(J6), borrowed(Jdot6), \
        borrowed(nle), borrowed(p), borrowed(R)
    v, q, f_e, xr, xrd, xrdd, Rd = borrowed(v), borrowed(q), borrowed(f_e), borrowed(xr), \
        borrowed(xrd), borrowed(xrdd), borrowed(Rd)
    W, iw, tau = borrowed(W), borrowed(iw), borrowed(tau)
    m, nv, npos, orient = iw[0], iw[1], iw[2], iw[3] == 1
    rows, axes = iw[4 : 4 + m], iw[4 + m : 4 + m + npos]
    kp, kd, inv_mm = W[0:m], W[m : 2 * m], W[2 * m : 3 * m]
    o = 3 * m
    ns_k, ns_d, posture = W[o : o + nv], W[o + nv : o + 2 * nv], W[o + 2 * nv : o + 3 * nv]
    sig = W[o + 3 * nv : o + 3 * nv + 6 * m].reshape((6, m))
    cond_limit, redundant = W[W.shape[0] - 2], W[W.shape[0] - 1] > 0.0
    for j in range(nv):
        if not (math.isfinite(q[j]) and math.isfinite(v[j])):
            return -1.0
    Minv = np.empty((nv, nv))
    for i in range(nv):
        for j in range(i, nv):
            Minv[i, j] = Minv_upper[i, j]
            Minv[j, i] = Minv_upper[i, j]
    J = np.empty((m, nv))
    for i in range(m):
        for j in range(nv):
            J[i, j] = J6[rows[i], j]
    M_x, J_bar, condition = task_inertia(Minv, J, cond_limit)
    if not condition <= cond_limit:
        return condition
    rot, RdRt = np.empty(3), np.empty((3, 3))
    for i in range(npos):
        sig[_X, i] = p[axes[i]]
        sig[_E, i] = xr[i] - p[axes[i]]
    if orient:
        log3(R, rot)
        for i in range(3):
            sig[_X, npos + i] = rot[i]
        for i in range(3):
            for j in range(3):
                RdRt[i, j] = Rd[i, 0] * R[j, 0] + Rd[i, 1] * R[j, 1] + Rd[i, 2] * R[j, 2]
        log3(RdRt, rot)
        for i in range(3):
            sig[_E, npos + i] = rot[i]
    jdv = np.empty(m)
    for i in range(m):
        acc = 0.0
        acc_d = 0.0
        for j in range(nv):
            acc += J[i, j] * v[j]
            acc_d += Jdot6[rows[i], j] * v[j]
        sig[_XDOT, i] = acc
        jdv[i] = acc_d
        sig[_E_DOT, i] = xrd[i] - acc
        sig[_A, i] = xrdd[i] + kd[i] * sig[_E_DOT, i] + kp[i] * sig[_E, i] + inv_mm[i] * f_e[i]
    for i in range(m):  # F_u = M_x a + (J̄ᵀ n − M_x J̇ q̇) − F_e, the bias being c_x + g_x
        acc = 0.0
        bias = 0.0
        for r in range(m):
            acc += M_x[i, r] * sig[_A, r]
            bias -= M_x[i, r] * jdv[r]
        for j in range(nv):
            bias += J_bar[j, i] * nle[j]
        sig[_F_U, i] = acc + bias - f_e[i]
    for j in range(nv):
        acc = 0.0
        for i in range(m):
            acc += J[i, j] * sig[_F_U, i]
        tau[j] = acc
    if redundant:  # τ += τ0 − Jᵀ J̄ᵀ τ0 (dynamically consistent projection)
        tau0, jb = np.empty(nv), np.empty(m)
        for j in range(nv):
            tau0[j] = ns_k[j] * (posture[j] - q[j]) - ns_d[j] * v[j]
        for i in range(m):
            acc = 0.0
            for j in range(nv):
                acc += J_bar[j, i] * tau0[j]
            jb[i] = acc
        for j in range(nv):
            acc = 0.0
            for i in range(m):
                acc += J[i, j] * jb[i]
            tau[j] += tau0[j] - acc
    return condition
