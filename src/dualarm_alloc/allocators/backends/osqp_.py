"""OSQP, an ADMM first-order solver, with a persistent workspace.

The workspace is set up once per problem size with a dense sparsity pattern
and afterwards only updated (``update`` + ``warm_start``), which is what a
controller calling every millisecond wants. OSQP is not exact: it stops at
``eps_abs + eps_rel * scale``; polishing (on by default here) usually
recovers the active set and the optimum to ~1e-9.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import numpy as np

from .base import QP, Backend, QPSolution, QPStatus

OSQP_INF = 1e30


def _libc_fflush() -> None:
    try:
        import ctypes

        ctypes.CDLL(None).fflush(None)
    except (OSError, AttributeError):  # pragma: no cover - no C library to flush
        pass


@contextmanager
def _quiet_stdout() -> Iterator[None]:
    """Silence C-level stdout around a solve.

    OSQP 1.x prints "Polishing not needed" on every solve without an active
    constraint, whatever ``verbose`` says (upstream osqp/osqp issue 785).
    """
    sys.stdout.flush()
    saved = os.dup(1)
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 1)
        yield
    finally:
        # C stdio buffers the message when stdout is not a terminal: flush it
        # into /dev/null before stdout is given back.
        _libc_fflush()
        os.dup2(saved, 1)
        os.close(saved)
        os.close(devnull)


_STATUS = {
    "solved": QPStatus.OPTIMAL,
    "solved inaccurate": QPStatus.OPTIMAL,
    "primal infeasible": QPStatus.INFEASIBLE,
    "primal infeasible inaccurate": QPStatus.INFEASIBLE,
    "maximum iterations reached": QPStatus.MAX_ITER,
}


def _dense_csc(shape: tuple[int, int], upper: bool) -> Any:
    import scipy.sparse as sp

    rows, cols = np.indices(shape)
    mask = rows <= cols if upper else np.ones(shape, dtype=bool)
    # Explicit zeros keep the pattern fixed across updates.
    m = sp.csc_matrix((np.ones(int(mask.sum())), (rows[mask], cols[mask])), shape=shape)
    m.data[:] = 0.0
    return m


class OsqpBackend(Backend):
    """OSQP with a workspace per problem size, warm-started from the last solve."""

    name = "osqp"
    exact = False

    def __init__(
        self,
        eps_abs: float = 1e-10,
        eps_rel: float = 1e-10,
        max_iter: int = 200000,
        polishing: bool = True,
        quiet: bool = True,
        **settings: Any,
    ):
        import osqp

        self._osqp = osqp
        self.quiet = quiet
        self.settings: dict[str, Any] = dict(
            eps_abs=eps_abs,
            eps_rel=eps_rel,
            max_iter=max_iter,
            polishing=polishing,
            verbose=False,
            **settings,
        )
        self._work: dict[tuple[str, int, int], tuple[Any, Any, Any, Any, Any]] = {}

    def _matrices(self, qp: QP) -> tuple[Any, Any, Any, Any]:
        n = qp.n
        A = np.vstack((np.eye(n), qp.C))
        lo = np.clip(np.concatenate((qp.lb, qp.cl)), -OSQP_INF, OSQP_INF)
        hi = np.clip(np.concatenate((qp.ub, qp.cu)), -OSQP_INF, OSQP_INF)
        return qp.H, A, lo, hi

    def solve(self, qp: QP) -> QPSolution:
        """Solve, reusing the workspace of the same tag and size when there is one.

        An infeasibility reported by a warm-started workspace is checked
        again from a cold start: a warm start from a different problem can
        trigger OSQP's infeasibility test falsely.
        """
        sol = self._solve(qp, cold=False)
        if sol.status is QPStatus.INFEASIBLE:
            sol = self._solve(qp, cold=True)
        return sol

    def _solve(self, qp: QP, cold: bool) -> QPSolution:
        H, A, lo, hi = self._matrices(qp)
        key = (qp.tag, qp.n, A.shape[0])
        if cold or key not in self._work:
            P_pat, A_pat = _dense_csc(H.shape, upper=True), _dense_csc(A.shape, upper=False)
            P_idx = (P_pat.indices, np.repeat(np.arange(H.shape[1]), np.diff(P_pat.indptr)))
            A_idx = (A_pat.indices, np.repeat(np.arange(A.shape[1]), np.diff(A_pat.indptr)))
            P_pat.data[:] = H[P_idx]
            A_pat.data[:] = A[A_idx]
            solver = self._osqp.OSQP()
            solver.setup(P_pat, qp.f, A_pat, lo, hi, **self.settings)
            self._work[key] = (solver, P_idx, A_idx, None, None)
        else:
            solver, P_idx, A_idx, _, _ = self._work[key]
            solver.update(Px=H[P_idx], Ax=A[A_idx], q=qp.f, l=lo, u=hi)
        if self.quiet:
            with _quiet_stdout():
                res = solver.solve(raise_error=False)
        else:
            res = solver.solve(raise_error=False)
        status = _STATUS.get(str(res.info.status), QPStatus.ERROR)
        x = np.asarray(res.x, dtype=float) if res.x is not None else np.full(qp.n, np.nan)
        return QPSolution(x, status, int(res.info.iter), raw=res.info)


BACKEND = OsqpBackend
