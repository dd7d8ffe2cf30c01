"""Study throughput: points per minute of the README's 12-point contact grid, pool vs Dask.

    python benchmarks/study_throughput.py [--quick]     (also run by benchmarks/run.py)

The grid is the README's first reproduction sweep (``configs/paper_contact.yaml``, period = h
in {5, 1, 0.5} ms × M̄_x in {0.01, 0.03, 0.1, 0.5}, 10 s each; ``--quick``: 2 s each), run
through :func:`rtdic.experiments.studies.study.run_study` into a fresh study folder on

* the local pool (``--jobs 2``): the pool's start is part of the study's wall time;
* a Dask ``LocalCluster`` of 2 worker processes: its start-up is timed apart (a cluster
  serves many studies), then the study on its fresh workers (which first load the compiled
  kernels, once per process), then the same study again on the now warm workers.

Overhead per point, as a fraction of its run time: ``(workers · wall − Σ t_i) / Σ t_i``, with
``t_i`` the point's own wall time in its worker (build, simulate, summarise). It counts
everything that is not a point's work: dispatch, pickling, result files, and the idle tail
when fewer points than workers are left.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from rtdic.experiments.studies.executors import DaskExecutor, PoolExecutor  # noqa: E402
from rtdic.experiments.studies.study import run_study  # noqa: E402
from rtdic.experiments.studies.sweep import grid_study, parse_vary  # noqa: E402

P = "controllers.*.period,controllers.proposed.delay,controllers.tdic.delay=0.005,0.001,0.0005"
M = "controllers.proposed.m_bar,controllers.tdic.m_bar=0.01,0.03,0.1,0.5"
TARGET_OVERHEAD = 0.10


def _measure(executor, duration: float | None) -> dict:  # noqa: ANN001
    over = [] if duration is None else [f"duration={duration}",
                                        f"metrics.steady_from={duration / 2}"]
    study = grid_study(ROOT / "configs" / "paper_contact.yaml", [parse_vary(P), parse_vary(M)],
                       over)
    workers = executor.workers
    with tempfile.TemporaryDirectory() as tmp:
        started = time.perf_counter()
        out = run_study(study, Path(tmp) / "grid", executor)
        wall = time.perf_counter() - started
    work = sum(r["timing"]["wall_s"] for r in out.results)
    simulate = sum(r["timing"].get("simulate_s", 0.0) for r in out.results)
    longest = max(r["timing"]["wall_s"] for r in out.results)
    return {"points": len(out.results), "workers": workers, "wall_s": wall,
            "points_per_min": 60 * len(out.results) / wall, "point_work_s": work,
            "point_simulate_s": simulate, "longest_point_s": longest,
            "overhead_fraction": (workers * wall - work) / work,
            "failed": out.failed}


def study_throughput(quick: bool = False) -> dict:
    """The 12-point grid on a local pool of 2 and on a Dask LocalCluster of 2."""
    duration = 2.0 if quick else None
    res = {"grid": "README contact grid, 3 periods x 4 M_bar", "duration_s": duration or 10.0}
    res["local_pool"] = _measure(PoolExecutor(2), duration)
    from distributed import LocalCluster

    started = time.perf_counter()
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster:
        res["dask_startup_s"] = time.perf_counter() - started
        # fresh workers first load the compiled kernels (once per process), then warm ones
        res["dask_local_cluster"] = _measure(DaskExecutor(cluster.scheduler_address), duration)
        res["dask_warm_workers"] = _measure(DaskExecutor(cluster.scheduler_address), duration)
    return res


def print_throughput(res: dict) -> None:
    """The throughput as a Markdown table."""
    print(f"\nstudy throughput: {res['grid']}, {res['duration_s']:g} s per point")
    print("| executor | workers | wall [s] | points/min | Σ point time [s] | longest point [s] "
          "| overhead per point / its run time |")
    print("|---|---|---|---|---|---|---|")
    for key in ("local_pool", "dask_local_cluster", "dask_warm_workers"):
        r = res[key]
        print(f"| {key} | {r['workers']} | {r['wall_s']:.1f} | {r['points_per_min']:.0f} | "
              f"{r['point_work_s']:.1f} | {r['longest_point_s']:.1f} | "
              f"{100 * r['overhead_fraction']:.1f} % |")
    print(f"(Dask LocalCluster start-up, not in its wall time: {res['dask_startup_s']:.1f} s)")


def main(argv: list[str] | None = None) -> int:
    """Measure, print, and write benchmarks/study_throughput.json."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="2 s per point instead of 10 s")
    parser.add_argument("--out", default=str(ROOT / "benchmarks" / "study_throughput.json"))
    args = parser.parse_args(argv)
    res = study_throughput(args.quick)
    print_throughput(res)
    Path(args.out).write_text(json.dumps(res, indent=1) + "\n")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
