"""The closed loop: a plant, a controller, a reference; every control sample logged.

Timeline of one control sample ``k`` (``t_k = k T``, plant step ``dt = T / n``)::

    measure q, v, F_e (+ noise)  ->  τ_k = controller.step(t_k, ...)  ->  log (incl. the true
    acceleration q̈(t_k) under τ_k)  ->  integrate n plant steps with τ_k held (ZOH)

The plant sees ``τ + τ_f + Jᵀ(F_e − d_x)`` at every integrator stage (``τ_f``: joint friction,
:mod:`rtdic.sim.friction`; the wall is a spring of the plant state, the disturbance a function
of time). Python does only what must stay Python (the :class:`~rtdic.model.task_space.Reference`
and ``controller.step``); one call of :func:`rtdic.sim.interval.interval` per sample does the
rest, compiled or as plain Python, on the plant's engine. The reference, the wall and the
disturbance on the half-step grid, the force noise and the ideal impedance response
(:mod:`rtdic.sim.ideal`) are computed :data:`CHUNK` samples at a time (memory: log + constant).
"""

from __future__ import annotations

import gc
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from rtdic.controllers.base import Controller
from rtdic.controllers.gains import TargetImpedance
from rtdic.controllers.signals import SignalRecord
from rtdic.errors import DimensionError, ParameterError, RunInterrupted, SingularityError
from rtdic.jit import kernel
from rtdic.model.task_space import Reference
from rtdic.sim.ideal import ideal_chunk
from rtdic.sim.interval import (
    BAD_TORQUE,
    FAST_JOINT,
    FIELDS,
    INT_FIELDS,
    INTEGRATOR_CODES,
    NAN_STATE,
    OK,
    interval,
    loop_sizes,
    loop_views,
    plant_steps,
)
from rtdic.sim.plant import Plant
from rtdic.sim.trajectory import TaskTrajectory

_INTERVAL = kernel(interval)
#: The ideal response kernel (public: the background warm-up compiles it too).
IDEAL_CHUNK = kernel(ideal_chunk)
_PLANT_STEPS = kernel(plant_steps)

#: Samples whose reference, wall, disturbance and ideal response are computed at once.
CHUNK = 1024


@dataclass
class RunLog:
    """What one closed-loop run recorded, one row per control sample.

    Attributes:
        controller: controller name.
        arrays: named arrays (time along axis 0), see :data:`LOG_FIELDS`.
        diverged: whether the run stopped early.
        reason: why it stopped, or ``""``.
        wall_time: seconds the run took.
        info: how it ran: ``backend`` of the controller and of the plant (requested, used,
            why), for the summary.
    """

    controller: str
    arrays: dict[str, np.ndarray]
    diverged: bool = False
    reason: str = ""
    wall_time: float = 0.0
    info: dict[str, Any] = field(default_factory=dict)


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

