"""Value objects returned by the library: the audit and the allocation result."""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np

from ._validate import FloatArray

if TYPE_CHECKING:
    from .kinematics import Kinematics

__all__ = ["AllocationResult", "Audit", "LevelResidual", "Residuals", "Status", "residuals"]


def _freeze(*arrays: object) -> None:
    """Make the given arrays (those a value object owns) read-only."""
    for value in arrays:
        if isinstance(value, np.ndarray):
            value.setflags(write=False)


class Status(str, Enum):
    """Outcome of an allocation.

    ``OPTIMAL``: every priority level is met (closed forms always report it;
    they see no limits). ``TASK_DEGRADED``: the task wrench cannot be met
    within the hard limits. ``COMPENSATION_PARTIAL``: the task is met but part
    of the platform wrench is left for the vehicle (``AllocationResult.s_r``).
    There is no "singular" status: a singular configuration raises
    :class:`~dualarm_alloc.SingularConfigurationError` instead of returning a
    damped torque that would deliver another wrench than the audit reports.
    """

    OPTIMAL = "optimal"
    TASK_DEGRADED = "task_degraded"
    COMPENSATION_PARTIAL = "compensation_partial"


@dataclass(frozen=True, eq=False)
class Audit:
    r"""Wrenches a torque really produces in the closed chain (DESIGN Sect. 3).

    Attributes
    ----------
    w_e : (3,) ndarray
        Wrench the robot exerts on the environment at E, moment about E
        [N, N, N·m].
    s : (3,) ndarray
        Wrench on the platform at B from anything but the arms that keeps it
        in equilibrium (thrust, or what the vehicle must fight); ``s = 0``
        means compensated [N, N, N·m].
    w_O : (3,) ndarray
        Wrench the robot exerts on the clamped structure at O, moment about O
        [N, N, N·m].
    residual : float
        Joint-space equilibrium residual of Eq. (S) [N·m]; zero (to rounding)
        for six joints, and the part of ``tau`` no wrench can balance for more.
    """

    w_e: FloatArray
    s: FloatArray
    w_O: FloatArray
    residual: float = 0.0

    def __post_init__(self) -> None:
        _freeze(self.w_e, self.s, self.w_O)

    def __repr__(self) -> str:
        def f(a: FloatArray) -> str:
            return np.array2string(a, precision=4)

        return f"Audit(w_e={f(self.w_e)}, s={f(self.s)}, w_O={f(self.w_O)})"


@dataclass(frozen=True, eq=False)
class LevelResidual:
    """Residual of one priority level.

    Attributes
    ----------
    name : str
        ``"task"``, ``"compensation"`` or ``"effort"``.
    value : ndarray
        The residual vector (for ``effort``, the scalar cost as a 1-vector).
    """

    name: str
    value: FloatArray

    @property
    def norm(self) -> float:
        """Euclidean norm of the residual."""
        return float(np.linalg.norm(self.value))


@dataclass(frozen=True, eq=False)
class Residuals:
    r"""Residuals of the task and compensation levels, in both bookkeepings.

    Attributes
    ----------
    task : (3,) ndarray
        Audited task error :math:`w_e - f_e` [N, N, N·m].
    compensation : (3,) ndarray
        Audited platform wrench left for the vehicle's own controller after
        the arms and the thrusters: ``s - B_u u`` (``s`` without thrusters)
        [N, N, N·m].
    task_paper : (3,) ndarray
        The paper's serial bookkeeping :math:`(J_e^T)^+ \tau - f_e`
        (computed when first read).
    compensation_paper : (n-3,) ndarray
        The paper's parallel bookkeeping :math:`\Gamma^T \tau + J_b^T w_d`
        [N·m] (computed when first read).
    """

    task: FloatArray
    compensation: FloatArray
    _J_e: FloatArray = field(repr=False)
    _Gamma: FloatArray = field(repr=False)
    _J_b: FloatArray = field(repr=False)
    _tau: FloatArray = field(repr=False)
    _f_e: FloatArray = field(repr=False)
    _w_d: FloatArray = field(repr=False)

    def __post_init__(self) -> None:
        _freeze(self.task, self.compensation)

    @cached_property
    def task_paper(self) -> FloatArray:
        r""":math:`(J_e^T)^+ \tau - f_e` [N, N, N·m]."""
        J = self._J_e
        out: FloatArray = np.linalg.solve(J @ J.T, J @ self._tau) - self._f_e
        out.setflags(write=False)
        return out

    @cached_property
    def compensation_paper(self) -> FloatArray:
        r""":math:`\Gamma^T \tau + J_b^T w_d` [N·m]."""
        out: FloatArray = self._Gamma.T @ self._tau + self._J_b.T @ self._w_d
        out.setflags(write=False)
        return out


@dataclass(frozen=True, eq=False)
class AllocationResult:
    """What an allocator decided, and what it really does.

    Attributes
    ----------
    tau : (n,) ndarray
        Joint torques, paper order [N·m].
    audit : Audit
        The wrenches ``tau`` produces with the disturbance (statics audit).
    residuals : Residuals
        Task and compensation residuals, audited and in the paper's terms.
    method : str
        ``"paper"``, ``"exact"`` or ``"qp"``.
    status : Status
        Outcome.
    solve_time : float
        Wall time of the allocation, audit excluded [s].
    solver : str or None
        Backend that solved a QP, ``None`` for closed forms or when the QP was
        skipped because the unconstrained optimum was feasible.
    u : (m,) ndarray or None
        Thruster commands, when the vehicle has thrusters.
    s_r : (3,) ndarray or None
        Platform wrench left after arms and thrusters, for the vehicle's own
        controller [N, N, N·m].
    levels : tuple of LevelResidual
        Residual of every priority level, in priority order (QP only).
    active : tuple of str
        Hard constraints active at the solution (QP only).
    """

    tau: FloatArray
    audit: Audit
    residuals: Residuals
    method: str
    status: Status = Status.OPTIMAL
    solve_time: float = 0.0
    solver: str | None = None
    u: FloatArray | None = None
    s_r: FloatArray | None = None
    levels: tuple[LevelResidual, ...] = field(default_factory=tuple)
    active: tuple[str, ...] = field(default_factory=tuple)

    def __post_init__(self) -> None:
        _freeze(self.tau, self.u, self.s_r)


def residuals(
    kin: Kinematics,
    tau: FloatArray,
    f_e: FloatArray,
    w_d: FloatArray,
    aud: Audit,
    thrust: FloatArray | None = None,
) -> Residuals:
    """Task and compensation residuals of ``tau``, audited and in the paper's terms.

    ``thrust`` is the thrusters' wrench ``B_u u`` at B, if any.
    """
    left = aud.s if thrust is None else aud.s - thrust
    return Residuals(aud.w_e - f_e, left, kin.J_e, kin.Gamma, kin.J_b, tau, f_e, w_d)
