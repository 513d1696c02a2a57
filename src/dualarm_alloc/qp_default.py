r"""The default QP path of the paper's 3 + 3 robot: two exact box least squares.

(S) is block triangular for three task and three clamp joints, so the strict
problem without thrusters, bands or wrench polygons splits into one
strictly convex least squares over the task-arm torques (the task level)
and one over the clamp-arm torques (the compensation level). Plain floats
throughout: at this size numpy's call overhead is four times the arithmetic.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from time import perf_counter
from typing import Any

import numpy as np

from ._small import Mat3, gram3, mv3
from ._validate import FloatArray
from .hierarchy.boxls import box3
from .kinematics import Kinematics
from .result import AllocationResult, Audit, LevelResidual, Residuals, Status

__all__ = ["BOXLS_CONDITION_LIMIT", "STATUS_TOL", "allocate_default_33"]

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


def allocate_default_33(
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
