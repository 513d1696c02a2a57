r"""The UVMS planner: the plate circle's self-motion planned for the least thrust.

The shipped UVMS (6 + 6 joints) clamps with its right arm and runs the plate
circle with its left; with the tool on its path the closed chain keeps six
degrees of freedom at every instant, which is where the vehicle sits and how
it is turned.

**Variables.** At each knot the six independent joints ``u_k = q_k[independent]``;
the six dependent ones close the loop on the tool's pose
(:meth:`SpatialDualArm.close_loop`, Levenberg–Marquardt over the dependent
joints alone, from the knot's last closure, to 1e-10). The plan is the
minimum-change motion plus cubic B-spline offsets of the independent joints,
as on the planar robot (:func:`~dualarm_alloc.plan.planar.basis`), and it is
solved by the same SLSQP (:func:`~dualarm_alloc.plan.planar._optimise`).

**Objectives**, of the allocation at every knot under the hull's Fossen
damping (the current and the vehicle's own twist ``J_B q̇``, ``q̇`` the
central differences of the knots, as :func:`~dualarm_alloc.scenario.spatial.run_spatial`
has them):

- ``"thrust"``: the peak thrust of the eight thrusters, :math:`\max_{k,i}|u_{k,i}|`,
  by an epigraph. The thrust is the library's unconstrained split of the exact
  torque between the arms and the thrusters
  (:func:`~dualarm_alloc.allocators.cascade.unconstrained`): what the QP with
  thrusters answers wherever no joint or thruster bound binds. The plan is
  judged by the QP itself (:func:`~dualarm_alloc.scenario.spatial.run_spatial`'s
  ``qp_thrusters``, within the URDF's effort limits);
- ``"peak_torque"``: the exact allocation's :math:`\max|\tau^*|` [N·m];
- ``"effort"``: :math:`\sum_k |\tau^*_k|^2 \Delta t`.

With ``feedforward="dynamic"`` each is of the robot in motion: every knot's
allocation carries the motion's inertial load
(:meth:`~dualarm_alloc.spatial.SpatialDualArm.inertial_load`: the arms, the
vehicle and its added mass, ``C_A`` in the current), its joint rates and
accelerations ``np.gradient``'s of the knots, and the plan is judged by
``run_spatial(dynamic=True)``. A plan that moves the vehicle must push its 1.9 t
and its added mass; the statics do not see that.

**Constraints.** B's speed and acceleration (central differences of its
position), the vehicle's angular rate and acceleration (the rotation vectors
:math:`\log(R_{k+1} R_k^T)` between knots and their differences), every joint
within the URDF's position limits, each independent joint within
``max_joint_change`` of the minimum-change motion; a closure whose dependent
joints jump more than :data:`JUMP` from their last closure (the other branch
of the clamping arm) is refused, so the line search steps back.

**Receding horizon** (``horizon``, ``replan_every``): every ``replan_every`` the
next ``horizon`` is planned from where the robot is, under the forecast of the 3-D
current from the one measured then (each Gauss–Markov process's conditional
mean), and followed to the next replanning (:func:`_receding`). A window starts one
knot back with that knot and the present held, so that the vehicle's rows run
across the seam; the extrapolated-end rows stay at the task's real ends only, and a
window that ends before the task ends flat (its offsets' slope and curvature zero).
Windows plan about a reference: the minimum-change motion where it keeps the
vehicle's bounds, else the whole task planned once at the start under the forecast
from then (a window ending flat onto a motion that breaks them inherits that).
The value reported is the one realised under the real current (status ``"worse"``
where that is worse than the minimum-change motion).

**Derivatives.** A knot moves with its independent joints along
:math:`\Gamma = (I; -J_{e,dep}^{-1} J_{e,ind})`; B along :math:`J_B \Gamma`; the
rotation vector between knots by the inverse left Jacobian of SO(3). The
load (thrust or torque) at a knot depends on its own configuration and, through
the vehicle's twist, on its neighbours' (with the dynamics, through the
accelerations, on the knots two either way): it is differenced along each column
of Γ on every third (fifth) knot at once, which gives each knot's derivative by
its own joints and by its neighbours' exactly.
"""

from __future__ import annotations

import math
from time import perf_counter
from typing import TYPE_CHECKING, Any

import numpy as np

from .._validate import FloatArray
from ..exceptions import InputError, LoopClosureError, SingularConfigurationError
from ..scenario.spatial.run import drag_along

if TYPE_CHECKING:
    from .planar import PlannedMotion

__all__ = ["SPATIAL_KNOTS", "SPATIAL_OBJECTIVES", "plan_uvms", "resample_spatial"]

