r"""The allocator in the loop: a dynamic MuJoCo simulation of the robot in the current.

:func:`simulate` runs a scenario dynamically: the paper's arc for the planar
robot, the plate circle of the spatial scenario for a robot from a URDF. The
vehicle is free; the clamp is welded at O; the tool is welded to a frame that
follows the path (``contact="weld"``) or presses a work piece
(``contact="friction"``). One loop, :func:`run_loop`, runs every robot through
the small protocol of :mod:`.plant`; every control step (``dt``, 1 kHz by
default):

1. the joints' angles and rates and the vehicle's state are read;
2. the current's drag on the hull (the library's model on the water velocity
   relative to the hull, or MuJoCo's medium) is the disturbance ``w_d``,
   applied to the vehicle at B and handed to the allocator (``estimator="ideal"``)
   or estimated by a momentum observer (``"observer"``);
3. the allocator's torque for the task wrench ``f_e(t)`` is the feedforward,
   and a joint PD holds the configuration on the planned path:
   :math:`\tau = \tau_\text{alloc} + K_p (q_\text{ref} - q) + K_d (\dot q_\text{ref} - \dot q)`;
4. thrusters, when given to ``method="qp"``, push the vehicle with ``B_u u``.

Measured: the vehicle's drift from its planned pose, the wrench the robot
exerts on the work piece read from MuJoCo's constraint force, and the static
audit's prediction of it for the torque actually applied (computed for every
recorded step at once, after the run).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import replace
from time import perf_counter
from typing import Any

import numpy as np

from .. import _validate as check
from .._validate import FloatArray
from ..allocator import Allocator
from ..allocators.options import METHODS
from ..exceptions import AllocationError, InputError, SimulationError
from ..model import DualArm
from ..robot import Robot
from .mujoco_tools import WELD_SOLREF, divergence_counter
from .observer import MomentumObserver
from .plant import Plant, Reference
from .result import SimResult, _Record

__all__ = ["CONTACTS", "ESTIMATORS", "FEEDFORWARDS", "SimResult", "run_loop", "simulate"]

#: The most a run's plan on the control grid and its record may take [bytes]: a longer
#: run (or a finer ``dt``) is refused up front, with the number, instead of failing in
#: numpy's allocation.
MEMORY_BUDGET = 2 * 1024**3

#: Steps per time constant of the servos' tracking (``kd / kp``) a run needs at least.
STEPS_PER_SERVO_TIME = 10.0

#: The feedforwards :func:`simulate` runs: the planned motion's inertial load, or none.
FEEDFORWARDS = ("dynamic", "static")
#: Contacts at the tool that :func:`simulate` builds.
CONTACTS = ("weld", "friction")
#: Disturbance estimates the allocator can be given.
ESTIMATORS = ("ideal", "observer")
#: What a diverged integration is told as.
_DIVERGED = (
    "MuJoCo's integration diverged (NaN, Inf or huge accelerations; it reset the state): "
    "the forces are too large for dt, lower dt or the load"
)


def run_loop(
    plant: Plant,
    reference: Reference,
    allocator: Allocator,
    *,
    record_every: int,
    progress: Callable[[int, int], None] | None = None,
    observer: bool = False,
    friction: bool = False,
) -> SimResult:
    """The simulation loop: every control step, the plant's state, the allocation, MuJoCo's step.

    Where the routing table has a compiled step for the allocator
    (:func:`~dualarm_alloc.allocators.routes.loop_step`) and the plant can run
    it (:meth:`~dualarm_alloc.sim.planar.PlanarSim.compiled`), a control step is
    one compiled call; a step it cannot prove, a disturbance observer, or any
    other plant or allocator takes the general step: the plant's state and
    disturbance, the allocator, the plant's command. With ``Limits(rate=...)``
    each allocation is given the last one as ``tau_prev`` (the first, which has
    none, its torque box alone).

    Records every ``record_every`` steps, and always the first and the last.

    Raises
    ------
    SimulationError
        If an allocation fails, or MuJoCo's integration diverges; it names the step.
    """
    from .._fast.planar_sim import row_layout
    from ..allocators.routes import loop_step

    mj, m, d = plant.mj, plant.model, plant.data
    steps, h = reference.steps, reference.dt
    robot, opts = allocator.robot, allocator.options
    n, dim = robot.n_joints, robot.dim
    u_m = None if opts.thrusters is None else opts.thrusters.m
    rec = _Record(steps // record_every + 2, dim, n, u_m, h, m.nq)
    scene = plant.scene()
    mocap_pos, mocap_quat = d.mocap_pos[0], d.mocap_quat[0]
    est = MomentumObserver(mj, m, d, h) if observer else None
    kp, kd = plant.kp, plant.kd
    Q, QD, F = reference.q, reference.qd, reference.f_e
    # The step's row: what the record reads, written by the compiled step or the general one.
    lay = row_layout(n, u_m or 0, dim)
    row = np.zeros(lay["all"].stop)
    tau, w_d, w_told, q, qd = (row[lay[f]] for f in ("tau", "w_d", "w_told", "q", "qd"))
    u = row[lay["u"]] if u_m is not None else None
    compiled = None
    fast = None if observer else loop_step(allocator.request)
    if fast is not None and hasattr(plant, "compiled"):
        compiled = plant.compiled(fast, row)
    limits = opts.limits
    rated = limits is not None and limits.rate is not None
    first = allocator
    if limits is not None and rated:  # the first step has no previous torque: its box alone
        no_rate = replace(opts, limits=replace(limits, rate=None))
        first = Allocator(robot, allocator.method, weight=allocator.weight, options=no_rate)
    routes: dict[str, int] = {}
    known: FloatArray | None = None

    def general(k: int) -> FloatArray:
        """The general step (the plant's Python, the routing table); what the observer knows."""
        qk, qdk = plant.joints()
        wk = plant.disturbance(k)
        # What the allocator is told: the drag itself, or the observer's estimate of it.
        told = wk if est is None else plant.at_b(est.estimate)
        try:
            load = reference.load(k)  # the planned motion's (None: the static feedforward)
            if rated and k > 0:
                res = allocator(qk, F[k], told, tau_prev=tau.copy(), load=load)
            else:
                res = first(qk, F[k], told, load=load)
        except AllocationError as exc:
            raise SimulationError(f"{type(exc).__name__}: {exc}", k, k * h) from exc
        routes[res.route] = routes.get(res.route, 0) + 1
        q[:], qd[:], w_d[:], w_told[:], tau[:] = qk, qdk, wk, told, res.tau
        if u is not None and res.u is not None:
            u[:] = res.u
        return plant.command(k, res.tau, res.u, wk)

    bad = divergence_counter(mj, d)
    total = rec.N
    stepping = 0.0  # wall-clock time in mj_step
    wall = perf_counter()
    for k in range(steps + 1):
        if compiled is None or compiled(k):
            known = general(k)
        if k % record_every == 0 or k == steps:
            # The PD's share: the position servos on q_ref, their damping implicit.
            pd = kp * (Q[k] - q) + kd * (QD[k] - qd)
            mj.mj_forward(m, d)
            rec.add(k * h, plant.drift(k), plant.measure(), F[k], w_d, w_told, tau + pd, pd,
                    q, u, (d.qpos, mocap_pos, mocap_quat), qd)  # fmt: skip
            if progress is not None:
                progress(rec.r, total)
        t0 = perf_counter()
        mj.mj_step(m, d)
        stepping += perf_counter() - t0
        if bad.number:
            raise SimulationError(_DIVERGED, k, k * h)
        if est is not None and known is not None:
            est.update(known)
    if progress is not None:
        progress(total, total)
    taken = steps + 1 - sum(routes.values())  # the steps the general step did not take
    if fast is not None and taken:
        routes[f"{fast.route} (compiled loop step)"] = taken
    return rec.result(
        robot, friction, steps * h, perf_counter() - wall, stepping, allocator.method, routes,
        reference, scene,
    )  # fmt: skip


def _check_inputs(
    robot: Any,
    method: str,
    duration: Any,
    dt: Any,
    seed: Any,
    contact: Any,
    estimator: Any,
    current_model: Any = "drag",
) -> tuple[float, float]:
    if not isinstance(robot, Robot):
        raise InputError("robot", f"expected a DualArm, got {type(robot).__name__}")
    if method not in METHODS:
        raise InputError("method", f"expected one of {METHODS}, got {method!r}")
    d = check.scalar("duration", duration, positive=True)
    h = check.scalar("dt", dt, positive=True)
    if h > d:
        raise InputError("dt", f"must not exceed the duration ({d:g} s), got {h:g}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise InputError("seed", f"expected a non-negative integer, got {seed!r}")
    if contact not in CONTACTS:
        raise InputError("contact", f"expected one of {CONTACTS}, got {contact!r}")
    if estimator not in ESTIMATORS:
        raise InputError("estimator", f"expected one of {ESTIMATORS}, got {estimator!r}")
    if current_model not in ("drag", "medium"):
        raise InputError("current_model", f"expected 'drag' or 'medium', got {current_model!r}")
    if (
        current_model == "medium"
        and not isinstance(robot, DualArm)
        and getattr(robot, "name", "") != "uvms_rexrov_oberon7x2"
    ):
        raise InputError(
            "robot", "MuJoCo's medium needs the hull: the planar robot or the shipped UVMS"
        )
    return d, h


def servo_limits(plant: Plant) -> dict[str, float]:
    r"""The joint servos' time scales on the model built, and the control steps they allow.

    MuJoCo's position servos (stiffness ``kp``, damping ``kd``) act on the joints
    through the model's inertia. With :math:`\lambda` the largest eigenvalue of the
    joint block of :math:`M^{-1}` (the full mass matrix at the start, the vehicle
    and the other joints free), the stiffest servo mode has :math:`\omega^2 = k_p
    \lambda` and damping :math:`c = k_d \lambda`. ``implicitfast`` integrates the
    damping implicitly and the stiffness explicitly: the mode's update is stable
    iff :math:`\omega^2 h^2 < 4 + 2 c h`, i.e. for :math:`h < (c + \sqrt{c^2 +
    4\omega^2}) / \omega^2`. The servos track with the time constant
    :math:`k_d / k_p`, which a run resolves with :data:`STEPS_PER_SERVO_TIME` steps.

    Returns
    -------
    dict
        ``omega`` [rad/s], ``damping`` [1/s], ``stable`` (the largest stable
        step) and ``resolved`` (the largest step that resolves the tracking)
        [s].
    """
    mj, m, d = plant.mj, plant.model, plant.data
    M = np.zeros((m.nv, m.nv))
    mj.mj_fullM(m, d, M)
    J = plant.joint_dof
    lam = float(np.linalg.eigvalsh(np.linalg.inv(M)[np.ix_(J, J)]).max())
    w2, c = plant.kp * lam, plant.kd * lam
    stable = (c + math.sqrt(c * c + 4 * w2)) / w2
    resolved = plant.kd / plant.kp / STEPS_PER_SERVO_TIME
    return {"omega": math.sqrt(w2), "damping": c, "stable": stable, "resolved": resolved}


def _check_servos(plant: Plant, h: float) -> None:
    """Refuse a control step the model's servos cannot take (:func:`servo_limits`).

    A step they take but coarser than half the welds' time constant is warned of.
    """
    lim = servo_limits(plant)
    why = {
        "stable": f"its stiffest joint servo (omega = {lim['omega']:.4g} rad/s, damping "
        f"{lim['damping']:.4g} 1/s on MuJoCo's inertia) is unstable above {lim['stable']:.3g} s",
        "resolved": f"its joint servos track in kd/kp = {plant.kd / plant.kp:.3g} s, resolved "
        f"by {STEPS_PER_SERVO_TIME:g} steps at most {lim['resolved']:.3g} s each",
    }
    for limit, reason in why.items():
        if h > lim[limit]:
            raise InputError("dt", f"{h:g} s is too coarse for the model: {reason}")
    if h > 0.5 * WELD_SOLREF[0]:
        import warnings

        warnings.warn(
            f"dt = {h:g} s: MuJoCo softens the welds' {WELD_SOLREF[0]:g} s to 2 dt = {2 * h:g} s, "
            "so the vehicle gives way more than at 1 kHz", UserWarning, stacklevel=4,
        )  # fmt: skip


def _check_memory(robot: Robot, duration: float, dt: float, record_every: int) -> None:
    """Refuse a run whose plan and record would not fit :data:`MEMORY_BUDGET`."""
    steps = duration / dt + 1.0
    n, d = robot.n_joints, robot.dim
    plan = steps * (6 * n + 3 * d + 8)  # the reference's rows: q, qd, qdd, loads, wrench, ...
    record = (steps / record_every + 2.0) * (4 * d + 5 * n + 22)  # with qd, qpos, mocap
    need = 8.0 * (plan + record)
    if not need <= MEMORY_BUDGET:
        raise InputError(
            "duration", f"{duration:g} s at dt = {dt:g} s is {steps:.3g} control steps: its plan "
            f"and record would take {need / 1024**3:.3g} GiB, over the "
            f"{MEMORY_BUDGET / 1024**3:g} GiB budget (sim.run.MEMORY_BUDGET): a shorter duration "
            "or a larger dt"
        )  # fmt: skip


def simulate(
    robot: Robot | None = None,
    method: str = "exact",
    *,
    duration: float = 10.0,
    dt: float = 1e-3,
    seed: int = 0,
    current: Any = None,
    current_model: str = "drag",
    contact: str = "weld",
    estimator: str = "ideal",
    record_every: int = 10,
    progress: Callable[[int, int], None] | None = None,
    calibrate: bool = True,
    feedforward: str = "dynamic",
    task_duration: float | None = None,
    motion: Any = "min_change",
    **allocation_options: Any,
) -> SimResult:
    """Simulate the paper's scenario in MuJoCo with ``method`` in the loop.

    Parameters
    ----------
    robot : DualArm or SpatialDualArm, optional
        The robot: the paper's planar robot (the default,
        :meth:`DualArm.paper`) on the paper's arc, or a spatial robot (the
        shipped UVMS) on the spatial scenario's plate circle.
    method : {"exact", "paper", "qp", "none"}
        The allocator (as :func:`dualarm_alloc.allocate`).
    duration : float
        Simulated time [s], finite and positive.
    dt : float
        Control and integration step [s] (1 kHz by default); at most what the
        model's joint servos take (:func:`servo_limits`).
    seed : int
        Seed of the scenario's current.
    current : CurrentModel or Current3D, optional
        The current's processes; default the scenario's (the planar one
        calibrated as the scenario calibrates it, see ``calibrate``).
    current_model : {"drag", "medium"}
        How the current acts on the vehicle. ``"drag"`` (the default): the
        library's drag model (:class:`~dualarm_alloc.scenario.drag.Drag`, on the
        water velocity relative to the hull) applied every step at B.
        ``"medium"`` (a robot with a hull: the planar one, the shipped UVMS):
        MuJoCo's own medium, ``opt.wind`` set to
        the water velocity every step, ``opt.density`` sea water, the hull an
        ellipsoid fluid shape; the drag is then whatever MuJoCo computes
        (``qfrc_fluid``), and ``w_d`` reports it.
    contact : {"weld", "friction"}
        ``"weld"``: the tool welded to the frame that carries it along the
        path. ``"friction"``: the tool tip presses a work piece through a
        Coulomb contact (:data:`~.plans.FRICTION_MU`) and holds still at the start; the
        planar robot asks for :data:`~.plans.FRICTION_NORMAL` into the piece plus the
        paper's tangential force, a spatial robot for the plate circle's first
        wrench, ramped in over :data:`~.plans.RAMP`; ``SimResult.slip`` says how far it slid.
    estimator : {"ideal", "observer"}
        ``"ideal"``: the allocator is given the drag the simulation applies.
        ``"observer"``: it is given the estimate of
        :class:`~dualarm_alloc.sim.observer.MomentumObserver`, built from the
        measured motion, its own torques and the hand wrenches.
    record_every : int
        Record every this many control steps.
    progress : callable, optional
        ``progress(done, total)`` every recorded step.
    calibrate : bool
        Planar robot: scale the current's speed so that the largest drag at B
        along the planned path is the paper's 201.07 N, as the scenario does
        (the default). ``False``: the current's speeds as given [m/s]. A
        spatial robot's current is always taken as given.
    feedforward : {"dynamic", "static"}
        ``"dynamic"`` (the default): every allocation carries the planned
        motion's inertial load (:mod:`dualarm_alloc.dynamics`: the rigid
        bodies, the hull's added mass and ``C_A`` in the water), found once
        along the plan, so that the torque delivers ``f_e`` and balances the
        vehicle while the robot moves. ``"static"``: the allocation of a robot
        at rest, the PD alone catching the motion's loads.
    task_duration : float, optional
        How long the task's path takes [s]: the paper's arc and the plate
        circle take 10 s; 1 s traverses them 10x faster. The run still lasts
        ``duration`` (the robot holds the path's end after it).
    motion : {"min_change", "planned"} or PlannedMotion
        The closed chain's free motion along the task's path: the minimum
        change of the joints (the paper's; a spatial robot's holds the vehicle
        still and moves the tool arm alone), ``"planned"``
        (:func:`dualarm_alloc.plan.plan_motion` under this run's current,
        planned here: the planar robot for the least peak torque, the shipped
        UVMS for the least peak thrust when the run has thrusters and the least
        peak torque otherwise, its vehicle moving within the plan's bounds), or
        a plan made already for this run's seed, current and calibration (the
        UVMS: its seed, current, task, damping and ``task_duration``). A
        spatial robot other than the shipped UVMS runs its minimum change.
    **allocation_options
        Options of ``method="qp"`` (``limits``, ``thrusters``, ...).

    Returns
    -------
    SimResult

    Raises
    ------
    InputError
        For a bad argument (``dt <= 0``, a duration that is not finite, an
        unknown method, contact or estimator, options a method does not take),
        or a run whose plan and record would exceed :data:`MEMORY_BUDGET`.
    SimulationError
        If an allocation fails during the run, or MuJoCo's integration diverges
        (``mjWARN_BADQACC``: MuJoCo would reset the state and carry on); it
        names the step.
    ExtraNotInstalled
        Without MuJoCo (``pip install 'dualarm_alloc[sim]'``).
    """
    from .plans import planar_plan, spatial_plan

    rob = DualArm.paper() if robot is None else robot
    T, h = _check_inputs(rob, method, duration, dt, seed, contact, estimator, current_model)
    if isinstance(record_every, bool) or not isinstance(record_every, int) or record_every < 1:
        raise InputError("record_every", f"expected a positive integer, got {record_every!r}")
    _check_memory(rob, T, h, record_every)
    if not isinstance(calibrate, (bool, np.bool_)):
        raise InputError("calibrate", f"expected a bool, got {calibrate!r}")
    if feedforward not in FEEDFORWARDS:
        raise InputError("feedforward", f"expected one of {FEEDFORWARDS}, got {feedforward!r}")
    if task_duration is not None:
        task_duration = check.scalar("task_duration", task_duration, positive=True)
    dynamic = feedforward == "dynamic"
    # The one check of the method and its options, shared with allocate and Allocator.
    step = Allocator(rob, method, **allocation_options)
    thrusters = allocation_options.get("thrusters")
    medium = current_model == "medium"
    if isinstance(rob, DualArm):
        plant, ref = planar_plan(rob, T, h, seed, current, contact, medium, calibrate, thrusters,
                                 dynamic, task_duration, motion)  # fmt: skip
    else:
        plant, ref = spatial_plan(rob, T, h, seed, current, contact, medium, thrusters, dynamic,
                                  task_duration, motion)  # fmt: skip
    _check_servos(plant, h)
    return run_loop(
        plant,
        ref,
        step,
        record_every=record_every,
        progress=progress,
        observer=estimator == "observer",
        friction=contact == "friction",
    )
