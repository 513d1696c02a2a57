"""The one entry point of the allocators: :func:`allocate`."""

from __future__ import annotations

from time import perf_counter
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from . import _validate as check
from ._validate import FloatArray
from .closed_form import exact_torque, paper_task_wrench, paper_torque
from .exceptions import InputError
from .kinematics import Kinematics
from .result import AllocationResult, Audit, Residuals, Status
from .statics import audit as _audit

if TYPE_CHECKING:
    from .model import DualArm

__all__ = ["METHODS", "allocate", "residuals"]

#: Names accepted by ``allocate(..., method=...)``.
METHODS = ("paper", "exact")


def residuals(
    kin: Kinematics, tau: FloatArray, f_e: FloatArray, w_d: FloatArray, aud: Audit
) -> Residuals:
    """Task and compensation residuals of ``tau``, audited and in the paper's terms."""
    return Residuals(
        task=aud.w_e - f_e,
        compensation=aud.s.copy(),
        task_paper=paper_task_wrench(kin, tau) - f_e,
        compensation_paper=kin.Gamma.T @ tau + kin.J_b.T @ w_d,
    )


def allocate(
    robot: DualArm,
    q: ArrayLike | Kinematics,
    f_e: ArrayLike,
    w_d: ArrayLike,
    method: str = "exact",
    *,
    weight: ArrayLike | None = None,
    **options: Any,
) -> AllocationResult:
    r"""Joint torques that deliver the task wrench and balance the platform.

    Parameters
    ----------
    robot : DualArm
        The robot.
    q : (n,) array_like or Kinematics
        Closed configuration, paper order [rad], or its prepared kinematics
        (``robot.kinematics(q)``), which saves recomputing it.
    f_e : (3,) array_like
        Task wrench the tool must exert on the work piece at E, moment about E
        [N, N, N·m].
    w_d : (3,) array_like
        Disturbance wrench on the platform at B, moment about B [N, N, N·m].
    method : {"exact", "paper"}
        ``"exact"``: :math:`\tau^* = J_e^T f_e - J_B^T w_d`. ``"paper"``:
        Eq. (10) (see :mod:`dualarm_alloc.closed_form`).
    weight : (n, n) array_like, optional
        SPD torque metric for the generalised inverse of ``"paper"``
        (``M^{-1}`` for the inertia-weighted inverse), or the effort weight of
        ``"qp"``.
    **options
        Options of the QP method; none are accepted by the closed forms.

    Returns
    -------
    AllocationResult
        Torques, their audit and residuals.

    Raises
    ------
    InputError
        For an unknown method or option, or a malformed argument.
    """
    if method not in METHODS:
        raise InputError("method", f"expected one of {METHODS}, got {method!r}")
    kin = q if isinstance(q, Kinematics) else robot.kinematics(q)
    if kin.n != robot.n_joints:
        raise InputError("q", f"kinematics of {kin.n} joints for a robot of {robot.n_joints}")
    fe = check.vector("f_e", f_e, 3)
    wd = check.vector("w_d", w_d, 3)
    W = None if weight is None else check.spd("weight", weight, kin.n)
    if options:
        raise InputError("options", f"method {method!r} takes no options, got {sorted(options)}")
    t0 = perf_counter()
    if method == "paper":
        tau = paper_torque(kin, fe, wd, W)
    else:
        if W is not None:
            raise InputError("weight", "method 'exact' has a unique torque and takes no weight")
        tau = exact_torque(kin, fe, wd)
    elapsed = perf_counter() - t0
    aud = _audit(robot, kin, tau, wd)
    if not np.all(np.isfinite(tau)):  # pragma: no cover - guarded by the kinematics checks
        raise InputError("tau", "the closed form produced a non-finite torque")
    return AllocationResult(
        tau=tau,
        audit=aud,
        residuals=residuals(kin, tau, fe, wd, aud),
        method=method,
        status=Status.OPTIMAL,
        solve_time=elapsed,
    )
