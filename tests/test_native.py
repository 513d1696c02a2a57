"""The native strict-hierarchy solver: independent checks of its kernels and its two builds."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from conftest import EXAMPLE_F_E, EXAMPLE_Q, EXAMPLE_W_D
from dualarm_alloc import DualArm, InfeasibleError, Limits, Thrusters, allocate
from dualarm_alloc._fast.codes import NO_MOTION
from dualarm_alloc._fast.native import solve_native
from dualarm_alloc.allocators.hierarchy import Level, PrioritisedProblem


def test_singular_values_match_numpy() -> None:
    from dualarm_alloc._fast.svd import singular_values

    rng = np.random.default_rng(3)
    for _ in range(200):
        M = rng.normal(size=(9, 6)) @ np.diag(10 ** rng.uniform(-4, 2, 6))
        np.testing.assert_allclose(
            singular_values(M), np.linalg.svd(M, compute_uv=False), rtol=1e-9
        )


def test_a_lexicographic_problem_solved_by_hand() -> None:
    """min |x1 + x2 - 3| in the box [-1, 1]^2, then |x1 - x2 - 1|: x = (1, 1), the second
    level left at 1 because the first fixed x1 + x2 = 2 at the corner."""
    p = PrioritisedProblem(
        lb=-np.ones(2),
        ub=np.ones(2),
        C=np.zeros((0, 2)),
        cl=np.zeros(0),
        cu=np.zeros(0),
        levels=(
            Level.equality("a", np.array([[1.0, 1.0]]), np.array([3.0])),
            Level.equality("b", np.array([[1.0, -1.0]]), np.array([1.0])),
        ),
    )
    sol = solve_native(p, start=np.array([5.0, -7.0]))  # infeasible start: phase 1
    np.testing.assert_allclose(sol.x, [1.0, 1.0], atol=1e-14)
    # With room inside the box, the second level is met on the first's optimal line.
    p2 = PrioritisedProblem(
        p.lb,
        p.ub,
        p.C,
        p.cl,
        p.cu,
        (
            Level.equality("a", np.array([[1.0, 1.0]]), np.array([1.0])),
            Level.equality("b", np.array([[1.0, -1.0]]), np.array([0.5])),
        ),
    )
    np.testing.assert_allclose(solve_native(p2).x, [0.75, 0.25], atol=1e-14)


def test_contradictory_rows_are_named() -> None:
    p = PrioritisedProblem(
        lb=np.array([0.0, -np.inf]),
        ub=np.array([1.0, np.inf]),
        C=np.array([[1.0, 0.0]]),
        cl=np.array([2.0]),
        cu=np.array([3.0]),
        levels=(Level.equality("a", np.array([[0.0, 1.0]]), np.array([0.0])),),
        row_names=("row", "x", "y"),
    )
    with pytest.raises(InfeasibleError, match=r"row off by"):
        solve_native(p)


def test_the_interpreted_build_gives_the_compiled_numbers() -> None:
    """Without numba (the extra 'fast') the same kernels run in the interpreter."""
    robot = DualArm.paper()
    thr = Thrusters.planar(300.0, 60.0, cost=1e2)
    res = allocate(
        robot, EXAMPLE_Q, EXAMPLE_F_E, EXAMPLE_W_D, "qp", limits=Limits(20.0), thrusters=thr
    )
    code = (
        "import sys, json; sys.modules['numba'] = None\n"
        "import numpy as np\n"
        "from dualarm_alloc import DualArm, Limits, Thrusters, allocate\n"
        "from dualarm_alloc._fast import jit as _jit\n"
        f"r = allocate(DualArm.paper(), {EXAMPLE_Q.tolist()}, {EXAMPLE_F_E.tolist()},"
        f" {EXAMPLE_W_D.tolist()}, 'qp', limits=Limits(20.0),"
        " thrusters=Thrusters.planar(300.0, 60.0, cost=1e2))\n"
        "print(json.dumps([_jit.COMPILED, r.solver, r.tau.tolist(), r.u.tolist()]))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    ).stdout
    compiled, solver, tau, u = json.loads(out)
    assert compiled is False and solver == res.solver == "native"
    np.testing.assert_allclose(tau, res.tau, rtol=0, atol=1e-12)
    np.testing.assert_allclose(u, res.u, rtol=0, atol=1e-12)


def _row_scale(C: np.ndarray, x: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Per row, what rounding scales with: ``|C_j| max(1, |x|_inf) + |C_j x|``.

    The solver's contract is a distance to each row's hyperplane within 1e-11 of
    ``max(1, |x|_inf, |bound| / |C_j|)``; tests allow 1e-9 of this scale.
    """
    return np.linalg.norm(C, axis=1) * max(1.0, float(np.abs(x).max())) + np.abs(v)


