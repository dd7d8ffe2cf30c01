"""Writing a run folder safely: safe names, a checked output folder, an atomic whole-folder swap.

* Names that become paths (the experiment's, each controller's) are single path segments of
  :data:`SAFE_NAME` (checked when the config is loaded: :func:`check_name`).
* :func:`prepare_output` checks, before anything is simulated, that the output folder can be
  created and written, and that it is new, empty or an earlier run folder (never a folder of
  other files, which a run would mix with or delete).
* :func:`write_atomically` writes the whole run into a fresh sibling folder — every log through
  a temporary file and a rename, ``summary.json`` last — and then swaps it in place of the old
  one: an interrupted save leaves the previous run folder (or none) untouched, never a mix.
* The hidden siblings are named after the process that made them (``.NAME.new-PID.HOST.*``,
  ``.NAME.old-PID.HOST.*``), so the next run into ``NAME`` knows a dead process's leftovers:
  :func:`clean_stale` removes them (or restores the previous run a kill left in ``.old-*``),
  and reports those it cannot judge. Folders are made with the process's umask (a teammate's
  or a cluster worker's account can read them, as any folder the user makes).
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import secrets
import shutil
import socket
import tempfile
from collections.abc import Callable, Sequence
from pathlib import Path

from rtdic.errors import ConfigError, RtdicError, shown
from rtdic.experiments.output import phase

#: What a name that becomes a path may be: one segment, not ``.`` or ``..``.
SAFE_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]{0,63}")


def check_name(key: str, name: str) -> str:
    """``name`` if it is a safe single path segment (:data:`SAFE_NAME`), else ``ConfigError``."""
    if not SAFE_NAME.fullmatch(name):
        raise ConfigError(key, f"{shown(name)} is not a safe name: use 1 to 64 letters, digits, "
                               "'.', '_' or '-', starting with a letter or digit (it names a "
                               "folder of the run)")
    return name


def output_path(value: str | None, default: Path) -> Path:
    """The folder ``--out VALUE`` names (``default`` without the option); never ``''``.

    Raises:
        RtdicError: for an empty or blank ``VALUE`` (``Path('')`` would be the current folder).
    """
    if value is None:
        return default
    if not value.strip():
        raise RtdicError("--out is empty ('' names no folder): give a folder, or leave --out "
                         "out for the default")
    return Path(value)


def prepare_output(out: str | os.PathLike[str], controllers: Sequence[str] | None = None,
                   replace: bool = False) -> Path:
    """Check that ``out`` can hold a run folder; returns it resolved.

    Args:
        out: the run folder.
        controllers: the controllers the run will write (``None``: not checked).
        replace: accept replacing a run folder of other controllers too (``--force``).

    Raises:
        RtdicError: when ``out`` is empty (``--out ''``), a file, lies below a file, cannot be
            created or written, or is a non-empty folder that is not a run folder; or when it
            holds a run of controllers that ``controllers`` leaves out (their logs would be
            deleted) and ``replace`` is false.
    """
    if not os.fspath(out).strip():
        raise RtdicError("the output folder is empty ('' names no folder): give a folder, or "
                         "leave --out out for runs/NAME")
    path = Path(out).expanduser().resolve()
    dropped = dropped_controllers(path, controllers) if controllers is not None else []
    if dropped and not replace:
        raise RtdicError(f"output {path} holds a run of controller(s) {', '.join(dropped)} "
                         "that this run does not write; replacing it would delete their logs: "
                         "choose another folder, or pass --force to replace it")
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
    clean_stale(out)
    tmp = _hidden_dir(out, "new")
    try:
        phase.enter("saving")
        write(tmp)
        old = None
        if out.exists():
            old = _hidden_dir(out, "old")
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


def dropped_controllers(out: Path, controllers: Sequence[str]) -> list[str]:
    """The controllers of the run folder ``out`` that ``controllers`` leaves out (``[]``: none)."""
    try:
        doc = json.loads((out / "summary.json").read_text())
        held = list(doc["controllers"])
    except (OSError, ValueError, KeyError, TypeError):
        return []  # no run folder, or a damaged one: nothing of value named in it
    return [n for n in held if isinstance(n, str) and n not in controllers]


def _host_tag() -> str:
    """6 hex digits of this machine's name: a hidden folder's owner is a (host, pid) pair."""
    return hashlib.sha256(socket.gethostname().encode()).hexdigest()[:6]


def _hidden_dir(out: Path, kind: str) -> Path:
    """A new hidden sibling ``.NAME.KIND-PID.HOST.RANDOM`` of ``out``, made with the umask."""
    while True:
        path = out.parent / (f".{out.name[:40]}.{kind}-{os.getpid()}.{_host_tag()}."
                             f"{secrets.token_hex(4)}")
        try:
            path.mkdir()  # mode 0o777 & ~umask, where mkdtemp would make 0o700
            return path
        except FileExistsError:
            continue


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's process
        return True
    return True


def clean_stale(out: str | os.PathLike[str]) -> list[str]:
    """Remove what dead processes left beside ``out``; one line per leftover, for the user.

    A ``.NAME.new-*`` folder of a process of this machine that is gone is an unfinished save:
    removed. A ``.NAME.old-*`` is the previous run, moved aside for a swap: removed when ``out``
    exists (the swap was done), else moved back to ``out`` (the process died between the two
    renames). Leftovers of a live process (a run writing now), of another machine or of an
    older rtdic are reported and left alone.
    """
    out = Path(out).expanduser().resolve()
    pattern = re.compile(rf"\.{re.escape(out.name[:40])}\.(new|old)-(\d+)\.([0-9a-f]{{6}})\.")
    notes: list[str] = []
    try:
        siblings = sorted(out.parent.iterdir())
    except OSError:
        return notes
    for path in siblings:
        if not path.name.startswith(f".{out.name[:40]}.") or not path.is_dir():
            continue
        if not re.match(rf"\.{re.escape(out.name[:40])}\.(new|old)-", path.name):
            continue
        m = pattern.match(path.name)
        if m is None:
            notes.append(f"{path} was left by an earlier save (of an older rtdic); left as is: "
                         "remove it if no rtdic is writing into that folder")
            continue
        kind, pid, host = m.group(1), int(m.group(2)), m.group(3)
        if host != _host_tag():
            notes.append(f"{path} belongs to process {pid} of another machine; left as is")
            continue
        if pid == os.getpid() or _alive(pid):
            notes.append(f"{path} belongs to process {pid}, which is running (a save under "
                         "way); left as is")
            continue
        if kind == "old" and not out.exists() and (path / "run" / "summary.json").is_file():
            os.replace(path / "run", out)
            notes.append(f"restored the previous run folder {out} from {path.name} (a save "
                         f"of process {pid} was killed between its two renames)")
        else:
            what = ("an unfinished save" if kind == "new" else "the previous run, already "
                    "replaced")
            notes.append(f"removed {path.name}: {what} of process {pid}, which is gone")
        shutil.rmtree(path, ignore_errors=True)
    return notes
