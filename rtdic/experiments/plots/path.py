"""``trajectory.png``: the path, the tracking error in the plane and the wall's penetration.

For two or more position axes the figure has

* the path in a plane of two position axes (the reference, the wall where it is a curve in that
  plane, every controller), for orientation;
* the tracking error ``x − x_d`` in the same plane, zoomed to the metrics window of the
  controllers, with the ideal impedance response's ``x_ideal − x_d`` (dashed): in contact the
  impedance *should* leave the reference, and this is by how much;
* in contact, the penetration of the wall along each of its normals versus time, against the
  penetration of the ideal response (dashed), zoomed the same way.

The plane is that of the first two position axes, or, for a plane wall, the two position axes
most nearly along its surface. The zoomed panels span every controller that tracks over the
metrics window; one that has lost the path (its rms distance from the ideal response exceeds
:data:`LOST_FRACTION` of the reference's extent) would hide the others' differences, so it is
left out of the zoom, and the axes say so. Their unit (m, mm or µm) follows the span shown.
With fewer than two position axes the first task coordinate is drawn versus time.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from rtdic.experiments.plots.common import (
    PREDICTION,
    Limits,
    Run,
    draw,
    grid,
    limits,
    longest,
    longest_run,
    new_figure,
    no_data,
    note_clipped,
)
from rtdic.experiments.plots.contact import WallNormal, wall_normals
from rtdic.sim.contact import PLANE_WALL, SPRING_WALL, ContactParams

#: A controller whose rms distance from the ideal response over the metrics window exceeds this
#: fraction of the reference's extent has lost the path: it is left out of the zoomed ranges.
LOST_FRACTION = 0.25
#: Smallest reference extent used by that rule [m] (a reference that holds still).
MIN_EXTENT_M = 0.01
_REFERENCE: dict[str, Any] = {"color": "k", "ls": ":", "lw": 1.4, "zorder": 4}
_WALL: dict[str, Any] = {"color": "0.5", "lw": 3.0, "alpha": 0.5}


def trajectory(runs: Sequence[Run], names: Sequence[str], n_position: int,
               contact: ContactParams | None, has_wall: bool,
               steady_from: float | None) -> Figure:
    """The ``trajectory.png`` figure (see the module's docstring)."""
    if n_position < 2:
        return _in_time(runs, names, n_position, has_wall)
    plane = _plane_axes(contact, n_position)
    normals = wall_normals(contact, list(names)) if has_wall else []
    t_from = 0.0 if steady_from is None else steady_from
    zoomed, left_out = _zoom_set(runs, n_position, t_from)
    fig = new_figure(11.0, 5.2 + 1.9 * len(normals))
    rows = fig.add_gridspec(1 + len(normals), 2, height_ratios=[2.6] + [1.0] * len(normals))
    ax_path, ax_err = fig.add_subplot(rows[0, 0]), fig.add_subplot(rows[0, 1])
    _path(ax_path, runs, names, plane, contact, has_wall)
    _plane_error(ax_err, runs, zoomed, left_out, names, plane, t_from)
    axes: list[Axes] = []
    for i, normal in enumerate(normals):
        axes.append(fig.add_subplot(rows[1 + i, :], sharex=axes[0] if axes else None))
        _penetration(axes[-1], runs, zoomed, left_out, normal, t_from, note=i == 0)
    for ax in axes[:-1]:
        ax.tick_params(labelbottom=False)
    if axes:
        axes[-1].set_xlabel("time [s]")
    return fig


def _plane_axes(contact: ContactParams | None, n_position: int) -> tuple[int, int]:
    """Two position axes: along a plane wall's surface when there is one, else the first two."""
    if contact is not None and contact.kind == PLANE_WALL and n_position >= 3:
        order = np.argsort(np.abs(np.asarray(contact.normal[:n_position])), kind="stable")
        a, b = sorted(int(i) for i in order[:2])
        return a, b
    return 0, 1


def _zoom_set(runs: Sequence[Run], n_position: int, t_from: float) -> tuple[list[Run], list[Run]]:
    """The runs that set the zoomed ranges, and those left out (see :data:`LOST_FRACTION`)."""
    reference = longest(runs, "x_d")
    extent = MIN_EXTENT_M
    if reference is not None and reference[1].shape[1] >= n_position:
        ref = reference[1][:, :n_position]
        ref = ref[np.isfinite(ref).all(axis=1)]
        if len(ref):
            extent = max(extent, float(np.max(ref.max(axis=0) - ref.min(axis=0))))
    zoomed: list[Run] = []
    left_out: list[Run] = []
    for run in runs:
        x, x_ideal = run.matrix("x"), run.matrix("x_ideal")
        n = min(len(x), len(x_ideal))
        k = min(n_position, x.shape[1], x_ideal.shape[1])
        if not run.trusted or n == 0 or k < 1:
            continue
        keep = run.t[:n] >= t_from
        keep = keep if keep.any() else np.ones(n, bool)
        with np.errstate(over="ignore", invalid="ignore"):
            d = np.sqrt(np.mean(np.sum((x[:n, :k] - x_ideal[:n, :k])[keep] ** 2, axis=1)))
        (zoomed if np.isfinite(d) and d <= LOST_FRACTION * extent else left_out).append(run)
    if not zoomed:
        return list(runs), []
    return zoomed, left_out


def _scale(lim: Sequence[Limits]) -> tuple[float, str]:
    """Factor and unit of lengths for ranges ``lim`` [m]: m, mm or µm by the largest span.

    A span below 2 % of the largest magnitude counts as that much, so that tick labels keep
    few digits.
    """
    span = max(max(hi - lo, 0.02 * max(abs(lo), abs(hi))) for lo, hi in lim)
    if span >= 0.05:
        return 1.0, "m"
    if span >= 5e-5:
        return 1e3, "mm"
    return 1e6, "µm"


def _member(run: Run, group: Sequence[Run]) -> bool:
    """Whether ``run`` is one of ``group`` (by identity: runs hold arrays)."""
    return any(run is other for other in group)


def _path(ax: Axes, runs: Sequence[Run], names: Sequence[str], plane: tuple[int, int],
          contact: ContactParams | None, has_wall: bool) -> None:
    """The path in the plane, with the reference and (where it is a curve there) the wall."""
    a, b = plane
    ax.set_title("path", fontsize="medium")
    ax.set_xlabel(f"{names[a]} [m]")
    ax.set_ylabel(f"{names[b]} [m]")
    ax.grid(True, alpha=0.3)
    paths: list[tuple[np.ndarray, dict[str, Any], bool]] = []
    reference = longest(runs, "x_d")
    if reference is not None and reference[1].shape[1] > b:
        paths.append((reference[1][:, [a, b]], {**_REFERENCE, "label": "reference x_d"}, True))
    wall = longest(runs, "x_e") if has_wall else None
    if (wall is not None and wall[1].shape[1] > b and contact is not None
            and contact.kind == SPRING_WALL and contact.stiffness[a] > 0.0
            and contact.stiffness[b] > 0.0):
        paths.append((wall[1][:, [a, b]], {**_WALL, "label": "wall corner x_e"}, True))
    for run in runs:
        x = run.matrix("x")
        if x.shape[1] > b:
            paths.append((x[:, [a, b]], dict(run.line), run.trusted))
    lim = [limits([(np.zeros(len(p)), p[:, i], ok) for p, _, ok in paths], 0.0, (0.0, 100.0))
           for i in range(2)]
    if lim[0] is None or lim[1] is None:
        no_data(ax)
        return
    lo, hi = np.array([lim[0][0], lim[1][0]]), np.array([lim[0][1], lim[1][1]])
    if _curves(ax, [(p, style) for p, style, _ in paths], lo, hi):
        note_clipped(ax)
    # equal spans and a square box give the equal aspect without matplotlib moving the limits
    half = 0.5 * float(np.max(hi - lo))
    centre = 0.5 * (lo + hi)
    ax.set_xlim(float(centre[0]) - half, float(centre[0]) + half)
    ax.set_ylim(float(centre[1]) - half, float(centre[1]) + half)
    ax.set_aspect("equal", adjustable="box")


def _curves(ax: Axes, paths: Sequence[tuple[np.ndarray, dict[str, Any]]], lo: np.ndarray,
            hi: np.ndarray) -> bool:
    """Draw 2-D curves in the box ``[lo, hi]``, bounded for the renderer; whether some leave it."""
    far = 100.0 * (hi - lo)
    clipped = False
    for p, style in paths:
        clipped |= bool(np.any((p < lo) | (p > hi)))  # NaN compares False
        q = np.clip(p, lo - far, hi + far)
        ax.plot(q[:, 0], q[:, 1], **style)
    ax.set_xlim(float(lo[0]), float(hi[0]))
    ax.set_ylim(float(lo[1]), float(hi[1]))
    return clipped


def _window_note(ax: Axes, t_from: float, left_out: Sequence[Run], clipped: bool) -> None:
    """Say below the title what the zoom shows and which controllers it leaves out."""
    text = f"zoomed to t ≥ {t_from:g} s"
    if left_out:
        text += "; not in the zoom: " + ", ".join(r.label for r in left_out)
    if clipped:
        text += "; curves leave the view"
    ax.text(0.0, 1.01, text, transform=ax.transAxes, fontsize="x-small", color="0.35",
            va="bottom")


def _plane_error(ax: Axes, runs: Sequence[Run], zoomed: Sequence[Run], left_out: Sequence[Run],
                 names: Sequence[str], plane: tuple[int, int], t_from: float) -> None:
    """``x − x_d`` in the plane, zoomed, with the ideal response's (dashed)."""
    a, b = plane
    ax.set_title("tracking error in the plane", fontsize="medium", pad=14)
    ax.grid(True, alpha=0.3)
    curves: list[tuple[np.ndarray, np.ndarray, dict[str, Any], bool]] = []
    for run in runs:
        x, x_d = run.matrix("x"), run.matrix("x_d")
        n = min(len(x), len(x_d))
        if n and x.shape[1] > b and x_d.shape[1] > b:
            d = x[:n][:, [a, b]] - x_d[:n][:, [a, b]]
            curves.append((run.t[:n], d, dict(run.line), _member(run, zoomed)))
    best = longest_run(runs, "x_ideal")
    if best is not None:
        x_ideal, x_d = best.matrix("x_ideal"), best.matrix("x_d")
        n = min(len(x_ideal), len(x_d))
        if n and x_ideal.shape[1] > b and x_d.shape[1] > b:
            d = x_ideal[:n][:, [a, b]] - x_d[:n][:, [a, b]]
            curves.append((best.t[:n], d, {**PREDICTION, "label": "ideal impedance"}, True))
    lim = [limits([(t, d[:, i], ok) for t, d, _, ok in curves], t_from, (0.0, 100.0))
           for i in range(2)]
    if lim[0] is None or lim[1] is None:
        no_data(ax)
        return
    factor, length = _scale([lim[0], lim[1]])
    ax.set_xlabel(f"{names[a]} − {names[a]}_d [{length}]")
    ax.set_ylabel(f"{names[b]} − {names[b]}_d [{length}]")
    lo = factor * np.array([lim[0][0], lim[1][0]])
    hi = factor * np.array([lim[0][1], lim[1][1]])
    clipped = _curves(ax, [(factor * d, style) for _, d, style, _ in curves], lo, hi)
    ax.ticklabel_format(useOffset=False)
    if np.all((lo <= 0.0) & (hi >= 0.0)):
        ax.plot([0.0], [0.0], "k+", ms=12, mew=1.5, label="on the reference")
    _window_note(ax, t_from, left_out, clipped)


def _penetration(ax: Axes, runs: Sequence[Run], zoomed: Sequence[Run], left_out: Sequence[Run],
                 normal: WallNormal, t_from: float, note: bool) -> None:
    """The penetration ``into · (x − x_e)`` versus time, with the ideal response's (dashed).

    ``note``: write above the axes what the zoom shows.
    """
    ax.grid(True, alpha=0.3)
    p = len(normal.into)
    series = []
    for run in runs:
        x, x_e = run.matrix("x"), run.matrix("x_e")
        n = min(len(x), len(x_e))
        if n and x.shape[1] >= p and x_e.shape[1] >= p:
            series.append((run, run.t[:n], (x[:n, :p] - x_e[:n, :p]) @ normal.into))
    best = longest_run(runs, "x_ideal")
    predicted = None
    if best is not None:
        x_ideal, x_e = best.matrix("x_ideal"), best.matrix("x_e")
        n = min(len(x_ideal), len(x_e))
        if n and x_ideal.shape[1] >= p and x_e.shape[1] >= p:
            predicted = (best.t[:n], (x_ideal[:n, :p] - x_e[:n, :p]) @ normal.into)
    bounds = [(t, y, _member(run, zoomed)) for run, t, y in series]
    if predicted is not None:
        bounds.append((*predicted, True))
    lim: Limits | None = limits(bounds, t_from, (0.0, 100.0))
    if lim is None:
        ax.set_ylabel(f"into wall {normal.label} [m]")
        no_data(ax)
        return
    factor, length = _scale([lim])
    ax.set_ylabel(f"into wall {normal.label} [{length}]")
    lim = (factor * lim[0], factor * lim[1])
    clipped = draw(ax, [(run, t, factor * y) for run, t, y in series], lim, note=False)
    ax.ticklabel_format(axis="y", useOffset=False)
    if predicted is not None:
        ax.plot(predicted[0], factor * predicted[1], label="ideal impedance", **PREDICTION)
    if lim[0] <= 0.0 <= lim[1]:
        ax.axhline(0.0, color="0.5", lw=0.8, label="wall surface")
    if note:
        _window_note(ax, t_from, left_out, clipped)
    elif clipped:
        note_clipped(ax)


def _in_time(runs: Sequence[Run], names: Sequence[str], n_position: int,
             has_wall: bool) -> Figure:
    """The first task coordinate versus time (tasks with fewer than two position axes)."""
    fig, axes = grid(1)
    ax = axes[0]
    ax.set_ylabel(f"{names[0] if names else 'x'} [{'m' if n_position == 1 else 'rad'}]")
    guides = [("reference x_d", longest(runs, "x_d"), _REFERENCE)]
    if has_wall and n_position == 1:
        guides.append(("wall x_e", longest(runs, "x_e"), _WALL))
    guides = [(label, g, style) for label, g, style in guides if g is not None and g[1].size]
    series = [(run, *run.column("x", 0)) for run in runs]
    series = [s for s in series if s[1].size]
    bounds = [(t, y, run.trusted) for run, t, y in series]
    bounds += [(g[0], g[1][:, 0], True) for _, g, _ in guides if g is not None]
    lim = limits(bounds, 0.0, (0.0, 100.0))
    if lim is None:
        no_data(ax)
        return fig
    for label, g, style in guides:
        if g is not None:
            ax.plot(g[0], g[1][:, 0], label=label, **style)
    draw(ax, series, lim)
    return fig
