r"""Statics of the closed chain: the wrench audit and a free-body check.

Joint equilibrium of the chain held at O, with rigid grasps at O and E
(docs/design.md, Sect. 3):

.. math::

    \tau = J_e^T w_e - J_B^T (w_d + s)                                  \tag{S}

Given :math:`\tau` and :math:`w_d`, (S) fixes :math:`(w_e, s)`: that is the
audit. :func:`free_body_audit` finds the same wrenches without any Jacobian,
from the equilibrium of every link under its pin forces.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from . import _validate as check
from ._fast.small import lu_solve
from ._validate import FloatArray
from .dynamics import at_rest, motion_arrays
from .exceptions import GeometryError
from .kinematics import chain_points
from .model import DualArm
from .result import Audit
from .robot import AUDIT_CONDITION_LIMIT, Kinematics, as_robot

if TYPE_CHECKING:
    from .dynamics.tree import InertialLoad
    from .robot import Robot

__all__ = [
    "audit",
    "clamp_wrench",
    "free_body_audit",
    "move_wrench",
    "require_auditable",
    "transport",
]


def transport(at: ArrayLike, to: ArrayLike | None = None) -> FloatArray:
    r"""The matrix that moves a wrench's moment from ``at`` to ``to``.

    :math:`m_{to} = m_{at} + r \times f` with :math:`r = at - to`: planar
    ``[[1, 0, 0], [0, 1, 0], [-r_y, r_x, 1]]``, spatial ``[[I, 0], [[r]_x, I]]``.
    ``at`` is ``(2,)`` or ``(3,)`` (or a batch ``(N, 2)``, ``(N, 3)``, giving
    ``(N, d, d)``); ``to`` defaults to O [m].
    """
    r = np.asarray(at, dtype=float)
    if to is not None:
        r = r - np.asarray(to, dtype=float)
    k = r.shape[-1]
    d = 3 if k == 2 else 6
    out = np.zeros((*r.shape[:-1], d, d))
    idx = np.arange(d)
    out[..., idx, idx] = 1.0
    if k == 2:
        out[..., 2, 0] = -r[..., 1]
        out[..., 2, 1] = r[..., 0]
    else:
        x, y, z = r[..., 0], r[..., 1], r[..., 2]
        out[..., 3, 1], out[..., 3, 2] = -z, y
        out[..., 4, 0], out[..., 4, 2] = z, -x
        out[..., 5, 0], out[..., 5, 1] = -y, x
    return out


def _apply(T: FloatArray, w: FloatArray) -> FloatArray:
    """``T @ w`` for one wrench or row by row for a batch."""
    out: FloatArray = T @ w if w.ndim == 1 else np.einsum("nij,nj->ni", T, w)
    return out


def move_wrench(w: ArrayLike, at: ArrayLike, to: ArrayLike) -> FloatArray:
    r"""Express a wrench about another point: :math:`m_{to} = m_{at} + (at - to) \times f`.

    Parameters
    ----------
    w : (3,) or (6,) array_like, or a batch (N, 3) or (N, 6)
        Planar ``(f_x, f_y, m)`` or spatial ``(f, m)`` wrench with its moment
        about ``at`` [N, N·m].
    at, to : (2,) or (3,) array_like (or batches)
        Old and new reference points [m].

    Returns
    -------
    ndarray
        The same wrench with its moment about ``to``.
    """
    return _apply(transport(at, to), np.asarray(w, dtype=float))


def clamp_wrench(
    p_b: ArrayLike, p_e: ArrayLike, w_e: FloatArray, s: FloatArray, w_d: FloatArray
) -> FloatArray:
    r"""The wrench on the clamp at O from the balance of the whole robot, moment about O.

    :math:`w_O = T(p_B)\,(w_d + s) - T(p_E)\,w_e` [N, N·m], :func:`transport` to O:
    the one formula of :math:`w_O`, for one configuration or a batch, and
    for the clamp's capacity rows of the QP.
    """
    return _apply(transport(p_b), w_d + s) - _apply(transport(p_e), w_e)


def _kin(robot: Robot, q: ArrayLike | Kinematics) -> Kinematics:
    as_robot(robot)
    return q if isinstance(q, Kinematics) else robot.kinematics(q)


def audit(
    robot: Robot,
    q: ArrayLike | Kinematics,
    tau: ArrayLike,
    w_d: ArrayLike,
    *,
    qd: ArrayLike | None = None,
    qdd: ArrayLike | None = None,
    water: ArrayLike | None = None,
    load: InertialLoad | None = None,
) -> Audit:
    r"""The wrenches that ``tau`` and the disturbance produce in the closed chain.

    Solves :math:`[J_e^T,\ -J_B^T]\,[w_e;\ s] = \tau + J_B^T w_d` (least squares
    for more than ``2 d`` joints, where the residual is reported) and closes the
    balance :math:`w_O = (w_d + s)|_O - w_e|_O`.

    While the robot moves (``qd`` and ``qdd``), its inertial load
    (:func:`dualarm_alloc.dynamics.inertial_load`) enters both: (S) with
    :math:`\tau - \tau_\text{in}`, and the clamp carries the momentum rate too,
    :math:`w_O = (w_d + s - Q_B)|_O - w_e|_O`; ``s`` is then the platform
    wrench still needed for the vehicle to follow the motion.

    Parameters
    ----------
    robot : DualArm or SpatialDualArm
        The robot.
    q : (n,) array_like or Kinematics
        Configuration [rad], or its prepared kinematics.
    tau : (n,) array_like
        Joint torques, in the robot's joint order [N·m].
    w_d : (d,) array_like
        Disturbance wrench on the platform at B, ``d = robot.dim``
        (3: ``(f_x, f_y, m)``; 6: ``(f, m)`` in world axes) [N, N·m].
    qd, qdd : (n,) array_like, optional
        The joints' rates and accelerations along the loop [rad/s, rad/s²].
    water : (2,) or (3,) array_like, optional
        The water's velocity in world axes, for the added mass [m/s].
    load : InertialLoad, optional
        The motion's load, where the caller has it (instead of ``qd``, ``qdd``).

    Returns
    -------
    Audit
        ``w_e`` (on the environment, about E), ``s`` (on the platform, about B),
        ``w_O`` (on the clamp, about O).

    Raises
    ------
    GeometryError
        For fewer than ``2 d`` joints, where (S) does not fix ``(w_e, s)``.
    SingularConfigurationError
        If ``[J_e^T, -J_B^T]`` is singular at ``q``.
    """
    kin = _kin(robot, q)
    n = kin.n
    d = robot.dim
    t = check.vector("tau", tau, n)
    wd = check.vector("w_d", w_d, d)
    _require_joints(n, d)
    if load is None:
        motion = motion_arrays(robot, qd, qdd, water)
        if motion is None:
            motion = at_rest(robot)  # its weight in the water, where it counts
        if motion is not None:
            load = robot.inertial_load(kin.q, *motion)
    JeT, JBT = kin._JeT, kin._JBT
    rhs = t + JBT @ wd
    if load is not None:
        rhs = rhs - load.tau
        wd = wd - load.wrench_b  # the clamp carries the momentum rate too
    res = 0.0
    if _square_blocks(robot):
        # (S) is block triangular for d task and d clamp joints (B does not move
        # with the task arm): the task rows fix w_e, the clamp rows then s.
        require_auditable(robot, kin)
        w_e = lu_solve(JeT[:d], rhs[:d])
        s = lu_solve(JBT[d:], JeT[d:] @ w_e - rhs[d:])
    else:
        x, resid = solve_audit(statics_matrix(kin.J_e, kin.J_B), rhs)
        w_e, s, res = x[:d], x[d:], float(resid)
    return Audit(w_e=w_e, s=s, w_O=clamp_wrench(kin.p_b, kin.p_e, w_e, s, wd), residual=res)


def _square_blocks(robot: Robot) -> bool:
    """``d`` task and ``d`` clamp joints: (S) is square and block triangular."""
    d = robot.dim
    return robot.n_task == d and robot.n_clamp == d


def _require_joints(n: int, d: int) -> None:
    if n < 2 * d:
        raise GeometryError(
            "joints",
            f"the audit needs at least {2 * d} joints to fix (w_e, s); this robot has {n}",
        )


def statics_matrix(J_e: FloatArray, J_B: FloatArray) -> FloatArray:
    """:math:`[J_e^T, -J_B^T]` of (S): ``(n, 2 d)``, or ``(N, n, 2 d)`` for a batch."""
    return np.concatenate((np.swapaxes(J_e, -1, -2), -np.swapaxes(J_B, -1, -2)), axis=-1)


def solve_audit(M: FloatArray, rhs: FloatArray) -> tuple[FloatArray, FloatArray | float]:
    """Solve (S) for ``(w_e, s)`` by the SVD of ``M``, one configuration or a batch.

    Least squares for more than ``2 d`` joints (the residual norm is returned);
    the condition number comes from the same SVD.

    Raises
    ------
    SingularConfigurationError
        If ``M``'s condition number exceeds :data:`AUDIT_CONDITION_LIMIT`
        (for a batch, the message names the first such row).
    """
    U, S, Vt = np.linalg.svd(M, full_matrices=False)
    with np.errstate(divide="ignore", invalid="ignore"):
        cond = S[..., 0] / S[..., -1]
    check.well_conditioned(cond, "[J_e^T, -J_B^T]", AUDIT_CONDITION_LIMIT)
    coef = (np.swapaxes(U, -1, -2) @ rhs[..., None])[..., 0] / S
    x: FloatArray = (np.swapaxes(Vt, -1, -2) @ coef[..., None])[..., 0]
    resid = np.linalg.norm((M @ x[..., None])[..., 0] - rhs, axis=-1)
    return x, resid if np.ndim(resid) else float(resid)


def require_auditable(robot: Robot, kin: Kinematics) -> None:
    """Raise where the audit of ``kin`` would be singular, without computing it.

    Raises
    ------
    GeometryError
        For fewer than ``2 d`` joints.
    SingularConfigurationError
        If ``[J_e^T, -J_B^T]`` (or, for ``d`` task and ``d`` clamp joints, one
        of its diagonal blocks) is singular at this configuration
        (:attr:`Kinematics.audit_condition <dualarm_alloc.Kinematics.audit_condition>`
        above :data:`~dualarm_alloc.robot.AUDIT_CONDITION_LIMIT`).
    """
    _require_joints(kin.n, robot.dim)
    check.well_conditioned(kin.audit_condition, "[J_e^T, -J_B^T]", AUDIT_CONDITION_LIMIT)


def free_body_audit(robot: DualArm, q: ArrayLike, tau: ArrayLike, w_d: ArrayLike) -> Audit:
    """The audit by link-by-link free-body equilibrium, without Jacobians.

    Each body (clamp hand, every link, the platform, task hand) is in
    equilibrium under its pin forces, the joint torques on both sides of each
    joint, the grasp wrenches at O and E, and ``w_d + s`` at B. Unknowns: the
    pin force of every joint, the grasp wrench at O, ``w_e`` and ``s``; all
    moments are taken about O. Used by the tests as an independent check of
    :func:`audit`.

    Parameters
    ----------
    robot : DualArm
        The robot.
    q : (n,) array_like
        Configuration [rad].
    tau : (n,) array_like
        Joint torques, paper order [N·m].
    w_d : (3,) array_like
        Disturbance wrench on the platform at B [N, N, N·m].

    Returns
    -------
    Audit
        As :func:`audit`; ``residual`` is the norm of the unbalanced body
        equations.
    """
    n = as_robot(robot).n_joints
    if not isinstance(robot, DualArm):
        raise GeometryError(
            "robot",
            "free_body_audit walks the planar chain; for a robot from a URDF, check the "
            "audit against MuJoCo or a joint-by-joint balance instead",
        )
    qv = check.vector("q", q, n)
    t = check.vector("tau", tau, n)
    wd = check.vector("w_d", w_d, 3)
    order, sign = robot.chain.order, robot.chain.sign
    points, _, x_b = chain_points(robot.chain, qv)
    nc = robot.n_clamp
    b = x_b[:2]
    e = points[n]
    n_body, n_unk = n + 1, 2 * n + 9
    A = np.zeros((3 * n_body, n_unk))
    rhs = np.zeros(3 * n_body)
    i_RO, i_we, i_s = 2 * n, 2 * n + 3, 2 * n + 6

    def force(body: int, col: int, p: FloatArray, scale: float) -> None:
        # Force unknowns (col, col+1) applied at p on body, moments about O.
        r = 3 * body
        A[r, col] += scale
        A[r + 1, col + 1] += scale
        A[r + 2, col] += -p[1] * scale
        A[r + 2, col + 1] += p[0] * scale

    for k in range(n):  # pin k joins body k (inboard) and body k+1 (outboard)
        force(k + 1, 2 * k, points[k], 1.0)
        force(k, 2 * k, points[k], -1.0)
        torque = sign[k] * t[order[k]]
        rhs[3 * (k + 1) + 2] -= torque
        rhs[3 * k + 2] += torque
    # Ground on the clamp hand at O (moment about O).
    force(0, i_RO, np.zeros(2), 1.0)
    A[2, i_RO + 2] += 1.0
    # The environment pushes back on the task hand with -w_e at E.
    force(n, i_we, e, -1.0)
    A[3 * n + 2, i_we + 2] += -1.0
    # The platform carries s (unknown) and w_d (known) at B.
    r = 3 * nc
    force(nc, i_s, b, 1.0)
    A[r + 2, i_s + 2] += 1.0
    rhs[r : r + 2] -= wd[:2]
    rhs[r + 2] -= wd[2] + b[0] * wd[1] - b[1] * wd[0]

    x, *_ = np.linalg.lstsq(A, rhs, rcond=None)
    res = float(np.linalg.norm(A @ x - rhs))
    sol = np.asarray(x, dtype=np.float64)
    return Audit(
        w_e=sol[i_we : i_we + 3], s=sol[i_s : i_s + 3], w_O=-sol[i_RO : i_RO + 3], residual=res
    )
