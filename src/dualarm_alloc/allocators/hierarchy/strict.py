r"""Strict lexicographic solution of a :class:`PrioritisedProblem`.

Each level is one QP on what the levels above left free:

* an equality level's optimal :math:`A_k x^*` is unique (the optimal residual
  of a convex least-squares problem is), so the level is kept by restricting
  :math:`x = x^* + Z y` with :math:`Z` an orthonormal basis of
  :math:`\mathrm{null}(A_k Z_\text{prev})`, found by SVD. Duplicate and
  rank-deficient rows drop out there; they never reach the backend as
  dependent equality constraints.
* a band level gets one slack per row; its optimal slack :math:`w^*` is
  unique, and the level is kept as :math:`l + w^* \le A x \le u + w^*`.

A level whose unconstrained optimum already satisfies the hard constraints
is solved without the backend.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..._validate import FloatArray
from ...exceptions import InfeasibleError, SolverError
from ..backends.base import QP, Backend, QPStatus
from .problem import Level, PrioritisedProblem

__all__ = ["HierarchySolution", "solve_strict"]

#: Singular values of a level's rows below this fraction of the largest
#: count as zero: rows that close to dependent are treated as duplicates.
RANK_TOL = 1e-9
#: A point violating no hard constraint by more than this is feasible [units
#: of the constraint: N·m for torques].
FEAS_TOL = 1e-10
#: Rows of the reduced constraints with a 1-norm below this fraction of the
#: largest are constant and dropped.
ROW_TOL = 1e-12
#: Relative widenings of a level's rows for the retries after a failed solve
#: (a degenerate case found by the property tests needed 1e-7); the allocator
#: projects the torque back onto its box afterwards.
RETRY_TOLS = (1e-9, 1e-7)
#: Relative margin added to the reduced constraints (beyond what y = 0 needs).
PAD_TOL = 1e-13
#: Widening of a band level's kept interval, against rounding.
KEEP_TOL = 1e-12


@dataclass(frozen=True, eq=False)
class HierarchySolution:
    """The lexicographic optimum and how it was reached.

    Attributes
    ----------
    x : (N,) ndarray
        Solution.
    residuals : tuple of ndarray
        Weighted residual of every level at ``x``, in level order.
    """

    x: FloatArray
    residuals: tuple[FloatArray, ...]


def _hard_rows(
    problem: PrioritisedProblem,
    x0: FloatArray,
    Z: FloatArray,
    extra: list[tuple[FloatArray, FloatArray, FloatArray]],
    first: bool,
    sel: list[int] | None,
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
    """Hard constraints in the reduced variable ``y`` of ``x = x0 + Z y``.

    ``sel`` is not None while ``Z`` is a selection of the identity's columns:
    the variable bounds then stay simple bounds on the selected variables.
    """
    d = Z.shape[1]
    rows, lo, hi = [problem.C @ Z], [problem.cl - problem.C @ x0], [problem.cu - problem.C @ x0]
    for A, low, up in extra:
        rows.append(A @ Z)
        ax = A @ x0
        lo.append(low - ax)
        hi.append(up - ax)
    if sel is not None:
        lb, ub = problem.lb[sel] - x0[sel], problem.ub[sel] - x0[sel]
    else:
        finite = np.isfinite(problem.lb) | np.isfinite(problem.ub)
        rows.append(Z[finite])
        lo.append(problem.lb[finite] - x0[finite])
        hi.append(problem.ub[finite] - x0[finite])
        lb, ub = np.full(d, -np.inf), np.full(d, np.inf)
    C, cl, cu = np.vstack(rows), np.concatenate(lo), np.concatenate(hi)
    if first:
        return lb, ub, C, cl, cu
    # x0 solved the level above, so y = 0 is feasible up to that solver's
    # tolerance (~1e-9 here). Left as they are, a bound met to rounding reads
    # 0 <= -3e-9 and an active-set solver rightly calls the level infeasible;
    # so every row is widened to hold y = 0, plus a margin. Rows the levels
    # above have made constant (zero in y) restate only that, and are dropped.
    # The allocator projects the final torque back onto its box.
    norms = np.abs(C).sum(axis=1)
    keep = norms > ROW_TOL * max(1.0, float(norms.max(initial=0.0)))
    cl, cu = _hold_zero(cl, cu)
    lb, ub = _hold_zero(lb, ub)
    return lb, ub, C[keep], cl[keep], cu[keep]


def _hold_zero(lo: FloatArray, hi: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Widen ``[lo, hi]`` to contain 0, plus a relative margin (infinite sides kept)."""
    pad = PAD_TOL * (
        1.0
        + np.maximum(
            np.abs(np.where(np.isfinite(lo), lo, 0.0)), np.abs(np.where(np.isfinite(hi), hi, 0.0))
        )
    )
    return np.minimum(lo, 0.0) - pad, np.maximum(hi, 0.0) + pad