#: The objectives of the UVMS planner.
SPATIAL_OBJECTIVES = ("thrust", "peak_torque", "effort")
#: Knots a UVMS plan is made on by default (the scenario's steps, if fewer).
SPATIAL_KNOTS = 51
#: A receding window's B-splines per joint, at least: with its history held and its end flat,
#: fewer left too little to repair a seam (seed 0: windows of 12 knots on 3 free coefficients
#: each found nothing within the vehicle's bounds).
WINDOW_CONTROLS = 8
#: The step of the loads' central differences along Γ [rad].
FD_STEP = 1e-6
#: The largest change of a dependent joint between two closures of one knot [rad]: more is
#: the clamping arm's other branch, refused.
JUMP = 0.5
#: The closure's continuation moves the independent joints by at most this per substep [rad].
SUBSTEP = 0.1
#: The vehicle's rows ``1 - |d|² / b²`` are given to SLSQP less this: at its iteration
#: limit it can stop a little outside what it is given (6.6e-5 on the 51 knots of seed 0),
#: and the true bounds must hold at what is returned (0.05 % inside each).
SLACK = 1e-3
#: The clamping arm's smallest singular value is kept above this fraction of the
#: minimum-change motion's at each knot (its wrist off alignment).
CONDITION_MARGIN = 0.5
#: The joints' position-limit rows are their distance to the limit over this [rad, m].
LIMIT_SCALE = 1.0


def _skew(v: FloatArray) -> FloatArray:
    """(..., 3) vectors as (..., 3, 3) cross-product matrices."""
    S = np.zeros((*v.shape[:-1], 3, 3))
    S[..., 0, 1], S[..., 0, 2], S[..., 1, 2] = -v[..., 2], v[..., 1], -v[..., 0]
    S[..., 1, 0], S[..., 2, 0], S[..., 2, 1] = v[..., 2], -v[..., 1], v[..., 0]
    return S


def _inverse_left_jacobian(phi: FloatArray) -> FloatArray:
    r"""SO(3)'s :math:`J_l^{-1}(\phi)` (..., 3, 3): ``d log(exp([e]) R) = J_l^{-1} e`` at 0."""
    th = np.linalg.norm(phi, axis=-1)[..., None, None]
    A = _skew(phi)
    small = th < 1e-6
    t = np.where(small, 1.0, th)
    c = np.where(small, 1.0 / 12.0, 1.0 / t**2 - (1.0 + np.cos(t)) / (2.0 * t * np.sin(t)))
    out: FloatArray = np.eye(3) - 0.5 * A + c * (A @ A)
    return out


