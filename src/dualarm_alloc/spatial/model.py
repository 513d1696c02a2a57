r"""Spatial dual-arm robots: the model read from a URDF and its kinematics.

Conventions (the README's "Spatial robots"):

- **World** = the clamp frame: O is its origin and its axes are the world
  axes (the fixed structure the clamping arm holds).
- **Wrenches** are ``(f_x, f_y, f_z, m_x, m_y, m_z)`` in world axes, each
  moment about its own point: ``w_e`` about E (the tool frame's origin),
  ``w_O`` about O, ``w_d`` and ``s`` about B (the vehicle frame's origin, or
  ``point_b`` in the vehicle frame).
- **Twists** are ``(v, omega)``, linear first, of a frame's origin, in world
  axes (Pinocchio's ``LOCAL_WORLD_ALIGNED``), with the chain held at O.
- **Joints** ``q``: the tool chain from the vehicle out to the tool, then the
  clamp chain from the vehicle out to the clamp (:attr:`SpatialDualArm.joint_names`).
  Continuous joints are given by their angle [rad], prismatic ones in [m].

With the tree rooted at the vehicle (a free-flyer root of twist
:math:`\nu`), the held clamp fixes :math:`\nu`:
:math:`J_{O,v}\,\nu + J_{O,q}\,\dot q = 0`. Eliminating it, every frame X of
the robot moves with the held Jacobian

.. math::

    J_X = J_{X,q} - J_{X,v}\, J_{O,v}^{-1} J_{O,q},

which gives :math:`J_e` (X = the tool) and :math:`J_B` (X = B; zero in the
tool-arm columns), both :math:`6 \times n`. The statics (S) hold unchanged:
:math:`\tau = J_e^T w_e - J_B^T (w_d + s)`.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike

from .. import _validate as check
from .._newton import check_newton
from .._validate import FloatArray
from ..exceptions import ConvergenceError, GeometryError, InputError, UnreachablePoseError
from ..hydrodynamics import Gravity, Hydrodynamics
from ..robot import Robot
from . import urdf as _urdf
from .kinematics import SpatialKinematics, frozen, rotation_log

__all__ = ["SpatialDualArm"]


class SpatialDualArm(Robot):
    """A dual-arm robot in space, read from a URDF.

    Make one with :meth:`from_urdf` (or :meth:`DualArm.from_urdf
    <dualarm_alloc.DualArm.from_urdf>`), or take the shipped work-class UVMS
    with :meth:`uvms`. The conventions are in :mod:`dualarm_alloc.spatial.model`.

    Attributes
    ----------
    dim : int
        6: wrenches ``(f, m)`` in space.
    joint_names : tuple of str
        The order of ``q`` and ``tau``: the tool chain from the vehicle out,
        then the clamp chain from the vehicle out.
    n_joints, n_task, n_clamp : int
        All joints, the tool arm's, the clamping arm's.
    dependent : tuple of int
        Six joints whose rates follow through the loop: the clamp joints
        nearest the clamp (with a shorter clamping arm, all of them and the
        innermost tool joints).
    vehicle, clamp, tool : str
        The frame names given to :meth:`from_urdf`.
    point_b : (3,) ndarray
        B in the vehicle frame [m].
    urdf : str
        The URDF text.
    """

    dim: ClassVar[int] = 6

    def __init__(self, loaded: _urdf.LoadedURDF, vehicle: str, clamp: str, tool: str,
                 point_b: FloatArray) -> None:  # fmt: skip
        self._loaded = loaded
        self._pin = _urdf.pinocchio()
        self._data = loaded.model.createData()
        self.name = loaded.name
        self.vehicle, self.clamp, self.tool = vehicle, clamp, tool
        self.point_b = frozen(np.array(point_b, dtype=float))
        self.joint_names = loaded.joint_names
        self.urdf = loaded.text
        n, nt = len(loaded.joint_names), loaded.n_task
        if n < 2 * self.dim:
            raise GeometryError(
                "joints",
                f"{n} joints on the two chains: the loop is statically indeterminate "
                f"(the audit needs at least {2 * self.dim} to fix w_e and s)",
            )
        nc = n - nt
        clamp_dep = list(range(n - 1, n - 1 - min(nc, 6), -1))
        tool_dep = list(range(0, 6 - len(clamp_dep)))
        self.dependent = tuple(sorted(clamp_dep + tool_dep))
        self.independent = tuple(i for i in range(n) if i not in set(self.dependent))
        self._n, self._nt = n, nt
        self._qpin = self._pin.neutral(loaded.model)
        cont = np.array(loaded.continuous, dtype=bool)
        iq = np.array(loaded.idx_q, dtype=np.int64)
        k = np.arange(n, dtype=np.int64)
        self._plain = np.ascontiguousarray(np.column_stack((k[~cont], iq[~cont])))
        self._cont = np.ascontiguousarray(np.column_stack((k[cont], iq[cont])))
        self._iv = np.array(loaded.idx_v, dtype=np.int64)
        self._frames = (loaded.frame_clamp, loaded.frame_tool, loaded.frame_b)
        self._lwa = self._pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        self._joint_ids = [int(loaded.model.getJointId(nm)) for nm in loaded.joint_names]
        from .._fast.held import held_jacobians, to_pinocchio  # compiled where numba is

        self._held = held_jacobians
        self._to_pinocchio = to_pinocchio
        #: The vehicle's hydrodynamics (:meth:`from_urdf`), None for none.
        self.hydrodynamics: Hydrodynamics | None = None
        #: The robot's weight in the water (:meth:`from_urdf`), None for neutral buoyancy.
        self.gravity: Gravity | None = None
        self._dyn: Any = None  # cache slot: the free-flyer tree of the dynamics

    # -- construction --------------------------------------------------------

    @classmethod
    def from_urdf(
        cls,
        source: str | os.PathLike[str],
        *,
        vehicle: str,
        clamp: str,
        tool: str,
        point_b: ArrayLike | None = None,
        hydrodynamics: Hydrodynamics | None = None,
        gravity: Gravity | None = None,
    ) -> SpatialDualArm:
        """Read a dual arm from a URDF.

        Parameters
        ----------
        source : str or path
            A path to a ``.urdf`` file, or the XML text itself.
        vehicle, clamp, tool : str
            Link (or frame) names: the vehicle body, the clamping hand held at
            O, and the tool frame whose origin is E.
        point_b : (3,) array_like, optional
            B in the vehicle frame [m]; default the vehicle frame's origin.
        hydrodynamics : Hydrodynamics, optional
            The vehicle's added mass, damping and buoyancy (6 x 6, in the
            vehicle frame about its origin), for the dynamics; ``None``: none.
        gravity : Gravity, optional
            The robot's weight in the water (``Gravity((0, 0, -9.81))`` in the
            world, the clamp's, axes; link volumes by URDF link name, the
            vehicle's buoyancy from ``hydrodynamics``): every link's net weight
            joins every allocation and audit. ``None`` (the default): neutral
            buoyancy.

        Raises
        ------
        URDFError
            (a :class:`ValueError`) Malformed XML, unknown frames, a frame not
            below the vehicle, the clamp and the tool on one chain, a joint on
            a chain that is not revolute, continuous or prismatic.
        GeometryError
            Fewer than 12 joints on the two chains (statically indeterminate).
        FileNotFoundError
            A path that does not exist.
        ExtraNotInstalled
            Without Pinocchio (``pip install 'dualarm_alloc[urdf]'``).
        """
        pb = np.zeros(3) if point_b is None else check.vector("point_b", point_b, 3)
        if hydrodynamics is not None and (
            not isinstance(hydrodynamics, Hydrodynamics) or hydrodynamics.dim != 6
        ):
            raise InputError(
                "hydrodynamics", f"expected a spatial (6 x 6) Hydrodynamics, got {hydrodynamics!r}"
            )
        if gravity is not None and (
            not isinstance(gravity, Gravity) or gravity.vector.shape != (3,)
        ):
            raise InputError("gravity", f"expected a spatial Gravity (3-vector), got {gravity!r}")
        loaded = _urdf.load(source, vehicle, clamp, tool, pb)
        out = cls(loaded, vehicle, clamp, tool, pb)
        out.hydrodynamics = hydrodynamics
        out.gravity = gravity
        return out

    @classmethod
    def uvms(cls) -> SpatialDualArm:
        """The shipped work-class UVMS: two 6-joint arms on a RexROV-class vehicle.

        The parameters and their sources are in ``dualarm_alloc/data/uvms.urdf``
        (see :mod:`dualarm_alloc.spatial.uvms`).
        """
        from . import uvms

        path = uvms.URDF_PATH
        return cls.from_urdf(
            str(path), vehicle=uvms.VEHICLE, clamp=uvms.CLAMP, tool=uvms.TOOL,
            point_b=uvms.POINT_B, hydrodynamics=Hydrodynamics.rexrov(),
        )  # fmt: skip

    def __repr__(self) -> str:
        return (
            f"SpatialDualArm({self.name!r}, vehicle={self.vehicle!r}, clamp={self.clamp!r}, "
            f"tool={self.tool!r}, n_joints={self._n})"
        )

    # -- sizes ---------------------------------------------------------------

    @property
    def n_joints(self) -> int:  # noqa: D102 - documented on the class
        return self._n

    @property
    def n_task(self) -> int:  # noqa: D102
        return self._nt

    @property
    def n_clamp(self) -> int:  # noqa: D102
        return self._n - self._nt

    @property
    def effort_limits(self) -> FloatArray:
        """The URDF's ``<limit effort>`` of every joint, in ``joint_names`` order [N·m, N].

        Raises
        ------
        URDFError
            For a joint without an effort limit, or with one of 0 or less.
        """
        return _urdf.effort_limits(self.urdf, self.joint_names)

    @property
    def continuous(self) -> tuple[bool, ...]:
        """Which joints are continuous (given by angle, unbounded)."""
        return self._loaded.continuous

    @property
    def pinocchio_model(self) -> Any:
        """The reduced Pinocchio model (free-flyer root, the two chains' joints)."""
        return self._loaded.model

    def pinocchio_configuration(self, q: ArrayLike) -> FloatArray:
        """Pinocchio's ``q`` for the library's ``q`` (vehicle at the identity)."""
        ql = check.vector("q", q, self._n)
        return self._to_pin(ql)

    def _to_pin(self, q: FloatArray) -> FloatArray:
        out: FloatArray = self._to_pinocchio(q, self._qpin, self._plain, self._cont)
        return out

    # -- kinematics ----------------------------------------------------------

    def kinematics(self, q: ArrayLike) -> SpatialKinematics:
        """Poses and held Jacobians at ``q``.

        Raises
        ------
        InputError
            If ``q`` has the wrong length or a non-finite entry.
        """
        ql = check.vector("q", q, self._n)
        pin, model, data = self._pin, self._loaded.model, self._data
        pin.computeJointJacobians(model, data, self._to_pin(ql))
        fc, fe, fb = self._frames
        place = pin.updateFramePlacement  # the three frames alone (not every frame of the URDF)
        JeT, JBT, X_e, X_b, cond = self._held(
            pin.getFrameJacobian(model, data, fc, self._lwa),
            pin.getFrameJacobian(model, data, fe, self._lwa),
            place(model, data, fc).homogeneous,
            place(model, data, fe).homogeneous,
            place(model, data, fb).homogeneous,
            self._iv,
            self._nt,
        )
        # cond: the audit's block condition, computed in the same pass (6 + 6 joints).
        return SpatialKinematics(ql, self, JeT, JBT, X_e, X_b, cond if cond >= 0.0 else None)

    def inertial_load(self, q: ArrayLike, qd: FloatArray, qdd: FloatArray,
                      water: FloatArray | None) -> Any:  # fmt: skip
        """The closed chain's inertial load (:func:`dualarm_alloc.dynamics.inertial_load`).

        On a free-flyer Pinocchio model of the same URDF (its masses and
        inertias), built once (:mod:`dualarm_alloc.dynamics.spatial`).
        """
        if self._dyn is None:
            from ..dynamics.spatial import SpatialTree

            self._dyn = SpatialTree(self, self._pin)
        return self._dyn.load(check.vector("q", q, self._n), qd, qdd, water)

    def closed_inertia(self, q: ArrayLike) -> FloatArray:
        """The closed chain's joint-space inertia at ``q``, added mass included."""
        from ..dynamics.spatial import SpatialTree

        if self._dyn is None:
            self._dyn = SpatialTree(self, self._pin)
        t = self._dyn
        out: FloatArray = t.tree.inertia(t.configuration(check.vector("q", q, self._n)))
        return out

    def _joint_positions(self, q: FloatArray) -> FloatArray:
        """Every chain joint's frame origin in the world (clamp) frame [m] (n, 3)."""
        pin, model, data = self._pin, self._loaded.model, self._data
        pin.forwardKinematics(model, data, self._to_pin(q))
        pin.updateFramePlacements(model, data)
        oMc = data.oMf[self._frames[0]]
        R, pc = np.asarray(oMc.rotation), np.asarray(oMc.translation)
        out: FloatArray = np.array(
            [R.T @ (np.asarray(data.oMi[j].translation) - pc) for j in self._joint_ids]
        )
        return out

    def tool_pose(self, q: ArrayLike) -> FloatArray:
        """The tool frame's pose in the world (clamp) frame, a 4 x 4 homogeneous matrix."""
        out: FloatArray = self.kinematics(q).X_e.copy()
        return out

    def close_loop(
        self,
        q0: ArrayLike,
        X_e: ArrayLike,
        *,
        tol: float = 1e-10,
        max_iter: int = 100,
        damping: float = 1e-6,
        joints: Sequence[int] | None = None,
    ) -> FloatArray:
        r"""The joints nearest ``q0`` that put the tool frame at ``X_e`` (loop closure).

        Damped Newton (Levenberg-Marquardt) with minimum-norm steps over all
        joints: each step is :math:`\Delta q = J_e^T (J_e J_e^T + \mu I)^{-1} e`
        for the pose error ``e`` (position, then the rotation vector, in world
        axes); a step is taken where it lowers :math:`|e|^2`, and
        :math:`\mu` shrinks where the linear model predicts the gain well and
        grows where it does not (Nielsen's rule). From ``q0`` this is the
        minimum-change motion that closes the loop.

        Parameters
        ----------
        q0 : (n,) array_like
            Start (the previous configuration along a path) [rad, m].
        X_e : (4, 4) array_like
            Tool pose wanted, in the world (clamp) frame.
        tol : float
            Convergence threshold on ``|e|_inf`` [m and rad].
        max_iter : int
            Newton iterations allowed.
        damping : float
            Initial damping :math:`\lambda`, relative: :math:`\mu = \lambda^2
            \max \mathrm{diag}(J_e J_e^T)`.
        joints : sequence of int, optional
            The joints that may move (default all); ``range(robot.n_task)``
            moves the tool arm alone and holds the vehicle.

        Raises
        ------
        UnreachablePoseError
            If Newton stalls at a pose error it cannot reduce (the gradient
            :math:`J_e^T e` vanishes, or no step pays at any damping, while
            ``e`` does not vanish): the pose is out of reach from this branch.
            ``distance`` is the remaining error norm; ``reach`` is
            ``(nan, nan)``, unknown for a spatial chain.
        ConvergenceError
            If Newton does not reach ``tol`` in ``max_iter`` iterations.
        """
        q: FloatArray = check.vector("q0", q0, self._n).copy()
        free = np.zeros(self._n, dtype=bool)
        if joints is None:
            free[:] = True
        else:
            idx = [int(j) for j in joints]
            if not idx or any(not 0 <= j < self._n for j in idx):
                raise InputError("joints", f"expected joint indices in [0, {self._n}), got {idx}")
            free[idx] = True
        target = check.matrix("X_e", X_e, (4, 4))
        Rt, pt = target[:3, :3], target[:3, 3]
        if not np.allclose(Rt.T @ Rt, np.eye(3), atol=1e-9) or np.linalg.det(Rt) <= 0.0:
            raise GeometryError("X_e", "its rotation block is not a rotation matrix")
        lam = check.scalar("damping", damping, positive=True)
        check_newton(tol, max_iter)

        def error(kin: SpatialKinematics) -> FloatArray:
            R = kin.X_e[:3, :3]
            return np.concatenate((pt - kin.p_e, rotation_log(Rt @ R.T)))

        kin = self.kinematics(q)
        e = error(kin)
        cost = float(e @ e)
        mu: float | None = None  # Levenberg-Marquardt damping, scaled to J J^T below
        nu = 2.0
        costs = [cost]  # after each step taken
        stalled = False
        it = 0
        for it in range(1, max_iter + 1):  # noqa: B007 - reported after the loop
            if float(np.max(np.abs(e))) <= tol:
                return q
            J = kin.J_e * free  # the held joints' columns: zero
            A = J @ J.T
            grad = J.T @ e
            if float(np.linalg.norm(grad)) <= 1e-10 * float(np.linalg.norm(J)) * math.sqrt(cost):
                stalled = True  # e is orthogonal to every motion: a local minimum above zero
                break
            if mu is None:
                mu = lam * lam * float(np.max(np.diag(A)))
            y = np.linalg.solve(A + mu * np.eye(6), e)
            step = J.T @ y
            predicted = float(2.0 * e @ (J @ step) - (J @ step) @ (J @ step))
            trial = q + step
            kin_t = self.kinematics(trial)
            e_t = error(kin_t)
            cost_t = float(e_t @ e_t)
            rho = (cost - cost_t) / predicted if predicted > 0.0 else -1.0
            if rho > 0.0:  # the step pays: take it, trust the model more
                q, kin, e, cost = np.asarray(trial, dtype=float), kin_t, e_t, cost_t
                mu *= max(1.0 / 3.0, 1.0 - (2.0 * rho - 1.0) ** 3)
                nu = 2.0
                costs.append(cost)
                # Creeping into a local minimum above zero (an arm stretched
                # towards a pose it cannot reach): ten steps win under 0.1 %
                # while the gradient is small against |J| |e|.
                Jf = kin.J_e * free
                slope = float(np.linalg.norm(Jf.T @ e)) / (
                    float(np.linalg.norm(Jf)) * math.sqrt(cost)
                )
                if len(costs) > 10 and costs[-11] - cost <= 1e-3 * costs[-11] and slope < 1e-2:
                    stalled = True
                    break
            else:
                mu *= nu
                nu *= 2.0
                if mu > 1e12 * float(np.max(np.diag(A))):
                    stalled = True
                    break
        if float(np.max(np.abs(e))) <= tol:
            return q
        norm = math.sqrt(cost)
        if stalled:
            raise UnreachablePoseError(
                f"tool pose out of reach from this start: Newton stalls with a pose error "
                f"|e| = {norm:.3g} (position {np.linalg.norm(e[:3]):.3g} m, "
                f"rotation {np.linalg.norm(e[3:]):.3g} rad)",
                distance=norm,
                reach=(math.nan, math.nan),
            )
        raise ConvergenceError(
            f"Newton did not close the loop in {it} iterations: |e| = {norm:.3g} (tol {tol:g})",
            residual=norm,
            iterations=it,
        )
