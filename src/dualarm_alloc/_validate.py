"""Input checks used where data enters the library."""

from __future__ import annotations

import math
from typing import Any, TypeGuard

import numpy as np
from numpy.typing import NDArray

from .exceptions import GeometryError, InputError, SingularConfigurationError

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]

#: The largest magnitude an input may have, in SI units. No physical angle,
#: length, wrench or torque comes near it; far larger values (~1e150) overflow
#: the squared residuals the solvers compare, and well before that the dynamic
#: range between wrenches and torque bounds defeats every QP backend.
MAX_MAGNITUDE = 1e12

#: dtype kinds accepted as real numbers: float, signed and unsigned integers.
_REAL_KINDS = "fiu"


def real_array(field: str, value: Any) -> FloatArray:
    """``value`` as a new float64 array of finite reals within :data:`MAX_MAGNITUDE`.

    Strings, booleans, complex numbers and ``None`` are refused rather than
    converted: ``"20"`` is not a torque, ``True`` is not a length.

    Raises
    ------
    InputError
        For anything but finite real numbers of magnitude at most
        :data:`MAX_MAGNITUDE`.
    """
    if isinstance(value, (str, bytes)):
        raise InputError(field, f"expected numbers, got the string {value!r}")
    try:
        raw = np.asarray(value)
    except (TypeError, ValueError) as exc:
        raise InputError(field, f"expected an array of numbers, got {value!r}") from exc
    kind = raw.dtype.kind
    if kind == "O":  # a ragged list or Python objects: each must be a real number
        flat = raw.ravel().tolist()
        if not flat or not all(_is_real(v) for v in flat):
            raise InputError(field, f"expected an array of real numbers, got {value!r}")
    elif kind not in _REAL_KINDS:
        what = {"b": "booleans", "c": "complex numbers", "U": "strings", "S": "bytes"}
        raise InputError(
            field, f"expected real numbers, got {what.get(kind, raw.dtype.name)}: {value!r}"
        )
    try:
        # A copy: results keep these arrays read-only, the caller's must stay writable.
        arr = np.array(raw, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InputError(field, f"expected an array of numbers, got {value!r}") from exc
    _check_finite(field, arr)
    return arr


def _is_real(v: Any) -> bool:
    if isinstance(v, (bool, np.bool_, str, bytes, complex, np.complexfloating)) or v is None:
        return False
    try:
        float(v)
    except (TypeError, ValueError):
        return False
    return True


def _check_finite(field: str, arr: FloatArray) -> None:
    if arr.size == 0:
        return
    if not np.all(np.isfinite(arr)):
        raise InputError(field, f"contains NaN or inf: {arr}")
    big = float(np.max(np.abs(arr)))
    if big > MAX_MAGNITUDE:
        raise InputError(
            field,
            f"magnitude {big:.3g} exceeds {MAX_MAGNITUDE:.0e}: inputs are in SI units "
            "(m, rad, N, N·m), and no physical value comes near",
        )


def vector(field: str, value: Any, size: int | None = None) -> FloatArray:
    """Return ``value`` as a finite float vector, checking its length.

    Raises
    ------
    InputError
        If the value is not a 1-D array of ``size`` finite numbers.
    """
    if (
        type(value) is np.ndarray
        and value.dtype is _F64
        and value.ndim == 1
        and (size is None or value.shape[0] == size)
        and in_range_list(value.tolist())
    ):  # the common case, without real_array's dtype inspection
        copy: FloatArray = value.copy()  # results keep these read-only; the caller's stay writable
        return copy
    arr = real_array(field, value)
    if arr.ndim != 1 or (size is not None and arr.shape[0] != size):
        want = f"({size},)" if size is not None else "a 1-D array"
        raise InputError(field, f"expected shape {want}, got {arr.shape}")
    return arr


def floats(field: str, value: Any, size: int) -> list[float]:
    """:func:`vector` as a list of floats, without a copy for a float64 array.

    The allocator's hot path takes this: for a float64 array of the right
    shape it costs one ``tolist``; anything else goes through :func:`vector`,
    with its errors.
    """
    if type(value) is np.ndarray and value.dtype is _F64 and value.shape == (size,):
        out: list[float] = value.tolist()
        if in_range_list(out):
            return out
    return vector(field, value, size).tolist()  # type: ignore[no-any-return]


_F64 = np.dtype(np.float64)


def is_f64_vector(v: Any, n: int) -> TypeGuard[FloatArray]:
    """``v`` is a float64 ndarray of shape ``(n,)`` (its entries not yet checked)."""
    return type(v) is np.ndarray and v.dtype is _F64 and v.shape == (n,)


def step_floats(
    q: Any, f_e: Any, w_d: Any, n: int, d: int = 3
) -> tuple[list[float], list[float], list[float]] | None:
    """``q``, ``f_e``, ``w_d`` as lists when all three are finite float64 vectors of sizes n, d, d.

    One check for the three inputs of a control step; ``None`` for anything
    else, which the caller then checks one by one with :func:`floats` (and
    its errors).
    """
    if is_f64_vector(q, n) and is_f64_vector(f_e, d) and is_f64_vector(w_d, d):
        a, b, c = q.tolist(), f_e.tolist(), w_d.tolist()
        if in_range_list(a + b + c):
            return a, b, c
    return None


def wrenches(f_e: Any, w_d: Any, d: int) -> tuple[FloatArray, FloatArray]:
    """:func:`vector` of ``f_e`` and ``w_d`` (size ``d``), in one check for float64 arrays."""
    if (
        is_f64_vector(f_e, d)
        and is_f64_vector(w_d, d)
        and in_range_list(f_e.tolist() + w_d.tolist())
    ):
        return f_e.copy(), w_d.copy()
    return vector("f_e", f_e, d), vector("w_d", w_d, d)


def wrench_arrays(f_e: Any, w_d: Any, d: int) -> tuple[FloatArray, FloatArray, bool]:
    """:func:`step_arrays` without ``q``: ``(f_e, w_d, checked)``."""
    if is_f64_vector(f_e, d) and is_f64_vector(w_d, d):
        return f_e.copy(), w_d.copy(), False
    return vector("f_e", f_e, d), vector("w_d", w_d, d), True


def step_arrays(
    q: Any, f_e: Any, w_d: Any, n: int, d: int
) -> tuple[FloatArray, FloatArray, FloatArray, bool]:
    """The three inputs of a control step as float64 vectors: ``(q, f_e, w_d, checked)``.

    Copies, as :func:`vector` makes. Float64 arrays of the right shapes are
    taken as they are, with ``checked`` False: their entries are still to be
    checked (the compiled step does it, with :func:`in_range`'s rule, and
    calls :func:`vector` for the error). Anything else is checked here field
    by field, with its errors.
    """
    if is_f64_vector(q, n) and is_f64_vector(f_e, d) and is_f64_vector(w_d, d):
        return q.copy(), f_e.copy(), w_d.copy(), False
    return vector("q", q, n), vector("f_e", f_e, d), vector("w_d", w_d, d), True


#: The status a compiled call returns where :func:`in_range` fails for an input
#: (nothing computed; the caller raises :func:`vector`'s error).
BAD_INPUT = -2


def in_range(v: Any) -> bool:
    """Every entry of ``v`` finite and within :data:`MAX_MAGNITUDE` (plain loop, compilable)."""
    for i in range(len(v)):
        if not abs(v[i]) <= MAX_MAGNITUDE:  # NaN fails too
            return False
    return True


def in_range_list(values: list[float]) -> bool:
    """All finite and within :data:`MAX_MAGNITUDE`.

    A sum of plain floats is NaN or inf iff an entry is (the entries are
    bounded, so it cannot overflow); ``min``/``max`` skip a NaN, hence both.
    """
    if not values:
        return True
    return (
        math.isfinite(sum(values))
        and -MAX_MAGNITUDE <= min(values)
        and max(values) <= MAX_MAGNITUDE
    )


def matrix(field: str, value: Any, shape: tuple[int | None, int | None]) -> FloatArray:
    """Return ``value`` as a finite 2-D float array of the given shape."""
    arr = real_array(field, value)
    ok = arr.ndim == 2 and all(w is None or w == s for w, s in zip(shape, arr.shape, strict=True))
    if not ok:
        want = "(" + ", ".join("any" if w is None else str(w) for w in shape) + ")"
        raise InputError(field, f"expected shape {want}, got {arr.shape}")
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
    if not _is_real(value) or np.ndim(value) != 0:
        raise GeometryError(field, f"expected a length in metres, got {value!r}")
    x = float(value)
    if not np.isfinite(x) or x <= 0.0 or x > MAX_MAGNITUDE:
        raise GeometryError(field, f"must be a positive finite length [m], got {x}")
    return x


def scalar(field: str, value: Any, *, positive: bool = False) -> float:
    """Return ``value`` as a finite float, optionally strictly positive."""
    if not _is_real(value) or np.ndim(value) != 0:
        raise InputError(field, f"expected a real number, got {value!r}")
    x = float(value)
    if not np.isfinite(x):
        raise InputError(field, f"must be finite, got {x}")
    if abs(x) > MAX_MAGNITUDE:
        raise InputError(field, f"magnitude {abs(x):.3g} exceeds {MAX_MAGNITUDE:.0e} (SI units)")
    if positive and x <= 0.0:
        raise InputError(field, f"must be positive, got {x}")
    return x


def well_conditioned(cond: Any, name: str, limit: float) -> None:
    """Raise :class:`SingularConfigurationError` where a condition number exceeds ``limit``.

    ``cond`` is one number or one per row of a batch; for a batch the message
    names the first bad row (``G_v (row 17)``). NaN and inf count as singular.
    """
    if type(cond) is float and cond <= limit:  # one finite number: the per-step path
        return
    c = np.asarray(cond, dtype=float)
    bad = ~(np.isfinite(c) & (c <= limit))
    if np.any(bad):
        row = int(np.flatnonzero(bad)[0]) if c.ndim else None
        value = float(c.ravel()[row or 0])
        raise SingularConfigurationError(
            name, value if math.isfinite(value) else math.inf, limit, row
        )
