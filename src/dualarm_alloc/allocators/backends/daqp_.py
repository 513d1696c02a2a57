"""DAQP, a dual active-set solver in C: the default backend.

Semi-definite Hessians (every level but the effort level is one) are handled
by DAQP's own proximal iterations (``eps_prox < 0`` selects them
automatically). Tolerances are tightened from DAQP's defaults so that a
returned bound is violated by at most ``primal_tol``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .base import QP, Backend, QPSolution, QPStatus

#: DAQP treats bounds at or beyond this magnitude as absent.
DAQP_INF = 1e30

_EXIT = {1: QPStatus.OPTIMAL, 2: QPStatus.OPTIMAL, -1: QPStatus.INFEASIBLE, -4: QPStatus.MAX_ITER}


class DaqpBackend(Backend):
    """DAQP through its Python interface (``daqp.solve``)."""

    name = "daqp"
    exact = True

    def __init__(
        self,
        primal_tol: float = 1e-10,
        iter_limit: int = 1000,
        eta_prox: float = 1e-14,
        **settings: Any,
    ):
        import daqp

        self._daqp = daqp
        # eta_prox: the proximal outer iterations of a semi-definite level stop
        # at this tolerance; DAQP's default leaves level residuals of ~1e-6.
        self.settings: dict[str, Any] = {
            "primal_tol": primal_tol,
            "iter_limit": iter_limit,
            "eta_prox": eta_prox,
            **settings,
        }

    def solve(self, qp: QP) -> QPSolution:
        """Solve with bounds first, then the general rows, as DAQP expects."""
        bu = np.clip(np.concatenate((qp.ub, qp.cu)), -DAQP_INF, DAQP_INF)
        bl = np.clip(np.concatenate((qp.lb, qp.cl)), -DAQP_INF, DAQP_INF)
        sense = np.zeros(bu.shape[0], dtype=np.int32)
        sense[bu == bl] = 5
        x, _, flag, info = self._daqp.solve(
            qp.H, qp.f, np.ascontiguousarray(qp.C), bu, bl, sense, **self.settings
        )
        status = _EXIT.get(int(flag), QPStatus.ERROR)
        return QPSolution(
            np.asarray(x, dtype=float), status, int(info.get("iterations", 0)), raw=(flag, info)
        )


BACKEND = DaqpBackend
