"""The robot in motion: closed-chain inverse dynamics with the vehicle's added mass.

Refereed without Pinocchio: MuJoCo's ``mj_inverse`` on the same robot (the
simulation's model of a planar robot, the URDF itself for a spatial one) with
the vehicle free, the loop closed through the clamp's zero velocity and
acceleration (``mj_jacDot``), Fossen's ``M_A`` and ``C_A`` (built as a matrix)
on the hull, and the tree's balance solved for ``w_e``, ``s`` and ``w_O``
(tests/mujoco_referee.py). The momentum of the whole robot, differentiated in
time, checks the momentum rate the dynamics report.
"""

from __future__ import annotations

import dataclasses
import re
from typing import Any

import numpy as np
import pytest

pytest.importorskip("pinocchio")
pytest.importorskip("mujoco")

from conftest import random_configs, robot_33, robot_45
from dualarm_alloc import (
    Allocator,
    DualArm,
    InputError,
    Limits,
    URDFError,
    allocate,
    allocate_batch,
    audit,
)
from dualarm_alloc.dynamics import inertial_load
from dualarm_alloc.hydrodynamics import Hydrodynamics, ellipsoid_added_mass, fluid_wrench
from dualarm_alloc.model import hull_added_mass
from dualarm_alloc.spatial import SpatialDualArm
from dualarm_alloc.spatial import uvms as uvms_data
from mujoco_referee import fossen_fluid, planar_dynamic_referee, urdf_dynamic_referee
from urdf_gen import generic_urdf

#: Two double-precision inverse dynamics of the same tree (MuJoCo's, Pinocchio's),
#: relative to the size of the wrenches involved.
REFEREE_TOL = 1e-8


def _planar(name: str) -> DualArm:
    robot = robot_33() if name == "3+3" else robot_45()
    if robot.hydrodynamics is None:  # the 4 + 5 robot: give its hull the paper's added mass
        robot = dataclasses.replace(robot, hydrodynamics=hull_added_mass(robot.vehicle))
    return robot


def _random_inertials(text: str, rng: np.random.Generator) -> str:
    """Every link's inertial replaced by a random mass, centre of mass and SPD inertia."""

    def one(_: re.Match[str]) -> str:
        r = rng.normal(0, 0.2, (4, 3))  # a cloud of point masses: a physical inertia
        Ic = sum(np.dot(p, p) * np.eye(3) - np.outer(p, p) for p in r) + 0.01 * np.eye(3)
        c = rng.uniform(-0.1, 0.1, 3)
        return (
            f'<inertial><mass value="{rng.uniform(0.5, 5.0):.17g}"/>'
            f'<origin xyz="{c[0]:.17g} {c[1]:.17g} {c[2]:.17g}" rpy="0.3 -0.2 0.1"/>'
            f'<inertia ixx="{Ic[0, 0]:.17g}" iyy="{Ic[1, 1]:.17g}" izz="{Ic[2, 2]:.17g}"'
            f' ixy="{Ic[0, 1]:.17g}" ixz="{Ic[0, 2]:.17g}" iyz="{Ic[1, 2]:.17g}"/></inertial>'
        )

    return re.sub(r"<inertial>.*?</inertial>", one, text, flags=re.S)


def _generic(seed: int) -> SpatialDualArm:
    """A random URDF (a locked finger, a continuous and a prismatic joint), random inertials."""
    rng = np.random.default_rng(100 + seed)
    A = rng.normal(size=(6, 6))
    hyd = Hydrodynamics(A @ A.T * 20.0 + 50.0 * np.eye(6))
    return DualArm.from_urdf(
        _random_inertials(generic_urdf(seed), rng), vehicle="vehicle", clamp="clamp",
        tool="tool", point_b=[0.2, 0.1, -0.1], hydrodynamics=hyd,
    )  # fmt: skip


SPATIAL = {"uvms": SpatialDualArm.uvms, "generic-3": lambda: _generic(3)}


def _motion(robot, rng, scale=1.0):
    n = robot.n_joints
    return rng.normal(0, 0.5 * scale, n), rng.normal(0, 1.0 * scale, n)


