r"""The paper's task: an arc followed in contact, and the joint motion along it.

The tool point E follows an arc of radius :math:`R` through the centre angle
:math:`\Delta\varphi` in :math:`T` seconds at constant speed, the hand kept
normal to the surface (paper Sect. 4.1). With :math:`\varphi` the polar angle
of E about the arc's centre, the hand points along :math:`\varphi` for a
convex surface (the hand outside the cylinder) and along
:math:`\varphi + \pi` for a concave one.

The task wrench (what the tool exerts on the work piece) is a tangential force
along the direction of motion, a normal force into the surface and a moment.

The joint motion (paper: "minimizes the variation of all joint angles") is,
at each step, the closed configuration nearest to the previous one:

.. math::

    q_{k+1} = \arg\min_q \|q - q_k\|^2 \quad\text{s.t.}\quad fk_E(q) = x_e(t_{k+1}),

solved by Gauss–Newton on the constraint: :math:`q \leftarrow q_k + J_e^+
\big(J_e (q - q_k) - g(q)\big)`, whose fixed points satisfy the first-order
conditions of the least-distance problem.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .. import _validate as check
from .._newton import newton
from .._validate import FloatArray
from ..exceptions import ConvergenceError, InputError
from ..kinematics import walk, wrap_angle
from ..model import DualArm

__all__ = ["ArcTask", "follow_path", "park_path", "vehicle_step"]


@dataclass(frozen=True)
class ArcTask:
    """The arc task of paper Sect. 4.1.

    Parameters
    ----------
    radius : float
        Arc radius [m]. Paper: 0.1.
    angle : float
        Centre angle swept [rad]. Paper: pi/2.
    duration : float
        Time to sweep it [s]. Paper: 10.
    tangential, normal, moment : float
        Task wrench: force along the motion [N] (paper 50), force into the
        surface [N] (paper 0), moment [N·m] (paper 0).
    surface : {"convex", "concave"}
        Which side of the surface the hand is on.
    direction : {1, -1}
        Counter-clockwise (+1) or clockwise (-1) about the arc centre.
    """

    radius: float = 0.1
    angle: float = math.pi / 2
    duration: float = 10.0
    tangential: float = 50.0
    normal: float = 0.0
    moment: float = 0.0
    surface: str = "convex"
    direction: int = 1

    def __post_init__(self) -> None:
        check.length("radius", self.radius)
        check.scalar("angle", self.angle, positive=True)
        check.scalar("duration", self.duration, positive=True)
        for name in ("tangential", "normal", "moment"):
            check.scalar(name, getattr(self, name))
        if self.surface not in ("convex", "concave"):
            raise InputError("surface", f"expected 'convex' or 'concave', got {self.surface!r}")
        if self.direction not in (1, -1):
            raise InputError("direction", f"expected 1 or -1, got {self.direction!r}")

    def _offset(self) -> float:
        return 0.0 if self.surface == "convex" else math.pi

    def poses(self, start: FloatArray, t: FloatArray) -> FloatArray:
        """Task-hand poses ``(x_E, y_E, theta_e)`` at times ``t``, starting at ``start``.

        The arc's centre is placed so that ``start`` lies on it with the hand
        normal to the surface.
        """
        phi0 = float(start[2]) - self._offset()
        centre = start[:2] - self.radius * np.array([math.cos(phi0), math.sin(phi0)])
        phi = phi0 + self.direction * self.angle * np.clip(t / self.duration, 0.0, 1.0)
        out = np.empty((t.shape[0], 3))
        out[:, 0] = centre[0] + self.radius * np.cos(phi)
        out[:, 1] = centre[1] + self.radius * np.sin(phi)
        out[:, 2] = phi + self._offset()
        return out

    def wrenches(self, poses: FloatArray) -> FloatArray:
        """Task wrench on the work piece at each pose [N, N, N·m]."""
        phi = poses[:, 2] - self._offset()
        tangent = self.direction * np.column_stack((-np.sin(phi), np.cos(phi)))
        into = -np.column_stack((np.cos(poses[:, 2]), np.sin(poses[:, 2])))  # away from the hand
        out = np.empty_like(poses)
        out[:, :2] = self.tangential * tangent + self.normal * into
        out[:, 2] = self.moment
        return out

    def centre(self, start: FloatArray) -> FloatArray:
        """Centre of the arc for the start pose ``start`` [m]."""
        phi0 = float(start[2]) - self._offset()
        out: FloatArray = start[:2] - self.radius * np.array([math.cos(phi0), math.sin(phi0)])
        return out


def min_change_step(
    robot: DualArm,
    q_prev: FloatArray,
    target: FloatArray,
    *,
    tol: float = 1e-12,
    max_iter: int = 30,
) -> FloatArray:
    """The closed configuration nearest to ``q_prev`` with the hand at ``target``.

    Raises
    ------
    ConvergenceError
        If the constraint is not met to ``tol`` (a singular ``J_e`` or an
        unreachable target).
    """
    q: FloatArray = q_prev.copy()
    g = robot.loop_residual(q, target)
    for _ in range(max_iter):
        if float(np.max(np.abs(g))) <= tol:
            return q
        J = robot.task_jacobian(q)
        rhs = J @ (q - q_prev) - g
        q = np.asarray(q_prev + J.T @ np.linalg.solve(J @ J.T, rhs), dtype=np.float64)
        g = robot.loop_residual(q, target)
    if float(np.max(np.abs(g))) <= tol:
        return q
    raise ConvergenceError(
        f"the minimum-change step did not close the loop: |g| = {np.linalg.norm(g):.3g}",
        residual=float(np.linalg.norm(g)),
        iterations=max_iter,
    )


def follow_path(robot: DualArm, q0: FloatArray, poses: FloatArray) -> FloatArray:
    """Joint trajectory along ``poses`` by minimum-change steps from ``q0``.

    ``q0`` is first closed on ``poses[0]`` by the same step.

    Returns
    -------
    (N, n) ndarray
        One closed configuration per pose.
    """
    out = np.empty((poses.shape[0], robot.n_joints))
    q = min_change_step(robot, check.vector("q0", q0, robot.n_joints), poses[0])
    out[0] = q
    for k in range(1, poses.shape[0]):
        q = min_change_step(robot, q, poses[k])
        out[k] = q
    return out


def vehicle_step(
    robot: DualArm,
    q_prev: FloatArray,
    target: FloatArray,
    x_b: FloatArray,
    *,
    tol: float = 1e-12,
    max_iter: int = 50,
) -> FloatArray:
    """The closed configuration with the hand at ``target`` and the vehicle's B at ``x_b``.

    Newton's method from ``q_prev`` (which selects the branch) on the six
    equations ``fk_E(q) = target`` and ``x_b(q) = x_b``, with the Jacobian
    ``[J_e; J_B]`` of the one planar walk and a backtracking line search. With
    three joints per arm the vehicle's pose fixes the clamping arm and the
    hand's pose the task arm.

    Raises
    ------
    ConvergenceError
        If Newton does not reach ``tol``: the vehicle pose is out of the arms'
        reach from the hand's, or the step is singular.
    """
    c = robot.chain
    xe = check.vector("target", target, 3)
    xb = check.vector("x_b", x_b, 3)

    def residual(q: FloatArray) -> FloatArray:
        w = walk(c, q.tolist(), math.cos, math.sin)
        r = np.concatenate((np.subtract(w[2], xe), np.subtract(w[3], xb)))
        r[2], r[5] = wrap_angle(float(r[2])), wrap_angle(float(r[5]))
        return r

    def jacobian(q: FloatArray) -> FloatArray:
        w = walk(c, q.tolist(), math.cos, math.sin)
        return np.vstack((np.array(w[4]).T, np.array(w[5]).T))

    q0 = check.vector("q_prev", q_prev, robot.n_joints)
    q, r, _ = newton(residual, jacobian, q0, tol=tol, max_iter=max_iter)
    if float(np.max(np.abs(r))) <= tol:
        return q
    raise ConvergenceError(
        f"cannot hold the vehicle at B = {np.round(xb, 4)} with the hand at "
        f"{np.round(xe, 4)}: |g| = {np.linalg.norm(r):.3g} (out of reach or singular)",
        residual=float(np.linalg.norm(r)),
        iterations=max_iter,
    )


def park_path(robot: DualArm, q0: FloatArray, poses: FloatArray, x_b: FloatArray) -> FloatArray:
    """Joint trajectory along ``poses`` with the vehicle held at ``x_b`` (parked).

    Each configuration is :func:`vehicle_step` from the previous one, the
    first from ``q0``.
    """
    out = np.empty((poses.shape[0], robot.n_joints))
    q = check.vector("q0", q0, robot.n_joints)
    for k in range(poses.shape[0]):
        q = vehicle_step(robot, q, poses[k], x_b)
        out[k] = q
    return out
