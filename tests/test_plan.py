"""The self-motion planner: its derivatives, constraints and gains, checked independently."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dualarm_alloc import DualArm, allocate
from dualarm_alloc.exceptions import InputError, LoopClosureError
from dualarm_alloc.plan import plan_motion
from dualarm_alloc.plan.planar import BRANCH_MARGIN, REACH_MARGIN, Bounds, _Problem, _window_bases
from dualarm_alloc.scenario import ScenarioConfig
from dualarm_alloc.scenario.run import disturbance_along, motion
from dualarm_alloc.scenario.task import ArcTask

CONFIG = ScenarioConfig(steps=21, seed=3)


def _problem(config: ScenarioConfig = CONFIG, dynamic: bool = False) -> _Problem:
    path = motion(config)
    current, _, _ = disturbance_along(config, path, config.seed, config.current_scale)
    return _Problem(path.robot, path.t, path.poses, path.f_e, current, config.drag, path.q,
                    Bounds(0.1, 0.05, 0.1, 0.05), dynamic=dynamic)  # fmt: skip


def _water(config: ScenarioConfig) -> np.ndarray:
    """The scenario's water velocity at its steps, ``speed (cos angle, sin angle)``."""
    c, _, _ = disturbance_along(config, motion(config), config.seed, config.current_scale)
    return c.speed[:, None] * np.column_stack((np.cos(c.angle), np.sin(c.angle)))


def _dynamic_torques(config: ScenarioConfig, q: np.ndarray, t: np.ndarray, f_e, w_d):
    """The dynamic exact torque along the knots ``q`` by allocate(), rates by np.gradient."""
    qd = np.gradient(q, t, axis=0)
    qdd = np.gradient(qd, t, axis=0)
    water = _water(config)
    robot = DualArm.paper()
    return np.array([allocate(robot, q[k], f_e[k], w_d[k], "exact", qd=qd[k], qdd=qdd[k],
                              water=water[k]).tau for k in range(len(t))])  # fmt: skip


def _banded_check(e, make, u, knot: int, joint: int, N: int, S: int = 1) -> tuple:
    """A dynamic problem's banded Jacobians of its load at ``u`` (its evaluation ``e``)
    against central differences along ``u``'s entry (knot, joint), each side re-closed on a
    fresh problem from ``make()``: the knot's own rows and its neighbours' (``dload_side``),
    under each of the ``S`` currents. Answers the differences (S N, n) and the tolerance."""
    h = 1e-5
    m = len(u) // N
    up, um = u.copy(), u.copy()
    up[knot * m + joint] += h
    um[knot * m + joint] -= h
    d = (make().evaluate(up)["load"] - make().evaluate(um)["load"]) / (2 * h)
    tol = {"rtol": 1e-5, "atol": 1e-5 * np.abs(d).max()}
    rows = [s * N + knot for s in range(S)]
    np.testing.assert_allclose(e["dload"][rows][:, :, joint], d[rows], **tol)
    for o, D in e["dload_side"].items():  # D[k] = d tau_k / d u_{k+o}
        if 0 <= knot - o < N:
            rows = [s * N + knot - o for s in range(S)]
            np.testing.assert_allclose(D[rows][:, :, joint], d[rows], **tol)
    return d, tol


def test_dynamic_jacobians_reach_two_knots_either_way() -> None:
    """With the robot in motion, a knot's torque moves with the knots two either way."""
    fast = ScenarioConfig(steps=21, seed=3, task=ArcTask(duration=3.0))
    P = _problem(fast, dynamic=True)
    rng = np.random.default_rng(4)
    u = P.u0() + rng.uniform(-0.05, 0.05, P.u0().size)
    e = P.evaluate(u)
    assert not e["bad"] and sorted(e["dload_side"]) == [-2, -1, 1, 2]
    # The load is the dynamic exact torque, by allocate() with np.gradient's rates.
    np.testing.assert_allclose(e["load"], _dynamic_torques(fast, e["Q"], P.t, P.f_e, e["w_d"]),
                               atol=1e-8)  # fmt: skip
    for knot, joint in ((0, 0), (7, 1), (20, 2)):
        d, tol = _banded_check(e, lambda: _problem(fast, dynamic=True), u, knot, joint, P.N)
        far = [k for k in range(P.N) if abs(k - knot) > 2]
        assert np.abs(d[far]).max() <= tol["atol"]
        near = [k for k in (knot - 2, knot + 2) if 0 <= k < P.N]
        assert np.abs(d[near]).max() > 100 * tol["atol"]  # the accelerations' reach