def _check_against(ref, robot, q, f_e, w_d, qd, qdd, water, tau, scale):
    ref.move(qd, qdd, water)
    assert ref.acc_check < 1e-9  # the referee's closure holds
    w_e, s, w_O, res = ref.solve(tau, w_d)
    a = audit(robot, q, tau, w_d, qd=qd, qdd=qdd, water=water)
    tol = REFEREE_TOL * scale
    np.testing.assert_allclose(a.w_e, w_e, atol=tol)
    np.testing.assert_allclose(a.s, s, atol=tol)
    np.testing.assert_allclose(a.w_O, w_O, atol=tol)
    return w_e, s, res


# -- the inverse dynamics against MuJoCo --------------------------------------


@pytest.mark.parametrize("name", ["3+3", "4+5"])
def test_planar_exact_and_audit_agree_with_mujoco(name) -> None:
    robot = _planar(name)
    rng = np.random.default_rng(1)
    for q in random_configs(robot, 3, seed=2):
        ref = planar_dynamic_referee(robot, q)
        qd, qdd = _motion(robot, rng)
        water = rng.normal(0, 0.5, 2)
        f_e, w_d = rng.normal(0, 30, 3), rng.normal(0, 60, 3)
        res = allocate(robot, q, f_e, w_d, "exact", qd=qd, qdd=qdd, water=water)
        Q = ref.move(qd, qdd, water)
        scale = max(1.0, float(np.abs(Q).max()), float(np.abs(f_e).max() + np.abs(w_d).max()))
        w_e, s, r = _check_against(ref, robot, q, f_e, w_d, qd, qdd, water, res.tau, scale)
        np.testing.assert_allclose(w_e, f_e, atol=REFEREE_TOL * scale)
        np.testing.assert_allclose(s, 0.0, atol=REFEREE_TOL * scale)
        assert r < REFEREE_TOL * scale
        # The motion matters: the static torque leaves s != 0 while moving.
        static = allocate(robot, q, f_e, w_d, "exact")
        assert np.abs(ref.solve(static.tau, w_d)[1]).max() > 1e-3
        # And the audit of any torque agrees (a square chain: one answer).
        if robot.n_joints == 6:
            tau = rng.normal(0, 20, robot.n_joints)
            _check_against(ref, robot, q, f_e, w_d, qd, qdd, water, tau, scale)


@pytest.mark.parametrize("name", sorted(SPATIAL))
def test_spatial_exact_and_audit_agree_with_mujoco(name) -> None:
    robot = SPATIAL[name]()
    rng = np.random.default_rng(5)
    base = uvms_data.HOME if name == "uvms" else np.zeros(robot.n_joints)
    for _ in range(2):
        q = base + rng.normal(0, 0.3, robot.n_joints)
        qd, qdd = _motion(robot, rng, 0.5)
        water = rng.normal(0, 0.4, 3)
        f_e, w_d = rng.normal(0, 50, 6), rng.normal(0, 100, 6)
        ref = urdf_dynamic_referee(robot, q)
        Q = ref.move(qd, qdd, water)
        scale = max(1.0, float(np.abs(Q).max()), float(np.abs(f_e).max() + np.abs(w_d).max()))
        res = allocate(robot, q, f_e, w_d, "exact", qd=qd, qdd=qdd, water=water)
        w_e, s, r = _check_against(ref, robot, q, f_e, w_d, qd, qdd, water, res.tau, scale)
        np.testing.assert_allclose(w_e, f_e, atol=REFEREE_TOL * scale)
        np.testing.assert_allclose(s, 0.0, atol=REFEREE_TOL * scale)
        assert r < REFEREE_TOL * scale  # the referee's balance closes
        tau = rng.normal(0, 50, robot.n_joints)
        _check_against(ref, robot, q, f_e, w_d, qd, qdd, water, tau, scale)


def test_closed_inertia_agrees_with_mujoco() -> None:
    for robot, q in (
        (_planar("3+3"), random_configs(robot_33(), 1, seed=4)[0]),
        (SpatialDualArm.uvms(), uvms_data.HOME),
    ):
        ref = (
            planar_dynamic_referee(robot, q) if robot.dim == 3 else urdf_dynamic_referee(robot, q)
        )
        M = robot.closed_inertia(q)
        want = ref.inertia()
        np.testing.assert_allclose(M, want, atol=1e-9 * np.abs(want).max())
        assert np.all(np.linalg.eigvalsh(M) > 0)


