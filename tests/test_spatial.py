"""Spatial robots from URDF: model, kinematics, audit, allocators, bad input.

The audit is refereed by MuJoCo loading the same URDF (a hard-constraint KKT
solve) and by a joint-by-joint balance built from MuJoCo's joint anchors and
axes; the Jacobians by finite differences of the forward kinematics; the QP
by the cvxpy + Clarabel reference cascade.
"""

from __future__ import annotations

import re
import sys

import numpy as np
import pytest

pytest.importorskip("pinocchio")

from dualarm_alloc import (
    Allocator,
    DualArm,
    ExtraNotInstalled,
    GeometryError,
    InputError,
    Limits,
    SingularConfigurationError,
    Thrusters,
    UnreachablePoseError,
    URDFError,
    WrenchLimits,
    allocate,
    allocate_batch,
    audit,
)
from dualarm_alloc.spatial import SpatialDualArm
from dualarm_alloc.spatial import uvms as uvms_data
from dualarm_alloc.statics import free_body_audit
from reference import reference_loop
from urdf_gen import generic_urdf

#: MuJoCo and the audit are two double-precision solves of the same statics.
REFEREE_TOL = 1e-8


def _generic(seed: int = 3, **kw) -> SpatialDualArm:
    return DualArm.from_urdf(
        generic_urdf(seed, **kw), vehicle="vehicle", clamp="clamp", tool="tool",
        point_b=[0.2, 0.1, -0.1],
    )  # fmt: skip


ROBOTS = {"uvms": SpatialDualArm.uvms, "generic": _generic}


def _case(robot, rng):
    q = rng.uniform(-1.2, 1.2, robot.n_joints)
    return q, rng.normal(0, 50, 6), rng.normal(0, 100, 6)


# -- the model ----------------------------------------------------------------


def test_uvms_model() -> None:
    robot = SpatialDualArm.uvms()
    assert robot.dim == 6 and DualArm.paper().dim == 3
    assert robot.n_joints == 12 and robot.n_task == 6 and robot.n_clamp == 6
    assert robot.joint_names[0] == "left_arm/azimuth"
    assert robot.joint_names[6] == "right_arm/azimuth"
    assert all(n.startswith("left_arm/") for n in robot.joint_names[:6])
    assert robot.continuous == (False,) * 5 + (True,) + (False,) * 5 + (True,)
    lim = Limits.from_urdf(robot)
    np.testing.assert_array_equal(lim.tau_max[:6], [200, 5000, 300, 1000, 50, 50])


def test_generic_model_locks_the_finger_and_merges_fixed_links() -> None:
    robot = _generic()
    assert "finger_joint" not in robot.joint_names
    assert robot.joint_names == tuple(f"tool_j{k}" for k in range(6)) + tuple(
        f"clamp_j{k}" for k in range(6)
    )
    assert robot.dependent == tuple(range(6, 12))
    # A URDF from a file, a pathlib path and a string give the same model.
    assert robot.urdf.lstrip().startswith("<?xml")


def test_from_file(tmp_path) -> None:
    path = tmp_path / "robot.urdf"
    path.write_text(generic_urdf(3))
    a = DualArm.from_urdf(path, vehicle="vehicle", clamp="clamp", tool="tool")
    b = DualArm.from_urdf(str(path), vehicle="vehicle", clamp="clamp", tool="tool")
    q = np.linspace(-1, 1, 12)
    np.testing.assert_array_equal(a.kinematics(q).J_e, b.kinematics(q).J_e)


# -- kinematics against finite differences of the forward kinematics --------


def _rotvec(R):
    from scipy.spatial.transform import Rotation

    return Rotation.from_matrix(R).as_rotvec()


