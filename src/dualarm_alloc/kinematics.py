r"""Forward kinematics, Jacobians and the closed-loop quantities of the chain.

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

There is one forward-kinematics walk, :func:`walk`, for any joint count: it
runs on floats for one configuration (:func:`compute_kinematics`, the default
QP path's :func:`prepare_33`) and on (N,) columns for a batch
(:func:`dualarm_alloc.batch.batch_kinematics`). It reads the robot's
geometry as a :class:`Chain` of plain values, never the robot itself.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from functools import cached_property
from typing import Any, NamedTuple

import numpy as np

from ._small import Mat3, cond3, inv3_floats, readonly
from ._validate import FloatArray
from .exceptions import GeometryError, SingularConfigurationError

__all__ = ["Chain", "Kinematics", "compute_kinematics", "make_chain", "walk", "wrap_angle"]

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


def _array(value: object) -> FloatArray:
    arr = np.array(value, dtype=float)
    arr.setflags(write=False)
    return arr


class Kinematics:
    r"""Everything the allocators need about one configuration.

    Built by :meth:`DualArm.kinematics`. The chain is walked on plain floats;
    each array below is made when first read (and then kept), so a caller
    that only allocates never pays for the ones it does not use.

    Attributes
    ----------
    q : (n,) ndarray
        Joint angles in the paper's order [rad].
    n : int
        Number of joints.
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

    Every array is read-only, and so is the object.
    """

    n: int
    independent: tuple[int, ...]
    dependent: tuple[int, ...]
    # Plain floats, read by the hot path; the public arrays are made from them.
    # (A Kinematics made by from_walk has arrays first and makes the floats when read.)
    _Gv_inv: Mat3 | None
    _n_task: int

    def __init__(
        self,
        q: FloatArray | list[float],
        independent: tuple[int, ...],
        dependent: tuple[int, ...],
        *,
        chain: tuple[list[int], list[float], list[float]],
        x_e: list[float],
        x_b: list[float],
        J_e: list[list[float]],
        J_B: list[list[float]],
        G_v_inv: Mat3 | None,
        n_task: int,
    ) -> None:
        # Set through __dict__ (the class refuses attribute assignment), in one
        # dict: this runs once per control step.
        object.__setattr__(
            self,
            "__dict__",
            {
                "_q": q,
                "n": len(J_e[0]),
                "independent": independent,
                "dependent": dependent,
                "_chain": chain,
                "_xe": x_e,
                "_xb": x_b,
                "_Je": J_e,
                "_JB": J_B,
                "_Gv_inv": G_v_inv,
                "_n_task": n_task,
            },
        )

    @classmethod
    def from_walk(cls, q: FloatArray, c: Chain, walk: FloatArray) -> Kinematics:
        """The kinematics of a compiled walk (:mod:`dualarm_alloc.allocators.planar_step`).

        ``walk`` is one flat array (one array crosses back from compiled code
        faster than six): :math:`J_e^T` and :math:`J_B^T` (n x 3 each, row
        by row), the joints' x and y from O (n each), then the poses of E and
        B. ``G_v``'s condition was checked by the caller. Every part is made
        from it when first read.
        """
        kin = cls.__new__(cls)
        object.__setattr__(
            kin,
            "__dict__",
            {
                "_q": q,
                "n": q.shape[0],
                "independent": c.independent,
                "dependent": c.dependent,
                "_Gv_inv": None,
                "_n_task": c.n_task,
                "_order": c.order,
                "_walkbuf": walk,
            },
        )
        return kin

    def _walk_part(self, start: int, stop: int) -> FloatArray:
        """``walk[start * n : stop * n]`` of :meth:`from_walk` (poses past ``8 n``)."""
        n = self.n
        part: FloatArray = self.__dict__["_walkbuf"][start * n : stop * n]
        return part

    @cached_property
    def _chain(self) -> tuple[list[int], list[float], list[float]]:
        xs, ys = self._walk_part(6, 7).tolist(), self._walk_part(7, 8).tolist()
        return list(self.__dict__["_order"]), xs, ys

    @cached_property
    def _xe(self) -> list[float]:
        out: list[float] = self.__dict__["_walkbuf"][8 * self.n : 8 * self.n + 3].tolist()
        return out

    @cached_property
    def _xb(self) -> list[float]:
        out: list[float] = self.__dict__["_walkbuf"][8 * self.n + 3 :].tolist()
        return out

    @cached_property
    def _Je(self) -> list[list[float]]:
        out: list[list[float]] = self._JeT.T.tolist()
        return out

    @cached_property
    def _JB(self) -> list[list[float]]:
        out: list[list[float]] = self._JBT.T.tolist()
        return out

    @property
    def q(self) -> FloatArray:  # noqa: D102 - documented on the class
        v = self.__dict__["_q"]
        if type(v) is not np.ndarray or v.flags.writeable:
            v = self.__dict__["_q"] = readonly(v)
        return v  # type: ignore[no-any-return]

    def __setattr__(self, name: str, value: object) -> None:
        raise AttributeError(f"Kinematics is immutable: cannot set {name!r}")

    def __repr__(self) -> str:
        return f"Kinematics(q={np.array2string(self.q, precision=4)})"

    @cached_property
    def joints(self) -> FloatArray:  # noqa: D102 - documented on the class
        order, xs, ys = self._chain
        out = [[0.0, 0.0]] * len(order)
        for k, j in enumerate(order):
            out[j] = [xs[k], ys[k]]
        return _array(out)

    @cached_property
    def x_e(self) -> FloatArray:  # noqa: D102
        return _array(self._xe)

    @cached_property
    def x_b(self) -> FloatArray:  # noqa: D102
        return _array(self._xb)

    @cached_property
    def p_e(self) -> FloatArray:
        """Position of E [m]."""
        return _array(self._xe[:2])

    @cached_property
    def p_b(self) -> FloatArray:
        """Position of B [m]."""
        return _array(self._xb[:2])

    @cached_property
    def J_e(self) -> FloatArray:  # noqa: D102
        return _array(self._Je)

    @cached_property
    def J_B(self) -> FloatArray:  # noqa: D102
        return _array(self._JB)

    @cached_property
    def _JeT(self) -> FloatArray:
        """``J_e^T`` as a C-contiguous array, for the compiled kernels."""
        if "_walkbuf" in self.__dict__:
            return self._walk_part(0, 3).reshape(self.n, 3)
        rows = self.__dict__.get("_rows")  # the walk's rows of J_e^T and J_B^T, when kept
        return np.array(rows[0] if rows else list(zip(*self._Je, strict=True)), dtype=float)

    @cached_property
    def _JBT(self) -> FloatArray:
        """``J_B^T`` as a C-contiguous array, for the compiled kernels."""
        if "_walkbuf" in self.__dict__:
            return self._walk_part(3, 6).reshape(self.n, 3)
        rows = self.__dict__.get("_rows")
        return np.array(rows[1] if rows else list(zip(*self._JB, strict=True)), dtype=float)

    @cached_property
    def G_u(self) -> FloatArray:  # noqa: D102
        return _array([[row[i] for i in self.independent] for row in self._Je])

    @cached_property
    def G_v(self) -> FloatArray:  # noqa: D102
        return _array([[row[d] for d in self.dependent] for row in self._Je])

    @cached_property
    def Gamma(self) -> FloatArray:  # noqa: D102
        Je, ind, Gv_inv = self._Je, self.independent, self._Gv_inv
        if Gv_inv is None:  # the 3 + 3 walk checked only its condition
            Gv_inv, _ = inv3_floats([[row[d] for d in self.dependent] for row in Je])
            assert Gv_inv is not None  # for mypy: its condition was checked
        n, m = len(Je[0]), len(ind)
        # Identity on the independent joints, -G_v^-1 G_u on the dependent ones.
        gam = [[0.0] * m for _ in range(n)]
        for c, i in enumerate(ind):
            gam[i][c] = 1.0
        for r, d in enumerate(self.dependent):
            g0, g1, g2 = Gv_inv[r]
            row = gam[d]
            for c, i in enumerate(ind):
                row[c] = -(g0 * Je[0][i] + g1 * Je[1][i] + g2 * Je[2][i])
        return _array(gam)

    @cached_property
    def J_b(self) -> FloatArray:  # noqa: D102
        out: FloatArray = self.J_B @ self.Gamma
        out.setflags(write=False)
        return out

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
        At, Bt, _, transposes = self._check_statics_blocks()
        return tuple(_array(b) for b in (At, Bt, *transposes))  # type: ignore[return-value]

    def _check_statics_blocks(self) -> tuple[Mat3, Mat3, float, tuple[Mat3, Mat3, Mat3]]:
        """:attr:`_statics_blocks`, raising (as :attr:`blocks` does) where a block is singular."""
        out = self._statics_blocks
        At, Bt, cond, _ = out
        if At is None or Bt is None or cond > AUDIT_CONDITION_LIMIT:
            raise SingularConfigurationError("[J_e^T, -J_B^T]", cond, AUDIT_CONDITION_LIMIT)
        return out  # type: ignore[return-value]

    @property
    def _statics_blocks(self) -> tuple[Mat3 | None, Mat3 | None, float, tuple[Mat3, Mat3, Mat3]]:
        """``(J_{e,t}^{-T}, J_{B,c}^{-T}, condition, (J_{e,t}^T, J_{e,c}^T, J_{B,c}^T))``."""
        out = self.__dict__.get("_statics")
        if out is None:
            out = self.__dict__["_statics"] = self._compute_statics_blocks()
        return out

    def _compute_statics_blocks(
        self,
    ) -> tuple[Mat3 | None, Mat3 | None, float, tuple[Mat3, Mat3, Mat3]]:
        if self._n_task != 3 or len(self._Je[0]) != 6:
            raise GeometryError(
                "joints", "the statics blocks exist for three task and three clamp joints only"
            )
        (e0, e1, e2), (f0, f1, f2) = self._Je, self._JB
        JeT_t = ((e0[0], e1[0], e2[0]), (e0[1], e1[1], e2[1]), (e0[2], e1[2], e2[2]))
        JeT_c = ((e0[3], e1[3], e2[3]), (e0[4], e1[4], e2[4]), (e0[5], e1[5], e2[5]))
        JBT_c = ((f0[3], f1[3], f2[3]), (f0[4], f1[4], f2[4]), (f0[5], f1[5], f2[5]))
        At, c_a = inv3_floats(JeT_t)
        Bt, c_b = inv3_floats(JBT_c)
        return At, Bt, max(c_a, c_b), (JeT_t, JeT_c, JBT_c)


class Chain(NamedTuple):
    """What the kinematics need of a robot's geometry, as plain values.

    Built once per robot (:attr:`DualArm.chain`); the kinematics read this,
    never the robot, so they do not depend on :mod:`dualarm_alloc.model`.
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

    @property
    def n(self) -> int:
        """Number of joints."""
        return len(self.order)

    @property
    def is_33(self) -> bool:
        """Three task and three clamp joints: the paper's robot."""
        return self.n_clamp == 3 and self.n_task == 3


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
    )


