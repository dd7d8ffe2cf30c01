"""Experiments and their I/O: strict YAML configs, experiments, run folders, plots, sweeps."""

from rtdic.experiments.experiment import Experiment, load_experiment
from rtdic.experiments.results import Results, RunFolder, load_run

__all__ = ["Experiment", "Results", "RunFolder", "load_experiment", "load_run"]