def test_a_receding_windows_dynamic_torques_take_its_seam() -> None:
    """A window in the middle of the task, under two currents: each knot's dynamic torque is
    allocate()'s with the rates of the realised knots before it and the window's own
    (np.gradient over them all), and its Jacobians, the seam's knot too, are the re-closed
    torques' central differences."""
    from dualarm_alloc.scenario.current import CurrentSeries

    fast = ScenarioConfig(steps=21, seed=3, task=ArcTask(duration=3.0))
    full = _problem(fast, dynamic=True)
    rng = np.random.default_rng(5)
    Q = full.evaluate(full.u0() + rng.uniform(-0.03, 0.03, full.u0().size))["Q"]
    path = motion(fast)
    real, _, _ = disturbance_along(fast, path, fast.seed, fast.current_scale)
    r, end = 6, 14
    w = slice(r, end + 1)
    currents = [CurrentSeries(path.t[w], real.speed[w], real.angle[w]),
                CurrentSeries(path.t[w], 1.2 * real.speed[w], real.angle[w] + 0.3)]  # fmt: skip
    robot = path.robot

    def window() -> _Problem:
        return _Problem(robot, path.t[w], path.poses[w], path.f_e[w], currents, fast.drag,
                        Q[w], Bounds(0.1, 0.05, 0.1, 0.05),
                        history=np.array([robot.kinematics(Q[r - 1]).x_b]), dynamic=True,
                        history_q=Q[r - 2 : r])  # fmt: skip

    P = window()
    u = P.u0() + rng.uniform(-0.02, 0.02, P.u0().size)
    e = P.evaluate(u)
    assert not e["bad"] and P.S == 2
    knots = np.vstack((Q[r - 2 : r], e["Q"]))
    t = path.t[r - 2 : end + 1]
    qd = np.gradient(knots, t, axis=0)
    qdd = np.gradient(qd, t, axis=0)
    for s, c in enumerate(currents):
        water = c.water()
        for k in range(P.N):
            tau = allocate(robot, e["Q"][k], P.f_e[k], e["w_d"][s * P.N + k], "exact",
                           qd=qd[k + 2], qdd=qdd[k + 2], water=water[k]).tau  # fmt: skip
            np.testing.assert_allclose(e["load"][s * P.N + k], tau, atol=1e-8)
    for knot, joint in ((0, 1), (4, 0), (8, 2)):
        _banded_check(e, window, u, knot, joint, P.N, P.S)


def test_a_receding_horizon_plans_the_robot_in_motion() -> None:
    """feedforward='dynamic' with a receding horizon: closed, within the vehicle's bounds, the
    start kept, and the realised value the dynamic exact torque's along the whole motion."""
    fast = ScenarioConfig(steps=21, seed=3, task=ArcTask(duration=5.0))
    p = plan_motion(fast, feedforward="dynamic", horizon=2.0, replan_every=1.0,
                    vehicle_speed=0.2, vehicle_accel=0.2)  # fmt: skip
    assert p.feedforward == "dynamic" and p.horizon == 2.0 and p.windows >= 4
    assert p.status in ("optimal", "improved", "worse")
    assert (p.status == "worse") == (p.value > p.baseline_value)
    np.testing.assert_array_equal(p.q[0], p.baseline_q[0])
    robot = DualArm.paper()
    x_b = np.array([robot.kinematics(q).x_b for q in p.q])
    for k, q in enumerate(p.q):
        assert np.abs(robot.loop_residual(q, p.poses[k])).max() <= 1e-9
    dt = p.t[1] - p.t[0]
    assert np.linalg.norm(np.diff(x_b[:, :2], axis=0), axis=1).max() <= 0.2 * dt * (1 + 1e-5)
    assert np.linalg.norm(np.diff(x_b[:, :2], 2, axis=0), axis=1).max() <= 0.2 * dt**2 * (1 + 1e-5)
    tau = _dynamic_torques(fast, p.q, p.t, p.f_e, p.w_d)
    np.testing.assert_allclose(p.tau, tau, atol=1e-8)
    assert p.value == pytest.approx(np.abs(tau).max())


