"""Small dense linear algebra on plain floats, for the per-call hot path.

``numpy.linalg``'s call overhead on a 3 x 3 solve is larger than the
arithmetic; these closed forms avoid it (the benchmark report has the times).
"""

from __future__ import annotations

import math
import struct
from collections.abc import Sequence
from typing import Any

import numpy as np

from .._validate import FloatArray, well_conditioned

Mat3 = tuple[tuple[float, float, float], tuple[float, float, float], tuple[float, float, float]]

try:  # numpy's own gufunc behind np.linalg.solve, without its per-call Python checks
    from numpy.linalg import _umath_linalg

    _solve1: Any = _umath_linalg.solve1
except (ImportError, AttributeError):  # pragma: no cover - a numpy without it
    _solve1 = np.linalg.solve


def lu_solve(G: FloatArray, b: FloatArray) -> FloatArray:
    """``G x = b`` for one small, non-singular ``G`` (a Gram matrix, a KKT matrix).

    The same LAPACK LU solve as :func:`numpy.linalg.solve`, without its
    per-call Python checks; a singular ``G`` gives non-finite entries, which
    the caller checks, instead of an error.
    """
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        x: FloatArray = _solve1(G, b)
    return x


def cross(a: Any, b: Any) -> FloatArray:
    """``a x b`` of two 3-vectors: :func:`numpy.cross` without its axis handling (20x faster)."""
    a0, a1, a2 = float(a[0]), float(a[1]), float(a[2])
    b0, b1, b2 = float(b[0]), float(b[1]), float(b[2])
    return np.array((a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0))


def adjugate3(a: Sequence[Sequence[Any]]) -> tuple[tuple[Any, ...], Any, Any, Any]:
    r"""The adjugate of a 3 x 3 matrix, its determinant and two squared Frobenius norms.

    Written once for floats and for (N,) arrays of entries (a batch). Returns
    the adjugate's entries row by row (``inverse = adjugate / det``),
    :math:`\det A`, :math:`\|A\|_F^2` and :math:`\|\mathrm{adj} A\|_F^2`; the
    condition estimate is :math:`\|A\|_F \|\mathrm{adj} A\|_F / |\det A|`,
    which bounds the 2-norm condition number from above within a factor of 3.
    """
    (a00, a01, a02), (a10, a11, a12), (a20, a21, a22) = a
    c00 = a11 * a22 - a12 * a21
    c01 = a12 * a20 - a10 * a22
    c02 = a10 * a21 - a11 * a20
    c10 = a02 * a21 - a01 * a22
    c11 = a00 * a22 - a02 * a20
    c12 = a01 * a20 - a00 * a21
    c20 = a01 * a12 - a02 * a11
    c21 = a02 * a10 - a00 * a12
    c22 = a00 * a11 - a01 * a10
    det = a00 * c00 + a01 * c01 + a02 * c02
    # Row by row: the adjugate is the transposed cofactor matrix.
    adj = (c00, c10, c20, c01, c11, c21, c02, c12, c22)
    fa = (
        a00 * a00 + a01 * a01 + a02 * a02 + a10 * a10 + a11 * a11
        + a12 * a12 + a20 * a20 + a21 * a21 + a22 * a22
    )  # fmt: skip
    fc = (
        c00 * c00 + c01 * c01 + c02 * c02 + c10 * c10 + c11 * c11
        + c12 * c12 + c20 * c20 + c21 * c21 + c22 * c22
    )  # fmt: skip
    return adj, det, fa, fc


def inv3_floats(a: Sequence[Sequence[float]]) -> tuple[Mat3 | None, float]:
    r"""Inverse of a 3 x 3 matrix of floats by :func:`adjugate3`, and a condition estimate.

    Returns
    -------
    inverse : tuple of 3 tuples of 3 floats, or None
        ``None`` when the determinant is exactly zero.
    condition : float
        :math:`\|A\|_F \|A^{-1}\|_F`; ``inf`` when singular.
    """
    adj, det, fa, fc = adjugate3(a)
    if det == 0.0 or not math.isfinite(det):
        return None, math.inf
    r = 1.0 / det
    i00, i01, i02, i10, i11, i12, i20, i21, i22 = adj
    inv = ((i00 * r, i01 * r, i02 * r), (i10 * r, i11 * r, i12 * r), (i20 * r, i21 * r, i22 * r))
    return inv, float(math.sqrt(fa) * math.sqrt(fc) / abs(det))


