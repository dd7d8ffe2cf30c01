"""Simulation: trajectory, environment, plant engines, ideal impedance response, closed loop.

* :mod:`~rtdic.sim.trajectory` — references ``x_d(t)``;
* :mod:`~rtdic.sim.environment`, :mod:`~rtdic.sim.contact` — walls and disturbances;
* :mod:`~rtdic.sim.plant` — :class:`Plant` and its engine (compiled chain ABA or Pinocchio);
* :mod:`~rtdic.sim.engine`, :mod:`~rtdic.sim.dynamics` — the engine interface, both engines;
* :mod:`~rtdic.sim.interval`, :mod:`~rtdic.sim.ideal` — one control interval, the ideal
  response (one source, compiled or plain);
* :mod:`~rtdic.sim.loop` — :func:`simulate` and :class:`RunLog`;
* :mod:`~rtdic.sim.metrics` — the summary metrics of a run.

The simulator never imports the experiments (I/O) layer.
"""

from rtdic.sim.environment import Disturbance, Environment, NoContact, PlaneWall, SpringWall
from rtdic.sim.loop import LOG_FIELDS, REDUNDANT_LOG_FIELDS, RunLog, advance, simulate
from rtdic.sim.plant import INTEGRATORS, Plant, PlantSettings
from rtdic.sim.trajectory import Constant, Cosine, TaskTrajectory

__all__ = ["INTEGRATORS", "LOG_FIELDS", "REDUNDANT_LOG_FIELDS", "Constant", "Cosine",
           "Disturbance", "Environment", "NoContact", "Plant", "PlantSettings", "PlaneWall",
           "RunLog", "SpringWall", "TaskTrajectory", "advance", "simulate"]
