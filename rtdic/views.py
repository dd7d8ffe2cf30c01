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


class Layout:
    """A packed buffer declared once: its fields ``(name, shape)`` in the order they are laid out.

    A shape has one or two entries, each an ``int`` or the name of a size given at allocation
    (``"m"``, ``"nv"``...). :meth:`table` gives, for given sizes, every field's offset and shape
    as rows ``(offset, rows, columns)`` of an integer array (a vector: one column), which the
    buffer's owner stores with the buffer; compiled code cuts the views from it
    (``block(W, t[k, 0], (t[k, 1], t[k, 2]))``, ``block(W, t[k, 0], (t[k, 1],))``).
    """

    def __init__(self, *fields: tuple[str, tuple[int | str, ...]]):
        self.fields = fields
        self.names = tuple(name for name, _ in fields)

    def indices(self, *names: str) -> range:
        """The fields' row numbers in the table (``names``: all the fields, in order)."""
        if names != self.names:
            raise ValueError(f"fields {names} are not the layout's {self.names}")
        return range(len(names))

    def table(self, **sizes: int) -> np.ndarray:
        """``(len(fields), 3)`` int64: each field's offset, rows and columns for ``sizes``."""
        t = np.zeros((len(self.fields), 3), dtype=np.int64)
        o = 0
        for k, (_, shape) in enumerate(self.fields):
            dims = [s if isinstance(s, int) else sizes[s] for s in shape] + [1]
            t[k] = o, dims[0], dims[1]
            o += dims[0] * dims[1]
        return t

    def size(self, **sizes: int) -> int:
        """The buffer's length for ``sizes``."""
        t = self.table(**sizes)
        return int(t[-1, 0] + t[-1, 1] * t[-1, 2]) if len(t) else 0

    def views(self, buf: np.ndarray, table: np.ndarray) -> dict[str, np.ndarray]:
        """Every field of ``buf`` as a named view (Python side: for the buffer's owner)."""
        return {name: block(buf, int(t[0]), (int(t[1]),) if len(shape) == 1
                            else (int(t[1]), int(t[2])))
                for (name, shape), t in zip(self.fields, table, strict=True)}
