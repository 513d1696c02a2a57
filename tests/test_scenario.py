"""The paper's scenario: motion, current, drag and the audited methods."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from conftest import STATICS_TOL
from dualarm_alloc import DualArm, InputError
from dualarm_alloc.scenario import (
    ArcTask,
    CurrentModel,
    Drag,
    GaussMarkov,
    ScenarioConfig,
    follow_path,
    run_scenario,
    size_sweep,
)
from dualarm_alloc.scenario import run as run_module
from dualarm_alloc.scenario.task import min_change_step

SHORT = ScenarioConfig(steps=41)


@pytest.fixture(scope="module")
def short_run():
    return run_scenario(SHORT)


def test_loop_stays_closed_along_the_trajectory(short_run) -> None:
    robot = short_run.robot
    for q, pose in zip(short_run.q, short_run.poses, strict=True):
        assert np.max(np.abs(robot.loop_residual(q, pose))) <= 1e-9


def test_joint_step_is_the_smallest_closed_one() -> None:
    """Perturbed closed alternatives are all farther from the previous configuration."""
    robot = DualArm.paper()
    task = ArcTask()
    q_prev = np.array(run_module.DEFAULT_Q0)
    target = task.poses(robot.task_pose(q_prev), np.array([0.0, 0.4]))[1]
    q_star = min_change_step(robot, q_prev, target)
    best = np.linalg.norm(q_star - q_prev)
    rng = np.random.default_rng(40)
    ind = list(robot.independent)
    for _ in range(50):
        q0 = q_star.copy()
        q0[ind] += rng.normal(0.0, 1e-3, len(ind))
        alt = robot.close_loop(q0, target)  # another closed configuration nearby
        assert np.max(np.abs(robot.loop_residual(alt, target))) <= 1e-12
        assert np.linalg.norm(alt - q_prev) >= best - 1e-12


def test_audits_of_every_method(short_run) -> None:
    res = short_run
    robot = res.robot
    for k in range(0, len(res.t), 5):
        kin = robot.kinematics(res.q[k])
        w_d = res.w_d[k]
        rows = {r["method"]: r for r in res.rows if r["step"] == k}
        s = {m: np.array([rows[m]["s_x"], rows[m]["s_y"], rows[m]["s_m"]]) for m in rows}
        np.testing.assert_allclose(s["paper"], 0.0, atol=STATICS_TOL * 10)
        np.testing.assert_allclose(s["exact"], 0.0, atol=STATICS_TOL * 10)
        np.testing.assert_allclose(s["none"], -w_d, atol=STATICS_TOL * 100)
        np.testing.assert_allclose(s["thrusters"], -w_d, atol=STATICS_TOL * 100)
        # Eq. (10)'s audited task-wrench error is (J_e^T)^+ J_B^T w_d (pinv computed here).
        err = np.array([rows["paper"][f"w_e_{c}"] - rows["paper"][f"f_e_{c}"] for c in "xym"])
        np.testing.assert_allclose(
            err,
            np.linalg.pinv(kin.J_e.T) @ kin.J_B.T @ w_d,
            atol=1e-8 * max(1.0, float(np.abs(w_d).max())),
        )
        assert rows["qp"]["tau_max_abs"] <= res.config.tau_max + 1e-9


def test_same_seed_same_disturbance_bit_for_bit() -> None:
    t = np.linspace(0.0, 5.0, 500)
    a = CurrentModel().sample(t, seed=7)
    b = CurrentModel().sample(t, seed=7)
    c = CurrentModel().sample(t, seed=8)
    assert a.speed.tobytes() == b.speed.tobytes() and a.angle.tobytes() == b.angle.tobytes()
    assert a.speed.tobytes() != c.speed.tobytes()
    r1, r2 = run_scenario(replace(SHORT, steps=11)), run_scenario(replace(SHORT, steps=11))
    assert r1.w_d.tobytes() == r2.w_d.tobytes()


def test_saturation_bounds_hold() -> None:
    gm = GaussMarkov(mean=1.0, sigma=0.5, mu=0.2, lower=0.8, upper=1.3)  # tight bounds
    x = gm.sample(20000, 0.01, np.random.default_rng(3))
    assert x.min() >= 0.8 and x.max() <= 1.3
    assert np.isclose(x.min(), 0.8) and np.isclose(x.max(), 1.3)  # and they are reached


def test_gauss_markov_statistics_over_a_long_run() -> None:
    """Mean, variance and lag-1 autocorrelation of the unsaturated process.

    With correlation time 1/mu, a run of duration T has about mu T / 2
    independent samples, so the sample mean has standard deviation
    sigma * sqrt(2 / (mu T)); we allow 5 of those, and 5 % on the variance.
    """
    mu, sigma, dt, n = 0.5, 0.3, 0.01, 1_000_000
    gm = GaussMarkov(mean=1.2, sigma=sigma, mu=mu, lower=-10.0, upper=10.0)
    x = gm.sample(n, dt, np.random.default_rng(11))
    T = n * dt
    assert abs(x.mean() - 1.2) <= 5 * sigma * math.sqrt(2 / (mu * T))
    assert x.var() == pytest.approx(sigma**2, rel=0.05)
    d = x - x.mean()
    rho1 = float(d[1:] @ d[:-1] / (d @ d))
    assert rho1 == pytest.approx(math.exp(-mu * dt), abs=1e-3)


def test_drag_against_a_hand_computation() -> None:
    robot = DualArm.paper()
    box = robot.vehicle
    x_b = np.array([0.2, 0.1, 0.0])  # platform link along world x
    w = Drag(rho=1000.0, C_d=1.2).wrench_at_b(box, x_b, speed=1.5, angle=math.pi / 2)
    # Flow along +y = the link's left normal: face width x height, centre at offset*ey.
    f = 0.5 * 1000.0 * 1.2 * box.width * box.height * 1.5**2
    np.testing.assert_allclose(w, [0.0, f, 0.0], atol=1e-12)  # force through the centre line
    w = Drag(rho=1000.0, C_d=1.2).wrench_at_b(box, x_b, speed=1.5, angle=0.0)
    f = 0.5 * 1000.0 * 1.2 * box.length * box.height * 1.5**2
    np.testing.assert_allclose(w, [f, 0.0, -box.offset * f], atol=1e-12)


@pytest.mark.parametrize("surface", ["convex", "concave"])
def test_arc_geometry_and_task_wrench(surface) -> None:
    task = ArcTask(surface=surface)
    start = np.array([0.6, -0.3, 3.4])
    t = np.linspace(0, 10, 11)
    P = task.poses(start, t)
    c = task.centre(start)
    np.testing.assert_allclose(P[0], start, atol=1e-15)
    radial = P[:, :2] - c
    np.testing.assert_allclose(np.hypot(*radial.T), 0.1, atol=1e-15)
    sweep = np.arctan2(radial[-1, 1], radial[-1, 0]) - np.arctan2(radial[0, 1], radial[0, 0])
    assert math.remainder(sweep - math.pi / 2, 2 * math.pi) == pytest.approx(0.0, abs=1e-12)
    hand = np.column_stack((np.cos(P[:, 2]), np.sin(P[:, 2])))
    sign = 1.0 if surface == "convex" else -1.0
    np.testing.assert_allclose(hand, sign * radial / 0.1, atol=1e-12)  # normal to the surface
    F = task.wrenches(P)
    np.testing.assert_allclose(np.einsum("ij,ij->i", F[:, :2], radial), 0.0, atol=1e-12)
    np.testing.assert_allclose(np.hypot(F[:, 0], F[:, 1]), 50.0)
    # Along the motion: the next point lies ahead.
    assert np.all(np.einsum("ij,ij->i", F[:-1, :2], np.diff(P[:, :2], axis=0)) > 0)


def test_calibration_meets_the_paper_peak(short_run) -> None:
    peak = np.max(np.hypot(short_run.w_d[:, 0], short_run.w_d[:, 1]))
    assert peak == pytest.approx(201.07, rel=1e-9)


def test_size_sweep_matches_the_main_run(short_run) -> None:
    """The sweep's batch closed forms give the main run's per-step audited numbers."""
    sweep = size_sweep(SHORT, factors=(0.5, 1.0), current_scale=short_run.current_scale)
    none = np.column_stack([short_run.column("none", f"tau_{j}") for j in range(6)])
    paper = np.column_stack([short_run.column("paper", f"tau_{j}") for j in range(6)])
    assert sweep[1]["task_tau_mean"] == pytest.approx(float(np.mean(np.abs(none))), rel=1e-12)
    assert sweep[1]["paper_added_mean"] == pytest.approx(
        float(np.mean(np.abs(paper - none))), rel=1e-9
    )
    assert sweep[1]["paper_added_max"] == pytest.approx(
        float(short_run.column("paper", "added_tau_max_abs").max()), rel=1e-9
    )
    assert sweep[0]["task_tau_mean"] < sweep[1]["task_tau_mean"]


def test_the_current_does_not_depend_on_the_step_count() -> None:
    """Coarser sampling of the same seed meets the same path at shared times."""
    model = CurrentModel()
    fine = model.sample(np.linspace(0.0, 10.0, 2001), seed=3)
    coarse = model.sample(np.linspace(0.0, 10.0, 501), seed=3)
    np.testing.assert_allclose(coarse.speed, fine.speed[::4], rtol=0, atol=1e-12)
    np.testing.assert_allclose(coarse.angle, fine.angle[::4], rtol=0, atol=1e-12)
    grid = model.path(10.0, seed=3)  # the grid points themselves are met exactly
    np.testing.assert_allclose(fine.speed[::20], grid.speed, rtol=0, atol=1e-12)


def test_the_path_is_drawn_exactly_on_its_grid() -> None:
    """Lag-one autocorrelation of the grid path is exp(-mu grid_dt), independent of any run."""
    gm = GaussMarkov(mean=1.0, sigma=0.3, mu=0.5, lower=-10.0, upper=10.0)
    model = CurrentModel(speed=gm, grid_dt=0.1)
    x = model.path(200_000.0, seed=5).speed
    d = x - x.mean()
    assert float(d[1:] @ d[:-1] / (d @ d)) == pytest.approx(math.exp(-0.05), abs=5e-3)
    assert x.var() == pytest.approx(0.09, rel=0.05)


def test_max_added_torque_is_the_same_for_501_and_2001_steps() -> None:
    from dualarm_alloc.scenario.report import summary

    peaks = {}
    for steps in (501, 2001):
        res = run_scenario(ScenarioConfig(steps=steps, seed=4))
        peaks[steps] = summary(res)["paper_added_max"]
    assert peaks[501] == pytest.approx(peaks[2001], rel=0.05)


def test_seed_spread_agrees_with_the_main_run_of_each_seed() -> None:
    cfg = replace(SHORT, steps=21)
    spread = run_module.seed_spread(cfg, seeds=(0, 5), factors=(0.5, 1.0))
    assert {(r["seed"], r["size_factor"]) for r in spread} == {
        (0, 0.5),
        (0, 1.0),
        (5, 0.5),
        (5, 1.0),
    }
    from dualarm_alloc.scenario.report import summary

    for seed in (0, 5):
        main = run_scenario(replace(cfg, seed=seed))
        row = next(r for r in spread if r["seed"] == seed and r["size_factor"] == 1.0)
        assert row["current_scale"] == main.current_scale
        assert row["peak_force_b"] == pytest.approx(201.07, rel=1e-9)
        assert row["paper_added_max"] == pytest.approx(summary(main)["paper_added_max"], rel=1e-9)
    a = [r["paper_added_max"] for r in spread if r["size_factor"] == 1.0]
    assert a[0] != a[1]  # the seeds really differ


def test_growth_measures_by_hand() -> None:
    from dualarm_alloc.scenario.report import growth

    slope, ratio = growth([0.5, 1.0, 2.0], [1.0, 2.0, 4.0])
    assert slope == pytest.approx(2.0) and ratio == pytest.approx(4.0)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"steps": 1}, "steps"),
        ({"steps": 2.5}, "steps"),
        ({"size_factor": 0.0}, "size_factor"),
        ({"tau_max": -1.0}, "tau_max"),
    ],
)
def test_bad_scenario_config(kwargs, field) -> None:
    from dualarm_alloc import InputError

    with pytest.raises(InputError) as info:
        ScenarioConfig(**kwargs)
    assert info.value.field == field


def test_follow_path_rejects_a_bad_start() -> None:
    from dualarm_alloc import InputError

    with pytest.raises(InputError, match="q0"):
        follow_path(DualArm.paper(), np.zeros(5), np.zeros((3, 3)))


def test_cli_reproduce_writes_everything(tmp_path) -> None:
    pytest.importorskip("matplotlib")
    from dualarm_alloc.cli import main

    assert main(["reproduce", "--out", str(tmp_path), "--steps", "11", "--seeds", "2"]) == 0
    for name in (
        "scenario.csv",
        "size_sweep.csv",
        "seed_spread.csv",
        "report.md",
        "fig4_configurations.png",
        "fig5_disturbance.png",
        "fig6_torques_forces.png",
        "fig7_size_sweep.png",
        "fig_thrust_vs_torque.png",
    ):
        assert (tmp_path / name).stat().st_size > 0, name
    text = (tmp_path / "report.md").read_text()
    assert "201.07" in text and "19.43" in text
    lines = text.splitlines()
    headers = [lines[i - 1] for i, ln in enumerate(lines) if ln.startswith("|---")]
    assert len(headers) >= 5
    for header in headers:  # every table says its units
        assert "[" in header, header
    assert "*calibrated*" in text and "slope" in text and "ratio" in text
    for method in ("none", "Eq. (10)", "exact", "QP", "thrusters"):
        assert f"| {method}" in text
    import csv

    rows = list(csv.DictReader((tmp_path / "scenario.csv").open()))
    assert len(rows) == 11 * 5
    assert {r["method"] for r in rows} == {"none", "paper", "exact", "qp", "thrusters"}


def test_a_scenario_in_motion_allocates_its_dynamics() -> None:
    """The arc in 1 s: exact's torque delivers f_e with s = 0 by MuJoCo's inverse dynamics."""
    pytest.importorskip("pinocchio")
    pytest.importorskip("mujoco")
    from dualarm_alloc.scenario.run import motion, path_motion
    from mujoco_referee import planar_dynamic_referee

    cfg = ScenarioConfig(steps=41, task_duration=1.0)
    res = run_scenario(cfg)
    rest = run_scenario(ScenarioConfig(steps=41))
    assert res.t[-1] == pytest.approx(1.0) and rest.t[-1] == pytest.approx(10.0)
    qd, qdd, water = path_motion(motion(cfg), res.current)
    for k in (5, 20, 35):
        row = next(r for r in res.rows if r["method"] == "exact" and r["step"] == k)
        still = next(r for r in rest.rows if r["method"] == "exact" and r["step"] == k)
        tau = np.array([row[f"tau_{i}"] for i in range(6)])
        assert not np.allclose(tau, [still[f"tau_{i}"] for i in range(6)])
        ref = planar_dynamic_referee(res.robot, res.q[k])
        ref.move(qd[k], qdd[k], water[k])
        w_e, s, _, _ = ref.solve(tau, res.w_d[k])
        np.testing.assert_allclose(w_e, res.f_e[k], atol=1e-7)
        np.testing.assert_allclose(s, 0.0, atol=1e-7)
        assert abs(row["s_x"]) < 1e-9 and abs(row["s_y"]) < 1e-9  # its audit says so too
    with pytest.raises(InputError, match="task_duration"):
        ScenarioConfig(task_duration=0.0)
