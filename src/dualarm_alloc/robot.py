r"""What every robot and its kinematics give the allocators and the audit.

Two serial arms leave the vehicle: the clamping arm ends at O, held rigidly by
the fixed structure; the task arm ends at the tool point E. Two siblings
implement the base classes here:

- the planar robot of the paper, :class:`~dualarm_alloc.DualArm` with its
  :class:`~dualarm_alloc.kinematics.PlanarKinematics` (wrenches
  ``(f_x, f_y, m)``, ``dim == 3``);
- robots read from a URDF, :class:`~dualarm_alloc.SpatialDualArm` with its
  :class:`~dualarm_alloc.spatial.SpatialKinematics` (wrenches
  ``(f_x, f_y, f_z, m_x, m_y, m_z)``, ``dim == 6``).

The allocators read only what is declared here. With the chain held at O,
:math:`J_e` and :math:`J_B` (``dim x n``) map joint rates to the twists of E
and of B, and the statics of the closed chain are

.. math::

    \tau = J_e^T w_e - J_B^T (w_d + s).                               \tag{S}
"""

from __future__ import annotations

import abc
from collections.abc import Callable
from typing import Any, ClassVar, Generic, TypeVar, overload

import numpy as np
from numpy.typing import ArrayLike

from ._validate import FloatArray
from .exceptions import InputError, SingularConfigurationError

__all__ = [
    "AUDIT_CONDITION_LIMIT",
    "G_V_CONDITION_LIMIT",
    "Kinematics",
    "Robot",
    "as_robot",
    "lazy",
]

T = TypeVar("T")


class lazy(Generic[T]):
    """A value computed on first read and kept in the instance, as ``functools.cached_property``.

    Without its lock: Python 3.11's ``cached_property`` takes an ``RLock`` on
    every first read, which costs more than the values a control step reads.
    The kinematics are made per call and read by one thread.
    """

    def __init__(self, fn: Callable[[Any], T]) -> None:
        self.fn = fn
        self.name = fn.__name__
        self.__doc__ = fn.__doc__

    def __set_name__(self, owner: type, name: str) -> None:
        self.name = name

    @overload
    def __get__(self, obj: None, cls: type | None = None) -> lazy[T]: ...

    @overload
    def __get__(self, obj: object, cls: type | None = None) -> T: ...

    def __get__(self, obj: object | None, cls: type | None = None) -> T | lazy[T]:
        if obj is None:
            return self
        value = obj.__dict__[self.name] = self.fn(obj)
        return value


#: Largest condition number of ``G_v`` accepted before the configuration is
#: called singular (a typed :class:`SingularConfigurationError`, never a damped
#: guess). Beyond it ``G_v^{-1} G_u`` keeps fewer than 8 of the 16 significant
#: digits of a double: a torque computed there would be noise in its last
#: half. The number tested is the Frobenius-norm condition, at most ``d`` times
#: the 2-norm one.
G_V_CONDITION_LIMIT = 1e8
#: Largest condition number of the statics matrix ``[J_e^T, -J_B^T]`` (or of
#: its diagonal blocks) for which the audit is trusted; beyond it the split of
#: a torque into contact and platform wrenches is not fixed by the statics.
AUDIT_CONDITION_LIMIT = 1e8