@pytest.mark.parametrize("name", sorted(ROBOTS))
def test_held_jacobians_match_finite_differences(name) -> None:
    """With the clamp held (world = clamp frame), J_e and J_B are the rates of X_e and X_b."""
    robot = ROBOTS[name]()
    rng = np.random.default_rng(5)
    h = 1e-6
    for _ in range(3):
        q = rng.uniform(-1.5, 1.5, robot.n_joints)
        kin = robot.kinematics(q)
        for j in range(robot.n_joints):
            dq = np.zeros(robot.n_joints)
            dq[j] = h
            kp, km = robot.kinematics(q + dq), robot.kinematics(q - dq)
            for X, J in ((("X_e"), kin.J_e), (("X_b"), kin.J_B)):
                Xp, Xm = getattr(kp, X), getattr(km, X)
                v = (Xp[:3, 3] - Xm[:3, 3]) / (2 * h)
                w = _rotvec(Xp[:3, :3] @ Xm[:3, :3].T) / (2 * h)
                np.testing.assert_allclose(v, J[:3, j], atol=1e-7)
                np.testing.assert_allclose(w, J[3:, j], atol=1e-7)
    # B sits on the vehicle: the tool arm does not move it.
    assert np.abs(kin.J_B[:, : robot.n_task]).max() <= 1e-12


@pytest.mark.parametrize("name", sorted(ROBOTS))
def test_gamma_spans_the_null_space_of_J_e(name) -> None:
    robot = ROBOTS[name]()
    kin = robot.kinematics(np.random.default_rng(6).uniform(-1, 1, 12))
    assert np.abs(kin.J_e @ kin.Gamma).max() <= 1e-10
    np.testing.assert_allclose(kin.J_b, kin.J_B @ kin.Gamma)
    assert kin.Gamma.shape == (12, 6)


def test_close_loop_converges_with_minimum_change() -> None:
    robot = SpatialDualArm.uvms()
    q0 = uvms_data.HOME
    rng = np.random.default_rng(7)
    q_true = q0 + rng.normal(0, 0.05, 12)
    target = robot.tool_pose(q_true)
    q = robot.close_loop(q0, target)
    X = robot.tool_pose(q)
    np.testing.assert_allclose(X, target, atol=1e-9)
    # Minimum change: no farther from q0 than the configuration the pose came from.
    assert np.linalg.norm(q - q0) <= np.linalg.norm(q_true - q0) + 1e-9


def test_close_loop_out_of_reach_and_bad_input() -> None:
    robot = SpatialDualArm.uvms()
    far = robot.tool_pose(uvms_data.HOME)
    far[:3, 3] += [30.0, 0.0, 0.0]
    with pytest.raises(UnreachablePoseError, match="out of reach"):
        robot.close_loop(uvms_data.HOME, far)
    bad = np.eye(4)
    bad[:3, :3] *= 2.0
    with pytest.raises(GeometryError, match="rotation"):
        robot.close_loop(uvms_data.HOME, bad)
    with pytest.raises(InputError, match="q0"):
        robot.close_loop(np.zeros(5), np.eye(4))


# -- the audit, refereed ----------------------------------------------------


@pytest.mark.parametrize("name", sorted(ROBOTS))
def test_audit_agrees_with_mujoco_and_a_joint_by_joint_balance(name) -> None:
    pytest.importorskip("mujoco")
    from mujoco_referee import referee_urdf

    robot = ROBOTS[name]()
    rng = np.random.default_rng(8)
    for _ in range(5):
        q, _, w_d = _case(robot, rng)
        tau = rng.normal(0, 50, robot.n_joints)
        a = audit(robot, q, tau, w_d)
        qacc, w_e, w_O, kkt, axes = referee_urdf(robot, q, tau, w_d + a.s)
        scale = max(1.0, float(np.abs(a.w_O).max()), float(np.abs(a.w_e).max()))
        assert kkt <= REFEREE_TOL * scale
        assert qacc <= REFEREE_TOL * scale  # in equilibrium once s is supplied
        np.testing.assert_allclose(w_e, a.w_e, rtol=0, atol=REFEREE_TOL * scale)
        np.testing.assert_allclose(w_O, a.w_O, rtol=0, atol=REFEREE_TOL * scale)
        # Joint by joint: each joint carries the wrench of the support beyond it,
        # w_e for a tool-arm joint, w_O for a clamp-arm joint (MuJoCo's anchors and axes).
        kin = robot.kinematics(q)
        for k, jn in enumerate(robot.joint_names):
            anchor, axis, slide = axes[jn]
            w, at = (a.w_e, kin.p_e) if k < robot.n_task else (a.w_O, np.zeros(3))
            moment = w[3:] + np.cross(at - anchor, w[:3])
            carried = axis @ w[:3] if slide else axis @ moment
            assert abs(carried - tau[k]) <= REFEREE_TOL * scale


