"""``trajectory`` and ``environment``: the desired path and what the tool touches."""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin

from rtdic.errors import RtdicError
from rtdic.experiments.config.document import ConfigError
from rtdic.experiments.config.reader import Section
from rtdic.sim.environment import Environment, NoContact, PlaneWall, SpringWall
from rtdic.sim.scene import Scene, SceneBody, Sensor, Tool
from rtdic.sim.trajectory import Constant, Cosine, PathFunction, TaskTrajectory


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


def read_trajectory(sec: Section, task: Any, origin: pin.SE3) -> TaskTrajectory:
    """The ``trajectory`` section: ``x_d(t)`` about ``origin``, the tool at the start posture."""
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


def read_environment(sec: Section, task: Any, origin: pin.SE3) -> Environment:
    """The ``environment`` section: no contact, a spring or plane wall, or a scene."""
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
