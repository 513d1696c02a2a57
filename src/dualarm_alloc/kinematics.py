r"""Forward kinematics, Jacobians and the closed-loop quantities of the chain.

The chain is walked from the clamp point O outward (DESIGN Sect. 1)::

    O -[r_o, +y]- clamp joints - platform (B) - task joints -[r_e]- E

Joint vectors use the paper's order: the task-arm joints ``q1..q_nt`` counted
from the task hand inward, then the clamping-arm joints counted from the
clamp outward. A clamping joint turns everything outboard of it (seen from O)
counter-clockwise, a task joint clockwise, so that the absolute angle of the
task hand is :math:`\sum q_\text{clamp} - \sum q_\text{task}` and
:math:`\theta_e = \ldots + \pi` points from E back into the hand.

All Jacobians are analytic. For a planar revolute joint at :math:`p_k` with
sign :math:`\sigma_k` the column for a point :math:`x` outboard of it is
:math:`\sigma_k\,[-(x_y - p_{k,y}),\ x_x - p_{k,x},\ 1]^\top`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np

from ._small import Mat3, as_mat3, inv3, inv3_floats
from ._validate import FloatArray, IntArray
from .exceptions import SingularConfigurationError

if TYPE_CHECKING:
    from .model import DualArm

__all__ = ["Kinematics", "compute_kinematics", "wrap_angle"]

#: Largest condition number of ``G_v`` accepted before the configuration is
#: called singular (a typed :class:`SingularConfigurationError`, never a damped
#: guess). Beyond it ``G_v^{-1} G_u`` keeps fewer than 8 of the 16 significant
#: digits of a double: a torque computed there would be noise in its last
#: half. The number tested is the Frobenius-norm condition, at most 3 times
#: the 2-norm one.
G_V_CONDITION_LIMIT = 1e8
#: Largest condition number of the statics matrix ``[J_e^T, -J_B^T]`` (or of
#: its diagonal blocks) for which the audit is trusted; beyond it the split of
#: a torque into contact and platform wrenches is not fixed by the statics.
AUDIT_CONDITION_LIMIT = 1e8


def wrap_angle(a: FloatArray | float) -> FloatArray | float:
    """Wrap an angle (or array of angles) to ``[-pi, pi)`` [rad]."""
    return (np.asarray(a) + np.pi) % (2.0 * np.pi) - np.pi


@dataclass(frozen=True, eq=False)
class Kinematics:
    r"""Everything the allocators need about one configuration.

    Attributes
    ----------
    q : (n,) ndarray
        Joint angles in the paper's order [rad].
    joints : (n, 2) ndarray
        Position of every joint, in the paper's order [m].
    x_e : (3,) ndarray
        Task-hand pose ``(x_E, y_E, theta_e)`` [m, m, rad].
    x_b : (3,) ndarray
        Platform pose at B ``(x_B, y_B, theta_B)``; ``theta_B`` is the
        absolute angle of the platform link [m, m, rad].
    J_e : (3, n) ndarray
        :math:`\partial x_e / \partial q`.
    J_B : (3, n) ndarray
        :math:`\partial x_b / \partial q`, zero in the task-arm columns.
    independent, dependent : tuple of int
        Joint indices (paper order, 0-based) of the independent and the three
        dependent joints.
    G_u, G_v : ndarray
        Columns of ``J_e`` for the independent (3 x n-3) and dependent (3 x 3)
        joints: the constraint Jacobians of Eq. (7).
    Gamma : (n, n-3) ndarray
        :math:`\Gamma`, Eq. (6) re-ordered to the joint order; spans
        :math:`\mathrm{null}(J_e)`, so :math:`\dot q = \Gamma \dot q_u`.
    J_b : (3, n-3) ndarray
        :math:`J_b = J_B \Gamma`, B's pose rate per independent joint rate.
    """

    q: FloatArray
    joints: FloatArray
    x_e: FloatArray
    x_b: FloatArray
    J_e: FloatArray
    J_B: FloatArray
    independent: tuple[int, ...]
    dependent: tuple[int, ...]
    G_u: FloatArray
    G_v: FloatArray
    Gamma: FloatArray
    J_b: FloatArray

    @property
    def n(self) -> int:
        """Number of joints."""
        return int(self.q.shape[0])

    @cached_property
    def blocks(self) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
        r"""The blocks of (S) for three task and three clamp joints.

        Returns :math:`(J_{e,t}^{-T}, J_{B,c}^{-T}, J_{e,t}^T, J_{e,c}^T,
        J_{B,c}^T)`, computed once per configuration.

        Raises
        ------
        SingularConfigurationError
            If either inverted block is singular.
        """
        At, Bt, cond = self._block_inverses
        if At is None or Bt is None or cond > AUDIT_CONDITION_LIMIT:
            raise SingularConfigurationError("[J_e^T, -J_B^T]", cond, AUDIT_CONDITION_LIMIT)
        return At, Bt, self.J_e[:, :3].T, self.J_e[:, 3:].T, self.J_B[:, 3:].T

    @cached_property
    def blocks_py(self) -> tuple[Mat3, Mat3, Mat3, Mat3, Mat3]:
        """:attr:`blocks` as nested tuples of floats, for the allocator's hot path."""
        return tuple(as_mat3(b) for b in self.blocks)  # type: ignore[return-value]

    @cached_property
    def block_condition(self) -> float:
        """Frobenius condition number of the worse of the two diagonal blocks of (S)."""
        return self._block_inverses[2]

    @cached_property
    def _block_inverses(self) -> tuple[FloatArray | None, FloatArray | None, float]:
        At, c_a = inv3(self.J_e[:, :3].T)
        Bt, c_b = inv3(self.J_B[:, 3:].T)
        return At, Bt, max(c_a, c_b)