def _kkt_gap(
    A: np.ndarray, b: np.ndarray, C: np.ndarray, lo: np.ndarray, hi: np.ndarray, x: np.ndarray
) -> float:
    """How far ``x`` is from a KKT point of ``min |A x - b|^2`` over ``lo <= C x <= hi``.

    The multipliers come from scipy's NNLS on the rows active at ``x`` (each
    side's outward normal), independently of the solver under test.
    """
    from scipy.optimize import nnls

    v = C @ x
    tol = 1e-9 * _row_scale(C, x, v)
    normals = [C[j] for j in np.flatnonzero(np.abs(v - hi) <= tol)]
    normals += [-C[j] for j in np.flatnonzero(np.abs(v - lo) <= tol)]
    g = A.T @ (A @ x - b)  # the gradient (halved); -g = sum lam_j n_j, lam >= 0
    if not normals:
        return float(np.linalg.norm(g))
    _, gap = nnls(np.array(normals).T, -g)
    return float(gap)


def test_the_dual_method_meets_kkt_and_a_second_solver() -> None:
    """``solve_dual`` on random strictly convex problems: feasible, KKT (scipy's NNLS), and
    the same optimum as scipy's ``lsq_linear`` where the rows are a box."""
    from scipy.optimize import lsq_linear

    from dualarm_alloc._fast.codes import OPTIMAL
    from dualarm_alloc._fast.dual import solve_dual

    rng = np.random.default_rng(11)
    bound_rows = 0
    for trial in range(300):
        n = int(rng.integers(1, 7))
        A = rng.normal(size=(n + int(rng.integers(0, 5)), n))
        b = rng.normal(size=A.shape[0]) * 5.0
        if trial % 2:  # a box: the second solver is lsq_linear
            C = np.eye(n)
            lo = -rng.uniform(0.0, 1.0, n)
            hi = rng.uniform(0.0, 1.0, n)
        else:  # general rows around a feasible point
            C = rng.normal(size=(int(rng.integers(1, 12)), n))
            x_in = rng.normal(size=n)
            lo = C @ x_in - rng.uniform(0.0, 1.0, C.shape[0])
            hi = C @ x_in + rng.uniform(0.0, 1.0, C.shape[0])
            lo[rng.random(C.shape[0]) < 0.3] = -np.inf
        status, x, active = solve_dual(A, b, C, lo, hi, 200)
        assert status == OPTIMAL
        v = C @ x
        assert np.all(v >= lo - 1e-9 * _row_scale(C, x, v))
        assert np.all(v <= hi + 1e-9 * _row_scale(C, x, v))
        assert _kkt_gap(A, b, C, lo, hi, x) <= 1e-8 * max(1.0, np.linalg.norm(A.T @ b))
        bound_rows += active
        if trial % 2:
            ref = lsq_linear(A, b, bounds=(lo, hi), tol=1e-14, method="bvls").x
            np.testing.assert_allclose(x, ref, atol=1e-9)
    assert bound_rows > 100  # the rows did bind


