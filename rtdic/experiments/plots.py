"""Figures of closed-loop runs: impedance error, tracking, path, force, torques (PNG files).

Every figure is a :class:`matplotlib.figure.Figure` drawn on its own Agg canvas, so nothing
touches pyplot's global state and the module runs headless. A controller keeps its colour in
every figure (the order of the ``logs`` mapping).

A diverging run would flatten the other curves, so the y-range of the time plots is set from
the runs that did not diverge (robust percentiles for ``η``, whose start-up spike before
:data:`TRANSIENT` is ignored too); curves outside the range are clipped and the subplot title
says so.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, NamedTuple

import matplotlib
import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from rtdic.sim.loop import RunLog

#: Resolution of the PNG files [dots per inch].
DPI = 120
#: Start-up time excluded from the robust ``η`` range [s] (the TDE start-up spike).
TRANSIENT = 0.2
#: Most joints drawn in ``torques.png``.
MAX_JOINTS = 7

_EMPTY = np.zeros(0)
_CLIP_NOTE = "clipped: some values outside the shown range"
_Limits = tuple[float, float]


class _Run(NamedTuple):
    """One controller's log, prepared for plotting."""

    label: str
    color: tuple[float, float, float, float]
    t: np.ndarray
    arrays: Mapping[str, np.ndarray]
    trusted: bool

    def matrix(self, key: str) -> np.ndarray:
        """Array ``key`` as a float ``(N, k)`` matrix cut to the length of ``t`` (or empty)."""
        a = self.arrays.get(key)
        if a is None:
            return np.zeros((0, 0))
        a = np.asarray(a, dtype=float)
        if a.ndim == 1:
            a = a[:, None]
        if a.ndim != 2:
            return np.zeros((0, 0))
        return a[: min(len(self.t), a.shape[0])]

    def column(self, key: str, col: int) -> tuple[np.ndarray, np.ndarray]:
        """Time and column ``col`` of array ``key`` (both empty when missing)."""
        a = self.matrix(key)
        if col >= a.shape[1]:
            return _EMPTY, _EMPTY
        return self.t[: a.shape[0]], a[:, col]


