"""The allocator in the loop: MuJoCo simulations of the planar robot in the current.

Every claim is measured in the simulation (MuJoCo's constraint force on the
task-hand weld, the vehicle's pose), not taken from the allocator.
"""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("mujoco")

from dualarm_alloc import DualArm, InputError, Limits
from dualarm_alloc.sim import SimulationError, simulate

DURATION = 5.0


@pytest.fixture(scope="module")
def runs():
    return {m: simulate(method=m, duration=DURATION, seed=0) for m in ("exact", "paper", "none")}


def _after(r, t0=0.5):
    return r.t > t0


def test_exact_holds_the_vehicle_and_delivers_f_e(runs) -> None:
    r = runs["exact"]
    a = _after(r)
    assert r.t[-1] >= DURATION - 1e-9
    assert r.drift[a].max() <= 1e-3  # [m], after the first 0.5 s
    peak = (np.linalg.norm(r.f_e, axis=1) + np.linalg.norm(r.w_d, axis=1)).max()
    assert np.linalg.norm(r.w_e - r.f_e, axis=1)[a].max() <= 0.05 * peak
    assert np.linalg.norm(r.w_d, axis=1).max() > 100.0  # the current is on


def test_paper_delivers_what_the_audit_predicts_not_f_e(runs) -> None:
    """Eq. (10): the measured w_e follows the audit; the gap to f_e is the statics' one."""
    r = runs["paper"]
    a = _after(r)
    gap = np.linalg.norm(r.w_e - r.f_e, axis=1)[a]
    miss = np.linalg.norm(r.w_e - r.w_e_audit, axis=1)[a]
    assert gap.max() > 20.0  # it does not deliver f_e
    assert np.all(miss <= 0.05 * gap)  # it delivers the audit's prediction
    # The gap the design predicts: (J_e^T)^+ J_B^T w_d at each recorded step.
    robot = DualArm.paper()
    from dualarm_alloc.scenario.run import ScenarioConfig, motion

    path = motion(ScenarioConfig(steps=1001, seed=0))
    idx = np.flatnonzero(a)[::25]
    for i in idx:
        q = np.array([np.interp(min(r.t[i], 10.0), path.t, path.q[:, j]) for j in range(6)])
        kin = robot.kinematics(q)
        predicted = np.linalg.pinv(kin.J_e.T) @ kin.J_B.T @ r.w_d[i]
        measured = r.w_e[i] - r.f_e[i]
        assert np.linalg.norm(measured - predicted) <= 0.05 * np.linalg.norm(predicted)


def test_none_drifts_or_fights_ten_times_more_than_exact(runs) -> None:
    ex, no = runs["exact"], runs["none"]
    a = _after(ex)
    drift_ratio = no.drift[a].max() / ex.drift[a].max()
    pd_ratio = np.abs(no.tau_pd[a]).max() / np.abs(ex.tau_pd[a]).max()
    assert max(drift_ratio, pd_ratio) >= 10.0
    assert drift_ratio >= 10.0 and pd_ratio >= 10.0  # here both: the PD holds it, and gives


def test_a_run_is_deterministic_for_a_seed() -> None:
    a = simulate(method="qp", duration=0.5, seed=3, limits=Limits(40.0))
    b = simulate(method="qp", duration=0.5, seed=3, limits=Limits(40.0))
    np.testing.assert_array_equal(a.tau, b.tau)
    np.testing.assert_array_equal(a.w_e, b.w_e)
    c = simulate(method="qp", duration=0.5, seed=4, limits=Limits(40.0))
    assert not np.array_equal(a.w_d, c.w_d)
    assert a.realtime_factor > 0


def test_thrusters_in_the_loop() -> None:
    from dualarm_alloc import Thrusters

    r = simulate(
        method="qp", duration=2.0, limits=Limits(20.0), thrusters=Thrusters.planar(300.0, 60.0)
    )
    assert r.u is not None and np.abs(r.u).max() > 1.0
    assert r.drift[_after(r)].max() <= 1e-3  # the thrusters take what the arms cannot


def test_bad_input_is_typed() -> None:
    for kw, field in (
        (dict(dt=0.0), "dt"),
        (dict(dt=-1e-3), "dt"),
        (dict(duration=float("inf")), "duration"),
        (dict(duration=float("nan")), "duration"),
        (dict(contact="glue"), "contact"),
        (dict(estimator="oracle"), "estimator"),
        (dict(method="magic"), "method"),
        (dict(seed=-1), "seed"),
        (dict(method="exact", limits=Limits(10.0)), "options"),
        (dict(calibrate="no"), "calibrate"),
    ):
        with pytest.raises(InputError, match=field):
            simulate(**kw)


