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

from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np

from ._small import Mat3, as_mat3, inv3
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


def _columns(point: FloatArray, pivots: FloatArray, sign: FloatArray) -> FloatArray:
    d = point[None, :] - pivots
    return np.vstack((-d[:, 1] * sign, d[:, 0] * sign, sign))


def compute_kinematics(
    robot: DualArm, q: FloatArray, *, condition_limit: float = G_V_CONDITION_LIMIT
) -> Kinematics:
    """Compute :class:`Kinematics` at ``q`` (already validated).

    Raises
    ------
    SingularConfigurationError
        If ``G_v`` is singular (condition number above ``condition_limit``).
    """
    order, sign, _ = robot._layout
    n, nc = q.shape[0], robot.n_clamp
    points, phi = chain_points(robot, q)
    e = points[n]
    b_base = points[nc - 1]
    b = b_base + robot.b_fraction * robot.platform * np.array(
        [np.cos(phi[nc - 1]), np.sin(phi[nc - 1])]
    )
    J_e = np.empty((3, n))
    J_e[:, order] = _columns(e, points[:n], sign)
    J_B = np.zeros((3, n))
    J_B[:, order[:nc]] = _columns(b, points[:nc], sign[:nc])

    dep, ind = robot._indices
    G_u = J_e[:, ind]
    G_v = J_e[:, dep]
    G_v_inv, cond = inv3(G_v)
    if G_v_inv is None or cond > condition_limit:
        raise SingularConfigurationError("G_v", cond, condition_limit)
    Gamma = np.zeros((n, n - 3))
    Gamma[ind, np.arange(n - 3)] = 1.0
    Gamma[dep, :] = -(G_v_inv @ G_u)

    joints = np.empty((n, 2))
    joints[order] = points[:n]
    for arr in (q, joints, J_e, J_B, G_u, G_v, Gamma):
        arr.setflags(write=False)
    x_e = np.array([e[0], e[1], phi[-1] + np.pi])
    x_b = np.array([b[0], b[1], phi[nc - 1]])
    J_b = J_B @ Gamma
    for arr in (x_e, x_b, J_b):
        arr.setflags(write=False)
    return Kinematics(
        q=q,
        joints=joints,
        x_e=x_e,
        x_b=x_b,
        J_e=J_e,
        J_B=J_B,
        independent=ind,
        dependent=dep,
        G_u=G_u,
        G_v=G_v,
        Gamma=Gamma,
        J_b=J_b,
    )
