r"""The prioritised QP allocator: problem building, fast path and result.

Loop statics (DESIGN Sect. 4). With the contact wrench :math:`w_e`, the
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

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from time import perf_counter
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from . import _validate as check
from ._small import Mat3, gram3, mv3
from ._validate import FloatArray
from .backends import available_backends, get_backend
from .backends.base import Backend
from .closed_form import paper_torque
from .exceptions import InputError, SolverError
from .hierarchy import (
    HierarchySolution,
    Level,
    PrioritisedProblem,
    solve_strict,
    solve_weighted,
)
from .hierarchy.boxls import box3
from .kinematics import Kinematics
from .limits import Limits, Thrusters, WrenchLimits
from .result import AllocationResult, Audit, LevelResidual, Residuals, Status, residuals
from .statics import audit as _audit

if TYPE_CHECKING:
    from .model import DualArm

_DAQP: Any = None  # the daqp module, False where it is absent, None until looked up


def _daqp() -> Any:
    """DAQP for the box least squares, imported on first use (not with the package)."""
    global _DAQP
    if _DAQP is None:
        try:
            import daqp

            _DAQP = daqp
        except ImportError:  # pragma: no cover - exercised where daqp is absent
            _DAQP = False
    return _DAQP or None


__all__ = ["DEFAULT_ORDER", "STATUS_TOL", "QPLayout", "allocate_qp", "build_problem"]

DEFAULT_ORDER = ("task", "compensation", "effort")
#: Default level weights of ``priority="weighted"``.
DEFAULT_PRIORITY_WEIGHTS = {"task": 1e6, "compensation": 1e3, "effort": 1.0}
#: A level residual (N, N·m) above this, relative to max(1, |target|), sets
#: the status ``task_degraded`` or ``compensation_partial``.
STATUS_TOL = 1e-6
#: Hard constraints this close (relative) to a bound are reported active.
ACTIVE_TOL = 1e-7
#: The box least squares of the default 3 + 3 path work on torques, where the
#: Hessian's condition is the square of the statics blocks'; beyond this
#: block condition the general path (variables w_e, s_r; condition 1) is used.
#: Measured against the cvxpy + Clarabel cascade (benchmark sets): level
#: residuals agree to 1e-12 up to a block condition of 3e5, to 3e-9 at 2.5e6,
#: and fail at 6e6.
BOXLS_CONDITION_LIMIT = 1e5
#: Torques past their bound by at most this (relative) are projected back;
#: beyond it the backend's answer is rejected.
CLIP_TOL = 1e-6


@dataclass(frozen=True, eq=False)
class QPLayout:
    """How to read torques and wrenches off the problem's variables.

    ``tau = T @ x + t0``. In loop statics ``x = (w_e, s_r, u)``; in paper
    statics ``x`` is ``tau`` itself.
    """

    statics: str
    T: FloatArray
    t0: FloatArray

    def tau(self, x: FloatArray) -> FloatArray:
        """Torque of the variables ``x`` [N·m]."""
        out: FloatArray = self.T @ x + self.t0
        return out


def _row_weights(row_weights: Mapping[str, ArrayLike] | None, name: str, k: int) -> FloatArray:
    if not row_weights or name not in row_weights:
        return np.ones(k)
    w = np.asarray(row_weights[name], dtype=float)
    w = np.full(k, float(w)) if w.ndim == 0 else check.vector(f"row_weights[{name!r}]", w, k)
    if np.any(w <= 0) or not np.all(np.isfinite(w)):
        raise InputError(f"row_weights[{name!r}]", f"must be positive and finite, got {w}")
    return w


def build_problem(
    robot: DualArm,
    kin: Kinematics,
    f_e: FloatArray,
    w_d: FloatArray,
    *,
    statics: str = "loop",
    limits: Limits | None = None,
    thrusters: Thrusters | None = None,
    tau_prev: ArrayLike | None = None,
    task_band: ArrayLike | None = None,
    clamp_limits: WrenchLimits | None = None,
    contact_limits: WrenchLimits | None = None,
    weight: FloatArray | None = None,
    order: Sequence[str] = DEFAULT_ORDER,
    row_weights: Mapping[str, ArrayLike] | None = None,
) -> tuple[PrioritisedProblem, QPLayout]:
    """Build the backend-free prioritised problem of one allocation.

    Parameters are those of :func:`allocate_qp`.

    Returns
    -------
    problem : PrioritisedProblem
        Hard constraints and levels in the requested order.
    layout : QPLayout
        How to read ``tau`` off the solution.
    """
    n = kin.n
    if statics not in ("loop", "paper"):
        raise InputError("statics", f"expected 'loop' or 'paper', got {statics!r}")
    if sorted(order) != sorted(DEFAULT_ORDER):
        raise InputError("order", f"expected a permutation of {DEFAULT_ORDER}, got {tuple(order)}")
    band = None if task_band is None else check.vector("task_band", task_band, 3)
    if band is not None and np.any(band < 0):
        raise InputError("task_band", f"must be non-negative, got {band}")
    L = np.eye(n) if weight is None else np.linalg.cholesky(weight)
    tau_lo, tau_hi = (None, None) if limits is None else limits.bounds(n, tau_prev)
    if limits is None and tau_prev is not None:
        check.vector("tau_prev", tau_prev, n)

    if statics == "paper":
        for name, value in (
            ("thrusters", thrusters),
            ("clamp_limits", clamp_limits),
            ("contact_limits", contact_limits),
        ):
            if value is not None:
                raise InputError(name, "is only modelled with statics='loop'")
        J = kin.J_e
        P = np.linalg.solve(J @ J.T, J)  # (J_e^T)^+
        rows = {
            "task": (P, f_e),
            "compensation": (kin.Gamma.T, -(kin.J_b.T @ w_d)),
            "effort": (L.T, np.zeros(n)),
        }
        lb = np.full(n, -np.inf) if tau_lo is None else tau_lo
        ub = np.full(n, np.inf) if tau_hi is None else tau_hi
        C, cl, cu = np.zeros((0, n)), np.zeros(0), np.zeros(0)
        names = tuple(f"tau[{i}]" for i in range(n))
        layout = QPLayout("paper", np.eye(n), np.zeros(n))
    else:
        m = 0 if thrusters is None else thrusters.m
        N = 6 + m
        JeT, JBT = kin.J_e.T, kin.J_B.T
        T = np.hstack((JeT, -JBT) if thrusters is None else (JeT, -JBT, -JBT @ thrusters.B_u))
        t0 = -(JBT @ w_d)
        sel = np.eye(N)
        effort_A = L.T @ T
        effort_b = -(L.T @ t0)
        if thrusters is not None:
            Lc = np.linalg.cholesky(thrusters.cost)
            effort_A = np.vstack((effort_A, Lc.T @ sel[6:]))
            effort_b = np.concatenate((effort_b, np.zeros(m)))
        rows = {
            "task": (sel[:3], f_e),
            "compensation": (sel[3:6], np.zeros(3)),
            "effort": (effort_A, effort_b),
        }
        lb, ub = np.full(N, -np.inf), np.full(N, np.inf)
        if thrusters is not None:
            lb[6:], ub[6:] = thrusters.u_min, thrusters.u_max
        C_rows: list[FloatArray] = []
        cl_rows: list[FloatArray] = []
        cu_rows: list[FloatArray] = []
        name_rows: list[str] = []
        if tau_lo is not None and tau_hi is not None:
            C_rows.append(T)
            cl_rows.append(tau_lo - t0)
            cu_rows.append(tau_hi - t0)
            name_rows += [f"tau[{i}]" for i in range(n)]
        if clamp_limits is not None:
            o = np.zeros(2)
            TB = _transport(kin.x_b[:2], o)
            TE = _transport(kin.x_e[:2], o)
            parts = [-TE, TB] + ([] if thrusters is None else [TB @ thrusters.B_u])
            C_rows.append(clamp_limits.G @ np.hstack(parts))
            k = clamp_limits.G.shape[0]
            cl_rows.append(np.full(k, -np.inf))
            cu_rows.append(clamp_limits.h - clamp_limits.G @ (TB @ w_d))
            name_rows += [f"w_O[{i}]" for i in range(k)]
        if contact_limits is not None:
            k = contact_limits.G.shape[0]
            C_rows.append(contact_limits.G @ sel[:3])
            cl_rows.append(np.full(k, -np.inf))
            cu_rows.append(contact_limits.h)
            name_rows += [f"w_e[{i}]" for i in range(k)]
        C = np.vstack(C_rows) if C_rows else np.zeros((0, N))
        cl = np.concatenate(cl_rows) if cl_rows else np.zeros(0)
        cu = np.concatenate(cu_rows) if cu_rows else np.zeros(0)
        var_names = ["w_e[0]", "w_e[1]", "w_e[2]", "s_r[0]", "s_r[1]", "s_r[2]"]
        names = tuple(name_rows + var_names + [f"u[{i}]" for i in range(m)])
        layout = QPLayout("loop", T, t0)

    levels = []
    for name in order:
        A, b = rows[name]
        w = _row_weights(row_weights, name, A.shape[0])
        if name == "task" and band is not None:
            levels.append(Level(name, A, b - band, b + band, w))
        else:
            levels.append(Level.equality(name, A, b, w))
    return PrioritisedProblem(lb, ub, C, cl, cu, tuple(levels), names), layout


def _transport(at: FloatArray, to: FloatArray) -> FloatArray:
    """Matrix that moves a wrench's moment from point ``at`` to ``to``."""
    r = at - to
    return np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [-r[1], r[0], 1.0]])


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
        return paper_torque(kin, f_e, w_d), None
    tau0: FloatArray = kin.J_e.T @ f_e - kin.J_B.T @ w_d
    if thrusters is None:
        return tau0, None
    # u minimises |tau0 - J_B^T B_u u|_W^2 + u^T C u.
    G = kin.J_B.T @ thrusters.B_u
    WG = G if weight is None else weight @ G
    u = np.linalg.solve(G.T @ WG + thrusters.cost, WG.T @ tau0)
    tau: FloatArray = tau0 - G @ u
    return tau, u


