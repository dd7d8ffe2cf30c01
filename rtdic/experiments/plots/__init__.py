"""Figures of closed-loop runs (PNG files): impedance error, tracking, path, force, torques.

Every figure is a :class:`matplotlib.figure.Figure` drawn on its own Agg canvas, so nothing
touches pyplot's global state and the package runs headless. A controller has the colour and
the name of its type in every figure (:mod:`~rtdic.experiments.plots.style`, shared with the
notebooks and the replays); the legend sits below the axes, outside the data; the metrics window is
shaded; rotational axes are in rad.

Modules:

* :mod:`~rtdic.experiments.plots.common`: runs prepared for plotting, robust ranges, legends.
* :mod:`~rtdic.experiments.plots.time_series`: signals versus time.
* :mod:`~rtdic.experiments.plots.path`: the path, the tracking error in the plane and the
  wall's penetration against its prediction.
* :mod:`~rtdic.experiments.plots.contact`: what the target impedance predicts in contact.
* :mod:`~rtdic.experiments.plots.timing`: the timing figure of a drive.
* :mod:`~rtdic.experiments.plots.study`: the figures of a study (heat maps, distributions).
* :mod:`~rtdic.experiments.plots.style`: one colour and one name per controller type.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from rtdic.experiments.plots import time_series, timing
from rtdic.experiments.plots.common import Run, figure_legend, longest_run, prepare, shade
from rtdic.experiments.plots.contact import predicted_force
from rtdic.experiments.plots.path import trajectory
from rtdic.sim.contact import NO_CONTACT, ContactParams
from rtdic.sim.loop import RunLog

__all__ = ["DPI", "FIGURES", "make_figures", "predicted_force", "save_figures"]

#: Resolution of the PNG files [dots per inch].
DPI = 120
#: Stems of the PNG files, in the order :func:`save_figures` writes them (the last only for
#: redundant arms).
FIGURES = ("impedance_error", "position_error", "trajectory", "force", "torques",
           "ideal_deviation", "nullspace_drift")


def save_figures(
    logs: Mapping[str, RunLog],
    out_dir: Path,
    *,
    axis_names: Sequence[str],
    n_position: int,
    steady_from: float | None = None,
    has_wall: bool = True,
    title: str = "",
    controller_types: Mapping[str, str] | None = None,
    contact: ContactParams | None = None,
) -> list[Path]:
    """Write the PNG figures of a set of runs of the same scenario.

    Files written in ``out_dir`` (created if needed): ``impedance_error.png`` (``η`` per task
    axis, eq. 11), ``position_error.png`` (``e`` per axis and the ideal-impedance error),
    ``trajectory.png`` (the path, the tracking error in the plane and, in contact, the wall's
    penetration against the ideal response's; :mod:`~rtdic.experiments.plots.path`),
    ``force.png`` (``F_e`` per position axis and the force predicted by the ideal impedance
    response), ``torques.png`` (up to :data:`~rtdic.experiments.plots.time_series.MAX_JOINTS`
    joints), ``ideal_deviation.png`` (``‖x − x_ideal‖``, log scale) and, when a log holds
    ``nullspace_drift`` (redundant arms), ``nullspace_drift.png``; when a log holds a drive's
    per-cycle timing (``rtdic drive``), ``timing.png``.

    Args:
        logs: run logs keyed by controller name (legend order).
        out_dir: directory of the PNG files.
        axis_names: names of the task axes, e.g. ``("x", "y")`` or ``("x", …, "rz")``.
        n_position: how many leading task axes are positions [m]; the others are angles [rad].
        steady_from: start of the metrics window [s], shaded in the time plots and the range
            of the zoomed panels; ``None``: none.
        has_wall: whether the run has a wall (its location ``x_e`` is drawn).
        title: prefix of every figure title (e.g. the scenario name).
        controller_types: the ``type`` of each controller by name, for its colour and name;
            a controller missing here gets a colour of its own and its name.
        contact: the run's contact model, for the predicted force and the wall's normals;
            ``None``: neither is drawn.

    Returns:
        The paths of the written files, in the order above.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    for stem, fig in make_figures(
            logs, axis_names=axis_names, n_position=n_position, steady_from=steady_from,
            has_wall=has_wall, title=title, controller_types=controller_types,
            contact=contact).items():
        path = out_dir / f"{stem}.png"
        fig.savefig(path, dpi=DPI)
        paths.append(path)
    return paths


def make_figures(
    logs: Mapping[str, RunLog],
    *,
    axis_names: Sequence[str],
    n_position: int,
    steady_from: float | None = None,
    has_wall: bool = True,
    title: str = "",
    controller_types: Mapping[str, str] | None = None,
    contact: ContactParams | None = None,
) -> dict[str, Figure]:
    """The figures that :func:`save_figures` writes, by file stem (same arguments)."""
    names = [str(n) for n in axis_names]
    runs = prepare(logs, controller_types)
    if contact is not None and (contact.kind == NO_CONTACT or not has_wall):
        contact = None
    figures = {
        "impedance_error": time_series.impedance_error(runs, names, n_position),
        "position_error": time_series.position_error(runs, names, n_position),
        "trajectory": trajectory(runs, names, n_position, contact, has_wall, steady_from),
        "force": time_series.force(runs, names, n_position, _predicted(runs, contact)),
        "torques": time_series.torques(runs),
        "ideal_deviation": time_series.ideal_deviation(runs, n_position),
    }
    if any(run.matrix("nullspace_drift").size for run in runs):
        figures["nullspace_drift"] = time_series.nullspace_drift(runs)
    if timing.has_timing(runs):  # a drive's log (rtdic drive)
        figures["timing"] = timing.timing(runs, timing.run_period(runs))
    t_end = max((float(r.t[-1]) for r in runs if r.t.size and np.isfinite(r.t[-1])), default=None)
    for stem, fig in figures.items():
        shade(fig, steady_from, t_end)
        figure_legend(fig)
        heading = stem.replace("_", " ")
        fig.suptitle(f"{title} — {heading}" if title else heading)
    return figures


def _predicted(runs: Sequence[Run],
               contact: ContactParams | None) -> tuple[np.ndarray, np.ndarray] | None:
    """Time and the force predicted on the position axes (``None`` without a wall or data)."""
    run = None if contact is None else longest_run(runs, "x_ideal")
    if contact is None or run is None:
        return None
    x_ideal, x_e = run.matrix("x_ideal"), run.matrix("x_e")
    if x_e.shape[1] < contact.axes.shape[0]:
        return None
    n = min(len(x_ideal), len(x_e))
    return run.t[:n], predicted_force(contact, run.t[:n], x_ideal[:n], x_e[:n])