def test_the_momentum_rate_is_the_time_derivative_of_the_momentum() -> None:
    """Along q(t) = q + t qd + t^2/2 qdd, MuJoCo's momentum (the fluid's impulse too)."""
    import mujoco

    robot = _planar("3+3")
    q0 = random_configs(robot_33(), 1, seed=7)[0]
    rng = np.random.default_rng(8)
    qd, qdd = rng.normal(0, 0.5, 6), rng.normal(0, 1.0, 6)
    load = inertial_load(robot, q0, qd, qdd)
    M_A = robot.hydrodynamics.added_mass

    def momentum(t: float) -> np.ndarray:
        q = q0 + t * qd + 0.5 * t * t * qdd
        ref = planar_dynamic_referee(robot, q)  # MuJoCo's model built at q(t)
        m, d = ref.m, ref.d
        ref.move(qd + t * qdd, qdd)
        mujoco.mj_subtreeVel(m, d)
        mass = float(m.body_subtreemass[0])
        com, v = d.subtree_com[0], d.subtree_linvel[0]
        P = mass * v[:2]
        H = d.subtree_angmom[0][2] + mass * (com[0] * v[1] - com[1] * v[0])  # about O
        # The fluid's impulse (Kirchhoff): M_A nu in the body, at B.
        th = float(robot.kinematics(q).x_b[2])
        c, s = np.cos(th), np.sin(th)
        iv = ref.vehicle_dof
        vw, w = d.qvel[iv[:2]], d.qvel[iv[2]]
        nu = np.array([c * vw[0] + s * vw[1], -s * vw[0] + c * vw[1], w])
        imp = M_A @ nu
        p = np.array([c * imp[0] - s * imp[1], s * imp[0] + c * imp[1]])
        B = d.xpos[m.body("vehicle").id]
        H += imp[2] + B[0] * p[1] - B[1] * p[0]
        return np.array([*(P + p), H]), B[:2].copy()

    h = 1e-4
    (fp, _), (fm, _) = momentum(h), momentum(-h)
    rate = (fp - fm) / (2 * h)
    B = robot.kinematics(q0).x_b[:2]
    at_b = np.array([rate[0], rate[1], rate[2] - (B[0] * rate[1] - B[1] * rate[0])])
    np.testing.assert_allclose(load.wrench_b, at_b, atol=1e-5 * np.abs(at_b).max())


