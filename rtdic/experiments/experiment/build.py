"""An experiment: a YAML file turned into a robot model, a plant, a reference and controllers.

``load_experiment(path)`` validates the whole file before anything runs; ``Experiment.run()``
simulates every controller against the same plant and returns
:class:`~rtdic.experiments.output.results.Results`.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from rtdic.controllers import (
    Controller,
    TargetImpedance,
    TdeImpedanceController,
    tde_condition,
)
from rtdic.controllers.safety import SafeController, SafetyLimits
from rtdic.errors import RtdicError, RunInterrupted, shown
from rtdic.experiments.config.document import (
    ConfigError,
    ExperimentFile,
    read_experiment_file,
)
from rtdic.experiments.config.reader import Section
from rtdic.experiments.experiment.controllers import read_controller
from rtdic.experiments.experiment.plant import read_plant
from rtdic.experiments.experiment.robot import read_robot
from rtdic.experiments.experiment.safety import read_safety
from rtdic.experiments.experiment.uncertainty import Uncertainty, read_uncertainty
from rtdic.experiments.experiment.world import read_environment, read_trajectory
from rtdic.experiments.output.results import Results
from rtdic.experiments.output.runfolder import check_name
from rtdic.model.ik import solve_ik, task_velocity_to_joint
from rtdic.model.limits import limit_violations
from rtdic.model.robot import Robot
from rtdic.sim.environment import Disturbance, NoContact, PlaneWall
from rtdic.sim.loop import RunLog, simulate
from rtdic.sim.plant import Plant
from rtdic.sim.trajectory import TaskTrajectory


@dataclass
class Experiment:
    """A validated experiment, ready to run.

    Attributes:
        name: experiment name.
        source: the file it came from.
        resolved: the resolved configuration (every default explicit).
        duration: simulated time [s].
        robot: the controllers' model of the robot (nominal).
        plant: the simulated plant (true robot, environment, disturbance).
        trajectory: the reference.
        impedance: the target impedance (used for ``η`` and the ideal response).
        controllers: controllers by name, in file order.
        q0: initial configuration.
        v0: initial velocity.
        steady_from: start of the metrics window [s].
        notes: facts a user must know (gain mismatches, Ω violations), also in the summary.
        controller_info: per controller, its resolved gains and discrete-time choices.
        uncertainty: the distributions of the file's ``uncertainty`` section, which a run
            ignores and ``rtdic montecarlo`` samples.
        safety: the limits of the file's ``safety`` section; when ``safety.enabled``, every
            controller of :attr:`controllers` runs behind them (a
            :class:`~rtdic.controllers.safety.SafeController`).
    """

    name: str
    source: Path | None
    resolved: dict[str, Any]
    duration: float
    robot: Robot
    plant: Plant
    trajectory: TaskTrajectory
    impedance: TargetImpedance
    controllers: dict[str, Controller]
    q0: np.ndarray
    v0: np.ndarray
    steady_from: float
    notes: list[str] = field(default_factory=list)
    controller_info: dict[str, dict[str, Any]] = field(default_factory=dict)
    uncertainty: Uncertainty = field(default_factory=lambda: Uncertainty({}))
    safety: SafetyLimits | None = None

    def run(
        self,
        names: Sequence[str] | None = None,
        progress: Callable[[str, float], None] | None = None,
    ) -> Results:
        """Simulate each controller (all, or ``names``) and return the results.

        ``progress(name, fraction)`` is called about 100 times per controller, and at its end
        with 1.0; or, if ``progress`` has a method ``end(name, fraction, diverged)``, that is
        called instead, with the fraction of the duration reached and the reason a diverged
        run stopped (``""`` otherwise).

        Raises:
            RunInterrupted: on Ctrl-C, with the :class:`Results` of the finished controllers
                and the interrupted one's log up to its last complete sample (``partial``).
        """
        logs: dict[str, RunLog] = {}
        chosen = [n for n in self.controllers if names is None or n in names]
        for name in chosen:
            cb = (lambda f, n=name: progress(n, f)) if progress is not None else None
            try:
                logs[name] = simulate(
                    self.plant, self.controllers[name], self.trajectory, self.impedance,
                    self.duration, self.q0, self.v0, progress=cb,
                )
            except RunInterrupted as e:
                logs[name] = e.partial  # type: ignore[assignment]
                raise RunInterrupted(Results(self, logs, not_run=chosen[len(logs):])) from None
            except KeyboardInterrupt:  # before the loop started: nothing of it to keep
                raise RunInterrupted(Results(self, logs, not_run=chosen[len(logs):])) from None
            if progress is not None:
                _progress_end(progress, name, logs[name], self.duration)
        return Results(self, logs)

    def tde_check(self, n_samples: int = 60) -> dict[str, Any]:
        """``max Ω`` (eq. 30) of every TDE controller along the reference, on the true plant.

        The configurations come from inverse kinematics on ``n_samples`` reference points.
        """
        plant_robot = self.plant.robot
        qs = path_states(plant_robot, self.trajectory, self.duration, self.q0, n_samples)
        out: dict[str, Any] = {}
        for name, ctrl in self.controllers.items():
            if isinstance(ctrl, TdeImpedanceController):
                rep = tde_condition(plant_robot, ctrl.m_bar, qs)
                tau = rep.lag(ctrl.sampling.delay)
                damping_time = float(np.min(self.impedance.M_m / self.impedance.D_m))
                sta = ctrl.sta
                limit = None if sta is None else (
                    sta.admissible_gamma01(tau) if np.isfinite(tau) else 0.0)
                admissible = None if sta is None or limit is None else bool(
                    sta.gamma01 <= limit * (1 + 1e-12))
                text = rep.describe() + f"; TDE lag time constant {1e3 * tau:.3g} ms"
                if sta is not None:
                    text += (f"; STA gamma01 = {sta.gamma01:.3g} "
                             + ("admissible" if admissible else "NOT admissible")
                             + f" for this lag (limit {limit:.3g}, measured rule: README 'The "
                             "robust term')")
                    text += ("; the lag is " + ("below" if tau < damping_time else "ABOVE")
                             + f" the impedance's damping time M_m/D_m = {1e3 * damping_time:.3g}"
                             " ms" + ("" if tau < damping_time else
                                      " (the robust term can ring, amplitude ~ gamma01^2)"))
                out[name] = {
                    "max_omega": rep.max_omega,
                    "max_rho": rep.max_rho,
                    "lag_time_constant_s": tau,
                    "impedance_damping_time_s": damping_time,
                    "lag_below_damping_time": bool(tau < damping_time),
                    "sta_gains_admissible": admissible,
                    "sta_gamma01_limit": limit,
                    "satisfied": rep.satisfied,
                    "converges": rep.converges,
                    "M_x_eigenvalue_range": list(rep.M_x_eigen_range),
                    "describe": text,
                }
        return out


def load_experiment(path: str | os.PathLike[str], overrides: Sequence[str] = ()) -> Experiment:
    """Read, validate and build an experiment file (every key: ``docs/config.md``).

    Args:
        path: the YAML file.
        overrides: ``key.path=value`` strings applied before validation.

    Raises:
        ConfigError: for any problem of the file, naming the key.
    """
    return build_experiment(read_experiment_file(path, overrides))


def build_experiment(ef: ExperimentFile) -> Experiment:
    """Build an :class:`Experiment` from a parsed document."""
    top = Section(ef.doc, "", "")
    name = check_name("name", top.string("name", ef.path.stem))
    top.string("description")
    duration = top.number("duration")

    robot = read_robot(top.section("robot"), ef.base)
    task = robot.task
    m = task.dim

    init = top.section("initial")
    q_spec = init.raw("q")
    q_explicit = None
    if q_spec != "auto":
        q_explicit = _initial_q(init, robot)
    outside = [v.describe("initial.q") for v in limit_violations(robot, q_explicit)] \
        if q_explicit is not None else []
    if outside and not init.boolean("allow_outside_limits"):
        raise ConfigError("initial.q", f"{'; '.join(outside)} (the URDF's <limit>): give a "
                          "posture inside, or allow it with initial.allow_outside_limits: true "
                          "(rtdic --allow-outside-limits)")
    init.boolean("allow_outside_limits")
    origin_q = q_explicit if q_explicit is not None else robot.q_neutral
    origin = robot.placement(origin_q)

    trajectory = read_trajectory(top.section("trajectory"), task, origin)
    plant_sec = top.section("plant")
    environment = read_environment(top.section("environment"), task, origin)
    dist_sec = top.section("disturbance")
    dist_kind = dist_sec.string("type")
    extra = [k for k in ("amplitude", "omega", "phase") if dist_sec.has(k)
             and (dist_kind == "none" or (dist_kind == "constant" and k != "amplitude"))]
    if extra:
        raise ConfigError(f"disturbance.{extra[0]}",
                          f"is not used by a disturbance of type {shown(dist_kind)}; remove it")
    disturbance = Disturbance(
        dist_kind, m,
        dist_sec.vector("amplitude", m) if dist_kind != "none" else 0.0,
        dist_sec.vector("omega", m) if dist_kind == "sine" else 0.0,
        dist_sec.vector("phase", m) if dist_kind == "sine" else 0.0,
    )
    impedance = _impedance(top.section("impedance"), m)
    metrics = top.section("metrics")
    steady_from = metrics.number("steady_from", 0.5 * duration)
    if steady_from >= duration:
        raise ConfigError("metrics.steady_from", f"must be < duration ({duration} s)")

    # initial state
    ref0 = trajectory.sample(0.0)
    if q_explicit is None:
        try:
            q0 = solve_ik(robot, ref0)
        except RtdicError as e:
            raise ConfigError("initial.q", str(e)) from e
    else:
        q0 = q_explicit
    v_spec = init.raw("v")
    if v_spec == "auto":
        v0 = task_velocity_to_joint(robot, q0, ref0.xdot)
    elif v_spec == "zero":
        v0 = np.zeros(robot.nv)
    else:
        v0 = np.asarray(init.vector("v", robot.nv), float)

    plant = read_plant(plant_sec, robot, environment, disturbance)

    controllers: dict[str, Controller] = {}
    info: dict[str, dict[str, Any]] = {}
    notes: list[str] = list(dict.fromkeys((*robot.notes, *plant.robot.notes)))
    notes += [f"{o} (allowed by initial.allow_outside_limits)" for o in outside]
    raw_ctrls = top.raw("controllers")
    if not isinstance(raw_ctrls, list) or not raw_ctrls:
        raise ConfigError("controllers", "must be a non-empty list of controllers")
    resolved_ctrls = []
    path_qs: list[np.ndarray] = []

    def lag_of(m_bar: np.ndarray, delay: float) -> tuple[float, str]:
        """The TDE lag along the reference on the plant (for ``sta.gains: auto``) [s].

        ``(inf, why)`` where the TDE cannot converge somewhere on the path.
        """
        if not path_qs:
            path_qs.extend(path_states(plant.robot, trajectory, duration, q0))
        report = tde_condition(plant.robot, m_bar, path_qs)
        if report.converges:
            return report.lag(delay), ""
        rho = np.asarray(report.rho)
        first = int(np.argmax(rho >= 1.0))
        t_first = duration * first / max(len(path_qs) - 1, 1)
        J = pin.computeFrameJacobian(robot.model, robot.model.createData(), q0, robot.frame_id,
                                     pin.LOCAL_WORLD_ALIGNED)[task.rows]
        s = np.linalg.svd(J, compute_uv=False)
        near = (f"; the task Jacobian at q0 has condition number {s[0] / s[-1]:.3g} (if "
                "large, q0 is near a singularity: give initial.q away from it)")
        return math.inf, (
            f"auto: the TDE does not converge along the path: max rho = {report.max_rho:.3g} "
            f">= 1, first at t = {t_first:.3g} s (rho = max|1 - mu|, mu the eigenvalues of "
            f"M_x^-1 M_bar: M_bar exceeds 2 M_x there; M_x eigenvalues along the path in "
            f"[{report.M_x_eigen_range[0]:.3g}, {report.M_x_eigen_range[1]:.3g}]), so no "
            f"gains suit it{near}; or lower m_bar (e.g. m_bar: {{fraction: 0.2}})")

    def inertia_at_q0() -> np.ndarray:
        """The nominal model's Cartesian inertia at q0 (for ``m_bar: auto``), symmetrised."""
        try:
            M = robot.cartesian_model(q0, np.zeros(robot.nv), backend="python").M_x
        except RtdicError as e:
            raise ConfigError("initial.q", f"M_x(q0) for m_bar: auto: {e}") from e
        return 0.5 * (M + M.T)

    for i, raw in enumerate(raw_ctrls):
        ctrl, cinfo, csec = read_controller(raw, i, robot, impedance, plant.settings.dt, lag_of,
                                        inertia_at_q0, q0)
        if ctrl.name in controllers:
            raise ConfigError(f"controllers[{i}].name",
                              f"duplicate controller name {shown(ctrl.name)}")
        controllers[ctrl.name] = ctrl
        info[ctrl.name] = cinfo
        if cinfo.get("gain_mismatch"):
            notes.append(f"{ctrl.name}: {cinfo['gain_mismatch']}")
        resolved_ctrls.append(csec.resolved)
    top.resolved["controllers"] = resolved_ctrls
    uncertainty = read_uncertainty(
        top.section("uncertainty"),
        {"joint": robot.nv,
         "task position axis": 3 if isinstance(environment, PlaneWall) else task.n_position},
        "none" if isinstance(environment, NoContact) else "wall")
    if uncertainty:
        notes.append(f"uncertainty ({', '.join(uncertainty.distributions)}) is not drawn by a "
                     "single run, which simulates the nominal values; rtdic montecarlo draws it")
    safety = read_safety(top.section("safety"), robot)
    if safety.enabled:
        controllers = {n: SafeController(c, safety) for n, c in controllers.items()}
        notes.append("safety layer enabled: every controller runs behind its limits, per "
                     "sample (summary: controllers.NAME.safety)")
    top.resolved["name"] = name
    return Experiment(
        name=name, source=ef.path, resolved=top.resolved, duration=duration, robot=robot,
        plant=plant, trajectory=trajectory, impedance=impedance, controllers=controllers,
        q0=np.asarray(q0, float), v0=np.asarray(v0, float), steady_from=steady_from,
        notes=notes, controller_info=info, uncertainty=uncertainty, safety=safety,
    )


