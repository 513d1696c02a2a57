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
from dataclasses import dataclass

import numpy as np

from .. import _validate as check
from .._validate import FloatArray
from ..model import VehicleBox

__all__ = ["RHO_SEA", "Drag"]

RHO_SEA = 1025.0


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

    def wrench_at_b(
        self, box: VehicleBox, x_b: FloatArray, speed: float, angle: float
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
        th = float(x_b[2])
        ex = (math.cos(th), math.sin(th))  # along the link
        ey = (-ex[1], ex[0])  # left normal
        vx, vy = speed * math.cos(angle), speed * math.sin(angle)
        v1 = vx * ex[0] + vy * ex[1]
        v2 = vx * ey[0] + vy * ey[1]
        k = 0.5 * self.rho * self.C_d
        f1 = k * box.length * box.height * abs(v1) * v1
        f2 = k * box.width * box.height * abs(v2) * v2
        fx = f1 * ex[0] + f2 * ey[0]
        fy = f1 * ex[1] + f2 * ey[1]
        rx, ry = box.offset * ey[0], box.offset * ey[1]  # centre relative to B
        return np.array([fx, fy, rx * fy - ry * fx])
