r"""The compiled kernels of the native strict-hierarchy solver (:mod:`.native`).

Plain loops over small dense float64 arrays, compiled by numba when it is
installed (``pip install 'dualarm_alloc[fast]'``) and run by the interpreter
otherwise: the same code, the same numbers, only slower.

The problem (*packed*): variables :math:`x \in \mathbb{R}^n`; hard rows
:math:`lo \le C x \le hi` (infinite sides allowed, :math:`lo = hi` an
equality); levels of equality rows :math:`A_k x = b_k`, rows
``breaks[k]:breaks[k+1]`` of ``A``, in priority order. Strict priority
minimises :math:`\|A_1 x - b_1\|` over the hard rows, then
:math:`\|A_2 x - b_2\|` over the minimisers of the first level, and so on.

The optimal image :math:`A_k x^*` of a convex least-squares level is unique,
so after level :math:`k` the solver keeps it by restricting the variables to
:math:`x = x_k + Z_k y` with :math:`Z_k` an orthonormal basis of
:math:`\mathrm{null}(A_k Z_{k-1})`, and each level is a primal active-set
method on :math:`y` from a feasible point: the equality-constrained
least-squares step on the working set (minimum norm, by two Householder
QRs), a ratio test that adds the blocking row, and the multipliers of the
working set, from the same factorisation, that drop a row of the wrong sign
or prove the level optimal. The working set carries over to the next level.
A start that violates a hard row is first made feasible by the same method
on slacks of the violated rows (phase 1), which also proves infeasibility.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .._jit import jit as _jit

__all__ = ["solve_packed"]

#: Status codes of :func:`solve_packed`.
OPTIMAL, INFEASIBLE, ITERATION_LIMIT, NUMERICAL = 0, 1, 2, 3

#: Diagonal entries of a QR below this fraction of the largest count as zero
#: (rank decisions: dependent rows of a level, dependent working-set rows).
RANK_TOL = 1e-9
#: A step shorter than this (relative to the point) counts as zero.
STEP_TOL = 1e-13
#: A multiplier of the wrong sign up to this much (relative) counts as zero.
DUAL_TOL = 1e-11
#: A hard row violated by at most this (relative to max(1, |bound|)) holds.
FEAS_TOL = 1e-11
#: Phase 1 declares the hard rows contradictory above this slack (relative).
INFEAS_TOL = 1e-9


@_jit
def _mm(A: Any, B: Any) -> Any:
    """``A @ B`` by loops (small matrices: no BLAS call overhead)."""
    m, k = A.shape
    n = B.shape[1]
    out = np.zeros((m, n))
    for i in range(m):
        for j in range(k):
            a = A[i, j]
            if a != 0.0:
                for c in range(n):
                    out[i, c] += a * B[j, c]
    return out


@_jit
def _mv(A: Any, x: Any) -> Any:
    """``A @ x`` by loops."""
    m, k = A.shape
    out = np.zeros(m)
    for i in range(m):
        s = 0.0
        for j in range(k):
            s += A[i, j] * x[j]
        out[i] = s
    return out


@_jit
def _mtv(A: Any, x: Any) -> Any:
    """``A.T @ x`` by loops."""
    m, k = A.shape
    out = np.zeros(k)
    for i in range(m):
        xi = x[i]
        if xi != 0.0:
            for j in range(k):
                out[j] += A[i, j] * xi
    return out


@_jit
def _qr(A: Any, pivot: bool) -> Any:
    """Householder QR ``A[:, perm] = Q R``, with column pivoting when ``pivot``.

    Returns ``(R, V, beta, perm, rank)``: ``R`` upper trapezoidal, reflector
    ``j`` is ``I - beta[j] v v^T`` with ``v = V[:, j]``; ``rank`` counts the
    diagonal entries above :data:`RANK_TOL` of the first one (without
    pivoting, the columns before the first small one).
    """
    m, n = A.shape
    R = A.copy()
    k = min(m, n)
    V = np.zeros((m, k))
    beta = np.zeros(k)
    perm = np.arange(n)
    rank = 0
    first = 0.0
    for j in range(k):
        if pivot:
            best, best_norm = j, -1.0
            for c in range(j, n):
                s = 0.0
                for i in range(j, m):
                    s += R[i, c] * R[i, c]
                if s > best_norm:
                    best, best_norm = c, s
            if best != j:
                for i in range(m):
                    R[i, j], R[i, best] = R[i, best], R[i, j]
                perm[j], perm[best] = perm[best], perm[j]
        s = 0.0
        for i in range(j, m):
            s += R[i, j] * R[i, j]
        alpha = math.sqrt(s)
        if j == 0:
            first = alpha
        if alpha == 0.0 or alpha <= RANK_TOL * first:
            break
        x0 = R[j, j]
        v0 = x0 + alpha if x0 >= 0.0 else x0 - alpha
        V[j, j] = 1.0
        vv = 1.0
        for i in range(j + 1, m):
            V[i, j] = R[i, j] / v0
            vv += V[i, j] * V[i, j]
        b = 2.0 / vv
        beta[j] = b
        for c in range(j, n):
            d = 0.0
            for i in range(j, m):
                d += V[i, j] * R[i, c]
            d *= b
            for i in range(j, m):
                R[i, c] -= d * V[i, j]
        for i in range(j + 1, m):
            R[i, j] = 0.0
        rank = j + 1
    return R, V, beta, perm, rank


@_jit
def _reflect(V: Any, beta: Any, k: int, b: Any, transpose: bool) -> None:
    """``b <- Q^T b`` (``transpose``) or ``Q b`` in place, ``Q`` of the first ``k`` reflectors."""
    m = b.shape[0]
    for jj in range(k):
        j = jj if transpose else k - 1 - jj
        d = 0.0
        for i in range(j, m):
            d += V[i, j] * b[i]
        d *= beta[j]
        for i in range(j, m):
            b[i] -= d * V[i, j]


@_jit
def _apply_qt(V: Any, beta: Any, k: int, b: Any) -> None:
    """``b <- Q^T b`` in place, with the first ``k`` reflectors."""
    _reflect(V, beta, k, b, True)


@_jit
def _apply_q(V: Any, beta: Any, k: int, b: Any) -> None:
    """``b <- Q b`` in place, with the first ``k`` reflectors (:func:`_apply_qt` undone)."""
    _reflect(V, beta, k, b, False)


@_jit
def _back(R: Any, y: Any, k: int) -> Any:
    """``x`` with ``R[:k, :k] x = y[:k]``, ``R`` upper triangular."""
    x = np.zeros(k)
    for i in range(k - 1, -1, -1):
        s = y[i]
        for j in range(i + 1, k):
            s -= R[i, j] * x[j]
        x[i] = s / R[i, i]
    return x


@_jit
def _forward_t(R: Any, y: Any, k: int) -> Any:
    """``x`` with ``R[:k, :k]^T x = y[:k]``, ``R`` upper triangular."""
    x = np.zeros(k)
    for i in range(k):
        s = y[i]
        for j in range(i):
            s -= R[j, i] * x[j]
        x[i] = s / R[i, i]
    return x


@_jit
def _row_norms(C: Any) -> Any:
    """The Euclidean norm of every row of ``C``."""
    p, n = C.shape
    norms = np.zeros(p)
    for j in range(p):
        s = 0.0
        for c in range(n):
            s += C[j, c] * C[j, c]
        norms[j] = math.sqrt(s)
    return norms


@_jit
def _unit(C: Any, lo: Any, hi: Any) -> Any:
    """``(Cn, lon, hin, norms)``: every non-zero row of ``C`` and its bounds over its norm."""
    norms = _row_norms(C)
    Cn = C.copy()
    lon = lo.copy()
    hin = hi.copy()
    for j in range(C.shape[0]):
        if norms[j] > 0.0:
            for c in range(C.shape[1]):
                Cn[j, c] = C[j, c] / norms[j]
            lon[j] = lo[j] / norms[j]
            hin[j] = hi[j] / norms[j]
    return Cn, lon, hin, norms


@_jit
def _dot(a: Any, b: Any) -> float:
    """``a . b`` of two vectors."""
    s = 0.0
    for c in range(a.shape[0]):
        s += a[c] * b[c]
    return s


@_jit
def _null_columns(V: Any, beta: Any, k: int) -> Any:
    """Columns ``k:`` of the orthogonal ``Q`` (m x m) of the first ``k`` reflectors.

    They span the orthogonal complement of the factored columns: ``Q e_c``
    for ``c >= k``, the reflectors applied to those unit vectors only.
    """
    m = V.shape[0]
    N = np.zeros((m, m - k))
    for c in range(m - k):
        N[k + c, c] = 1.0
    for j in range(k - 1, -1, -1):  # the reflectors in turn, on every column
        for c in range(m - k):
            d = 0.0
            for i in range(j, m):
                d += V[i, j] * N[i, c]
            d *= beta[j]
            for i in range(j, m):
                N[i, c] -= d * V[i, j]
    return N


@_jit
def _lstsq(B: Any, rhs: Any) -> Any:
    """The minimum-norm least-squares solution of ``B v = rhs`` (complete orthogonal).

    A pivoted QR of ``B^T`` gives ``B = P L Q_1^T`` with ``L`` lower
    trapezoidal of full column rank; the solution is ``v = Q_1 w`` with
    ``w`` the least-squares solution of ``L w = P^T rhs`` (a second QR).
    """
    r, c = B.shape
    v = np.zeros(c)
    if r == 0 or c == 0:
        return v
    R, V, beta, perm, rk = _qr(B.T.copy(), True)
    if rk == 0:
        return v
    # L = R[:rk, :]^T (r x rk), rows in the order perm; rhs permuted alike.
    L = np.empty((r, rk))
    for i in range(r):
        for j in range(rk):
            L[i, j] = R[j, i]
    t = np.empty(r)
    for i in range(r):
        t[i] = rhs[perm[i]]
    w = np.zeros(rk)
    if rk < r:  # L tall: the least squares by its QR
        R2, V2, beta2, _, rk2 = _qr(L, False)
        _apply_qt(V2, beta2, rk2, t)
        w[:rk2] = _back(R2, t, rk2)
    else:  # L square and lower triangular: L = R[:rk, :rk]^T
        w[:] = _forward_t(R, t, rk)
    # v = Q_1 w: apply the reflectors of B^T's QR to (w, 0).
    v[:rk] = w
    _apply_q(V, beta, rk, v)
    return v


@_jit
def _nullspace(M: Any) -> Any:
    """An orthonormal basis (columns) of ``null(M)``, by a pivoted QR of ``M^T``."""
    k, nz = M.shape
    if k == 0:
        return np.eye(nz)
    _, V, beta, _, rk = _qr(M.T.copy(), True)
    return _null_columns(V, beta, rk)


@_jit
def _level(
    Cz: Any,
    cval: Any,
    lo: Any,
    hi: Any,
    Rz: Any,
    res0: Any,
    W: Any,
    side: Any,
    nW: int,
    max_iter: int,
) -> Any:
    """One level: ``min |Rz y - res0|`` over ``lo <= cval + Cz y <= hi``, from ``y = 0``.

    ``y = 0`` must be feasible. ``W[:nW]`` (row indices) and ``side``
    (+1 upper, -1 lower, 0 equality) are the working set, independent rows
    active at ``y = 0``; they are updated in place. Returns
    ``(status, y, nW, iterations, added)``, ``added`` the rows the ratio
    test brought in.
    """
    p, nz = Cz.shape
    y = np.zeros(nz)
    val = cval.copy()  # cval + Cz y, kept up to date
    inW = np.zeros(p, dtype=np.bool_)
    for i in range(nW):
        inW[W[i]] = True
    norms = _row_norms(Cz)
    it = 0
    added = 0
    while it < max_iter:
        it += 1
        # Null space N of the working set: QR of M^T = Q [Rm; 0].
        M = np.empty((nW, nz))
        for i in range(nW):
            M[i, :] = Cz[W[i], :]
        if nW:
            Rm, Vm, bm, _, rkm = _qr(M.T.copy(), False)
            if rkm < nW:
                return NUMERICAL, y, nW, it, added
            N = _null_columns(Vm, bm, nW)
        else:
            Rm = np.zeros((nz, 0))
            Vm = np.zeros((nz, 0))
            bm = np.zeros(0)
            N = np.eye(nz)
        # The least-squares step on the working set.
        res = res0 - _mv(Rz, y)
        step = np.zeros(nz)
        if N.shape[1]:
            step = _mv(N, _lstsq(_mm(Rz, N), res))
        ymax = 1.0
        pmax = 0.0
        for c in range(nz):
            ymax = max(ymax, abs(y[c]))
            pmax = max(pmax, abs(step[c]))
        if pmax <= STEP_TOL * ymax:
            worst = _wrong_sign(Rz, res, Vm, bm, Rm, nW, side)
            if worst < 0:
                return OPTIMAL, y, nW, it, added
            nW = _drop(W, side, inW, nW, worst)
            continue
        # Ratio test over the rows outside the working set.
        alpha, block, bside = 1.0, -1, 0
        snorm = 0.0
        for c in range(nz):
            snorm += step[c] * step[c]
        snorm = math.sqrt(snorm)
        for j in range(p):
            if inW[j]:
                continue
            cp = 0.0
            for c in range(nz):
                cp += Cz[j, c] * step[c]
            if abs(cp) <= 1e-12 * norms[j] * snorm:
                continue
            if cp > 0.0 and hi[j] < np.inf:
                a = max(0.0, (hi[j] - val[j]) / cp)
                sd = 1
            elif cp < 0.0 and lo[j] > -np.inf:
                a = max(0.0, (lo[j] - val[j]) / cp)
                sd = -1
            else:
                continue
            if a < alpha:
                alpha, block, bside = a, j, sd
        for c in range(nz):
            y[c] += alpha * step[c]
        for j in range(p):
            s = 0.0
            for c in range(nz):
                s += Cz[j, c] * step[c]
            val[j] += alpha * s
        if block >= 0:
            val[block] = hi[block] if bside > 0 else lo[block]
            if lo[block] == hi[block]:
                bside = 0
            W[nW] = block
            side[nW] = bside
            inW[block] = True
            nW += 1
            added += 1
            continue
        # The full step: y now minimises the level on this working set, so its
        # multipliers follow from the factorisation already at hand.
        worst = _wrong_sign(Rz, res0 - _mv(Rz, y), Vm, bm, Rm, nW, side)
        if worst < 0:
            return OPTIMAL, y, nW, it, added
        nW = _drop(W, side, inW, nW, worst)
    return ITERATION_LIMIT, y, nW, it, added


@_jit
def _wrong_sign(Rz: Any, res: Any, Vm: Any, bm: Any, Rm: Any, nW: int, side: Any) -> int:
    """The working-set row whose multiplier has the wrong sign the most (-1: none).

    ``M^T lam = -g`` with ``g = Rz^T (Rz y - res0) = -Rz^T res`` the gradient,
    solved by the QR ``M^T = Q [Rm; 0]`` of the working set.
    """
    if nW == 0:
        return -1
    g = _mtv(Rz, res)  # minus the gradient
    gmax = 1e-300
    for c in range(g.shape[0]):
        gmax = max(gmax, abs(g[c]))
    t = g.copy()
    _apply_qt(Vm, bm, nW, t)
    lam = _back(Rm, t, nW)
    worst, worst_v = -1, DUAL_TOL * gmax
    for i in range(nW):
        v = -side[i] * lam[i]  # upper rows need lam >= 0, lower rows lam <= 0
        if side[i] != 0 and v > worst_v:
            worst, worst_v = i, v
    return worst


@_jit
def _drop(W: Any, side: Any, inW: Any, nW: int, worst: int) -> int:
    """Remove working-set entry ``worst``; the new count."""
    inW[W[worst]] = False
    for i in range(worst, nW - 1):
        W[i] = W[i + 1]
        side[i] = side[i + 1]
    return nW - 1


@_jit
def _keep_independent(Cz: Any, W: Any, side: Any, nW: int) -> int:
    """Drop working-set rows dependent on the earlier ones (in ``y``); the new count."""
    nz = Cz.shape[1]
    basis = np.empty((max(nz, 1), nz))  # orthonormal rows of the kept ones
    nb = 0
    out = 0
    for i in range(nW):
        if nb == nz:
            break
        v = basis[nb]  # the candidate, orthogonalised in place
        norm0 = 0.0
        for c in range(nz):
            v[c] = Cz[W[i], c]
            norm0 += v[c] * v[c]
        norm0 = math.sqrt(norm0)
        for _ in range(2):  # Gram-Schmidt, twice
            for b in range(nb):
                d = 0.0
                for c in range(nz):
                    d += basis[b, c] * v[c]
                for c in range(nz):
                    v[c] -= d * basis[b, c]
        s = 0.0
        for c in range(nz):
            s += v[c] * v[c]
        s = math.sqrt(s)
        if norm0 > 0.0 and s > RANK_TOL * max(1.0, norm0):
            for c in range(nz):
                v[c] /= s
            nb += 1
            W[out] = W[i]
            side[out] = side[i]
            out += 1
    return out


@_jit
def _violations(C: Any, lo: Any, hi: Any, x: Any) -> Any:
    """How far each hard row is past its bounds at ``x`` (0 where it holds), relative."""
    v = _mv(C, x)
    out = np.zeros(v.shape[0])
    for j in range(v.shape[0]):
        if v[j] > hi[j]:
            out[j] = (v[j] - hi[j]) / max(1.0, abs(hi[j]))
        elif v[j] < lo[j]:
            out[j] = (lo[j] - v[j]) / max(1.0, abs(lo[j]))
    return out


@_jit
def _phase1(C: Any, lo: Any, hi: Any, x0: Any, max_iter: int) -> Any:
    """A point that satisfies the hard rows, from ``x0``: ``(status, x, slack)``.

    Every row violated at ``x0`` gets a free slack, ``lo <= C x - s <= hi``,
    and ``|s|`` is minimised from the feasible ``(x0, s0)``. A minimum above
    :data:`INFEAS_TOL` proves the rows contradictory; ``slack`` holds the
    minimal slack of every hard row (zero for the rows never violated).
    """
    p, n = C.shape
    viol = _violations(C, lo, hi, x0)
    idx = np.flatnonzero(viol > FEAS_TOL)
    k = idx.shape[0]
    Ca = np.zeros((p, n + k))
    Ca[:, :n] = C
    cval = _mv(C, x0)
    Ra = np.zeros((k, n + k))
    s0 = np.zeros(k)
    for i in range(k):
        j = idx[i]
        Ca[j, n + i] = -1.0
        Ra[i, n + i] = 1.0
        held = min(max(cval[j], lo[j]), hi[j])  # the slack takes the violation
        s0[i] = cval[j] - held
        cval[j] = held
    # y = (dx, ds) from (x0, s0): the objective |s0 + ds|.
    W = np.zeros(n + k + 1, dtype=np.int64)
    side = np.zeros(n + k + 1, dtype=np.int64)
    status, y, _, _, _ = _level(Ca, cval, lo, hi, Ra, -s0, W, side, 0, max_iter)
    x = x0 + y[:n]
    slack = np.zeros(p)
    worst = 0.0
    for i in range(k):
        j = idx[i]
        slack[j] = s0[i] + y[n + i]
        bound = hi[j] if slack[j] > 0 else lo[j]
        worst = max(worst, abs(slack[j]) / max(1.0, abs(bound)))
    if status != OPTIMAL:
        return status, x, slack
    if worst > INFEAS_TOL:
        return INFEASIBLE, x, slack
    return OPTIMAL, x, slack


@_jit
def solve_packed(
    C: Any,
    lo: Any,
    hi: Any,
    A: Any,
    b: Any,
    breaks: Any,
    x0: Any,
    max_iter: int,
) -> Any:
    """The strict lexicographic optimum of the packed problem (module docstring).

    Returns ``(status, x, slack, iterations, bound)``; ``slack`` is phase 1's
    minimal slack per hard row (non-zero rows conflict when ``status`` is
    :data:`INFEASIBLE`); ``bound`` is False when no hard row ever entered
    the working set (the unconstrained optimum was feasible).
    """
    p, n = C.shape
    # Unit rows: the tolerances and multipliers then compare across rows.
    Cn, lon, hin, _ = _unit(C, lo, hi)
    slack = np.zeros(p)
    x = x0.copy()
    iters = 0
    bound = False
    if p and np.max(_violations(Cn, lon, hin, x)) > FEAS_TOL:
        bound = True
        status, x, slack = _phase1(Cn, lon, hin, x, max_iter)
        if status != OPTIMAL:
            return status, x, slack, iters, bound
    W = np.zeros(n + 1, dtype=np.int64)
    side = np.zeros(n + 1, dtype=np.int64)
    nW = 0
    for j in range(p):  # equality rows first: always in the working set
        if lon[j] == hin[j]:
            W[nW] = j
            side[nW] = 0
            nW += 1
            if nW > n:
                break
    Z = np.eye(n)
    Cz = Cn.copy()
    nW = _keep_independent(Cz, W, side, nW)
    bound = bound or nW > 0
    for k in range(breaks.shape[0] - 1):
        nz = Z.shape[1]
        if nz == 0:
            break
        R = A[breaks[k] : breaks[k + 1], :]
        if R.shape[0] == 0:
            continue
        Rz = _mm(R, Z)
        res0 = b[breaks[k] : breaks[k + 1]] - _mv(R, x)
        cval = _mv(Cn, x)
        status, y, nW, it, added = _level(Cz, cval, lon, hin, Rz, res0, W, side, nW, max_iter)
        iters += it
        bound = bound or added > 0
        if status != OPTIMAL:
            return status, x, slack, iters, bound
        x = x + _mv(Z, y)
        if k < breaks.shape[0] - 2:
            selection, keep = _unit_rows(Rz)
            if selection:  # null(Rz): the other coordinates, exactly
                Z = Z[:, keep]
                Cz = Cz[:, keep]
            else:
                Z = _mm(Z, _nullspace(Rz))
                Cz = _mm(Cn, Z)
            nW = _keep_independent(Cz, W, side, nW)
    return OPTIMAL, x, slack, iters, bound


@_jit
def _unit_rows(Rz: Any) -> Any:
    """``(True, keep)`` where every row of ``Rz`` has one non-zero entry at most.

    Such a level (the task and compensation levels of the loop statics,
    ``w_e = f_e`` and ``s_r = 0``) fixes its coordinates: its null space is
    spanned by the unit vectors of the others, ``keep``. An entry at most
    :data:`RANK_TOL` of the largest counts as zero, as the pivoted QR of
    :func:`_nullspace` would count it. ``(False, ...)`` otherwise.
    """
    r, nz = Rz.shape
    big = 0.0
    for i in range(r):
        for c in range(nz):
            big = max(big, abs(Rz[i, c]))
    fixed = np.zeros(nz, dtype=np.bool_)
    for i in range(r):
        col = -1
        for c in range(nz):
            if Rz[i, c] != 0.0:
                if col >= 0:
                    return False, np.zeros(0, dtype=np.int64)
                col = c
        if col >= 0 and abs(Rz[i, col]) > RANK_TOL * big:
            fixed[col] = True
    return True, np.flatnonzero(~fixed)


@_jit
def _snap(Cn: Any, lon: Any, hin: Any, act: Any, sgn: Any, q: int, x: Any) -> None:
    """Move ``x`` onto its ``q`` working rows by the least correction (in place).

    The updates of the dual method drift off the working rows by rounding;
    this puts them back exactly (to rounding once).
    """
    n = x.shape[0]
    if q == 0:
        return
    M = np.empty((q, n))
    gap = np.empty(q)
    for i in range(q):
        j = act[i]
        M[i, :] = Cn[j, :]
        gap[i] = (hin[j] if sgn[i] < 0 else lon[j]) - _dot(Cn[j], x)
    dx = _lstsq(M, gap)
    for c in range(n):
        x[c] += dx[c]


@_jit
def solve_dual(A: Any, b: Any, C: Any, lo: Any, hi: Any, max_iter: int) -> Any:
    r"""``min |A x - b|`` over ``lo <= C x <= hi``, ``A`` of full column rank.

    Returns ``(status, x, active)``.

    The dual active-set method of Goldfarb and Idnani (Math. Programming
    27, 1983): from the unconstrained minimum, the most violated row
    (relative to its norm) enters, and the step along the primal direction
    :math:`z` and the dual direction :math:`r` of the working set (both
    from a QR of :math:`R^{-T} N`, :math:`R` of ``A = Q R``, :math:`N` the
    working normals) either makes it active or drops the working row whose
    multiplier reaches zero first. Every iterate is optimal for the rows of
    its working set, with multipliers of the right sign, so the first
    iterate that violates no row is the optimum; a violated row that no
    step can satisfy proves the rows contradictory. No feasible start is
    needed, and the objective's strict convexity makes the answer unique.

    ``status``: :data:`OPTIMAL`, :data:`INFEASIBLE`, :data:`ITERATION_LIMIT`,
    or :data:`NUMERICAL` where ``A`` is rank deficient (the caller then
    needs a method for semidefinite levels). ``active`` counts the rows in
    the final working set: 0 when the unconstrained minimum held them all.
    A row with ``lo == hi`` is an equality, never dropped.

    Tolerances, on unit rows: a row holds within :data:`FEAS_TOL` of
    ``max(1, |x|_inf, |bound|)``. The optimum is put back exactly onto its
    working rows where the updates drifted off them. A row dependent on the
    working rows and off by at most :data:`INFEAS_TOL` of that scale (a
    degenerate vertex) holds; by more, it proves the rows contradictory.
    """
    r, n = A.shape
    p = C.shape[0]
    x = np.zeros(n)
    if r < n:
        return NUMERICAL, x, 0
    R, V, beta, _, rk = _qr(A, False)
    if rk < n:
        return NUMERICAL, x, 0
    t = b.copy()
    _apply_qt(V, beta, n, t)
    x = _back(R, t, n)
    # Unit rows: violations are distances, comparable across rows.
    Cn, lon, hin, norms = _unit(C, lo, hi)
    for j in range(p):
        if norms[j] == 0.0 and not (
            lo[j] - FEAS_TOL * max(1.0, abs(lo[j]))
            <= 0.0
            <= hi[j] + FEAS_TOL * max(1.0, abs(hi[j]))
        ):
            return INFEASIBLE, x, 0  # a zero row whose bounds exclude 0
    act = np.zeros(n, dtype=np.int64)  # working rows
    sgn = np.zeros(n, dtype=np.int64)  # +1: c x >= lo, -1: c x <= hi, 0: equality
    lam = np.zeros(n)  # their multipliers (>= 0 for the inequalities)
    Nt = np.zeros((n, n))  # columns R^{-T} (sgn c_j)
    inW = np.zeros(p, dtype=np.bool_)
    held = np.zeros(p, dtype=np.bool_)  # dependent rows off by rounding only
    q = 0
    it = 0
    refined = False
    while it < max_iter:
        # The most violated row outside the working set, by more than rounding
        # of a point of this size.
        xmax = 1.0
        for c in range(n):
            xmax = max(xmax, abs(x[c]))
        best, worst, s_best = -1, 0.0, 0
        for j in range(p):
            if inW[j] or held[j] or norms[j] == 0.0:
                continue
            v = _dot(Cn[j], x)
            if v < lon[j] - FEAS_TOL * max(xmax, abs(lon[j])):
                viol, sd = lon[j] - v, 1
            elif v > hin[j] + FEAS_TOL * max(xmax, abs(hin[j])):
                viol, sd = v - hin[j], -1
            else:
                continue
            if viol > worst:
                best, worst, s_best = j, viol, sd
        if best < 0:
            if not refined:
                refined = True
                for i in range(q):  # drifted off a working row: onto them, check again
                    j = act[i]
                    target = hin[j] if sgn[i] < 0 else lon[j]
                    if abs(_dot(Cn[j], x) - target) > FEAS_TOL * max(xmax, abs(target)):
                        _snap(Cn, lon, hin, act, sgn, q, x)
                        break
                else:
                    return OPTIMAL, x, q
                continue
            return OPTIMAL, x, q
        eq = lo[best] == hi[best]
        nplus = np.empty(n)
        for c in range(n):
            nplus[c] = s_best * Cn[best, c]
        bound = lon[best] if s_best > 0 else -hin[best]
        ntil = _forward_t(R, nplus, n)
        nnorm = math.sqrt(_dot(ntil, ntil))
        lam_plus = 0.0
        while it < max_iter:
            it += 1
            # r: the least-squares coefficients of ntil on the working columns;
            # rho = ntil - Nt r, and z = R^{-1} rho the primal direction.
            rho = ntil.copy()
            rr = np.zeros(q)
            if q:
                Rq, Vq, bq, _, rkq = _qr(Nt[:, :q].copy(), False)
                if rkq < q:
                    return NUMERICAL, x, q
                _apply_qt(Vq, bq, q, rho)
                rr = _back(Rq, rho, q)
                for i in range(q):
                    rho[i] = 0.0
                _apply_q(Vq, bq, q, rho)
            rnorm2 = _dot(rho, rho)
            full = math.sqrt(rnorm2) > 1e-12 * nnorm
            z = _back(R, rho, n) if full else np.zeros(n)
            # The dual step: the first inequality multiplier to reach zero.
            t1, k = np.inf, -1
            for i in range(q):
                if sgn[i] != 0 and rr[i] > 1e-12 * nnorm:
                    ratio = lam[i] / rr[i]
                    if ratio < t1:
                        t1, k = ratio, i
            # The primal step: the entering row made active.
            t2 = np.inf
            if full:
                sp = _dot(nplus, x) - bound
                t2 = max(0.0, -sp / rnorm2)  # nplus . z = |rho|^2
            step = min(t1, t2)
            if step == np.inf:
                if lam_plus == 0.0:
                    # Dependent on the working rows: off by their rounding only
                    # (a degenerate vertex), it holds.
                    _snap(Cn, lon, hin, act, sgn, q, x)
                    if -bound + _dot(nplus, x) >= -INFEAS_TOL * max(xmax, abs(bound)):
                        held[best] = True
                        break
                return INFEASIBLE, x, q
            for c in range(n):
                x[c] += step * z[c]
            for i in range(q):
                lam[i] -= step * rr[i]
            lam_plus += step
            if full and t2 <= t1:  # the entering row is active: into the working set
                act[q] = best
                sgn[q] = 0 if eq else s_best
                lam[q] = lam_plus
                Nt[:, q] = ntil
                inW[best] = True
                q += 1
                if step > 0.0:  # x moved: the held rows are checked again
                    held[:] = False
                break
            # A multiplier reached zero: that row leaves the working set.
            inW[act[k]] = False
            for i in range(k, q - 1):
                act[i] = act[i + 1]
                sgn[i] = sgn[i + 1]
                lam[i] = lam[i + 1]
                Nt[:, i] = Nt[:, i + 1]
            q -= 1
    return ITERATION_LIMIT, x, q
