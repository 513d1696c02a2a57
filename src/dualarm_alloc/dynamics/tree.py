r"""The closed chain's inverse dynamics on a Pinocchio tree with a free root.

The robot is a tree rooted at the vehicle (a free flyer; a planar joint for a
planar robot), with both arms below it; Pinocchio's RNEA gives its inverse
dynamics :math:`Q = M(q)\dot v + c(q, v)` with :math:`v = (\nu, \dot q)`.
The clamp held at O closes it: its twist and acceleration are zero,

.. math::

    J_{O,\nu}\,\nu + J_{O,q}\,\dot q = 0, \qquad
    J_{O,\nu}\,\dot\nu + J_{O,q}\,\ddot q + \dot J_O v = 0,

which fix the vehicle's twist and acceleration from the joints':
:math:`\nu = -X\dot q`, :math:`X = J_{O,\nu}^{-1} J_{O,q}`. The hull's
added mass acts on the root (:func:`~dualarm_alloc.hydrodynamics.fluid_wrench`,
on the velocity relative to the water). With the external wrenches of the
statics, the tree's equations are

.. math::

    Q = S^T\tau + J_B^T(w_d + s) - J_O^T w_O - J_E^T w_e,

and their root rows eliminate :math:`w_O`, leaving (S) with one more torque:

.. math::

    \tau = J_e^T w_e - J_B^T(w_d + s) + \tau_\text{in}, \qquad
    \tau_\text{in} = Q_q - X^T Q_\nu,

the held Jacobians :math:`J_e`, :math:`J_B` as in the statics. The root rows
themselves, :math:`Q_\nu`, are the rate of the whole robot's momentum (the
fluid's included): the clamp carries
:math:`w_O = T_{B\to O}(w_d + s - Q_B) - T_{E\to O}\,w_e`, with :math:`Q_B`
the root rows as a wrench at B in world axes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .._fast.small import cross
from .._validate import FloatArray
from ..exceptions import SingularConfigurationError
from ..hydrodynamics import Hydrodynamics

__all__ = ["ClosedTree", "InertialLoad"]


def _kernels() -> tuple[Any, Any, Any, Any]:
    """The compiled algebra between Pinocchio's calls (numba loads with it, on first use)."""
    from .._fast import closed_tree as k

    return k.held_rates, k.held_accelerations, k.through_the_clamp, k.root_fluid


_STILL = np.zeros(0)  # still water


@dataclass(frozen=True, eq=False)
class InertialLoad:
    r"""What a motion of the closed chain asks beyond the statics, at one instant.

    Attributes
    ----------
    tau : (n,) ndarray
        :math:`\tau_\text{in}`: the joint torques the motion needs through the
        closed chain, added to (S) [N·m, N].
    wrench_b : (d,) ndarray
        The rate of the whole robot's momentum (its added mass included), as a
        wrench at B in world axes [N, N·m]: what the clamp and the wrenches at
        B and E supply beyond their static balance.
    nu, nu_dot : (d,) ndarray
        The vehicle's twist and acceleration the closure fixes, in the root
        frame (the vehicle's; planar ``(u, v, r)``) [m/s, rad/s, m/s², rad/s²].
    """

    tau: FloatArray
    wrench_b: FloatArray
    nu: FloatArray
    nu_dot: FloatArray