def _selected(A: FloatArray, sel: list[int]) -> set[int] | None:
    """The variables a level's rows select, if every row is one entry on a variable of ``sel``."""
    nz = A != 0.0
    if not np.all(nz.sum(axis=1) == 1):
        return None
    cols = set(np.flatnonzero(nz.any(axis=0)).tolist())
    return cols if cols <= set(sel) else None


def _solve(backend: Backend, qp: QP, problem: PrioritisedProblem, level: Level) -> FloatArray:
    try:
        sol = backend.solve(qp)
    except Exception as exc:  # a solver's own error becomes ours
        raise SolverError(
            f"backend {backend.name!r} failed on level {level.name!r}: {exc}",
            problem=problem,
            backend=backend.name,
        ) from exc
    if sol.status is not QPStatus.OPTIMAL or not np.all(np.isfinite(sol.x)):
        # Some backends (qpsolvers) cannot tell infeasible from failed: the
        # relaxed problem of the diagnostic decides.
        conflict, text = _conflicts(problem, backend)
        if conflict:
            raise InfeasibleError(
                "the hard constraints contradict each other", problem=problem, diagnostic=text
            )
        # Feasible after all. A level whose kept rows have become bands of width
        # ~1e-13 is degenerate for an active-set solver (DAQP can call it
        # infeasible, depending on its primal tolerance): widen them and retry.
        for tol in RETRY_TOLS:
            try:
                sol2 = backend.solve(_widened(qp, tol))
            except Exception:  # the first failure is the one to report
                continue
            if sol2.status is QPStatus.OPTIMAL and np.all(np.isfinite(sol2.x)):
                return sol2.x
        raise SolverError(
            f"backend {backend.name!r} returned status {sol.status.value} on level {level.name!r}",
            problem=problem,
            backend=backend.name,
            raw=sol.raw,
        )
    return sol.x


def _widened(qp: QP, tol: float) -> QP:
    """``qp`` with every finite row bound moved out by ``tol * (1 + |bound|)``."""
    cl = np.where(np.isfinite(qp.cl), qp.cl - tol * (1.0 + np.abs(qp.cl)), qp.cl)
    cu = np.where(np.isfinite(qp.cu), qp.cu + tol * (1.0 + np.abs(qp.cu)), qp.cu)
    return QP(qp.R, qp.r, qp.lb, qp.ub, qp.C, cl, cu, tag=qp.tag)


