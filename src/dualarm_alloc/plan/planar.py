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
minimum-change motion; the arms' branch kept (no elbow flips: each arm's
middle joint stays on its side of straight, an independent one by a row
:data:`BRANCH_MARGIN` from it, a dependent one by the closure, which refuses a
Newton that lands on the sub-chain's other branch); and the joints' limits
where the robot has them.

**Derivatives** are the library's own: a knot's configuration moves with its
independent joints along :math:`\Gamma = \partial q / \partial u` (the
null-space basis of the closure, ``batch_kinematics``); B's position and yaw
along :math:`J_B \Gamma`; the torques by central differences along the columns
of :math:`\Gamma` (the exact allocation of the whole batch, six calls). The
tests check every Jacobian against finite differences of the closed loop.

**Solver.** scipy's SLSQP from the minimum-change motion; the plan is never
worse than it (if the solver ends worse, the baseline is returned with the
status saying so).

**Knots and steps.** The plan is made on ``knots`` knots over the task (101 by
default) and put on the scenario's own steps by a cubic spline of the
independent joints through the knots, the loop closed at every step
(:func:`resample`); its value and the baseline's are those of the steps.

**Receding horizon.** With ``horizon`` [s] the planner knows only a forecast of
the current: every ``replan_every`` seconds it plans the next ``horizon`` from
the configuration it has reached, under the Gauss–Markov model's conditional
mean from the current measured then (:meth:`CurrentModel.forecast`), and moves
along that plan until the next replanning; the vehicle's acceleration bound
holds across each seam (the knot before it is a fixed history). With the
dynamic allocation, a window's rates and accelerations take the two knots
realised before it, so that they are the realised motion's. The value
reported is the one realised under the real current, even where it is worse
than the minimum-change motion's (status ``"worse"``): a controller replanning
on forecasts cannot fall back on what it learns only afterwards.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field, replace
from time import perf_counter
from typing import Any, NamedTuple, Protocol

import numpy as np

from .._validate import FloatArray
from ..exceptions import InputError, LoopClosureError, SingularConfigurationError

__all__ = ["KNOTS", "MOTIONS", "OBJECTIVES", "PlannedMotion", "plan_planar", "resample"]

