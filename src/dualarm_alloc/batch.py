r"""Whole trajectories or sweeps at once: :func:`allocate_batch`.

The routing table's batch routes (:data:`~dualarm_alloc.allocators.routes.BATCH_ROUTES`)
choose how: the closed forms of any robot, and the 3 + 3 robot's QP with a
torque box alone, are vectorised over the batch (batched kinematics, batched
3 x 3 inverses, and the QP's two box least squares solved for every row at
once, :func:`dualarm_alloc._fast.boxls.box3_ls_batch`); every other problem
is one :func:`~dualarm_alloc.allocators.routes.solve` per row. A planar batch
is computed :data:`CHUNK_ROWS` rows at a time, so that every step's arrays
stay in the cache; the rows do not depend on each other, and the answer is
the same to the bit.
"""

from __future__ import annotations

from dataclasses import dataclass
from time import perf_counter
from typing import TYPE_CHECKING, Any, cast

import numpy as np
from numpy.typing import ArrayLike

from . import _validate as check
from ._fast.small import check_cond3_batch, inv3_batch, solve3_batch
from ._validate import FloatArray
from .allocators import routes
from .allocators.closed_form import exact_torque, paper_torque, task_torque
from .allocators.options import Request, request
from .exceptions import InputError, SingularConfigurationError
from .kinematics import reach_rows, walk, wrap_angle
from .limits import Limits
from .result import STATUSES, Status
from .robot import AUDIT_CONDITION_LIMIT, G_V_CONDITION_LIMIT, as_robot
from .statics import audit, clamp_wrench, solve_audit, statics_matrix

if TYPE_CHECKING:
    from .model import DualArm
    from .robot import Robot

