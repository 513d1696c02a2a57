"""cvxpy, the modelling reference, with DPP parameters and Clarabel.

One parametrised problem is compiled per problem structure (sizes, which
bounds are finite, which rows are equalities) and then re-solved with new
parameter values, so cvxpy's canonicalisation is paid once.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .base import QP, Backend, QPSolution, QPStatus


class CvxpyBackend(Backend):
    """cvxpy with a solver of its own (default Clarabel at tight tolerances)."""

    name = "cvxpy"
    exact = True

    def __init__(self, solver: str = "CLARABEL", **settings: Any):
        import cvxpy

        self._cp = cvxpy
        self.solver = solver
        defaults: dict[str, Any] = (
            {"tol_gap_abs": 1e-11, "tol_gap_rel": 1e-11, "tol_feas": 1e-11, "max_iter": 500}
            if solver == "CLARABEL"
            else {}
        )
        self.settings = {**defaults, **settings}
        self._cache: dict[Any, tuple[Any, ...]] = {}

    def _compile(self, key: Any, qp: QP, masks: tuple[Any, ...]) -> tuple[Any, ...]:
        cp = self._cp
        n = qp.n
        eq, up, dn = masks
        x = cp.Variable(n)
        R = cp.Parameter(qp.R.shape)
        r = cp.Parameter(qp.R.shape[0])
        k = qp.C.shape[0] + n
        ne, nu, nd = int(eq.sum()), int(up.sum()), int(dn.sum())
        Ae, be = cp.Parameter((ne, n)), cp.Parameter(ne)
        Au, bu = cp.Parameter((nu, n)), cp.Parameter(nu)
        Ad, bd = cp.Parameter((nd, n)), cp.Parameter(nd)
        cons = []
        if ne:
            cons.append(Ae @ x == be)
        if nu:
            cons.append(Au @ x <= bu)
        if nd:
            cons.append(Ad @ x >= bd)
        prob = cp.Problem(cp.Minimize(0.5 * cp.sum_squares(R @ x - r)), cons)
        entry = (prob, x, R, r, Ae, be, Au, bu, Ad, bd, k)
        self._cache[key] = entry
        return entry

    def solve(self, qp: QP) -> QPSolution:
        """Solve, compiling the parametrised problem on the first call of a structure."""
        cp = self._cp
        n = qp.n
        rows, lo, hi, eq, up, dn = qp.one_sided()
        key = (qp.R.shape, qp.C.shape, eq.tobytes(), up.tobytes(), dn.tobytes())
        entry = self._cache.get(key) or self._compile(key, qp, (eq, up, dn))
        prob, x, R, r, Ae, be, Au, bu, Ad, bd, _ = entry
        R.value, r.value = qp.R, qp.r
        Ae.value, be.value = rows[eq], lo[eq]
        Au.value, bu.value = rows[up], hi[up]
        Ad.value, bd.value = rows[dn], lo[dn]
        try:
            prob.solve(solver=self.solver, **self.settings)
        except cp.error.SolverError as exc:
            return QPSolution(np.full(n, np.nan), QPStatus.ERROR, raw=exc)
        if prob.status in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE):
            return QPSolution(np.asarray(x.value, dtype=float), QPStatus.OPTIMAL, raw=prob.status)
        if prob.status in (cp.INFEASIBLE, cp.INFEASIBLE_INACCURATE):
            return QPSolution(np.full(n, np.nan), QPStatus.INFEASIBLE, raw=prob.status)
        return QPSolution(np.full(n, np.nan), QPStatus.ERROR, raw=prob.status)

    def __repr__(self) -> str:
        return f"CvxpyBackend(solver={self.solver!r})"


BACKEND = CvxpyBackend
