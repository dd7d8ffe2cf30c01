"""Signals during ``rtdic run``: Ctrl-C and SIGTERM keep what was computed, SIGKILL never mixes.

Each test runs the real command in a subprocess and signals it in one phase:

* while simulating (the progress bar has started): SIGINT and SIGTERM save an incomplete run
  folder (``summary.json`` says ``interrupted``; the finished controllers' logs, the
  interrupted one's up to its last sample) and exit 130 / 143; SIGKILL leaves the previous
  run folder as it was;
* after every simulation finished (before or while saving: the hidden ``.NAME.new-*`` folder
  exists): SIGINT and SIGTERM save the finished simulations without figures, marked
  ``interrupted while saving``; a second one abandons that save (the previous folder stays);
  SIGKILL leaves the previous folder and a hidden ``.NAME.new-*``, which the next run removes.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from rtdic.experiments import load_run
from tests.helpers import PAPER_CONTACT

# long enough to be mid-simulation for seconds (fine plant step), short log (5 ms period)
SLOW = ["duration=40", "plant.dt=0.0001", "metrics.steady_from=0.0"]
SHORT = ["duration=0.2", "metrics.steady_from=0.0"]
EXIT = {signal.SIGINT: 130, signal.SIGTERM: 143, signal.SIGKILL: -signal.SIGKILL}


def _command(out: Path, overrides: list[str], *extra: str) -> list[str]:
    sets = [a for kv in overrides for a in ("--set", kv)]
    return [sys.executable, "-m", "rtdic.cli", "run", str(PAPER_CONTACT), *sets, "--out", str(out),
            *extra]


def _env(hold: str | None = None) -> dict[str, str]:
    """The environment of a run; ``hold``: hold it in that phase (``output.phase``)."""
    env = {k: v for k, v in os.environ.items() if not k.startswith("RTDIC_HOLD")}
    env["PYTHONUNBUFFERED"] = "1"
    if hold is not None:
        env["RTDIC_HOLD"], env["RTDIC_HOLD_TIMEOUT"] = hold, "240"
    return env


def _held(proc: subprocess.Popen, phase: str, timeout: float = 240) -> list[str]:
    """Read the run's stderr until it says it holds in ``phase``; the lines read."""
    seen: list[str] = []

    def holding() -> bool:
        line = proc.stderr.readline()  # type: ignore[union-attr]
        seen.append(line)
        return f"rtdic: holding in phase {phase}" in line

    _wait_for(holding, proc, timeout)
    return seen