#: What :func:`walk` returns: joint x and y from O, the pose of E, the pose of
#: B, and for every joint in paper order its row of J_e^T and of J_B^T (zero
#: for the task arm), each ``(d/dx, d/dy, d/dtheta)``.
Walk = tuple[
    list[Any], list[Any], tuple[Any, Any, Any], tuple[Any, Any, Any], list[Any], list[Any]
]


def walk(c: Chain, q: Sequence[Any], cos: Callable[[Any], Any], sin: Callable[[Any], Any]) -> Walk:
    r"""The chain from O at ``q``: joints, the poses of E and B, and the Jacobian rows.

    The one forward-kinematics walk of the planar model: ``q[j]`` is joint j
    (paper order) as a float, with ``math.cos``/``math.sin``, or as an (N,)
    array, with ``numpy.cos``/``numpy.sin``, for a batch. The row of joint
    ``j`` in :math:`J_e^T` is :math:`\sigma_j (y_j - y_E,\ x_E - x_j,\ 1)`,
    and likewise in :math:`J_B^T` about B for the clamp joints. The formulas
    are :func:`walk_steps`'s, which the compiled control step
    (:mod:`dualarm_alloc.allocators.planar_step`) runs as they are.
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


def compute_kinematics(
    c: Chain, q: list[float], *, condition_limit: float = G_V_CONDITION_LIMIT
) -> Kinematics:
    """Compute :class:`Kinematics` at ``q`` (already validated, a list of floats).

    Plain floats throughout, arrays built when first read: for a chain of six
    to a dozen joints numpy's per-call overhead would dominate the arithmetic.

    Raises
    ------
    SingularConfigurationError
        If ``G_v`` is singular (condition number above ``condition_limit``).
    """
    if c.is_33:
        return kinematics_from_33(c, q, prepare_33(c, q, condition_limit))
    xs, ys, x_e, x_b, JeT, JBT = walk(c, q, math.cos, math.sin)
    Je = [[r[0] for r in JeT], [r[1] for r in JeT], [r[2] for r in JeT]]
    JB = [[r[0] for r in JBT], [r[1] for r in JBT], [r[2] for r in JBT]]
    dep, ind = c.dependent, c.independent
    Gv_inv, cond = inv3_floats([[row[d] for d in dep] for row in Je])
    if Gv_inv is None or cond > condition_limit:
        raise SingularConfigurationError("G_v", cond, condition_limit)
    kin = Kinematics(
        q,
        ind,
        dep,
        chain=(list(c.order), xs, ys),
        x_e=list(x_e),
        x_b=list(x_b),
        J_e=Je,
        J_B=JB,
        G_v_inv=Gv_inv,
        n_task=c.n_task,
    )
    kin.__dict__["_rows"] = (JeT, JBT)  # the walk's rows: J_e^T and J_B^T without a transpose
    return kin


#: What :func:`prepare_33` returns: the chain walked on floats, the statics
#: blocks of (S) and their inverses, in one flat tuple (a control step reads
#: it once, so no named fields).
Prepared33 = tuple[
    tuple[float, ...],  # x of the six joints, from O
    tuple[float, ...],  # y of the six joints, from O
    list[float],  # x_e
    list[float],  # x_b
    Mat3,  # J_{e,t}^T
    Mat3,  # J_{e,c}^T
    Mat3,  # J_{B,c}^T
    Mat3 | None,  # J_{e,t}^{-T}
    Mat3 | None,  # J_{B,c}^{-T}
    float,  # condition of the worse statics block
]


def prepare_33(c: Chain, ql: list[float], condition_limit: float) -> Prepared33:
    """The walk of a 3 + 3 chain on floats, with the statics blocks and their inverses.

    :func:`walk` gives the joints, the poses and the rows of (S); here the
    blocks of (S) are inverted and ``G_v``'s condition is checked, and
    :func:`kinematics_from_33` makes the :class:`Kinematics` of it only if a
    caller needs it.

    Raises
    ------
    SingularConfigurationError
        If ``G_v`` is singular (condition above ``condition_limit``).
    """
    xs, ys, x_e, x_b, JeT, JBT = walk(c, ql, math.cos, math.sin)
    JeT_t, JeT_c, JBT_c = (JeT[0], JeT[1], JeT[2]), (JeT[3], JeT[4], JeT[5]), tuple(JBT[3:])
    # G_v's inverse is made when Gamma is first read; its condition is checked now.
    dep = c.dependent
    if dep == (3, 4, 5):  # G_v = J_{e,c}
        cond = cond3(JeT_c)
    else:
        cond = cond3([[JeT[d][r] for d in dep] for r in (0, 1, 2)])
    if cond > condition_limit:
        raise SingularConfigurationError("G_v", cond, condition_limit)
    At, c_a = inv3_floats(JeT_t)
    Bt, c_b = inv3_floats(JBT_c)
    return (
        tuple(xs),
        tuple(ys),
        list(x_e),
        list(x_b),
        JeT_t,
        JeT_c,
        JBT_c,
        At,
        Bt,
        max(c_a, c_b),
    )


def _je_rows_33(JeT_t: Mat3, JeT_c: Mat3) -> list[list[float]]:
    (r0, r1, r2), (r3, r4, r5) = JeT_t, JeT_c
    return [
        [r0[0], r1[0], r2[0], r3[0], r4[0], r5[0]],
        [r0[1], r1[1], r2[1], r3[1], r4[1], r5[1]],
        [-1.0, -1.0, -1.0, 1.0, 1.0, 1.0],
    ]


def kinematics_from_33(c: Chain, ql: list[float], prep: Prepared33) -> Kinematics:
    """The :class:`Kinematics` of a walk made by :func:`prepare_33`."""
    xs, ys, x_e, x_b, JeT_t, JeT_c, JBT_c, At, Bt, cond = prep
    m0, m1, m2 = JBT_c
    JB = [
        [0.0, 0.0, 0.0, m0[0], m1[0], m2[0]],
        [0.0, 0.0, 0.0, m0[1], m1[1], m2[1]],
        [0.0, 0.0, 0.0, 1.0, 1.0, 1.0],
    ]
    kin = Kinematics(
        ql,
        c.independent,
        c.dependent,
        chain=([3, 4, 5, 2, 1, 0], list(xs), list(ys)),
        x_e=x_e,
        x_b=x_b,
        J_e=_je_rows_33(JeT_t, JeT_c),
        J_B=JB,
        G_v_inv=None,
        n_task=3,
    )
    kin.__dict__["_statics"] = (At, Bt, cond, (JeT_t, JeT_c, JBT_c))
    return kin
