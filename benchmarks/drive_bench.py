"""``rtdic drive`` against ``rtdic robot --clock realtime``: how well a 1-4 kHz loop keeps time.

    python benchmarks/drive_bench.py [--seconds 60] [--rates 1000 2000 4000] [--out FILE]

For each control rate, with and without ``SCHED_FIFO`` (``--no-realtime`` on both processes),
runs the paper's tuned contact study (``configs/paper_contact_tuned.yaml``, TDIC and the
proposed law's period and delay set to one cycle, the plant step half a cycle) for
``--seconds`` of real time and records, from the two run folders:

* the drive's busy time per cycle (safety check + law + write) p50/p99/p99.9/max, its deadline
  misses, the longest run of them, cycles without a new state (stale), the controller's share
  of the period;
* the robot's own view: missed cycles (no command in time), late commands, its overruns, how
  late each state left against its clock and how long each command took to come back (p50,
  p99, max);
* the cause of each miss, from the two logs: ``robot late`` (the state left > 25 % of a period
  after its time: the robot process was held), ``drive late`` (the state was on time but the
  command came back after the window), or ``lost`` (no command at all for that cycle);
* rms(x − x_ideal) against the offline run (``rtdic run`` of the same config).

Not a test: the figures depend on the machine and its load (recorded).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from rtdic.robot_io.process import RobotProcess, start_robot

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "configs" / "paper_contact_tuned.yaml"
CONTROLLER = "proposed"


def _sets(rate: float, seconds: float) -> list[str]:
    T = 1.0 / rate
    out = [f"duration={seconds}", f"metrics.steady_from={min(5.0, seconds / 2)}",
           f"plant.dt={T / 2}"]
    for name in ("proposed", "tdic", "impedance"):
        out += [f"controllers.{name}.period={T}"]
        if name != "impedance":
            out += [f"controllers.{name}.delay={T}"]
    return [a for kv in out for a in ("--set", kv)]


def _robot(sets: list[str], out: Path, fifo: bool) -> RobotProcess:
    return start_robot(CONFIG, [], *sets, "--clock", "realtime", "--out", str(out),
                       "--no-plots", *([] if fifo else ["--no-realtime"]), timeout=300)


def _offline(sets: list[str], out: Path) -> list[float]:
    subprocess.run([sys.executable, "-m", "rtdic.cli", "run", str(CONFIG), *sets, "--controller",
                    CONTROLLER, "--out", str(out), "--no-plots", "--quiet"], check=True,
                   capture_output=True, timeout=1800)
    return json.loads((out / "summary.json").read_text())["controllers"][CONTROLLER][
        "rms_x_minus_ideal"]


def _pct(a: np.ndarray) -> dict[str, float]:
    a = a[np.isfinite(a)]
    if a.size == 0:
        return {}
    p50, p99 = np.percentile(a, [50, 99])
    return {"p50": float(p50), "p99": float(p99), "max": float(a.max())}


def one(rate: float, seconds: float, fifo: bool, tmp: Path) -> dict:
    """One drive against one robot; the figures of both sides."""
    from rtdic.experiments import load_run

    sets = _sets(rate, seconds)
    tag = f"{int(rate)}hz-{'fifo' if fifo else 'other'}"
    robot = _robot(sets, tmp / f"robot-{tag}", fifo)
    drive = subprocess.run(
        [sys.executable, "-m", "rtdic.cli", "drive", str(CONFIG), *sets, "--robot",
         robot.address, "--token", robot.token, "--controller", CONTROLLER, "--out",
         str(tmp / f"drive-{tag}"), "--no-plots", *([] if fifo else ["--no-realtime"])],
        capture_output=True, text=True, timeout=seconds * 3 + 300)
    robot.finish(timeout=120)
    d = load_run(tmp / f"drive-{tag}")
    c = d.summary["controllers"][CONTROLLER]
    log = d.logs[CONTROLLER]
    plant = load_run(tmp / f"robot-{tag}")
    r = plant.logs["robot"]
    robot_info = plant.summary["controllers"]["robot"]["robot"]
    T_us = 1e6 / rate
    n = min(len(log["t"]), len(r["t"]))
    late_state = r["robot_send_late_us"][:n] > 0.25 * T_us
    cmd = r["robot_command_us"][:n]
    window = 0.8 * T_us
    missed = ~(cmd <= window)
    causes = {"robot late": int(np.sum(missed & late_state)),
              "drive late": int(np.sum(missed & ~late_state & np.isfinite(cmd))),
              "lost": int(np.sum(missed & ~late_state & ~np.isfinite(cmd)))}
    tm = c["timing"]
    return {
        "rate_hz": rate, "sched_fifo": fifo, "seconds": seconds, "exit": drive.returncode,
        "reason": c.get("reason", ""), "tripped": c["safety"]["tripped"],
        "drive": {k: tm.get(k) for k in ("cycles", "p50_us", "p99_us", "p99_9_us", "max_us",
                                         "misses", "miss_rate", "longest_miss_run",
                                         "stale_cycles", "compute_p50_us", "compute_p99_us",
                                         "controller_share_p50", "steal_ms")},
        "realtime": c["realtime"],
        "robot": {**{k: c["driver"].get("robot", {}).get(k) for k in
                     ("cycles", "missed", "late")},
                  "overruns": robot_info["overruns"],
                  "state_late_us": _pct(r["robot_send_late_us"][:n]),
                  "command_after_state_us": _pct(cmd)},
        "miss_causes": causes,
        "miss_rate_robot": float(np.mean(missed)),
        "rms_x_minus_ideal": c["rms_x_minus_ideal"],
    }


def main() -> None:
    """Run the grid; print a table; write the JSON."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--rates", type=float, nargs="+", default=[1000.0, 2000.0, 4000.0])
    ap.add_argument("--modes", nargs="+", choices=["fifo", "other"], default=["fifo", "other"],
                    help="with SCHED_FIFO (and mlockall), with the default scheduler, or both")
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "drive_bench.json"))
    args = ap.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as tmp_s:
        tmp = Path(tmp_s)
        for rate in args.rates:
            offline = _offline(_sets(rate, args.seconds), tmp / f"offline-{int(rate)}")
            for fifo in [m == "fifo" for m in args.modes]:
                load0 = os.getloadavg()[0]
                t0 = time.time()
                row = one(rate, args.seconds, fifo, tmp)
                row["offline_rms_x_minus_ideal"] = offline
                row["load_avg_1min_before"] = load0
                row["wall_s"] = time.time() - t0
                rows.append(row)
                d, rb = row["drive"], row["robot"]
                print(f"{int(rate):5d} Hz {'FIFO ' if fifo else 'OTHER'}: busy p50 "
                      f"{d['p50_us']:.0f} p99 {d['p99_us']:.0f} p99.9 {d['p99_9_us']:.0f} max "
                      f"{d['max_us']:.0f} µs; drive misses {d['misses']} "
                      f"({100 * (d['miss_rate'] or 0):.3f} %), robot missed {rb['missed']} "
                      f"({100 * row['miss_rate_robot']:.3f} %) {row['miss_causes']}; share "
                      f"{100 * (d['controller_share_p50'] or 0):.1f} %; steal {d['steal_ms']} ms; "
                      f"rms "
                      f"{row['rms_x_minus_ideal']} vs offline {offline}; "
                      f"{row['reason'] or 'finished'}", flush=True)
    doc = {"machine": {"cpus": os.cpu_count(), "uname": " ".join(os.uname())},
           "config": str(CONFIG.relative_to(ROOT)), "controller": CONTROLLER, "rows": rows}
    Path(args.out).write_text(json.dumps(doc, indent=2) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
