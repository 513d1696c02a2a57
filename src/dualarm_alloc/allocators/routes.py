r"""The routing table: which code answers which allocation problem, and why.

Every allocation (:func:`~dualarm_alloc.allocate`, :class:`~dualarm_alloc.Allocator`,
:func:`~dualarm_alloc.allocate_batch` row by row, the simulation's loop) is one
:class:`AllocationProblem` handed to :func:`solve`, which walks :data:`ROUTES`
in order. Each :class:`Route` has one predicate, ``takes(problem)``, and one
solve, ``solve(problem)``, which returns the result or :class:`Declined` with
the reason; the next route that takes the problem then tries it. The result
says which route answered (``AllocationResult.route``), and, where an earlier
route gave up, why.

=========================  ===========================================================
route                      takes
=========================  ===========================================================
``closed-form``            ``none``, ``paper``, ``exact``: the closed forms of
                           :mod:`.closed_form` on the kinematics (a planar robot's
                           from ``q`` by the compiled walk, where numba is installed)
``planar-3+3-box``         ``qp`` with a torque box alone, a planar robot of three
                           task and three clamp joints: two exact box least squares
                           on floats (:mod:`dualarm_alloc._fast.box33`); passes on a
                           statics block too ill-conditioned for torques
``planar-step-compiled``   ``qp``, native backend, default levels, loop statics, a
                           planar robot from ``q``: the walk, its checks and the
                           loop solve in one compiled call
                           (:mod:`dualarm_alloc._fast.planar_step`)
``loop-compiled``          the same problem from prepared kinematics, or any robot
                           (the UVMS): the compiled loop solve
                           (:mod:`dualarm_alloc._fast.loop_statics`)
``unconstrained``          default levels: the optimum without limits, where it is
                           within them (no solve)
``native-cascade``         strict priority on the native backend: the whole
                           hierarchy in one compiled call
                           (:mod:`dualarm_alloc._fast.native`)
``<backend>-cascade``      strict priority on a QP backend, level by level
                           (:mod:`.hierarchy.strict`)
``<backend>-weighted``     weighted priority: one QP (:mod:`.hierarchy.weighted`)
``fallback``               a cascade that failed, where ``fallback`` allows: DAQP,
                           cvxpy + Clarabel, OSQP in turn (``"auto"``, for the
                           default backend), or the backend named
=========================  ===========================================================

A batch (:func:`~dualarm_alloc.allocate_batch`) takes one of
:data:`BATCH_ROUTES`: ``batch-closed-form`` (the closed forms, vectorised over
the batch, for any robot), ``batch-planar-3+3-box`` (the 3 + 3 robot's QP with
a torque box alone, its two box least squares solved for every row at once) or
``batch-rows`` (everything else: :func:`solve` row by row).

Why this order: the specialised routes first, each exact for the problems it
takes and much cheaper there; the general cascade for everything; the fallback
only after a solver gave up. A route that gives up (a kernel that cannot prove
its answer) hands the problem on with the reason; a route that finds the
problem is not its kind after all (limits that bind the unconstrained
optimum, an ill-conditioned block) passes it on silently.
"""

from __future__ import annotations

import importlib.util
import math
from collections.abc import Callable
from time import perf_counter
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from .. import _validate as check
from .._fast import Later
from .._fast.codes import CLOSED_FORMS, NO_MOTION, QP
from .._validate import FloatArray
from ..dynamics import at_rest, zero_motion
from ..dynamics.tree import InertialLoad
from ..exceptions import InputError, SingularConfigurationError, SolverError
from ..limits import torque_bounds
from ..result import STATUSES, AllocationResult, Status
from ..robot import G_V_CONDITION_LIMIT, Kinematics
from ..statics import audit as _audit
from ..statics import require_auditable
from . import cascade
from .backends import available_backends, get_backend
from .backends.base import Backend
from .backends.native_ import NativeBackend
from .options import Request
from .problem import build_problem

