"""An independent reference cascade: cvxpy + Clarabel at tight tolerance.

Written from docs/design.md, Sect. 4, directly, with tau, w_e, s_r and u all as
variables and Eq. (S) as an equality constraint: no code of the library's
hierarchy or backends is used. Each level's optimum is kept as the linear
equality A x = A x* (the optimal residual of a convex least-squares level is
unique), never as a quadratic inequality.
"""

from __future__ import annotations

import numpy as np

cp = __import__("pytest").importorskip("cvxpy")

CLARABEL = {"tol_gap_abs": 1e-12, "tol_gap_rel": 1e-12, "tol_feas": 1e-12, "max_iter": 1000}


class InaccurateReference(Exception):
    """Clarabel stopped at its reduced tolerances: the level is not vouched for to 1e-8."""


def _solve(prob, accurate: bool = False) -> None:
    prob.solve(solver=cp.CLARABEL, **CLARABEL)
    assert prob.status in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE), prob.status
    if accurate and prob.status != cp.OPTIMAL:
        raise InaccurateReference(prob.status)


def reference_loop(
    kin,
    f_e,
    w_d,
    tau_lo,
    tau_hi,
    thrusters=None,
    weight=None,
    order=("task", "compensation", "effort"),
    accurate=False,
):
    """Residual norms of each level, and tau, of the strict loop-statics cascade.

    ``accurate``: raise :class:`InaccurateReference` where a level is solved only to
    Clarabel's reduced tolerances (a comparison at 1e-8 cannot trust it).
    """
    n, d = kin.n, kin.J_e.shape[0]
    tau, w_e, s_r = cp.Variable(n), cp.Variable(d), cp.Variable(d)
    m = 0 if thrusters is None else thrusters.m
    u = cp.Variable(m) if m else None
    # B_u in world axes: turned by the vehicle's attitude for thrusters fixed to the hull.
    B_u = None if thrusters is None else thrusters.B_u
    if m and thrusters.frame == "vehicle":
        R = kin.R_b
        B_u = np.vstack((R @ thrusters.B_u[:3], R @ thrusters.B_u[3:]))
    push = w_d + s_r + (B_u @ u if m else 0)
    cons = [tau == kin.J_e.T @ w_e - kin.J_B.T @ push]
    if tau_lo is not None:
        cons += [tau >= tau_lo, tau <= tau_hi]
    if m:
        cons += [u >= thrusters.u_min, u <= thrusters.u_max]
    W = np.eye(n) if weight is None else weight
    L = np.linalg.cholesky(W)
    levels = {
        "task": w_e - f_e,
        "compensation": s_r,
        "effort": cp.hstack(
            [L.T @ tau] + ([np.linalg.cholesky(thrusters.cost).T @ u] if m else [])
        ),
    }
    norms = {}
    for name in order:
        expr = levels[name]
        prob = cp.Problem(cp.Minimize(cp.sum_squares(expr)), cons)
        _solve(prob, accurate)
        value = np.asarray(expr.value, dtype=float)
        norms[name] = float(np.linalg.norm(value))
        cons = [*cons, expr == value]
    return norms, np.asarray(tau.value, dtype=float)


def reference_paper(kin, f_e, w_d, tau_lo, tau_hi):
    """Residual norms of the strict paper-statics cascade."""
    n = kin.n
    tau = cp.Variable(n)
    cons = [] if tau_lo is None else [tau >= tau_lo, tau <= tau_hi]
    P = np.linalg.pinv(kin.J_e.T)
    levels = [
        ("task", P @ tau - f_e),
        ("compensation", kin.Gamma.T @ tau + kin.J_b.T @ w_d),
        ("effort", tau),
    ]
    norms = {}
    for name, expr in levels:
        _solve(cp.Problem(cp.Minimize(cp.sum_squares(expr)), cons))
        value = np.asarray(expr.value, dtype=float)
        norms[name] = float(np.linalg.norm(value))
        cons = [*cons, expr == value]
    return norms, np.asarray(tau.value, dtype=float)


def reference_generic(problem):
    """Strict cascade of a PrioritisedProblem (equality levels only), by cvxpy."""
    x = cp.Variable(problem.n)
    cons = []
    lb, ub = problem.lb, problem.ub
    for i in range(problem.n):
        if np.isfinite(lb[i]):
            cons.append(x[i] >= lb[i])
        if np.isfinite(ub[i]):
            cons.append(x[i] <= ub[i])
    if problem.C.shape[0]:
        cons += [problem.C @ x >= problem.cl, problem.C @ x <= problem.cu]
    norms = []
    for lv in problem.levels:
        expr = cp.multiply(lv.weights, lv.A @ x - lv.lower)
        _solve(cp.Problem(cp.Minimize(cp.sum_squares(expr)), cons))
        value = np.asarray(lv.A @ x.value, dtype=float)
        norms.append(float(np.linalg.norm(lv.weights * (value - lv.lower))))
        cons = [*cons, lv.A @ x == value]
    return norms, np.asarray(x.value, dtype=float)
