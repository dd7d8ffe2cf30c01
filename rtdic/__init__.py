"""rtdic: robust time-delay-estimation impedance control of robot manipulators."""

from rtdic.errors import (
    BackendError,
    ConfigError,
    DimensionError,
    FrameError,
    NumericalError,
    ParameterError,
    RtdicError,
    SingularityError,
    TaskSpaceError,
    UrdfError,
)
from rtdic.experiments import Experiment, Results, RunFolder, load_experiment, load_run
from rtdic.jit import Backend, BackendChoice
from rtdic.model import CartesianModel, Reference, Robot, TaskKinematics, TaskSpace, cartesian_model

__version__ = "0.1.0"

__all__ = [
    "Backend",
    "BackendChoice",
    "BackendError",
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
    "NumericalError",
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