__all__ = [
    "AUTO_FALLBACKS",
    "BATCH_ROUTES",
    "ROUTES",
    "AllocationProblem",
    "Declined",
    "LoopStep",
    "Route",
    "batch_route",
    "loop_step",
    "solve",
]

#: Backends tried, in order, when the default backend fails and ``fallback="auto"``:
#: DAQP's dual active set, then an interior-point method, which does not mind
#: the degenerate vertices that trip an active-set solver, then OSQP.
AUTO_FALLBACKS = ("daqp", "cvxpy", "osqp")

#: numba is installed: the compiled kernels run compiled (it is loaded on first use).
_COMPILED = importlib.util.find_spec("numba") is not None
#: ``f_e`` and ``w_d`` placeholders of a walk alone (the compiled step's signature).
_ZERO3 = np.zeros(3)
_ZERO3.setflags(write=False)


def _load_planar_step() -> Callable[..., Any]:
    from .._fast.planar_step import planar_step

    return planar_step


def _load_step_packed() -> Callable[..., Any]:
    from .._fast.planar_step import step_packed

    return step_packed


def _load_pack() -> Callable[..., Any]:
    from .._fast.planar_step import pack

    return pack


def _load_step_33() -> Callable[..., Any]:
    from .._fast.box33 import step_33

    return step_33


def _load_closed_torque() -> Callable[..., Any]:
    from .._fast.loop_statics import closed_torque

    def torque(
        kin: Kinematics,
        fe: FloatArray,
        wd: FloatArray,
        A: Any,
        code: int,
        checked: bool,
        t_in: FloatArray,
    ) -> FloatArray | None:
        """A closed form's torque on prepared kinematics, compiled; None where not finite."""
        status, tau = closed_torque(kin._JeT, kin._JBT, fe, wd, _NO_METRIC if A is None else A,
                                    code, checked, t_in)  # fmt: skip
        if status == check.BAD_INPUT:  # the typed error of the first bad field
            check.vector("f_e", fe)
            check.vector("w_d", wd)
        return tau if status == 0 else None

    return torque


_planar_step = Later(_load_planar_step)
_step_packed = Later(_load_step_packed)
_pack = Later(_load_pack)
_step_33 = Later(_load_step_33)
_closed_torque = Later(_load_closed_torque)
#: The paper's metric where none is given (the compiled call's signature is fixed).
_NO_METRIC = np.zeros((0, 0))
_NO_METRIC.setflags(write=False)


class AllocationProblem:
    """One allocation as asked: the checked request, the configuration, the wrenches.

    ``q`` is the joint vector as given (``None`` where prepared kinematics
    were given as ``kin``); ``f_e``, ``w_d`` and ``tau_prev`` are as given,
    each route checks them as it reads them. The routes fill the cache slots:
    ``kin`` once computed, ``compiled_tried`` once a compiled loop solve gave
    up, the prioritised problem once built, and ``route``, the label of the
    route being tried.

    A robot in motion (``motion``: the checked ``(qd, qdd, water)``) has its
    inertial load computed here, once: ``load``, and ``t_in``, the torque it
    adds to (S), which every route hands its kernels (empty at rest, and for a
    load that is exactly zero: the static problem, to the bit).
    """

    __slots__ = (
        "backend",
        "built",
        "compiled_tried",
        "f_e",
        "kin",
        "load",
        "q",
        "request",
        "route",
        "t_in",
        "tau_prev",
        "w_d",
    )

    def __init__(
        self,
        request: Request,
        q: ArrayLike | Kinematics,
        f_e: ArrayLike,
        w_d: ArrayLike,
        tau_prev: ArrayLike | None = None,
        motion: tuple[FloatArray, FloatArray, FloatArray | None] | InertialLoad | None = None,
    ) -> None:
        self.request = request
        self.kin: Kinematics | None
        self.q: Any
        if isinstance(q, Kinematics):
            if q.n != request.robot.n_joints:
                raise InputError(
                    "q", f"kinematics of {q.n} joints for a robot of {request.robot.n_joints}"
                )
            self.q, self.kin = None, q
        else:
            self.q, self.kin = q, None
        self.f_e, self.w_d, self.tau_prev = f_e, w_d, tau_prev
        self.compiled_tried = False
        self.built: Any = None
        self.route = ""
        self.backend: Backend = request.backend
        self.load: InertialLoad | None = None
        self.t_in: FloatArray = NO_MOTION
        if motion is None and request.robot.gravity is not None:  # its weight, at rest too
            motion = at_rest(request.robot)
        if motion is not None:
            robot = request.robot
            if isinstance(motion, InertialLoad):  # found by the caller (a simulation's plan)
                load = _checked_load(motion, robot.n_joints, robot.dim)
            else:
                # The robot checks q (a Kinematics' is checked already).
                load = robot.inertial_load(self.q if self.kin is None else self.kin.q, *motion)
            if not zero_motion(load):
                load.tau.setflags(write=False)
                self.load, self.t_in = load, load.tau

    def kinematics(self) -> Kinematics:
        """The configuration's kinematics, computed once.

        A planar robot's from ``q`` come from the compiled walk where numba
        is installed (:mod:`dualarm_alloc._fast.planar_step`, the walk and
        its checks in one call), any other robot's from ``robot.kinematics``.
        """
        if self.kin is None:
            robot = self.request.robot
            if _COMPILED and self.request.walks:
                n = robot.n_joints
                if check.is_f64_vector(self.q, n):
                    qv, checked = self.q.copy(), False
                else:
                    qv, checked = check.vector("q", self.q, n), True
                chain = robot.chain  # type: ignore[attr-defined]
                self.kin, _ = _planar_step(chain, qv, _ZERO3, _ZERO3, None, checked)
            else:
                self.kin = robot.kinematics(self.q)
        return self.kin


