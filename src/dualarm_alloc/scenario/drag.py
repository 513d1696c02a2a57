r"""Drag of the current on the vehicle box, as a wrench at B.

Per body axis :math:`i` of the box (along the platform link, and along its
left normal), with the relative water velocity :math:`v_i` (the vehicle is
held still by the clamp, so it is the current):

.. math::

    F_i = \tfrac12 \rho\, C_d\, A_i\, |v_i|\, v_i,

acting at the box centre, which lies ``vehicle.offset`` from B along the
platform's left normal; the moment about B is :math:`(c - B) \times F`.
:math:`A_i` is the face the flow along axis :math:`i` meets: length x height
for flow along the link, width x height for flow along the normal.
Quadratic drag per axis is Fossen's (1994, Sect. 2.4.2) cross-flow model;
:math:`\rho = 1025` kg/m³ is sea water, :math:`C_d = 1.0` a flat-faced box
(Hoerner, *Fluid-Dynamic Drag*, 1965, ch. 3: 1.05 for a cube).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .. import _validate as check
from .._validate import FloatArray
from ..hydrodynamics import RHO_SEA
from ..model import VehicleBox

__all__ = ["RHO_SEA", "Drag", "box_drag"]


@dataclass(frozen=True)
class Drag:
    """Quadratic drag on the vehicle box.

    Parameters
    ----------
    rho : float
        Water density [kg/m³].
    C_d : float
        Drag coefficient of each face [-].
    """

    rho: float = RHO_SEA
    C_d: float = 1.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "rho", check.scalar("rho", self.rho, positive=True))
        object.__setattr__(self, "C_d", check.scalar("C_d", self.C_d, positive=True))

    def coefficients(self, box: VehicleBox) -> tuple[float, float]:
        r"""``(k_1, k_2)``: :math:`\tfrac12 \rho C_d A_i` of flow along, across the link."""
        k = 0.5 * self.rho * self.C_d
        return k * box.length * box.height, k * box.width * box.height

    def wrench_at_b(
        self, box: VehicleBox, x_b: Sequence[float] | FloatArray, speed: float, angle: float
    ) -> FloatArray:
        """Disturbance wrench on the platform at B [N, N, N·m].

        Parameters
        ----------
        box : VehicleBox
            The hull.
        x_b : (3,) ndarray
            Pose of B; its angle is the platform link's [m, m, rad].
        speed : float
            Current speed [m/s].
        angle : float
            Direction the water flows to, from the world x axis [rad].
        """
        k1, k2 = self.coefficients(box)
        vx, vy = speed * math.cos(angle), speed * math.sin(angle)
        return np.array(box_drag(k1, k2, box.offset, float(x_b[2]), vx, vy))

    def wrenches_at_b(
        self, box: VehicleBox, x_b: FloatArray, speed: FloatArray, angle: FloatArray
    ) -> FloatArray:
        """:meth:`wrench_at_b` of every row: B's poses (N, 3), speeds and angles (N,) [N, N·m]."""
        k1, k2 = self.coefficients(box)
        xb = np.asarray(x_b, dtype=float)
        sp, an = np.asarray(speed, dtype=float), np.asarray(angle, dtype=float)
        fx, fy, m = box_drag(k1, k2, box.offset, xb[:, 2], sp * np.cos(an), sp * np.sin(an))
        return np.column_stack((fx, fy, m))


def box_drag(
    k1: float, k2: float, offset: float, theta: Any, vx: Any, vy: Any
) -> tuple[Any, Any, Any]:
    """The drag at B of water flowing at ``(vx, vy)`` past the box at angle ``theta``.

    ``k1``, ``k2`` are :meth:`Drag.coefficients`; ``offset`` the box centre's
    distance from B along the platform's left normal [m]. The formula of the
    module docstring, on plain floats (the simulation's compiled plant runs it
    too), or on arrays of them (numpy's ``cos``, ``sin`` and ``abs`` take both).
    Returns ``(f_x, f_y, m)`` [N, N, N·m].
    """
    ex0, ex1 = np.cos(theta), np.sin(theta)  # along the link
    ey0, ey1 = -ex1, ex0  # left normal
    v1 = vx * ex0 + vy * ex1
    v2 = vx * ey0 + vy * ey1
    f1 = k1 * abs(v1) * v1
    f2 = k2 * abs(v2) * v2
    fx = f1 * ex0 + f2 * ey0
    fy = f1 * ex1 + f2 * ey1
    rx, ry = offset * ey0, offset * ey1  # centre relative to B
    return fx, fy, rx * fy - ry * fx
