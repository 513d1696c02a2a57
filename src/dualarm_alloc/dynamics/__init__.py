r"""The robot in motion: the closed chain's inverse dynamics, the vehicle's added mass included.

A static allocation answers: which torques deliver ``f_e`` and balance
``w_d`` with the robot at rest? Moving, the robot's own inertia, the
vehicle's (which the closed chain drags along) and the water's added mass
ask for more. :func:`inertial_load` finds it at one instant, for joint rates
``qd`` and accelerations ``qdd`` along the closed loop: the torque
:math:`\tau_\text{in}` that (S) gains,

.. math::

    \tau = J_e^T w_e - J_B^T (w_d + s) + \tau_\text{in},

and the rate of the whole robot's momentum, which the clamp carries
(:mod:`.tree`). Pinocchio does the rigid-body dynamics (the extra ``urdf``):
a URDF robot's masses and inertias as the URDF gives them, the planar robot's
from its :class:`~dualarm_alloc.model.LinkMasses` (:mod:`.planar`). Damping and
the current's drag stay in ``w_d``, as in the statics: the caller computes them
from the state; ``water`` only sets the velocity the added mass acts relative to.

Every method takes the motion (``allocate(..., qd=, qdd=, water=)``): with
:math:`\tau_\text{in}` in (S), ``none``, ``paper``, ``exact`` and ``qp``
deliver their wrench at the tool and the planned acceleration of the vehicle
while the robot moves; ``qd = qdd = 0`` is the static answer, to the bit.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from .. import _validate as check
from ..exceptions import InputError
from .tree import ClosedTree, InertialLoad

if TYPE_CHECKING:
    from ..robot import Robot

__all__ = ["ClosedTree", "InertialLoad", "at_rest", "inertial_load", "motion_arrays"]


def motion_arrays(
    robot: Robot, qd: ArrayLike | None, qdd: ArrayLike | None, water: ArrayLike | None
) -> tuple[Any, Any, Any] | None:
    """``(qd, qdd, water)`` checked, or ``None`` where no motion is given (the statics).

    Raises
    ------
    InputError
        For one of ``qd``, ``qdd`` without the other, a wrong length, a
        non-finite or complex entry, or ``water`` without a motion.
    """
    if qd is None and qdd is None:
        if water is not None:
            raise InputError("water", "the water velocity needs the motion (qd and qdd)")
        return None
    if qd is None or qdd is None:
        missing = "qd" if qd is None else "qdd"
        raise InputError(missing, "the motion needs both qd and qdd (zeros for none)")
    n, k = robot.n_joints, 2 if robot.dim == 3 else 3
    if (
        check.is_f64_vector(qd, n)
        and check.is_f64_vector(qdd, n)
        and (water is None or check.is_f64_vector(water, k))
    ):  # the common case, every entry checked at once (vector's rule)
        values = qd.tolist() + qdd.tolist() + ([] if water is None else water.tolist())
        if check.in_range_list(values):
            return qd.copy(), qdd.copy(), None if water is None else water.copy()
    v = check.vector("qd", qd, n)
    a = check.vector("qdd", qdd, n)
    w = None if water is None else check.vector("water", water, k)
    return v, a, w


def inertial_load(
    robot: Robot,
    q: ArrayLike,
    qd: ArrayLike,
    qdd: ArrayLike,
    *,
    water: ArrayLike | None = None,
) -> InertialLoad:
    """The inertial load of ``robot`` at ``q`` moving with ``qd`` and ``qdd`` along its loop.

    Parameters
    ----------
    robot : DualArm or SpatialDualArm
        The robot, with its masses and its vehicle's hydrodynamics
        (``robot.hydrodynamics``; ``None``: no added mass).
    q, qd, qdd : (n,) array_like
        Joints, rates and accelerations [rad, rad/s, rad/s²; m for prismatic].
        The rates must keep the loop closed (``J_e qd`` is the tool's twist);
        the vehicle's follow from the held clamp.
    water : (2,) or (3,) array_like, optional
        The water's velocity in world axes [m/s] (planar: its x and y): the
        added mass acts on the vehicle's velocity relative to it.

    Returns
    -------
    InertialLoad
        ``tau`` (the torque the motion adds to (S)), ``wrench_b`` (the robot's
        momentum rate at B, world axes), the vehicle's twist and acceleration.

    Raises
    ------
    InputError
        For a malformed ``q``, ``qd``, ``qdd`` or ``water``.
    ExtraNotInstalled
        Without Pinocchio (``pip install 'dualarm_alloc[urdf]'``).
    """
    m = motion_arrays(robot, qd, qdd, water)
    assert m is not None  # for mypy: both given
    out: InertialLoad = robot.inertial_load(q, *m)
    return out


def at_rest(robot: Robot) -> tuple[Any, Any, None] | None:
    """A robot at rest: ``(0, 0, None)`` where its weight in the water counts, else ``None``.

    With a :class:`~dualarm_alloc.hydrodynamics.Gravity` on the robot every
    allocation and audit carries its net weight, the robot at rest included.
    """
    if getattr(robot, "gravity", None) is None:
        return None
    z = np.zeros(robot.n_joints)
    return z, z.copy(), None


def zero_motion(load: InertialLoad) -> bool:
    """The load of a robot at rest: every entry exactly zero (the statics hold to the bit)."""
    return not (np.count_nonzero(load.tau) or np.count_nonzero(load.wrench_b))
