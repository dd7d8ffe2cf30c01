"""Whether a change moved any result: every bundled config's summary.json at two versions.

    python benchmarks/summaries.py --before 23d79a5 [--after HEAD] [--configs a.yaml ...]

Checks both revisions out into temporary git worktrees (``--after`` defaults to the working
tree itself, uncommitted edits included), runs ``rtdic run CONFIG --no-plots`` for every
``configs/*.yaml`` with each version (its own sources on ``PYTHONPATH``, its own kernel cache),
and compares every number of each controller's ``summary.json`` entry, exactly (the wall
times excepted). Keys that only one version writes are listed, not compared. Writes the
comparison to ``benchmarks/summaries.json`` and exits 1 when a shared number differs.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: Numbers that measure the machine, not the result.
NOT_RESULTS = ("wall_time_s",)


def numbers(doc: object, prefix: str = "") -> dict[str, float]:
    """Every number in a JSON document, by its path (``a.b[2]``)."""
    out: dict[str, float] = {}
    if isinstance(doc, dict):
        for k, v in doc.items():
            out.update(numbers(v, f"{prefix}.{k}" if prefix else k))
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            out.update(numbers(v, f"{prefix}[{i}]"))
    elif isinstance(doc, int | float) and not isinstance(doc, bool):
        out[prefix] = float(doc)
    return out


def compare(before: dict, after: dict) -> dict:
    """Shared numbers that differ, and the keys only one side has."""
    a, b = numbers(before), numbers(after)

    def same(x: float, y: float) -> bool:
        return x == y or (math.isnan(x) and math.isnan(y))

    shared = [k for k in a if k in b and not any(s in k for s in NOT_RESULTS)]
    return {
        "compared": len(shared),
        "differ": {k: [a[k], b[k]] for k in shared if not same(a[k], b[k])},
        "only_before": sorted({k.split("[")[0] for k in set(a) - set(b)}),
        "only_after": sorted({k.split("[")[0] for k in set(b) - set(a)}),
    }


def _run(tree: Path, config: str, out: Path) -> dict:
    env = dict(os.environ, PYTHONPATH=str(tree), RTDIC_QUIET_COMPILE="1")
    cmd = [sys.executable, "-m", "rtdic.cli", "run", f"configs/{config}", "--out", str(out),
           "--no-plots", "--quiet", "--allow-divergence", "--force"]
    subprocess.run(cmd, cwd=tree, env=env, check=True, stdout=subprocess.DEVNULL)
    return json.loads((out / "summary.json").read_text())["controllers"]


def _worktree(rev: str, where: Path) -> Path:
    subprocess.run(["git", "worktree", "add", "-q", "--detach", str(where), rev], cwd=ROOT,
                   check=True)
    return where


def main() -> int:  # noqa: D103
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--before", required=True, help="git revision of the reference")
    p.add_argument("--after", default=None, help="git revision (default: the working tree)")
    p.add_argument("--configs", nargs="*", default=None, help="config file names (default all)")
    args = p.parse_args()
    configs = args.configs or sorted(c.name for c in (ROOT / "configs").glob("*.yaml"))
    with tempfile.TemporaryDirectory() as tmp:
        tmp_path = Path(tmp)
        trees = {"before": _worktree(args.before, tmp_path / "before"),
                 "after": ROOT if args.after is None else _worktree(args.after,
                                                                    tmp_path / "after")}
        try:
            report = {}
            for config in configs:
                runs = {side: _run(tree, config, tmp_path / "runs" / side / config)
                        for side, tree in trees.items()}
                report[config] = compare(runs["before"], runs["after"])
                r = report[config]
                print(f"{config}: {r['compared']} numbers compared, {len(r['differ'])} differ; "
                      f"new keys {r['only_after']}; gone {r['only_before']}", flush=True)
        finally:
            for tree in trees.values():
                if tree != ROOT:
                    subprocess.run(["git", "worktree", "remove", "--force", str(tree)],
                                   cwd=ROOT, check=False)
    doc = {"before": args.before, "after": args.after or "working tree", "configs": report}
    (ROOT / "benchmarks" / "summaries.json").write_text(json.dumps(doc, indent=1) + "\n")
    return 1 if any(r["differ"] for r in report.values()) else 0


if __name__ == "__main__":
    sys.exit(main())
