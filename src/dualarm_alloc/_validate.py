"""Input checks used where data enters the library."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .exceptions import GeometryError, InputError

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]


def vector(field: str, value: Any, size: int | None = None) -> FloatArray:
    """Return ``value`` as a finite float vector, checking its length.

    Raises
    ------
    InputError
        If the value is not a 1-D array of ``size`` finite numbers.
    """
    try:
        # A copy: results keep these arrays read-only, the caller's must stay writable.
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InputError(field, f"expected an array of numbers, got {value!r}") from exc
    if arr.ndim != 1 or (size is not None and arr.shape[0] != size):
        want = f"({size},)" if size is not None else "a 1-D array"
        raise InputError(field, f"expected shape {want}, got {arr.shape}")
    # A sum of plain floats is non-finite iff an entry is (or the sum overflows
    # past 1e308, far beyond any physical input); 10x cheaper than np.isfinite.
    if not math.isfinite(sum(arr.tolist())):
        raise InputError(field, f"contains NaN or inf: {arr}")
    return arr


def floats(field: str, value: Any, size: int) -> list[float]:
    """:func:`vector` as a list of floats, without a copy for a float64 array.

    The allocator's hot path takes this: for a float64 array of the right
    shape it costs one ``tolist``; anything else goes through :func:`vector`,
    with its errors.
    """
    if type(value) is np.ndarray and value.dtype is _F64 and value.shape == (size,):
        out: list[float] = value.tolist()
        if math.isfinite(sum(out)):
            return out
    return vector(field, value, size).tolist()  # type: ignore[no-any-return]


_F64 = np.dtype(np.float64)


def step_floats(
    q: Any, f_e: Any, w_d: Any, n: int
) -> tuple[list[float], list[float], list[float]] | None:
    """``q``, ``f_e``, ``w_d`` as lists when all three are finite float64 vectors of sizes n, 3, 3.

    One check for the three inputs of a control step; ``None`` for anything
    else, which the caller then checks one by one with :func:`floats` (and
    its errors).
    """
    if (
        type(q) is np.ndarray
        and type(f_e) is np.ndarray
        and type(w_d) is np.ndarray
        and q.dtype is _F64
        and f_e.dtype is _F64
        and w_d.dtype is _F64
        and q.shape == (n,)
        and f_e.shape == (3,)
        and w_d.shape == (3,)
    ):
        a, b, c = q.tolist(), f_e.tolist(), w_d.tolist()
        if math.isfinite(sum(a) + sum(b) + sum(c)):
            return a, b, c
    return None


def matrix(field: str, value: Any, shape: tuple[int | None, int | None]) -> FloatArray:
    """Return ``value`` as a finite 2-D float array of the given shape."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InputError(field, f"expected a matrix of numbers, got {value!r}") from exc
    ok = arr.ndim == 2 and all(w is None or w == s for w, s in zip(shape, arr.shape, strict=True))
    if not ok:
        want = "(" + ", ".join("any" if w is None else str(w) for w in shape) + ")"
        raise InputError(field, f"expected shape {want}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InputError(field, "contains NaN or inf")
    return arr


def spd(field: str, value: Any, size: int) -> FloatArray:
    """Return ``value`` as a symmetric positive-definite ``size`` x ``size`` matrix."""
    arr = matrix(field, value, (size, size))
    if not np.allclose(arr, arr.T, rtol=1e-12, atol=1e-12 * max(1.0, float(np.abs(arr).max()))):
        raise InputError(field, "must be symmetric")
    try:
        np.linalg.cholesky(arr)
    except np.linalg.LinAlgError as exc:
        raise InputError(field, "must be positive definite") from exc
    return arr


def length(field: str, value: Any) -> float:
    """Return ``value`` as a positive finite length [m]."""
    try:
        x = float(value)
    except (TypeError, ValueError) as exc:
        raise GeometryError(field, f"expected a length in metres, got {value!r}") from exc
    if not np.isfinite(x) or x <= 0.0:
        raise GeometryError(field, f"must be a positive finite length [m], got {x}")
    return x


def scalar(field: str, value: Any, *, positive: bool = False) -> float:
    """Return ``value`` as a finite float, optionally strictly positive."""
    try:
        x = float(value)
    except (TypeError, ValueError) as exc:
        raise InputError(field, f"expected a number, got {value!r}") from exc
    if not np.isfinite(x):
        raise InputError(field, f"must be finite, got {x}")
    if positive and x <= 0.0:
        raise InputError(field, f"must be positive, got {x}")
    return x
