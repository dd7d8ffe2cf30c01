"""The ``safety`` section of an experiment file, read into :class:`SafetyLimits`."""

from __future__ import annotations

from rtdic.controllers.safety import SafetyLimits
from rtdic.errors import ConfigError, ParameterError
from rtdic.experiments.config.reader import Section
from rtdic.model.robot import Robot


def read_safety(sec: Section, robot: Robot) -> SafetyLimits:
    """The limits of ``sec`` for ``robot`` (URDF limits where the file says ``urdf``)."""
    nv = robot.nv

    def urdf_or_vector(key: str) -> object:
        value = sec.raw(key)
        if value == "urdf":
            return "urdf"
        return sec.vector(key, nv)

    try:
        return SafetyLimits.create(
            robot, effort=urdf_or_vector("effort"),
            torque_rate=sec.vector("torque_rate", nv),
            position_margin=sec.vector("position_margin", nv),
            velocity=urdf_or_vector("velocity"),
            stale_periods=sec.integer("stale_periods"), max_misses=sec.integer("max_misses"),
            stop=sec.string("stop"), hold_damping=sec.vector("hold_damping", nv),
            stop_duration=sec.number("stop_duration"), enabled=sec.boolean("enabled"))
    except ParameterError as e:
        raise ConfigError(sec.path or "safety", str(e)) from e