def test_the_dual_method_reports_contradiction_and_rank_deficiency() -> None:
    from dualarm_alloc._fast.codes import INFEASIBLE, NUMERICAL
    from dualarm_alloc._fast.dual import solve_dual

    A, b = np.eye(2), np.zeros(2)
    # x1 >= 1 and x1 + x2 <= 0 and x2 >= 0: no point.
    C = np.array([[1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    lo = np.array([1.0, -np.inf, 0.0])
    hi = np.array([np.inf, 0.0, np.inf])
    assert solve_dual(A, b, C, lo, hi, 50)[0] == INFEASIBLE
    # A zero row whose bounds exclude 0.
    Z = np.zeros((1, 2))
    assert solve_dual(A, b, Z, np.array([1.0]), np.array([2.0]), 50)[0] == INFEASIBLE
    assert solve_dual(A, b, Z, np.array([-1.0]), np.array([2.0]), 50)[0] == 0
    # A semidefinite objective is not this method's: NUMERICAL, for the caller to route.
    assert solve_dual(np.array([[1.0, 1.0]]), np.ones(1), C, lo, hi, 50)[0] == NUMERICAL


def _primal_cascade(T, t0, E, e, Bu, f_e, w_d, tau_lo, tau_hi, u_lo, u_hi):
    """The three default-order levels over ``x = (w_e, s_r, u)`` by the primal kernels alone."""
    from dualarm_alloc._fast.primal import solve_packed

    N = T.shape[1]
    d, m = f_e.shape[0], N - 2 * f_e.shape[0]
    C = np.vstack((T, np.hstack((np.zeros((m, 2 * d)), np.eye(m)))))
    lo = np.concatenate((tau_lo - t0, u_lo))
    hi = np.concatenate((tau_hi - t0, u_hi))
    A = np.vstack((np.eye(2 * d, N), E))
    b = np.concatenate((f_e, np.zeros(d), e))
    breaks = np.array([0, d, 2 * d, A.shape[0]])
    u0 = np.clip(0.0, u_lo, u_hi)
    x0 = np.concatenate((np.zeros(d), -w_d - Bu @ u0, u0))
    status, x, *_ = solve_packed(C, lo, hi, A, b, breaks, x0, 500)
    return status, x


def test_met_priorities_shortcut_agrees_with_the_whole_cascade() -> None:
    """Where the task and compensation can be met exactly, ``solve_loop`` solves the effort
    over the thrust alone (the dual method); the primal cascade over all of ``(w_e, s_r, u)``
    must find the same optimum, and where they cannot be met the shortcut must say so."""
    from conftest import random_configs, robot_33
    from dualarm_alloc._fast import loop_statics as L

    robot = robot_33()
    thr = Thrusters.planar(300.0, 60.0, cost=1e2)
    rng = np.random.default_rng(5)
    met = unmet = 0
    for q in random_configs(robot, 60, seed=9):
        kin = robot.kinematics(q)
        f_e = rng.normal(size=3) * 40.0
        w_d = rng.normal(size=3) * 120.0
        lim = np.full(6, rng.uniform(5.0, 60.0))
        Bu, LwT = thr.matrix(kin), np.eye(6)
        T, t0, E, e = L.loop_matrices(kin._JeT, kin._JBT, Bu, w_d, LwT, thr._cost_LT, NO_MOTION)
        box = (-lim, lim, thr.u_min, thr.u_max)
        s1, x1, _ = L._attained(T, t0, E, e, f_e, *box, 200)
        s2, x2 = _primal_cascade(T, t0, E, e, Bu, f_e, w_d, *box)
        assert s2 == 0
        attainable = np.allclose(x2[:3], f_e, atol=1e-8) and np.allclose(x2[3:6], 0, atol=1e-8)
        if s1 == 0:
            met += 1
            assert attainable
            effort = [np.sum((E @ x - e) ** 2) for x in (x1, x2)]
            assert effort[0] <= effort[1] * (1 + 1e-9) + 1e-12
            np.testing.assert_allclose(T @ x1, T @ x2, atol=1e-7 * max(1.0, lim[0]))
        else:
            unmet += 1
            assert not attainable
    assert met > 10 and unmet > 10


def test_the_cascade_takes_the_effort_by_the_dual_method_exactly() -> None:
    """Where the priorities cannot both be met, ``_cascade`` solves the task and compensation by
    the primal kernels and the effort over the thrust by the dual method: the same optimum as
    the primal kernels on all three levels."""
    from conftest import random_configs, robot_33
    from dualarm_alloc._fast import loop_statics as L

    robot = robot_33()
    thr = Thrusters.planar(300.0, 60.0, cost=1e2)
    rng = np.random.default_rng(8)
    checked = 0
    for q in random_configs(robot, 60, seed=4):
        kin = robot.kinematics(q)
        f_e, w_d = rng.normal(size=3) * 60.0, rng.normal(size=3) * 150.0
        lim = np.full(6, rng.uniform(5.0, 40.0))
        Bu = thr.matrix(kin)
        T, t0, E, e = L.loop_matrices(
            kin._JeT, kin._JBT, Bu, w_d, np.eye(6), thr._cost_LT, NO_MOTION
        )
        box = (-lim, lim, thr.u_min, thr.u_max)
        if L._attained(T, t0, E, e, f_e, *box, 200)[0] == 0:
            continue
        s1, x1, _ = L._cascade(T, t0, E, e, Bu, f_e, w_d, *box, 200)
        s2, x2 = _primal_cascade(T, t0, E, e, Bu, f_e, w_d, *box)
        assert s1 == s2 == 0
        scale = max(1.0, float(np.abs(x2).max()))
        np.testing.assert_allclose(x1[:6], x2[:6], atol=1e-9 * scale)  # the two levels
        effort = [np.sum((E @ x - e) ** 2) for x in (x1, x2)]
        assert abs(effort[0] - effort[1]) <= 1e-9 * max(1.0, effort[1])
        np.testing.assert_allclose(T @ x1, T @ x2, atol=1e-7 * max(1.0, lim[0]))
        checked += 1
    assert checked > 20


@pytest.mark.parametrize("family", ["duplicated", "equalities", "degenerate", "one-sided"])
def test_the_dual_method_on_hard_rows(family: str) -> None:
    """Badly scaled rows (norms 1e-3 to 1e3), duplicated and parallel rows, equalities,
    degenerate vertices (every row through one point) and one-sided rows: a feasible problem is
    always solved, to a feasible KKT point (scipy's NNLS gives the multipliers)."""
    from dualarm_alloc._fast.codes import OPTIMAL
    from dualarm_alloc._fast.dual import solve_dual

    rng = np.random.default_rng(
        ["duplicated", "equalities", "degenerate", "one-sided"].index(family)
    )
    for _ in range(1500):
        n = int(rng.integers(1, 7))
        A = rng.normal(size=(n + int(rng.integers(0, 4)), n)) * 10 ** rng.uniform(-3, 3)
        b = rng.normal(size=A.shape[0]) * 10 ** rng.uniform(-2, 3)
        p = int(rng.integers(2, 14))
        C = rng.normal(size=(p, n)) * 10 ** rng.uniform(-3, 3, (p, 1))
        if family == "duplicated":
            C[1] = C[0] * rng.choice([1.0, -2.0, 3.0])
        x_in = rng.normal(size=n) * 10 ** rng.uniform(-1, 2)
        v = C @ x_in
        lo = v - rng.uniform(0, 1, p) * 10 ** rng.uniform(-3, 1)
        hi = v + rng.uniform(0, 1, p) * 10 ** rng.uniform(-3, 1)
        if family == "equalities":
            eq = rng.random(p) < 0.3
            lo[eq] = hi[eq] = v[eq]
        elif family == "degenerate":
            hi = v.copy()
        elif family == "one-sided":
            lo[rng.random(p) < 0.4] = -np.inf
            hi[rng.random(p) < 0.4] = np.inf
        status, x, _ = solve_dual(A, b, C, lo, hi, 500)
        assert status == OPTIMAL
        cv = C @ x
        assert np.max(np.maximum(lo - cv, cv - hi) / _row_scale(C, x, cv)) <= 1e-9
        assert _kkt_gap(A, b, C, lo, hi, x) <= 1e-7 * max(1.0, np.linalg.norm(A.T @ b))


def test_the_dual_method_finds_infeasibility_where_highs_does() -> None:
    """Random bands on more rows than variables: INFEASIBLE exactly where scipy's HiGHS finds
    no feasible point (a linear program, a second solver), OPTIMAL elsewhere."""
    from scipy.optimize import linprog

    from dualarm_alloc._fast.codes import INFEASIBLE, OPTIMAL
    from dualarm_alloc._fast.dual import solve_dual

    rng = np.random.default_rng(2)
    seen = set()
    for _ in range(600):
        n = int(rng.integers(1, 6))
        p = int(rng.integers(n + 1, 12))
        A, b = rng.normal(size=(n + 2, n)), rng.normal(size=n + 2)
        C = rng.normal(size=(p, n)) * 10 ** rng.uniform(-1, 1, (p, 1))
        mid = rng.normal(size=p) * 2
        lo, hi = mid - rng.uniform(0, 1, p), mid + rng.uniform(0, 1, p)
        status = solve_dual(A, b, C, lo, hi, 500)[0]
        lp = linprog(
            np.zeros(n),
            A_ub=np.vstack((C, -C)),
            b_ub=np.concatenate((hi, -lo)),
            bounds=[(None, None)] * n,
            method="highs",
        )
        assert status == (OPTIMAL if lp.status == 0 else INFEASIBLE)
        seen.add(status)
    assert seen == {OPTIMAL, INFEASIBLE}
