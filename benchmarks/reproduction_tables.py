"""The README's reproduction tables, regenerated from the four study folders of its sweeps.

    python benchmarks/reproduction_tables.py [--dir runs/reproduction] [--readme README.md]

Reads ``DIR/table1``, ``DIR/consistent``, ``DIR/delay`` and ``DIR/free`` (the study folders of
the README's four ``rtdic sweep`` commands, run with ``--out DIR/NAME``), rewrites each folder's
table and figures from its points (:func:`rtdic.experiments.studies.report.report_study`), prints
the tables in the README's layout, and compares every number of the README's two tables with
the regenerated one, to the digits the README prints.
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from rtdic.experiments.studies.report import report_study  # noqa: E402

STUDIES = {
    "table1": "Table I's gammas (period = h, M̄_x)",
    "consistent": "gains factored from the impedance (period = h, M̄_x)",
    "delay": "1 ms sampling, consistent gains (h, M̄_x)",
    "free": "free motion, consistent gains (period = h, M̄_x)",
}
COLUMNS = [("proposed", "rms_eta"), ("tdic", "rms_eta"), ("proposed", "rms_x_minus_ideal"),
           ("tdic", "rms_x_minus_ideal")]


def _num(v: float) -> str:
    if v == 0:
        return "0"
    a = abs(v)
    if a >= 1e4 or a < 1e-3:
        m, e = f"{v:.1e}".split("e")
        return f"{m}e{int(e)}"
    return f"{v:.3g}"


def _vec(row: dict, metric: str, axes: list[str]) -> str:
    vals = [row.get(f"{metric}.{a}") for a in axes]
    if any(v is None for v in vals):
        return "—"
    return "[" + ", ".join(_num(v) for v in vals) + "]"


def study_table(folder: Path) -> tuple[list[str], dict[tuple[str, str], list[list[float]]]]:
    """The study's README-layout lines and, per (h [ms], M̄_x), the four metric vectors."""
    rep = report_study(folder)
    meta, rows = rep.meta, rep.rows
    axes = meta["task_axes"]
    a0, a1 = (a["label"] for a in meta["parameters"]["axes"])
    labels = {p["index"]: p["labels"] for p in meta["points"]}
    lines = [f"| {'period = h' if '/' in a0 else a0} [ms] | M̄_x | proposed rms η | TDIC rms η "
             "| proposed rms(x − x_ideal) [m] | TDIC rms(x − x_ideal) [m] |",
             "|---|---|---|---|---|---|"]
    values: dict[tuple[str, str], list[list[float]]] = {}
    for p in meta["points"]:
        mine = {r["controller"]: r for r in rows if r["point"] == p["index"]}
        if not mine:
            continue
        lab = labels[p["index"]]
        key = (f"{1e3 * lab[a0]:g}", f"{lab[a1]:g}")
        cells, vecs = [], []
        for ctrl, metric in COLUMNS:
            r = mine[ctrl]
            ax = axes[:meta["n_position"]] if metric == "rms_x_minus_ideal" else axes
            cells.append(_vec(r, metric, ax) + (" (diverged)" if r["diverged"] else ""))
            vecs.append([r.get(f"{metric}.{a}") for a in ax])
        values[key] = vecs
        lines.append(f"| {key[0]} | {key[1]} | " + " | ".join(cells) + " |")
    if rep.missing:
        lines.append(f"({rep.missing} point(s) missing: rerun the study's command)")
    return lines, values


def readme_tables(readme: Path) -> list[dict[tuple[str, str], list[list[float]]]]:
    """The README's two reproduction tables (the rows after each header of that layout)."""
    tables, current = [], None
    for line in readme.read_text().splitlines():
        if line.startswith("| period = h [ms] | M̄_x | proposed rms η"):
            current = {}
            tables.append(current)
            continue
        if current is None or line.startswith("|---"):
            continue
        if not line.startswith("|"):
            current = None
            continue
        cells = [c.strip() for c in line.strip("|").split("|")]
        vecs = [re.findall(r"[-−\d.e]+", c.replace("−", "-")) for c in cells[2:6]]
        current[(cells[0], cells[1])] = vecs
    return tables


def half_unit(text: str) -> float:
    """Half a unit of the last digit ``text`` prints (``0.45``: 0.005; ``6.6e-5``: 5e-7)."""
    mantissa, _, exp = text.lower().partition("e")
    decimals = len(mantissa.split(".")[1]) if "." in mantissa else 0
    return 0.5 * 10.0 ** (int(exp or 0) - decimals)


def compare(readme: dict, regenerated: dict, name: str) -> list[str]:
    """Every README number against the regenerated one, at the digits the README prints."""
    out = []
    for key, vecs in readme.items():
        new = regenerated.get(key)
        if new is None:
            out.append(f"{name} {key}: not in the study")
            continue
        for (ctrl, metric), old_v, new_v in zip(COLUMNS, vecs, new, strict=True):
            for a, (text, n) in enumerate(zip(old_v, new_v, strict=True)):
                o = float(text)
                if n is None or abs(n - o) > half_unit(text) * (1 + 1e-9):
                    rel = "" if n is None else f" ({100 * (n - o) / abs(o):+.1f} %)"
                    out.append(f"{name} h={key[0]} ms, M̄_x={key[1]}, {ctrl} {metric}[{a}]: "
                               f"README {text}, regenerated "
                               f"{n if n is None else f'{n:.4g}'}{rel}")
    return out


def main(argv: list[str] | None = None) -> int:
    """Print the tables; exit 1 if a README number disagrees with its study."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--dir", default=str(ROOT / "runs" / "reproduction"))
    parser.add_argument("--readme", default=str(ROOT / "README.md"))
    args = parser.parse_args(argv)
    regenerated = {}
    for name, title in STUDIES.items():
        lines, values = study_table(Path(args.dir) / name)
        regenerated[name] = values
        print(f"\n{name}: {title}\n")
        print("\n".join(lines))
    diffs = []
    for table, name in zip(readme_tables(Path(args.readme)), ("table1", "consistent"),
                           strict=False):
        diffs += compare(table, regenerated[name], name)
        print(f"\nREADME table {name}: {len(table)} rows, {4 * 2 * len(table)} numbers compared")
    print("\n" + ("every README number agrees with its study to the digits it prints"
                  if not diffs else
                  f"{len(diffs)} README number(s) differ beyond their printed digits:\n  "
                  + "\n  ".join(diffs)))
    return 1 if diffs else 0


if __name__ == "__main__":
    sys.exit(main())
