"""Compiling the one-source functions: kernels, the source modules they call, the cache.

A *kernel* is an entry point compiled with numba: :func:`kernel` wraps a plain function of
:mod:`rtdic.law` or :mod:`rtdic.sim` (its Python source stays the one source) in a
:class:`Kernel`, which compiles it on first call. Every function of the
:data:`SOURCE_MODULES` is registered with numba first (``register_jitable``), so that the
kernel's callees are compiled from the same functions that the ``"python"`` backend calls.
Nothing is compiled on import; the first call of a kernel announces the compilation on
stderr when numba really compiles (not when it loads from the cache).
"""

from __future__ import annotations

import inspect
import sys
import threading
import time
from collections.abc import Callable
from importlib import import_module
from typing import Any

from rtdic.jit.cache import cache_dir

#: Modules whose functions kernels may call: all of them are compiled from their one source.
SOURCE_MODULES = (
    "rtdic.law.rotation",
    "rtdic.law.gfte",
    "rtdic.law.tde",
    "rtdic.law.sta",
    "rtdic.law.command",
    "rtdic.law.proposed",
    "rtdic.law.model_based",
    "rtdic.law.cartesian",
    "rtdic.law.impedance",
    "rtdic.sim.contact",
    "rtdic.sim.aba",
    "rtdic.sim.dynamics",
    "rtdic.sim.engine",
    "rtdic.sim.interval",
    "rtdic.sim.ideal",
)

#: numba options of every kernel and callee (``numpy``: 1/0 gives inf, as Pinocchio does).
JIT_OPTIONS: dict[str, Any] = {"error_model": "numpy"}

_lock = threading.Lock()
_registered = False
KERNELS: list[Kernel] = []  # noqa: F821 - every kernel created, for tests and warm-up


def _register_sources() -> None:
    """``register_jitable`` every function of :data:`SOURCE_MODULES` (once per process)."""
    global _registered
    if _registered:
        return
    from numba.extending import overload, register_jitable

    import rtdic.jit.intrinsics  # noqa: F401 - compiled borrowed() and block()

    for name in SOURCE_MODULES:
        module = import_module(name)
        # an interface module names, per function, the function that implements it compiled
        compiled_as: dict[str, str] = getattr(module, "COMPILED", {})
        for fname, fn in vars(module).items():
            if inspect.isfunction(fn) and fn.__module__ == name and fname not in compiled_as:
                register_jitable(**JIT_OPTIONS)(fn)
        for fname, target in compiled_as.items():
            mod_name, _, impl_name = target.rpartition(".")
            impl = getattr(import_module(mod_name), impl_name)
            overload(getattr(module, fname), jit_options=JIT_OPTIONS, strict=False)(
                lambda *args, _impl=impl, **kwargs: _impl
            )
    _install_announcer()
    _registered = True


class Kernel:
    """A compiled entry point of a one-source function (compiled on first call).

    Attributes:
        py_func: the plain function (what the ``"python"`` backend calls).
        name: its qualified name.
    """

    def __init__(self, fn: Callable[..., Any]):
        self.py_func = fn
        self.name = f"{fn.__module__}.{fn.__qualname__}"
        self._dispatcher: Any = None
        KERNELS.append(self)

    @property
    def dispatcher(self) -> Any:
        """The numba dispatcher (created, not compiled, on first access)."""
        if self._dispatcher is None:
            with _lock:
                if self._dispatcher is None:
                    self._dispatcher = _make_dispatcher(self.py_func)
        return self._dispatcher

    def __call__(self, *args: Any) -> Any:
        """Run the compiled function (compiling or loading it on the first call)."""
        return self.dispatcher(*args)

    def __repr__(self) -> str:
        return f"Kernel({self.name})"


def kernel(fn: Callable[..., Any]) -> Kernel:
    """The compiled entry point of ``fn`` (a function of one of :data:`SOURCE_MODULES`)."""
    if fn.__module__ not in SOURCE_MODULES:
        raise ValueError(f"{fn.__module__}.{fn.__qualname__} is not in a kernel source module")
    return Kernel(fn)


def _make_dispatcher(fn: Callable[..., Any]) -> Any:
    import numba
    from numba.core import config

    _register_sources()
    folder = cache_dir(SOURCE_MODULES)
    previous = config.CACHE_DIR
    config.CACHE_DIR = str(folder)  # read once, when the dispatcher's cache is created
    try:
        return numba.njit(cache=True, **JIT_OPTIONS)(fn)
    finally:
        config.CACHE_DIR = previous


# ------------------------------------------------------------------------- compile messages
_announced: set[str] = set()
_compile_started: list[float] = []


def _install_announcer() -> None:
    from numba.core import event

    class _Announcer(event.Listener):
        """Say on stderr that a kernel is being compiled (never silence on a first run)."""

        def on_start(self, ev: Any) -> None:
            name = _kernel_name(ev)
            if name is None or name in _announced:
                return
            if not _announced:
                _compile_started.append(time.perf_counter())
                print("rtdic: compiling kernels for the compiled backend (first run after an "
                      "install or an edit; cached afterwards) ...", file=sys.stderr, flush=True)
            _announced.add(name)
            print(f"rtdic:   compiling {name}", file=sys.stderr, flush=True)

        def on_end(self, ev: Any) -> None:
            return None

    event.register("numba:compile", _Announcer())


def _kernel_name(ev: Any) -> str | None:
    """The name of the kernel an event compiles, or ``None`` for a callee."""
    data = ev.data or {}
    disp = data.get("dispatcher")
    fn = getattr(disp, "py_func", None)
    for k in KERNELS:
        if k.py_func is fn:
            return k.name.rsplit(".", 1)[-1]
    return None