#: Backends tried, in order, when the default backend fails and ``fallback="auto"``:
#: an interior-point method does not mind the degenerate vertices that trip an
#: active-set solver.
AUTO_FALLBACKS = ("cvxpy", "osqp")


def _fallbacks(fallback: str | Backend, primary: Backend, default: bool) -> list[Backend]:
    if isinstance(fallback, Backend):
        return [fallback]
    if fallback != "auto":
        return [get_backend(fallback)]
    if not default:  # a backend the user chose is not silently replaced
        return []
    have = available_backends()
    return [get_backend(n) for n in AUTO_FALLBACKS if n in have and n != primary.name]


def _within(x: list[float], lo: list[float], hi: list[float]) -> bool:
    return lo[0] <= x[0] <= hi[0] and lo[1] <= x[1] <= hi[1] and lo[2] <= x[2] <= hi[2]


_NO_ROWS = np.zeros((0, 3))
_SENSE3 = np.zeros(3, dtype=np.int32)


def _box(
    G: Mat3, h: list[float], lo: list[float], hi: list[float], sign: float = 1.0
) -> list[float]:
    """``min |sign G x - h|`` over the box of three torques: DAQP when installed, else boxls."""
    H, c = gram3(G, h, sign)
    daqp = _daqp()
    if daqp is not None:
        x, _, flag, _ = daqp.solve(
            np.array(H),
            np.array([-c[0], -c[1], -c[2]]),
            _NO_ROWS,
            np.array(hi),
            np.array(lo),
            _SENSE3,
            primal_tol=1e-12,
        )
        if flag == 1:  # project DAQP's 1e-12 tolerance away: never past a bound
            return [min(max(v, a), b) for v, a, b in zip(x.tolist(), lo, hi, strict=True)]
    return box3(H, c, lo, hi)


