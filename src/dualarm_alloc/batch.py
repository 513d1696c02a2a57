r"""Whole trajectories or sweeps at once: :func:`allocate_batch`.

For the common case (any robot for the closed forms; the 3 + 3 robot without
thrusters for the QP) everything is vectorised over the batch: batched
kinematics, batched 3 x 3 inverses, and the QP's two box least squares solved
by enumerating the :math:`3^3` active sets of each (free, at lower, at upper)
and keeping, per configuration, the one that satisfies the KKT conditions;
a strictly convex problem has exactly one such point. Other QP options fall
back to one :func:`allocate` call per configuration.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from time import perf_counter
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from ._validate import FloatArray
from .exceptions import InputError, SingularConfigurationError
from .kinematics import AUDIT_CONDITION_LIMIT, G_V_CONDITION_LIMIT
from .limits import Limits
from .result import Status

if TYPE_CHECKING:
    from .model import DualArm

__all__ = ["BatchResult", "allocate_batch", "batch_kinematics"]

_STATUS_CODES = (Status.OPTIMAL, Status.TASK_DEGRADED, Status.COMPENSATION_PARTIAL)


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
        :class:`Status` values.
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
    arr = np.array(value, dtype=float)
    if arr.ndim != 2 or arr.shape[1] != cols:
        raise InputError(field, f"expected shape (N, {cols}), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InputError(field, "contains NaN or inf")
    return arr


def batch_kinematics(robot: DualArm, Q: FloatArray) -> dict[str, FloatArray]:
    """Kinematics of every row of ``Q`` (N, n).

    Returns ``x_e``, ``x_b`` (N, 3), ``J_e``, ``J_B`` (N, 3, n), ``Gamma``
    (N, n, n-3) and ``J_b`` (N, 3, n-3), as the scalar :class:`Kinematics`.

    Raises
    ------
    SingularConfigurationError
        If ``G_v`` is singular in any row (the message gives the first).
    """
    order, sign, lengths = robot._layout
    N, n = Q.shape
    nc = robot.n_clamp
    phi = np.cumsum(Q[:, order] * sign, axis=1)
    steps = lengths * np.stack((np.cos(phi), np.sin(phi)), axis=-1).transpose(2, 0, 1)
    pts = np.empty((2, N, n + 1))
    pts[0, :, 0], pts[1, :, 0] = 0.0, robot.clamp_hand
    pts[:, :, 1:] = pts[:, :, :1] + np.cumsum(steps, axis=2)
    e = pts[:, :, n]
    b = pts[:, :, nc - 1] + robot.b_fraction * robot.platform * np.stack(
        (np.cos(phi[:, nc - 1]), np.sin(phi[:, nc - 1]))
    )
    J_e = np.empty((N, 3, n))
    de = e[:, :, None] - pts[:, :, :n]
    J_e[:, 0, order] = -de[1] * sign
    J_e[:, 1, order] = de[0] * sign
    J_e[:, 2, order] = sign
    J_B = np.zeros((N, 3, n))
    db = b[:, :, None] - pts[:, :, :nc]
    J_B[:, 0, order[:nc]] = -db[1] * sign[:nc]
    J_B[:, 1, order[:nc]] = db[0] * sign[:nc]
    J_B[:, 2, order[:nc]] = sign[:nc]
    dep, ind = (list(t) for t in robot._indices)
    G_v = J_e[:, :, dep]
    G_v_inv = _inv(G_v, "G_v", G_V_CONDITION_LIMIT)
    Gamma = np.zeros((N, n, n - 3))
    Gamma[:, ind, np.arange(n - 3)] = 1.0
    Gamma[:, dep, :] = -(G_v_inv @ J_e[:, :, ind])
    x_e = np.column_stack((e[0], e[1], phi[:, -1] + np.pi))
    x_b = np.column_stack((b[0], b[1], phi[:, nc - 1]))
    return {"x_e": x_e, "x_b": x_b, "J_e": J_e, "J_B": J_B, "Gamma": Gamma, "J_b": J_B @ Gamma}


def _inv(M: FloatArray, name: str, limit: float) -> FloatArray:
    """Batched inverse with the Frobenius condition test of the scalar path."""
    with np.errstate(all="ignore"):
        inv = np.linalg.inv(M) if np.all(np.linalg.det(M) != 0) else None
    if inv is None:
        bad = int(np.flatnonzero(np.linalg.det(M) == 0)[0])
        raise SingularConfigurationError(f"{name} (row {bad})", float("inf"), limit)
    cond = np.linalg.norm(M, axis=(1, 2)) * np.linalg.norm(inv, axis=(1, 2))
    if not np.all(np.isfinite(cond)) or np.max(cond) > limit:
        bad = int(np.argmax(np.where(np.isfinite(cond), cond, np.inf)))
        raise SingularConfigurationError(f"{name} (row {bad})", float(cond[bad]), limit)
    out: FloatArray = np.asarray(inv, dtype=np.float64)
    return out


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
        from .hierarchy.boxls import box3

        for j in np.flatnonzero(~done):
            best[j] = box3(H[j].tolist(), c[j].tolist(), lw[j].tolist(), up[j].tolist())
    x[idx] = np.clip(best, lw, up)
    return x, bind


def allocate_batch(
    robot: DualArm,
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
    f_e, w_d : (N, 3) array_like
        Task wrenches at E and disturbances at B [N, N, N·m].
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
    Q = _array("q", q, robot.n_joints)
    F = _array("f_e", f_e, 3)
    D = _array("w_d", w_d, 3)
    if not Q.shape[0] == F.shape[0] == D.shape[0]:
        raise InputError("q", f"batch sizes differ: {Q.shape[0]}, {F.shape[0]}, {D.shape[0]}")
    if method not in ("exact", "paper", "none", "qp"):
        raise InputError("method", f"expected exact, paper, none or qp, got {method!r}")
    vector = robot.n_task == 3 and robot.n_clamp == 3
    if method == "qp" and (options or limits is None or not vector):
        return _loop(robot, Q, F, D, method, limits, options, t0)
    if options:
        raise InputError("options", f"method {method!r} takes no options, got {sorted(options)}")
    kin = batch_kinematics(robot, Q)
    J_e, J_B = kin["J_e"], kin["J_B"]
    JeT_f = np.einsum("nij,ni->nj", J_e, F)
    status = np.full(Q.shape[0], Status.OPTIMAL.value, dtype=object)
    if method == "none":
        tau = JeT_f
    elif method == "exact":
        tau = JeT_f - np.einsum("nij,ni->nj", J_B, D)
    elif method == "paper":
        Gamma, J_b = kin["Gamma"], kin["J_b"]
        rhs = -np.einsum("nij,ni->nj", J_b, D)
        GtG = np.einsum("nki,nkj->nij", Gamma, Gamma)
        tau_b = _mv(Gamma, np.linalg.solve(GtG, rhs[..., None])[..., 0])
        JJt = np.einsum("nik,njk->nij", J_e, J_e)
        z = np.linalg.solve(JJt, _mv(J_e, tau_b)[..., None])[..., 0]
        tau = JeT_f + tau_b - np.einsum("nij,ni->nj", J_e, z)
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
    return BatchResult(tau, w_e, s, w_O, status, method, perf_counter() - t0)


def _audit_batch(
    robot: DualArm, kin: dict[str, FloatArray], tau: FloatArray, D: FloatArray
) -> tuple[FloatArray, FloatArray]:
    J_e, J_B = kin["J_e"], kin["J_B"]
    rhs = tau + np.einsum("nij,ni->nj", J_B, D)
    if robot.n_task == 3 and robot.n_clamp == 3:
        w_e = np.linalg.solve(np.transpose(J_e[:, :, :3], (0, 2, 1)), rhs[:, :3, None])[..., 0]
        r2 = np.einsum("nij,ni->nj", J_e[:, :, 3:], w_e) - rhs[:, 3:]
        s = np.linalg.solve(np.transpose(J_B[:, :, 3:], (0, 2, 1)), r2[..., None])[..., 0]
        return w_e, s
    M = np.concatenate((np.transpose(J_e, (0, 2, 1)), -np.transpose(J_B, (0, 2, 1))), axis=2)
    x = np.linalg.lstsq(M[0], rhs[0], rcond=None)[0][None] if M.shape[0] == 1 else None
    if x is None:
        MtM = np.einsum("nki,nkj->nij", M, M)
        x = np.linalg.solve(MtM, np.einsum("nki,nk->ni", M, rhs)[..., None])[..., 0]
    return x[:, :3], x[:, 3:]


def _clamp_batch(
    kin: dict[str, FloatArray], w_e: FloatArray, s: FloatArray, D: FloatArray
) -> FloatArray:
    f = D + s
    b, e = kin["x_b"], kin["x_e"]
    m = (f[:, 2] + b[:, 0] * f[:, 1] - b[:, 1] * f[:, 0]) - (
        w_e[:, 2] + e[:, 0] * w_e[:, 1] - e[:, 1] * w_e[:, 0]
    )
    return np.column_stack((f[:, 0] - w_e[:, 0], f[:, 1] - w_e[:, 1], m))


def _loop(
    robot: DualArm,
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
    w_e, s, w_O = np.empty((N, 3)), np.empty((N, 3)), np.empty((N, 3))
    status = np.empty(N, dtype=object)
    for k in range(N):
        r = allocate(robot, Q[k], F[k], D[k], method=method, limits=limits, **options)
        tau[k], w_e[k], w_O[k] = r.tau, r.audit.w_e, r.audit.w_O
        s[k] = r.residuals.compensation
        status[k] = r.status.value
    return BatchResult(tau, w_e, s, w_O, status, method, perf_counter() - t0)
