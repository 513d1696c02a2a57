r"""The backend-free prioritised problem: hard constraints plus ordered levels.

Variables :math:`x \in \mathbb{R}^N`. Hard: :math:`l_b \le x \le u_b` and
:math:`l_C \le C x \le u_C`. Level :math:`k` asks
:math:`l_k \le A_k x \le u_k` (an equality where :math:`l_k = u_k`, a
tolerance band elsewhere) and measures its residual as the part of
:math:`A_k x` outside :math:`[l_k, u_k]`, weighted row by row by :math:`d_k`:

.. math::

    \rho_k(x) = D_k \,\big(A_k x - \Pi_{[l_k, u_k]}(A_k x)\big)

Strict priority minimises :math:`\|\rho_1\|`, then :math:`\|\rho_2\|` while
keeping :math:`\rho_1` optimal, and so on; weighted priority minimises
:math:`\sum_k \omega_k \|\rho_k\|^2` once.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..._validate import FloatArray
from ..backends.base import violation

__all__ = ["Level", "PrioritisedProblem"]


@dataclass(frozen=True, eq=False)
class Level:
    """One priority level.

    Attributes
    ----------
    name : str
        ``"task"``, ``"compensation"``, ``"effort"`` or a user's name.
    A : (r, N) ndarray
        Rows of the level.
    lower, upper : (r,) ndarray
        Target interval of each row; equal for an equality.
    weights : (r,) ndarray
        Positive row weights of the residual (1 = plain Euclidean norm).
    """

    name: str
    A: FloatArray
    lower: FloatArray
    upper: FloatArray
    weights: FloatArray

    @classmethod
    def equality(
        cls, name: str, A: FloatArray, b: FloatArray, weights: FloatArray | None = None
    ) -> Level:
        """A level ``A x = b``."""
        w = np.ones(A.shape[0]) if weights is None else weights
        return cls(name, A, b, b, w)

    @property
    def is_equality(self) -> bool:
        """True when every row is an equality."""
        return bool(np.all(self.lower == self.upper))

    def residual(self, x: FloatArray) -> FloatArray:
        r"""Weighted residual :math:`\rho(x)` of this level."""
        Ax = self.A @ x
        res: FloatArray = self.weights * (Ax - np.clip(Ax, self.lower, self.upper))
        return res


@dataclass(frozen=True, eq=False)
class PrioritisedProblem:
    """Hard constraints and levels in priority order; see the module docstring.

    Attributes
    ----------
    lb, ub : (N,) ndarray
        Variable bounds (``inf`` for none).
    C : (p, N) ndarray
        Hard constraint rows.
    cl, cu : (p,) ndarray
        Their bounds.
    levels : tuple of Level
        Highest priority first.
    row_names : tuple of str
        One name per row of ``C`` then per bound of ``x``, for reporting
        active constraints.
    """

    lb: FloatArray
    ub: FloatArray
    C: FloatArray
    cl: FloatArray
    cu: FloatArray
    levels: tuple[Level, ...]
    row_names: tuple[str, ...] = field(default_factory=tuple)

    @property
    def n(self) -> int:
        """Number of variables."""
        return int(self.lb.shape[0])

    def violation(self, x: FloatArray) -> float:
        """Largest violation of a hard constraint at ``x``."""
        return violation(x, self.lb, self.ub, self.C, self.cl, self.cu)

    def active(self, x: FloatArray, tol: float) -> tuple[str, ...]:
        """Hard constraints within ``tol`` (relative) of a bound at ``x``.

        Names are ``"<row>:upper"`` or ``"<row>:lower"``; equality rows are
        not listed.
        """
        p = self.C.shape[0]
        values = np.concatenate((self.C @ x, x)) if p else x
        lo = np.concatenate((self.cl, self.lb)) if p else self.lb
        hi = np.concatenate((self.cu, self.ub)) if p else self.ub
        scale = tol * np.maximum(1.0, np.abs(values))
        names: list[str] = []
        for i in np.flatnonzero((lo < hi) & (np.abs(values - hi) <= scale)):
            names.append(f"{self.row_names[i]}:upper")
        for i in np.flatnonzero((lo < hi) & (np.abs(values - lo) <= scale)):
            names.append(f"{self.row_names[i]}:lower")
        return tuple(names)