def test_a_plan_with_the_dynamic_allocation_is_judged_by_it() -> None:
    """feedforward='dynamic': the plan's and the baseline's values are the dynamic exact
    torque's along them (allocate with qd, qdd, water), and the plan is no worse."""
    fast = ScenarioConfig(steps=21, seed=3, task=ArcTask(duration=5.0))
    p = plan_motion(fast, feedforward="dynamic", start="free", vehicle_speed=0.2,
                    vehicle_accel=0.2)  # fmt: skip
    assert p.feedforward == "dynamic" and p.status in ("optimal", "improved")
    tau = _dynamic_torques(fast, p.q, p.t, p.f_e, p.w_d)
    np.testing.assert_allclose(p.tau, tau, atol=1e-8)
    assert p.value == pytest.approx(np.abs(tau).max())
    base = _dynamic_torques(fast, p.baseline_q, p.t, p.f_e, p.baseline_w_d)
    assert p.baseline_value == pytest.approx(np.abs(base).max())
    assert p.value < p.baseline_value
    # The capability of the robot in motion: the QP's platform wrench left, in motion too.
    from dualarm_alloc import Limits
    from dualarm_alloc.batch import allocate_batch

    c = plan_motion(fast, objective="capability", limits=40.0, feedforward="dynamic",
                    max_iter=3, vehicle_speed=0.2, vehicle_accel=0.2)  # fmt: skip
    qd = np.gradient(c.baseline_q, c.t, axis=0)
    s = allocate_batch(DualArm.paper(), c.baseline_q, c.f_e, c.baseline_w_d, "qp",
                       limits=Limits(40.0), qd=qd, qdd=np.gradient(qd, c.t, axis=0),
                       water=_water(fast)).s  # fmt: skip
    assert c.baseline_value == pytest.approx(np.linalg.norm(s, axis=1).max(), abs=1e-9)


def test_jacobians_against_finite_differences_of_the_closed_loop() -> None:
    """d tau/du, B's pose along u and the reach: against central differences, re-closing."""
    P = _problem()
    rng = np.random.default_rng(0)
    u = P.u0() + rng.uniform(-0.05, 0.05, P.u0().size)
    e = P.evaluate(u)
    assert not e["bad"]
    h = 1e-5
    for knot, joint in ((0, 0), (7, 1), (20, 2)):
        i = knot * P.m + joint
        up, um = u.copy(), u.copy()
        up[i] += h
        um[i] -= h
        fresh = _problem()  # a second problem: its closures start from scratch
        ep, em = fresh.evaluate(up), fresh.evaluate(um)
        dtau = (ep["load"][knot] - em["load"][knot]) / (2 * h)
        np.testing.assert_allclose(e["dload"][knot][:, joint], dtau, rtol=1e-5, atol=1e-5)
        dxb = (ep["x_b"][knot] - em["x_b"][knot]) / (2 * h)
        np.testing.assert_allclose(e["JB"][knot][:, joint], dxb, rtol=1e-6, atol=1e-8)
        J = P.reach(u)[1]
        gp, gm = fresh.reach(up)[0], fresh.reach(um)[0]
        np.testing.assert_allclose(J[:, i], (gp - gm) / (2 * h), rtol=1e-5, atol=1e-7)
    # The vehicle's rows: against differences of the rows themselves.
    J = P.vehicle(e)[1]
    i = 5 * P.m + 1
    up, um = u.copy(), u.copy()
    up[i] += h
    um[i] -= h
    fresh = _problem()
    gp, gm = fresh.vehicle(fresh.evaluate(up))[0], fresh.vehicle(fresh.evaluate(um))[0]
    np.testing.assert_allclose(J[:, i], (gp - gm) / (2 * h), rtol=1e-4, atol=1e-6)


