r"""The closed tree's arithmetic between Pinocchio's calls, compiled.

:meth:`~dualarm_alloc.dynamics.tree.ClosedTree.load` alternates Pinocchio
(the clamp's Jacobian, its drift, RNEA) with small dense algebra: the
vehicle's rates and accelerations from the held clamp, and the clamp's
elimination of the root's rows. The algebra lives here, written once in the
numpy numba compiles (the interpreter runs the same code without numba):

- :func:`held_rates`: :math:`X = J_{O,\nu}^{-1} J_{O,q}`, :math:`\nu = -X\dot q`
  (the root's block factored once, by :func:`.linalg.qr`);
- :func:`held_accelerations`: :math:`\dot\nu = -J_{O,\nu}^{-1}(J_{O,q}\ddot q + \dot J_O v)`;
- :func:`through_the_clamp`: :math:`\tau_\text{in} = Q_q - X^T Q_\nu`, and the
  root's rows as the momentum rate at B;
- :func:`root_fluid`: the hull's added-mass wrench on the root, Fossen's form
  of :mod:`dualarm_alloc.hydrodynamics` compiled.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .fossen import relative_fluid_wrench
from .jit import jit, jitable
from .linalg import apply_qt, back, qr

__all__ = ["held_accelerations", "held_rates", "root_fluid", "through_the_clamp"]


@jit
def root_fluid(M_A: Any, nu: Any, nu_dot: Any, water: Any) -> Any:
    """:func:`~dualarm_alloc.hydrodynamics.relative_fluid_wrench`, compiled."""
    return relative_fluid_wrench(M_A, nu, nu_dot, water)


@jit
def held_rates(J: Any, iv: Any, qd: Any, v: Any) -> Any:
    """``(ok, X, nu)`` of the clamp's Jacobian ``J`` (its ``nr`` held rows).

    ``X`` solves the root's block ``J[:, :nr]`` (Householder QR,
    :func:`.linalg.qr`) against the library's joints' columns ``J[:, iv]``
    and ``nu = -X qd``; ``v`` (Pinocchio's velocity) gets ``nu`` and ``qd``.
    ``ok`` is False where the block is singular (the clamp does not fix the
    vehicle): nothing else is then meaningful.
    """
    nr = J.shape[0]
    n = iv.shape[0]
    X = np.zeros((nr, n))
    nu = np.zeros(nr)
    R, V, beta, rank = _root_block(J)
    if rank < nr:
        return False, X, nu
    col = np.empty(nr)
    for k in range(n):
        for i in range(nr):
            col[i] = J[i, iv[k]]
        apply_qt(V, beta, nr, col)
        x = back(R, col, nr)
        for i in range(nr):
            X[i, k] = x[i]
    for i in range(nr):
        s = 0.0
        for k in range(n):
            s += X[i, k] * qd[k]
        nu[i] = -s
        v[i] = nu[i]
    for k in range(n):
        v[iv[k]] = qd[k]
    return True, X, nu


@jit
def held_accelerations(J: Any, iv: Any, qdd: Any, drift: Any, a: Any) -> Any:
    """The root's ``nu_dot`` from the clamp's zero acceleration; ``a`` gets it and ``qdd``.

    ``J_O,nu nu_dot = -(J_O,q qdd + Jdot_O v)``, the root's block factored
    as :func:`held_rates` factors it (non-singular there).
    """
    nr = J.shape[0]
    n = iv.shape[0]
    rhs = np.empty(nr)
    for i in range(nr):
        s = drift[i]
        for k in range(n):
            s += J[i, iv[k]] * qdd[k]
        rhs[i] = -s
    R, V, beta, _ = _root_block(J)
    apply_qt(V, beta, nr, rhs)
    nu_dot = back(R, rhs, nr)
    for i in range(nr):
        a[i] = nu_dot[i]
    for k in range(n):
        a[iv[k]] = qdd[k]
    return nu_dot


@jitable
def _root_block(J: Any) -> Any:
    """``(R, V, beta, rank)``: the Householder QR of ``J``'s root block ``J[:, :nr]``."""
    nr = J.shape[0]
    Jv = np.empty((nr, nr))
    for i in range(nr):
        for c in range(nr):
            Jv[i, c] = J[i, c]
    R, V, beta, _, rank = qr(Jv, False)
    return R, V, beta, rank


@jit
def through_the_clamp(
    Q: Any, X: Any, iv: Any, b: Any, R: Any, M_A: Any, H: Any, nu: Any, nu_dot: Any, water: Any
) -> Any:
    """``(tau_in, wrench_b)``: the tree's forces on the loop's joints, its root's rows at B.

    The hull's added-mass wrench joins RNEA's ``Q`` on the root's rows first
    (``M_A`` empty: none): Fossen's form on the vehicle frame's twist
    ``H nu`` (``H`` the twist map from the root frame to the vehicle's, the
    identity where they are one), relative to ``water`` (empty: still),
    mapped back by ``H^T``. Then ``tau_in = Q_q - X^T Q_nu``, and the root's
    rows, a wrench at the root's origin in its axes, moved to B (``b`` in the
    root frame). ``R`` is the world's axes in the root's (the identity for the
    root's own): ``water`` is given in the world's, the momentum rate returned
    in them. Planar roots ``(f_x, f_y, m)``.
    """
    nr, n = X.shape
    Qr = np.empty(nr)
    for i in range(nr):
        Qr[i] = Q[i]
    if M_A.shape[0] != 0:
        nw = water.shape[0]
        w = np.zeros(nw)  # the water in the vehicle frame's axes: H's rotation after R
        for i in range(nw):
            for j in range(nw):
                for k in range(nw):
                    w[i] += H[i, j] * R[j, k] * water[k]
        f = relative_fluid_wrench(M_A, H @ nu, H @ nu_dot, w)
        Qr += H.T @ f
    tau = np.empty(n)
    for k in range(n):
        s = Q[iv[k]]
        for i in range(nr):
            s -= X[i, k] * Qr[i]
        tau[k] = s
    if nr == 3:
        f0, f1 = Qr[0], Qr[1]
        return tau, np.array((f0, f1, Qr[2] - (b[0] * f1 - b[1] * f0)))
    f0, f1, f2 = Qr[0], Qr[1], Qr[2]
    m = np.array((Qr[3] - (b[1] * f2 - b[2] * f1), Qr[4] - (b[2] * f0 - b[0] * f2),
                  Qr[5] - (b[0] * f1 - b[1] * f0)))  # fmt: skip
    f = np.array((f0, f1, f2))
    out = np.empty(6)
    out[:3] = R.T @ f
    out[3:] = R.T @ m
    return tau, out
