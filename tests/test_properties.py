"""Property tests (hypothesis): invariants over random robots, configurations and limits.

Profiles: ``ci`` (the default, 2000 examples per property) and ``stress``
(50 000); choose with ``HYPOTHESIS_PROFILE=stress``. The number of cases tried
is printed at the end of the run.
"""

from __future__ import annotations

import os
from collections import Counter

import numpy as np
import pytest

hypothesis = pytest.importorskip("hypothesis")
daqp = pytest.importorskip("daqp")
from hypothesis import HealthCheck, assume, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from dualarm_alloc import (  # noqa: E402
    DualArm,
    InfeasibleError,
    Limits,
    SingularConfigurationError,
    Thrusters,
    allocate,
    move_wrench,
)
from dualarm_alloc.statics import free_body_audit  # noqa: E402

settings.register_profile(
    "ci",
    max_examples=2000,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
)
settings.register_profile(
    "stress",
    max_examples=50_000,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))

TRIED: Counter[str] = Counter()
#: Relative tolerance of the invariants (exact backends, well-conditioned cases).
TOL = 1e-7


@st.composite
def cases(draw, thrusters: bool = True, binding: bool = True):
    n_t, n_c = draw(st.integers(3, 6)), draw(st.integers(3, 6))
    f = draw(st.floats(0.5, 2.0))
    link = st.floats(0.1, 0.4)
    robot = DualArm(
        clamp_hand=f * draw(st.floats(0.05, 0.15)),
        clamp_links=[f * draw(link) for _ in range(n_c - 1)],
        platform=0.25,
        task_links=[f * draw(link) for _ in range(n_t - 1)],
        task_hand=f * draw(st.floats(0.05, 0.15)),
    )
    q = np.array([draw(st.floats(-np.pi, np.pi)) for _ in range(robot.n_joints)])
    try:
        kin = robot.kinematics(q)
        M = np.hstack((kin.J_e.T, -kin.J_B.T))
        cond = np.linalg.cond(M)
    except SingularConfigurationError:
        assume(False)
    assume(cond < 1e5 and np.linalg.cond(kin.G_v) < 1e5)
    f_e = np.array([draw(st.floats(-50, 50)) for _ in range(3)])
    w_d = np.array([draw(st.floats(-200, 200)) for _ in range(3)])
    tau_star = kin.J_e.T @ f_e - kin.J_B.T @ w_d
    scale = max(1.0, float(np.max(np.abs(tau_star))))
    if binding:
        tau_max = scale * np.array([draw(st.floats(0.05, 1.5)) for _ in range(robot.n_joints)])
    else:
        tau_max = np.full(robot.n_joints, 10 * scale + 1.0)
    thr = None
    if thrusters and draw(st.booleans()):
        cap = draw(st.floats(10.0, 300.0))
        thr = Thrusters.planar(cap, cap / 4, cost=draw(st.sampled_from([1e-2, 1.0, 1e2])))
    return robot, kin, f_e, w_d, Limits(tau_max=tau_max), thr


def reference_task_level(kin, f_e, w_d, lim, thr):
    """Level 1 in the natural variables (tau, w_e, s_r, u) with (S) as equality, raw DAQP."""
    n = kin.n
    m = 0 if thr is None else thr.m
    N = n + 6 + m
    Aeq = np.zeros((n, N))
    Aeq[:, :n] = np.eye(n)
    Aeq[:, n : n + 3] = -kin.J_e.T
    Aeq[:, n + 3 : n + 6] = kin.J_B.T
    lo, hi = lim.bounds(n)
    lb, ub = np.full(N, -1e30), np.full(N, 1e30)
    lb[:n], ub[:n] = lo, hi
    if m:
        Aeq[:, n + 6 :] = kin.J_B.T @ thr.B_u
        lb[n + 6 :], ub[n + 6 :] = thr.u_min, thr.u_max
    S = np.zeros((3, N))
    S[:, n : n + 3] = np.eye(3)
    H = S.T @ S + 1e-10 * np.eye(N)
    beq = -(kin.J_B.T @ w_d)
    sense = np.concatenate((np.zeros(N), np.full(n, 5))).astype(np.int32)
    x, _, flag, _ = daqp.solve(
        H, -(S.T @ f_e), Aeq, np.concatenate((ub, beq)), np.concatenate((lb, beq)), sense
    )
    assume(flag == 1)
    return float(np.linalg.norm(x[n : n + 3] - f_e))


