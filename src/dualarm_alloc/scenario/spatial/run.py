"""The spatial scenario's run: the motion, then every method allocated and audited along it.

:func:`spatial_plan` closes the loop on the plate circle at every step with the
smallest change of all joints (or of the tool arm alone, ``hold_vehicle``);
:func:`run_spatial` allocates and audits every method along it.

Methods: ``none``, ``paper`` (Eq. 10), ``exact``, ``qp`` (the URDF's effort
limits) and ``qp_thrusters`` (the same limits and the eight thrusters).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from time import perf_counter
from typing import TYPE_CHECKING, Any

import numpy as np

from ... import _validate as check
from ..._validate import FloatArray
from ...allocate import allocate
from ...exceptions import InputError
from ...limits import Limits, Thrusters
from ..current import _seed
from .current import Current3D
from .drag import FossenDamping
from .task import PlateCircle

if TYPE_CHECKING:
    from ...spatial.kinematics import SpatialKinematics
    from ...spatial.model import SpatialDualArm

__all__ = [
    "SPATIAL_METHODS",
    "SpatialConfig",
    "SpatialPlan",
    "SpatialResult",
    "run_spatial",
    "spatial_plan",
]

#: The methods run at every step of the spatial scenario.
SPATIAL_METHODS = ("none", "paper", "exact", "qp", "qp_thrusters")


@dataclass(frozen=True)
class SpatialConfig:
    """Settings of the spatial scenario (all SI).

    Parameters
    ----------
    duration : float
        Task time [s].
    steps : int
        Time steps (at least 2).
    seed : int
        Seed of the current.
    task : PlateCircle
        The path and the task wrench.
    current : Current3D
        The water.
    damping : FossenDamping
        The hull's damping.
    thrust_max : float
        Each thruster's largest thrust, either way [N].
    backend : str, optional
        QP backend (default the library's).
    """

    duration: float = 10.0
    steps: int = 201
    seed: int = 0
    task: PlateCircle = field(default_factory=PlateCircle)
    current: Current3D = field(default_factory=Current3D)
    damping: FossenDamping = field(default_factory=FossenDamping.rexrov)
    thrust_max: float = 2000.0
    backend: str | None = None

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "duration", check.scalar("duration", self.duration, positive=True)
        )
        if isinstance(self.steps, bool) or not isinstance(self.steps, (int, np.integer)):
            raise InputError("steps", f"expected an integer, got {self.steps!r}")
        if self.steps < 2:
            raise InputError("steps", f"needs at least 2 steps, got {self.steps}")
        _seed(self.seed)
        object.__setattr__(
            self, "thrust_max", check.scalar("thrust_max", self.thrust_max, positive=True)
        )


@dataclass
class SpatialResult:
    """Everything the spatial scenario computed, step by step.

    Arrays are over the steps ``k``: ``t`` (N,), ``q`` (N, n), ``X_e`` (N, 4, 4)
    the tool poses, ``f_e`` and ``w_d`` (N, 6), ``water`` (N, 3); and per
    method (dicts keyed by :data:`SPATIAL_METHODS`): ``tau`` (N, n), ``w_e``,
    ``s``, ``s_r`` (N, 6), ``u`` (N, m) or None, ``status`` (N,) strings.
    ``loop_error`` is the largest pose error of the closed loop [m or rad];
    ``points`` the joint positions (N, n, 3), ``p_b`` and ``R_b`` the vehicle.
    """

    config: SpatialConfig
    robot: SpatialDualArm
    limits: Limits
    thrusters: Thrusters
    t: FloatArray
    q: FloatArray
    X_e: FloatArray
    f_e: FloatArray
    w_d: FloatArray
    water: FloatArray
    points: FloatArray
    p_b: FloatArray
    R_b: FloatArray
    tau: dict[str, FloatArray]
    w_e: dict[str, FloatArray]
    s: dict[str, FloatArray]
    s_r: dict[str, FloatArray]
    u: dict[str, FloatArray | None]
    status: dict[str, list[str]]
    solver: dict[str, list[str]]
    loop_error: float
    elapsed: float

    def summary(self) -> dict[str, dict[str, float]]:
        """Per method: peak task error, peak ``|s_r|``, peak ``|tau| / limit``, steps met."""
        out: dict[str, dict[str, float]] = {}
        lim = np.asarray(self.limits.bounds(self.robot.n_joints)[1])
        scale_f = max(1.0, float(np.linalg.norm(self.f_e, axis=1).max()))
        for m in SPATIAL_METHODS:
            task = np.linalg.norm(self.w_e[m] - self.f_e, axis=1)
            left = np.linalg.norm(self.s_r[m], axis=1)
            wd = np.linalg.norm(self.w_d, axis=1)
            out[m] = {
                "task_error_max": float(task.max()),
                "s_r_max": float(left.max()),
                "tau_over_limit_max": float(np.max(np.abs(self.tau[m]) / lim)),
                "compensated_fraction": float(np.mean(left <= 1e-6 * np.maximum(1.0, wd))),
                "task_met_fraction": float(np.mean(task <= 1e-6 * scale_f)),
                "thrust_max": _peak(self.u[m]),
            }
        return out


def _peak(u: FloatArray | None) -> float:
    return 0.0 if u is None else float(np.abs(u).max())


def drag_along(damping: FossenDamping, robot: SpatialDualArm, t: FloatArray, Q: FloatArray,
               kins: list[SpatialKinematics], water: FloatArray) -> FloatArray:  # fmt: skip
    """The hull's damping at B along a motion ``Q`` (N, 6): the current and the vehicle's twist.

    The twist is ``J_B q̇``, ``q̇`` the motion's ``np.gradient`` over ``t``; ``water``
    (N, 3) the current's velocity [m/s] (world axes).
    """
    qdot = np.gradient(Q, t, axis=0)
    twist = np.einsum("kij,kj->ki", np.array([kin.J_B for kin in kins]), qdot)
    out: FloatArray = damping.wrenches_at_b(np.array([kin.R_b for kin in kins]), robot.point_b,
                                            water, twist)  # fmt: skip
    return out


def run_spatial(
    config: SpatialConfig | None = None,
    robot: SpatialDualArm | None = None,
    q0: Any = None,
    *,
    path: Any = None,
    thrusters: Thrusters | None = None,
    progress: Callable[[int, int], None] | None = None,
    dynamic: bool = False,
) -> SpatialResult:
    """Run the spatial scenario: close the loop on the path, allocate and audit every method.

    Parameters
    ----------
    config : SpatialConfig, optional
        Settings; default :class:`SpatialConfig()`.
    robot : SpatialDualArm, optional
        Default the shipped UVMS.
    q0 : (n,) array_like, optional
        Start configuration; default the UVMS's ``HOME``.
    path : (steps, n) array_like, optional
        Closed configurations to run along instead of the minimum-change motion
        (a planned motion, :func:`~dualarm_alloc.plan.plan_motion`); each is
        checked to put the tool on the task's pose.
    thrusters : Thrusters, optional
        The thrusters of ``qp_thrusters``; default the UVMS's eight within
        ``config.thrust_max``.
    progress : callable, optional
        Called as ``progress(done, total)`` after each step.
    dynamic : bool
        Allocate the robot in motion: every method carries the motion's inertial
        load (the rigid bodies, the hull's added mass and ``C_A`` in the water),
        its joint rates and accelerations ``np.gradient``'s of the path over the
        task's ``duration``. Default: the robot at rest at every step.

    Raises
    ------
    LoopClosureError
        If the path leaves the robot's reach (the step is named).
    """
    from ...spatial import uvms
    from ...spatial.model import SpatialDualArm

    cfg = SpatialConfig() if config is None else config
    rob = SpatialDualArm.uvms() if robot is None else robot
    t0 = perf_counter()
    plan = spatial_plan(cfg, rob, q0, path=path)
    t, Q, f_e, water, kins, worst = (
        plan.t,
        plan.q,
        plan.f_e,
        plan.water,
        plan.kins,
        plan.loop_error,
    )
    N, n = cfg.steps, rob.n_joints
    limits = Limits.from_urdf(rob)
    thrusters = uvms.thrusters(cfg.thrust_max) if thrusters is None else thrusters
    qdot = np.gradient(Q, t, axis=0)
    w_d = drag_along(cfg.damping, rob, t, Q, kins, water)
    motion: list[dict[str, FloatArray]] = [{} for _ in range(N)]
    if dynamic:
        qddot = np.gradient(qdot, t, axis=0)
        motion = [{"qd": qdot[k], "qdd": qddot[k], "water": water[k]} for k in range(N)]
    tau: dict[str, FloatArray] = {m: np.empty((N, n)) for m in SPATIAL_METHODS}
    w_e = {m: np.empty((N, 6)) for m in SPATIAL_METHODS}
    s = {m: np.empty((N, 6)) for m in SPATIAL_METHODS}
    s_r = {m: np.empty((N, 6)) for m in SPATIAL_METHODS}
    u: dict[str, FloatArray | None] = {m: None for m in SPATIAL_METHODS}
    u["qp_thrusters"] = np.empty((N, thrusters.m))
    status: dict[str, list[str]] = {m: [] for m in SPATIAL_METHODS}
    solver: dict[str, list[str]] = {m: [] for m in SPATIAL_METHODS}
    for k, kin in enumerate(kins):
        for m in SPATIAL_METHODS:
            if m in ("none", "paper", "exact"):
                res = allocate(rob, kin, f_e[k], w_d[k], method=m, **motion[k])
            else:
                res = allocate(
                    rob, kin, f_e[k], w_d[k], method="qp", limits=limits, backend=cfg.backend,
                    thrusters=thrusters if m == "qp_thrusters" else None, **motion[k],
                )  # fmt: skip
            a = res.audit
            tau[m][k], w_e[m][k], s[m][k] = res.tau, a.w_e, a.s
            s_r[m][k] = res.residuals.compensation
            if m == "qp_thrusters":
                u[m][k] = res.u  # type: ignore[index]
            status[m].append(res.status.value)
            solver[m].append(res.solver or "closed form")
        if progress is not None:
            progress(k + 1, N)
    return SpatialResult(
        config=cfg,
        robot=rob,
        limits=limits,
        thrusters=thrusters,
        t=t,
        q=Q,
        X_e=np.array([kin.X_e for kin in kins]),
        f_e=f_e,
        w_d=w_d,
        water=water,
        points=np.array([kin.joints for kin in kins]),
        p_b=np.array([kin.p_b for kin in kins]),
        R_b=np.array([kin.R_b for kin in kins]),
        tau=tau,
        w_e=w_e,
        s=s,
        s_r=s_r,
        u=u,
        status=status,
        solver=solver,
        loop_error=worst,
        elapsed=perf_counter() - t0,
    )


@dataclass(frozen=True, eq=False)
class SpatialPlan:
    """The planned run of the spatial scenario.

    Times, the closed configurations, the tool poses, the task wrench, the water
    velocity, their kinematics and the largest loop-closure error.
    """

    t: FloatArray
    q: FloatArray
    X_e: FloatArray
    f_e: FloatArray
    water: FloatArray
    kins: list[SpatialKinematics]
    loop_error: float


def spatial_plan(
    cfg: SpatialConfig,
    robot: SpatialDualArm,
    q0: Any = None,
    *,
    hold_vehicle: bool = False,
    path: Any = None,
) -> SpatialPlan:
    """The plate circle, closed at every step with the smallest change of all joints.

    With ``hold_vehicle`` only the tool arm moves: the vehicle and the clamping
    arm keep their start (what a dynamic run asks of a heavy vehicle). With
    ``path`` (steps, n), its configurations are taken instead, each checked
    to close on the task's pose (to 1e-8) from the same start as the
    minimum-change motion's.

    Raises
    ------
    LoopClosureError
        If the path leaves the robot's reach (the step is named), or a
        configuration of ``path`` does not close.
    InputError
        For a ``path`` of the wrong shape or with a non-finite entry.
    """
    from ...exceptions import LoopClosureError
    from ...spatial import uvms

    q = check.vector("q0", uvms.HOME if q0 is None else q0, robot.n_joints).copy()
    N = cfg.steps
    t = np.linspace(0.0, cfg.duration, N)
    kin0 = robot.kinematics(q)
    X_path, f_e = cfg.task.along(kin0.X_e, t / cfg.duration)
    water = cfg.current.velocity(t, cfg.seed, kin0.R_b)
    Q = np.empty((N, robot.n_joints))
    kins: list[SpatialKinematics] = []
    worst = 0.0
    moving = range(robot.n_task) if hold_vehicle else None
    given = None if path is None else check.matrix("path", path, (N, robot.n_joints))
    for k in range(N):
        if given is not None:
            q = given[k]
        else:
            try:
                q = robot.close_loop(q, X_path[k], joints=moving)
            except LoopClosureError as exc:
                raise type(exc)(f"step {k} (t = {t[k]:.3g} s): {exc}", *_loop_args(exc)) from exc
        kin = robot.kinematics(q)
        err = float(np.abs(kin.X_e - X_path[k]).max())
        if given is not None and err > 1e-8:
            raise LoopClosureError(f"path: step {k} (t = {t[k]:.3g} s) leaves the tool "
                                   f"{err:.3g} off the task's pose")  # fmt: skip
        worst = max(worst, err)
        Q[k] = q
        kins.append(kin)
    return SpatialPlan(t, Q, X_path, f_e, water, kins, worst)


def _loop_args(exc: Exception) -> tuple[Any, ...]:
    """The extra constructor arguments of a loop-closure error, to re-raise it with the step."""
    if hasattr(exc, "reach"):
        return (exc.distance, exc.reach)  # type: ignore[attr-defined]
    return (exc.residual, exc.iterations)  # type: ignore[attr-defined]