@pytest.fixture(scope="module")
def previous(tmp_path_factory):
    """A complete earlier run folder (figures skipped) and its summary, to be preserved."""
    out = tmp_path_factory.mktemp("signals") / "run"
    done = subprocess.run(_command(out, SHORT, "--quiet", "--no-plots"), env=_env(),
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    return out, (out / "summary.json").read_text()


def _fresh_copy(previous, tmp_path) -> Path:
    import shutil

    out = tmp_path / "run"
    shutil.copytree(previous[0], out)
    return out


def _wait_for(predicate, proc, timeout: float) -> None:
    end = time.monotonic() + timeout
    while not predicate():
        if proc.poll() is not None:
            pytest.fail(f"rtdic exited ({proc.returncode}) before the phase was reached")
        if time.monotonic() > end:
            proc.kill()
            pytest.fail("the phase was not reached in time")
        time.sleep(0.002)


def _signal_while_simulating(out: Path, sig: signal.Signals) -> subprocess.CompletedProcess:
    proc = subprocess.Popen(_command(out, SLOW, "--no-plots"), env=_env("simulating"),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    # held inside the first controller's loop, after its first progress step
    seen = _held(proc, "simulating")
    proc.send_signal(sig)
    stdout, stderr = proc.communicate(timeout=120)
    return subprocess.CompletedProcess(proc.args, proc.returncode, stdout, "".join(seen) + stderr)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_interrupt_while_simulating_keeps_what_was_computed(previous, tmp_path, sig):
    """Ctrl-C / SIGTERM mid-run: an incomplete run folder replaces the previous one, whole."""
    out = _fresh_copy(previous, tmp_path)
    done = _signal_while_simulating(out, sig)
    assert done.returncode == EXIT[sig], done.stderr
    assert "interrupted: saving what was computed" in done.stderr
    run = load_run(out)
    interrupted = run.summary["interrupted"]
    assert interrupted["partial"], interrupted  # the controller that was running
    kept = interrupted["partial"] + [n for n in run.logs if n not in interrupted["partial"]]
    assert set(run.logs) == set(kept)
    for name, log in run.logs.items():
        c = run.summary["controllers"][name]
        assert c["samples"] == len(log["t"]) > 0
        assert c["interrupted"] == (name in interrupted["partial"])
        assert np.all(np.isfinite(log["q"]))
    partial = interrupted["partial"][0]
    assert run.summary["controllers"][partial]["reason"].startswith("interrupted at t = ")
    assert len(run.logs[partial]["t"]) < 40 / 0.005  # stopped before the end
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no leftovers


def test_sigkill_while_simulating_leaves_the_previous_run(previous, tmp_path):
    """SIGKILL mid-run: nothing was written, the previous run folder is as it was."""
    out = _fresh_copy(previous, tmp_path)
    done = _signal_while_simulating(out, signal.SIGKILL)
    assert done.returncode == EXIT[signal.SIGKILL]
    assert (out / "summary.json").read_text() == previous[1]
    load_run(out)


def test_sigkill_while_saving_leaves_the_previous_run(previous, tmp_path):
    """SIGKILL while the new folder is being written: the previous run folder is intact."""
    out = _fresh_copy(previous, tmp_path)
    proc = subprocess.Popen(_command(out, SHORT, "--quiet"), env=_env("saving"),
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    _held(proc, "saving")  # the hidden .run.new-* folder exists, nothing written into it yet
    assert any(p.name.startswith(".run.new-") for p in tmp_path.iterdir())
    proc.send_signal(signal.SIGKILL)
    _, stderr = proc.communicate(timeout=120)
    assert proc.returncode == EXIT[signal.SIGKILL], stderr
    assert (out / "summary.json").read_text() == previous[1]
    assert json.loads(previous[1])["controllers"].keys() == load_run(out).logs.keys()
    leftovers = [p for p in tmp_path.iterdir() if p.name.startswith(".")]
    assert all(p.name.startswith(".run.new-") for p in leftovers)  # hidden, never `run`


@pytest.mark.parametrize("hold", ["simulated", "saving"])
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_signal_after_the_simulations_still_saves_them(previous, tmp_path, sig, hold):
    """Issue 20 item 6: a signal once every simulation finished saves them, marked, no figures."""
    out = _fresh_copy(previous, tmp_path)
    proc = subprocess.Popen(_command(out, SHORT), env=_env(hold), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    seen = _held(proc, hold)
    proc.send_signal(sig)
    _, stderr = proc.communicate(timeout=120)
    stderr = "".join(seen) + stderr
    assert proc.returncode == EXIT[sig], stderr
    assert "interrupted after every simulation had finished" in stderr
    assert f"interrupted while saving: no figures): {out}" in stderr
    run = load_run(out)
    assert run.summary["interrupted"] == {"partial": [], "not_run": [], "while": "saving"}
    assert run.logs.keys() == json.loads(previous[1])["controllers"].keys()
    before = load_run(previous[0]).logs  # the same config, run to its end: bit-identical logs
    for name, log in run.logs.items():
        np.testing.assert_array_equal(log["q"], before[name]["q"])
        np.testing.assert_array_equal(log["t"], before[name]["t"])
    assert not list(out.glob("*.png"))
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


def test_second_signal_abandons_the_rescue_save(previous, tmp_path):
    """Ctrl-C while saving, then Ctrl-C during the save of the logs: the previous run stays."""
    out = _fresh_copy(previous, tmp_path)
    proc = subprocess.Popen(_command(out, SHORT, "--quiet"), env=_env("saving,rescuing"),
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    seen = _held(proc, "saving")
    proc.send_signal(signal.SIGINT)
    seen += _held(proc, "rescuing")
    proc.send_signal(signal.SIGINT)
    _, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 130, "".join(seen) + stderr
    assert f"abandoned: {out} is as it was before this run" in stderr
    assert (out / "summary.json").read_text() == previous[1]
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


def test_a_later_run_removes_what_a_killed_save_left(previous, tmp_path):
    """Issue 20 item 5: the .run.new-* of a SIGKILLed save is removed by the next run, said so."""
    out = _fresh_copy(previous, tmp_path)
    proc = subprocess.Popen(_command(out, SHORT, "--quiet"), env=_env("saving"),
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    _held(proc, "saving")
    proc.send_signal(signal.SIGKILL)
    proc.communicate(timeout=120)
    (stale,) = [p for p in tmp_path.iterdir() if p.name.startswith(".run.new-")]
    done = subprocess.run(_command(out, SHORT, "--quiet", "--no-plots"), env=_env(),
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert (f"rtdic: note: removed {stale.name}: an unfinished save of process {proc.pid}, "
            "which is gone") in done.stderr
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]
    load_run(out)