def save_figures(
    logs: Mapping[str, RunLog],
    out_dir: Path,
    *,
    axis_names: Sequence[str],
    n_position: int,
    steady_from: float | None = None,
    has_wall: bool = True,
    title: str = "",
) -> list[Path]:
    """Write the PNG figures of a set of runs of the same scenario.

    Files written in ``out_dir`` (created if needed): ``impedance_error.png`` (``η`` per task
    axis, eq. 11), ``position_error.png`` (``e`` per axis and the ideal-impedance error),
    ``trajectory.png`` (path in the plane of the first two position axes, or versus time for
    a single one), ``force.png`` (``F_e`` per position axis), ``torques.png`` (up to
    :data:`MAX_JOINTS` joints) and ``ideal_deviation.png`` (``‖x − x_ideal‖``, log scale).

    Args:
        logs: run logs keyed by controller name (legend labels, colour order).
        out_dir: directory of the PNG files.
        axis_names: names of the task axes, e.g. ``("x", "y")`` or ``("x", …, "rz")``.
        n_position: how many leading task axes are positions [m]; the others are angles [rad].
        steady_from: start of the metrics window [s], shaded in the time plots; ``None``: none.
        has_wall: whether to draw the wall location ``x_e`` in the trajectory figure.
        title: prefix of every figure title (e.g. the scenario name).

    Returns:
        The paths of the written files, in the order above.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    names = [str(n) for n in axis_names]
    runs = _prepare(logs)
    figures = {
        "impedance_error": _impedance_error(runs, names, n_position),
        "position_error": _position_error(runs, names, n_position),
        "trajectory": _trajectory(runs, names, n_position, has_wall),
        "force": _force(runs, names, n_position),
        "torques": _torques(runs),
        "ideal_deviation": _ideal_deviation(runs, n_position),
    }
    t_end = max((float(r.t[-1]) for r in runs if r.t.size and np.isfinite(r.t[-1])), default=None)
    paths = []
    for stem, fig in figures.items():
        if stem != "trajectory" or n_position < 2:
            _shade(fig, steady_from, t_end)
        if fig.axes:
            _legend(fig.axes[0])
        heading = stem.replace("_", " ")
        fig.suptitle(f"{title} — {heading}" if title else heading)
        path = out_dir / f"{stem}.png"
        fig.savefig(path, dpi=DPI)
        paths.append(path)
    return paths


def _prepare(logs: Mapping[str, RunLog]) -> list[_Run]:
    """Colour, label and time vector of every log; a diverged run is marked in its label."""
    cmap = matplotlib.colormaps["tab10"]
    runs = []
    for i, (name, log) in enumerate(logs.items()):
        t = np.asarray(log.arrays.get("t", _EMPTY), dtype=float).reshape(-1)
        label = f"{name} (diverged)" if log.diverged else str(name)
        runs.append(_Run(label, cmap(i % cmap.N), t, log.arrays, not log.diverged))
    return runs


def _unit(col: int, n_position: int, position: str, rotation: str) -> str:
    """The unit of task axis ``col``: position axes come first."""
    return position if col < n_position else rotation


def _grid(rows: int, width: float = 8.0) -> tuple[Figure, list[Axes]]:
    """A figure on an Agg canvas with ``rows`` stacked axes sharing the time axis."""
    rows = max(rows, 1)
    fig = Figure(figsize=(width, 1.2 + 1.9 * rows), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(rows, 1, sharex=True, squeeze=False)[:, 0]
    for ax in axes:
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel("time [s]")
    return fig, list(axes)


def _no_data(ax: Axes, what: str = "no data") -> None:
    """Mark an axes that has nothing to show."""
    ax.text(0.5, 0.5, what, transform=ax.transAxes, ha="center", va="center", color="0.4")


def _limits(
    series: Sequence[tuple[np.ndarray, np.ndarray, bool]], t_from: float, pct: tuple[float, float]
) -> _Limits | None:
    """Padded y-range of ``(t, y, trusted)`` series; ``None`` if nothing is finite.

    The range is the union of the per-series percentiles ``pct`` of the samples at
    ``t >= t_from`` (all samples if none is that late) of the trusted series (finite and not
    diverged), or of every series if no trusted one has data.
    """
    trusted = [s for s in series if s[2] and np.isfinite(s[1]).all()]
    for group in (trusted, series):
        lows, highs = [], []
        for t, y, _ in group:
            finite = np.isfinite(y)
            keep = finite & (t >= t_from)
            keep = keep if keep.any() else finite
            if keep.any():
                lo, hi = np.percentile(y[keep], pct)
                lows.append(float(lo))
                highs.append(float(hi))
        if lows:
            lo, hi = min(lows), max(highs)
            span = hi - lo
            pad = 0.08 * span if span > 0 else (0.1 * abs(hi) or 1.0)
            return lo - pad, hi + pad
    return None


def _draw(ax: Axes, series: Sequence[tuple[_Run, np.ndarray, np.ndarray]], lim: _Limits) -> None:
    """Draw the curves inside the range ``lim``; note in the title if some are clipped."""
    lo, hi = lim
    far = 100.0 * (hi - lo)
    clipped = False
    for run, t, y in series:
        clipped |= bool(np.any((y < lo) | (y > hi)))  # NaN compares False
        # Bounded values keep the renderer away from overflow; the curve still leaves the axes.
        ax.plot(t, np.clip(y, lo - far, hi + far), color=run.color, lw=1.2, label=run.label)
    ax.set_ylim(lo, hi)
    if clipped:
        ax.set_title(_CLIP_NOTE, fontsize="small", loc="right", color="0.35")


def _time_columns(
    axes: Sequence[Axes],
    runs: Sequence[_Run],
    key: str,
    ylabels: Sequence[str],
    *,
    t_from: float = 0.0,
    pct: tuple[float, float] = (0.0, 100.0),
) -> None:
    """Column ``i`` of ``key`` versus time in ``axes[i]``, one curve per run."""
    for col, (ax, ylabel) in enumerate(zip(axes, ylabels, strict=False)):
        ax.set_ylabel(ylabel)
        series = [(run, *run.column(key, col)) for run in runs]
        series = [s for s in series if s[1].size]
        lim = _limits([(t, y, run.trusted) for run, t, y in series], t_from, pct)
        if lim is None:
            _no_data(ax)
            continue
        _draw(ax, series, lim)


def _impedance_error(runs: Sequence[_Run], names: Sequence[str], n_position: int) -> Figure:
    """``η`` per task axis (the paper's Fig. 1a–b)."""
    fig, axes = _grid(len(names))
    labels = [f"η_{n} [{_unit(i, n_position, 'm/s²', 'rad/s²')}]" for i, n in enumerate(names)]
    _time_columns(axes, runs, "eta", labels, t_from=TRANSIENT, pct=(1.0, 99.0))
    return fig


def _position_error(runs: Sequence[_Run], names: Sequence[str], n_position: int) -> Figure:
    """``e`` per task axis, with the error of the ideal target impedance (dashed black)."""
    fig, axes = _grid(len(names))
    labels = [f"e_{n} [{_unit(i, n_position, 'm', 'rad')}]" for i, n in enumerate(names)]
    _time_columns(axes, runs, "e", labels)
    ideal = _longest(runs, "e_ideal")
    if ideal is not None:
        t, e_ideal = ideal
        for col, ax in enumerate(axes[: e_ideal.shape[1]]):
            ax.plot(t, e_ideal[:, col], "k--", lw=1.0, label="ideal impedance")
    return fig


def _longest(runs: Sequence[_Run], key: str) -> tuple[np.ndarray, np.ndarray] | None:
    """Time and array ``key`` of the run with the most finite rows (shared signals)."""
    best, count = None, 0
    for run in runs:
        a = run.matrix(key)
        n = int(np.isfinite(a).all(axis=1).sum()) if a.size else 0
        if n > count:
            best, count = (run.t[: a.shape[0]], a), n
    return best


def _trajectory(
    runs: Sequence[_Run], names: Sequence[str], n_position: int, has_wall: bool
) -> Figure:
    """Reference, wall and executed path: in the plane of two position axes, or versus time."""
    reference = _longest(runs, "x_d")
    wall = _longest(runs, "x_e") if has_wall else None
    guides: list[tuple[str, tuple[np.ndarray, np.ndarray] | None, dict[str, Any]]] = [
        (label, data, style)
        for label, data, style in (
            ("reference x_d", reference, {"color": "k", "ls": "--", "lw": 1.0}),
            ("wall x_e", wall, {"color": "0.5", "lw": 3.0, "alpha": 0.6}),
        )
        if data is not None and data[1].shape[1] >= min(max(n_position, 1), 2)
    ]
    if n_position < 2:
        return _trajectory_in_time(runs, names, n_position, guides)
    fig = Figure(figsize=(7.0, 6.5), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    ax.grid(True, alpha=0.3)
    ax.set_xlabel(f"{names[0]} [m]")
    ax.set_ylabel(f"{names[1]} [m]")
    paths = [(label, data[1][:, :2], style, True) for label, data, style in guides if data]
    for run in runs:
        x = run.matrix("x")
        if x.shape[1] >= 2:
            paths.append((run.label, x[:, :2], {"color": run.color, "lw": 1.2}, run.trusted))
    lim_x, lim_y = (
        _limits([(np.zeros(len(p)), p[:, i], ok) for _, p, _, ok in paths], 0.0, (0.0, 100.0))
        for i in range(2)
    )
    if lim_x is None or lim_y is None:
        _no_data(ax)
        return fig
    lo, hi = np.array([lim_x[0], lim_y[0]]), np.array([lim_x[1], lim_y[1]])
    far = 100.0 * (hi - lo)
    clipped = False
    for label, p, style, _ in paths:
        clipped |= bool(np.any((p < lo) | (p > hi)))  # NaN compares False
        q = np.clip(p, lo - far, hi + far)
        ax.plot(q[:, 0], q[:, 1], label=label, **style)
    # Equal spans and a square box give the equal aspect without matplotlib moving the limits.
    half = 0.5 * float(np.max(hi - lo))
    centre = 0.5 * (lo + hi)
    ax.set_xlim(float(centre[0]) - half, float(centre[0]) + half)
    ax.set_ylim(float(centre[1]) - half, float(centre[1]) + half)
    ax.set_aspect("equal", adjustable="box")
    if clipped:
        ax.set_title(_CLIP_NOTE, fontsize="small", loc="right", color="0.35")
    return fig


def _trajectory_in_time(
    runs: Sequence[_Run],
    names: Sequence[str],
    n_position: int,
    guides: Sequence[tuple[str, tuple[np.ndarray, np.ndarray] | None, dict[str, Any]]],
) -> Figure:
    """The first task coordinate versus time (tasks with fewer than two position axes)."""
    fig, axes = _grid(1)
    ax = axes[0]
    ax.set_ylabel(f"{names[0] if names else 'x'} [{'m' if n_position == 1 else 'rad'}]")
    series = [(run, *run.column("x", 0)) for run in runs]
    series = [s for s in series if s[1].size]
    bounds = [(t, y, run.trusted) for run, t, y in series]
    bounds += [(data[0], data[1][:, 0], True) for _, data, _ in guides if data]
    lim = _limits(bounds, 0.0, (0.0, 100.0))
    if lim is None:
        _no_data(ax)
        return fig
    for label, data, style in guides:
        if data:
            ax.plot(data[0], data[1][:, 0], label=label, **style)
    _draw(ax, series, lim)
    return fig


def _force(runs: Sequence[_Run], names: Sequence[str], n_position: int) -> Figure:
    """Interaction force ``F_e`` per position axis."""
    fig, axes = _grid(n_position)
    if n_position < 1:
        axes[0].set_ylabel("F [N]")
        _no_data(axes[0], "no position axes")
        return fig
    _time_columns(axes, runs, "F_e", [f"F_{n} [N]" for n in names[:n_position]])
    return fig


def _torques(runs: Sequence[_Run]) -> Figure:
    """Joint torques, one subplot per joint (at most :data:`MAX_JOINTS`)."""
    nv = max((run.matrix("tau").shape[1] for run in runs), default=0)
    n = min(nv, MAX_JOINTS)
    fig, axes = _grid(n)
    if n < 1:
        axes[0].set_ylabel("τ [N·m]")
        _no_data(axes[0])
        return fig
    _time_columns(axes, runs, "tau", [f"τ_{j + 1} [N·m]" for j in range(n)])
    return fig


def _ideal_deviation(runs: Sequence[_Run], n_position: int) -> Figure:
    """``‖x − x_ideal‖`` over the position axes, log scale."""
    fig, axes = _grid(1)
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
        ax.plot(run.t[:n], dev, color=run.color, lw=1.2, label=run.label)
    if any_positive:
        ax.set_yscale("log")
    else:
        _no_data(ax)
    return fig


def _shade(fig: Figure, steady_from: float | None, t_end: float | None) -> None:
    """Shade the metrics window ``[steady_from, t_end]`` of every time axes."""
    if steady_from is None or t_end is None or not steady_from < t_end:
        return
    for i, ax in enumerate(fig.axes):
        label = "metrics window" if i == 0 else None
        ax.axvspan(steady_from, t_end, color="0.85", alpha=0.5, lw=0, zorder=0, label=label)


def _legend(ax: Axes) -> None:
    """A legend if the axes has labelled artists (an empty one would warn)."""
    handles, labels = ax.get_legend_handles_labels()
    if handles:
        ax.legend(handles, labels, fontsize="small", loc="upper right")
