r"""What a user would reach for instead, written plainly.

All of them use the natural variables :math:`x = (\tau, w_e, s_r, u)` with
Eq. (S) as an equality constraint:

* ``cvxpy_cascade``: one cvxpy problem per level (Clarabel), each level kept as
  the linear equality ``A x = A x*``; also the accuracy reference.
* ``cvxpy_weighted``: one cvxpy problem, levels weighted 1e6 / 1e3 / 1.
* ``qpsolvers_cascade``: one ``qpsolvers.solve_qp`` per level (DAQP), levels
  kept as equality constraints.
* ``daqp_hierarchy``: DAQP's own prioritised mode (``break_points``), the task
  and compensation rows as soft levels, the effort as the objective.
* ``daqp_raw_cascade``: three ``daqp.solve`` calls on matrices prepared once.
* ``pinocchio_daqp`` (spatial robots): a complete step from q as a user would
  write it without this library: Pinocchio frame Jacobians of a free-flyer
  model, the vehicle eliminated through the held clamp (``np.linalg.solve``),
  then the raw DAQP cascade over ``(tau, w_e, s_r)`` with its matrices built
  for that configuration.
* ``pinocchio_rnea_daqp`` (a spatial robot in motion): the same, plus the
  inertial torque a user would compute with Pinocchio: the vehicle's twist and
  acceleration from the held clamp (its Jacobian and its time variation), RNEA
  of the free-flyer tree, the hull's ``M_A nu_dot + C_A(nu) nu`` on the root,
  the clamp's elimination; (S) gains it.

The cascades on a moving case read its inertial load (``Case.load``) into (S):
they are given the dynamics, and solve the same problem.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from benchmarks.sets import Case
from dualarm_alloc._validate import FloatArray

__all__ = ["MOTION_ONLY", "PEERS", "SPATIAL_ONLY", "STATIC_ONLY", "Outcome"]

Outcome = tuple[FloatArray, FloatArray | None, bool]
CLARABEL = {"tol_gap_abs": 1e-11, "tol_gap_rel": 1e-11, "tol_feas": 1e-11, "max_iter": 500}


def _blocks(
    case: Case, J_e: FloatArray | None = None, J_B: FloatArray | None = None
) -> dict[str, Any]:
    kin = case.kin
    J_e = kin.J_e if J_e is None else J_e
    J_B = kin.J_B if J_B is None else J_B
    n, d = J_e.shape[1], J_e.shape[0]
    m = 0 if case.thrusters is None else case.thrusters.m
    N = n + 2 * d + m
    # (S): tau - J_e^T w_e + J_B^T s_r + J_B^T B_u u = -J_B^T w_d
    Aeq = np.zeros((n, N))
    Aeq[:, :n] = np.eye(n)
    Aeq[:, n : n + d] = -J_e.T
    Aeq[:, n + d : n + 2 * d] = J_B.T
    if m:
        Aeq[:, n + 2 * d :] = J_B.T @ case.thrusters.matrix(kin)  # type: ignore[union-attr]
    beq = -(J_B.T @ case.w_d)
    if case.load is not None:  # a robot in motion: (S) gains its inertial torque
        beq = beq + case.load.tau
    lo, hi = case.limits.bounds(n)
    lb = np.full(N, -np.inf)
    ub = np.full(N, np.inf)
    lb[:n], ub[:n] = lo, hi
    S = np.eye(N)
    levels = [(S[n : n + d], case.f_e), (S[n + d : n + 2 * d], np.zeros(d))]
    effort = [S[:n]]
    if m:
        thr = case.thrusters
        Lc = np.linalg.cholesky(thr.cost)  # type: ignore[union-attr]
        lb[n + 2 * d :], ub[n + 2 * d :] = thr.u_min, thr.u_max  # type: ignore[union-attr]
        effort.append(Lc.T @ S[n + 2 * d :])
    levels.append((np.vstack(effort), np.zeros(n + m)))
    return {
        "n": n, "d": d, "m": m, "N": N, "Aeq": Aeq, "beq": beq, "lb": lb, "ub": ub,
        "levels": levels,
    }  # fmt: skip


def _split(b: dict[str, Any], x: FloatArray) -> tuple[FloatArray, FloatArray | None]:
    n, m, d = b["n"], b["m"], b["d"]
    return x[:n], (x[n + 2 * d :] if m else None)


def cvxpy_cascade(case: Case) -> Callable[[], Outcome]:
    """One cvxpy + Clarabel problem per level (built anew at every call)."""
    import cvxpy as cp

    b = _blocks(case)

    def run() -> Outcome:
        x = cp.Variable(b["N"])
        fin = np.isfinite(b["lb"])
        cons = [b["Aeq"] @ x == b["beq"], x[fin] >= b["lb"][fin], x[fin] <= b["ub"][fin]]
        ok = True
        for A, t in b["levels"]:
            prob = cp.Problem(cp.Minimize(cp.sum_squares(A @ x - t)), cons)
            prob.solve(solver=cp.CLARABEL, **CLARABEL)
            ok &= prob.status in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE)
            if x.value is None:
                return np.full(b["n"], np.nan), None, False
            cons = [*cons, A @ x == A @ x.value]
        tau, u = _split(b, np.asarray(x.value))
        return tau, u, ok

    return run


def cvxpy_weighted(case: Case) -> Callable[[], Outcome]:
    """One cvxpy + Clarabel problem, levels weighted 1e6 / 1e3 / 1."""
    import cvxpy as cp

    b = _blocks(case)

    def run() -> Outcome:
        x = cp.Variable(b["N"])
        fin = np.isfinite(b["lb"])
        cons = [b["Aeq"] @ x == b["beq"], x[fin] >= b["lb"][fin], x[fin] <= b["ub"][fin]]
        obj = sum(
            w * cp.sum_squares(A @ x - t)
            for w, (A, t) in zip((1e6, 1e3, 1.0), b["levels"], strict=True)
        )
        prob = cp.Problem(cp.Minimize(obj), cons)
        prob.solve(solver=cp.CLARABEL, **CLARABEL)
        if x.value is None:
            return np.full(b["n"], np.nan), None, False
        tau, u = _split(b, np.asarray(x.value))
        return tau, u, prob.status in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE)

    return run


def qpsolvers_cascade(case: Case) -> Callable[[], Outcome]:
    """One qpsolvers.solve_qp (DAQP) per level, levels kept as equalities."""
    import qpsolvers

    b = _blocks(case)
    lb = np.where(np.isfinite(b["lb"]), b["lb"], -1e20)
    ub = np.where(np.isfinite(b["ub"]), b["ub"], 1e20)

    def run() -> Outcome:
        A_eq, b_eq = b["Aeq"], b["beq"]
        x = None
        for A, t in b["levels"]:
            x = qpsolvers.solve_qp(
                A.T @ A, -(A.T @ t), A=A_eq, b=b_eq, lb=lb, ub=ub, solver="daqp"
            )
            if x is None:
                return np.full(b["n"], np.nan), None, False
            A_eq, b_eq = np.vstack((A_eq, A)), np.concatenate((b_eq, A @ x))
        tau, u = _split(b, np.asarray(x))
        return tau, u, True

    return run


def daqp_hierarchy(case: Case) -> Callable[[], Outcome]:
    """DAQP's prioritised mode: hard (S) and bounds, soft task, soft compensation."""
    import daqp

    b = _blocks(case)
    (A1, t1), (A2, t2), (A3, _) = b["levels"]
    # DAQP's hierarchy needs a definite Hessian: 1e-12 gives exit flag -8, 1e-6 works.
    H = A3.T @ A3 + 1e-6 * np.eye(b["N"])
    A = np.vstack((b["Aeq"], A1, A2))
    bu = np.concatenate((np.minimum(b["ub"], 1e30), b["beq"], t1, t2))
    bl = np.concatenate((np.maximum(b["lb"], -1e30), b["beq"], t1, t2))
    sense = np.zeros(bu.shape[0], dtype=np.int32)
    sense[b["N"] :] = 5
    N0 = b["N"] + b["Aeq"].shape[0]
    d = b["d"]
    bp = np.array([N0, N0 + d, N0 + 2 * d], dtype=np.int32)
    f = np.zeros(b["N"])

    def run() -> Outcome:
        x, _, flag, _ = daqp.solve(H, f, A, bu, bl, sense, break_points=bp)
        tau, u = _split(b, np.asarray(x))
        return tau, u, flag in (1, 2)

    return run


