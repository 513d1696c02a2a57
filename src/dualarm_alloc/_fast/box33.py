r"""The paper's 3 + 3 robot under the default problem: two exact box least squares.

The route ``planar-3+3-box`` (:mod:`dualarm_alloc.allocators.routes`) comes
here for a planar robot of three task and three clamp joints whose only option
is a torque box: (S) is block triangular there, so the strict problem splits
into one strictly convex least squares over the task-arm torques (the task
level) and one over the clamp-arm torques (the compensation level), each
solved exactly by :func:`.boxls.box3_ls`. Plain floats throughout: at this size
numpy's call overhead is larger than the arithmetic. From ``q`` the chain is
walked on floats and the :class:`~dualarm_alloc.kinematics.PlanarKinematics` is
made only if a part of the result needs it.

:func:`step_33` is the entry point of one allocation; :func:`batch_33` the
same two levels for a batch (the batch route ``batch-planar-3+3-box`` of
:func:`dualarm_alloc.allocate_batch`), by :func:`.boxls.box3_ls_batch`.
"""

from __future__ import annotations

import math
import weakref
from time import perf_counter
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from .. import _validate as check
from .._validate import FloatArray
from ..kinematics import Chain, PlanarKinematics, gv_condition, pack_walk, walk
from ..result import (
    STATUSES,
    AllocationResult,
    Audit,
    LevelResidual,
    Residuals,
    Status,
    batch_status,
    level_status,
)
from ..robot import AUDIT_CONDITION_LIMIT, G_V_CONDITION_LIMIT
from .boxls import box3_ls, box3_ls_batch
from .small import ata3, inv3_batch, inv3_floats, mv3
from .small import readonly as _ro

if TYPE_CHECKING:
    from ..limits import Limits

__all__ = ["BOXLS_CONDITION_LIMIT", "batch_33", "step_33"]

#: The box least squares work on torques, where the Hessian's condition is the
#: square of the statics blocks'; beyond this block condition the route hands
#: the problem on (variables w_e, s_r; condition 1). Measured against the
#: cvxpy + Clarabel cascade (benchmark sets): level residuals agree to 1e-12 up
#: to a block condition of 3e5, to 3e-9 at 2.5e6, and fail at 6e6.
BOXLS_CONDITION_LIMIT = 1e5


def _active_names(tau: list[float], lo: list[float], hi: list[float]) -> tuple[str, ...]:
    out = [f"tau[{i}]:upper" for i, (v, b) in enumerate(zip(tau, hi, strict=True)) if v >= b]
    out += [f"tau[{i}]:lower" for i, (v, b) in enumerate(zip(tau, lo, strict=True)) if v <= b]
    return tuple(out)


