"""rtdic: robust time-delay-estimation impedance control of robot manipulators."""

from rtdic.cartesian import CartesianModel, cartesian_model
from rtdic.errors import (
    ConfigError,
    DimensionError,
    FrameError,
    ParameterError,
    RtdicError,
    SingularityError,
    TaskSpaceError,
    UrdfError,
)
from rtdic.robot import Robot, TaskKinematics
from rtdic.task_space import Reference, TaskSpace

__version__ = "0.1.0"

__all__ = [
    "CartesianModel",
    "ConfigError",
    "DimensionError",
    "FrameError",
    "ParameterError",
    "Reference",
    "Robot",
    "RtdicError",
    "SingularityError",
    "TaskKinematics",
    "TaskSpace",
    "TaskSpaceError",
    "UrdfError",
    "__version__",
    "cartesian_model",
]
