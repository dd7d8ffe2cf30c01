"""Experiments: YAML files turned into runs, their output, studies of many runs, figures.

Five rooms:

* :mod:`~rtdic.experiments.config`: the schema of experiment files and reading them strictly;
* :mod:`~rtdic.experiments.experiment`: an :class:`Experiment` built from a file;
* :mod:`~rtdic.experiments.output`: what a run writes (:class:`Results`, the run folder,
  ``summary.json``) and prints;
* :mod:`~rtdic.experiments.studies`: sweeps and Monte Carlo studies, on any executor;
* :mod:`~rtdic.experiments.plots`: the figures of runs and studies, and the controllers' styles.
"""

from rtdic.experiments.experiment import Experiment, load_experiment
from rtdic.experiments.output.results import Results, RunFolder, load_run

__all__ = ["Experiment", "Results", "RunFolder", "load_experiment", "load_run"]