class ClosedTree:
    """A Pinocchio tree on a free root, closed by the clamp; :meth:`load` is its inverse dynamics.

    Parameters
    ----------
    pin : module
        ``pinocchio``.
    model : pinocchio.Model
        The tree, its root joint the vehicle's (a free flyer, or a planar
        joint), gravity off (neutral buoyancy).
    frame_clamp : int
        The frame held at O.
    point_b : (3,) ndarray
        B in the root frame [m].
    idx_v : sequence of int
        The library's joints' columns in Pinocchio's velocity.
    hydrodynamics : Hydrodynamics or None
        The hull's, in the vehicle frame about its origin.
    vehicle : (R, p), optional
        The vehicle frame's rotation and origin in the root frame, where it is
        not the root frame itself (a vehicle below locked joints).
    world_axes : bool
        The world is the clamp's frame (a spatial robot): :meth:`load` takes the
        water and returns the momentum rate in its axes.
    weights : sequence of (joint, net mass, centre), optional
        Every body's net weight in the water, ``m - rho V`` [kg] at its centre
        in its joint's frame [m] (bodies whose weight cancels may be left out).
    buoyancy : (joint, force, centre), optional
        The vehicle's buoyancy [N] at its centre of buoyancy in its joint's frame [m].
    gravity : (3,) ndarray, optional
        Gravity in the world's axes [m/s²] (the clamp's with ``world_axes``);
        ``None``: neutral buoyancy, no weights.
    """

    def __init__(
        self,
        pin: Any,
        model: Any,
        frame_clamp: int,
        point_b: FloatArray,
        idx_v: Any,
        hydrodynamics: Hydrodynamics | None,
        vehicle: tuple[FloatArray, FloatArray] | None = None,
        world_axes: bool = False,
        weights: Any = (),
        buoyancy: tuple[int, float, FloatArray] | None = None,
        gravity: FloatArray | None = None,
    ) -> None:
        self.pin, self.model, self.data = pin, model, model.createData()
        self.fc = frame_clamp
        self.point_b = np.asarray(point_b, dtype=float)
        self.iv = np.asarray(idx_v, dtype=np.int64)
        self.hyd = hydrodynamics
        self.vehicle = vehicle
        self.world_axes = world_axes
        # The robot's weight in the water (None: neutral buoyancy, the default).
        self.gravity = None if gravity is None else np.asarray(gravity, dtype=float)
        self.weights = [(int(j), float(m), np.asarray(c, dtype=float)) for j, m, c in weights
                        if m != 0.0]  # fmt: skip
        self.buoyancy = buoyancy
        self.nr = model.nv - len(self.iv)  # the root's rates: 6, or 3 in the plane
        self.rows = np.array([0, 1, 5]) if self.nr == 3 else np.arange(6)
        self._local = pin.ReferenceFrame.LOCAL
        self._zero = np.zeros(model.nv)
        self._eye3 = np.eye(3)
        self._k: tuple[Any, Any, Any, Any] | None = None

    def load(
        self,
        q_pin: FloatArray,
        qd: FloatArray,
        qdd: FloatArray,
        water: FloatArray | None,
    ) -> InertialLoad:
        """The inertial load at Pinocchio's ``q_pin`` moving with ``qd``, ``qdd``.

        ``water`` is the water's velocity [m/s] (3 for a spatial robot, 2 in
        the plane), ``None`` for still water, in the root frame's axes or, with
        ``world_axes``, the clamp's (as the returned ``wrench_b`` then is).
        """
        pin, model, data = self.pin, self.model, self.data
        rows, iv, nr = self.rows, self.iv, self.nr
        v = self._zero.copy()
        pin.computeJointJacobians(model, data, q_pin)
        Rc = None
        if self.world_axes:  # the clamp's axes in the root's, from the placements just found
            Rc = pin.updateFramePlacement(model, data, self.fc).rotation
            if water is not None:
                water = Rc @ water
        J = pin.getFrameJacobian(model, data, self.fc, self._local)
        if nr == 3:
            J = J[rows]
        rates, accelerations, through, _ = self._k or self._load_kernels()
        ok, R, V, beta, X, Jq, nu = rates(J, iv, qd, v)
        if not ok:  # the held clamp does not fix the vehicle's motion
            raise SingularConfigurationError("the clamp's Jacobian on the vehicle", math.inf, 0.0)
        # The clamp's acceleration with the rates alone (no accelerations): Jdot v.
        pin.forwardKinematics(model, data, q_pin, v, self._zero)
        drift = pin.getFrameAcceleration(model, data, self.fc, self._local).vector
        if nr == 3:
            drift = drift[rows]
        a = self._zero.copy()
        nu_dot = accelerations(R, V, beta, Jq, qdd, drift, iv, a)
        if self.gravity is None:
            Q = pin.rnea(model, data, q_pin, v, a).copy()
        else:  # the net weights act on the bodies: RNEA subtracts their generalised forces
            g = self.gravity if Rc is None else Rc @ self.gravity
            Q = pin.rnea(model, data, q_pin, v, a, self._weight_forces(g)).copy()
        if self.hyd is not None:
            Q[:nr] += self._fluid(nu, nu_dot, water)
        tau, at_b = through(Q, X, iv, self.point_b, self._eye3 if Rc is None else Rc)
        return InertialLoad(tau, at_b, nu, nu_dot)

    def _weight_forces(self, g: FloatArray) -> Any:
        """Every joint's external force of the bodies' net weights, in its frame (Pinocchio's).

        ``g`` is gravity in Pinocchio's world axes [m/s²]; the joints' placements
        are those the last kinematics computed.
        """
        pin, data = self.pin, self.data
        fext = pin.StdVec_Force()
        forces = [np.zeros(6) for _ in range(self.model.njoints)]
        items = list(self.weights)
        if self.buoyancy is not None:  # the vehicle's buoyancy: up, against gravity
            j, B, c = self.buoyancy
            gn = float(np.linalg.norm(g))
            if gn > 0.0:
                items.append((j, -B / gn, c))  # a "mass" whose weight is the buoyancy
        for j, m, c in items:
            f = np.asarray(data.oMi[j].rotation).T @ (m * g)
            forces[j][:3] += f
            forces[j][3:] += cross(c, f)
        for w in forces:
            fext.append(pin.Force(w[:3], w[3:]))
        return fext

    def inertia(self, q_pin: FloatArray) -> FloatArray:
        r"""The closed chain's joint-space inertia :math:`G^T (M + M_A) G`, :math:`G = [-X; I]`.

        :math:`M` is the tree's (CRBA), :math:`M_A` the hull's added mass on
        the root's rows and columns: the kinetic energy of a motion along the
        loop is :math:`\tfrac12 \dot q^T G^T (M + M_A) G \dot q`.
        """
        pin, model, data, rows, iv, nr = (
            self.pin, self.model, self.data, self.rows, self.iv, self.nr
        )  # fmt: skip
        M = np.array(pin.crba(model, data, q_pin))
        M = np.triu(M) + np.triu(M, 1).T  # CRBA fills the upper triangle
        if self.hyd is not None:
            MA = self.hyd.added_mass
            if self.vehicle is not None:  # to the root: the twist map of the fixed placement
                R, p = self.vehicle
                H = np.zeros((6, 6))
                H[:3, :3], H[3:, 3:] = R.T, R.T
                H[:3, 3:] = -R.T @ _skew(p)
                MA = H.T @ MA @ H
            M[:nr, :nr] += MA
        pin.computeJointJacobians(model, data, q_pin)
        J = pin.getFrameJacobian(model, data, self.fc, self._local)[rows]
        X = np.linalg.solve(J[:, :nr], J[:, iv])
        G = np.zeros((model.nv, len(iv)))
        G[:nr] = -X
        G[iv, np.arange(len(iv))] = 1.0
        out: FloatArray = G.T @ M @ G
        return np.asarray(0.5 * (out + out.T), dtype=float)

    def _fluid(self, nu: FloatArray, nu_dot: FloatArray, water: FloatArray | None) -> FloatArray:
        """The hull's added-mass wrench on the velocity relative to the water (root frame)."""
        assert self.hyd is not None  # for mypy: called with one
        if self.vehicle is not None:  # spatial only: to the vehicle frame, and back
            R, p = self.vehicle

            def to_v(t: FloatArray) -> FloatArray:
                return np.concatenate((R.T @ (t[:3] + cross(t[3:], p)), R.T @ t[3:]))

            # Two frames of one body: body-frame rates and their derivatives map alike.
            nv_, av_ = to_v(nu), to_v(nu_dot)
            wv = None if water is None else R.T @ water
            fv = self._fluid_at(self.hyd, nv_, av_, wv, 6)
            f = R @ fv[:3]
            return np.concatenate((f, R @ fv[3:] + cross(p, f)))
        return self._fluid_at(self.hyd, nu, nu_dot, water, self.nr)

    def _fluid_at(
        self,
        hyd: Hydrodynamics,
        nu: FloatArray,
        nu_dot: FloatArray,
        water: FloatArray | None,
        nr: int,
    ) -> FloatArray:
        """The added-mass wrench at the vehicle frame's origin, its axes (water in them too)."""
        w = _STILL if water is None else np.ascontiguousarray(water, dtype=float)
        fluid = (self._k or self._load_kernels())[3]
        out: FloatArray = fluid(hyd.added_mass, nu, nu_dot, w)
        return out

    def _load_kernels(self) -> tuple[Any, Any, Any, Any]:
        """The compiled kernels, kept on the tree once loaded (no lookup per call)."""
        self._k = _kernels()
        return self._k


def _skew(p: FloatArray) -> FloatArray:
    """The matrix of ``p x``."""
    return np.array([[0.0, -p[2], p[1]], [p[2], 0.0, -p[0]], [-p[1], p[0], 0.0]])
