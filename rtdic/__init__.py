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
from rtdic.experiment import Experiment, load_experiment
from rtdic.results import Results, RunFolder, load_run
from rtdic.robot import Robot, TaskKinematics
from rtdic.task_space import Reference, TaskSpace

__version__ = "0.1.0"

__all__ = [
    "CartesianModel",
    "ConfigError",
    "DimensionError",
    "Experiment",
    "FrameError",
    "ParameterError",
    "Reference",
    "Results",
    "Robot",
    "RtdicError",
    "RunFolder",
    "SingularityError",
    "TaskKinematics",
    "TaskSpace",
    "TaskSpaceError",
    "UrdfError",
    "__version__",
    "cartesian_model",
    "load_experiment",
    "load_run",
]
