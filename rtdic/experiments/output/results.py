"""Results of an experiment and the run folder (contract).

Layout::

DIR/summary.json        experiment name, resolved config, per-controller metrics, notes
DIR/NAME/log.npz        t, q, v, tau, x, x_d, e, e_dot, eta, F_e, s (+ more), time on axis 0
DIR/*.png               figures (rtdic.experiments.plots)
"""

from __future__ import annotations

import json
import os
import zipfile
import zlib
from collections.abc import Sequence
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from rtdic.errors import RtdicError, shown
from rtdic.experiments.output.runfolder import (
    SAFE_NAME,
    prepare_output,
    replace_file,
    write_atomically,
)
from rtdic.experiments.output.summary import ControllerSummary, RunSummary
from rtdic.experiments.plots import predicted_force, save_figures
from rtdic.sim.environment import environment_params
from rtdic.sim.loop import RunLog

if TYPE_CHECKING:
    from rtdic.experiments.experiment import Experiment


class Results:
    """Logs of every controller of one experiment.

    Args:
        experiment: the experiment that produced them.
        logs: one :class:`~rtdic.sim.loop.RunLog` per controller.
    """

    def __init__(self, experiment: Experiment, logs: dict[str, RunLog],
                 not_run: Sequence[str] = ()):
        self.experiment = experiment
        self.logs = logs
        #: Controllers that an interrupted run never started (``[]`` for a complete run).
        self.not_run = list(not_run)
        #: Set when a signal struck after every simulation had finished (while or before
        #: saving): the folder is then written without figures and says so.
        self.interrupted_saving = False

    @property
    def interrupted(self) -> bool:
        """Whether Ctrl-C stopped the run (a log is partial, or controllers never ran)."""
        return bool(self.not_run) or any(log.info.get("interrupted") for log in self.logs.values())

    def __getitem__(self, name: str) -> RunLog:
        return self.logs[name]

    def __iter__(self):  # noqa: D105
        return iter(self.logs)

    def run_summary(self, tde_check: dict[str, Any] | None = None) -> RunSummary:
        """The typed summary of the run (:class:`~rtdic.experiments.output.summary.RunSummary`)."""
        exp = self.experiment
        task, robot = exp.robot.task, exp.robot
        src = robot.source
        return RunSummary(
            experiment=exp.name,
            config=exp.resolved,
            controllers={
                name: ControllerSummary.from_log(log, exp.steady_from, task.n_position,
                                                 exp.controller_info.get(name, {}),
                                                 self._predicted_force(log))
                for name, log in self.logs.items()
            },
            notes=list(exp.notes),
            task_axes=list(task.names),
            n_position=task.n_position,
            steady_from=exp.steady_from,
            robot={
                "name": robot.name,
                "ee_frame": robot.ee_frame,
                "task": task.spec(),
                "nq": robot.nq,
                "nv": robot.nv,
                "urdf": src.path if src else None,
                "example": src.example if src else None,
                "package_dirs": src.package_dirs if src else [],
                "locked_joints": list(src.locked_joints) if src else [],
                "gravity": robot.model.gravity.linear.tolist(),
                "q_reference": None if src is None or src.q_reference is None
                else src.q_reference.tolist(),
            },
            q0=exp.q0.tolist(),
            v0=exp.v0.tolist(),
            tde_condition=tde_check,
            plant={"joint_friction": exp.plant.friction.as_dict()},
            interrupted={
                "partial": [n for n, log in self.logs.items() if log.info.get("interrupted")],
                "not_run": self.not_run,
                "while": "saving" if self.interrupted_saving else "simulating",
            } if self.interrupted or self.interrupted_saving else None,
        )

    def _predicted_force(self, log: RunLog) -> list[float | None] | None:
        """Mean wall force on the ideal impedance response over the window, per position axis.

        In N; ``None`` without a wall (nothing to predict).
        """
        exp = self.experiment
        env = exp.plant.environment
        x_ideal, x_e = log.arrays.get("x_ideal"), log.arrays.get("x_e")
        if getattr(env, "location", None) is None or x_ideal is None or x_e is None:
            return None
        contact = environment_params(env, exp.robot.task)
        t = log.arrays["t"]
        p = int(contact.axes.shape[0])
        if x_e.ndim != 2 or x_e.shape[1] < p:
            return None
        window = t >= exp.steady_from
        if not window.any():
            return [None] * p
        force = predicted_force(contact, t, x_ideal, x_e)
        return np.mean(force[window[:len(force)]], axis=0).tolist()

    def summary(self, tde_check: dict[str, Any] | None = None) -> dict[str, Any]:
        """The ``summary.json`` document (:meth:`run_summary` serialised)."""
        return self.run_summary(tde_check).to_json()

    def save(
        self, out_dir: str | os.PathLike[str], *, figures: bool = True,
        tde_check: dict[str, Any] | None = None, replace: bool = False,
    ) -> Path:
        """Write the run folder atomically (:mod:`rtdic.experiments.output.runfolder`); its path.

        A folder holding an earlier run is replaced whole; a folder of other files is refused,
        and so is a run folder of controllers this one does not have (their logs would go),
        unless ``replace`` (or the run was interrupted: what it computed is kept, as it says).
        """
        prepare_output(out_dir, list(self.logs),
                       replace=replace or self.interrupted or self.interrupted_saving)
        summary = self.summary(tde_check)

        def write(folder: Path) -> None:
            for name, log in self.logs.items():
                (folder / name).mkdir()
                replace_file(folder / name / "log.npz", partial(_savez, arrays=log.arrays))
            if figures:
                exp = self.experiment
                env = exp.plant.environment
                has_wall = getattr(env, "location", None) is not None
                save_figures(
                    self.logs, folder, axis_names=summary["task_axes"],
                    n_position=summary["n_position"], steady_from=exp.steady_from,
                    has_wall=has_wall, title=exp.name,
                    controller_types={n: i.get("type", "") for n, i in
                                      exp.controller_info.items()},
                    contact=environment_params(env, exp.robot.task) if has_wall else None,
                )
            replace_file(folder / "summary.json",  # last: its presence means complete
                         lambda f: f.write_text(json.dumps(summary, indent=2) + "\n"))

        return write_atomically(Path(out_dir), write)


