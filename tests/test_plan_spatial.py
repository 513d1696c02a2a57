"""The UVMS planner: its derivatives against re-closed differences, its plan against the QP."""

from __future__ import annotations

import numpy as np
import pytest

from dualarm_alloc import allocate
from dualarm_alloc.exceptions import InputError
from dualarm_alloc.limits import Limits
from dualarm_alloc.plan import plan_motion
from dualarm_alloc.plan.planar import Bounds
from dualarm_alloc.plan.spatial import SPATIAL_KNOTS, _SpatialProblem, position_limits
from dualarm_alloc.scenario import ScenarioConfig
from dualarm_alloc.scenario.spatial import SpatialConfig, spatial_plan
from dualarm_alloc.spatial import SpatialDualArm, uvms
from dualarm_alloc.spatial.kinematics import rotation_log

#: Seed 4: not one of the benchmark's (0-2), 11 steps (the benchmark's 201 on 51 knots).
CONFIG = SpatialConfig(steps=11, seed=4)
BOUNDS = Bounds(0.1, 0.05, 0.1, 0.05)


def _problem(objective: str = "thrust", dynamic: bool = False) -> _SpatialProblem:
    robot = SpatialDualArm.uvms()
    c = spatial_plan(CONFIG, robot)
    return _SpatialProblem(robot, c.t, c.X_e, c.f_e, c.water, CONFIG.damping, c.q, BOUNDS,
                           objective, uvms.thrusters(CONFIG.thrust_max), dynamic)  # fmt: skip


@pytest.mark.parametrize("dynamic", [False, True], ids=["static", "dynamic"])
def test_uvms_jacobians_against_differences_of_the_re_closed_loop(dynamic) -> None:
    """The thrust's own and neighbour derivatives, B's twist along u and every row's Jacobian.

    With the dynamic allocation a knot's thrust moves with the knots two either way
    (the accelerations' differences); without, with its next neighbours (the twist's).
    """
    P = _problem(dynamic=dynamic)
    rng = np.random.default_rng(2)
    u = P.u0() + rng.uniform(-0.03, 0.03, P.u0().size)
    e = P.evaluate(u)
    assert not e["bad"]
    side = e["dload_side"]
    band = 2 if dynamic else 1
    assert sorted(side) == [o for o in range(-band, band + 1) if o]
    h = 1e-5
    Jv, Jr = P.vehicle(e)[1], P.reach(u)[1]
    for knot, joint in ((0, 0), (4, 2), (7, 5), (10, 3)):
        i = knot * P.m + joint
        up, um = u.copy(), u.copy()
        up[i] += h
        um[i] -= h
        fresh = _problem(dynamic=dynamic)  # closures from the minimum-change motion, not u's
        ep, em = fresh.evaluate(up), fresh.evaluate(um)
        d = (ep["load"] - em["load"]) / (2 * h)  # every knot's thrust: the loop re-closed
        # the closures' 1e-10 over the step: differences good to about 1e-5 of the largest
        tol = {"rtol": 1e-5, "atol": 1e-5 * np.abs(d).max()}
        np.testing.assert_allclose(e["dload"][knot][:, joint], d[knot], **tol)
        for o, D in side.items():  # D[k] = d load_k / d u_{k+o}: knot k = knot - o
            if 0 <= knot - o < P.N:
                np.testing.assert_allclose(D[knot - o][:, joint], d[knot - o], **tol)
        far = [k for k in range(P.N) if abs(k - knot) > band]
        assert np.abs(d[far]).max() <= tol["atol"]  # nothing else moves
        if dynamic and 0 < knot < P.N - 2:  # the motion's load reaches two knots ahead
            assert np.abs(d[knot + 2]).max() > 100 * tol["atol"]
        pb = (ep["kins"][knot].p_b - em["kins"][knot].p_b) / (2 * h)
        np.testing.assert_allclose(e["JB"][knot][:3, joint], pb, rtol=1e-6, atol=1e-8)
        gp, gm = fresh.vehicle(ep)[0], fresh.vehicle(em)[0]
        np.testing.assert_allclose(Jv[:, i], (gp - gm) / (2 * h), rtol=1e-4, atol=1e-5)
        gp, gm = fresh.reach(up)[0], fresh.reach(um)[0]
        np.testing.assert_allclose(Jr[:, i], (gp - gm) / (2 * h), rtol=1e-4, atol=1e-5)