class Kinematics(abc.ABC):
    r"""Everything the allocators need about one configuration of a robot.

    Made by ``robot.kinematics(q)``; pass it instead of ``q`` to the
    allocators and the audit to avoid computing it again. Immutable, its
    arrays read-only; each is made when first read.

    Attributes
    ----------
    q : (n,) ndarray
        Joints in the robot's order [rad, m].
    n : int
        Number of joints.
    dim : int
        Wrench dimension (3 planar, 6 spatial).
    J_e, J_B : (dim, n) ndarray
        Jacobians of E and of B with the chain held at O (``J_B`` is zero in
        the task-arm columns).
    x_e, x_b : (dim,) ndarray
        Poses of the tool at E and of the platform at B (planar
        ``(x, y, theta)``; spatial position and rotation vector) [m, rad].
    p_e, p_b : ndarray
        Positions of E and B [m].
    joints : (n, 2) or (n, 3) ndarray
        Position of every joint [m].
    independent, dependent : tuple of int
        The joints whose rates are free and the ``dim`` whose rates follow
        through the loop.
    G_u, G_v : ndarray
        The columns of ``J_e`` of the independent (``dim x (n - dim)``) and
        the dependent (``dim x dim``) joints.
    Gamma : (n, n - dim) ndarray
        :math:`\Gamma = [I; -G_v^{-1} G_u]`, re-ordered to the joint order;
        it spans :math:`\mathrm{null}(J_e)`.
    J_b : (dim, n - dim) ndarray
        :math:`J_b = J_B \Gamma`.
    audit_condition : float
        The condition number of (S)'s matrix :math:`[J_e^T, -J_B^T]` (of its
        two diagonal blocks where each arm has ``dim`` joints): the audit is
        trusted up to :data:`AUDIT_CONDITION_LIMIT`.
    """

    #: Joints of the task arm (the first ``n_task`` of ``q``); set by each sibling.
    n_task: int

    def __setattr__(self, name: str, value: object) -> None:
        raise AttributeError(f"{type(self).__name__} is immutable: cannot set {name!r}")

    # -- what each sibling computes ------------------------------------------

    @property
    @abc.abstractmethod
    def q(self) -> FloatArray:
        """Joints [rad, m]."""

    @property
    @abc.abstractmethod
    def n(self) -> int:
        """Number of joints."""

    @property
    @abc.abstractmethod
    def independent(self) -> tuple[int, ...]:
        """The independent joints."""

    @property
    @abc.abstractmethod
    def dependent(self) -> tuple[int, ...]:
        """The dependent joints."""

    @property
    @abc.abstractmethod
    def _JeT(self) -> FloatArray:
        """``J_e^T`` (n x dim), C-contiguous, for the compiled kernels."""

    @property
    @abc.abstractmethod
    def _JBT(self) -> FloatArray:
        """``J_B^T`` (n x dim), C-contiguous."""

    @property
    @abc.abstractmethod
    def x_e(self) -> FloatArray:
        """Pose of E."""

    @property
    @abc.abstractmethod
    def x_b(self) -> FloatArray:
        """Pose of B."""

    @property
    @abc.abstractmethod
    def p_e(self) -> FloatArray:
        """Position of E [m]."""

    @property
    @abc.abstractmethod
    def p_b(self) -> FloatArray:
        """Position of B [m]."""

    @property
    @abc.abstractmethod
    def joints(self) -> FloatArray:
        """Position of every joint [m]."""

    @property
    @abc.abstractmethod
    def _known_audit_condition(self) -> float | None:
        """The audit's condition where whoever made this object computed it, else None."""

    # -- written once, for every robot ---------------------------------------

    @property
    def dim(self) -> int:  # noqa: D102 - documented on the class
        return int(self._JeT.shape[1])

    @lazy
    def J_e(self) -> FloatArray:  # noqa: D102
        return _frozen(np.ascontiguousarray(self._JeT.T))

    @lazy
    def J_B(self) -> FloatArray:  # noqa: D102
        return _frozen(np.ascontiguousarray(self._JBT.T))

    @lazy
    def G_u(self) -> FloatArray:  # noqa: D102
        return _frozen(self.J_e[:, list(self.independent)])

    @lazy
    def G_v(self) -> FloatArray:  # noqa: D102
        return _frozen(self.J_e[:, list(self.dependent)])

    @lazy
    def Gamma(self) -> FloatArray:  # noqa: D102
        from ._fast.conditions import frobenius_condition

        cond = frobenius_condition(self.G_v)
        if not cond <= G_V_CONDITION_LIMIT:
            raise SingularConfigurationError("G_v", cond, G_V_CONDITION_LIMIT)
        ind, m = list(self.independent), len(self.independent)
        gam = np.zeros((self.n, m))
        gam[ind, np.arange(m)] = 1.0
        gam[list(self.dependent)] = -np.linalg.solve(self.G_v, self.G_u)
        return _frozen(gam)

    @lazy
    def J_b(self) -> FloatArray:  # noqa: D102
        return _frozen(self.J_B @ self.Gamma)

    @lazy
    def audit_condition(self) -> float:  # noqa: D102
        known = self._known_audit_condition
        if known is not None:
            return known
        from ._fast.conditions import audit_condition

        return audit_condition(self._JeT, self._JBT, self.n_task)


class Robot(abc.ABC):
    """What every robot model gives the allocators and the audit.

    :class:`~dualarm_alloc.DualArm` is the planar model of the paper; robots
    read from a URDF are :class:`~dualarm_alloc.SpatialDualArm`.

    Attributes
    ----------
    dim : int
        Wrench dimension: 3 for a planar robot ``(f_x, f_y, m)``, 6 for a
        spatial one ``(f_x, f_y, f_z, m_x, m_y, m_z)``.
    n_joints, n_task, n_clamp : int
        All joints (the order of ``q`` and ``tau``), the task (tool) arm's and
        the clamping arm's.
    dependent : tuple of int
        The ``dim`` joints whose rates follow from the others through the loop.
    hydrodynamics : Hydrodynamics or None
        The vehicle's added mass, damping and buoyancy (the dynamics'); ``None``: none.
    gravity : Gravity or None
        The robot's weight in the water: with one, every allocation and audit
        carries every link's net weight; ``None`` (the default): neutral buoyancy.
    """

    dim: ClassVar[int]
    dependent: Any
    hydrodynamics: Any = None
    gravity: Any = None

    @property
    @abc.abstractmethod
    def n_joints(self) -> int:
        """All joints: the order of ``q`` and ``tau``."""

    @property
    @abc.abstractmethod
    def n_task(self) -> int:
        """Joints of the task (tool) arm."""

    @property
    @abc.abstractmethod
    def n_clamp(self) -> int:
        """Joints of the clamping arm."""

    @abc.abstractmethod
    def kinematics(self, q: ArrayLike) -> Kinematics:
        """Poses and Jacobians at ``q`` (the chain held at O)."""

    def inertial_load(self, q: ArrayLike, qd: FloatArray, qdd: FloatArray,
                      water: FloatArray | None) -> Any:  # fmt: skip
        """The closed chain's inertial load (:func:`dualarm_alloc.dynamics.inertial_load`).

        ``qd``, ``qdd`` and ``water`` are checked arrays. A robot without a
        dynamic model raises :class:`NotImplementedError`.
        """
        raise NotImplementedError(f"{type(self).__name__} has no dynamic model")

    def closed_inertia(self, q: ArrayLike) -> FloatArray:
        """The closed chain's joint-space inertia at ``q`` (n x n, SPD) [kg·m², kg].

        The tree's inertia along the loop, the vehicle's added mass included
        (:meth:`dualarm_alloc.dynamics.tree.ClosedTree.inertia`). A robot
        without a dynamic model raises :class:`NotImplementedError`.
        """
        raise NotImplementedError(f"{type(self).__name__} has no dynamic model")


def as_robot(value: Any, field: str = "robot") -> Robot:
    """``value`` if it is a robot model, else an :class:`InputError` naming ``field``."""
    if not isinstance(value, Robot):
        raise InputError(
            field, f"expected a DualArm or a SpatialDualArm, got {type(value).__name__}"
        )
    return value


def _frozen(a: FloatArray) -> FloatArray:
    a.setflags(write=False)
    return a
