"""Closed loop: a joint-space plant (Pinocchio ABA, fixed-step integrator) and a controller.

Timeline of one control sample ``k`` (``t_k = k T``, plant step ``dt = T / n``)::

    measure q, v, F_e (+ noise)  ->  τ_k = controller.step(t_k, ...)  ->  log (incl. the true
    acceleration q̈(t_k) under τ_k)  ->  integrate n plant steps with τ_k held (ZOH)

The plant sees ``τ + τ_ext`` with ``τ_ext = J_posᵀ F_pos(x, ẋ, t) − Jᵀ d_x(t)`` evaluated at
every integrator stage (the wall is a spring of the plant state, the disturbance a function of
time). The ideal response of the target impedance (eq. 10 with the same wall) is integrated
alongside as a linear ODE in the task error, with the same step and integrator.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from rtdic import fastloop
from rtdic.controllers.base import Controller
from rtdic.controllers.gains import TargetImpedance
from rtdic.environment import Disturbance, Environment
from rtdic.errors import ParameterError
from rtdic.fastplant import FastPlant
from rtdic.robot import Robot
from rtdic.trajectory import TaskTrajectory

INTEGRATORS = ("rk4", "euler", "semi_implicit_euler")


@dataclass(frozen=True)
class PlantSettings:
    """How the plant is simulated.

    Attributes:
        dt: integrator step [s]; the control period must be a whole multiple of it.
        integrator: ``"rk4"`` (default), ``"semi_implicit_euler"`` or ``"euler"``.
        force_noise_std: standard deviation of the measured-force noise per axis [N].
        seed: seed of the noise generator.
        max_velocity: a joint speed beyond which the run is declared diverged [rad/s].
        max_torque: a joint torque beyond which the run is declared diverged [N·m].
        fast: integrate with the compiled plant of :mod:`rtdic.fastplant` where it applies
            (1-DoF revolute or prismatic joints, a built-in environment); ``False`` keeps the
            Python/Pinocchio reference path (and :func:`simulate` then runs its plain loop).
    """

    dt: float = 0.0005
    integrator: str = "rk4"
    force_noise_std: float = 0.0
    seed: int = 0
    max_velocity: float = 1e3
    max_torque: float = 1e6
    fast: bool = True

    def __post_init__(self) -> None:
        if not self.dt > 0:
            raise ParameterError(f"plant.dt must be > 0 s, got {self.dt}")
        if self.integrator not in INTEGRATORS:
            raise ParameterError(f"unknown integrator {self.integrator!r}; use {INTEGRATORS}")
        if self.force_noise_std < 0:
            raise ParameterError("plant.force_noise_std must be >= 0")


@dataclass
class RunLog:
    """What one closed-loop run recorded, one row per control sample.

    Attributes:
        controller: controller name.
        arrays: named arrays (time along axis 0), see :data:`LOG_FIELDS`.
        diverged: whether the run stopped early.
        reason: why it stopped, or ``""``.
        wall_time: seconds the run took.
    """

    controller: str
    arrays: dict[str, np.ndarray]
    diverged: bool = False
    reason: str = ""
    wall_time: float = 0.0
    info: dict[str, object] = field(default_factory=dict)


#: Logged arrays and what each holds (``m`` task coordinates, ``n`` joints).
LOG_FIELDS = {
    "t": "sample time [s] (N,)",
    "q": "joint positions (N, nq)",
    "v": "joint velocities (N, nv)",
    "tau": "controller torques (N, nv)",
    "x": "task coordinates (N, m)",
    "x_d": "reference task coordinates (N, m)",
    "x_ideal": "ideal target-impedance response x_d − e_ideal (N, m)",
    "e": "task error x_d − x (N, m)",
    "e_dot": "task velocity error (N, m)",
    "e_ideal": "task error of the ideal impedance response (N, m)",
    "xddot": "true task acceleration of the plant (N, m)",
    "eta": "impedance error, eq. 11, with the true acceleration (N, m)",
    "F_e": "true interaction force in task coordinates (N, m)",
    "F_e_measured": "measured interaction force given to the controller (N, m)",
    "d_x": "disturbance (N, m)",
    "x_e": "wall location (N, p) (position axes; zeros without a wall)",
    "s": "controller's surface, or ∫η dt for controllers without one (N, m)",
}

#: Logged only for redundant robots (task dimension < joints).
REDUNDANT_LOG_FIELDS = {
    "nullspace_drift": "‖(I − J⁺J) (q ⊖ q0)‖, the null-space part of the joint displacement "
    "from the initial configuration [rad], J⁺ = Jᵀ(JJᵀ)⁻¹ (N,)",
}


@dataclass(frozen=True)
class Exogenous:
    """Wall location and disturbance on the half-step grid ``t + j dt/2`` of one interval.

    Computed once per control interval (vectorised) instead of at every integrator stage.
    """

    xe: np.ndarray | None
    xe_dot: np.ndarray | None
    d_x: np.ndarray


class Plant:
    """The simulated robot: its own model (may differ from the controller's) and integrator.

    Args:
        robot: the *true* robot.
        settings: integration settings.
        environment: contact model.
        disturbance: ``d_x(t)``.
    """

    def __init__(
        self, robot: Robot, settings: PlantSettings, environment: Environment,
        disturbance: Disturbance,
    ):
        self.robot = robot
        self.settings = settings
        self.environment = environment
        self.disturbance = disturbance
        self._model, self._data = robot.model, robot.data
        self._fid = robot.frame_id
        self._rows = robot.task.rows
        self._pos_rows = list(robot.task.axes)
        self._npos = robot.task.n_position
        self._m = robot.task.dim
        # None (the Python path below) for joints or environments fastplant does not model
        self._fast = FastPlant.maybe(robot, environment) if settings.fast else None

    @property
    def fast(self) -> bool:
        """Whether :meth:`advance` uses the compiled plant of :mod:`rtdic.fastplant`."""
        return self._fast is not None

    @property
    def fast_plant(self) -> FastPlant | None:
        """The compiled plant, or ``None`` on the Python/Pinocchio path."""
        return self._fast

    def exogenous(self, t: float, n: int) -> Exogenous:
        """Wall and disturbance samples at ``t + j dt/2``, ``j = 0 … 2n``."""
        ts = t + 0.5 * self.settings.dt * np.arange(2 * n + 1)
        loc = self.environment.location
        if loc is None:
            return Exogenous(None, None, self.disturbance.many(ts))
        xe, xe_dot, _ = loc.sample_many(ts)
        return Exogenous(xe, xe_dot, self.disturbance.many(ts))

    def contact(
        self, t: float, q: np.ndarray, v: np.ndarray, exo: Exogenous | None = None, j: int = 0
    ) -> tuple[np.ndarray, np.ndarray]:
        """Task-space contact force and task Jacobian at ``(q, v)`` (time ``t`` or grid ``j``)."""
        J = pin.computeFrameJacobian(
            self._model, self._data, q, self._fid, pin.LOCAL_WORLD_ALIGNED
        )[self._rows]
        p = self._data.oMf[self._fid].translation[self._pos_rows]
        pdot = J[: self._npos] @ v
        env = self.environment
        if exo is None:
            f_pos = env.force(t, p, pdot)
        elif exo.xe is None:
            f_pos = env.force_from(p, pdot, None, None)  # type: ignore[arg-type]
        else:
            f_pos = env.force_from(p, pdot, exo.xe[j], exo.xe_dot[j])  # type: ignore[index]
        F = np.zeros(self._m)
        F[: self._npos] = f_pos
        return F, J

    def acceleration(
        self, q: np.ndarray, v: np.ndarray, tau: np.ndarray, exo: Exogenous, j: int
    ) -> np.ndarray:
        """Forward dynamics ``q̈`` under ``τ + Jᵀ(F_e − d_x)`` at grid point ``j`` of ``exo``."""
        F, J = self.contact(0.0, q, v, exo, j)
        return pin.aba(self._model, self._data, q, v, tau + J.T @ (F - exo.d_x[j]))

    def advance(
        self, q: np.ndarray, v: np.ndarray, tau: np.ndarray, n: int, exo: Exogenous
    ) -> tuple[np.ndarray, np.ndarray]:
        """Integrate ``n`` steps of ``dt`` with ``τ`` held; returns the new ``(q, v)``."""
        dt, model, kind, f = self.settings.dt, self._model, self.settings.integrator, None
        if self._fast is not None:
            return self._fast.advance(q, v, tau, n, exo, dt, kind)
        f = self.acceleration
        for i in range(n):
            j = 2 * i
            if kind == "rk4":
                a1 = f(q, v, tau, exo, j)
                q2, v2 = pin.integrate(model, q, 0.5 * dt * v), v + 0.5 * dt * a1
                a2 = f(q2, v2, tau, exo, j + 1)
                q3, v3 = pin.integrate(model, q, 0.5 * dt * v2), v + 0.5 * dt * a2
                a3 = f(q3, v3, tau, exo, j + 1)
                q4, v4 = pin.integrate(model, q, dt * v3), v + dt * a3
                a4 = f(q4, v4, tau, exo, j + 2)
                q = pin.integrate(model, q, dt / 6.0 * (v + 2.0 * v2 + 2.0 * v3 + v4))
                v = v + dt / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
            elif kind == "semi_implicit_euler":
                v = v + dt * f(q, v, tau, exo, j)
                q = pin.integrate(model, q, dt * v)
            else:
                a = f(q, v, tau, exo, j)
                q, v = pin.integrate(model, q, dt * v), v + dt * a
        return q, v


class IdealImpedance:
    """The target impedance (eq. 10) with the wall, as an ODE in the task error.

    ``ë = −K_d ė − K_p e − M_m⁻¹ F_e(x_d − e, ẋ_d − ė, t)`` on the position axes; on orientation
    axes (no contact moment) ``ë = −K_d ė − K_p e``. Integrated by RK4 on the plant's grid.
    """

    def __init__(
        self, impedance: TargetImpedance, trajectory: TaskTrajectory, environment: Environment,
        n_position: int, dt: float,
    ):
        self.kp, self.kd, self.inv_mm = impedance.K_p, impedance.K_d, 1.0 / impedance.M_m
        self.trajectory = trajectory
        self.environment = environment
        self.npos = n_position
        self.dt = dt

    def advance(
        self, t: float, e: np.ndarray, ed: np.ndarray, n: int, exo: Exogenous
    ) -> tuple[np.ndarray, np.ndarray]:
        """``n`` RK4 steps of ``dt`` from ``t``; returns ``(e, ė)``."""
        dt, npos, env = self.dt, self.npos, self.environment
        ts = t + 0.5 * dt * np.arange(2 * n + 1)
        xd, xd_dot, _ = self.trajectory.path.sample_many(ts)

        def rhs(j: int, e: np.ndarray, ed: np.ndarray) -> np.ndarray:
            acc = -self.kd * ed - self.kp * e
            if exo.xe is not None:
                f = env.force_from(xd[j] - e[:npos], xd_dot[j] - ed[:npos], exo.xe[j],
                                   exo.xe_dot[j])  # type: ignore[index]
                acc[:npos] -= self.inv_mm[:npos] * f
            return acc

        for i in range(n):
            j = 2 * i
            a1 = rhs(j, e, ed)
            a2 = rhs(j + 1, e + 0.5 * dt * ed, ed + 0.5 * dt * a1)
            a3 = rhs(j + 1, e + 0.5 * dt * (ed + 0.5 * dt * a1), ed + 0.5 * dt * a2)
            a4 = rhs(j + 2, e + dt * (ed + 0.5 * dt * a2), ed + dt * a3)
            e = e + dt * ed + dt * dt / 6.0 * (a1 + a2 + a3)
            ed = ed + dt / 6.0 * (a1 + 2 * a2 + 2 * a3 + a4)
        return e, ed


def simulate(
    plant: Plant,
    controller: Controller,
    trajectory: TaskTrajectory,
    impedance: TargetImpedance,
    duration: float,
    q0: np.ndarray,
    v0: np.ndarray,
    *,
    progress: Callable[[float], None] | None = None,
    reference: bool = False,
) -> RunLog:
    """Run ``controller`` on ``plant`` for ``duration`` seconds and log every control sample.

    By default the loop between controller steps is compiled (:mod:`rtdic.fastloop`) when the
    plant is (``plant.fast``); ``reference=True`` runs the plain per-sample Python loop below,
    which gives the same trajectories to rounding.

    Args:
        plant: the simulated robot and its environment.
        controller: any :class:`~rtdic.controllers.base.Controller`.
        trajectory: the reference.
        impedance: target impedance used for ``η`` (eq. 11) and the ideal response.
        duration: simulated time [s].
        q0: initial configuration.
        v0: initial velocity.
        progress: called with the fraction done, about 100 times.
        reference: run the plain Python loop (the reference of the compiled one).

    Raises:
        ParameterError: when the control period is not a whole multiple of ``plant.dt``.
    """
    T, dt = controller.period, plant.settings.dt
    n_sub = round(T / dt)
    if dt > T + 1e-15 or abs(n_sub * dt - T) > 1e-9 * T:
        raise ParameterError(
            f"control period {T} s must be a whole multiple of the plant step {dt} s"
        )
    robot, task = plant.robot, plant.robot.task
    n_samples = int(math.floor(duration / T + 1e-9)) + 1
    m, nq, nv, npos = task.dim, robot.nq, robot.nv, task.n_position
    shapes = {
        "t": (), "q": (nq,), "v": (nv,), "tau": (nv,), "x": (m,), "x_d": (m,), "x_ideal": (m,),
        "e": (m,), "e_dot": (m,), "e_ideal": (m,), "xddot": (m,), "eta": (m,), "F_e": (m,),
        "F_e_measured": (m,), "d_x": (m,), "x_e": (npos,), "s": (m,),
    }
    redundant = robot.is_redundant
    if redundant:
        shapes["nullspace_drift"] = ()
    if not reference and fastloop.supported(plant, shapes):
        q, v = np.array(q0, float), np.array(v0, float)
        controller.reset(q, v)
        start = time.perf_counter()
        arrays, diverged, reason = fastloop.run(
            plant, controller, trajectory, impedance, n_samples, n_sub, q, v, shapes, progress
        )
        return RunLog(controller.name, arrays, diverged, reason, time.perf_counter() - start)
    arrays = {k: np.full((n_samples, *s), np.nan) for k, s in shapes.items()}
    rng = np.random.default_rng(plant.settings.seed)
    noise = plant.settings.force_noise_std
    ideal = IdealImpedance(impedance, trajectory, plant.environment, npos, dt)
    kp, kd, inv_mm = impedance.K_p, impedance.K_d, 1.0 / impedance.M_m

    q, v = np.array(q0, float), np.array(v0, float)
    q0_arr = q.copy()
    controller.reset(q, v)
    model, data, fid = robot.model, robot.data, robot.frame_id
    diverged, reason = False, ""
    s_int = np.zeros(m)
    eta_prev = np.zeros(m)
    e_id: np.ndarray | None = None
    ed_id: np.ndarray = np.zeros(m)
    start = time.perf_counter()
    k_done = -1
    for k in range(n_samples):
        t = k * T
        ref = trajectory.sample(t)
        F_e, J = plant.contact(t, q, v)
        placement = data.oMf[fid]
        x = task.coordinates(placement)
        e = task.error(ref, placement)
        e_dot = ref.xdot - J @ v
        if e_id is None:
            e_id, ed_id = e.copy(), e_dot.copy()
        f_meas = F_e + (rng.normal(0.0, noise, m) if noise > 0 else 0.0)
        if task.orientation:
            f_meas[npos:] = 0.0
        try:
            tau = controller.step(t, q, v, f_meas, ref)
        except ArithmeticError as err:  # e.g. a singular Cartesian model
            diverged, reason = True, f"t = {t:.4f} s: controller failed: {err}"
            break
        if not np.all(np.isfinite(tau)) or np.max(np.abs(tau)) > plant.settings.max_torque:
            diverged, reason = True, f"t = {t:.4f} s: torque is NaN or exceeds the limit"
            break
        d_x = plant.disturbance(t)
        qdd = pin.aba(model, data, q, v, tau + J.T @ (F_e - d_x))
        pin.forwardKinematics(model, data, q, v, qdd)
        acc = pin.getFrameClassicalAcceleration(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
        xddot = acc.vector[task.rows]
        eta = (ref.xddot - xddot) + kd * e_dot + kp * e + inv_mm * F_e
        if k > 0:
            s_int += 0.5 * T * (eta + eta_prev)
        eta_prev = eta
        row = {
            "t": t, "q": q, "v": v, "tau": tau, "x": x, "x_d": ref.x, "e": e, "e_dot": e_dot,
            "e_ideal": e_id, "x_ideal": ref.x - e_id, "xddot": xddot, "eta": eta, "F_e": F_e,
            "F_e_measured": f_meas, "d_x": d_x, "s": controller.signals.get("s", s_int),
        }
        for key, value in row.items():
            arrays[key][k] = value
        xe = plant.environment.location_at(t)
        arrays["x_e"][k] = xe if xe is not None else 0.0
        if redundant:  # elbow drift: the posture error the task cannot see
            dq = pin.difference(model, q0_arr, q)
            arrays["nullspace_drift"][k] = np.linalg.norm(
                dq - J.T @ np.linalg.solve(J @ J.T, J @ dq)
            )
        k_done = k
        if progress is not None and k % max(1, n_samples // 100) == 0:
            progress(k / n_samples)
        if k == n_samples - 1:
            break
        exo = plant.exogenous(t, n_sub)
        q, v = plant.advance(q, v, tau, n_sub, exo)
        e_id, ed_id = ideal.advance(t, e_id, ed_id, n_sub, exo)
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(v))):
            diverged, reason = True, f"t = {t + T:.4f} s: state became NaN"
            break
        if np.max(np.abs(v)) > plant.settings.max_velocity:
            diverged, reason = True, f"t = {t + T:.4f} s: joint speed exceeds the limit"
            break
    wall = time.perf_counter() - start
    if diverged:
        arrays = {key: a[: k_done + 1] for key, a in arrays.items()}
    return RunLog(controller.name, arrays, diverged, reason, wall)