def step_33(
    chain: Chain,
    q: ArrayLike | None,
    kin: PlanarKinematics | None,
    f_e: ArrayLike,
    w_d: ArrayLike,
    limits: Limits,
    tau_prev: ArrayLike | None,
    route: str,
    load: Any = None,
) -> AllocationResult | tuple[str, PlanarKinematics]:
    r"""The strict default problem of a 3 + 3 robot without thrusters, exactly.

    :math:`w_e = J_{e,t}^{-T} \tau_t` depends on the task-arm torques only, and
    with :math:`w_e` fixed :math:`s = J_{B,c}^{-T}(J_{e,c}^T w_e - \tau_c) - w_d`
    on the clamping-arm torques only. Each level is a strictly convex least
    squares in a box of three torques,

    .. math::

        \min_{\tau_t \in [l_t, u_t]} |J_{e,t}^{-T} \tau_t - f_e|^2, \qquad
        \min_{\tau_c \in [l_c, u_c]} |J_{B,c}^{-T}(J_{e,c}^T w_e - \tau_c) - w_d|^2,

    with a unique minimiser, so the effort level has nothing left to choose.
    A level whose unconstrained optimum is inside its box costs two
    matrix-vector products. A motion's inertial torque :math:`\tau_\text{in}`
    (``load``) moves each box by :math:`-\tau_\text{in}`: the same two least
    squares on :math:`\tau - \tau_\text{in}`.

    Parameters
    ----------
    chain : Chain
        The robot's chain (three task and three clamp joints).
    q : (6,) array_like or None
        Configuration [rad]; ``None`` where ``kin`` is given.
    kin : PlanarKinematics or None
        The configuration's kinematics, if the caller has them.
    f_e, w_d : (3,) array_like
        Task wrench at E and disturbance at B [N, N, N·m].
    limits : Limits
        The torque box (and rate bound).
    tau_prev : (6,) array_like, optional
        Previous torque, for the rate bound [N·m].
    route : str
        The result's ``route``.
    load : InertialLoad, optional
        The inertial load of a motion (``None`` at rest).

    Returns
    -------
    AllocationResult or (str, PlanarKinematics)
        The result; or, where the statics blocks are too ill-conditioned for
        box least squares on torques (:data:`BOXLS_CONDITION_LIMIT`), why, and
        the kinematics, for the next route.

    Raises
    ------
    InputError
        For a malformed ``q``, ``f_e``, ``w_d`` or ``tau_prev``.
    SingularConfigurationError
        If ``G_v`` or a statics block is singular.
    """
    if kin is not None:
        f = check.floats("f_e", f_e, 3)
        d = check.floats("w_d", w_d, 3)
        JeT, JBT, x_e, x_b, blocks = _floats_of(kin)
        made: PlanarKinematics | _Lazy = kin
    else:
        lists = check.step_floats(q, f_e, w_d, 6)
        if lists is None:  # one by one, for the error that names the field
            lists = (
                check.floats("q", q, 6),
                check.floats("f_e", f_e, 3),
                check.floats("w_d", w_d, 3),
            )
        ql, f, d = lists
        w = walk(chain, ql, math.cos, math.sin)
        check.well_conditioned(gv_condition(chain, w[4]), "G_v", G_V_CONDITION_LIMIT)
        _, _, x_e, x_b, JeT, JBT = w
        made = _Lazy(ql, chain, w)
        blocks = _blocks(JeT, JBT)
    JeT_t, JeT_c, JBT_c = JeT[:3], JeT[3:], JBT[3:]
    At, Bt, cond = blocks
    check.well_conditioned(cond, "[J_e^T, -J_B^T]", AUDIT_CONDITION_LIMIT)
    if cond > BOXLS_CONDITION_LIMIT:
        why = f"statics block condition {cond:.3g} > {BOXLS_CONDITION_LIMIT:g}"
        return why, made if isinstance(made, PlanarKinematics) else made()
    assert At is not None and Bt is not None  # for mypy: the conditions were checked
    t_start = perf_counter()
    if tau_prev is None:
        lo, hi = limits._lists(6)
    else:
        lo_a, hi_a = limits.bounds(6, check.vector("tau_prev", tau_prev, 6))
        lo, hi = lo_a.tolist(), hi_a.tolist()
    lo_box, hi_box = lo, hi
    t_in = None if load is None else load.tau.tolist()
    if t_in is not None:  # the two least squares on tau - t_in: their boxes move by -t_in
        lo = [lo[i] - t_in[i] for i in range(6)]
        hi = [hi[i] - t_in[i] for i in range(6)]
    lo_t, hi_t, lo_c, hi_c = lo[:3], hi[:3], lo[3:], hi[3:]
    # The two levels, each a box least squares in three torques.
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
        tau_t = box3_ls(ata3(At), (t0, t1, t2), lo_t, hi_t)
        w_e = mv3(At, tau_t)
        solved = True
    JeTw = mv3(JeT_c, w_e)
    b = mv3(JBT_c, d)
    tau_c = [JeTw[0] - b[0], JeTw[1] - b[1], JeTw[2] - b[2]]
    if (
        lo_c[0] <= tau_c[0] <= hi_c[0]
        and lo_c[1] <= tau_c[1] <= hi_c[1]
        and lo_c[2] <= tau_c[2] <= hi_c[2]
    ):
        s = [0.0, 0.0, 0.0]
    else:
        tau_c = box3_ls(ata3(Bt), tau_c, lo_c, hi_c)
        z = mv3(Bt, [JeTw[0] - tau_c[0], JeTw[1] - tau_c[1], JeTw[2] - tau_c[2]])
        s = [z[0] - d[0], z[1] - d[1], z[2] - d[2]]
        solved = True
    tau = tau_t + tau_c
    active = _active_names(tau, lo, hi) if solved else ()
    if t_in is not None:  # back to the torque, onto its box (rounding of the shift)
        tau = [min(max(tau[i] + t_in[i], lo_box[i]), hi_box[i]) for i in range(6)]
    elapsed = perf_counter() - t_start
    task = [w_e[0] - f[0], w_e[1] - f[1], w_e[2] - f[2]]
    status = STATUSES[level_status(task, s, f, d)] if solved else Status.OPTIMAL
    return AllocationResult._deferred(
        _ro(tau),
        _part,
        (made, x_e, x_b, f, d, tau, w_e, s, task, active, load),
        "qp",
        status,
        elapsed,
        "boxls" if solved else None,
        route=route,
    )


def _blocks(JeT: Any, JBT: Any) -> tuple[Any, Any, float]:
    """The inverses of (S)'s diagonal blocks and the larger of their conditions.

    :math:`J_{e,t}^{-T}` and :math:`J_{B,c}^{-T}`, on floats.
    """
    At, c_a = inv3_floats(JeT[:3])
    Bt, c_b = inv3_floats(JBT[3:])
    return At, Bt, max(c_a, c_b)


#: The float form of prepared kinematics, computed once per Kinematics object (a
#: controller that passes the same prepared kinematics pays for it once).
_FLOATS: weakref.WeakKeyDictionary[PlanarKinematics, tuple[Any, ...]] = weakref.WeakKeyDictionary()


