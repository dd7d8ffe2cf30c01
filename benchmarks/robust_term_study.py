"""The robust term, explicit against implicit, with Table I's gains and with gains for the lag.

    python benchmarks/robust_term_study.py [--jobs 2] [--out benchmarks/robust_term_study.json]

Runs the README's grids of the two-link studies with five controllers side by side:
``explicit`` (the proposed law as sampled today, Table I's STA gains), ``implicit`` (the same
gains, ``sta.discretization: implicit``), ``implicit-auto`` (``sta.gains: auto``, gains chosen
from the TDE's lag), ``tdic`` and ``impedance`` (model-based, exact model). Per cell and
controller: rms η and max |η| over the metrics window, and rms(x − x_ideal), both axes
(``inf`` for a diverged run). Writes the JSON, prints Markdown tables and draws
``docs/robust_term_map.png`` (one panel per grid and metric, log colour scale, diverged cells
marked ×).
"""

from __future__ import annotations

import argparse
import copy
import itertools
import json
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = ROOT / "configs"
TABLE_I_STA = {"gamma01": 15, "gamma02": 0.1, "gamma11": 0.03, "gamma12": 0.03}
VARIANTS = {
    "explicit": {"discretization": "explicit", **TABLE_I_STA},
    "implicit": {"discretization": "implicit", **TABLE_I_STA},
    "implicit-auto": {"discretization": "implicit", "gains": "auto"},
}
CONTROLLERS = [*VARIANTS, "tdic", "impedance"]

#: grid name: (config, consistent gammas, axis names, cells as (period, delay, m_bar, extra))
GRIDS = {
    "contact, Table I gammas": ("paper_contact.yaml", False, ("period = h [ms]", "M̄_x"),
                                [(p, p, m, {}) for p, m in itertools.product(
                                    (0.005, 0.001, 0.0005), (0.01, 0.03, 0.1, 0.5))]),
    "contact, consistent gammas": ("paper_contact.yaml", True, ("period = h [ms]", "M̄_x"),
                                   [(p, p, m, {}) for p, m in itertools.product(
                                       (0.005, 0.001, 0.0005), (0.01, 0.03, 0.1, 0.5))]),
    "contact, delay (1 ms sampling)": ("paper_contact.yaml", True, ("h [ms]", "M̄_x"),
                                       [(0.001, h, m, {}) for h, m in itertools.product(
                                           (0.001, 0.002, 0.005), (0.1, 0.5))]),
    "free motion": ("paper_free.yaml", True, ("period = h [ms]", "M̄_x"),
                    [(p, p, m, {}) for p, m in itertools.product((0.005, 0.001),
                                                                 (0.01, 0.1, 0.5))]),
    "10x disturbance (5 sin 10t N)": (
        "paper_contact.yaml", True, ("period = h [ms]", "M̄_x"),
        [(0.001, 0.001, 0.1, {"disturbance": {"type": "sine", "amplitude": [5, 5],
                                              "omega": 10.0}})]),
}


def _document(config: str, consistent: bool, period: float, delay: float, m_bar: float,
              extra: dict) -> dict:
    """The experiment document of one cell, with the five controllers."""
    from rtdic.experiments.config.document import read_experiment_file

    ef = read_experiment_file(CONFIGS / config)
    doc = copy.deepcopy(ef.doc)
    doc["robot"]["urdf"] = str((CONFIGS / doc["robot"]["urdf"]).resolve())
    doc.update(copy.deepcopy(extra))
    doc["plant"]["dt"] = min(period, 0.0005)
    base = next(c for c in doc["controllers"] if c["name"] == "proposed")
    tde = {k: v for k, v in base.items() if k not in ("name", "type", "sta")}
    tde.update(period=period, delay=delay, m_bar=[m_bar] * 2)
    if consistent:
        tde.pop("gamma1", None)
        tde.pop("gamma2", None)
    ctrls = [{"name": n, "type": "rtdic", **tde, "sta": dict(sta)} for n, sta in VARIANTS.items()]
    ctrls.append({"name": "tdic", "type": "tdic", **tde})
    ctrls.append({"name": "impedance", "type": "impedance", "period": period})
    doc["controllers"] = ctrls
    return doc, ef.path


def run_cell(args: tuple) -> dict:
    """One cell: every controller's rms η, max |η| and rms(x − x_ideal) per axis."""
    grid, (period, delay, m_bar, extra) = args
    config, consistent, _, _ = GRIDS[grid]
    from rtdic.experiments.config.document import ExperimentFile
    from rtdic.experiments.experiment import build_experiment

    doc, path = _document(config, consistent, period, delay, m_bar, extra)
    exp = build_experiment(ExperimentFile(doc, path, path.parent))
    res = exp.run()
    out = {"grid": grid, "period": period, "delay": delay, "m_bar": m_bar, "controllers": {}}
    for name, log in res.logs.items():
        a = log.arrays
        w = a["t"] >= exp.steady_from
        if log.diverged or not w.any():
            row = {"rms_eta": [np.inf] * 2, "max_eta": [np.inf] * 2, "dev": [np.inf] * 2,
                   "diverged": True}
        else:
            dev = a["e"][w] - a["e_ideal"][w]
            row = {"rms_eta": np.sqrt(np.mean(a["eta"][w] ** 2, axis=0)).tolist(),
                   "max_eta": np.abs(a["eta"][w]).max(axis=0).tolist(),
                   "dev": np.sqrt(np.mean(dev ** 2, axis=0)).tolist(), "diverged": False}
        out["controllers"][name] = row
    sta = exp.controllers["implicit-auto"].sta
    out["auto_gamma01"] = sta.gamma01
    out["lag_ms"] = 1e3 * exp.tde_check()["implicit-auto"]["lag_time_constant_s"]
    return out


