r"""Exact box-constrained least squares in three variables, in plain floats.

.. math::

    \min_x \tfrac12 x^T H x - c^T x \quad\text{s.t.}\quad l \le x \le u,
    \qquad H \succ 0

by the primal active-set method (Nocedal and Wright, Algorithm 16.3) on
Python floats: it ends in a few iterations, each a closed-form solve of at
most 3 x 3. It needs no solver package; measured here it takes ~18 us a
problem, where a ``daqp.solve`` call with its array conversions takes ~14 us,
so the default path uses DAQP when it is installed and this otherwise.

It serves the decoupled strict problem of the paper's 3 + 3 robot (see
:mod:`dualarm_alloc.qp_default`): there the task level touches only the task-arm
torques and, once the task wrench is fixed, the compensation level only the
clamping-arm torques, each a strictly convex least squares in a box.
"""

from __future__ import annotations

from collections.abc import Sequence

__all__ = ["box3", "solve_small"]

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


def box3(
    H: Sequence[Sequence[float]],
    c: Sequence[float],
    lo: Sequence[float],
    hi: Sequence[float],
    max_iter: int = 50,
) -> list[float]:
    """Minimise ``0.5 x^T H x - c^T x`` over the box ``lo <= x <= hi``, three variables.

    The primal active-set method, unrolled: start from the clipped
    unconstrained optimum, minimise over the free variables, add the first
    blocking bound, release the bound with the most negative multiplier.

    Parameters
    ----------
    H : (3, 3) sequence
        Symmetric positive-definite Hessian.
    c : (3,) sequence
        Linear term (with a minus sign, as in ``H x = c`` unconstrained).
    lo, hi : (3,) sequence
        Bounds, ``lo <= hi``.

    Returns
    -------
    list of float
        The unique minimiser.

    Raises
    ------
    RuntimeError
        If the active set cycles past ``max_iter`` (not seen).
    """
    (h00, h01, h02), (h10, h11, h12), (h20, h21, h22) = H
    c0, c1, c2 = c
    x = solve_small(H, c)
    l0, l1, l2 = lo
    u0, u1, u2 = hi
    if l0 <= x[0] <= u0 and l1 <= x[1] <= u1 and l2 <= x[2] <= u2:
        return x
    x0 = l0 if x[0] < l0 else u0 if x[0] > u0 else x[0]
    x1 = l1 if x[1] < l1 else u1 if x[1] > u1 else x[1]
    x2 = l2 if x[2] < l2 else u2 if x[2] > u2 else x[2]
    w0 = -1 if x0 == l0 and x[0] < l0 else 1 if x0 == u0 and x[0] > u0 else 0
    w1 = -1 if x1 == l1 and x[1] < l1 else 1 if x1 == u1 and x[1] > u1 else 0
    w2 = -1 if x2 == l2 and x[2] < l2 else 1 if x2 == u2 and x[2] > u2 else 0
    W = [w0, w1, w2]
    X = [x0, x1, x2]
    L, U = (l0, l1, l2), (u0, u1, u2)
    for _ in range(max_iter):
        x0, x1, x2 = X
        g = [
            h00 * x0 + h01 * x1 + h02 * x2 - c0,
            h10 * x0 + h11 * x1 + h12 * x2 - c1,
            h20 * x0 + h21 * x1 + h22 * x2 - c2,
        ]
        free = [i for i in (0, 1, 2) if not W[i]]
        nf = len(free)
        if nf == 0:
            step: list[float] = []
        elif nf == 1:
            i = free[0]
            step = [-g[i] / H[i][i]]
        elif nf == 2:
            i, j = free
            a, b, d = H[i][i], H[i][j], H[j][j]
            det = a * d - b * b
            step = [(-d * g[i] + b * g[j]) / det, (b * g[i] - a * g[j]) / det]
        else:
            step = solve_small(H, [-g[0], -g[1], -g[2]])
        scale = 1.0 + max(abs(x0), abs(x1), abs(x2))
        if all(abs(s) <= STEP_TOL * scale for s in step):
            worst, value = -1, -DUAL_TOL * (1.0 + max(abs(g[0]), abs(g[1]), abs(g[2])))
            for i in (0, 1, 2):
                if W[i]:
                    lam = g[i] if W[i] < 0 else -g[i]
                    if lam < value:
                        worst, value = i, lam
            if worst < 0:
                return X
            W[worst] = 0
            continue
        alpha, block, side = 1.0, -1, 0
        for s, i in zip(step, free, strict=True):
            if s < 0.0 and X[i] + s < L[i]:
                a = (L[i] - X[i]) / s
                if a < alpha:
                    alpha, block, side = a, i, -1
            elif s > 0.0 and X[i] + s > U[i]:
                a = (U[i] - X[i]) / s
                if a < alpha:
                    alpha, block, side = a, i, 1
        for s, i in zip(step, free, strict=True):
            X[i] += alpha * s
        if block >= 0:
            X[block] = float(L[block] if side < 0 else U[block])
            W[block] = side
    raise RuntimeError("box3: active set did not settle")
