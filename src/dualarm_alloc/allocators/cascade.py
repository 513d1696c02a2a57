r"""The strict loop-statics cascade, level by level on its own variables, polished exactly.

In loop statics the variables are :math:`x = (w_e, s_r, u)` and (S) defines
the torque, :math:`\tau = J_e^T w_e - J_B^T s_r - J_B^T B_u u - J_B^T w_d`.
Each level is strictly convex in the variables it names: the task level in
:math:`w_e`, the compensation level in :math:`s_r`, the effort level in
:math:`u` (thrust cost :math:`C \succ 0`). So the lexicographic optimum is
unique, and after each level the variables it names can be fixed:

.. math::

    w_e^* &= \arg\min_{x \in \mathcal F} |w_e - f_e|^2 \\
    s_r^* &= \arg\min_{(s_r, u):\ (w_e^*, s_r, u) \in \mathcal F} |s_r|^2 \\
    u^*   &= \arg\min_{u:\ (w_e^*, s_r^*, u) \in \mathcal F}
             \tau^T W \tau + u^T C u

with :math:`\mathcal F` the torque box (with the rate bound) and the thrust
box. Each level is one DAQP call; the first two are only semi-definite, and
DAQP's proximal iterations solve them to about its tolerance, so each
answer is then *polished*: the equality-constrained problem on DAQP's active
set is solved exactly (a KKT solve for the least correction of DAQP's point)
and kept only if it is feasible and its multipliers have the right signs,
which proves it optimal. Where any check
fails, :func:`solve_loop_cascade` returns ``None`` and the caller takes the
general strict driver (:mod:`dualarm_alloc.allocators.hierarchy.strict`).

Bands, wrench polygons, row weights, another order or the weighted priority
are not handled here (the general driver takes them).
"""

from __future__ import annotations

import numpy as np

from .._validate import FloatArray
from ..kinematics import Kinematics
from ..limits import Thrusters
from .backends.daqp_ import DAQP_INF, DaqpBackend

__all__ = ["solve_loop_cascade"]

#: A polished point may pass a bound by this much, relative to the bound's scale.
FEAS_TOL = 1e-9
#: A multiplier of the wrong sign up to this much (relative) counts as zero.
DUAL_TOL = 1e-9


def _level(
    H: FloatArray,
    f: FloatArray,
    A: FloatArray,
    lo: FloatArray,
    hi: FloatArray,
    backend: DaqpBackend,
) -> FloatArray | None:
    """``min 1/2 x^T H x + f^T x`` s.t. ``lo <= [I_b; A] x <= hi`` (bounds on the first vars).

    ``lo`` and ``hi`` hold the simple bounds of the first ``len(lo) - A.shape[0]``
    variables, then the rows of ``A``. Returns the polished optimum, or ``None``.
    """
    x, _, flag, info = backend._daqp.solve(
        H, f, A, hi, lo, np.zeros(hi.shape[0], dtype=np.int32), **backend.settings
    )
    if int(flag) not in (1, 2):
        return None
    x = np.asarray(x, dtype=float)
    lam = np.asarray(info["lam"], dtype=float)
    nv, nb = H.shape[0], hi.shape[0] - A.shape[0]
    rows = np.concatenate((np.eye(nv)[:nb], A)) if nb else A
    active = np.flatnonzero(lam)
    upper = lam[active] > 0.0
    E = rows[active]
    k = active.size
    # The exact point on DAQP's active set, as the least correction of DAQP's own point:
    # along the directions no level term fixes, it stays where DAQP left it (feasible).
    K = np.zeros((nv + k, nv + k))
    K[:nv, :nv] = H
    K[:nv, nv:] = E.T
    K[nv:, :nv] = E
    rhs = np.concatenate((-(H @ x + f), np.where(upper, hi[active], lo[active]) - E @ x))
    # A semi-definite level leaves directions that E does not fix: K is singular, and the
    # least-squares solve gives the least correction.
    sol = np.linalg.lstsq(K, rhs, rcond=None)[0]
    if not float(np.abs(K @ sol - rhs).max(initial=0.0)) <= 1e-9 * (
        1.0 + float(np.abs(rhs).max(initial=0.0))
    ):
        return None  # the active set is not consistent: no exact point on it
    xp: FloatArray = x + sol[:nv]
    r = rows @ xp
    tol_lo = FEAS_TOL * (1.0 + np.abs(lo))
    tol_hi = FEAS_TOL * (1.0 + np.abs(hi))
    if np.any(r < lo - tol_lo) or np.any(r > hi + tol_hi):
        return None
    mu = sol[nv:]
    grad = 1.0 + float(np.abs(f).max(initial=0.0)) + float(np.abs(H @ xp).max(initial=0.0))
    # Upper-active rows need mu >= 0, lower-active ones mu <= 0.
    if k and float(np.where(upper, -mu, mu).max()) > DUAL_TOL * grad:
        return None
    return xp


