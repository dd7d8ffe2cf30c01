"""Figures of signals versus time: ``η``, ``e``, ``F_e``, torques, distance to the ideal, drift.

The y-range of each axes is set from the runs that did not diverge (robust percentiles for
``η``, whose start-up spike before :data:`TRANSIENT` is ignored too).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from rtdic.experiments.plots.common import (
    PREDICTION,
    Run,
    draw,
    grid,
    limits,
    longest,
    no_data,
    unit,
)

#: Start-up time excluded from the robust ``η`` range [s] (the TDE start-up spike).
TRANSIENT = 0.2
#: Most joints drawn in ``torques.png``.
MAX_JOINTS = 7
#: Ratio of the largest null-space drifts of two runs above which the drift is drawn on a log
#: scale.
LOG_SPREAD = 30.0
#: Legend of the predicted force in ``force.png``.
PREDICTED_FORCE = "predicted F_e (the wall on the ideal impedance response)"


def time_columns(
    axes: Sequence[Axes],
    runs: Sequence[Run],
    key: str,
    ylabels: Sequence[str],
    *,
    t_from: float = 0.0,
    pct: tuple[float, float] = (0.0, 100.0),
    extra: tuple[np.ndarray, np.ndarray] | None = None,
    extra_label: str = "ideal impedance",
) -> None:
    """Column ``i`` of ``key`` versus time in ``axes[i]``, one curve per run.

    ``extra`` (time, ``(N, k)`` values) is a prediction, drawn dashed black in each axes (legend
    ``extra_label``) and included in its range.
    """
    for col, (ax, ylabel) in enumerate(zip(axes, ylabels, strict=False)):
        ax.set_ylabel(ylabel)
        series = [(run, *run.column(key, col)) for run in runs]
        series = [s for s in series if s[1].size]
        bounds = [(t, y, run.trusted) for run, t, y in series]
        if extra is not None and col < extra[1].shape[1]:
            bounds.append((extra[0], extra[1][:, col], True))
        lim = limits(bounds, t_from, pct)
        if lim is None:
            no_data(ax)
            continue
        draw(ax, series, lim)
        if extra is not None and col < extra[1].shape[1]:
            ax.plot(extra[0], extra[1][:, col], label=extra_label, **PREDICTION)


def impedance_error(runs: Sequence[Run], names: Sequence[str], n_position: int) -> Figure:
    """``η`` per task axis (the paper's Fig. 1a–b)."""
    fig, axes = grid(len(names))
    labels = [f"η_{n} [{unit(i, n_position, 'm/s²', 'rad/s²')}]" for i, n in enumerate(names)]
    time_columns(axes, runs, "eta", labels, t_from=TRANSIENT, pct=(1.0, 99.0))
    return fig


def position_error(runs: Sequence[Run], names: Sequence[str], n_position: int) -> Figure:
    """``e`` per task axis, with the error of the ideal target impedance (dashed black)."""
    fig, axes = grid(len(names))
    labels = [f"e_{n} [{unit(i, n_position, 'm', 'rad')}]" for i, n in enumerate(names)]
    time_columns(axes, runs, "e", labels, extra=longest(runs, "e_ideal"))
    return fig


def force(runs: Sequence[Run], names: Sequence[str], n_position: int,
          predicted: tuple[np.ndarray, np.ndarray] | None) -> Figure:
    """Interaction force ``F_e`` per position axis and the force the impedance predicts.

    Axes on which every run's force and the prediction are zero throughout (those along a
    plane wall's surface) are named in the title instead of drawn.
    """
    def zero(col: int) -> bool:
        arrays = [run.column("F_e", col)[1] for run in runs]
        if predicted is not None and col < predicted[1].shape[1]:
            arrays.append(predicted[1][:, col])
        return all(not np.any(a) for a in arrays)  # NaN counts as non-zero

    shown = [i for i in range(n_position) if not zero(i)] or list(range(n_position))
    fig, axes = grid(len(shown))
    if n_position < 1:
        axes[0].set_ylabel("F [N]")
        no_data(axes[0], "no position axes")
        return fig
    extra = None if predicted is None else (predicted[0], predicted[1][:, shown])
    sub = [run._replace(arrays={**run.arrays, "F_e": run.matrix("F_e")[:, shown]})
           if run.matrix("F_e").shape[1] >= n_position else run for run in runs]
    time_columns(axes, sub, "F_e", [f"F_{names[i]} [N]" for i in shown], extra=extra,
                 extra_label=PREDICTED_FORCE)
    hidden = [names[i] for i in range(n_position) if i not in shown]
    if hidden:
        axes[0].set_title(f"F_{', F_'.join(hidden)}: zero throughout", fontsize="small",
                          loc="left", color="0.35")
    return fig


def torques(runs: Sequence[Run]) -> Figure:
    """Joint torques, one subplot per joint (at most :data:`MAX_JOINTS`)."""
    nv = max((run.matrix("tau").shape[1] for run in runs), default=0)
    n = min(nv, MAX_JOINTS)
    fig, axes = grid(n)
    if n < 1:
        axes[0].set_ylabel("τ [N·m]")
        no_data(axes[0])
        return fig
    time_columns(axes, runs, "tau", [f"τ_{j + 1} [N·m]" for j in range(n)])
    return fig


def ideal_deviation(runs: Sequence[Run], n_position: int) -> Figure:
    """``‖x − x_ideal‖`` over the position axes, log scale."""
    fig, axes = grid(1)
    ax = axes[0]
    ax.set_ylabel("‖x − x_ideal‖ [m]")
    any_positive = False
    for run in runs:
        x, x_ideal = run.matrix("x"), run.matrix("x_ideal")
        n = min(x.shape[0], x_ideal.shape[0])
        k = min(n_position, x.shape[1], x_ideal.shape[1])
        if n == 0 or k < 1:
            continue
        with np.errstate(over="ignore", invalid="ignore"):
            dev = np.linalg.norm(x[:n, :k] - x_ideal[:n, :k], axis=1)
        dev[~(np.isfinite(dev) & (dev > 0))] = np.nan
        any_positive |= bool(np.isfinite(dev).any())
        ax.plot(run.t[:n], dev, **run.line)
    if any_positive:
        ax.set_yscale("log")
    else:
        no_data(ax)
    return fig


def nullspace_drift(runs: Sequence[Run]) -> Figure:
    """The null-space drift ``‖(I − J⁺J)(q ⊖ q0)‖`` of a redundant arm, per controller [rad].

    Log scale when the runs' largest drifts are more than :data:`LOG_SPREAD` apart (a
    controller without a null-space term next to ones that hold the posture).
    """
    fig, axes = grid(1)
    ax = axes[0]
    drifting = [r for r in runs if r.matrix("nullspace_drift").size]
    peaks = [float(np.nanmax(np.abs(r.matrix("nullspace_drift")))) for r in drifting
             if np.isfinite(r.matrix("nullspace_drift")).any()]
    positive = [p for p in peaks if p > 0.0]
    if len(positive) >= 2 and max(positive) > LOG_SPREAD * min(positive):
        ax.set_ylabel("‖(I − J⁺J)(q − q0)‖ [rad]")
        for run in drifting:
            d = run.matrix("nullspace_drift")[:, 0].copy()
            d[~(np.isfinite(d) & (d > 0))] = np.nan
            ax.plot(run.t[: len(d)], d, **run.line)
        ax.set_yscale("log")
        return fig
    time_columns(axes, drifting, "nullspace_drift", ["‖(I − J⁺J)(q − q0)‖ [rad]"])
    return fig