class _SpatialProblem:
    """The UVMS's NLP on the knots: closure, loads, constraints and their Jacobians.

    It answers what :func:`~dualarm_alloc.plan.planar._optimise` asks of a problem:
    ``u0``, ``evaluate`` (``load`` (N, L) and its derivatives ``dload`` by the
    knot's own joints and ``dload_side`` by its neighbours'), ``vehicle`` and
    ``reach`` (here the joints' position limits).
    """

    S = 1  # one current (a hindsight plan)
    slack = SLACK

    def __init__(self, robot: Any, t: FloatArray, poses: FloatArray, f_e: FloatArray,
                 water: FloatArray, damping: Any, q_base: FloatArray, bounds: Any,
                 objective: str, thrusters: Any, dynamic: bool = False,
                 ends: tuple[bool, bool] = (True, True)) -> None:  # fmt: skip
        self.robot, self.t, self.poses, self.f_e, self.water = robot, t, poses, f_e, water
        self.damping, self.q_base, self.objective, self.thrusters = (
            damping,
            q_base,
            objective,
            thrusters,
        )
        self.N, self.n = q_base.shape
        # The dynamic allocation: each knot's inertial load, its rates and accelerations
        # np.gradient's of the knots (as the scenario's), which reach two knots either way.
        self.dynamic = dynamic
        self.band = 2 if dynamic else 1
        # The accelerations extrapolated to the task's ends are rows at a real end only (a
        # receding window's seam continues the motion, its end hands it on).
        self.ends = ends
        self.ind, self.dep = list(robot.independent), list(robot.dependent)
        self.m = len(self.ind)
        self.width = thrusters.m if objective == "thrust" else self.n
        self.dt = float(t[1] - t[0])
        self.bounds_v = (bounds.speed * self.dt, bounds.accel * self.dt**2)
        self.bounds_w = (bounds.yaw_rate * self.dt, bounds.yaw_accel * self.dt**2)
        self.lo, self.hi = position_limits(robot)
        self.limited = np.flatnonzero(np.isfinite(self.lo) & np.isfinite(self.hi))
        self._Q = q_base.copy()
        self._cache: dict[bytes, dict[str, Any]] = {}

    def u0(self) -> FloatArray:
        """The minimum-change motion's independent joints, knot by knot."""
        out: FloatArray = self.q_base[:, self.ind].ravel()
        return out

    def start_from(self, Q: FloatArray) -> None:
        """Start the next closures from the knots ``Q`` (N, n): a motion judged, not searched."""
        self._Q = np.array(Q, dtype=float)

    # --- closure and the loads ----------------------------------------------------
    def closed(self, u: FloatArray) -> tuple[FloatArray, list[Any]]:
        """The closed configurations of ``u`` and their kinematics.

        Each knot is closed from its last closure by continuation: the independent
        joints move there in substeps of at most :data:`SUBSTEP`, the dependent
        ones closed at each (LM over them alone), so that the clamping arm follows
        its own branch; a substep that moves a dependent joint more than
        :data:`JUMP` has crossed to another (a LoopClosureError, as out of reach).
        """
        U = u.reshape(self.N, self.m)
        Q = self._Q.copy()
        kins = []
        for k in range(self.N):
            q = Q[k].copy()
            delta = U[k] - q[self.ind]
            parts = max(1, math.ceil(float(np.abs(delta).max()) / SUBSTEP))
            for j in range(1, parts + 1):
                prev = q[self.dep].copy()
                q[self.ind] = U[k] - delta * (1 - j / parts)
                q = self.robot.close_loop(q, self.poses[k], joints=self.dep)
                if np.abs(q[self.dep] - prev).max() > JUMP:
                    raise LoopClosureError(f"knot {k}: the closure jumped to another branch "
                                           "of the clamping arm")  # fmt: skip
            Q[k] = q
            kins.append(self.robot.kinematics(q))
        self._Q = Q
        return Q, kins

    def gamma(self, kin: Any) -> FloatArray:
        r""":math:`\partial q / \partial u` (n, m) at a closed configuration."""
        Je = kin.J_e
        A = Je[:, self.dep]
        if np.linalg.cond(A) > 1e10:
            raise SingularConfigurationError("J_e[:, dependent]", float(np.linalg.cond(A)), 1e10)
        G = np.zeros((self.n, self.m))
        G[self.ind] = np.eye(self.m)
        G[self.dep] = -np.linalg.solve(A, Je[:, self.ind])
        return G

    def drag(self, Q: FloatArray, kins: list[Any]) -> FloatArray:
        """The hull's damping at B along the knots (N, 6), as the scenario has it."""
        return drag_along(self.damping, self.robot, self.t, Q, kins, self.water)

    def inertia(self, Q: FloatArray, knots: Any = None) -> FloatArray:
        """The motion's inertial torque ``t_in`` at the knots (all by default), (R, n).

        :meth:`SpatialDualArm.inertial_load` of each knot's configuration, its rates
        and accelerations np.gradient's of the knots ``Q``, in the scenario's water.
        """
        qd = np.gradient(Q, self.t, axis=0)
        qdd = np.gradient(qd, self.t, axis=0)
        rows = range(self.N) if knots is None else knots
        return np.array([self.robot.inertial_load(Q[k], qd[k], qdd[k], self.water[k]).tau
                         for k in rows]).reshape(-1, self.n)  # fmt: skip

    def loads(self, kins: list[Any], w_d: FloatArray, knots: Any = None,
              t_in: FloatArray | None = None) -> FloatArray:  # fmt: skip
        """The objective's load at the knots (all by default): thrust (m,) or torque (n,).

        The library's unconstrained allocation (:func:`~dualarm_alloc.allocators.cascade.
        unconstrained`), on the knots' stack: the exact torque (with the motion's
        inertial torque ``t_in`` (N, n) where given), and with the thrusters its
        split (:func:`~dualarm_alloc.allocators.cascade.thrust_split`).
        """
        from ..allocators.cascade import thrust_split
        from ..allocators.closed_form import exact_torque

        rows = np.arange(self.N) if knots is None else np.asarray(knots)
        ks = [kins[k] for k in rows]
        JeT = np.array([k._JeT for k in ks])  # (R, n, 6): the held Jacobians' transposes
        JBT = np.array([k._JBT for k in ks])
        n = self.n
        tau0 = np.column_stack(exact_torque(
            [[JeT[:, i, c] for c in range(6)] for i in range(n)],
            [[JBT[:, i, c] for c in range(6)] for i in range(n)],
            list(self.f_e[rows].T), list(w_d[rows].T),
            None if t_in is None else list(t_in[rows].T)))  # fmt: skip
        if self.objective != "thrust":
            return tau0
        th = self.thrusters
        G = np.array([k.J_B.T for k in ks]) @ th.matrices(np.array([k.R_b for k in ks]))
        return thrust_split(G, tau0, th.cost)[1]

    def evaluate(self, u: FloatArray) -> dict[str, Any]:
        """Everything at ``u``: closure, loads and their derivatives (``bad`` if it fails)."""
        key = u.tobytes()
        hit = self._cache.get(key)
        if hit is not None:
            return hit
        try:
            Q, kins = self.closed(u)
            G = np.array([self.gamma(kin) for kin in kins])  # (N, n, m)
            w_d, load, dload, side, dsigma = self._derivatives(Q, kins, G)
        except (LoopClosureError, SingularConfigurationError):
            return {"bad": True}
        JB = np.array([kin.J_B for kin in kins]) @ G  # (N, 6, m)
        out = {"Q": Q, "kins": kins, "load": load, "w_d": w_d, "dload": dload,
               "dload_side": side, "JB": JB, "Gamma": G, "sigma": self.sigma(kins),
               "dsigma": dsigma, "bad": False}  # fmt: skip
        if len(self._cache) > 8:
            self._cache.clear()
        self._cache[key] = out
        return out

    def sigma(self, kins: list[Any]) -> FloatArray:
        """The clamping arm's smallest singular value of ``J_e[:, dependent]`` at each knot."""
        J = np.array([k.J_e[:, self.dep] for k in kins])
        out: FloatArray = np.linalg.svd(J, compute_uv=False)[:, -1]
        return out

    def _derivatives(self, Q: FloatArray, kins: list[Any], G: FloatArray) -> tuple[Any, ...]:
        """The drag and loads at the knots, and the derivatives the solver needs.

        The loads' by each knot's own joints and by the knots up to :attr:`band`
        before and after (``side``: {offset: d load_k / d u_{k+offset}}); the clamping
        arm's :meth:`sigma`'s by its own (N, m). Every ``2 band + 1``-th knot is
        stepped along one column of Γ at once: a knot's load moves only with itself
        and the knots within the band (the twist's central differences, and with
        the dynamics the accelerations'), so each difference belongs to one stepped
        knot.
        """
        N, m, band = self.N, self.m, self.band
        dsigma = np.zeros((N, m))
        own = np.zeros((N, self.width, m))
        side = {o: np.zeros((N, self.width, m)) for o in range(-band, band + 1) if o}
        # A knot whose own configuration is not stepped sees its drag (and its motion's
        # inertial torque) change alone, and its load is affine in both: load + L (w - w_d)
        # + Lt (t - t_in), L and Lt by unit differences (exact).
        w_d = self.drag(Q, kins)
        t_in = self.inertia(Q) if self.dynamic else None
        load = self.loads(kins, w_d, None, t_in)
        L = np.stack([self.loads(kins, w_d + np.eye(6)[c], None, t_in) - load
                      for c in range(6)], axis=2)  # fmt: skip
        if t_in is not None:
            eye = np.eye(self.n)
            Lt = np.stack([self.loads(kins, w_d, None, t_in + eye[j]) - load
                           for j in range(self.n)], axis=2)  # fmt: skip
        knots = np.arange(N)
        every = 2 * band + 1
        for colour in range(every):
            stepped = knots[colour::every]
            near = np.unique(np.clip(stepped[:, None] + np.arange(-band, band + 1), 0, N - 1))
            for i in range(m):
                pair, sig = [], []
                for sign in (1.0, -1.0):
                    Qs = Q.copy()
                    Qs[stepped] += sign * FD_STEP * G[stepped, :, i]
                    ks = list(kins)
                    for k in stepped:
                        ks[k] = self.robot.kinematics(Qs[k])
                    ws = self.drag(Qs, ks)
                    ls = load + np.einsum("kac,kc->ka", L, ws - w_d)
                    ts = None
                    if t_in is not None:
                        ts = t_in.copy()
                        ts[near] = self.inertia(Qs, near)
                        ls += np.einsum("kaj,kj->ka", Lt, ts - t_in)
                    ls[stepped] = self.loads(ks, ws, stepped, ts)
                    pair.append(ls)
                    sig.append(self.sigma([ks[k] for k in stepped]))
                dsigma[stepped, i] = (sig[0] - sig[1]) / (2 * FD_STEP)
                d = (pair[0] - pair[1]) / (2 * FD_STEP)
                own[stepped, :, i] = d[stepped]
                for o, D in side.items():  # the knots k = s - o whose knot k + o stepped
                    k = stepped - o
                    k = k[(k >= 0) & (k < N)]
                    D[k, :, i] = d[k]
        return w_d, load, own, side, dsigma

    # --- constraints ------------------------------------------------------------
    def reach(self, u: FloatArray) -> tuple[FloatArray, FloatArray]:
        """The joints within their limits, the clamping arm off its singularities: ``g >= 0``.

        With dg/du; every row is given to the solver.

        ``(q - lo) / LIMIT_SCALE`` and ``(hi - q) / LIMIT_SCALE`` for every limited
        joint; :meth:`sigma` over the minimum-change motion's at the knot, less
        :data:`CONDITION_MARGIN`. They keep the trial steps where the clamping arm
        can follow: past its limits or through a singular wrist, a closure strays
        onto another branch.
        """
        e = self.evaluate(u)
        if e["bad"]:  # closed once (the cache has moved on): again from the base's branch
            self._Q = self.q_base.copy()
            self._cache.pop(u.tobytes(), None)
            e = self.evaluate(u)
        if e["bad"]:
            raise LoopClosureError("a motion that closed no longer closes from its base")
        if "reach" not in e:
            if not hasattr(self, "_sigma0"):
                self._sigma0 = self.evaluate(self.u0())["sigma"]
            j = self.limited
            Qj = e["Q"][:, j]
            g = np.concatenate(((Qj - self.lo[j]), (self.hi[j] - Qj),
                                (e["sigma"] / self._sigma0 - CONDITION_MARGIN)[:, None] *
                                LIMIT_SCALE), axis=1) / LIMIT_SCALE  # fmt: skip
            Gj = e["Gamma"][:, j, :] / LIMIT_SCALE  # (N, J, m)
            N, m, J = self.N, self.m, len(j)
            Jac = np.zeros((N, 2 * J + 1, N, m))
            k = np.arange(N)
            Jac[k, :J, k] = Gj
            Jac[k, J : 2 * J, k] = -Gj
            Jac[k, 2 * J, k] = e["dsigma"] / self._sigma0[:, None]
            e["reach"] = (g.ravel(), Jac.reshape(N * (2 * J + 1), N * m))
        out: tuple[FloatArray, FloatArray] = e["reach"]
        return out

    def vehicle(self, e: dict[str, Any]) -> tuple[FloatArray, FloatArray]:
        """B's speed and acceleration, the angular rate and acceleration, as ``g >= 0``; dg/du."""
        if "vehicle" not in e:
            e["vehicle"] = self._vehicle_rows(e)
        out: tuple[FloatArray, FloatArray] = e["vehicle"]
        return out

    def _vehicle_rows(self, e: dict[str, Any]) -> tuple[FloatArray, FloatArray]:
        from ..spatial.kinematics import rotation_log

        kins, JB = e["kins"], e["JB"]
        N, m = self.N, self.m
        P = np.array([k.p_b for k in kins])
        R = np.array([k.R_b for k in kins])
        rows: list[FloatArray] = []
        jac: list[FloatArray] = []

        def add(d: FloatArray, D: list[tuple[int, FloatArray]], bound: float, first: int) -> None:
            """Rows ``1 - |d_r|² / b²`` over the differences ``d`` (R, 3), and their gradient.

            ``D``: pairs (the knot's offset from the row's first knot ``first + r``,
            dd/du (R, 3, m)).
            """
            rows.append(1.0 - (d**2).sum(axis=1) / bound**2)
            Jr = np.zeros((len(d), N, m))
            r = np.arange(len(d))
            for off, Dd in D:
                Jr[r, first + r + off] += -2.0 * np.einsum("ra,ram->rm", d, Dd) / bound**2
            jac.append(Jr.reshape(len(d), N * m))

        Jv, Jw = JB[:, :3], JB[:, 3:]
        # B's position: first and second differences
        add(P[1:] - P[:-1], [(0, -Jv[:-1]), (1, Jv[1:])], self.bounds_v[0], 0)
        add(P[2:] - 2 * P[1:-1] + P[:-2], [(0, Jv[:-2]), (1, -2 * Jv[1:-1]), (2, Jv[2:])],
            self.bounds_v[1], 0)  # fmt: skip
        # the rotation between knots, phi_k = log(R_{k+1} R_k^T), and its change
        Rrel = R[1:] @ np.swapaxes(R[:-1], 1, 2)
        phi = np.array([rotation_log(Rk) for Rk in Rrel])
        L = _inverse_left_jacobian(phi)  # dphi_k = L (w_{k+1} - Rrel w_k)
        d_next, d_this = L @ Jw[1:], -L @ Rrel @ Jw[:-1]
        add(phi, [(0, d_this), (1, d_next)], self.bounds_w[0], 0)
        add(phi[1:] - phi[:-1], [(0, -d_this[:-1]), (1, d_this[1:] - d_next[:-1]),
                                 (2, d_next[1:])], self.bounds_w[1], 0)  # fmt: skip
        # The accelerations at the two ends, extrapolated from the first (last) two: the
        # spline through the knots carries them on to the ends, where no difference sees them
        # (free, they let B's acceleration on the scenario's steps reach twice its bound).
        head, tail, M = slice(0, 4), slice(N - 4, N), N - 1  # the first and last four knots
        w = np.array([-1.0, 4.0, -5.0, 2.0])  # 2 (last difference) - (the one before)
        for knots, wk, real in ((head, w[::-1], self.ends[0]), (tail, w, self.ends[1])):
            if not real:
                continue
            d = np.einsum("k,ka->a", wk, P[knots])[None]
            add(d, [(o, wk[o] * Jv[knots][o][None]) for o in range(4)], self.bounds_v[1],
                knots.start)  # fmt: skip
        # the same of the rotation: 2 (phi_1 - phi_0) - (phi_2 - phi_1), and at the end
        start = [(0, -2 * d_this[0]), (1, -2 * d_next[0] + 3 * d_this[1]),
                 (2, 3 * d_next[1] - d_this[2]), (3, -d_next[2])]  # fmt: skip
        end = [(0, d_this[M - 3]), (1, d_next[M - 3] - 3 * d_this[M - 2]),
               (2, -3 * d_next[M - 2] + 2 * d_this[M - 1]), (3, 2 * d_next[M - 1])]  # fmt: skip
        first_end = -2 * phi[0] + 3 * phi[1] - phi[2]
        last_end = 2 * phi[M - 1] - 3 * phi[M - 2] + phi[M - 3]
        for first, terms, d, real in ((0, start, first_end, self.ends[0]),
                                      (N - 4, end, last_end, self.ends[1])):  # fmt: skip
            if real:
                add(d[None], [(o, D[None]) for o, D in terms], self.bounds_w[1], first)
        return np.concatenate(rows), np.vstack(jac)