def _checked_load(load: InertialLoad, n: int, d: int) -> InertialLoad:
    """A caller's load with its torque (n,) and momentum rate (d,) checked."""
    return InertialLoad(
        check.vector("load.tau", load.tau, n), check.vector("load.wrench_b", load.wrench_b, d),
        load.nu, load.nu_dot,
    )  # fmt: skip


class Declined(NamedTuple):
    """A route's answer where it does not answer: why, and whether it gave up.

    ``failed`` is True where the route tried and could not prove an answer
    (the next route's result says so), False where the problem was not its
    kind after all. ``error`` is the exception to raise should no later
    route answer.
    """

    reason: str
    failed: bool
    error: Exception | None = None


Outcome = AllocationResult | Declined


class Route(NamedTuple):
    """One entry of the routing table.

    Attributes
    ----------
    name : str
        The result's ``route``; ``{backend}`` is the backend's name.
    takes : callable
        ``takes(problem) -> bool``: whether the route takes the problem.
    solve : callable
        ``solve(problem) -> AllocationResult | Declined``.
    why : str
        What it is for, in one line.
    """

    name: str
    takes: Callable[[AllocationProblem], bool]
    solve: Callable[[AllocationProblem], Outcome]
    why: str


# -- closed forms ------------------------------------------------------------


def _closed_form(p: AllocationProblem) -> Outcome:
    req = p.request
    robot, method = req.robot, req.method
    if p.tau_prev is not None:
        raise InputError("options", f"method {method!r} takes no options, got ['tau_prev']")
    W = req.weight
    if req.inertia:  # the paper's dynamically consistent metric: M^-1 of the closed chain at q
        n = robot.n_joints
        qv = p.kin.q if p.kin is not None else check.vector("q", p.q, n)
        Minv = np.linalg.inv(robot.closed_inertia(qv))
        W = np.asarray(0.5 * (Minv + Minv.T), dtype=float)
        W.setflags(write=False)
    code = CLOSED_FORMS[method] + (W is not None)
    t0 = perf_counter()
    if p.kin is None and _COMPILED and req.walks:
        # From q: the walk, its checks and the closed form in one compiled call.
        n, d = robot.n_joints, robot.dim
        qv, fe, wd, checked = check.step_arrays(p.q, p.f_e, p.w_d, n, d)
        kin, solved = _planar_step(robot.chain, qv, fe, wd, None, checked,  # type: ignore[attr-defined]
                                   method=code, weight=W, t_in=p.t_in)  # fmt: skip
        p.kin = kin
        tau = None if solved is None else solved[1]
    else:
        kin = p.kinematics()
        # The result's wrenches are what the audit finds: refuse where it is singular.
        require_auditable(robot, kin)
        fe, wd, checked = check.wrench_arrays(p.f_e, p.w_d, robot.dim)
        tau = _closed_torque(kin, fe, wd, W, code, checked, p.t_in)
    if tau is None:  # the paper's metric is singular here: J_e lost rank
        raise SingularConfigurationError("J_e A J_e^T", math.inf, G_V_CONDITION_LIMIT)
    elapsed = perf_counter() - t0
    tau.setflags(write=False)
    return AllocationResult._deferred(
        tau,
        _closed_form_part,
        [robot, kin, tau, fe, wd, None, p.load],
        method,
        Status.OPTIMAL,
        elapsed,
        None,
        route=p.route,
    )