def test_the_planned_thrust_is_the_qp_s_where_no_bound_binds() -> None:
    """The planner's load at each knot against the public allocate() with the thrusters."""
    P = _problem()
    e = P.evaluate(P.u0())
    limits = Limits.from_urdf(P.robot)
    for k in (0, 5, 10):
        res = allocate(P.robot, e["Q"][k], P.f_e[k], e["w_d"][k], "qp", limits=limits,
                       thrusters=P.thrusters)  # fmt: skip
        np.testing.assert_allclose(e["load"][k], res.u, rtol=1e-6, atol=1e-5)


def test_a_uvms_plan_lowers_the_peak_thrust_and_keeps_every_bound() -> None:
    """Closure by forward kinematics, B's rates by differences, limits, the QP's own thrust."""
    p = plan_motion(CONFIG, objective="thrust")
    assert p.status in ("optimal", "improved")
    assert p.value <= 0.7 * p.baseline_value  # the goal: at least 30 % lower
    robot = SpatialDualArm.uvms()
    c = spatial_plan(CONFIG, robot)
    lo, hi = position_limits(robot)
    assert np.all(p.q >= lo - 1e-9) and np.all(p.q <= hi + 1e-9)
    kins = [robot.kinematics(q) for q in p.q]
    for kin, X in zip(kins, c.X_e, strict=True):
        assert np.abs(kin.X_e - X).max() <= 1e-9  # the tool on its pose, the clamp at O
    dt = p.t[1] - p.t[0]
    P = np.array([k.p_b for k in kins])
    assert np.linalg.norm(np.diff(P, axis=0), axis=1).max() <= 0.1 * dt * (1 + 1e-5)
    assert np.linalg.norm(np.diff(P, 2, axis=0), axis=1).max() <= 0.05 * dt**2 * (1 + 1e-5)
    R = np.array([k.R_b for k in kins])
    w = np.array([rotation_log(R[k + 1] @ R[k].T) for k in range(len(R) - 1)])
    assert np.linalg.norm(w, axis=1).max() <= 0.1 * dt * (1 + 1e-5)
    # the value: the QP with the eight thrusters along the plan, recomputed here
    limits = Limits.from_urdf(robot)
    qdot = np.gradient(p.q, p.t, axis=0)
    peak = 0.0
    for k, kin in enumerate(kins):
        w_d = CONFIG.damping.wrench_at_b(kin.R_b, robot.point_b, c.water[k], kin.J_B @ qdot[k])
        np.testing.assert_allclose(p.w_d[k], w_d, atol=1e-9)
        res = allocate(robot, p.q[k], c.f_e[k], w_d, "qp", limits=limits,
                       thrusters=uvms.thrusters(CONFIG.thrust_max))  # fmt: skip
        assert res.status.value == "optimal"
        peak = max(peak, float(np.abs(res.u).max()))
    assert peak == pytest.approx(p.value, rel=1e-6)
    assert p.thrust is not None and np.abs(p.thrust).max() == pytest.approx(p.value)


@pytest.fixture(scope="module")
def peak_plan():
    """The peak-torque plan of :data:`CONFIG` (shared: it takes some seconds)."""
    return plan_motion(CONFIG, objective="peak_torque", max_iter=60)


def test_a_uvms_peak_torque_plan_is_judged_by_the_exact_allocation(peak_plan) -> None:
    """The exact torque's peak along the plan, recomputed with allocate(), never above the base."""
    p = peak_plan
    assert p.status in ("optimal", "improved")
    assert p.value <= 0.5 * p.baseline_value  # 238.6 -> 53.0 N·m here: the wrists unloaded
    robot = SpatialDualArm.uvms()
    peak = max(float(np.abs(allocate(robot, q, f, w, "exact").tau).max())
               for q, f, w in zip(p.q, p.f_e, p.w_d, strict=True))  # fmt: skip
    assert peak == pytest.approx(p.value, rel=1e-9)
    assert p.thrust is not None  # the thrust is reported beside it, of the same run