def test_a_diverging_integration_stops_the_run_instead_of_resetting() -> None:
    """A current of 10 km/s drives MuJoCo's accelerations past its limit: it would reset the
    state and carry on (the vehicle back at its start); the run stops naming the step."""
    from dualarm_alloc.scenario.current import CurrentModel

    with pytest.raises(SimulationError, match="diverged") as info:
        simulate(duration=0.2, current=CurrentModel().centred(speed=1e4), calibrate=False)
    assert 0 < info.value.step < 8  # before the drag's 1e12 N reach the allocator's checks
    r = simulate(duration=0.2, current=CurrentModel().centred(speed=0.5), calibrate=False)
    assert r.drift.max() < 1e-3  # an ordinary current as given, uncalibrated, runs


def test_a_failed_allocation_stops_the_run_naming_the_step() -> None:
    from dualarm_alloc import Backend, register_backend

    class Broken(Backend):
        name = "broken_in_sim"

        def solve(self, qp):  # it fails whatever it is given
            raise RuntimeError("injected")

    register_backend("broken_in_sim", Broken)
    with pytest.raises(SimulationError, match=r"step 0 \(t = 0 s\)") as info:
        simulate(
            method="qp",
            duration=0.1,
            limits=Limits(5.0),
            backend="broken_in_sim",
            fallback=None,
            skip_unconstrained=False,
        )
    assert info.value.step == 0


@pytest.fixture(scope="module")
def uvms_runs():
    pytest.importorskip("pinocchio")
    from dualarm_alloc.spatial import SpatialDualArm

    robot = SpatialDualArm.uvms()
    return {m: simulate(robot, method=m, duration=3.0, seed=0) for m in ("exact", "paper", "none")}


def test_uvms_in_the_loop(uvms_runs) -> None:
    """The shipped UVMS loaded from its URDF into MuJoCo: the same three claims in 6-D."""
    ex, pa, no = uvms_runs["exact"], uvms_runs["paper"], uvms_runs["none"]
    a = _after(ex)
    assert ex.w_e.shape[1] == 6
    assert ex.drift[a].max() <= 2e-3  # [m]: the 1.9 t vehicle, held by its clamping arm
    peak = (np.linalg.norm(ex.f_e, axis=1) + np.linalg.norm(ex.w_d, axis=1)).max()
    assert np.linalg.norm(ex.w_e - ex.f_e, axis=1)[a].max() <= 0.05 * peak
    gap = np.linalg.norm(pa.w_e - pa.f_e, axis=1)[a]
    miss = np.linalg.norm(pa.w_e - pa.w_e_audit, axis=1)[a]
    assert gap.max() > 50.0 and miss.max() <= 0.05 * gap.max()
    assert no.drift[a].max() >= 10.0 * ex.drift[a].max()


def test_the_observer_estimates_the_drag_from_measured_motion() -> None:
    """Told only its own torques, the hand wrenches and the motion, it finds the current's push."""
    r = simulate(method="exact", duration=DURATION, estimator="observer")
    a = _after(r)
    peak = np.linalg.norm(r.w_d, axis=1).max()
    err = np.linalg.norm(r.w_d_estimate - r.w_d, axis=1)[a]
    assert err.max() <= 0.15 * peak  # a first-order filter at 5 Hz lags the current a little
    assert not np.allclose(r.w_d_estimate[a], 0.0)
    assert r.drift[a].max() <= 1e-3


def test_a_frictional_contact_slips_under_a_bad_allocation() -> None:
    """Pressed 100 N into the piece with the paper's 50 N along it: exact holds, Eq. (10) slips."""
    from dualarm_alloc.sim.output import slip_time

    ex = simulate(method="exact", duration=3.0, contact="friction")
    pa = simulate(method="paper", duration=3.0, contact="friction")
    assert ex.slip is not None and ex.slip.max() < 1e-3
    a = _after(ex, 1.0)  # once pressed in
    np.testing.assert_allclose(ex.w_e[a], ex.f_e[a], atol=0.05 * np.abs(ex.f_e).max())
    assert slip_time(pa) < 1.0  # Eq. (10)'s wrench leaves the friction cone: it slides


def test_the_uvms_tool_on_the_plate_through_friction_and_in_the_medium() -> None:
    pytest.importorskip("pinocchio")
    from dualarm_alloc.spatial import SpatialDualArm

    robot = SpatialDualArm.uvms()
    ex = simulate(robot, method="exact", duration=2.5, contact="friction")
    pa = simulate(robot, method="paper", duration=2.5, contact="friction")
    assert ex.slip is not None and ex.slip.max() < 1e-3
    a = _after(ex, 1.0)
    np.testing.assert_allclose(ex.w_e[a], ex.f_e[a], atol=0.05 * np.abs(ex.f_e).max())
    # Eq. (10) misses f_e by what the audit predicts; on this press its wrench stays inside
    # the friction cone (tangential / normal 0.29 < 0.8), so the tool holds. (An earlier
    # plant clipped the servos' damping at the URDF's effort limits and made it slide.)
    b = _after(pa, 1.0)
    gap = np.linalg.norm(pa.w_e_audit - pa.f_e, axis=1)[b]
    miss = np.linalg.norm(pa.w_e - pa.w_e_audit, axis=1)[b]
    assert gap.max() > 20.0 and miss.max() <= 0.05 * gap.max()
    med = simulate(robot, method="exact", duration=1.0, current_model="medium")
    assert np.linalg.norm(med.w_d[:, :3], axis=1).max() > 50.0
    import sys

    sys.path.insert(0, str(__import__("pathlib").Path(__file__).parent))
    from urdf_gen import generic_urdf

    generic = SpatialDualArm.from_urdf(generic_urdf(3), vehicle="vehicle", clamp="clamp",
                                       tool="tool")  # fmt: skip
    with pytest.raises(InputError, match="hull"):
        simulate(generic, current_model="medium", duration=0.1)