def test_without_s_the_vehicle_accelerates() -> None:
    pytest.importorskip("mujoco")
    from mujoco_referee import referee_urdf

    robot = SpatialDualArm.uvms()
    rng = np.random.default_rng(9)
    q, _, w_d = _case(robot, rng)
    tau = rng.normal(0, 50, 12)
    a = audit(robot, q, tau, w_d)
    assert np.linalg.norm(a.s) > 1.0
    qacc, *_ = referee_urdf(robot, q, tau, w_d)
    assert qacc > 1e-3


@pytest.mark.parametrize("name", sorted(ROBOTS))
def test_exact_delivers_f_e_with_s_zero_by_the_referee(name) -> None:
    pytest.importorskip("mujoco")
    from mujoco_referee import referee_urdf

    robot = ROBOTS[name]()
    rng = np.random.default_rng(10)
    for _ in range(3):
        q, f_e, w_d = _case(robot, rng)
        res = allocate(robot, q, f_e, w_d, method="exact")
        qacc, w_e, _, _, _ = referee_urdf(robot, q, res.tau, w_d)  # no s supplied
        scale = max(1.0, float(np.abs(f_e).max()), float(np.abs(w_d).max()))
        assert qacc <= REFEREE_TOL * scale * 10
        np.testing.assert_allclose(w_e, f_e, rtol=0, atol=REFEREE_TOL * scale)


def test_paper_delivers_the_predicted_wrench_not_f_e() -> None:
    """Eq. (10) balances the vehicle, but the tool delivers f_e + (J_e^T)^+ P J_B^T w_d."""
    robot = SpatialDualArm.uvms()
    rng = np.random.default_rng(11)
    q, f_e, w_d = _case(robot, rng)
    kin = robot.kinematics(q)
    res = allocate(robot, kin, f_e, w_d, method="paper")
    P = np.eye(12) - np.linalg.pinv(kin.J_e) @ kin.J_e
    np.testing.assert_allclose(res.tau, kin.J_e.T @ f_e - P @ kin.J_B.T @ w_d, atol=1e-9)
    np.testing.assert_allclose(res.audit.s, 0.0, atol=1e-9)
    predicted = f_e + np.linalg.pinv(kin.J_e.T) @ (kin.J_B.T @ w_d - P @ kin.J_B.T @ w_d)
    np.testing.assert_allclose(res.audit.w_e, predicted, atol=1e-8)
    assert np.linalg.norm(res.audit.w_e - f_e) > 1.0


def test_thrusters_from_layout_agree_with_mujoco() -> None:
    """s_r = s - B_u u, B_u turned by the vehicle's attitude: MuJoCo's forces at the thrusters."""
    pytest.importorskip("mujoco")
    from mujoco_referee import referee_urdf

    robot = SpatialDualArm.uvms()
    th = uvms_data.thrusters()
    rng = np.random.default_rng(12)
    q, _, w_d = _case(robot, rng)
    u = rng.uniform(-1500, 1500, th.m)
    kin = robot.kinematics(q)
    tau = rng.normal(0, 80, 12)
    a = audit(robot, kin, tau, w_d)
    # MuJoCo: the platform gets w_d + s_r at B and each thruster's force where it sits.
    s_r = a.s - th.matrix(kin) @ u
    dirs = th.B_u[:3].T
    forces = [(p, ui * d) for p, d, ui in zip(uvms_data.THRUSTER_POSITIONS, dirs, u, strict=True)]
    qacc, w_e, _, _, _ = referee_urdf(robot, q, tau, w_d + s_r, thrust_forces=forces)
    scale = max(1.0, float(np.abs(u).max()))
    assert qacc <= REFEREE_TOL * scale
    np.testing.assert_allclose(w_e, a.w_e, rtol=0, atol=REFEREE_TOL * scale)


