"""The planner's one entry: :func:`plan_motion` checks a call and hands it to its robot's planner.

The paper robot's scenario goes to :func:`.planar.plan_planar`, the UVMS's plate
circle to :func:`.spatial.plan_uvms`; both return a
:class:`~dualarm_alloc.plan.planar.PlannedMotion`.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from ..exceptions import InputError
from .planar import OBJECTIVES, Bounds, PlannedMotion, _integer, _positive, plan_planar
from .spatial import SPATIAL_KNOTS, SPATIAL_OBJECTIVES, plan_uvms

__all__ = ["plan_motion"]


def plan_motion(
    config: Any = None,
    *,
    objective: str = "peak_torque",
    vehicle_speed: float = 0.1,
    vehicle_accel: float = 0.05,
    yaw_rate: float = 0.1,
    yaw_accel: float = 0.05,
    start: str = "fixed",
    max_joint_change: float = 1.0,
    limits: Any = None,
    knots: int | None = None,
    controls: int = 12,
    horizon: float | None = None,
    replan_every: float | None = None,
    robust: float = 1.0,
    thrusters: Any = None,
    max_iter: int | None = None,
    tol: float = 1e-6,
    progress: Callable[[int, float], None] | None = None,
    feedforward: str = "static",
) -> PlannedMotion:
    """Plan the self-motion of a scenario that needs the least (see the module).

    Parameters
    ----------
    config : ScenarioConfig or SpatialConfig, optional
        The scenario (its robot, path, current and seed); by default
        ``ScenarioConfig(steps=101)``, the paper's. A
        :class:`~dualarm_alloc.scenario.spatial.SpatialConfig` plans the
        shipped UVMS's plate circle (:mod:`dualarm_alloc.plan.spatial`). The
        plan's baseline is the scenario's minimum-change motion.
    objective : {"peak_torque", "capability", "effort", "thrust"}
        What to minimise (see the module). ``"thrust"`` (the UVMS's eight
        thrusters' peak) and ``"capability"`` (the planar robot's) are each one
        robot's.
    thrusters : Thrusters, optional
        The UVMS's thrusters of ``"thrust"`` (default the scenario's eight,
        within its ``thrust_max``); refused elsewhere.
    limits : Limits or float, optional
        The QP's torque limits of ``"capability"`` (a float: the same on every
        joint) [N·m]; required there, refused elsewhere.
    vehicle_speed, vehicle_accel : float
        Bounds on B's speed [m/s] and acceleration [m/s²], positive.
    yaw_rate, yaw_accel : float
        Bounds on the vehicle's yaw rate [rad/s] and acceleration [rad/s²] (the
        UVMS: its angular rate and acceleration, about any axis).
    start : {"fixed", "free"}
        Keep the scenario's start configuration, or let the plan choose it.
    max_joint_change : float
        How far each joint may move from the minimum-change motion [rad]
        (the arms keep their branch however large).
    knots : int, optional
        Knots the plan is made on (at least 5, at most the scenario's steps;
        default :data:`KNOTS` or the steps if fewer); the plan is then put on
        the scenario's steps (:func:`resample`).
    controls : int
        Cubic B-spline coefficients per independent joint over the task: the
        plan is the minimum-change motion plus their offset (at least 4).
    horizon, replan_every : float, optional
        A receding horizon [s]: plan ``horizon`` ahead under the current's
        forecast, every ``replan_every`` (default a quarter of the horizon);
        both at least one knot's step, ``replan_every <= horizon``. None
        (the default): one plan with the whole current known (hindsight).
        The UVMS's windows plan on the forecast of its 3-D current
        (:meth:`~dualarm_alloc.scenario.spatial.Current3D.forecast`) alone.
    robust : float
        The paper robot's receding window plans the peak over the forecast and
        the four currents ``robust`` conditional standard deviations from it in
        speed and in angle (:meth:`GaussMarkov.spread`); 0: the forecast alone.
    max_iter, tol : int, float
        SLSQP's iteration limit and tolerance (per window); the limit by default
        200 for the paper robot, 400 for the UVMS (seed 0's plate circle takes 203).
    progress : callable, optional
        ``progress(iteration, objective)`` after each iteration (of the first
        window, for a receding horizon).
    feedforward : {"static", "dynamic"}
        The allocation the objective is of: the robot at rest at every knot (the
        default), or in motion (``"dynamic"``: every knot's allocation carries
        the motion's inertial load, its rates and accelerations ``np.gradient``'s
        of the knots, in the current's water: the vehicle's inertia and added
        mass, which a moving plan must push). The paper robot's receding
        windows take it too (each window's rates from the two knots realised
        before it); the UVMS's plans it with the whole current known only (no
        ``horizon``).

    Raises
    ------
    InputError
        An unknown objective or start, a non-positive bound, a config that is
        neither scenario's, ``limits`` missing for ``"capability"`` (or
        given elsewhere), ``"thrust"`` without the UVMS's thrusters, an
        objective the robot does not plan, knots or a horizon out of range.
    """
    from ..scenario import ScenarioConfig
    from ..scenario.spatial import SpatialConfig

    config = ScenarioConfig(steps=101) if config is None else config
    spatial = isinstance(config, SpatialConfig)
    if not isinstance(config, ScenarioConfig) and not spatial:
        raise InputError("config", f"expected a ScenarioConfig (the paper robot) or a "
                         f"SpatialConfig (the UVMS), got {type(config).__name__}")  # fmt: skip
    if objective not in OBJECTIVES:
        raise InputError("objective", f"expected one of {OBJECTIVES}, got {objective!r}")
    if start not in ("fixed", "free"):
        raise InputError("start", f"expected 'fixed' or 'free', got {start!r}")
    for name, v in (("vehicle_speed", vehicle_speed), ("vehicle_accel", vehicle_accel),
                    ("yaw_rate", yaw_rate), ("yaw_accel", yaw_accel),
                    ("max_joint_change", max_joint_change), ("tol", tol)):  # fmt: skip
        _positive(name, v)
    _integer("controls", controls, 4)
    if max_iter is None:  # the UVMS's 72 coefficients and its end rows take longer
        max_iter = 400 if spatial else 200
    _integer("max_iter", max_iter, 1)
    if knots is not None:
        _integer("knots", knots, 5)
    bounds = Bounds(vehicle_speed, vehicle_accel, yaw_rate, yaw_accel)
    if feedforward not in ("static", "dynamic"):
        raise InputError("feedforward", f"expected 'static' or 'dynamic', got {feedforward!r}")
    if spatial:
        if feedforward == "dynamic" and (horizon is not None or replan_every is not None):
            raise InputError("feedforward", "the UVMS's dynamic allocation is planned with the "
                             "whole current known: no receding horizon for now")  # fmt: skip
        if objective not in SPATIAL_OBJECTIVES:
            raise InputError("objective", f"the UVMS plans one of {SPATIAL_OBJECTIVES}, got "
                             f"{objective!r}")  # fmt: skip
        if limits is not None:
            raise InputError("limits", "is not planned for the UVMS (its objectives are judged "
                             "within the URDF's effort limits)")  # fmt: skip
        if thrusters is not None and objective != "thrust":
            raise InputError("thrusters", f"are the objective 'thrust''s, not {objective!r}'s")
        if thrusters is not None:
            from ..limits import Thrusters

            if not isinstance(thrusters, Thrusters) or thrusters.B_u.shape[0] != 6:
                raise InputError("thrusters", f"expected the UVMS's spatial Thrusters (6 rows), "
                                 f"got {thrusters!r}")  # fmt: skip
        if horizon is not None or replan_every is not None:
            from .planar import check_horizon

            K = min(config.steps, SPATIAL_KNOTS) if knots is None else knots
            replan_every = check_horizon(horizon, replan_every, config.duration / (K - 1))
        return plan_uvms(config, objective=objective, bounds=bounds, start=start,
                         max_joint_change=max_joint_change, knots=knots, controls=controls,
                         max_iter=max_iter, tol=tol, thrusters=thrusters,
                         progress=progress, dynamic=feedforward == "dynamic",
                         horizon=horizon, replan_every=replan_every)  # fmt: skip
    if objective == "thrust":
        raise InputError("thrusters", "objective 'thrust' plans the UVMS's thrusters (a "
                         "SpatialConfig); the planar paper robot's plans have none")  # fmt: skip
    if thrusters is not None:
        raise InputError("thrusters", "are the UVMS's objective 'thrust''s")
    return plan_planar(config, objective=objective, bounds=bounds, start=start,
                       max_joint_change=max_joint_change, limits=limits, knots=knots,
                       controls=controls, horizon=horizon, replan_every=replan_every,
                       robust=robust, max_iter=max_iter, tol=tol, progress=progress,
                       dynamic=feedforward == "dynamic")  # fmt: skip
