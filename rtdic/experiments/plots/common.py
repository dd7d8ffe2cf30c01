"""What every figure shares: the runs prepared for plotting, robust ranges, axes, legends.

A diverging run would flatten the other curves, so ranges are set from the runs that did not
diverge (:func:`limits`); curves outside the range are clipped and the axes' title says so.
Legends go outside the data, below the axes (:func:`figure_legend`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, NamedTuple

import numpy as np
from matplotlib.artist import Artist
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from rtdic.experiments.plots.style import ControllerStyle, controller_styles
from rtdic.sim.loop import RunLog

EMPTY = np.zeros(0)
CLIP_NOTE = "clipped: some values outside the shown range"
Limits = tuple[float, float]
#: The dashed black line of a prediction (ideal impedance response) in every figure.
PREDICTION: dict[str, Any] = {"color": "k", "ls": "--", "lw": 1.0}


class Run(NamedTuple):
    """One controller's log, prepared for plotting."""

    label: str
    style: ControllerStyle
    t: np.ndarray
    arrays: Mapping[str, np.ndarray]
    trusted: bool

    @property
    def line(self) -> dict[str, Any]:
        """Keyword arguments of ``Axes.plot`` for this run's curves."""
        return {"color": self.style.color, "ls": self.style.linestyle, "lw": 1.2,
                "label": self.label}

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
            return EMPTY, EMPTY
        return self.t[: a.shape[0]], a[:, col]


def prepare(logs: Mapping[str, RunLog], types: Mapping[str, str] | None = None) -> list[Run]:
    """Style, label and time vector of every log; a diverged run is marked in its label.

    Args:
        logs: run logs by controller name.
        types: controller ``type`` by name (:mod:`rtdic.experiments.plots.style`); a missing one
            gets a colour of its own.
    """
    styles = controller_styles({name: (types or {}).get(name) for name in logs})
    runs = []
    for name, log in logs.items():
        t = np.asarray(log.arrays.get("t", EMPTY), dtype=float).reshape(-1)
        style = styles[name]
        label = f"{style.label} (diverged)" if log.diverged else style.label
        runs.append(Run(label, style, t, log.arrays, not log.diverged))
    return runs


def unit(col: int, n_position: int, position: str, rotation: str) -> str:
    """The unit of task axis ``col``: position axes come first."""
    return position if col < n_position else rotation


def new_figure(width: float, height: float) -> Figure:
    """A figure on its own Agg canvas (no pyplot state), laid out by constrained layout."""
    fig = Figure(figsize=(width, height), layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def grid(rows: int, width: float = 8.0) -> tuple[Figure, list[Axes]]:
    """A figure with ``rows`` stacked axes sharing the time axis."""
    rows = max(rows, 1)
    fig = new_figure(width, 1.6 + 1.9 * rows)
    axes = fig.subplots(rows, 1, sharex=True, squeeze=False)[:, 0]
    for ax in axes:
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel("time [s]")
    return fig, list(axes)


def no_data(ax: Axes, what: str = "no data") -> None:
    """Mark an axes that has nothing to show."""
    ax.text(0.5, 0.5, what, transform=ax.transAxes, ha="center", va="center", color="0.4")


def limits(
    series: Sequence[tuple[np.ndarray, np.ndarray, bool]], t_from: float, pct: tuple[float, float]
) -> Limits | None:
    """Padded range of ``(t, y, trusted)`` series; ``None`` if nothing is finite.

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


def draw(ax: Axes, series: Sequence[tuple[Run, np.ndarray, np.ndarray]], lim: Limits,
         note: bool = True) -> bool:
    """Draw the curves inside the range ``lim``; whether some are clipped.

    ``note``: say so in the axes' title.
    """
    lo, hi = lim
    far = 100.0 * (hi - lo)
    clipped = False
    for run, t, y in series:
        clipped |= bool(np.any((y < lo) | (y > hi)))  # NaN compares False
        # Bounded values keep the renderer away from overflow; the curve still leaves the axes.
        ax.plot(t, np.clip(y, lo - far, hi + far), **run.line)
    ax.set_ylim(lo, hi)
    if clipped and note:
        note_clipped(ax)
    return clipped


def note_clipped(ax: Axes) -> None:
    """Say in the axes' title that some curves leave the shown range."""
    ax.set_title(CLIP_NOTE, fontsize="small", loc="right", color="0.35")


def longest_run(runs: Sequence[Run], key: str) -> Run | None:
    """The run whose array ``key`` has the most finite rows (``None``: no run has one)."""
    best, count = None, 0
    for run in runs:
        a = run.matrix(key)
        n = int(np.isfinite(a).all(axis=1).sum()) if a.size else 0
        if n > count:
            best, count = run, n
    return best


def longest(runs: Sequence[Run], key: str) -> tuple[np.ndarray, np.ndarray] | None:
    """Time and array ``key`` of the run with the most finite rows (shared signals)."""
    run = longest_run(runs, key)
    if run is None:
        return None
    a = run.matrix(key)
    return run.t[: a.shape[0]], a


def shade(fig: Figure, steady_from: float | None, t_end: float | None) -> None:
    """Shade the metrics window ``[steady_from, t_end]`` of every time axes of ``fig``.

    An axes is a time axes when its x label starts with ``time``.
    """
    if steady_from is None or t_end is None or not steady_from < t_end:
        return
    labelled = False
    for ax in fig.axes:
        if not ax.get_xlabel().startswith("time") and not _shares_time(ax):
            continue
        label = None if labelled else "metrics window"
        labelled = True
        ax.axvspan(steady_from, t_end, color="0.85", alpha=0.5, lw=0, zorder=0, label=label)


def _shares_time(ax: Axes) -> bool:
    """Whether ``ax`` shares its x axis with an axes labelled ``time``."""
    return any(o.get_xlabel().startswith("time") for o in ax.get_shared_x_axes().get_siblings(ax))


def figure_legend(fig: Figure, ncol: int = 3) -> None:
    """One legend of every labelled artist of ``fig``, below its axes (never over the data)."""
    seen: dict[str, Artist] = {}
    for ax in fig.axes:
        for handle, label in zip(*ax.get_legend_handles_labels(), strict=True):
            seen.setdefault(label, handle)
    if seen:
        fig.legend(list(seen.values()), list(seen), loc="outside lower center",
                   ncol=min(ncol, len(seen)), fontsize="small", frameon=False)
