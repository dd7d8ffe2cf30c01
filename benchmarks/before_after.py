"""Closed-loop speed of two versions of rtdic, measured in the same session, alternately.

    python benchmarks/before_after.py --before 9ffffaf [--rounds 2] [--repeats 3]

Checks the ``--before`` commit out into a temporary git worktree and runs the same closed-loop
cases (``benchmarks/run.py``'s :func:`closed_loop`: every controller of a study, median of
``--repeats`` runs after a warm-up) in a fresh process of each version, alternating
before/after ``--rounds`` times so that both see the same machine state; each version uses its
own kernel cache (keyed by its sources), compiled before its first timed run. Writes every
round, the per-case medians over the rounds, the machine and the load average before and
after each process to ``benchmarks/before_after.json``.

Cases: the paper's contact study at 1 kHz and the Panda wall study on the Pinocchio engine,
and the Panda table study and the paper study on the MuJoCo engine (whatever each version's
config and engine make of them: before issue 22 the MuJoCo engine ran in the python loop).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

CASES = {
    "paper_1khz": ("paper_contact.yaml", "AT_1KHZ"),
    "panda_wall": ("panda_wall.yaml", ""),
    "panda_table": ("panda_table.yaml", ""),
    "paper_1khz_mujoco": ("paper_contact.yaml", "AT_1KHZ+mujoco"),
}


def _child(root: str, repeats: int) -> None:
    """Run every case on the rtdic found at ``root``; print one JSON line."""
    sys.path.insert(0, root)
    os.chdir(root)
    import rtdic
    from benchmarks.run import AT_1KHZ, CONFIGS, closed_loop

    assert rtdic.__file__.startswith(root), rtdic.__file__
    load0 = os.getloadavg()
    rows = {}
    for key, (config, extra) in CASES.items():
        overrides = (AT_1KHZ if extra.startswith("AT_1KHZ") else []) + (
            ["plant.engine=mujoco"] if extra.endswith("mujoco") else [])
        r = closed_loop(CONFIGS / config, overrides, repeats)
        rows[key] = {name: c["rtf"] for name, c in r["controllers"].items()}
        rows[key]["study"] = r["study_rtf"]
        rows[key]["loops"] = sorted({c.get("loop", "") for c in r["controllers"].values()})
    print(json.dumps({"load_start": load0, "load_end": os.getloadavg(), "rows": rows}))


def _run(root: Path, repeats: int) -> dict:
    env = dict(os.environ, RTDIC_QUIET_COMPILE="1")
    out = subprocess.run([sys.executable, __file__, "--child", str(root), "--repeats",
                          str(repeats)], capture_output=True, text=True, env=env, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    """Compare the two versions and write the JSON."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--before", required=False, help="the git commit to compare against")
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "before_after.json"))
    ap.add_argument("--child", default=None, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        _child(args.child, args.repeats)
        return
    if not args.before:
        ap.error("--before is required")
    sys.path.insert(0, str(ROOT))
    from benchmarks.run import machine

    head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, text=True,
                          capture_output=True, check=True).stdout.strip()
    with tempfile.TemporaryDirectory() as tmp:
        before = Path(tmp) / "before"
        subprocess.run(["git", "worktree", "add", "--detach", "-f", str(before), args.before],
                       cwd=ROOT, check=True, capture_output=True)
        try:
            versions = {"before": before, "after": ROOT}
            for root in versions.values():  # compile both versions' kernels first (untimed)
                _run(root, 1)
            rounds = []
            for i in range(args.rounds):
                for name, root in versions.items():
                    res = _run(root, args.repeats)
                    rounds.append({"version": name, "round": i, **res})
                    print(name, i, {k: round(v["study"], 1) for k, v in res["rows"].items()},
                          "load", [round(x, 2) for x in res["load_end"]], flush=True)
        finally:
            subprocess.run(["git", "worktree", "remove", "--force", str(before)], cwd=ROOT,
                           check=False, capture_output=True)
    medians: dict = {}
    for name in ("before", "after"):
        mine = [r for r in rounds if r["version"] == name]
        medians[name] = {case: {ctrl: statistics.median(r["rows"][case][ctrl] for r in mine)
                                for ctrl in mine[0]["rows"][case] if ctrl != "loops"}
                         for case in CASES}
        for case in CASES:
            medians[name][case]["loops"] = mine[0]["rows"][case]["loops"]
    result = {"before": args.before, "after": head, "machine": machine(), "rounds": rounds,
              "median": medians}
    Path(args.out).write_text(json.dumps(result, indent=1))
    print(f"| case | controller | before ({args.before}) | after ({head}) | after / before |")
    print("|---|---|---|---|---|")
    for case in CASES:
        for ctrl, b in medians["before"][case].items():
            if ctrl == "loops":
                continue
            a = medians["after"][case][ctrl]
            print(f"| {case} | {ctrl} | {b:.1f}× | {a:.1f}× | {a / b:.2f} |")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
