r"""The planar robot's kinematics: the chain walked from O, and its Jacobians.

The chain is walked from the clamp point O outward (docs/design.md, Sect. 1)::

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

There is one forward-kinematics walk, :func:`walk_steps`, for any joint
count, written in the subset of Python that numba compiles: it runs on floats
for one configuration (:func:`planar_kinematics`), on (N,) columns for a
batch (:func:`dualarm_alloc.batch.batch_kinematics`) and compiled in the
control step of :mod:`dualarm_alloc._fast.planar_step`. It reads the robot's
geometry as a :class:`Chain` of plain values, never the robot itself.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any, NamedTuple

import numpy as np

from ._fast.small import cond3
from ._validate import FloatArray
from .exceptions import SingularConfigurationError
from .robot import G_V_CONDITION_LIMIT, Kinematics, lazy

__all__ = [
    "Chain",
    "PlanarKinematics",
    "chain_points",
    "make_chain",
    "planar_kinematics",
    "reach_rows",
    "walk",
    "walk_steps",
    "wrap_angle",
]


def wrap_angle(a: FloatArray | float) -> FloatArray | float:
    """Wrap an angle (or array of angles) to ``[-pi, pi)`` [rad]."""
    out: FloatArray | float = (np.asarray(a) + np.pi) % (2.0 * np.pi) - np.pi
    return out


class Chain(NamedTuple):
    """What the kinematics need of a planar robot's geometry, as plain values.

    Built once per robot (:attr:`DualArm.chain`); the kinematics read this,
    never the robot, so they do not depend on :mod:`dualarm_alloc.model`.
    ``arrays`` holds ``order``, ``lengths`` and ``dependent`` as read-only
    arrays, as compiled code takes them.
    """

    order: tuple[int, ...]  # paper index of the k-th joint from O
    sign: tuple[float, ...]  # its rotation sign: +1 clamp arm, -1 task arm
    lengths: tuple[float, ...]  # the link outboard of it [m]
    clamp_hand: float  # O to the first clamp joint, along +y [m]
    b_offset: float  # B from the last clamp joint along the platform link [m]
    n_clamp: int
    n_task: int
    dependent: tuple[int, ...]
    independent: tuple[int, ...]
    arrays: tuple[Any, FloatArray, Any]

    @property
    def n(self) -> int:
        """Number of joints."""
        return len(self.order)


def make_chain(
    clamp_hand: float,
    clamp_links: tuple[float, ...],
    platform: float,
    task_links: tuple[float, ...],
    task_hand: float,
    b_fraction: float,
    dependent: tuple[int, ...],
) -> Chain:
    """The :class:`Chain` of a planar dual arm, walked from O (paper joint order)."""
    nc, nt = len(clamp_links) + 1, len(task_links) + 1
    order = (*range(nt, nt + nc), *range(nt - 1, -1, -1))
    dep = set(dependent)
    lengths = (*clamp_links, platform, *reversed(task_links), task_hand)
    arrays = (
        np.array(order, dtype=np.int64),
        np.array(lengths, dtype=float),
        np.array(dependent, dtype=np.int64),
    )
    for a in arrays:
        a.setflags(write=False)
    return Chain(
        order=order,
        sign=(1.0,) * nc + (-1.0,) * nt,
        lengths=lengths,
        clamp_hand=clamp_hand,
        b_offset=b_fraction * platform,
        n_clamp=nc,
        n_task=nt,
        dependent=tuple(dependent),
        independent=tuple(i for i in range(nc + nt) if i not in dep),
        arrays=arrays,
    )


#: What :func:`walk` returns: joint x and y from O, the pose of E, the pose of
#: B, and for every joint in paper order its row of J_e^T and of J_B^T (zero
#: for the task arm), each ``(d/dx, d/dy, d/dtheta)``.
Walk = tuple[
    list[Any], list[Any], tuple[Any, Any, Any], tuple[Any, Any, Any], list[Any], list[Any]
]


def walk(c: Chain, q: Sequence[Any], cos: Callable[[Any], Any], sin: Callable[[Any], Any]) -> Walk:
    r"""The chain from O at ``q``: joints, the poses of E and B, and the Jacobian rows.

    ``q[j]`` is joint j (paper order) as a float, with ``math.cos``/``math.sin``,
    or as an (N,) array, with ``numpy.cos``/``numpy.sin``, for a batch. The row
    of joint ``j`` in :math:`J_e^T` is :math:`\sigma_j (y_j - y_E,\ x_E - x_j,\ 1)`,
    and likewise in :math:`J_B^T` about B for the clamp joints. The formulas
    are :func:`walk_steps`'s.
    """
    return walk_steps(c.order, c.lengths, c.n_clamp, c.clamp_hand, c.b_offset, q, cos, sin)


def walk_steps(
    order: Any,
    lengths: Any,
    n_clamp: int,
    clamp_hand: float,
    b_offset: float,
    q: Any,
    cos: Callable[[Any], Any],
    sin: Callable[[Any], Any],
) -> Walk:
    """:func:`walk` on the chain's plain values (``order[k]``: the k-th joint from O).

    Written in the subset of Python that numba compiles (``order`` and
    ``lengths`` may be tuples or arrays, ``cos``/``sin`` compiled functions),
    so that one source serves floats, batch columns and compiled code.
    """
    n = len(order)
    px, py, phi = 0.0, clamp_hand, 0.0
    xs: list[Any] = []
    ys: list[Any] = []
    ca, sa = 1.0, 0.0
    for k in range(n_clamp):  # counter-clockwise: angles add
        xs.append(px)
        ys.append(py)
        phi = phi + q[order[k]]
        ca, sa = cos(phi), sin(phi)
        px = px + lengths[k] * ca
        py = py + lengths[k] * sa
    pb, bx, by = phi, xs[n_clamp - 1] + b_offset * ca, ys[n_clamp - 1] + b_offset * sa
    for k in range(n_clamp, n):  # the task arm turns the other way
        xs.append(px)
        ys.append(py)
        phi = phi - q[order[k]]
        px = px + lengths[k] * cos(phi)
        py = py + lengths[k] * sin(phi)
    JeT = [(0.0, 0.0, 0.0)] * n
    JBT = [(0.0, 0.0, 0.0)] * n
    for k in range(n_clamp):
        JeT[order[k]] = (ys[k] - py, px - xs[k], 1.0)
        JBT[order[k]] = (ys[k] - by, bx - xs[k], 1.0)
    for k in range(n_clamp, n):
        JeT[order[k]] = (py - ys[k], xs[k] - px, -1.0)
    return xs, ys, (px, py, phi + math.pi), (bx, by, pb), JeT, JBT


def chain_points(c: Chain, q: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Points ``P_0..P_n`` (joints from O, then E) and the poses of E and B.

    Returns
    -------
    points : (n+1, 2) ndarray
        ``points[k]`` is the k-th joint from O; ``points[n]`` is E [m].
    x_e, x_b : (3,) ndarray
        Poses of E and B [m, m, rad].
    """
    xs, ys, x_e, x_b, _, _ = walk(c, q.tolist(), math.cos, math.sin)
    points = np.column_stack(([*xs, x_e[0]], [*ys, x_e[1]]))
    return points, np.array(x_e), np.array(x_b)


