r"""The library's own exact strict-hierarchy solver.

It solves a :class:`~dualarm_alloc.allocators.hierarchy.PrioritisedProblem`
(hard rows and bounds, equality and band levels, row weights) in one compiled
call (:func:`.primal.solve_packed`): a primal active-set method level by level,
each level's optimal image kept exactly by a null-space restriction, and
every answer proved by its multipliers. It needs no QP backend; with the
extra ``fast`` (numba) it is compiled, without it the same code is
interpreted.

A band level :math:`l \le A x \le u` gets one slack per band row,
:math:`l \le A x - w \le u` hard, and asks :math:`D w = 0`: its residual
:math:`\rho = D (A x - \Pi_{[l,u]} A x)` is then exactly :math:`D w` at the
optimum.

>>> import numpy as np
>>> from dualarm_alloc.allocators.hierarchy import Level, PrioritisedProblem
>>> from dualarm_alloc._fast.native import solve_native
>>> p = PrioritisedProblem(
...     lb=np.array([-1.0, -1.0]), ub=np.array([1.0, 1.0]),
...     C=np.zeros((0, 2)), cl=np.zeros(0), cu=np.zeros(0),
...     levels=(Level.equality("a", np.array([[1.0, 1.0]]), np.array([3.0])),
...             Level.equality("b", np.array([[1.0, -1.0]]), np.array([1.0]))))
>>> solve_native(p).x.round(12).tolist()
[1.0, 1.0]
"""

from __future__ import annotations

import functools

import numpy as np

from .._validate import FloatArray
from ..allocators.hierarchy.problem import Level, PrioritisedProblem
from ..allocators.hierarchy.strict import HierarchySolution
from ..exceptions import InfeasibleError, SolverError
from . import codes
from .codes import iterations
from .primal import solve_packed

__all__ = ["NATIVE_SOLVER", "pack", "solve_native", "warm_up"]

#: ``AllocationResult.solver`` of an allocation this solver made.
NATIVE_SOLVER = "native"


def pack(problem: PrioritisedProblem, start: FloatArray | None = None) -> tuple[FloatArray, ...]:
    """The packed arrays ``(C, lo, hi, A, b, breaks, x0)`` of ``problem``.

    Variable bounds become rows of ``C``; each band row gets a slack
    variable after the problem's own (see the module docstring). ``start``
    is a first guess of the problem's variables (zeros by default); it need
    not be feasible.
    """
    n = problem.n
    bands = [lv.lower < lv.upper for lv in problem.levels]
    n_slack = int(sum(int(b.sum()) for b in bands))
    N = n + n_slack
    finite = np.isfinite(problem.lb) | np.isfinite(problem.ub)
    eye = np.eye(N)
    C_rows = [np.hstack((problem.C, np.zeros((problem.C.shape[0], n_slack)))), eye[:n][finite]]
    lo_rows = [problem.cl, problem.lb[finite]]
    hi_rows = [problem.cu, problem.ub[finite]]
    A_rows, b_rows, breaks = [], [], [0]
    x0 = np.zeros(N)
    if start is not None:
        x0[:n] = start
    s = n
    for lv, band in zip(problem.levels, bands, strict=True):
        d = lv.weights
        eq = ~band
        rows = np.zeros((lv.A.shape[0], N))
        rows[eq, :n] = d[eq, None] * lv.A[eq]
        target = np.where(eq, d * lv.lower, 0.0)
        k = int(band.sum())
        if k:
            rows[band, s : s + k] = np.diag(d[band])
            c = np.zeros((k, N))
            c[:, :n] = lv.A[band]
            c[:, s : s + k] = -np.eye(k)
            C_rows.append(c)
            lo_rows.append(lv.lower[band])
            hi_rows.append(lv.upper[band])
            ax = lv.A[band] @ x0[:n]
            x0[s : s + k] = ax - np.clip(ax, lv.lower[band], lv.upper[band])
            s += k
        A_rows.append(rows)
        b_rows.append(target)
        breaks.append(breaks[-1] + rows.shape[0])
    return (
        np.ascontiguousarray(np.vstack(C_rows)),
        np.concatenate(lo_rows).astype(float),
        np.concatenate(hi_rows).astype(float),
        np.ascontiguousarray(np.vstack(A_rows)) if A_rows else np.zeros((0, N)),
        np.concatenate(b_rows) if b_rows else np.zeros(0),
        np.asarray(breaks, dtype=np.int64),
        x0,
    )