def _closed_form_part(raw: list[Any], name: str) -> Any:
    """The parts of a closed form's result, built when first read (the audit once)."""
    from ..result import residuals

    robot, kin, tau, fe, wd, aud, load = raw
    if name in ("audit", "residuals"):
        if aud is None:
            aud = raw[5] = _audit(robot, kin, tau, wd, load=load)
        t_in = None if load is None else load.tau
        return aud if name == "audit" else residuals(kin, tau, fe, wd, aud, t_in=t_in)
    return {"s_r": None, "levels": (), "active": ()}[name]


# -- the QP's specialised routes ---------------------------------------------


def _box33_request(req: Request) -> bool:
    """The QP with a torque box alone on a planar 3 + 3 robot (one call or a batch)."""
    return (
        req.method == "qp"
        and req.options.box_only
        and req.weight is None
        and req.walks
        and req.arms == (3, 3)
    )


def _takes_box33(p: AllocationProblem) -> bool:
    return _box33_request(p.request)


def _box33(p: AllocationProblem) -> Outcome:
    req = p.request
    out = _step_33(
        req.robot.chain,  # type: ignore[attr-defined]
        p.q,
        p.kin,
        p.f_e,
        p.w_d,
        req.options.limits,
        p.tau_prev,
        p.route,
        p.load,
    )
    if isinstance(out, AllocationResult):
        return out
    why, p.kin = out
    return Declined(why, False)


def _loop_problem(p: AllocationProblem) -> bool:
    """The default-order strict loop-statics problem on the native backend."""
    req = p.request
    o = req.options
    return (
        req.method == "qp"
        and o.default_levels
        and o.statics == "loop"
        and isinstance(p.backend, NativeBackend)
        and not p.compiled_tried
    )


def _takes_planar_step(p: AllocationProblem) -> bool:
    return _loop_problem(p) and p.kin is None and _COMPILED and p.request.walks


def _planar_step_route(p: AllocationProblem) -> Outcome:
    req = p.request
    robot = req.robot
    n, d = robot.n_joints, robot.dim
    qv, fe, wd, checked = check.step_arrays(p.q, p.f_e, p.w_d, n, d)
    t_start = perf_counter()
    packed = req.cache.get("planar-step") if p.tau_prev is None else None
    if packed is None:  # the box, the loop's arguments and their packing (kept without a rate)
        bounds = torque_bounds(req.options.limits, n, p.tau_prev)
        args = cascade.loop_args(n, d, req.options.thrusters, req.weight, bounds)
        packed = (bounds, *_pack(robot.chain, args))  # type: ignore[attr-defined]
        if p.tau_prev is None:
            req.cache["planar-step"] = packed
    bounds, ipar, fpar = packed
    kin, solved = _step_packed(robot.chain, ipar, fpar, qv, fe, wd, QP, checked, p.t_in)  # type: ignore[attr-defined]
    p.kin = kin
    return _loop_result(p, kin, fe, wd, bounds, solved, t_start)