def _check_plan(p, config: ScenarioConfig, bounds: tuple[float, float, float, float]) -> None:
    """The plan's claims recomputed from the robot, the drag model and allocate()."""
    robot = DualArm.paper()
    dt = p.t[1] - p.t[0]
    path = motion(config)
    current, _, _ = disturbance_along(config, path, config.seed, config.current_scale)
    x_b = np.empty((len(p.t), 3))
    for k, q in enumerate(p.q):
        kin = robot.kinematics(q)
        turn = kin.x_e - p.poses[k]
        turn[2] = np.angle(np.exp(1j * turn[2]))
        assert np.abs(turn).max() <= 1e-9  # the loop is closed at every knot
        x_b[k] = kin.x_b
        w_d = config.drag.wrench_at_b(robot.vehicle, kin.x_b, current.speed[k], current.angle[k])
        np.testing.assert_allclose(p.w_d[k], w_d, atol=1e-9)
        tau = allocate(robot, q, p.f_e[k], w_d, "exact").tau
        np.testing.assert_allclose(p.tau[k], tau, atol=1e-8)
        d, lo, hi = robot.reach(q, p.poses[k])
        assert min(d - lo, hi - d) / (hi - lo) >= REACH_MARGIN - 1e-6
    for elbow in (1, 4):  # the arms keep their branch, and no knot jumps
        assert (np.sign(np.sin(p.baseline_q[:, elbow])) * np.sin(p.q[:, elbow])).min() > 0
    assert np.abs(np.diff(p.q, axis=0)).max() <= 1.0
    v, a, w, wa = bounds
    slack = 1 + 1e-5
    assert np.linalg.norm(np.diff(x_b[:, :2], axis=0), axis=1).max() <= v * dt * slack
    assert np.linalg.norm(np.diff(x_b[:, :2], 2, axis=0), axis=1).max() <= a * dt**2 * slack
    assert np.abs(np.diff(x_b[:, 2])).max() <= w * dt * slack
    assert np.abs(np.diff(x_b[:, 2], 2)).max() <= wa * dt**2 * slack
    assert p.value == pytest.approx(np.abs(p.tau).max() if p.objective == "peak_torque"
                                    else (p.tau**2).sum() * dt)  # fmt: skip
    assert p.baseline_value == pytest.approx(
        np.abs(p.baseline_tau).max() if p.objective == "peak_torque"
        else (p.baseline_tau**2).sum() * dt
    )  # fmt: skip


def test_peak_torque_plan_free_start() -> None:
    p = plan_motion(CONFIG, start="free")
    _check_plan(p, CONFIG, (0.1, 0.05, 0.1, 0.05))
    assert p.status in ("optimal", "improved")
    assert p.value <= p.baseline_value
    assert p.improvement >= 0.2  # the self-motion is worth a fifth of the peak at least
    assert p.iterations - 1 <= len(p.history) <= p.iterations
    assert p.history[-1] == pytest.approx(p.value, rel=1e-6)


def test_effort_plan_fixed_start() -> None:
    p = plan_motion(CONFIG, objective="effort", vehicle_speed=0.05, vehicle_accel=0.02)
    _check_plan(p, CONFIG, (0.05, 0.02, 0.1, 0.05))
    np.testing.assert_array_equal(p.q[0], p.baseline_q[0])  # the start is kept
    assert p.value < p.baseline_value