def test_the_uvms_momentum_rate_is_the_time_derivative_of_its_momentum() -> None:
    """The UVMS along q(t) = q + t qd + t^2/2 qdd: MuJoCo's momentum of the tree (the URDF
    loaded by MuJoCo, the vehicle a free body moved by the clamp's closure) and the fluid's
    impulse M_A nu at the vehicle's origin (Kirchhoff), differentiated in time."""
    import mujoco

    robot = SpatialDualArm.uvms()
    q0 = np.asarray(uvms_data.HOME, dtype=float)
    rng = np.random.default_rng(11)
    qd, qdd = rng.normal(0, 0.3, 12), rng.normal(0, 0.6, 12)
    load = robot.inertial_load(q0, qd, qdd, None)
    M_A = robot.hydrodynamics.added_mass

    def momentum(t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(linear, angular about O, B) in O's frame: the clamp's, fixed in the water.

        The referee's model is built at q(t) with the vehicle at MuJoCo's origin, so
        its world moves with the vehicle; O's frame is the inertial one.
        """
        ref = urdf_dynamic_referee(robot, q0 + t * qd + 0.5 * t * t * qdd)
        m, d = ref.m, ref.d
        ref.move(qd + t * qdd, qdd)
        mujoco.mj_subtreeVel(m, d)
        mass = float(m.body_subtreemass[0])
        com, v = d.subtree_com[0], d.subtree_linvel[0]
        P = mass * v
        L = d.subtree_angmom[0] + np.cross(com, P)
        veh = m.body(robot.vehicle).id
        Rv, x_v = d.xmat[veh].reshape(3, 3), d.xpos[veh]
        iv = ref.vehicle_dof
        nu = np.concatenate((Rv.T @ d.qvel[iv[:3]], d.qvel[iv[3:]]))  # the body's twist
        imp = M_A @ nu
        p_f, l_f = Rv @ imp[:3], Rv @ imp[3:]
        P, L = P + p_f, L + l_f + np.cross(x_v, p_f)
        clamp = m.body(robot.clamp).id
        Rc, x_c = d.xmat[clamp].reshape(3, 3), d.xpos[clamp]
        B = ref.points["B"]()[0]
        return Rc.T @ P, Rc.T @ (L - np.cross(x_c, P)), Rc.T @ (B - x_c)

    h = 1e-4
    (Pp, Lp, _), (Pm, Lm, _) = momentum(h), momentum(-h)
    F, M_O = (Pp - Pm) / (2 * h), (Lp - Lm) / (2 * h)
    B = momentum(0.0)[2]
    want = np.concatenate((F, M_O - np.cross(B, F)))  # at B, O's axes
    assert np.abs(want).max() > 10.0  # the motion asks for something
    np.testing.assert_allclose(load.wrench_b, want, atol=1e-5 * np.abs(want).max())


# -- the added mass -----------------------------------------------------------


def test_fluid_wrench_is_fossens_matrix_form() -> None:
    rng = np.random.default_rng(0)
    for d in (3, 6):
        A = rng.normal(size=(d, d))
        M_A = A @ A.T + np.eye(d)
        nu, nu_dot = rng.normal(size=d), rng.normal(size=d)
        np.testing.assert_allclose(
            fluid_wrench(M_A, nu, nu_dot), fossen_fluid(M_A, nu, nu_dot), atol=1e-12
        )
        # C_A is skew: the fluid does no work at constant velocity.
        assert abs(nu @ fluid_wrench(M_A, nu, np.zeros(d))) < 1e-10
    hyd = Hydrodynamics.rexrov()
    np.testing.assert_allclose(hyd.added_mass, hyd.added_mass.T)
    assert hyd.added_mass[0, 0] == pytest.approx(779.79) and hyd.added_mass[2, 2] > 3000


def test_ellipsoid_added_mass_limits() -> None:
    rho = 1000.0
    # A sphere: half the displaced mass in translation, none in rotation.
    m = ellipsoid_added_mass(0.5, 0.5, 0.5, rho)
    V = 4 / 3 * np.pi * 0.125
    np.testing.assert_allclose(m[:3], 0.5 * rho * V, rtol=1e-12)
    np.testing.assert_allclose(m[3:], 0.0, atol=1e-9)
    # A long prolate spheroid: broadside added mass tends to rho V (a cylinder's), axial to 0.
    m = ellipsoid_added_mass(50.0, 0.5, 0.5, rho)
    V = 4 / 3 * np.pi * 50 * 0.25
    assert m[0] / (rho * V) < 0.01 and m[1] / (rho * V) == pytest.approx(1.0, rel=0.01)
    # Lamb's prolate-spheroid coefficients at a/b = 2 (tabulated: k1 = 0.210, k2 = 0.704).
    m = ellipsoid_added_mass(2.0, 1.0, 1.0, rho)
    V = 4 / 3 * np.pi * 2.0
    assert m[0] / (rho * V) == pytest.approx(0.210, abs=1e-3)
    assert m[1] / (rho * V) == pytest.approx(0.704, abs=1e-3)


# -- the statics, to the bit, at rest -----------------------------------------


def test_zero_motion_is_the_static_answer_to_the_bit() -> None:
    from dualarm_alloc import Thrusters

    robot = robot_33()
    q = random_configs(robot, 1, seed=9)[0]
    rng = np.random.default_rng(9)
    f_e, w_d = rng.normal(0, 30, 3), rng.normal(0, 80, 3)
    z = np.zeros(6)
    tau_star = allocate(robot, q, f_e, w_d).tau
    lim = Limits(0.5 * np.abs(tau_star).max())
    th = Thrusters.planar(60.0, 15.0, cost=1e2)
    cases = [("none", {}), ("paper", {}), ("exact", {}), ("qp", {}),
             ("qp", {"limits": lim}), ("qp", {"limits": lim, "thrusters": th})]  # fmt: skip
    for method, opts in cases:
        a = allocate(robot, q, f_e, w_d, method, **opts)
        b = allocate(robot, q, f_e, w_d, method, qd=z, qdd=z, **opts)
        assert np.array_equal(a.tau, b.tau), (method, opts)
        assert np.array_equal(a.audit.s, b.audit.s), (method, opts)
        c = Allocator(robot, method, **opts)(q, f_e, w_d, qd=z, qdd=z)
        assert np.array_equal(a.tau, c.tau), (method, opts)
    u = SpatialDualArm.uvms()
    q6, f6, w6 = uvms_data.HOME, rng.normal(0, 50, 6), rng.normal(0, 100, 6)
    z12 = np.zeros(12)
    for method in ("paper", "exact", "qp"):
        a = allocate(u, q6, f6, w6, method)
        b = allocate(u, q6, f6, w6, method, qd=z12, qdd=z12)
        assert np.array_equal(a.tau, b.tau), method


def test_every_method_delivers_its_wrench_while_moving() -> None:
    """Each method's dynamic answer is its static answer plus tau_in, audited dynamically."""
    robot = _planar("3+3")
    q = random_configs(robot_33(), 1, seed=10)[0]
    rng = np.random.default_rng(10)
    f_e, w_d = rng.normal(0, 30, 3), rng.normal(0, 80, 3)
    qd, qdd = _motion(robot, rng)
    load = inertial_load(robot, q, qd, qdd)
    ref = planar_dynamic_referee(robot, q)
    ref.move(qd, qdd)
    for method in ("none", "paper", "exact"):
        st = allocate(robot, q, f_e, w_d, method)
        dy = allocate(robot, q, f_e, w_d, method, qd=qd, qdd=qdd)
        np.testing.assert_allclose(dy.tau, st.tau + load.tau, atol=1e-9)
        w_e, s, _, _ = ref.solve(dy.tau, w_d)  # the referee sees the static wrenches
        np.testing.assert_allclose(w_e, st.audit.w_e, atol=1e-7)
        np.testing.assert_allclose(s, st.audit.s, atol=1e-7)
    # The QP within limits: its torque within them, its audit the referee's.
    tau_star = allocate(robot, q, f_e, w_d, qd=qd, qdd=qdd).tau
    hi = 0.6 * np.abs(tau_star).max()
    res = allocate(robot, q, f_e, w_d, "qp", limits=Limits(hi), qd=qd, qdd=qdd)
    assert np.all(np.abs(res.tau) <= hi + 1e-9)
    w_e, s, _, _ = ref.solve(res.tau, w_d)
    np.testing.assert_allclose(res.audit.w_e, w_e, atol=1e-7)
    np.testing.assert_allclose(res.audit.s, s, atol=1e-7)
    # The batch agrees with the single calls.
    qs = np.array([q, q])
    two = np.array([f_e, f_e]), np.array([w_d, w_d])
    for method, opts in (("exact", {}), ("paper", {}), ("qp", {"limits": Limits(hi)})):
        b = allocate_batch(robot, qs, *two, method, qd=np.array([qd, 0 * qd]),
                           qdd=np.array([qdd, 0 * qdd]), **opts)  # fmt: skip
        one = allocate(robot, q, f_e, w_d, method, qd=qd, qdd=qdd, **opts)
        np.testing.assert_allclose(b.tau[0], one.tau, atol=1e-8)
        np.testing.assert_allclose(b.tau[1], allocate(robot, q, f_e, w_d, method, **opts).tau,
                                   atol=1e-8)  # fmt: skip


def test_paper_with_the_inertia_weight_is_the_dynamically_consistent_inverse() -> None:
    robot = _planar("3+3")
    q = random_configs(robot_33(), 1, seed=11)[0]
    f_e, w_d = np.array([10.0, 40.0, 1.0]), np.array([100.0, -50.0, 8.0])
    a = allocate(robot, q, f_e, w_d, "paper", weight="inertia")
    W = np.linalg.inv(robot.closed_inertia(q))
    b = allocate(robot, q, f_e, w_d, "paper", weight=W)
    np.testing.assert_allclose(a.tau, b.tau, atol=1e-10)
    assert not np.allclose(a.tau, allocate(robot, q, f_e, w_d, "paper").tau)
    with pytest.raises(InputError, match="weight"):
        allocate(robot, q, f_e, w_d, "exact", weight="inertia")


# -- bad input ----------------------------------------------------------------


def test_bad_motion_input_names_the_field() -> None:
    robot = robot_33()
    q = random_configs(robot, 1, seed=12)[0]
    f_e, w_d, z = np.zeros(3), np.zeros(3), np.zeros(6)
    for kwargs, field in (
        ({"qd": z}, "qdd"),
        ({"qdd": z}, "qd"),
        ({"qd": np.zeros(5), "qdd": z}, "qd"),
        ({"qd": z, "qdd": np.full(6, np.nan)}, "qdd"),
        ({"qd": z + 1j, "qdd": z}, "qd"),
        ({"water": [0.1, 0.0]}, "water"),
        ({"qd": z, "qdd": z, "water": [0.1]}, "water"),
    ):
        with pytest.raises(InputError, match=field):
            allocate(robot, q, f_e, w_d, **kwargs)
        with pytest.raises(InputError, match=field):
            audit(robot, q, z, w_d, **kwargs)
    with pytest.raises(InputError, match="qdd"):
        Allocator(robot)(q, f_e, w_d, qd=z)
    with pytest.raises(InputError, match="added_mass"):
        Hydrodynamics(np.diag([1.0, -1.0, 1.0]))
    with pytest.raises(InputError, match="added_mass"):
        Hydrodynamics(np.array([[1.0, 0.5, 0], [0.0, 1.0, 0], [0, 0, 1.0]]))
    with pytest.raises(InputError, match="added_mass"):
        Hydrodynamics(np.eye(4))
    with pytest.raises(InputError, match="hydrodynamics"):
        DualArm.paper(hydrodynamics=Hydrodynamics.rexrov())


def test_a_urdf_link_with_a_bad_inertia_is_named() -> None:
    text = generic_urdf(3)
    bad = text.replace(
        '<link name="tool_link2"><inertial><mass value="1.0"/><origin xyz="0 0 0"/>'
        '<inertia ixx="0.02" iyy="0.02" izz="0.02"',
        '<link name="tool_link2"><inertial><mass value="1.0"/><origin xyz="0 0 0"/>'
        '<inertia ixx="0.02" iyy="-0.02" izz="0.02"',
    )
    assert bad != text
    with pytest.raises(URDFError, match="tool_link2"):
        DualArm.from_urdf(bad, vehicle="vehicle", clamp="clamp", tool="tool")
    bad = text.replace('<link name="clamp_link1"><inertial><mass value="1.0"/>',
                       '<link name="clamp_link1"><inertial><mass value="-1.0"/>')  # fmt: skip
    assert bad != text
    with pytest.raises(URDFError, match="clamp_link1"):
        DualArm.from_urdf(bad, vehicle="vehicle", clamp="clamp", tool="tool")


# -- the dynamic QP against a cascade on the referee's maps --------------------


@pytest.mark.parametrize("name", ["3+3", "uvms"])
def test_dynamic_qp_matches_a_cascade_on_the_referees_maps(name) -> None:
    """cvxpy + Clarabel, level by level, on MuJoCo's affine maps tau -> (w_e, s)."""
    cp = pytest.importorskip("cvxpy")
    from reference import CLARABEL

    rng = np.random.default_rng(21)
    if name == "uvms":
        robot = SpatialDualArm.uvms()
        q = uvms_data.HOME + rng.normal(0, 0.2, 12)
        ref = urdf_dynamic_referee(robot, q)
        f_e, w_d = rng.normal(0, 50, 6), rng.normal(0, 100, 6)
    else:
        robot = _planar(name)
        q = random_configs(robot_33(), 1, seed=22)[0]
        ref = planar_dynamic_referee(robot, q)
        f_e, w_d = rng.normal(0, 30, 3), rng.normal(0, 80, 3)
    n, k = robot.n_joints, robot.dim
    qd, qdd = _motion(robot, rng, 0.5)
    ref.move(qd, qdd)
    # The referee is affine in tau: (w_e, s) = c + B tau, read off its solves.
    c = np.concatenate(ref.solve(np.zeros(n), w_d)[:2])
    B = np.column_stack([np.concatenate(ref.solve(e, w_d)[:2]) - c for e in np.eye(n)])
    tau_star = allocate(robot, q, f_e, w_d, qd=qd, qdd=qdd).tau
    hi = 0.5 * np.abs(tau_star).max()
    res = allocate(robot, q, f_e, w_d, "qp", limits=Limits(hi), qd=qd, qdd=qdd)
    assert np.all(np.abs(res.tau) <= hi + 1e-9)
    tau = cp.Variable(n)
    x = c + B @ tau
    cons = [tau >= -hi, tau <= hi]
    norms = {}
    for level, expr in (("task", x[:k] - f_e), ("compensation", x[k:]), ("effort", tau)):
        prob = cp.Problem(cp.Minimize(cp.sum_squares(expr)), cons)
        prob.solve(solver=cp.CLARABEL, **CLARABEL)
        value = np.asarray(expr.value, dtype=float)
        norms[level] = float(np.linalg.norm(value))
        cons = [*cons, expr == value]
    got = {lv.name: float(np.linalg.norm(lv.value)) for lv in res.levels}
    for level in ("task", "compensation", "effort"):
        assert got[level] == pytest.approx(norms[level], abs=1e-6 * max(1.0, norms[level]))


# -- forward: the torque in, the motion out ------------------------------------


def _forward(ref, tau, w_d):
    """MuJoCo's closed chain at the referee's state, driven by ``tau``: ``(qacc, w_e)``.

    The forward problem with hard constraints on MuJoCo's mass matrix, bias forces
    and the two holds' Jacobians (and their time variation): the clamp at rest, the
    tool on its planned acceleration, the joints off the chains locked. The hull's
    added mass joins MuJoCo's mass matrix; its velocity terms (``C_A``, the water's
    rate in the body's axes) the bias.
    """
    import mujoco

    m, d = ref.m, ref.d
    plan = d.qacc.copy()  # the planned accelerations, the vehicle's from the closure
    M = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, M)
    iv = ref.vehicle_dof
    M[np.ix_(iv, iv)] += ref.added_mass_world()
    d.qacc[:] = 0.0
    velocity_terms = d.qfrc_bias + ref.fluid_force(ref.water)  # the fluid's, at zero accel.
    d.qacc[:] = plan
    JO, JE = ref.jac("O"), ref.jac("E")
    locked = np.setdiff1d(np.arange(m.nv), np.concatenate((iv, ref.joint_dof)))
    JL = np.eye(m.nv)[locked]
    Jc = np.vstack((JO, JE, JL))
    # J_O a = -Jdot_O v (the clamp at rest); J_E a = J_E a_plan (the tool on its plan).
    rhs_c = np.concatenate((-ref.jac_dot("O") @ d.qvel, JE @ plan, np.zeros(len(locked))))
    gen = -velocity_terms
    gen[ref.joint_dof] += tau
    gen += ref.jac("B").T @ w_d
    nc = Jc.shape[0]
    K = np.block([[M, -Jc.T], [Jc, np.zeros((nc, nc))]])
    sol = np.linalg.lstsq(K, np.concatenate((gen, rhs_c)), rcond=None)[0]
    qacc, lam = sol[: m.nv], sol[m.nv :]
    k = JO.shape[0]
    return qacc, -lam[k : 2 * k]  # the hold at E pushes the robot with -w_e


