"""The compiled side of :mod:`rtdic.jit.borrow`: intrinsics overloading ``borrowed``/``block``.

Imported only when kernels are compiled. Uses numba internals (``make_array``,
``populate_array``): numba is pinned to a tested range in ``pyproject.toml``.
"""

from __future__ import annotations

from numba import types
from numba.core import cgutils
from numba.extending import intrinsic, overload
from numba.np.arrayobj import make_array, populate_array

from rtdic.jit.borrow import block, borrowed


@intrinsic
def _borrow(typingctx, arr):  # noqa: ANN001, ANN202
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
def _block(typingctx, buf, offset, shape):  # noqa: ANN001, ANN202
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


@overload(borrowed)
def _borrowed_impl(arr):  # noqa: ANN001, ANN202
    return lambda arr: _borrow(arr)


@overload(block)
def _block_impl(buf, offset, shape):  # noqa: ANN001, ANN202
    return lambda buf, offset, shape: _block(buf, offset, shape)
