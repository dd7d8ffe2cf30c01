"""The typed summary of a run, which serialises to the run folder's ``summary.json`` (contract).

:class:`RunSummary` holds the experiment's facts and one :class:`ControllerSummary` per
controller; :meth:`RunSummary.to_json` gives the document that ``summary.json`` holds
(:data:`CONTRACT_KEYS`, which other tools rely on, plus the extra metrics, the controller's resolved
parameters and which backend ran, and why).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from rtdic.sim.loop import RunLog
from rtdic.sim.metrics import summarize

#: The per-controller keys of the contract, in their order in ``summary.json``.
CONTRACT_KEYS = ("rms_eta", "rms_e", "max_abs_e", "mean_F_e", "max_abs_tau", "diverged")


def to_json(value: Any) -> Any:
    """Plain JSON types: arrays to lists, NaN/inf to ``None``, paths to strings."""
    if isinstance(value, dict):
        return {str(k): to_json(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [to_json(v) for v in value]
    if isinstance(value, np.ndarray):
        return to_json(value.tolist())
    if isinstance(value, np.generic):
        return to_json(value.item())
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, os.PathLike):
        return str(value)
    return value


@dataclass(frozen=True)
class ControllerSummary:
    """One controller's metrics over the window ``t ≥ steady_from``.

    Attributes:
        rms_eta: rms impedance error per task axis [m/s² | rad/s²] (``None`` for an empty window).
        rms_e: rms task error per axis [m | rad].
        max_abs_e: largest absolute task error per axis [m | rad].
        mean_F_e: mean interaction force per axis [N | N·m].
        max_abs_tau: largest absolute torque per joint [N·m].
        diverged: whether the run stopped early.
        backend: which backend ran the controller and the plant, and why.
        controller: the controller's resolved parameters and discrete-time choices.
        extra: every other metric (``rms_x_minus_ideal``, ``reason``, ``samples``, ...).
    """

    rms_eta: list[float | None]
    rms_e: list[float | None]
    max_abs_e: list[float | None]
    mean_F_e: list[float | None]
    max_abs_tau: list[float | None]
    diverged: bool
    backend: dict[str, dict[str, str]] = field(default_factory=dict)
    controller: dict[str, Any] = field(default_factory=dict)
    extra: dict[str, Any] = field(default_factory=dict)

    @classmethod
    def from_log(cls, log: RunLog, steady_from: float, n_position: int,
                 controller: dict[str, Any], predicted_F_e: list[float | None] | None = None,
                 ) -> ControllerSummary:
        """The summary of one run log (metrics of :func:`rtdic.sim.metrics.summarize`).

        ``predicted_F_e``: the mean force the target impedance predicts against the wall over
        the window, per position axis [N] (``mean_F_e_predicted``; absent without a wall).
        """
        metrics = summarize(log, steady_from, n_position)
        if predicted_F_e is not None:
            metrics["mean_F_e_predicted"] = predicted_F_e
        backend = metrics.pop("backend", {})
        contract = {k: metrics.pop(k) for k in CONTRACT_KEYS}
        return cls(**contract, backend=backend, controller=controller, extra=metrics)

    def to_json(self) -> dict[str, Any]:
        """The controller's entry of ``summary.json``."""
        doc = {k: getattr(self, k) for k in CONTRACT_KEYS}
        doc.update(self.extra)
        doc["backend"] = self.backend
        doc["controller"] = self.controller
        return to_json(doc)


@dataclass(frozen=True)
class RunSummary:
    """Everything ``summary.json`` records of one run.

    Attributes:
        experiment: the experiment's name.
        config: the resolved configuration (every default explicit).
        controllers: one :class:`ControllerSummary` per controller, in file order.
        notes: facts a user must know (gain mismatches, Ω violations).
        task_axes: names of the task coordinates.
        n_position: how many of them are positions.
        steady_from: start of the metrics window [s].
        robot: the robot's description (name, frame, task, URDF, gravity, ...).
        q0: initial configuration.
        v0: initial velocity.
        tde_condition: ``Ω``/``ρ`` of every TDE controller, when checked.
        interrupted: for a run stopped by Ctrl-C: the controllers whose log is partial and
            those never run, and ``while`` it was stopped (``simulating``, or ``saving``: every
            simulation had finished, the folder has no figures); ``None`` for a complete run.
        plant: what the plant modelled beyond the URDF's inertias (``joint_friction``: the
            damping and Coulomb friction per joint, applied or ignored; see
            :meth:`rtdic.sim.plant.JointFriction.as_dict`).
    """

    experiment: str
    config: dict[str, Any]
    controllers: dict[str, ControllerSummary]
    notes: list[str]
    task_axes: list[str]
    n_position: int
    steady_from: float
    robot: dict[str, Any]
    q0: list[float]
    v0: list[float]
    tde_condition: dict[str, Any] | None = None
    interrupted: dict[str, Any] | None = None
    plant: dict[str, Any] | None = None

    def to_json(self) -> dict[str, Any]:
        """The ``summary.json`` document."""
        doc: dict[str, Any] = {
            "experiment": self.experiment,
            "config": self.config,
            "controllers": {n: c.to_json() for n, c in self.controllers.items()},
            "notes": self.notes,
            "task_axes": self.task_axes,
            "n_position": self.n_position,
            "steady_from": self.steady_from,
            "robot": self.robot,
            "q0": self.q0,
            "v0": self.v0,
        }
        if self.tde_condition is not None:
            doc["tde_condition"] = self.tde_condition
        if self.plant is not None:
            doc["plant"] = self.plant
        if self.interrupted is not None:
            doc["interrupted"] = self.interrupted
        return to_json(doc)
