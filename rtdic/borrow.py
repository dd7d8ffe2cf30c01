"""Views without reference counts, for the hot loops of the compiled kernels.

numba counts references to every array view and alias it creates (an atomic increment and
decrement on the owner's memory record). In the inlined ABA of :mod:`rtdic.fastplant`, whose
helpers take the model and scratch as named tuples of arrays, those counts cost about three
times the arithmetic of a small arm. A *borrowed* view carries no memory record, so numba's
counting reduces to a null check.

Rule: borrow only arrays the caller keeps alive for the whole call (a kernel's arguments), and
never let a borrowed view escape (return it or store it): it does not keep its memory alive.
"""

from __future__ import annotations

from numba import types
from numba.extending import intrinsic
from numba.np.arrayobj import make_array, populate_array


@intrinsic
def borrowed(typingctx, arr):  # type: ignore[no-untyped-def]  # noqa: ANN001, ANN201
    """A view of the array ``arr`` (same type, data, shape and strides) without a memory record.

    Valid only while ``arr`` is alive; see the module docstring.
    """
    if not isinstance(arr, types.Array):
        return None

    def codegen(context, builder, signature, args):  # noqa: ANN001, ANN202
        src = make_array(signature.args[0])(context, builder, value=args[0])
        out = make_array(signature.return_type)(context, builder)
        populate_array(out, data=src.data, shape=src.shape, strides=src.strides,
                       itemsize=src.itemsize, meminfo=None)
        return out._getvalue()

    return arr(arr), codegen


@intrinsic
def borrowed_readonly(typingctx, arr):  # type: ignore[no-untyped-def]  # noqa: ANN001, ANN201
    """:func:`borrowed`, typed read-only.

    So that kernels share one compiled callee with code that passes read-only arrays, e.g.
    :class:`~rtdic.fastplant.FastPlantModel`'s.
    """
    if not isinstance(arr, types.Array):
        return None

    def codegen(context, builder, signature, args):  # noqa: ANN001, ANN202
        src = make_array(signature.args[0])(context, builder, value=args[0])
        out = make_array(signature.return_type)(context, builder)
        populate_array(out, data=src.data, shape=src.shape, strides=src.strides,
                       itemsize=src.itemsize, meminfo=None)
        return out._getvalue()

    return arr.copy(readonly=True)(arr), codegen
