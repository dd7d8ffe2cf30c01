"""An experiment: a YAML file turned into a robot model, a plant, a reference and controllers.

``load_experiment(path)`` validates the whole file before anything runs; ``Experiment.run()``
simulates every controller against the same plant and returns :class:`~rtdic.experiments.results.Results`.
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from rtdic.controllers import (
    CONTROLLER_TYPES,
    Controller,
    GfteGains,
    ModelBasedImpedanceController,
    NullSpaceGains,
    Sampling,
    StaGains,
    TargetImpedance,
    TdeImpedanceController,
    tde_condition,
)
from rtdic.errors import FrameError, RtdicError, TaskSpaceError
from rtdic.experiments.config import (
    ConfigError,
    ExperimentFile,
    Section,
    read_experiment_file,
    resolve_path,
)
from rtdic.experiments.results import Results
from rtdic.jit import BACKENDS
from rtdic.law.tde import ESTIMATORS
from rtdic.model.ik import solve_ik, task_velocity_to_joint
from rtdic.model.robot import Robot
from rtdic.model.urdf_edit import perturb_urdf
from rtdic.sim.environment import Disturbance, Environment, NoContact, PlaneWall, SpringWall
from rtdic.sim.loop import RunLog, simulate
from rtdic.sim.plant import INTEGRATORS, Plant, PlantSettings
from rtdic.sim.trajectory import Constant, Cosine, PathFunction, TaskTrajectory

TOP_KEYS = (
    "name", "description", "duration", "robot", "initial", "plant", "trajectory", "environment",
    "disturbance", "impedance", "metrics", "controllers",
)
ROBOT_KEYS = (
    "urdf", "example", "ee_frame", "task", "gravity", "package_dirs", "lock_joints", "cond_limit",
)
PLANT_KEYS = (
    "dt", "integrator", "force_noise_std", "seed", "mass_scale", "payload", "max_velocity",
    "max_torque", "backend",
)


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

    def run(
        self,
        names: Sequence[str] | None = None,
        progress: Callable[[str, float], None] | None = None,
    ) -> Results:
        """Simulate each controller (all, or ``names``) and return the results."""
        logs: dict[str, RunLog] = {}
        for name, ctrl in self.controllers.items():
            if names is not None and name not in names:
                continue
            cb = (lambda f, n=name: progress(n, f)) if progress is not None else None
            logs[name] = simulate(
                self.plant, ctrl, self.trajectory, self.impedance, self.duration, self.q0,
                self.v0, progress=cb,
            )
            if progress is not None:
                progress(name, 1.0)
        return Results(self, logs)

    def tde_check(self, n_samples: int = 60) -> dict[str, Any]:
        """``max Ω`` (eq. 30) of every TDE controller along the reference, on the true plant.

        The configurations come from inverse kinematics on ``n_samples`` reference points.
        """
        qs, q = [], self.q0
        plant_robot = self.plant.robot
        for t in np.linspace(0.0, self.duration, n_samples):
            q = solve_ik(plant_robot, self.trajectory.sample(float(t)), q, tol=1e-8)
            qs.append(q)
        out: dict[str, Any] = {}
        for name, ctrl in self.controllers.items():
            if isinstance(ctrl, TdeImpedanceController):
                rep = tde_condition(plant_robot, ctrl.m_bar, qs)
                out[name] = {
                    "max_omega": rep.max_omega,
                    "max_rho": rep.max_rho,
                    "satisfied": rep.satisfied,
                    "M_x_eigenvalue_range": list(rep.M_x_eigen_range),
                    "describe": rep.describe(),
                }
        return out


def load_experiment(path: str | os.PathLike[str], overrides: Sequence[str] = ()) -> Experiment:
    """Read, validate and build an experiment file (see ``../shared/DESIGN.md`` for the schema).

    Args:
        path: the YAML file.
        overrides: ``key.path=value`` strings applied before validation.

    Raises:
        ConfigError: for any problem of the file, naming the key.
    """
    return build_experiment(read_experiment_file(path, overrides))


def build_experiment(ef: ExperimentFile) -> Experiment:
    """Build an :class:`Experiment` from a parsed document."""
    top = Section(ef.doc, "", TOP_KEYS)
    name = top.string("name", ef.path.stem)
    top.string("description", "")
    duration = top.number("duration", positive=True)

    robot = _robot(top.section("robot", ROBOT_KEYS), ef.base)
    task = robot.task
    m = task.dim

    init = top.section("initial", ("q", "v"), {})
    q_spec = init.raw("q", "auto")
    q_explicit = None
    if q_spec != "auto":
        q_explicit = np.asarray(init.vector("q", robot.nq, per="joint"), float)
    origin_q = q_explicit if q_explicit is not None else robot.q_neutral
    origin = robot.placement(origin_q)

    trajectory = _trajectory(top.section("trajectory", ("type", "offset", "amplitude", "omega",
                                                        "phase", "value", "relative",
                                                        "orientation")), task, origin)
    plant_sec = top.section("plant", PLANT_KEYS, {})
    environment = _environment(top.section("environment", (
        "type", "stiffness", "damping", "unilateral", "direction", "location", "normal"),
        {"type": "none"}), task, origin)
    dist_sec = top.section("disturbance", ("type", "amplitude", "omega", "phase"), {"type": "none"})
    dist_kind = dist_sec.string("type", "none", ("none", "sine", "constant"))
    extra = [k for k in ("amplitude", "omega", "phase") if dist_sec.has(k)
             and (dist_kind == "none" or (dist_kind == "constant" and k != "amplitude"))]
    if extra:
        raise ConfigError(f"disturbance.{extra[0]}",
                          f"is not used by a disturbance of type {dist_kind!r}; remove it")
    disturbance = Disturbance(
        dist_kind, m,
        dist_sec.vector("amplitude", m, 0.0) if dist_kind != "none" else 0.0,
        dist_sec.vector("omega", m, 0.0) if dist_kind == "sine" else 0.0,
        dist_sec.vector("phase", m, 0.0) if dist_kind == "sine" else 0.0,
    )
    imp_sec = top.section("impedance", ("M_m", "D_m", "K_m"))
    impedance = TargetImpedance.create(
        imp_sec.vector("M_m", m, positive=True), imp_sec.vector("D_m", m, positive=True),
        imp_sec.vector("K_m", m, positive=True), m,
    )
    metrics = top.section("metrics", ("steady_from",), {})
    steady_from = metrics.number("steady_from", 0.5 * duration, nonneg=True)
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
    v_spec = init.raw("v", "auto")
    if v_spec == "auto":
        v0 = task_velocity_to_joint(robot, q0, ref0.xdot)
    elif v_spec == "zero":
        v0 = np.zeros(robot.nv)
    else:
        v0 = np.asarray(init.vector("v", robot.nv, per="joint"), float)

    plant = _plant(plant_sec, robot, environment, disturbance)

    controllers: dict[str, Controller] = {}
    info: dict[str, dict[str, Any]] = {}
    notes: list[str] = []
    raw_ctrls = top.raw("controllers")
    if not isinstance(raw_ctrls, list) or not raw_ctrls:
        raise ConfigError("controllers", "must be a non-empty list of controllers")
    resolved_ctrls = []
    for i, raw in enumerate(raw_ctrls):
        ctrl, cinfo, csec = _controller(raw, i, robot, impedance, plant.settings.dt)
        if ctrl.name in controllers:
            raise ConfigError(f"controllers[{i}].name", f"duplicate controller name {ctrl.name!r}")
        controllers[ctrl.name] = ctrl
        info[ctrl.name] = cinfo
        if cinfo.get("gain_mismatch"):
            notes.append(f"{ctrl.name}: {cinfo['gain_mismatch']}")
        resolved_ctrls.append(csec.resolved)
    top.resolved["controllers"] = resolved_ctrls
    top.resolved["name"] = name
    return Experiment(
        name=name, source=ef.path, resolved=top.resolved, duration=duration, robot=robot,
        plant=plant, trajectory=trajectory, impedance=impedance, controllers=controllers,
        q0=np.asarray(q0, float), v0=np.asarray(v0, float), steady_from=steady_from,
        notes=notes, controller_info=info,
    )


def _robot(sec: Section, base: Path) -> Robot:
    has_urdf, has_example = sec.has("urdf"), sec.has("example")
    if has_urdf == has_example:
        raise ConfigError(sec.path, "give exactly one of 'urdf' (a file) or 'example' (a name)")
    task = sec.raw("task")
    gravity = sec.vector("gravity", 3) if sec.has("gravity") else None
    cond_limit = sec.number("cond_limit", 1e8, positive=True)
    lock = sec.raw("lock_joints", None)
    if lock is not None and not (isinstance(lock, list) and all(isinstance(j, str) for j in lock)):
        raise ConfigError(f"{sec.path}.lock_joints", "must be a list of joint names")
    try:
        if has_urdf:
            path = resolve_path(sec.string("urdf"), base, f"{sec.path}.urdf")
            sec.resolved["urdf"] = str(path)
            dirs = sec.raw("package_dirs", None)
            package_dirs = None
            if dirs is not None:
                if not isinstance(dirs, list):
                    raise ConfigError(f"{sec.path}.package_dirs", "must be a list of folders")
                package_dirs = [str(resolve_path(d, base, f"{sec.path}.package_dirs"))
                                for d in dirs]
            return Robot.from_urdf(
                path, sec.string("ee_frame"), task, gravity=gravity, package_dirs=package_dirs,
                lock_joints=lock or (), cond_limit=cond_limit,
            )
        ee = sec.raw("ee_frame", None)
        if ee is not None and not isinstance(ee, str):
            raise ConfigError(f"{sec.path}.ee_frame", "must be a frame name")
        return Robot.from_example(
            sec.string("example"), ee, task, gravity=gravity, lock_joints=lock,
            cond_limit=cond_limit,
        )
    except ConfigError:
        raise
    except FrameError as e:
        raise ConfigError(f"{sec.path}.ee_frame", str(e)) from e
    except TaskSpaceError as e:
        raise ConfigError(f"{sec.path}.task", str(e)) from e
    except RtdicError as e:
        raise ConfigError(sec.path, str(e)) from e


def _path(sec: Section, dim: int, origin: np.ndarray) -> PathFunction:
    kind = sec.string("type", "cosine", ("cosine", "constant"))
    relative = sec.boolean("relative", False)
    shift = origin if relative else np.zeros(dim)
    if kind == "constant":
        value = np.asarray(sec.vector("value", dim), float) + shift
        value.flags.writeable = False
        return Constant(value)
    offset = np.asarray(sec.vector("offset", dim), float) + shift
    return Cosine.create(
        offset, sec.vector("amplitude", dim, 0.0), sec.vector("omega", dim, 0.0), dim,
        sec.vector("phase", dim, 0.0),
    )


def _trajectory(sec: Section, task: Any, origin: pin.SE3) -> TaskTrajectory:
    npos = task.n_position
    path = _path(sec, npos, origin.translation[list(task.axes)])
    rotation = None
    if task.orientation:
        spec = sec.raw("orientation", "initial")
        if spec == "initial":
            rotation = origin.rotation.copy()
        else:
            osec = Section(spec, f"{sec.path}.orientation", ("rpy",))
            rotation = pin.rpy.rpyToMatrix(np.asarray(osec.vector("rpy", 3), float))
            sec.resolved["orientation"] = osec.resolved
    elif sec.has("orientation"):
        raise ConfigError(f"{sec.path}.orientation", "only 'pose' tasks take an orientation")
    return TaskTrajectory(task, path, rotation)


def _environment(sec: Section, task: Any, origin: pin.SE3) -> Environment:
    kind = sec.string("type", "none", ("none", "spring_wall", "plane_wall"))
    npos = task.n_position
    if kind == "none":
        extra = [k for k in sec.data if k != "type" and sec.data[k] is not None]
        if extra:
            raise ConfigError(f"{sec.path}.{extra[0]}",
                              "is not used by environment type 'none'; remove it")
        return NoContact(npos)
    unilateral = sec.boolean("unilateral", True)
    if kind == "spring_wall":
        loc = _path(sec.section("location", ("type", "offset", "amplitude", "omega", "phase",
                                             "value", "relative")), npos,
                    origin.translation[list(task.axes)])
        direction = sec.vector("direction", npos, 1.0)
        if any(abs(d) != 1.0 for d in direction):
            raise ConfigError(
                f"{sec.path}.direction",
                f"must be +1 or -1 per axis (the side the wall fills), got {direction}",
            )
        return SpringWall(
            stiffness=np.asarray(sec.vector("stiffness", npos, nonneg=True)),
            location=loc,
            damping=np.asarray(sec.vector("damping", npos, 0.0, nonneg=True)),
            unilateral=unilateral,
            direction=np.asarray(direction),
        )
    if task.axes != (0, 1, 2):
        raise ConfigError(f"{sec.path}.type", "a plane_wall needs a task with x, y and z")
    loc = _path(sec.section("location", ("type", "offset", "amplitude", "omega", "phase",
                                         "value", "relative")), 3, origin.translation)
    try:
        return PlaneWall(
            normal=np.asarray(sec.vector("normal", 3)), location=loc,
            stiffness=sec.number("stiffness", nonneg=True),
            damping=sec.number("damping", 0.0, nonneg=True), unilateral=unilateral,
        )
    except RtdicError as e:
        raise ConfigError(sec.path, str(e)) from e


def _plant(
    sec: Section, robot: Robot, environment: Environment, disturbance: Disturbance
) -> Plant:
    settings = PlantSettings(
        dt=sec.number("dt", 0.0005, positive=True),
        integrator=sec.string("integrator", "rk4", INTEGRATORS),
        force_noise_std=sec.number("force_noise_std", 0.0, nonneg=True),
        seed=sec.integer("seed", 0),
        max_velocity=sec.number("max_velocity", 1e3, positive=True),
        max_torque=sec.number("max_torque", 1e6, positive=True),
        backend=sec.string("backend", "auto", BACKENDS),  # type: ignore[arg-type]
    )
    mass_scale = sec.number("mass_scale", 1.0, positive=True)
    pay = sec.section("payload", ("mass", "link", "xyz"), {})
    payload = pay.number("mass", 0.0, nonneg=True)
    src = robot.source
    if src is None:
        raise ConfigError(sec.path, "the robot has no URDF source to build a plant from")
    xml = src.urdf_xml
    if mass_scale != 1.0 or payload > 0.0:
        link = pay.string("link", _frame_link(robot))
        try:
            xml = perturb_urdf(
                xml, mass_scale=mass_scale, payload_kg=payload, payload_link=link,
                payload_xyz=pay.vector("xyz", 3, 0.0),
            )
        except RtdicError as e:
            raise ConfigError(f"{sec.path}.payload", str(e)) from e
    plant_source = dataclasses.replace(src, urdf_xml=xml)
    plant_robot = Robot.from_source(
        plant_source, robot.ee_frame, robot.task, gravity=robot.model.gravity.linear,
        cond_limit=robot.cond_limit,
    )
    sec.resolved["mass_scale"] = mass_scale
    return Plant(plant_robot, settings, environment, disturbance)


def _frame_link(robot: Robot) -> str:
    """The URDF link that carries the end-effector frame (the frame itself if it is a link)."""
    frame = robot.model.frames[robot.frame_id]
    if frame.type == pin.FrameType.BODY:
        return frame.name
    return robot.model.frames[frame.parentFrame].name


def _controller(
    raw: object, i: int, robot: Robot, impedance: TargetImpedance, plant_dt: float
) -> tuple[Controller, dict[str, Any], Section]:
    where = f"controllers[{i}]"
    if not isinstance(raw, dict):
        raise ConfigError(where, "must be a mapping with at least 'name' and 'type'")
    kind = Section({"type": raw.get("type")}, where, ("type",)).string(
        "type", choices=tuple(CONTROLLER_TYPES)
    )
    sec = Section(raw, where, CONTROLLER_TYPES[kind].keys)
    sec.string("type")
    name = sec.string("name", kind)
    period = sec.number("period", 0.001, positive=True)
    if plant_dt > period * (1 + 1e-9):
        raise ConfigError(
            f"{where}.period",
            f"the plant step plant.dt = {plant_dt} s is larger than the control period "
            f"{period} s; the plant must step at least once per control sample",
        )
    n_sub = round(period / plant_dt)
    if abs(n_sub * plant_dt - period) > 1e-9 * period:
        raise ConfigError(
            f"{where}.period",
            f"{period} s is not a whole multiple of plant.dt = {plant_dt} s (torque is held "
            "over whole plant steps)",
        )
    m = robot.task.dim
    ns = None
    if sec.has("nullspace"):
        nsec = sec.section("nullspace", ("stiffness", "damping", "posture"))
        posture = nsec.raw("posture", "initial")
        ns = NullSpaceGains.create(
            robot, nsec.vector("stiffness", robot.nv, 10.0, nonneg=True, per="joint"),
            nsec.vector("damping", robot.nv, 2.0, nonneg=True, per="joint"),
            None if posture == "initial" else nsec.vector("posture", robot.nq, per="joint"),
        )
    backend = sec.string("backend", "auto", BACKENDS)
    info: dict[str, Any] = {"type": kind, "period": period}
    try:
        if kind == "impedance":
            sampling = Sampling.create(period, period)
            ctrl: Controller = ModelBasedImpedanceController(
                robot, impedance, sampling, nullspace=ns, name=name,
                backend=backend,  # type: ignore[arg-type]
            )
            info["model"] = "nominal robot model (M_x, c_x, g_x from Pinocchio)"
            return ctrl, info, sec
        delay = sec.number("delay", period, positive=True)
        try:
            sampling = Sampling.create(period, delay)
        except RtdicError as e:
            raise ConfigError(f"{where}.delay", str(e)) from e
        has_g1, has_g2 = sec.has("gamma1"), sec.has("gamma2")
        if has_g1 != has_g2:
            raise ConfigError(where, "give both gamma1 and gamma2, or neither (then they are "
                                     "factored from the impedance)")
        if has_g1:
            gains = GfteGains.create(sec.vector("gamma1", m, positive=True),
                                     sec.vector("gamma2", m, positive=True), m)
        else:
            try:
                gains = GfteGains.from_impedance(impedance)
            except RtdicError as e:
                raise ConfigError(f"{where}.gamma1", str(e)) from e
            sec.resolved["gamma1"] = gains.gamma1.tolist()
            sec.resolved["gamma2"] = gains.gamma2.tolist()
        m_bar = sec.matrix_or_vector("m_bar", m)
        est = sec.raw("estimator", "velocity_difference")
        if isinstance(est, str):
            est_kind, cutoff = est, None
            if est_kind not in ESTIMATORS:
                raise ConfigError(f"{where}.estimator", f"{est!r} is not one of {ESTIMATORS}")
        else:
            esec = sec.section("estimator", ("type", "cutoff_hz"))
            est_kind = esec.string("type", "velocity_difference", ESTIMATORS)
            cutoff = esec.number("cutoff_hz", positive=True) if esec.has("cutoff_hz") else None
        sta = None
        if kind == "rtdic":
            ssec = sec.section("sta", ("gamma01", "gamma02", "gamma11", "gamma12", "epsilon"))
            sta = StaGains(
                ssec.number("gamma01", nonneg=True), ssec.number("gamma02", nonneg=True),
                ssec.number("gamma11", nonneg=True), ssec.number("gamma12", nonneg=True),
                ssec.number("epsilon", 1e-9, positive=True),
            )
        ctrl = TdeImpedanceController(
            robot, impedance, sampling, m_bar, gains, sta, estimator=est_kind,
            cutoff_hz=cutoff, nullspace=ns, name=name,
            backend=backend,  # type: ignore[arg-type]
        )
    except ConfigError:
        raise
    except RtdicError as e:
        raise ConfigError(where, str(e)) from e
    implied = gains.implied_impedance(impedance.M_m)
    info.update({
        "delay": sampling.delay, "delay_steps": sampling.delay_steps,
        "gamma1": gains.gamma1.tolist(), "gamma2": gains.gamma2.tolist(),
        "gains_source": "factored from impedance" if gains.factored else "explicit",
        "K_p": gains.K_p.tolist(), "K_d": gains.K_d.tolist(),
        "implied_K_m": implied.K_m.tolist(), "implied_D_m": implied.D_m.tolist(),
        "gain_mismatch": gains.mismatch(impedance),
        "m_bar": np.asarray(ctrl.m_bar).tolist(),
        "estimator": est_kind, "estimator_cutoff_hz": cutoff,
        "integrators": {
            "e_f": "exact ZOH (F_e held over the period)",
            "int_alpha": "trapezoidal",
            "y": "forward Euler" if kind == "rtdic" else None,
        },
        "startup": "N_hat = 0 until F_u(t-h) and the estimator's samples exist",
    })
    return ctrl, info, sec