def test_capability_plan_is_judged_by_the_qp() -> None:
    from dualarm_alloc import Limits
    from dualarm_alloc.batch import allocate_batch

    p = plan_motion(CONFIG, objective="capability", limits=40.0, start="free")
    robot = DualArm.paper()
    for q, pose in zip(p.q, p.poses, strict=True):
        assert np.abs(robot.kinematics(q).x_e[:2] - pose[:2]).max() <= 1e-9
    left = allocate_batch(DualArm.paper(), p.q, p.f_e, p.w_d, "qp", limits=Limits(40.0)).s
    base = allocate_batch(DualArm.paper(), p.baseline_q, p.f_e, p.baseline_w_d, "qp",
                          limits=Limits(40.0)).s  # fmt: skip
    assert p.value == pytest.approx(np.linalg.norm(left, axis=1).max(), abs=1e-9)
    assert p.baseline_value == pytest.approx(np.linalg.norm(base, axis=1).max(), abs=1e-9)
    assert p.baseline_value > 1.0 and p.value <= 1e-6  # the plan compensates at every knot
    # The 3 + 3 robot: the QP leaves nothing where the exact torque is within the limit.
    assert np.abs(p.tau).max() <= 40.0 + 1e-6


def test_plan_refuses() -> None:
    with pytest.raises(InputError, match="limits"):
        plan_motion(CONFIG, objective="capability")
    with pytest.raises(InputError, match="limits"):
        plan_motion(CONFIG, limits=40.0)
    with pytest.raises(InputError, match="objective"):
        plan_motion(CONFIG, objective="cheapest")
    with pytest.raises(InputError, match="start"):
        plan_motion(CONFIG, start="anywhere")
    with pytest.raises(InputError, match="vehicle_speed"):
        plan_motion(CONFIG, vehicle_speed=0.0)
    with pytest.raises(InputError, match="controls"):
        plan_motion(CONFIG, controls=2)
    with pytest.raises(InputError, match="config"):
        plan_motion("paper")


def test_plan_cli(tmp_path, capsys) -> None:
    from dualarm_alloc.cli import main

    out = tmp_path / "plan"
    assert main(["plan", "--steps", "21", "--seed", "3", "--out", str(out)]) == 0
    text = (out / "plan.csv").read_text().splitlines()
    assert len(text) == 1 + 2 * 21 and text[1].split(",")[1] == "planned"
    assert {p.name for p in out.glob("*.png")} == {"plan_path.png", "plan_torque.png",
                                                    "plan_convergence.png"}  # fmt: skip
    assert "lower" in (out / "report.md").read_text()
    capsys.readouterr()
    assert main(["plan", "--objective", "capability", "--out", str(tmp_path / "x")]) == 2
    assert "--tau-max" in capsys.readouterr().err


def test_the_batched_closure_and_reach_match_the_scalar_ones() -> None:
    """close_loop_batch against close_loop row by row; reach_rows against DualArm.reach."""
    from dualarm_alloc.batch import close_loop_batch
    from dualarm_alloc.exceptions import UnreachablePoseError
    from dualarm_alloc.kinematics import reach_rows

    path = motion(CONFIG)
    robot = path.robot
    rng = np.random.default_rng(4)
    Q0 = path.q + rng.uniform(-0.05, 0.05, path.q.shape)
    Q = close_loop_batch(robot, Q0, path.poses)
    for k in range(len(Q)):
        np.testing.assert_allclose(Q[k], robot.close_loop(Q0[k], path.poses[k]), atol=1e-12)
        assert np.abs(robot.loop_residual(Q[k], path.poses[k])).max() <= 1e-12
    d, lo, hi = reach_rows(robot.chain, Q0, path.poses)
    for k in range(len(Q)):
        np.testing.assert_allclose((d[k], lo[k], hi[k]), robot.reach(Q0[k], path.poses[k]))
    far = path.poses.copy()
    far[7, :2] += 5.0  # one pose out of reach: its own error, not a wrong row
    with pytest.raises(UnreachablePoseError):
        close_loop_batch(robot, Q0, far)


