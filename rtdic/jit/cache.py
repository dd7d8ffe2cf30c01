"""Where compiled kernels are cached, keyed so that the cache is never stale.

numba's own cache index checks only the modification time of the file that *defines* a kernel,
so an edit to a function it calls from another module would leave a stale machine-code entry.
rtdic therefore keys the whole cache folder by a hash of the bytes of every kernel source module
(:data:`rtdic.jit.compile.SOURCE_MODULES`, which are all the modules a kernel can call into),
of this package's own files and of the Python, NumPy and numba versions::

    $RTDIC_CACHE_DIR (default ~/.cache/rtdic) / kernels-<sha256[:16]>/

Any edit of a kernel source gives a new folder (compiled afresh); an unchanged install reuses
its folder across processes. Old folders are left for the user to delete.
"""

from __future__ import annotations

import hashlib
import importlib.util
import os
import platform
from pathlib import Path


def cache_root() -> Path:
    """``$RTDIC_CACHE_DIR`` or ``~/.cache/rtdic`` (``$XDG_CACHE_HOME/rtdic`` when set)."""
    env = os.environ.get("RTDIC_CACHE_DIR")
    if env:
        return Path(env).expanduser()
    xdg = os.environ.get("XDG_CACHE_HOME")
    return (Path(xdg).expanduser() if xdg else Path.home() / ".cache") / "rtdic"


def source_digest(module_names: tuple[str, ...]) -> str:
    """SHA-256 (16 hex digits) of the given modules' files, this package and the versions."""
    import numba
    import numpy

    h = hashlib.sha256()
    h.update(f"{platform.python_version()} {numpy.__version__} {numba.__version__}".encode())
    files = sorted({_module_file(n) for n in module_names}
                   | {str(p) for p in Path(__file__).parent.glob("*.py")})
    for f in files:
        h.update(f.rsplit("rtdic", 1)[-1].encode())
        h.update(Path(f).read_bytes())
    return h.hexdigest()[:16]


def _module_file(name: str) -> str:
    spec = importlib.util.find_spec(name)
    if spec is None or spec.origin is None:  # pragma: no cover - a typo in SOURCE_MODULES
        raise ImportError(f"kernel source module {name!r} not found")
    return spec.origin


def cache_dir(module_names: tuple[str, ...]) -> Path:
    """The cache folder of the current sources (created on first use)."""
    return cache_root() / f"kernels-{source_digest(module_names)}"
