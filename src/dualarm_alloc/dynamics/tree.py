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


def _kernels() -> tuple[Any, Any, Any]:
    """The compiled algebra between Pinocchio's calls (numba loads with it, on first use)."""
    from .._fast import closed_tree as k

    return k.held_rates, k.held_accelerations, k.through_the_clamp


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
        self._v, self._a = np.zeros(model.nv), np.zeros(model.nv)
        self._eye3 = np.eye(3)
        # The twist map from the root frame to the vehicle's (the identity where they are one).
        self._H = np.eye(self.nr)
        if vehicle is not None:
            R, p = vehicle
            self._H[:3, :3], self._H[3:, 3:] = R.T, R.T
            self._H[:3, 3:] = -R.T @ _skew(p)
        self._M_A = np.zeros((0, 0)) if hydrodynamics is None else hydrodynamics.added_mass
        self._k: tuple[Any, Any, Any] | None = None

    def load(
        self,
        q_pin: FloatArray,
        qd: FloatArray,
        qdd: FloatArray,
        water: FloatArray | None,
    ) -> InertialLoad:
        r"""The inertial load at Pinocchio's ``q_pin`` moving with ``qd``, ``qdd``.

        ``water`` is the water's velocity [m/s] (3 for a spatial robot, 2 in
        the plane), ``None`` for still water, in the root frame's axes or, with
        ``world_axes``, the clamp's (as the returned ``wrench_b`` then is).

        Three Pinocchio passes (the joints' Jacobians, the clamp's drift
        :math:`\dot J_O v`, RNEA) with the compiled algebra between them
        (:mod:`dualarm_alloc._fast.closed_tree`).
        """
        pin, model, data = self.pin, self.model, self.data
        v, a = self._v, self._a  # Pinocchio's velocity and acceleration, filled by the kernels
        pin.computeJointJacobians(model, data, q_pin)
        Rc = pin.updateFramePlacement(model, data, self.fc).rotation if self.world_axes else (
            self._eye3
        )  # fmt: skip
        J = pin.getFrameJacobian(model, data, self.fc, self._local)
        if self.nr == 3:
            J = J[self.rows]
        rates, accelerations, through = self._k or self._load_kernels()
        ok, X, nu = rates(J, self.iv, qd, v)
        if not ok:  # the held clamp does not fix the vehicle's motion
            raise SingularConfigurationError("the clamp's Jacobian on the vehicle", math.inf, 0.0)
        # The clamp's acceleration with the rates alone (no accelerations): Jdot v.
        pin.forwardKinematics(model, data, q_pin, v, self._zero)
        drift = pin.getFrameAcceleration(model, data, self.fc, self._local).vector
        if self.nr == 3:
            drift = drift[self.rows]
        nu_dot = accelerations(J, self.iv, qdd, drift, a)
        if self.gravity is None:
            Q = pin.rnea(model, data, q_pin, v, a)
        else:  # the net weights act on the bodies: RNEA subtracts their generalised forces
            g = self.gravity if not self.world_axes else Rc @ self.gravity
            Q = pin.rnea(model, data, q_pin, v, a, self._weight_forces(g))
        w = _STILL if water is None else water
        tau, at_b = through(Q, X, self.iv, self.point_b, Rc, self._M_A, self._H, nu, nu_dot, w)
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
        if self.hyd is not None:  # to the root through the vehicle's fixed placement
            M[:nr, :nr] += self._H.T @ self.hyd.added_mass @ self._H
        pin.computeJointJacobians(model, data, q_pin)
        J = pin.getFrameJacobian(model, data, self.fc, self._local)[rows]
        X = np.linalg.solve(J[:, :nr], J[:, iv])
        G = np.zeros((model.nv, len(iv)))
        G[:nr] = -X
        G[iv, np.arange(len(iv))] = 1.0
        out: FloatArray = G.T @ M @ G
        return np.asarray(0.5 * (out + out.T), dtype=float)

    def _load_kernels(self) -> tuple[Any, Any, Any]:
        """The compiled kernels, kept on the tree once loaded (no lookup per call)."""
        self._k = _kernels()
        return self._k


def _skew(p: FloatArray) -> FloatArray:
    """The matrix of ``p x``."""
    return np.array([[0.0, -p[2], p[1]], [p[2], 0.0, -p[0]], [-p[1], p[0], 0.0]])