@pytest.mark.parametrize("name", ["3+3", "uvms"])
def test_the_dynamic_torque_drives_the_planned_motion_forward(name) -> None:
    """The dynamic exact torque, applied open loop, moves the chain on its plan.

    MuJoCo's closed chain, held at O and E (:func:`_forward`), from a moving state:
    its joint and vehicle accelerations are the plan's, and the hold at E carries
    f_e. The static torque of the same state misses both.
    """
    rng = np.random.default_rng(31)
    if name == "uvms":
        robot: Any = SpatialDualArm.uvms()
        q = uvms_data.HOME + rng.normal(0, 0.2, 12)
        qd, qdd = _motion(robot, rng, 0.5)
        water, k = rng.normal(0, 0.4, 3), 6
        ref = urdf_dynamic_referee(robot, q)
    else:
        robot = _planar(name)
        q = random_configs(robot_33(), 1, seed=32)[0]
        qd, qdd = _motion(robot, rng)
        water, k = rng.normal(0, 0.4, 2), 3
        ref = planar_dynamic_referee(robot, q)
    f_e, w_d = rng.normal(0, 30, k), rng.normal(0, 60, k)
    ref.move(qd, qdd, water)
    ref.water = water
    plan = ref.d.qacc.copy()
    used = np.concatenate((ref.vehicle_dof, ref.joint_dof))
    tau = allocate(robot, q, f_e, w_d, "exact", qd=qd, qdd=qdd, water=water).tau
    qacc, w_e = _forward(ref, tau, w_d)
    np.testing.assert_allclose(qacc[used], plan[used], rtol=1e-6,
                               atol=1e-6 * np.abs(plan[used]).max())  # fmt: skip
    np.testing.assert_allclose(w_e, f_e, atol=1e-6 * np.abs(f_e).max())
    # The motion's loads matter: the static torque neither follows the plan nor delivers f_e.
    qacc, w_e = _forward(ref, allocate(robot, q, f_e, w_d, "exact").tau, w_d)
    assert np.abs(qacc[used] - plan[used]).max() > 1e-2 * np.abs(plan[used]).max()
    assert np.abs(w_e - f_e).max() > 1e-2 * np.abs(f_e).max()


