"""The plant carries the added mass, and the loop carries the dynamic feedforward.

The plants' added mass (armature plus the rest of Fossen's full form from the
state) is checked against the full form: a free vehicle pushed by a known
wrench accelerates as :math:`(M_{RB} + M_A)^{-1} F` (MuJoCo's own rigid-body
mass matrix, Fossen's matrix whole), and along a clamped run the force the
plant applies is measured against the full form at every step. Then the
scenario at speed: the dynamic feedforward holds the vehicle and delivers
``f_e``, the static one does not.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("mujoco")
pytest.importorskip("pinocchio")

import mujoco

from dualarm_alloc import Allocator, DualArm, InputError
from dualarm_alloc._fast.planar_sim import hull_inertia
from dualarm_alloc.sim import simulate
from dualarm_alloc.sim.plans import planar_plan
from dualarm_alloc.spatial import SpatialDualArm
from dualarm_alloc.spatial import uvms as uvms_data
from mujoco_referee import fossen_fluid


def _free(m) -> None:
    """No welds, no servos: the whole tree floats."""
    m.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_EQUALITY)
    m.actuator_gainprm[:, 0] = 0.0
    m.actuator_biasprm[:, 1:3] = 0.0


def _rigid_mass(m, d) -> np.ndarray:
    M = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, M)
    return M - np.diag(m.dof_armature)  # MuJoCo's rigid bodies alone


def test_a_free_planar_vehicle_accelerates_as_its_full_added_mass_says() -> None:
    robot = DualArm.paper()
    plant, _ = planar_plan(robot, 0.05, 1e-3, 0, None, "weld", False, True, None)
    m, d = plant.model, plant.data
    _free(m)
    d.qvel[:] = 0.0
    mujoco.mj_forward(m, d)
    iv = plant.vehicle_dof
    F = np.array([200.0, -120.0, 30.0])  # at B, world axes [N, N, N m]
    M_A = robot.hydrodynamics.added_mass
    for _ in range(30):
        mujoco.mj_forward(m, d)
        th = float(plant.b0[2] + d.qpos[plant.vehicle_qpos[2]])
        c, s = math.cos(th), math.sin(th)
        T = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        # Fossen's full form, whole: M = M_RB + M_A, the velocity terms on the rest.
        M = _rigid_mass(m, d)
        M[np.ix_(iv, iv)] += T @ M_A @ T.T
        vw, w = d.qvel[iv[:2]], d.qvel[iv[2]]
        nu = np.array([c * vw[0] + s * vw[1], -s * vw[0] + c * vw[1], w])
        vel = fossen_fluid(M_A, nu, np.array([w * nu[1], -w * nu[0], 0.0]))
        g = -d.qfrc_bias.copy()
        g[iv] += F - T @ vel
        want = np.linalg.solve(M, g)
        d.qfrc_applied[:] = 0.0
        d.qfrc_applied[iv] = F + hull_inertia(
            plant._iplant, plant._fplant, d.qpos, d.qvel, d.qacc, np.zeros(2)
        )
        mujoco.mj_step(m, d)
    got = d.qacc[iv]
    np.testing.assert_allclose(got, want[iv], rtol=0.01, atol=0.01 * np.abs(want[iv]).max())
    # Without the added mass the vehicle would accelerate far more: the check has teeth.
    rigid = np.linalg.solve(_rigid_mass(m, d), np.bincount(iv, F, m.nv) - d.qfrc_bias)
    assert np.abs(rigid[iv][:2] - got[:2]).max() > 0.1 * np.abs(got[:2]).max()


def test_a_free_uvms_accelerates_as_its_full_added_mass_says() -> None:
    from dualarm_alloc.sim.spatial import SpatialSim

    robot = SpatialDualArm.uvms()
    plant = SpatialSim(robot, uvms_data.HOME, 4000.0, 400.0)
    m, d = plant.model, plant.data
    _free(m)
    mujoco.mj_forward(m, d)
    fv = plant.free_dof
    iv = np.arange(fv, fv + 6)
    M_A = robot.hydrodynamics.added_mass
    F, Mo = np.array([800.0, -500.0, 300.0]), np.array([100.0, -150.0, 200.0])  # world axes
    for _ in range(30):
        mujoco.mj_forward(m, d)
        _, R, v_w, _ = plant.vehicle_state()
        H = np.eye(6)
        H[:3, :3] = R.T
        M = _rigid_mass(m, d)
        M[np.ix_(iv, iv)] += H.T @ M_A @ H
        w_b = d.qvel[fv + 3 : fv + 6]
        v_b = R.T @ v_w
        vel = fossen_fluid(M_A, np.concatenate((v_b, w_b)),
                           np.concatenate((-np.cross(w_b, v_b), np.zeros(3))))  # fmt: skip
        g = -d.qfrc_bias.copy()
        push = np.zeros(m.nv)
        origin = d.xpos[plant.vehicle].copy()
        mujoco.mj_applyFT(m, d, F, Mo, origin, plant.vehicle, push)
        g += push
        g[iv] -= np.concatenate((R @ vel[:3], vel[3:]))
        want = np.linalg.solve(M, g)
        d.qfrc_applied[:] = push
        d.qfrc_applied[iv] += plant.hull_inertia(np.zeros(3))
        mujoco.mj_step(m, d)
    got = d.qacc[iv]
    np.testing.assert_allclose(got, want[iv], rtol=0.01, atol=0.01 * np.abs(want[iv]).max())


def test_the_clamped_plants_added_mass_against_fossens_full_form() -> None:
    """Along a fast run, the force the plant applies against the full form at every step."""
    robot = DualArm.paper()
    plant, ref = planar_plan(robot, 1.0, 1e-3, 0, None, "weld", False, True, None, True, 1.0)
    m, d = plant.model, plant.data
    alloc = Allocator(robot, "exact")
    iv = plant.vehicle_dof
    arm = m.dof_armature[iv].copy()
    M_A = robot.hydrodynamics.added_mass
    worst, peak = 0.0, 0.0
    for k in range(ref.steps):
        q, _ = plant.joints()
        w_d = plant.disturbance(k)
        res = alloc(q, ref.f_e[k], w_d, load=ref.load(k))
        applied = plant.command(k, res.tau, None, w_d)
        extra = d.qfrc_applied[iv] - w_d
        state = d.qvel[iv].copy(), float(plant.b0[2] + d.qpos[plant.vehicle_qpos[2]])
        mujoco.mj_step(m, d)
        assert applied.shape == (m.nv,)
        if k < 50 or k > ref.steps - 20:
            # The start, where the last step's acceleration is not yet known, and the path's
            # abrupt stop, a jump in the acceleration the one-step lag follows a step late.
            continue
        (vx, vy, w), th = state
        a = d.qacc[iv]
        c, s = math.cos(th), math.sin(th)
        wx, wy = ref.water[k]
        u, v = c * (vx - wx) + s * (vy - wy), -s * (vx - wx) + c * (vy - wy)
        nu_dot = np.array([c * a[0] + s * a[1] + w * v, -s * a[0] + c * a[1] - w * u, a[2]])
        tau_A = fossen_fluid(M_A, np.array([u, v, w]), nu_dot)
        full = -np.array([c * tau_A[0] - s * tau_A[1], s * tau_A[0] + c * tau_A[1], tau_A[2]])
        plant_force = extra - arm * a  # the armature's share is -arm a
        worst = max(worst, float(np.abs(plant_force - full).max()))
        peak = max(peak, float(np.abs(full).max()))
    assert peak > 1.0  # the fluid's force is there (the current's Munk moment, the motion)
    print(f"added-mass force: worst error {worst:.3g} N of a peak {peak:.3g} N")
    assert worst <= 0.01 * peak, (worst, peak)


def _window(r, task_duration):
    return (r.t > 0.5) & (r.t < task_duration)


def _errors(r, window):
    err = np.linalg.norm(r.w_e - r.f_e, axis=1)
    scale = np.linalg.norm(r.f_e, axis=1) + np.linalg.norm(r.w_d, axis=1)
    return float(r.drift[window].max()), float((err[window] / scale[window]).max())


def test_the_dynamic_feedforward_at_ten_times_the_paper_speed() -> None:
    runs = {
        ff: simulate(method="exact", duration=1.0, task_duration=1.0, feedforward=ff)
        for ff in ("dynamic", "static")
    }
    a = _window(runs["dynamic"], 1.0)
    dyn_drift, dyn_err = _errors(runs["dynamic"], a)
    sta_drift, sta_err = _errors(runs["static"], a)
    assert runs["dynamic"].feedforward == "dynamic" and runs["static"].feedforward == "static"
    assert dyn_drift <= 1e-3  # [m]
    assert dyn_err <= 0.02  # of |f_e| + |w_d|
    assert sta_drift >= 5.0 * dyn_drift
    assert sta_err > dyn_err


def test_the_uvms_plate_circle_at_five_times_its_speed() -> None:
    robot = SpatialDualArm.uvms()
    runs = {
        ff: simulate(robot, "exact", duration=2.0, task_duration=2.0, feedforward=ff)
        for ff in ("dynamic", "static")
    }
    a = _window(runs["dynamic"], 2.0)
    dyn_drift, dyn_err = _errors(runs["dynamic"], a)
    sta_drift, sta_err = _errors(runs["static"], a)
    assert dyn_drift <= 1e-3
    # f_e within 2 % of |f_e| + |w_d|, as the planar robot at 10x speed (4.5 % while the plant
    # followed the plan's samples piecewise linearly and lagged the hull's added mass a step)
    assert dyn_err <= 0.02
    assert sta_drift >= 5.0 * dyn_drift
    assert sta_err > dyn_err


def test_bad_feedforward_and_task_duration_are_typed() -> None:
    for kwargs, field in (
        ({"feedforward": "both"}, "feedforward"),
        ({"task_duration": 0.0}, "task_duration"),
        ({"task_duration": float("nan")}, "task_duration"),
        ({"task_duration": "fast"}, "task_duration"),
    ):
        with pytest.raises(InputError, match=field):
            simulate(duration=0.01, **kwargs)


def test_the_plants_carry_the_robots_weight_in_the_water() -> None:
    """Gravity and buoyancy per link in both plants; the allocation carries them too."""
    from dualarm_alloc.hydrodynamics import Gravity
    from dualarm_alloc.model import LinkMasses
    from dualarm_alloc.sim.planar import PlanarSim

    grav = Gravity((0.0, -9.81), volumes={"joint2": 0.0})
    robot = DualArm.paper(masses=LinkMasses(hull_density=1100.0), gravity=grav)
    sim = PlanarSim(robot, np.array([-1.1, -1.3, 1.0, np.pi / 2 - 0.6, -1.2, -0.9]))
    m, d = sim.model, sim.data
    box = robot.vehicle
    hull = (1100.0 - 1025.0) * box.width * box.length * box.height
    np.testing.assert_allclose(d.xfrc_applied[m.body("vehicle").id, :3], [0, -9.81 * hull, 0])
    np.testing.assert_allclose(d.xfrc_applied[m.body("j2").id, :3], [0, -9.81 * 2.0, 0])
    assert not d.xfrc_applied[m.body("j1").id].any()  # neutral: its weight and lift cancel
    runs = {ff: simulate(robot, "exact", duration=1.5, feedforward=ff)
            for ff in ("dynamic", "static")}  # fmt: skip
    a = runs["dynamic"].t > 0.5
    assert runs["dynamic"].drift[a].max() <= 1e-3
    err = np.linalg.norm(runs["dynamic"].w_e - runs["dynamic"].f_e, axis=1)[a]
    assert err.max() <= 0.02 * (50.0 + np.linalg.norm(runs["dynamic"].w_d, axis=1).max())
    # The UVMS: its links' net weights and the RexROV's buoyancy at its centre of buoyancy.
    uv = SpatialDualArm.uvms()
    heavy = SpatialDualArm.from_urdf(
        uv.urdf, vehicle=uv.vehicle, clamp=uv.clamp, tool=uv.tool, point_b=uv.point_b,
        hydrodynamics=uv.hydrodynamics,
        gravity=Gravity((0.0, 0.0, -9.81), volumes={"left_arm/forearm": 0.002}),
    )  # fmt: skip
    heavy.name = uv.name  # the shipped UVMS's plan (its start away from the wrist's alignment)
    runs = {ff: simulate(heavy, "exact", duration=2.0, feedforward=ff)
            for ff in ("dynamic", "static")}  # fmt: skip
    a = runs["dynamic"].t > 0.5
    dyn, sta = (float(runs[f].drift[a].max()) for f in ("dynamic", "static"))
    assert dyn <= 2e-3 and sta >= 3.0 * dyn


def test_a_run_too_long_for_memory_is_refused_up_front() -> None:
    from dualarm_alloc.campaign import Grid, evaluate_point
    from dualarm_alloc.cli import main

    with pytest.raises(InputError, match="GiB"):
        simulate(duration=1e9)
    assert main(["simulate", "--duration", "1e9", "--out", "/tmp/never-written"]) == 2
    row = evaluate_point("simulate", Grid.product("simulate", {"duration": 1e9}).points[0])
    assert row["status"] == "failed" and "GiB" in row["error"]


def test_a_coarse_dt_is_refused_or_warned_and_a_short_run_says_its_window(tmp_path) -> None:
    from dualarm_alloc.cli import main

    with pytest.raises(InputError, match="dt"):
        simulate(dt=1.0, duration=5.0)
    with pytest.warns(UserWarning, match="softens"):
        r = simulate(dt=2e-3, duration=0.02)
    assert r.t[0] == 0.0 and r.t[-1] == pytest.approx(0.02)  # the first and the last step
    assert main(["simulate", "--duration", "0.3", "--method", "exact", "--no-figures",
                 "--out", str(tmp_path)]) == 0  # fmt: skip
    assert "Peaks over the whole run" in (tmp_path / "report.md").read_text()


def test_the_servo_limit_is_where_mujoco_goes_unstable() -> None:
    """servo_limits' stable step against MuJoCo itself: the PD holding the robot against a
    kick settles at 0.9 of it and blows up at 1.1 of it (the same model, the same servos)."""
    import numpy as np

    from dualarm_alloc import DualArm
    from dualarm_alloc.sim.plans import planar_plan
    from dualarm_alloc.sim.run import servo_limits

    plant, _ = planar_plan(DualArm.paper(), 1.0, 1e-3, 0, None, "weld", False, True, None)
    lim = servo_limits(plant)
    assert lim["resolved"] == pytest.approx(0.1 * plant.kd / plant.kp)
    mj, m = plant.mj, plant.model
    last, peak = {}, {}
    for factor in (0.9, 1.1):
        d = mj.MjData(m)
        d.qpos[:] = plant.data.qpos
        m.opt.timestep = factor * lim["stable"]
        m.eq_active0[:] = 0  # the servos alone: no welds, the vehicle free
        d.eq_active[:] = 0
        d.ctrl[:] = d.qpos[plant.joint_qpos]
        d.qvel[plant.joint_dof] = 1.0  # the kick
        rates = []
        for _ in range(200):  # the joints' own rates (the whole robot keeps its momentum)
            mj.mj_step(m, d)
            rates.append(np.abs(d.qvel[plant.joint_dof]).max())
        last[factor], peak[factor] = rates[-1], max(rates)
    assert last[0.9] < 1e-3 and peak[0.9] <= 1.0  # settles
    assert peak[1.1] > 1e3  # blows up (MuJoCo then resets the state)


def test_mujoco_forward_the_dynamic_exact_torque_starts_the_planned_motion() -> None:
    """Open loop (servos off), one step from rest: MuJoCo's qacc is qdd, its weld's wrench f_e.

    The state is on a motion of the closed chain that starts from rest (the tool
    held on its pose, the clamp at O, the vehicle starting to move). At rest the
    loop's ``Jdot qdot`` vanishes: MuJoCo's constraints leave that term out (their
    reference acceleration is Baumgarte's), so a moving state would carry its
    error. The hull's added mass is the armature plus the rest of Fossen's form
    (``hull_inertia``), iterated to its fixed point on MuJoCo's own ``qacc``.

    MuJoCo's welds are soft: its constraint solve gives way by ``R = (1 - d) / d``
    of the constraint space's inertia, ``d`` the impedance (at most 0.9999). A
    stretched arm amplifies that into its joints' accelerations (one joint here:
    13 % at d = 0.9999, 135 % at 0.999), linearly in ``R``. So MuJoCo is solved at
    both impedances and taken to its hard limit ``R = 0`` (Richardson's
    extrapolation, exact to first order in ``R``); the contact wrench is good to
    0.1 % at d = 0.9999 already.
    """
    from dualarm_alloc import allocate
    from dualarm_alloc.batch import batch_kinematics

    robot = DualArm.paper()
    plant, ref = planar_plan(robot, 0.05, 1e-3, 0, None, "weld", False, True, None)
    m, d = plant.model, plant.data
    m.actuator_gainprm[:, 0] = 0.0  # PD off: the torque alone drives the joints
    m.actuator_biasprm[:, 1:3] = 0.0
    q, f_e = plant.reference_q0, ref.f_e[0]
    kin = batch_kinematics(robot, q[None])
    qdd = kin["Gamma"][0] @ np.array([0.6, -0.4, 0.5])  # a self-motion: J_e qdd = 0
    w_d = np.array([60.0, -35.0, 8.0])  # the current's drag at B [N, N, N m]
    iv, ij = plant.vehicle_dof, plant.joint_dof

    def forward(tau, impedance):
        m.eq_solimp[:, :2] = impedance
        d.qvel[:] = 0.0
        d.qacc[:] = 0.0
        for _ in range(60):  # the added mass beyond the armature, from MuJoCo's qacc
            d.qfrc_applied[:] = 0.0
            d.qfrc_applied[ij] = tau
            d.qfrc_applied[iv] = w_d + hull_inertia(
                plant._iplant, plant._fplant, d.qpos, d.qvel, d.qacc, np.zeros(2)
            )
            last = d.qacc.copy()
            mujoco.mj_forward(m, d)
            if np.abs(d.qacc - last).max() <= 1e-12 * max(1.0, np.abs(d.qacc).max()):
                break
        return d.qacc.copy(), plant.measure()[0]

    def hard(tau):
        (q1, _), (q2, w_e) = forward(tau, 0.999), forward(tau, 0.9999)
        r1, r2 = 0.001 / 0.999, 0.0001 / 0.9999
        return q2 + (q2 - q1) * r2 / (r1 - r2), w_e

    zero = np.zeros(robot.n_joints)
    tau = allocate(robot, q, f_e, w_d, "exact", qd=zero, qdd=qdd).tau
    qacc, w_e = hard(tau)
    scale = np.abs(qdd).max()
    np.testing.assert_allclose(qacc[ij], qdd, rtol=0.01, atol=0.01 * scale)
    np.testing.assert_allclose(qacc[iv], kin["J_B"][0] @ qdd, rtol=0.01, atol=0.01 * scale)
    np.testing.assert_allclose(w_e, f_e, rtol=0.01, atol=0.01 * np.abs(f_e).max())
    # The static torque (the same f_e and w_d, the motion ignored) does not start it.
    qacc0, _ = hard(allocate(robot, q, f_e, w_d, "exact").tau)
    assert np.abs(qacc0[ij] - qdd).max() > 0.2 * scale
