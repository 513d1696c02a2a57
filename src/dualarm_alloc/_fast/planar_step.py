r"""A planar robot's control step from ``q`` in one compiled call.

For a :class:`~dualarm_alloc.DualArm` of any joint count, given the joint
angles, :func:`step_kernel` walks the chain
(:func:`~dualarm_alloc.kinematics.walk_steps`, the one walk of the planar model,
compiled as it is written), checks the conditions the step needs (``G_v``'s
and the audit's, as :mod:`.conditions` computes them) and solves the
default-order loop-statics problem (:func:`.loop_statics.solve_loop`) without
returning to Python in between; :func:`walk_kernel` is the walk and the checks
alone, for the closed forms. :func:`planar_step` is the one entry point: it
hands the walk back as a :class:`~dualarm_alloc.kinematics.PlanarKinematics`,
whose other arrays are made only when read, and raises the typed errors of
the conditions.

The routes ``planar-step-compiled`` (the QP with the options the compiled loop
solve takes: thrusters, any torque box and rate bound, an effort weight) and
``closed-form`` (the kinematics of ``none``, ``paper`` and ``exact`` from
``q``) come here (:mod:`dualarm_alloc.allocators.routes`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .._validate import BAD_INPUT, FloatArray, in_range, vector, well_conditioned
from ..exceptions import InputError, SingularConfigurationError
from ..kinematics import Chain, PlanarKinematics, walk_steps
from ..robot import AUDIT_CONDITION_LIMIT, G_V_CONDITION_LIMIT
from .codes import NO_MOTION, QP
from .jit import jit, jitable
from .loop_statics import closed_torque, solve_loop
from .small import adjugate3, cond3
from .svd import statics_condition

__all__ = ["pack", "planar_step", "step_kernel", "step_packed", "walk_kernel"]

#: The loop solve's arguments after ``f_e`` and ``w_d``: the torque box,
#: ``(B_u, u_min, u_max, L_C^T)``, ``L_W^T`` and the iteration limit.
LoopArgs = tuple[
    tuple[FloatArray, FloatArray],
    tuple[FloatArray, FloatArray, FloatArray, FloatArray],
    FloatArray,
    int,
]

#: Status of :func:`step_kernel` where ``G_v`` or the audit is singular (the
#: solve is skipped); 0-3 are the kernels' own, and :data:`~dualarm_alloc._validate.BAD_INPUT`
#: for a non-finite or too large input.
SINGULAR = -1
#: :func:`step_kernel`'s ``method`` that walks the chain and checks it, and no more.
WALK = -1

jitable(adjugate3)
_in_range = jitable(in_range)
_walk = jitable(walk_steps)
_cond3 = jitable(cond3)


@jit
def _rows_cond(M: Any, i: int, j: int, k: int) -> float:
    """:func:`~dualarm_alloc._small.cond3` of rows ``i``, ``j``, ``k`` of ``M`` (n x 3)."""
    return _cond3(
        (
            (M[i, 0], M[i, 1], M[i, 2]),
            (M[j, 0], M[j, 1], M[j, 2]),
            (M[k, 0], M[k, 1], M[k, 2]),
        )
    )


@jit
def walk_kernel(
    order: Any,
    lengths: Any,
    n_clamp: int,
    clamp_hand: float,
    b_offset: float,
    dependent: Any,
    q: Any,
    gv_limit: float,
) -> Any:
    """``(status, walk, gv_cond, audit_cond)``: the chain walked at ``q``, and its conditions.

    ``walk`` is :func:`~dualarm_alloc.kinematics.pack_walk`'s flat array.
    ``status`` is 0, or :data:`SINGULAR` where ``G_v``'s condition exceeds
    ``gv_limit`` or the audit's :data:`~dualarm_alloc.robot.AUDIT_CONDITION_LIMIT`.
    """
    n = q.shape[0]
    xs, ys, xe, xb, rows_e, rows_b = _walk(
        order, lengths, n_clamp, clamp_hand, b_offset, q, math.cos, math.sin
    )
    walk = np.empty(8 * n + 6)
    JeT = walk[: 3 * n].reshape((n, 3))
    JBT = walk[3 * n : 6 * n].reshape((n, 3))
    for k in range(n):
        walk[6 * n + k] = xs[k]
        walk[7 * n + k] = ys[k]
        JeT[k, 0], JeT[k, 1], JeT[k, 2] = rows_e[k]
        JBT[k, 0], JBT[k, 1], JBT[k, 2] = rows_b[k]
    for r in range(3):
        walk[8 * n + r] = xe[r]
        walk[8 * n + 3 + r] = xb[r]
    # cond3 is a transpose's too: G_v's from J_e^T's dependent rows.
    gv_cond = _rows_cond(JeT, dependent[0], dependent[1], dependent[2])
    audit_cond = np.inf
    if gv_cond <= gv_limit:
        if n == 6 and n_clamp == 3:  # block triangular: the two 3 x 3 diagonal blocks
            audit_cond = max(_rows_cond(JeT, 0, 1, 2), _rows_cond(JBT, 3, 4, 5))
        else:
            audit_cond = statics_condition(JeT, JBT)
    ok = gv_cond <= gv_limit and audit_cond <= AUDIT_CONDITION_LIMIT
    return 0 if ok else SINGULAR, walk, gv_cond, audit_cond


@jit
def step_kernel(
    ipar: Any, fpar: Any, q: Any, f_e: Any, w_d: Any, method: int, checked: bool, t_in: Any
) -> Any:
    """The whole step in one array: ``[status, bound, level, gv_cond, audit_cond, tau, x, walk]``.

    ``ipar`` and ``fpar`` are :func:`pack`'s: the chain and the loop solve's
    arguments in two arrays (a compiled call's cost grows with its arguments).
    ``status`` is :data:`~dualarm_alloc._validate.BAD_INPUT` (nothing
    computed) unless ``checked`` or every entry of ``q``, ``f_e`` and ``w_d`` is in range
    (:func:`~dualarm_alloc._validate.in_range`); :data:`SINGULAR` as
    :func:`walk_kernel`'s (``tau`` and ``x`` are then zeros). Otherwise
    ``method`` (:data:`~.loop_statics.QP`, :data:`WALK` and the closed forms'
    codes of :mod:`.loop_statics`) says what: the loop solve
    (:func:`~.loop_statics.solve_loop`'s status, ``x``, ``tau``, ``level``),
    the walk alone, or a closed form's torque
    (:func:`~.loop_statics.closed_torque`, with the paper's metric ``A`` in
    the effort weight's place). ``t_in`` is the inertial torque of a motion
    (empty at rest), added to (S).
    """
    n = q.shape[0]
    nc, m, max_iter = ipar[0], ipar[1], ipar[2]
    order, dependent = ipar[3 : 3 + n], ipar[3 + n : 6 + n]
    d = 3
    out = np.zeros(5 + n + 2 * d + m + 8 * n + 6)
    if not (checked or (_in_range(q) and _in_range(f_e) and _in_range(w_d))):
        out[0] = BAD_INPUT
        return out
    clamp_hand, b_offset, gv_limit = fpar[0], fpar[1], fpar[2]
    o = 3
    lengths = fpar[o : o + n]
    o += n
    tau_lo, tau_hi = fpar[o : o + n], fpar[o + n : o + 2 * n]
    o += 2 * n
    Bu = fpar[o : o + d * m].reshape((d, m))
    o += d * m
    u_lo, u_hi = fpar[o : o + m], fpar[o + m : o + 2 * m]
    o += 2 * m
    LwT = fpar[o : o + n * n].reshape((n, n))
    o += n * n
    LcT = fpar[o : o + m * m].reshape((m, m))
    status, walk, gv_cond, audit_cond = walk_kernel(
        order, lengths, nc, clamp_hand, b_offset, dependent, q, gv_limit
    )
    out[3], out[4] = gv_cond, audit_cond
    out[5 + n + 2 * d + m :] = walk
    if status != 0 or method == WALK:
        out[0] = status
        return out
    JeT = walk[: 3 * n].reshape((n, 3))
    JBT = walk[3 * n : 6 * n].reshape((n, 3))
    if method != QP:
        status, tau = closed_torque(JeT, JBT, f_e, w_d, LwT, method, True, t_in)
        out[0] = status
        out[5 : 5 + n] = tau
        return out
    status, x, tau, bound, level = solve_loop(
        JeT, JBT, Bu, f_e, w_d, tau_lo, tau_hi, u_lo, u_hi, LwT, LcT, max_iter, True, t_in
    )
    out[0], out[1], out[2] = status, bound, level
    out[5 : 5 + n] = tau
    out[5 + n : 5 + n + 2 * d + m] = x
    return out


#: Packed parameters of chains and loop arguments, by their objects' identity (each
#: entry holds its objects, so that an identity is not reused while it is here).
_PACKED: dict[tuple[int, ...], tuple[Any, Any, Any]] = {}


def pack(chain: Chain, loop: LoopArgs | None, weight: FloatArray | None = None) -> tuple[Any, Any]:
    """``(ipar, fpar)`` of :func:`step_kernel`: the chain and the loop's arguments, packed once.

    ``ipar``: the clamp arm's joints, the thrusters' count, the iteration limit,
    the joint order and the dependent joints. ``fpar``: the clamp hand, B's
    offset, ``G_v``'s limit, the link lengths, the torque box, ``B_u``, the
    thrust box, ``L_W^T`` (or the paper's metric ``weight``) and ``L_C^T``.
    """
    key = (id(chain), id(loop), id(weight))
    hit = _PACKED.get(key)
    if hit is not None:
        return hit[1], hit[2]
    (lo, hi), (Bu, u_lo, u_hi, LcT), LwT, max_iter = _NO_LOOP if loop is None else loop
    n, m = chain.n, Bu.shape[1]
    if loop is None:  # a walk or a closed form: boxes unbounded, no thrusters
        lo, hi = np.full(n, -np.inf), np.full(n, np.inf)
        LwT = np.eye(n) if weight is None else weight
    order, lengths, dependent = chain.arrays
    ipar = np.concatenate(([chain.n_clamp, m, max_iter], order, dependent)).astype(np.int64)
    fpar = np.concatenate(
        (
            [chain.clamp_hand, chain.b_offset, G_V_CONDITION_LIMIT],
            lengths,
            lo,
            hi,
            np.ravel(Bu),
            u_lo,
            u_hi,
            np.ravel(LwT),
            np.ravel(LcT),
        )
    )
    for a in (ipar, fpar):
        a.setflags(write=False)
    if len(_PACKED) >= 256:
        _PACKED.clear()
    _PACKED[key] = ((chain, loop, weight), ipar, fpar)
    return ipar, fpar


def planar_step(
    chain: Chain,
    q: FloatArray,
    f_e: FloatArray,
    w_d: FloatArray,
    loop: LoopArgs | None,
    checked: bool = False,
    *,
    method: int = QP,
    weight: FloatArray | None = None,
    t_in: FloatArray = NO_MOTION,
) -> tuple[PlanarKinematics, tuple[FloatArray, FloatArray, bool, int] | None]:
    """The kinematics at ``q`` and, with ``loop``, the default-order loop optimum.

    ``q``, ``f_e``, ``w_d`` are float64 vectors of the right sizes, their
    entries checked here unless ``checked``. ``loop`` is
    ``(bounds, (B_u, u_min, u_max, L_C^T), L_W^T, max_iter)`` (``m = 0``
    columns without thrusters), the same object for the same arguments
    (:func:`~dualarm_alloc.allocators.cascade.loop_args` keeps it), so that
    its packing is done once; ``None`` walks the chain alone, or, with
    ``method`` a closed form's code (:mod:`.loop_statics`; ``weight`` the
    paper's metric), computes its torque. The optimum ``(x, tau, bound,
    level)`` is ``None`` without ``loop`` or where the kernels cannot prove
    one (the next route then takes the problem); a closed form's answer is
    ``(zeros, tau, False, 0)``, ``None`` where its torque is not finite.

    Raises
    ------
    InputError
        For a non-finite or too large entry of ``q``, ``f_e`` or ``w_d``.
    SingularConfigurationError
        If ``G_v`` or the audit is singular at ``q``.
    """
    if loop is None and method == QP:
        method = WALK
    ipar, fpar = pack(chain, loop, weight)
    return step_packed(chain, ipar, fpar, q, f_e, w_d, method, checked, t_in)


def step_packed(
    chain: Chain,
    ipar: Any,
    fpar: Any,
    q: FloatArray,
    f_e: FloatArray,
    w_d: FloatArray,
    method: int,
    checked: bool,
    t_in: FloatArray = NO_MOTION,
) -> tuple[PlanarKinematics, tuple[FloatArray, FloatArray, bool, int] | None]:
    """:func:`planar_step` on arguments :func:`pack` made (a caller that keeps them)."""
    out = step_kernel(ipar, fpar, q, f_e, w_d, method, checked, t_in)
    status = int(out[0])
    if status == BAD_INPUT:  # the typed error of the first bad field
        vector("q", q)
        vector("f_e", f_e)
        vector("w_d", w_d)
        raise InputError("q", "an entry is out of range")  # pragma: no cover - found above
    gv_cond, audit_cond = float(out[3]), float(out[4])
    if not gv_cond <= G_V_CONDITION_LIMIT:
        raise SingularConfigurationError(
            "G_v", gv_cond if math.isfinite(gv_cond) else math.inf, G_V_CONDITION_LIMIT
        )
    if not audit_cond <= AUDIT_CONDITION_LIMIT:
        well_conditioned(audit_cond, "[J_e^T, -J_B^T]", AUDIT_CONDITION_LIMIT)
    n = q.shape[0]
    k = 11 + n + int(ipar[1])  # 5 + n + 2 d + m, d = 3
    kin = PlanarKinematics(q, chain, out[k:], audit_cond)
    if method == WALK or status != 0:  # 0: the kernels' OPTIMAL (a non-finite torque is not)
        return kin, None
    return kin, (out[5 + n : k], out[5 : 5 + n], bool(out[1]), int(out[2]))


def _no_loop() -> Any:
    """Placeholder loop arguments of a walk or a closed form (the kernel's signature is fixed).

    Read-only, as the loop's own are (numba compiles one specialisation for both).
    """
    e = np.zeros(0)
    e.setflags(write=False)
    B, M = np.zeros((3, 0)), np.zeros((0, 0))
    for a in (B, M):
        a.setflags(write=False)
    return (e, e), (B, e, e, M), M, 0


_NO_LOOP = _no_loop()
