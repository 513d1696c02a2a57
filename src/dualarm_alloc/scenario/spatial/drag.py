r"""The spatial scenario's drag: the hull's Fossen damping in the current, as a wrench at B.

:math:`\tau_D = -(D_l + D_q\,|\nu_r|)\,\nu_r` with the relative velocity
:math:`\nu_r = \nu - (R_b^T v_c, 0)` (Fossen 2011, Sect. 6.4; the RexROV's
diagonal coefficients from Berg 2012, pp. 30-31, as the UUV Simulator has them).
It acts at the vehicle's origin and is moved to B, in world axes: the 6-D
:math:`w_d`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ... import _validate as check
from ..._validate import FloatArray
from ...exceptions import InputError

__all__ = ["FossenDamping"]


@dataclass(frozen=True)
class FossenDamping:
    """Diagonal linear plus quadratic damping of a vehicle body, in its own axes.

    Parameters
    ----------
    linear : (6,) array_like
        :math:`D_l` for surge, sway, heave, roll, pitch, yaw [N s/m, N m s/rad].
    quadratic : (6,) array_like
        :math:`D_q` [N s²/m², N m s²/rad²].
    """

    linear: Any
    quadratic: Any

    def __post_init__(self) -> None:
        for name in ("linear", "quadratic"):
            v = check.vector(name, getattr(self, name), 6)
            if np.any(v < 0):
                raise InputError(name, f"damping coefficients must be non-negative, got {v}")
            v.setflags(write=False)
            object.__setattr__(self, name, v)

    @classmethod
    def rexrov(cls) -> FossenDamping:
        """The RexROV's coefficients (Berg 2012, pp. 30-31, via the UUV Simulator)."""
        return cls(
            (74.82, 69.48, 728.4, 268.8, 309.77, 105.0),
            (748.22, 992.53, 1821.01, 672.0, 774.44, 523.27),
        )

    def body_wrench(self, nu_r: FloatArray) -> FloatArray:
        r""":math:`-(D_l + D_q |\nu_r|) \nu_r`: the damping wrench in body axes [N, N m]."""
        out: FloatArray = -(self.linear + self.quadratic * np.abs(nu_r)) * nu_r
        return out

    def wrench_at_b(
        self,
        R_b: FloatArray,
        point_b: FloatArray,
        water: FloatArray,
        twist_b: FloatArray | None = None,
    ) -> FloatArray:
        """The damping as the disturbance ``w_d`` at B, world axes [N, N m].

        Parameters
        ----------
        R_b : (3, 3) ndarray
            The vehicle's axes in world axes (``kin.R_b``).
        point_b : (3,) ndarray
            B in the vehicle frame [m].
        water : (3,) ndarray
            Water velocity in world axes [m/s].
        twist_b : (6,) ndarray, optional
            The vehicle's own twist at B, world axes (``J_B @ qdot``); default still.
        """
        nu = np.zeros(6) if twist_b is None else np.asarray(twist_b, dtype=float)
        out: FloatArray = self.wrenches_at_b(np.asarray(R_b, dtype=float)[None], point_b,
                                             np.asarray(water, dtype=float)[None],
                                             nu[None])[0]  # fmt: skip
        return out

    def wrenches_at_b(
        self, R_b: FloatArray, point_b: FloatArray, water: FloatArray, twist_b: FloatArray
    ) -> FloatArray:
        """:meth:`wrench_at_b` of every row: ``R_b`` (N, 3, 3), ``water`` (N, 3), twists (N, 6)."""
        R = np.asarray(R_b, dtype=float)
        nu = np.asarray(twist_b, dtype=float)
        # The vehicle origin moves with v_B + omega x (origin - B).
        r_ob = -(R @ np.asarray(point_b, dtype=float))
        v_origin = nu[:, :3] + np.cross(nu[:, 3:], r_ob)
        RT = np.swapaxes(R, 1, 2)
        rel = np.concatenate(((RT @ (v_origin - water)[..., None])[..., 0],
                              (RT @ nu[:, 3:, None])[..., 0]), axis=1)  # fmt: skip
        tb = self.body_wrench(rel)
        f, m = (R @ tb[:, :3, None])[..., 0], (R @ tb[:, 3:, None])[..., 0]
        out: FloatArray = np.concatenate((f, m + np.cross(r_ob, f)), axis=1)
        return out