def test_a_dynamic_uvms_plan_is_judged_by_the_dynamic_allocation(peak_plan) -> None:
    """Planned with the robot in motion: the value recomputed by allocate(qd=, qdd=, water=).

    The plan's own peak is the dynamic exact torque's along it, its rates and
    accelerations the differences of its steps; the static plan of the same
    scenario, judged the same way, needs more.
    """
    p = plan_motion(CONFIG, objective="peak_torque", feedforward="dynamic", max_iter=100)
    assert p.feedforward == "dynamic" and p.status in ("optimal", "improved")
    assert p.value < p.baseline_value
    robot = SpatialDualArm.uvms()
    c = spatial_plan(CONFIG, robot)

    def dynamic_peak(q):
        qd = np.gradient(q, c.t, axis=0)
        qdd = np.gradient(qd, c.t, axis=0)
        return max(float(np.abs(allocate(robot, q[k], c.f_e[k], w, "exact", qd=qd[k],
                                         qdd=qdd[k], water=c.water[k]).tau).max())
                   for k, w in enumerate(p.w_d))  # fmt: skip

    assert dynamic_peak(p.q) == pytest.approx(p.value, rel=1e-9)
    assert peak_plan.feedforward == "static"
    assert dynamic_peak(peak_plan.q) > p.value  # the plan for the statics needs more in motion


def test_the_3d_current_forecast_is_each_process_conditional_mean() -> None:
    """Current3D.forecast: the measured water now, each process's mean far ahead."""
    from dualarm_alloc.scenario.spatial import Current3D

    c = Current3D()
    R_G = SpatialDualArm.uvms().kinematics(uvms.HOME).R_b
    now = (0.45, 1.1, 0.1)
    w = c.forecast(2.0, now, np.array([2.0, 3.0, 1e3]), R_G)
    V, h, e = now
    local = np.array([np.cos(e) * np.cos(h), np.cos(e) * np.sin(h), np.sin(e)])
    np.testing.assert_allclose(w[0], V * R_G @ local, atol=1e-12)
    m = (c.speed.mean, c.heading.mean, c.elevation.mean)
    far = m[0] * R_G @ np.array([np.cos(m[2]) * np.cos(m[1]), np.cos(m[2]) * np.sin(m[1]),
                                 np.sin(m[2])])  # fmt: skip
    np.testing.assert_allclose(w[2], far, atol=1e-9)
    lag = 1.0  # in between: each process's own conditional mean, m + (v - m) e^(-mu s)
    procs = (c.speed, c.heading, c.elevation)
    Vs, hs, es = (p.mean + (v - p.mean) * np.exp(-p.mu * lag)
                  for p, v in zip(procs, now, strict=True))  # fmt: skip
    mid = Vs * R_G @ np.array([np.cos(es) * np.cos(hs), np.cos(es) * np.sin(hs), np.sin(es)])
    np.testing.assert_allclose(w[1], mid, atol=1e-12)


def test_a_uvms_receding_horizon_keeps_its_bounds_and_reports_what_it_realised() -> None:
    """Windows of 5 s every 5 s on the forecast: closed, within the bounds, the start kept,
    and the value the one realised under the real current (``"worse"`` where it is)."""
    loose = {"vehicle_speed": 0.2, "vehicle_accel": 0.2, "yaw_rate": 0.2, "yaw_accel": 0.2}
    p = plan_motion(CONFIG, objective="thrust", horizon=5.0, replan_every=5.0, max_iter=40,
                    **loose)  # fmt: skip
    assert p.horizon == 5.0 and p.replan_every == 5.0 and p.windows == 2
    assert p.status in ("optimal", "improved", "worse")
    assert (p.status == "worse") == (p.value > p.baseline_value)
    np.testing.assert_array_equal(p.q[0], p.baseline_q[0])  # the robot starts where it is
    robot = SpatialDualArm.uvms()
    for q, X in zip(p.q, p.poses, strict=True):
        assert np.abs(robot.kinematics(q).X_e - X).max() <= 1e-8
    assert p.knot_q is not None and p.knot_t is not None
    pb = np.array([robot.kinematics(q).p_b for q in p.knot_q])
    dt = float(p.knot_t[1] - p.knot_t[0])
    slack = 1 + 1e-5
    assert np.linalg.norm(np.diff(pb, axis=0), axis=1).max() <= 0.2 * dt * slack
    assert np.linalg.norm(np.diff(pb, 2, axis=0), axis=1).max() <= 0.2 * dt**2 * slack
    assert p.thrust is not None and np.abs(p.thrust).max() == pytest.approx(p.value)
    with pytest.raises(InputError) as info:
        plan_motion(CONFIG, objective="thrust", horizon=4.0, replan_every=5.0)
    assert info.value.field == "replan_every"


