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
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from rtdic.controllers.base import Controller
from rtdic.controllers.gains import TargetImpedance
from rtdic.controllers.signals import SignalRecord
from rtdic.errors import (
    ParameterError,
    RunInterrupted,
    SingularityError,
    StopRun,
)
from rtdic.jit import kernel
from rtdic.model.task_space import Reference
from rtdic.sim.buffers import FIELDS, loop_buffers, loop_fields, loop_views
from rtdic.sim.chunks import ChunkInputs
from rtdic.sim.contact import SCENE
from rtdic.sim.fused import DONE, STOPPED
from rtdic.sim.fusion import fusion
from rtdic.sim.ideal import ideal_chunk
from rtdic.sim.interval import BAD_TORQUE, INTEGRATOR_CODES, OK, interval, plant_steps
from rtdic.sim.plant import Plant
from rtdic.sim.stops import stop_reason, torque_array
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
    fuse: bool = True,
    chunk: int | None = None,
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
        fuse: run rtdic's compiled TDE controllers on a compiled plant a chunk of samples per
            compiled call (:mod:`rtdic.sim.fused`: the same law and interval, the frame's
            kinematics from the controller's chain model); ``False``: one ``controller.step``
            per sample from Python. Recorded in ``info["loop"]``.
        chunk: samples whose exogenous inputs are computed at once (default :data:`CHUNK`;
            a real-time robot computes the whole run's before its first cycle).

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
        arrays, diverged, reason, interrupted, stopped, loop_kind = _run(
            plant, controller, trajectory, impedance, n_samples, n_sub, q, v, shapes, progress,
            fuse, chunk or CHUNK)
    finally:
        if gc_was_enabled:
            gc.enable()
    info: dict[str, Any] = {"backend": {"controller": controller.backend.as_dict(),
                                        "plant": plant.backend.as_dict(),
                                        "engine": dict(plant.engine_info)}, "loop": loop_kind}
    info.update(controller.run_info())
    if stopped:
        info["stopped"] = True
    if interrupted:
        info["interrupted"] = True
    log = RunLog(controller.name, arrays, diverged, reason, time.perf_counter() - start, info)
    if interrupted:
        raise RunInterrupted(log)
    return log


def _pack(plant: Plant, impedance: TargetImpedance, rotation: np.ndarray | None,
          q0: np.ndarray, T: float, n_samples: int, n_sub: int, log_off: np.ndarray,
          log_w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The loop's buffers ``W``, ``iw`` (:mod:`rtdic.sim.buffers`), filled."""
    robot, task, settings, c = plant.robot, plant.robot.task, plant.settings, plant.contact
    nv, nq, m, p = robot.nv, robot.nq, task.dim, task.n_position
    W, iw = loop_buffers(nv, nq, m, p)
    fw, fi = loop_fields(W, iw)
    fi["head"][:] = [
        nv, nq, m, p, int(task.orientation), c.kind, int(c.damped), int(c.unilateral),
        INTEGRATOR_CODES[settings.integrator], n_sub, n_samples, int(log_off[-1] >= 0),
        int(plant.environment.location is not None), int(plant.friction.modelled),
    ]
    fi["axes"][:], fi["rows"][:], fi["dofs"][:] = c.axes, task.rows, plant.dofs
    fi["log"][:] = log_off, log_w
    fw["stiffness"][:], fw["damping"][:] = c.stiffness, c.damping
    fw["direction"][:], fw["normal"][:] = c.direction, c.normal
    fw["plane"][:] = c.plane_stiffness, c.plane_damping
    fw["scal"][:] = T, settings.dt, settings.max_torque, settings.max_velocity
    fw["kp"][:], fw["kd"][:], fw["inv_mm"][:] = impedance.K_p, impedance.K_d, 1.0 / impedance.M_m
    fw["R_d"][:] = np.eye(3) if rotation is None else rotation
    fw["q0"][:] = q0
    plant.friction.pack(fw["friction"])
    return W, iw


def _log_buffers(shapes: Mapping[str, tuple[int, ...]], n_samples: int,
                 ) -> tuple[np.ndarray, dict[str, np.ndarray], np.ndarray, np.ndarray]:
    """The flat log ``LOG``, its named views, and the offsets and widths the kernels read."""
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
    return LOG, arrays, log_off, log_w


def ideal_response(plant: Plant, trajectory: TaskTrajectory, impedance: TargetImpedance,
                   T: float, n_samples: int, e0: np.ndarray, e_dot0: np.ndarray,
                   ) -> tuple[np.ndarray, np.ndarray]:
    """``e_ideal, x_ideal`` ``(n_samples, m)``: the ideal response of :func:`simulate` alone.

    The same kernel and chunks, from the error ``(e0, ė0)`` at ``t = 0``, against the plant's
    wall (for a loop outside the simulation, ``rtdic drive``, whose robot is real; for a scene,
    whose force is not known ahead, the free response: ``F_e`` zero).
    """
    m = plant.robot.task.dim
    n_sub = round(T / plant.settings.dt)
    shapes = {"x_d": (m,), "x_ideal": (m,), "e_ideal": (m,), "F_e_measured": (m,), "F_e": (m,)}
    LOG, arrays, log_off, log_w = _log_buffers(shapes, n_samples)
    arrays["F_e"][:] = 0.0
    W, iw = _pack(plant, impedance, trajectory.rotation, np.zeros(plant.robot.nq), T, n_samples,
                  n_sub, log_off, log_w)
    lv = loop_views(W, iw)
    lv.e_id[:], lv.ed_id[:] = e0, e_dot0
    chunks = ChunkInputs(plant, trajectory, T, n_sub, n_samples, arrays["x_d"],
                         arrays["F_e_measured"])
    run = IDEAL_CHUNK.dispatcher if plant.backend.used == "compiled" else IDEAL_CHUNK.python
    for k0 in range(0, n_samples, CHUNK):
        k1 = min(k0 + CHUNK, n_samples)
        G, _ = chunks.make(k0, k1)
        run(k0, k1, W, iw, LOG, G)
    return arrays["e_ideal"].copy(), arrays["x_ideal"].copy()


def _run(
    plant: Plant, controller: Controller, trajectory: TaskTrajectory,
    impedance: TargetImpedance, n_samples: int, n_sub: int, q0: np.ndarray, v0: np.ndarray,
    shapes: dict[str, tuple[int, ...]], progress: Callable[[float], None] | None, fuse: bool,
    chunk: int,
) -> tuple[dict[str, np.ndarray], bool, str, bool, bool, str]:
    """The loop of :func:`simulate`: ``(arrays, diverged, reason, interrupted, stopped, loop)``.

    The arrays are truncated at the last complete sample on divergence, a
    :class:`~rtdic.errors.StopRun` of the controller or Ctrl-C.
    """
    T = controller.period
    nv, m = plant.robot.nv, plant.robot.task.dim
    LOG, arrays, log_off, log_w = _log_buffers(shapes, n_samples)
    W, iw = _pack(plant, impedance, trajectory.rotation, q0, T, n_samples, n_sub, log_off,
                  log_w)
    engine, EW, EI = plant.engine_buffers()
    compiled = plant.backend.used == "compiled"
    run_interval = _INTERVAL.dispatcher if compiled else _INTERVAL.python
    run_ideal = IDEAL_CHUNK.dispatcher if compiled else IDEAL_CHUNK.python
    Q, V, FM, XD = arrays["q"], arrays["v"], arrays["F_e_measured"], arrays["x_d"]
    Q[0], V[0] = q0, v0
    dummy = np.zeros(max(m, nv))
    chunks = ChunkInputs(plant, trajectory, T, n_sub, n_samples, XD, FM)
    k0, k1 = 0, min(chunk, n_samples)
    G, RF = chunks.make(k0, k1)
    run_interval(-1, 0, dummy, dummy, False, W, iw, LOG, G, RF, engine, EW, EI)  # sample 0
    lv = loop_views(W, iw)
    lv.e_id[:], lv.ed_id[:] = arrays["e"][0], arrays["e_dot"][0]
    ahead = plant.contact.kind != SCENE  # a scene's ideal follows the samples (sim.ideal)
    if ahead:
        run_ideal(k0, k1, W, iw, LOG, G)
    rotation, vshape, sshape = trajectory.rotation, (nv,), (m,)
    step, every = controller.step, max(1, n_samples // 100)
    diverged, reason, k_done, interrupted, stopped = False, "", -1, False, False
    # rtdic's typed signal records are views of the controller's state, valid for the whole
    # run: their surface is looked up once; any other controller's signals at every step
    fixed_s = controller.signals.get("s") if isinstance(controller.signals, SignalRecord) else None
    inputs: list[tuple[np.ndarray, np.ndarray, np.ndarray, Reference]] = []
    inputs_k0 = -1
    fused, fused_name = fusion(plant, controller, trajectory, W, iw, LOG, engine, EW, EI, fuse)
    was_fused = fused is not None
    k = 0
    try:
        while k < n_samples:
            if k == k1:
                if not ahead:
                    run_ideal(k0, k1, W, iw, LOG, G)
                k0, k1 = k1, min(k1 + chunk, n_samples)
                G, RF = chunks.make(k0, k1)
                if ahead:
                    run_ideal(k0, k1, W, iw, LOG, G)
            if fused is not None:  # compiled, up to the next progress report or chunk end
                ke = min(k1, k + (-k) % every + 1)
                end, how, code, tau = fused(k0, k, ke, G, RF)
                torque_stop = how == STOPPED and code == BAD_TORQUE  # the law ran sample end + 1
                controller._samples_done(end + 1 if torque_stop else end, 0.0)
                k_done = end
                if how == STOPPED:
                    diverged, reason = True, stop_reason(plant, code, end, tau, V, T)
                    break
                if progress is not None and end >= 0 and end % every == 0 and how == DONE:
                    progress(end / n_samples)
                if how == DONE:
                    k = ke
                    continue
                k, fused = end + 1, None  # the law refused sample k: step() says why
            if inputs_k0 != k0:  # the chunk's inputs as row views, made in one pass
                rows = zip(Q[k0:k1], V[k0:k1], FM[k0:k1], XD[k0:k1], RF[:, 0], RF[:, 1],
                           strict=False)
                inputs = [(q, v, f, Reference(x, xd, xdd, rotation))
                          for q, v, f, x, xd, xdd in rows]
                inputs_k0 = k0
            i, t = k - k0, k * T
            q, v, f, ref = inputs[i]
            try:
                tau = step(t, q, v, f, ref)
            except (ArithmeticError, SingularityError, np.linalg.LinAlgError) as err:
                diverged, reason = True, f"t = {t:.4f} s: controller failed: {err}"
                break
            except StopRun as stop:  # the controller ended the run (a safety stop)
                stopped, reason = True, f"t = {t:.4f} s: {stop}"
                break
            if type(tau) is not np.ndarray or tau.dtype != np.float64 or tau.shape != vshape:
                tau = torque_array(tau, nv)
            s = fixed_s if fixed_s is not None else controller.signals.get("s")
            if s is None:
                code = run_interval(k, i, tau, dummy, False, W, iw, LOG, G, RF, engine, EW, EI)
            else:
                if type(s) is not np.ndarray or s.dtype != np.float64 or s.shape != sshape:
                    s = np.ascontiguousarray(np.broadcast_to(np.asarray(s, dtype=float), sshape))
                code = run_interval(k, i, tau, s, True, W, iw, LOG, G, RF, engine, EW, EI)
            if code == BAD_TORQUE:
                diverged, reason = True, stop_reason(plant, code, k - 1, tau, V, T)
                break
            k_done = k
            if progress is not None and k % every == 0:
                progress(k / n_samples)
            if code != OK:
                diverged, reason = True, stop_reason(plant, code, k, tau, V, T)
                break
            k += 1
    except KeyboardInterrupt:  # Ctrl-C: keep every complete sample
        interrupted = True
        reason = f"interrupted at t = {(k_done + 1) * T:.4f} s (Ctrl-C or SIGTERM)"
    if not ahead and k0 <= k_done:  # the last (or the stopped) chunk's ideal response
        run_ideal(k0, min(k_done + 1, k1), W, iw, LOG, G)
    if diverged or interrupted or stopped:
        arrays = {key: a[: k_done + 1] for key, a in arrays.items()}
    kind = "per sample (controller.step)" if not was_fused else (
        f"fused chunks ({fused_name})" if fused is not None else
        "fused chunks, then per sample from the sample the law refused")
    return arrays, diverged, reason, interrupted, stopped, kind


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
    q, v, tau = np.array(q, float), np.array(v, float), np.ascontiguousarray(tau, float)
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


