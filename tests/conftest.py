"""Shared fixtures, random configurations and the named tolerances."""

from __future__ import annotations

import numpy as np
import pytest

from dualarm_alloc import DualArm, SingularConfigurationError
from dualarm_alloc.sim.mujoco_tools import choose_gl

# MuJoCo reads MUJOCO_GL once, when first imported (some tests import it directly):
# choose the offscreen OpenGL before any does, as the library would.
choose_gl()

#: Central finite differences with step FD_STEP have truncation error
#: ~ h^2 |f'''| ~ 1e-10 m for links of 0.3 m and rounding ~ eps/h ~ 1e-10.
FD_STEP = 1e-6
FD_TOL = 1e-8
#: Two independent linear solves of a well-conditioned statics problem
#: (condition < 1e4, wrenches ~ 1e2) agree to ~1e-12; we ask for 1e-9.
#: Used as an absolute tolerance in N and N·m, and scaled by the magnitude of
#: the wrench where random torques produce wrenches of 1e4 N.
STATICS_TOL = 1e-9
#: Identities that hold in exact arithmetic, checked in floating point.
EXACT_TOL = 1e-10
#: Random configurations must be this far from singular so that the checks
#: measure the code, not the conditioning.
COND_MAX = 1e4


def robot_33() -> DualArm:
    return DualArm.paper()


def robot_45() -> DualArm:
    """A 4-joint task arm and a 5-joint clamping arm (n = 9)."""
    return DualArm(
        clamp_hand=0.1,
        clamp_links=(0.30, 0.25, 0.20, 0.15),
        platform=0.25,
        task_links=(0.30, 0.20, 0.15),
        task_hand=0.1,
    )


ROBOTS = {"3+3": robot_33, "4+5": robot_45}


def random_configs(robot: DualArm, count: int, seed: int) -> list[np.ndarray]:
    """Seeded random joint vectors whose G_v and audit matrix are well conditioned."""
    rng = np.random.default_rng(seed)
    out: list[np.ndarray] = []
    while len(out) < count:
        q = rng.uniform(-np.pi, np.pi, robot.n_joints)
        try:
            kin = robot.kinematics(q)
        except SingularConfigurationError:
            continue
        M = np.hstack((kin.J_e.T, -kin.J_B.T))
        if np.linalg.cond(kin.G_v) < COND_MAX and np.linalg.cond(M) < COND_MAX:
            out.append(q)
    return out


@pytest.fixture(params=sorted(ROBOTS))
def robot(request: pytest.FixtureRequest) -> DualArm:
    return ROBOTS[request.param]()


EXAMPLE_Q = np.array([-1.1, -1.3, 1.0, np.pi / 2 - 0.6, -1.2, -0.9])
EXAMPLE_F_E = np.array([10.0, 50.0, 0.0])
EXAMPLE_W_D = np.array([150.0, -80.0, 12.0])


def pytest_terminal_summary(terminalreporter) -> None:
    """Report how many hypothesis cases the property tests tried."""
    import sys

    mod = sys.modules.get("test_properties")
    tried = getattr(mod, "TRIED", None)
    if tried:
        profile = mod.settings._current_profile  # type: ignore[union-attr]
        terminalreporter.write_line(
            f"hypothesis ({profile} profile) tried: "
            + ", ".join(f"{k} {v}" for k, v in tried.items())
        )
