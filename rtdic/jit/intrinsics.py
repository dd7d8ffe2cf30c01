"""The compiled side of :mod:`rtdic.views` and :mod:`rtdic.jit.ccall`: intrinsics.

Imported only when kernels are compiled. Uses numba internals (``make_array``,
``populate_array``): numba is pinned to a tested range in ``pyproject.toml``.
"""

from __future__ import annotations

from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic, overload
from numba.np.arrayobj import make_array, populate_array

from rtdic.jit.ccall import call_md, call_md_i, call_md_jac, call_md_jacdot
from rtdic.views import block, borrowed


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


# ------------------------------------------------------------- C calls by address (ccall)
def _void_ptr(builder, value):  # noqa: ANN001, ANN202
    return builder.inttoptr(value, ir.IntType(8).as_pointer())


def _data_ptr(context, builder, arrtype, value):  # noqa: ANN001, ANN202
    return builder.bitcast(make_array(arrtype)(context, builder, value=value).data,
                           ir.IntType(8).as_pointer())


def _c_call(builder, fn, args):  # noqa: ANN001, ANN202
    fnty = ir.FunctionType(ir.VoidType(), [a.type for a in args])
    builder.call(builder.inttoptr(fn, fnty.as_pointer()), args)


def _model_data_jac(context, builder, signature, args):  # noqa: ANN001, ANN202
    """``fn`` and the C arguments ``m, d, jac6[:3], jac6[3:]`` of a Jacobian call."""
    f, mm, dd = (context.cast(builder, a, t, types.int64)
                 for a, t in zip(args[:3], signature.args[:3], strict=True))
    arr = make_array(signature.args[3])(context, builder, value=args[3])
    nv = builder.extract_value(arr.shape, 1)
    jacr = builder.gep(arr.data, [builder.mul(nv, ir.Constant(nv.type, 3))])
    i8p = ir.IntType(8).as_pointer()
    return (f, _void_ptr(builder, mm), _void_ptr(builder, dd), builder.bitcast(arr.data, i8p),
            builder.bitcast(jacr, i8p))


@intrinsic
def _call_md(typingctx, fn, m, d):  # noqa: ANN001, ANN202
    if not all(isinstance(t, types.Integer) for t in (fn, m, d)):
        return None

    def codegen(context, builder, signature, args):  # noqa: ANN001, ANN202
        f, mm, dd = (context.cast(builder, a, t, types.int64)
                     for a, t in zip(args, signature.args, strict=True))
        _c_call(builder, f, [_void_ptr(builder, mm), _void_ptr(builder, dd)])
        return context.get_dummy_value()

    return types.void(fn, m, d), codegen


@intrinsic
def _call_md_i(typingctx, fn, m, d, i):  # noqa: ANN001, ANN202
    if not all(isinstance(t, types.Integer) for t in (fn, m, d, i)):
        return None

    def codegen(context, builder, signature, args):  # noqa: ANN001, ANN202
        f, mm, dd = (context.cast(builder, a, t, types.int64)
                     for a, t in zip(args[:3], signature.args[:3], strict=True))
        n = context.cast(builder, args[3], signature.args[3], types.int32)
        _c_call(builder, f, [_void_ptr(builder, mm), _void_ptr(builder, dd), n])
        return context.get_dummy_value()

    return types.void(fn, m, d, i), codegen


@intrinsic
def _call_md_jac(typingctx, fn, m, d, jac6, index):  # noqa: ANN001, ANN202
    if not (isinstance(jac6, types.Array) and jac6.ndim == 2 and jac6.layout == "C"):
        return None

    def codegen(context, builder, signature, args):  # noqa: ANN001, ANN202
        head = _model_data_jac(context, builder, signature, args)
        idx = context.cast(builder, args[4], signature.args[4], types.int32)
        _c_call(builder, head[0], [*head[1:], idx])
        return context.get_dummy_value()

    return types.void(fn, m, d, jac6, index), codegen


@intrinsic
def _call_md_jacdot(typingctx, fn, m, d, jac6, point, index):  # noqa: ANN001, ANN202
    if not (isinstance(jac6, types.Array) and jac6.ndim == 2 and jac6.layout == "C"
            and isinstance(point, types.Array) and point.layout == "C"):
        return None

    def codegen(context, builder, signature, args):  # noqa: ANN001, ANN202
        head = _model_data_jac(context, builder, signature, args)
        pt = _data_ptr(context, builder, signature.args[4], args[4])
        idx = context.cast(builder, args[5], signature.args[5], types.int32)
        _c_call(builder, head[0], [*head[1:], pt, idx])
        return context.get_dummy_value()

    return types.void(fn, m, d, jac6, point, index), codegen


@overload(call_md)
def _call_md_impl(fn, m, d):  # noqa: ANN001, ANN202
    return lambda fn, m, d: _call_md(fn, m, d)


@overload(call_md_i)
def _call_md_i_impl(fn, m, d, i):  # noqa: ANN001, ANN202
    return lambda fn, m, d, i: _call_md_i(fn, m, d, i)


@overload(call_md_jac)
def _call_md_jac_impl(fn, m, d, jac6, index):  # noqa: ANN001, ANN202
    return lambda fn, m, d, jac6, index: _call_md_jac(fn, m, d, jac6, index)


@overload(call_md_jacdot)
def _call_md_jacdot_impl(fn, m, d, jac6, point, index):  # noqa: ANN001, ANN202
    return lambda fn, m, d, jac6, point, index: _call_md_jacdot(fn, m, d, jac6, point, index)
