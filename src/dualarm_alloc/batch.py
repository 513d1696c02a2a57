r"""Whole trajectories or sweeps at once: :func:`allocate_batch`.

For the common case (any robot for the closed forms; the 3 + 3 robot without
thrusters for the QP) everything is vectorised over the batch: batched
kinematics, batched 3 x 3 inverses, and the QP's two box least squares solved
by enumerating the :math:`3^3` active sets of each (free, at lower, at upper)
and keeping, per configuration, the one that satisfies the KKT conditions;
a strictly convex problem has exactly one such point. Other QP options fall
back to one :func:`allocate` call per configuration. A planar batch is
computed :data:`CHUNK_ROWS` rows at a time, so that every step's arrays
stay in the cache; the rows do not depend on each other, and the answer is
the same to the bit.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from time import perf_counter
from typing import TYPE_CHECKING, Any, cast

import numpy as np
from numpy.typing import ArrayLike

from . import _validate as check
from ._small import adjugate3
from ._validate import FloatArray
from .allocators.closed_form import exact_torque, paper_torque, task_torque
from .exceptions import InputError, SingularConfigurationError
from .kinematics import AUDIT_CONDITION_LIMIT, G_V_CONDITION_LIMIT, walk
from .limits import Limits
from .model import as_robot
from .result import Status
from .statics import move_wrench, solve_audit, statics_matrix

if TYPE_CHECKING:
    from .model import DualArm, Robot

__all__ = ["BatchResult", "allocate_batch", "batch_kinematics"]

#: Rows a vectorised batch computes at a time. Each numpy step then works on
#: arrays of 64 kB that stay in the cache, where the whole batch's would
#: stream from memory (the benchmark report has the times).
CHUNK_ROWS = 8192
#: The batch status: a fixed-width string array (an object array costs more to fill).
_STATUS_DTYPE = np.dtype(f"U{max(len(s.value) for s in Status)}")


@dataclass(frozen=True, eq=False)
class BatchResult:
    """Torques and audits of a batch, one row per configuration.

    Attributes
    ----------
    tau : (N, n) ndarray
        Joint torques [N·m].
    w_e, s, w_O : (N, 3) ndarray
        Audited contact wrench at E, platform wrench left, clamp wrench at O.
    status : (N,) ndarray of str
        :class:`Status` values (a fixed-width string array).
    method : str
        The method.
    elapsed : float
        Wall time of the whole batch [s].
    """

    tau: FloatArray
    w_e: FloatArray
    s: FloatArray
    w_O: FloatArray
    status: Any
    method: str
    elapsed: float

    @property
    def per_config_us(self) -> float:
        """Mean time per configuration [us]."""
        return float(self.elapsed) / max(1, int(self.tau.shape[0])) * 1e6


def _array(field: str, value: ArrayLike, cols: int) -> FloatArray:
    """A batch ``(N, cols)`` of finite reals; a bad entry is named by its row (``q[17]``)."""
    try:
        arr = check.real_array(field, value)
    except InputError:
        _raise_for_bad_row(field, value)
        raise
    if arr.ndim != 2 or arr.shape[1] != cols:
        raise InputError(field, f"expected shape (N, {cols}), got {arr.shape}")
    return arr


def _raise_for_bad_row(field: str, value: Any) -> None:
    """Raise the error of the first bad row as ``field[i]``, where ``value`` has rows."""
    if isinstance(value, (str, bytes)) or np.asarray(value).dtype.kind not in "fiu":
        return  # strings, booleans, complex: the whole argument is wrong, not a row
    if np.ndim(value) < 2:
        return
    for i, row in enumerate(value):
        check.real_array(f"{field}[{i}]", row)


def batch_kinematics(
    robot: Robot, Q: FloatArray, *, nullspace: bool = True
) -> dict[str, FloatArray]:
    """Kinematics of every row of ``Q`` (N, n): the scalar walk, on columns.

    :func:`~dualarm_alloc.kinematics.walk` runs once with each joint's (N,)
    column of angles and numpy's ``cos``/``sin``: the same formulas as one
    configuration, every step one streaming numpy operation.

    Returns ``x_e``, ``x_b`` (N, 3), ``J_e``, ``J_B`` (N, 3, n), ``Gamma``
    (N, n, n-3) and ``J_b`` (N, 3, n-3), as the scalar :class:`Kinematics`;
    without ``Gamma`` and ``J_b`` if ``nullspace`` is false (``G_v`` is
    checked either way).

    Raises
    ------
    SingularConfigurationError
        If ``G_v`` is singular in any row (the message gives the first).
    """
    if robot.dim != 3:
        return _spatial_kinematics(robot, Q)
    c = cast("DualArm", robot).chain
    N, n = Q.shape
    _, _, x_e, x_b, JeT, JBT = walk(c, list(np.ascontiguousarray(Q.T)), np.cos, np.sin)
    # Component-major, each (N,) column written contiguously; J_e is a view (N, 3, n) of it.
    E = np.empty((3, n, N))
    B = np.zeros((3, n, N))
    for j in range(n):
        for r in range(3):
            E[r, j] = JeT[j][r]
            B[r, j] = JBT[j][r]
    J_e, J_B = E.transpose(2, 0, 1), B.transpose(2, 0, 1)
    dep, ind = list(c.dependent), list(c.independent)
    # G_v's columns: a view where the dependent joints are adjacent (the default).
    cols = slice(dep[0], dep[0] + 3) if dep == list(range(dep[0], dep[0] + 3)) else dep
    if not nullspace:  # G_v's inverse is needed for Gamma only; its condition always
        _check_cond(J_e[:, :, cols], "G_v", G_V_CONDITION_LIMIT)
    out = {
        "x_e": np.column_stack(np.broadcast_arrays(*x_e)),
        "x_b": np.column_stack(np.broadcast_arrays(*x_b)),
        "J_e": J_e,
        "J_B": J_B,
    }
    if nullspace:
        G_v_inv = _inv(J_e[:, :, dep], "G_v", G_V_CONDITION_LIMIT)
        Gamma = np.zeros((N, n, n - 3))
        Gamma[:, ind, np.arange(n - 3)] = 1.0
        # matmul, not einsum, for the stacked 3 x 3 products: twice as fast here.
        Gamma[:, dep, :] = -(G_v_inv @ J_e[:, :, ind])
        out["Gamma"] = Gamma
        out["J_b"] = J_B @ Gamma
    return out


def _adjugate(M: FloatArray) -> tuple[tuple[FloatArray, ...], FloatArray, FloatArray]:
    """``(adjugate entries, det, condition)`` of every (3, 3) matrix of ``M`` (N, 3, 3).

    :func:`~dualarm_alloc._small.adjugate3` on (N,) columns, elementwise over
    the batch: the formula of one matrix. Singular rows give an infinite or
    NaN condition.
    """
    entries = [[M[:, i, j] for j in range(3)] for i in range(3)]
    with np.errstate(all="ignore"):
        adj, det, fa, fc = adjugate3(entries)
        return adj, det, np.sqrt(fa) * np.sqrt(fc) / np.abs(det)


def _inv3(M: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Batched 3 x 3 inverses by :func:`_adjugate`, and their conditions.

    Elementwise, where ``np.linalg.inv`` calls LAPACK once per matrix.
    Singular rows give non-finite entries.
    """
    adj, det, cond = _adjugate(M)
    out = np.empty((M.shape[0], 3, 3))
    with np.errstate(all="ignore"):
        r = 1.0 / det
        for k, v in enumerate(adj):
            out[:, k // 3, k % 3] = v * r
    return out, cond


def _solve3(M: FloatArray, rhs: FloatArray, name: str, limit: float) -> FloatArray:
    """``M^-1 rhs`` row by row, ``M`` (N, 3, 3), by :func:`_adjugate`.

    The inverse is never stored: each entry of the solution is one adjugate
    row times ``rhs``, over ``det``. Raises as :func:`_inv`.
    """
    adj, det, cond = _adjugate(M)
    check.well_conditioned(cond, name, limit)
    r0, r1, r2 = rhs[:, 0], rhs[:, 1], rhs[:, 2]
    out = np.empty((M.shape[0], 3))
    with np.errstate(all="ignore"):
        r = 1.0 / det
        for i in range(3):
            out[:, i] = (adj[3 * i] * r0 + adj[3 * i + 1] * r1 + adj[3 * i + 2] * r2) * r
    return out


def _check_cond(M: FloatArray, name: str, limit: float) -> None:
    """The condition test of :func:`_inv` without the inverses."""
    check.well_conditioned(_adjugate(M)[2], name, limit)


def _inv(M: FloatArray, name: str, limit: float) -> FloatArray:
    """:func:`_inv3` with the condition test of the scalar path.

    Raises
    ------
    SingularConfigurationError
        If a matrix is singular or its condition exceeds ``limit`` (the
        message names the first such row).
    """
    inv, cond = _inv3(M)
    check.well_conditioned(cond, name, limit)
    return inv


def _mv(M: FloatArray, v: FloatArray) -> FloatArray:
    out: FloatArray = np.einsum("nij,nj->ni", M, v)
    return out


def box_lsq_batch(
    G: FloatArray, h: FloatArray, lo: FloatArray, hi: FloatArray, x_free: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Per row ``min |G x - h|`` over ``lo <= x <= hi`` for 3 variables (exact).

    Returns the minimisers (N, 3) and a mask of the rows whose box was active.
    """
    x = x_free.copy()
    bind = ~np.all((x_free >= lo) & (x_free <= hi), axis=1)
    idx = np.flatnonzero(bind)
    if idx.size == 0:
        return x, bind
    Gs, hs, lw, up = G[idx], h[idx], lo[idx], hi[idx]
    H = np.einsum("nki,nkj->nij", Gs, Gs)
    c = np.einsum("nki,nk->ni", Gs, hs)
    scale = 1.0 + np.abs(c).max(axis=1)
    done = np.zeros(idx.size, dtype=bool)
    best = np.zeros((idx.size, 3))
    for pattern in itertools.product((0, -1, 1), repeat=3):
        if not pattern.count(0) < 3:
            continue
        free = [i for i in range(3) if pattern[i] == 0]
        fixed = [i for i in range(3) if pattern[i] != 0]
        todo = ~done
        if not todo.any():
            break
        cand = np.empty((idx.size, 3))
        for i in fixed:
            cand[:, i] = lw[:, i] if pattern[i] < 0 else up[:, i]
        if free:
            rhs = c[:, free] - np.einsum("nij,nj->ni", H[:, free][:, :, fixed], cand[:, fixed])
            cand[:, free] = np.linalg.solve(H[:, free][:, :, free], rhs[..., None])[..., 0]
        g = np.einsum("nij,nj->ni", H, cand) - c
        ok = todo.copy()
        tol = 1e-12 * (1.0 + np.abs(cand).max(axis=1))
        for i in free:
            ok &= (cand[:, i] >= lw[:, i] - tol) & (cand[:, i] <= up[:, i] + tol)
        for i in fixed:
            lam = g[:, i] if pattern[i] < 0 else -g[:, i]
            ok &= lam >= -1e-10 * scale
        best[ok] = cand[ok]
        done |= ok
    if not done.all():  # pragma: no cover - numerical corner: solve those rows one by one
        from .allocators.hierarchy.boxls import box3

        for j in np.flatnonzero(~done):
            best[j] = box3(H[j].tolist(), c[j].tolist(), lw[j].tolist(), up[j].tolist())
    x[idx] = np.clip(best, lw, up)
    return x, bind


def allocate_batch(
    robot: Robot,
    q: ArrayLike,
    f_e: ArrayLike,
    w_d: ArrayLike,
    method: str = "exact",
    *,
    limits: Limits | None = None,
    **options: Any,
) -> BatchResult:
    """Allocate for every row of a batch (a trajectory or a sweep).

    Parameters
    ----------
    robot : DualArm
        The robot.
    q : (N, n) array_like
        Closed configurations [rad].
    f_e, w_d : (N, d) array_like
        Task wrenches at E and disturbances at B, ``d = robot.dim`` [N, N·m].
    method : {"exact", "paper", "none", "qp"}
        As :func:`allocate`; ``"paper"`` here is unweighted.
    limits : Limits, optional
        Torque limits of ``"qp"``.
    **options
        Further options of ``"qp"``; any other than ``limits`` (or a robot
        that is not 3 + 3) runs one :func:`allocate` per row.

    Returns
    -------
    BatchResult
    """
    t0 = perf_counter()
    Q = _array("q", q, as_robot(robot).n_joints)
    F = _array("f_e", f_e, robot.dim)
    D = _array("w_d", w_d, robot.dim)
    for name, arr in (("f_e", F), ("w_d", D)):
        if arr.shape[0] != Q.shape[0]:
            raise InputError(
                name, f"has {arr.shape[0]} rows where q has {Q.shape[0]}: batch sizes differ"
            )
    if method not in ("exact", "paper", "none", "qp"):
        raise InputError("method", f"expected exact, paper, none or qp, got {method!r}")
    vector = robot._is_33
    if method == "qp" and (options or limits is None or not vector):
        return _loop(robot, Q, F, D, method, limits, options, t0)
    if options:
        raise InputError("options", f"method {method!r} takes no options, got {sorted(options)}")
    N, chunk = Q.shape[0], CHUNK_ROWS if robot.dim == 3 else Q.shape[0]
    if N <= chunk:
        return BatchResult(
            *_vectorised(robot, Q, F, D, method, limits), method, perf_counter() - t0
        )
    tau = np.empty((N, robot.n_joints))
    w_e, s, w_O = np.empty_like(F), np.empty_like(F), np.empty_like(F)
    status = np.empty(N, dtype=_STATUS_DTYPE)
    for start in range(0, N, chunk):
        rows = slice(start, start + chunk)
        try:
            parts = _vectorised(robot, Q[rows], F[rows], D[rows], method, limits)
        except SingularConfigurationError as exc:  # the row in the whole batch
            if exc.row is None:  # pragma: no cover - batch conditions always name a row
                raise
            raise SingularConfigurationError(
                exc.matrix, exc.condition, exc.limit, exc.row + start
            ) from None
        for out, part in zip((tau, w_e, s, w_O, status), parts, strict=True):
            out[rows] = part
    return BatchResult(tau, w_e, s, w_O, status, method, perf_counter() - t0)


def _vectorised(
    robot: Robot,
    Q: FloatArray,
    F: FloatArray,
    D: FloatArray,
    method: str,
    limits: Limits | None,
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, Any]:
    """``(tau, w_e, s, w_O, status)`` of checked rows, every step one numpy operation."""
    kin = batch_kinematics(robot, Q, nullspace=False)
    J_e, J_B = kin["J_e"], kin["J_B"]
    status = np.full(Q.shape[0], Status.OPTIMAL.value, dtype=_STATUS_DTYPE)
    if method in ("none", "qp"):
        JeT_f = task_torque(J_e, F)
    if method == "none":
        tau = JeT_f
    elif method == "exact":
        tau = exact_torque(J_e, J_B, F, D)
    elif method == "paper":
        tau = paper_torque(J_e, J_B, F, D)
    if method == "qp" and limits is not None:
        lo, hi = limits.bounds(robot.n_joints)
        At = _inv(np.transpose(J_e[:, :, :3], (0, 2, 1)), "[J_e^T, -J_B^T]", AUDIT_CONDITION_LIMIT)
        Bt = _inv(np.transpose(J_B[:, :, 3:], (0, 2, 1)), "[J_e^T, -J_B^T]", AUDIT_CONDITION_LIMIT)
        N = Q.shape[0]
        LO, HI = np.broadcast_to(lo, (N, 6)), np.broadcast_to(hi, (N, 6))
        tau_t, bind_t = box_lsq_batch(At, F, LO[:, :3], HI[:, :3], JeT_f[:, :3])
        w_e = np.where(bind_t[:, None], _mv(At, tau_t), F)
        JeT_c = np.transpose(J_e[:, :, 3:], (0, 2, 1))
        JBT_c = np.transpose(J_B[:, :, 3:], (0, 2, 1))
        JeTw = _mv(JeT_c, w_e)
        tau_c, bind_c = box_lsq_batch(
            -Bt, D - _mv(Bt, JeTw), LO[:, 3:], HI[:, 3:], JeTw - _mv(JBT_c, D)
        )
        s = np.where(bind_c[:, None], _mv(Bt, JeTw - tau_c) - D, 0.0)
        tau = np.column_stack((tau_t, tau_c))
        tol_t = 1e-6 * np.maximum(1.0, np.abs(F).max(axis=1))
        tol_c = 1e-6 * np.maximum(1.0, np.abs(D).max(axis=1))
        task_bad = np.linalg.norm(w_e - F, axis=1) > tol_t
        status[np.linalg.norm(s, axis=1) > tol_c] = Status.COMPENSATION_PARTIAL.value
        status[task_bad] = Status.TASK_DEGRADED.value
    else:
        w_e, s = _audit_batch(robot, kin, tau, D)
    w_O = _clamp_batch(kin, w_e, s, D)
    return tau, w_e, s, w_O, status


def _spatial_kinematics(robot: Robot, Q: FloatArray) -> dict[str, FloatArray]:
    """``J_e``, ``J_B`` (N, 6, n), ``p_e``, ``p_b`` (N, 3) of a spatial robot, row by row.

    Pinocchio computes each configuration (there is no batched spatial walk).
    """
    kins = [robot.kinematics(qk) for qk in Q]
    held = np.empty(len(kins), dtype=object)
    held[:] = kins
    return {
        "kins": held,  # the scalar kinematics, for the scalar audit of each row
        "J_e": np.array([k.J_e for k in kins]),
        "J_B": np.array([k.J_B for k in kins]),
        "p_e": np.array([k.p_e for k in kins]),
        "p_b": np.array([k.p_b for k in kins]),
    }


def _audit_batch(
    robot: Robot, kin: dict[str, FloatArray], tau: FloatArray, D: FloatArray
) -> tuple[FloatArray, FloatArray]:
    J_e, J_B = kin["J_e"], kin["J_B"]
    rhs = tau + np.einsum("nij,ni->nj", J_B, D)
    if robot._is_33:
        name = "[J_e^T, -J_B^T]"
        w_e = _solve3(
            np.transpose(J_e[:, :, :3], (0, 2, 1)), rhs[:, :3], name, AUDIT_CONDITION_LIMIT
        )
        r2 = np.einsum("nij,ni->nj", J_e[:, :, 3:], w_e) - rhs[:, 3:]
        s = _solve3(np.transpose(J_B[:, :, 3:], (0, 2, 1)), r2, name, AUDIT_CONDITION_LIMIT)
        return w_e, s
    if "kins" in kin:  # spatial: the scalar audit, row by row (the same numerics)
        from .statics import audit

        rows = [audit(robot, k, t, d) for k, t, d in zip(kin["kins"], tau, D, strict=True)]
        return np.array([a.w_e for a in rows]), np.array([a.s for a in rows])
    x, _ = solve_audit(statics_matrix(J_e, J_B), rhs)
    d = D.shape[1]
    return x[:, :d], x[:, d:]


def _clamp_batch(
    kin: dict[str, FloatArray], w_e: FloatArray, s: FloatArray, D: FloatArray
) -> FloatArray:
    f = D + s
    if D.shape[1] == 6:
        out: FloatArray = move_wrench(f, kin["p_b"], np.zeros(3)) - move_wrench(
            w_e, kin["p_e"], np.zeros(3)
        )
        return out
    b, e = kin["x_b"], kin["x_e"]
    m = (f[:, 2] + b[:, 0] * f[:, 1] - b[:, 1] * f[:, 0]) - (
        w_e[:, 2] + e[:, 0] * w_e[:, 1] - e[:, 1] * w_e[:, 0]
    )
    return np.column_stack((f[:, 0] - w_e[:, 0], f[:, 1] - w_e[:, 1], m))


def _loop(
    robot: Robot,
    Q: FloatArray,
    F: FloatArray,
    D: FloatArray,
    method: str,
    limits: Limits | None,
    options: dict[str, Any],
    t0: float,
) -> BatchResult:
    from .allocate import allocate

    N = Q.shape[0]
    tau = np.empty((N, robot.n_joints))
    d = robot.dim
    w_e, s, w_O = np.empty((N, d)), np.empty((N, d)), np.empty((N, d))
    status = np.empty(N, dtype=_STATUS_DTYPE)
    for k in range(N):
        r = allocate(robot, Q[k], F[k], D[k], method=method, limits=limits, **options)
        tau[k], w_e[k], w_O[k] = r.tau, r.audit.w_e, r.audit.w_O
        s[k] = r.residuals.compensation
        status[k] = r.status.value
    return BatchResult(tau, w_e, s, w_O, status, method, perf_counter() - t0)
