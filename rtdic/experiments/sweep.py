"""Parameter sweeps: one experiment file, many ``--set`` overrides, one table of metrics.

``rtdic sweep CONFIG --vary KEYS=V1,V2,... [--vary ...]`` runs the Cartesian product of the
value lists (``KEYS`` may be several comma-separated key paths that take the same value, e.g.
``controllers.*.period,controllers.proposed.delay``), in parallel processes, and writes
``sweep.json`` and ``sweep.csv`` with the summary metrics of every controller of every point.
"""

from __future__ import annotations

import csv
import itertools
import json
import os
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rtdic.errors import ConfigError
from rtdic.experiments.config import load_yaml, read_experiment_file
from rtdic.experiments.experiment import build_experiment, load_experiment


@dataclass(frozen=True)
class Axis:
    """One swept quantity.

    Attributes:
        keys: key paths that all take the value.
        values: the values (parsed as YAML).
        label: a column name.
    """

    keys: tuple[str, ...]
    values: tuple[Any, ...]
    label: str


def parse_vary(spec: str) -> Axis:
    """Parse ``"k1,k2=v1,v2,v3"`` into an :class:`Axis`.

    Values are YAML scalars; lists need ``;`` separators: ``"m_bar=[0.01,0.01];[0.1,0.1]"``.
    """
    if "=" not in spec:
        raise ConfigError("--vary", f"expected KEYS=V1,V2,..., got {spec!r}")
    keys, values = spec.split("=", 1)
    sep = ";" if ";" in values or values.strip().startswith("[") else ","
    vals = tuple(load_yaml(v) for v in values.split(sep) if v.strip())
    if not vals:
        raise ConfigError("--vary", f"no values in {spec!r}")
    ks = tuple(k.strip() for k in keys.split(",") if k.strip())
    return Axis(ks, vals, ks[0].split(".")[-1] if len(ks) == 1 else keys)


def _run_point(config: str, overrides: list[str]) -> dict[str, Any]:
    exp = load_experiment(config, overrides)
    res = exp.run()
    summary = res.summary()
    out = {}
    for name, c in summary["controllers"].items():
        out[name] = {k: c[k] for k in (
            "rms_eta", "max_abs_eta", "rms_e", "rms_x_minus_ideal", "mean_F_e",
            "max_abs_tau", "diverged", "reason", "wall_time_s",
        )}
    return out


def sweep(
    config: str | os.PathLike[str],
    axes: Sequence[Axis],
    base_overrides: Sequence[str] = (),
    jobs: int | None = None,
) -> list[dict[str, Any]]:
    """Run every point of the grid; returns one row per point and controller."""
    points = list(itertools.product(*[a.values for a in axes]))
    jobs = jobs or os.cpu_count() or 1
    over = []
    for values in points:
        o = list(base_overrides)
        for axis, v in zip(axes, values, strict=True):
            o += [f"{k}={json.dumps(v)}" for k in axis.keys]
        over.append(o)
    # validate every point before spending time on any
    for o in over:
        build_experiment(read_experiment_file(config, o))
    with ProcessPoolExecutor(max_workers=jobs) as pool:
        outs = list(pool.map(_run_point, [str(config)] * len(over), over))
    rows = []
    for values, out in zip(points, outs, strict=True):
        for name, m in out.items():
            row = {a.label: v for a, v in zip(axes, values, strict=True)}
            row["controller"] = name
            row.update(m)
            rows.append(row)
    return rows


def write_table(rows: list[dict[str, Any]], out_dir: Path) -> None:
    """``sweep.json`` and ``sweep.csv`` (lists joined by spaces in the CSV)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "sweep.json").write_text(json.dumps(rows, indent=1) + "\n")
    if not rows:
        return
    with open(out_dir / "sweep.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        for r in rows:
            w.writerow({k: " ".join(f"{x:.6g}" for x in v) if isinstance(v, list) else v
                        for k, v in r.items()})


def format_table(rows: list[dict[str, Any]], axes: Sequence[Axis]) -> str:
    """A plain-text table of the main metrics."""
    head = [a.label for a in axes] + ["controller", "rms_eta", "rms_e [m]", "rms x-x_ideal [m]",
                                      "diverged"]
    lines = [" | ".join(head)]
    for r in rows:
        def f(v: Any) -> str:
            if isinstance(v, list):
                return "[" + ", ".join(f"{x:.3g}" for x in v) + "]"
            return str(v)
        cells = [f(r[a.label]) for a in axes] + [
            r["controller"], f(r["rms_eta"]), f(r["rms_e"]), f(r["rms_x_minus_ideal"]),
            str(r["diverged"]),
        ]
        lines.append(" | ".join(cells))
    return "\n".join(lines)
