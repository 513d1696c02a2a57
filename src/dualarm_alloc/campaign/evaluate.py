"""What one campaign point computes: the row of metrics of a static run or a simulation.

:func:`evaluate` takes a chunk of points (the unit of work of a task) and
returns one row per point: its parameters, its metrics, its ``status``
(``"ok"``, or why it has no metrics: ``"unreachable"``, ``"singular"``,
``"failed"``) with the ``error`` message, the library version and its
``point_id``. A point that fails gets its row and its status; it never stops
the chunk.

Metrics of a ``"scenario"`` point (the paper's arc task, static, every step
allocated and audited; the torque peaks over all steps and joints):

- ``tau_peak`` [N·m], ``added_tau_peak`` and ``added_tau_mean`` [N·m]: the
  torque and what it adds to the task torque ``J_e^T f_e`` (method ``none``);
- ``s_r_force_peak`` [N], ``s_r_moment_peak`` [N·m]: the platform wrench left
  for the vehicle after the arms (and thrusters);
- ``compensated_fraction``: steps whose platform wrench left is within
  ``compensation_tol``; ``within_limits_fraction``: steps whose torques keep
  ``tau_max``; ``capable_fraction``: steps that do both;
- ``task_error_peak`` [N]: the audited ``|w_e - f_e|`` (force);
- ``thrust_peak`` [N]: the largest thruster force; ``disturbance_peak`` [N]:
  the largest drag at B; ``current_scale``: the speed factor of the current;
- ``n_optimal``, ``n_task_degraded``, ``n_compensation_partial``: status counts.

A ``"simulate"`` point (:func:`dualarm_alloc.sim.simulate`) adds
``drift_peak`` [m], ``drift_angle_peak`` [rad], ``contact_error_peak`` [N]
(``|w_e - f_e|`` from MuJoCo's contact force, after the first
``SETTLE`` seconds), ``audit_error_peak`` [N] (MuJoCo against the static
audit), ``tau_pd_peak`` [N·m] and ``slip_peak`` [m] (``contact="friction"``).
Wall-clock times are left out, so that a row depends on its point alone.
"""

from __future__ import annotations

import math
from dataclasses import replace
from functools import lru_cache
from typing import Any

import numpy as np

from .._validate import FloatArray
from ..exceptions import AllocationError, LoopClosureError, SingularConfigurationError
from .grid import point_id

__all__ = ["METRICS", "SETTLE", "THRUST_ARM", "evaluate", "evaluate_point", "motion_key"]

#: The planar thrusters' moment capacity is their force capacity times this [m]
#: (half the paper vehicle's 0.80 m length).
THRUST_ARM = 0.4
#: A simulation's contact error is measured after this long (the task's ramp) [s].
SETTLE = 0.5

#: The metric columns of each kind, in order (all float64).
METRICS: dict[str, tuple[str, ...]] = {
    "scenario": (
        "tau_peak",
        "added_tau_peak",
        "added_tau_mean",
        "s_r_force_peak",
        "s_r_moment_peak",
        "compensated_fraction",
        "within_limits_fraction",
        "capable_fraction",
        "task_error_peak",
        "thrust_peak",
        "disturbance_peak",
        "current_scale",
        "n_optimal",
        "n_task_degraded",
        "n_compensation_partial",
    ),
    "simulate": (
        "tau_peak",
        "tau_pd_peak",
        "drift_peak",
        "drift_angle_peak",
        "contact_error_peak",
        "audit_error_peak",
        "slip_peak",
        "thrust_peak",
        "disturbance_peak",
    ),
}


