"""A prepared allocator for a control loop: options checked once, one call a step."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from numpy.typing import ArrayLike

from .allocators import routes
from .allocators.options import QPOptions, Request, request
from .dynamics import motion_arrays
from .dynamics.tree import InertialLoad
from .exceptions import InputError
from .limits import Limits
from .result import AllocationResult

if TYPE_CHECKING:
    from .robot import Kinematics, Robot

__all__ = ["Allocator"]


class Allocator:
    r"""Torque allocation with the robot, the method and its options fixed.

    ``Allocator(robot, method, **options)(q, f_e, w_d)`` returns what
    ``allocate(robot, q, f_e, w_d, method, **options)`` returns, for a
    controller that calls it every step: the method and its options are
    checked once, here (:func:`~dualarm_alloc.allocators.options.request`;
    a missing backend raises now, not at the first binding step), and every
    call hands the same checked request to the routing table as
    :func:`~dualarm_alloc.allocate` does.

    Parameters
    ----------
    robot : DualArm or SpatialDualArm
        The robot.
    method : {"qp", "exact", "paper", "none"}
        As in :func:`~dualarm_alloc.allocate`; default ``"qp"``.
    weight : (n, n) array_like, optional
        SPD torque metric, as in :func:`~dualarm_alloc.allocate`.
    **options
        Options of ``method="qp"`` (see :func:`~dualarm_alloc.allocate`),
        or ``options=QPOptions(...)``; ``tau_prev`` changes every step and is
        passed to the call.

    Raises
    ------
    InputError
        For an unknown method or option, a malformed option, or options
        given to a closed form.
    BackendNotFound
        If a named backend is not installed.

    Examples
    --------
    >>> import numpy as np
    >>> from dualarm_alloc import Allocator, DualArm, Limits
    >>> robot = DualArm.paper()
    >>> step = Allocator(robot, limits=Limits(tau_max=20.0))
    >>> q = np.array([-1.1, -1.3, 1.0, np.pi / 2 - 0.6, -1.2, -0.9])
    >>> res = step(q, [10.0, 50.0, 0.0], [150.0, -80.0, 12.0])
    >>> res.status.value, res.solver, res.route, res.active
    ('compensation_partial', 'boxls', 'planar-3+3-box', ('tau[3]:upper', 'tau[5]:lower'))
    """

    def __init__(
        self,
        robot: Robot,
        method: str = "qp",
        *,
        weight: ArrayLike | None = None,
        **options: Any,
    ) -> None:
        if "tau_prev" in options:
            raise InputError("tau_prev", "changes every step: pass it to the call, not here")
        req = request(robot, method, weight, options)
        opts = req.options  # its backend found by the request, once
        if opts.limits is not None:  # a torque box of the wrong length fails now
            Limits(opts.limits.tau_max, opts.limits.tau_min).bounds(robot.n_joints)
        self.robot = robot
        self.method = method
        self.weight = req.weight
        self.options = opts
        self._request = req
        from ._fast.native import warm_up  # compile or load the kernels now, not in a step

        warm_up()

    @property
    def request(self) -> Request:
        """The checked request every call hands to the routing table."""
        return self._request

    def __call__(
        self,
        q: ArrayLike | Kinematics,
        f_e: ArrayLike,
        w_d: ArrayLike,
        *,
        tau_prev: ArrayLike | None = None,
        qd: ArrayLike | None = None,
        qdd: ArrayLike | None = None,
        water: ArrayLike | None = None,
        load: InertialLoad | None = None,
    ) -> AllocationResult:
        """Allocate at one configuration.

        Parameters
        ----------
        q : (n,) array_like or Kinematics
            Closed configuration in the robot's joint order [rad, m], or its
            kinematics.
        f_e : (d,) array_like
            Task wrench at E, moment about E [N, N·m].
        w_d : (d,) array_like
            Disturbance wrench on the platform at B, moment about B [N, N·m].
        tau_prev : (n,) array_like, optional
            Previous torque, for ``Limits.rate`` [N·m].
        qd, qdd, water : array_like, optional
            The robot in motion, as in :func:`~dualarm_alloc.allocate`.
        load : InertialLoad, optional
            Instead of ``qd`` and ``qdd``: the motion's inertial load where the
            caller has it (:func:`dualarm_alloc.dynamics.inertial_load`; a
            simulation finds it along its plan once).

        Returns
        -------
        AllocationResult
            As :func:`~dualarm_alloc.allocate` returns it.
        """
        if load is not None:
            if not (qd is None and qdd is None and water is None):
                raise InputError("load", "give the motion's load or its qd and qdd, not both")
            if not isinstance(load, InertialLoad):
                raise InputError("load", f"expected an InertialLoad, got {type(load).__name__}")
            return routes.solve(
                routes.AllocationProblem(self._request, q, f_e, w_d, tau_prev, load)
            )
        if qd is None and qdd is None and water is None:
            return routes.solve(routes.AllocationProblem(self._request, q, f_e, w_d, tau_prev))
        motion = motion_arrays(self.robot, qd, qdd, water)
        return routes.solve(routes.AllocationProblem(self._request, q, f_e, w_d, tau_prev, motion))

    def __repr__(self) -> str:
        given = {
            name: getattr(self.options, name)
            for name, f in QPOptions.__dataclass_fields__.items()
            if f.init and getattr(self.options, name) is not f.default
        }
        opts = ", ".join(f"{k}={v!r}" for k, v in given.items())
        return f"Allocator(method={self.method!r}{', ' if opts else ''}{opts})"
