"""Run folders are written safely: safe names, a checked output, an atomic whole-folder swap."""

import json

import numpy as np
import pytest

from rtdic.cli import main
from rtdic.errors import ConfigError, RtdicError
from rtdic.experiments import load_experiment, load_run
from rtdic.experiments.output.runfolder import check_name, prepare_output
from tests.helpers import PAPER_CONTACT

SHORT = ["duration=0.05", "metrics.steady_from=0.0"]


@pytest.mark.parametrize("name", ["../../x", "..", ".", "/abs/path", "a/b", "a\nb", "",
                                  "-flag", "x" * 65])
def test_unsafe_names_are_config_errors(name):
    """A name that would not be one safe path segment is refused, naming the key."""
    with pytest.raises(ConfigError, match="controllers\\[0\\].name: .* is not a safe name"):
        check_name("controllers[0].name", name)


def test_unsafe_controller_and_experiment_names_fail_at_load():
    """Controller and experiment names are checked when the config is loaded."""
    with pytest.raises(ConfigError, match=r"controllers\[0\]\.name: '\.\./\.\./x' is not a safe"):
        load_experiment(PAPER_CONTACT, [*SHORT, "controllers.proposed.name=../../x"])
    with pytest.raises(ConfigError, match=r"^name: '\.\./\.\./\.\./x' is not a safe name"):
        load_experiment(PAPER_CONTACT, [*SHORT, "name=../../../x"])


def test_a_run_replaces_an_earlier_run_folder_whole(tmp_path):
    """Saving into a run folder replaces it: nothing of the earlier run stays beside the new."""
    out = tmp_path / "run"
    load_experiment(PAPER_CONTACT, SHORT).run().save(out, figures=False)
    (out / "stale.png").write_text("old figure")
    load_experiment(PAPER_CONTACT, SHORT).run(["tdic"]).save(out, figures=False, replace=True)
    assert sorted(p.name for p in out.iterdir()) == ["summary.json", "tdic"]
    assert list(json.loads((out / "summary.json").read_text())["controllers"]) == ["tdic"]
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no leftovers


def test_a_folder_of_other_files_is_refused(tmp_path):
    """A non-empty folder that is not a run folder is never written into (or deleted)."""
    (tmp_path / "notes.txt").write_text("mine")
    with pytest.raises(RtdicError, match="is a folder of other files, not a run folder"):
        prepare_output(tmp_path)
    assert (tmp_path / "notes.txt").read_text() == "mine"


def test_bad_out_fails_before_the_simulation(tmp_path, capsys):
    """An --out that is a file or lies below one is an error before anything is simulated."""
    f = tmp_path / "file"
    f.write_text("x")
    for out in (f, f / "below", tmp_path / ("n" * 300)):
        sets = [a for kv in SHORT for a in ("--set", kv)]
        assert main(["run", str(PAPER_CONTACT), *sets, "--out", str(out), "--quiet"]) == 2
        err = capsys.readouterr()
        assert "exists and is not a folder" in err.err or "cannot be created" in err.err, err.err
        assert "[1/3]" not in err.out


def test_an_incomplete_folder_is_reported(tmp_path):
    """A missing or truncated log makes load_run raise an RtdicError naming the file."""
    out = tmp_path / "run"
    load_experiment(PAPER_CONTACT, SHORT).run(["tdic"]).save(out, figures=False)
    log = out / "tdic" / "log.npz"
    log.write_bytes(log.read_bytes()[:100])
    with pytest.raises(RtdicError, match="incomplete run folder: .*log.npz is damaged"):
        load_run(out)
    log.unlink()
    with pytest.raises(RtdicError, match="incomplete run folder: .*log.npz is missing"):
        load_run(out)


def test_a_failed_save_leaves_the_previous_run(tmp_path, monkeypatch):
    """An exception while writing (an interrupted save) leaves the earlier folder intact."""
    out = tmp_path / "run"
    load_experiment(PAPER_CONTACT, SHORT).run(["tdic"]).save(out, figures=False)
    before = (out / "summary.json").read_text()
    import rtdic.experiments.output.results as results

    def boom(path, arrays):
        raise KeyboardInterrupt

    monkeypatch.setattr(results, "_savez", boom)
    with pytest.raises(KeyboardInterrupt):
        load_experiment(PAPER_CONTACT, SHORT).run(["impedance"]).save(out, figures=False,
                                                                       replace=True)
    assert (out / "summary.json").read_text() == before
    assert np.load(out / "tdic" / "log.npz")["t"].size > 0
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]
