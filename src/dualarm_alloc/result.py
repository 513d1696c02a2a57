"""Value objects returned by the library: the audit, the allocation result and its status.

The status of an allocation is decided here, once, for every route
(:func:`level_status`): a priority level is missed where its residual exceeds
:data:`STATUS_TOL`, relative to its target.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from enum import Enum
from typing import TYPE_CHECKING, Any

import numpy as np

from ._fast.small import readonly as _ro
from ._validate import FloatArray

if TYPE_CHECKING:
    from .robot import Kinematics

__all__ = [
    "STATUSES",
    "STATUS_TOL",
    "AllocationResult",
    "Audit",
    "LevelResidual",
    "Residuals",
    "Status",
    "batch_status",
    "level_status",
    "residuals",
]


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


#: A level residual (N, N·m) above this, relative to max(1, |target|_inf), sets
#: the status ``task_degraded`` or ``compensation_partial``.
STATUS_TOL = 1e-6
#: :func:`level_status`'s codes.
STATUSES = (Status.OPTIMAL, Status.TASK_DEGRADED, Status.COMPENSATION_PARTIAL)


def level_status(task: Any, comp: Any, f_e: Any, w_d: Any) -> int:
    """The status of the task and compensation residuals: an index into :data:`STATUSES`.

    A level is missed where its residual's norm exceeds :data:`STATUS_TOL`
    relative to ``max(1, |target|_inf)`` (``f_e`` for the task, ``w_d`` for
    the compensation); squared norms against squared tolerances, no square
    roots. Plain loops: written once for lists and arrays, and compiled where
    the compiled kernels call it; :func:`batch_status` is the same rule on a
    batch.
    """
    tol_t = 1.0
    tol_c = 1.0
    t2 = 0.0
    c2 = 0.0
    for i in range(len(f_e)):
        tol_t = max(tol_t, abs(f_e[i]))
        tol_c = max(tol_c, abs(w_d[i]))
        t2 += task[i] * task[i]
        c2 += comp[i] * comp[i]
    if t2 > (STATUS_TOL * tol_t) ** 2:
        return 1
    if c2 > (STATUS_TOL * tol_c) ** 2:
        return 2
    return 0


def batch_status(task: FloatArray, comp: FloatArray, f_e: FloatArray, w_d: FloatArray) -> Any:
    """:func:`level_status` of every row of a batch (``(N, d)`` arrays): ``(N,)`` indices."""
    tol_t = STATUS_TOL * np.maximum(1.0, np.abs(f_e).max(axis=1))
    tol_c = STATUS_TOL * np.maximum(1.0, np.abs(w_d).max(axis=1))
    t2 = np.einsum("ij,ij->i", task, task)
    c2 = np.einsum("ij,ij->i", comp, comp)
    return np.where(t2 > tol_t**2, 1, np.where(c2 > tol_c**2, 2, 0))


#: Marks a part of a deferred result not built yet.
_UNSET: Any = object()


def _vec(value: FloatArray | list[float]) -> FloatArray:
    return value if type(value) is np.ndarray else _ro(value)


class Audit:
    r"""Wrenches a torque really produces in the closed chain (docs/design.md, Sect. 3).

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

    The arrays are read-only; the hot path hands in lists of floats, made
    into arrays when first read.
    """

    __slots__ = ("_residual", "_s", "_w_O", "_w_e")

    def __init__(
        self,
        w_e: FloatArray | list[float],
        s: FloatArray | list[float],
        w_O: FloatArray | list[float],
        residual: float = 0.0,
    ) -> None:
        _freeze(w_e, s, w_O)
        self._w_e, self._s, self._w_O, self._residual = w_e, s, w_O, residual

    @property
    def w_e(self) -> FloatArray:  # noqa: D102 - documented on the class
        v = self._w_e
        if type(v) is not np.ndarray:
            v = self._w_e = _ro(v)
        return v

    @property
    def s(self) -> FloatArray:  # noqa: D102
        v = self._s
        if type(v) is not np.ndarray:
            v = self._s = _ro(v)
        return v

    @property
    def w_O(self) -> FloatArray:  # noqa: D102
        v = self._w_O
        if type(v) is not np.ndarray:
            v = self._w_O = _ro(v)
        return v

    @property
    def residual(self) -> float:  # noqa: D102
        return self._residual

    def __repr__(self) -> str:
        def f(a: FloatArray) -> str:
            return np.array2string(a, precision=4)

        return f"Audit(w_e={f(self.w_e)}, s={f(self.s)}, w_O={f(self.w_O)})"


class LevelResidual:
    """Residual of one priority level.

    Attributes
    ----------
    name : str
        ``"task"``, ``"compensation"`` or ``"effort"``.
    value : ndarray
        The residual vector (for ``effort``, the weighted effort vector whose
        squared norm is the level's cost).
    """

    __slots__ = ("_name", "_value")

    def __init__(self, name: str, value: FloatArray | list[float]) -> None:
        _freeze(value)
        self._name, self._value = name, value

    @property
    def name(self) -> str:  # noqa: D102
        return self._name

    @property
    def value(self) -> FloatArray:  # noqa: D102
        v = self._value
        if type(v) is not np.ndarray:
            v = self._value = _ro(v)
        return v

    @property
    def norm(self) -> float:
        """Euclidean norm of the residual."""
        v = self._value
        if type(v) is list:
            return math.sqrt(sum(x * x for x in v))
        return float(np.linalg.norm(v))

    def __repr__(self) -> str:
        return f"LevelResidual({self._name!r}, norm={self.norm:.4g})"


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

    __slots__ = ("_comp", "_f_e", "_kin", "_paper", "_task", "_tau", "_w_d")

    def __init__(
        self,
        task: FloatArray | list[float],
        compensation: FloatArray | list[float],
        kin: Kinematics | Callable[[], Kinematics],
        tau: FloatArray | list[float],
        f_e: FloatArray | list[float],
        w_d: FloatArray | list[float],
    ) -> None:
        _freeze(task, compensation)
        self._task, self._comp, self._kin = task, compensation, kin
        self._tau, self._f_e, self._w_d = tau, f_e, w_d
        self._paper: tuple[FloatArray, FloatArray] | None = None

    @property
    def task(self) -> FloatArray:  # noqa: D102
        v = self._task
        if type(v) is not np.ndarray:
            v = self._task = _ro(v)
        return v

    @property
    def compensation(self) -> FloatArray:  # noqa: D102
        v = self._comp
        if type(v) is not np.ndarray:
            v = self._comp = _ro(v)
        return v

    def _paper_terms(self) -> tuple[FloatArray, FloatArray]:
        if self._paper is None:
            kin, tau = self._kin, _vec(self._tau)
            if callable(kin):  # made only now: a control step from q skips it
                kin = self._kin = kin()
            J = kin.J_e
            task: FloatArray = np.linalg.solve(J @ J.T, J @ tau) - _vec(self._f_e)
            comp: FloatArray = kin.Gamma.T @ tau + kin.J_b.T @ _vec(self._w_d)
            _freeze(task, comp)
            self._paper = (task, comp)
        return self._paper

    @property
    def task_paper(self) -> FloatArray:
        r""":math:`(J_e^T)^+ \tau - f_e` [N, N, N·m]."""
        return self._paper_terms()[0]

    @property
    def compensation_paper(self) -> FloatArray:
        r""":math:`\Gamma^T \tau + J_b^T w_d` [N·m]."""
        return self._paper_terms()[1]

    def __repr__(self) -> str:
        return f"Residuals(task={self.task}, compensation={self.compensation})"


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
        ``"paper"``, ``"exact"``, ``"none"`` or ``"qp"``.
    status : Status
        Outcome.
    solve_time : float
        Wall time of the allocation, audit excluded [s].
    solver : str or None
        The solver that found the torque: a backend's name (``"native"``,
        ``"daqp"``, ...), ``"boxls"`` for the default path's box least squares;
        ``None`` for closed forms and where no solve was needed (the
        unconstrained optimum was within the limits).
    route : str
        The route of the routing table (:mod:`dualarm_alloc.allocators.routes`)
        that answered, for example ``"planar-3+3-box"``, ``"loop-compiled"``,
        ``"native-cascade"``; where an earlier route gave up, with why:
        ``"daqp-cascade (fallback from native-cascade: <reason>)"``.
    u : (m,) ndarray or None
        Thruster commands, when the vehicle has thrusters.
    s_r : (3,) ndarray or None
        Platform wrench left after arms and thrusters, for the vehicle's own
        controller [N, N, N·m].
    levels : tuple of LevelResidual
        Residual of every priority level, in priority order (QP only).
    active : tuple of str
        Hard constraints active at the solution (QP only), as
        ``"tau[i]:upper"``, ``"tau[i]:lower"`` and the like.

    Notes
    -----
    Immutable, its arrays read-only. The default QP path builds its parts
    when they are first read (:meth:`_deferred`), so a caller pays only for
    what it uses.
    """

    __slots__ = (
        "_active",
        "_audit",
        "_levels",
        "_make",
        "_method",
        "_raw",
        "_residuals",
        "_route",
        "_s_r",
        "_solve_time",
        "_solver",
        "_status",
        "_tau",
        "_u",
    )

    def __init__(
        self,
        tau: FloatArray | list[float],
        audit: Audit,
        residuals: Residuals,
        method: str,
        status: Status = Status.OPTIMAL,
        solve_time: float = 0.0,
        solver: str | None = None,
        u: FloatArray | None = None,
        s_r: FloatArray | list[float] | None = None,
        levels: tuple[LevelResidual, ...] = (),
        active: tuple[str, ...] = (),
        route: str = "",
    ) -> None:
        _freeze(tau, u, s_r)
        self._route = route
        self._tau, self._audit, self._residuals = tau, audit, residuals
        self._method, self._status, self._solve_time, self._solver = (
            method,
            status,
            solve_time,
            solver,
        )
        self._u, self._s_r, self._levels, self._active = u, s_r, levels, active
        self._make: Callable[[Any, str], Any] | None = None
        self._raw: Any = None

    @classmethod
    def _deferred(
        cls,
        tau: FloatArray,
        make: Callable[[Any, str], Any],
        raw: Any,
        method: str,
        status: Status,
        solve_time: float,
        solver: str | None,
        u: FloatArray | None = None,
        route: str = "",
    ) -> AllocationResult:
        """A result whose parts but ``tau`` and ``u`` are built when first read, by ``make``.

        ``make(raw, name)`` is called at most once for each of ``"audit"``,
        ``"residuals"``, ``"s_r"``, ``"levels"`` and ``"active"``. This keeps
        a QP allocation's cost to what the caller reads.
        """
        tau.setflags(write=False)
        if u is not None:
            u.setflags(write=False)
        self = object.__new__(cls)
        self._tau = tau
        self._audit = self._residuals = self._s_r = self._levels = self._active = _UNSET
        self._method, self._status, self._solve_time, self._solver = (
            method,
            status,
            solve_time,
            solver,
        )
        self._u, self._make, self._raw, self._route = u, make, raw, route
        return self

    @property
    def tau(self) -> FloatArray:  # noqa: D102 - documented on the class
        v = self._tau
        if type(v) is not np.ndarray:
            v = self._tau = _ro(v)
        return v

    @property
    def audit(self) -> Audit:  # noqa: D102
        v = self._audit
        if v is _UNSET:
            v = self._audit = self._make(self._raw, "audit")  # type: ignore[misc]
        return v

    @property
    def residuals(self) -> Residuals:  # noqa: D102
        v = self._residuals
        if v is _UNSET:
            v = self._residuals = self._make(self._raw, "residuals")  # type: ignore[misc]
        return v

    @property
    def method(self) -> str:  # noqa: D102
        return self._method

    @property
    def status(self) -> Status:  # noqa: D102
        return self._status

    @property
    def solve_time(self) -> float:  # noqa: D102
        return self._solve_time

    @property
    def solver(self) -> str | None:  # noqa: D102
        return self._solver

    @property
    def route(self) -> str:  # noqa: D102
        return self._route

    @property
    def u(self) -> FloatArray | None:  # noqa: D102
        return self._u

    @property
    def s_r(self) -> FloatArray | None:  # noqa: D102
        v = self._s_r
        if v is _UNSET:
            v = self._s_r = self._make(self._raw, "s_r")  # type: ignore[misc]
        elif v is not None and type(v) is not np.ndarray:
            v = self._s_r = _ro(v)
        return v

    @property
    def levels(self) -> tuple[LevelResidual, ...]:  # noqa: D102
        v = self._levels
        if v is _UNSET:
            v = self._levels = self._make(self._raw, "levels")  # type: ignore[misc]
        return v

    @property
    def active(self) -> tuple[str, ...]:  # noqa: D102
        v = self._active
        if v is _UNSET:
            v = self._active = self._make(self._raw, "active")  # type: ignore[misc]
        return v

    def __repr__(self) -> str:
        solver = "" if self._solver is None else f", solver={self._solver!r}"
        return (
            f"AllocationResult(method={self._method!r}, status={self._status.value!r}"
            f"{solver}, route={self._route!r}, tau={np.array2string(self.tau, precision=4)})"
        )


def residuals(
    kin: Kinematics,
    tau: FloatArray,
    f_e: FloatArray,
    w_d: FloatArray,
    aud: Audit,
    thrust: FloatArray | None = None,
    t_in: FloatArray | None = None,
) -> Residuals:
    """Task and compensation residuals of ``tau``, audited and in the paper's terms.

    ``thrust`` is the thrusters' wrench ``B_u u`` at B, if any; ``t_in`` the
    inertial torque of a motion (the paper's bookkeeping reads the torque
    left for the statics, ``tau - t_in``).
    """
    left = aud.s if thrust is None else aud.s - thrust
    static = tau if t_in is None or not len(t_in) else tau - t_in
    return Residuals(aud.w_e - f_e, left, kin, static, f_e, w_d)