def position_limits(robot: Any) -> tuple[FloatArray, FloatArray]:
    """The URDF's position limits of every chain joint [rad, m] (a continuous one: +-inf)."""
    model = robot.pinocchio_model
    lo, hi = np.full(robot.n_joints, -math.inf), np.full(robot.n_joints, math.inf)
    for j, (name, cont) in enumerate(zip(robot.joint_names, robot.continuous, strict=True)):
        if cont:
            continue
        iq = model.joints[model.getJointId(name)].idx_q
        lo[j], hi[j] = model.lowerPositionLimit[iq], model.upperPositionLimit[iq]
    return lo, hi


def resample_spatial(robot: Any, t_knots: FloatArray, q_knots: FloatArray, t: FloatArray,
                     poses: FloatArray) -> FloatArray:  # fmt: skip
    """A UVMS plan's knots put on other times: the independent joints' cubic spline, closed.

    The dependent joints are closed on ``poses`` at every time (LM over them, from
    their linear interpolation); at a knot's own time the plan comes back.
    """
    from scipy.interpolate import CubicSpline

    ind, dep = list(robot.independent), list(robot.dependent)
    guess = np.column_stack([np.interp(t, t_knots, col) for col in q_knots.T])
    guess[:, ind] = CubicSpline(t_knots, q_knots[:, ind], axis=0)(t)
    return np.array([robot.close_loop(g, X, joints=dep) for g, X in zip(guess, poses,
                                                                        strict=True)])  # fmt: skip