#: Why a run stops, by return code of the interval (the time is that of the state).
STOP_REASONS = {
    BAD_TORQUE: "torque is NaN or exceeds the limit",
    NAN_STATE: "state became NaN",
    FAST_JOINT: "joint speed exceeds the limit",
}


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
) -> RunLog:
    """Run ``controller`` on ``plant`` for ``duration`` seconds and log every control sample.

    The loop runs on the plant's backend (``plant.backend``: the compiled loop and chain ABA,
    or the same loop as plain Python on Pinocchio); both backends are recorded in the log's
    ``info``.

    Args:
        plant: the simulated robot and its environment.
        controller: any :class:`~rtdic.controllers.base.Controller`.
        trajectory: the reference.
        impedance: target impedance used for ``η`` (eq. 11) and the ideal response.
        duration: simulated time [s].
        q0: initial configuration.
        v0: initial velocity.
        progress: called with the fraction done, about 100 times.

    Raises:
        ParameterError: when the control period is not a whole multiple of ``plant.dt``.
        RunInterrupted: on Ctrl-C, with the log up to the last complete sample (``partial``;
            its ``info["interrupted"]`` is true and ``reason`` says when).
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
    shapes: dict[str, tuple[int, ...]] = {
        "t": (), "q": (nq,), "v": (nv,), "tau": (nv,), "x": (m,), "x_d": (m,), "x_ideal": (m,),
        "e": (m,), "e_dot": (m,), "e_ideal": (m,), "xddot": (m,), "eta": (m,), "F_e": (m,),
        "F_e_measured": (m,), "d_x": (m,), "x_e": (npos,), "s": (m,),
    }
    if robot.is_redundant:
        shapes["nullspace_drift"] = ()
    q, v = np.array(q0, float), np.array(v0, float)
    controller.reset(q, v)
    start = time.perf_counter()
    # the loop allocates only small, short-lived objects (references, torques); a cyclic
    # collection triggered by them would walk the whole heap, numba's loaded kernels included
    # (measured: 4 µs per sample on the paper study), so it waits until the run ends
    gc_was_enabled = gc.isenabled()
    gc.disable()
    try:
        arrays, diverged, reason, interrupted = _run(
            plant, controller, trajectory, impedance, n_samples, n_sub, q, v, shapes, progress)
    finally:
        if gc_was_enabled:
            gc.enable()
    info: dict[str, Any] = {"backend": {"controller": controller.backend.as_dict(),
                                        "plant": plant.backend.as_dict()}}
    if interrupted:
        info["interrupted"] = True
    log = RunLog(controller.name, arrays, diverged, reason, time.perf_counter() - start, info)
    if interrupted:
        raise RunInterrupted(log)
    return log


def _pack(plant: Plant, impedance: TargetImpedance, rotation: np.ndarray | None,
          q0: np.ndarray, T: float, n_samples: int, n_sub: int, log_off: np.ndarray,
          log_w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The loop's buffers ``W``, ``iw``, filled through :func:`loop_views`."""
    robot, task, settings, c = plant.robot, plant.robot.task, plant.settings, plant.contact
    nv, nq, m, p = robot.nv, robot.nq, task.dim, task.n_position
    nf, ni = loop_sizes(nv, nq, m, p)
    W, iw = np.zeros(nf), np.zeros(ni, dtype=np.int64)
    iw[: len(INT_FIELDS)] = [
        nv, nq, m, p, int(task.orientation), c.kind, int(c.damped), int(c.unilateral),
        INTEGRATOR_CODES[settings.integrator], n_sub, n_samples, int(log_off[-1] >= 0),
        int(plant.environment.location is not None), int(plant.friction.modelled),
    ]
    o = len(INT_FIELDS)
    iw[o : o + p], iw[o + p : o + p + m] = c.axes, task.rows
    iw[o + p + m :] = np.concatenate([log_off, log_w])
    lv = loop_views(W, iw)
    lv.contact.stiffness[:], lv.contact.damping[:] = c.stiffness, c.damping
    lv.contact.direction[:], lv.contact.normal[:] = c.direction, c.normal
    W[3 * p + 3 : 3 * p + 5] = c.plane_stiffness, c.plane_damping
    lv.scal[:] = T, settings.dt, settings.max_torque, settings.max_velocity
    lv.kp[:], lv.kd[:], lv.inv_mm[:] = impedance.K_p, impedance.K_d, 1.0 / impedance.M_m
    lv.R_d[:] = np.eye(3) if rotation is None else rotation
    lv.q0[:] = q0
    plant.friction.pack(lv.friction)
    return W, iw


class _Chunks:
    """The vectorised inputs of one chunk of samples (wall, disturbance, reference, noise)."""

    def __init__(self, plant: Plant, trajectory: TaskTrajectory, T: float, n_sub: int,
                 n_samples: int, xd_log: np.ndarray, fm_log: np.ndarray):
        self.plant, self.trajectory = plant, trajectory
        self.T, self.n_sub, self.n_samples = T, n_sub, n_samples
        self.xd_log, self.fm_log = xd_log, fm_log
        self.offsets = 0.5 * plant.settings.dt * np.arange(2 * n_sub + 1)
        self.rng = np.random.default_rng(plant.settings.seed)
        self.G: np.ndarray | None = None
        self.RF: np.ndarray | None = None
        self.filled = 0  # log rows of x_d and the noise written so far

    def make(self, k0: int, k1: int) -> tuple[np.ndarray, np.ndarray]:
        """``G`` ``(6, rows, 2n+1, m)`` (see :func:`~rtdic.sim.interval.measure`), ``RF``.

        ``RF`` ``(rows, 2, m)`` holds ``ẋ_d, ẍ_d``; the rows are samples ``k0 … k1`` (``k1``
        included when it exists: the last interval measures it).
        """
        plant, traj, task = self.plant, self.trajectory, self.plant.robot.task
        p, m = task.n_position, task.dim
        k_end = min(k1 + 1, self.n_samples)
        t = np.arange(k0, k_end) * self.T
        ts = (t[:, None] + self.offsets[None, :]).ravel()
        rows, stride = k_end - k0, 2 * self.n_sub + 1
        G = np.zeros((6, rows, stride, m))
        loc = plant.environment.location
        if loc is not None:
            xe, xe_dot, _ = loc.sample_many(ts)
            G[0, :, :, :p] = xe.reshape(rows, stride, p)
            G[1, :, :, :p] = xe_dot.reshape(rows, stride, p)
        G[2] = plant.disturbance.many(ts).reshape(rows, stride, m)
        xd, xd_dot, _ = traj.path.sample_many(ts)
        G[3, :, :, :p] = xd.reshape(rows, stride, p)
        G[4, :, :, :p] = xd_dot.reshape(rows, stride, p)
        x, xdot, xddot = traj.sample_many(t)
        RF = np.empty((rows, 2, m))
        RF[:, 0], RF[:, 1] = xdot, xddot
        if self.G is not None and self.RF is not None and k0 > 0:
            # sample k0 was measured with the previous chunk's last row: keep it bit for bit
            G[:, 0], RF[0] = self.G[:, -1], self.RF[-1]
        # rows measured in this chunk, in order: the noise is one sequence of draws
        new = slice(self.filled, k_end)
        self.xd_log[new] = x[self.filled - k0 :]
        noise = self.plant.settings.force_noise_std
        count = k_end - self.filled
        self.fm_log[new] = self.rng.normal(0.0, noise, (count, m)) if noise > 0 else 0.0
        self.filled = k_end
        self.G, self.RF = G, RF
        return G, RF


