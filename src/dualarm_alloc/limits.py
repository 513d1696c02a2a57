"""Hard limits of an allocation, as small immutable value objects.

All torques in N·m, forces in N, moments in N·m; thrust commands in the units
of the thruster matrix (commonly N).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from . import _validate as check
from ._validate import FloatArray
from .exceptions import InputError

if TYPE_CHECKING:
    from .robot import Kinematics, Robot

__all__ = ["Limits", "Thrusters", "WrenchLimits", "torque_bounds"]


def _per_joint(field: str, value: float | FloatArray, n: int) -> FloatArray:
    """``n`` bounds from a value :func:`_scalar_or_vector` checked (a float or a 1-D array)."""
    if isinstance(value, float):
        return np.full(n, value)
    if value.shape != (n,):
        raise InputError(field, f"expected a scalar or shape ({n},), got {value.shape}")
    out: FloatArray = value.copy()
    return out


def _scalar_or_vector(field: str, value: Any) -> float | FloatArray:
    """A real scalar, or a read-only 1-D array, checked without knowing the joint count."""
    if type(value) in (float, int) and abs(value) <= check.MAX_MAGNITUDE:  # NaN fails too
        return float(value)
    arr = check.real_array(field, value)
    if arr.ndim == 0:
        return float(arr)
    if arr.ndim != 1 or arr.size == 0:
        raise InputError(field, f"expected a scalar or a 1-D array, got shape {arr.shape}")
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class Limits:
    r"""Per-joint torque box, and an optional rate bound.

    Parameters
    ----------
    tau_max : float or (n,) array_like
        Upper torque bound [N·m]; a scalar applies to every joint.
    tau_min : float or (n,) array_like, optional
        Lower torque bound [N·m]; default ``-tau_max``.
    rate : float or (n,) array_like, optional
        Largest change from the previous torque per allocation,
        :math:`|\tau - \tau_\text{prev}| \le` ``rate`` [N·m]; needs
        ``tau_prev`` in :func:`allocate`.

    Examples
    --------
    >>> Limits(tau_max=20.0).bounds(6)[0]
    array([-20., -20., -20., -20., -20., -20.])
    """

    tau_max: Any
    tau_min: Any = None
    rate: Any = None
    #: Cache slots: the box for one joint count, as arrays and as lists of floats.
    _cache: Any = field(default=None, init=False, repr=False, compare=False)
    _list_cache: Any = field(default=None, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        # Checked here, where the user wrote them; the joint count is checked in bounds().
        hi = _scalar_or_vector("limits.tau_max", self.tau_max)
        object.__setattr__(self, "tau_max", hi)
        if self.tau_min is None:
            if hi < 0 if isinstance(hi, float) else np.any(hi < 0):
                raise InputError(
                    "limits.tau_max",
                    f"must be non-negative when tau_min is not given (the box is "
                    f"[-tau_max, tau_max]), got {hi}",
                )
        else:
            lo = _scalar_or_vector("limits.tau_min", self.tau_min)
            object.__setattr__(self, "tau_min", lo)
            lo_a, hi_a = np.asarray(lo), np.asarray(hi)
            # Arrays of different lengths are reported by bounds(), against the joint count.
            same = lo_a.ndim == 0 or hi_a.ndim == 0 or lo_a.shape == hi_a.shape
            if same and np.any(lo_a > hi_a):
                raise InputError("limits.tau_min", f"above tau_max: {lo} > {hi}")
        if self.rate is not None:
            rate = _scalar_or_vector("limits.rate", self.rate)
            if np.any(np.asarray(rate) < 0):
                raise InputError("limits.rate", f"must be non-negative, got {rate}")
            object.__setattr__(self, "rate", rate)

    @classmethod
    def from_urdf(cls, robot: Robot) -> Limits:
        """The effort limits of a robot read from a URDF, ``|tau_i| <= effort_i``.

        In the order of ``robot.joint_names`` [N·m for revolute joints, N for
        prismatic ones].

        Raises
        ------
        URDFError
            For a joint without an effort limit, or with one of 0 or less.
        InputError
            For a robot that was not read from a URDF.
        """
        effort = getattr(robot, "effort_limits", None)
        if effort is None:
            raise InputError("robot", "Limits.from_urdf needs a robot read from a URDF")
        return cls(tau_max=effort)

    def _lists(self, n: int) -> tuple[list[float], list[float]]:
        """:meth:`bounds` without ``tau_prev``, as lists of floats (cached)."""
        cached = self._list_cache
        if cached is not None and cached[0] == n:
            return cached[1], cached[2]
        lo, hi = self.bounds(n)
        object.__setattr__(self, "_list_cache", (n, lo.tolist(), hi.tolist()))
        return self._lists(n)

    def bounds(self, n: int, tau_prev: ArrayLike | None = None) -> tuple[FloatArray, FloatArray]:
        """The effective ``(lower, upper)`` torque bounds for ``n`` joints [N·m].

        Raises
        ------
        InputError
            For a wrong shape, a non-finite entry, ``tau_min > tau_max``, a
            rate bound without ``tau_prev`` or a rate box that misses the
            torque box.
        """
        cached = self._cache
        if tau_prev is None and cached is not None and cached[0] == n:
            return cached[1], cached[2]
        hi = _per_joint("limits.tau_max", self.tau_max, n)
        lo = -hi if self.tau_min is None else _per_joint("limits.tau_min", self.tau_min, n)
        bad = np.flatnonzero(lo > hi)
        if bad.size:
            raise InputError(
                "limits.tau_min", f"above tau_max at joints {bad.tolist()}: {lo[bad]} > {hi[bad]}"
            )
        if self.rate is not None:
            rate = _per_joint("limits.rate", self.rate, n)
            if tau_prev is None:
                raise InputError("tau_prev", "Limits.rate needs the previous torque tau_prev")
            prev = check.vector("tau_prev", tau_prev, n)
            lo, hi = np.maximum(lo, prev - rate), np.minimum(hi, prev + rate)
            bad = np.flatnonzero(lo > hi)
            if bad.size:
                raise InputError(
                    "limits.rate",
                    f"the rate box around tau_prev misses the torque box at joints {bad.tolist()}",
                )
        else:
            if tau_prev is not None:
                raise InputError("tau_prev", _NO_RATE)
            lo.setflags(write=False)
            hi.setflags(write=False)
            object.__setattr__(self, "_cache", (n, lo, hi))
        return lo, hi


_NO_RATE = "given without Limits(rate=...): there is no rate bound to apply"


def torque_bounds(
    limits: Limits | None, n: int, tau_prev: ArrayLike | None = None
) -> tuple[FloatArray, FloatArray] | None:
    """The effective torque box of ``limits`` for ``n`` joints [N·m]; ``None`` without limits.

    Raises
    ------
    InputError
        As :meth:`Limits.bounds`, and for a ``tau_prev`` without a rate bound.
    """
    if limits is None:
        if tau_prev is not None:
            raise InputError("tau_prev", _NO_RATE)
        return None
    return limits.bounds(n, tau_prev)


@dataclass(frozen=True, eq=False)
class Thrusters:
    """Vehicle thrusters: the platform receives ``B_u @ u`` at B.

    Parameters
    ----------
    B_u : (d, m) array_like
        Wrench at B per unit command, ``d`` = 3 (planar ``(f_x, f_y, m)``) or
        6 (spatial ``(f, m)``) [N, N·m per unit].
    u_min, u_max : float or (m,) array_like
        Command bounds.
    cost : float, (m,) or (m, m) array_like
        Thrust cost ``u^T C u`` in the effort level: a scalar times the
        identity, a diagonal, or an SPD matrix.
    frame : {"world", "vehicle"}
        The axes of ``B_u``. ``"world"``: fixed in the world (the planar
        model's ideal thrusters). ``"vehicle"``: fixed to the vehicle, turned
        into world axes at every configuration (:meth:`matrix`), as thrusters
        bolted to a hull are (:meth:`from_layout`).
    """

    B_u: Any
    u_min: Any
    u_max: Any
    cost: Any = 1.0
    frame: str = "world"

    def __post_init__(self) -> None:
        # C-contiguous: the compiled kernels take it as it is.
        B = np.ascontiguousarray(check.matrix("thrusters.B_u", self.B_u, (None, None)))
        if B.shape[0] not in (3, 6):
            raise InputError(
                "thrusters.B_u", f"expected 3 (planar) or 6 (spatial) rows, got {B.shape[0]}"
            )
        if self.frame not in ("world", "vehicle"):
            raise InputError(
                "thrusters.frame", f"expected 'world' or 'vehicle', got {self.frame!r}"
            )
        if self.frame == "vehicle" and B.shape[0] != 6:
            raise InputError("thrusters.frame", "'vehicle' axes need a 6-row (spatial) B_u")
        m = B.shape[1]
        if m == 0:
            raise InputError("thrusters.B_u", "needs at least one thruster column")
        lo = _per_joint("thrusters.u_min", _scalar_or_vector("thrusters.u_min", self.u_min), m)
        hi = _per_joint("thrusters.u_max", _scalar_or_vector("thrusters.u_max", self.u_max), m)
        if np.any(lo > hi):
            raise InputError("thrusters.u_min", f"above u_max: {lo} > {hi}")
        c = np.asarray(self.cost, dtype=float)
        if c.ndim == 0:
            c = np.full(m, float(c))
        if c.ndim == 1:
            c = check.vector("thrusters.cost", c, m)
            if np.any(c <= 0):
                raise InputError("thrusters.cost", f"must be positive, got {c}")
            C = np.diag(c)
        else:
            C = check.spd("thrusters.cost", c, m)
        for name, value in (("B_u", B), ("u_min", lo), ("u_max", hi), ("cost", C)):
            value.setflags(write=False)
            object.__setattr__(self, name, value)

    @property
    def m(self) -> int:
        """Number of thrusters."""
        return int(self.B_u.shape[1])

    def matrix(self, kin: Kinematics) -> FloatArray:
        """``B_u`` in world axes at this configuration (the vehicle's attitude turns it).

        C-contiguous, as the compiled kernels take it.
        """
        if self.frame == "world":
            out: FloatArray = self.B_u
            return out
        out = self.matrices(kin.R_b[None])[0]  # type: ignore[attr-defined]
        return np.ascontiguousarray(out)

    def matrices(self, R_b: FloatArray) -> FloatArray:
        """:meth:`matrix` at every vehicle attitude ``R_b`` (N, 3, 3): (N, d, m)."""
        R = np.asarray(R_b, dtype=float)
        if self.frame == "world":
            return np.broadcast_to(self.B_u, (len(R), *self.B_u.shape))
        return np.concatenate((R @ self.B_u[:3], R @ self.B_u[3:]), axis=1)

    @classmethod
    def from_layout(
        cls,
        positions: ArrayLike,
        directions: ArrayLike,
        u_min: Any,
        u_max: Any,
        cost: Any = 1.0,
        *,
        point_b: ArrayLike = (0.0, 0.0, 0.0),
    ) -> Thrusters:
        r"""Thrusters fixed to the vehicle, from where they sit and where they push.

        Thruster ``i`` at :math:`p_i` pushing along the unit :math:`d_i`
        (vehicle frame) gives the wrench :math:`(d_i,\ (p_i - B) \times d_i)`
        at B per unit command [N]; the matrix is turned into world axes at
        every configuration (``frame="vehicle"``).

        Parameters
        ----------
        positions, directions : (m, 3) array_like
            Thruster positions [m] and thrust directions (normalised here),
            in the vehicle frame.
        u_min, u_max : float or (m,) array_like
            Thrust bounds [N] (reverse thrust is negative).
        cost : float, (m,) or (m, m) array_like
            Thrust cost, as for :class:`Thrusters`.
        point_b : (3,) array_like
            B in the vehicle frame [m], as given to the robot.
        """
        P = check.matrix("positions", positions, (None, 3))
        D = check.matrix("directions", directions, (P.shape[0], 3))
        norms = np.linalg.norm(D, axis=1)
        if np.any(norms == 0.0):
            raise InputError("directions", "every thrust direction must be non-zero")
        D = D / norms[:, None]
        r = P - check.vector("point_b", point_b, 3)
        B = np.vstack((D.T, np.cross(r, D).T))
        return cls(B, u_min, u_max, cost, frame="vehicle")

    @cached_property
    def _cost_LT(self) -> FloatArray:
        """``L^T`` of the cost's Cholesky factor ``C = L L^T`` (C-contiguous)."""
        out: FloatArray = np.ascontiguousarray(np.linalg.cholesky(self.cost).T)
        return out

    @classmethod
    def planar(cls, f_max: float, m_max: float, cost: float = 1.0) -> Thrusters:
        """Three ideal thrusters acting directly on ``(f_x, f_y, m)`` at B."""
        fm = check.scalar("f_max", f_max, positive=True)
        mm = check.scalar("m_max", m_max, positive=True)
        hi = np.array([fm, fm, mm])
        return cls(np.eye(3), -hi, hi, cost)


@dataclass(frozen=True, eq=False)
class WrenchLimits:
    """A linear capacity ``G @ w <= h`` on a planar ``(f_x, f_y, m)`` or spatial ``(f, m)`` wrench.

    Use :meth:`box`, :meth:`friction` (planar) or :meth:`contact` (spatial)
    to build the common cases.

    Parameters
    ----------
    G : (k, 3) or (k, 6) array_like
        Rows of the polygon.
    h : (k,) array_like
        Right-hand sides [N or N·m].
    """

    G: Any
    h: Any

    def __post_init__(self) -> None:
        G = check.matrix("wrench_limits.G", self.G, (None, None))
        if G.shape[1] not in (3, 6):
            raise InputError(
                "wrench_limits.G", f"expected 3 (planar) or 6 (spatial) columns, got {G.shape[1]}"
            )
        h = check.vector("wrench_limits.h", self.h, G.shape[0])
        object.__setattr__(self, "G", G)
        object.__setattr__(self, "h", h)

    @classmethod
    def box(cls, lower: ArrayLike, upper: ArrayLike) -> WrenchLimits:
        """``lower <= w <= upper`` element by element (3 or 6 entries) [N, N·m]."""
        lo = check.vector("lower", lower)
        hi = check.vector("upper", upper, lo.shape[0])
        if np.any(lo > hi):
            raise InputError("lower", f"above upper: {lo} > {hi}")
        eye = np.eye(lo.shape[0])
        return cls(np.vstack((eye, -eye)), np.concatenate((hi, -lo)))

    @classmethod
    def contact(
        cls,
        mu: float,
        normal: ArrayLike,
        *,
        half_size: tuple[float, float],
        torsion: float,
        preload: float = 0.0,
        max_normal: float | None = None,
        tangent: ArrayLike | None = None,
    ) -> WrenchLimits:
        r"""A rectangular contact pressing along ``normal``: friction pyramid, torsion, CoP.

        For a 6-D wrench ``w = (f, m)`` (moment about the contact point) with
        :math:`f_n = f\cdot n + p` (``p`` a clamp's squeeze preload) and the
        tangent axes :math:`t_1, t_2`:

        - friction pyramid: :math:`|f\cdot t_k| \le \mu f_n / \sqrt 2`
          (inside the cone :math:`\|f_t\| \le \mu f_n`), :math:`f_n \ge 0`;
        - torsion: :math:`|m \cdot n| \le` ``torsion`` :math:`f_n` [m];
        - centre of pressure within the rectangle ``half_size = (a_1, a_2)``
          [m]: :math:`|m\cdot t_2| \le a_1 f_n`, :math:`|m\cdot t_1| \le a_2 f_n`;
        - optionally :math:`f\cdot n \le` ``max_normal`` [N].

        Parameters
        ----------
        mu : float
            Friction coefficient, positive.
        normal : (3,) array_like
            Direction into the surface, world axes (normalised here).
        half_size : (float, float)
            Half extents of the contact along ``t_1`` and ``t_2`` [m].
        torsion : float
            Torsional friction arm: largest ``|m_n| / f_n`` [m].
        preload, max_normal : float
            As for :meth:`friction` [N].
        tangent : (3,) array_like, optional
            ``t_1`` (projected to be normal to ``normal``); default any.
        """
        mu_ = check.scalar("mu", mu, positive=True)
        n = check.vector("normal", normal, 3)
        if float(np.linalg.norm(n)) == 0.0:
            raise InputError("normal", "must be a non-zero direction")
        n = n / np.linalg.norm(n)
        if tangent is None:
            guess = np.eye(3)[int(np.argmin(np.abs(n)))]
        else:
            guess = check.vector("tangent", tangent, 3)
        t1 = guess - (guess @ n) * n
        if float(np.linalg.norm(t1)) < 1e-9:
            raise InputError("tangent", "must not be parallel to the normal")
        t1 /= np.linalg.norm(t1)
        t2 = np.cross(n, t1)
        a1, a2 = check.vector("half_size", half_size, 2)  # two half extents, finite
        for i, v in enumerate((a1, a2)):
            if v <= 0:
                raise InputError(f"half_size[{i}]", f"must be positive, got {v}")
        tors = check.scalar("torsion", torsion, positive=True)
        p = check.scalar("preload", preload)
        if p < 0:
            raise InputError("preload", f"a squeeze preload must be non-negative, got {p}")
        z = np.zeros(3)
        mu_k = mu_ / np.sqrt(2.0)
        # Each row: G @ w <= h, with f_n = n.f + p moved to the right-hand side.
        rows: list[np.ndarray] = [np.concatenate((-n, z))]
        h = [p]
        for t in (t1, t2):
            for sgn in (1.0, -1.0):
                rows.append(np.concatenate((sgn * t - mu_k * n, z)))
                h.append(mu_k * p)
        for axis, arm in ((n, tors), (t2, a1), (t1, a2)):
            for sgn in (1.0, -1.0):
                rows.append(np.concatenate((-arm * n, sgn * axis)))
                h.append(arm * p)
        if max_normal is not None:
            rows.append(np.concatenate((n, z)))
            h.append(check.scalar("max_normal", max_normal, positive=True))
        return cls(np.array(rows), np.array(h))

    @classmethod
    def friction(
        cls,
        mu: float,
        normal: ArrayLike,
        *,
        preload: float = 0.0,
        max_normal: float | None = None,
        max_moment: float | None = None,
    ) -> WrenchLimits:
        r"""A friction polygon for a grasp that presses along ``normal``.

        With :math:`f_n = f\cdot n + p` (``p`` the clamp's squeeze preload) and
        :math:`f_t = f\cdot t`: :math:`|f_t| \le \mu f_n`, :math:`f_n \ge 0`,
        optionally :math:`f\cdot n \le` ``max_normal`` and
        :math:`|m| \le` ``max_moment``.

        Parameters
        ----------
        mu : float
            Friction coefficient, positive.
        normal : (2,) array_like
            Direction into the surface, in the world frame (normalised here).
        preload : float
            Clamp squeeze force that adds to the normal force [N].
        max_normal, max_moment : float, optional
            Capacities [N], [N·m].
        """
        mu_ = check.scalar("mu", mu, positive=True)
        nv = check.vector("normal", normal, 2)
        norm = float(np.linalg.norm(nv))
        if norm == 0.0:
            raise InputError("normal", "must be a non-zero direction")
        nx, ny = nv / norm
        p = check.scalar("preload", preload)
        if p < 0:
            raise InputError("preload", f"a squeeze preload must be non-negative, got {p}")
        rows = [
            [-nx, -ny, 0.0],
            [-ny - mu_ * nx, nx - mu_ * ny, 0.0],
            [ny - mu_ * nx, -nx - mu_ * ny, 0.0],
        ]
        h = [p, mu_ * p, mu_ * p]
        if max_normal is not None:
            rows.append([nx, ny, 0.0])
            h.append(check.scalar("max_normal", max_normal, positive=True))
        if max_moment is not None:
            mm = check.scalar("max_moment", max_moment, positive=True)
            rows += [[0.0, 0.0, 1.0], [0.0, 0.0, -1.0]]
            h += [mm, mm]
        return cls(np.array(rows), np.array(h))
