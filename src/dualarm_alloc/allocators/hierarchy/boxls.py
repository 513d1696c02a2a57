r"""Exact box-constrained least squares in three variables, in plain floats.

.. math::

    \min_x \tfrac12 x^T H x - c^T x \quad\text{s.t.}\quad l \le x \le u,
    \qquad H \succ 0

by the primal active-set method (Nocedal and Wright, Algorithm 16.3) on
Python floats: it ends in a few iterations, each a closed-form solve over the
free variables (one of eight unrolled cases). It needs no solver package, and
it is the exact solver of the default QP path, faster there than a call into
a QP solver with its array conversions (see the benchmark report). Should the
active set ever cycle, every one of the 27 active sets is tried and the KKT
point kept. A singular Hessian or an empty answer raises
:class:`~dualarm_alloc.SolverError` (``backend == "boxls"``), never a bare
``ZeroDivisionError``.

It serves the decoupled strict problem of the paper's 3 + 3 robot (see
:mod:`dualarm_alloc.allocators.default_path`): there the task level touches only the task-arm
torques and, once the task wrench is fixed, the compensation level only the
clamping-arm torques, each a strictly convex least squares in a box.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from ...exceptions import SolverError

__all__ = ["box3", "box3_ls", "solve_small"]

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


Vec3 = tuple[float, float, float]
Mat = Sequence[Sequence[float]]


def _free_minimiser(H: Mat, xs: Sequence[float], x: Sequence[float], w: Sequence[int]) -> Vec3:
    """Minimiser of ``(x - xs)^T H (x - xs)`` over the free variables (``w[i] == 0``).

    The fixed variables keep their value in ``x``.
    """
    w0, w1, w2 = w
    s0, s1, s2 = xs
    if not (w0 or w1 or w2):
        return s0, s1, s2
    x0, x1, x2 = x
    if w0 and w1 and w2:
        return x0, x1, x2
    (a, b, c), (_, d, e), (_, _, f) = H
    y0, y1, y2 = x0 - s0, x1 - s1, x2 - s2
    if w0 and w1:  # one free variable: H_ii y_i = -sum_k H_ik y_k
        return x0, x1, s2 - (c * y0 + e * y1) / f
    if w0 and w2:
        return x0, s1 - (b * y0 + e * y2) / d, x2
    if w1 and w2:
        return s0 - (b * y1 + c * y2) / a, x1, x2
    if w0:  # two free variables: H_FF y_F = -H_Fk y_k
        r1, r2 = -b * y0, -c * y0
        det = d * f - e * e
        return x0, s1 + (f * r1 - e * r2) / det, s2 + (d * r2 - e * r1) / det
    if w1:
        r0, r2 = -b * y1, -e * y1
        det = a * f - c * c
        return s0 + (f * r0 - c * r2) / det, x1, s2 + (a * r2 - c * r0) / det
    r0, r1 = -c * y2, -e * y2
    det = a * d - b * b
    return s0 + (d * r0 - b * r1) / det, s1 + (a * r1 - b * r0) / det, x2


def _gradient(H: Mat, xs: Sequence[float], x: Sequence[float]) -> Vec3:
    (a, b, c), (_, d, e), (_, _, f) = H
    y0, y1, y2 = x[0] - xs[0], x[1] - xs[1], x[2] - xs[2]
    return a * y0 + b * y1 + c * y2, b * y0 + d * y1 + e * y2, c * y0 + e * y1 + f * y2


def _dual_tol(g: Sequence[float]) -> float:
    return DUAL_TOL * (1.0 + abs(g[0]) + abs(g[1]) + abs(g[2]))


def box3_ls(
    H: Mat,
    xs: Sequence[float],
    lo: Sequence[float],
    hi: Sequence[float],
    max_iter: int = 30,
) -> list[float]:
    r"""Minimise :math:`(x - x_s)^T H (x - x_s)` over the box ``lo <= x <= hi``.

    The form a least squares :math:`\min |G x - h|` takes with
    :math:`H = G^T G` and its unconstrained minimiser :math:`x_s = G^{-1} h`.

    Parameters
    ----------
    H : (3, 3) sequence
        Symmetric positive-definite Hessian (only its upper triangle is read).
    xs : (3,) sequence
        Unconstrained minimiser.
    lo, hi : (3,) sequence
        Bounds, ``lo <= hi``.

    Returns
    -------
    list of float
        The unique minimiser, inside the box exactly.

    Notes
    -----
    Where two or three bounds are violated by ``xs``, the most violated one
    alone is tried first (one 2 x 2 solve): it is the answer in most
    allocations, and it is kept only if it satisfies the KKT conditions.
    Otherwise the primal active-set loop runs from the clipped point,
    unrolled over the three variables (locals, no lists): each iteration is
    one closed-form solve over the free set, a ratio test and, at a
    free-set minimiser, the multiplier signs of the fixed bounds (every
    wrong-signed bound is released).

    Raises
    ------
    SolverError
        If ``H`` is singular (a zero pivot) or no active set satisfies the
        KKT conditions.
    """
    try:
        return _box3_ls(H, xs, lo, hi, max_iter)
    except ZeroDivisionError as exc:
        raise SolverError(f"boxls: singular Hessian {H}", backend="boxls") from exc


def _box3_ls(
    H: Mat, xs: Sequence[float], lo: Sequence[float], hi: Sequence[float], max_iter: int
) -> list[float]:
    """:func:`box3_ls` without its error translation."""
    l0, l1, l2 = lo
    u0, u1, u2 = hi
    s0, s1, s2 = xs
    if l0 <= s0 <= u0 and l1 <= s1 <= u1 and l2 <= s2 <= u2:
        return [s0, s1, s2]
    (a, b, c), (_, d, e), (_, _, f) = H
    # Start from the clipped minimiser, the clipped variables fixed (w = -1 lower, +1 upper).
    if s0 < l0:
        x0, w0 = l0, -1
    elif s0 > u0:
        x0, w0 = u0, 1
    else:
        x0, w0 = s0, 0
    if s1 < l1:
        x1, w1 = l1, -1
    elif s1 > u1:
        x1, w1 = u1, 1
    else:
        x1, w1 = s1, 0
    if s2 < l2:
        x2, w2 = l2, -1
    elif s2 > u2:
        x2, w2 = u2, 1
    else:
        x2, w2 = s2, 0
    if (w0 != 0) + (w1 != 0) + (w2 != 0) > 1:
        # Guess first that only the most violated bound is active (the usual
        # answer here); kept only if it passes the KKT conditions.
        v0, v1, v2 = abs(s0 - x0), abs(s1 - x1), abs(s2 - x2)
        if v0 >= v1 and v0 >= v2:
            y = x0 - s0
            det = d * f - e * e
            z1 = s1 - (f * b - e * c) * y / det
            z2 = s2 - (d * c - e * b) * y / det
            if l1 <= z1 <= u1 and l2 <= z2 <= u2:
                g = a * y + b * (z1 - s1) + c * (z2 - s2)
                if (g if w0 < 0 else -g) >= -DUAL_TOL * (1.0 + abs(g)):
                    return [x0, z1, z2]
        elif v1 >= v2:
            y = x1 - s1
            det = a * f - c * c
            z0 = s0 - (f * b - c * e) * y / det
            z2 = s2 - (a * e - c * b) * y / det
            if l0 <= z0 <= u0 and l2 <= z2 <= u2:
                g = b * (z0 - s0) + d * y + e * (z2 - s2)
                if (g if w1 < 0 else -g) >= -DUAL_TOL * (1.0 + abs(g)):
                    return [z0, x1, z2]
        else:
            y = x2 - s2
            det = a * d - b * b
            z0 = s0 - (d * c - b * e) * y / det
            z1 = s1 - (a * e - b * c) * y / det
            if l0 <= z0 <= u0 and l1 <= z1 <= u1:
                g = c * (z0 - s0) + e * (z1 - s1) + f * y
                if (g if w2 < 0 else -g) >= -DUAL_TOL * (1.0 + abs(g)):
                    return [z0, z1, x2]
    for _ in range(max_iter):
        # Minimiser z over the free variables, the fixed ones held.
        y0, y1, y2 = x0 - s0, x1 - s1, x2 - s2
        if w0:
            z0 = x0
            if w1:
                z1 = x1
                z2 = x2 if w2 else s2 - (c * y0 + e * y1) / f
            elif w2:
                z1, z2 = s1 - (b * y0 + e * y2) / d, x2
            else:
                r1, r2 = -b * y0, -c * y0
                det = d * f - e * e
                z1, z2 = s1 + (f * r1 - e * r2) / det, s2 + (d * r2 - e * r1) / det
        elif w1:
            z1 = x1
            if w2:
                z0, z2 = s0 - (b * y1 + c * y2) / a, x2
            else:
                r0, r2 = -b * y1, -e * y1
                det = a * f - c * c
                z0, z2 = s0 + (f * r0 - c * r2) / det, s2 + (a * r2 - c * r0) / det
        elif w2:
            z2 = x2
            r0, r1 = -c * y2, -e * y2
            det = a * d - b * b
            z0, z1 = s0 + (d * r0 - b * r1) / det, s1 + (a * r1 - b * r0) / det
        else:
            z0, z1, z2 = s0, s1, s2
        # Ratio test along x -> z: the first free variable to reach a bound.
        t, k = 1.0, -1
        if not w0:
            if z0 < l0:
                t, k = (l0 - x0) / (z0 - x0), 0
            elif z0 > u0:
                t, k = (u0 - x0) / (z0 - x0), 0
        if not w1:
            if z1 < l1:
                r = (l1 - x1) / (z1 - x1)
                if r < t:
                    t, k = r, 1
            elif z1 > u1:
                r = (u1 - x1) / (z1 - x1)
                if r < t:
                    t, k = r, 1
        if not w2:
            if z2 < l2:
                r = (l2 - x2) / (z2 - x2)
                if r < t:
                    t, k = r, 2
            elif z2 > u2:
                r = (u2 - x2) / (z2 - x2)
                if r < t:
                    t, k = r, 2
        if k >= 0:
            if not w0:
                x0 += t * (z0 - x0)
            if not w1:
                x1 += t * (z1 - x1)
            if not w2:
                x2 += t * (z2 - x2)
            if k == 0:
                x0, w0 = (l0, -1) if z0 < l0 else (u0, 1)
            elif k == 1:
                x1, w1 = (l1, -1) if z1 < l1 else (u1, 1)
            else:
                x2, w2 = (l2, -1) if z2 < l2 else (u2, 1)
            continue
        x0, x1, x2 = z0, z1, z2
        if not (w0 or w1 or w2):
            return [x0, x1, x2]
        # Multipliers of the fixed bounds (the gradient H (x - xs)): release
        # every one of the wrong sign (the next step still descends, and the
        # ratio test keeps it feasible), or stop.
        y0, y1, y2 = x0 - s0, x1 - s1, x2 - s2
        g0 = a * y0 + b * y1 + c * y2
        g1 = b * y0 + d * y1 + e * y2
        g2 = c * y0 + e * y1 + f * y2
        tol = -DUAL_TOL * (1.0 + abs(g0) + abs(g1) + abs(g2))
        released = False
        if w0 and (g0 if w0 < 0 else -g0) < tol:
            w0, released = 0, True
        if w1 and (g1 if w1 < 0 else -g1) < tol:
            w1, released = 0, True
        if w2 and (g2 if w2 < 0 else -g2) < tol:
            w2, released = 0, True
        if not released:
            return [x0, x1, x2]
    return _enumerate(H, xs, lo, hi)  # pragma: no cover - not seen to cycle


def _enumerate(
    H: Mat, xs: Sequence[float], lo: Sequence[float], hi: Sequence[float]
) -> list[float]:
    """Every active set in turn; the KKT point (the lowest objective among near-KKT points)."""
    best: list[float] | None = None
    best_f = math.inf
    for code in range(27):
        w = (code % 3 - 1, (code // 3) % 3 - 1, code // 9 - 1)
        x0 = [lo[i] if w[i] < 0 else hi[i] if w[i] > 0 else 0.0 for i in (0, 1, 2)]
        z = _free_minimiser(H, xs, x0, w)
        tol = 1e-10 * (1.0 + max(map(abs, z)))
        if any(not (lo[i] - tol <= z[i] <= hi[i] + tol) for i in (0, 1, 2)):
            continue
        z_in = [min(max(z[i], lo[i]), hi[i]) for i in (0, 1, 2)]
        g = _gradient(H, xs, z_in)
        gt = 1e3 * _dual_tol(g)
        if any((g[i] if w[i] < 0 else -g[i]) < -gt for i in (0, 1, 2) if w[i]):
            continue
        f = sum(g[i] * (z_in[i] - xs[i]) for i in (0, 1, 2))
        if f < best_f:
            best, best_f = z_in, f
    if best is None:
        raise SolverError("boxls: no active set satisfies the KKT conditions", backend="boxls")
    return best


def box3(
    H: Mat,
    c: Sequence[float],
    lo: Sequence[float],
    hi: Sequence[float],
) -> list[float]:
    """Minimise ``0.5 x^T H x - c^T x`` over the box ``lo <= x <= hi``, three variables.

    :func:`box3_ls` after the unconstrained solve :math:`H x_s = c`.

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
    """
    try:
        xs = solve_small(H, c)
    except ZeroDivisionError as exc:
        raise SolverError(f"boxls: singular Hessian {H}", backend="boxls") from exc
    return box3_ls(H, xs, lo, hi)