def _savez(path: Path, arrays: dict[str, np.ndarray]) -> None:
    with open(path, "wb") as f:
        np.savez_compressed(f, **arrays)  # type: ignore[arg-type]


@dataclass(frozen=True)
class RunFolder:
    """A run folder read back.

    Attributes:
        path: the folder.
        summary: ``summary.json``.
        logs: arrays of each controller's ``log.npz``.
    """

    path: Path
    summary: dict[str, Any]
    logs: dict[str, dict[str, np.ndarray]]


def load_run(path: str | os.PathLike[str]) -> RunFolder:
    """Read a run folder written by :meth:`Results.save`.

    Raises:
        RtdicError: when the folder or its files are missing.
    """
    p = Path(path)
    sfile = p / "summary.json"
    if not sfile.is_file():
        raise RtdicError(f"{p} is not a run folder (no summary.json)")
    try:
        summary = json.loads(sfile.read_text())
    except (OSError, ValueError, RecursionError) as e:
        raise RtdicError(f"{sfile} cannot be read: {shown(str(e))}") from None
    controllers = summary.get("controllers") if isinstance(summary, dict) else None
    if not isinstance(controllers, dict) or not all(
            isinstance(n, str) and SAFE_NAME.fullmatch(n) for n in controllers):
        raise RtdicError(f"{sfile} is not a run summary (no mapping 'controllers' of safe "
                         "controller names)")
    logs = {}
    for name in controllers:
        f = p / name / "log.npz"
        if not f.is_file():
            raise RtdicError(f"{p} is an incomplete run folder: {f} is missing")
        try:
            with open(f, "rb") as fh, np.load(fh, allow_pickle=False) as data:
                logs[name] = {k: data[k] for k in data.files}
        except (OSError, ValueError, EOFError, zipfile.BadZipFile, zlib.error) as e:
            raise RtdicError(f"{p} is an incomplete run folder: {f} is damaged "
                             f"({shown(str(e))})") from None
        bad = [k for k, a in logs[name].items() if not isinstance(a, np.ndarray)]
        if bad:
            raise RtdicError(f"{p} is an incomplete run folder: {f} is damaged (member "
                             f"{shown(bad[0])} is not an array)")
    return RunFolder(p, summary, logs)