def _loop_compiled(p: AllocationProblem) -> Outcome:
    req = p.request
    robot = req.robot
    kin = p.kinematics()
    # The result's wrenches are what the audit finds: refuse where it is singular.
    require_auditable(robot, kin)
    fe, wd, checked = check.wrench_arrays(p.f_e, p.w_d, robot.dim)
    t_start = perf_counter()
    bounds = torque_bounds(req.options.limits, kin.n, p.tau_prev)
    args = cascade.loop_args(kin.n, robot.dim, req.options.thrusters, req.weight, bounds, kin)
    solved = cascade.loop_solve(kin, fe, wd, args, checked, p.t_in)
    return _loop_result(p, kin, fe, wd, bounds, solved, t_start)


def _loop_result(
    p: AllocationProblem,
    kin: Kinematics,
    fe: FloatArray,
    wd: FloatArray,
    bounds: tuple[FloatArray, FloatArray] | None,
    solved: tuple[FloatArray, FloatArray, bool, int] | None,
    t_start: float,
) -> Outcome:
    """The compiled loop solve's result, or why it gave up."""
    if solved is None:
        p.compiled_tried = True
        return Declined("the compiled loop solve could not prove an optimum", True)
    req = p.request
    x, tau, bound, level = solved  # clipped onto their boxes by the kernel
    u = None if req.options.thrusters is None else x[2 * fe.shape[0] :]
    needed = bound or not req.options.skip_unconstrained
    return cascade.qp_result(
        req.robot,
        kin,
        tau,
        u,
        fe,
        wd,
        req.options,
        req.weight,
        STATUSES[level],
        perf_counter() - t_start,
        p.backend.name if needed else None,
        p.route,
        box=bounds if needed else None,
        load=p.load,
    )


def _takes_unconstrained(p: AllocationProblem) -> bool:
    req = p.request
    return req.method == "qp" and req.options.default_levels and req.options.skip_unconstrained


def _unconstrained(p: AllocationProblem) -> Outcome:
    req = p.request
    robot, o = req.robot, req.options
    kin = p.kinematics()
    require_auditable(robot, kin)
    fe, wd = check.wrenches(p.f_e, p.w_d, robot.dim)
    t_start = perf_counter()
    bounds = torque_bounds(o.limits, kin.n, p.tau_prev)
    tau, u = cascade.unconstrained(kin, fe, wd, o.statics, o.thrusters, req.weight, p.t_in)
    if not cascade.within(tau, u, bounds, o.thrusters):
        return Declined("the limits bind", False)
    return cascade.qp_result(
        robot, kin, tau, u, fe, wd, o, req.weight, Status.OPTIMAL,
        perf_counter() - t_start, None, p.route, load=p.load,
    )  # fmt: skip


# -- the general cascade -----------------------------------------------------


def _built(p: AllocationProblem) -> tuple[Any, ...]:
    """``(kin, f_e, w_d, bounds, problem, layout)`` of the prioritised problem, built once."""
    if p.built is None:
        req = p.request
        robot = req.robot
        kin = p.kinematics()
        require_auditable(robot, kin)
        fe, wd = check.wrenches(p.f_e, p.w_d, robot.dim)
        bounds = torque_bounds(req.options.limits, kin.n, p.tau_prev)
        problem, layout = build_problem(
            kin, fe, wd, req.options, weight=req.weight, tau_prev=p.tau_prev, load=p.load
        )
        p.built = (kin, fe, wd, bounds, problem, layout)
    return p.built  # type: ignore[no-any-return]


def _solved_by(p: AllocationProblem, backend: Backend) -> Outcome:
    """The prioritised problem on ``backend``, or why it failed."""
    req = p.request
    kin, fe, wd, bounds, problem, layout = _built(p)
    t_start = perf_counter()
    try:
        sol = cascade.solve_with(backend, problem, layout, req.options, fe, wd)
        return cascade.solution_result(
            req.robot, kin, sol, problem, layout, fe, wd, req.options, req.weight, bounds,
            backend.name, perf_counter() - t_start, p.route, p.load,
        )  # fmt: skip
    except SolverError as exc:
        return Declined(str(exc), True, exc)