def path_states(
    robot: Robot, trajectory: TaskTrajectory, duration: float, q0: np.ndarray,
    n_samples: int = 60,
) -> list[np.ndarray]:
    """Configurations along the reference by inverse kinematics, ``n_samples`` from 0 to the end."""
    qs, q = [], q0
    for t in np.linspace(0.0, duration, n_samples):
        q = solve_ik(robot, trajectory.sample(float(t)), q, tol=1e-8)
        qs.append(q)
    return qs


def _initial_q(init: Section, robot: Robot) -> np.ndarray:
    """``initial.q``: ``nq`` configuration values, or one angle per velocity DOF.

    A continuous joint has two configuration values in Pinocchio, ``(cos θ, sin θ)``; given as
    one angle per DOF (``nv`` values) they are converted with ``pin.integrate`` from neutral.
    """
    value = init.raw("q")
    n = len(value) if isinstance(value, list) else -1
    if robot.nq != robot.nv and n == robot.nv:
        angles = np.asarray(init.vector("q", robot.nv), float)
        return pin.integrate(robot.model, pin.neutral(robot.model), angles)
    if n != robot.nq and robot.nq != robot.nv:
        names = [robot.model.names[i] for i in range(1, robot.model.njoints)]
        raise ConfigError(
            "initial.q", f"must have {robot.nv} entries (one angle or position per joint: "
            f"{', '.join(names)}) or {robot.nq} (Pinocchio's configuration, cos and sin for "
            f"each continuous joint), got {n if n >= 0 else shown(value)}")
    return np.asarray(init.vector("q", robot.nq), float)


