"""Writing a run folder safely: safe names, a checked output folder, an atomic whole-folder swap.

* Names that become paths (the experiment's, each controller's) are single path segments of
  :data:`SAFE_NAME` (checked when the config is loaded: :func:`check_name`).
* :func:`prepare_output` checks, before anything is simulated, that the output folder can be
  created and written, and that it is new, empty or an earlier run folder (never a folder of
  other files, which a run would mix with or delete).
* :func:`write_atomically` writes the whole run into a fresh sibling folder — every log through
  a temporary file and a rename, ``summary.json`` last — and then swaps it in place of the old
  one: an interrupted save leaves the previous run folder (or none) untouched, never a mix.
"""

from __future__ import annotations

import os
import re
import shutil
import tempfile
from collections.abc import Callable
from pathlib import Path

from rtdic.errors import ConfigError, RtdicError, shown
from rtdic.experiments import phase

#: What a name that becomes a path may be: one segment, not ``.`` or ``..``.
SAFE_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]{0,63}")


def check_name(key: str, name: str) -> str:
    """``name`` if it is a safe single path segment (:data:`SAFE_NAME`), else ``ConfigError``."""
    if not SAFE_NAME.fullmatch(name):
        raise ConfigError(key, f"{shown(name)} is not a safe name: use 1 to 64 letters, digits, "
                               "'.', '_' or '-', starting with a letter or digit (it names a "
                               "folder of the run)")
    return name


def prepare_output(out: str | os.PathLike[str]) -> Path:
    """Check that ``out`` can hold a run folder; returns it resolved.

    Raises:
        RtdicError: when ``out`` is a file, lies below a file, cannot be created or written, or
            is a non-empty folder that is not a run folder.
    """
    path = Path(out).expanduser().resolve()
    try:
        if path.exists() and not path.is_dir():
            raise RtdicError(f"output {path} exists and is not a folder")
        if path.is_dir() and any(path.iterdir()) and not (path / "summary.json").is_file():
            raise RtdicError(f"output {path} is a folder of other files, not a run folder: "
                             "choose a new or empty folder (a run folder is replaced whole)")
        path.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory(prefix=f".{path.name[:40]}.", dir=path.parent):
            pass
        if not path.exists():  # the name itself (length, characters) must be creatable
            path.mkdir()
            path.rmdir()
    except OSError as e:
        shown = str(path) if len(str(path)) <= 200 else str(path)[:197] + "..."
        raise RtdicError(f"output {shown} cannot be created or written: {e.strerror or e}") from e
    return path


def write_atomically(out: Path, write: Callable[[Path], None]) -> Path:
    """Run ``write(folder)`` into a fresh sibling folder, then swap it in place of ``out``.

    ``write`` must write ``summary.json`` last. The previous folder (a run folder, or an empty
    one, :func:`prepare_output`) is removed only after the new one is complete.
    """
    out = prepare_output(out)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name[:40]}.new-", dir=out.parent))
    try:
        phase.enter("saving")
        write(tmp)
        old = None
        if out.exists():
            old = Path(tempfile.mkdtemp(prefix=f".{out.name[:40]}.old-", dir=out.parent))
            os.replace(out, old / "run")
        os.replace(tmp, out)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return out


def replace_file(path: Path, write: Callable[[Path], object]) -> None:
    """Write a file through a temporary file beside it and a rename."""
    tmp = path.with_name(f".{path.name}.tmp")
    write(tmp)
    os.replace(tmp, path)
