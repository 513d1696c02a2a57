r"""Exact box-constrained least squares for a handful of variables, in plain floats.

.. math::

    \min_x \tfrac12 x^T H x - c^T x \quad\text{s.t.}\quad l \le x \le u,
    \qquad H \succ 0

by the primal active-set method (Nocedal and Wright, Algorithm 16.3) on
Python floats: for three variables it ends in a few iterations, each a
Gaussian elimination of at most 3 x 3, and costs a few microseconds where a
call into any compiled QP solver costs ten.

It serves the decoupled strict problem of the paper's 3 + 3 robot (see
:mod:`dualarm_alloc.qp_default`): there the task level touches only the task-arm
torques and, once the task wrench is fixed, the compensation level only the
clamping-arm torques, each a strictly convex least squares in a box.
"""

from __future__ import annotations

from collections.abc import Sequence

__all__ = ["box3", "box_qp", "solve_small"]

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
    rk = range(k)
    if all(lo[i] <= x[i] <= hi[i] for i in rk):
        return x, [0] * k
    W = [0] * k
    for i in rk:
        if x[i] <= lo[i]:
            x[i], W[i] = float(lo[i]), -1
        elif x[i] >= hi[i]:
            x[i], W[i] = float(hi[i]), 1
    for _ in range(max_iter):
        g = []
        for i in rk:
            row = H[i]
            acc = -c[i]
            for j in rk:
                acc += row[j] * x[j]
            g.append(acc)
        free = [i for i in rk if not W[i]]
        if free:
            step = solve_small([[H[i][j] for j in free] for i in free], [-g[i] for i in free])
        else:
            step = []
        scale = 1.0 + max(map(abs, x))
        if max(map(abs, step), default=0.0) <= STEP_TOL * scale:
            # Stationary on the working set: bound multipliers must push inward.
            worst, value = -1, -DUAL_TOL * (1.0 + max(map(abs, g)))
            for i in rk:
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


def box3(
    H: Sequence[Sequence[float]],
    c: Sequence[float],
    lo: Sequence[float],
    hi: Sequence[float],
    max_iter: int = 50,
) -> list[float]:
    """:func:`box_qp` for exactly three variables, unrolled (a few microseconds).

    Same primal active-set method: start from the clipped unconstrained
    optimum, minimise over the free variables, add the first blocking bound,
    release the bound with the most negative multiplier.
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