def _takes_strict(p: AllocationProblem) -> bool:
    return p.request.method == "qp" and p.request.options.priority == "strict"


def _takes_native_cascade(p: AllocationProblem) -> bool:
    return _takes_strict(p) and isinstance(p.backend, NativeBackend)


def _takes_backend_cascade(p: AllocationProblem) -> bool:
    return _takes_strict(p) and not isinstance(p.backend, NativeBackend)


def _takes_weighted(p: AllocationProblem) -> bool:
    return p.request.method == "qp" and p.request.options.priority == "weighted"


def _cascade(p: AllocationProblem) -> Outcome:
    return _solved_by(p, p.backend)


def _fallbacks(p: AllocationProblem) -> list[Backend]:
    """The backends ``fallback`` allows after the problem's own backend failed."""
    o = p.request.options
    fb = o.fallback
    if fb is None:
        return []
    if isinstance(fb, Backend):
        return [fb]
    if fb != "auto":
        return [get_backend(fb)]
    if o.backend is not None:  # a backend the user chose is not silently replaced
        return []
    have = available_backends()
    return [get_backend(n) for n in AUTO_FALLBACKS if n in have and n != p.backend.name]


def _takes_fallback(p: AllocationProblem) -> bool:
    return p.request.method == "qp" and p.request.options.fallback is not None


def _fallback(p: AllocationProblem) -> Outcome:
    chain = _fallbacks(p)
    if not chain:
        return Declined("no fallback allowed", False)
    kind = "cascade" if p.request.options.priority == "strict" else "weighted"
    failed, errors = p.route, []
    last: Exception | None = None
    for fb in chain:
        p.route = f"{fb.name}-{kind} (fallback from {failed})"
        out = _solved_by(p, fb)
        if isinstance(out, AllocationResult):
            return out
        errors.append(f"{fb.name}: {out.reason}")
        last = out.error
    built = p.built[4] if p.built is not None else None
    return Declined(
        "; ".join(f"the fallback {e}" for e in errors),
        True,
        SolverError(
            f"{failed}; " + "; ".join(f"the fallback {e}" for e in errors),
            problem=built,
            backend=chain[-1].name,
            raw=getattr(last, "raw", None),
        ),
    )


#: The routing table, in the order :func:`solve` tries it.
ROUTES: tuple[Route, ...] = (
    Route(
        "closed-form",
        lambda p: p.request.method != "qp",
        _closed_form,
        "none, paper, exact: a closed form on the kinematics",
    ),
    Route(
        "planar-3+3-box",
        _takes_box33,
        _box33,
        "qp, a torque box alone, 3 + 3 planar: two exact box least squares on floats",
    ),
    Route(
        "planar-step-compiled",
        _takes_planar_step,
        _planar_step_route,
        "qp, native, default levels, planar from q: walk and loop solve, one compiled call",
    ),
    Route(
        "loop-compiled",
        _loop_problem,
        _loop_compiled,
        "qp, native, default levels, any robot: the compiled loop solve",
    ),
    Route(
        "unconstrained",
        _takes_unconstrained,
        _unconstrained,
        "qp, default levels: the optimum without limits, where it is within them",
    ),
    Route(
        "native-cascade",
        _takes_native_cascade,
        _cascade,
        "qp, strict, native: the whole hierarchy in one compiled call",
    ),
    Route(
        "{backend}-cascade",
        _takes_backend_cascade,
        _cascade,
        "qp, strict, a QP backend: level by level",
    ),
    Route(
        "{backend}-weighted",
        _takes_weighted,
        _cascade,
        "qp, weighted: one QP",
    ),
    Route(
        "fallback",
        _takes_fallback,
        _fallback,
        "after a cascade failed: the backends fallback allows, in turn",
    ),
)