def _active_names(tau: list[float], lo: list[float], hi: list[float]) -> tuple[str, ...]:
    out = [f"tau[{i}]:upper" for i, (v, b) in enumerate(zip(tau, hi, strict=True)) if v >= b]
    out += [f"tau[{i}]:lower" for i, (v, b) in enumerate(zip(tau, lo, strict=True)) if v <= b]
    return tuple(out)


def _default_33(
    kin: Kinematics,
    f_e: FloatArray,
    w_d: FloatArray,
    lo: list[float],
    hi: list[float],
    t_start: float,
    order: Sequence[str],
) -> AllocationResult:
    r"""The strict default problem of a 3 + 3 robot without thrusters, exactly.

    (S) is block triangular there: :math:`w_e = J_{e,t}^{-T} \tau_t` depends on
    the task-arm torques only, and with :math:`w_e` fixed
    :math:`s = J_{B,c}^{-T}(J_{e,c}^T w_e - \tau_c) - w_d` on the clamping-arm
    torques only. Each level is a strictly convex least squares in a box of
    three torques, with a unique minimiser, so the effort level has nothing
    left to choose. A level whose unconstrained optimum is inside its box
    costs two matrix-vector products. Plain floats throughout: at this size
    numpy's call overhead is four times the arithmetic.
    """
    At, Bt, JeT_t, JeT_c, JBT_c = kin.blocks_py
    f = f_e.tolist()
    d = w_d.tolist()
    lo_t, hi_t, lo_c, hi_c = lo[:3], hi[:3], lo[3:], hi[3:]
    tau_t = mv3(JeT_t, f)
    solved = False
    if _within(tau_t, lo_t, hi_t):
        w_e = f
    else:
        tau_t = _box(At, f, lo_t, hi_t)
        w_e = mv3(At, tau_t)
        solved = True
    JeTw = mv3(JeT_c, w_e)
    b = mv3(JBT_c, d)
    tau_c = [JeTw[0] - b[0], JeTw[1] - b[1], JeTw[2] - b[2]]
    if _within(tau_c, lo_c, hi_c):
        s = [0.0, 0.0, 0.0]
    else:
        r = mv3(Bt, JeTw)
        tau_c = _box(Bt, [d[0] - r[0], d[1] - r[1], d[2] - r[2]], lo_c, hi_c, sign=-1.0)
        z = mv3(Bt, [JeTw[0] - tau_c[0], JeTw[1] - tau_c[1], JeTw[2] - tau_c[2]])
        s = [z[0] - d[0], z[1] - d[1], z[2] - d[2]]
        solved = True
    tl = tau_t + tau_c
    elapsed = perf_counter() - t_start
    task = [w_e[0] - f[0], w_e[1] - f[1], w_e[2] - f[2]]
    tol_t = STATUS_TOL * max(1.0, abs(f[0]), abs(f[1]), abs(f[2]))
    tol_c = STATUS_TOL * max(1.0, abs(d[0]), abs(d[1]), abs(d[2]))
    if math.sqrt(task[0] ** 2 + task[1] ** 2 + task[2] ** 2) > tol_t:
        status = Status.TASK_DEGRADED
    elif math.sqrt(s[0] ** 2 + s[1] ** 2 + s[2] ** 2) > tol_c:
        status = Status.COMPENSATION_PARTIAL
    else:
        status = Status.OPTIMAL
    # Balance of the whole robot, moved to O: w_O = (w_d + s)|_O - w_e|_O.
    bx, by, _ = kin.x_b.tolist()
    ex, ey, _ = kin.x_e.tolist()
    fx, fy, fm = d[0] + s[0], d[1] + s[1], d[2] + s[2]
    w_O = [
        fx - w_e[0],
        fy - w_e[1],
        (fm + bx * fy - by * fx) - (w_e[2] + ex * w_e[1] - ey * w_e[0]),
    ]
    tau, task_a, s_a, w_e_a = np.array(tl), np.array(task), np.array(s), np.array(w_e)
    vecs = {"task": task_a, "compensation": s_a, "effort": tau}
    return AllocationResult(
        tau=tau,
        audit=Audit(w_e=w_e_a, s=s_a, w_O=np.array(w_O)),
        residuals=Residuals(task_a, s_a, kin.J_e, kin.Gamma, kin.J_b, tau, f_e, w_d),
        method="qp",
        status=status,
        solve_time=elapsed,
        solver="boxls" if solved else None,
        u=None,
        s_r=s_a,
        levels=tuple(LevelResidual(name, vecs[name]) for name in order),
        active=_active_names(tl, lo, hi) if solved else (),
    )


