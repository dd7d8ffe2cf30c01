"""Compiling the one-source functions: kernels, the source modules they call, the cache.

A *kernel* is an entry point compiled with numba: :func:`kernel` wraps a plain function of
:mod:`rtdic.law` or :mod:`rtdic.sim` (its Python source stays the one source) in a
:class:`Kernel`, which compiles it on first call. Every function of the
:func:`source_modules` gets a numba dispatcher made from its own code object, in a copy of its
module's namespace (:func:`_register_sources`), so that the kernel's callees are compiled from
the same functions that the ``"python"`` backend calls.
Nothing is compiled on import; the first call of a kernel announces the compilation on
stderr when numba really compiles (not when it loads from the cache).
"""

from __future__ import annotations

import functools
import inspect
import os
import re
import sys
import threading
import time
import types
from collections.abc import Callable
from importlib import import_module
from pathlib import Path
from typing import Any

import numpy as np

from rtdic.jit.cache import cache_dir

#: How a module says it is a kernel source, at its top level: its functions are compiled from
#: their one source (and it may name ``INLINE`` functions and ``COMPILED`` stand-ins).
SOURCE_MARKER = "KERNEL_SOURCE = True"
#: ... within the first this many bytes of the file (below its docstring and imports).
MARKER_WITHIN = 8192


@functools.lru_cache(maxsize=1)
def source_modules() -> tuple[str, ...]:
    """The kernel source modules: every module of the package that carries the marker.

    Found by reading the package's files (not by importing them, nor by naming them here: the
    laws and the simulator mark themselves where they are defined), in a fixed order, so
    that every process keys the kernel cache alike.
    """
    package = Path(__file__).resolve().parents[1]
    marker = re.compile(rf"^{re.escape(SOURCE_MARKER)}\b".encode(), re.MULTILINE)
    found = []
    for path in sorted(package.rglob("*.py")):
        with path.open("rb") as f:  # the marker sits below the imports, in the module's head
            head = f.read(MARKER_WITHIN)
        if marker.search(head):
            found.append(".".join(path.relative_to(package.parent).with_suffix("").parts))
    return tuple(found)


#: Set (to anything) to keep the compile messages off stderr (background compilation).
QUIET_ENV = "RTDIC_QUIET_COMPILE"

#: numba options of every kernel and callee (``numpy``: 1/0 gives inf, as Pinocchio does).
JIT_OPTIONS: dict[str, Any] = {"error_model": "numpy"}

_lock = threading.Lock()
_registered = False
KERNELS: list[Kernel] = []  # noqa: F821 - every kernel created, for tests and warm-up


_NAMESPACES: dict[str, dict[str, Any]] = {}  # per source module: its globals, compiled
_DISPATCHERS: dict[tuple[str, str], Any] = {}  # (module, function) -> numba dispatcher


def _clone(fn: Callable[..., Any], namespace: dict[str, Any]) -> Callable[..., Any]:
    """``fn``'s code with ``namespace`` as its globals (the compiled world's view of names)."""
    clone = types.FunctionType(fn.__code__, namespace, fn.__name__, fn.__defaults__,
                               fn.__closure__)
    clone.__qualname__, clone.__module__, clone.__doc__ = fn.__qualname__, fn.__module__, \
        fn.__doc__
    clone.__kwdefaults__ = fn.__kwdefaults__
    return clone


def _register_sources() -> None:
    """Build the compiled world once per process: a dispatcher for every source function.

    Each kernel source module gets a copy of its globals in which every name bound to a
    function of a source module is bound to that function's numba dispatcher instead (for an
    interface function named in a module's ``COMPILED``, the dispatcher of its compiled
    implementation). The dispatchers are made from the very same code objects, so the plain
    modules that the ``"python"`` backend runs are untouched and the two cannot drift.
    Functions a module names in ``INLINE`` are inlined by numba into their callers (the glue
    of the closed loop: a compiled call that passes tuples of views costs more than the
    arithmetic of a small function).
    """
    global _registered
    if _registered:
        return
    import numba

    import rtdic.jit.intrinsics  # noqa: F401 - compiled borrowed() and block()

    modules = {name: import_module(name) for name in source_modules()}
    for name, module in modules.items():
        _NAMESPACES[name] = dict(vars(module))
    for name, module in modules.items():
        compiled_as = getattr(module, "COMPILED", {})
        inline = getattr(module, "INLINE", ())
        for fname, fn in vars(module).items():
            if inspect.isfunction(fn) and fn.__module__ == name and fname not in compiled_as:
                mode = "always" if fname in inline else "never"
                _DISPATCHERS[(name, fname)] = numba.njit(inline=mode, **JIT_OPTIONS)(
                    _clone(fn, _NAMESPACES[name])
                )
    for namespace in _NAMESPACES.values():
        for key, value in list(namespace.items()):
            if inspect.isfunction(value) and value.__module__ in modules:
                target = getattr(modules[value.__module__], "COMPILED", {}).get(value.__name__)
                if isinstance(target, dict):  # one implementation per compiled engine type
                    namespace[key] = _switch(value, {kind: _target(path)
                                                     for kind, path in target.items()})
                elif target is not None:
                    namespace[key] = _target(target)
                else:
                    namespace[key] = _DISPATCHERS[(value.__module__, value.__name__)]
    # every function compiled on its own is cached: a kernel compiled in one process finds
    # the callees another process compiled (the background warm-up) instead of redoing them
    from numba.core import config

    previous = config.CACHE_DIR
    config.CACHE_DIR = str(cache_dir(source_modules()))
    try:
        for (name, fname), disp in _DISPATCHERS.items():
            if fname not in getattr(modules[name], "INLINE", ()):
                disp.enable_caching()
    finally:
        config.CACHE_DIR = previous
    _install_announcer()
    _registered = True


