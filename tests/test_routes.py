"""The routing table: every route is reached, named in the result, and agrees with another.

Each case below is a problem of one route of :data:`~dualarm_alloc.allocators.routes.ROUTES`;
its result must name that route, and its torque must be what an independent
route (cvxpy + Clarabel's cascade, an interior-point method) finds for the same
problem. A route added to the table without a case here fails
:func:`test_every_route_has_a_case`.
"""

from __future__ import annotations

import re

import numpy as np
import pytest

from conftest import EXAMPLE_F_E, EXAMPLE_Q, EXAMPLE_W_D, random_configs, robot_45
from dualarm_alloc import (
    Allocator,
    DualArm,
    InputError,
    Limits,
    QPOptions,
    Thrusters,
    allocate,
    allocate_batch,
)
from dualarm_alloc._fast.codes import NO_MOTION
from dualarm_alloc.allocators import routes
from dualarm_alloc.allocators.backends.base import QP
from dualarm_alloc.allocators.backends.native_ import NativeBackend

R = DualArm.paper()
R45 = robot_45()
Q = np.array(EXAMPLE_Q)
THR = Thrusters.planar(300.0, 60.0, cost=1e2)
TIGHT = Limits(20.0)  # binds at the worked example
LOOSE = Limits(1e4)  # binds nowhere
SWAPPED = ("compensation", "task", "effort")

#: (route, robot, kinematics given, method, options): one problem of each route.
CASES = [
    ("closed-form", R, False, "exact", {}),
    ("closed-form", R45, True, "paper", {}),
    ("planar-3+3-box", R, False, "qp", {"limits": TIGHT}),
    ("planar-step-compiled", R, False, "qp", {"limits": TIGHT, "thrusters": THR}),
    ("loop-compiled", R, True, "qp", {"limits": TIGHT, "thrusters": THR}),
    ("unconstrained", R45, False, "qp", {"limits": LOOSE, "backend": "daqp"}),
    ("native-cascade", R, False, "qp", {"limits": TIGHT, "order": SWAPPED}),
    ("daqp-cascade", R45, False, "qp", {"limits": Limits(8.0), "backend": "daqp"}),
    ("daqp-weighted", R, False, "qp", {"limits": TIGHT, "priority": "weighted",
                                       "backend": "daqp"}),
]  # fmt: skip


Q45 = random_configs(R45, 1, seed=13)[0]


def _args(robot: DualArm, given_kin: bool) -> tuple:
    q = Q if robot is R else Q45
    return (robot.kinematics(q) if given_kin else q), EXAMPLE_F_E, EXAMPLE_W_D


@pytest.mark.parametrize(("route", "robot", "kin", "method", "options"), CASES,
                         ids=[f"{c[0]}-{i}" for i, c in enumerate(CASES)])  # fmt: skip
def test_each_route_answers_its_problem_and_says_so(route, robot, kin, method, options) -> None:
    pytest.importorskip("daqp")
    pytest.importorskip("cvxpy")
    res = allocate(robot, *_args(robot, kin), method, **options)
    assert res.route == route
    # The same problem by the independent cascade (cvxpy + Clarabel): the same torque.
    if method == "qp":
        ref_opts = {**options, "backend": "cvxpy", "skip_unconstrained": False}
        ref = allocate(robot, *_args(robot, kin), method, **ref_opts)
        assert ref.route in ("cvxpy-cascade", "cvxpy-weighted")
        np.testing.assert_allclose(res.tau, ref.tau, rtol=0, atol=1e-5)
        assert res.status == ref.status
    lo, hi = (options.get("limits") or LOOSE).bounds(robot.n_joints)
    assert np.all(res.tau >= lo) and np.all(res.tau <= hi)


def test_every_route_has_a_case() -> None:
    names = {r.name for r in routes.ROUTES}
    covered = {re.sub(r"^(daqp|cvxpy)-", "{backend}-", c[0]) for c in CASES}
    covered.add("fallback")  # test_reliability's broken backend
    assert names == covered


def test_route_names_are_unique_and_documented() -> None:
    import pathlib

    names = [r.name for r in routes.ROUTES]
    assert len(names) == len(set(names))
    root = pathlib.Path(__file__).resolve().parents[1]
    for doc in (routes.__doc__ or "", (root / "README.md").read_text(),
                (root / "docs" / "design.md").read_text()):  # fmt: skip
        for name in (n.replace("{backend}", "<backend>") for n in names):
            assert f"``{name}``" in doc or f"`{name}`" in doc, name
    for b in routes.BATCH_ROUTES:
        assert f"``{b.name}``" in (routes.__doc__ or ""), b.name


def test_a_route_that_gives_up_names_the_one_that_answered(monkeypatch) -> None:
    """The compiled loop solve gives up: the native cascade answers, and says from what."""
    import dualarm_alloc.allocators.cascade as cascade

    monkeypatch.setattr(cascade, "loop_solve", lambda *a, **k: None)
    kin = R.kinematics(Q)
    res = allocate(R, kin, EXAMPLE_F_E, EXAMPLE_W_D, "qp", limits=TIGHT, thrusters=THR)
    assert res.route == (
        "native-cascade (fallback from loop-compiled: "
        "the compiled loop solve could not prove an optimum)"
    )
    assert res.solver == "native"


