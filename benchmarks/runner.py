"""The benchmark runner: every method on every set, timed and audited, in long format.

Latency is measured with ``perf_counter_ns`` around single calls after a
warm-up; the setup cost is the first (cold) call, problem preparation
included. Success means the method says so AND its residuals are within the
tolerance profile of the reference (the cvxpy + Clarabel cascade of the same
statics model).
"""

from __future__ import annotations

import csv
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks.measure import PROFILE, time_call
from benchmarks.peers import MOTION_ONLY, PEERS, SPATIAL_ONLY, STATIC_ONLY, Outcome
from benchmarks.sets import Case, build_sets
from dualarm_alloc._validate import FloatArray
from dualarm_alloc.allocate import allocate
from dualarm_alloc.allocator import Allocator
from dualarm_alloc.allocators.backends import available_backends
from dualarm_alloc.statics import audit

__all__ = ["COLUMNS", "Method", "run_benchmark"]

COLUMNS = (
    "scenario",
    "case",
    "method",
    "backend",
    "statics",
    "settings",
    "runtime_us",
    "p99_us",
    "setup_us",
    "found",
    "success",
    "task_residual",
    "comp_residual",
    "effort_residual",
    "ref_task",
    "ref_comp",
    "ref_effort",
    "bound_violation",
    "task_error_audit",
    "platform_residual",
    "mj_step_us",
    "loop_cost",
)


@dataclass(frozen=True)
class Method:
    """One benchmarked method: how to prepare it for a case, and what it solves."""

    name: str
    backend: str
    statics: str
    prepare: Callable[[Case], Callable[[], Outcome]]
    closed_form: bool = False


def _qp_options(case: Case, statics: str = "loop", backend: str | None = None) -> dict[str, Any]:
    """The case's QP options, only those that differ from the defaults (as a user writes them)."""
    opts: dict[str, Any] = {"limits": case.limits}
    if statics != "loop":
        opts["statics"] = statics
    if backend is not None:
        opts["backend"] = backend
    if case.thrusters is not None:
        opts["thrusters"] = case.thrusters
    return opts


def _motion(case: Case) -> dict[str, Any]:
    """The case's motion as ``allocate``'s keywords (none at rest)."""
    if case.motion is None:
        return {}
    qd, qdd, water = case.motion
    return {"qd": qd, "qdd": qdd, "water": water}


def _ours(
    method: str, statics: str = "loop", backend: str | None = None
) -> Callable[[Case], Callable[[], Outcome]]:
    def prepare(case: Case) -> Callable[[], Outcome]:
        robot, kin, f_e, w_d = case.robot, case.kin, case.f_e, case.w_d
        mo = _motion(case)
        if method != "qp":

            def run() -> Outcome:
                r = allocate(robot, kin, f_e, w_d, method=method, **mo)
                return r.tau, None, True

            return run
        opts = _qp_options(case, statics, backend)

        def run_qp() -> Outcome:
            r = allocate(robot, kin, f_e, w_d, method="qp", **opts, **mo)
            return r.tau, r.u, True

        return run_qp

    return prepare


def _step(case: Case) -> Callable[[], Outcome]:
    """A complete control step from q: ``allocate(robot, q, ...)``, kinematics included.

    A robot in motion: from ``(q, qd, qdd)``, its inertial load included.
    """
    robot, q, f_e, w_d = case.robot, np.array(case.kin.q), case.f_e, case.w_d
    opts = {**_qp_options(case), **_motion(case)}

    def run() -> Outcome:
        r = allocate(robot, q, f_e, w_d, method="qp", **opts)
        return r.tau, r.u, True

    return run


def _static_step(case: Case) -> Callable[[], Outcome]:
    """A moving case's static step from q alone: what the dynamic step is compared with."""
    return _step(replace(case, motion=None, load=None))


def _closed_step(method: str) -> Callable[[Case], Callable[[], Outcome]]:
    """A closed form's complete step from q: ``allocate(robot, q, ..., method)``."""

    def prepare(case: Case) -> Callable[[], Outcome]:
        robot, q, f_e, w_d = case.robot, np.array(case.kin.q), case.f_e, case.w_d

        mo = _motion(case)

        def run() -> Outcome:
            r = allocate(robot, q, f_e, w_d, method=method, **mo)
            return r.tau, None, True

        return run

    return prepare


def _prepared(from_q: bool) -> Callable[[Case], Callable[[], Outcome]]:
    """The default QP through an :class:`~dualarm_alloc.Allocator` made once per case."""

    def prepare(case: Case) -> Callable[[], Outcome]:
        step = Allocator(case.robot, **_qp_options(case))
        f_e, w_d = case.f_e, case.w_d
        x: Any = np.array(case.kin.q) if from_q else case.kin
        mo = _motion(case)

        def run() -> Outcome:
            r = step(x, f_e, w_d, **mo)
            return r.tau, r.u, True

        return run

    return prepare


