r"""Exact box-constrained least squares for a handful of variables, in plain floats.

.. math::

    \min_x \tfrac12 x^T H x - c^T x \quad\text{s.t.}\quad l \le x \le u,
    \qquad H \succ 0

by the primal active-set method (Nocedal and Wright, Algorithm 16.3) on
Python floats: for three variables it ends in a few iterations, each a
Gaussian elimination of at most 3 x 3, and costs a few microseconds where a
call into any compiled QP solver costs ten.

It serves the decoupled strict problem of the paper's 3 + 3 robot (see
:mod:`dualarm_alloc.qp`): there the task level touches only the task-arm
torques and, once the task wrench is fixed, the compensation level only the
clamping-arm torques, each a strictly convex least squares in a box.
"""

from __future__ import annotations

from collections.abc import Sequence

__all__ = ["box_qp", "solve_small"]

#: A step shorter than this (relative to the iterate) counts as zero.
STEP_TOL = 1e-13
#: Multipliers above -DUAL_TOL (relative to the gradient scale) count as
#: having the right sign.
DUAL_TOL = 1e-12


def solve_small(A: Sequence[Sequence[float]], b: Sequence[float]) -> list[float]:
    """Solve a small dense linear system by Gaussian elimination with pivoting.

    Raises
    ------
    ZeroDivisionError
        If the matrix is singular.
    """
    n = len(b)
    if n == 1:
        return [b[0] / A[0][0]]
    if n == 2:
        (a, bb), (c, d) = A
        det = a * d - bb * c
        return [(d * b[0] - bb * b[1]) / det, (a * b[1] - c * b[0]) / det]
    if n == 3:
        (a00, a01, a02), (a10, a11, a12), (a20, a21, a22) = A
        c00 = a11 * a22 - a12 * a21
        c01 = a12 * a20 - a10 * a22
        c02 = a10 * a21 - a11 * a20
        det = a00 * c00 + a01 * c01 + a02 * c02
        b0, b1, b2 = b
        return [
            (c00 * b0 + (a02 * a21 - a01 * a22) * b1 + (a01 * a12 - a02 * a11) * b2) / det,
            (c01 * b0 + (a00 * a22 - a02 * a20) * b1 + (a02 * a10 - a00 * a12) * b2) / det,
            (c02 * b0 + (a01 * a20 - a00 * a21) * b1 + (a00 * a11 - a01 * a10) * b2) / det,
        ]
    M = [[*map(float, A[i]), float(b[i])] for i in range(n)]
    for k in range(n):
        p = max(range(k, n), key=lambda i: abs(M[i][k]))
        if M[p][k] == 0.0:
            raise ZeroDivisionError("singular matrix")
        M[k], M[p] = M[p], M[k]
        piv = M[k]
        for i in range(k + 1, n):
            f = M[i][k] / piv[k]
            if f:
                row = M[i]
                for j in range(k, n + 1):
                    row[j] -= f * piv[j]
    x = [0.0] * n
    for i in range(n - 1, -1, -1):
        row = M[i]
        x[i] = (row[n] - sum(row[j] * x[j] for j in range(i + 1, n))) / row[i]
    return x


def box_qp(
    H: Sequence[Sequence[float]],
    c: Sequence[float],
    lo: Sequence[float],
    hi: Sequence[float],
    max_iter: int = 100,
) -> tuple[list[float], list[int]]:
    """Minimise ``0.5 x^T H x - c^T x`` over the box ``lo <= x <= hi``.

    Parameters
    ----------
    H : (k, k) sequence
        Symmetric positive-definite Hessian.
    c : (k,) sequence
        Linear term (with a minus sign, as in ``H x = c`` unconstrained).
    lo, hi : (k,) sequence
        Bounds, ``lo <= hi``.

    Returns
    -------
    x : list of float
        The unique minimiser.
    active : list of int
        Per variable: ``-1`` at its lower bound, ``+1`` at its upper bound,
        ``0`` free.

    Raises
    ------
    RuntimeError
        If the active set cycles past ``max_iter`` (not seen for ``k <= 6``).
    """
    k = len(c)
    x = solve_small(H, c)
    if all(lo[i] <= x[i] <= hi[i] for i in range(k)):
        return x, [0] * k
    W = [0] * k
    for i in range(k):
        if x[i] <= lo[i]:
            x[i], W[i] = float(lo[i]), -1
        elif x[i] >= hi[i]:
            x[i], W[i] = float(hi[i]), 1
    for _ in range(max_iter):
        g = [sum(H[i][j] * x[j] for j in range(k)) - c[i] for i in range(k)]
        free = [i for i in range(k) if W[i] == 0]
        step = (
            solve_small([[H[i][j] for j in free] for i in free], [-g[i] for i in free])
            if free
            else []
        )
        scale = 1.0 + max(abs(v) for v in x)
        if all(abs(s) <= STEP_TOL * scale for s in step):
            # Stationary on the working set: bound multipliers must push inward.
            gscale = 1.0 + max(abs(v) for v in g)
            worst, value = -1, -DUAL_TOL * gscale
            for i in range(k):
                if W[i]:
                    lam = g[i] if W[i] < 0 else -g[i]
                    if lam < value:
                        worst, value = i, lam
            if worst < 0:
                return x, W
            W[worst] = 0
            continue
        alpha, block, side = 1.0, -1, 0
        for s, i in zip(step, free, strict=True):
            if s < 0.0 and x[i] + s < lo[i]:
                a = (lo[i] - x[i]) / s
                if a < alpha:
                    alpha, block, side = a, i, -1
            elif s > 0.0 and x[i] + s > hi[i]:
                a = (hi[i] - x[i]) / s
                if a < alpha:
                    alpha, block, side = a, i, 1
        for s, i in zip(step, free, strict=True):
            x[i] += alpha * s
        if block >= 0:
            x[block] = float(lo[block] if side < 0 else hi[block])
            W[block] = side
    raise RuntimeError("box_qp: active set did not settle")