def _row_names(problem: PrioritisedProblem) -> list[str]:
    """Names of the packed hard rows: ``C``'s rows, then the finite variable bounds."""
    p = problem.C.shape[0]
    names = list(problem.row_names[:p]) or [f"C[{i}]" for i in range(p)]
    var = list(problem.row_names[p:]) or [f"x[{i}]" for i in range(problem.n)]
    finite = np.isfinite(problem.lb) | np.isfinite(problem.ub)
    names += [var[i] for i in np.flatnonzero(finite)]
    return names


def solve_native(
    problem: PrioritisedProblem, start: FloatArray | None = None
) -> HierarchySolution:
    """Solve ``problem`` with strict priority, exactly.

    Parameters
    ----------
    problem : PrioritisedProblem
        Hard constraints and levels.
    start : (N,) ndarray, optional
        A first guess of the variables; a feasible one saves phase 1.

    Raises
    ------
    InfeasibleError
        If the hard constraints contradict each other; the diagnostic names
        the rows that phase 1 could not satisfy, and by how much.
    SolverError
        If the active-set method stops on its iteration limit or a
        numerically dependent working set (callers may fall back to a QP
        backend, see ``fallback``).
    """
    C, lo, hi, A, b, breaks, x0 = pack(problem, start)
    max_iter = iterations(C.shape[0] + C.shape[1])
    status, x, slack, *_ = solve_packed(C, lo, hi, A, b, breaks, x0, max_iter)
    if status == codes.INFEASIBLE:
        names = _row_names(problem)
        names += [f"band row {i}" for i in range(C.shape[0] - len(names))]
        bad = np.flatnonzero(np.abs(slack) > 1e-9 * max(1.0, float(np.abs(slack).max())))
        text = "conflicting rows: " + ", ".join(f"{names[i]} off by {slack[i]:+.4g}" for i in bad)
        raise InfeasibleError(
            "the hard constraints contradict each other", problem=problem, diagnostic=text
        )
    if status != codes.OPTIMAL or not np.all(np.isfinite(x)):
        why = {
            codes.ITERATION_LIMIT: "reached its iteration limit",
            codes.NUMERICAL: "met a numerically dependent working set",
        }.get(int(status), f"stopped with status {status}")
        raise SolverError(f"the native solver {why}", problem=problem, backend=NATIVE_SOLVER)
    xs: FloatArray = x[: problem.n]
    return HierarchySolution(x=xs, residuals=tuple(lv.residual(xs) for lv in problem.levels))


@functools.cache
def warm_up() -> None:
    """Compile (or load from numba's cache) the kernels now, not at the first allocation.

    Once per process; later calls return at once.
    """
    p = PrioritisedProblem(
        lb=np.array([-1.0, -1.0]),
        ub=np.array([1.0, 1.0]),
        C=np.array([[1.0, 2.0]]),
        cl=np.array([-5.0]),
        cu=np.array([5.0]),
        levels=(
            Level.equality("a", np.array([[1.0, 1.0]]), np.array([3.0])),
            Level("b", np.array([[1.0, -1.0]]), np.array([0.5]), np.array([1.0]), np.ones(1)),
        ),
    )
    solve_native(p, start=np.array([4.0, 4.0]))
    from .loop_statics import solve_loop

    one, two = np.ones((2, 1)), np.ones(2)
    solve_loop(
        one,
        one,
        np.ones((1, 1)),
        np.ones(1),
        np.ones(1),
        -two,
        two,
        -np.ones(1),
        np.ones(1),
        np.eye(2),
        np.eye(1),
        50,
        False,
        np.zeros(0),
    )
