"""Run folders after faults and mistakes: stale siblings, the umask, fewer controllers, pipes.

Issue 20 items 5, 7, 8, 9, 10 and 13; the signal cases (item 6, and item 5 with a real
SIGKILL) are in ``test_signals.py``.
"""

from __future__ import annotations

import json
import os
import stat
import subprocess
import sys

import pytest

from rtdic.cli import main
from rtdic.errors import RtdicError
from rtdic.experiments import load_experiment, load_run
from rtdic.experiments.output.runfolder import _host_tag, clean_stale, prepare_output
from tests.helpers import PAPER_CONTACT

SHORT = ["duration=0.05", "metrics.steady_from=0.0"]
SETS = [a for kv in SHORT for a in ("--set", kv)]


@pytest.fixture(scope="module")
def results():
    """A short run of the three controllers of the paper's contact study."""
    return load_experiment(PAPER_CONTACT, SHORT).run()


def _dead_pid() -> int:
    """The pid of a process that has exited and been reaped."""
    child = subprocess.Popen([sys.executable, "-c", "pass"])
    child.wait()
    return child.pid


def test_stale_new_folder_of_a_dead_process_is_removed(results, tmp_path):
    """A .run.new-PID.HOST.* of a process that is gone is removed by the next save, and said."""
    out = tmp_path / "run"
    stale = tmp_path / f".run.new-{_dead_pid()}.{_host_tag()}.0000"
    (stale / "tdic").mkdir(parents=True)
    notes = clean_stale(out)
    assert len(notes) == 1 and notes[0].startswith(f"removed {stale.name}: an unfinished save")
    (stale / "tdic").mkdir(parents=True)
    results.save(out, figures=False)  # the API cleans too (quietly)
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


def test_old_folder_of_a_swap_killed_between_its_renames_is_restored(results, tmp_path):
    """DIR missing, its previous run in .DIR.old-*: the next run restores it, then replaces it."""
    out = tmp_path / "run"
    results.save(out, figures=False)
    before = (out / "summary.json").read_text()
    old = tmp_path / f".run.old-{_dead_pid()}.{_host_tag()}.0000"
    old.mkdir()
    os.replace(out, old / "run")
    notes = clean_stale(out)
    assert notes == [f"restored the previous run folder {out} from {old.name} (a save of process "
                     f"{old.name.split('-')[1].split('.')[0]} was killed between its two renames)"]
    assert (out / "summary.json").read_text() == before
    assert not old.exists()


def test_leftovers_of_a_live_process_or_another_machine_are_left_alone(tmp_path):
    """A save under way (a live pid), another host's or an old-style folder: reported, kept."""
    out = tmp_path / "run"
    live = tmp_path / f".run.new-{os.getppid()}.{_host_tag()}.0000"
    other = tmp_path / f".run.new-{_dead_pid()}.zzzzzz.0000".replace("zzzzzz", "0" * 6)
    if other.name.split(".")[3] == _host_tag():  # pragma: no cover - a 1 in 16M collision
        pytest.skip("this host's tag is 000000")
    legacy = tmp_path / ".run.new-k3j_x8a1"
    for p in (live, other, legacy):
        p.mkdir()
    notes = " | ".join(clean_stale(out))
    assert f"{live} belongs to process {os.getppid()}, which is running" in notes
    assert "of another machine; left as is" in notes
    assert f"{legacy} was left by an earlier save (of an older rtdic)" in notes
    assert live.exists() and other.exists() and legacy.exists()


@pytest.mark.parametrize(("umask", "folder", "file"), [(0o022, 0o755, 0o644),
                                                       (0o077, 0o700, 0o600)])