def test_thrusters_from_layout_by_hand() -> None:
    th = Thrusters.from_layout([[1.0, 0.0, 0.0]], [[0.0, 2.0, 0.0]], -10, 10, point_b=[0, 0, 0])
    np.testing.assert_allclose(th.B_u[:, 0], [0, 1, 0, 0, 0, 1])
    assert th.frame == "vehicle"
    with pytest.raises(InputError, match="non-zero"):
        Thrusters.from_layout([[1.0, 0.0, 0.0]], [[0.0, 0.0, 0.0]], -1, 1)


# -- allocators on spatial robots ------------------------------------------


@pytest.mark.parametrize("name", sorted(ROBOTS))
@pytest.mark.parametrize("with_thrusters", [False, True])
def test_qp_matches_the_reference_cascade_level_by_level(name, with_thrusters) -> None:
    robot = ROBOTS[name]()
    th = uvms_data.thrusters(800.0, cost=1e-3) if with_thrusters else None
    rng = np.random.default_rng(13)
    for _ in range(3):
        q, f_e, w_d = _case(robot, rng)
        kin = robot.kinematics(q)
        tau_star = allocate(robot, kin, f_e, w_d).tau
        hi = 0.5 * np.abs(tau_star).max() * np.ones(12)
        lim = Limits(tau_max=hi)
        res = allocate(robot, kin, f_e, w_d, method="qp", limits=lim, thrusters=th)
        norms, _ = reference_loop(kin, f_e, w_d, -hi, hi, thrusters=th)
        got = {lv.name: float(np.linalg.norm(lv.value)) for lv in res.levels}
        for level in ("task", "compensation", "effort"):
            assert got[level] <= norms[level] + 1e-8 * max(1.0, norms[level]), level
        assert np.all(np.abs(res.tau) <= hi + 1e-9)
        # The result's wrenches are the audit's.
        a = audit(robot, kin, res.tau, w_d)
        np.testing.assert_allclose(res.audit.w_e, a.w_e)


def test_every_backend_and_the_paper_statics_on_a_spatial_robot() -> None:
    from dualarm_alloc import available_backends

    robot = SpatialDualArm.uvms()
    rng = np.random.default_rng(14)
    q, f_e, w_d = _case(robot, rng)
    kin = robot.kinematics(q)
    lim = Limits(tau_max=0.5 * np.abs(allocate(robot, kin, f_e, w_d).tau).max())
    ref = allocate(robot, kin, f_e, w_d, method="qp", limits=lim)
    shipped = ("native", "daqp", "osqp", "qpsolvers", "cvxpy")  # not the tests' own
    for b in [b for b in shipped if b in available_backends()]:
        res = allocate(robot, kin, f_e, w_d, method="qp", limits=lim, backend=b)
        task = np.linalg.norm(res.audit.w_e - f_e)
        assert task <= np.linalg.norm(ref.audit.w_e - f_e) + 1e-4 * max(1.0, task), b
    res = allocate(robot, kin, f_e, w_d, method="qp", statics="paper")
    np.testing.assert_allclose(res.tau, allocate(robot, kin, f_e, w_d, "paper").tau, atol=1e-7)
    weighted = allocate(robot, kin, f_e, w_d, method="qp", limits=lim, priority="weighted")
    assert np.all(np.abs(weighted.tau) <= lim.tau_max + 1e-9)


