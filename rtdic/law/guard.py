"""Finite-input and finite-result guards of a controller step, so that a bad sample changes nothing.

A law step first checks that every input it will read is finite and within ``±``
:data:`INPUT_LIMIT` (:data:`BAD_INPUT` otherwise, before any state is touched): ``q̇ = 1e300``
is no measurement, and products of such values overflow. Large gains can still overflow; a
stateful law therefore saves what one step overwrites, and when the result is not finite
restores it and reports :data:`BAD_RESULT`. Either way the controller is as it was before the
call, and its owner raises a typed error naming the argument.
"""

from __future__ import annotations

import math

import numpy as np

from rtdic.validation import INPUT_LIMIT, ROTATION_TOLERANCE

KERNEL_SOURCE = True  # rtdic.jit compiles this module's functions from this one source

#: Step status: done; an input was NaN, infinite or beyond ±INPUT_LIMIT (nothing changed); the
#: result overflowed (the state was restored); an input had the wrong length (nothing changed).
OK, BAD_INPUT, BAD_RESULT, BAD_SHAPE = 0, 1, 2, 3



def finite_vector(a: np.ndarray) -> bool:
    """Whether every entry of the vector ``a`` is finite (a result)."""
    for i in range(a.shape[0]):
        if not math.isfinite(a[i]):
            return False
    return True


def bounded_vector(a: np.ndarray) -> bool:
    """Whether every entry of the vector ``a`` is within ``±INPUT_LIMIT`` (an input)."""
    for i in range(a.shape[0]):
        if not abs(a[i]) <= INPUT_LIMIT:
            return False
    return True


def finite_matrix(a: np.ndarray) -> bool:
    """Whether every entry of the matrix ``a`` is finite (a result)."""
    for i in range(a.shape[0]):
        for j in range(a.shape[1]):
            if not math.isfinite(a[i, j]):
                return False
    return True


def bounded_matrix(a: np.ndarray) -> bool:
    """Whether every entry of the matrix ``a`` is within ``±INPUT_LIMIT`` (an input)."""
    for i in range(a.shape[0]):
        for j in range(a.shape[1]):
            if not abs(a[i, j]) <= INPUT_LIMIT:
                return False
    return True


def bounded_rows(a: np.ndarray, rows: np.ndarray) -> bool:
    """Whether the listed rows of the matrix ``a`` (a Jacobian's task rows) are bounded."""
    for r in range(rows.shape[0]):
        for j in range(a.shape[1]):
            if not abs(a[rows[r], j]) <= INPUT_LIMIT:
                return False
    return True


def rotation_matrix(R: np.ndarray) -> bool:
    """Whether the 3×3 ``R`` is bounded and a rotation: ``max|RᵀR − I| ≤ 1e-9``, ``det R > 0``.

    The bound is :data:`~rtdic.validation.ROTATION_TOLERANCE` (an input: a reference
    orientation; ``log3`` of a scaled or sheared matrix would be silently wrong).
    """
    if not bounded_matrix(R):
        return False
    for i in range(3):
        for j in range(3):
            dot = R[0, i] * R[0, j] + R[1, i] * R[1, j] + R[2, i] * R[2, j]
            if not abs(dot - (1.0 if i == j else 0.0)) <= ROTATION_TOLERANCE:
                return False
    det = (R[0, 0] * (R[1, 1] * R[2, 2] - R[1, 2] * R[2, 1])
           - R[0, 1] * (R[1, 0] * R[2, 2] - R[1, 2] * R[2, 0])
           + R[0, 2] * (R[1, 0] * R[2, 1] - R[1, 1] * R[2, 0]))
    return det > 0.0
