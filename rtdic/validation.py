"""Validation helpers shared by every layer: vectors and SPD matrices from user input."""

from __future__ import annotations

import numpy as np

from rtdic.errors import DimensionError, ParameterError


def as_vector(value: object, n: int, name: str, *, positive: bool = False) -> np.ndarray:
    """A read-only float vector of length ``n`` from a scalar (broadcast) or a sequence.

    Raises:
        DimensionError: for a wrong length.
        ParameterError: for non-finite values, or non-positive ones when ``positive``.
    """
    try:
        arr = np.atleast_1d(np.asarray(value, dtype=float)).copy()
    except (TypeError, ValueError) as e:
        raise ParameterError(f"{name} must be a number or a list of numbers, got {value!r}") from e
    if arr.ndim != 1:
        raise DimensionError(name, (n,), arr.shape)
    if arr.size == 1 and n != 1:
        arr = np.full(n, arr[0])
    if arr.shape != (n,):
        raise DimensionError(name, (n,), arr.shape)
    if not np.all(np.isfinite(arr)):
        raise ParameterError(f"{name} must be finite, got {arr.tolist()}")
    if positive and np.any(arr <= 0):
        raise ParameterError(f"{name} must be > 0 on every axis, got {arr.tolist()}")
    arr.flags.writeable = False
    return arr


def as_spd_matrix(value: object, n: int, name: str) -> np.ndarray:
    """A symmetric positive-definite ``n×n`` matrix from a diagonal (scalar/vector) or a matrix.

    Raises:
        DimensionError: for a wrong shape.
        ParameterError: when the matrix is not symmetric positive definite.
    """
    arr = np.asarray(value, dtype=float)
    if arr.ndim <= 1:
        mat = np.diag(as_vector(arr, n, name, positive=True))
    else:
        if arr.shape != (n, n):
            raise DimensionError(name, (n, n), arr.shape)
        if not np.allclose(arr, arr.T, atol=1e-12 * max(1.0, float(np.abs(arr).max()))):
            raise ParameterError(f"{name} must be symmetric")
        eig = np.linalg.eigvalsh(arr)
        if eig[0] <= 0:
            raise ParameterError(
                f"{name} must be positive definite; its eigenvalues are {eig.tolist()}"
            )
        mat = arr.copy()
    mat.flags.writeable = False
    return mat