def _impedance(sec: Section, m: int) -> TargetImpedance:
    """``impedance``: ``M_m`` with ``D_m`` and ``K_m``, or with ``bandwidth_hz`` (and ζ)."""
    M_m = sec.vector("M_m", m)
    if not sec.has("bandwidth_hz"):
        if sec.has("damping_ratio"):
            raise ConfigError("impedance.damping_ratio", "applies with bandwidth_hz only")
        return TargetImpedance.create(M_m, sec.vector("D_m", m), sec.vector("K_m", m), m)
    given = [k for k in ("K_m", "D_m") if sec.has(k)]
    if given:
        raise ConfigError(f"impedance.{given[0]}",
                          "give K_m and D_m, or bandwidth_hz (which computes them), not both")
    imp = TargetImpedance.from_bandwidth(
        M_m, sec.vector("bandwidth_hz", m), sec.vector("damping_ratio", m), m)
    sec.resolved["K_m"], sec.resolved["D_m"] = imp.K_m.tolist(), imp.D_m.tolist()
    return imp


def _progress_end(progress: Callable[[str, float], None], name: str, log: RunLog,
                  duration: float) -> None:
    """Tell ``progress`` that ``name`` finished: at the time it reached, and why if early."""
    end = getattr(progress, "end", None)
    if end is None:
        progress(name, 1.0)
        return
    t = log.arrays.get("t")
    reached = float(t[-1]) / duration if log.diverged and t is not None and len(t) else 1.0
    end(name, reached, log.reason if log.diverged else "")
