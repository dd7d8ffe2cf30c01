"""The table of a study: one row per point and controller, one column per vector component.

Columns, in order: ``point`` (its index), ``key`` (its hash), the point's labels (swept values
or drawn quantities; a list becomes one column per entry, ``payload_xyz.x``...),
``controller``, ``status`` (``ok``, ``diverged`` or ``error``), ``reason``, ``diverged``, and
each metric per task axis (``rms_eta.x``, ``rms_x_minus_ideal.y``...) or per joint
(``max_abs_tau.j0``...). A point that errored has empty metrics. Written as Parquet (pyarrow)
and CSV (numbers with every digit: a CSV read back gives the same floats).
"""

from __future__ import annotations

import csv
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from rtdic.errors import RtdicError
from rtdic.experiments.output.runfolder import replace_file
from rtdic.experiments.studies.study import METRICS

#: Components of a vector label (payload position, wall offset), by length.
_XYZ = ("x", "y", "z")


def metric_columns(metric: str, task_axes: Sequence[str], n_position: int,
                   n_joints: int) -> list[str]:
    """The columns of one metric: per task axis, per position axis or per joint."""
    if metric == "max_abs_tau":
        return [f"{metric}.j{i}" for i in range(n_joints)]
    axes = task_axes[:n_position] if metric == "rms_x_minus_ideal" else task_axes
    return [f"{metric}.{a}" for a in axes]


def _flat_label(name: str, value: Any, out: dict[str, Any]) -> None:
    if isinstance(value, list | tuple):
        names = _XYZ if len(value) <= 3 and name.endswith(("xyz", "offset")) and \
            name != "initial_offset" else [str(i) for i in range(len(value))]
        for n, v in zip(names, value, strict=False):
            _flat_label(f"{name}.{n}", v, out)
    elif isinstance(value, bool) or value is None or isinstance(value, str):
        out[name] = value
    elif isinstance(value, int) and name in ("delay_periods", "plant_seed"):
        out[name] = value
    elif isinstance(value, int | float):
        out[name] = float(value)
    else:
        out[name] = str(value)


def study_rows(meta: dict[str, Any], results: Sequence[dict[str, Any] | None]
               ) -> list[dict[str, Any]]:
    """The table's rows from ``study.json`` and the points' results (unfinished: skipped)."""
    axes, npos, nj = meta["task_axes"], meta["n_position"], meta["n_joints"]
    rows = []
    for p, res in zip(meta["points"], results, strict=True):
        if res is None:
            continue
        base: dict[str, Any] = {"point": p["index"], "key": p["key"]}
        for name, value in p["labels"].items():
            _flat_label(name, value, base)
        for name in meta["controllers"]:
            c = (res.get("controllers") or {}).get(name)
            row = dict(base, controller=name, status=res["status"], reason=res["reason"])
            if c is not None:
                row["status"] = "diverged" if c["diverged"] else "ok"
                row["reason"] = c["reason"] if c["diverged"] else ""
            row["diverged"] = None if c is None else bool(c["diverged"])
            for metric in METRICS:
                cols = metric_columns(metric, axes, npos, nj)
                values = [None] * len(cols) if c is None else c[metric]
                if len(values) != len(cols):
                    raise RtdicError(f"point {p['key']}: {metric} has {len(values)} entries, "
                                     f"expected {len(cols)}")
                row.update({k: (None if v is None else float(v))
                            for k, v in zip(cols, values, strict=True)})
            rows.append(row)
    return rows


def _cell(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else ""
    return str(v)


def write_tables(rows: list[dict[str, Any]], folder: Path, stem: str = "table") -> list[Path]:
    """``stem.csv`` and (with pyarrow) ``stem.parquet`` in ``folder``; the files written."""
    if not rows:
        return []
    columns = list(rows[0])
    written = []
    csv_path = folder / f"{stem}.csv"

    def write_csv(tmp: Path) -> None:
        with open(tmp, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(columns)
            w.writerows([_cell(r.get(c)) for c in columns] for r in rows)

    replace_file(csv_path, write_csv)
    written.append(csv_path)
    try:
        import pyarrow.parquet as pq
    except ImportError:
        return written
    table = arrow_table(rows)
    pq_path = folder / f"{stem}.parquet"
    replace_file(pq_path, lambda tmp: pq.write_table(table, tmp))
    written.append(pq_path)
    return written


def arrow_table(rows: list[dict[str, Any]]) -> Any:
    """The rows as a ``pyarrow.Table`` with one type per column (metrics: float64)."""
    import pyarrow as pa

    columns = list(rows[0])
    types = {}
    for c in columns:
        vals = [r.get(c) for r in rows]
        kinds = {type(v) for v in vals if v is not None}
        types[c] = (pa.float64() if kinds <= {float} else pa.bool_() if kinds == {bool}
                    else pa.int64() if kinds == {int} else pa.string())
    return pa.table({c: pa.array([r.get(c) if types[c] != pa.string() or r.get(c) is None
                                  else str(r.get(c)) for r in rows], type=types[c])
                     for c in columns})