def solve(p: AllocationProblem) -> AllocationResult:
    """The answer of the first route of :data:`ROUTES` that takes ``p`` and answers.

    Raises
    ------
    SolverError
        Where every route that took the problem failed (the last failure's
        error, with the reasons of the fallbacks).
    InfeasibleError, InputError, SingularConfigurationError
        As the route raises them: contradictory hard constraints are not
        retried, bad input is not a solver's failure.
    """
    failed = ""  # the last route that gave up, and why
    error: Exception | None = None
    for route in ROUTES:
        if not route.takes(p):
            continue
        label = route.name.format(backend=p.backend.name) if "{" in route.name else route.name
        p.route = f"{label} (fallback from {failed})" if failed and label != "fallback" else label
        if label == "fallback":
            p.route = failed
        out = route.solve(p)
        if isinstance(out, AllocationResult):
            return out
        if out.failed:
            failed = f"{label}: {out.reason}"
            error = out.error or error
    if error is not None:
        raise error
    raise SolverError("no route of the table took the problem")  # pragma: no cover


class LoopStep(NamedTuple):
    """A compiled step a controller's loop calls every step, from ``q``: the planar step kernel.

    Attributes
    ----------
    route : str
        The route whose problem it solves (``planar-step-compiled`` or
        ``closed-form``).
    ipar, fpar : ndarray
        The kernel's packed chain and loop arguments
        (:func:`dualarm_alloc._fast.planar_step.pack`).
    method : int
        The kernel's method code (the QP, or a closed form's).
    """

    route: str
    ipar: Any
    fpar: Any
    method: int


def loop_step(req: Request) -> LoopStep | None:
    """The compiled step that answers ``req`` at every step of a loop from ``q``, or ``None``.

    A loop that computes the state, the allocation and the command in one
    compiled call (the simulation's planar plant,
    :func:`dualarm_alloc._fast.planar_sim.control_step`) asks here. It takes a
    planar robot walked by its chain, where numba is installed, and either a
    closed form or the problem of ``planar-step-compiled`` with a fixed box (no
    rate bound: its box moves every step). The 3 + 3 robot's box-only QP, which
    a single call sends to ``planar-3+3-box``, comes here too: the same optimum,
    by the loop solve. Where the kernel cannot prove its answer at a step, the
    loop hands that step to :func:`solve`.
    """
    robot, o = req.robot, req.options
    if not (_COMPILED and req.walks):
        return None
    from .._fast.planar_step import pack

    chain = robot.chain  # type: ignore[attr-defined]
    if req.inertia:  # a metric of each configuration: not one packing
        return None
    if req.method != "qp":
        ipar, fpar = pack(chain, None, req.weight)
        return LoopStep(
            "closed-form", ipar, fpar, CLOSED_FORMS[req.method] + (req.weight is not None)
        )
    fixed = o.limits is None or o.limits.rate is None
    if not (o.default_levels and o.statics == "loop" and isinstance(req.backend, NativeBackend)
            and fixed):  # fmt: skip
        return None
    n = robot.n_joints
    bounds = torque_bounds(o.limits, n)
    ipar, fpar = pack(chain, cascade.loop_args(n, robot.dim, o.thrusters, req.weight, bounds))
    return LoopStep("planar-step-compiled", ipar, fpar, QP)


class BatchRoute(NamedTuple):
    """One entry of the batch routing table: its name, its predicate on the request, why."""

    name: str
    takes: Callable[[Request], bool]
    why: str


#: The batch routing table (:func:`~dualarm_alloc.allocate_batch` computes what it names).
BATCH_ROUTES: tuple[BatchRoute, ...] = (
    BatchRoute(
        "batch-closed-form",
        lambda req: req.method != "qp" and req.weight is None and not req.inertia,
        "none, paper, exact: vectorised over the batch",
    ),
    BatchRoute(
        "batch-planar-3+3-box",
        _box33_request,
        "qp, a torque box alone, 3 + 3 planar: both box least squares for every row at once",
    ),
    BatchRoute("batch-rows", lambda req: True, "everything else: solve() row by row"),
)


def batch_route(req: Request) -> str:
    """The name of the first batch route of :data:`BATCH_ROUTES` that takes ``req``."""
    return next(r.name for r in BATCH_ROUTES if r.takes(req))