def chain_layout(robot: DualArm) -> tuple[IntArray, FloatArray, FloatArray]:
    """Return ``(order, sign, lengths)`` of the chain walked from O.

    ``order[k]`` is the paper index of the k-th joint from O, ``sign[k]`` its
    rotation sign and ``lengths[k]`` the length of the link outboard of it.
    """
    nt, nc = robot.n_task, robot.n_clamp
    order: IntArray = np.array([*range(nt, nt + nc), *range(nt - 1, -1, -1)], dtype=np.intp)
    sign = np.array([1.0] * nc + [-1.0] * nt)
    lengths = np.array(
        [*robot.clamp_links, robot.platform, *reversed(robot.task_links), robot.task_hand]
    )
    return order, sign, lengths


def chain_points(robot: DualArm, q: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Points ``P_0..P_n`` (joints from O, then E) and outboard link angles.

    Returns
    -------
    points : (n+1, 2) ndarray
        ``points[k]`` is the k-th joint from O; ``points[n]`` is E [m].
    phi : (n,) ndarray
        Absolute angle of the link outboard of each joint [rad].
    """
    order, sign, lengths = robot._layout
    phi = np.cumsum(sign * q[order])
    steps = lengths[:, None] * np.column_stack((np.cos(phi), np.sin(phi)))
    points = np.empty((q.shape[0] + 1, 2))
    points[0] = (0.0, robot.clamp_hand)
    np.cumsum(steps, axis=0, out=points[1:])
    points[1:] += points[0]
    return points, phi


def compute_kinematics(
    robot: DualArm, q: FloatArray, *, condition_limit: float = G_V_CONDITION_LIMIT
) -> Kinematics:
    """Compute :class:`Kinematics` at ``q`` (already validated).

    Plain floats throughout, arrays built once at the end: for a chain of six
    to a dozen joints numpy's per-call overhead would dominate the arithmetic.

    Raises
    ------
    SingularConfigurationError
        If ``G_v`` is singular (condition number above ``condition_limit``).
    """
    order, sign, lengths = robot._layout_lists
    n, nc = len(order), robot.n_clamp
    ql = q.tolist()
    # Walk the chain from O: joint positions, then the outboard link angles.
    px, py, phi = 0.0, robot.clamp_hand, 0.0
    xs, ys, phis = [], [], []
    for k in range(n):
        xs.append(px)
        ys.append(py)
        phi += sign[k] * ql[order[k]]
        phis.append(phi)
        px += lengths[k] * math.cos(phi)
        py += lengths[k] * math.sin(phi)
    ex, ey = px, py
    pb = phis[nc - 1]
    bx = xs[nc - 1] + robot.b_fraction * robot.platform * math.cos(pb)
    by = ys[nc - 1] + robot.b_fraction * robot.platform * math.sin(pb)
    # Columns sigma_k [-(x_y - p_y), x_x - p_x, 1], placed in the paper's order.
    Je = [[0.0] * n, [0.0] * n, [0.0] * n]
    JB = [[0.0] * n, [0.0] * n, [0.0] * n]
    for k in range(n):
        j, sg = order[k], sign[k]
        Je[0][j] = -(ey - ys[k]) * sg
        Je[1][j] = (ex - xs[k]) * sg
        Je[2][j] = sg
        if k < nc:
            JB[0][j] = -(by - ys[k]) * sg
            JB[1][j] = (bx - xs[k]) * sg
            JB[2][j] = sg
    dep, ind = robot._indices
    Gv = [[row[d] for d in dep] for row in Je]
    Gu = [[row[i] for i in ind] for row in Je]
    Gv_inv, cond = inv3_floats(Gv)
    if Gv_inv is None or cond > condition_limit:
        raise SingularConfigurationError("G_v", cond, condition_limit)
    m = n - 3
    # Gamma: identity on the independent joints, -G_v^-1 G_u on the dependent ones.
    Gam = [[0.0] * m for _ in range(n)]
    for c, i in enumerate(ind):
        Gam[i][c] = 1.0
    for r, d in enumerate(dep):
        gr = Gv_inv[r]
        row = Gam[d]
        for c in range(m):
            row[c] = -(gr[0] * Gu[0][c] + gr[1] * Gu[1][c] + gr[2] * Gu[2][c])
    joints = [[0.0, 0.0] for _ in range(n)]
    for k in range(n):
        joints[order[k]] = [xs[k], ys[k]]
    arrays = {
        "joints": joints,
        "x_e": [ex, ey, phis[-1] + math.pi],
        "x_b": [bx, by, pb],
        "J_e": Je,
        "J_B": JB,
        "G_u": Gu,
        "G_v": Gv,
        "Gamma": Gam,
    }
    out = {}
    for name, value in arrays.items():
        arr = np.array(value)
        arr.setflags(write=False)
        out[name] = arr
    J_b = out["J_B"] @ out["Gamma"]
    J_b.setflags(write=False)
    out["J_b"] = J_b
    q.setflags(write=False)
    return Kinematics(q=q, independent=ind, dependent=dep, **out)