def _daqp_cascade(b: dict[str, Any]) -> Outcome:
    """The raw three-level DAQP cascade on the blocks of one configuration, built here."""
    import daqp

    N = b["N"]
    bl0 = np.maximum(b["lb"], -1e30)
    bu0 = np.minimum(b["ub"], 1e30)
    rows, rhs = [b["Aeq"]], [b["beq"]]
    x = None
    for A, t in b["levels"]:
        C = np.vstack(rows)
        r = np.concatenate(rhs)
        sense = np.concatenate((np.zeros(N), np.full(C.shape[0], 5))).astype(np.int32)
        x, _, flag, _ = daqp.solve(
            A.T @ A, -(A.T @ t), C, np.concatenate((bu0, r)), np.concatenate((bl0, r)), sense
        )
        if flag not in (1, 2):
            return np.full(b["n"], np.nan), None, False
        rows.append(A)
        rhs.append(A @ x)
    tau, u = _split(b, np.asarray(x))
    return tau, u, True


def pinocchio_daqp(case: Case) -> Callable[[], Outcome]:
    """A complete step from q with Pinocchio and DAQP, as a user would write it.

    A free-flyer model of the robot's URDF (the same locked joints), frame
    Jacobians of the clamp, the tool and B, the vehicle's six columns
    eliminated through the held clamp, turned into the clamp's axes; then the
    DAQP cascade of :func:`daqp_raw_cascade`, its matrices built at this q.
    """
    m = _PinModel(case)

    def run() -> Outcome:
        _, _, _, held = m.held()
        return _daqp_cascade(_blocks(case, held[0], held[1]))

    return run


