"""Calls of C functions by address, the same source in plain Python and compiled.

A kernel that drives a C library (MuJoCo, :mod:`rtdic.sim.mujoco_kernels`) holds the library's
function addresses and its objects' addresses as integers, and calls them through the
functions below: in plain Python through :mod:`ctypes`, compiled through the intrinsics of
:mod:`rtdic.jit.intrinsics` (a call of the address, no Python, no GIL). The addresses are
arguments, not constants, so the machine code stays cacheable. Four C signatures are enough
for MuJoCo's forward passes (``mj_fwdPosition(m, d)``, ``mj_Euler``, …), ``mj_RungeKutta``,
``mj_jacSite`` and ``mj_jacDot``.

Rule: the caller keeps the objects behind every address alive for the whole call.
"""

from __future__ import annotations

import ctypes

import numpy as np

_VP, _I = ctypes.c_void_p, ctypes.c_int
_MD = ctypes.CFUNCTYPE(None, _VP, _VP)
_MD_I = ctypes.CFUNCTYPE(None, _VP, _VP, _I)
_MD_JAC = ctypes.CFUNCTYPE(None, _VP, _VP, _VP, _VP, _I)
_MD_JACDOT = ctypes.CFUNCTYPE(None, _VP, _VP, _VP, _VP, _VP, _I)


def address(arr: np.ndarray) -> int:
    """The address of a C-contiguous array's first element (plain Python only)."""
    if not arr.flags.c_contiguous:
        raise ValueError("a C call needs a C-contiguous array")
    return int(arr.ctypes.data)


def call_md(fn: int, m: int, d: int) -> None:
    """``fn(m, d)`` for ``void fn(const mjModel*, mjData*)``."""
    _MD(int(fn))(int(m), int(d))


def call_md_i(fn: int, m: int, d: int, i: int) -> None:
    """``fn(m, d, i)`` for ``void fn(const mjModel*, mjData*, int)`` (``mj_RungeKutta``)."""
    _MD_I(int(fn))(int(m), int(d), int(i))


def call_md_jac(fn: int, m: int, d: int, jac6: np.ndarray, index: int) -> None:
    """``fn(m, d, jac6[:3], jac6[3:], index)``: ``jac6`` a C-contiguous ``(6, nv)`` array."""
    base = address(jac6)
    _MD_JAC(int(fn))(int(m), int(d), base, base + 3 * jac6.shape[1] * 8, int(index))


def call_md_jacdot(fn: int, m: int, d: int, jac6: np.ndarray, point: np.ndarray,
                   index: int) -> None:
    """``fn(m, d, jac6[:3], jac6[3:], point, index)`` (``mj_jacDot``'s signature)."""
    base = address(jac6)
    _MD_JACDOT(int(fn))(int(m), int(d), base, base + 3 * jac6.shape[1] * 8, address(point),
                        int(index))
