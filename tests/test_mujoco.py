"""The statics audit refereed by MuJoCo (hard-constraint KKT on M and efc_J)."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import ROBOTS, random_configs
from dualarm_alloc import Limits, allocate, audit

pytest.importorskip("mujoco")
from mujoco_referee import referee

#: MuJoCo and the audit are two double-precision solves of the same statics.
REFEREE_TOL = 1e-8


@pytest.mark.parametrize("name", sorted(ROBOTS))
def test_audit_agrees_with_mujoco_on_random_cases(name) -> None:
    robot = ROBOTS[name]()
    rng = np.random.default_rng(60)
    for q in random_configs(robot, 10, seed=61):
        w_d = rng.normal(0, 100, 3)
        kin = robot.kinematics(q)
        if robot.n_joints == 6:
            tau = rng.normal(0, 30, 6)
        else:  # torques (S) can balance: from random wrenches
            tau = kin.J_e.T @ rng.normal(0, 50, 3) - kin.J_B.T @ (w_d + rng.normal(0, 50, 3))
        a = audit(robot, q, tau, w_d)
        qacc, w_e, w_O, kkt = referee(robot, q, tau, w_d + a.s)
        scale = max(1.0, float(np.abs(a.w_O).max()), float(np.abs(a.w_e).max()))
        assert kkt <= REFEREE_TOL * scale
        assert qacc <= REFEREE_TOL * scale  # in equilibrium once s is supplied
        np.testing.assert_allclose(w_e, a.w_e, atol=REFEREE_TOL * scale)
        np.testing.assert_allclose(w_O, a.w_O, atol=REFEREE_TOL * scale)


def test_without_s_the_platform_accelerates() -> None:
    robot = ROBOTS["3+3"]()
    q = random_configs(robot, 1, seed=62)[0]
    w_d = np.array([150.0, -80.0, 12.0])
    none = allocate(robot, q, np.array([10.0, 50.0, 0.0]), w_d, method="none")
    qacc, *_ = referee(robot, q, none.tau, w_d)  # s = -w_d is not supplied
    assert qacc > 1.0


def test_qp_torques_are_refereed_too() -> None:
    robot = ROBOTS["3+3"]()
    q = np.array([-1.1, -1.3, 1.0, np.pi / 2 - 0.6, -1.2, -0.9])
    f_e, w_d = np.array([10.0, 50.0, 0.0]), np.array([150.0, -80.0, 12.0])
    res = allocate(robot, q, f_e, w_d, method="qp", limits=Limits(20.0))
    qacc, w_e, w_O, _ = referee(robot, q, res.tau, w_d + res.audit.s)
    assert qacc <= 1e-8 * 200
    np.testing.assert_allclose(w_e, f_e, atol=1e-7)  # the task is delivered
    np.testing.assert_allclose(w_O, res.audit.w_O, atol=1e-7)