def reach_rows(
    c: Chain, Q: FloatArray, X_e: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The dependent sub-chain's reach of every row: distance to span and its interval [m].

    ``Q`` (N, n) configurations, ``X_e`` (N, 3) hand poses; returns ``d``,
    ``lo``, ``hi`` (N,) each. With the independent joints held and the hand at
    ``X_e``, the chain up to the first dependent joint and the chain from the
    last one to E are rigid, and so are the two bodies between the dependent
    joints: the loop closes iff ``lo <= d <= hi`` (:meth:`DualArm.reach` is
    its one row).
    """
    order, sign, lengths = c.order, c.sign, np.asarray(c.lengths)
    N, n = Q.shape
    pos = {int(j): k for k, j in enumerate(order)}
    k1, k2, k3 = sorted(pos[d] for d in c.dependent)
    xs, ys = walk(c, list(Q.T), np.cos, np.sin)[:2]
    p1 = np.column_stack(np.broadcast_arrays(xs[k1], ys[k1], np.zeros(N))[:2])
    # Walk inward from E to the last dependent joint.
    ang = X_e[:, 2] - np.pi
    p3 = X_e[:, :2].copy()
    for k in range(n - 1, k3 - 1, -1):
        p3 = p3 - lengths[k] * np.column_stack((np.cos(ang), np.sin(ang)))
        if k > k3:
            ang = ang - sign[k] * Q[:, order[k]]

    def span(a: int, b: int) -> FloatArray:
        turns = np.array(sign[a + 1 : b]) * Q[:, list(order[a + 1 : b])]
        rel = np.cumsum(np.column_stack((np.zeros(N), turns)), axis=1)
        out: FloatArray = np.hypot(np.cos(rel) @ lengths[a:b], np.sin(rel) @ lengths[a:b])
        return out

    a, b = span(k1, k2), span(k2, k3)
    d: FloatArray = np.linalg.norm(p3 - p1, axis=1)
    return d, np.abs(a - b), a + b


def pack_walk(w: Walk) -> FloatArray:
    """The walk as the one flat array :class:`PlanarKinematics` keeps.

    :math:`J_e^T` and :math:`J_B^T` (n x 3 each, row by row), the joints' x
    and y from O (n each, from O), then the poses of E and B.
    """
    xs, ys, x_e, x_b, JeT, JBT = w
    flat = [v for row in JeT for v in row]
    flat += [v for row in JBT for v in row]
    flat += xs
    flat += ys
    flat += x_e
    flat += x_b
    return np.array(flat, dtype=float)


class PlanarKinematics(Kinematics):
    r"""The kinematics of one configuration of a planar :class:`~dualarm_alloc.DualArm`.

    Made by :meth:`DualArm.kinematics <dualarm_alloc.DualArm.kinematics>`,
    or by the compiled control step from its own walk. It keeps the walk as
    one flat array (:func:`pack_walk`'s layout) and makes every attribute of
    :class:`~dualarm_alloc.Kinematics` from it when first read. ``x_e`` is
    ``(x_E, y_E, theta_e)``, ``x_b`` is ``(x_B, y_B, theta_B)`` with
    ``theta_B`` the platform link's absolute angle [m, m, rad]; ``joints`` is
    (n, 2), in the paper's joint order.
    """

    def __init__(
        self,
        q: FloatArray | list[float],
        chain: Chain,
        walk: FloatArray,
        audit_condition: float | None = None,
    ) -> None:
        n = len(chain.order)
        # One dict, set at once (the class refuses attribute assignment): a
        # control step makes one of these. J_e^T and J_B^T are views of the walk,
        # made when first read.
        object.__setattr__(
            self,
            "__dict__",
            {
                "_qv": q,
                "_chain": chain,
                "_walk": walk,
                "_n": n,
                "_audit_cond": audit_condition,
                "n_task": chain.n_task,
            },
        )

    @property
    def q(self) -> FloatArray:  # noqa: D102 - documented on the base
        v = self.__dict__["_qv"]
        if type(v) is not np.ndarray or v.flags.writeable:
            v = np.array(v, dtype=float)
            v.setflags(write=False)
            self.__dict__["_qv"] = v
        return v  # type: ignore[no-any-return]

    @property
    def n(self) -> int:  # noqa: D102
        return self.__dict__["_n"]  # type: ignore[no-any-return]

    @property
    def independent(self) -> tuple[int, ...]:  # noqa: D102
        return self.__dict__["_chain"].independent  # type: ignore[no-any-return]

    @property
    def dependent(self) -> tuple[int, ...]:  # noqa: D102
        return self.__dict__["_chain"].dependent  # type: ignore[no-any-return]

    @property
    def _known_audit_condition(self) -> float | None:
        return self.__dict__["_audit_cond"]  # type: ignore[no-any-return]

    @property
    def _JeT(self) -> FloatArray:
        d = self.__dict__
        v = d.get("_JeT")
        if v is None:
            n = d["_n"]
            v = d["_JeT"] = d["_walk"][: 3 * n].reshape(n, 3)
        return v  # type: ignore[no-any-return]

    @property
    def _JBT(self) -> FloatArray:
        d = self.__dict__
        v = d.get("_JBT")
        if v is None:
            n = d["_n"]
            v = d["_JBT"] = d["_walk"][3 * n : 6 * n].reshape(n, 3)
        return v  # type: ignore[no-any-return]

    def _part(self, start: int, stop: int) -> FloatArray:
        """``walk[start * n : stop * n]`` (the poses past ``8 n``)."""
        n = self.__dict__["_n"]
        part: FloatArray = self.__dict__["_walk"][start * n : stop * n]
        return part

    @lazy
    def x_e(self) -> FloatArray:  # noqa: D102
        n = self.__dict__["_n"]
        return _ro(self.__dict__["_walk"][8 * n : 8 * n + 3])

    @lazy
    def x_b(self) -> FloatArray:  # noqa: D102
        n = self.__dict__["_n"]
        return _ro(self.__dict__["_walk"][8 * n + 3 :])

    @lazy
    def p_e(self) -> FloatArray:  # noqa: D102
        return _ro(self.x_e[:2])

    @lazy
    def p_b(self) -> FloatArray:  # noqa: D102
        return _ro(self.x_b[:2])

    @lazy
    def joints(self) -> FloatArray:  # noqa: D102
        out = np.empty((self.n, 2))
        order = list(self.__dict__["_chain"].order)
        out[order, 0] = self._part(6, 7)
        out[order, 1] = self._part(7, 8)
        out.setflags(write=False)
        return out

    def __repr__(self) -> str:
        return f"PlanarKinematics(q={np.array2string(self.q, precision=4)})"


def _ro(a: FloatArray) -> FloatArray:
    v: FloatArray = a.view()
    v.setflags(write=False)
    return v


def gv_condition(c: Chain, JeT: Sequence[Sequence[float]]) -> float:
    """``G_v``'s Frobenius condition from the walk's rows of :math:`J_e^T` (floats).

    The condition of a matrix is its transpose's: ``G_v^T`` is the rows of
    :math:`J_e^T` of the dependent joints.
    """
    return float(cond3([JeT[d] for d in c.dependent]))


def planar_kinematics(
    c: Chain, q: list[float], *, condition_limit: float = G_V_CONDITION_LIMIT
) -> PlanarKinematics:
    """:class:`PlanarKinematics` at ``q`` (already validated, a list of floats).

    Raises
    ------
    SingularConfigurationError
        If ``G_v`` is singular (condition number above ``condition_limit``).
    """
    w = walk(c, q, math.cos, math.sin)
    cond = gv_condition(c, w[4])
    if not cond <= condition_limit:
        raise SingularConfigurationError(
            "G_v", cond if math.isfinite(cond) else math.inf, condition_limit
        )
    return PlanarKinematics(q, c, pack_walk(w))
