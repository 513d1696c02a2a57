"""The planar robot: a closed chain clamp - arm - platform - arm - task point.

:class:`DualArm` holds the geometry (docs/design.md, Sect. 1) and is the entry point to
the kinematics (:meth:`DualArm.kinematics`) and to loop closure
(:meth:`DualArm.close_loop`). Lengths are in metres, angles in radians. Its
sibling for robots read from a URDF is :class:`dualarm_alloc.SpatialDualArm`;
both implement :class:`dualarm_alloc.robot.Robot`.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from functools import cached_property
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike

from . import _validate as check
from ._newton import newton
from ._validate import FloatArray
from .exceptions import ConvergenceError, GeometryError, InputError, UnreachablePoseError
from .hydrodynamics import RHO_SEA, Gravity, Hydrodynamics
from .kinematics import (
    Chain,
    PlanarKinematics,
    chain_points,
    make_chain,
    planar_kinematics,
    reach_rows,
    walk,
    wrap_angle,
)
from .robot import G_V_CONDITION_LIMIT, Robot

__all__ = ["DualArm", "LinkMasses", "VehicleBox", "walks_chain"]


@dataclass(frozen=True)
class LinkMasses:
    """The planar robot's inertia, lumped: a mass at every joint and each hand, and the hull.

    The dynamics (:mod:`dualarm_alloc.dynamics`) and the MuJoCo model
    (:class:`~dualarm_alloc.sim.planar.PlanarSim`) both read these numbers.

    Parameters
    ----------
    joint : float
        Mass at every joint's axis [kg] (a motor and its housing).
    joint_inertia : float
        Its moment of inertia about the axis [kg·m²].
    hand : float
        Mass of each hand, at its midpoint [kg].
    hand_inertia : float
        Its moment of inertia about its centre [kg·m²].
    hull_density : float
        The hull's mass is this density times the vehicle box's volume, at the
        box's centre, with the box's moment of inertia about its centre [kg/m³].
        The default, sea water, makes it neutrally buoyant.
    """

    joint: float = 2.0
    joint_inertia: float = 1e-2
    hand: float = 2.0
    hand_inertia: float = 1e-2
    hull_density: float = RHO_SEA

    def __post_init__(self) -> None:
        for name in ("joint", "hand", "hull_density"):
            object.__setattr__(self, name, check.scalar(name, getattr(self, name), positive=True))
        for name in ("joint_inertia", "hand_inertia"):
            v = check.scalar(name, getattr(self, name))
            if v < 0:
                raise InputError(name, f"a moment of inertia must be non-negative, got {v}")
            object.__setattr__(self, name, v)

    def hull(self, box: VehicleBox) -> tuple[float, float]:
        """``(mass, moment of inertia about its centre)`` of the hull [kg, kg·m²]."""
        m = self.hull_density * box.width * box.length * box.height
        return m, m * (box.width**2 + box.length**2) / 12.0


@dataclass(frozen=True)
class VehicleBox:
    """The vehicle hull, a box whose front face carries both shoulders.

    Parameters
    ----------
    width : float
        Extent along the platform link (J6 to J3) [m]. Paper: 0.30.
    length : float
        Extent perpendicular to the platform link, in the plane [m]. Paper: 0.80.
    height : float
        Extent out of the plane [m]. Paper: 0.30.
    offset : float
        Signed distance from B to the box centre along the platform link's
        left normal (the link direction turned by +90 deg) [m]. The default
        +0.40 puts the centre half a length behind the front face, on the
        side away from the arms in the paper's configurations (the shoulders
        sit on the front face).
    """

    width: float = 0.30
    length: float = 0.80
    height: float = 0.30
    offset: float = 0.40

    def __post_init__(self) -> None:
        for name in ("width", "length", "height"):
            object.__setattr__(self, name, check.length(f"vehicle.{name}", getattr(self, name)))
        object.__setattr__(self, "offset", check.scalar("vehicle.offset", self.offset))


@dataclass(frozen=True)
class DualArm(Robot):
    """A dual-arm robot forming a planar closed chain with its platform.

    Parameters
    ----------
    clamp_hand : float
        ``r_o``, the rigid clamping hand from O along +y to the first clamp
        joint [m].
    clamp_links : sequence of float
        Links of the clamping arm from the clamp outward (paper: ``r_3, r_4``).
        An arm of ``k`` joints has ``k - 1`` links; the last clamp joint is a
        shoulder and carries the platform link [m].
    platform : float
        ``r_b``, the platform link between the two shoulders [m].
    task_links : sequence of float
        Links of the task arm from the task hand inward (paper: ``r_1, r_2``)
        [m].
    task_hand : float
        ``r_e``, the rigid task hand ending at E [m].
    b_fraction : float
        Where B lies on the platform link, from the clamp-arm shoulder
        (0.5 = midpoint).
    vehicle : VehicleBox
        The hull that the current pushes on.
    masses : LinkMasses
        The lumped inertia of the joints, the hands and the hull.
    hydrodynamics : Hydrodynamics, optional
        The hull's added mass (3 x 3: surge along the platform link, sway
        along its left normal, yaw), about B in the platform link's axes;
        :meth:`paper` gives the box's (:meth:`Hydrodynamics.box
        <dualarm_alloc.hydrodynamics.Hydrodynamics.box>`). ``None``: none.
    gravity : Gravity, optional
        The robot's weight in the water, in its plane (``Gravity((g_x, g_y))``):
        every link's net weight joins every allocation and audit. ``None`` (the
        default): neutral buoyancy, weight and buoyancy cancel.
    dependent : sequence of int, optional
        The three dependent joints (paper order, 0-based). Default: the three
        clamp joints nearest the clamp, or, for a shorter clamping arm, all of
        its joints and the innermost task joints.

    Examples
    --------
    >>> robot = DualArm.paper()
    >>> robot.n_joints, robot.dependent
    (6, (3, 4, 5))
    """

    clamp_hand: float
    clamp_links: Sequence[float]
    platform: float
    task_links: Sequence[float]
    task_hand: float
    b_fraction: float = 0.5
    vehicle: VehicleBox = field(default_factory=VehicleBox)
    dependent: Sequence[int] | None = None
    masses: LinkMasses = field(default_factory=LinkMasses)
    hydrodynamics: Hydrodynamics | None = None
    gravity: Gravity | None = None
    _n: int = field(init=False, repr=False, compare=False)
    chain: Chain = field(init=False, repr=False, compare=False)
    #: Cache slot: the Pinocchio tree of the dynamics, built when first needed.
    _tree: Any = field(init=False, repr=False, compare=False, default=None)
    dim: ClassVar[int] = 3
    #: :meth:`SpatialDualArm.from_urdf <dualarm_alloc.SpatialDualArm.from_urdf>`, so
    #: that every robot can be made from this class; the package attaches it.
    from_urdf: ClassVar[Callable[..., Robot]]

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "clamp_hand", check.length("clamp_hand", self.clamp_hand))
        set_(self, "platform", check.length("platform", self.platform))
        set_(self, "task_hand", check.length("task_hand", self.task_hand))
        for name in ("clamp_links", "task_links"):
            links = tuple(getattr(self, name))
            set_(self, name, tuple(check.length(f"{name}[{i}]", v) for i, v in enumerate(links)))
        frac = check.scalar("b_fraction", self.b_fraction)
        if not 0.0 <= frac <= 1.0:
            raise GeometryError("b_fraction", f"must lie in [0, 1], got {frac}")
        set_(self, "b_fraction", frac)
        if not isinstance(self.vehicle, VehicleBox):
            raise InputError("vehicle", f"expected a VehicleBox, got {type(self.vehicle)}")
        if not isinstance(self.masses, LinkMasses):
            raise InputError("masses", f"expected a LinkMasses, got {type(self.masses)}")
        hyd = self.hydrodynamics
        if hyd is not None and (not isinstance(hyd, Hydrodynamics) or hyd.dim != 3):
            raise InputError(
                "hydrodynamics", f"expected a planar (3 x 3) Hydrodynamics, got {hyd!r}"
            )
        grav = self.gravity
        if grav is not None and (not isinstance(grav, Gravity) or grav.vector.shape != (2,)):
            raise InputError("gravity", f"expected a planar Gravity (2-vector), got {grav!r}")
        n = self.n_task + self.n_clamp
        if n < 4:
            raise GeometryError("joints", f"a closed chain needs at least 4 joints, got {n}")
        dep = self._default_dependent() if self.dependent is None else tuple(self.dependent)
        if (
            len(dep) != 3
            or len(set(dep)) != 3
            or not all(isinstance(i, (int, np.integer)) and 0 <= i < n for i in dep)
        ):
            raise InputError(
                "dependent", f"expected 3 distinct joint indices in [0, {n}), got {dep}"
            )
        set_(self, "dependent", tuple(sorted(int(i) for i in dep)))
        # Read by every allocation: kept as plain attributes, not recomputed.
        set_(self, "_n", n)
        set_(
            self,
            "chain",
            make_chain(
                self.clamp_hand,
                self.clamp_links,  # type: ignore[arg-type]
                self.platform,
                self.task_links,  # type: ignore[arg-type]
                self.task_hand,
                frac,
                self.dependent,  # type: ignore[arg-type]
            ),
        )

    def _default_dependent(self) -> tuple[int, ...]:
        nt, nc = self.n_task, self.n_clamp
        clamp = list(range(nt, nt + min(nc, 3)))
        task = list(range(nt - 1, nt - 1 - (3 - len(clamp)), -1))
        return tuple(sorted(clamp + task))

    # -- construction --------------------------------------------------------

    @classmethod
    def paper(cls, **overrides: Any) -> DualArm:
        """The paper's 3 + 3 robot (Sect. 4.1): lengths 0.1/0.3/0.2/0.25/0.2/0.3/0.1 m.

        With the default masses (2 kg at every joint and each hand, a neutrally
        buoyant hull) and the hull's added mass (:meth:`Hydrodynamics.box
        <dualarm_alloc.hydrodynamics.Hydrodynamics.box>` of the vehicle box).
        """
        base: dict[str, Any] = dict(
            clamp_hand=0.10,
            clamp_links=(0.30, 0.20),
            platform=0.25,
            task_links=(0.30, 0.20),
            task_hand=0.10,
        )
        base.update(overrides)
        if "hydrodynamics" not in base:
            box = base.get("vehicle", VehicleBox())
            base["hydrodynamics"] = hull_added_mass(box)
        return cls(**base)

    def scaled(self, factor: float) -> DualArm:
        """The paper's size factor: every arm length times ``factor``.

        The platform link and the vehicle box belong to the vehicle and are
        kept, as in the paper's Fig. 7 ("the same mobile platform").
        """
        f = check.scalar("factor", factor, positive=True)
        return replace(
            self,
            clamp_hand=self.clamp_hand * f,
            clamp_links=tuple(v * f for v in self.clamp_links),
            task_links=tuple(v * f for v in self.task_links),
            task_hand=self.task_hand * f,
        )

    # -- sizes ---------------------------------------------------------------

    @property
    def n_task(self) -> int:
        """Joints of the task arm."""
        return len(self.task_links) + 1

    @property
    def n_clamp(self) -> int:
        """Joints of the clamping arm."""
        return len(self.clamp_links) + 1

    @property
    def n_joints(self) -> int:
        """All joints."""
        return self._n

    @cached_property
    def independent(self) -> tuple[int, ...]:
        """The joints that are not dependent, in paper order."""
        dep = set(self.dependent or ())
        return tuple(i for i in range(self.n_joints) if i not in dep)

    # -- kinematics ----------------------------------------------------------

    def kinematics(
        self, q: ArrayLike, *, condition_limit: float = G_V_CONDITION_LIMIT
    ) -> PlanarKinematics:
        """Positions, poses and all Jacobians at ``q``.

        Parameters
        ----------
        q : (n,) array_like
            Joint angles, paper order [rad].
        condition_limit : float
            Largest accepted condition number of ``G_v``.

        Raises
        ------
        InputError
            If ``q`` has the wrong shape or a non-finite entry.
        SingularConfigurationError
            If ``G_v`` is singular at ``q``.
        """
        ql = check.floats("q", q, self.n_joints)
        return planar_kinematics(self.chain, ql, condition_limit=condition_limit)

    def inertial_load(self, q: ArrayLike, qd: FloatArray, qdd: FloatArray,
                      water: FloatArray | None) -> Any:  # fmt: skip
        """The closed chain's inertial load (:func:`dualarm_alloc.dynamics.inertial_load`).

        The robot as a Pinocchio tree (:mod:`dualarm_alloc.dynamics.planar`),
        built once; ``wrench_b`` in world axes.
        """
        from .dynamics.planar import planar_load

        return planar_load(self, check.vector("q", q, self.n_joints), qd, qdd, water)

    def closed_inertia(self, q: ArrayLike) -> FloatArray:
        """The closed chain's joint-space inertia at ``q``, added mass included [kg·m²]."""
        from .dynamics.planar import planar_inertia

        return planar_inertia(self, check.vector("q", q, self.n_joints))

    def task_pose(self, q: ArrayLike) -> FloatArray:
        """Task-hand pose ``(x_E, y_E, theta_e)`` at ``q`` [m, m, rad]."""
        qv = check.vector("q", q, self.n_joints)
        return chain_points(self.chain, qv)[1]

    def task_jacobian(self, q: ArrayLike) -> FloatArray:
        """``J_e`` alone, without the closed-loop quantities (3 x n)."""
        qv = check.vector("q", q, self.n_joints)
        JeT = walk(self.chain, qv.tolist(), math.cos, math.sin)[4]
        J: FloatArray = np.array(JeT).T
        return J

    def loop_residual(self, q: ArrayLike, x_e: ArrayLike) -> FloatArray:
        """Loop-closure residual ``g(q) = fk_E(q) - x_e`` (Eq. 4), angle wrapped."""
        g = self.task_pose(q) - check.vector("x_e", x_e, 3)
        g[2] = float(wrap_angle(g[2]))
        return g

    def reach(self, q: ArrayLike, x_e: ArrayLike) -> tuple[float, float, float]:
        """How far apart the dependent sub-chain's ends are, and what it spans.

        With the independent joints of ``q`` held and the hand at ``x_e``, the
        chain up to the first dependent joint and the chain from the last one
        to E are rigid, and so are the two bodies between the dependent
        joints. The loop closes iff ``lo <= d <= hi``.

        Returns
        -------
        d, lo, hi : float
            Distance to span and the reachable interval [m].
        """
        qv = check.vector("q", q, self.n_joints)
        xe = check.vector("x_e", x_e, 3)
        d, lo, hi = reach_rows(self.chain, qv[None], xe[None])
        return float(d[0]), float(lo[0]), float(hi[0])

    def close_loop(
        self,
        q0: ArrayLike,
        x_e: ArrayLike,
        *,
        tol: float = 1e-12,
        max_iter: int = 50,
    ) -> FloatArray:
        """Solve the dependent joints so that the hand sits at ``x_e`` (Eq. 4).

        Newton's method on :math:`g(q) = 0` in the dependent joints, with the
        independent joints of ``q0`` held; ``q0``'s dependent entries are the
        initial guess and select the branch (elbow up or down).

        Parameters
        ----------
        q0 : (n,) array_like
            Independent joint angles and the initial guess for the dependent
            ones [rad].
        x_e : (3,) array_like
            Task-hand pose ``(x_E, y_E, theta_e)`` [m, m, rad].
        tol : float
            Convergence threshold on ``|g|_inf`` [m and rad].
        max_iter : int
            Newton iterations allowed.

        Returns
        -------
        (n,) ndarray
            The closed configuration.

        Raises
        ------
        UnreachablePoseError
            If no value of the dependent joints closes the loop.
        ConvergenceError
            If Newton does not reach ``tol`` (for instance at a singular
            ``G_v``, or from a guess across a singularity).
        """
        q: FloatArray = check.vector("q0", q0, self.n_joints).copy()
        xe = check.vector("x_e", x_e, 3)
        d, lo, hi = self.reach(q, xe)
        slack = 1e-12 * max(1.0, hi)
        if d > hi + slack or d < lo - slack:
            raise UnreachablePoseError(
                f"task-hand pose {xe} is out of reach: the dependent joints "
                f"{self.dependent} must span {d:.6g} m but can span [{lo:.6g}, {hi:.6g}] m",
                distance=d,
                reach=(lo, hi),
            )
        dep = list(self.chain.dependent)
        q, g, iterations = newton(
            lambda x: self.loop_residual(x, xe),
            lambda x: self.task_jacobian(x)[:, dep],
            q,
            tol=tol,
            max_iter=max_iter,
            free=dep,
        )
        if np.max(np.abs(g)) <= tol:
            return q
        raise ConvergenceError(
            f"Newton did not close the loop in {iterations} iterations: |g| = "
            f"{np.linalg.norm(g):.3g} (tol {tol:g}); G_v may be singular here",
            residual=float(np.linalg.norm(g)),
            iterations=iterations,
        )


def walks_chain(robot: object) -> bool:
    """A planar robot whose kinematics are its chain's walk (the compiled code walks it).

    A subclass of :class:`DualArm` with kinematics of its own is not walked for
    it: its own ``kinematics`` is called.
    """
    return isinstance(robot, DualArm) and type(robot).kinematics is DualArm.kinematics


def hull_added_mass(box: VehicleBox) -> Hydrodynamics:
    """The planar hull's added mass about B, in the platform link's axes.

    :meth:`Hydrodynamics.box <dualarm_alloc.hydrodynamics.Hydrodynamics.box>` of
    the vehicle box: ``width`` along the link (x), ``length`` along its left
    normal (y), the centre ``offset`` along y.
    """
    return Hydrodynamics.box((box.width, box.length, box.height), centre=(0.0, box.offset))
