"""Where compiled kernels are cached, keyed so that the cache is never stale.

numba's own cache index checks only the modification time of the file that *defines* a kernel,
so an edit to a function it calls from another module would leave a stale machine-code entry.
rtdic therefore keys the whole cache folder by a hash of what every kernel source module
(:func:`rtdic.jit.compile.source_modules`, all the modules a kernel can call into) holds as
imported — its functions' bytecode and its constants —, of this package's own files and of
the Python, NumPy and numba versions (:func:`source_digest`)::

    $RTDIC_CACHE_DIR (default ~/.cache/rtdic) / kernels-<sha256[:16]>/

Any edit of a kernel source gives a new folder (compiled afresh); an unchanged install reuses
its folder across processes. Old folders are left for the user to delete.
"""

from __future__ import annotations

import hashlib
import importlib
import inspect
import os
import platform
import types
from pathlib import Path


def cache_root() -> Path:
    """``$RTDIC_CACHE_DIR`` or ``~/.cache/rtdic`` (``$XDG_CACHE_HOME/rtdic`` when set)."""
    env = os.environ.get("RTDIC_CACHE_DIR")
    if env:
        return Path(env).expanduser()
    xdg = os.environ.get("XDG_CACHE_HOME")
    return (Path(xdg).expanduser() if xdg else Path.home() / ".cache") / "rtdic"


def source_digest(module_names: tuple[str, ...]) -> str:
    """SHA-256 (16 hex digits) of what the kernels are compiled from, and of the versions.

    Hashed: the bytecode of every function of the modules (its code object as imported, so an
    edit made after the import cannot be mistaken for the running code), the
    ``repr`` of their module-level constants (numba freezes globals into the machine code), the
    fields of their named tuples, the bytes of this package's own files, and the Python, NumPy
    and numba versions.
    """
    import numba
    import numpy

    h = hashlib.sha256()
    h.update(f"{platform.python_version()} {numpy.__version__} {numba.__version__}".encode())
    for name in sorted(module_names):
        module = importlib.import_module(name)
        h.update(name.encode())
        for key, value in sorted(vars(module).items()):
            if key.startswith("__"):
                continue
            if inspect.isfunction(value) and value.__module__ == name:
                h.update(key.encode() + _code_fingerprint(value.__code__))
            elif isinstance(value, type) and hasattr(value, "_fields"):
                h.update(f"{key}{value._fields}".encode())
            elif isinstance(value, frozenset):  # its repr's order depends on the hash seed
                h.update(f"{key}={sorted(map(repr, value))!r}".encode())
            elif isinstance(value, int | float | str | bool | tuple | dict):
                h.update(f"{key}={value!r}".encode())
    for path in sorted(Path(__file__).parent.glob("*.py")):
        h.update(path.name.encode() + path.read_bytes())
    return h.hexdigest()[:16]


def _code_fingerprint(code: types.CodeType) -> bytes:
    """The bytecode, constants and names of a code object (nested ones included).

    Not ``marshal.dumps``: its output depends on reference counts, so it differs between
    processes for the same code.
    """
    parts = [code.co_code, repr(code.co_names).encode(), repr(code.co_varnames).encode(),
             repr(code.co_freevars).encode(), repr(code.co_cellvars).encode()]
    for const in code.co_consts:
        parts.append(_code_fingerprint(const) if isinstance(const, types.CodeType)
                     else repr(const).encode())
    return b"\x00".join(parts)


def cache_dir(module_names: tuple[str, ...]) -> Path:
    """The cache folder of the current sources (created on first use)."""
    return cache_root() / f"kernels-{source_digest(module_names)}"