def methods() -> list[Method]:
    """Every method this machine can run."""
    have = set(available_backends())
    out = [
        Method("paper", "-", "paper", _ours("paper"), True),
        Method("exact", "-", "loop", _ours("exact"), True),
        Method("qp", "default", "loop", _ours("qp")),
        Method("qp_step", "default", "loop", _step),
        Method("paper_step", "-", "paper", _closed_step("paper"), True),
        Method("exact_step", "-", "loop", _closed_step("exact"), True),
        Method("qp_allocator", "default", "loop", _prepared(from_q=False)),
        Method("qp_step_allocator", "default", "loop", _prepared(from_q=True)),
        Method("qp_step_static", "default", "loop", _static_step),
    ]
    for b in sorted(have):
        out.append(Method("qp", b, "loop", _ours("qp", "loop", b)))
    for b in ["default", *sorted(have)]:
        out.append(Method("qp", b, "paper", _ours("qp", "paper", None if b == "default" else b)))
    import importlib.util

    spatial = importlib.util.find_spec("pinocchio") is not None
    for name, (dep, prep) in PEERS.items():
        if dep in have and (spatial or name not in SPATIAL_ONLY):
            out.append(Method(name, dep, "loop", prep))
    return out


def _norm(v: FloatArray) -> float:
    return float(np.linalg.norm(v))


def _metrics(case: Case, statics: str, tau: FloatArray, u: FloatArray | None) -> dict[str, float]:
    kin = case.kin
    if not np.all(np.isfinite(tau)):
        return {k: math.nan for k in ("task", "comp", "effort", "bound", "task_err", "platform")}
    a = audit(case.robot, kin, tau, case.w_d, load=case.load)
    d = case.robot.dim
    thrust = np.zeros(d) if u is None or case.thrusters is None else case.thrusters.matrix(kin) @ u
    s_r = a.s - thrust
    lo, hi = case.limits.bounds(kin.n)
    bound = float(max(np.max(tau - hi), np.max(lo - tau), 0.0))
    if u is not None and case.thrusters is not None:
        bound = max(
            bound, float(np.max(u - case.thrusters.u_max)), float(np.max(case.thrusters.u_min - u))
        )
    effort = float(tau @ tau)
    if u is not None and case.thrusters is not None:
        effort += float(u @ case.thrusters.cost @ u)
    if statics == "paper":
        task = _norm(np.linalg.pinv(kin.J_e.T) @ tau - case.f_e)
        comp = _norm(kin.Gamma.T @ tau + kin.J_b.T @ case.w_d)
    else:
        task, comp = _norm(a.w_e - case.f_e), _norm(s_r)
    return {
        "task": task,
        "comp": comp,
        "effort": math.sqrt(max(effort, 0.0)),
        "bound": bound,
        "task_err": _norm(a.w_e - case.f_e),
        "platform": _norm(s_r),
    }


def _paper_reference(case: Case) -> dict[str, float] | None:
    import cvxpy as cp

    from benchmarks.peers import CLARABEL

    kin = case.kin
    tau = cp.Variable(kin.n)
    lo, hi = case.limits.bounds(kin.n)
    cons = [tau >= lo, tau <= hi]
    P = np.linalg.pinv(kin.J_e.T)
    for A, t in ((P, case.f_e), (kin.Gamma.T, -(kin.J_b.T @ case.w_d)), (np.eye(kin.n), None)):
        target = np.zeros(A.shape[0]) if t is None else t
        cp.Problem(cp.Minimize(cp.sum_squares(A @ tau - target)), cons).solve(
            solver=cp.CLARABEL, **CLARABEL
        )
        if tau.value is None:
            return None
        cons = [*cons, A @ tau == A @ tau.value]
    return _metrics(case, "paper", np.asarray(tau.value), None)