def judge(config: Any, robot: Any, q: FloatArray | None, objective: str,
          thrusters: Any = None, dynamic: bool = False) -> tuple[float, Any]:  # fmt: skip
    """The objective of a motion, by the scenario's own run (public allocator and audit).

    ``"thrust"``: the peak thrust of the QP with the eight thrusters within the
    URDF's effort limits (``qp_thrusters``); otherwise of the exact allocation;
    ``dynamic``: of the robot in motion (``run_spatial(dynamic=True)``).
    """
    from ..scenario.spatial import run_spatial

    run = run_spatial(config, robot, path=q, thrusters=thrusters, dynamic=dynamic)
    if objective == "thrust":
        u = run.u["qp_thrusters"]
        assert u is not None
        return float(np.abs(u).max()), run
    tau = run.tau["exact"]
    dt = float(run.t[1] - run.t[0])
    value = float((tau**2).sum() * dt) if objective == "effort" else float(np.abs(tau).max())
    return value, run


def plan_uvms(config: Any, *, objective: str, bounds: Any, start: str, max_joint_change: float,
              knots: int | None, controls: int, max_iter: int, tol: float,
              thrusters: Any, progress: Any, dynamic: bool = False,
              horizon: float | None = None,
              replan_every: float | None = None) -> PlannedMotion:  # fmt: skip
    """Plan the UVMS's plate circle (see the module); :func:`plan_motion` checks the input."""
    from dataclasses import replace

    from ..scenario.spatial import spatial_plan
    from ..spatial.model import SpatialDualArm
    from .planar import PlannedMotion, _keeps, _optimise, basis

    t0 = perf_counter()
    robot = SpatialDualArm.uvms()
    K = min(config.steps, SPATIAL_KNOTS) if knots is None else knots
    if K > config.steps:
        raise InputError("knots", f"at most the scenario's {config.steps} steps, got {K}")
    coarse = spatial_plan(replace(config, steps=K), robot)
    from ..spatial import uvms

    thrusters = uvms.thrusters(config.thrust_max) if thrusters is None else thrusters
    opts: dict[str, Any] = {"objective": "effort" if objective == "effort" else "peak_torque",
                            "max_joint_change": max_joint_change, "max_iter": max_iter,
                            "tol": tol}  # fmt: skip
    # The problem under the real current: the hindsight plan's, and the judge of the bounds of
    # whatever a receding horizon realises.
    P0 = _SpatialProblem(robot, coarse.t, coarse.X_e, coarse.f_e, coarse.water, config.damping,
                         coarse.q, bounds, objective, thrusters, dynamic)  # fmt: skip
    if horizon is None:
        sol = _optimise(P0, basis(coarse.t, controls, fixed_start=start == "fixed"),
                        progress=progress, **opts)  # fmt: skip
        knot_q, nit, message, success = sol.Q, sol.nit, sol.message, sol.success
        history, windows, base_keeps = sol.history, 1, sol.feasible
    else:
        assert replan_every is not None
        base_keeps = _keeps(P0, coarse.q)
        knot_q, nit, message, success, history, windows = _receding(
            robot, coarse, config, bounds, horizon, replan_every, controls, start == "fixed",
            objective, thrusters, dynamic, progress, opts, base_keeps,
        )  # fmt: skip
    fine = spatial_plan(config, robot)
    moved = not np.array_equal(knot_q, coarse.q)
    q = resample_spatial(robot, coarse.t, knot_q, fine.t, fine.X_e) if moved else fine.q
    value, run = judge(config, robot, q, objective, thrusters, dynamic)
    base_value, base = judge(config, robot, None, objective, thrusters, dynamic)
    # the realised knots of a receding horizon, judged by the bounds of the whole task
    keeps = moved if horizon is None else moved and _keeps(P0, knot_q)
    if horizon is not None and keeps and value > base_value:
        # A receding horizon cannot fall back in hindsight: what it realised is its answer.
        status = "worse"
        message = (f"the receding horizon realised {value:.4g}, more than the minimum-change "
                   f"motion's {base_value:.4g}: its forecasts missed what the current did; "
                   f"{message}")  # fmt: skip
    elif keeps and value <= base_value:
        status = "optimal" if success else "improved"
    else:
        status = "baseline" if base_keeps else "infeasible"
        q, run, value, knot_q = fine.q, base, base_value, coarse.q
        if status == "infeasible":
            message = (f"no motion within the vehicle's bounds was found ({bounds.speed:g} m/s, "
                       f"{bounds.accel:g} m/s²), and the minimum-change motion breaks them too: "
                       f"it is returned only to be looked at (more iterations, or looser "
                       f"bounds); {message}")  # fmt: skip
    return PlannedMotion(
        t=fine.t, q=q, poses=fine.X_e, f_e=fine.f_e, w_d=run.w_d, tau=run.tau["exact"],
        baseline_q=fine.q, baseline_w_d=base.w_d, baseline_tau=base.tau["exact"],
        objective=objective, value=value, baseline_value=base_value, status=status,
        iterations=nit, robot=robot, history=history, elapsed=perf_counter() - t0,
        message=message, config=config, knot_t=coarse.t, knot_q=knot_q,
        thrust=run.u["qp_thrusters"], baseline_thrust=base.u["qp_thrusters"],
        feedforward="dynamic" if dynamic else "static", horizon=horizon,
        replan_every=replan_every, windows=windows,
    )  # fmt: skip