def test_a_uvms_window_holds_its_offset_from_the_reference() -> None:
    """Beyond the last plan's end a window starts from the reference (the plan made at the
    start under the forecast), the plan's last offset from it held, the clamping arm closed."""
    from dualarm_alloc.plan.spatial import _window_base

    robot = SpatialDualArm.uvms()
    c = spatial_plan(CONFIG, robot)
    ind, dep = list(robot.independent), list(robot.dependent)

    def moved(q: np.ndarray, k: int, by: float) -> np.ndarray:
        g = q.copy()
        g[ind] += by
        return robot.close_loop(g, c.X_e[k], joints=dep)

    reference = np.array([moved(q, k, 0.02) for k, q in enumerate(c.q)])
    plan = np.array([moved(reference[k], k, -0.01) for k in range(5)])  # knots 0-4
    Q = np.zeros_like(c.q)
    Q[:4] = plan[:4]  # realised to knot 3
    base = _window_base(robot, reference, Q, (0, plan), 2, 3, 8, c.X_e, ind, dep)
    np.testing.assert_array_equal(base[:2], Q[2:4])  # the history and the present
    np.testing.assert_array_equal(base[2], plan[4])  # the last plan to its end
    for k in range(5, 9):  # then the plan's last offset from the reference, held
        q = base[k - 2]
        np.testing.assert_allclose(q[ind] - reference[k, ind], plan[4, ind] - reference[4, ind],
                                   atol=1e-12)  # fmt: skip
        assert np.abs(robot.kinematics(q).X_e - c.X_e[k]).max() <= 1e-8


def test_a_uvms_plan_that_finds_nothing_within_the_bounds_says_so() -> None:
    """One iteration: the minimum-change motion (which breaks the bounds) comes back, named."""
    p = plan_motion(CONFIG, objective="thrust", max_iter=1)
    assert p.status == "infeasible" and "breaks them too" in p.message
    np.testing.assert_array_equal(p.q, p.baseline_q)
    assert p.value == p.baseline_value


def test_uvms_plans_refuse_what_they_do_not_plan() -> None:
    for kwargs, name in (
        ({"objective": "capability", "limits": 40.0}, "objective"),
        ({"objective": "peak_torque", "thrusters": uvms.thrusters()}, "thrusters"),
        ({"vehicle_speed": 0.0}, "vehicle_speed"),
        ({"objective": "thrust", "thrusters": "eight"}, "thrusters"),
        ({"feedforward": "inertial"}, "feedforward"),
        ({"feedforward": "dynamic", "horizon": 4.0}, "feedforward"),
    ):
        with pytest.raises(InputError) as info:
            plan_motion(CONFIG, **kwargs)
        assert info.value.field == name
    with pytest.raises(InputError) as info:
        plan_motion(ScenarioConfig(steps=11), objective="thrust")
    assert info.value.field == "thrusters"