def test_task_band_and_contact_limits_on_a_spatial_robot() -> None:
    robot = SpatialDualArm.uvms()
    rng = np.random.default_rng(15)
    q, _, w_d = _case(robot, rng)
    kin = robot.kinematics(q)
    f_e = np.array([0.0, 0.0, -150.0, 0.0, 0.0, 0.0])
    contact = WrenchLimits.contact(0.4, [0, 0, -1], half_size=(0.05, 0.05), torsion=0.02)
    assert np.all(contact.G @ f_e <= contact.h + 1e-12)  # pressing straight is inside
    slip = np.array([100.0, 0.0, -150.0, 0.0, 0.0, 0.0])
    assert np.any(contact.G @ slip > contact.h)  # 100 N sideways on 150 N at mu 0.4 is not
    band = np.array([5.0, 5.0, 5.0, 1.0, 1.0, 1.0])
    lim = Limits(tau_max=0.6 * np.abs(allocate(robot, kin, f_e, w_d).tau).max())
    res = allocate(
        robot, kin, f_e, w_d, method="qp", limits=lim, task_band=band, contact_limits=contact
    )
    w_e = res.audit.w_e
    assert np.all(contact.G @ w_e <= contact.h + 1e-6 * max(1.0, np.abs(contact.h).max()))
    clamp = WrenchLimits.box(-4000 * np.ones(6), 4000 * np.ones(6))
    res = allocate(robot, kin, f_e, w_d, method="qp", limits=lim, clamp_limits=clamp)
    assert np.all(np.abs(res.audit.w_O) <= 4000 + 1e-6)
    with pytest.raises(InputError, match="task_band"):
        allocate(robot, kin, f_e, w_d, method="qp", limits=lim, task_band=[1.0, 1.0, 1.0])
    with pytest.raises(InputError, match="thrusters"):
        allocate(robot, kin, f_e, w_d, method="qp", thrusters=Thrusters.planar(10.0, 1.0))


def test_allocator_and_batch_equal_allocate_on_a_spatial_robot() -> None:
    robot = SpatialDualArm.uvms()
    rng = np.random.default_rng(16)
    cases = [_case(robot, rng) for _ in range(4)]
    Q = np.array([c[0] for c in cases])
    F = np.array([c[1] for c in cases])
    D = np.array([c[2] for c in cases])
    lim = Limits.from_urdf(robot)
    alloc = Allocator(robot, "qp", limits=lim)
    for method in ("exact", "paper", "none"):
        batch = allocate_batch(robot, Q, F, D, method=method)
        for k in range(len(cases)):
            one = allocate(robot, Q[k], F[k], D[k], method=method)
            np.testing.assert_allclose(batch.tau[k], one.tau, atol=1e-9)
            np.testing.assert_allclose(batch.w_e[k], one.audit.w_e, atol=1e-7)
            np.testing.assert_allclose(batch.w_O[k], one.audit.w_O, atol=1e-6)
    batch = allocate_batch(robot, Q, F, D, method="qp", limits=lim)
    for k in range(len(cases)):
        one = allocate(robot, Q[k], F[k], D[k], method="qp", limits=lim)
        np.testing.assert_allclose(alloc(Q[k], F[k], D[k]).tau, one.tau, atol=1e-9)
        np.testing.assert_allclose(batch.tau[k], one.tau, atol=1e-9)


# -- bad input ----------------------------------------------------------------


def _swap(text: str, old: str, new: str) -> str:
    assert old in text
    return text.replace(old, new)