def _receding(robot: Any, coarse: Any, config: Any, bounds: Any, horizon: float,
              replan_every: float, controls: int, fixed_start: bool, objective: str,
              thrusters: Any, dynamic: bool, progress: Any, opts: dict[str, Any],
              base_keeps: bool) -> tuple[Any, ...]:  # fmt: skip
    """The UVMS's receding horizon on the knots of ``coarse`` (see :func:`plan_uvms`).

    Every ``replan_every`` the next ``horizon`` is planned from the configuration
    reached, under the current's forecast from the one measured then
    (:meth:`~dualarm_alloc.scenario.spatial.Current3D.forecast`: each process's
    conditional mean), and the motion follows it to the next replanning. A window
    starts one knot back, that knot and the present held, so that B's speed and
    acceleration rows run across the seam; its extrapolated-end rows are kept only
    at the task's real ends. Beyond the last plan's end a window's base is the
    reference (see the module) with the plan's offset of the independent joints
    held, the clamping arm closed on it. One that finds nothing feasible keeps to
    the last plan while it lasts. ``base_keeps``: whether the minimum-change motion
    keeps the vehicle's bounds (then it is the reference).
    """
    from .planar import _optimise, basis, recede

    t, X, f_e = coarse.t, coarse.X_e, coarse.f_e
    N = len(t)
    ind, dep = list(robot.independent), list(robot.dependent)
    real = config.current.sample(t, config.seed)  # what the current does: measured as it goes
    R_G = robot.kinematics(coarse.q[0]).R_b  # the scenario's geographic axes (its start's)
    # The reference the windows plan about: the minimum-change motion where it keeps the
    # vehicle's bounds (``base_keeps``), else the whole task planned at the start under the
    # forecast from then (all that is known at t = 0). Where the plate circle drives B faster
    # than the bounds, a window ending flat onto the minimum change inherits that; onto the
    # reference it inherits a motion that keeps them.
    reference = coarse.q
    if not base_keeps:
        now = tuple(float(c[0]) for c in real)
        water0 = config.current.forecast(float(t[0]), now, t, R_G)
        P = _SpatialProblem(robot, t, X, f_e, water0, config.damping, coarse.q, bounds,
                            objective, thrusters, dynamic)  # fmt: skip
        nominal = _optimise(P, basis(t, controls, fixed_start=fixed_start), progress=progress,
                            **opts)  # fmt: skip
        reference = nominal.Q if nominal.feasible else coarse.q

    def window(r: int, end: int, last: Any, Q: FloatArray) -> tuple[int, Any]:
        lo = max(0, min(r - 1, end - 4))  # one knot back at least, five knots in all
        w = slice(lo, end + 1)
        ahead = config.current.forecast(float(t[r]), tuple(float(c[r]) for c in real),
                                        t[r : end + 1], R_G)  # fmt: skip
        water = np.vstack((coarse.water[lo:r], ahead))  # the past knot's current is known
        base = _window_base(robot, reference, Q, last, lo, r, end, X, ind, dep)
        P = _SpatialProblem(robot, t[w], X[w], f_e[w], water, config.damping, base, bounds,
                            objective, thrusters, dynamic,
                            ends=(r == 0, end == N - 1))  # fmt: skip
        # the task's density of controls, and at least WINDOW_CONTROLS
        k = max(WINDOW_CONTROLS, min(controls, math.ceil(controls * (end - lo) / (N - 1)) + 3))
        free = r == 0 and not fixed_start
        B = basis(t[w], k, fixed_start=not free, flat_end=end < N - 1)
        held = r - lo + 1 if not free else 0  # the history and the present: realised
        B[:held] = 0.0
        return lo, _optimise(P, B, ahead=held, **opts)

    return recede(reference[0], t, horizon, replan_every, window)


