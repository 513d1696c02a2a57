"""The library's own active-set solver as a QP backend: exact, and always installed.

Each QP is one least-squares level of the native kernels
(:mod:`dualarm_alloc.allocators.hierarchy.native`); a strict hierarchy on
this backend is solved in one compiled call instead of level by level (see
:func:`~dualarm_alloc.allocators.hierarchy.native.solve_native`).
"""

from __future__ import annotations

import numpy as np

from .base import QP, Backend, QPSolution, QPStatus

#: ``AllocationResult.solver`` of an allocation this solver made.
NATIVE_SOLVER = "native"
#: Active-set iterations allowed per level, per variable and row.
ITERATIONS_PER_SIZE = 10


class NativeBackend(Backend):
    """The primal active-set least-squares kernel; compiled with the extra ``fast``."""

    name = NATIVE_SOLVER
    exact = True

    @staticmethod
    def iterations(size: int) -> int:
        """The iteration limit per level of a problem with ``size`` variables and rows."""
        return ITERATIONS_PER_SIZE * size + 20

    def solve(self, qp: QP) -> QPSolution:
        """The QP as a hierarchy of one level, ``R x = r``, packed as the solver packs any."""
        from ..hierarchy import Level, PrioritisedProblem
        from ..hierarchy import _kernels as k  # numba loads on first use
        from ..hierarchy.native import pack

        problem = PrioritisedProblem(
            qp.lb, qp.ub, qp.C, qp.cl, qp.cu, (Level.equality("qp", qp.R, qp.r),)
        )
        C, lo, hi, A, b, breaks, x0 = pack(problem)
        status, x, slack, iters, _ = k.solve_packed(
            C, lo, hi, A, b, breaks, x0, self.iterations(C.shape[0] + C.shape[1])
        )
        out = {
            k.OPTIMAL: QPStatus.OPTIMAL,
            k.INFEASIBLE: QPStatus.INFEASIBLE,
            k.ITERATION_LIMIT: QPStatus.MAX_ITER,
        }.get(int(status), QPStatus.ERROR)
        return QPSolution(np.asarray(x, dtype=float), out, int(iters), raw=(status, slack))


BACKEND = NativeBackend
