"""Newton's method with a backtracking line search, for the loop-closure solves."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from ._validate import FloatArray
from .exceptions import InputError

__all__ = ["check_newton", "newton"]


def check_newton(tol: Any, max_iter: Any) -> None:
    """``tol`` a positive finite number and ``max_iter`` a positive integer, or InputError."""
    if isinstance(tol, bool) or not isinstance(tol, (int, float, np.floating, np.integer)):
        raise InputError("tol", f"expected a positive number, got {tol!r}")
    if not (math.isfinite(float(tol)) and float(tol) > 0.0):
        raise InputError("tol", f"expected a positive finite number, got {tol!r}")
    if isinstance(max_iter, bool) or not isinstance(max_iter, (int, np.integer)) or max_iter < 1:
        raise InputError("max_iter", f"expected a positive integer, got {max_iter!r}")


def newton(
    g: Callable[[FloatArray], FloatArray],
    jacobian: Callable[[FloatArray], FloatArray],
    x0: FloatArray,
    *,
    tol: float,
    max_iter: int,
    free: Sequence[int] | None = None,
) -> tuple[FloatArray, FloatArray, int]:
    """Solve ``g(x) = 0`` from ``x0``, moving only the coordinates ``free`` (default all).

    Each step is the least-squares (minimum-norm) Newton step on ``jacobian(x)``
    (the columns of ``free``), halved until ``|g|`` decreases (or the step is
    1e-4 of the full one), so that the residual never grows near a reach
    boundary.

    Returns
    -------
    x, g(x), iterations
        Converged iff ``max |g(x)| <= tol``; the caller raises otherwise.
    """
    check_newton(tol, max_iter)
    x = x0.copy()
    r = g(x)
    iterations = 0
    while float(np.max(np.abs(r))) > tol and iterations < max_iter:
        iterations += 1
        try:
            step = np.linalg.lstsq(jacobian(x), -r, rcond=None)[0]
        except np.linalg.LinAlgError:  # pragma: no cover - lstsq rarely raises
            break
        t, norm = 1.0, float(np.linalg.norm(r))
        while True:
            trial = x.copy()
            if free is None:
                trial += t * step
            else:
                trial[list(free)] += t * step
            r_new = g(trial)
            if float(np.linalg.norm(r_new)) < norm or t < 1e-4:
                break
            t *= 0.5
        x, r = trial, r_new
    return x, r, iterations