def _window_base(robot: Any, ref: FloatArray, Q: FloatArray, last: Any, lo: int, r: int,
                 end: int, X: FloatArray, ind: list[int],
                 dep: list[int]) -> FloatArray:  # fmt: skip
    """A window's start: the realised knots to ``r``, the last plan, then its offset held.

    The offset is the plan's last one from the reference ``ref``, which the knots
    beyond the plan follow.
    """
    base: FloatArray = ref[lo : end + 1].copy()
    base[: r - lo + 1] = Q[lo : r + 1]
    if last is None:
        return base
    first, plan = last
    stop = min(end, first + len(plan) - 1)  # the last plan covers the knots to here
    base[r - lo + 1 : stop - lo + 1] = plan[r + 1 - first : stop + 1 - first]
    offset = plan[-1][ind] - ref[first + len(plan) - 1][ind]
    q = base[stop - lo].copy()
    for k in range(stop + 1, end + 1):  # the plan's offset held, the clamping arm closed on it
        guess = q.copy()
        guess[ind] = ref[k][ind] + offset
        try:
            q = robot.close_loop(guess, X[k], joints=dep)
        except (LoopClosureError, SingularConfigurationError):
            base[k - lo :] = ref[k : end + 1]  # past reach: the reference from here
            break
        base[k - lo] = q
    return base
