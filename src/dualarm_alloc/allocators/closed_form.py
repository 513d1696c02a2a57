r"""The three closed forms: the task torque, the exact torque and the paper's Eq. (10).

Each is the torque that (S) gives for one choice of the contact wrench and the
platform's load,

.. math::

    \tau = J_e^T w_e - J_B^T (w_d + s),

- ``none``: :math:`w_e = f_e`, :math:`s = -w_d`: :math:`\tau = J_e^T f_e`;
- ``exact``: :math:`w_e = f_e`, :math:`s = 0`: :math:`\tau^* = J_e^T f_e - J_B^T w_d`,
  the unique torque that delivers :math:`f_e` with the platform balanced
  (docs/design.md, Sect. 3, fact 2);
- ``paper``: Eq. (10) with the corrected torque projector and an optional SPD
  metric :math:`A` (the torque cost :math:`\tau^T A \tau`; :math:`A = M^{-1}`
  gives the inertia-weighted, dynamically consistent inverse the paper asks
  for): the task torque plus the :math:`A`-least-norm torque that balances the
  platform. Since :math:`\Gamma` spans :math:`\mathrm{null}(J_e)`, that is
  :math:`s = 0` with :math:`w_e = f_e + y`,

  .. math::

      (J_e A J_e^T)\, y = J_e A J_B^T w_d,

  so the tool delivers :math:`f_e + y`, not :math:`f_e` (fact 1).

A robot in motion adds the inertial torque :math:`\tau_\text{in}` to (S)
(:mod:`dualarm_alloc.dynamics`): each method then picks the same
:math:`(w_e, s)` as at rest, and its torque gains :math:`\tau_\text{in}`.
Each formula takes it as ``t_in`` (``None`` or empty at rest: the static
formula, to the bit).

The formulas are written once, on the rows of (S): ``JeT[i][k]`` and
``JBT[i][k]`` (joint ``i``, wrench component ``k``) are floats for one
configuration, (N,) columns for a batch, or a compiled kernel's arrays
(:mod:`dualarm_alloc._fast.loop_statics` compiles them as they are). Each
returns the torques as a list, one entry per joint (a float, or an (N,)
column).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

__all__ = [
    "exact_torque",
    "paper_torque",
    "rows_times",
    "spd_solve",
    "task_torque",
]

Rows = Sequence[Any]


def rows_times(rows: Rows, x: Any) -> list[Any]:
    r"""``rows @ x``: entry ``i`` is :math:`\sum_k` ``rows[i][k] x[k]``."""
    d = len(x)
    out = [0.0] * len(rows)
    for i in range(len(rows)):
        row = rows[i]
        t = row[0] * x[0]
        for k in range(1, d):
            t = t + row[k] * x[k]
        out[i] = t
    return out


def task_torque(JeT: Rows, f_e: Any, t_in: Any = None) -> list[Any]:
    r""":math:`J_e^T f_e (+ \tau_\text{in})` [N·m]: the task alone, uncompensated (``"none"``)."""
    te = rows_times(JeT, f_e)
    if t_in is not None and len(t_in):
        for i in range(len(te)):
            te[i] = te[i] + t_in[i]
    return te


def exact_torque(JeT: Rows, JBT: Rows, f_e: Any, w_d: Any, t_in: Any = None) -> list[Any]:
    r""":math:`\tau^* = J_e^T f_e - J_B^T w_d (+ \tau_\text{in})` [N·m]: ``f_e``, balanced."""
    te, tb = rows_times(JeT, f_e), rows_times(JBT, w_d)
    out = [te[i] - tb[i] for i in range(len(te))]
    if t_in is not None and len(t_in):
        for i in range(len(out)):
            out[i] = out[i] + t_in[i]
    return out


def spd_solve(G: Rows, b: Any) -> list[Any]:
    """``G y = b`` for a small symmetric positive-definite ``G``, by its Cholesky factor.

    No pivoting (an SPD matrix needs none), so the same steps serve a batch of
    columns. A ``G`` that is not positive definite gives NaN (with numpy's
    warning), which the callers check.
    """
    d = len(b)
    L = [[0.0] * d for _ in range(d)]
    for j in range(d):
        s = G[j][j]
        for k in range(j):
            s = s - L[j][k] * L[j][k]
        L[j][j] = np.sqrt(s)
        for i in range(j + 1, d):
            t = G[i][j]
            for k in range(j):
                t = t - L[i][k] * L[j][k]
            L[i][j] = t / L[j][j]
    z = [0.0] * d
    for i in range(d):  # L z = b
        t = b[i]
        for k in range(i):
            t = t - L[i][k] * z[k]
        z[i] = t / L[i][i]
    y = [0.0] * d
    for i in range(d - 1, -1, -1):  # L^T y = z
        t = z[i]
        for k in range(i + 1, d):
            t = t - L[k][i] * y[k]
        y[i] = t / L[i][i]
    return y


def paper_torque(
    JeT: Rows,
    JBT: Rows,
    f_e: Any,
    w_d: Any,
    weight: Any = None,
    t_in: Any = None,
) -> list[Any]:
    """Eq. (10): the task torque plus the ``A``-least-norm torque that balances the platform.

    Parameters
    ----------
    JeT, JBT : rows of :math:`J_e^T` and :math:`J_B^T` (n x d)
        With the chain held at O.
    f_e : (d,)
        Task wrench on the environment at E [N, N·m].
    w_d : (d,)
        Disturbance wrench on the platform at B [N, N·m].
    weight : (n, n), optional
        SPD torque metric ``A``; ``None`` is the identity.
    t_in : (n,), optional
        The inertial torque of a motion; ``None`` at rest.

    Returns
    -------
    list
        Joint torques [N·m].
    """
    n, d = len(JeT), len(f_e)
    v = rows_times(JBT, w_d)  # J_B^T w_d
    if weight is None:
        G = [[_dot_col_col(JeT, JeT, a, c) for c in range(d)] for a in range(d)]
        rhs = [_dot_col_vec(JeT, v, a) for a in range(d)]
    else:  # with A J_e^T, row i: sum_j A[i][j] JeT[j]
        AJ = [[_dot_col(weight[i], JeT, c) for c in range(d)] for i in range(n)]
        G = [[_dot_col_col(JeT, AJ, a, c) for c in range(d)] for a in range(d)]
        rhs = [_dot_col_vec(AJ, v, a) for a in range(d)]
    y = spd_solve(G, rhs)
    return exact_torque(JeT, JBT, [f_e[k] + y[k] for k in range(d)], w_d, t_in)


def _dot_col(a: Any, rows: Rows, c: int) -> Any:
    r""":math:`\sum_j a_j\,` ``rows[j][c]``."""
    t = a[0] * rows[0][c]
    for j in range(1, len(rows)):
        t = t + a[j] * rows[j][c]
    return t


def _dot_col_col(A: Rows, B: Rows, a: int, c: int) -> Any:
    r""":math:`\sum_i` ``A[i][a] B[i][c]``: an entry of :math:`A^T B`."""
    t = A[0][a] * B[0][c]
    for i in range(1, len(A)):
        t = t + A[i][a] * B[i][c]
    return t


def _dot_col_vec(A: Rows, v: Any, a: int) -> Any:
    r""":math:`\sum_i` ``A[i][a] v[i]``: an entry of :math:`A^T v`."""
    t = A[0][a] * v[0]
    for i in range(1, len(A)):
        t = t + A[i][a] * v[i]
    return t
