"""A damaged run folder is a typed error for ``load_run`` (or a harmless change it reads)."""

from __future__ import annotations

import json
import random
import shutil
import zipfile
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from rtdic.errors import shown
from rtdic.experiments import load_experiment, load_run
from tests.fuzz.cases import ACCEPT, EITHER, REJECT, RUN_FOLDER_BUDGET, SHORT, outcome
from tests.helpers import PAPER_CONTACT


@pytest.fixture(scope="module")
def saved_run(tmp_path_factory):
    """A real 0.05 s run of the paper's contact study, saved without figures."""
    exp = load_experiment(PAPER_CONTACT, SHORT)
    return exp.run().save(tmp_path_factory.mktemp("fuzz-run") / "run", figures=False)


def _npz(folder: Path) -> Path:
    return next(folder.glob("*/log.npz"))


def _write_npy(folder: Path, header: bytes) -> None:
    """A log.npz whose one member is an .npy file with the given header."""
    with zipfile.ZipFile(_npz(folder), "w") as z:
        z.writestr("t.npy", header + b"\0" * 64)


def _npy_header(descr: str, shape: str) -> bytes:
    text = f"{{'descr': '{descr}', 'fortran_order': False, 'shape': {shape}, }}".encode()
    text += b" " * (63 - (len(text) + 10) % 64) + b"\n"
    return b"\x93NUMPY\x01\x00" + len(text).to_bytes(2, "little") + text


def _corrupt_bytes(rng: random.Random, folder: Path) -> str:
    f = _npz(folder)
    data = bytearray(f.read_bytes())
    for _ in range(rng.randint(1, 8)):
        data[rng.randrange(len(data))] = rng.randrange(256)
    f.write_bytes(bytes(data))
    return "flip bytes of a log.npz"


def _truncate(rng: random.Random, folder: Path) -> str:
    f = _npz(folder)
    data = f.read_bytes()
    n = rng.randrange(len(data))
    f.write_bytes(data[:n])
    return f"truncate a log.npz at {n} of {len(data)} bytes"


def _summary(text: str | bytes) -> Callable[[random.Random, Path], str]:
    def edit(rng: random.Random, folder: Path) -> str:
        f = folder / "summary.json"
        f.write_bytes(text if isinstance(text, bytes) else text.encode())
        return f"summary.json = {shown(text)}"
    return edit


def _controllers(value: object) -> Callable[[random.Random, Path], str]:
    def edit(rng: random.Random, folder: Path) -> str:
        f = folder / "summary.json"
        doc = json.loads(f.read_text())
        doc["controllers"] = value
        f.write_text(json.dumps(doc))
        return f"summary controllers = {shown(value)}"
    return edit


def _fs(action: Callable[[Path], object], what: str) -> Callable[[random.Random, Path], str]:
    def edit(rng: random.Random, folder: Path) -> str:
        action(folder)
        return what
    return edit


def _replace_by_dir(p: Path) -> None:
    if p.is_dir():
        shutil.rmtree(p)
    else:
        p.unlink()
    p.mkdir()


