"""Studies: the same table on every executor, resumable, safe against failing points."""

import csv
import json
import os
import signal
import subprocess
import sys
import time

import pytest

from rtdic.experiments.output.results import load_run
from rtdic.experiments.studies.executors import DaskExecutor, PoolExecutor, SerialExecutor
from rtdic.experiments.studies.montecarlo import montecarlo_study
from rtdic.experiments.studies.report import report_study
from rtdic.experiments.studies.study import load_study, run_point, run_study
from rtdic.experiments.studies.sweep import grid_study, parse_vary
from rtdic.experiments.studies.table import arrow_table, study_rows
from tests.helpers import CONFIGS, ROOT

pa = pytest.importorskip("pyarrow")
pq = pytest.importorskip("pyarrow.parquet")

CONTACT = CONFIGS / "paper_contact.yaml"
ROBUST = CONFIGS / "paper_contact_robustness.yaml"
SHORT = ["duration=0.2", "metrics.steady_from=0.1"]
PERIOD = "controllers.*.period,controllers.proposed.delay,controllers.tdic.delay=0.005,0.001"
M_BAR = "controllers.proposed.m_bar,controllers.tdic.m_bar=0.01,0.1"


def grid():
    """A 2 x 2 grid of the paper's contact study, 0.2 s per point."""
    return grid_study(CONTACT, [parse_vary(PERIOD), parse_vary(M_BAR)], SHORT)


def table(folder):
    """The study folder's table as pyarrow reads its Parquet file."""
    report_study(folder, figures=False)
    return pq.read_table(folder / "table.parquet")


@pytest.fixture(scope="module")
def cluster():
    """A dask LocalCluster of 2 worker processes, closed after the module."""
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as c:
        yield c


@pytest.fixture(scope="module")
def local_results(tmp_path_factory):
    """The 2 x 2 grid and a 20-sample Monte Carlo study, each on a local pool of 2."""
    base = tmp_path_factory.mktemp("local")
    run_study(grid(), base / "grid", PoolExecutor(2))
    run_study(montecarlo_study(ROBUST, 20, 7, SHORT), base / "mc", PoolExecutor(2))
    return base


def test_dask_cluster_gives_the_local_pool_table_bit_for_bit(local_results, cluster, tmp_path):
    """A 2x2 grid and a 20-sample Monte Carlo on a dask LocalCluster equal the local pool's."""
    out = run_study(grid(), tmp_path / "grid", DaskExecutor(cluster.scheduler_address))
    assert out.computed == 4 and out.failed == 0
    assert table(tmp_path / "grid").equals(table(local_results / "grid"))
    mc = run_study(montecarlo_study(ROBUST, 20, 7, SHORT), tmp_path / "mc",
                   DaskExecutor(cluster.scheduler_address))
    assert mc.computed == 20
    t = table(tmp_path / "mc")
    assert t.num_rows == 60 and t.equals(table(local_results / "mc"))


def test_in_process_run_equals_the_pool(local_results, tmp_path):
    """The serial executor writes the same table as the pool."""
    run_study(grid(), tmp_path, SerialExecutor())
    assert table(tmp_path).equals(table(local_results / "grid"))


def test_table_has_a_column_per_component_and_csv_reads_back_exactly(local_results):
    """Vectors become one column per axis or joint; CSV numbers equal the Parquet floats."""
    folder = local_results / "mc"
    t = table(folder)
    for col in ("rms_eta.x", "rms_eta.y", "rms_x_minus_ideal.y", "max_abs_tau.j1",
                "payload_xyz.z", "wall_offset.y", "initial_offset.1", "delay_periods"):
        assert col in t.column_names
    with open(folder / "table.csv") as f:
        rows = list(csv.DictReader(f))
    assert [float(r["rms_eta.x"]) for r in rows] == t.column("rms_eta.x").to_pylist()