def allocate_qp(
    robot: DualArm,
    kin: Kinematics,
    f_e: FloatArray,
    w_d: FloatArray,
    *,
    weight: FloatArray | None = None,
    limits: Limits | None = None,
    thrusters: Thrusters | None = None,
    statics: str = "loop",
    backend: str | Backend | None = None,
    priority: str = "strict",
    order: Sequence[str] = DEFAULT_ORDER,
    row_weights: Mapping[str, ArrayLike] | None = None,
    priority_weights: Mapping[str, float] | None = None,
    tau_prev: ArrayLike | None = None,
    task_band: ArrayLike | None = None,
    clamp_limits: WrenchLimits | None = None,
    contact_limits: WrenchLimits | None = None,
    skip_unconstrained: bool = True,
    fallback: str | Backend | None = "auto",
) -> AllocationResult:
    """The prioritised QP allocation; called by ``allocate(..., method="qp")``.

    See :func:`dualarm_alloc.allocate` for the parameters.
    """
    t_start = perf_counter()
    n = kin.n
    # The default case first: every option at its default is valid by itself.
    if (
        backend is None
        and type(limits) is Limits
        and thrusters is None
        and statics == "loop"
        and priority == "strict"
        and task_band is None
        and clamp_limits is None
        and contact_limits is None
        and not row_weights
        and (order is DEFAULT_ORDER or tuple(order) == DEFAULT_ORDER)
        and robot.n_task == 3
        and robot.n_clamp == 3
        and kin.block_condition <= BOXLS_CONDITION_LIMIT
    ):
        if tau_prev is None:
            lo_l, hi_l = limits._lists(n)
        else:
            lo_a, hi_a = limits.bounds(n, check.vector("tau_prev", tau_prev, n))
            lo_l, hi_l = lo_a.tolist(), hi_a.tolist()
        return _default_33(kin, f_e, w_d, lo_l, hi_l, t_start, DEFAULT_ORDER)
    if priority not in ("strict", "weighted"):
        raise InputError("priority", f"expected 'strict' or 'weighted', got {priority!r}")
    if limits is not None and not isinstance(limits, Limits):
        raise InputError("limits", f"expected a Limits, got {type(limits).__name__}")
    if thrusters is not None and not isinstance(thrusters, Thrusters):
        raise InputError("thrusters", f"expected a Thrusters, got {type(thrusters).__name__}")
    if statics not in ("loop", "paper"):
        raise InputError("statics", f"expected 'loop' or 'paper', got {statics!r}")
    if tau_prev is not None:
        tau_prev = check.vector("tau_prev", tau_prev, n)
    simple = (
        task_band is None
        and clamp_limits is None
        and contact_limits is None
        and tuple(order) == DEFAULT_ORDER
        and not row_weights
        and priority == "strict"
    )
    if skip_unconstrained and simple:
        tau, u = _unconstrained(kin, f_e, w_d, statics, thrusters, weight)
        ok = True
        if limits is not None:
            lo, hi = limits.bounds(n, tau_prev)
            ok = bool(np.all(tau >= lo) and np.all(tau <= hi))
        if ok and u is not None and thrusters is not None:
            ok = bool(np.all(u >= thrusters.u_min) and np.all(u <= thrusters.u_max))
        if ok:
            elapsed = perf_counter() - t_start
            return _result(
                robot,
                kin,
                tau,
                u,
                f_e,
                w_d,
                thrusters,
                statics,
                weight,
                Status.OPTIMAL,
                elapsed,
                None,
                (),
                order,
            )

    problem, layout = build_problem(
        robot,
        kin,
        f_e,
        w_d,
        statics=statics,
        limits=limits,
        thrusters=thrusters,
        tau_prev=tau_prev,
        task_band=task_band,
        clamp_limits=clamp_limits,
        contact_limits=contact_limits,
        weight=weight,
        order=order,
        row_weights=row_weights,
    )

    # Resolved only now: an allocation that needs no QP needs no backend.
    be = backend if isinstance(backend, Backend) else get_backend(backend)

    def solve(b: Backend) -> HierarchySolution:
        if priority == "strict":
            return solve_strict(problem, b)
        pw = {**DEFAULT_PRIORITY_WEIGHTS, **(priority_weights or {})}
        return solve_weighted(problem, b, [float(pw[name]) for name in order])

    solver_name = be.name
    try:
        sol = solve(be)
    except SolverError as exc:
        if fallback is None:
            raise
        chain = _fallbacks(fallback, be, backend is None)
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
    if limits is not None:
        lo, hi = limits.bounds(n, tau_prev)
        over = float(max(np.max(lo - tau), np.max(tau - hi), 0.0))
        if over > CLIP_TOL * max(1.0, float(np.max(np.abs(hi))), float(np.max(np.abs(lo)))):
            raise SolverError(
                f"backend {be.name!r} returned a torque {over:.3g} N·m past its bound",
                problem=problem,
                backend=be.name,
                raw=x,
            )
        tau = np.clip(tau, lo, hi)
    u = None if thrusters is None else np.clip(x[6:], thrusters.u_min, thrusters.u_max)
    active = problem.active(x, ACTIVE_TOL)
    res = _result(
        robot,
        kin,
        tau,
        u,
        f_e,
        w_d,
        thrusters,
        statics,
        weight,
        None,
        perf_counter() - t_start,
        solver_name,
        active,
        order,
        task_band,
    )
    return res