def test_the_current_through_mujocos_medium() -> None:
    """current_model="medium": MuJoCo's fluid force on the hull; compensating it still helps."""
    ex = simulate(method="exact", duration=2.0, current_model="medium")
    no = simulate(method="none", duration=2.0, current_model="medium")
    assert np.linalg.norm(ex.w_d, axis=1).max() > 100.0  # MuJoCo's medium pushes the hull
    assert ex.drift[_after(ex)].max() < no.drift[_after(no)].max()
    with pytest.raises(InputError, match="current_model"):
        simulate(current_model="ocean")


@pytest.mark.parametrize(
    ("method", "options", "tol"),
    [
        ("exact", {}, 0.0),  # the same closed form, compiled in the loop or called: to the bit
        ("qp", {"limits": Limits(40.0), "thrusters": None}, 1e-7),  # the loop solve vs boxls
    ],
)
def test_the_compiled_loop_step_runs_what_the_general_step_runs(
    monkeypatch, method: str, options: dict, tol: float
) -> None:
    """One compiled call a step (state, drag, allocation, command) against the plant's
    Python and the routing table, step for step."""
    import dualarm_alloc.allocators.routes as routes

    opts = {k: v for k, v in options.items() if v is not None}
    fast = simulate(method=method, duration=0.3, record_every=1, **opts)
    monkeypatch.setattr(routes, "loop_step", lambda request: None)
    slow = simulate(method=method, duration=0.3, record_every=1, **opts)
    label = next(iter(fast.routes))
    assert label.endswith("(compiled loop step)") and fast.routes[label] == 301
    assert "(compiled loop step)" not in next(iter(slow.routes))
    for field in ("tau", "q", "w_d", "w_e", "drift"):
        np.testing.assert_allclose(
            getattr(fast, field), getattr(slow, field), rtol=0, atol=tol * 1e3 if tol else 0.0
        )
    assert np.isfinite(fast.loop_cost) and fast.loop_cost > 1.0


def test_a_rate_bound_holds_in_the_loop() -> None:
    """Each allocation gets the last as tau_prev; the first its box alone."""
    rate = 0.5
    r = simulate(method="qp", duration=0.3, record_every=1, limits=Limits(60.0, rate=rate))
    alloc = r.tau - r.tau_pd  # the allocator's share of the torque applied
    steps = np.abs(np.diff(alloc, axis=0))
    assert steps.max() <= rate + 1e-9
    assert steps.max() >= 0.5 * rate  # it binds: the current's onset asks for more
    assert all("compiled" not in k for k in r.routes)  # a moving box: the general step


def test_a_planned_motion_runs_in_mujoco() -> None:
    """The plan on the control grid: MuJoCo's vehicle follows the planned B path, not the
    minimum-change one, and the tool still delivers f_e."""
    from dualarm_alloc.plan import plan_motion
    from dualarm_alloc.scenario import ScenarioConfig

    plan = plan_motion(ScenarioConfig(steps=101, seed=0))
    r = simulate(method="exact", duration=4.0, seed=0, motion=plan)
    base = simulate(method="exact", duration=4.0, seed=0)
    a = _after(r)
    assert r.drift[a].max() <= 1e-3  # B on the planned path
    robot = DualArm.paper()
    k = np.searchsorted(plan.t, 4.0)
    apart = np.linalg.norm(robot.kinematics(plan.q[k]).x_b[:2] -
                           robot.kinematics(plan.baseline_q[k]).x_b[:2])  # fmt: skip
    assert apart > 0.01  # the two motions part: the plan was followed, not the baseline
    b_sim = robot.kinematics(r.q[-1]).x_b[:2] - robot.kinematics(base.q[-1]).x_b[:2]
    assert np.linalg.norm(b_sim) == pytest.approx(apart, rel=0.2)
    peak = (np.linalg.norm(r.f_e, axis=1) + np.linalg.norm(r.w_d, axis=1)).max()
    assert np.linalg.norm(r.w_e - r.f_e, axis=1)[a].max() <= 0.05 * peak
    with pytest.raises(InputError, match="seed"):
        simulate(method="exact", duration=0.1, seed=1, motion=plan)
    with pytest.raises(InputError, match="motion"):
        simulate(method="exact", duration=0.1, motion="fastest")
    with pytest.raises(InputError, match="motion"):
        simulate(method="exact", duration=0.1, contact="friction", motion="planned")
