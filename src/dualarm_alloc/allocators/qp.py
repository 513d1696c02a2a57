r"""The prioritised QP allocator: problem building, fast path and result.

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

When the unconstrained lexicographic optimum is within the limits no QP is
built or solved (``AllocationResult.solver is None``).
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from time import perf_counter
from typing import TYPE_CHECKING, Any, cast

import numpy as np
from numpy.typing import ArrayLike

from .. import _validate as check
from .._small import readonly
from .._validate import FloatArray
from ..exceptions import InputError, SolverError
from ..kinematics import Kinematics
from ..limits import Limits, Thrusters, torque_bounds
from ..result import AllocationResult, Audit, LevelResidual, Residuals, Status, residuals
from ..statics import audit as _audit
from ..statics import require_auditable
from .backends import available_backends, get_backend
from .backends.base import Backend
from .backends.native_ import NATIVE_SOLVER, NativeBackend
from .closed_form import exact_torque, paper_torque
from .default_path import STATUS_TOL, STATUSES, default_step, level_status
from .hierarchy import HierarchySolution, solve_strict, solve_weighted
from .options import DEFAULT_PRIORITY_WEIGHTS, QPOptions, check_dimension
from .problem import build_problem

if TYPE_CHECKING:
    from ..model import DualArm, Robot

__all__ = ["STATUS_TOL", "allocate_qp", "build_problem"]

#: Hard constraints this close (relative) to a bound are reported active.
ACTIVE_TOL = 1e-7
#: Torques past their bound by at most this (relative) are projected back;
#: beyond it the backend's answer is rejected.
CLIP_TOL = 1e-6


def _unconstrained(
    kin: Kinematics,
    f_e: FloatArray,
    w_d: FloatArray,
    statics: str,
    thrusters: Thrusters | None,
    weight: FloatArray | None,
) -> tuple[FloatArray, FloatArray | None]:
    """The lexicographic optimum without hard limits: ``(tau, u)``."""
    if statics == "paper":
        return paper_torque(kin.J_e, kin.J_B, f_e, w_d), None
    tau0 = exact_torque(kin.J_e, kin.J_B, f_e, w_d)
    if thrusters is None:
        return tau0, None
    # u minimises |tau0 - J_B^T B_u u|_W^2 + u^T C u.
    G = kin.J_B.T @ thrusters.matrix(kin)
    WG = G if weight is None else weight @ G
    u = np.linalg.solve(G.T @ WG + thrusters.cost, WG.T @ tau0)
    tau: FloatArray = tau0 - G @ u
    return tau, u


#: Backends tried, in order, when the default backend fails and ``fallback="auto"``:
#: DAQP's dual active set, then an interior-point method, which does not mind
#: the degenerate vertices that trip an active-set solver.
AUTO_FALLBACKS = ("daqp", "cvxpy", "osqp")


def _fallbacks(fallback: str | Backend, primary: Backend, default: bool) -> list[Backend]:
    if isinstance(fallback, Backend):
        return [fallback]
    if fallback != "auto":
        return [get_backend(fallback)]
    if not default:  # a backend the user chose is not silently replaced
        return []
    have = available_backends()
    return [get_backend(n) for n in AUTO_FALLBACKS if n in have and n != primary.name]


def allocate_qp(
    robot: Robot,
    q: ArrayLike | Kinematics,
    f_e: ArrayLike,
    w_d: ArrayLike,
    options: QPOptions,
    *,
    weight: ArrayLike | None = None,
    tau_prev: ArrayLike | None = None,
) -> AllocationResult:
    """The prioritised QP allocation, for ``allocate(..., method="qp")`` and :class:`Allocator`.

    See :func:`dualarm_alloc.allocate` for the parameters; ``options`` holds
    every QP option. ``q`` is a joint vector or its :class:`Kinematics`.
    Where the options pose the default problem (``options.default_path``)
    the specialised path of :mod:`dualarm_alloc.allocators.default_path` takes it, for the
    robots whose shape it knows; everything else, and whatever it hands back,
    goes through the general strict cascade.
    """
    if options.default_path and weight is None:
        out = default_step(
            cast("DualArm", robot), q, f_e, w_d, cast(Limits, options.limits), tau_prev
        )
        if isinstance(out, AllocationResult):
            return out
        q = out
    limits, thrusters, statics = options.limits, options.thrusters, options.statics
    order, simple = options.order, options.simple
    backend = options.backend
    be = get_backend(backend) if backend is None or isinstance(backend, str) else backend
    native_loop = simple and statics == "loop" and isinstance(be, NativeBackend)
    # A planar robot from q: the walk, its checks and the solve in one compiled call.
    from_q = native_loop and robot._walks_chain and not isinstance(q, Kinematics)
    n = robot.n_joints
    if from_q:
        qv, fe, wd, checked = check.step_arrays(q, f_e, w_d, n, robot.dim)
    else:
        kin = q if isinstance(q, Kinematics) else robot.kinematics(q)
        # The result's wrenches are what the audit finds: refuse where it is singular.
        require_auditable(robot, kin)
        if native_loop:  # the compiled solve checks the entries
            fe, wd, checked = check.wrench_arrays(f_e, w_d, robot.dim)
        else:
            fe, wd = check.wrenches(f_e, w_d, robot.dim)
    t_start = perf_counter()
    if options.dims and options.dims != {robot.dim}:  # found once, with the options
        check_dimension(options, robot.dim)
    W = None if weight is None else check.spd("weight", weight, n)
    bounds = torque_bounds(limits, n, tau_prev)
    if native_loop:
        # One compiled call: the packed default-order problem of any shape. It finds
        # for itself whether the unconstrained optimum is within the limits.
        if from_q:
            global _PLANAR_STEP
            if _PLANAR_STEP is None:  # numba loads on first use, not with the package
                from .planar_step import planar_step

                _PLANAR_STEP = planar_step
            kin, solved = _PLANAR_STEP(
                cast("DualArm", robot),
                qv,
                fe,
                wd,
                *_loop_args(n, fe.shape[0], thrusters, W, bounds),
                checked,
            )
        else:
            solved = _loop_native(kin, fe, wd, thrusters, W, bounds, checked)
        if solved is not None:
            x, tau, bound, level = solved  # clipped onto their boxes by the kernel
            d = fe.shape[0]
            u = None if thrusters is None else x[2 * d :]
            needed = bound or not options.skip_unconstrained
            return _result(
                robot,
                kin,
                tau,
                u,
                fe,
                wd,
                thrusters,
                statics,
                W,
                STATUSES[level],
                perf_counter() - t_start,
                NATIVE_SOLVER if needed else None,
                (),
                order,
                box=bounds if needed else None,
            )

    if options.skip_unconstrained and simple:
        tau, u = _unconstrained(kin, fe, wd, statics, thrusters, W)
        ok = True
        if bounds is not None:
            ok = bool(np.all(tau >= bounds[0]) and np.all(tau <= bounds[1]))
        if ok and u is not None and thrusters is not None:
            ok = bool(np.all(u >= thrusters.u_min) and np.all(u <= thrusters.u_max))
        if ok:
            elapsed = perf_counter() - t_start
            return _result(
                robot,
                kin,
                tau,
                u,
                fe,
                wd,
                thrusters,
                statics,
                W,
                Status.OPTIMAL,
                elapsed,
                None,
                (),
                order,
            )

    problem, layout = build_problem(kin, fe, wd, options, weight=W, tau_prev=tau_prev)

    def solve(b: Backend) -> HierarchySolution:
        if options.priority == "strict":
            if isinstance(b, NativeBackend):
                from .hierarchy.native import solve_native  # numba loads on first use

                return solve_native(problem, layout.start(fe, wd))
            return solve_strict(problem, b)
        pw = {**DEFAULT_PRIORITY_WEIGHTS, **(options.priority_weights or {})}
        return solve_weighted(problem, b, [float(pw[name]) for name in order])

    solver_name = be.name
    try:
        sol = solve(be)
    except SolverError as exc:
        if options.fallback is None:
            raise
        chain = _fallbacks(options.fallback, be, backend is None)
        if not chain:
            raise
        errors = [str(exc)]
        for fb in chain:
            try:
                sol = solve(fb)
            except SolverError as exc2:
                errors.append(f"{fb.name}: {exc2}")
                continue
            solver_name = f"{fb.name} (fallback: {be.name} failed: {exc})"
            break
        else:
            raise SolverError(
                "; ".join(errors[:1] + [f"the fallback {e}" for e in errors[1:]]),
                problem=problem,
                backend=chain[-1].name,
                raw=exc.raw,
            ) from exc
    x = sol.x
    tau = layout.tau(x)
    if bounds is not None:
        lo, hi = bounds
        over = float(max(np.max(lo - tau), np.max(tau - hi), 0.0))
        if over > CLIP_TOL * max(1.0, float(np.max(np.abs(hi))), float(np.max(np.abs(lo)))):
            raise SolverError(
                f"backend {be.name!r} returned a torque {over:.3g} N·m past its bound",
                problem=problem,
                backend=be.name,
                raw=x,
            )
        tau = np.clip(tau, lo, hi)
    u = None if thrusters is None else np.clip(layout.thrust(x), thrusters.u_min, thrusters.u_max)
    active = problem.active(x, ACTIVE_TOL)
    return _result(
        robot,
        kin,
        tau,
        u,
        fe,
        wd,
        thrusters,
        statics,
        W,
        None,
        perf_counter() - t_start,
        solver_name,
        active,
        order,
        options.task_band,
    )


_SOLVE_LOOP: Any = None
_PLANAR_STEP: Any = None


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


def _loop_native(
    kin: Kinematics,
    f_e: FloatArray,
    w_d: FloatArray,
    thrusters: Thrusters | None,
    weight: FloatArray | None,
    bounds: tuple[FloatArray, FloatArray] | None,
    checked: bool = False,
) -> tuple[FloatArray, FloatArray, bool, int] | None:
    """The default-order strict loop-statics optimum ``(x, tau, bound, level)`` in one call.

    ``x = (w_e, s_r, u)``; ``bound`` is False when no limit was needed;
    ``level`` indexes :data:`~.default_path.STATUSES`. The entries of the
    float64 vectors ``f_e`` and ``w_d`` are checked in the call unless
    ``checked``, with the :class:`~dualarm_alloc.InputError` of
    :func:`~dualarm_alloc._validate.vector`.

    ``None`` where the kernel cannot prove an answer (the general driver and
    its fallbacks then take the problem, and report why).
    """
    n, d = kin.n, kin._JeT.shape[1]
    box, thrust, LwT, max_iter = _loop_args(n, d, thrusters, weight, bounds, kin)
    global _SOLVE_LOOP
    if _SOLVE_LOOP is None:  # numba loads on first use, not with the package
        from .loop_statics import solve_loop

        _SOLVE_LOOP = solve_loop
    status, x, tau, bound, level = _SOLVE_LOOP(
        kin._JeT,
        kin._JBT,
        thrust[0],
        f_e,
        w_d,
        box[0],
        box[1],
        *thrust[1:3],
        LwT,
        thrust[3],
        max_iter,
        checked,
    )
    if status == check.BAD_INPUT:  # the typed error of the first bad field
        check.vector("f_e", f_e)
        check.vector("w_d", w_d)
        raise InputError("f_e", "an entry is out of range")  # pragma: no cover - found above
    if status != 0:  # 0: the kernels' OPTIMAL (a non-finite torque is not)
        return None
    return x, tau, bool(bound), int(level)


def _loop_args(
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
    """
    box = _unbounded(n) if bounds is None else bounds
    if thrusters is None:
        thrust = _no_thrusters(d)
    else:
        Bu = thrusters.B_u if kin is None else thrusters.matrix(kin)
        thrust = (Bu, thrusters.u_min, thrusters.u_max, thrusters._cost_LT)
    LwT = _identity(n) if weight is None else np.linalg.cholesky(weight).T.copy()
    return box, thrust, LwT, NativeBackend.iterations(2 * n + 3 * d)