__all__ = ["BatchResult", "allocate_batch", "audit_batch", "batch_kinematics", "close_loop_batch"]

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
    route : str
        The batch route that computed it (:data:`~dualarm_alloc.allocators.routes.BATCH_ROUTES`).
    """

    tau: FloatArray
    w_e: FloatArray
    s: FloatArray
    w_O: FloatArray
    status: Any
    method: str
    elapsed: float
    route: str = ""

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

    Returns ``x_e``, ``x_b`` (N, 3), ``p_e``, ``p_b`` (N, 2), ``J_e``, ``J_B``
    (N, 3, n), ``Gamma`` (N, n, n-3) and ``J_b`` (N, 3, n-3), as the scalar
    :class:`~dualarm_alloc.kinematics.PlanarKinematics`;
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
        check_cond3_batch(J_e[:, :, cols], "G_v", G_V_CONDITION_LIMIT)
    xe = np.column_stack(np.broadcast_arrays(*x_e))
    xb = np.column_stack(np.broadcast_arrays(*x_b))
    out = {"x_e": xe, "x_b": xb, "p_e": xe[:, :2], "p_b": xb[:, :2], "J_e": J_e, "J_B": J_B}
    if nullspace:
        G_v_inv = inv3_batch(J_e[:, :, dep], "G_v", G_V_CONDITION_LIMIT)
        Gamma = np.zeros((N, n, n - 3))
        Gamma[:, ind, np.arange(n - 3)] = 1.0
        # matmul, not einsum, for the stacked 3 x 3 products (numpy's batched kernel).
        Gamma[:, dep, :] = -(G_v_inv @ J_e[:, :, ind])
        out["Gamma"] = Gamma
        out["J_b"] = J_B @ Gamma
    return out


def close_loop_batch(
    robot: DualArm, Q0: FloatArray, poses: FloatArray, *, tol: float = 1e-12, max_iter: int = 30
) -> FloatArray:
    """:meth:`DualArm.close_loop` of every row: the dependent joints that put E at ``poses``.

    Newton's method on all rows at once (the independent joints of ``Q0``
    held, its dependent entries the guess that selects each row's branch),
    each iteration one batched walk and one stacked 3 x 3 solve. A row that
    does not converge in ``max_iter`` full steps (a guess across a
    singularity) is closed by :meth:`DualArm.close_loop` itself, whose line
    search and errors then hold; a pose out of reach raises its
    :class:`~dualarm_alloc.exceptions.UnreachablePoseError` before any step.

    Parameters
    ----------
    robot : DualArm
        A planar robot.
    Q0 : (N, n) ndarray
        Independent joints and the dependent ones' guess [rad].
    poses : (N, 3) ndarray
        Task-hand poses ``(x_E, y_E, theta_e)`` [m, m, rad].

    Returns
    -------
    (N, n) ndarray
        The closed configurations, ``|fk_E(q) - pose|_inf <= tol`` in every row.
    """
    c = robot.chain
    Q = np.array(Q0, dtype=float)
    X = np.asarray(poses, dtype=float)
    if Q.ndim != 2 or Q.shape[1] != robot.n_joints or X.shape != (Q.shape[0], 3):
        raise InputError("Q0", f"expected (N, {robot.n_joints}) and poses (N, 3), got "
                         f"{Q.shape} and {X.shape}")  # fmt: skip
    d, lo, hi = reach_rows(c, Q, X)
    slack = 1e-12 * np.maximum(1.0, hi)
    out_of_reach = np.flatnonzero((d > hi + slack) | (d < lo - slack))
    if out_of_reach.size:  # its own error, with the distance and the interval
        robot.close_loop(Q[out_of_reach[0]], X[out_of_reach[0]])
    dep = list(c.dependent)
    todo = np.arange(Q.shape[0])
    for _ in range(max_iter):
        _, _, x_e, _, JeT, _ = walk(c, list(Q[todo].T), np.cos, np.sin)
        r = np.column_stack(np.broadcast_arrays(*x_e)) - X[todo]
        r[:, 2] = wrap_angle(r[:, 2])
        done = np.abs(r).max(axis=1) <= tol
        todo, r = todo[~done], r[~done]
        if not todo.size:
            return Q
        J = np.empty((todo.size, 3, 3))
        for i, j in enumerate(dep):
            for row in range(3):
                J[:, row, i] = np.broadcast_to(JeT[j][row], done.shape)[~done]
        try:
            Q[np.ix_(todo, dep)] -= np.linalg.solve(J, r[:, :, None])[:, :, 0]
        except np.linalg.LinAlgError:  # a singular row: each closed by the scalar Newton
            break
    for k in todo:
        Q[k] = robot.close_loop(Q0[k], X[k], tol=tol)
    return Q


def allocate_batch(
    robot: Robot,
    q: ArrayLike,
    f_e: ArrayLike,
    w_d: ArrayLike,
    method: str = "exact",
    *,
    limits: Limits | None = None,
    qd: ArrayLike | None = None,
    qdd: ArrayLike | None = None,
    water: ArrayLike | None = None,
    **options: Any,
) -> BatchResult:
    """Allocate for every row of a batch (a trajectory or a sweep).

    Parameters
    ----------
    robot : DualArm or SpatialDualArm
        The robot.
    q : (N, n) array_like
        Closed configurations [rad].
    f_e, w_d : (N, d) array_like
        Task wrenches at E and disturbances at B, ``d = robot.dim`` [N, N·m].
    method : {"exact", "paper", "none", "qp"}
        As :func:`allocate`; ``"paper"`` here is unweighted.
    limits : Limits, optional
        Torque limits of ``"qp"``.
    qd, qdd : (N, n) array_like, optional
        The robot in motion, row by row, as in :func:`allocate`: each row's
        inertial load (Pinocchio, row by row) joins its (S).
    water : (N, 2 or 3) or (2 or 3,) array_like, optional
        The water's velocity in world axes, per row or for every row [m/s].
    **options
        Further options of ``"qp"``, as :func:`allocate` takes them.

    Returns
    -------
    BatchResult
        ``route`` says how the batch was computed.

    Raises
    ------
    InputError
        For a malformed batch (the message names the first bad row), an
        unknown method or option.
    SingularConfigurationError
        At a singular row (``row`` names it).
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
    opts = dict(options)
    if limits is not None:
        opts["limits"] = limits
    req = request(robot, method, None, opts)
    motion = _motion(robot, Q, qd, qdd, water)
    if motion is None and robot.gravity is not None:  # its weight in the water, at rest too
        motion = (np.zeros_like(Q), np.zeros_like(Q), None)
    route = routes.batch_route(req)
    if route == "batch-rows":
        return _rows(req, Q, F, D, t0, motion)
    N, chunk = Q.shape[0], CHUNK_ROWS if robot.dim == 3 else Q.shape[0]
    loads = None if motion is None else _loads(robot, Q, motion)
    if loads is not None and not (np.any(loads[0]) or np.any(loads[1])):
        loads = None  # at rest: the static batch, to the bit
    if N <= chunk or loads is not None:
        parts = _vectorised(req, Q, F, D, loads)
        return BatchResult(*parts, method, perf_counter() - t0, route)
    tau = np.empty((N, robot.n_joints))
    w_e, s, w_O = np.empty_like(F), np.empty_like(F), np.empty_like(F)
    status = np.empty(N, dtype=_STATUS_DTYPE)
    for start in range(0, N, chunk):
        rows = slice(start, start + chunk)
        try:
            parts = _vectorised(req, Q[rows], F[rows], D[rows])
        except SingularConfigurationError as exc:  # the row in the whole batch
            raise SingularConfigurationError(
                exc.matrix, exc.condition, exc.limit, (exc.row or 0) + start
            ) from None
        for out, part in zip((tau, w_e, s, w_O, status), parts, strict=True):
            out[rows] = part
    return BatchResult(tau, w_e, s, w_O, status, method, perf_counter() - t0, route)


