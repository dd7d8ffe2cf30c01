"""An experiment built from its file: robot, plant, reference, environment, controllers.

* :mod:`~rtdic.experiments.experiment.build`: :class:`Experiment`, :func:`load_experiment` and
  :func:`build_experiment` (the order in which the sections are read);
* one module per part: :mod:`~rtdic.experiments.experiment.robot`,
  :mod:`~rtdic.experiments.experiment.world` (trajectory, environment),
  :mod:`~rtdic.experiments.experiment.plant`,
  :mod:`~rtdic.experiments.experiment.controllers` (with
  :mod:`~rtdic.experiments.experiment.nullspace`),
  :mod:`~rtdic.experiments.experiment.safety`, :mod:`~rtdic.experiments.experiment.uncertainty`;
* :mod:`~rtdic.experiments.experiment.warmup`: the controllers' kernels compiled in a second
  process while a run compiles its loop.
"""

from rtdic.experiments.experiment.build import (
    Experiment,
    build_experiment,
    load_experiment,
    path_states,
)

__all__ = ["Experiment", "build_experiment", "load_experiment", "path_states"]
