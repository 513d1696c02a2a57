"""The native strict-hierarchy solver: independent checks of its kernels and its two builds."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from conftest import EXAMPLE_F_E, EXAMPLE_Q, EXAMPLE_W_D
from dualarm_alloc import DualArm, InfeasibleError, Limits, Thrusters, allocate
from dualarm_alloc.allocators.hierarchy import Level, PrioritisedProblem
from dualarm_alloc.allocators.hierarchy.native import solve_native


def test_singular_values_match_numpy() -> None:
    from dualarm_alloc._svd import singular_values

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
        "from dualarm_alloc.allocators import _jit\n"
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