def _run(
    plant: Plant, controller: Controller, trajectory: TaskTrajectory,
    impedance: TargetImpedance, n_samples: int, n_sub: int, q0: np.ndarray, v0: np.ndarray,
    shapes: dict[str, tuple[int, ...]], progress: Callable[[float], None] | None,
) -> tuple[dict[str, np.ndarray], bool, str, bool]:
    """The loop of :func:`simulate`: ``(arrays, diverged, reason, interrupted)``.

    The arrays are truncated at the last complete sample on divergence or Ctrl-C.
    """
    T = controller.period
    nv, m = plant.robot.nv, plant.robot.task.dim
    sizes = {k: int(np.prod(s, dtype=np.int64)) for k, s in shapes.items()}
    log_off = np.full(len(FIELDS), -1, dtype=np.int64)
    log_w = np.zeros(len(FIELDS), dtype=np.int64)
    LOG = np.full(n_samples * sum(sizes.values()), np.nan)
    arrays: dict[str, np.ndarray] = {}
    o = 0
    for key, shape in shapes.items():
        fi = FIELDS.index(key)
        log_off[fi], log_w[fi] = o, sizes[key]
        arrays[key] = LOG[o : o + n_samples * sizes[key]].reshape(n_samples, *shape)
        o += n_samples * sizes[key]
    W, iw = _pack(plant, impedance, trajectory.rotation, q0, T, n_samples, n_sub, log_off,
                  log_w)
    engine, EW, EI = plant.engine_buffers()
    compiled = plant.backend.used == "compiled"
    run_interval = _INTERVAL.dispatcher if compiled else _INTERVAL.python
    run_ideal = IDEAL_CHUNK.dispatcher if compiled else IDEAL_CHUNK.python
    Q, V, FM, XD = arrays["q"], arrays["v"], arrays["F_e_measured"], arrays["x_d"]
    Q[0], V[0] = q0, v0
    dummy = np.zeros(max(m, nv))
    chunks = _Chunks(plant, trajectory, T, n_sub, n_samples, XD, FM)
    k0, k1 = 0, min(CHUNK, n_samples)
    G, RF = chunks.make(k0, k1)
    run_interval(-1, 0, dummy, dummy, False, W, iw, LOG, G, RF, engine, EW, EI)  # sample 0
    lv = loop_views(W, iw)
    lv.e_id[:], lv.ed_id[:] = arrays["e"][0], arrays["e_dot"][0]
    run_ideal(k0, k1, W, iw, LOG, G)
    rotation, vshape, sshape = trajectory.rotation, (nv,), (m,)
    step, every = controller.step, max(1, n_samples // 100)
    diverged, reason, k_done, interrupted = False, "", -1, False
    # rtdic's typed signal records are views of the controller's state, valid for the whole
    # run: their surface is looked up once; any other controller's signals at every step
    fixed_s = controller.signals.get("s") if isinstance(controller.signals, SignalRecord) else None
    inputs: list[tuple[np.ndarray, np.ndarray, np.ndarray, Reference]] = []
    try:
        for k in range(n_samples):
            if k == k1:
                k0, k1 = k1, min(k1 + CHUNK, n_samples)
                G, RF = chunks.make(k0, k1)
                run_ideal(k0, k1, W, iw, LOG, G)
            if k == k0:  # the chunk's inputs as row views, made in one pass
                rows = zip(Q[k0:k1], V[k0:k1], FM[k0:k1], XD[k0:k1], RF[:, 0], RF[:, 1],
                           strict=False)
                inputs = [(q, v, f, Reference(x, xd, xdd, rotation))
                          for q, v, f, x, xd, xdd in rows]
            i, t = k - k0, k * T
            q, v, f, ref = inputs[i]
            try:
                tau = step(t, q, v, f, ref)
            except (ArithmeticError, SingularityError, np.linalg.LinAlgError) as err:
                diverged, reason = True, f"t = {t:.4f} s: controller failed: {err}"
                break
            if type(tau) is not np.ndarray or tau.dtype != np.float64 or tau.shape != vshape:
                tau = _torque(tau, nv)
            s = fixed_s if fixed_s is not None else controller.signals.get("s")
            if s is None:
                code = run_interval(k, i, tau, dummy, False, W, iw, LOG, G, RF, engine, EW, EI)
            else:
                if type(s) is not np.ndarray or s.dtype != np.float64 or s.shape != sshape:
                    s = np.ascontiguousarray(np.broadcast_to(np.asarray(s, dtype=float), sshape))
                code = run_interval(k, i, tau, s, True, W, iw, LOG, G, RF, engine, EW, EI)
            if code == BAD_TORQUE:
                diverged, reason = True, f"t = {t:.4f} s: {STOP_REASONS[BAD_TORQUE]}" + \
                    _culprit(plant, tau, plant.settings.max_torque, "tau", ("N·m", "N"))
                break
            k_done = k
            if progress is not None and k % every == 0:
                progress(k / n_samples)
            if code == OK:
                continue
            diverged, reason = True, f"t = {t + T:.4f} s: {STOP_REASONS[code]}"
            if code == FAST_JOINT and k + 1 < n_samples:
                reason += _culprit(plant, V[k + 1], plant.settings.max_velocity, "v",
                                   ("rad/s", "m/s"))
            break
    except KeyboardInterrupt:  # Ctrl-C: keep every complete sample
        interrupted = True
        reason = f"interrupted at t = {(k_done + 1) * T:.4f} s (Ctrl-C or SIGTERM)"
    if diverged or interrupted:
        arrays = {key: a[: k_done + 1] for key, a in arrays.items()}
    return arrays, diverged, reason, interrupted


def advance(plant: Plant, q: np.ndarray, v: np.ndarray, tau: np.ndarray, n: int,
            t: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """The plant alone: ``n`` steps of ``plant.settings.dt`` from time ``t`` with ``τ`` held.

    The closed loop's own stages and integrator (:func:`rtdic.sim.interval.plant_steps`), on
    the plant's backend, with the wall and the disturbance on the half-step grid.

    Returns:
        The new ``(q, v)``.
    """
    robot, task, dt = plant.robot, plant.robot.task, plant.settings.dt
    m, p = task.dim, task.n_position
    q = np.array(q, dtype=float)
    v, tau = np.array(v, dtype=float), np.ascontiguousarray(tau, dtype=float)
    robot.check_state(q, v)
    no_log = np.full(len(FIELDS), -1, dtype=np.int64)
    W, iw = _pack(plant, TargetImpedance.create(1.0, 1.0, 1.0, m), None, q, dt, 1, int(n),
                  no_log, np.zeros(len(FIELDS), dtype=np.int64))
    ts = t + 0.5 * dt * np.arange(2 * int(n) + 1)
    G = np.zeros((6, 1, ts.size, m))
    loc = plant.environment.location
    if loc is not None:
        xe, xe_dot, _ = loc.sample_many(ts)
        G[0, 0, :, :p], G[1, 0, :, :p] = xe, xe_dot
    G[2, 0] = plant.disturbance.many(ts)
    engine, EW, EI = plant.engine_buffers()
    steps = _PLANT_STEPS.dispatcher if plant.backend.used == "compiled" else _PLANT_STEPS.python
    steps(q, v, tau, W, iw, G, engine, EW, EI)
    return q, v


def _torque(tau: object, nv: int) -> np.ndarray:
    """A controller's torque as a float ``(nv,)`` array, or :class:`DimensionError`."""
    arr = np.ascontiguousarray(tau, dtype=float)
    if arr.shape != (nv,):
        raise DimensionError("tau", (nv,), arr.shape)
    return arr


def _culprit(plant: Plant, values: np.ndarray, limit: float, what: str,
             units: tuple[str, str]) -> str:
    """``" (joint NAME: what = X unit, limit L unit)"`` for the first entry beyond ``limit``.

    ``units`` are those of revolute and of prismatic joints.
    """
    bad = np.flatnonzero(~(np.abs(values) <= limit))
    if bad.size == 0:
        return ""
    j = int(bad[0])
    model = plant.robot.model
    joint = next((i for i in range(1, model.njoints)
                  if model.idx_vs[i] <= j < model.idx_vs[i] + model.nvs[i]), None)
    if joint is None:
        return f" (velocity index {j}: {what} = {values[j]:.4g}, limit {limit:g})"
    unit = units[1] if model.joints[joint].shortname().startswith("JointModelP") else units[0]
    return (f" (joint {model.names[joint]!r}: {what} = {values[j]:.4g} {unit}, "
            f"limit {limit:g} {unit})")