def test_an_interrupted_study_resumes_with_only_the_missing_points(local_results, tmp_path):
    """Ctrl-C after two points keeps them; the rerun computes the other two; same table."""
    calls = []

    def stop_on_third(task):
        calls.append(task["key"])
        if len(calls) == 3:
            raise KeyboardInterrupt
        return run_point(task)

    with pytest.raises(KeyboardInterrupt):
        run_study(grid(), tmp_path, SerialExecutor(), task_fn=stop_on_third)
    assert len(list((tmp_path / "points").glob("*.json"))) == 2
    again = run_study(grid(), tmp_path, SerialExecutor())
    assert (again.computed, again.skipped) == (2, 2)
    assert table(tmp_path).equals(table(local_results / "grid"))


def test_a_killed_study_loses_only_the_points_in_flight(tmp_path):
    """SIGKILL of `rtdic sweep` mid-study, then the same command finishes only the rest."""
    cmd = [sys.executable, "-m", "rtdic.cli", "sweep", str(CONTACT), "--vary", PERIOD,
           "--vary", M_BAR, "--set", "duration=1.5", "--set", "metrics.steady_from=0.5",
           "--jobs", "1", "--quiet", "--no-plots", "--out", str(tmp_path)]
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, start_new_session=True)
    points = tmp_path / "points"
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and not list(points.glob("*.json")):
        time.sleep(0.02)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    done = len(list(points.glob("*.json")))
    assert 1 <= done < 4
    out = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert f"{4 - done} point(s) computed, {done} found done" in out.stdout
    meta, results = load_study(tmp_path)
    assert all(r is not None and r["status"] == "ok" for r in results)


def test_failing_points_are_recorded_and_the_study_goes_on(tmp_path):
    """A point that cannot be built is an error row with its reason; the others run."""
    study = grid_study(CONTACT, [parse_vary("controllers.tdic.delay=0.005,0.0075")], SHORT)
    out = run_study(study, tmp_path)
    assert (out.computed, out.failed) == (2, 1)
    rows = report_study(tmp_path).rows
    bad = [r for r in rows if r["status"] == "error"]
    assert len(bad) == 3 and "whole multiple" in bad[0]["reason"]
    assert bad[0]["rms_eta.x"] is None
    assert arrow_table(rows).column("rms_eta.x").null_count == 3


def test_a_changed_study_does_not_reuse_stale_points(tmp_path):
    """Points are keyed by the file and their overrides: other overrides give new points."""
    run_study(grid(), tmp_path)
    other = grid_study(CONTACT, [parse_vary(PERIOD), parse_vary(M_BAR)],
                       ["duration=0.3", "metrics.steady_from=0.1"])
    out = run_study(other, tmp_path)
    assert (out.computed, out.skipped) == (4, 0)


def test_keep_runs_writes_each_points_run_folder(tmp_path):
    """With keep_runs each point has a complete run folder under runs/KEY."""
    study = montecarlo_study(ROBUST, 2, 0, SHORT)
    run_study(study, tmp_path, keep_runs=True)
    meta, results = load_study(tmp_path)
    for p in meta["points"]:
        run = load_run(tmp_path / "runs" / p["key"])
        assert set(run.logs) == {"proposed", "tdic", "impedance"}
        assert run.summary["config"]["plant"]["seed"] == p["labels"]["plant_seed"]


def test_reports_draw_the_study_figures(local_results):
    """A two-axis sweep draws a heat map per metric; a Monte Carlo study its distributions."""
    names = {f.name for f in report_study(local_results / "grid").files}
    assert {"heatmap_rms_x_minus_ideal.png", "heatmap_rms_eta.png"} <= names
    assert "montecarlo.png" in {f.name for f in report_study(local_results / "mc").files}
    meta, results = load_study(local_results / "grid")
    assert len(study_rows(meta, results)) == 12
    assert json.loads((local_results / "grid" / "study.json").read_text())["kind"] == "sweep"
