r"""The prioritised QP in general: its unconstrained optimum, its solve, its result.

Loop statics (docs/design.md, Sect. 4). With the contact wrench :math:`w_e`, the
platform remainder :math:`s_r` and the thrust commands :math:`u` as variables
:math:`x = (w_e, s_r, u)`, Eq. (S) *defines* the torque,

.. math::

    \tau(x) = J_e^T w_e - J_B^T (w_d + B_u u + s_r),

so (S) holds exactly for every :math:`x` and the audit of :math:`\tau(x)` is
:math:`x` itself. Hard: :math:`\tau_\min \le \tau(x) \le \tau_\max` (with the
rate box), :math:`u_\min \le u \le u_\max`, optional polygons on :math:`w_O`
and :math:`w_e`. Levels (default order):

1. task: :math:`w_e = f_e` (or within a band around it);
2. compensation: :math:`s_r = 0`;
3. effort: :math:`\min\ \tau^T W \tau + u^T C u`.

Paper statics: :math:`x = \tau`; levels :math:`(J_e^T)^+ \tau = f_e`,
:math:`\Gamma^T \tau = -J_b^T w_d`, :math:`\tau^T W \tau`. Without an active
limit the first two fix :math:`\tau` and reproduce Eq. (10).

The routes of :mod:`~dualarm_alloc.allocators.routes` that solve a QP call
these: :func:`unconstrained` (the optimum without limits), :func:`solve_with`
(the prioritised problem, built by
:func:`~dualarm_alloc.allocators.problem.build_problem`, on one backend, strict
or weighted), :func:`loop_args` and :func:`loop_solve` (the compiled
default-order loop solve) and :func:`qp_result` (the result, whose parts are
built when first read).
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from .. import _validate as check
from .._fast import Later
from .._fast.codes import NO_MOTION, iterations
from .._fast.small import readonly
from .._validate import FloatArray
from ..dynamics.tree import InertialLoad
from ..exceptions import InputError, SolverError
from ..limits import Thrusters
from ..result import (
    STATUSES,
    AllocationResult,
    Audit,
    LevelResidual,
    Residuals,
    Status,
    level_status,
    residuals,
)
from ..robot import Kinematics
from ..statics import audit as _audit
from .backends.base import Backend
from .backends.native_ import NativeBackend
from .closed_form import exact_torque, paper_torque
from .hierarchy import HierarchySolution, PrioritisedProblem, solve_strict, solve_weighted
from .options import DEFAULT_PRIORITY_WEIGHTS, QPOptions
from .problem import QPLayout

if TYPE_CHECKING:
    from ..robot import Robot

__all__ = [
    "ACTIVE_TOL",
    "CLIP_TOL",
    "loop_args",
    "loop_solve",
    "qp_result",
    "solution_result",
    "solve_with",
    "unconstrained",
]

#: Hard constraints this close (relative) to a bound are reported active.
ACTIVE_TOL = 1e-7
#: Torques past their bound by at most this (relative) are projected back;
#: beyond it the backend's answer is rejected.
CLIP_TOL = 1e-6


def unconstrained(
    kin: Kinematics,
    f_e: FloatArray,
    w_d: FloatArray,
    statics: str,
    thrusters: Thrusters | None,
    weight: FloatArray | None,
    t_in: FloatArray = NO_MOTION,
) -> tuple[FloatArray, FloatArray | None]:
    """The lexicographic optimum without hard limits: ``(tau, u)`` (``t_in``: a motion's)."""
    JeT, JBT, fe, wd = kin._JeT.tolist(), kin._JBT.tolist(), f_e.tolist(), w_d.tolist()
    ti = t_in.tolist()
    if statics == "paper":
        return np.array(paper_torque(JeT, JBT, fe, wd, None, ti)), None
    tau0 = np.array(exact_torque(JeT, JBT, fe, wd, ti))
    if thrusters is None:
        return tau0, None
    return thrust_split(kin.J_B.T @ thrusters.matrix(kin), tau0, thrusters.cost, weight)


def thrust_split(
    G: FloatArray, tau0: FloatArray, cost: FloatArray, weight: FloatArray | None = None
) -> tuple[FloatArray, FloatArray]:
    r"""The exact torque ``tau0`` shared with thrusters whose torque map is ``G = J_B^T B_u``.

    ``u`` minimises :math:`|\tau_0 - G u|_W^2 + u^T C u`; answers ``(tau0 - G u, u)``.
    One row (``G`` (n, m), ``tau0`` (n,)) or a stack of them (``G`` (N, n, m), ``tau0``
    (N, n)), the same formula.
    """
    WG = G if weight is None else weight @ G
    GT = np.swapaxes(G, -1, -2)
    WGT = np.swapaxes(WG, -1, -2)
    u: FloatArray = np.asarray(np.linalg.solve(GT @ WG + cost, WGT @ tau0[..., None]))[..., 0]
    tau: FloatArray = tau0 - (G @ u[..., None])[..., 0]
    return tau, u


def within(
    tau: FloatArray,
    u: FloatArray | None,
    bounds: tuple[FloatArray, FloatArray] | None,
    thrusters: Thrusters | None,
) -> bool:
    """Whether ``tau`` is within its box and ``u`` within the thrusters'."""
    ok = True
    if bounds is not None:
        ok = bool(np.all(tau >= bounds[0]) and np.all(tau <= bounds[1]))
    if ok and u is not None and thrusters is not None:
        ok = bool(np.all(u >= thrusters.u_min) and np.all(u <= thrusters.u_max))
    return ok


def solve_with(
    backend: Backend,
    problem: PrioritisedProblem,
    layout: QPLayout,
    options: QPOptions,
    f_e: FloatArray,
    w_d: FloatArray,
) -> HierarchySolution:
    """The prioritised problem on ``backend``: strict (native in one compiled call) or weighted.

    Raises
    ------
    SolverError
        Where the backend fails (its own error, an iteration limit, a bad status).
    InfeasibleError
        Where the hard constraints contradict each other.
    """
    if options.priority == "strict":
        if isinstance(backend, NativeBackend):
            out: HierarchySolution = _solve_native(problem, layout.start(f_e, w_d))
            return out
        return solve_strict(problem, backend)
    pw = {**DEFAULT_PRIORITY_WEIGHTS, **(options.priority_weights or {})}
    return solve_weighted(problem, backend, [float(pw[name]) for name in options.order])


def solution_result(
    robot: Robot,
    kin: Kinematics,
    sol: HierarchySolution,
    problem: PrioritisedProblem,
    layout: QPLayout,
    f_e: FloatArray,
    w_d: FloatArray,
    options: QPOptions,
    weight: FloatArray | None,
    bounds: tuple[FloatArray, FloatArray] | None,
    solver: str,
    elapsed: float,
    route: str,
    load: InertialLoad | None = None,
) -> AllocationResult:
    """The result of a solved prioritised problem: torques clipped onto their box.

    Raises
    ------
    SolverError
        Where the backend's torque is past its bound by more than :data:`CLIP_TOL`.
    """
    x = sol.x
    tau = layout.tau(x)
    thrusters = options.thrusters
    if bounds is not None:
        lo, hi = bounds
        over = float(max(np.max(lo - tau), np.max(tau - hi), 0.0))
        if over > CLIP_TOL * max(1.0, float(np.max(np.abs(hi))), float(np.max(np.abs(lo)))):
            raise SolverError(
                f"backend {solver!r} returned a torque {over:.3g} N·m past its bound",
                problem=problem,
                backend=solver,
                raw=x,
            )
        tau = np.clip(tau, lo, hi)
    u = None if thrusters is None else np.clip(layout.thrust(x), thrusters.u_min, thrusters.u_max)
    return qp_result(
        robot,
        kin,
        tau,
        u,
        f_e,
        w_d,
        options,
        weight,
        None,
        elapsed,
        solver,
        route,
        active=problem.active(x, ACTIVE_TOL),
        load=load,
    )


@functools.cache
def _identity(n: int) -> FloatArray:
    return readonly(np.eye(n))


@functools.cache
def _unbounded(n: int) -> tuple[FloatArray, FloatArray]:
    return readonly(np.full(n, -np.inf)), readonly(np.full(n, np.inf))


@functools.cache
def _no_thrusters(d: int) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """``(B_u, u_min, u_max, L_c^T)`` of no thrusters, for the kernel's fixed signature."""
    return (
        readonly(np.zeros((d, 0))),
        readonly(np.zeros(0)),
        readonly(np.zeros(0)),
        readonly(np.zeros((0, 0))),
    )


def loop_args(
    n: int,
    d: int,
    thrusters: Thrusters | None,
    weight: FloatArray | None,
    bounds: tuple[FloatArray, FloatArray] | None,
    kin: Kinematics | None = None,
) -> tuple[
    tuple[FloatArray, FloatArray],
    tuple[FloatArray, FloatArray, FloatArray, FloatArray],
    FloatArray,
    int,
]:
    """The compiled loop solve's arguments after ``f_e`` and ``w_d``.

    The torque box, ``(B_u, u_min, u_max, L_C^T)``, ``L_W^T`` and the
    iteration limit; ``kin`` turns vehicle-fixed thrusters into world axes.
    For the same objects the same tuple comes back (a compiled call packs it
    once, :func:`dualarm_alloc._fast.planar_step.pack`); not where ``kin``
    turns the thrusters.
    """
    turns = kin is not None and thrusters is not None and thrusters.frame != "world"
    key = (n, d, id(thrusters), id(weight), id(bounds[0]) if bounds else 0,
           id(bounds[1]) if bounds else 0)  # fmt: skip
    hit = None if turns else _LOOP_ARGS.get(key)
    if hit is not None:
        return hit[1]  # type: ignore[no-any-return]
    box = _unbounded(n) if bounds is None else bounds
    if thrusters is None:
        thrust = _no_thrusters(d)
    else:
        Bu = thrusters.B_u if kin is None else thrusters.matrix(kin)
        thrust = (Bu, thrusters.u_min, thrusters.u_max, thrusters._cost_LT)
    LwT = _identity(n) if weight is None else readonly(np.linalg.cholesky(weight).T.copy())
    out = box, thrust, LwT, iterations(2 * n + 3 * d)
    if not turns:
        if len(_LOOP_ARGS) >= 256:
            _LOOP_ARGS.clear()
        _LOOP_ARGS[key] = ((thrusters, weight, bounds), out)  # it holds the objects of its key
    return out


#: :func:`loop_args`'s answers by the identity of the objects they are made of.
_LOOP_ARGS: dict[tuple[int, ...], tuple[Any, Any]] = {}


def _load_solve_loop() -> Any:
    from .._fast.loop_statics import solve_loop

    return solve_loop


def _load_solve_native() -> Any:
    from .._fast.native import solve_native

    return solve_native


#: The compiled solves, loaded on first use (numba with them).
_solve_loop = Later(_load_solve_loop)
_solve_native = Later(_load_solve_native)


def loop_solve(
    kin: Kinematics,
    f_e: FloatArray,
    w_d: FloatArray,
    args: Any,
    checked: bool,
    t_in: FloatArray = NO_MOTION,
) -> tuple[FloatArray, FloatArray, bool, int] | None:
    """The default-order strict loop-statics optimum ``(x, tau, bound, level)`` in one call.

    ``x = (w_e, s_r, u)``; ``bound`` is False when no limit was needed;
    ``level`` indexes :data:`~dualarm_alloc.result.STATUSES`. The entries of
    the float64 vectors ``f_e`` and ``w_d`` are checked in the call unless
    ``checked``, with the :class:`~dualarm_alloc.InputError` of
    :func:`~dualarm_alloc._validate.vector`. ``args`` is :func:`loop_args`'s.

    ``None`` where the kernel cannot prove an answer (the next route then
    takes the problem).
    """
    box, thrust, LwT, max_iter = args
    status, x, tau, bound, level = _solve_loop(
        kin._JeT,
        kin._JBT,
        thrust[0],
        f_e,
        w_d,
        box[0],
        box[1],
        thrust[1],
        thrust[2],
        LwT,
        thrust[3],
        max_iter,
        checked,
        t_in,
    )
    if status == check.BAD_INPUT:  # the typed error of the first bad field
        check.vector("f_e", f_e)
        check.vector("w_d", w_d)
        raise InputError("f_e", "an entry is out of range")  # pragma: no cover - found above
    if status != 0:  # 0: the kernels' OPTIMAL (a non-finite torque is not)
        return None
    return x, tau, bool(bound), int(level)


def _box_active(name: str, v: FloatArray, lo: FloatArray, hi: FloatArray) -> tuple[str, ...]:
    """``name[i]:upper`` / ``name[i]:lower`` where ``v`` is within ``ACTIVE_TOL`` of a bound."""
    scale = ACTIVE_TOL * np.maximum(1.0, np.abs(v))
    up = [f"{name}[{i}]:upper" for i in np.flatnonzero((lo < hi) & (np.abs(v - hi) <= scale))]
    down = [f"{name}[{i}]:lower" for i in np.flatnonzero((lo < hi) & (np.abs(v - lo) <= scale))]
    return tuple(up + down)


def qp_result(
    robot: Robot,
    kin: Kinematics,
    tau: FloatArray,
    u: FloatArray | None,
    f_e: FloatArray,
    w_d: FloatArray,
    options: QPOptions,
    weight: FloatArray | None,
    status: Status | None,
    elapsed: float,
    solver: str | None,
    route: str,
    *,
    active: tuple[str, ...] = (),
    box: tuple[FloatArray, FloatArray] | None = None,
    load: InertialLoad | None = None,
) -> AllocationResult:
    """The QP's result; the audit, residuals, levels and ``active`` are built when first read.

    ``status`` is found from the audit where it is not given. ``active``
    names the active constraints; with ``box`` (the torque box) they are
    named when first read instead, from the torque and thrust bounds that
    ``tau`` and ``u`` meet. ``load`` is a motion's inertial load: the audit
    reads it.
    """
    parts = _Parts(
        robot,
        kin,
        tau,
        u,
        f_e,
        w_d,
        options.thrusters,
        options.statics,
        weight,
        active,
        box,
        options.order,
        options.task_band,
        load,
    )
    if status is None:
        task, comp = parts.level_vectors()[:2]
        status = STATUSES[level_status(task.tolist(), comp.tolist(), f_e.tolist(), w_d.tolist())]
    return AllocationResult._deferred(
        tau, _Parts.make, parts, "qp", status, elapsed, solver, u, route=route
    )


class _Parts:
    """What a QP result builds its deferred parts from; the audit is computed once."""

    __slots__ = (
        "_checked",
        "active",
        "box",
        "f_e",
        "kin",
        "load",
        "order",
        "robot",
        "statics",
        "task_band",
        "tau",
        "thrusters",
        "u",
        "w_d",
        "weight",
    )

    def __init__(
        self,
        robot: Robot,
        kin: Kinematics,
        tau: FloatArray,
        u: FloatArray | None,
        f_e: FloatArray,
        w_d: FloatArray,
        thrusters: Thrusters | None,
        statics: str,
        weight: FloatArray | None,
        active: tuple[str, ...],
        box: tuple[FloatArray, FloatArray] | None,
        order: Sequence[str],
        task_band: ArrayLike | None,
        load: InertialLoad | None = None,
    ) -> None:
        self.load = load
        self.robot, self.kin, self.tau, self.u = robot, kin, tau, u
        self.f_e, self.w_d, self.thrusters, self.statics = f_e, w_d, thrusters, statics
        self.weight, self.active, self.box = weight, active, box
        self.order, self.task_band = order, task_band
        self._checked: tuple[Audit, Residuals] | None = None

    def checked(self) -> tuple[Audit, Residuals]:
        """The audit of ``tau`` and its residuals."""
        if self._checked is None:
            load = self.load
            aud = _audit(self.robot, self.kin, self.tau, self.w_d, load=load)
            u, thr = self.u, self.thrusters
            thrust = None if thr is None or u is None else thr.matrix(self.kin) @ u
            t_in = None if load is None else load.tau
            self._checked = (
                aud,
                residuals(self.kin, self.tau, self.f_e, self.w_d, aud, thrust, t_in),
            )
        return self._checked

    def level_vectors(self) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Task, compensation and effort vectors in the bookkeeping the problem was solved in."""
        resid = self.checked()[1]
        if self.statics == "paper":
            task_vec, comp_vec = resid.task_paper, resid.compensation_paper
        else:
            task_vec, comp_vec = resid.task, resid.compensation
        if self.task_band is not None:
            band = np.asarray(self.task_band, dtype=float)
            task_vec = task_vec - np.clip(task_vec, -band, band)
        tau, u, thr = self.tau, self.u, self.thrusters
        effort = tau if self.weight is None else np.linalg.cholesky(self.weight).T @ tau
        if thr is not None and u is not None:
            effort = np.concatenate((effort, thr._cost_LT @ u))
        return task_vec, comp_vec, effort

    def make(self, name: str) -> Any:
        """One deferred part (see :meth:`AllocationResult._deferred`)."""
        if name == "audit":
            return self.checked()[0]
        if name == "residuals":
            return self.checked()[1]
        if name == "s_r":
            return self.checked()[1].compensation
        if name == "levels":
            vecs = dict(zip(("task", "compensation", "effort"), self.level_vectors(), strict=True))
            return tuple(LevelResidual(n, vecs[n]) for n in self.order)
        if name == "active":
            if self.box is None:
                return self.active
            names = _box_active("tau", self.tau, *self.box)
            if self.u is not None and self.thrusters is not None:
                names += _box_active("u", self.u, self.thrusters.u_min, self.thrusters.u_max)
            return names
        raise KeyError(name)  # pragma: no cover - the names are fixed by AllocationResult
