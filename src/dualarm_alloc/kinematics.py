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
"""

from __future__ import annotations

import math
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np

from ._small import Mat3, cond3, inv3_floats, readonly
from ._validate import FloatArray, IntArray
from .exceptions import GeometryError, SingularConfigurationError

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
    _chain: tuple[list[int], list[float], list[float]]
    _xe: list[float]
    _xb: list[float]
    _Je: list[list[float]]
    _JB: list[list[float]]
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
    def J_e(self) -> FloatArray:  # noqa: D102
        return _array(self._Je)

    @cached_property
    def J_B(self) -> FloatArray:  # noqa: D102
        return _array(self._JB)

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
        At, Bt, cond, transposes = self._statics_blocks
        if At is None or Bt is None or cond > AUDIT_CONDITION_LIMIT:
            raise SingularConfigurationError("[J_e^T, -J_B^T]", cond, AUDIT_CONDITION_LIMIT)
        return tuple(_array(b) for b in (At, Bt, *transposes))  # type: ignore[return-value]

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
    if robot._is_33:
        return _kinematics_33(robot, q.tolist(), condition_limit)
    return _kinematics_general(robot, q, condition_limit)


def _kinematics_general(robot: DualArm, q: FloatArray, condition_limit: float) -> Kinematics:
    """:func:`compute_kinematics` for any chain: the walk from O as a loop."""
    order, sign, lengths = robot._layout_lists
    n, nc = len(order), robot.n_clamp
    ql = q.tolist()
    cos, sin = math.cos, math.sin
    # Walk the chain from O: joint positions, then the outboard link angles.
    px, py, phi = 0.0, robot.clamp_hand, 0.0
    xs, ys = [0.0] * n, [0.0] * n
    pb = 0.0
    for k in range(n):
        xs[k] = px
        ys[k] = py
        phi += sign[k] * ql[order[k]]
        if k == nc - 1:
            pb = phi
        px += lengths[k] * cos(phi)
        py += lengths[k] * sin(phi)
    ex, ey = px, py
    fb = robot.b_fraction * robot.platform
    bx = xs[nc - 1] + fb * cos(pb)
    by = ys[nc - 1] + fb * sin(pb)
    # Columns sigma_k [-(x_y - p_y), x_x - p_x, 1], placed in the paper's order.
    J0, J1, J2 = [0.0] * n, [0.0] * n, [0.0] * n
    B0, B1, B2 = [0.0] * n, [0.0] * n, [0.0] * n
    for k in range(n):
        j, sg = order[k], sign[k]
        yk, xk = ys[k], xs[k]
        J0[j] = (yk - ey) * sg
        J1[j] = (ex - xk) * sg
        J2[j] = sg
        if k < nc:
            B0[j] = (yk - by) * sg
            B1[j] = (bx - xk) * sg
            B2[j] = sg
    Je, JB = [J0, J1, J2], [B0, B1, B2]
    dep, ind = robot._indices
    Gv = [[row[d] for d in dep] for row in Je]
    Gv_inv, cond = inv3_floats(Gv)
    if Gv_inv is None or cond > condition_limit:
        raise SingularConfigurationError("G_v", cond, condition_limit)
    return Kinematics(
        q,
        ind,
        dep,
        chain=(order, xs, ys),
        x_e=[ex, ey, phi + math.pi],
        x_b=[bx, by, pb],
        J_e=Je,
        J_B=JB,
        G_v_inv=Gv_inv,
        n_task=robot.n_task,
    )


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


def prepare_33(robot: DualArm, ql: list[float], condition_limit: float) -> Prepared33:
    """Walk a 3 + 3 chain on floats: joints, poses, the statics blocks and their inverses.

    The same walk as :func:`_kinematics_general` (tested equal to it),
    unrolled on locals: this is the paper's robot, and a control step starts
    here. :func:`kinematics_from_33` makes the :class:`Kinematics` of it.

    Raises
    ------
    SingularConfigurationError
        If ``G_v`` is singular (condition above ``condition_limit``).
    """
    q0, q1, q2, q3, q4, q5 = ql
    c1, c2, plat, t2, t1, hand, y0, fb = robot._walk_33
    cos, sin = math.cos, math.sin
    # From O: clamp joints 3, 4, 5 (counter-clockwise), then task joints 2, 1, 0.
    x0 = 0.0
    a = q3
    x1, y1 = x0 + c1 * cos(a), y0 + c1 * sin(a)
    a += q4
    x2, y2 = x1 + c2 * cos(a), y1 + c2 * sin(a)
    a += q5
    pb = a
    ca, sa = cos(a), sin(a)
    x3, y3 = x2 + plat * ca, y2 + plat * sa
    bx, by = x2 + fb * ca, y2 + fb * sa
    a -= q2
    x4, y4 = x3 + t2 * cos(a), y3 + t2 * sin(a)
    a -= q1
    x5, y5 = x4 + t1 * cos(a), y4 + t1 * sin(a)
    a -= q0
    ex, ey = x5 + hand * cos(a), y5 + hand * sin(a)
    # Rows of J_e^T and J_B^T, sigma_k [-(y - y_k), x - x_k, 1] (task joints sigma = -1).
    JeT_t = ((ey - y5, x5 - ex, -1.0), (ey - y4, x4 - ex, -1.0), (ey - y3, x3 - ex, -1.0))
    JeT_c = ((y0 - ey, ex - x0, 1.0), (y1 - ey, ex - x1, 1.0), (y2 - ey, ex - x2, 1.0))
    JBT_c = ((y0 - by, bx - x0, 1.0), (y1 - by, bx - x1, 1.0), (y2 - by, bx - x2, 1.0))
    # G_v's inverse is made when Gamma is first read; its condition is checked now.
    dep = robot._indices[0]
    if dep == (3, 4, 5):  # G_v = J_{e,c}
        cond = cond3(JeT_c)
    else:
        Je = _je_rows_33(JeT_t, JeT_c)
        cond = cond3([[row[d] for d in dep] for row in Je])
    if cond > condition_limit:
        raise SingularConfigurationError("G_v", cond, condition_limit)
    At, c_a = inv3_floats(JeT_t)
    Bt, c_b = inv3_floats(JBT_c)
    return (
        (x0, x1, x2, x3, x4, x5),
        (y0, y1, y2, y3, y4, y5),
        [ex, ey, a + math.pi],
        [bx, by, pb],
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


def kinematics_from_33(robot: DualArm, ql: list[float], prep: Prepared33) -> Kinematics:
    """The :class:`Kinematics` of a walk made by :func:`prepare_33`."""
    xs, ys, x_e, x_b, JeT_t, JeT_c, JBT_c, At, Bt, cond = prep
    m0, m1, m2 = JBT_c
    JB = [
        [0.0, 0.0, 0.0, m0[0], m1[0], m2[0]],
        [0.0, 0.0, 0.0, m0[1], m1[1], m2[1]],
        [0.0, 0.0, 0.0, 1.0, 1.0, 1.0],
    ]
    dep, ind = robot._indices
    kin = Kinematics(
        ql,
        ind,
        dep,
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


def _kinematics_33(robot: DualArm, ql: list[float], condition_limit: float) -> Kinematics:
    """:func:`compute_kinematics` for three task and three clamp joints."""
    return kinematics_from_33(robot, ql, prepare_33(robot, ql, condition_limit))
