"""Building the backend-free prioritised problem of one QP allocation.

See :mod:`dualarm_alloc.allocators.cascade` for the formulation (loop and paper statics).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from .. import _validate as check
from .._fast.codes import NO_MOTION
from .._validate import FloatArray
from ..dynamics.tree import InertialLoad
from ..exceptions import InputError
from ..limits import torque_bounds
from ..robot import Kinematics
from ..statics import transport
from .hierarchy import Level, PrioritisedProblem
from .options import DEFAULT_ORDER, QPOptions

__all__ = ["DEFAULT_ORDER", "QPLayout", "build_problem"]


@dataclass(frozen=True, eq=False)
class QPLayout:
    """How to read torques and wrenches off the problem's variables.

    ``tau = T @ x + t0``. In loop statics ``x = (w_e, s_r, u)``; in paper
    statics ``x`` is ``tau`` itself.
    """

    statics: str
    T: FloatArray
    t0: FloatArray
    d: int = 3

    def tau(self, x: FloatArray) -> FloatArray:
        """Torque of the variables ``x`` [N·m]."""
        out: FloatArray = self.T @ x + self.t0
        return out

    def thrust(self, x: FloatArray) -> FloatArray:
        """Thrust commands of the variables ``x`` (empty in paper statics)."""
        out: FloatArray = x[2 * self.d :] if self.statics == "loop" else x[:0]
        return out

    def start(self, f_e: FloatArray, w_d: FloatArray) -> FloatArray:
        """A first guess of the variables: ``tau = 0`` (loop: ``s_r = -w_d``, no thrust)."""
        x = np.zeros(self.T.shape[1])
        if self.statics == "loop":
            x[self.d : 2 * self.d] = -w_d
        return x


def _row_weights(row_weights: Mapping[str, ArrayLike] | None, name: str, k: int) -> FloatArray:
    if not row_weights or name not in row_weights:
        return np.ones(k)
    field = f"row_weights[{name!r}]"
    w = check.real_array(field, row_weights[name])
    w = np.full(k, float(w)) if w.ndim == 0 else check.vector(field, w, k)
    if np.any(w <= 0) or not np.all(np.isfinite(w)):
        raise InputError(f"row_weights[{name!r}]", f"must be positive and finite, got {w}")
    return w


def build_problem(
    kin: Kinematics,
    f_e: FloatArray,
    w_d: FloatArray,
    options: QPOptions,
    *,
    weight: FloatArray | None = None,
    tau_prev: ArrayLike | None = None,
    load: InertialLoad | None = None,
) -> tuple[PrioritisedProblem, QPLayout]:
    """Build the backend-free prioritised problem of one allocation.

    Parameters
    ----------
    kin : Kinematics
        The configuration's kinematics.
    f_e, w_d : (3,) ndarray
        Task wrench at E and disturbance at B [N, N, N·m], checked.
    options : QPOptions
        The QP's options.
    weight : (n, n) ndarray, optional
        SPD effort weight, checked.
    tau_prev : (n,) ndarray, optional
        Previous torque, for the rate bound [N·m].
    load : InertialLoad, optional
        A motion's inertial load: its torque joins (S) (the paper's
        bookkeeping reads ``tau - t_in``), its momentum rate the clamp's balance.

    Returns
    -------
    problem : PrioritisedProblem
        Hard constraints and levels in the requested order.
    layout : QPLayout
        How to read ``tau`` off the solution.
    """
    n = kin.n
    statics, limits, thrusters = options.statics, options.limits, options.thrusters
    clamp_limits, contact_limits = options.clamp_limits, options.contact_limits
    band = options.task_band
    L = np.eye(n) if weight is None else np.linalg.cholesky(weight)
    t_in = NO_MOTION if load is None else load.tau
    at_b = w_d if load is None else w_d - load.wrench_b  # what the clamp's balance carries at B
    box = torque_bounds(limits, n, tau_prev)
    tau_lo, tau_hi = (None, None) if box is None else box

    if statics == "paper":
        J = kin.J_e
        P = np.linalg.solve(J @ J.T, J)  # (J_e^T)^+
        task_b, comp_b = f_e, -(kin.J_b.T @ w_d)
        if load is not None:  # the bookkeeping of the torque left for the statics, tau - t_in
            task_b, comp_b = task_b + P @ t_in, comp_b + kin.Gamma.T @ t_in
        rows = {
            "task": (P, task_b),
            "compensation": (kin.Gamma.T, comp_b),
            "effort": (L.T, np.zeros(n)),
        }
        lb = np.full(n, -np.inf) if tau_lo is None else tau_lo
        ub = np.full(n, np.inf) if tau_hi is None else tau_hi
        C, cl, cu = np.zeros((0, n)), np.zeros(0), np.zeros(0)
        names = tuple(f"tau[{i}]" for i in range(n))
        layout = QPLayout("paper", np.eye(n), np.zeros(n), kin.J_e.shape[0])
    else:
        d = kin.J_e.shape[0]
        m = 0 if thrusters is None else thrusters.m
        N = 2 * d + m
        Bu = np.zeros((d, 0)) if thrusters is None else thrusters.matrix(kin)
        LcT = np.zeros((0, 0)) if thrusters is None else thrusters._cost_LT
        from .._fast.loop_statics import loop_matrices  # numba loads on first use

        T, t0, effort_A, effort_b = loop_matrices(
            kin._JeT, kin._JBT, Bu, w_d, L.T.copy(), LcT, t_in
        )
        sel = np.eye(N)
        rows = {
            "task": (sel[:d], f_e),
            "compensation": (sel[d : 2 * d], np.zeros(d)),
            "effort": (effort_A, effort_b),
        }
        lb, ub = np.full(N, -np.inf), np.full(N, np.inf)
        if thrusters is not None:
            lb[2 * d :], ub[2 * d :] = thrusters.u_min, thrusters.u_max
        C_rows: list[FloatArray] = []
        cl_rows: list[FloatArray] = []
        cu_rows: list[FloatArray] = []
        name_rows: list[str] = []
        if tau_lo is not None and tau_hi is not None:
            C_rows.append(T)
            cl_rows.append(tau_lo - t0)
            cu_rows.append(tau_hi - t0)
            name_rows += [f"tau[{i}]" for i in range(n)]
        if clamp_limits is not None:
            # w_O = T_B (w_d + s_r + B_u u) - T_E w_e: the one formula (statics.clamp_wrench).
            TB = transport(kin.p_b)
            TE = transport(kin.p_e)
            parts = [-TE, TB] + ([] if thrusters is None else [TB @ thrusters.matrix(kin)])
            C_rows.append(clamp_limits.G @ np.hstack(parts))
            k = clamp_limits.G.shape[0]
            cl_rows.append(np.full(k, -np.inf))
            cu_rows.append(clamp_limits.h - clamp_limits.G @ (TB @ at_b))
            name_rows += [f"w_O[{i}]" for i in range(k)]
        if contact_limits is not None:
            k = contact_limits.G.shape[0]
            C_rows.append(contact_limits.G @ sel[:d])
            cl_rows.append(np.full(k, -np.inf))
            cu_rows.append(contact_limits.h)
            name_rows += [f"w_e[{i}]" for i in range(k)]
        C = np.vstack(C_rows) if C_rows else np.zeros((0, N))
        cl = np.concatenate(cl_rows) if cl_rows else np.zeros(0)
        cu = np.concatenate(cu_rows) if cu_rows else np.zeros(0)
        var_names = [f"w_e[{i}]" for i in range(d)] + [f"s_r[{i}]" for i in range(d)]
        names = tuple(name_rows + var_names + [f"u[{i}]" for i in range(m)])
        layout = QPLayout("loop", T, t0, d)

    levels = []
    for name in options.order:
        A, b = rows[name]
        w = _row_weights(options.row_weights, name, A.shape[0])
        if name == "task" and band is not None:
            levels.append(Level(name, A, b - band, b + band, w))
        else:
            levels.append(Level.equality(name, A, b, w))
    return PrioritisedProblem(lb, ub, C, cl, cu, tuple(levels), names), layout
