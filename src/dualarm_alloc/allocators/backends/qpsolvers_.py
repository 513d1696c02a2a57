"""Any solver of qpsolvers, by name (``get_backend("qpsolvers", solver="clarabel")``).

Bounds and two-sided rows are given to qpsolvers as one-sided inequalities
``G x <= h`` (finite sides only) and equalities ``A x = b``, the form every
qpsolvers solver accepts. Solvers that need a positive-definite Hessian
(quadprog) fail on the semi-definite levels; DAQP, Clarabel, OSQP, HiGHS and
ProxQP do not.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .base import QP, Backend, QPSolution, QPStatus


class QpsolversBackend(Backend):
    """qpsolvers' ``solve_problem`` with a named solver (default ``daqp``)."""

    name = "qpsolvers"
    exact = True

    def __init__(self, solver: str | None = None, **settings: Any):
        import qpsolvers

        self._qps = qpsolvers
        if solver is None:
            solver = next(
                (
                    s
                    for s in ("daqp", "clarabel", "proxqp", "highs")
                    if s in qpsolvers.available_solvers
                ),
                None,
            )
        if solver is None or solver not in qpsolvers.available_solvers:
            from ...exceptions import BackendNotFound

            raise BackendNotFound(
                f"qpsolvers has no solver {solver!r}; installed: {qpsolvers.available_solvers}"
            )
        self.solver = solver
        self.settings = settings

    def solve(self, qp: QP) -> QPSolution:
        """Convert to ``G x <= h``, ``A x = b`` and call qpsolvers."""
        n = qp.n
        rows, lo, hi, eq, up, dn = qp.one_sided()
        G = np.vstack((rows[up], -rows[dn]))
        h = np.concatenate((hi[up], -lo[dn]))
        problem = self._qps.Problem(
            qp.H,
            qp.f,
            G if G.shape[0] else None,
            h if G.shape[0] else None,
            rows[eq] if eq.any() else None,
            lo[eq] if eq.any() else None,
        )
        sol = self._qps.solve_problem(problem, solver=self.solver, **self.settings)
        if not sol.found or sol.x is None:
            return QPSolution(np.full(n, np.nan), QPStatus.ERROR, raw=sol)
        return QPSolution(np.asarray(sol.x, dtype=float), QPStatus.OPTIMAL, raw=sol)

    def __repr__(self) -> str:
        return f"QpsolversBackend(solver={self.solver!r})"


BACKEND = QpsolversBackend
