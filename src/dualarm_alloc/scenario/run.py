"""The paper's scenario (Sect. 4), end to end: motion, current, drag, five allocators.

:func:`run_scenario` is the main run: every method allocated and audited at
every step. :func:`size_sweep` (the paper's Fig. 7) and :func:`seed_spread`
(the same figures over many current seeds) share its motion
(:func:`motion`) and disturbance (:func:`disturbance_along`), and compute
their closed-form torques with :func:`~dualarm_alloc.batch.allocate_batch`.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from time import perf_counter
from typing import Any

import numpy as np

from .. import _validate as check
from .._validate import FloatArray
from ..allocate import allocate
from ..exceptions import InputError
from ..kinematics import chain_points
from ..limits import Limits
from ..model import DualArm
from .current import CurrentModel, CurrentSeries
from .drag import Drag
from .task import ArcTask, follow_path, park_path, vehicle_step

__all__ = [
    "METHODS",
    "PAPER_PEAK_FORCE",
    "ScenarioConfig",
    "ScenarioResult",
    "calibrate_current",
    "closed_form_summary",
    "disturbance_along",
    "motion",
    "run_scenario",
    "seed_spread",
    "size_sweep",
]

#: Paper Sect. 4.3: the largest disturbance force at B.
PAPER_PEAK_FORCE = 201.07
#: Paper Sect. 4.3: the largest additional joint torque of Eq. (10).
PAPER_PEAK_ADDED_TORQUE = 19.43
#: Paper Fig. 7: the size factors.
PAPER_SIZE_FACTORS = (0.5, 0.75, 1.0, 1.25, 1.5, 1.75, 2.0)
#: The five methods run at every step: four allocators, and "thrusters" (the
#: arms do the task only, as "none", and the vehicle's thrusters cancel w_d).
METHODS = ("none", "paper", "exact", "qp", "thrusters")
#: What produced a row of the scenario table when no QP solver was involved.
CLOSED_FORM = "closed form"
#: Seeds of the spread: 0 .. SPREAD_SEEDS - 1.
SPREAD_SEEDS = 20
#: Our initial configuration (the worked example of docs/design.md): the paper gives none.
DEFAULT_Q0 = (-1.1, -1.3, 1.0, math.pi / 2 - 0.6, -1.2, -0.9)

COLUMNS = (
    "step",
    "t",
    "method",
    "status",
    "solver",
    "tau_0",
    "tau_1",
    "tau_2",
    "tau_3",
    "tau_4",
    "tau_5",
    "w_e_x",
    "w_e_y",
    "w_e_m",
    "fe_paper_x",
    "fe_paper_y",
    "fe_paper_m",
    "s_x",
    "s_y",
    "s_m",
    "w_O_x",
    "w_O_y",
    "w_O_m",
    "w_d_x",
    "w_d_y",
    "w_d_m",
    "f_e_x",
    "f_e_y",
    "f_e_m",
    "speed",
    "angle",
    "tau_max_abs",
    "added_tau_max_abs",
    "thrust_force",
    "thrust_moment",
    "solve_us",
)


@dataclass(frozen=True)
class ScenarioConfig:
    """Everything a run depends on; every default is documented in the report.

    Parameters
    ----------
    steps : int
        Time samples over the task's duration (dt = duration / (steps - 1)),
        at least 2. The current is drawn on its own fixed grid, so the step
        count changes the resolution, not the disturbance.
    seed : int
        Seed of the current.
    size_factor : float
        Paper Fig. 7's size factor of the arms.
    q0 : sequence of float
        Initial joint angles [rad] (ours: the worked example of docs/design.md).
    task : ArcTask
        The arc and its wrench.
    current : CurrentModel
        Speed and side angle processes, before calibration.
    drag : Drag
        Water density and drag coefficient.
    peak_force : float or None
        Calibrate the current speed so that the largest force at B is this
        [N] (paper: 201.07); ``None`` keeps ``current`` as given.
    current_scale : float or None
        A fixed speed factor instead of calibrating (the sweep passes the
        main run's, so that every size sees the same current).
    tau_max : float
        Torque limit of the ``qp`` method [N·m].
    backend : str or None
        QP backend of the ``qp`` method.
    vehicle_offset : (2,) sequence of float
        Where the vehicle sits at the start, as B's offset ``(dx, dy)`` [m] in
        world axes from where ``q0`` puts it, its angle kept; the work piece
        (the arc) stays where ``q0`` puts the hand. ``(0, 0)``: ``q0`` itself.
    park_vehicle : bool
        Hold the vehicle still along the path (the task arm alone follows the
        arc, the clamping arm stays put) instead of the paper's minimum change
        of all joints.
    task_duration : float or None
        ``None`` (the paper's): the robot at rest at every step, the arc's 10 s
        only the current's clock. A duration [s]: the arc takes that long, and
        every allocation and audit carries the motion's inertial load (the
        joints' rates and accelerations along the path, the water for the added
        mass; :mod:`dualarm_alloc.dynamics`, the extra ``urdf``). The size sweep
        and the seed spread stay at rest.
    """

    steps: int = 1001
    seed: int = 0
    size_factor: float = 1.0
    q0: Sequence[float] = DEFAULT_Q0
    task: ArcTask = field(default_factory=ArcTask)
    current: CurrentModel = field(default_factory=CurrentModel)
    drag: Drag = field(default_factory=Drag)
    peak_force: float | None = PAPER_PEAK_FORCE
    current_scale: float | None = None
    tau_max: float = 40.0
    backend: str | None = None
    vehicle_offset: Sequence[float] = (0.0, 0.0)
    park_vehicle: bool = False
    task_duration: float | None = None

    def __post_init__(self) -> None:
        if self.task_duration is not None:
            T = check.scalar("task_duration", self.task_duration, positive=True)
            object.__setattr__(self, "task_duration", T)
            object.__setattr__(self, "task", replace(self.task, duration=T))
        object.__setattr__(
            self,
            "vehicle_offset",
            tuple(check.vector("vehicle_offset", self.vehicle_offset, 2).tolist()),
        )
        if not isinstance(self.park_vehicle, (bool, np.bool_)):
            raise InputError("park_vehicle", f"expected a bool, got {self.park_vehicle!r}")
        if isinstance(self.steps, bool) or not isinstance(self.steps, (int, np.integer)):
            raise InputError("steps", f"expected an integer, got {self.steps!r}")
        if self.steps < 2:
            raise InputError("steps", f"need at least 2 time steps, got {self.steps}")
        check.scalar("size_factor", self.size_factor, positive=True)
        check.scalar("tau_max", self.tau_max, positive=True)


@dataclass(frozen=True, eq=False)
class Motion:
    """The task path and the joint motion along it; the current does not change it.

    Attributes
    ----------
    robot : DualArm
        The (scaled) robot.
    t : (N,) ndarray
        Time [s].
    q : (N, n) ndarray
        Closed configurations, each the nearest to the previous one [rad].
    poses : (N, 3) ndarray
        Task-hand poses ``(x, y, theta)`` [m, m, rad].
    f_e : (N, 3) ndarray
        Task wrench at E [N, N, N·m].
    current_scale : float or None
        The current's speed factor a planned motion was planned against (its
        minimum-change motion's calibration): :func:`disturbance_along` keeps
        it. None: a motion that calibrates its own.
    kind : str
        ``"min_change"`` (the paper's), ``"parked"`` (the vehicle held), or
        ``"planned"`` (:meth:`dualarm_alloc.plan.PlannedMotion.as_motion`).
    """

    robot: DualArm
    t: FloatArray
    q: FloatArray
    poses: FloatArray
    f_e: FloatArray
    current_scale: float | None = None
    kind: str = "min_change"


@dataclass(frozen=True, eq=False)
class ScenarioResult:
    """A finished run: its configuration, trajectory, disturbance and table.

    ``motion`` is the kind of joint motion it ran along (:attr:`Motion.kind`).
    """

    config: ScenarioConfig
    robot: DualArm
    t: FloatArray
    q: FloatArray
    poses: FloatArray
    f_e: FloatArray
    current: CurrentSeries
    w_d: FloatArray
    current_scale: float
    rows: list[dict[str, Any]]
    elapsed: float
    motion: str = "min_change"

    def column(self, method: str, name: str) -> FloatArray:
        """One column of the table for one method, in step order."""
        return np.array([r[name] for r in self.rows if r["method"] == method], dtype=float)


def motion(config: ScenarioConfig) -> Motion:
    """The task path of ``config`` and the minimum-change joint motion that follows it.

    (Or the parked one, with ``config.park_vehicle``; a planned motion is
    :func:`dualarm_alloc.plan.plan_motion`'s, run with ``run_scenario(config,
    path=plan.as_motion())``.)
    """
    robot = DualArm.paper().scaled(config.size_factor)
    t = np.linspace(0.0, config.task.duration, config.steps)
    q0 = np.asarray(config.q0, dtype=float)
    poses = config.task.poses(robot.task_pose(q0), t)
    if config.park_vehicle or any(config.vehicle_offset):
        x_b = chain_points(robot.chain, q0)[2]
        x_b[:2] += config.vehicle_offset
        start = vehicle_step(robot, q0, poses[0], x_b)
        if config.park_vehicle:
            q = park_path(robot, start, poses, x_b)
        else:
            q = follow_path(robot, start, poses)
    else:
        q = follow_path(robot, q0, poses)
    kind = "parked" if config.park_vehicle else "min_change"
    return Motion(robot, t, q, poses, config.task.wrenches(poses), kind=kind)


def disturbance(robot: DualArm, q: FloatArray, current: CurrentSeries, drag: Drag) -> FloatArray:
    """Drag wrench at B for every configuration of the trajectory [N, N, N·m]."""
    from ..batch import batch_kinematics

    x_b = batch_kinematics(robot, q, nullspace=False)["x_b"]
    return drag.wrenches_at_b(robot.vehicle, x_b, current.speed, current.angle)


def calibrate_current(w_d: FloatArray, peak_force: float) -> float:
    """Speed factor that makes the largest force at B equal ``peak_force``.

    Drag is quadratic in the speed, so the factor is the square root of the
    force ratio, and the calibrated peak equals the target to rounding.
    """
    peak = float(np.max(np.hypot(w_d[:, 0], w_d[:, 1])))
    return math.sqrt(peak_force / peak)


def disturbance_along(
    config: ScenarioConfig, path: Motion, seed: int, current_scale: float | None = None
) -> tuple[CurrentSeries, FloatArray, float]:
    """The current of ``seed`` along ``path``, its drag at B, and the speed factor used.

    The factor is ``current_scale`` if given, else the path's own (a planned
    path's, see :attr:`Motion.current_scale`), else the one that calibrates the
    peak force to ``config.peak_force`` (1 when that is ``None``).
    """
    current = config.current.sample(path.t, seed)
    w_d1 = disturbance(path.robot, path.q, current, config.drag)
    if current_scale is None:
        current_scale = path.current_scale
    if current_scale is not None:
        scale = current_scale
    elif config.peak_force is not None:
        scale = calibrate_current(w_d1, config.peak_force)
    else:
        scale = 1.0
    return CurrentSeries(current.t, current.speed * scale, current.angle), w_d1 * scale**2, scale


def added_torque(tau: FloatArray, tau_none: FloatArray) -> FloatArray:
    """Per-step largest |added torque| over the joints, against the task torque [N·m]."""
    out: FloatArray = np.max(np.abs(tau - tau_none), axis=-1)
    return out


def closed_form_summary(path: Motion, w_d: FloatArray) -> dict[str, float]:
    """Fig. 7's numbers and the closed forms' peaks along ``path`` under ``w_d``.

    Returns the mean absolute task torque (``J_e^T f_e``) over steps and
    joints, the mean and largest absolute added torque of Eq. (10) and of the
    exact torque [N·m], Eq. (10)'s largest audited task-force error [N] and
    the largest force at B [N].
    """
    from ..batch import allocate_batch

    runs = {
        m: allocate_batch(path.robot, path.q, path.f_e, w_d, method=m)
        for m in ("none", "paper", "exact")
    }
    none = runs["none"].tau
    out = {"task_tau_mean": float(np.mean(np.abs(none)))}
    for m in ("paper", "exact"):
        out[f"{m}_added_mean"] = float(np.mean(np.abs(runs[m].tau - none)))
        out[f"{m}_added_max"] = float(np.max(added_torque(runs[m].tau, none)))
    err = runs["paper"].w_e[:, :2] - path.f_e[:, :2]
    out["paper_task_error_max"] = float(np.max(np.hypot(err[:, 0], err[:, 1])))
    out["peak_force_b"] = float(np.max(np.hypot(w_d[:, 0], w_d[:, 1])))
    return out


def _row(
    step: int,
    t: float,
    method: str,
    res: Any,
    tau_none: FloatArray,
    f_e: FloatArray,
    w_d: FloatArray,
    speed: float,
    angle: float,
    thrust: FloatArray | None,
) -> dict[str, Any]:
    a = res.audit
    fe_paper = res.residuals.task_paper + f_e
    row: dict[str, Any] = {
        "step": step,
        "t": t,
        "method": method,
        "status": res.status.value,
        "solver": res.solver or CLOSED_FORM,
    }
    for i, v in enumerate(res.tau.tolist()):
        row[f"tau_{i}"] = v
    for prefix, vec in (
        ("w_e", a.w_e),
        ("fe_paper", fe_paper),
        ("s", a.s),
        ("w_O", a.w_O),
        ("w_d", w_d),
        ("f_e", f_e),
    ):
        for suffix, v in zip(("x", "y", "m"), vec.tolist(), strict=True):
            row[f"{prefix}_{suffix}"] = v
    row["speed"], row["angle"] = speed, angle
    row["tau_max_abs"] = float(np.max(np.abs(res.tau)))
    row["added_tau_max_abs"] = float(added_torque(res.tau, tau_none))
    th = np.zeros(3) if thrust is None else thrust
    row["thrust_force"] = float(math.hypot(th[0], th[1]))
    row["thrust_moment"] = float(abs(th[2]))
    row["solve_us"] = res.solve_time * 1e6
    return row


def run_scenario(
    config: ScenarioConfig = ScenarioConfig(),
    progress: Callable[[int, int], None] | None = None,
    *,
    path: Motion | None = None,
) -> ScenarioResult:
    """Run the scenario: motion, current, drag, and every method audited at every step.

    Parameters
    ----------
    config : ScenarioConfig
        The run.
    progress : callable, optional
        Called as ``progress(done, total)`` after each step.
    path : Motion, optional
        The joint motion to run along, made already (a plan's
        :meth:`~dualarm_alloc.plan.PlannedMotion.as_motion`, with its current's
        calibration); by default :func:`motion` of ``config``. Its steps must
        be ``config.steps``.
    """
    t_start = perf_counter()
    if path is None:
        path = motion(config)
    elif not isinstance(path, Motion) or path.q.shape[0] != config.steps:
        raise InputError("path", f"expected a Motion of the config's {config.steps} steps")
    robot, t, q, f_e = path.robot, path.t, path.q, path.f_e
    current, w_d, scale = disturbance_along(config, path, config.seed, config.current_scale)
    limits = Limits(tau_max=config.tau_max)
    rows: list[dict[str, Any]] = []
    n = config.steps
    motions = path_motion(path, current) if config.task_duration is not None else None
    for k in range(n):
        kin = robot.kinematics(q[k])
        fe, wd = f_e[k], w_d[k]
        mo: dict[str, Any] = {}
        if motions is not None:
            mo = {"qd": motions[0][k], "qdd": motions[1][k], "water": motions[2][k]}
        res_none = allocate(robot, kin, fe, wd, method="none", **mo)
        results = {
            "none": res_none,
            "paper": allocate(robot, kin, fe, wd, method="paper", **mo),
            "exact": allocate(robot, kin, fe, wd, method="exact", **mo),
            "qp": allocate(
                robot, kin, fe, wd, method="qp", limits=limits, backend=config.backend, **mo
            ),
            # The arms do the task only; the vehicle's thrusters deliver s = -w_d themselves.
            "thrusters": res_none,
        }
        for method in METHODS:
            thrust = res_none.audit.s if method == "thrusters" else None
            rows.append(
                _row(
                    k,
                    float(t[k]),
                    method,
                    results[method],
                    res_none.tau,
                    fe,
                    wd,
                    float(current.speed[k]),
                    float(current.angle[k]),
                    thrust,
                )
            )
        if progress is not None:
            progress(k + 1, n)
    return ScenarioResult(
        config, robot, t, q, path.poses, f_e, current, w_d, scale, rows, perf_counter() - t_start,
        path.kind,
    )  # fmt: skip


def path_motion(path: Motion, current: CurrentSeries) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``(qd, qdd, water)`` along a path: its joints' rates and accelerations, the water.

    The rates and accelerations are the path's own (second-order finite
    differences of ``q`` in time), the water the current's velocity in world
    axes, ``speed (cos angle, sin angle)``, as the simulation has it.
    """
    qd = np.gradient(path.q, path.t, axis=0)
    qdd = np.gradient(qd, path.t, axis=0)
    return qd, qdd, current.water()


def size_sweep(
    config: ScenarioConfig,
    factors: Sequence[float] = PAPER_SIZE_FACTORS,
    current_scale: float | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> list[dict[str, float]]:
    """Paper Fig. 7: the same scenario, same platform and same current, arms scaled.

    Every size on its minimum-change motion (the paper's).
    Returns one :func:`closed_form_summary` per factor, with its
    ``size_factor``. ``current_scale`` fixes the current's speed factor for
    every size (pass the main run's); ``None`` calibrates each size anew.
    """
    out = []
    for i, f in enumerate(factors):
        cfg = replace(config, size_factor=float(f))
        path = motion(cfg)
        _, w_d, _ = disturbance_along(cfg, path, config.seed, current_scale)
        out.append({"size_factor": float(f), **closed_form_summary(path, w_d)})
        if progress is not None:
            progress(i + 1, len(factors))
    return out


def seed_spread(
    config: ScenarioConfig,
    seeds: Sequence[int] = tuple(range(SPREAD_SEEDS)),
    factors: Sequence[float] = PAPER_SIZE_FACTORS,
    progress: Callable[[int, int], None] | None = None,
) -> list[dict[str, float]]:
    """The headline numbers and Fig. 7 over many current seeds.

    For each seed, the current is calibrated at size 1 (as the main run is)
    and that speed factor is kept for every size, as in :func:`size_sweep`.
    The motion does not depend on the current and is computed once per size
    (the minimum-change motion, the paper's).

    Returns
    -------
    list of dict
        One row per (seed, size factor): ``seed``, ``size_factor``,
        ``current_scale`` and the :func:`closed_form_summary`.
    """
    sizes = sorted({float(f) for f in factors} | {1.0})
    paths = {f: motion(replace(config, size_factor=f)) for f in sizes}
    rows = []
    for i, seed in enumerate(seeds):
        _, _, scale = disturbance_along(config, paths[1.0], seed, config.current_scale)
        for f in sizes:
            _, w_d, _ = disturbance_along(config, paths[f], seed, scale)
            summary = closed_form_summary(paths[f], w_d)
            rows.append({"seed": seed, "size_factor": f, "current_scale": scale, **summary})
        if progress is not None:
            progress(i + 1, len(seeds))
    return rows