def test_bad_urdfs_raise_typed_errors(tmp_path) -> None:
    good = generic_urdf(3)
    kw = dict(vehicle="vehicle", clamp="clamp", tool="tool")
    with pytest.raises(URDFError, match="'nowhere' is not in the URDF"):
        DualArm.from_urdf(good, vehicle="vehicle", clamp="nowhere", tool="tool")
    with pytest.raises(URDFError, match="same chain"):
        DualArm.from_urdf(good, vehicle="vehicle", clamp="finger", tool="tool")
    with pytest.raises(URDFError, match="not below the vehicle"):
        DualArm.from_urdf(good, vehicle="tool_link2", clamp="clamp", tool="tool")
    with pytest.raises(URDFError, match="malformed XML"):
        DualArm.from_urdf("<robot name='x'><link name='a'></robot>", **kw)
    with pytest.raises(URDFError, match="not <robot>"):
        DualArm.from_urdf("<sdf/>", **kw)
    with pytest.raises(FileNotFoundError, match="not found"):
        DualArm.from_urdf(tmp_path / "missing.urdf", **kw)
    assert issubclass(URDFError, ValueError)
    # A floating joint on a chain: the loop cannot take it.
    floating = _swap(good, 'name="clamp_j2" type="revolute"', 'name="clamp_j2" type="floating"')
    with pytest.raises(URDFError, match="clamp_j2"):
        DualArm.from_urdf(floating, **kw)
    # A link with two parents is not a tree (a kinematic loop in the URDF).
    loop = good.replace(
        "</robot>",
        '<joint name="loop" type="fixed"><parent link="tool"/>'
        '<child link="clamp"/></joint></robot>',
    )
    with pytest.raises(URDFError):
        DualArm.from_urdf(loop, **kw)
    # Too few joints: statically indeterminate.
    with pytest.raises(GeometryError, match="indeterminate"):
        DualArm.from_urdf(generic_urdf(3, n_tool=5), **kw)
    # Effort limits: urdfdom itself refuses a <limit> without effort; a continuous
    # joint may have no <limit> at all, and then the library has none to read.
    with pytest.raises(URDFError, match="no effort"):
        DualArm.from_urdf(_swap(good, 'effort="', 'notaneffort="'), **kw)
    i = good.index('name="tool_j2" type="continuous"')
    j = good.index("</joint>", i)
    block = good[i:j]
    no_limit = good.replace(block, block[: block.index("<limit")])
    robot = DualArm.from_urdf(no_limit, **kw)
    with pytest.raises(URDFError, match="no effort limit"):
        Limits.from_urdf(robot)
    text = generic_urdf(3)
    start = text.index('effort="', text.index('name="tool_j0"'))
    end = text.index('"', start + len('effort="'))
    zero = DualArm.from_urdf(text[:start] + 'effort="0' + text[end:], **kw)
    with pytest.raises(URDFError, match="must be positive"):
        Limits.from_urdf(zero)
    with pytest.raises(InputError, match="URDF"):
        Limits.from_urdf(DualArm.paper())


def test_bad_calls_on_a_spatial_robot() -> None:
    robot = SpatialDualArm.uvms()
    q = uvms_data.HOME
    with pytest.raises(InputError, match="q"):
        robot.kinematics(np.zeros(11))
    with pytest.raises(InputError, match="q"):
        robot.kinematics(np.full(12, np.nan))
    with pytest.raises(InputError, match="f_e"):
        allocate(robot, q, np.zeros(3), np.zeros(6))
    with pytest.raises(InputError, match="w_d"):
        allocate(robot, q, np.zeros(6), np.zeros(3), method="qp")
    with pytest.raises(GeometryError, match="planar"):
        free_body_audit(robot, q, np.zeros(12), np.zeros(6))


def test_a_singular_spatial_audit_is_refused() -> None:
    """Two tool joints on one axis: J_e loses rank everywhere, the audit is singular."""
    text = generic_urdf(3)
    i = text.index('name="tool_j1"')
    j = text.index("</joint>", i)
    block = text[i:j]
    origin = block[block.index("<origin") : block.index("/>", block.index("<origin")) + 2]
    axis = block[block.index("<axis") : block.index("/>", block.index("<axis")) + 2]
    same = block.replace(origin, '<origin xyz="0 0 0" rpy="0 0 0"/>').replace(
        axis, '<axis xyz="1 0 0"/>'
    )
    i0 = text.index('name="tool_j0"')
    block0 = text[i0 : text.index("</joint>", i0)]
    axis0 = block0[block0.index("<axis") : block0.index("/>", block0.index("<axis")) + 2]
    text = text.replace(block0, block0.replace(axis0, '<axis xyz="1 0 0"/>')).replace(block, same)
    robot = DualArm.from_urdf(text, vehicle="vehicle", clamp="clamp", tool="tool")
    q = np.full(12, 0.3)
    with pytest.raises(SingularConfigurationError):
        allocate(robot, q, np.zeros(6), np.zeros(6))
    with pytest.raises(SingularConfigurationError):
        audit(robot, q, np.zeros(12), np.zeros(6))