def _fmt(v: list[float]) -> str:
    return "∞" if not np.all(np.isfinite(v)) else "[" + ", ".join(f"{x:.2g}" for x in v) + "]"


def tables(results: list[dict]) -> str:
    """Markdown: per grid, per cell, rms η and rms(x − x_ideal) of the five controllers."""
    lines = []
    for grid, (_, _, axes, _) in GRIDS.items():
        rows = [r for r in results if r["grid"] == grid]
        lines.append(f"\n**{grid}** (rms η [m/s²] / rms(x − x_ideal) [m], per axis)\n")
        lines.append(f"| {axes[0]} | {axes[1]} | lag [ms] | auto γ01 | "
                     + " | ".join(CONTROLLERS) + " |")
        lines.append("|---|---|---|---|" + "---|" * len(CONTROLLERS))
        for r in rows:
            x = r["delay"] if "delay" in grid else r["period"]
            cells = [f"{_fmt(r['controllers'][c]['rms_eta'])} / {_fmt(r['controllers'][c]['dev'])}"
                     for c in CONTROLLERS]
            lines.append(f"| {1e3 * x:g} | {r['m_bar']:g} | {r['lag_ms']:.3g} | "
                         f"{r['auto_gamma01']:.3g} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def verdict(results: list[dict]) -> list[str]:
    """Cells where TDIC is stable but implicit-auto is worse than TDIC (the issue's aim)."""
    misses = []
    for r in results:
        c = r["controllers"]
        if c["tdic"]["diverged"]:
            continue
        auto, tdic = c["implicit-auto"], c["tdic"]
        worse = [k for k in ("rms_eta", "max_eta") if max(auto[k]) > max(tdic[k])]
        if max(auto["dev"]) >= max(tdic["dev"]):
            worse.append("dev")
        if worse:
            misses.append(f"{r['grid']}, period {1e3 * r['period']:g} ms, delay "
                          f"{1e3 * r['delay']:g} ms, M̄_x {r['m_bar']:g}: implicit-auto worse in "
                          + ", ".join(worse))
    return misses


def figure(results: list[dict], out: Path) -> None:
    """Robustness maps: per grid (rows) and metric, controllers side by side."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import LogNorm

    grids = [g for g in GRIDS if len([r for r in results if r["grid"] == g]) > 1]
    metrics = (("rms_eta", "rms η [m/s²]"), ("dev", "rms(x − x_ideal) [m]"))
    fig, axs = plt.subplots(len(grids) * 2, len(CONTROLLERS),
                            figsize=(3.0 * len(CONTROLLERS), 2.3 * 2 * len(grids)),
                            squeeze=False, constrained_layout=True)
    for gi, grid in enumerate(grids):
        rows = [r for r in results if r["grid"] == grid]
        xs = sorted({r["delay"] if "delay" in grid else r["period"] for r in rows})
        ms = sorted({r["m_bar"] for r in rows})
        for mi, (key, label) in enumerate(metrics):
            vals = np.array([max(r["controllers"][c][key]) for r in rows for c in CONTROLLERS])
            finite = vals[np.isfinite(vals) & (vals > 0)]
            norm = LogNorm(vmin=finite.min(), vmax=finite.max())
            for ci, c in enumerate(CONTROLLERS):
                ax = axs[2 * gi + mi, ci]
                Z = np.full((len(xs), len(ms)), np.nan)
                for r in rows:
                    x = r["delay"] if "delay" in grid else r["period"]
                    Z[xs.index(x), ms.index(r["m_bar"])] = max(r["controllers"][c][key])
                im = ax.imshow(np.where(np.isfinite(Z), Z, np.nan), norm=norm, cmap="viridis",
                               origin="lower", aspect="auto")
                for i, j in zip(*np.nonzero(~np.isfinite(Z)), strict=True):
                    ax.text(j, i, "×", ha="center", va="center", color="red", fontsize=14)
                ax.set_xticks(range(len(ms)), [f"{m:g}" for m in ms])
                ax.set_yticks(range(len(xs)), [f"{1e3 * x:g}" for x in xs])
                if gi == 0 and mi == 0:
                    ax.set_title(c)
                if ci == 0:
                    ax.set_ylabel(f"{grid}\n{GRIDS[grid][2][0]}", fontsize=8)
                if 2 * gi + mi == len(grids) * 2 - 1:
                    ax.set_xlabel("M̄_x")
            fig.colorbar(im, ax=axs[2 * gi + mi, :], label=label, shrink=0.9)
    fig.suptitle("Robust term: worst axis per cell (× = diverged)")
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=90)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    """Run the grids, write the JSON and the figure, print the tables and the misses."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--out", default=str(ROOT / "benchmarks" / "robust_term_study.json"))
    parser.add_argument("--figure", default=str(ROOT / "docs" / "robust_term_map.png"))
    args = parser.parse_args(argv)
    cells = [(g, cell) for g, (_, _, _, cs) in GRIDS.items() for cell in cs]
    with ProcessPoolExecutor(args.jobs) as pool:
        results = list(pool.map(run_cell, cells))
    Path(args.out).write_text(json.dumps(results, indent=1, default=float))
    figure(results, Path(args.figure))
    print(tables(results))
    misses = verdict(results)
    print(f"\ncells where TDIC is stable and implicit-auto is not better: {len(misses)} of "
          f"{sum(not r['controllers']['tdic']['diverged'] for r in results)}")
    for m in misses:
        print("  " + m)
    return 0


if __name__ == "__main__":
    sys.exit(main())