def solve_strict(problem: PrioritisedProblem, backend: Backend) -> HierarchySolution:
    """Solve ``problem`` level by level, each level's optimum kept exactly.

    Raises
    ------
    InfeasibleError
        If the hard constraints contradict each other (with a diagnostic of
        the rows that conflict).
    SolverError
        If the backend fails or stops early.
    """
    n = problem.n
    x0 = np.zeros(n)
    Z = np.eye(n)
    first = True
    # While the levels kept so far only fixed single variables (the task and
    # compensation rows of the loop statics do), Z is a selection of the
    # identity's columns: no SVD, and the bounds stay simple bounds.
    sel: list[int] | None = list(range(n))
    last = len(problem.levels) - 1
    extra: list[tuple[FloatArray, FloatArray, FloatArray]] = []
    for index, level in enumerate(problem.levels):
        if Z.shape[1] == 0:
            break
        A, d = level.A, level.weights
        AZ = A @ Z
        eq = level.lower == level.upper
        if level.is_equality:
            R, r = d[:, None] * AZ, d * (level.lower - A @ x0)
            y = np.linalg.lstsq(R, r, rcond=None)[0]
            x = x0 + Z @ y
            if problem.violation(x) > FEAS_TOL or any(
                np.max(np.abs(Ae @ x - np.clip(Ae @ x, le, ue)), initial=0.0) > FEAS_TOL
                for Ae, le, ue in extra
            ):
                lb, ub, C, cl, cu = _hard_rows(problem, x0, Z, extra, first, sel)
                qp = QP(R, r, lb, ub, C, cl, cu, tag=f"{index}:{level.name}")
                x = x0 + Z @ _solve(backend, qp, problem, level)
        else:
            k, dz = A.shape[0], Z.shape[1]
            lb, ub, C, cl, cu = _hard_rows(problem, x0, Z, extra, first, sel)
            ax = A @ x0
            R = np.hstack((np.zeros((k, dz)), np.diag(d)))
            C = np.vstack((np.hstack((C, np.zeros((C.shape[0], k)))), np.hstack((AZ, -np.eye(k)))))
            qp = QP(
                R,
                np.zeros(k),
                np.concatenate((lb, np.full(k, -np.inf))),
                np.concatenate((ub, np.full(k, np.inf))),
                C,
                np.concatenate((cl, level.lower - ax)),
                np.concatenate((cu, level.upper - ax)),
                tag=f"{index}:{level.name}:band",
            )
            yw = _solve(backend, qp, problem, level)
            x = x0 + Z @ yw[:dz]
            Ax = A @ x
            w = Ax - np.clip(Ax, level.lower, level.upper)
            band = ~eq
            widen = KEEP_TOL * np.maximum(1.0, np.abs(Ax[band]))
            extra.append(
                (A[band], level.lower[band] + w[band] - widen, level.upper[band] + w[band] + widen)
            )
            AZ = AZ[eq]
        x0 = x
        first = False
        if index == last or not AZ.shape[0]:
            continue
        picked = None if sel is None else _selected(A[eq], sel)
        if sel is not None and picked is not None:
            sel = [i for i in sel if i not in picked]
            Z = np.eye(n)[:, sel]
        else:
            _, S, Vt = np.linalg.svd(AZ)
            rank = int(np.sum(S > RANK_TOL * max(1.0, float(S[0])))) if S.size else 0
            Z = Z @ Vt[rank:].T
            sel = None
    residuals = tuple(level.residual(x0) for level in problem.levels)
    return HierarchySolution(x=x0, residuals=residuals)


def _conflicts(problem: PrioritisedProblem, backend: Backend) -> tuple[bool, str]:
    r"""Name the hard rows that cannot hold together: ``(found, text)``.

    Solves :math:`\min \|w\|^2` with :math:`l_C \le C x - w \le u_C` and
    the variable bounds kept; rows with a non-zero slack conflict.
    """
    p, n = problem.C.shape
    if p == 0:
        empty = bool(np.any(problem.lb > problem.ub))
        return empty, "the variable bounds are empty" if empty else "(no hard rows)"
    R = np.hstack((np.zeros((p, n)), np.eye(p)))
    C = np.hstack((problem.C, -np.eye(p)))
    qp = QP(
        R,
        np.zeros(p),
        np.concatenate((problem.lb, np.full(p, -np.inf))),
        np.concatenate((problem.ub, np.full(p, np.inf))),
        C,
        problem.cl,
        problem.cu,
    )
    try:
        sol = backend.solve(qp)
    except Exception as exc:  # a diagnostic must not hide the error it explains
        return False, f"(no diagnostic: {exc})"
    if sol.status is not QPStatus.OPTIMAL:
        return False, "(no diagnostic: the relaxed problem did not solve)"
    w = sol.x[n:]
    bad = np.flatnonzero(np.abs(w) > 1e-7 * max(1.0, float(np.abs(w).max())))
    parts = [f"{problem.row_names[i]} off by {w[i]:+.4g}" for i in bad]
    if not parts:
        return False, "(no conflicting row found)"
    return True, "conflicting rows: " + ", ".join(parts)
