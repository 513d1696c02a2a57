r"""Weighted priority: one QP, :math:`\min \sum_k \omega_k \|\rho_k(x)\|^2`."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..backends.base import QP, Backend
from .problem import PrioritisedProblem
from .strict import HierarchySolution, _solve

__all__ = ["solve_weighted"]


def solve_weighted(
    problem: PrioritisedProblem, backend: Backend, level_weights: Sequence[float]
) -> HierarchySolution:
    """Solve all levels at once, level ``k`` weighted by ``level_weights[k]``.

    Band levels get one slack per band row; equality rows enter the
    least-squares objective directly.
    """
    n = problem.n
    R_rows, r_rows, C_rows, cl, cu = [], [], [problem.C], [problem.cl], [problem.cu]
    n_slack = sum(int(np.sum(lv.lower < lv.upper)) for lv in problem.levels)
    s0 = n
    for lv, omega in zip(problem.levels, level_weights, strict=True):
        sw = np.sqrt(omega) * lv.weights
        eq = lv.lower == lv.upper
        if np.any(eq):
            row = np.zeros((int(eq.sum()), n + n_slack))
            row[:, :n] = sw[eq, None] * lv.A[eq]
            R_rows.append(row)
            r_rows.append(sw[eq] * lv.lower[eq])
        k = int(np.sum(~eq))
        if k:
            row = np.zeros((k, n + n_slack))
            row[:, s0 : s0 + k] = np.diag(sw[~eq])
            R_rows.append(row)
            r_rows.append(np.zeros(k))
            c = np.zeros((k, n + n_slack))
            c[:, :n] = lv.A[~eq]
            c[:, s0 : s0 + k] = -np.eye(k)
            C_rows.append(c)
            cl.append(lv.lower[~eq])
            cu.append(lv.upper[~eq])
            s0 += k
    C_rows[0] = np.hstack((problem.C, np.zeros((problem.C.shape[0], n_slack))))
    qp = QP(
        np.vstack(R_rows),
        np.concatenate(r_rows),
        np.concatenate((problem.lb, np.full(n_slack, -np.inf))),
        np.concatenate((problem.ub, np.full(n_slack, np.inf))),
        np.vstack(C_rows),
        np.concatenate(cl),
        np.concatenate(cu),
    )
    x = _solve(backend, qp, problem, problem.levels[0])[:n]
    return HierarchySolution(x=x, residuals=tuple(lv.residual(x) for lv in problem.levels))