def test_a_uvms_plan_runs_in_mujoco(peak_plan, monkeypatch) -> None:
    """MuJoCo's vehicle moves on the planned path and the tool keeps its wrench.

    The plan moves the vehicle (the minimum-change run holds it still); with the
    dynamic feedforward the vehicle follows within 1 mm and the contact wrench
    stays on f_e, while the static feedforward, blind to the moving vehicle's
    inertia and added mass, drifts far more.
    """
    from dualarm_alloc.sim import simulate

    robot = SpatialDualArm.uvms()
    T = 2.0
    r = simulate(robot, "exact", duration=T, seed=CONFIG.seed, motion=peak_plan)
    static = simulate(robot, "exact", duration=T, seed=CONFIG.seed, motion=peak_plan,
                      feedforward="static")  # fmt: skip
    late = r.t >= 0.5
    assert r.drift[late].max() <= 1e-3
    assert static.drift[late].max() >= 5 * r.drift[late].max()
    # The planned vehicle moves, and MuJoCo's goes with it (B by the kinematics of q).
    k = np.searchsorted(peak_plan.t, T)
    planned = robot.kinematics(peak_plan.q[k]).p_b
    moved = float(np.linalg.norm(planned - robot.kinematics(peak_plan.q[0]).p_b))
    assert moved > 0.01
    assert np.linalg.norm(robot.kinematics(r.q[-1]).p_b - planned) <= 0.02 * moved
    peak = (np.linalg.norm(r.f_e[:, :3], axis=1) + np.linalg.norm(r.w_d[:, :3], axis=1)).max()
    assert np.linalg.norm((r.w_e - r.f_e)[late, :3], axis=1).max() <= 0.05 * peak
    # Refused: a plan of another seed, of the other robot, a spatial robot's own planned run
    # with a frictional contact; "planned" plans this run's circle (its objective by thrusters).
    with pytest.raises(InputError, match="seed"):
        simulate(robot, "exact", duration=0.1, seed=CONFIG.seed + 1, motion=peak_plan)
    with pytest.raises(InputError, match="another robot"):
        simulate(method="exact", duration=0.1, seed=CONFIG.seed, motion=peak_plan)
    with pytest.raises(InputError, match="friction"):
        simulate(robot, "exact", duration=0.1, contact="friction", motion="planned")
    other = SpatialDualArm.from_urdf(
        robot.urdf.replace('name="uvms_rexrov_oberon7x2"', 'name="other"'), vehicle=robot.vehicle,
        clamp=robot.clamp, tool=robot.tool, point_b=robot.point_b,
    )  # fmt: skip
    with pytest.raises(InputError, match="'other': it runs its minimum change"):
        simulate(other, "exact", duration=0.1, seed=CONFIG.seed, motion=peak_plan)
    asked: list = []

    def plan(config, **kw):
        asked.append((config, kw))
        return peak_plan

    monkeypatch.setattr("dualarm_alloc.plan.plan_motion", plan)
    limits = Limits.from_urdf(robot)
    qp = {"limits": limits, "thrusters": uvms.thrusters()}
    for kw, objective, ff in (({}, "peak_torque", "dynamic"), (qp, "thrust", "static")):
        simulate(robot, "qp" if kw else "exact", duration=0.05, seed=CONFIG.seed,
                 motion="planned", feedforward=ff, **kw)  # fmt: skip
        config, given = asked[-1]
        assert given["objective"] == objective and given["feedforward"] == ff
        assert config.seed == CONFIG.seed and config.steps == SPATIAL_KNOTS


def test_a_uvms_campaign_point_runs_its_plan(peak_plan, monkeypatch) -> None:
    """A simulate point with ``motion = "planned"`` on the UVMS: planned, run, a whole row."""
    from dualarm_alloc.campaign.evaluate import evaluate_point
    from dualarm_alloc.campaign.grid import Grid

    asked: list = []

    def plan(config, **kw):
        asked.append(kw["objective"])
        return peak_plan

    monkeypatch.setattr("dualarm_alloc.plan.plan_motion", plan)
    fixed = {"robot": "uvms", "seed": CONFIG.seed, "duration": 1.0, "method": "exact"}
    grid = Grid.product("simulate", fixed, motion=["planned", "min_change"])
    planned, held = (evaluate_point("simulate", p) for p in grid.points)
    assert asked == ["peak_torque"]
    assert planned["status"] == held["status"] == "ok", (planned["error"], held["error"])
    assert planned["motion"] == "planned" and 0.0 < planned["drift_peak"] <= 1e-3
    assert planned["tau_peak"] != held["tau_peak"]  # another motion was run


def test_plan_cli_uvms(tmp_path, capsys) -> None:
    from dualarm_alloc.cli import main

    out = tmp_path / "plan"
    argv = ["plan", "--robot", "uvms", "--steps", "11", "--max-iter", "3", "--out", str(out)]
    assert main(argv) == 0
    rows = (out / "plan.csv").read_text().splitlines()
    head = rows[0].split(",")
    assert len(rows) == 1 + 2 * 11 and "z_b" in head and "u_7" in head
    assert {p.name for p in out.glob("*.png")} == {"plan_path.png", "plan_thrust.png",
                                                    "plan_convergence.png"}  # fmt: skip
    report = (out / "report.md").read_text()
    assert "least thrust" in report and "UVMS" in report and "static allocation" in report
    capsys.readouterr()
    argv[-2:] = ["--feedforward", "dynamic", "--max-iter", "2", "--out", str(out / "dyn")]
    assert main(argv) == 0
    report = (out / "dyn" / "report.md").read_text()
    assert "dynamic allocation" in report and "inertial load" in report
    assert main(["plan", "--robot", "uvms", "--feedforward", "dynamic", "--horizon", "2",
                 "--out", str(out / "x")]) == 2  # fmt: skip
    assert "no --horizon" in capsys.readouterr().err
    assert main(["plan", "--robot", "paper", "--objective", "thrust", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "--robot uvms" in err and "Traceback" not in err and len(err.strip().splitlines()) == 1
