r"""The vehicle's hydrodynamics: added mass, damping and buoyancy, as Fossen writes them.

Everything is in the vehicle frame about the vehicle origin (planar: B, the
platform link's axes; spatial: the vehicle link's frame), with velocities
:math:`\nu = (v, \omega)`, linear first (Fossen 2011, *Handbook of Marine
Craft Hydrodynamics and Motion Control*, Ch. 6):

- **Added mass** :math:`M_A` (6 x 6, or 3 x 3 for surge, sway and yaw in the
  plane), symmetric positive definite [kg, kg·m, kg·m²]. The fluid's share of
  the vehicle's inertia acts on the velocity relative to the water,
  :math:`\nu_r = \nu - \nu_c`, as

  .. math::

      \tau_A = M_A \dot\nu_r + C_A(\nu_r)\,\nu_r, \qquad
      C_A(\nu) = \begin{bmatrix} 0 & -S(A_{11} v + A_{12}\omega) \\
      -S(A_{11} v + A_{12}\omega) & -S(A_{21} v + A_{22}\omega) \end{bmatrix}

  (Fossen 2011, eq. 6.43), i.e. with the fluid's "momenta"
  :math:`p = [A_{11}\ A_{12}]\,\nu` and :math:`L = [A_{21}\ A_{22}]\,\nu`,
  the force :math:`\omega \times p` and the moment
  :math:`v \times p + \omega \times L` (Kirchhoff's equations). ``tau_A`` is
  what the rest of the robot must supply for the hull to follow the motion.
- **Damping** :math:`D(\nu_r) = D_l + D_q |\nu_r|` (diagonal, as the sources
  give it): the caller (the scenario, the simulation) turns it into the
  disturbance ``w_d`` from the state; the dynamics do not add it.
- **Buoyancy** [N] at the centre of buoyancy; ``None`` is a neutrally buoyant
  vehicle (weight and buoyancy cancel, the default of the whole library).

:meth:`Hydrodynamics.rexrov` is the RexROV's published data (the shipped
UVMS's vehicle); :func:`ellipsoid_added_mass` is the exact potential-flow
added mass of an ellipsoid (Lamb 1932), which :meth:`Hydrodynamics.box` uses
for a box hull (the planar paper robot's) by its inscribed ellipsoid, the
approximation MuJoCo's fluid model makes of a hull too.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from . import _validate as check
from ._validate import FloatArray
from .exceptions import InputError

__all__ = [
    "RHO_SEA",
    "Gravity",
    "Hydrodynamics",
    "ellipsoid_added_mass",
    "fluid_wrench",
    "relative_fluid_wrench",
]

#: Sea water's density [kg/m³].
RHO_SEA = 1025.0

#: The RexROV's added mass about its origin, body axes (UUV Simulator,
#: uuv_descriptions/models/rexrov/urdf/rexrov.gazebo.xacro, from Berg 2012, p. 28)
#: [kg, kg·m, kg·m²]. The source's (3, 6) and (6, 3) entries differ in the last
#: digit (10.774, 10.775): the matrix is used symmetrised, (M + M^T) / 2.
REXROV_ADDED_MASS = (
    (779.79, -6.8773, -103.32, 8.5426, -165.54, -7.8033),
    (-6.8773, 1222.0, 51.29, 409.44, -5.8488, 62.726),
    (-103.32, 51.29, 3659.9, 6.1112, -386.42, 10.774),
    (8.5426, 409.44, 6.1112, 534.9, -10.027, 21.019),
    (-165.54, -5.8488, -386.42, -10.027, 842.69, -1.1162),
    (-7.8033, 62.726, 10.775, 21.019, -1.1162, 224.32),
)
#: Its diagonal linear and quadratic damping (the same source, Berg 2012, pp. 30-31), as
#: magnitudes [N s/m, N m s/rad] and [N s²/m², N m s²/rad²].
REXROV_LINEAR_DAMPING = (74.82, 69.48, 728.4, 268.8, 309.77, 105.0)
REXROV_QUADRATIC_DAMPING = (748.22, 992.53, 1821.01, 672.0, 774.44, 523.27)
#: Its displaced volume [m³] (Berg 2012, p. 31) and centre of buoyancy [m] (the UUV
#: Simulator's, z up: 0.3 m above the origin).
REXROV_VOLUME = 1.83826
REXROV_CENTRE_OF_BUOYANCY = (0.0, 0.0, 0.3)


def _diagonal(field: str, value: Any, d: int) -> FloatArray | None:
    """Damping as a (d,) diagonal of non-negative magnitudes, or None."""
    if value is None:
        return None
    arr = check.real_array(field, value)
    if arr.ndim == 2:
        arr = check.matrix(field, arr, (d, d))
        if np.any(arr - np.diag(np.diag(arr))):
            raise InputError(field, "only diagonal damping is supported (give its diagonal)")
        arr = np.diag(arr).copy()
    arr = check.vector(field, arr, d)
    if np.any(arr < 0):
        raise InputError(field, f"damping magnitudes must be non-negative, got {arr}")
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class Hydrodynamics:
    """A vehicle's added mass, damping and buoyancy, in its frame about its origin.

    Parameters
    ----------
    added_mass : (d, d) array_like
        :math:`M_A`, symmetric positive definite; ``d`` is 6 (spatial) or 3
        (planar: surge, sway, yaw) [kg, kg·m, kg·m²].
    linear_damping, quadratic_damping : (d,) or diagonal (d, d) array_like, optional
        :math:`D_l`, :math:`D_q` as non-negative magnitudes
        [N s/m, N m s/rad; N s²/m², N m s²/rad²].
    buoyancy : float, optional
        The buoyant force [N]; ``None`` (the default): neutrally buoyant.
    centre_of_buoyancy : (3,) array_like, optional
        Where it acts, in the vehicle frame [m] (the origin by default).

    Raises
    ------
    InputError
        For an added mass that is not square of 3 or 6, not symmetric, or not
        positive definite, negative damping, or a non-finite entry.
    """

    added_mass: Any
    linear_damping: Any = None
    quadratic_damping: Any = None
    buoyancy: Any = None
    centre_of_buoyancy: Any = None

    def __post_init__(self) -> None:
        M = check.real_array("added_mass", self.added_mass)
        if M.ndim != 2 or M.shape[0] != M.shape[1] or M.shape[0] not in (3, 6):
            raise InputError("added_mass", f"expected a 3 x 3 or 6 x 6 matrix, got {M.shape}")
        d = M.shape[0]
        M = check.spd("added_mass", M, d).copy()
        M.setflags(write=False)
        object.__setattr__(self, "added_mass", M)
        for name in ("linear_damping", "quadratic_damping"):
            object.__setattr__(self, name, _diagonal(name, getattr(self, name), d))
        if self.buoyancy is not None:
            object.__setattr__(self, "buoyancy", check.scalar("buoyancy", self.buoyancy))
        cob = np.zeros(3) if self.centre_of_buoyancy is None else check.vector(
            "centre_of_buoyancy", self.centre_of_buoyancy, 3
        )  # fmt: skip
        cob.setflags(write=False)
        object.__setattr__(self, "centre_of_buoyancy", cob)

    @property
    def dim(self) -> int:
        """3 (planar) or 6 (spatial)."""
        return int(self.added_mass.shape[0])

    def _key(self) -> tuple[Any, ...]:
        def t(a: FloatArray | None) -> Any:
            return None if a is None else tuple(np.ravel(a).tolist())

        return (t(self.added_mass), t(self.linear_damping), t(self.quadratic_damping),
                self.buoyancy, t(self.centre_of_buoyancy))  # fmt: skip

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Hydrodynamics) and self._key() == other._key()

    def __hash__(self) -> int:
        return hash(self._key())

    @classmethod
    def rexrov(cls, rho: float = RHO_SEA) -> Hydrodynamics:
        """The RexROV's published added mass, damping and buoyancy (the shipped UVMS's vehicle).

        From the UUV Simulator's RexROV description, whose hydrodynamic parameters
        are the SF 30k's (Berg 2012: added mass p. 28, damping pp. 30-31, volume
        p. 31); the added mass symmetrised (its source differs in one last digit).
        """
        M = np.array(REXROV_ADDED_MASS)
        return cls(
            0.5 * (M + M.T),
            REXROV_LINEAR_DAMPING,
            REXROV_QUADRATIC_DAMPING,
            buoyancy=rho * 9.81 * REXROV_VOLUME,
            centre_of_buoyancy=REXROV_CENTRE_OF_BUOYANCY,
        )

    @classmethod
    def box(
        cls,
        size: ArrayLike,
        *,
        centre: ArrayLike = (0.0, 0.0),
        rho: float = RHO_SEA,
    ) -> Hydrodynamics:
        r"""A planar box hull's surge, sway and yaw added mass, by its inscribed ellipsoid.

        ``size`` is the box's extents along the vehicle frame's x and y and out
        of the plane [m]. The ellipsoid of semi-axes half of them has the exact
        potential-flow added mass of :func:`ellipsoid_added_mass`; it is moved
        from the hull's ``centre`` (in the vehicle frame [m]) to the vehicle's
        origin, :math:`M_A = H^T M_{A,c} H` with :math:`H` the planar twist
        transform. The ellipsoid has :math:`\pi/6` of the box's volume: an
        estimate of the box's added mass, the one MuJoCo's fluid model makes
        with an ellipsoid ``fluidshape`` too.
        """
        sx, sy, sz = check.vector("size", size, 3)
        a, b, c = (check.length("size", v) / 2 for v in (sx, sy, sz))
        rho = check.scalar("rho", rho, positive=True)
        m = ellipsoid_added_mass(a, b, c, rho)
        Mc = np.diag([m[0], m[1], m[5]])
        cx, cy = check.vector("centre", centre, 2)
        # The twist at the centre from the twist at the origin: v_c = v + w x r.
        H = np.array([[1.0, 0.0, -cy], [0.0, 1.0, cx], [0.0, 0.0, 1.0]])
        return cls(H.T @ Mc @ H)

    def fluid_wrench(self, nu_r: ArrayLike, nu_r_dot: ArrayLike) -> FloatArray:
        r""":math:`M_A \dot\nu_r + C_A(\nu_r)\nu_r` in the vehicle frame about its origin.

        What the hull needs, beyond its own rigid-body inertia, to move with
        the relative velocity ``nu_r`` and acceleration ``nu_r_dot`` (see
        :func:`fluid_wrench`).
        """
        d = self.dim
        return fluid_wrench(
            self.added_mass, check.vector("nu_r", nu_r, d), check.vector("nu_r_dot", nu_r_dot, d)
        )


@dataclass(frozen=True, eq=False)
class Gravity:
    r"""The robot's weight in the water: gravity and buoyancy on every link.

    By default the library has neither (neutral buoyancy: they cancel). A
    ``Gravity`` on the robot (``DualArm(gravity=...)``,
    ``DualArm.from_urdf(..., gravity=...)``) applies, on every link, its net
    weight :math:`(m - \rho V)\,g` at its centre of mass; every allocation
    and audit then carries it (:mod:`dualarm_alloc.dynamics`, a robot at rest
    included).

    Parameters
    ----------
    vector : (2,) or (3,) array_like
        The gravity acceleration in world axes [m/s²] (a planar robot's: in its
        plane, ``(g_x, g_y)``; a robot in a horizontal plane has none).
    rho : float
        The water's density [kg/m³].
    volumes : mapping of str to float, optional
        Displaced volumes [m³] by link name (a URDF's link names; the planar
        robot's ``"joint0"``, ..., ``"clamp_hand"``, ``"task_hand"``). A link
        not named is neutrally buoyant. The vehicle's buoyancy is its
        :class:`Hydrodynamics`' (``buoyancy`` at ``centre_of_buoyancy``) where
        given; the planar hull's is the box's volume.

    Raises
    ------
    InputError
        For a vector that is not finite or of the wrong length, a non-positive
        density, or a negative or non-finite volume.
    """

    vector: Any
    rho: float = RHO_SEA
    volumes: Mapping[str, float] | None = None

    def __post_init__(self) -> None:
        g = check.real_array("vector", self.vector)
        if g.ndim != 1 or g.shape[0] not in (2, 3):
            raise InputError("vector", f"expected 2 (planar) or 3 components, got {g.shape}")
        g = check.vector("vector", g, g.shape[0]).copy()
        g.setflags(write=False)
        object.__setattr__(self, "vector", g)
        object.__setattr__(self, "rho", check.scalar("rho", self.rho, positive=True))
        vols: dict[str, float] = {}
        for name, v in (self.volumes or {}).items():
            if not isinstance(name, str):
                raise InputError("volumes", f"link names must be strings, got {name!r}")
            x = check.scalar(f"volumes[{name!r}]", v)
            if x < 0:
                raise InputError(f"volumes[{name!r}]", f"a volume must be non-negative, got {x}")
            vols[name] = x
        object.__setattr__(self, "volumes", vols)

    def net_mass(self, name: str, mass: float) -> float:
        """``m - rho V`` of the link ``name`` [kg] (0 for a link not named: neutral)."""
        assert self.volumes is not None  # for mypy: a dict after __post_init__
        if name not in self.volumes:
            return 0.0
        return mass - self.rho * self.volumes[name]


def fluid_wrench(M_A: FloatArray, nu: FloatArray, nu_dot: FloatArray) -> FloatArray:
    r""":math:`M_A \dot\nu + C_A(\nu)\nu` (Fossen 2011, eq. 6.43), 6-D or planar (3-D).

    With :math:`p = [A_{11}\ A_{12}]\nu` and :math:`L = [A_{21}\ A_{22}]\nu`:
    force :math:`(M_A\dot\nu)_f + \omega \times p`, moment
    :math:`(M_A\dot\nu)_m + v \times p + \omega \times L`. A planar
    :math:`(u, v, r)` is the spatial formula with the other three zero.
    Written in the numpy that numba compiles (the simulation's compiled step
    and the dynamics call it compiled).
    """
    if M_A.shape[0] == 3:  # planar: embed (u, v, r) into 6-D
        idx = (0, 1, 5)
        M6, n6, a6 = np.zeros((6, 6)), np.zeros(6), np.zeros(6)
        for i in range(3):
            n6[idx[i]], a6[idx[i]] = nu[i], nu_dot[i]
            for j in range(3):
                M6[idx[i], idx[j]] = M_A[i, j]
        f6 = _fluid6(M6, n6, a6)
        return np.array((f6[0], f6[1], f6[5]))
    return _fluid6(M_A, nu, nu_dot)


def _fluid6(M: FloatArray, nu: FloatArray, nu_dot: FloatArray) -> FloatArray:
    """The 6-D form of :func:`fluid_wrench`, on plain loops."""
    mom, out = np.zeros(6), np.zeros(6)
    for i in range(6):
        for j in range(6):
            mom[i] += M[i, j] * nu[j]
            out[i] += M[i, j] * nu_dot[j]
    v0, v1, v2, w0, w1, w2 = nu[0], nu[1], nu[2], nu[3], nu[4], nu[5]
    p0, p1, p2, L0, L1, L2 = mom[0], mom[1], mom[2], mom[3], mom[4], mom[5]
    out[0] += w1 * p2 - w2 * p1
    out[1] += w2 * p0 - w0 * p2
    out[2] += w0 * p1 - w1 * p0
    out[3] += v1 * p2 - v2 * p1 + w1 * L2 - w2 * L1
    out[4] += v2 * p0 - v0 * p2 + w2 * L0 - w0 * L2
    out[5] += v0 * p1 - v1 * p0 + w0 * L1 - w1 * L0
    return out


def relative_fluid_wrench(
    M_A: FloatArray, nu: FloatArray, nu_dot: FloatArray, water: FloatArray
) -> FloatArray:
    r""":func:`fluid_wrench` on the velocity relative to the water, the water in body axes.

    ``water`` is the current's velocity in the vehicle's axes [m/s] (2 in the
    plane, 3 in space; empty: still water). A current constant in the world
    turns in the body: :math:`\dot\nu_c = -\omega \times v_c`.
    """
    if water.shape[0] == 0:
        return fluid_wrench(M_A, nu, nu_dot)
    nu_r, dn = nu.copy(), nu_dot.copy()
    if nu.shape[0] == 3:  # planar (u, v, r)
        r = nu[2]
        nu_r[0] -= water[0]
        nu_r[1] -= water[1]
        dn[0] -= r * water[1]
        dn[1] += r * water[0]
    else:
        w0, w1, w2 = nu[3], nu[4], nu[5]
        for i in range(3):
            nu_r[i] -= water[i]
        dn[0] += w1 * water[2] - w2 * water[1]
        dn[1] += w2 * water[0] - w0 * water[2]
        dn[2] += w0 * water[1] - w1 * water[0]
    return fluid_wrench(M_A, nu_r, dn)


def ellipsoid_added_mass(a: float, b: float, c: float, rho: float = RHO_SEA) -> FloatArray:
    r"""The diagonal added mass of an ellipsoid of semi-axes ``a``, ``b``, ``c`` (along x, y, z).

    Potential flow, exact (Lamb 1932, *Hydrodynamics*, Sects. 114-115): with
    :math:`\alpha_0 = abc\int_0^\infty d\lambda / ((a^2 + \lambda)\Delta)`,
    :math:`\Delta^2 = (a^2 + \lambda)(b^2 + \lambda)(c^2 + \lambda)` (and
    :math:`\beta_0`, :math:`\gamma_0` alike), computed as Carlson's
    :math:`\alpha_0 = \tfrac23 abc\,R_D(b^2, c^2, a^2)`, the translations get
    :math:`\rho V \alpha_0 / (2 - \alpha_0)` and the rotation about z
    :math:`\frac{\rho V}{5} \frac{(a^2 - b^2)^2 (\beta_0 - \alpha_0)}
    {2(a^2 - b^2) + (a^2 + b^2)(\alpha_0 - \beta_0)}` (about x and y alike),
    :math:`V = \tfrac43 \pi abc`. A sphere gets :math:`\rho V / 2` in
    translation and nothing in rotation. Returns
    ``(m_11, m_22, m_33, m_44, m_55, m_66)`` [kg, kg·m²].
    """
    from scipy.special import elliprd

    a, b, c = (check.length(n, v) for n, v in (("a", a), ("b", b), ("c", c)))
    al = 2.0 / 3.0 * a * b * c * float(elliprd(b * b, c * c, a * a))
    be = 2.0 / 3.0 * a * b * c * float(elliprd(c * c, a * a, b * b))
    ga = 2.0 / 3.0 * a * b * c * float(elliprd(a * a, b * b, c * c))
    V = 4.0 / 3.0 * math.pi * a * b * c
    k = rho * V

    def rot(p: float, q: float, x: float, y: float) -> float:
        # Rotation about the axis normal to the semi-axes p, q with integrals x, y.
        if math.isclose(p, q, rel_tol=1e-12):
            return 0.0
        return (
            k
            / 5.0
            * (p * p - q * q) ** 2
            * (y - x)
            / (2.0 * (p * p - q * q) + (p * p + q * q) * (x - y))
        )

    out = np.array(
        [
            k * al / (2.0 - al),
            k * be / (2.0 - be),
            k * ga / (2.0 - ga),
            rot(b, c, be, ga),
            rot(c, a, ga, al),
            rot(a, b, al, be),
        ]
    )
    return out