def test_missing_pinocchio_gives_the_pip_hint(monkeypatch) -> None:
    monkeypatch.setitem(sys.modules, "pinocchio", None)
    with pytest.raises(ExtraNotInstalled, match=r"pip install 'dualarm_alloc\[urdf\]'"):
        DualArm.from_urdf(generic_urdf(3), vehicle="vehicle", clamp="clamp", tool="tool")
    assert issubclass(ExtraNotInstalled, ImportError)


def test_rate_and_asymmetric_limits_on_a_spatial_robot() -> None:
    """The rate box around tau_prev and an asymmetric box hold; the reference agrees."""
    robot = SpatialDualArm.uvms()
    rng = np.random.default_rng(17)
    q, f_e, w_d = _case(robot, rng)
    kin = robot.kinematics(q)
    effort = Limits.from_urdf(robot).tau_max
    lo, hi = -0.3 * effort, 0.8 * effort
    tau_prev = allocate(robot, kin, f_e, w_d, method="qp", limits=Limits(hi, lo)).tau
    rate = 0.05 * effort
    lim = Limits(tau_max=hi, tau_min=lo, rate=rate)
    res = allocate(robot, kin, 1.3 * f_e, 1.5 * w_d, method="qp", limits=lim, tau_prev=tau_prev)
    box_lo = np.maximum(lo, tau_prev - rate)
    box_hi = np.minimum(hi, tau_prev + rate)
    assert np.all(res.tau >= box_lo - 1e-9) and np.all(res.tau <= box_hi + 1e-9)
    norms, _ = reference_loop(kin, 1.3 * f_e, 1.5 * w_d, box_lo, box_hi)
    got = {lv.name: float(np.linalg.norm(lv.value)) for lv in res.levels}
    for level in ("task", "compensation", "effort"):
        assert got[level] <= norms[level] + 1e-8 * max(1.0, norms[level]), level


def test_urdf_joints_are_read_strictly(tmp_path) -> None:
    """A zero axis, a negative effort, a mimic on a chain, two parents, a directory."""
    text = generic_urdf(3)
    kw = {"vehicle": "vehicle", "clamp": "clamp", "tool": "tool"}
    j = '<joint name="tool_j1" type="revolute">'
    assert j in text
    i = text.index(j)
    k = text.index("</joint>", i)
    joint = text[i:k]
    zero = text[:i] + re.sub(r'<axis xyz="[^"]*"/>', '<axis xyz="0 0 0"/>', joint) + text[k:]
    with pytest.raises(URDFError, match=r"tool_j1.*axis"):
        DualArm.from_urdf(zero, **kw)
    neg = text[:i] + joint.replace('effort="', 'effort="-') + text[k:]
    with pytest.raises(URDFError, match=r"tool_j1.*effort"):
        DualArm.from_urdf(neg, **kw)
    mimic = text[:i] + joint + '<mimic joint="tool_j0" multiplier="1"/>' + text[k:]
    with pytest.raises(URDFError, match=r"tool_j1.*mimic"):
        DualArm.from_urdf(mimic, **kw)
    # A mimic off the chains is locked like any other joint: it loads.
    f = '<joint name="finger_joint" type="revolute">'
    fi = text.index(f) + len(f)
    off = text[:fi] + '<mimic joint="tool_j0"/>' + text[fi:]
    assert DualArm.from_urdf(off, **kw).n_joints == 12
    two = text.replace("</robot>", '<joint name="extra" type="fixed"><parent link="camera"/>'
                       '<child link="tool_link3"/></joint></robot>')  # fmt: skip
    with pytest.raises(URDFError, match="two parents"):
        DualArm.from_urdf(two, **kw)
    with pytest.raises(URDFError, match="directory"):
        DualArm.from_urdf(tmp_path, **kw)