def _norm(v: FloatArray) -> float:
    return math.sqrt(sum(x * x for x in v.tolist()))


def _result(
    robot: DualArm,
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
    aud: Audit | None = None,
) -> AllocationResult:
    if aud is None:
        aud = _audit(robot, kin, tau, w_d)
    thrust = None if thrusters is None or u is None else thrusters.B_u @ u
    resid = residuals(kin, tau, f_e, w_d, aud, thrust)
    s_r = resid.compensation
    # Level residuals in the bookkeeping the problem was solved in.
    if statics == "paper":
        task_vec, comp_vec = resid.task_paper, resid.compensation_paper
    else:
        task_vec, comp_vec = resid.task, s_r
    if task_band is not None:
        band = np.asarray(task_band, dtype=float)
        task_vec = task_vec - np.clip(task_vec, -band, band)
    effort = tau if weight is None else np.linalg.cholesky(weight).T @ tau
    if thrusters is not None and u is not None:
        effort = np.concatenate((effort, np.linalg.cholesky(thrusters.cost).T @ u))
    vecs = {"task": task_vec, "compensation": comp_vec, "effort": effort}
    levels = tuple(LevelResidual(name, vecs[name]) for name in order)
    if status is None:
        tol_t = STATUS_TOL * max(1.0, *map(abs, f_e.tolist()))
        tol_c = STATUS_TOL * max(1.0, *map(abs, w_d.tolist()))
        if _norm(task_vec) > tol_t:
            status = Status.TASK_DEGRADED
        elif _norm(comp_vec) > tol_c:
            status = Status.COMPENSATION_PARTIAL
        else:
            status = Status.OPTIMAL
    return AllocationResult(
        tau=tau,
        audit=aud,
        residuals=resid,
        method="qp",
        status=status,
        solve_time=elapsed,
        solver=solver,
        u=u,
        s_r=s_r,
        levels=levels,
        active=active,
    )
