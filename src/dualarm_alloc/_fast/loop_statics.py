r"""The loop-statics rows of the prioritised problem, compiled, and its one-call solve.

With the contact wrench :math:`w_e`, the platform remainder :math:`s_r` and
the thrust commands :math:`u` as variables :math:`x = (w_e, s_r, u)`,
(S) defines the torque,

.. math::

    \tau(x) = T x + t_0, \qquad T = [\,J_e^T,\ -J_B^T,\ -J_B^T B_u\,],
    \qquad t_0 = -J_B^T w_d,

and the effort level asks :math:`\tau^T W \tau + u^T C u` small, i.e. the
rows :math:`[L_W^T T;\ 0\ 0\ L_C^T]\, x = [-L_W^T t_0;\ 0]` with
:math:`W = L_W L_W^T`, :math:`C = L_C L_C^T`. :func:`loop_matrices` writes
these rows once, for :func:`~dualarm_alloc.allocators.problem.build_problem`
and for :func:`solve_loop`, which solves the default-order strict problem
(torque box, thrust box, task, compensation, effort) in one compiled call,
for any joint count and wrench dimension, in two stages:

1. ``_attained``: where the task and compensation can be met exactly
   (``w_e = f_e``, ``s_r = 0`` with some thrust in its box keeping the
   torque in its own), the strict optimum is the effort's over ``u`` alone,
   a strictly convex problem that the dual active-set method
   (:func:`.dual.solve_dual`) solves from the unconstrained
   minimum, or proves infeasible. Without thrusters it is the check that
   the torque of ``(f_e, 0)`` is within its box.
2. ``_cascade`` otherwise: the task and compensation levels, semidefinite,
   by the primal kernels (:func:`.primal.solve_packed`) over
   ``(w_e, s_r, u)``; they fix ``w_e`` and ``s_r``, and the effort over the
   thrust is then the same strictly convex problem as in stage 1, with the
   levels' optimum held.

Both are exact; stage 1 is what a controller meets most of the time, and costs
little where it does not apply (the benchmark report has the times).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .._validate import BAD_INPUT, in_range
from ..allocators import closed_form as _cf
from ..result import level_status
from .codes import EXACT, NONE, PAPER, PAPER_WEIGHTED, QP
from .dual import solve_dual
from .jit import jit, jitable
from .primal import solve_packed

_level_status = jitable(level_status)
# The closed forms of the allocators, compiled as they are written (on the rows of (S)).
for _f in (_cf.rows_times, _cf.spd_solve, _cf._dot_col, _cf._dot_col_col, _cf._dot_col_vec):
    jitable(_f)
_task_torque = jitable(_cf.task_torque)
_exact_torque = jitable(_cf.exact_torque)
_paper_torque = jitable(_cf.paper_torque)

_in_range = jitable(in_range)

__all__ = [
    "EXACT",
    "NONE",
    "PAPER",
    "PAPER_WEIGHTED",
    "QP",
    "closed_torque",
    "loop_matrices",
    "solve_loop",
]


@jit
def closed_torque(
    JeT: Any, JBT: Any, f_e: Any, w_d: Any, A: Any, method: int, checked: bool, t_in: Any
) -> Any:
    """``(status, tau)``: a closed form of :mod:`dualarm_alloc.allocators.closed_form`, compiled.

    ``method`` is :data:`NONE`, :data:`EXACT`, :data:`PAPER` or
    :data:`PAPER_WEIGHTED` (with the SPD metric ``A``); ``t_in`` the inertial
    torque of a motion (empty at rest). ``status`` is
    :data:`~dualarm_alloc._validate.BAD_INPUT` unless ``checked`` or every
    entry of ``f_e`` and ``w_d`` is in range; the kernels' NUMERICAL (3) where
    the torque is not finite (a paper metric that is not positive definite at
    this configuration), else 0.
    """
    n = JeT.shape[0]
    tau = np.zeros(n)
    if not (checked or (_in_range(f_e) and _in_range(w_d))):
        return BAD_INPUT, tau
    if method == NONE:
        t = _task_torque(JeT, f_e, t_in)
    elif method == EXACT:
        t = _exact_torque(JeT, JBT, f_e, w_d, t_in)
    elif method == PAPER:
        t = _paper_torque(JeT, JBT, f_e, w_d, None, t_in)
    else:
        t = _paper_torque(JeT, JBT, f_e, w_d, A, t_in)
    finite = True
    for i in range(n):
        tau[i] = t[i]
        finite = finite and math.isfinite(t[i])
    return (0 if finite else 3), tau


@jit
def loop_matrices(JeT: Any, JBT: Any, Bu: Any, w_d: Any, LwT: Any, LcT: Any, t_in: Any) -> Any:
    r"""``(T, t0, E, e)``: the torque map and the effort rows of the module docstring.

    ``JeT``, ``JBT`` are (n, d), ``Bu`` (d, m) (m = 0 without thrusters),
    ``LwT`` (n, n) and ``LcT`` (m, m) the transposed Cholesky factors of the
    effort weights; ``t_in`` (n) the inertial torque of a motion, added to
    ``t0`` (empty at rest).
    """
    n, d = JeT.shape
    m = Bu.shape[1]
    N = 2 * d + m
    T = np.zeros((n, N))
    t0 = np.zeros(n)
    for i in range(n):
        for j in range(d):
            T[i, j] = JeT[i, j]
            T[i, d + j] = -JBT[i, j]
            t0[i] -= JBT[i, j] * w_d[j]
        for k in range(m):
            s = 0.0
            for j in range(d):
                s += JBT[i, j] * Bu[j, k]
            T[i, 2 * d + k] = -s
    if t_in.shape[0]:
        for i in range(n):
            t0[i] += t_in[i]
    E = np.zeros((n + m, N))
    e = np.zeros(n + m)
    for i in range(n):
        for j in range(n):
            w = LwT[i, j]
            if w != 0.0:
                for c in range(N):
                    E[i, c] += w * T[j, c]
                e[i] -= w * t0[j]
    for i in range(m):
        for k in range(m):
            E[n + i, 2 * d + k] = LcT[i, k]
    return T, t0, E, e


@jit
def solve_loop(
    JeT: Any,
    JBT: Any,
    Bu: Any,
    f_e: Any,
    w_d: Any,
    tau_lo: Any,
    tau_hi: Any,
    u_lo: Any,
    u_hi: Any,
    LwT: Any,
    LcT: Any,
    max_iter: int,
    checked: bool,
    t_in: Any,
) -> Any:
    """The strict default-order loop-statics optimum: ``(status, x, tau, bound, level)``.

    ``status`` is :data:`~dualarm_alloc._validate.BAD_INPUT` (nothing
    solved) unless ``checked`` or every entry of ``f_e`` and ``w_d`` is in
    range (:func:`~dualarm_alloc._validate.in_range`). The two stages are
    in the module docstring.

    ``level`` is :func:`~dualarm_alloc.result.level_status` of the task and
    compensation residuals ``x``'s own wrenches give.

    ``tau`` is clipped onto its box and ``u`` (in ``x``) onto its own: the
    solver's answer holds them to rounding, and no torque leaves its bound.
    A non-finite torque is reported as the kernels' NUMERICAL status.

    Hard rows: ``tau_lo <= tau(x) <= tau_hi`` and ``u_lo <= u <= u_hi``;
    levels: ``w_e = f_e``, ``s_r = 0``, the effort rows. ``bound`` is
    False when no limit was needed.
    """
    if not (checked or (_in_range(f_e) and _in_range(w_d))):
        return BAD_INPUT, np.zeros(0), np.zeros(0), False, 0
    T, t0, E, e = loop_matrices(JeT, JBT, Bu, w_d, LwT, LcT, t_in)
    status, x, bound = _attained(T, t0, E, e, f_e, tau_lo, tau_hi, u_lo, u_hi, max_iter)
    if status != 0:
        status, x, bound = _cascade(
            T, t0, E, e, Bu, f_e, w_d, tau_lo, tau_hi, u_lo, u_hi, max_iter
        )
    return _finish(status, x, T, t0, f_e, w_d, tau_lo, tau_hi, u_lo, u_hi, bound)


@jit
def _effort(
    T: Any,
    t0: Any,
    E: Any,
    e: Any,
    w: Any,
    tau_lo: Any,
    tau_hi: Any,
    u_lo: Any,
    u_hi: Any,
    max_iter: int,
) -> Any:
    """The effort level over the thrust alone, ``(w_e, s_r) = w`` held: ``(status, x, bound)``.

    A strictly convex problem in ``m`` variables (the thrust cost is positive
    definite), solved by :func:`.dual.solve_dual` from its
    unconstrained minimum; the kernels' INFEASIBLE where no thrust in its box
    keeps the torque of ``w`` within its own. Without thrusters it is the
    check that the torque of ``w`` is within its box.
    """
    n, N = T.shape
    d2 = w.shape[0]
    m = N - d2
    x = np.zeros(N)
    tau_c = t0.copy()  # the torque of (w, 0)
    for j in range(d2):
        x[j] = w[j]
        for i in range(n):
            tau_c[i] += T[i, j] * w[j]
    if m == 0:
        for i in range(n):
            if not tau_lo[i] <= tau_c[i] <= tau_hi[i]:
                return 1, x, True  # the kernels' INFEASIBLE
        return 0, x, False
    C = np.empty((n + m, m))
    lo = np.empty(n + m)
    hi = np.empty(n + m)
    for i in range(n):
        for k in range(m):
            C[i, k] = T[i, d2 + k]
        lo[i] = tau_lo[i] - tau_c[i]
        hi[i] = tau_hi[i] - tau_c[i]
    C[n:, :] = 0.0
    for k in range(m):
        C[n + k, k] = 1.0
        lo[n + k] = u_lo[k]
        hi[n + k] = u_hi[k]
    r = E.shape[0]
    A = np.empty((r, m))
    b = e.copy()
    for i in range(r):
        for k in range(m):
            A[i, k] = E[i, d2 + k]
        for j in range(d2):
            b[i] -= E[i, j] * w[j]
    status, u, active = solve_dual(A, b, C, lo, hi, max_iter)
    x[d2:] = u
    return status, x, active > 0


@jit
def _attained(
    T: Any,
    t0: Any,
    E: Any,
    e: Any,
    f_e: Any,
    tau_lo: Any,
    tau_hi: Any,
    u_lo: Any,
    u_hi: Any,
    max_iter: int,
) -> Any:
    """The optimum where the task and compensation are met exactly: ``(status, x, bound)``.

    Where some thrust ``u`` within its box keeps the torque of ``w_e = f_e``,
    ``s_r = 0`` within its own, both levels reach residual zero, their
    minimisers are exactly those points, and the strict optimum is
    :func:`_effort` with ``(f_e, 0)`` held. Status 0 gives that optimum; any
    other (the kernels' INFEASIBLE where no such ``u`` exists) leaves the
    problem to :func:`_cascade`.
    """
    d = f_e.shape[0]
    w = np.zeros(2 * d)
    w[:d] = f_e
    return _effort(T, t0, E, e, w, tau_lo, tau_hi, u_lo, u_hi, max_iter)


@jit
def _cascade(
    T: Any,
    t0: Any,
    E: Any,
    e: Any,
    Bu: Any,
    f_e: Any,
    w_d: Any,
    tau_lo: Any,
    tau_hi: Any,
    u_lo: Any,
    u_hi: Any,
    max_iter: int,
) -> Any:
    """The whole default-order cascade over ``x = (w_e, s_r, u)``: ``(status, x, bound)``.

    The task and compensation levels by the primal kernels
    (:func:`.primal.solve_packed`, semidefinite levels); they fix
    ``w_e`` and ``s_r`` (unit rows, strictly convex in them), so the effort is
    :func:`_effort` with those held, and without thrusters there is nothing
    left for it to choose. Should that find no thrust (rounding at
    the edge of the feasible set), the primal kernels take the effort too.

    The start ``x0 = (0, -w_d - B_u u0, u0)``, ``u0`` the thrust in its box
    nearest 0, has ``tau = 0``: it is feasible whenever the torque box holds
    0, and phase 1 finds a feasible point otherwise. ``bound`` is False
    when no limit was needed (see :func:`.primal.solve_packed`).
    """
    n, N = T.shape
    d = f_e.shape[0]
    m = N - 2 * d
    C = np.zeros((n + m, N))
    lo = np.empty(n + m)
    hi = np.empty(n + m)
    for i in range(n):
        C[i, :] = T[i, :]
        lo[i] = tau_lo[i] - t0[i]
        hi[i] = tau_hi[i] - t0[i]
    for k in range(m):
        C[n + k, 2 * d + k] = 1.0
        lo[n + k] = u_lo[k]
        hi[n + k] = u_hi[k]
    A = np.zeros((2 * d + n + m, N))
    b = np.zeros(2 * d + n + m)
    for j in range(2 * d):
        A[j, j] = 1.0
    for j in range(d):
        b[j] = f_e[j]
    A[2 * d :, :] = E
    b[2 * d :] = e
    x0 = np.zeros(N)
    for k in range(m):
        x0[2 * d + k] = min(max(0.0, u_lo[k]), u_hi[k])
    for j in range(d):
        s = 0.0
        for k in range(m):
            s += Bu[j, k] * x0[2 * d + k]
        x0[d + j] = -w_d[j] - s
    two = np.array([0, d, 2 * d], dtype=np.int64)
    status, x, _, _, bound, _, _ = solve_packed(C, lo, hi, A, b, two, x0, max_iter)
    if status != 0 or m == 0:  # without thrusters the two levels fix x: no effort to choose
        return status, x, bound
    status, xe, bound_u = _effort(T, t0, E, e, x[: 2 * d], tau_lo, tau_hi, u_lo, u_hi, max_iter)
    if status == 0:
        return status, xe, bound or bound_u
    breaks = np.array([0, d, 2 * d, 2 * d + n + m], dtype=np.int64)
    status, x, _, _, bound, _, _ = solve_packed(C, lo, hi, A, b, breaks, x0, max_iter)
    return status, x, bound


@jit
def _finish(
    status: int,
    x: Any,
    T: Any,
    t0: Any,
    f_e: Any,
    w_d: Any,
    tau_lo: Any,
    tau_hi: Any,
    u_lo: Any,
    u_hi: Any,
    bound: bool,
) -> Any:
    """``(status, x, tau, bound, level)`` of :func:`solve_loop` from the solver's ``x``."""
    n, N = T.shape
    d = f_e.shape[0]
    m = N - 2 * d
    tau = t0.copy()
    finite = True
    for i in range(n):
        for c in range(N):
            tau[i] += T[i, c] * x[c]
        # Within rounding of its bound: onto it (never a torque outside its box).
        tau[i] = min(max(tau[i], tau_lo[i]), tau_hi[i])
        finite = finite and math.isfinite(tau[i])
    for k in range(m):
        x[2 * d + k] = min(max(x[2 * d + k], u_lo[k]), u_hi[k])
    if status == 0 and not finite:
        status = 3  # the kernels' NUMERICAL
    task = np.empty(d)
    for j in range(d):
        task[j] = x[j] - f_e[j]
    return status, x, tau, bound, _level_status(task, x[d : 2 * d], f_e, w_d)