@given(cases())
def test_limits_hold_and_nothing_is_nan(case) -> None:
    robot, kin, f_e, w_d, lim, thr = case
    TRIED["limits"] += 1
    # From q (a fresh array): the 3 + 3 default path walks the chain itself.
    res = allocate(robot, np.array(kin.q), f_e, w_d, method="qp", limits=lim, thrusters=thr)
    lo, hi = lim.bounds(kin.n)
    assert np.all(np.isfinite(res.tau)) and np.all(np.isfinite(res.audit.w_e))
    assert np.all(np.isfinite(res.s_r))
    assert np.all(res.tau <= hi + 1e-9) and np.all(res.tau >= lo - 1e-9)
    if thr is not None:
        assert np.all(res.u <= thr.u_max + 1e-9) and np.all(res.u >= thr.u_min - 1e-9)


@given(cases())
def test_task_level_is_never_above_the_reference(case) -> None:
    robot, kin, f_e, w_d, lim, thr = case
    TRIED["task level"] += 1
    res = allocate(robot, kin, f_e, w_d, method="qp", limits=lim, thrusters=thr)
    ref = reference_task_level(kin, f_e, w_d, lim, thr)
    assert res.levels[0].norm <= ref + 1e-6 * max(1.0, ref)


@given(cases())
def test_audit_balances_and_matches_the_free_body_solve(case) -> None:
    robot, kin, f_e, w_d, lim, thr = case
    TRIED["balance"] += 1
    res = allocate(robot, np.array(kin.q), f_e, w_d, method="qp", limits=lim, thrusters=thr)
    fb = free_body_audit(robot, kin.q, res.tau, w_d)
    scale = max(1.0, float(np.max(np.abs(fb.w_O))), float(np.max(np.abs(w_d))))
    np.testing.assert_allclose(res.audit.w_e, fb.w_e, atol=TOL * scale)
    np.testing.assert_allclose(res.audit.s, fb.s, atol=TOL * scale)
    o = np.zeros(2)
    a = res.audit
    lhs = a.w_O + move_wrench(a.w_e, kin.x_e[:2], o)
    np.testing.assert_allclose(lhs, move_wrench(w_d + a.s, kin.x_b[:2], o), atol=TOL * scale)


@given(cases(thrusters=False, binding=False))
def test_closed_forms_and_qp_agree_without_active_limits(case) -> None:
    robot, kin, f_e, w_d, lim, _ = case
    TRIED["no active limit"] += 1
    for statics, method in (("loop", "exact"), ("paper", "paper")):
        ref = allocate(robot, kin, f_e, w_d, method=method).tau
        res = allocate(
            robot,
            kin,
            f_e,
            w_d,
            method="qp",
            statics=statics,
            limits=lim,
            skip_unconstrained=False,
            backend="daqp",
        )
        np.testing.assert_allclose(res.tau, ref, atol=1e-6 * max(1.0, float(np.abs(ref).max())))


#: Examples of the properties checked against the cvxpy + Clarabel cascade (slow: a few ms each).
REF_EXAMPLES = 3000 if os.environ.get("HYPOTHESIS_PROFILE") == "stress" else 150
#: How much worse than the reference a level may be (relative): the reference is good to ~1e-8.
LEVEL_RTOL = 1e-8
SHAPES = [(3, 3), (4, 5), (3, 4), (5, 3), (4, 4)]


