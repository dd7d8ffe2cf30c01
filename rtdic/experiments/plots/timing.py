"""The timing figure of a drive (``rtdic drive``): busy time, deadline slack, their spread."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from matplotlib.figure import Figure

from rtdic.experiments.plots.common import Run, new_figure, no_data


def timing(runs: Sequence[Run], period_s: float | None) -> Figure:
    """Per cycle: compute + write time and the slack to the deadline; their histograms."""
    fig = new_figure(11.0, 6.5)
    axes = fig.subplots(2, 2, gridspec_kw={"width_ratios": (3, 1)}, sharey="row")
    (busy_ax, busy_hist), (slack_ax, slack_hist) = axes
    shown = False
    for run in runs:
        busy = run.matrix("compute_us")
        write, slack = run.matrix("write_us"), run.matrix("slack_us")
        n = min(busy.shape[0], write.shape[0], slack.shape[0])
        if n == 0:
            continue
        shown = True
        b, s, t = busy[:n, 0] + write[:n, 0], slack[:n, 0], run.t[:n]
        busy_ax.plot(t, b, ".", ms=1.5, color=run.style.color, label=run.label)
        slack_ax.plot(t, s, ".", ms=1.5, color=run.style.color)
        late = s < 0
        if late.any():
            slack_ax.plot(t[late], s[late], "x", ms=5, color="red",
                          label=f"{run.label}: {int(late.sum())} misses")
        low = float(b[b > 0].min()) if np.any(b > 0) else 1.0
        edges = np.geomspace(low, max(float(b.max()), low) * 1.01, 61)
        busy_hist.hist(b, bins=edges, orientation="horizontal", color=run.style.color, log=True)
        slack_hist.hist(s, bins=60, orientation="horizontal", color=run.style.color, log=True)
    if not shown:
        no_data(busy_ax)
        return fig
    if period_s:
        busy_ax.axhline(period_s * 1e6, color="k", ls="--", lw=1.0, label="period")
    slack_ax.axhline(0.0, color="red", ls="--", lw=1.0, label="deadline")
    busy_ax.set_ylabel("safety + law + write [µs]")
    slack_ax.set_ylabel("slack to the deadline [µs]")
    slack_ax.set_xlabel("t [s]")
    busy_hist.set_xlabel("cycles")
    slack_hist.set_xlabel("cycles")
    for ax in (busy_ax, slack_ax):
        ax.grid(True, alpha=0.3)
    busy_ax.set_yscale("log")
    return fig


def has_timing(runs: Sequence[Run]) -> bool:
    """Whether any run holds a drive's per-cycle timing."""
    return any(run.matrix("slack_us").size for run in runs)


def run_period(runs: Sequence[Run]) -> float | None:
    """The period of the first run with timing (its sample spacing) [s]."""
    for run in runs:
        if run.t.size > 1:
            return float(np.median(np.diff(run.t)))
    return None
