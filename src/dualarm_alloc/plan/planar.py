r"""The planar planner: a nonlinear program over the independent joints at every knot.

**Variables.** At each knot ``k`` of the task's time grid, the independent
joints ``u_k = q_k[independent]`` (3 of the paper robot's 6); the dependent
ones follow by closing the loop on the tool's pose (:meth:`DualArm.close_loop`,
Newton to 1e-12), so the closure holds at every knot by construction. With
``start="fixed"`` the first knot is the scenario's own start; ``"free"`` lets
the plan choose it. With the objective ``"peak_torque"`` an epigraph variable
``z`` joins them.

**Objectives** (of the ``exact`` allocation, the one that delivers ``f_e``
and balances the vehicle at every knot, under the current's drag at the
planned pose of the hull):

- ``"peak_torque"``: :math:`\max_{k,i} |\tau^*_{k,i}|`, as ``min z`` subject to
  :math:`-z \le \tau^*_{k,i} \le z` (an epigraph, not a non-smooth max);
- ``"capability"``: the largest platform wrench :math:`|s_r|` the QP within
  ``limits`` leaves to the vehicle along the motion (0: compensated at every
  knot). For the 3 + 3 robot the exact torque is the only one that delivers
  ``f_e`` and balances the vehicle (six joints, six equations), so the QP
  leaves nothing exactly where :math:`|\tau^*|_\infty` is within the limit: the
  plan minimises the peak and is judged by the QP itself;
- ``"effort"``: :math:`\sum_k |\tau^*_k|^2 \Delta t` [N²·m²·s].

**Constraints.** B's speed :math:`|p_{k+1} - p_k| \le v \Delta t`, its
acceleration :math:`|p_{k+1} - 2 p_k + p_{k-1}| \le a \Delta t^2`, the yaw rate
and yaw acceleration likewise; each joint within ``max_joint_change`` of the
minimum-change motion (which keeps the arms' reach and branch: no elbow
flips); and the joints' limits where the robot has them.

**Derivatives** are the library's own: a knot's configuration moves with its
independent joints along :math:`\Gamma = \partial q / \partial u` (the
null-space basis of the closure, ``batch_kinematics``); B's position and yaw
along :math:`J_B \Gamma`; the torques by central differences along the columns
of :math:`\Gamma` (the exact allocation of the whole batch, six calls). The
tests check every Jacobian against finite differences of the closed loop.

**Solver.** scipy's SLSQP from the minimum-change motion; the plan is never
worse than it (if the solver ends worse, the baseline is returned with the
status saying so).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from time import perf_counter
from typing import Any

import numpy as np

from .._validate import FloatArray
from ..exceptions import InputError, LoopClosureError, SingularConfigurationError

__all__ = ["OBJECTIVES", "PlannedMotion", "plan_motion"]

OBJECTIVES = ("peak_torque", "capability", "effort")
#: The step of the torques' central differences along Γ [rad].
FD_STEP = 1e-6
#: How far inside its reach each knot's dependent sub-chain is kept, as a fraction of
#: the reachable interval (0.02 of the paper robot's 0.4 m: 8 mm).
REACH_MARGIN = 0.02


@dataclass(frozen=True, eq=False)
class PlannedMotion:
    """A planned self-motion and the minimum-change motion it improves on.

    Attributes
    ----------
    t : (N,) ndarray
        Knot times [s].
    q : (N, n) ndarray
        The planned closed configurations [rad].
    poses : (N, 3) ndarray
        The tool's path ``(x, y, theta)`` [m, m, rad].
    f_e, w_d : (N, 3) ndarray
        The task wrench, and the current's drag at B along the planned motion.
    tau : (N, n) ndarray
        The exact allocation along the plan [N·m].
    baseline_q, baseline_w_d, baseline_tau : ndarray
        The same for the minimum-change motion under the same current.
    objective : str
        The objective.
    value, baseline_value : float
        The objective of the plan and of the baseline.
    status : str
        ``"optimal"`` (the solver converged), ``"improved"`` (it stopped early
        with a better motion), or ``"baseline"`` (nothing better was found: the
        baseline is returned).
    iterations : int
        Solver iterations.
    robot : DualArm
        The (scaled) robot planned for.
    history : list of float
        The objective of the allocation at each iterate (the iterates need not be
        feasible: the vehicle's bounds hold at the end).
    elapsed : float
        Wall time of the planning [s].
    message : str
        The solver's message.
    """

    t: FloatArray
    q: FloatArray
    poses: FloatArray
    f_e: FloatArray
    w_d: FloatArray
    tau: FloatArray
    baseline_q: FloatArray
    baseline_w_d: FloatArray
    baseline_tau: FloatArray
    objective: str
    value: float
    baseline_value: float
    status: str
    iterations: int
    robot: Any
    history: list[float] = field(default_factory=list)
    elapsed: float = 0.0
    message: str = ""

    @property
    def improvement(self) -> float:
        """How much lower the plan's objective is than the baseline's, as a fraction."""
        return 1.0 - self.value / self.baseline_value if self.baseline_value else 0.0


class _Problem:
    """The NLP of one scenario: closure, allocation, constraints and their Jacobians."""

    def __init__(self, robot: Any, t: FloatArray, poses: FloatArray, f_e: FloatArray,
                 current: Any, drag: Any, q_base: FloatArray, *, vehicle_speed: float,
                 vehicle_accel: float, yaw_rate: float, yaw_accel: float) -> None:  # fmt: skip
        self.robot, self.t, self.poses, self.f_e = robot, t, poses, f_e
        self.current, self.drag = current, drag
        self.q_base = q_base
        self.N, self.n = q_base.shape
        self.ind = list(robot.independent)
        self.dt = float(t[1] - t[0])
        self.bounds_v = (vehicle_speed * self.dt, vehicle_accel * self.dt**2)
        self.bounds_w = (yaw_rate * self.dt, yaw_accel * self.dt**2)
        self.m = len(self.ind)
        self._Q = q_base.copy()  # the last closed configurations: each closure's start
        self._cache: dict[bytes, dict[str, Any]] = {}

    # --- the variables -------------------------------------------------------------
    def u0(self) -> FloatArray:
        """The minimum-change motion's independent joints, knot by knot."""
        out: FloatArray = self.q_base[:, self.ind].ravel()
        return out

    def closed(self, u: FloatArray) -> FloatArray:
        """The closed configurations of the independent joints ``u`` (Newton per knot).

        Raises a LoopClosureError where a knot cannot close (a trial step of the
        solver past the arms' reach: :meth:`evaluate` reports it as such).
        """
        Q: FloatArray = self._Q.copy()
        U = u.reshape(self.N, self.m)
        for k in range(self.N):
            q = Q[k].copy()
            q[self.ind] = U[k]
            Q[k] = self.robot.close_loop(q, self.poses[k])
        self._Q = Q
        return Q

    def reach(self, u: FloatArray) -> tuple[FloatArray, FloatArray]:
        """:meth:`reach_rows` of ``u``, kept with its evaluation (the solver asks twice)."""
        e = self.evaluate(u)
        if "reach" not in e:
            e["reach"] = self.reach_rows(u)
        out: tuple[FloatArray, FloatArray] = e["reach"]
        return out

    def reach_rows(self, u: FloatArray) -> tuple[FloatArray, FloatArray]:
        """The dependent sub-chain's reach at every knot as ``g >= 0`` (two rows), and dg/du.

        ``g = (d - lo) / span - margin`` and ``(hi - d) / span - margin`` with
        :meth:`DualArm.reach`'s distance ``d`` and interval ``[lo, hi]``: the
        loop closes with a margin (:data:`REACH_MARGIN`), so that the closure's
        Newton is never asked for a pose out of reach at an accepted step.
        """
        U = u.reshape(self.N, self.m)
        nk = self.N
        g = np.empty((nk, 2))
        J = np.zeros((nk, 2, nk * self.m))
        for k in range(nk):
            q = self._Q[k].copy()
            q[self.ind] = U[k]
            d, lo, hi = self.robot.reach(q, self.poses[k])
            span = hi - lo
            g[k] = ((d - lo) / span - REACH_MARGIN, (hi - d) / span - REACH_MARGIN)
            for i, joint in enumerate(self.ind):
                qp, qm = q.copy(), q.copy()
                qp[joint] += FD_STEP
                qm[joint] -= FD_STEP
                dd = (self.robot.reach(qp, self.poses[k])[0]
                      - self.robot.reach(qm, self.poses[k])[0]) / (2 * FD_STEP)  # fmt: skip
                J[k, :, k * self.m + i] = (dd / span, -dd / span)
        return g.ravel(), J.reshape(2 * nk, nk * self.m)

    # --- what the constraints and objectives read --------------------------------
    def disturbance(self, x_b: FloatArray) -> FloatArray:
        """The current's drag at B of every knot, B at ``x_b`` (the scenario's drag model)."""
        box, c = self.robot.vehicle, self.current
        return np.array([self.drag.wrench_at_b(box, x_b[k], c.speed[k], c.angle[k])
                         for k in range(len(x_b))])  # fmt: skip

    def torques(
        self, Q: FloatArray, x_b: FloatArray | None = None
    ) -> tuple[FloatArray, FloatArray]:
        """The exact allocation at every knot, and the drag it answers (B at ``x_b`` if known)."""
        from ..batch import allocate_batch, batch_kinematics

        if x_b is None:
            x_b = batch_kinematics(self.robot, Q, nullspace=False)["x_b"]
        w_d = self.disturbance(x_b)
        return allocate_batch(self.robot, Q, self.f_e, w_d, "exact").tau, w_d

    def evaluate(self, u: FloatArray) -> dict[str, Any]:
        key = u.tobytes()
        hit = self._cache.get(key)
        if hit is not None:
            return hit
        from ..batch import batch_kinematics

        try:
            Q = self.closed(u)
            kin = batch_kinematics(self.robot, Q)
            tau, w_d = self.torques(Q, kin["x_b"])
            G = kin["Gamma"]  # (N, n, m): dq/du
            dtau = np.empty((self.N, self.n, self.m))
            for j in range(self.m):
                step = FD_STEP * G[:, :, j]
                dtau[:, :, j] = (self.torques(Q + step)[0] - self.torques(Q - step)[0]) / (
                    2 * FD_STEP
                )
        except (LoopClosureError, SingularConfigurationError):  # past reach, or singular
            return {"bad": True}
        JB = kin["J_B"] @ G  # (N, 3, m): B's (x, y, yaw) along u
        out = {"Q": Q, "tau": tau, "w_d": w_d, "x_b": kin["x_b"], "dtau": dtau, "JB": JB,
               "bad": False}  # fmt: skip
        if len(self._cache) > 8:
            self._cache.clear()
        self._cache[key] = out
        return out

    # --- the vehicle's constraints ------------------------------------------------
    def vehicle(self, e: dict[str, Any]) -> tuple[FloatArray, FloatArray]:
        """B's speed, acceleration, yaw rate and yaw acceleration as ``g >= 0``, and dg/du."""
        if "vehicle" not in e:
            e["vehicle"] = self.vehicle_rows(e)
        out: tuple[FloatArray, FloatArray] = e["vehicle"]
        return out

    def vehicle_rows(self, e: dict[str, Any]) -> tuple[FloatArray, FloatArray]:
        """:meth:`vehicle`, computed."""
        x_b, JB = e["x_b"], e["JB"]
        N, m = self.N, self.m
        rows: list[FloatArray] = []
        jac: list[FloatArray] = []

        for axes, (b1, b2) in (((0, 1), self.bounds_v), ((2,), self.bounds_w)):
            ax = list(axes)
            P = x_b[:, ax]
            D = JB[:, ax, :]
            for order, bound, weights in ((1, b1, (-1.0, 1.0)), (2, b2, (1.0, -2.0, 1.0))):
                for k in range(N - order):
                    idx = range(k, k + order + 1)
                    d: FloatArray = np.zeros(len(ax))
                    for w, i in zip(weights, idx, strict=True):
                        d = d + w * P[i]
                    if len(ax) == 1:
                        d = np.array([math.remainder(float(d[0]), 2 * math.pi)])
                    rows.append(np.array([1.0 - float(d @ d) / bound**2]))
                    g = np.zeros(N * m)
                    for w, i in zip(weights, idx, strict=True):
                        g[i * m : (i + 1) * m] += -2.0 * w * (d @ D[i]) / bound**2
                    jac.append(g)
        return np.concatenate(rows), np.array(jac)


def plan_motion(
    config: Any = None,
    *,
    objective: str = "peak_torque",
    vehicle_speed: float = 0.1,
    vehicle_accel: float = 0.05,
    yaw_rate: float = 0.1,
    yaw_accel: float = 0.05,
    start: str = "fixed",
    max_joint_change: float = 1.0,
    limits: Any = None,
    controls: int = 12,
    max_iter: int = 200,
    tol: float = 1e-6,
    progress: Callable[[int, float], None] | None = None,
) -> PlannedMotion:
    """Plan the self-motion of the paper's scenario that needs the least (see the module).

    Parameters
    ----------
    config : ScenarioConfig, optional
        The scenario (its robot, arc, current and seed); the default's
        1001 steps are many knots: ``ScenarioConfig(steps=101)`` plans in seconds.
    objective : {"peak_torque", "capability", "effort"}
        What to minimise (see the module).
    limits : Limits or float, optional
        The QP's torque limits of ``"capability"`` (a float: the same on every
        joint) [N·m]; required there, refused elsewhere.
    vehicle_speed, vehicle_accel : float
        Bounds on B's speed [m/s] and acceleration [m/s²], positive.
    yaw_rate, yaw_accel : float
        Bounds on the vehicle's yaw rate [rad/s] and acceleration [rad/s²].
    start : {"fixed", "free"}
        Keep the scenario's start configuration, or let the plan choose it.
    max_joint_change : float
        How far each joint may move from the minimum-change motion [rad]
        (keeps the arms on their branch).
    controls : int
        Cubic B-spline coefficients per independent joint over the task: the
        plan is the minimum-change motion plus their offset (at least 4).
    max_iter, tol : int, float
        SLSQP's iteration limit and tolerance.
    progress : callable, optional
        ``progress(iteration, objective)`` after each iteration.

    Raises
    ------
    InputError
        An unknown objective or start, a non-positive bound, a config that is
        not the planar scenario's.
    """
    from scipy.optimize import minimize

    from ..scenario import ScenarioConfig
    from ..scenario.run import disturbance_along, motion

    config = ScenarioConfig(steps=101) if config is None else config
    if not isinstance(config, ScenarioConfig):
        raise InputError("config", f"expected a ScenarioConfig, got {type(config).__name__}")
    if objective not in OBJECTIVES:
        raise InputError("objective", f"expected one of {OBJECTIVES}, got {objective!r}")
    if objective == "capability":
        from ..limits import Limits

        if limits is None:
            raise InputError("limits", "objective 'capability' needs the QP's limits")
        limits = limits if isinstance(limits, Limits) else Limits(limits)
    elif limits is not None:
        raise InputError("limits", f"are the QP's of 'capability', not of {objective!r}")
    if start not in ("fixed", "free"):
        raise InputError("start", f"expected 'fixed' or 'free', got {start!r}")
    for name, v in (("vehicle_speed", vehicle_speed), ("vehicle_accel", vehicle_accel),
                    ("yaw_rate", yaw_rate), ("yaw_accel", yaw_accel),
                    ("max_joint_change", max_joint_change), ("tol", tol)):  # fmt: skip
        if isinstance(v, bool) or not isinstance(v, int | float) or not 0 < v < math.inf:
            raise InputError(name, f"expected a positive number, got {v!r}")
    if isinstance(controls, bool) or not isinstance(controls, int) or controls < 4:
        raise InputError("controls", f"expected an integer of at least 4, got {controls!r}")
    if isinstance(max_iter, bool) or not isinstance(max_iter, int) or max_iter < 1:
        raise InputError("max_iter", f"expected a positive integer, got {max_iter!r}")
    t0 = perf_counter()
    path = motion(config)
    current, _, _ = disturbance_along(config, path, config.seed, config.current_scale)
    P = _Problem(path.robot, path.t, path.poses, path.f_e, current, config.drag, path.q,
                 vehicle_speed=vehicle_speed, vehicle_accel=vehicle_accel, yaw_rate=yaw_rate,
                 yaw_accel=yaw_accel)  # fmt: skip
    B = basis(path.t, controls, fixed_start=start == "fixed")  # (N, K)
    K, m, N = B.shape[1], P.m, P.N
    U0 = P.u0().reshape(N, m)
    base = P.evaluate(U0.ravel())
    if base["bad"]:  # pragma: no cover - the scenario's own motion closes
        raise InputError("config", "the minimum-change motion does not close")
    peak = objective in ("peak_torque", "capability")
    dt = P.dt

    def value(e: dict[str, Any]) -> float:
        tau = e["tau"]
        return float(np.abs(tau).max()) if peak else float((tau**2).sum() * dt)

    base_value = value(base)
    nc = K * m

    def u_of(x: FloatArray) -> FloatArray:
        out: FloatArray = (U0 + B @ x[:nc].reshape(K, m)).ravel()
        return out

    def to_c(J: FloatArray) -> FloatArray:
        """A Jacobian over u (rows, N m) as one over the coefficients (rows, K m)."""
        out: FloatArray = np.einsum("rki,kj->rji", J.reshape(len(J), N, m), B).reshape(len(J), nc)
        return out

    def tau_jac(e: dict[str, Any]) -> FloatArray:
        """The torques' Jacobian over the coefficients (N n, K m), from each knot's own."""
        out: FloatArray = np.einsum("kij,kl->kilj", e["dtau"], B).reshape(N * P.n, nc)
        return out

    # A trial step past the arms' reach cannot be closed: it is reported as very bad (the
    # objective high, every constraint violated), and SLSQP's line search steps back.
    BAD = 1e3

    def fun(x: FloatArray) -> float:
        if peak:
            return float(x[nc])
        e = P.evaluate(u_of(x))
        return BAD if e["bad"] else value(e) / base_value

    def grad(x: FloatArray) -> FloatArray:
        g = np.zeros(len(x))
        if peak:
            g[nc] = 1.0
            return g
        e = P.evaluate(u_of(x))
        if not e["bad"]:
            g[:] = 2 * dt * (e["tau"].ravel() @ tau_jac(e)) / base_value
        return g

    def rows(e: dict[str, Any], u: FloatArray, x: FloatArray) -> FloatArray:
        veh = P.vehicle(e)[0]
        reach = P.reach(u)[0]
        if not peak:
            return np.concatenate((veh, reach))
        tau = e["tau"].ravel() / base_value
        z = x[nc] / base_value
        return np.concatenate((z - tau, z + tau, veh, reach))

    x0 = np.concatenate((np.zeros(nc), [base_value])) if peak else np.zeros(nc)
    n_cons = len(rows(base, U0.ravel(), x0))

    def cons(x: FloatArray) -> FloatArray:
        u = u_of(x)
        e = P.evaluate(u)
        return np.full(n_cons, -BAD) if e["bad"] else rows(e, u, x)

    def cons_jac(x: FloatArray) -> FloatArray:
        u = u_of(x)
        e = P.evaluate(u)
        if e["bad"]:
            return np.zeros((n_cons, len(x)))
        J = to_c(np.vstack((P.vehicle(e)[1], P.reach(u)[1])))
        if not peak:
            return J
        Jt = tau_jac(e) / base_value
        one = np.full((Jt.shape[0], 1), 1.0 / base_value)
        return np.vstack((np.hstack((-Jt, one)), np.hstack((Jt, one)),
                          np.hstack((J, np.zeros((J.shape[0], 1))))))  # fmt: skip

    # B-spline coefficients of an offset: within +-max_joint_change, so is the offset.
    bounds = [(-max_joint_change, max_joint_change)] * nc + ([(0.0, None)] if peak else [])
    history: list[float] = []

    def step(x: FloatArray) -> None:
        e = P.evaluate(u_of(x))
        v = math.nan if e["bad"] else value(e)  # the allocation's own, not the epigraph's z
        history.append(v)
        if progress is not None:
            progress(len(history), v)

    res = minimize(fun, x0, jac=grad, method="SLSQP", bounds=bounds,
                   constraints=[{"type": "ineq", "fun": cons, "jac": cons_jac}],
                   callback=step, options={"maxiter": max_iter, "ftol": tol})  # fmt: skip
    e = P.evaluate(u_of(res.x))
    feasible = not e["bad"] and bool(P.vehicle(e)[0].min() >= -1e-6)
    planned = value(e) if not e["bad"] else math.inf
    if objective == "capability":  # judged by the QP itself, on both motions
        base_value = _left(P, base, limits)
        planned = _left(P, e, limits) if feasible else math.inf
    if not feasible or planned > base_value:
        e, planned, status = base, base_value, "baseline"
    else:
        status = "optimal" if res.success else "improved"
    return PlannedMotion(
        t=path.t, q=e["Q"], poses=path.poses, f_e=path.f_e, w_d=e["w_d"], tau=e["tau"],
        baseline_q=base["Q"], baseline_w_d=base["w_d"], baseline_tau=base["tau"],
        objective=objective, value=planned, baseline_value=base_value, status=status,
        iterations=int(res.nit), robot=path.robot, history=history, elapsed=perf_counter() - t0,
        message=str(res.message),
    )  # fmt: skip


def _left(P: _Problem, e: dict[str, Any], limits: Any) -> float:
    """The largest platform wrench the QP within ``limits`` leaves along a motion [N, N·m]."""
    from ..batch import allocate_batch

    s = allocate_batch(P.robot, e["Q"], P.f_e, e["w_d"], "qp", limits=limits).s
    return float(np.linalg.norm(s, axis=1).max())


def basis(t: FloatArray, controls: int, *, fixed_start: bool) -> FloatArray:
    """Cubic B-splines on ``controls`` coefficients over ``t`` (N, K): the plan's offsets.

    Clamped at both ends; with ``fixed_start`` the first function (the only one
    that moves the start) is dropped, so every offset is zero at ``t[0]``.
    """
    from scipy.interpolate import BSpline

    k = 3
    inner = np.linspace(t[0], t[-1], controls - k + 1)
    knots = np.concatenate(([t[0]] * k, inner, [t[-1]] * k))
    B = BSpline.design_matrix(np.clip(t, t[0], t[-1]), knots, k).toarray()
    out: FloatArray = B[:, 1:] if fixed_start else B
    return out
