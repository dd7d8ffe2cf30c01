"""Validation helpers shared by every layer: vectors and SPD matrices from user input."""

from __future__ import annotations

import numpy as np

from rtdic.errors import DimensionError, ParameterError, shown

INPUT_LIMIT = 1e100
"""Largest magnitude of a state or signal entry a controller or model query accepts: finite but
larger values are no measurement, and their products overflow (see :mod:`rtdic.law.guard`)."""


def real_numbers(value: object, name: str) -> np.ndarray:
    """A float array from a real number or a (nested) list or array of them.

    Strings are not numbers here (``"0"`` is refused, not parsed), nor are booleans, complex
    numbers, ``None`` or other objects.

    Raises:
        ParameterError: for anything else, naming ``name``.
    """
    bad = ParameterError(f"{name} must be a number or a list of numbers, got {shown(value)}")
    if isinstance(value, str | bytes):
        raise bad
    try:
        arr = np.asarray(value)
    except (TypeError, ValueError):  # ragged lists
        raise bad from None
    if arr.dtype.kind not in "fiu":
        raise bad
    return arr.astype(float)


def as_vector(value: object, n: int, name: str, *, positive: bool = False) -> np.ndarray:
    """A read-only float vector of length ``n`` from a scalar (broadcast) or a sequence.

    Raises:
        DimensionError: for a wrong length.
        ParameterError: for non-finite values, or non-positive ones when ``positive``.
    """
    arr = np.atleast_1d(real_numbers(value, name)).copy()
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
    arr = real_numbers(value, name)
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


def as_real_array(value: object, shape: tuple[int, ...], name: str) -> np.ndarray:
    """A C-contiguous ``float64`` array of ``shape`` from an array, list or tuple of reals.

    The input is returned as is when it already is one; integers and other float widths are
    converted. Finiteness is not checked (see :func:`check_finite`).

    Raises:
        ParameterError: for anything that is not an array, list or tuple of real numbers
            (scalars, ``None``, strings, complex, boolean or object dtypes, ragged lists).
        DimensionError: for a wrong shape.
    """
    if isinstance(value, np.ndarray):
        arr = value
    elif isinstance(value, list | tuple):
        try:
            arr = np.asarray(value)
        except (TypeError, ValueError) as e:
            raise ParameterError(f"{name} must be a list of {_count(shape)} real numbers: {e}") \
                from None
    else:
        raise ParameterError(
            f"{name} must be an array of shape {shape} (a list or tuple is converted), got "
            f"{type(value).__name__} {shown(value)}"
        )
    if arr.dtype.kind not in "fiu":
        raise ParameterError(f"{name} must hold real numbers, got dtype {arr.dtype}")
    if arr.shape != shape:
        raise DimensionError(name, shape, arr.shape)
    return np.ascontiguousarray(arr, dtype=np.float64)


def check_finite(arr: np.ndarray, name: str) -> None:
    """Raise :class:`ParameterError` naming the first entry that is NaN, inf or beyond ±1e100.

    The bound is :data:`INPUT_LIMIT`.
    """
    bad = ~(np.abs(arr) <= INPUT_LIMIT)
    if bad.any():
        index = tuple(int(i) for i in np.argwhere(bad)[0])
        where = index[0] if len(index) == 1 else index
        value = arr[index]
        what = "NaN or infinite values" if not np.isfinite(value) else (
            f"values beyond ±{INPUT_LIMIT:g}")
        raise ParameterError(f"{name} contains {what} ({name}[{where}] = {value})")


ROTATION_TOLERANCE = 1e-9
"""Largest entry of ``|RᵀR − I|`` a rotation matrix may have: a rotation computed in double
precision (products of a few rotations, ``rpyToMatrix``, ``exp3``) is orthonormal to ~1e-15;
1e-9 still admits one stored in single precision and renormalised, never a scaled or sheared
matrix (whose ``log3`` would be silently wrong)."""


def as_rotation(value: object, name: str) -> np.ndarray:
    """A read-only copy of a 3×3 rotation: real, finite, ``max|RᵀR − I| ≤ 1e-9``, ``det R > 0``.

    Raises:
        ParameterError: for anything else, naming ``name`` (and how far from orthonormal).
        DimensionError: for a shape other than 3×3.
    """
    R = as_real_array(value, (3, 3), name).copy()
    check_finite(R, name)
    error = float(np.max(np.abs(R.T @ R - np.eye(3))))
    if not error <= ROTATION_TOLERANCE:
        raise ParameterError(f"{name} is not a rotation matrix: max|R^T R - I| = {error:.3g} "
                             f"exceeds {ROTATION_TOLERANCE:g}")
    if np.linalg.det(R) < 0:
        raise ParameterError(f"{name} is a reflection (det = -1), not a rotation")
    R.flags.writeable = False
    return R


def as_time(value: object, name: str = "t") -> float:
    """A time [s] from a real scalar (Python or NumPy; not a boolean), finite, within ±1e100.

    Raises:
        ParameterError: for anything else (``None``, strings, arrays, objects, NaN, inf), naming
            ``name``.
    """
    if isinstance(value, bool | np.bool_) or not isinstance(
            value, int | float | np.integer | np.floating):
        raise ParameterError(f"{name} must be a real number [s], got {type(value).__name__} "
                             f"{shown(value)}")
    t = float(value)
    if not abs(t) <= INPUT_LIMIT:
        raise ParameterError(f"{name} must be finite and within ±{INPUT_LIMIT:g} s, got {t}")
    return t


def as_times(value: object, name: str = "ts") -> np.ndarray:
    """A 1-D float array of times [s] (each as :func:`as_time` requires).

    Raises:
        ParameterError: for anything that is not a 1-D array, list or tuple of real numbers,
            or for a NaN, infinite or too large entry (naming it).
    """
    if isinstance(value, np.ndarray) and value.ndim == 1:
        arr = as_real_array(value, value.shape, name)
    elif isinstance(value, list | tuple):
        arr = as_real_array(value, (len(value),), name)
    else:
        raise ParameterError(f"{name} must be a 1-D array of times [s], got "
                             f"{type(value).__name__} {shown(value)}")
    check_finite(arr, name)
    return arr


def _count(shape: tuple[int, ...]) -> str:
    return " x ".join(str(n) for n in shape)
