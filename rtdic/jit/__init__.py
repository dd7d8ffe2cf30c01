"""The one package that imports numba: compiled kernels of the one-source functions.

* :mod:`~rtdic.jit.backend` — the backend choice (``"auto" | "compiled" | "python"``) and
  its record;
* :mod:`~rtdic.jit.compile` — :func:`kernel` compiles a function of :mod:`rtdic.law` or
  :mod:`rtdic.sim` on first call, with its callees compiled from the same source;
* :mod:`~rtdic.jit.cache` — the kernel cache, keyed by a hash of the kernel sources;
* :mod:`~rtdic.jit.intrinsics` — the compiled side of :mod:`rtdic.views` (reference-count-free
  views, the identity in plain Python) and of :mod:`~rtdic.jit.ccall` (MuJoCo's C functions);

Importing this package does not import numba; compiling does.
"""

from rtdic.jit.backend import BACKENDS, Backend, BackendChoice, choose_backend
from rtdic.jit.compile import KERNELS, Kernel, kernel, source_modules

__all__ = ["BACKENDS", "KERNELS", "Backend", "BackendChoice", "Kernel", "source_modules",
           "choose_backend", "kernel"]
