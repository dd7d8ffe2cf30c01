"""Figures of a study: heat maps of a two-axis sweep, distributions of a Monte Carlo study.

* :func:`sweep_heatmaps`: for two swept axes, one PNG per metric (``‖rms(x − x_ideal)‖`` over
  the position axes, ``‖rms η‖`` over all axes), one panel per controller on a shared log
  colour scale, each cell labelled with its value; diverged cells hatched and marked
  ``diverged``, errored ones ``error``.
* :func:`montecarlo_figure`: per controller the empirical CDF of each metric over the samples
  that did not fail (so each curve ends at 1 − its failure rate), and the failure rate with
  its 95 % Wilson interval.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import LogNorm
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle

from rtdic.experiments.plots.style import controller_styles
from rtdic.experiments.studies.montecarlo import controller_stats, norm_of

#: The metrics drawn, with their colour-bar / axis labels.
STUDY_METRICS = {
    "rms_x_minus_ideal": "‖rms(x − x_ideal)‖ over the position axes [m]",
    "rms_eta": "‖rms η‖ over the task axes [m/s² | rad/s²]",
}


def _fmt(v: Any) -> str:
    if isinstance(v, list):
        return "[" + ", ".join(_fmt(x) for x in v) + "]"
    return f"{v:g}" if isinstance(v, float | int) and not isinstance(v, bool) else str(v)


def sweep_heatmaps(rows: Sequence[dict[str, Any]], meta: dict[str, Any], folder: Path,
                   title: str = "") -> list[Path]:
    """One heat-map PNG per metric for a sweep of exactly two axes; the files written."""
    axes = meta["parameters"]["axes"]
    if len(axes) != 2:
        return []
    (a0, a1), controllers = axes, meta["controllers"]
    labels = {p["index"]: p["labels"] for p in meta["points"]}
    v0, v1 = [_fmt(v) for v in a0["values"]], [_fmt(v) for v in a1["values"]]
    written = []
    for metric, what in STUDY_METRICS.items():
        grids = {c: np.full((len(v0), len(v1)), np.nan) for c in controllers}
        status = {c: np.full((len(v0), len(v1)), "", dtype=object) for c in controllers}
        for r in rows:
            lab = labels[r["point"]]
            i, j = v0.index(_fmt(lab[a0["label"]])), v1.index(_fmt(lab[a1["label"]]))
            grids[r["controller"]][i, j] = norm_of(r, metric)
            status[r["controller"]][i, j] = r["status"]
        finite = np.concatenate([g[np.isfinite(g) & (g > 0)] for g in grids.values()])
        norm = LogNorm(finite.min(), finite.max()) if finite.size and \
            finite.min() < finite.max() else LogNorm(1e-9, 1.0)
        fig = Figure(figsize=(1.2 + 3.6 * len(controllers), 0.9 + 0.55 * max(4, len(v0))),
                     layout="constrained")
        FigureCanvasAgg(fig)
        axs = fig.subplots(1, len(controllers), squeeze=False)
        for ax, c in zip(axs[0], controllers, strict=True):
            g = grids[c]
            shown = np.where(status[c] == "ok", g, np.nan)
            im = ax.imshow(np.ma.masked_invalid(shown), norm=norm, cmap="viridis",
                           aspect="auto", origin="lower")
            for i in range(len(v0)):
                for j in range(len(v1)):
                    st = status[c][i, j]
                    if st in ("diverged", "error"):
                        ax.add_patch(Rectangle((j - 0.5, i - 0.5), 1, 1, facecolor="0.85",
                                                   hatch="xx", edgecolor="firebrick", lw=0))
                        ax.text(j, i, st, ha="center", va="center", fontsize=7,
                                color="firebrick", weight="bold")
                    elif st:
                        val = g[i, j]
                        light = np.isfinite(val) and val > 0 and norm(val) < 0.6
                        ax.text(j, i, f"{val:.2g}", ha="center", va="center", fontsize=7,
                                color="white" if light else "black")
            ax.set_xticks(range(len(v1)), v1)
            ax.set_yticks(range(len(v0)), v0)
            ax.set_xlabel(a1["label"])
            ax.set_ylabel(a0["label"])
            ax.set_title(c)
        fig.colorbar(im, ax=axs[0].tolist(), label=what.split(" over ")[0] + " " + what.split(
            " ")[-1] + ", log scale", shrink=0.9)
        fig.suptitle(f"{title}: {what.split(' [')[0]}; hatched: diverged or error" if title
                     else what.split(" [")[0], fontsize=10)
        path = folder / f"heatmap_{metric}.png"
        fig.savefig(path, dpi=110)
        written.append(path)
    return written


def montecarlo_figure(rows: Sequence[dict[str, Any]], meta: dict[str, Any], folder: Path,
                      title: str = "") -> Path:
    """``montecarlo.png``: metric CDFs per controller and failure rates with intervals."""
    controllers = meta["controllers"]
    fig = Figure(figsize=(14, 4.2), layout="constrained")
    FigureCanvasAgg(fig)
    axs = fig.subplots(1, 3, gridspec_kw={"width_ratios": [1.2, 1.2, 0.8]})
    types = meta.get("controller_types") or {}
    styles = controller_styles({c: types.get(c) for c in controllers})
    colours = [styles[c].color for c in controllers]
    stats = {c: controller_stats(rows, c) for c in controllers}
    for ax, (metric, what) in zip(axs[:2], STUDY_METRICS.items(), strict=True):
        for k, c in enumerate(controllers):
            mine = [r for r in rows if r["controller"] == c]
            vals = np.sort([v for r in mine if r["status"] == "ok"
                            and np.isfinite(v := norm_of(r, metric)) and v > 0])
            if not len(vals):
                continue
            frac = np.arange(1, len(vals) + 1) / len(mine)
            ax.step(np.r_[vals[0], vals], np.r_[0.0, frac], where="post",
                    color=colours[k], linestyle=styles[c].linestyle,
                    label=f"{styles[c].label} (median {np.median(vals):.2g})")
        ax.set_xscale("log")
        ax.set_ylim(0, 1.02)
        ax.set_xlabel(what)
        ax.set_ylabel("fraction of samples ≤ x")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8, loc="lower right")
        ax.set_title("CDF over the samples that did not fail", fontsize=9)
    ax = axs[2]
    x = np.arange(len(controllers))
    rates = [100 * stats[c].rate for c in controllers]
    err = [[100 * (stats[c].rate - stats[c].low) for c in controllers],
           [100 * (stats[c].high - stats[c].rate) for c in controllers]]
    ax.bar(x, rates, color=colours, alpha=0.8)
    ax.errorbar(x, rates, yerr=err, fmt="none", ecolor="black", capsize=5)
    for k, c in enumerate(controllers):
        s = stats[c]
        ax.text(k, 100 * s.high + 2, f"{s.failures}/{s.n}\n[{100 * s.low:.0f}, "
                f"{100 * s.high:.0f}] %", ha="center", va="bottom", fontsize=8)
    ax.set_xticks(x, controllers)
    ax.set_ylim(0, min(118.0, max(12.0, 100 * max(stats[c].high for c in controllers) + 18)))
    ax.set_ylabel("failure rate (diverged or error) [%]")
    ax.set_title("failure rate, 95 % Wilson interval", fontsize=9)
    n = len(meta["points"])
    fig.suptitle(f"{title}: {n} Monte Carlo samples, seed {meta['parameters']['seed']}"
                 if title else f"{n} samples", fontsize=10)
    path = folder / "montecarlo.png"
    fig.savefig(path, dpi=110)
    return path