def run_benchmark(
    quick: bool = False,
    out: Path | None = None,
    seed: int = 0,
    log: Callable[[str], None] = print,
    sets: Sequence[str] | None = None,
) -> list[dict[str, Any]]:
    """Run every set and method; write ``latest.csv`` and ``report.md`` into ``out``.

    ``sets`` names the scenario sets to time (a focused run: without the batch,
    simulation, campaign and long-run sections); ``None`` runs everything.
    """
    from benchmarks.measure import batch_rows, campaign_rows, sim_rows
    from benchmarks.report import write_report

    focused = sets is not None
    every = build_sets(quick=quick, seed=seed)
    chosen = every if sets is None else {k: every[k] for k in sets if k in every}
    meths = methods()
    warm, repeats, slow_repeats = (2, 5, 2) if quick else (5, 30, 3)
    rows: list[dict[str, Any]] = []
    pooled: dict[tuple[str, str, str, str], list[float]] = {}
    have_cvxpy = "cvxpy" in available_backends()
    for scenario, cases in chosen.items():
        log(f"{scenario}: {len(cases)} cases x {len(meths)} methods")
        for case in cases:
            ref: dict[str, dict[str, float] | None] = {"loop": None, "paper": None}
            if have_cvxpy:
                try:
                    tau_r, u_r, ok_r = PEERS["cvxpy_cascade"][1](case)()
                    ref["loop"] = _metrics(case, "loop", tau_r, u_r) if ok_r else None
                    if case.thrusters is None:
                        ref["paper"] = _paper_reference(case)
                except Exception as exc:  # the reference failing is logged, not fatal
                    log(f"  reference: {type(exc).__name__}: {exc}")
                if ref["loop"] is None or (case.thrusters is None and ref["paper"] is None):
                    log(f"  {scenario}[{case.index}]: the reference cascade failed")
            static_ref = None
            if case.motion is not None and have_cvxpy:  # the static step's own reference
                rest = replace(case, motion=None, load=None)
                tau_s, u_s, ok_s = PEERS["cvxpy_cascade"][1](rest)()
                static_ref = _metrics(rest, "loop", tau_s, u_s) if ok_s else None
            for m in meths:
                if case.thrusters is not None and (m.closed_form or m.statics == "paper"):
                    continue
                if m.name in SPATIAL_ONLY and case.robot.dim != 6:
                    continue
                moving = case.motion is not None
                if m.name in (*MOTION_ONLY, "qp_step_static") and not moving:
                    continue  # the dynamic peer and the static step run on moving cases alone
                if moving and (m.statics == "paper" or m.name in STATIC_ONLY):
                    continue  # the paper statics and the static-only peer read no motion
                t0 = time.perf_counter_ns()
                try:
                    fn = m.prepare(case)
                    slow = m.backend == "cvxpy" or m.name.startswith("cvxpy")
                    first = time.perf_counter_ns()
                    times, (tau, u, found) = time_call(
                        fn, warm if not slow else 1, slow_repeats if slow else repeats
                    )
                    setup = (first - t0) / 1e3 + times[0]
                except Exception as exc:  # a failing method is a result, not a crash
                    log(f"  {m.name}/{m.backend}/{m.statics} failed: {type(exc).__name__}: {exc}")
                    tau, u, found, times, setup = np.full(6, np.nan), None, False, [math.nan], 0.0
                static_step = m.name == "qp_step_static"
                met = _metrics(replace(case, motion=None, load=None) if static_step else case,
                               m.statics, tau, u)  # fmt: skip
                r = static_ref if static_step else ref[m.statics]
                ok = (
                    bool(found)
                    and r is not None
                    and all(
                        abs(met[k] - r[k]) <= PROFILE["level_rtol"] * max(1.0, r[k])
                        for k in ("task", "comp", "effort")
                    )
                    and met["bound"] <= PROFILE["bound_tol"]
                )
                key = (scenario, m.name, m.backend, m.statics)
                pooled.setdefault(key, []).extend(times)
                rows.append(
                    {
                        "scenario": scenario,
                        "case": case.index,
                        "method": m.name,
                        "backend": m.backend,
                        "statics": m.statics,
                        "settings": PROFILE["name"],
                        "runtime_us": float(np.median(times)),
                        "p99_us": float(np.percentile(times, 99)),
                        "setup_us": setup,
                        "found": bool(found),
                        "success": ok,
                        "task_residual": met["task"],
                        "comp_residual": met["comp"],
                        "effort_residual": met["effort"],
                        "ref_task": r["task"] if r else math.nan,
                        "ref_comp": r["comp"] if r else math.nan,
                        "ref_effort": r["effort"] if r else math.nan,
                        "bound_violation": met["bound"],
                        "task_error_audit": met["task_err"],
                        "platform_residual": met["platform"],
                    }
                )
    lr: dict[str, Any] | None = None
    if not focused:
        rows += batch_rows(quick, log)
        rows += sim_rows(quick, log)
        rows += campaign_rows(quick, log)
        from benchmarks.longrun import long_run

        lr = long_run(steps=2000 if quick else 100_000, traj_steps=41 if quick else 201)
        log(
            f"long run: {lr['steps']} steps, heap growth {lr['memory_growth_B']} B, "
            f"same as a fresh process: {lr['same_as_fresh_process']}"
        )
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        with (out / "latest.csv").open("w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=list(COLUMNS))
            w.writeheader()
            w.writerows(rows)
        import json

        if lr is not None:
            (out / "long_run.json").write_text(json.dumps(lr, indent=1))
        write_report(rows, pooled, out / "report.md", quick, long=lr)
    return rows