def _target(path: str) -> Any:
    """The dispatcher of a source function by dotted path (or an overloaded function)."""
    mod_name, _, impl_name = path.rpartition(".")
    return _DISPATCHERS.get((mod_name, impl_name), getattr(import_module(mod_name), impl_name))


_SWITCHES: dict[tuple[str, str], Any] = {}


def _switch(fn: Callable[..., Any], impls: dict[str, Any]) -> Any:
    """A stand-in for ``fn`` that numba compiles as ``impls[kind of its first argument]``.

    The kind of a numba type: ``"int"`` for an integer, the class name of a named tuple,
    ``"tuple"`` for another tuple. (The compiled engines of :mod:`rtdic.sim.engine`: the loop
    is compiled once per engine type, each with its own implementation, no run-time branch.)
    """
    key = (fn.__module__, fn.__name__)
    if key in _SWITCHES:
        return _SWITCHES[key]
    from numba import types as nt
    from numba.extending import overload

    params = list(inspect.signature(fn).parameters)
    arglist = ", ".join(params)

    def kind(t: Any) -> str:
        if isinstance(t, nt.Integer):
            return "int"
        if isinstance(t, nt.BaseNamedTuple):
            return str(t.instance_class.__name__)
        return "tuple" if isinstance(t, nt.BaseTuple) else str(t)

    def choose(first: Any) -> Any:
        impl = impls.get(kind(first))
        if impl is None:
            return None
        scope: dict[str, Any] = {"_impl": impl}
        exec(f"def impl({arglist}):\n    return _impl({arglist})\n", scope)  # noqa: S102
        return scope["impl"]

    scope: dict[str, Any] = {"_choose": choose}
    exec(f"def {fn.__name__}({arglist}):\n    raise NotImplementedError\n"  # noqa: S102
         f"def typer({arglist}):\n    return _choose({params[0]})\n", scope)
    stub = scope[fn.__name__]
    overload(stub, inline="always", jit_options=dict(JIT_OPTIONS))(scope["typer"])
    _SWITCHES[key] = stub
    return stub


class Kernel:
    """A compiled entry point of a one-source function (compiled on first call).

    Attributes:
        py_func: the plain function.
        python: the plain function under IEEE floating-point semantics (no NumPy warnings), what
            the ``"python"`` backend calls.
        name: its qualified name.
    """

    def __init__(self, fn: Callable[..., Any]):
        self.py_func = fn
        self.name = f"{fn.__module__}.{fn.__qualname__}"
        self._dispatcher: Any = None
        KERNELS.append(self)

        @functools.wraps(fn)
        def python(*args: Any) -> Any:
            with np.errstate(over="ignore", invalid="ignore", divide="ignore", under="ignore"):
                return fn(*args)

        #: The plain function with IEEE semantics as compiled: overflow gives inf, 0/0 NaN,
        #: silently (the law's guards detect them); what the ``"python"`` backend calls.
        self.python = python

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

    def precompile(self, *examples: Any) -> None:
        """Compile (or load) the specialisation for arguments of the types of ``examples``."""
        import numba

        self.dispatcher.compile(tuple(numba.typeof(a) for a in examples))

    def __repr__(self) -> str:
        return f"Kernel({self.name})"


def kernel(fn: Callable[..., Any]) -> Kernel:
    """The compiled entry point of ``fn`` (a function of one of :func:`source_modules`)."""
    if not getattr(sys.modules.get(fn.__module__), "KERNEL_SOURCE", False):
        raise ValueError(f"{fn.__module__}.{fn.__qualname__} is not in a kernel source module")
    return Kernel(fn)


def _make_dispatcher(fn: Callable[..., Any]) -> Any:
    import numba
    from numba.core import config

    _register_sources()
    folder = cache_dir(source_modules())
    previous = config.CACHE_DIR
    config.CACHE_DIR = str(folder)  # read once, when the dispatcher's cache is created
    namespace = _NAMESPACES.get(fn.__module__)
    try:
        # a kernel is its function's callee dispatcher: a kernel that calls another (the
        # fused loop calls the interval and the law) compiles it once per process
        shared = _DISPATCHERS.get((fn.__module__, fn.__name__))
        if shared is not None and shared.py_func.__code__ is fn.__code__:
            return shared  # caching enabled by _register_sources
        return numba.njit(cache=True, **JIT_OPTIONS)(
            fn if namespace is None else _clone(fn, namespace)
        )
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
            if name is None or name in _announced or os.environ.get(QUIET_ENV):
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
    code = getattr(getattr(disp, "py_func", None), "__code__", None)
    for k in KERNELS:
        if k.py_func.__code__ is code:
            return k.name.rsplit(".", 1)[-1]
    return None


# ------------------------------------------------------------------------------ warm marker
_WARM_MARK = "complete"


def is_warm() -> bool:
    """Whether this install's kernels were all compiled into the cache by an earlier run."""
    return (cache_dir(source_modules()) / _WARM_MARK).exists()


def mark_warm() -> None:
    """Record that a run compiled (or loaded) every kernel it needed (see :func:`is_warm`)."""
    folder = cache_dir(source_modules())
    folder.mkdir(parents=True, exist_ok=True)
    (folder / _WARM_MARK).write_text("compiled by a complete run\n")
