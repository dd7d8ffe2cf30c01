"""Studies under faults (issue 20): Ctrl-C, a killed Dask worker, edited input files.

Ctrl-C keeps what finished, a killed worker changes nothing, changed inputs are new points.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from rtdic.experiments.studies.executors import DaskExecutor, SerialExecutor
from rtdic.experiments.studies.report import report_study
from rtdic.experiments.studies.study import load_study, lost_point, run_point, run_study
from rtdic.experiments.studies.sweep import grid_study, parse_vary
from tests.helpers import CONFIGS, ROOT

CONTACT = CONFIGS / "paper_contact.yaml"
SHORT = ["duration=0.2", "metrics.steady_from=0.1"]
M_BAR = "controllers.proposed.m_bar,controllers.tdic.m_bar=0.01,0.1"
K_M = "impedance.K_m=60,80"


def _grid(config: Path = CONTACT):
    return grid_study(config, [parse_vary(M_BAR), parse_vary(K_M)], SHORT)


def _table(folder: Path) -> str:
    report_study(folder, figures=False)
    return (folder / "table.csv").read_text()


@pytest.fixture(scope="module")
def undisturbed(tmp_path_factory):
    """The 2 x 2 grid run in this process: the table every other run must equal."""
    folder = tmp_path_factory.mktemp("undisturbed")
    run_study(_grid(), folder, SerialExecutor())
    return _table(folder)


def _sweep(out: Path, *extra: str) -> list[str]:
    return [sys.executable, "-m", "rtdic.cli", "sweep", str(CONTACT), "--vary", M_BAR,
            "--vary", K_M, *[a for kv in SHORT for a in ("--set", kv)], "--jobs", "1",
            "--no-plots", "--out", str(out), *extra]


def _env(hold: str | None = None) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith("RTDIC_HOLD")}
    env.update(PYTHONPATH=str(ROOT), PYTHONUNBUFFERED="1")
    if hold:
        env["RTDIC_HOLD"], env["RTDIC_HOLD_TIMEOUT"] = hold, "240"
    return env


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_ctrl_c_keeps_the_finished_points_and_the_rerun_resumes(undisturbed, tmp_path, sig):
    """A signal to `rtdic sweep` after its first point keeps it (a table, a message), 130/143."""
    out = tmp_path / "study"
    proc = subprocess.Popen(_sweep(out, "--quiet"), env=_env("study"), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    end = time.monotonic() + 240
    seen = []
    while not seen or "rtdic: holding in phase study" not in seen[-1]:
        seen.append(proc.stderr.readline())  # type: ignore[union-attr]
        assert proc.poll() is None and time.monotonic() < end, "".join(seen)
    proc.send_signal(sig)
    _, stderr = proc.communicate(timeout=120)
    assert proc.returncode == {signal.SIGINT: 130, signal.SIGTERM: 143}[sig], stderr
    assert f"interrupted: 1 of 4 point(s) finished and kept in {out / 'points'}" in stderr
    assert "rerun the same command to resume with the other 3" in stderr
    assert len((out / "table.csv").read_text().splitlines()) == 1 + 3  # 1 point x 3 controllers
    again = subprocess.run(_sweep(out, "--quiet"), env=_env(), capture_output=True, text=True,
                           timeout=300)
    assert again.returncode == 0, again.stderr
    assert "3 point(s) computed, 1 found done" in again.stdout
    assert _table(out) == undisturbed


def _kill_my_worker_once(task):
    """The point function of a study whose first point's worker is SIGKILLed, once."""
    marker = Path(task["run_dir"]).parent / "killed"
    try:
        fd = os.open(marker, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
    except FileExistsError:  # the retry, on a new worker: run the point
        return run_point({**task, "run_dir": None})
    os.close(fd)
    os.kill(os.getpid(), signal.SIGKILL)  # mid-point, as an OOM killer or a node loss would
    raise AssertionError("not reached")


def test_a_dask_worker_killed_mid_study_changes_nothing(undisturbed, tmp_path):
    """A SIGKILLed Dask worker: its point reruns elsewhere; the table equals an undisturbed one."""
    pytest.importorskip("distributed")
    out = tmp_path / "study"
    tasks_dir = tmp_path / "scratch"
    tasks_dir.mkdir()
    executor = DaskExecutor(jobs=2)
    study = _grid()
    outcome = run_study(study, out, executor, task_fn=_with_run_dir(tasks_dir))
    assert (outcome.computed, outcome.failed) == (4, 0)
    assert (tasks_dir / "killed").exists()  # a worker was killed, and the study went on
    assert _table(out) == undisturbed


class _with_run_dir:  # noqa: N801 - a picklable partial
    """``task_fn`` for run_study: the task with a scratch folder for the kill markers."""

    def __init__(self, scratch: Path):
        self.scratch = scratch

    def __call__(self, task):
        return _kill_my_worker_once({**task, "run_dir": str(self.scratch / task["key"])})


def test_an_edited_urdf_makes_new_points_and_is_named(tmp_path, capsys):
    """Issue 20 item 14: a point's key covers the URDF's contents; the rerun says what changed."""
    robots = tmp_path / "robots" / "two_link"
    shutil.copytree(ROOT / "robots" / "two_link", robots)
    config = tmp_path / "configs" / "exp.yaml"
    config.parent.mkdir()
    config.write_text(CONTACT.read_text())
    study = tmp_path / "study"
    first = run_study(_grid(config), study)
    assert first.computed == 4 and first.changed == ()
    urdf = robots / "two_link.urdf"
    urdf.write_text(urdf.read_text().replace('<mass value="0.7"', '<mass value="0.75"'))
    again = run_study(_grid(config), study)
    assert (again.computed, again.skipped) == (4, 0)
    assert again.changed == (f"{urdf} changed since the last run: 4 point(s) recomputed",)
    meta, results = load_study(study)
    assert all(r is not None for r in results)
    assert run_study(_grid(config), study).computed == 0  # unchanged since: all found


def test_a_point_whose_worker_was_lost_is_rerun(undisturbed, tmp_path):
    """A point recorded as lost (KilledWorker after the retries) is computed by the rerun."""
    calls = []

    def lose_the_first(task):
        calls.append(task["key"])
        if len(calls) == 1:
            return lost_point(task, RuntimeError("KilledWorker"))
        return run_point(task)

    first = run_study(_grid(), tmp_path, SerialExecutor(), task_fn=lose_the_first)
    assert first.failed == 1
    again = run_study(_grid(), tmp_path, SerialExecutor())
    assert (again.computed, again.skipped, again.failed) == (1, 3, 0)
    assert _table(tmp_path) == undisturbed