def test_the_forecast_is_the_gauss_markov_conditional_mean() -> None:
    """GaussMarkov.forecast against the mean of many sampled paths from the same state."""
    from dualarm_alloc.scenario.current import GaussMarkov

    g = GaussMarkov(1.0, 0.3, 0.5, -1e3, 1e3)  # no saturation: the forecast is exact
    rng = np.random.default_rng(0)
    paths = np.array([g.sample(31, 0.1, rng, start=2.0) for _ in range(4000)])
    lag = np.arange(31) * 0.1
    np.testing.assert_allclose(paths.mean(axis=0), g.forecast(2.0, lag), atol=0.02)
    assert g.forecast(2.0, [0.0])[0] == 2.0
    with pytest.raises(InputError, match="lag"):
        g.forecast(2.0, [-1.0])


def test_a_plan_on_fewer_knots_is_closed_at_every_step() -> None:
    config = ScenarioConfig(steps=41, seed=3)
    p = plan_motion(config, knots=21)
    robot = DualArm.paper()
    assert p.q.shape == (41, 6) and p.knot_q is not None and p.knot_q.shape == (21, 6)
    np.testing.assert_allclose(p.q[::2], p.knot_q, atol=1e-9)  # the knots come back
    for q, pose in zip(p.q, p.poses, strict=True):
        assert np.abs(robot.loop_residual(q, pose)).max() <= 1e-9
    # The value is the steps', recomputed by allocate() under the same current.
    path = motion(config)
    current, _, scale = disturbance_along(config, path, config.seed, None)
    assert p.current_scale == pytest.approx(scale)
    peak = max(np.abs(allocate(robot, q, p.f_e[k], config.drag.wrench_at_b(
        robot.vehicle, robot.kinematics(q).x_b, current.speed[k], current.angle[k]),
        "exact").tau).max() for k, q in enumerate(p.q))  # fmt: skip
    assert p.value == pytest.approx(peak, rel=1e-9)
    assert p.value < p.baseline_value


def test_the_receding_horizon_keeps_every_bound_across_its_seams() -> None:
    """Replanned every 1 s on a 4 s forecast: closed, bounded (seams too), never worse."""
    config = ScenarioConfig(steps=21, seed=2)
    p = plan_motion(config, horizon=4.0, replan_every=1.0)
    _check_plan(p, config, (0.1, 0.05, 0.1, 0.05))  # realised under the real current
    assert p.windows >= 8 and p.horizon == 4.0
    assert p.status in ("optimal", "improved") and p.value < p.baseline_value
    np.testing.assert_array_equal(p.q[0], p.baseline_q[0])  # the start is kept


def test_a_looser_joint_bound_keeps_every_elbow_on_its_branch() -> None:
    """With the joints let 2 rad from the minimum change, each arm's elbow stays on its side
    of straight and no knot jumps (seed 6 had flipped both elbows, the dependent sub-chain's
    Newton landing on its other branch, joints leaping 69 rad between knots)."""
    config = ScenarioConfig(steps=21, seed=6)
    p = plan_motion(config, start="free", max_joint_change=2.0)
    robot = DualArm.paper()
    assert p.status in ("optimal", "improved") and p.value < p.baseline_value
    for k, q in enumerate(p.q):
        assert np.abs(robot.loop_residual(q, p.poses[k])).max() <= 1e-9
    for elbow in (1, 4):  # each arm's middle joint
        side = np.sign(np.sin(p.baseline_q[:, elbow]))
        least = math.sin(BRANCH_MARGIN) if elbow == 1 else 0.0  # independent: the margin
        assert (side * np.sin(p.q[:, elbow])).min() >= least - 1e-9
    assert np.abs(np.diff(p.q, axis=0)).max() <= 0.5  # 0.5 rad in 0.5 s at most