@pytest.mark.parametrize(
    ("method", "options", "route"),
    [
        ("exact", {}, "batch-closed-form"),
        ("qp", {"limits": TIGHT}, "batch-planar-3+3-box"),
        ("qp", {"limits": TIGHT, "thrusters": THR}, "batch-rows"),
    ],
)
def test_batch_routes_are_named_and_agree_with_single_calls(method, options, route) -> None:
    rng = np.random.default_rng(2)
    qs = Q + rng.normal(0, 0.02, (6, 6))
    F = rng.uniform(-40, 40, (6, 3))
    D = rng.uniform(-100, 100, (6, 3))
    kins = [R.kinematics(q) for q in qs]
    res = allocate_batch(R, qs, F, D, method, **options)
    assert res.route == route
    for k in range(6):
        one = allocate(R, kins[k], F[k], D[k], method, **options)
        np.testing.assert_allclose(res.tau[k], one.tau, rtol=0, atol=1e-8)


def test_options_object_and_keywords_are_the_same_request() -> None:
    kw = {"limits": TIGHT, "thrusters": THR}
    a = allocate(R, Q, EXAMPLE_F_E, EXAMPLE_W_D, "qp", **kw)
    b = allocate(R, Q, EXAMPLE_F_E, EXAMPLE_W_D, "qp", options=QPOptions(**kw))
    c = Allocator(R, options=QPOptions(**kw))(Q, EXAMPLE_F_E, EXAMPLE_W_D)
    for other in (b, c):
        np.testing.assert_array_equal(a.tau, other.tau)
        assert a.route == other.route
    with pytest.raises(InputError, match="not both"):
        allocate(R, Q, EXAMPLE_F_E, EXAMPLE_W_D, "qp", options=QPOptions(**kw), limits=TIGHT)
    with pytest.raises(InputError, match="QPOptions"):
        allocate(R, Q, EXAMPLE_F_E, EXAMPLE_W_D, "qp", options={"limits": TIGHT})


def test_the_loop_step_is_offered_where_every_step_can_take_it() -> None:
    step = routes.loop_step(Allocator(R, limits=TIGHT).request)
    assert step is not None and step.route == "planar-step-compiled"
    assert routes.loop_step(Allocator(R, "paper").request).route == "closed-form"
    # A rate bound moves the box every step; another backend is not the kernel's.
    assert routes.loop_step(Allocator(R, limits=Limits(20.0, rate=2.0)).request) is None
    assert routes.loop_step(Allocator(R, limits=TIGHT, backend="daqp").request) is None
    assert routes.loop_step(Allocator(R, limits=TIGHT, priority="weighted").request) is None


def test_the_loop_step_gives_the_routing_tables_torque() -> None:
    """The compiled loop step (the planar step kernel) against the table's answer."""
    from dualarm_alloc._fast.planar_step import step_kernel

    rng = np.random.default_rng(4)
    for method, opts in (("exact", {}), ("paper", {}), ("qp", {"limits": TIGHT}),
                         ("qp", {"limits": TIGHT, "thrusters": THR})):  # fmt: skip
        al = Allocator(R, method, **opts)
        step = routes.loop_step(al.request)
        for _ in range(5):
            f, w = rng.uniform(-60, 60, 3), rng.uniform(-150, 150, 3)
            out = step_kernel(step.ipar, step.fpar, Q, f, w, step.method, False, NO_MOTION)
            assert out[0] == 0
            np.testing.assert_allclose(out[5:11], al(Q, f, w).tau, rtol=0, atol=1e-9)


# -- the multipliers of QPSolution -------------------------------------------


def test_native_multipliers_prove_the_answer() -> None:
    """Stationarity with qpsolvers' signs: grad f + C_eq^T y + C_ineq^T z + z_box = 0."""
    rng = np.random.default_rng(8)
    checked = 0
    for _ in range(20):
        n = 5
        Rm, r = rng.normal(size=(7, n)), rng.normal(size=7) * 3
        C = rng.normal(size=(3, n))
        cl = np.array([0.5, -1.0, -np.inf])
        cu = np.array([0.5, 1.0, 0.8])  # one equality, one band, one upper side
        lb, ub = -np.full(n, 0.7), np.full(n, 0.7)
        qp = QP(Rm, r, lb, ub, C, cl, cu)
        sol = NativeBackend().solve(qp)
        if sol.status.value != "optimal":
            continue
        x = sol.x
        assert sol.y is not None and sol.z is not None and sol.z_box is not None
        grad = Rm.T @ (Rm @ x - r)
        eq = cl == cu
        res = grad + C[eq].T @ sol.y + C[~eq].T @ sol.z + sol.z_box
        np.testing.assert_allclose(res, 0.0, atol=1e-8)
        # Signs: positive at an upper side, negative at a lower, zero where inactive.
        rows = C[~eq] @ x
        for zi, v, lo, hi in zip(sol.z, rows, cl[~eq], cu[~eq], strict=True):
            if zi > 1e-9:
                assert v == pytest.approx(hi, abs=1e-8)
            elif zi < -1e-9:
                assert v == pytest.approx(lo, abs=1e-8)
        for zi, v, lo, hi in zip(sol.z_box, x, lb, ub, strict=True):
            if zi > 1e-9:
                assert v == pytest.approx(hi, abs=1e-8)
            elif zi < -1e-9:
                assert v == pytest.approx(lo, abs=1e-8)
        checked += 1
    assert checked >= 10
