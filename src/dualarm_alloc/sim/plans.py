"""The scenarios a simulation runs: the plan on the control grid, and the plant that follows it.

:func:`planar_plan` puts the paper's arc on the planar robot
(:class:`~dualarm_alloc.sim.planar.PlanarSim`), :func:`spatial_plan` the
spatial scenario's plate circle on a robot from a URDF
(:class:`~dualarm_alloc.sim.spatial.SpatialSim`); each returns the plant and
its :class:`~dualarm_alloc.sim.plant.Reference`, which
:func:`~dualarm_alloc.sim.run.run_loop` runs.
"""

from __future__ import annotations

import math
from dataclasses import fields, is_dataclass, replace
from typing import Any

import numpy as np

from .._validate import FloatArray
from ..exceptions import InputError
from ..model import DualArm
from .mujoco_tools import WELD_LEAD
from .plant import Plant, Reference

__all__ = ["FRICTION_MU", "FRICTION_NORMAL", "RAMP", "SIM_HOME", "planar_plan", "spatial_plan"]

#: The frictional contact's task: press this hard into the work piece [N], hold still.
FRICTION_NORMAL = 100.0
#: Coulomb friction of the tool tip on the work piece.
FRICTION_MU = 0.8
#: The frictional task's wrench is ramped in over this long [s].
RAMP = 0.5
#: Joint PD gains of the planar robot [N·m/rad, N·m·s/rad].
KP, KD = 400.0, 40.0


def _grid(T: float, h: float, t_path: FloatArray) -> tuple[FloatArray, FloatArray]:
    """The control grid's times on the path (held at its end after it), and where it moves."""
    steps = round(T / h)
    t = np.arange(steps + 1) * h
    return np.minimum(t, float(t_path[-1])), (t <= t_path[-1])[:, None]


def planar_plan(
    rob: DualArm,
    T: float,
    h: float,
    seed: int,
    current: Any,
    contact: str,
    medium: bool,
    calibrate: bool,
    thrusters: Any,
    dynamic: bool = False,
    task_duration: float | None = None,
    motion: Any = "min_change",
) -> tuple[Plant, Reference]:
    """The paper's arc on the planar robot: its plant and its reference.

    ``task_duration`` [s] is how long the arc takes (the paper's 10 s by
    default); ``dynamic`` adds the planned motion's inertial load to the
    reference (the dynamic feedforward); ``motion`` is
    :func:`~dualarm_alloc.sim.simulate`'s.
    """
    from ..scenario.run import PAPER_PEAK_FORCE, ScenarioConfig, disturbance_along
    from ..scenario.task import ArcTask
    from .planar import PlanarSim

    extra: dict[str, Any] = {} if current is None else {"current": current}
    if task_duration is not None:
        extra["task"] = ArcTask(duration=task_duration)
    cfg = ScenarioConfig(
        steps=1001, seed=seed, peak_force=PAPER_PEAK_FORCE if calibrate else None, **extra
    )
    paper = DualArm.paper()
    if replace(rob, masses=paper.masses, hydrodynamics=paper.hydrodynamics, gravity=None) != paper:
        raise InputError(
            "robot",
            "simulate runs the paper's scenario on the paper's robot (its masses, "
            "hydrodynamics and gravity may differ) for now",
        )
    path = _path(cfg, motion, contact, dynamic)
    if contact == "friction":
        path = _static_press(path, rob)
    water_series, _, _ = disturbance_along(cfg, path, seed)
    t_path = path.t
    tc, moving = _grid(T, h, t_path)
    q, qd, qdd = _smooth(tc, t_path, path.q, 2)
    b_path = np.array([rob.kinematics(qk).x_b for qk in path.q])
    from ..scenario.current import CurrentSeries

    water = CurrentSeries(tc, np.interp(tc, water_series.t, water_series.speed),
                          np.interp(tc, water_series.t, water_series.angle)).water()  # fmt: skip
    ref = Reference(
        q=q,
        qd=qd * moving,
        f_e=_interp_rows(tc, t_path, path.f_e),
        water=water,
        target=_smooth(np.minimum(tc + WELD_LEAD, t_path[-1]), t_path, path.poses)[0],
        b=_smooth(tc, t_path, b_path)[0],
        b_rotation=None,
        dt=h,
        qdd=qdd * moving,
    )
    if dynamic or rob.gravity is not None:  # the static feedforward still knows the weight
        ref = planned_loads(rob, ref, at_rest=not dynamic)
    plant = PlanarSim(
        rob, path.q[0], KP, KD, contact=contact, mu=FRICTION_MU, medium=medium,
        reference=ref, drag=cfg.drag, thrusters=thrusters,
    )  # fmt: skip
    plant.start(qd[0])
    return plant, ref