class _PinModel:
    """What both Pinocchio peers build once: the free-flyer model, B's frame, q in its layout."""

    def __init__(self, case: Case) -> None:
        import pinocchio as pin

        robot: Any = case.robot  # a SpatialDualArm
        full = pin.buildModelFromXML(robot.urdf, pin.JointModelFreeFlyer())
        names = robot.joint_names
        lock = [j for j in range(2, full.njoints) if full.names[j] not in names]
        model = pin.buildReducedModel(full, lock, pin.neutral(full))
        vf = model.frames[model.getFrameId(robot.vehicle)]
        place = vf.placement * pin.SE3(np.eye(3), np.asarray(robot.point_b))
        self.fb = model.addFrame(pin.Frame("B", vf.parentJoint, model.getFrameId(robot.vehicle),
                                           place, pin.FrameType.OP_FRAME))  # fmt: skip
        self.fc, self.fe = model.getFrameId(robot.clamp), model.getFrameId(robot.tool)
        self.model, self.data = model, model.createData()
        joints = [model.joints[model.getJointId(nm)] for nm in names]
        self.q = pin.neutral(model)
        for jm, v in zip(joints, case.kin.q, strict=True):
            if jm.nq == 2:
                self.q[jm.idx_q : jm.idx_q + 2] = np.cos(v), np.sin(v)
            else:
                self.q[jm.idx_q] = v
        self.iv = [jm.idx_v for jm in joints]
        self.pin = pin

    def held(self) -> tuple[Any, Any, Any, list[Any]]:
        """The clamp's Jacobian, X, the clamp's rotation and the held Jacobians at q.

        X carries the vehicle's columns through the held clamp; the tool's and B's
        held Jacobians are in the clamp's axes.
        """
        pin, model, data, iv = self.pin, self.model, self.data, self.iv
        LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        pin.computeJointJacobians(model, data, self.q)
        pin.updateFramePlacements(model, data)
        Jc = pin.getFrameJacobian(model, data, self.fc, LWA)
        X = np.linalg.solve(Jc[:, :6], Jc[:, iv])
        R = data.oMf[self.fc].rotation
        Rot = np.kron(np.eye(2), R.T)
        held = []
        for f in (self.fe, self.fb):
            J = pin.getFrameJacobian(model, data, f, LWA)
            held.append(Rot @ (J[:, iv] - J[:, :6] @ X))
        return Jc, X, R, held