RUN_FOLDER_EDITS: list[tuple[str, Callable[[random.Random, Path], str], str]] = [
    *((f"truncate-npz-{n}", _truncate, REJECT) for n in range(4)),
    *((f"flip-npz-{n}", _corrupt_bytes, EITHER) for n in range(4)),
    ("delete-npz", _fs(lambda d: _npz(d).unlink(), "delete a log.npz"), REJECT),
    ("npz-is-dir", _fs(lambda d: _replace_by_dir(_npz(d)), "log.npz a folder"), REJECT),
    ("npz-empty", _fs(lambda d: _npz(d).write_bytes(b""), "empty log.npz"), REJECT),
    ("npz-junk-member", _fs(lambda d: _write_npy(d, b"junk"), "npz member junk"), REJECT),
    ("npz-huge-shape", _fs(lambda d: _write_npy(d, _npy_header("<f8", "(10**15,)")),
                           "npz member of shape 1e15"), REJECT),
    ("npz-object", _fs(lambda d: _write_npy(d, _npy_header("|O", "(3,)")),
                       "npz member of object dtype"), REJECT),
    ("npz-bad-descr", _fs(lambda d: _write_npy(d, _npy_header("<q9", "(3,)")),
                          "npz member of an unknown dtype"), REJECT),
    ("npz-bad-header", _fs(lambda d: _write_npy(d, b"\x93NUMPY\x01\x00\x10\x00{'descr': <f8}\n"),
                           "npz member header not a dict"), REJECT),
    ("remove-controller", _fs(lambda d: shutil.rmtree(_npz(d).parent), "remove a controller"),
     REJECT),
    ("controller-is-file", _fs(lambda d: (shutil.rmtree(p := _npz(d).parent), p.write_text("x")),
                               "a controller folder is a file"), REJECT),
    ("summary-missing", _fs(lambda d: (d / "summary.json").unlink(), "delete summary.json"),
     REJECT),
    ("summary-is-dir", _fs(lambda d: _replace_by_dir(d / "summary.json"), "summary.json a folder"),
     REJECT),
    ("summary-loop", _fs(lambda d: ((d / "summary.json").unlink(),
                                    (d / "summary.json").symlink_to(d / "summary.json")),
                         "summary.json a symlink loop"), REJECT),
    ("summary-empty", _summary(""), REJECT),
    ("summary-brace", _summary("{"), REJECT),
    ("summary-not-utf8", _summary(b"\xff\xfe{\x00}"), REJECT),
    ("summary-random", lambda r, d: _summary(r.randbytes(64))(r, d), REJECT),
    ("summary-list", _summary("[1, 2]"), EITHER),
    ("summary-null", _summary("null"), EITHER),
    ("summary-number", _summary("1e999"), EITHER),
    ("summary-string", _summary('"run"'), EITHER),
    ("summary-deep", _summary("[" * 100_000 + "]" * 100_000), EITHER),
    ("summary-nan", _summary('{"controllers": {}, "x": NaN}'), EITHER),
    ("controllers-number", _controllers(5), EITHER),
    ("controllers-list", _controllers(["proposed", 1, None]), EITHER),
    ("controllers-null", _controllers(None), EITHER),
    ("controllers-traversal", _controllers({"../../../../etc": {}}), REJECT),
    ("controllers-empty-name", _controllers({"": {}}), REJECT),
    ("controllers-nul", _controllers({"a\x00b": {}}), REJECT),
    ("controllers-long", _controllers({"x" * 5000: {}}), REJECT),
    ("extra-files", _fs(lambda d: ((d / "notes.txt").write_text("x"), (d / "extra").mkdir()),
                        "extra files"), ACCEPT),
    ("summary-extra-key", _fs(lambda d: (d / "summary.json").write_text(json.dumps(
        {**json.loads((d / "summary.json").read_text()), "zz": [1]})), "an extra summary key"),
     ACCEPT),
]


@pytest.mark.parametrize(("edit", "verdict"), [e[1:] for e in RUN_FOLDER_EDITS],
                         ids=[f"run-folder-{e[0]}" for e in RUN_FOLDER_EDITS])
def test_damaged_run_folder_is_a_typed_error(saved_run, tmp_path, request, edit, verdict):
    """load_run on a damaged run folder raises an RtdicError (or reads a harmless change)."""
    case = request.node.callspec.id
    folder = tmp_path / "run"
    shutil.copytree(saved_run, folder)
    what = f"{case} ({edit(random.Random(case), folder)})"
    run, err = outcome(lambda: load_run(folder), RUN_FOLDER_BUDGET, what)
    assert not (verdict == REJECT and err is None), f"{what}: read without an error"
    assert not (verdict == ACCEPT and err is not None), f"{what}: refused: {err}"
    if run is not None:
        for name, arrays in run.logs.items():
            for key, a in arrays.items():
                if a.dtype.kind == "f":
                    assert np.all(np.isfinite(a)), f"{what}: {name}/{key} is not finite"