def test_a_window_continues_the_last_plan_with_its_offset_held() -> None:
    """Beyond a plan's end its offset from the minimum change is held: closed, and B's path
    as smooth across the seam as the minimum change's (its second differences)."""
    config = ScenarioConfig(steps=41, seed=3)
    path = motion(config)
    robot, ind = path.robot, list(path.robot.independent)
    offset = np.array([0.05, -0.04, 0.03])  # a plan ending at rest with this offset
    last, end = 20, 40
    q_last = path.q[last].copy()
    q_last[ind] += offset
    q_last = robot.close_loop(q_last, path.poses[last])
    # a plan whose last knot is ``last``: the window from there, its offset held beyond
    more = next(_window_bases(robot, path.q, q_last, (last, q_last[None]), last, end,
                              path.poses))[1:]  # fmt: skip
    assert more is not None and more.shape == (end - last, 6)
    np.testing.assert_allclose(more[:, ind] - path.q[last + 1 :, ind], np.tile(offset, (20, 1)),
                               atol=1e-12)  # fmt: skip
    for k, q in enumerate(more, start=last + 1):
        assert np.abs(robot.loop_residual(q, path.poses[k])).max() <= 1e-9
    # B by the forward kinematics, from a history of the held offset before the seam too
    before = [robot.close_loop(path.q[k] + q_last - path.q[last], path.poses[k])
              for k in range(last - 3, last)]  # fmt: skip
    qs = np.vstack((*before, q_last, more[:4]))
    xb = np.array([robot.kinematics(q).x_b for q in qs])
    xb0 = np.array([robot.kinematics(q).x_b for q in path.q[last - 3 : last + 5]])
    acc, acc0 = np.diff(xb[:, :2], 2, axis=0), np.diff(xb0[:, :2], 2, axis=0)
    assert np.abs(acc - acc0).max() <= 0.2 * np.abs(acc0).max() + 1e-6


def test_a_receding_motion_is_judged_by_its_own_closure() -> None:
    """Seed 6's windows take the clamping arm where a Newton from the minimum change lands on
    the other branch: the realised motion is judged closed from itself (it was reported as
    "baseline" and thrown away, though it closes, keeps every bound and needs less)."""
    config = ScenarioConfig(steps=21, seed=6)
    p = plan_motion(config, horizon=2.0, replan_every=1.0)
    assert p.knot_q is not None
    with pytest.raises(LoopClosureError):  # what the judge did: close from the minimum change
        _problem(config).closed(p.knot_q[:, list(p.robot.independent)].ravel())
    _check_plan(p, config, (0.1, 0.05, 0.1, 0.05))  # closed, bounded, its value recomputed
    assert p.status in ("optimal", "improved") and p.value < p.baseline_value


def test_a_receding_horizon_that_realises_worse_says_so() -> None:
    """Without hindsight there is no falling back: a receding horizon whose forecasts missed
    (seed 3's current turns within a window) returns what it realised, status "worse"."""
    config = ScenarioConfig(steps=21, seed=3)
    p = plan_motion(config, horizon=2.0, replan_every=1.0)
    _check_plan(p, config, (0.1, 0.05, 0.1, 0.05))  # its value is the realised peak
    assert p.status == "worse" and p.value > p.baseline_value
    assert "forecasts missed" in p.message
    assert p.against_baseline == f"{100 * (p.value / p.baseline_value - 1):.1f} % higher"
    assert not np.array_equal(p.q, p.baseline_q)


def test_bad_plans_are_refused_and_an_impossible_one_says_so() -> None:
    for kw, field in (({"horizon": 0.0}, "horizon"), ({"horizon": 2.0, "replan_every": 3.0},
                      "replan_every"), ({"replan_every": 1.0}, "replan_every"),
                      ({"knots": 22}, "knots"), ({"knots": 3}, "knots")):  # fmt: skip
        with pytest.raises(InputError, match=field):
            plan_motion(CONFIG, **kw)
    with pytest.raises(InputError, match="park_vehicle"):
        plan_motion(ScenarioConfig(steps=21, park_vehicle=True))
    p = plan_motion(CONFIG, vehicle_speed=1e-4, max_iter=15)  # the arc drags B faster
    assert p.status == "infeasible" and "cannot be followed" in p.message
    np.testing.assert_array_equal(p.q, p.baseline_q)