def solve_loop_cascade(
    kin: Kinematics,
    f_e: FloatArray,
    w_d: FloatArray,
    thrusters: Thrusters | None,
    weight: FloatArray | None,
    bounds: tuple[FloatArray, FloatArray],
    backend: DaqpBackend,
) -> tuple[FloatArray, FloatArray | None] | None:
    """The strict loop-statics optimum ``(tau, u)``, exactly; ``None``: use the general driver.

    Parameters
    ----------
    kin : Kinematics
        The configuration.
    f_e, w_d : (d,) ndarray
        Task wrench at E and disturbance at B.
    thrusters : Thrusters or None
        Thrusters, with their bounds and cost.
    weight : (n, n) ndarray or None
        SPD effort weight of the torques.
    bounds : ((n,) ndarray, (n,) ndarray)
        The torque box (with the rate bound) [N·m].
    backend : DaqpBackend
        The DAQP backend whose solver and settings each level uses.
    """
    JeT, JBT = kin.J_e.T, kin.J_B.T
    d = JeT.shape[1]
    lo_t, hi_t = bounds[0] + JBT @ w_d, bounds[1] + JBT @ w_d  # the rows of T x, x = (u, w_e, s_r)
    G = np.zeros((JeT.shape[0], 0)) if thrusters is None else JBT @ thrusters.B_u
    m = G.shape[1]
    u_lo = np.zeros(0) if thrusters is None else np.maximum(thrusters.u_min, -DAQP_INF)
    u_hi = np.zeros(0) if thrusters is None else np.minimum(thrusters.u_max, DAQP_INF)
    free = np.full(2 * d, DAQP_INF)

    # Task level over (u, w_e, s_r): only w_e in the objective.
    T1 = np.hstack((-G, JeT, -JBT))
    H1 = np.zeros((m + 2 * d, m + 2 * d))
    H1[m : m + d, m : m + d] = np.eye(d)
    f1 = np.zeros(m + 2 * d)
    f1[m : m + d] = -f_e
    x1 = _level(
        H1,
        f1,
        T1,
        np.concatenate((u_lo, -free, lo_t)),
        np.concatenate((u_hi, free, hi_t)),
        backend,
    )
    if x1 is None:
        return None
    w_e = x1[m : m + d]

    # Compensation level over (u, s_r), w_e fixed.
    c2 = JeT @ w_e
    T2 = np.hstack((-G, -JBT))
    H2 = np.zeros((m + d, m + d))
    H2[m:, m:] = np.eye(d)
    x2 = _level(
        H2,
        np.zeros(m + d),
        T2,
        np.concatenate((u_lo, -free[:d], lo_t - c2)),
        np.concatenate((u_hi, free[:d], hi_t - c2)),
        backend,
    )
    if x2 is None:
        return None
    s_r = x2[m:]
    c3 = c2 - JBT @ s_r  # the torque without thrust, plus J_B^T w_d

    if thrusters is None:
        return c3 - JBT @ w_d, None
    # Effort level over u, w_e and s_r fixed: tau = c3 - G u - J_B^T w_d.
    t3 = c3 - JBT @ w_d
    WG = G if weight is None else weight @ G
    H3 = G.T @ WG + thrusters.cost
    f3 = -(WG.T @ t3)
    x3 = _level(
        H3, f3, -G, np.concatenate((u_lo, lo_t - c3)), np.concatenate((u_hi, hi_t - c3)), backend
    )
    if x3 is None:
        return None
    return t3 - G @ x3, x3
