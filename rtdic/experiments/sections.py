"""Building each section of an experiment file: robot, trajectory, environment, plant, controllers.

Every builder reads one :class:`~rtdic.experiments.section.Section` (strict keys, typed values)
and returns the object it describes, with errors naming the key.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from rtdic.controllers import (
    Controller,
    GfteGains,
    ModelBasedImpedanceController,
    Sampling,
    StaGains,
    TargetImpedance,
    TdeImpedanceController,
)
from rtdic.errors import FrameError, ParameterError, RtdicError, TaskSpaceError, UrdfError, shown
from rtdic.experiments.config import (
    ConfigError,
    resolve_path,
)
from rtdic.experiments.nullspace import nullspace_info, read_nullspace
from rtdic.experiments.runfolder import SAFE_NAME, check_name
from rtdic.experiments.section import Section
from rtdic.law.tde import ESTIMATORS
from rtdic.model.robot import Robot
from rtdic.model.urdf_edit import perturb_urdf
from rtdic.sim.environment import Disturbance, Environment, NoContact, PlaneWall, SpringWall
from rtdic.sim.plant import Plant, PlantSettings
from rtdic.sim.scene import Scene, SceneBody, Sensor, Tool
from rtdic.sim.trajectory import Constant, Cosine, PathFunction, TaskTrajectory
from rtdic.validation import as_spd_matrix


def _robot(sec: Section, base: Path) -> Robot:
    has_urdf, has_example = sec.has("urdf"), sec.has("example")
    if has_urdf == has_example:
        raise ConfigError(sec.path, "give exactly one of 'urdf' (a file) or 'example' (a name)")
    task = sec.raw("task")  # "pose" by default, as Robot.from_example
    gravity = sec.vector("gravity", 3) if sec.has("gravity") else None
    cond_limit = sec.number("cond_limit")
    lock = sec.raw("lock_joints", None)  # None: the example's default
    if lock is not None and not (isinstance(lock, list) and all(isinstance(j, str) for j in lock)):
        raise ConfigError(f"{sec.path}.lock_joints", "must be a list of joint names")
    try:
        if has_urdf:
            path = resolve_path(sec.string("urdf"), base, f"{sec.path}.urdf")
            sec.resolved["urdf"] = str(path)
            dirs = sec.raw("package_dirs")
            package_dirs = None
            if dirs is not None:
                if not isinstance(dirs, list):
                    raise ConfigError(f"{sec.path}.package_dirs", "must be a list of folders")
                package_dirs = [
                    str(resolve_path(d, base, f"{sec.path}.package_dirs[{i}]", folder=True))
                    for i, d in enumerate(dirs)
                ]
            return Robot.from_urdf(
                path, sec.string("ee_frame"), task, gravity=gravity, package_dirs=package_dirs,
                lock_joints=lock or (), cond_limit=cond_limit,
            )
        if sec.has("package_dirs"):
            raise ConfigError(
                f"{sec.path}.package_dirs",
                "applies to 'urdf' robots only; an example robot's meshes resolve from "
                "example-robot-data's own folder",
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
    kind = sec.string("type")
    relative = sec.boolean("relative")
    shift = origin if relative else np.zeros(dim)
    if kind == "constant":
        value = np.asarray(sec.vector("value", dim), float) + shift
        value.flags.writeable = False
        return Constant(value)
    offset = np.asarray(sec.vector("offset", dim), float) + shift
    return Cosine.create(
        offset, sec.vector("amplitude", dim), sec.vector("omega", dim), dim,
        sec.vector("phase", dim),
    )


def _trajectory(sec: Section, task: Any, origin: pin.SE3) -> TaskTrajectory:
    npos = task.n_position
    path = _path(sec, npos, origin.translation[list(task.axes)])
    rotation = None
    if task.orientation:
        if sec.raw("orientation") == "initial":
            rotation = origin.rotation.copy()
        else:
            osec = sec.section("orientation")
            rotation = pin.rpy.rpyToMatrix(np.asarray(osec.vector("rpy", 3), float))
    elif sec.has("orientation"):
        raise ConfigError(f"{sec.path}.orientation", "only 'pose' tasks take an orientation")
    return TaskTrajectory(task, path, rotation)


def _environment(sec: Section, task: Any, origin: pin.SE3) -> Environment:
    kind = sec.string("type")
    npos = task.n_position
    if kind == "none":
        extra = [k for k in sec.data if k != "type" and sec.data[k] is not None]
        if extra:
            raise ConfigError(f"{sec.path}.{extra[0]}",
                              "is not used by environment type 'none'; remove it")
        return NoContact(npos)
    if kind == "scene":
        return _scene(sec, npos, origin)
    unilateral = sec.boolean("unilateral")
    if kind == "spring_wall":
        loc = _path(sec.section("location"), npos, origin.translation[list(task.axes)])
        direction = sec.vector("direction", npos)
        if any(abs(d) != 1.0 for d in direction):
            raise ConfigError(
                f"{sec.path}.direction",
                f"must be +1 or -1 per axis (the side the wall fills), got {direction}",
            )
        return SpringWall(
            stiffness=np.asarray(sec.vector("stiffness", npos)),
            location=loc,
            damping=np.asarray(sec.vector("damping", npos)),
            unilateral=unilateral,
            direction=np.asarray(direction),
        )
    if task.axes != (0, 1, 2):
        raise ConfigError(f"{sec.path}.type", "a plane_wall needs a task with x, y and z")
    loc = _path(sec.section("location"), 3, origin.translation)
    try:
        return PlaneWall(
            normal=np.asarray(sec.vector("normal", 3)), location=loc,
            stiffness=sec.number("stiffness"),
            damping=sec.number("damping"), unilateral=unilateral,
        )
    except RtdicError as e:
        raise ConfigError(sec.path, str(e)) from e


def _scene(sec: Section, npos: int, origin: pin.SE3) -> Scene:
    """``environment: scene``: bodies placed relative to the initial tool point, a tool."""
    raw = sec.raw("bodies")
    if not isinstance(raw, list) or not raw:
        raise ConfigError(f"{sec.path}.bodies", "must be a non-empty list of mappings")
    bodies = []
    for i, item in enumerate(raw):
        where = f"{sec.path}.bodies[{i}]"
        if not isinstance(item, dict):
            raise ConfigError(where, "must be a mapping (shape, size, position, rpy)")
        b = Section(item, where, "environment.bodies[]")
        position = np.asarray(b.vector("position", 3)) + origin.translation * b.boolean("relative")
        try:
            bodies.append(SceneBody(
                b.string("name", f"body{i}"), b.string("shape"),
                np.asarray(b.vector("size", 3)), position,
                pin.rpy.rpyToMatrix(np.asarray(b.vector("rpy", 3), float))))
        except RtdicError as e:
            raise ConfigError(where, str(e)) from e
    t, f = sec.section("tool"), sec.section("sensor")
    try:
        tool = Tool(t.string("shape"), t.number("radius"), t.number("length"))
        sensor = Sensor(f.string("type"), f.string("frame", ""), f.boolean("compensation"),
                        f.number("tool_mass"), np.asarray(f.vector("tool_com", 3)))
        return Scene(npos, tuple(bodies), tool, sec.number("friction"),
                     np.asarray(sec.vector("solref", 2)), np.asarray(sec.vector("solimp", 5)),
                     sec.string("friction_model"), sec.number("friction_velocity"), sensor)
    except RtdicError as e:
        raise ConfigError(sec.path, str(e)) from e


def _plant(
    sec: Section, robot: Robot, environment: Environment, disturbance: Disturbance
) -> Plant:
    try:
        settings = PlantSettings(
            dt=sec.number("dt"), integrator=sec.string("integrator"),
            force_noise_std=sec.number("force_noise_std"), seed=sec.integer("seed"),
            max_velocity=sec.number("max_velocity"), max_torque=sec.number("max_torque"),
            backend=sec.string("backend"),  # type: ignore[arg-type]
            engine=sec.string("engine"), joint_friction=sec.string("joint_friction"),
            friction_velocity=None if sec.raw("friction_velocity") == "auto"
            else sec.number("friction_velocity"),
        )
    except ParameterError as e:  # a combination the schema cannot see (integrator, engine)
        raise ConfigError(sec.path, str(e)) from e
    mass_scale = sec.number("mass_scale")
    pay = sec.section("payload")
    payload = pay.number("mass")
    src = robot.source
    if src is None:
        raise ConfigError(sec.path, "the robot has no URDF source to build a plant from")
    xml = src.urdf_xml
    if mass_scale != 1.0 or payload > 0.0:
        link = pay.string("link", _frame_link(robot))
        try:
            xml = perturb_urdf(
                xml, mass_scale=mass_scale, payload_kg=payload, payload_link=link,
                payload_xyz=pay.vector("xyz", 3),
            )
        except UrdfError as e:  # in the YAML's words: the key is payload.link
            if "payload_link" in e.reason:
                raise ConfigError(f"{sec.path}.payload.link",
                                  e.reason.replace("unknown payload_link", "unknown link")
                                  .replace("needs a payload_link", "needs a link")) from e
            raise ConfigError(f"{sec.path}.payload", e.reason) from e
        except RtdicError as e:
            raise ConfigError(f"{sec.path}.payload", str(e)) from e
    plant_source = dataclasses.replace(src, urdf_xml=xml)
    plant_robot = Robot.from_source(
        plant_source, robot.ee_frame, robot.task, gravity=robot.model.gravity.linear,
        cond_limit=robot.cond_limit,
    )
    sec.resolved["mass_scale"] = mass_scale
    if isinstance(environment, Scene) and settings.engine != "mujoco":
        raise ConfigError("environment.type", "a scene (geometric contact) needs "
                          "plant.engine: mujoco; the pinocchio engine simulates force-law "
                          "environments only (spring_wall, plane_wall)")
    try:
        return Plant(plant_robot, settings, environment, disturbance)
    except ParameterError as e:  # the joint friction's stiffness: in the YAML's words
        if "joint friction" not in str(e):
            raise
        raise ConfigError(f"{sec.path}.joint_friction", str(e)) from e


def _frame_link(robot: Robot) -> str:
    """The URDF link that carries the end-effector frame (the frame itself if it is a link)."""
    frame = robot.model.frames[robot.frame_id]
    if frame.type == pin.FrameType.BODY:
        return frame.name
    return robot.model.frames[frame.parentFrame].name


def _controller(
    raw: object, i: int, robot: Robot, impedance: TargetImpedance, plant_dt: float,
    lag_of: Callable[[np.ndarray, float], tuple[float, str]] | None = None,
    inertia_at_q0: Callable[[], np.ndarray] | None = None, q0: np.ndarray | None = None,
) -> tuple[Controller, dict[str, Any], Section]:
    where = f"controllers[{i}]"
    if not isinstance(raw, dict):
        raise ConfigError(where, "must be a mapping with at least 'name' and 'type'")
    name_given = raw.get("name")
    if isinstance(name_given, str) and SAFE_NAME.fullmatch(name_given):
        where = f"controllers[{name_given}]"  # errors name the controller, as --set does
    kind = Section({"type": raw.get("type")}, where, "controllers[]").string("type")
    sec = Section(raw, where, "controllers[]", controller_type=kind)
    sec.string("type")
    name = check_name(f"{where}.name", sec.string("name", kind))
    period = sec.number("period")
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
    ns = read_nullspace(sec, robot, robot.q_neutral if q0 is None else q0, period)
    backend = sec.string("backend")
    info: dict[str, Any] = {"type": kind, "period": period, "nullspace": nullspace_info(ns)}
    try:
        if kind == "impedance":
            sampling = Sampling.create(period, period)
            ctrl: Controller = ModelBasedImpedanceController(
                robot, impedance, sampling, nullspace=ns, name=name,
                backend=backend,  # type: ignore[arg-type]
            )
            info["model"] = "nominal robot model (M_x, c_x, g_x from Pinocchio)"
            return ctrl, info, sec
        delay = sec.number("delay", period)
        try:
            sampling = Sampling.create(period, delay)
        except RtdicError as e:
            raise ConfigError(f"{where}.delay", str(e)) from e
        has_g1, has_g2 = sec.has("gamma1"), sec.has("gamma2")
        if has_g1 != has_g2:
            raise ConfigError(where, "give both gamma1 and gamma2, or neither (then they are "
                                     "factored from the impedance)")
        if has_g1:
            gains = GfteGains.create(sec.vector("gamma1", m), sec.vector("gamma2", m), m)
        else:
            try:
                gains = GfteGains.from_impedance(impedance)
            except RtdicError as e:
                raise ConfigError(f"{where}.gamma1", str(e)) from e
            sec.resolved["gamma1"] = gains.gamma1.tolist()
            sec.resolved["gamma2"] = gains.gamma2.tolist()
        m_bar, m_bar_source = _m_bar(sec, m, inertia_at_q0)
        est = sec.raw("estimator")
        if isinstance(est, str):
            est_kind, cutoff = est, None
            if est_kind not in ESTIMATORS:
                raise ConfigError(f"{where}.estimator", f"{shown(est)} is not one of {ESTIMATORS}")
        else:
            esec = sec.section("estimator")
            est_kind = esec.string("type")
            cutoff = esec.number("cutoff_hz") if esec.has("cutoff_hz") else None
        sta = None
        if kind == "rtdic":
            ssec = sec.section("sta")
            mode = ssec.string("gains")
            disc = ssec.string("discretization")
            if mode == "auto":
                given = [k for k in ("gamma01", "gamma02", "gamma11", "gamma12") if ssec.has(k)]
                if given:
                    raise ConfigError(f"{where}.sta.{given[0]}",
                                      "sta.gains: auto chooses the gammas; remove them")
                if lag_of is None:
                    raise ConfigError(f"{where}.sta.gains", "auto needs the experiment's path")
                tau, why = lag_of(as_spd_matrix(m_bar, m, "m_bar"), sampling.delay)
                if not np.isfinite(tau):
                    raise ConfigError(f"{where}.sta.gains", why)
                sta = StaGains.for_lag(tau, disc)
                for k in ("gamma01", "gamma02", "gamma11", "gamma12"):
                    ssec.resolved[k] = getattr(sta, k)
                ssec.resolved["lag_time_constant_s"] = tau
            else:
                sta = StaGains(
                    ssec.number("gamma01"), ssec.number("gamma02"), ssec.number("gamma11"),
                    ssec.number("gamma12"), ssec.number("epsilon"), disc,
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
        "m_bar": np.asarray(ctrl.m_bar).tolist(), "m_bar_source": m_bar_source,
        "estimator": est_kind, "estimator_cutoff_hz": cutoff,
        "sta": None if sta is None else {
            "discretization": sta.discretization, "gamma01": sta.gamma01,
            "gamma02": sta.gamma02, "gamma11": sta.gamma11, "gamma12": sta.gamma12,
            "source": "auto (for the TDE's lag)" if mode == "auto" else "explicit",
        },
        "integrators": {
            "e_f": "exact ZOH (F_e held over the period)",
            "int_alpha": "trapezoidal",
            "y": None if sta is None else (
                "forward Euler (explicit)" if sta.discretization == "explicit" else
                "backward Euler with the set-valued sign, closed form (implicit)"),
        },
        "startup": "N_hat = 0 until F_u(t-h) and the estimator's samples exist",
    })
    return ctrl, info, sec


def _m_bar(sec: Section, m: int, inertia_at_q0: Callable[[], np.ndarray] | None
           ) -> tuple[object, str]:
    """``M̄_x``: a diagonal, a matrix, ``auto`` (½ M_x(q0)) or ``{fraction: F}`` (F·M_x(q0)).

    ``M_x(q0)`` is the controller's nominal model's full Cartesian inertia at the initial
    configuration; the resolved matrix replaces the spec in the resolved config.
    """
    spec = sec.raw("m_bar")
    if spec != "auto" and not isinstance(spec, dict):
        return sec.matrix_or_vector("m_bar", m), "given"
    fraction = 0.5
    if isinstance(spec, dict):
        fraction = sec.section("m_bar").number("fraction")
        if not fraction < 2.0:
            raise ConfigError(f"{sec.path}.m_bar.fraction",
                              f"must be < 2 (M_bar < 2 M_x is the TDE condition), got {fraction:g}")
    if inertia_at_q0 is None:
        raise ConfigError(f"{sec.path}.m_bar", "auto needs the experiment's initial state")
    M = fraction * inertia_at_q0()
    sec.resolved["m_bar"] = M.tolist()
    given = "auto" if spec == "auto" else f"{{fraction: {fraction:g}}}"
    return M, f"{fraction:g} M_x(q0) of the nominal model (m_bar: {given})"
