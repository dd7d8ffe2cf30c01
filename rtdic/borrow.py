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
from numba.core import cgutils
from numba.extending import intrinsic
from numba.np.arrayobj import make_array, populate_array


@intrinsic
def borrowed(typingctx, arr):  # noqa: ANN001, ANN201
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
def borrowed_readonly(typingctx, arr):  # noqa: ANN001, ANN201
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


@intrinsic
def block(typingctx, buf, offset, shape):  # noqa: ANN001, ANN201
    """The C-contiguous view ``buf[offset : offset + prod(shape)].reshape(shape)``, borrowed.

    For packed buffers: the same view as slicing and reshaping, without their run-time checks
    (``buf`` must be a 1-D contiguous array long enough; nothing is checked).
    """
    if not (isinstance(buf, types.Array) and buf.ndim == 1 and buf.layout == "C"
            and isinstance(shape, types.BaseTuple) and isinstance(offset, types.Integer)):
        return None
    ndim = len(shape)
    ret = types.Array(buf.dtype, ndim, "C", readonly=not buf.mutable)

    def codegen(context, builder, signature, args):  # noqa: ANN001, ANN202
        src = make_array(signature.args[0])(context, builder, value=args[0])
        off = context.cast(builder, args[1], signature.args[1], types.intp)
        dims = [context.cast(builder, d, t, types.intp)
                for d, t in zip(cgutils.unpack_tuple(builder, args[2], ndim),
                                signature.args[2], strict=True)]
        strides, stride = [], src.itemsize
        for d in reversed(dims):
            strides.insert(0, stride)
            stride = builder.mul(stride, d)
        out = make_array(signature.return_type)(context, builder)
        populate_array(out, data=builder.gep(src.data, [off]),
                       shape=cgutils.pack_array(builder, dims),
                       strides=cgutils.pack_array(builder, strides), itemsize=src.itemsize,
                       meminfo=None)
        return out._getvalue()

    return ret(buf, offset, shape), codegen
