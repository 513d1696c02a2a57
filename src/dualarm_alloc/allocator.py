"""A prepared allocator for a control loop: options checked once, one call a step."""

from __future__ import annotations

import inspect
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, cast

from numpy.typing import ArrayLike

from . import _validate as check
from .allocate import METHODS, allocate
from .backends import get_backend
from .exceptions import InputError
from .kinematics import Kinematics
from .limits import Limits, WrenchLimits
from .model import as_robot
from .qp import _default_options, allocate_qp, check_option_types
from .qp_default import default_step_33
from .qp_problem import DEFAULT_ORDER
from .result import AllocationResult

if TYPE_CHECKING:
    from .model import DualArm

__all__ = ["Allocator"]

#: Options of ``method="qp"`` that an :class:`Allocator` fixes (``tau_prev`` is per call).
QP_OPTIONS = tuple(
    name
    for name, p in inspect.signature(allocate_qp).parameters.items()
    if p.kind is p.KEYWORD_ONLY and name not in ("weight", "tau_prev")
)


class Allocator:
    r"""Torque allocation with the robot, the method and its options fixed.

    ``Allocator(robot, method, **options)(q, f_e, w_d)`` returns what
    ``allocate(robot, q, f_e, w_d, method, **options)`` returns, for a
    controller that calls it every step: the options are checked once, here
    (a missing backend raises now, not at the first binding step), and the
    paper's 3 + 3 robot with the default QP options goes straight from ``q``
    to the two box least squares of :mod:`dualarm_alloc.qp_default`.

    Parameters
    ----------
    robot : DualArm
        The robot.
    method : {"qp", "exact", "paper", "none"}
        As in :func:`~dualarm_alloc.allocate`; default ``"qp"``.
    weight : (n, n) array_like, optional
        SPD torque metric, as in :func:`~dualarm_alloc.allocate`.
    **options
        Options of ``method="qp"`` (see :func:`~dualarm_alloc.allocate`),
        all but ``tau_prev``, which changes every step and is passed to the
        call.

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
    >>> res.status.value, res.solver, res.active
    ('compensation_partial', 'boxls', ('tau[3]:upper', 'tau[5]:lower'))
    """

    def __init__(
        self,
        robot: DualArm,
        method: str = "qp",
        *,
        weight: ArrayLike | None = None,
        **options: Any,
    ) -> None:
        as_robot(robot)
        if method not in METHODS:
            raise InputError("method", f"expected one of {METHODS}, got {method!r}")
        n = robot.n_joints
        W = None if weight is None else check.spd("weight", weight, n)
        if "tau_prev" in options:
            raise InputError("tau_prev", "changes every step: pass it to the call, not here")
        if method != "qp" and options:
            raise InputError(
                "options", f"method {method!r} takes no options, got {sorted(options)}"
            )
        unknown = sorted(set(options) - set(QP_OPTIONS))
        if unknown:
            raise InputError(
                "options", f"unknown options {unknown}; expected some of {QP_OPTIONS}"
            )
        check_option_types(
            options.get("limits"),
            options.get("thrusters"),
            options.get("statics", "loop"),
            options.get("priority", "strict"),
        )
        for name in ("clamp_limits", "contact_limits"):
            value = options.get(name)
            if value is not None and not isinstance(value, WrenchLimits):
                raise InputError(name, f"expected a WrenchLimits, got {type(value).__name__}")
        if isinstance(options.get("backend"), str):
            options["backend"] = get_backend(options["backend"])
        if "order" in options:
            options["order"] = tuple(options["order"])
        self.robot = robot
        self.method = method
        self.weight = W
        self.options: Mapping[str, Any] = dict(options)
        limits = options.get("limits")
        self._limits: Limits | None = limits
        self._fast = method == "qp" and _default_options(
            robot,
            W,
            limits,
            options.get("thrusters"),
            options.get("statics", "loop"),
            options.get("backend"),
            options.get("priority", "strict"),
            options.get("order", DEFAULT_ORDER),
            options.get("row_weights"),
            options.get("task_band"),
            options.get("clamp_limits"),
            options.get("contact_limits"),
        )
        if limits is not None:  # a malformed torque box fails now (the rate box needs tau_prev)
            Limits(limits.tau_max, limits.tau_min).bounds(n)

    def __call__(
        self,
        q: ArrayLike | Kinematics,
        f_e: ArrayLike,
        w_d: ArrayLike,
        *,
        tau_prev: ArrayLike | None = None,
    ) -> AllocationResult:
        """Allocate at one configuration.

        Parameters
        ----------
        q : (n,) array_like or Kinematics
            Closed configuration, paper order [rad], or its kinematics.
        f_e : (3,) array_like
            Task wrench at E, moment about E [N, N, N·m].
        w_d : (3,) array_like
            Disturbance wrench on the platform at B, moment about B [N, N, N·m].
        tau_prev : (n,) array_like, optional
            Previous torque, for ``Limits.rate`` [N·m].

        Returns
        -------
        AllocationResult
            As :func:`~dualarm_alloc.allocate` returns it.
        """
        robot = self.robot
        if self._fast and not (isinstance(q, Kinematics) and q.n != 6):
            limits = cast(Limits, self._limits)  # the fast path has limits
            out = default_step_33(robot, q, f_e, w_d, limits, tau_prev)
            if isinstance(out, AllocationResult):
                return out
            q = out  # the general cascade (or its errors) from here
        if self.method != "qp":
            return allocate(robot, q, f_e, w_d, self.method, weight=self.weight)
        return allocate(
            robot, q, f_e, w_d, "qp", weight=self.weight, tau_prev=tau_prev, **self.options
        )

    def __repr__(self) -> str:
        opts = ", ".join(f"{k}={v!r}" for k, v in self.options.items())
        return f"Allocator(method={self.method!r}{', ' if opts else ''}{opts})"
