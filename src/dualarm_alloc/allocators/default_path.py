r"""The default QP path of the paper's 3 + 3 robot: two exact box least squares.

(S) is block triangular for three task and three clamp joints, so the strict
problem without thrusters, bands or wrench polygons splits into one
strictly convex least squares over the task-arm torques (the task level)
and one over the clamp-arm torques (the compensation level). Plain floats
throughout: at this size numpy's call overhead is four times the arithmetic.
"""

from __future__ import annotations

from functools import partial
from time import perf_counter
from typing import TYPE_CHECKING, Any

from numpy.typing import ArrayLike

from .. import _validate as check
from .._small import ata3, mv3
from .._small import readonly as _ro
from ..kinematics import G_V_CONDITION_LIMIT, Kinematics, kinematics_from_33, prepare_33
from ..result import AllocationResult, Audit, LevelResidual, Residuals, Status
from .hierarchy.boxls import box3_ls

if TYPE_CHECKING:
    from ..limits import Limits
    from ..model import DualArm

__all__ = ["BOXLS_CONDITION_LIMIT", "STATUSES", "STATUS_TOL", "default_step", "level_status"]

#: A level residual (N, N·m) above this, relative to max(1, |target|), sets
#: the status ``task_degraded`` or ``compensation_partial``.
STATUS_TOL = 1e-6
#: The box least squares of the default 3 + 3 path work on torques, where the
#: Hessian's condition is the square of the statics blocks'; beyond this
#: block condition the general path (variables w_e, s_r; condition 1) is used.
#: Measured against the cvxpy + Clarabel cascade (benchmark sets): level
#: residuals agree to 1e-12 up to a block condition of 3e5, to 3e-9 at 2.5e6,
#: and fail at 6e6.
BOXLS_CONDITION_LIMIT = 1e5


#: :func:`level_status`'s codes.
STATUSES = (Status.OPTIMAL, Status.TASK_DEGRADED, Status.COMPENSATION_PARTIAL)