def _floats_of(kin: PlanarKinematics) -> tuple[Any, ...]:
    """``(J_e^T rows, J_B^T rows, x_e, x_b, blocks)`` of ``kin`` as floats, kept while it lives."""
    out = _FLOATS.get(kin)
    if out is None:
        JeT, JBT = kin._JeT.tolist(), kin._JBT.tolist()
        out = _FLOATS[kin] = (JeT, JBT, kin.x_e.tolist(), kin.x_b.tolist(), _blocks(JeT, JBT))
    return out


class _Lazy:
    """The :class:`PlanarKinematics` of a float walk, made when first asked for."""

    __slots__ = ("chain", "kin", "q", "walk")

    def __init__(self, q: list[float], chain: Chain, walk: Any) -> None:
        self.q, self.chain, self.walk = q, chain, walk
        self.kin: PlanarKinematics | None = None

    def __call__(self) -> PlanarKinematics:
        if self.kin is None:
            self.kin = PlanarKinematics(self.q, self.chain, pack_walk(self.walk))
        return self.kin


def _part(raw: tuple[Any, ...], name: str) -> Any:
    """One part of a 3 + 3 result, built when the caller first reads it."""
    from ..statics import clamp_wrench

    kin, x_e, x_b, f, d, tau, w_e, s, task, active, load = raw
    if name == "s_r":
        return _ro(s)
    if name == "audit":
        at_b = _ro(d) if load is None else _ro(d) - load.wrench_b  # the momentum rate too
        w_O = clamp_wrench(np.array(x_b[:2]), np.array(x_e[:2]), _ro(w_e), _ro(s), at_b)
        return Audit(w_e, s, w_O)
    if name == "residuals":
        static = tau if load is None else _ro(tau) - load.tau  # the paper's bookkeeping's torque
        return Residuals(task, s, kin, static, f, d)
    if name == "levels":
        return (
            LevelResidual("task", task),
            LevelResidual("compensation", s),
            LevelResidual("effort", tau),
        )
    if name == "active":
        return active
    raise KeyError(name)  # pragma: no cover - the names are fixed by AllocationResult


def _mv(M: FloatArray, v: FloatArray) -> FloatArray:
    out: FloatArray = np.einsum("nij,nj->ni", M, v)
    return out


def _entries(M: FloatArray) -> list[list[FloatArray]]:
    """A batch of 3 x 3 matrices (N, 3, 3) as nested (N,) columns, for the float formulas."""
    return [[M[:, i, j] for j in range(3)] for i in range(3)]


def batch_33(
    J_e: FloatArray,
    J_B: FloatArray,
    F: FloatArray,
    D: FloatArray,
    lo: FloatArray,
    hi: FloatArray,
) -> tuple[FloatArray, FloatArray, FloatArray, Any]:
    """:func:`step_33`'s two levels for every row of a batch: ``(tau, w_e, s, level)``.

    ``J_e``, ``J_B`` (N, 3, 6), ``F``, ``D`` (N, 3), the torque box ``lo``,
    ``hi`` (6,); ``level`` indexes :data:`~dualarm_alloc.result.STATUSES`.
    Unlike one allocation, every row is solved on torques whatever its block
    condition (within :data:`~dualarm_alloc.robot.AUDIT_CONDITION_LIMIT`).

    Raises
    ------
    SingularConfigurationError
        If a statics block is singular in a row (``row`` names the first).
    """
    name = "[J_e^T, -J_B^T]"
    JeT_t = np.transpose(J_e[:, :, :3], (0, 2, 1))
    JeT_c = np.transpose(J_e[:, :, 3:], (0, 2, 1))
    JBT_c = np.transpose(J_B[:, :, 3:], (0, 2, 1))
    At = inv3_batch(JeT_t, name, AUDIT_CONDITION_LIMIT)
    Bt = inv3_batch(JBT_c, name, AUDIT_CONDITION_LIMIT)
    N = F.shape[0]
    LO, HI = np.broadcast_to(lo, (N, 6)), np.broadcast_to(hi, (N, 6))
    # The task level: min |J_{e,t}^{-T} tau_t - f_e| over the task arm's box.
    x_t = _mv(JeT_t, F)
    bind_t = ~np.all((x_t >= LO[:, :3]) & (x_t <= HI[:, :3]), axis=1)
    tau_t = box3_ls_batch(ata3(_entries(At)), list(x_t.T), LO[:, :3], HI[:, :3])  # type: ignore[arg-type]
    w_e = np.where(bind_t[:, None], _mv(At, tau_t), F)
    # The compensation level: min |J_{B,c}^{-T}(J_{e,c}^T w_e - tau_c) - w_d| over the clamp arm's.
    JeTw = _mv(JeT_c, w_e)
    x_c = JeTw - _mv(JBT_c, D)
    bind_c = ~np.all((x_c >= LO[:, 3:]) & (x_c <= HI[:, 3:]), axis=1)
    tau_c = box3_ls_batch(ata3(_entries(Bt)), list(x_c.T), LO[:, 3:], HI[:, 3:])  # type: ignore[arg-type]
    s = np.where(bind_c[:, None], _mv(Bt, JeTw - tau_c) - D, 0.0)
    tau = np.column_stack((tau_t, tau_c))
    return tau, w_e, s, batch_status(w_e - F, s, F, D)