def _box_active(name: str, v: FloatArray, lo: FloatArray, hi: FloatArray) -> tuple[str, ...]:
    """``name[i]:upper`` / ``name[i]:lower`` where ``v`` is within ``ACTIVE_TOL`` of a bound."""
    scale = ACTIVE_TOL * np.maximum(1.0, np.abs(v))
    up = [f"{name}[{i}]:upper" for i in np.flatnonzero((lo < hi) & (np.abs(v - hi) <= scale))]
    down = [f"{name}[{i}]:lower" for i in np.flatnonzero((lo < hi) & (np.abs(v - lo) <= scale))]
    return tuple(up + down)


def _result(
    robot: Robot,
    kin: Kinematics,
    tau: FloatArray,
    u: FloatArray | None,
    f_e: FloatArray,
    w_d: FloatArray,
    thrusters: Thrusters | None,
    statics: str,
    weight: FloatArray | None,
    status: Status | None,
    elapsed: float,
    solver: str | None,
    active: tuple[str, ...],
    order: Sequence[str],
    task_band: ArrayLike | None = None,
    box: tuple[FloatArray, FloatArray] | None = None,
) -> AllocationResult:
    """The QP's result; the audit, residuals, levels and ``active`` are built when first read.

    ``status`` is found from the audit where it is not given. ``active``
    names the active constraints; with ``box`` (the torque box) they are
    named when first read instead, from the torque and thrust bounds that
    ``tau`` and ``u`` meet.
    """
    parts = _Parts(
        robot, kin, tau, u, f_e, w_d, thrusters, statics, weight, active, box, order, task_band
    )
    if status is None:
        task, comp = parts.level_vectors()[:2]
        status = STATUSES[level_status(task.tolist(), comp.tolist(), f_e.tolist(), w_d.tolist())]
    return AllocationResult._deferred(tau, _Parts.make, parts, "qp", status, elapsed, solver, u)


class _Parts:
    """What a QP result builds its deferred parts from; the audit is computed once."""

    __slots__ = (
        "_checked",
        "active",
        "box",
        "f_e",
        "kin",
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
    ) -> None:
        self.robot, self.kin, self.tau, self.u = robot, kin, tau, u
        self.f_e, self.w_d, self.thrusters, self.statics = f_e, w_d, thrusters, statics
        self.weight, self.active, self.box = weight, active, box
        self.order, self.task_band = order, task_band
        self._checked: tuple[Audit, Residuals] | None = None

    def checked(self) -> tuple[Audit, Residuals]:
        """The audit of ``tau`` and its residuals."""
        if self._checked is None:
            aud = _audit(self.robot, self.kin, self.tau, self.w_d)
            u, thr = self.u, self.thrusters
            thrust = None if thr is None or u is None else thr.matrix(self.kin) @ u
            self._checked = (aud, residuals(self.kin, self.tau, self.f_e, self.w_d, aud, thrust))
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