def mv3(M: Mat3, x: list[float]) -> list[float]:
    """``M @ x`` for a 3 x 3 matrix of floats."""
    (a, b, c), (d, e, f), (g, h, i) = M
    x0, x1, x2 = x
    return [a * x0 + b * x1 + c * x2, d * x0 + e * x1 + f * x2, g * x0 + h * x1 + i * x2]


def ata3(G: Mat3) -> Mat3:
    """``G^T G`` for a 3 x 3 matrix of floats."""
    (a, b, c), (d, e, f), (g, k, m) = G
    h01 = a * b + d * e + g * k
    h02 = a * c + d * f + g * m
    h12 = b * c + e * f + k * m
    return (
        (a * a + d * d + g * g, h01, h02),
        (h01, b * b + e * e + k * k, h12),
        (h02, h12, c * c + f * f + m * m),
    )


def cond3(a: Sequence[Sequence[float]]) -> float:
    """The condition estimate of :func:`inv3_floats` without the inverse; ``inf`` when singular."""
    _, det, fa, fc = adjugate3(a)
    if det == 0.0 or not math.isfinite(det):
        return math.inf
    return float(math.sqrt(fa) * math.sqrt(fc) / abs(det))


# -- the same formulas on batches: (N, 3, 3) arrays ----------------------------


def adjugate3_batch(M: FloatArray) -> tuple[tuple[FloatArray, ...], FloatArray, FloatArray]:
    """``(adjugate entries, det, condition)`` of every (3, 3) matrix of ``M`` (N, 3, 3).

    :func:`adjugate3` on (N,) columns, elementwise over
    the batch: the formula of one matrix. Singular rows give an infinite or
    NaN condition.
    """
    entries = [[M[:, i, j] for j in range(3)] for i in range(3)]
    with np.errstate(all="ignore"):
        adj, det, fa, fc = adjugate3(entries)
        return adj, det, np.sqrt(fa) * np.sqrt(fc) / np.abs(det)


def _inv3_batch(M: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Batched 3 x 3 inverses by :func:`adjugate3_batch`, and their conditions.

    Elementwise, where ``np.linalg.inv`` calls LAPACK once per matrix.
    Singular rows give non-finite entries.
    """
    adj, det, cond = adjugate3_batch(M)
    out = np.empty((M.shape[0], 3, 3))
    with np.errstate(all="ignore"):
        r = 1.0 / det
        for k, v in enumerate(adj):
            out[:, k // 3, k % 3] = v * r
    return out, cond


def solve3_batch(M: FloatArray, rhs: FloatArray, name: str, limit: float) -> FloatArray:
    """``M^-1 rhs`` row by row, ``M`` (N, 3, 3), by :func:`adjugate3_batch`.

    The inverse is never stored: each entry of the solution is one adjugate
    row times ``rhs``, over ``det``. Raises as :func:`inv3_batch`.
    """
    adj, det, cond = adjugate3_batch(M)
    well_conditioned(cond, name, limit)
    r0, r1, r2 = rhs[:, 0], rhs[:, 1], rhs[:, 2]
    out = np.empty((M.shape[0], 3))
    with np.errstate(all="ignore"):
        r = 1.0 / det
        for i in range(3):
            out[:, i] = (adj[3 * i] * r0 + adj[3 * i + 1] * r1 + adj[3 * i + 2] * r2) * r
    return out


def check_cond3_batch(M: FloatArray, name: str, limit: float) -> None:
    """The condition test of :func:`inv3_batch` without the inverses."""
    well_conditioned(adjugate3_batch(M)[2], name, limit)


def inv3_batch(M: FloatArray, name: str, limit: float) -> FloatArray:
    """:func:`_inv3_batch` with the condition test of the scalar path.

    Raises
    ------
    SingularConfigurationError
        If a matrix is singular or its condition exceeds ``limit`` (the
        message names the first such row).
    """
    inv, cond = _inv3_batch(M)
    well_conditioned(cond, name, limit)
    return inv


#: Packers of short float vectors: ``np.frombuffer`` over packed bytes gives a
#: read-only float64 array in one call (no copy, no ``setflags``).
_PACKERS = {n: struct.Struct(f"{n}d") for n in range(1, 13)}


def readonly(value: object) -> FloatArray:
    """A read-only float array of ``value`` (a list from the hot path, or an array)."""
    if type(value) is list:
        packer = _PACKERS.get(len(value))
        if packer is not None:
            return np.frombuffer(packer.pack(*value))
    arr = np.array(value, dtype=float)
    arr.setflags(write=False)
    return arr
