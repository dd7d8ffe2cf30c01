"""Where a cold start's compile time goes: per kernel, per callee, per compiler stage.

Runs one experiment in a fresh process with empty kernel caches (``NUMBA_CACHE_DIR`` and
``RTDIC_CACHE_DIR`` pointed at new temporary folders) and records numba's own compile events:
each function's compilation (inclusive, and exclusive of the callees it compiled), the time of
its compiler passes grouped by stage (type inference, the rest of the numba IR pipeline,
lowering to LLVM IR, LLVM optimisation and machine code), and the wall time of the run.

    python benchmarks/compile_profile.py                       # paper_contact.yaml
    python benchmarks/compile_profile.py configs/X.yaml --set plant.duration=1 --json out.json
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

#: numba pass names, grouped into the stages reported.
STAGES = {
    "nopython_type_inference": "type inference",
    "native_lowering": "lowering",
    "nopython_backend": "backend",
    "nopython_rewrites": "rewrites",
    "inline_inlinables": "IR inlining",
    "inline_closure_likes": "IR inlining",
    "inline_overloads": "IR inlining",
}


def _child(config: str, overrides: list[str], out: str) -> None:
    from numba.core import event

    stack: list[list] = []  # [name, t0, children_time, llvm_time, passes, pass depth]
    funcs: dict[str, dict] = defaultdict(lambda: {"n": 0, "inclusive_s": 0.0,
                                                  "exclusive_s": 0.0, "llvm_s": 0.0,
                                                  "stages": defaultdict(float)})
    llvm_t0: list[float] = []

    def fname(ev: event.Event) -> str:
        disp = (ev.data or {}).get("dispatcher")
        fn = getattr(disp, "py_func", None)
        return f"{fn.__module__}.{fn.__qualname__}" if fn is not None else "?"

    class Compile(event.Listener):
        def on_start(self, ev: event.Event) -> None:
            stack.append([fname(ev), time.perf_counter(), 0.0, 0.0, defaultdict(float),
                          len(pass_t0)])

        def on_end(self, ev: event.Event) -> None:
            name, t0, children, llvm, passes, _ = stack.pop()
            dt = time.perf_counter() - t0
            f = funcs[name]
            f["n"] += 1
            f.setdefault("signatures", []).append(str((ev.data or {}).get("args")))
            f["inclusive_s"] += dt
            f["exclusive_s"] += dt - children
            f["llvm_s"] += llvm
            for k, v in passes.items():
                f["stages"][k] += v
            if stack:
                stack[-1][2] += dt

    pass_t0: list[tuple[str, float]] = []

    class Pass(event.Listener):
        def on_start(self, ev: event.Event) -> None:
            pass_t0.append((ev.data["name"].split(" [")[0], time.perf_counter()))

        def on_end(self, ev: event.Event) -> None:
            name, t0 = pass_t0.pop()
            if stack and len(pass_t0) == stack[-1][5]:  # a pass of this function, not nested
                stack[-1][4][STAGES.get(name, "other passes")] += time.perf_counter() - t0

    class Llvm(event.Listener):
        def on_start(self, ev: event.Event) -> None:
            llvm_t0.append(time.perf_counter())

        def on_end(self, ev: event.Event) -> None:
            dt = time.perf_counter() - llvm_t0.pop()
            if stack and not llvm_t0:
                stack[-1][3] += dt

    event.register("numba:compile", Compile())
    event.register("numba:run_pass", Pass())
    event.register("numba:llvm_lock", Llvm())
    from rtdic.experiments import load_experiment

    t0 = time.perf_counter()
    exp = load_experiment(config, overrides)
    t_load = time.perf_counter() - t0
    t1 = time.perf_counter()
    exp.run()
    t_run = time.perf_counter() - t1
    import resource

    doc = {"config": config, "overrides": overrides, "load_s": t_load, "first_run_s": t_run,
           "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
           "functions": {k: {**v, "stages": dict(v["stages"])} for k, v in funcs.items()}}
    t2 = time.perf_counter()
    exp.run()
    doc["second_run_s"] = time.perf_counter() - t2
    warm = []
    for _ in range(5):
        t3 = time.perf_counter()
        exp.run()
        warm.append(time.perf_counter() - t3)
    doc["warm_run_s"] = sorted(warm)[2]  # the median of five
    Path(out).write_text(json.dumps(doc, indent=2))


def main() -> None:
    """Profile one cold start in a child process; print the table; write the JSON."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("config", nargs="?", default=str(ROOT / "configs" / "paper_contact.yaml"))
    ap.add_argument("--set", action="append", default=[])
    ap.add_argument("--json", default=None, help="write the figures here")
    ap.add_argument("--top", type=int, default=25)
    ap.add_argument("--child", default=None, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        _child(args.config, args.set, args.child)
        return
    with tempfile.TemporaryDirectory() as tmp:
        env = {**os.environ, "NUMBA_CACHE_DIR": f"{tmp}/numba", "RTDIC_CACHE_DIR": f"{tmp}/rtdic"}
        out = f"{tmp}/profile.json"
        t0 = time.perf_counter()
        subprocess.run([sys.executable, __file__, args.config,
                        *[a for s in args.set for a in ("--set", s)], "--child", out],
                       env=env, check=True)
        wall = time.perf_counter() - t0
        doc = json.loads(Path(out).read_text())
    doc["process_wall_s"] = wall
    doc["load_avg_1min"] = os.getloadavg()[0]
    funcs = sorted(doc["functions"].items(), key=lambda kv: -kv[1]["exclusive_s"])
    print(f"process {wall:.1f} s (load {doc['load_s']:.1f} s, first run {doc['first_run_s']:.1f}"
          f" s, second {doc['second_run_s']:.3f} s, warm median {doc['warm_run_s']:.3f} s), "
          f"peak RSS {doc['peak_rss_mb']:.0f} MB, "
          f"load average {doc['load_avg_1min']:.2f}")
    total = sum(f["exclusive_s"] for _, f in funcs)
    print(f"compile, all functions: {total:.1f} s exclusive; by function (exclusive s, "
          "inclusive s, count; stages):")
    for name, f in funcs[:args.top]:
        stages = ", ".join(f"{k} {v:.1f}" for k, v in sorted(f["stages"].items(),
                                                             key=lambda kv: -kv[1]) if v > 0.05)
        print(f"  {f['exclusive_s']:6.2f} {f['inclusive_s']:6.2f} {f['n']:3d}  {name}  "
              f"[{stages}; LLVM {f['llvm_s']:.1f}]")
    if args.json:
        Path(args.json).write_text(json.dumps(doc, indent=2) + "\n")


if __name__ == "__main__":
    main()
