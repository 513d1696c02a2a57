"""The condition of the statics matrix, compiled: one-sided Jacobi singular values.

For the audit check of every robot that is not 3 + 3 (:func:`.statics.require_auditable`),
once per configuration: numpy's SVD of a 9 x 6 matrix costs more in its Python
wrapper than in LAPACK. Imported on first use (numba loads with it).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .allocators._jit import jit

__all__ = ["statics_condition"]


@jit
def singular_values(M: Any) -> Any:
    """The singular values of ``M`` (m x n, m >= n), largest first, by one-sided Jacobi."""
    A = M.copy()
    m, n = A.shape
    for _ in range(80):
        off = 0.0
        for i in range(n - 1):
            for j in range(i + 1, n):
                a = b = c = 0.0
                for k in range(m):
                    a += A[k, i] * A[k, i]
                    b += A[k, j] * A[k, j]
                    c += A[k, i] * A[k, j]
                if c == 0.0 or abs(c) <= 1e-16 * math.sqrt(a * b):
                    continue
                off = max(off, abs(c) / math.sqrt(a * b))
                zeta = (b - a) / (2.0 * c)
                t = math.copysign(1.0, zeta) / (abs(zeta) + math.sqrt(1.0 + zeta * zeta))
                cs = 1.0 / math.sqrt(1.0 + t * t)
                sn = cs * t
                for k in range(m):
                    ai, aj = A[k, i], A[k, j]
                    A[k, i] = cs * ai - sn * aj
                    A[k, j] = sn * ai + cs * aj
        if off <= 1e-15:
            break
    s = np.empty(n)
    for j in range(n):
        v = 0.0
        for k in range(m):
            v += A[k, j] * A[k, j]
        s[j] = math.sqrt(v)
    return np.sort(s)[::-1].copy()


@jit
def statics_condition(JeT: Any, JBT: Any) -> float:
    """The 2-norm condition of ``[J_e^T, -J_B^T]`` (inf where it is singular)."""
    n, d = JeT.shape
    M = np.empty((n, 2 * d))
    M[:, :d] = JeT
    M[:, d:] = -JBT
    s = singular_values(M)
    if s[-1] <= 0.0:
        return np.inf
    return float(s[0] / s[-1])