# -- the robot's weight in the water -------------------------------------------


def test_the_net_weight_of_every_link_against_mujoco() -> None:
    """Gravity on, every body's buoyancy applied: the dynamic exact torque by the referee."""
    from dualarm_alloc.hydrodynamics import Gravity
    from dualarm_alloc.model import LinkMasses
    from mujoco_referee import with_gravity

    rho = 1025.0
    grav = Gravity((3.0, -9.81), rho=rho, volumes={"joint2": 0.0, "task_hand": 0.004})
    robot = DualArm.paper(masses=LinkMasses(hull_density=1100.0), gravity=grav)
    box = robot.vehicle
    vols = {"vehicle": box.width * box.length * box.height, "j2": 0.0, "task_hand": 0.004}
    rng = np.random.default_rng(41)
    f_e, w_d = rng.normal(0, 30, 3), rng.normal(0, 60, 3)
    for q in random_configs(robot_33(), 2, seed=42):
        for qd, qdd in ((np.zeros(6), np.zeros(6)), _motion(robot, rng)):
            ref = with_gravity(planar_dynamic_referee(robot, q), (3.0, -9.81, 0.0), vols, rho)
            Q = ref.move(qd, qdd)
            scale = max(1.0, float(np.abs(Q).max()))
            tau = allocate(robot, q, f_e, w_d, "exact", qd=qd, qdd=qdd).tau
            w_e, s, _, _ = ref.solve(tau, w_d)
            np.testing.assert_allclose(w_e, f_e, atol=REFEREE_TOL * scale)
            np.testing.assert_allclose(s, 0.0, atol=REFEREE_TOL * scale)
            if not qd.any():  # at rest: the weight counts without a motion, and it matters
                np.testing.assert_array_equal(tau, allocate(robot, q, f_e, w_d, "exact").tau)
                still = allocate(DualArm.paper(masses=LinkMasses(hull_density=1100.0)), q, f_e,
                                 w_d, "exact").tau  # fmt: skip
                assert np.abs(ref.solve(still, w_d)[1]).max() > 1.0
    # The UVMS: gravity in the clamp's axes, the RexROV's buoyancy at its centre of buoyancy.
    uv = SpatialDualArm.uvms()
    g = np.array([0.0, 0.0, -9.81])
    heavy = SpatialDualArm.from_urdf(
        uv.urdf, vehicle=uv.vehicle, clamp=uv.clamp, tool=uv.tool, point_b=uv.point_b,
        hydrodynamics=uv.hydrodynamics,
        gravity=Gravity(g, volumes={"left_arm/forearm": 0.002, "right_arm/upper_arm": 0.0}),
    )  # fmt: skip
    q = uvms_data.HOME + rng.normal(0, 0.2, 12)
    qd, qdd = _motion(heavy, rng, 0.5)
    f6, w6 = rng.normal(0, 50, 6), rng.normal(0, 100, 6)
    ref = urdf_dynamic_referee(heavy, q)
    Rc = ref.d.xmat[ref.m.body(heavy.clamp).id].reshape(3, 3)
    hyd = heavy.hydrodynamics
    lift = (heavy.vehicle, -hyd.buoyancy * (Rc @ g) / 9.81, np.asarray(hyd.centre_of_buoyancy))
    vols6 = {"left_arm/forearm": 0.002, "right_arm/upper_arm": 0.0}
    with_gravity(ref, Rc @ g, vols6, 1025.0, extra=(lift,))
    Q = ref.move(qd, qdd)
    scale = max(1.0, float(np.abs(Q).max()))
    tau = allocate(heavy, q, f6, w6, "exact", qd=qd, qdd=qdd).tau
    w_e, s, _, _ = ref.solve(tau, w6)
    np.testing.assert_allclose(w_e, f6, atol=REFEREE_TOL * scale)
    np.testing.assert_allclose(s, 0.0, atol=REFEREE_TOL * scale)
    with pytest.raises(InputError, match="gravity"):
        DualArm.paper(gravity=Gravity((0.0, 0.0, -9.81)))
    with pytest.raises(InputError, match="volumes"):
        Gravity((0.0, -9.81), volumes={"joint0": -1.0})
