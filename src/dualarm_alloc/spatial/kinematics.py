r"""The kinematics of one configuration of a spatial robot, the planar one's sibling.

Made by :meth:`SpatialDualArm.kinematics <dualarm_alloc.SpatialDualArm.kinematics>`
from Pinocchio's frame Jacobians with the chain held at O (see
:mod:`dualarm_alloc.spatial.model`). Twists are ``(v, omega)`` of a frame's
origin in world (clamp) axes; wrenches ``(f, m)`` likewise.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .._validate import FloatArray
from ..robot import Kinematics, lazy

__all__ = ["SpatialKinematics", "rotation_log"]


def frozen(a: FloatArray) -> FloatArray:
    """``a``, made read-only."""
    a.setflags(write=False)
    return a


def rotation_log(R: FloatArray) -> FloatArray:
    """The rotation vector of ``R`` (axis times angle) [rad]."""
    c = max(-1.0, min(1.0, 0.5 * (float(np.trace(R)) - 1.0)))
    w = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    angle = math.acos(c)
    s = math.sin(angle)
    out: FloatArray
    if s > 1e-7:
        out = np.asarray(w * (angle / (2.0 * s)), dtype=float)
        return out
    if c > 0.0:  # near the identity: first order
        out = np.asarray(0.5 * w, dtype=float)
        return out
    # Near pi: the axis from the symmetric part.
    B = 0.5 * (R + np.eye(3))
    axis = np.sqrt(np.maximum(np.diag(B), 0.0))
    k = int(np.argmax(axis))
    axis = B[:, k] / max(axis[k], 1e-300)
    axis /= np.linalg.norm(axis)
    if float(w @ axis) < 0.0:
        axis = -axis
    out = axis * angle
    return out


class SpatialKinematics(Kinematics):
    r"""The kinematics of one configuration of a :class:`~dualarm_alloc.SpatialDualArm`.

    Every attribute of :class:`~dualarm_alloc.Kinematics`, and:

    Attributes
    ----------
    X_e, X_b : (4, 4) ndarray
        Homogeneous poses of the tool frame and of the frame at B (vehicle
        axes) in the world (clamp) frame [m].
    R_b : (3, 3) ndarray
        Vehicle axes in world axes (columns).

    Notes
    -----
    ``x_e`` and ``x_b`` are ``(p, rotation vector)`` [m, rad]; ``joints`` is
    (n, 3), every joint frame's origin; ``dependent`` the six clamp-arm
    joints nearest the clamp (by default). ``robot`` is the
    :class:`~dualarm_alloc.SpatialDualArm` that made it (its joint order, and
    its joint frames, read for ``joints``).
    """

    X_e: FloatArray
    X_b: FloatArray

    def __init__(
        self,
        q: FloatArray,
        robot: Any,
        JeT: FloatArray,
        JBT: FloatArray,
        X_e: FloatArray,
        X_b: FloatArray,
        audit_condition: float | None = None,
    ) -> None:
        # One dict, set at once: this runs every control step.
        object.__setattr__(
            self,
            "__dict__",
            {
                "_qv": frozen(q),
                "_robot": robot,
                "_JeT": JeT,
                "_JBT": JBT,
                "X_e": frozen(X_e),
                "X_b": frozen(X_b),
                "_audit_cond": audit_condition,
                "n_task": robot.n_task,
            },
        )

    @property
    def q(self) -> FloatArray:  # noqa: D102 - documented on the base
        return self.__dict__["_qv"]  # type: ignore[no-any-return]

    @property
    def n(self) -> int:  # noqa: D102
        return int(self.__dict__["_JeT"].shape[0])

    @property
    def independent(self) -> tuple[int, ...]:  # noqa: D102
        return self.__dict__["_robot"].independent  # type: ignore[no-any-return]

    @property
    def dependent(self) -> tuple[int, ...]:  # noqa: D102
        return self.__dict__["_robot"].dependent  # type: ignore[no-any-return]

    @property
    def _JeT(self) -> FloatArray:
        return self.__dict__["_JeT"]  # type: ignore[no-any-return]

    @property
    def _JBT(self) -> FloatArray:
        return self.__dict__["_JBT"]  # type: ignore[no-any-return]

    @property
    def _known_audit_condition(self) -> float | None:
        return self.__dict__["_audit_cond"]  # type: ignore[no-any-return]

    @lazy
    def J_e(self) -> FloatArray:  # noqa: D102 - a read-only view of J_e^T's transpose
        return frozen(self._JeT.T)

    @lazy
    def J_B(self) -> FloatArray:  # noqa: D102
        return frozen(self._JBT.T)

    @lazy
    def p_e(self) -> FloatArray:  # noqa: D102
        return frozen(self.X_e[:3, 3].copy())

    @lazy
    def p_b(self) -> FloatArray:  # noqa: D102
        return frozen(self.X_b[:3, 3].copy())

    @lazy
    def R_b(self) -> FloatArray:  # noqa: D102 - documented on the class
        return frozen(self.X_b[:3, :3].copy())

    @lazy
    def joints(self) -> FloatArray:  # noqa: D102
        return frozen(self.__dict__["_robot"]._joint_positions(self.q))

    @property
    def x_e(self) -> FloatArray:
        """The tool pose as ``(p_E, rotation vector)`` [m, rad] (world axes)."""
        return np.concatenate((self.p_e, rotation_log(self.X_e[:3, :3])))

    @property
    def x_b(self) -> FloatArray:
        """The pose of the frame at B as ``(p_B, rotation vector)`` [m, rad]."""
        return np.concatenate((self.p_b, rotation_log(self.R_b)))

    def __repr__(self) -> str:
        return f"SpatialKinematics(q={np.array2string(self.q, precision=4)})"
