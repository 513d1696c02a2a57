"""The one entry point of the allocators: :func:`allocate`."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from numpy.typing import ArrayLike

from .allocators import routes
from .allocators.options import METHODS, request
from .dynamics import motion_arrays
from .result import AllocationResult

if TYPE_CHECKING:
    from .robot import Kinematics, Robot

__all__ = ["METHODS", "allocate"]


def allocate(
    robot: Robot,
    q: ArrayLike | Kinematics,
    f_e: ArrayLike,
    w_d: ArrayLike,
    method: str = "exact",
    *,
    weight: ArrayLike | str | None = None,
    tau_prev: ArrayLike | None = None,
    qd: ArrayLike | None = None,
    qdd: ArrayLike | None = None,
    water: ArrayLike | None = None,
    **options: Any,
) -> AllocationResult:
    r"""Joint torques that deliver the task wrench and balance the platform.

    Parameters
    ----------
    robot : DualArm or SpatialDualArm
        The robot: planar (``robot.dim == 3``) or from a URDF (``dim == 6``).
    q : (n,) array_like or Kinematics
        Closed configuration in the robot's joint order [rad, m], or its
        prepared kinematics (``robot.kinematics(q)``), which saves
        recomputing it.
    f_e : (d,) array_like
        Task wrench the tool must exert on the work piece at E, moment about E,
        ``d = robot.dim``: ``(f_x, f_y, m)`` planar, ``(f, m)`` in world axes
        spatial [N, N·m].
    w_d : (d,) array_like
        Disturbance wrench on the platform at B, moment about B [N, N·m].
    method : {"exact", "paper", "qp", "none"}
        ``"exact"``: :math:`\tau^* = J_e^T f_e - J_B^T w_d`. ``"none"``: the
        task torque :math:`J_e^T f_e` without compensation (Eq. 3 with
        :math:`\tau_0 = 0`; its audit shows :math:`s = -w_d`). ``"paper"``:
        Eq. (10) (see :mod:`dualarm_alloc.allocators.closed_form`). ``"qp"``: the
        prioritised QP with hard limits (see :mod:`dualarm_alloc.allocators.qp`).
    weight : (n, n) array_like or "inertia", optional
        SPD torque metric for the generalised inverse of ``"paper"``, or the
        effort weight of ``"qp"``. ``"inertia"`` (``"paper"`` only): the
        inverse of the closed chain's joint-space inertia at ``q``, the
        vehicle's added mass included, the paper's dynamically consistent
        inverse (needs the extra ``urdf``).
    tau_prev : (n,) array_like, optional
        Previous torque, for ``Limits.rate`` of ``"qp"`` [N·m].
    qd, qdd : (n,) array_like, optional
        The robot in motion: joint rates and accelerations along the closed
        loop [rad/s, rad/s²]. Their inertial load (:mod:`dualarm_alloc.dynamics`,
        Pinocchio: the extra ``urdf``) joins (S); every method then delivers
        its wrench at the tool and the planned acceleration of the vehicle, and
        the audit is the dynamic one. ``qd = qdd = 0`` is the static answer.
    water : (2,) or (3,) array_like, optional
        The water's velocity in world axes [m/s], with ``qd`` and ``qdd``: the
        vehicle's added mass acts on its velocity relative to the water.
    **options
        Options of ``method="qp"``; the closed forms accept none:

        limits : Limits, optional
            Torque box (and rate bound) [N·m].
        thrusters : Thrusters, optional
            Vehicle thrusters, with their bounds and cost.
        statics : {"loop", "paper"}
            ``"loop"`` (default): the audited closed-chain statics.
            ``"paper"``: the paper's bookkeeping; reproduces Eq. (10) when
            no limit is active.
        backend : str or Backend, optional
            Registry name (``available_backends()``) or an instance;
            ``None`` picks the default: the library's own exact solver
            (``"native"``) and the specialised routes of the routing table.
        priority : {"strict", "weighted"}
            Strict lexicographic (default) or one weighted QP.
        order : sequence of str
            Permutation of ``("task", "compensation", "effort")``.
        row_weights : mapping of str to array_like, optional
            Per-row weights of a level's residual (default 1: plain SI
            Euclidean norm).
        priority_weights : mapping of str to float, optional
            Level weights of ``priority="weighted"`` (default task 1e6,
            compensation 1e3, effort 1).
        task_band : (d,) array_like, optional
            Tolerance of the task wrench, element by element: the task level
            is met anywhere in ``f_e ± task_band`` [N, N, N·m].
        clamp_limits : WrenchLimits, optional
            Capacity of the clamp: polygon on ``w_O`` (moment about O).
        contact_limits : WrenchLimits, optional
            Capacity of the task contact: polygon on ``w_e`` (moment about E).
        skip_unconstrained : bool
            Return the unconstrained optimum without building a QP when it
            is within the limits (default True).
        fallback : str, Backend or None
            What to do when the backend fails (a :class:`SolverError`: its
            own exception, an iteration limit, a bad status). ``"auto"``
            (default): if the backend was the default one, retry with DAQP,
            cvxpy + Clarabel, then OSQP, where installed (an active-set
            solver can stall on a degenerate vertex that an interior-point
            method passes); a backend the user named is never replaced
            silently. A name or instance: retry with that one. ``None``:
            raise. ``AllocationResult.route`` then says what failed and why,
            ``AllocationResult.solver`` names the solver that answered.
            Contradictory hard constraints (:class:`InfeasibleError`) are
            not retried.
        options : QPOptions
            All of the above at once, checked (instead of keywords).

    Returns
    -------
    AllocationResult
        Torques, their audit and residuals.

    The route that answers is chosen by the routing table
    (:mod:`dualarm_alloc.allocators.routes`); ``result.route`` names it.

    Raises
    ------
    InputError
        For an unknown method or option, or a malformed argument.
    SingularConfigurationError
        At a singular configuration (``G_v`` or the audit).
    InfeasibleError
        Where the hard constraints contradict each other.
    SolverError
        Where the solver fails and ``fallback`` allows no other.

    See Also
    --------
    Allocator : the same allocation with the options checked once, for a
        control loop.
    """
    req = request(robot, method, weight, options)
    motion = None if qd is None and qdd is None and water is None else (
        motion_arrays(robot, qd, qdd, water)
    )  # fmt: skip
    return routes.solve(routes.AllocationProblem(req, q, f_e, w_d, tau_prev, motion))