def _motion(
    robot: Robot, Q: FloatArray, qd: Any, qdd: Any, water: Any
) -> tuple[FloatArray, FloatArray, FloatArray | None] | None:
    """The batch's ``(qd, qdd, water)`` rows, checked, or ``None`` at rest."""
    if qd is None and qdd is None and water is None:
        return None
    if qd is None or qdd is None:
        missing = "qd" if qd is None else "qdd"
        raise InputError(missing, "the motion needs both qd and qdd (zeros for none)")
    n, N = robot.n_joints, Q.shape[0]
    V, A = _array("qd", qd, n), _array("qdd", qdd, n)
    for name, arr in (("qd", V), ("qdd", A)):
        if arr.shape[0] != N:
            raise InputError(name, f"has {arr.shape[0]} rows where q has {N}: batch sizes differ")
    W = None
    if water is not None:
        k = 2 if robot.dim == 3 else 3
        w = check.real_array("water", water)
        W = np.broadcast_to(check.vector("water", w, k), (N, k)) if w.ndim == 1 else (
            _array("water", w, k)
        )  # fmt: skip
    return V, A, W


def _loads(robot: Robot, Q: FloatArray, motion: Any) -> tuple[FloatArray, FloatArray]:
    """Every row's inertial load: ``(t_in (N, n), wrench_b (N, d))`` (Pinocchio, row by row)."""
    V, A, W = motion
    out = [robot.inertial_load(Q[k], V[k], A[k], None if W is None else W[k])
           for k in range(Q.shape[0])]  # fmt: skip
    return np.array([ld.tau for ld in out]), np.array([ld.wrench_b for ld in out])


def _vectorised(
    req: Request,
    Q: FloatArray,
    F: FloatArray,
    D: FloatArray,
    loads: tuple[FloatArray, FloatArray] | None = None,
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, Any]:
    """``(tau, w_e, s, w_O, status)`` of checked rows, every step one numpy operation.

    ``loads`` are the rows' inertial loads of a motion (:func:`_loads`).
    """
    robot, method = req.robot, req.method
    kin = batch_kinematics(robot, Q, nullspace=False)
    J_e, J_B = kin["J_e"], kin["J_B"]
    status = np.full(Q.shape[0], Status.OPTIMAL.value, dtype=_STATUS_DTYPE)
    T_in = None if loads is None else loads[0]
    if method == "qp":
        from ._fast.box33 import batch_33

        lo, hi = req.options.limits.bounds(robot.n_joints)  # type: ignore[union-attr]
        if T_in is None:
            tau, w_e, s, level = batch_33(J_e, J_B, F, D, lo, hi)
        else:  # the least squares on tau - t_in: the boxes move by -t_in, row by row
            y, w_e, s, level = batch_33(J_e, J_B, F, D, lo - T_in, hi - T_in)
            tau = np.clip(y + T_in, lo, hi)
        status[:] = np.array([st.value for st in STATUSES], dtype=_STATUS_DTYPE)[level]
    else:
        # The closed forms on the rows of (S), every entry an (N,) column.
        n, d = robot.n_joints, robot.dim
        rows_e = [[J_e[:, k, i] for k in range(d)] for i in range(n)]
        Fc, Dc = np.ascontiguousarray(F.T), np.ascontiguousarray(D.T)
        cols_in = None if T_in is None else list(np.ascontiguousarray(T_in.T))
        if method == "none":
            cols = task_torque(rows_e, Fc, cols_in)
        else:
            rows_b = [[J_B[:, k, i] for k in range(d)] for i in range(n)]
            if method == "exact":
                cols = exact_torque(rows_e, rows_b, Fc, Dc, cols_in)
            else:
                cols = paper_torque(rows_e, rows_b, Fc, Dc, None, cols_in)
        tau = np.column_stack(cols)
        w_e, s = _audit_batch(robot, kin, tau if T_in is None else tau - T_in, D)
    at_b = D if loads is None else D - loads[1]  # the clamp carries the momentum rate too
    w_O = clamp_wrench(kin["p_b"], kin["p_e"], w_e, s, at_b)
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


