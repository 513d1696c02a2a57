"""The library's own active-set solver as a QP backend: exact, and always installed.

Each QP is one least-squares level of the native kernels
(:mod:`dualarm_alloc._fast.native`); a strict hierarchy on this backend is
solved in one compiled call instead of level by level (the route
``native-cascade``). Its answers carry the multipliers of the final working
set, which prove them (:class:`~.base.QPSolution`).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..._validate import FloatArray
from .base import QP, Backend, QPSolution, QPStatus

__all__ = ["NativeBackend"]


class NativeBackend(Backend):
    """The primal active-set least-squares kernel; compiled with the extra ``fast``."""

    name = "native"
    exact = True

    def solve(self, qp: QP) -> QPSolution:
        """The QP as a hierarchy of one level, ``R x = r``, packed as the solver packs any."""
        from ..._fast import codes  # numba loads on first use
        from ..._fast.codes import iterations
        from ..._fast.native import pack
        from ..._fast.primal import solve_packed
        from ..hierarchy import Level, PrioritisedProblem

        problem = PrioritisedProblem(
            qp.lb, qp.ub, qp.C, qp.cl, qp.cu, (Level.equality("qp", qp.R, qp.r),)
        )
        C, lo, hi, A, b, breaks, x0 = pack(problem)
        status, x, slack, iters, _, working, _ = solve_packed(
            C, lo, hi, A, b, breaks, x0, iterations(C.shape[0] + C.shape[1])
        )
        out = {
            codes.OPTIMAL: QPStatus.OPTIMAL,
            codes.INFEASIBLE: QPStatus.INFEASIBLE,
            codes.ITERATION_LIMIT: QPStatus.MAX_ITER,
        }.get(int(status), QPStatus.ERROR)
        x = np.asarray(x, dtype=float)
        y = z = z_box = None
        if out is QPStatus.OPTIMAL:
            y, z, z_box = _multipliers(qp, C, x, working)
        return QPSolution(x, out, int(iters), (status, slack), y, z, z_box)


def _multipliers(
    qp: QP, C: FloatArray, x: FloatArray, working: Any
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``(y, z, z_box)`` of the final working set: ``C_W^T lam = -grad f`` on its rows.

    ``C`` is the packed rows (``qp.C``'s, then the finite bounds'), ``working``
    the rows of the final working set; every other row's multiplier is zero.
    """
    grad = qp.R.T @ (qp.R @ x - qp.r)
    lam = np.zeros(C.shape[0])
    if working.size:
        rows = C[working]
        lam[working] = np.linalg.lstsq(rows.T, -grad, rcond=None)[0]
    p = qp.C.shape[0]
    on_C, on_box = lam[:p], lam[p:]
    eq = qp.cl == qp.cu
    z_box = np.zeros(qp.n)
    z_box[np.isfinite(qp.lb) | np.isfinite(qp.ub)] = on_box
    return on_C[eq], on_C[~eq], z_box


BACKEND = NativeBackend