def level_status(task: Any, comp: Any, f_e: Any, w_d: Any) -> int:
    """The status of the task and compensation residuals: an index into :data:`STATUSES`.

    A level is missed where its residual's norm exceeds :data:`STATUS_TOL`
    relative to ``max(1, |target|_inf)``; squared norms against squared
    tolerances, no square roots. Plain loops: written once for lists and for
    arrays, and compiled where the compiled step calls it.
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


def _within(x: list[float], lo: list[float], hi: list[float]) -> bool:
    return lo[0] <= x[0] <= hi[0] and lo[1] <= x[1] <= hi[1] and lo[2] <= x[2] <= hi[2]


def _active_names(tau: list[float], lo: list[float], hi: list[float]) -> tuple[str, ...]:
    out = [f"tau[{i}]:upper" for i, (v, b) in enumerate(zip(tau, hi, strict=True)) if v >= b]
    out += [f"tau[{i}]:lower" for i, (v, b) in enumerate(zip(tau, lo, strict=True)) if v <= b]
    return tuple(out)


def default_step(
    robot: DualArm,
    q: ArrayLike | Kinematics,
    f_e: ArrayLike,
    w_d: ArrayLike,
    limits: Limits,
    tau_prev: ArrayLike | None = None,
) -> AllocationResult | Kinematics | ArrayLike:
    """The one entry point of the specialised default path.

    For the problem the default options pose (a torque box and nothing else,
    see :attr:`~dualarm_alloc.allocators.options.QPOptions.default_path`). Returns the
    result where this module knows the robot's shape (three task and three
    clamp joints); otherwise ``q`` (or its :class:`Kinematics`) unchanged, for
    the general cascade to take.
    """
    if not robot._is_33 or (isinstance(q, Kinematics) and q.n != 6):
        return q
    return _step_33(robot, q, f_e, w_d, limits, tau_prev)


def _step_33(
    robot: DualArm,
    q: ArrayLike | Kinematics,
    f_e: ArrayLike,
    w_d: ArrayLike,
    limits: Limits,
    tau_prev: ArrayLike | None = None,
) -> AllocationResult | Kinematics:
    r"""The strict default problem of a 3 + 3 robot without thrusters, exactly.

    (S) is block triangular there: :math:`w_e = J_{e,t}^{-T} \tau_t` depends on
    the task-arm torques only, and with :math:`w_e` fixed
    :math:`s = J_{B,c}^{-T}(J_{e,c}^T w_e - \tau_c) - w_d` on the clamping-arm
    torques only. Each level is a strictly convex least squares in a box of
    three torques,

    .. math::

        \min_{\tau_t \in [l_t, u_t]} |J_{e,t}^{-T} \tau_t - f_e|^2, \qquad
        \min_{\tau_c \in [l_c, u_c]} |J_{B,c}^{-T}(J_{e,c}^T w_e - \tau_c) - w_d|^2,

    with a unique minimiser (:func:`~.hierarchy.boxls.box3_ls`), so the
    effort level has nothing left to choose. A level whose unconstrained
    optimum is inside its box costs two matrix-vector products.

    ``q`` is an array or a :class:`Kinematics`. From an array the chain is
    walked on floats (:func:`~dualarm_alloc.kinematics.prepare_33`) and the
    :class:`Kinematics` object is made only if a part of the result needs it.

    Parameters
    ----------
    robot : DualArm
        A robot with three task and three clamp joints.
    q : (6,) array_like or Kinematics
        Configuration [rad].
    f_e, w_d : (3,) array_like
        Task wrench at E and disturbance at B [N, N, N·m].
    limits : Limits
        The torque box (and rate bound).
    tau_prev : (6,) array_like, optional
        Previous torque, for the rate bound [N·m].

    Returns
    -------
    AllocationResult or Kinematics
        The result; or, where the statics blocks are too ill-conditioned for
        the box least squares (:data:`BOXLS_CONDITION_LIMIT`), the
        :class:`Kinematics`, for the general cascade to take over.

    Raises
    ------
    InputError
        For a malformed ``q``, ``f_e``, ``w_d`` or ``tau_prev``.
    SingularConfigurationError
        If ``G_v`` or a statics block is singular.
    """
    if isinstance(q, Kinematics):
        f = check.floats("f_e", f_e, 3)
        d = check.floats("w_d", w_d, 3)
        kin: Kinematics | partial[Kinematics] = q
        At, Bt, cond, (JeT_t, JeT_c, JBT_c) = q._statics_blocks
        x_e, x_b = q._xe, q._xb
    else:
        lists = check.step_floats(q, f_e, w_d, 6)
        if lists is None:  # one by one, for the error that names the field
            lists = (
                check.floats("q", q, 6),
                check.floats("f_e", f_e, 3),
                check.floats("w_d", w_d, 3),
            )
        ql, f, d = lists
        prep = prepare_33(robot.chain, ql, G_V_CONDITION_LIMIT)
        _, _, x_e, x_b, JeT_t, JeT_c, JBT_c, At, Bt, cond = prep
        kin = partial(kinematics_from_33, robot.chain, ql, prep)
    if cond > BOXLS_CONDITION_LIMIT:
        return kin if isinstance(kin, Kinematics) else kin()
    t_start = perf_counter()
    halves = limits._halves(tau_prev)
    # The two levels, each a box least squares in three torques.
    lo_t, hi_t, lo_c, hi_c = halves
    (a0, a1, a2), (b0, b1, b2), (c0, c1, c2) = JeT_t
    f0, f1, f2 = f
    t0, t1, t2 = (
        a0 * f0 + a1 * f1 + a2 * f2,
        b0 * f0 + b1 * f1 + b2 * f2,
        c0 * f0 + c1 * f1 + c2 * f2,
    )
    solved = False
    if lo_t[0] <= t0 <= hi_t[0] and lo_t[1] <= t1 <= hi_t[1] and lo_t[2] <= t2 <= hi_t[2]:
        tau_t, w_e = [t0, t1, t2], f
    else:
        tau_t = box3_ls(ata3(At), (t0, t1, t2), lo_t, hi_t)  # type: ignore[arg-type]
        w_e = mv3(At, tau_t)  # type: ignore[arg-type]
        solved = True
    JeTw = mv3(JeT_c, w_e)
    b = mv3(JBT_c, d)
    tau_c = [JeTw[0] - b[0], JeTw[1] - b[1], JeTw[2] - b[2]]
    if _within(tau_c, lo_c, hi_c):
        s = [0.0, 0.0, 0.0]
    else:
        tau_c = box3_ls(ata3(Bt), tau_c, lo_c, hi_c)  # type: ignore[arg-type]
        z = mv3(Bt, [JeTw[0] - tau_c[0], JeTw[1] - tau_c[1], JeTw[2] - tau_c[2]])  # type: ignore[arg-type]
        s = [z[0] - d[0], z[1] - d[1], z[2] - d[2]]
        solved = True
    tau = tau_t + tau_c
    elapsed = perf_counter() - t_start
    task = [w_e[0] - f[0], w_e[1] - f[1], w_e[2] - f[2]]
    status = STATUSES[level_status(task, s, f, d)] if solved else Status.OPTIMAL
    return AllocationResult._deferred(
        _ro(tau),
        _part,
        (kin, x_e, x_b, f, d, tau, w_e, s, task, halves, solved),
        "qp",
        status,
        elapsed,
        "boxls" if solved else None,
    )


def _part(raw: tuple[Any, ...], name: str) -> Any:
    """One part of a default-path result, built when the caller first reads it."""
    kin, x_e, x_b, f, d, tau, w_e, s, task, (lo_t, hi_t, lo_c, hi_c), solved = raw
    if name == "s_r":
        return _ro(s)
    if name == "audit":
        # Balance of the whole robot, moved to O: w_O = (w_d + s)|_O - w_e|_O.
        bx, by, _ = x_b
        ex, ey, _ = x_e
        fx, fy, fm = d[0] + s[0], d[1] + s[1], d[2] + s[2]
        w_O = [
            fx - w_e[0],
            fy - w_e[1],
            (fm + bx * fy - by * fx) - (w_e[2] + ex * w_e[1] - ey * w_e[0]),
        ]
        return Audit(w_e, s, w_O)
    if name == "residuals":
        return Residuals(task, s, kin, tau, f, d)
    if name == "levels":
        return (
            LevelResidual("task", task),
            LevelResidual("compensation", s),
            LevelResidual("effort", tau),
        )
    if name == "active":
        return _active_names(tau, lo_t + lo_c, hi_t + hi_c) if solved else ()
    raise KeyError(name)  # pragma: no cover - the names are fixed by AllocationResult