@st.composite
def general_cases(draw):
    """Thrusters (any layout), asymmetric boxes, rate bounds, 3 + 3, 4 + 5 and other arms."""
    n_t, n_c = draw(st.sampled_from(SHAPES))
    robot = DualArm(
        clamp_hand=0.1,
        clamp_links=[draw(st.floats(0.15, 0.35)) for _ in range(n_c - 1)],
        platform=0.25,
        task_links=[draw(st.floats(0.15, 0.35)) for _ in range(n_t - 1)],
        task_hand=0.1,
    )
    n = robot.n_joints
    q = np.array([draw(st.floats(-np.pi, np.pi)) for _ in range(n)])
    try:
        kin = robot.kinematics(q)
        cond = np.linalg.cond(np.hstack((kin.J_e.T, -kin.J_B.T)))
    except SingularConfigurationError:
        assume(False)
    assume(cond < 1e4 and np.linalg.cond(kin.G_v) < 1e4)
    f_e = np.array([draw(st.floats(-50, 50)) for _ in range(3)])
    w_d = np.array([draw(st.floats(-200, 200)) for _ in range(3)])
    scale = max(1.0, float(np.max(np.abs(kin.J_e.T @ f_e - kin.J_B.T @ w_d))))
    hi = scale * np.array([draw(st.floats(0.05, 1.2)) for _ in range(n)])
    lo = -scale * np.array([draw(st.floats(0.05, 1.2)) for _ in range(n)])  # asymmetric
    rate = prev = None
    if draw(st.booleans()):
        prev = lo + (hi - lo) * np.array([draw(st.floats(0.0, 1.0)) for _ in range(n)])
        rate = scale * draw(st.floats(0.05, 1.0))
    thr = None
    if draw(st.booleans()):
        m = draw(st.integers(3, 5))
        angles = [draw(st.floats(-np.pi, np.pi)) for _ in range(m)]
        arms = [draw(st.floats(-0.4, 0.4)) for _ in range(m)]
        B_u = np.array([[np.cos(a) for a in angles], [np.sin(a) for a in angles], arms])
        # Well conditioned, like the kinematics above: with a thrust direction worth 1e-8
        # of the others (found: B_u[1, 0] = 1.3e-8, condition 1e8), a compensation residual
        # that differs by 1e-13 moves the effort optimum by 1e-5, and no reference at 1e-8
        # can tell which effort is the lexicographic one.
        assume(np.linalg.cond(B_u) < 1e4)
        cap = draw(st.floats(10.0, 300.0))
        thr = Thrusters(B_u, -cap, cap, cost=draw(st.sampled_from([1e-2, 1.0, 1e2])))
    return robot, kin, f_e, w_d, Limits(tau_max=hi, tau_min=lo, rate=rate), prev, thr


@settings(max_examples=REF_EXAMPLES)
@given(general_cases())
def test_every_level_matches_the_reference_cascade(case) -> None:
    """The strict QP, level by level, against an independent cvxpy + Clarabel cascade."""
    pytest.importorskip("cvxpy")
    from reference import reference_loop

    robot, kin, f_e, w_d, lim, prev, thr = case
    TRIED["reference cascade"] += 1
    try:
        res = allocate(
            robot, np.array(kin.q), f_e, w_d, "qp", limits=lim, thrusters=thr, tau_prev=prev
        )
    except InfeasibleError:  # more joints than 6: the box can miss the torques (S) allows
        assume(False)
    lo, hi = lim.bounds(kin.n, prev)
    assert np.all(res.tau <= hi + 1e-9) and np.all(res.tau >= lo - 1e-9)
    if thr is not None:
        assert np.all(res.u <= thr.u_max + 1e-9) and np.all(res.u >= thr.u_min - 1e-9)
    try:
        ref, _ = reference_loop(kin, f_e, w_d, lo, hi, thrusters=thr, accurate=True)
    except Exception:  # the reference failed or is inaccurate (Clarabel); nothing to compare
        assume(False)
    # Lexicographic: a level better than the reference's (its solver leaves ~1e-8 of slack)
    # frees the levels below it; one worse by more than LEVEL_RTOL fails.
    for level in res.levels:
        want = ref[level.name]
        tol = LEVEL_RTOL * max(1.0, want)
        assert level.norm <= want + tol, (level.name, level.norm, want, res.solver)
        if level.norm < want - tol:
            break


def test_report_how_many_cases_were_tried() -> None:
    # Runs after the properties in file order; pytest -s (or -rA) shows the line.
    print(f"hypothesis profile {settings._current_profile}: tried {dict(TRIED)}")
    assert sum(TRIED.values()) > 0
