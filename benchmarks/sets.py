"""Seeded scenario sets of the benchmark suite."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from dualarm_alloc._validate import FloatArray
from dualarm_alloc.allocate import allocate
from dualarm_alloc.exceptions import SingularConfigurationError
from dualarm_alloc.limits import Limits, Thrusters
from dualarm_alloc.model import DualArm
from dualarm_alloc.robot import Kinematics, Robot
from dualarm_alloc.statics import require_auditable

__all__ = ["SETS", "Case", "build_sets"]

SETS = (
    "paper_trajectory",
    "random_inactive",
    "bind_compensation",
    "bind_task",
    "near_singular",
    "thrusters",
    "robot_45",
    "uvms",
    "uvms_motion",
)


@dataclass(frozen=True, eq=False)
class Case:
    """One allocation problem of a set."""

    scenario: str
    index: int
    robot: Robot
    kin: Kinematics
    f_e: FloatArray
    w_d: FloatArray
    limits: Limits
    thrusters: Thrusters | None = None
    #: A robot in motion: ``(qd, qdd, water)``, and the inertial load it adds (the
    #: reference cascade and the metrics read it; each method computes its own).
    motion: tuple[FloatArray, FloatArray, FloatArray | None] | None = None
    load: Any = None


def _random_kin(robot: DualArm, rng: np.random.Generator, q5: float | None = None) -> Kinematics:
    while True:
        q = rng.uniform(-np.pi, np.pi, robot.n_joints)
        if q5 is not None:
            q[4] = q5
        try:
            kin = robot.kinematics(q)
            require_auditable(robot, kin)
        except SingularConfigurationError:
            continue
        if q5 is not None or np.linalg.cond(kin.G_v) < 1e3:
            return kin


def _random_case(
    name: str,
    index: int,
    robot: DualArm,
    rng: np.random.Generator,
    tau_max: Callable[[float], float],
    q5: Callable[[], float] | None = None,
    thrusters: Thrusters | None = None,
) -> Case:
    """A random configuration and wrenches; the limit is ``tau_max(max |tau*|)``."""
    kin = _random_kin(robot, rng, q5=None if q5 is None else q5())
    f_e, w_d = rng.normal(0, 30, 3), rng.normal(0, 100, 3)
    tau = allocate(robot, kin, f_e, w_d).tau
    lim = Limits(tau_max=tau_max(float(np.max(np.abs(tau)))))
    return Case(name, index, robot, kin, f_e, w_d, lim, thrusters)


def _by_status(
    robot: DualArm,
    rng: np.random.Generator,
    count: int,
    want: str,
    factor: tuple[float, float],
    name: str,
) -> list[Case]:
    out: list[Case] = []
    while len(out) < count:
        kin = _random_kin(robot, rng)
        f_e, w_d = rng.normal(0, 30, 3), rng.normal(0, 100, 3)
        tau = allocate(robot, kin, f_e, w_d).tau
        lim = Limits(tau_max=rng.uniform(*factor) * float(np.max(np.abs(tau))))
        if allocate(robot, kin, f_e, w_d, method="qp", limits=lim).status.value == want:
            out.append(Case(name, len(out), robot, kin, f_e, w_d, lim))
    return out


def build_sets(quick: bool = False, seed: int = 0) -> dict[str, list[Case]]:
    """Every scenario set; ``quick`` keeps a handful of cases per set."""
    from dualarm_alloc.scenario.run import ScenarioConfig, run_scenario

    robot = DualArm.paper()
    rng = np.random.default_rng(seed)
    n = 4 if quick else 40
    sets: dict[str, list[Case]] = {}
    traj = run_scenario(ScenarioConfig(steps=21 if quick else 201, seed=seed))
    lim = Limits(tau_max=traj.config.tau_max)
    sets["paper_trajectory"] = [
        Case(
            "paper_trajectory",
            k,
            robot,
            robot.kinematics(traj.q[k]),
            traj.f_e[k],
            traj.w_d[k],
            lim,
        )
        for k in range(len(traj.t))
    ]
    sets["random_inactive"] = [
        _random_case("random_inactive", k, robot, rng, lambda m: 2.0 * m + 1.0) for k in range(n)
    ]
    sets["bind_compensation"] = _by_status(
        robot, rng, n, "compensation_partial", (0.5, 0.95), "bind_compensation"
    )
    sets["bind_task"] = _by_status(robot, rng, n, "task_degraded", (0.05, 0.3), "bind_task")
    # The clamping elbow almost straight: G_v close to singular (condition 1e4-1e7).
    sets["near_singular"] = [
        _random_case(
            "near_singular",
            k,
            robot,
            rng,
            lambda m: 0.7 * m,
            q5=lambda: float(rng.choice([-1, 1]) * 10 ** rng.uniform(-6, -3)),
        )
        for k in range(n)
    ]
    sets["thrusters"] = [
        _random_case(
            "thrusters",
            k,
            robot,
            rng,
            lambda m: 0.5 * m,
            thrusters=Thrusters.planar(300.0, 60.0, cost=1e2),
        )
        for k in range(n)
    ]
    # Another shape: a 4-joint task arm and a 5-joint clamping arm, limits binding.
    robot_45 = DualArm(
        clamp_hand=0.1,
        clamp_links=(0.30, 0.25, 0.20, 0.15),
        platform=0.25,
        task_links=(0.30, 0.20, 0.15),
        task_hand=0.1,
    )
    sets["robot_45"] = _by_status(
        robot_45, rng, n, "compensation_partial", (0.5, 0.95), "robot_45"
    )
    uvms = _uvms_cases(rng, n)
    if uvms:
        sets["uvms"] = uvms
        sets["uvms_motion"] = _uvms_motion_cases(rng, n)
    return sets


def _uvms_motion_cases(rng: np.random.Generator, count: int) -> list[Case]:
    """The UVMS moving: states of the plate circle at 5x its speed, limits binding.

    Joints, rates, accelerations, task wrench and water from the simulation's
    plan (``task_duration = 2 s``), a random disturbance; the torque limit 0.6
    of the dynamic exact torque's largest, so that it binds.
    """
    from dualarm_alloc.dynamics import inertial_load
    from dualarm_alloc.sim.plans import spatial_plan
    from dualarm_alloc.spatial import SpatialDualArm

    robot = SpatialDualArm.uvms()
    _, ref = spatial_plan(robot, 2.0, 1e-3, 0, None, "weld", False, None, False, 2.0)
    ks = np.linspace(100, ref.steps - 100, count).astype(int)
    out: list[Case] = []
    assert ref.qdd is not None  # the plan has its accelerations
    for k in ks:
        q, qd, qdd, water = ref.q[k], ref.qd[k], ref.qdd[k], ref.water[k]
        kin = robot.kinematics(q)
        w_d = np.concatenate((rng.normal(0, 150, 3), rng.normal(0, 30, 3)))
        f_e = ref.f_e[k]
        tau = allocate(robot, kin, f_e, w_d, qd=qd, qdd=qdd, water=water).tau
        lim = Limits(0.6 * float(np.abs(tau).max()))
        load = inertial_load(robot, q, qd, qdd, water=water)
        out.append(Case("uvms_motion", len(out), robot, kin, f_e, w_d, lim,
                        motion=(qd, qdd, water), load=load))  # fmt: skip
    return out


def _uvms_cases(rng: np.random.Generator, count: int) -> list[Case]:
    """The shipped UVMS near its home, 6-D wrenches, the URDF's effort limits binding.

    Empty without Pinocchio (the extra ``urdf``).
    """
    try:
        from dualarm_alloc.spatial import SpatialDualArm, uvms
    except ImportError:  # pragma: no cover - the benchmark environment installs it
        return []
    try:
        robot = SpatialDualArm.uvms()
    except ImportError:  # pragma: no cover
        return []
    lim = Limits.from_urdf(robot)
    out: list[Case] = []
    while len(out) < count:
        kin = robot.kinematics(uvms.HOME + rng.normal(0.0, 0.25, robot.n_joints))
        try:
            require_auditable(robot, kin)
        except SingularConfigurationError:
            continue
        f_e = np.concatenate((rng.normal(0, 60, 3), rng.normal(0, 5, 3)))
        w_d = np.concatenate((rng.normal(0, 150, 3), rng.normal(0, 30, 3)))
        tau = allocate(robot, kin, f_e, w_d).tau
        if np.all(np.abs(tau) <= lim.tau_max):  # the limits must bind
            continue
        out.append(Case("uvms", len(out), robot, kin, f_e, w_d, lim))
    return out