def _path(cfg: Any, motion: Any, contact: str, dynamic: bool = False) -> Any:
    """The joint motion along the arc of ``cfg``: the minimum change, or planned.

    ``"planned"`` plans for the least peak torque with the run's feedforward
    (``dynamic``: the allocation of the robot in motion).
    """
    from ..plan import plan_motion, resample
    from ..scenario.run import Motion
    from ..scenario.run import motion as min_change

    plan = _requested(motion)
    if plan is None:
        return min_change(cfg)
    _plannable(contact)
    if isinstance(plan, str):  # planned on this run's own scenario, at its steps
        return plan_motion(cfg, feedforward="dynamic" if dynamic else "static").as_motion()
    _made_for(plan, cfg, "the paper robot's", ("seed", "current", "task", "peak_force",
              "current_scale", "size_factor", "q0", "drag", "vehicle_offset",
              "park_vehicle"))  # fmt: skip
    base = min_change(cfg)
    q = plan.q
    if q.shape[0] != base.q.shape[0]:
        q = resample(base.robot, plan.t, plan.q, base.t, base.poses)
    return Motion(base.robot, base.t, q, base.poses, base.f_e, current_scale=plan.current_scale,
                  kind="planned")  # fmt: skip


def planned_loads(
    robot: Any, ref: Reference, every: int = 0, *, at_rest: bool = False
) -> Reference:
    """The reference with the planned motion's inertial load at every control step.

    :func:`~dualarm_alloc.dynamics.inertial_load` of the plan's ``(q, qd, qdd)``
    in its water, found on every ``every``-th step (by default about a
    thousand knots over the run) and interpolated linearly between them, as
    the plan itself is. ``at_rest``: the robot at rest in still water at the
    plan's joints (its weight in the water alone, the static feedforward's).
    """
    from ..dynamics import inertial_load

    if ref.qdd is None:
        raise InputError("reference", "the dynamic feedforward needs the plan's accelerations")
    K = ref.q.shape[0]
    step = every or max(1, K // 1000)
    knots = np.unique(np.concatenate((np.arange(0, K, step), [K - 1]))).astype(int)
    z = np.zeros(ref.q.shape[1])
    loads = [inertial_load(robot, ref.q[k], z, z) if at_rest else
             inertial_load(robot, ref.q[k], ref.qd[k], ref.qdd[k], water=ref.water[k])
             for k in knots]  # fmt: skip
    ks = np.arange(K, dtype=float)
    kf = knots.astype(float)
    t_in = _interp_rows(ks, kf, np.array([ld.tau for ld in loads]))
    wrench_b = _interp_rows(ks, kf, np.array([ld.wrench_b for ld in loads]))
    return replace(ref, t_in=t_in, wrench_b=wrench_b, dynamic=not at_rest)


def _static_press(path: Any, robot: DualArm) -> Any:
    """The frictional contact's task: hold the start, press ``FRICTION_NORMAL`` into the piece.

    The tangential force is the paper's (along the arc at its start); the
    configuration, the hand's pose and the wrench stay those of the start.
    """
    N = path.t.size
    th = float(path.poses[0, 2])
    into = -np.array([math.cos(th), math.sin(th)])
    f0 = path.f_e[0].copy()
    f0[:2] += FRICTION_NORMAL * into
    # Pressed in over the first half second: a contact carries no force before it is loaded.
    ramp = np.minimum(1.0, path.t / RAMP)[:, None]
    return replace(
        path,
        q=np.repeat(path.q[:1], N, axis=0),
        poses=np.repeat(path.poses[:1], N, axis=0),
        f_e=ramp * f0[None],
    )


def _smooth(t: FloatArray, ts: FloatArray, rows: FloatArray, order: int = 0) -> list[FloatArray]:
    """The path's samples ``rows`` (at ``ts``) at the times ``t``, cubic, and ``order`` rates.

    A cubic spline through the samples, and its first ``order`` derivatives. The motion
    the plant follows (the joints, the tool's target, B): twice continuously
    differentiable, so that its accelerations are the ones the dynamic feedforward
    carries. A piecewise-linear path between the plan's samples (5 ms apart for the
    UVMS's circle at 5x speed) jerks the tool at every sample, which the weld then
    carries as forces no feedforward knows of.
    """
    from scipy.interpolate import CubicSpline

    spline = CubicSpline(ts, rows, axis=0)
    return [spline(t)] + [spline(t, nu) for nu in range(1, order + 1)]


def _interp_rows(t: FloatArray, ts: FloatArray, rows: FloatArray) -> FloatArray:
    """Each column of ``rows`` (sampled at ``ts``) interpolated at the times ``t``."""
    return np.column_stack([np.interp(t, ts, rows[:, i]) for i in range(rows.shape[1])])


#: The shipped UVMS's name (:meth:`~dualarm_alloc.spatial.SpatialDualArm.uvms`).
UVMS_NAME = "uvms_rexrov_oberon7x2"

#: The UVMS's start for a dynamic run: its home with the tool wrist bent further
#: (pitch 1.0 rad instead of 0.5), away from the roll / wrist-rotate alignment the
#: circle passes near from the home, where the tool arm's joints lose a direction.
SIM_HOME = np.array([0.3, 0.4, -0.9, 0.2, 1.0, 0.0, -0.3, 0.4, -0.9, -0.2, 0.5, 0.0])

#: Joint PD gains of the spatial robot [N·m/rad, N·m·s/rad] (arms of 5000 N·m shoulders).
KP_SPATIAL, KD_SPATIAL = 4000.0, 400.0


def spatial_plan(
    rob: Any,
    T: float,
    h: float,
    seed: int,
    current: Any,
    contact: str,
    medium: bool,
    thrusters: Any,
    dynamic: bool = False,
    task_duration: float | None = None,
    motion: Any = "min_change",
) -> tuple[Plant, Reference]:
    """The spatial scenario's plate circle on a robot from a URDF: its plant and its reference.

    ``task_duration`` [s] is how long the circle takes (10 s by default);
    ``dynamic`` adds the planned motion's inertial load (the dynamic feedforward).

    The minimum-change motion holds the vehicle (and so the clamping arm) still and
    closes the loop with the tool arm alone, from :data:`SIM_HOME`: a 2-tonne
    vehicle is not moved to follow a tool. A planned motion of the shipped UVMS
    (:func:`_spatial_path`) moves every joint from the scenario's home, the
    vehicle within the plan's speed and acceleration bounds.
    """
    from ..scenario.spatial import SpatialConfig
    from ..scenario.spatial import spatial_plan as plate_circle_plan
    from ..spatial import uvms as _uvms
    from .spatial import SpatialSim

    kw: dict[str, Any] = {} if current is None else {"current": current}
    cfg = SpatialConfig(duration=10.0 if task_duration is None else task_duration, steps=401,
                        seed=seed, **kw)  # fmt: skip
    path = _spatial_path(cfg, rob, motion, contact, thrusters, dynamic)
    if path is None:
        home = SIM_HOME if rob.name == UVMS_NAME else None
        plan = plate_circle_plan(cfg, rob, home, hold_vehicle=True)
    else:
        plan = plate_circle_plan(cfg, rob, path=path)
    if contact == "friction":
        plan = _static_plate(plan)
    t_path = plan.t
    tc, moving = _grid(T, h, t_path)
    q, qd, qdd = _smooth(tc, t_path, plan.q, 2)
    nearest = np.minimum(np.round(tc / (t_path[1] - t_path[0])).astype(int), len(plan.kins) - 1)
    R_plan = np.array([k.R_b for k in plan.kins])
    lead = np.minimum(tc + WELD_LEAD, t_path[-1])
    ref = Reference(
        q=q,
        qd=qd * moving,
        f_e=_interp_rows(tc, t_path, plan.f_e),
        water=_interp_rows(tc, t_path, plan.water),
        target=_smooth(lead, t_path, plan.X_e[:, :3, 3])[0],
        b=_smooth(tc, t_path, np.array([k.p_b for k in plan.kins]))[0],
        b_rotation=R_plan[nearest],
        dt=h,
        qdd=qdd * moving,
    )
    if dynamic or rob.gravity is not None:  # the static feedforward still knows the weight
        ref = planned_loads(rob, ref, at_rest=not dynamic)
    plant = SpatialSim(
        rob, plan.q[0], KP_SPATIAL, KD_SPATIAL, contact=contact, mu=FRICTION_MU,
        hull=_uvms.HULL if medium else None, reference=ref, damping=cfg.damping,
        thrusters=thrusters,
    )  # fmt: skip
    plant.start(qd[0])
    return plant, ref


def _spatial_path(cfg: Any, rob: Any, motion: Any, contact: str, thrusters: Any,
                  dynamic: bool) -> Any:  # fmt: skip
    """The joints along the plate circle of ``cfg``: None for the minimum change, or planned.

    ``"planned"`` plans the shipped UVMS here (:func:`~dualarm_alloc.plan.plan_motion`
    on :data:`~dualarm_alloc.plan.spatial.SPATIAL_KNOTS` knots of this run's
    circle and current) for the least peak thrust when the run has thrusters,
    the least peak torque otherwise, with the run's feedforward (``dynamic``: the
    allocation of the robot in motion); a :class:`~dualarm_alloc.plan.PlannedMotion`
    made for this run's seed, current, task, damping and ``task_duration`` is
    taken as it is. Either is put on the run's steps by
    :func:`~dualarm_alloc.plan.spatial.resample_spatial`.
    """
    from .. import plan as planner
    from ..plan.spatial import SPATIAL_KNOTS, resample_spatial
    from ..scenario.spatial import spatial_plan as plate_circle_plan

    plan = _requested(motion)
    if plan is None:
        return None
    if rob.name != UVMS_NAME:
        why = f"the planner plans the shipped UVMS (and the planar paper robot), not {rob.name!r}"
        raise InputError("motion", f"{why}: it runs its minimum change")
    _plannable(contact)
    if isinstance(plan, str):
        objective = "thrust" if thrusters is not None else "peak_torque"
        plan = planner.plan_motion(replace(cfg, steps=SPATIAL_KNOTS), objective=objective,
                                   thrusters=thrusters,
                                   feedforward="dynamic" if dynamic else "static")  # fmt: skip
    _made_for(plan, cfg, "the UVMS's plate circle", ("seed", "current", "task", "damping",
                                                     "duration"))  # fmt: skip
    if plan.q.shape[0] == cfg.steps:
        return plan.q
    fine = plate_circle_plan(cfg, rob)  # the task's poses at the run's steps
    return resample_spatial(rob, plan.t, plan.q, fine.t, fine.X_e)


def _requested(motion: Any) -> Any:
    """The motion a run asks for: None (the minimum change), ``"planned"``, or the plan given."""
    from ..plan import MOTIONS, PlannedMotion

    if isinstance(motion, str) and motion in MOTIONS:
        return None if motion == "min_change" else motion
    if isinstance(motion, PlannedMotion):
        return motion
    raise InputError("motion", f"expected one of {MOTIONS} or a PlannedMotion, got {motion!r}")


def _plannable(contact: str) -> None:
    """Refuse a plan where the tool holds still."""
    if contact == "friction":
        raise InputError("motion", "contact='friction' holds the tool still at the start: "
                         "there is no motion to plan")  # fmt: skip


def _made_for(plan: Any, cfg: Any, run: str, names: tuple[str, ...]) -> None:
    """Refuse a plan made for another scenario: another robot's, or other ``names`` of ``cfg``.

    ``run`` names this run's scenario in the message; a plan's ``duration`` is the
    run's ``task_duration``.
    """
    made = plan.config
    if not isinstance(made, type(cfg)):
        raise InputError("motion", f"the plan was made for another robot's scenario (a "
                         f"{type(made).__name__}; this run: {run})")  # fmt: skip
    for name in names:
        mine, theirs = getattr(cfg, name), getattr(made, name)
        if not _same(mine, theirs):
            what = "task_duration" if name == "duration" else name
            raise InputError("motion", f"the plan was made for another {what} ({theirs!r}; "
                             f"this run: {mine!r})")  # fmt: skip


def _same(a: Any, b: Any) -> bool:
    """Whether two settings are equal, field by field, arrays by their entries."""
    if a is b:
        return True
    if is_dataclass(a) and type(a) is type(b):
        return all(_same(getattr(a, f.name), getattr(b, f.name)) for f in fields(a))
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return bool(np.array_equal(a, b))
    return bool(a == b)


def _static_plate(plan: Any) -> Any:
    """The spatial frictional task: hold the start, press and drag as the plate circle's start.

    The wrench is the scenario's at the start (its normal force into the plate and its
    drag along the path), ramped in over ``RAMP``; poses and joints stay the start's.
    """
    N = plan.t.size
    ramp = np.minimum(1.0, plan.t / RAMP)[:, None]
    return replace(
        plan,
        q=np.repeat(plan.q[:1], N, axis=0),
        X_e=np.repeat(plan.X_e[:1], N, axis=0),
        f_e=ramp * plan.f_e[:1],
        kins=[plan.kins[0]] * N,
    )