OBJECTIVES = ("peak_torque", "capability", "effort", "thrust")
#: A scenario's motion: the minimum change of the joints, or planned by
#: :func:`~dualarm_alloc.plan.plan_motion`.
MOTIONS = ("min_change", "planned")
#: Knots a plan is made on by default (the scenario's steps, if fewer).
KNOTS = 101
#: The step of the torques' central differences along Γ [rad].
FD_STEP = 1e-6
#: How far inside its reach each knot's dependent sub-chain is kept, as a fraction of
#: the reachable interval (0.02 of the paper robot's 0.4 m: 8 mm).
REACH_MARGIN = 0.02
#: How far from straight an independent elbow is kept [rad] (:meth:`_Problem.branch_rows`).
BRANCH_MARGIN = 0.05
#: SLSQP is given the epigraph's rows ``(z -+ tau) / peak >= 0`` where they are within
#: ``WORKING`` of binding (the torques of at least a quarter of the peak); the rest are
#: checked at its solution, and added where they bind.
WORKING = 0.75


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
        with a better motion), ``"baseline"`` (nothing better was found: the
        baseline is returned), ``"infeasible"`` (not even the baseline keeps
        the vehicle's bounds: the task cannot be followed within them, and the
        baseline is returned only to be looked at), or, for a receding horizon
        only, ``"worse"`` (what it realised under the real current is worse than
        the baseline; it is returned all the same, as a controller could not
        have known).
    iterations : int
        Solver iterations (summed over the windows of a receding horizon).
    robot : DualArm
        The (scaled) robot planned for.
    history : list of float
        The objective of the allocation at each iterate (the iterates need not be
        feasible: the vehicle's bounds hold at the end; the first window's, for a
        receding horizon).
    elapsed : float
        Wall time of the planning [s].
    message : str
        The solver's message.
    config : ScenarioConfig
        The scenario planned (its minimum-change motion is the baseline).
    current_scale : float
        The speed factor of the current planned against (the baseline's
        calibration): a run of the plan meets the same current.
    knot_t, knot_q : ndarray
        The knots' times [s] and configurations [rad] the plan was made on.
    horizon, replan_every : float or None
        The receding horizon's [s] (None: planned with the whole current known).
    windows : int
        Plans made (1 with hindsight, one per replanning with a horizon).
    thrust, baseline_thrust : (N, m) ndarray or None
        The UVMS's thrust along both motions (the QP with its eight thrusters
        within the URDF's effort limits) [N]; None for the planar robot.
    feedforward : {"static", "dynamic"}
        The allocation planned with and judged by: the robot at rest at every
        knot, or in motion (the motion's inertial load; ``tau``, ``thrust`` and
        the values are then the dynamic allocation's).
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
    config: Any = None
    current_scale: float = 1.0
    knot_t: FloatArray | None = None
    knot_q: FloatArray | None = None
    horizon: float | None = None
    replan_every: float | None = None
    windows: int = 1
    thrust: FloatArray | None = None
    baseline_thrust: FloatArray | None = None
    feedforward: str = "static"

    @property
    def improvement(self) -> float:
        """How much lower the plan's objective is than the baseline's, as a fraction."""
        return 1.0 - self.value / self.baseline_value if self.baseline_value else 0.0

    @property
    def against_baseline(self) -> str:
        """:attr:`improvement` in words: ``"38.0 % lower"``, or ``"59.3 % higher"``."""
        f = self.improvement
        return f"{100 * abs(f):.1f} % {'lower' if f >= 0 else 'higher'}"

    def as_motion(self) -> Any:
        """The planned motion as the scenario's :class:`~dualarm_alloc.scenario.run.Motion`.

        It carries the current's speed factor it was planned against, so that a
        run along it (:func:`~dualarm_alloc.scenario.run.run_scenario`, a
        campaign, :func:`~dualarm_alloc.sim.simulate`) meets the same current.
        """
        from ..scenario.run import Motion

        return Motion(self.robot, self.t, self.q, self.poses, self.f_e,
                      current_scale=self.current_scale, kind="planned")  # fmt: skip


class Bounds(NamedTuple):
    """The vehicle's bounds: B's speed [m/s] and acceleration [m/s²], yaw rate and accel."""

    speed: float
    accel: float
    yaw_rate: float
    yaw_accel: float


class _Problem:
    """The NLP of one scenario: closure, allocation, constraints and their Jacobians."""

    def __init__(self, robot: Any, t: FloatArray, poses: FloatArray, f_e: FloatArray,
                 current: Any, drag: Any, q_base: FloatArray, bounds: Bounds,
                 history: FloatArray | None = None, dynamic: bool = False,
                 history_q: FloatArray | None = None) -> None:  # fmt: skip
        """One scenario's problem on the knots ``t``.

        ``current``: a CurrentSeries at ``t``, or a list of them (scenarios: the
        torques are those of each, stacked); ``history``: B's poses (h, 3) at the
        knots before ``t[0]``, fixed (a seam); ``dynamic``: the torques of the
        robot in motion, the rates and accelerations ``np.gradient``'s of the
        knots, in each current's water; ``history_q``: the joints at the (at
        most two) knots before ``t[0]``, whose differences the first knots'
        rates and accelerations take (a receding window's seam: the motion
        realised so far).
        """
        if history_q is not None and not dynamic:
            raise ValueError("history_q is the dynamic allocation's seam")
        self.dynamic = dynamic
        self.robot, self.t, self.poses, self.f_e = robot, t, poses, f_e
        self.currents = list(current) if isinstance(current, list | tuple) else [current]
        self.S = len(self.currents)
        self.drag = drag
        self.q_base = q_base
        self.N, self.n = q_base.shape
        self.history_q = (np.zeros((0, self.n)) if history_q is None
                          else np.atleast_2d(history_q)[-2:])  # fmt: skip
        # each current's water (S, N, 2), which the robot in motion moves through
        self.water = np.stack([c.water() for c in self.currents])
        self.ind = list(robot.independent)
        self.dt = float(t[1] - t[0])
        self.bounds_v = (bounds.speed * self.dt, bounds.accel * self.dt**2)
        self.bounds_w = (bounds.yaw_rate * self.dt, bounds.yaw_accel * self.dt**2)
        self.history = np.zeros((0, 3)) if history is None else np.atleast_2d(history)
        self.m = len(self.ind)
        self.width = self.n  # the load's columns: the torques
        self.slack = 0.0  # the vehicle's rows as they are (SLSQP ends within them here)
        # Each arm's middle joint: the side of straight it is on is the arm's branch. An
        # independent one is kept there by a row; a dependent one by the closure (straight is
        # the end of the sub-chain's reach), which refuses a Newton that lands on the other.
        elbows = (robot.n_clamp // 2, robot.n_clamp + (robot.n_joints - robot.n_clamp) // 2)
        self.elbows = [j for j in elbows if j in self.ind]
        self.dep_elbows = [j for j in elbows if j not in self.ind]
        self._Q = q_base.copy()  # the last closed configurations: each closure's start
        self._cache: dict[bytes, dict[str, Any]] = {}

    # --- the variables -------------------------------------------------------------
    def u0(self) -> FloatArray:
        """The minimum-change motion's independent joints, knot by knot."""
        out: FloatArray = self.q_base[:, self.ind].ravel()
        return out

    def start_from(self, Q: FloatArray) -> None:
        """Start the next closures from the knots ``Q`` (N, n): a motion judged, not searched."""
        self._Q = np.array(Q, dtype=float)

    def closed(self, u: FloatArray) -> FloatArray:
        """The closed configurations of the independent joints ``u`` (Newton per knot).

        Raises a LoopClosureError where a knot cannot close (a trial step of the
        solver past the arms' reach: :meth:`evaluate` reports it as such).
        """
        from ..batch import close_loop_batch

        Q: FloatArray = self._Q.copy()
        Q[:, self.ind] = u.reshape(self.N, self.m)
        closed = close_loop_batch(self.robot, Q, self.poses)
        # every joint on the turn of its start: the knots' angles stay continuous
        Q = closed - 2 * math.pi * np.round((closed - Q) / (2 * math.pi))
        el = self.dep_elbows
        if np.any(np.sin(Q[:, el]) * np.sin(self.q_base[:, el]) <= 0):
            raise LoopClosureError("the closure landed on the other branch of the dependent "
                                   "sub-chain (its elbow past straight)")  # fmt: skip
        self._Q = Q
        return Q

    def reach(self, u: FloatArray) -> tuple[FloatArray, FloatArray]:
        """:meth:`reach_rows` and :meth:`branch_rows` of ``u``, kept with its evaluation."""
        e = self.evaluate(u)
        if "reach" not in e:
            (g1, J1), (g2, J2) = self.reach_rows(u), self.branch_rows(u)
            e["reach"] = (np.concatenate((g1, g2)), np.vstack((J1, J2)))
        out: tuple[FloatArray, FloatArray] = e["reach"]
        return out

    def branch_rows(self, u: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Each independent elbow on the side of straight it starts on, as ``g >= 0``; dg/du.

        ``g = s sin(q) - sin(BRANCH_MARGIN)``, ``s`` the side of the minimum-change
        motion at the knot; its gradient ``s cos(q)`` on the knot's own joint.
        """
        N, m = self.N, self.m
        cols = [self.ind.index(j) for j in self.elbows]
        U = u.reshape(N, m)[:, cols]
        side = np.sign(np.sin(self.q_base[:, self.elbows]))
        g = side * np.sin(U) - math.sin(BRANCH_MARGIN)  # (N, elbows)
        J = np.zeros((N, len(cols), N, m))
        for i, c in enumerate(cols):
            J[np.arange(N), i, np.arange(N), c] = side[:, i] * np.cos(U[:, i])
        return g.ravel(), J.reshape(N * len(cols), N * m)

    def reach_rows(self, u: FloatArray) -> tuple[FloatArray, FloatArray]:
        """The dependent sub-chain's reach at every knot as ``g >= 0`` (two rows), and dg/du.

        ``g = (d - lo) / span - margin`` and ``(hi - d) / span - margin`` with
        :meth:`DualArm.reach`'s distance ``d`` and interval ``[lo, hi]``: the
        loop closes with a margin (:data:`REACH_MARGIN`), so that the closure's
        Newton is never asked for a pose out of reach at an accepted step.
        """
        from ..kinematics import reach_rows

        N, m = self.N, self.m
        Q = self._Q.copy()
        Q[:, self.ind] = u.reshape(N, m)

        def rows(Qx: FloatArray) -> FloatArray:
            d, lo, hi = reach_rows(self.robot.chain, Qx, self.poses)
            span = hi - lo
            return np.column_stack(((d - lo) / span, (hi - d) / span)) - REACH_MARGIN

        g = rows(Q)
        J = np.zeros((N, 2, N, m))
        knots = np.arange(N)
        for i, joint in enumerate(self.ind):  # each knot's rows move with its own joints
            Qp, Qm = Q.copy(), Q.copy()
            Qp[:, joint] += FD_STEP
            Qm[:, joint] -= FD_STEP
            J[knots, :, knots, i] = (rows(Qp) - rows(Qm)) / (2 * FD_STEP)
        return g.ravel(), J.reshape(2 * N, N * m)

    # --- what the constraints and objectives read --------------------------------
    def disturbance(self, x_b: FloatArray) -> FloatArray:
        """The current's drag at B, B at ``x_b`` (..., N, 3): (..., S N, 3), each current in turn.

        The scenario's drag model, at every knot of each set of knots ``x_b`` holds.
        """
        box = self.robot.vehicle
        lead = x_b.shape[:-2]
        xb = x_b.reshape(-1, self.N, 3)
        B = len(xb)
        out = np.stack([
            self.drag.wrenches_at_b(box, xb.reshape(-1, 3), np.tile(c.speed, B),
                                    np.tile(c.angle, B)).reshape(B, self.N, 3)
            for c in self.currents
        ], axis=1)  # fmt: skip
        result: FloatArray = out.reshape(*lead, self.S * self.N, 3)
        return result

    def motion(self, Q: FloatArray) -> dict[str, FloatArray]:
        """The robot in motion along the knots ``Q``, as ``allocate_batch`` takes it.

        ``Q`` is (..., S, N, n), each set of knots under each current in turn,
        or (N, n) under the first. Stacked rows of ``qd`` and ``qdd``
        (``np.gradient``'s over the knots, the seam's :attr:`history_q` before
        them) and the current's ``water``.
        """
        h = len(self.history_q)
        lead = Q.shape[:-2]
        if h:
            hist = np.broadcast_to(self.history_q, (*lead, h, self.n))
            Q = np.concatenate((hist, Q), axis=-2)
        t = np.concatenate((self.t[0] + self.dt * np.arange(-h, 0), self.t))
        qd = np.gradient(Q, t, axis=-2)
        qdd = np.gradient(qd, t, axis=-2)
        water = (self.water[0] if not lead
                 else np.broadcast_to(self.water, (*lead[:-1], self.S, self.N, 2)))  # fmt: skip
        return {"qd": qd[..., h:, :].reshape(-1, self.n),
                "qdd": qdd[..., h:, :].reshape(-1, self.n),
                "water": water.reshape(-1, 2)}  # fmt: skip

    def torques(
        self, Q: FloatArray, x_b: FloatArray | None = None
    ) -> tuple[FloatArray, FloatArray]:
        """The exact allocation at every knot, and the drag it answers (B at ``x_b`` if known).

        ``Q`` (..., N, n): one set of knots or several, allocated in one batch.
        Each answer (..., S N, ...): the knots under each current in turn.
        """
        from ..batch import allocate_batch, batch_kinematics

        lead, n = Q.shape[:-2], self.n
        if x_b is None:
            x_b = batch_kinematics(self.robot, Q.reshape(-1, n), nullspace=False)["x_b"]
        w_d = self.disturbance(np.reshape(x_b, (*lead, self.N, 3)))
        sets = (int(np.prod(lead, dtype=int)), self.S, self.N)
        QS = np.broadcast_to(Q.reshape(sets[0], 1, self.N, n), (*sets, n))
        f_e = np.broadcast_to(self.f_e, (*sets, 3))
        mo = self.motion(QS) if self.dynamic else {}
        tau = allocate_batch(self.robot, QS.reshape(-1, n), f_e.reshape(-1, 3),
                             w_d.reshape(-1, 3), "exact", qd=mo.get("qd"), qdd=mo.get("qdd"),
                             water=mo.get("water")).tau  # fmt: skip
        out: FloatArray = tau.reshape(*lead, self.S * self.N, n)
        return out, w_d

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
            G = kin["Gamma"]  # (N, n, m): dq/du (dtau: S N, n, m)
            step = FD_STEP * np.moveaxis(G, 2, 0)  # (m, N, n): a step along each column
            side: dict[int, FloatArray] = {}
            if not self.dynamic:  # a knot's torque moves with its own joints alone
                t = self.torques(np.concatenate((Q + step, Q - step)))[0]  # (2 m, S N, n)
                dtau = np.moveaxis((t[: self.m] - t[self.m :]) / (2 * FD_STEP), 0, 2)
            else:
                dtau, side = self._banded(Q, step)
        except (LoopClosureError, SingularConfigurationError):  # past reach, or singular
            return {"bad": True}
        JB = kin["J_B"] @ G  # (N, 3, m): B's (x, y, yaw) along u
        out = {"Q": Q, "load": tau, "w_d": w_d, "x_b": kin["x_b"], "dload": dtau, "JB": JB,
               "bad": False}  # fmt: skip
        if side:
            out["dload_side"] = side
        if len(self._cache) > 8:
            self._cache.clear()
        self._cache[key] = out
        return out

    def _banded(self, Q: FloatArray, step: FloatArray) -> tuple[FloatArray, dict[int, Any]]:
        """The dynamic torques' derivatives by each knot's joints and its neighbours'.

        The neighbours up to two knots either way move a knot's torque through
        its rates' and accelerations' differences. Every fifth knot is stepped
        along each column of Γ at once (five colourings, all in one batch), so
        each difference belongs to one stepped knot.
        """
        N, m, band = self.N, self.m, 2
        every = 2 * band + 1
        colour = np.arange(N) % every
        steps = np.concatenate([step * (colour == c)[None, :, None] for c in range(every)])
        t = self.torques(np.concatenate((Q + steps, Q - steps)))[0]  # (2 5 m, N, n)
        half, S = every * m, self.S
        d = ((t[:half] - t[half:]) / (2 * FD_STEP)).reshape(every, m, S, N, self.n)
        k = np.arange(N)
        # (S N, n, m): knot k of each current, stepped with its colour
        own = np.concatenate([np.moveaxis(d[colour, :, s, k], 1, 2) for s in range(S)])
        side = {}
        for o in (-2, -1, 1, 2):  # d tau_k / d u_{k+o}: the colour of knot k + o stepped
            D = np.zeros((S, N, self.n, m))
            ok = (k + o >= 0) & (k + o < N)
            for s in range(S):
                D[s, ok] = np.moveaxis(d[colour[k[ok] + o], :, s, k[ok]], 1, 2)
            side[o] = D.reshape(S * N, self.n, m)
        return own, side

    # --- the vehicle's constraints ------------------------------------------------
    def vehicle(self, e: dict[str, Any]) -> tuple[FloatArray, FloatArray]:
        """B's speed, acceleration, yaw rate and yaw acceleration as ``g >= 0``, and dg/du."""
        if "vehicle" not in e:
            e["vehicle"] = self.vehicle_rows(e)
        out: tuple[FloatArray, FloatArray] = e["vehicle"]
        return out

    def vehicle_rows(self, e: dict[str, Any]) -> tuple[FloatArray, FloatArray]:
        """:meth:`vehicle`, computed: the differences of B's path, the history's first.

        A row ``1 - |d|² / b²`` per difference ``d`` of order 1 (speed) and 2
        (acceleration) of B's position and yaw (wrapped), whose knots are not
        all history; its gradient ``-2 w (d · dp/du) / b²`` on each knot's
        joints with the difference's weight ``w``.
        """
        h = len(self.history)
        x_b = np.vstack((self.history, e["x_b"]))
        JB = np.concatenate((np.zeros((h, 3, self.m)), e["JB"]))
        N, m = self.N, self.m
        rows: list[FloatArray] = []
        jac: list[FloatArray] = []
        for axes, (b1, b2) in (((0, 1), self.bounds_v), ((2,), self.bounds_w)):
            P, D = x_b[:, axes], JB[:, axes, :]
            for bound, weights in ((b1, (-1.0, 1.0)), (b2, (1.0, -2.0, 1.0))):
                order = len(weights) - 1
                first = np.arange(max(0, h - order), h + N - order)  # each row's first knot
                d: FloatArray = np.zeros((len(first), len(axes)))
                for o, w in enumerate(weights):
                    d = d + w * P[first + o]
                if len(axes) == 1:
                    d = np.remainder(d + math.pi, 2 * math.pi) - math.pi
                rows.append(1.0 - (d**2).sum(axis=1) / bound**2)
                G = np.zeros((len(first), N, m))
                for o, w in enumerate(weights):
                    knot = first + o - h
                    mine = knot >= 0
                    G[np.flatnonzero(mine), knot[mine]] += (
                        -2.0 * w * np.einsum("ra,ram->rm", d[mine], D[first[mine] + o]) / bound**2
                    )
                jac.append(G.reshape(len(first), N * m))
        return np.concatenate(rows), np.vstack(jac)


def plan_planar(
    config: Any,
    *,
    objective: str,
    bounds: Bounds,
    start: str,
    max_joint_change: float,
    limits: Any,
    knots: int | None,
    controls: int,
    horizon: float | None,
    replan_every: float | None,
    robust: float,
    max_iter: int,
    tol: float,
    progress: Callable[[int, float], None] | None,
    dynamic: bool = False,
) -> PlannedMotion:
    """Plan the paper robot's scenario (see the module).

    :func:`~dualarm_alloc.plan.plan_motion` checks the arguments it shares
    with the UVMS, and documents them all.
    """
    from ..scenario.run import disturbance_along, motion

    if config.park_vehicle:
        raise InputError("config", "park_vehicle holds the vehicle still: the chain has no "
                         "free motion left to plan")  # fmt: skip
    if objective == "capability":
        from ..limits import Limits

        if limits is None:
            raise InputError("limits", "objective 'capability' needs the QP's limits")
        limits = limits if isinstance(limits, Limits) else Limits(limits)
    elif limits is not None:
        raise InputError("limits", f"are the QP's of 'capability', not of {objective!r}")
    K = min(config.steps, KNOTS) if knots is None else knots
    if K > config.steps:
        raise InputError("knots", f"at most the scenario's {config.steps} steps, got {K}")
    replan_every = check_horizon(horizon, replan_every, config.task.duration / (K - 1))
    if isinstance(robust, bool) or not isinstance(robust, int | float) or not 0 <= robust < 10:
        raise InputError("robust", f"expected a number in [0, 10) [standard deviations], got "
                         f"{robust!r}")  # fmt: skip
    t0 = perf_counter()
    fine = motion(config)
    series, _, scale = disturbance_along(config, fine, config.seed, config.current_scale)
    coarse = fine if K == config.steps else motion(replace(config, steps=K))
    real = _series(config, coarse.t, scale)
    opts: dict[str, Any] = {"objective": objective, "max_joint_change": max_joint_change,
            "max_iter": max_iter, "tol": tol}  # fmt: skip
    # The problem on the knots under the real current: the hindsight plan's, and the judge of
    # whatever is planned (its vehicle bounds).
    P0 = _Problem(coarse.robot, coarse.t, coarse.poses, coarse.f_e, real, config.drag, coarse.q,
                  bounds, dynamic=dynamic)  # fmt: skip
    if horizon is None:
        sol = _optimise(P0, basis(coarse.t, controls, fixed_start=start == "fixed"),
                        progress=progress, **opts)  # fmt: skip
        knot_q, nit, message, success = sol.Q, sol.nit, sol.message, sol.success
        history, windows = sol.history, 1
    else:
        assert replan_every is not None
        knot_q, nit, message, success, history, windows = _receding(
            coarse, real, config.current.scaled(scale), config.drag, bounds, horizon,
            replan_every, controls, start == "fixed", progress, opts, robust, dynamic,
        )  # fmt: skip
    q = knot_q if K == config.steps else resample(coarse.robot, coarse.t, knot_q, fine.t,
                                                   fine.poses)  # fmt: skip
    Pf = _Problem(fine.robot, fine.t, fine.poses, fine.f_e, series, config.drag, fine.q, bounds,
                  dynamic=dynamic)  # fmt: skip
    tau, w_d = Pf.torques(q)
    tau0, w_d0 = Pf.torques(fine.q)
    if objective == "capability":  # judged by the QP itself, on both motions
        planned = _left(fine.robot, q, fine.f_e, w_d, limits, Pf.motion(q) if dynamic else None)
        base_value = _left(fine.robot, fine.q, fine.f_e, w_d0, limits,
                           Pf.motion(fine.q) if dynamic else None)  # fmt: skip
    else:
        planned, base_value = _value(objective, tau, Pf.dt), _value(objective, tau0, Pf.dt)
    moved = not np.array_equal(knot_q, coarse.q)
    keeps = moved and _keeps(P0, knot_q)
    if horizon is not None and keeps and planned > base_value:
        # A receding horizon cannot fall back in hindsight: what it realised is its answer.
        status = "worse"
        message = (f"the receding horizon realised {planned:.4g}, more than the minimum-change "
                   f"motion's {base_value:.4g}: its forecasts missed what the current did; "
                   f"{message}")  # fmt: skip
    elif not keeps or planned > base_value:
        status = "baseline" if _keeps(P0, coarse.q) else "infeasible"
        if status == "infeasible":
            message = (f"the task cannot be followed within the vehicle's bounds "
                       f"({bounds.speed:g} m/s, {bounds.accel:g} m/s²): not even the "
                       f"minimum-change motion keeps them; {message}")  # fmt: skip
        q, tau, w_d, planned, knot_q = fine.q, tau0, w_d0, base_value, coarse.q
    else:
        status = "optimal" if success else "improved"
    return PlannedMotion(
        t=fine.t, q=q, poses=fine.poses, f_e=fine.f_e, w_d=w_d, tau=tau,
        baseline_q=fine.q, baseline_w_d=w_d0, baseline_tau=tau0, objective=objective,
        value=planned, baseline_value=base_value, status=status, iterations=nit,
        robot=fine.robot, history=history, elapsed=perf_counter() - t0, message=message,
        config=config, current_scale=scale, knot_t=coarse.t, knot_q=knot_q, horizon=horizon,
        replan_every=replan_every, windows=windows,
        feedforward="dynamic" if dynamic else "static",
    )  # fmt: skip


def check_horizon(horizon: float | None, replan_every: float | None, dt: float) -> float | None:
    """A receding horizon's settings checked, on knots ``dt`` [s] apart: ``replan_every``.

    Both at least one knot's step, ``replan_every <= horizon`` (default a quarter
    of it); ``replan_every`` alone is refused.
    """
    if horizon is None:
        if replan_every is not None:
            raise InputError("replan_every", "is the receding horizon's: give the horizon too")
        return None
    _positive("horizon", horizon)
    replan_every = horizon / 4 if replan_every is None else replan_every
    _positive("replan_every", replan_every)
    if replan_every > horizon:
        raise InputError("replan_every", f"at most the horizon {horizon:g} s, got "
                         f"{replan_every:g} s")  # fmt: skip
    if replan_every < dt * (1 - 1e-9):
        raise InputError("replan_every", f"at least one knot's step ({dt:.3g} s), got "
                         f"{replan_every:g} s")  # fmt: skip
    return replan_every


def _keeps(P: Problem, Q: FloatArray) -> bool:
    """Whether the knots ``Q`` keep the vehicle's bounds of ``P`` (to 1e-6 of each row).

    ``Q`` is closed from itself (:meth:`_Problem.start_from`): a motion planned
    elsewhere, a receding horizon's window by window, can lie far from where ``P``'s
    closures last started, and a Newton from there can take the other branch of a
    motion that closes.
    """
    P.start_from(Q)
    e = P.evaluate(Q[:, P.ind].ravel())
    return not e["bad"] and bool(P.vehicle(e)[0].min() >= -1e-6)


def _holds(P: Problem, e: dict[str, Any], u: FloatArray) -> bool:
    """Whether an evaluation keeps the vehicle's bounds and the reach (to 1e-6 of each row)."""
    g = np.concatenate((P.vehicle(e)[0], P.reach(u)[0]))
    return bool(g.min(initial=0.0) >= -1e-6)


def _positive(name: str, v: Any) -> None:
    if isinstance(v, bool) or not isinstance(v, int | float) or not 0 < v < math.inf:
        raise InputError(name, f"expected a positive number, got {v!r}")


def _integer(name: str, v: Any, least: int) -> None:
    if isinstance(v, bool) or not isinstance(v, int) or v < least:
        raise InputError(name, f"expected an integer of at least {least}, got {v!r}")


def _series(config: Any, t: FloatArray, scale: float) -> Any:
    """The scenario's current of its seed at the times ``t``, its speed times ``scale``."""
    from ..scenario.current import CurrentSeries

    c = config.current.sample(t, config.seed)
    return CurrentSeries(c.t, c.speed * scale, c.angle)


def _value(objective: str, tau: FloatArray, dt: float) -> float:
    """The objective of the exact torques ``tau`` (N, n): their peak, or their effort."""
    return float((tau**2).sum() * dt) if objective == "effort" else float(np.abs(tau).max())


class _Solution(NamedTuple):
    Q: FloatArray  # the knots' configurations (the baseline's if nothing better)
    value: float
    feasible: bool
    success: bool
    nit: int
    message: str
    history: list[float]


class Problem(Protocol):
    """What :func:`_optimise` asks of a problem: the planar :class:`_Problem`, or the UVMS's.

    ``evaluate(u)`` answers a dict with ``bad``, and where it is not, ``Q`` (N, n),
    ``load`` (S N, width) (the torques or the thrust whose peak or effort is the
    objective) and ``dload`` (S N, width, m) its derivative by each knot's own
    independent joints (and ``dload_side``, by its neighbours', where they move it).
    ``vehicle(e)`` and ``reach(u)`` are rows ``g >= 0`` and their Jacobians over u;
    ``start_from(Q)`` starts the next closures from the knots ``Q``.
    """

    N: int
    m: int
    n: int
    S: int
    width: int
    dt: float
    slack: float  # the vehicle's rows are given to SLSQP less this (0: as they are)
    ind: list[int]  # the independent joints, u's columns

    def u0(self) -> FloatArray: ...
    def start_from(self, Q: FloatArray) -> None: ...
    def evaluate(self, u: FloatArray) -> dict[str, Any]: ...
    def vehicle(self, e: dict[str, Any]) -> tuple[FloatArray, FloatArray]: ...
    def reach(self, u: FloatArray) -> tuple[FloatArray, FloatArray]: ...


def _optimise(
    P: Problem,
    B: FloatArray,
    *,
    objective: str,
    max_joint_change: float,
    max_iter: int,
    tol: float,
    progress: Callable[[int, float], None] | None = None,
    ahead: int = 0,
    start: FloatArray | None = None,
) -> _Solution:
    """SLSQP on one problem from its baseline (zero offsets), over the B-spline offsets ``B``.

    The objective counts the knots from ``ahead`` on (a receding window's first
    knot is where the robot already is: its torque is spent); ``start`` (K m,)
    are the coefficients to start from (a multi-start's; default zero). Returns the
    solver's last iterate when it keeps the vehicle's bounds and is no worse
    than the baseline, else the baseline (``feasible`` says whether the
    vehicle's bounds hold at what is returned).
    """
    from scipy.optimize import minimize

    K, m, N = B.shape[1], P.m, P.N
    U0 = P.u0().reshape(N, m)
    base = P.evaluate(U0.ravel())
    if base["bad"]:  # pragma: no cover - the minimum-change motion closes
        raise InputError("config", "the minimum-change motion does not close")
    peak = objective != "effort"
    dt = P.dt

    def ahead_of(a: FloatArray) -> FloatArray:
        """Rows (S N, ...) of the knots from ``ahead`` on, under each current."""
        out: FloatArray = a.reshape(P.S, N, *a.shape[1:])[:, ahead:].reshape(-1, *a.shape[1:])
        return out

    def value(e: dict[str, Any]) -> float:
        return _value(objective, ahead_of(e["load"]), dt) / (1 if peak else P.S)

    base_value = value(base) or 1.0
    nc = K * m

    def u_of(x: FloatArray) -> FloatArray:
        out: FloatArray = (U0 + B @ x[:nc].reshape(K, m)).ravel()
        return out

    def to_c(J: FloatArray) -> FloatArray:
        """A Jacobian over u (rows, N m) as one over the coefficients (rows, K m)."""
        out: FloatArray = (B.T @ J.reshape(len(J), N, m)).reshape(len(J), nc)
        return out

    def tau_jac(e: dict[str, Any]) -> FloatArray:
        """The loads' Jacobian over the coefficients (N L, K m).

        From each knot's own joints, and its neighbours' where the load moves
        with them too (``dload_side``: the UVMS's drag through the twist, and its
        inertial load through the rates and accelerations).
        """
        J = np.einsum("kij,kl->kilj", ahead_of(e["dload"]), np.tile(B[ahead:], (P.S, 1)))
        # {o: d load_k / d u_{k+o}} (each current's knots in turn), through the basis's row
        # k + o.
        for o, d in e.get("dload_side", {}).items():
            Bs = np.zeros_like(B)
            if o > 0:
                Bs[:-o] = B[o:]
            else:
                Bs[-o:] = B[:o]
            J += np.einsum("kij,kl->kilj", ahead_of(d), np.tile(Bs[ahead:], (P.S, 1)))
        out: FloatArray = J.reshape(-1, nc)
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
            g[:] = 2 * dt * (ahead_of(e["load"]).ravel() @ tau_jac(e)) / base_value / P.S
        return g

    def rows(e: dict[str, Any], u: FloatArray, x: FloatArray) -> FloatArray:
        """Every inequality row ``g >= 0``: the epigraph's (if any), the vehicle's, the reach."""
        veh = P.vehicle(e)[0] - P.slack  # the solver's bounds, a hair inside the vehicle's
        reach = P.reach(u)[0]
        if not peak:
            return np.concatenate((veh, reach))
        tau = ahead_of(e["load"]).ravel() / base_value
        z = x[nc] / base_value
        return np.concatenate((z - tau, z + tau, veh, reach))

    def jac(e: dict[str, Any], u: FloatArray) -> FloatArray:
        """The rows' Jacobian over the coefficients (and the epigraph's z)."""
        J = to_c(np.vstack((P.vehicle(e)[1], P.reach(u)[1])))
        if not peak:
            return J
        Jt = tau_jac(e) / base_value
        one = np.full((Jt.shape[0], 1), 1.0 / base_value)
        return np.vstack((np.hstack((-Jt, one)), np.hstack((Jt, one)),
                          np.hstack((J, np.zeros((J.shape[0], 1))))))  # fmt: skip

    # SLSQP's cost grows with its rows: it is given the working set, the epigraph's rows
    # within WORKING of binding, and every row of the vehicle's and the reach (which keeps
    # each trial step closable); at its solution every row is checked, and where one left
    # out binds, the set grows and the solve resumes from there.
    x = np.concatenate((np.zeros(nc), [value(base)])) if peak else np.zeros(nc)
    g0 = rows(base, U0.ravel(), x)
    if start is not None:
        x[:nc] = start
        e0 = P.evaluate(u_of(x))
        if peak and not e0["bad"]:
            x[nc] = value(e0)
    g0[2 * P.S * (N - ahead) * P.width * peak :] = -np.inf
    work = np.flatnonzero(g0 <= WORKING)

    def cons(x: FloatArray) -> FloatArray:
        u = u_of(x)
        e = P.evaluate(u)
        return np.full(len(work), -BAD) if e["bad"] else rows(e, u, x)[work]

    def cons_jac(x: FloatArray) -> FloatArray:
        u = u_of(x)
        e = P.evaluate(u)
        return np.zeros((len(work), len(x))) if e["bad"] else jac(e, u)[work]

    # B-spline coefficients of an offset: within +-max_joint_change, so is the offset.
    bounds = [(-max_joint_change, max_joint_change)] * nc + ([(0.0, None)] if peak else [])
    history: list[float] = []

    def step(x: FloatArray) -> None:
        e = P.evaluate(u_of(x))
        v = math.nan if e["bad"] else value(e)  # the allocation's own, not the epigraph's z
        history.append(v)
        if progress is not None:
            progress(len(history), v)

    nit = 0
    for _ in range(6):
        res = minimize(fun, x, jac=grad, method="SLSQP", bounds=bounds,
                       constraints=[{"type": "ineq", "fun": cons, "jac": cons_jac}],
                       callback=step, options={"maxiter": max_iter, "ftol": tol})  # fmt: skip
        x, nit = res.x.copy(), nit + int(res.nit)
        u = u_of(x)
        e = P.evaluate(u)
        if e["bad"]:
            break
        g = rows(e, u, x)
        if not np.setdiff1d(np.flatnonzero(g < -1e-7), work).size:
            break
        work = np.union1d(work, np.flatnonzero(g <= WORKING))
        if peak:  # resume with the epigraph's z at the allocation's own peak: its rows hold
            x[nc] = max(x[nc], value(e))
    e = P.evaluate(u_of(x))
    ok = not e["bad"] and _holds(P, e, u_of(x))
    if ok and value(e) <= value(base):
        return _Solution(e["Q"], value(e), True, bool(res.success), nit, str(res.message),
                         history)  # fmt: skip
    base_ok = _holds(P, base, U0.ravel())
    return _Solution(base["Q"], value(base), base_ok, False, nit, str(res.message), history)


def _receding(
    path: Any,
    real: Any,
    model: Any,
    drag: Any,
    bounds: Bounds,
    horizon: float,
    replan_every: float,
    controls: int,
    fixed_start: bool,
    progress: Callable[[int, float], None] | None,
    opts: dict[str, Any],
    robust: float,
    dynamic: bool = False,
) -> tuple[FloatArray, int, str, bool, list[float], int]:
    """The receding horizon along ``path``'s knots (see the module).

    Every ``replan_every`` the next ``horizon`` is planned from the configuration
    reached, under ``model``'s forecast from the ``real`` current then, and the
    motion follows it to the next replanning. Each window starts from the last
    plan, and beyond its end from the minimum change with the plan's offset held
    (:func:`_window_bases`); the first, from the start. One that finds nothing feasible
    keeps to the last plan while it lasts.

    With ``dynamic``, a window's rates and accelerations take the two knots
    realised before it (its seam), and its first knot's torque counts: the
    accelerations planned there are the window's to choose.
    """
    from ..batch import batch_kinematics

    robot, t, poses, f_e = path.robot, path.t, path.poses, path.f_e
    N = len(t)

    def window(r: int, end: int, last: Any, Q: FloatArray) -> tuple[int, _Solution]:
        w = slice(r, end + 1)
        forecast = _scenarios(model, float(t[r]), float(real.speed[r]), float(real.angle[r]),
                              t[w], robust)  # fmt: skip
        hist, hist_q = None, None
        if r > 0:
            hist = batch_kinematics(robot, Q[r - 1 : r], nullspace=False)["x_b"]
            hist_q = Q[max(0, r - 2) : r] if dynamic else None
        for base in _window_bases(robot, path.q, Q[r], last, r, end, poses):
            P = _Problem(robot, t[w], poses[w], f_e[w], forecast, drag, base, bounds,
                         history=hist, dynamic=dynamic, history_q=hist_q)  # fmt: skip
            if not P.evaluate(P.u0())["bad"]:
                break  # it closes and is not singular (else: the last one offered)
        k = max(4, min(controls, math.ceil(controls * (end - r) / (N - 1)) + 3))
        free = r == 0 and not fixed_start
        Bw = basis(t[w], k, fixed_start=not free, flat_end=end < N - 1)
        return r, _optimise(P, Bw, ahead=0 if free or dynamic else 1,
                            progress=progress if r == 0 else None, **opts)  # fmt: skip

    return recede(path.q[0], t, horizon, replan_every, window)


def recede(q0: FloatArray, t: FloatArray, horizon: float, replan_every: float,
           window: Callable[[int, int, Any, FloatArray], tuple[int, _Solution]]
           ) -> tuple[FloatArray, int, str, bool, list[float], int]:  # fmt: skip
    """A receding horizon's walk over the knots ``t``, both robots' (``window`` plans one).

    From the start ``q0``, every ``replan_every`` [s] ``window(r, end, last, Q)``
    plans the knots from ``r`` (the present) to ``end`` (``horizon`` ahead) and
    answers the window's first knot and its :class:`_Solution`; ``last`` is the
    last plan, ``(its first knot, its knots)``, and ``Q`` the knots realised so far.
    The motion follows the new plan to the next replanning; one that found nothing
    feasible is dropped for the last plan while that lasts, and with too few knots
    left to replan the last plan is kept to the end. Answers the realised knots,
    SLSQP's iterations, the first window's message, whether every plan taken
    converged, the first window's history, and the windows planned.
    """
    N = len(t)
    dt = float(t[1] - t[0])
    H = max(4, round(horizon / dt))
    S = max(1, min(H, round(replan_every / dt)))
    Q = np.empty((N, len(q0)))
    Q[0] = q0
    r, nit, windows, success = 0, 0, 0, True
    history: list[float] = []
    message = ""
    last: tuple[int, FloatArray] | None = None  # the last plan: its first knot and its knots
    while r < N - 1:
        end = min(N - 1, r + H)
        take = min(S, end - r)
        if last is not None and end - r < 4 and last[0] + len(last[1]) - 1 >= N - 1:
            Q[r + 1 :] = last[1][r + 1 - last[0] :]  # too few knots left to replan: keep to it
            break
        lo, sol = window(r, end, last, Q)
        nit += sol.nit
        windows += 1
        if r == 0:
            history, message = sol.history, sol.message
        if sol.feasible or last is None or last[0] + len(last[1]) - 1 < r + take:
            Qw, last = sol.Q, (lo, sol.Q)
            success &= sol.success
        else:  # keep to the last plan, which reaches past the next replanning
            Qw = last[1][lo - last[0] :]
        if r == 0:
            Q[0] = Qw[0]
        Q[r + 1 : r + take + 1] = Qw[r - lo + 1 : r - lo + take + 1]
        r += take
    return Q, nit, message, success, history, windows


def _window_bases(robot: Any, q_min: FloatArray, q_now: FloatArray,
                  last: tuple[int, FloatArray] | None, r: int, end: int,
                  poses: FloatArray) -> Iterator[FloatArray]:  # fmt: skip
    """The knots ``r`` to ``end`` a receding window may start from, best first, made lazily.

    The first window: the minimum change from ``q_now``. Later ones: the last
    plan from ``r``, and beyond its end the minimum change ``q_min`` with the
    plan's offset held (a plan's offset ends at rest, zero slope and curvature:
    :func:`basis`'s ``flat_end``, so B's path runs on smoothly) where it closes
    within the reach's margin; then the minimum change from the plan's end
    (:func:`~dualarm_alloc.scenario.task.follow_path`).
    """
    from ..batch import close_loop_batch
    from ..kinematics import reach_rows
    from ..scenario.task import follow_path

    if last is None:
        yield follow_path(robot, q_now, poses[r : end + 1])
        return
    base = last[1][r - last[0] : end + 1 - last[0]]
    if len(base) == end + 1 - r:
        yield base
        return
    k0 = r + len(base) - 1
    knots = np.arange(k0 + 1, end + 1)
    try:
        held = close_loop_batch(robot, q_min[knots] + (base[-1] - q_min[k0]), poses[knots])
    except LoopClosureError:
        pass
    else:  # offered where it keeps REACH_MARGIN inside the reach
        d, lo, hi = reach_rows(robot.chain, held, poses[knots])
        if np.minimum(d - lo, hi - d).min() >= REACH_MARGIN * (hi - lo).max():
            yield np.vstack((base, held))
    yield np.vstack((base, follow_path(robot, base[-1], poses[k0 : end + 1])[1:]))


def _scenarios(model: Any, t_now: float, speed: float, angle: float, t: FloatArray,
               k: float) -> list[Any]:  # fmt: skip
    """The forecast from the present, and the currents about it a window plans against.

    With ``k > 0``, the four currents ``k`` conditional standard deviations from
    the forecast in speed and in angle (within the processes' bounds).
    """
    from ..scenario.current import CurrentSeries

    mean = model.forecast(t_now, speed, angle, t)
    if k == 0:
        return [mean]
    lag = t - t_now
    sp, an = model.speed, model.angle
    ds, da = k * sp.spread(lag), k * an.spread(lag)
    out = [mean]
    for a in (1.0, -1.0):
        for b in (1.0, -1.0):
            speeds = np.clip(mean.speed + a * ds, sp.lower, sp.upper)
            out.append(CurrentSeries(t, speeds, np.clip(mean.angle + b * da, an.lower, an.upper)))
    return out


def resample(
    robot: Any, t_knots: FloatArray, q_knots: FloatArray, t: FloatArray, poses: FloatArray
) -> FloatArray:
    """A plan's knots put on other times: the independent joints' cubic spline, closed.

    The independent joints follow the cubic spline through the knots (not-a-knot
    ends), the dependent ones are closed on ``poses`` at every time
    (:func:`~dualarm_alloc.batch.close_loop_batch`, from their linear
    interpolation): at a knot's own time the plan's configuration comes back.
    """
    from scipy.interpolate import CubicSpline

    from ..batch import close_loop_batch

    ind = list(robot.independent)
    guess = np.column_stack([np.interp(t, t_knots, col) for col in q_knots.T])
    guess[:, ind] = CubicSpline(t_knots, q_knots[:, ind], axis=0)(t)
    return close_loop_batch(robot, guess, poses)


def _left(robot: Any, Q: FloatArray, f_e: FloatArray, w_d: FloatArray, limits: Any,
          motion: dict[str, FloatArray] | None = None) -> float:  # fmt: skip
    """The largest platform wrench the QP within ``limits`` leaves along a motion [N, N·m].

    ``motion``: the robot in motion (``qd``, ``qdd``, ``water`` of every step).
    """
    from ..batch import allocate_batch

    mo = motion or {}
    s = allocate_batch(robot, Q, f_e, w_d, "qp", limits=limits, qd=mo.get("qd"),
                       qdd=mo.get("qdd"), water=mo.get("water")).s  # fmt: skip
    return float(np.linalg.norm(s, axis=1).max())


def basis(
    t: FloatArray, controls: int, *, fixed_start: bool, flat_end: bool = False
) -> FloatArray:
    """Cubic B-splines on ``controls`` coefficients over ``t`` (N, K): the plan's offsets.

    Clamped at both ends; with ``fixed_start`` the first function (the only one
    that moves the start) is dropped, so every offset is zero at ``t[0]``. With
    ``flat_end`` the last three share one coefficient, so every offset ends
    with zero slope and curvature: a receding window hands the next one the
    baseline's velocity and acceleration (what keeps the next window feasible).
    """
    from scipy.interpolate import BSpline

    k = 3
    inner = np.linspace(t[0], t[-1], controls - k + 1)
    knots = np.concatenate(([t[0]] * k, inner, [t[-1]] * k))
    B = BSpline.design_matrix(np.clip(t, t[0], t[-1]), knots, k).toarray()
    if flat_end:
        B = np.column_stack((B[:, :-3], B[:, -3:].sum(axis=1)))
    out: FloatArray = B[:, 1:] if fixed_start else B
    return out
