"""``plant``: the simulated robot (its model edits, integrator, engine, friction)."""

from __future__ import annotations

import dataclasses

import pinocchio as pin

from rtdic.errors import ParameterError, RtdicError, UrdfError
from rtdic.experiments.config.document import ConfigError
from rtdic.experiments.config.reader import Section
from rtdic.model.robot import Robot
from rtdic.model.urdf_edit import perturb_urdf
from rtdic.sim.environment import Disturbance, Environment
from rtdic.sim.plant import Plant, PlantSettings
from rtdic.sim.scene import Scene


def read_plant(
    sec: Section, robot: Robot, environment: Environment, disturbance: Disturbance
) -> Plant:
    """The ``plant`` section: the simulated robot pressing ``environment``.

    Its URDF edits, integrator, engine and friction, with ``disturbance`` on it.
    """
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