def test_run_folders_honour_the_umask(results, tmp_path, umask, folder, file):
    """Issue 20 item 8: folders and files get 0o777/0o666 less the umask, never 0700 always."""
    previous = os.umask(umask)
    try:
        out = results.save(tmp_path / "run", figures=False)
    finally:
        os.umask(previous)
    assert stat.S_IMODE(out.stat().st_mode) == folder
    assert stat.S_IMODE((out / "tdic").stat().st_mode) == folder
    assert stat.S_IMODE((out / "tdic" / "log.npz").stat().st_mode) == file
    assert stat.S_IMODE((out / "summary.json").stat().st_mode) == file


def test_fewer_controllers_into_a_run_folder_is_refused_without_force(results, tmp_path, capsys):
    """Issue 20 item 7: --controller tdic into a 3-controller folder refuses (before simulating)."""
    out = tmp_path / "run"
    results.save(out, figures=False)
    before = (out / "summary.json").read_text()
    assert main(["run", str(PAPER_CONTACT), *SETS, "--controller", "tdic", "--out", str(out),
                 "--quiet", "--no-plots"]) == 2
    err = capsys.readouterr().err
    assert (f"rtdic: error: output {out} holds a run of controller(s) proposed, impedance that "
            "this run does not write; replacing it would delete their logs: choose another "
            "folder, or pass --force to replace it") in err
    assert (out / "summary.json").read_text() == before
    with pytest.raises(RtdicError, match="pass --force to replace it"):
        load_experiment(PAPER_CONTACT, SHORT).run(["tdic"]).save(out, figures=False)
    assert main(["run", str(PAPER_CONTACT), *SETS, "--controller", "tdic", "--out", str(out),
                 "--quiet", "--no-plots", "--force"]) == 0
    assert list(load_run(out).logs) == ["tdic"]
    prepare_output(out, ["tdic", "proposed"])  # more controllers than the folder: no question


@pytest.mark.parametrize("command", ["run", "sweep", "montecarlo"])
def test_empty_out_is_an_error(command, tmp_path, monkeypatch, capsys):
    """Issue 20 item 9: --out '' exits 2 naming the option, and writes nothing (not ./runs)."""
    monkeypatch.chdir(tmp_path)
    extra = {"run": [], "sweep": ["--vary", "duration=0.05"], "montecarlo": ["--samples", "1"]}
    config = PAPER_CONTACT.with_name("paper_contact_robustness.yaml") if command == "montecarlo" \
        else PAPER_CONTACT
    assert main([command, str(config), *SETS, *extra[command], "--out", "", "--quiet"]) == 2
    assert "rtdic: error: --out is empty ('' names no folder)" in capsys.readouterr().err
    assert not list(tmp_path.iterdir())


def test_a_closed_pipe_ends_quietly_with_status_141():
    """Issue 20 item 10: `rtdic check CONFIG | head -1`: no traceback, 128 + SIGPIPE."""
    read, write = os.pipe()
    os.close(read)  # the reader is gone before the first line: every write meets EPIPE
    try:
        done = subprocess.run([sys.executable, "-m", "rtdic.cli", "check", str(PAPER_CONTACT)],
                              stdout=write, stderr=subprocess.PIPE, text=True, timeout=300)
    finally:
        os.close(write)
    assert done.returncode == 141, done.stderr
    assert done.stderr == ""


def test_progress_of_a_diverged_controller_ends_where_it_stopped(tmp_path, capsys):
    """Issue 20 item 13: the bar of a run that diverged at 0.055 s of 2 s shows 2 %, DIVERGED."""
    sets = ["--set", "duration=2", "--set", "metrics.steady_from=0", "--set",
            "plant.max_velocity=1"]
    assert main(["run", str(PAPER_CONTACT), *sets, "--controller", "proposed", "--out",
                 str(tmp_path / "run"), "--no-plots"]) == 1
    err = capsys.readouterr().err
    line = next(ln for ln in err.splitlines() if "[1/1] proposed" in ln)
    reached = json.loads((tmp_path / "run" / "summary.json").read_text())[
        "controllers"]["proposed"]["t_end"]
    assert f"{int(100 * reached / 2.0):3d}%" in line and "100%" not in line
    assert "DIVERGED: t = " in line
