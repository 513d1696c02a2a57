"""The paper's scenario (Sect. 4), end to end: motion, current, drag, five allocators.

:func:`run_scenario` is the one code path for the main run and for every
point of the size-factor sweep (:func:`size_sweep`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from time import perf_counter
from typing import Any

import numpy as np

from .._validate import FloatArray
from ..allocate import allocate
from ..limits import Limits
from ..model import DualArm
from .current import CurrentModel, CurrentSeries
from .drag import Drag
from .task import ArcTask, follow_path

__all__ = [
    "METHODS",
    "PAPER_PEAK_FORCE",
    "ScenarioConfig",
    "ScenarioResult",
    "calibrate_current",
    "run_scenario",
    "size_sweep",
]

#: Paper Sect. 4.3: the largest disturbance force at B.
PAPER_PEAK_FORCE = 201.07
#: Paper Sect. 4.3: the largest additional joint torque of Eq. (10).
PAPER_PEAK_ADDED_TORQUE = 19.43
#: Paper Fig. 7: the size factors.
PAPER_SIZE_FACTORS = (0.5, 0.75, 1.0, 1.25, 1.5, 1.75, 2.0)
#: The five methods run at every step.
METHODS = ("none", "paper", "exact", "qp", "thrusters")
#: Our initial configuration (the DESIGN example): the paper gives none.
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
        Time samples over the task's duration (dt = duration / (steps - 1)).
    seed : int
        Seed of the current.
    size_factor : float
        Paper Fig. 7's size factor of the arms.
    q0 : sequence of float
        Initial joint angles [rad] (ours: the DESIGN example).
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


@dataclass(frozen=True, eq=False)
class ScenarioResult:
    """A finished run: its configuration, trajectory, disturbance and table."""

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

    def column(self, method: str, name: str) -> FloatArray:
        """One column of the table for one method, in step order."""
        return np.array([r[name] for r in self.rows if r["method"] == method], dtype=float)


def disturbance(robot: DualArm, q: FloatArray, current: CurrentSeries, drag: Drag) -> FloatArray:
    """Drag wrench at B for every configuration of the trajectory [N, N, N·m]."""
    out = np.empty((q.shape[0], 3))
    for k in range(q.shape[0]):
        x_b = robot.kinematics(q[k]).x_b
        out[k] = drag.wrench_at_b(robot.vehicle, x_b, current.speed[k], current.angle[k])
    return out


def calibrate_current(w_d: FloatArray, peak_force: float) -> float:
    """Speed factor that makes the largest force at B equal ``peak_force``.

    Drag is quadratic in the speed, so the factor is the square root of the
    force ratio, and the calibrated peak equals the target to rounding.
    """
    peak = float(np.max(np.hypot(w_d[:, 0], w_d[:, 1])))
    return math.sqrt(peak_force / peak)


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
        "solver": res.solver or "",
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
    row["added_tau_max_abs"] = float(np.max(np.abs(res.tau - tau_none)))
    th = np.zeros(3) if thrust is None else thrust
    row["thrust_force"] = float(math.hypot(th[0], th[1]))
    row["thrust_moment"] = float(abs(th[2]))
    row["solve_us"] = res.solve_time * 1e6
    return row


def run_scenario(
    config: ScenarioConfig = ScenarioConfig(), progress: Callable[[int, int], None] | None = None
) -> ScenarioResult:
    """Run the scenario: motion, current, drag, and every method audited at every step.

    Parameters
    ----------
    config : ScenarioConfig
        The run.
    progress : callable, optional
        Called as ``progress(done, total)`` after each step.
    """
    t_start = perf_counter()
    robot = DualArm.paper().scaled(config.size_factor)
    n = config.steps
    t = np.linspace(0.0, config.task.duration, n)
    q0 = np.asarray(config.q0, dtype=float)
    poses = config.task.poses(robot.task_pose(q0), t)
    q = follow_path(robot, q0, poses)
    f_e = config.task.wrenches(poses)
    current = config.current.sample(n, float(t[1] - t[0]), config.seed)
    w_d1 = disturbance(robot, q, current, config.drag)
    if config.current_scale is not None:
        scale = config.current_scale
    elif config.peak_force is not None:
        scale = calibrate_current(w_d1, config.peak_force)
    else:
        scale = 1.0
    current = CurrentSeries(current.t, current.speed * scale, current.angle)
    w_d = w_d1 * scale**2
    limits = Limits(tau_max=config.tau_max)
    rows: list[dict[str, Any]] = []
    for k in range(n):
        kin = robot.kinematics(q[k])
        fe, wd = f_e[k], w_d[k]
        res_none = allocate(robot, kin, fe, wd, method="none")
        tau_none = res_none.tau
        results = {
            "none": res_none,
            "paper": allocate(robot, kin, fe, wd, method="paper"),
            "exact": allocate(robot, kin, fe, wd, method="exact"),
            "qp": allocate(robot, kin, fe, wd, method="qp", limits=limits, backend=config.backend),
        }
        for method in ("none", "paper", "exact", "qp"):
            rows.append(
                _row(
                    k,
                    float(t[k]),
                    method,
                    results[method],
                    tau_none,
                    fe,
                    wd,
                    float(current.speed[k]),
                    float(current.angle[k]),
                    None,
                )
            )
        # Thrusters only: the arms do the task, the vehicle cancels w_d itself (s = -w_d).
        rows.append(
            _row(
                k,
                float(t[k]),
                "thrusters",
                res_none,
                tau_none,
                fe,
                wd,
                float(current.speed[k]),
                float(current.angle[k]),
                res_none.audit.s,
            )
        )
        if progress is not None:
            progress(k + 1, n)
    return ScenarioResult(
        config, robot, t, q, poses, f_e, current, w_d, scale, rows, perf_counter() - t_start
    )


def size_sweep(
    config: ScenarioConfig,
    factors: Sequence[float] = PAPER_SIZE_FACTORS,
    current_scale: float | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> list[dict[str, float]]:
    """Paper Fig. 7: the same scenario, same platform and same current, arms scaled.

    Every point runs :func:`run_scenario`. Returns one summary per factor:
    mean |task torque| (``J_e^T f_e``), mean and max |added torque| of Eq. (10)
    and of the exact torque, and max |torque| of each [N·m].
    """
    out = []
    for i, f in enumerate(factors):
        res = run_scenario(replace(config, size_factor=float(f), current_scale=current_scale))
        summary = {"size_factor": float(f)}
        none = np.column_stack([res.column("none", f"tau_{j}") for j in range(6)])
        summary["task_tau_mean"] = float(np.mean(np.abs(none)))
        for method in ("paper", "exact"):
            tau = np.column_stack([res.column(method, f"tau_{j}") for j in range(6)])
            summary[f"{method}_added_mean"] = float(np.mean(np.abs(tau - none)))
            summary[f"{method}_added_max"] = float(np.max(np.abs(tau - none)))
        summary["peak_force_b"] = float(np.max(np.hypot(res.w_d[:, 0], res.w_d[:, 1])))
        out.append(summary)
        if progress is not None:
            progress(i + 1, len(factors))
    return out
