"""Views without reference counts, for the hot loops of the laws, the plant and the closed loop.

A base module (like :mod:`rtdic.errors`): every layer may use it, the laws included.

numba counts references to every array view and alias it creates (an atomic increment and
decrement on the owner's memory record). In the compiled ABA, whose helpers take the model and
scratch as named tuples of arrays, those counts cost about three times the arithmetic of a small
arm. A *borrowed* view carries no memory record, so numba's counting reduces to a null check.

:func:`borrowed` is the identity in plain Python (the ``"python"`` backend runs the same source)
and an intrinsic when compiled (:mod:`rtdic.jit.intrinsics` overloads it and :func:`block`).
That relies on numba internals
(``make_array``, ``populate_array``), which is why ``pyproject.toml`` pins numba to a tested
range and ``tests/jit/test_compile.py`` checks it on the installed version.

Rule: borrow only arrays the caller keeps alive for the whole call (a kernel's arguments), and
never let a borrowed view escape (return it or store it).
"""

from __future__ import annotations

import numpy as np


def borrowed(arr: np.ndarray) -> np.ndarray:
    """``arr`` itself (plain Python); compiled, a view of it without a memory record."""
    return arr


def block(buf: np.ndarray, offset: int, shape: tuple[int, ...]) -> np.ndarray:
    """The C-contiguous view ``buf[offset : offset + prod(shape)].reshape(shape)``.

    Compiled, the view is borrowed and built without run-time checks (``buf`` must be a 1-D
    contiguous array long enough).
    """
    size = 1
    for s in shape:
        size *= s
    return buf[offset:offset + size].reshape(shape)