def test_the_scenario_runs_the_planned_motion() -> None:
    from dualarm_alloc.scenario.run import run_scenario

    p = plan_motion(CONFIG)
    res = run_scenario(CONFIG, path=p.as_motion())
    base = run_scenario(CONFIG)
    assert res.motion == "planned" and base.motion == "min_change"
    assert res.current_scale == pytest.approx(base.current_scale)  # the same current
    np.testing.assert_allclose(res.q, p.q, atol=1e-12)
    assert res.column("exact", "tau_max_abs").max() == pytest.approx(p.value, rel=1e-9)
    assert res.column("exact", "tau_max_abs").max() < base.column("exact", "tau_max_abs").max()
    with pytest.raises(InputError, match="path"):
        run_scenario(ScenarioConfig(steps=11), path=p.as_motion())  # another step count


def test_reproduce_motion_planned(tmp_path, capsys) -> None:
    from dualarm_alloc.cli import main

    out = tmp_path / "r"
    args = ["reproduce", "--steps", "21", "--seeds", "0", "--no-sweep", "--no-figures",
            "--motion", "planned", "--out", str(out)]  # fmt: skip
    assert main(args) == 0
    assert "planned the motion" in capsys.readouterr().out
    assert "planned for the least peak torque" in (out / "report.md").read_text()
    assert main(["reproduce", "--robot", "uvms", "--motion", "planned", "--out", str(out)]) == 2
    assert "--motion" in capsys.readouterr().err


def test_a_campaign_compares_the_two_motions() -> None:
    from dualarm_alloc.campaign.evaluate import evaluate_point
    from dualarm_alloc.campaign.grid import Grid

    g = Grid.product("scenario", method=["exact"], steps=[21], seed=[3],
                     motion=["min_change", "planned"])  # fmt: skip
    rows = {r["motion"]: r for r in (evaluate_point("scenario", p) for p in g.points)}
    assert rows["planned"]["status"] == "ok"
    p = plan_motion(CONFIG)
    assert rows["planned"]["tau_peak"] == pytest.approx(p.value, rel=1e-6)
    assert rows["min_change"]["tau_peak"] == pytest.approx(p.baseline_value, rel=1e-6)


def test_plan_cli_receding_horizon_beside_hindsight(tmp_path, capsys) -> None:
    from dualarm_alloc.cli import main

    out = tmp_path / "rh"
    args = ["plan", "--steps", "21", "--seed", "2", "--start", "fixed", "--horizon", "5",
            "--replan-every", "5", "--max-iter", "40", "--out", str(out)]  # fmt: skip
    assert main(args) == 0
    report = (out / "report.md").read_text()
    assert "planned with hindsight" in report and "receding horizon (realised)" in report
    capsys.readouterr()
    assert main(["plan", "--replan-every", "1", "--out", str(tmp_path / "x")]) == 2
    assert "--horizon" in capsys.readouterr().err


def test_a_multi_start_finds_nothing_better_on_a_coarse_grid() -> None:
    """11 knots, a free start: SLSQP from random offsets ends no lower than 1 % under the plan
    made from the minimum-change motion (and the starts do converge, below the baseline)."""
    from dualarm_alloc.plan.planar import _optimise, _series, basis

    config = ScenarioConfig(steps=11, seed=3)
    p = plan_motion(config, start="free")
    path = motion(config)
    P = _Problem(path.robot, path.t, path.poses, path.f_e, _series(config, path.t,
                 p.current_scale), config.drag, path.q, Bounds(0.1, 0.05, 0.1, 0.05))  # fmt: skip
    B = basis(path.t, 12, fixed_start=False)
    rng = np.random.default_rng(1)
    found = []
    for _ in range(6):
        sol = _optimise(P, B, objective="peak_torque", max_joint_change=1.0, max_iter=200,
                        tol=1e-6, start=rng.uniform(-0.1, 0.1, B.shape[1] * P.m))  # fmt: skip
        if sol.feasible and sol.value < p.baseline_value:
            found.append(sol.value)
    assert len(found) >= 2 and min(found) >= 0.99 * p.value