def daqp_raw_cascade(case: Case) -> Callable[[], Outcome]:
    """Three daqp.solve calls on matrices prepared once; only the kept levels change."""
    import daqp

    b = _blocks(case)
    N = b["N"]
    bl0 = np.maximum(b["lb"], -1e30)
    bu0 = np.minimum(b["ub"], 1e30)
    prepared = []
    rows = [b["Aeq"]]
    for A, t in b["levels"]:
        C = np.vstack(rows)
        sense = np.concatenate((np.zeros(N), np.full(C.shape[0], 5))).astype(np.int32)
        prepared.append((A.T @ A, -(A.T @ t), C, sense, A))
        rows.append(A)

    def run() -> Outcome:
        rhs = [b["beq"]]
        x = None
        for H, f, C, sense, A in prepared:
            r = np.concatenate(rhs)
            bu, bl = np.concatenate((bu0, r)), np.concatenate((bl0, r))
            x, _, flag, _ = daqp.solve(H, f, C, bu, bl, sense)
            if flag not in (1, 2):
                return np.full(b["n"], np.nan), None, False
            rhs.append(A @ x)
        tau, u = _split(b, np.asarray(x))
        return tau, u, True

    return run


def pinocchio_rnea_daqp(case: Case) -> Callable[[], Outcome]:
    """A complete dynamic step from (q, qd, qdd) with Pinocchio and DAQP, as a user would write it.

    :func:`pinocchio_daqp`'s held Jacobians, and the inertial torque: the
    vehicle's twist and acceleration from the clamp's zero velocity and
    acceleration (``getFrameJacobianTimeVariation``), ``rnea`` of the
    free-flyer tree, Fossen's added-mass wrench on the root (on the velocity
    relative to the water), the clamp's elimination ``Q_q - X^T Q_v``.
    """
    import pinocchio as pin

    robot: Any = case.robot
    assert case.motion is not None
    qd, qdd, water = case.motion
    m = _PinModel(case)
    model, data, q_pin, iv, fc = m.model, m.data, m.q, m.iv, m.fc
    model.gravity = pin.Motion.Zero()
    LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    M_A = robot.hydrodynamics.added_mass
    nv = model.nv

    def run() -> Outcome:
        Jc, X, R, held = m.held()
        # The motion: the vehicle's twist and acceleration through the held clamp.
        v = np.zeros(nv)
        v[iv] = qd
        v[:6] = -(X @ qd)
        pin.computeJointJacobiansTimeVariation(model, data, q_pin, v)
        dJc = pin.getFrameJacobianTimeVariation(model, data, fc, LWA)
        a = np.zeros(nv)
        a[iv] = qdd
        a[:6] = -np.linalg.solve(Jc[:, :6], Jc[:, iv] @ qdd + dJc @ v)
        Q = pin.rnea(model, data, q_pin, v, a).copy()
        # Fossen's added mass on the root (the vehicle's frame), relative to the water.
        Rv = data.oMi[1].rotation
        c = Rv.T @ (R @ water) if water is not None else np.zeros(3)
        nu = v[:6].copy()
        nu[:3] -= c
        nu_dot = a[:6].copy()
        nu_dot[:3] += np.cross(nu[3:], c)
        p = M_A @ nu
        fluid = M_A @ nu_dot
        fluid[:3] += np.cross(nu[3:], p[:3])
        fluid[3:] += np.cross(nu[:3], p[:3]) + np.cross(nu[3:], p[3:])
        Q[:6] += fluid
        t_in = Q[iv] - X.T @ Q[:6]
        b = _blocks(case, held[0], held[1])
        b["beq"] = -(held[1].T @ case.w_d) + t_in  # its own inertial torque, not the case's
        return _daqp_cascade(b)

    return run


PEERS: dict[str, tuple[str, Callable[[Case], Callable[[], Outcome]]]] = {
    "cvxpy_cascade": ("cvxpy", cvxpy_cascade),
    "cvxpy_weighted": ("cvxpy", cvxpy_weighted),
    "qpsolvers_cascade": ("qpsolvers", qpsolvers_cascade),
    "daqp_hierarchy": ("daqp", daqp_hierarchy),
    "daqp_raw_cascade": ("daqp", daqp_raw_cascade),
    "pinocchio_daqp": ("daqp", pinocchio_daqp),
    "pinocchio_rnea_daqp": ("daqp", pinocchio_rnea_daqp),
}

#: Peers that take a spatial robot only.
SPATIAL_ONLY = ("pinocchio_daqp", "pinocchio_rnea_daqp")
#: Peers for a robot in motion only, and peers that read no motion.
MOTION_ONLY = ("pinocchio_rnea_daqp",)
STATIC_ONLY = ("pinocchio_daqp",)