def audit_batch(
    robot: Robot,
    q: ArrayLike,
    tau: ArrayLike,
    w_d: ArrayLike,
    loads: tuple[ArrayLike, ArrayLike] | None = None,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The audit of every row of a batch: ``(w_e, s, w_O)``, each ``(N, d)``.

    :func:`~dualarm_alloc.audit` of the torques ``tau`` (N, n) with the
    disturbances ``w_d`` (N, d) at the configurations ``q`` (N, n); planar
    robots vectorised over the batch, spatial ones row by row. ``loads``, the
    rows' inertial loads of a motion as ``(t_in (N, n), wrench_b (N, d))``,
    make it the dynamic audit (``s``: what the vehicle still needs to follow
    the motion).

    Raises
    ------
    InputError
        For a malformed batch.
    SingularConfigurationError
        At a singular row (``row`` names it).
    """
    n = as_robot(robot).n_joints
    Q, T, D = _array("q", q, n), _array("tau", tau, n), _array("w_d", w_d, robot.dim)
    if Q.shape[0] == 0:
        empty = np.empty((0, robot.dim))
        return empty, empty, empty
    kin = batch_kinematics(robot, Q, nullspace=False)
    at_b = D
    if loads is not None:
        T = T - _array("t_in", loads[0], n)
        at_b = D - _array("wrench_b", loads[1], robot.dim)
        if T.shape != Q.shape or at_b.shape != D.shape:
            raise InputError("loads", "needs one row per configuration")
    w_e, s = _audit_batch(robot, kin, T, D)
    return w_e, s, clamp_wrench(kin["p_b"], kin["p_e"], w_e, s, at_b)


def _audit_batch(
    robot: Robot, kin: dict[str, FloatArray], tau: FloatArray, D: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """``(w_e, s)`` of every row: the block-triangular audit where each arm has ``d`` joints."""
    J_e, J_B = kin["J_e"], kin["J_B"]
    rhs = tau + np.einsum("nij,ni->nj", J_B, D)
    if "kins" in kin:  # spatial: the scalar audit, row by row (the same numerics)
        rows = [audit(robot, k, t, d) for k, t, d in zip(kin["kins"], tau, D, strict=True)]
        return np.array([a.w_e for a in rows]), np.array([a.s for a in rows])
    if robot.n_task == 3 and robot.n_clamp == 3:
        name = "[J_e^T, -J_B^T]"
        w_e = solve3_batch(
            np.transpose(J_e[:, :, :3], (0, 2, 1)), rhs[:, :3], name, AUDIT_CONDITION_LIMIT
        )
        r2 = np.einsum("nij,ni->nj", J_e[:, :, 3:], w_e) - rhs[:, 3:]
        s = solve3_batch(np.transpose(J_B[:, :, 3:], (0, 2, 1)), r2, name, AUDIT_CONDITION_LIMIT)
        return w_e, s
    x, _ = solve_audit(statics_matrix(J_e, J_B), rhs)
    d = D.shape[1]
    return x[:, :d], x[:, d:]


def _rows(
    req: Request, Q: FloatArray, F: FloatArray, D: FloatArray, t0: float, motion: Any = None
) -> BatchResult:
    """One :func:`~dualarm_alloc.allocators.routes.solve` per row (``motion``: its rows)."""
    robot = req.robot
    N = Q.shape[0]
    tau = np.empty((N, robot.n_joints))
    d = robot.dim
    w_e, s, w_O = np.empty((N, d)), np.empty((N, d)), np.empty((N, d))
    status = np.empty(N, dtype=_STATUS_DTYPE)
    for k in range(N):
        mk = None if motion is None else (
            motion[0][k], motion[1][k], None if motion[2] is None else motion[2][k]
        )  # fmt: skip
        r = routes.solve(routes.AllocationProblem(req, Q[k], F[k], D[k], None, mk))
        tau[k], w_e[k], w_O[k] = r.tau, r.audit.w_e, r.audit.w_O
        s[k] = r.residuals.compensation
        status[k] = r.status.value
    return BatchResult(tau, w_e, s, w_O, status, req.method, perf_counter() - t0, "batch-rows")