def evaluate(kind: str, points: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """One row per point of a chunk (see the module's doc)."""
    return [evaluate_point(kind, p) for p in points]


def evaluate_point(kind: str, point: dict[str, Any]) -> dict[str, Any]:
    """The row of one point: parameters, metrics, status, version and id."""
    from .. import __version__

    status, error = "ok", ""
    try:
        metrics = _scenario(point) if kind == "scenario" else _simulate(point)
    except LoopClosureError as exc:
        status, error, metrics = "unreachable", str(exc), {}
    except SingularConfigurationError as exc:
        status, error, metrics = "singular", str(exc), {}
    except AllocationError as exc:
        status, error, metrics = "failed", f"{type(exc).__name__}: {exc}", {}
    row: dict[str, Any] = {"point_id": point_id(kind, point), **point}
    for name in METRICS[kind]:
        row[name] = float(metrics.get(name, math.nan))
    row.update(status=status, error=error, version=__version__)
    return row


def motion_key(kind: str, point: dict[str, Any]) -> tuple[Any, ...]:
    """What a point's joint motion depends on (``()`` for a simulation).

    Points with one key share one motion, computed once per process; the engine
    chunks them together so that a worker rarely computes a motion another has.
    """
    if kind != "scenario":
        return ()
    key = tuple(point[n] for n in _MOTION)
    if point["motion"] == "planned":  # planned against the point's own current
        key += tuple(point[n] for n in _PLANNED)
    return key


#: The parameters a static point's motion depends on, in :func:`_motion`'s order.
_MOTION = ("size_factor", "steps", "vehicle_dx", "vehicle_dy", "park_vehicle", "tangential")
#: What a planned motion depends on besides (the current it is planned against).
_PLANNED = ("motion", "seed", "current_speed", "current_direction", "task_duration")
#: Every parameter :func:`motion_key` reads: the engine walks a grid with these slowest.
MOTION_PARAMETERS = _MOTION + _PLANNED


def _motion(
    size_factor: float, steps: int, dx: float, dy: float, park: bool, tangential: float
) -> Any:
    """The joint motion of a point, kept per process: a grid repeats it for every current.

    A motion that cannot be made (a start out of reach) is kept too, as its error.
    """
    out = _motion_or_error(size_factor, steps, dx, dy, park, tangential)
    if isinstance(out, AllocationError):
        raise out
    return out


@lru_cache(maxsize=32)
def _motion_or_error(
    size_factor: float, steps: int, dx: float, dy: float, park: bool, tangential: float
) -> Any:
    from ..scenario.run import ScenarioConfig, motion
    from ..scenario.task import ArcTask

    try:
        return motion(
            ScenarioConfig(
                steps=steps,
                size_factor=size_factor,
                task=ArcTask(tangential=tangential),
                vehicle_offset=(dx, dy),
                park_vehicle=park,
            )
        )
    except AllocationError as exc:
        return exc


def _planned(p: dict[str, Any], current: Any, scale: float | None) -> Any:
    """The motion of a point planned for the least peak torque under its own current."""
    from ..plan import plan_motion
    from ..scenario.run import ScenarioConfig
    from ..scenario.task import ArcTask

    cfg = ScenarioConfig(
        steps=p["steps"], seed=p["seed"], size_factor=p["size_factor"], current=current,
        task=ArcTask(tangential=p["tangential"]), vehicle_offset=(p["vehicle_dx"],
        p["vehicle_dy"]), park_vehicle=p["park_vehicle"], peak_force=None,
        current_scale=scale, task_duration=p["task_duration"],
    )  # fmt: skip
    return plan_motion(cfg).as_motion()


@lru_cache(maxsize=256)
def _paper_scale(seed: int, steps: int, tangential: float) -> float:
    """The paper's calibration of the current of ``seed``: on the nominal path, at size 1."""
    from ..scenario.run import ScenarioConfig, disturbance_along

    return disturbance_along(
        ScenarioConfig(steps=steps), _motion(1.0, steps, 0.0, 0.0, False, tangential), seed
    )[2]


def _scenario(p: dict[str, Any]) -> dict[str, float]:
    """The static run of a point along the task path, every step allocated and audited."""
    from ..allocator import Allocator
    from ..batch import allocate_batch
    from ..limits import Limits
    from ..scenario.current import CurrentModel
    from ..scenario.run import ScenarioConfig, disturbance_along

    current = CurrentModel().centred(p["current_speed"], p["current_direction"])
    T = p["task_duration"]
    cfg = ScenarioConfig(steps=p["steps"], current=current, peak_force=None, task_duration=T)
    if p["current_speed"] is None:
        scale: float | None = _paper_scale(p["seed"], p["steps"], p["tangential"])
    else:
        scale = 1.0
    if p["motion"] == "planned":
        path = _planned(p, current, scale)
    else:
        path = _motion(*motion_key("scenario", p))
        if T is not None:  # the same path in T seconds: its clock, and the current's
            path = replace(path, t=path.t * (T / float(path.t[-1])))
    series, w_d, scale = disturbance_along(cfg, path, p["seed"], scale)
    robot, q, f_e = path.robot, path.q, path.f_e
    mo: dict[str, Any] = {}
    if T is not None:  # the robot in motion: every allocation carries its inertial load
        from ..scenario.run import path_motion

        qd, qdd, water = path_motion(path, series)
        mo = {"qd": qd, "qdd": qdd, "water": water}
    none = allocate_batch(robot, q, f_e, w_d, method="none", **mo)
    cap = p["thrust_max"]
    N = q.shape[0]
    thrust = np.zeros((N, 3))
    statuses: list[str]
    method = p["method"]
    if method == "qp":
        thrusters = _planar_thrusters(cap)
        alloc = Allocator(robot, "qp", limits=Limits(p["tau_max"]), thrusters=thrusters)
        tau, w_e, s_r = np.empty_like(none.tau), np.empty_like(f_e), np.empty_like(f_e)
        statuses = []
        for k in range(N):
            one = {key: v[k] for key, v in mo.items()}
            res = alloc(q[k], f_e[k], w_d[k], **one)
            tau[k], w_e[k] = res.tau, res.audit.w_e
            s_r[k] = res.audit.s if res.s_r is None else res.s_r
            if res.u is not None:
                assert thrusters is not None
                thrust[k] = thrusters.B_u @ res.u
            statuses.append(res.status.value)
    elif method == "thrusters":
        # The arms do the task only; the thrusters take the platform wrench up to capacity.
        tau, w_e = none.tau, none.w_e
        hi = np.array([cap, cap, cap * THRUST_ARM])
        thrust = np.clip(none.s, -hi, hi)
        s_r = none.s - thrust
        statuses = [str(s) for s in none.status]
    else:
        run = none if method == "none" else allocate_batch(robot, q, f_e, w_d, method=method, **mo)
        tau, w_e, s_r = run.tau, run.w_e, run.s
        statuses = [str(s) for s in run.status]
    return _static_metrics(p, tau, none.tau, w_e, f_e, s_r, thrust, w_d, statuses, scale)


def _planar_thrusters(cap: float) -> Any:
    """The planar thrusters of capacity ``cap`` [N] (moment ``cap * THRUST_ARM``), or None."""
    from ..limits import Thrusters

    return Thrusters.planar(cap, cap * THRUST_ARM) if cap > 0 else None


def _static_metrics(
    p: dict[str, Any],
    tau: FloatArray,
    tau_none: FloatArray,
    w_e: FloatArray,
    f_e: FloatArray,
    s_r: FloatArray,
    thrust: FloatArray,
    w_d: FloatArray,
    statuses: list[str],
    scale: float,
) -> dict[str, float]:
    """The static metrics of a run (the module's doc), from its per-step arrays."""
    added = np.abs(tau - tau_none)
    tol = p["compensation_tol"]
    s_force = np.hypot(s_r[:, 0], s_r[:, 1])
    compensated = (s_force <= tol) & (np.abs(s_r[:, 2]) <= tol)
    within = np.max(np.abs(tau), axis=1) <= p["tau_max"] * (1.0 + 1e-9)
    err = w_e[:, :2] - f_e[:, :2]
    return {
        "tau_peak": float(np.max(np.abs(tau))),
        "added_tau_peak": float(np.max(added)),
        "added_tau_mean": float(np.mean(added)),
        "s_r_force_peak": float(np.max(s_force)),
        "s_r_moment_peak": float(np.max(np.abs(s_r[:, 2]))),
        "compensated_fraction": float(np.mean(compensated)),
        "within_limits_fraction": float(np.mean(within)),
        "capable_fraction": float(np.mean(compensated & within)),
        "task_error_peak": float(np.max(np.hypot(err[:, 0], err[:, 1]))),
        "thrust_peak": float(np.max(np.hypot(thrust[:, 0], thrust[:, 1]))),
        "disturbance_peak": float(np.max(np.hypot(w_d[:, 0], w_d[:, 1]))),
        "current_scale": float(scale),
        "n_optimal": float(statuses.count("optimal")),
        "n_task_degraded": float(statuses.count("task_degraded")),
        "n_compensation_partial": float(statuses.count("compensation_partial")),
    }


def _simulate(p: dict[str, Any]) -> dict[str, float]:
    """A MuJoCo simulation of a point (:func:`dualarm_alloc.sim.simulate`)."""
    from ..limits import Limits, Thrusters
    from ..sim import simulate

    robot: Any = None
    cap = p["thrust_max"]
    opts: dict[str, Any] = {}
    if p["robot"] == "uvms":
        from ..scenario.spatial import Current3D
        from ..spatial import SpatialDualArm, uvms

        robot = SpatialDualArm.uvms()
        current: Any = Current3D().centred(p["current_speed"], p["current_direction"])
        thrusters: Thrusters | None = uvms.thrusters(cap) if cap > 0 else None
        dim = 6
    else:
        from ..scenario.current import CurrentModel

        current = CurrentModel().centred(p["current_speed"], p["current_direction"])
        thrusters = _planar_thrusters(cap)
        dim = 3
    if p["method"] == "qp":
        opts["limits"] = Limits(p["tau_max"])
        if thrusters is not None:
            opts["thrusters"] = thrusters
    res = simulate(
        robot,
        p["method"],
        duration=p["duration"],
        dt=p["dt"],
        seed=p["seed"],
        current=current,
        current_model=p["current_model"],
        contact=p["contact"],
        estimator=p["estimator"],
        calibrate=p["current_speed"] is None,
        feedforward=p["feedforward"],
        task_duration=p["task_duration"],
        motion=p["motion"],
        **opts,
    )
    nf = 2 if dim == 3 else 3
    late = res.t >= min(SETTLE, 0.5 * float(res.t[-1]))
    contact_err = np.linalg.norm((res.w_e - res.f_e)[late, :nf], axis=1)
    audit_err = np.linalg.norm((res.w_e - res.w_e_audit)[late, :nf], axis=1)
    u_peak = math.nan  # the thrusters' largest force (their matrix turns, its norm does not)
    if res.u is not None and thrusters is not None:
        u_peak = float(np.max(np.linalg.norm(res.u @ thrusters.B_u[:nf].T, axis=1)))
    return {
        "tau_peak": float(np.max(np.abs(res.tau))),
        "tau_pd_peak": float(np.max(np.abs(res.tau_pd))),
        "drift_peak": float(np.max(res.drift)),
        "drift_angle_peak": float(np.max(np.abs(res.drift_angle))),
        "contact_error_peak": float(np.max(contact_err)),
        "audit_error_peak": float(np.max(audit_err)),
        "slip_peak": math.nan if res.slip is None else float(np.max(res.slip)),
        "thrust_peak": u_peak,
        "disturbance_peak": float(np.max(np.linalg.norm(res.w_d[:, :nf], axis=1))),
    }
