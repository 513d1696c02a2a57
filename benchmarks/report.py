"""The benchmark's batch scaling rows and its Markdown report."""

from __future__ import annotations

import datetime as _dt
import math
import platform
from collections.abc import Callable, Sequence
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["batch_rows", "shifted_geometric_mean", "write_report"]

#: Shift of the shifted geometric mean [us] (qpbenchmark's convention, in our unit).
SGM_SHIFT_US = 10.0
#: The latency goals the benchmark report checks [us] (per configuration for the batch).
TARGETS = {
    "trajectory_median": 15.0,
    "binding_median": 35.0,
    "p99": 60.0,
    "step_median": 35.0,
    "thrusters_step": 30.0,
    "robot45_step": 40.0,
    "uvms_step": 60.0,
    "exact_median": 10.0,
    "paper_median": 15.0,
    "batch_closed_form": 1.0,
    "batch_qp": 10.0,
}
BINDING = ("bind_compensation", "bind_task")


def shifted_geometric_mean(values: Sequence[float], shift: float = SGM_SHIFT_US) -> float:
    """``exp(mean(log(v + shift))) - shift``."""
    v = np.asarray(values, dtype=float)
    return float(np.exp(np.mean(np.log(v + shift))) - shift)


def batch_rows(quick: bool, log: Callable[[str], None]) -> list[dict[str, Any]]:
    """Time ``allocate_batch`` on the paper trajectory repeated to 10, 1e3 (and 1e5) rows."""
    from dualarm_alloc.batch import allocate_batch
    from dualarm_alloc.limits import Limits
    from dualarm_alloc.scenario.run import ScenarioConfig, run_scenario

    traj = run_scenario(ScenarioConfig(steps=101))
    sizes = (10, 1000) if quick else (10, 1000, 100_000)
    rows = []
    for size in sizes:
        reps = -(-size // len(traj.t))
        Q = np.tile(traj.q, (reps, 1))[:size]
        F = np.tile(traj.f_e, (reps, 1))[:size]
        D = np.tile(traj.w_d, (reps, 1))[:size]
        for method in ("exact", "paper", "qp"):
            lim = Limits(traj.config.tau_max) if method == "qp" else None
            allocate_batch(traj.robot, Q[:10], F[:10], D[:10], method=method, limits=lim)
            best = math.inf
            for _ in range(3):  # the best of three: the first run at 1e5 also pays page faults
                res = allocate_batch(traj.robot, Q, F, D, method=method, limits=lim)
                best = min(best, res.per_config_us)
            rows.append(
                {
                    "scenario": "batch",
                    "case": size,
                    "method": f"batch_{method}",
                    "backend": "default",
                    "statics": "loop",
                    "settings": "default",
                    "runtime_us": best,
                    "p99_us": math.nan,
                    "setup_us": math.nan,
                    "found": True,
                    "success": bool(np.all(np.isfinite(res.tau))),
                }
            )
        log(f"batch {size}: done")
    return rows


def sim_rows(quick: bool, log: Callable[[str], None]) -> list[dict[str, Any]]:
    """The simulation's real-time factor at 1 kHz: the planar robot and, with Pinocchio, the UVMS.

    ``runtime_us`` is the wall-clock time per control step; ``realtime_factor`` its ratio to
    the step. Empty without MuJoCo.
    """
    try:
        from dualarm_alloc.sim import simulate
        from dualarm_alloc.sim.model import mujoco_module

        mujoco_module()
    except ImportError:  # pragma: no cover - the benchmark environment installs it
        return []
    from dualarm_alloc.limits import Limits

    duration = 1.0 if quick else 5.0
    cases: list[tuple[str, Any, str, dict[str, Any]]] = [
        ("sim_planar", None, "exact", {}),
        ("sim_planar", None, "qp", {"limits": Limits(40.0)}),
    ]
    try:
        from dualarm_alloc.spatial import SpatialDualArm

        uvms = SpatialDualArm.uvms()
        cases += [
            ("sim_uvms", uvms, "exact", {}),
            ("sim_uvms", uvms, "qp", {"limits": Limits.from_urdf(uvms)}),
        ]
    except ImportError:  # pragma: no cover
        pass
    rows = []
    for name, robot, method, opts in cases:
        best = 0.0
        for _ in range(2):  # the better of two: the machine is shared
            res = simulate(robot, method=method, duration=duration, **opts)
            best = max(best, res.realtime_factor)
        rows.append(
            {
                "scenario": "sim",
                "case": round(duration * 1000),
                "method": f"{name}_{method}",
                "backend": "default",
                "statics": "loop",
                "settings": "dt 1 ms",
                "runtime_us": 1e3 / best,
                "p99_us": math.nan,
                "setup_us": math.nan,
                "found": True,
                "success": True,
            }
        )
        log(f"{name} {method}: {best:.1f}x real time")
    return rows


def campaign_rows(quick: bool, log: Callable[[str], None]) -> list[dict[str, Any]]:
    """Campaign throughput: one static grid in this process and on a LocalCluster of 1 and 2.

    ``runtime_us`` is the wall-clock time per point, the cluster's start included (a user
    pays it); ``case`` the number of points. Empty without Dask and pyarrow.
    """
    import tempfile
    from pathlib import Path

    try:
        import distributed  # noqa: F401
        import pyarrow  # noqa: F401
    except ImportError:  # pragma: no cover - the benchmark environment installs them
        return []
    from dualarm_alloc.campaign import Grid, run_campaign

    grid = Grid.product(
        "scenario",
        {"method": "qp", "steps": 51 if quick else 201, "current_speed": 0.6},
        vehicle_dx=[-0.3, -0.2, -0.1, 0.0] if quick else [-0.3, -0.25, -0.2, -0.15, -0.1, 0.0],
        vehicle_dy=[-0.3, -0.2] if quick else [-0.3, -0.25, -0.2, -0.1],
        seed=list(range(6 if quick else 40)),
    )
    rows = []
    for engine, workers in (("serial", None), ("local", 1), ("local", 2)):
        with tempfile.TemporaryDirectory() as tmp:
            res = run_campaign(grid, Path(tmp), engine=engine, workers=workers)
        name = "campaign_serial" if workers is None else f"campaign_local_{workers}w"
        rows.append(
            {
                "scenario": "campaign",
                "case": len(grid),
                "method": name,
                "backend": engine,
                "statics": "loop",
                "settings": f"chunk {grid.chunk}, {grid.points[0]['steps']} steps a point",
                "runtime_us": 1e6 * res.elapsed / len(grid),
                "p99_us": math.nan,
                "setup_us": 1e6 * res.startup,
                "found": True,
                "success": res.not_ok == 0,
            }
        )
        log(f"{name}: {len(grid) / res.elapsed:.1f} points/s")
    return rows


def _versions() -> str:
    names = (
        "numpy",
        "scipy",
        "daqp",
        "osqp",
        "qpsolvers",
        "cvxpy",
        "clarabel",
        "distributed",
        "pyarrow",
    )
    out = []
    for n in names:
        try:
            out.append(f"{n} {metadata.version(n)}")
        except metadata.PackageNotFoundError:
            out.append(f"{n} (not installed)")
    return ", ".join(out)


def _cpu() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def _label(r: dict[str, Any]) -> str:
    return f"{r['method']} / {r['backend']} / {r['statics']}"


def write_report(
    rows: Sequence[dict[str, Any]],
    pooled: dict[tuple[str, str, str, str], list[float]],
    path: Path,
    quick: bool,
    long: dict[str, Any] | None = None,
) -> None:
    """Generate ``report.md`` from the rows (and the pooled per-call timings)."""
    from benchmarks.runner import PROFILE

    lines = [
        "# Benchmark report",
        "",
        f"Generated {_dt.datetime.now().strftime('%Y-%m-%d %H:%M')} by `python -m benchmarks"
        f"{' --quick' if quick else ''}`. CPU: {_cpu()}, {__import__('os').cpu_count()} cores. "
        f"Python {platform.python_version()}; {_versions()}.",
        "",
        f"Success = the method reports success AND every level residual is within "
        f"{PROFILE['level_rtol']:g} x max(1, reference) of the cvxpy + Clarabel cascade of the "
        f"same statics model AND no bound is exceeded by more than {PROFILE['bound_tol']:g} "
        "N·m. Latency: median and p99 of single calls (perf_counter_ns, after warm-up, "
        "prepared kinematics); SGM = shifted geometric mean (shift "
        f"{SGM_SHIFT_US:g} us) of per-case medians, failures counted at 10x the slowest, "
        "normalised to the best method of the set.",
        "",
    ]
    scen = [
        s
        for s in dict.fromkeys(r["scenario"] for r in rows)
        if s not in ("batch", "sim", "campaign")
    ]
    medians: dict[tuple[str, str], float] = {}
    success: dict[tuple[str, str], float] = {}
    for s in scen:
        sub = [r for r in rows if r["scenario"] == s]
        labels = list(dict.fromkeys(_label(r) for r in sub))
        worst = max(r["runtime_us"] for r in sub if np.isfinite(r["runtime_us"]))
        sgm = {}
        for lab in labels:
            rr = [r for r in sub if _label(r) == lab]
            vals = [r["runtime_us"] if r["success"] else 10 * worst for r in rr]
            sgm[lab] = shifted_geometric_mean(vals)
        best = min(sgm.values())
        lines += [
            f"## {s} ({len({r['case'] for r in sub})} cases)",
            "",
            "| method / backend / statics | success | median [us] | p99 [us] | "
            "setup [us] | SGM (x best) | max bound excess [N·m] |",
            "|---|---|---|---|---|---|---|",
        ]
        for lab in sorted(labels, key=lambda x: sgm[x]):
            rr = [r for r in sub if _label(r) == lab]
            key = (s, rr[0]["method"], rr[0]["backend"], rr[0]["statics"])
            times = [t for t in pooled.get(key, []) if np.isfinite(t)]
            med = float(np.median(times)) if times else math.nan
            p99 = float(np.percentile(times, 99)) if times else math.nan
            rate = float(np.mean([r["success"] for r in rr]))
            medians[(s, lab)], success[(s, lab)] = med, rate
            bnd = np.nanmax([r["bound_violation"] for r in rr])
            lines.append(
                f"| {lab} | {100 * rate:.0f} % | {med:.1f} | {p99:.1f} | "
                f"{np.median([r['setup_us'] for r in rr]):.0f} | "
                f"{sgm[lab] / best:.2f} | {bnd:.2e} |"
            )
        lines.append("")
    brows = [r for r in rows if r["scenario"] == "batch"]
    srows = [r for r in rows if r["scenario"] == "sim"]
    lines += _goals(medians, success, pooled, brows, srows)
    if srows:
        lines += [
            "## The allocator in the loop (MuJoCo, 1 kHz)",
            "",
            "| run | wall clock per control step [us] | real-time factor |",
            "|---|---|---|",
        ]
        for r in srows:
            lines.append(
                f"| {r['method']} ({r['case']} steps) | {r['runtime_us']:.0f} | "
                f"{1e3 / r['runtime_us']:.1f}x |"
            )
        lines += [
            "",
            "Each run: `dualarm_alloc.sim.simulate` with the current on (kinematics, the "
            "allocator, the drag, the PD, MuJoCo's step, and the recording every 10 steps); "
            "the better of two runs.",
            "",
        ]
    crows = [r for r in rows if r["scenario"] == "campaign"]
    if crows:
        lines += [
            "## Campaigns (`dualarm-alloc sweep`)",
            "",
            "| engine | points | wall clock [s] | of it the engine's start [s] | points per "
            "second, start included | points per second, engine up | against serial |",
            "|---|---|---|---|---|---|---|",
        ]
        serial_rate = None
        for r in crows:
            wall, start = r["runtime_us"] * r["case"] / 1e6, r["setup_us"] / 1e6
            rate = r["case"] / (wall - start)
            serial_rate = serial_rate or rate
            lines.append(
                f"| {r['method']} | {r['case']} | {wall:.1f} | {start:.1f} | "
                f"{1e6 / r['runtime_us']:.1f} | {rate:.1f} | {rate / serial_rate:.2f}x |"
            )
        lines += [
            "",
            f"A static capability grid (QP, {crows[0]['settings']}: positions x seeds), "
            "written to Parquet. The engine's start: the LocalCluster up and one tiny point run "
            "on every worker (the library, its compiled kernels); 'against serial' compares the "
            "rates with the engine up. The serial run's BLAS may use both cores; Dask's workers "
            "run with OMP / OpenBLAS threads at 1.",
            "",
        ]
    if brows:
        lines += [
            "## Batch API (`allocate_batch`), per configuration",
            "",
            "| method | "
            + " | ".join(str(sz) for sz in sorted({r["case"] for r in brows}))
            + " |",
            "|---|" + "---|" * len({r["case"] for r in brows}),
        ]
        for m in dict.fromkeys(r["method"] for r in brows):
            vals = [f"{r['runtime_us']:.2f} us" for r in brows if r["method"] == m]
            lines.append(f"| {m} | " + " | ".join(vals) + " |")
        lines += [
            "",
            f"Targets: closed forms <= {TARGETS['batch_closed_form']:g} us, QP <= "
            f"{TARGETS['batch_qp']:g} us per configuration at the largest size (Goals above).",
            "",
        ]
    if long:
        lines += [
            "## Long run",
            "",
            f"{long['steps']} allocations through the default QP (paper trajectory replayed, "
            f"limits binding) in {long['elapsed_s']:.1f} s ({long['per_step_us']:.1f} us a step "
            "under tracemalloc). Traced heap at each tenth [B]: "
            + ", ".join(str(m) for _, m in long["checkpoints"])
            + f". Growth over the second half: {long['memory_growth_B']} B; peak "
            f"{long['memory_peak_B']} B. Torques of the first pass identical, bit for bit, to "
            f"a fresh process: {long['same_as_fresh_process']}.",
            "",
        ]
    path.write_text("\n".join(lines) + "\n")


def _pct(values: Sequence[float], q: float) -> float | None:
    """The ``q``-th percentile of ``values``, ``None`` when there are none."""
    return float(np.percentile(values, q)) if len(values) else None


def _goals(
    medians: dict[tuple[str, str], float],
    success: dict[tuple[str, str], float],
    pooled: dict[tuple[str, str, str, str], list[float]],
    batch: Sequence[dict[str, Any]] = (),
    sim: Sequence[dict[str, Any]] = (),
) -> list[str]:
    out = ["## Goals", "", "| goal | target | measured | verdict |", "|---|---|---|---|"]
    d = "qp / default / loop"

    def verdict(ok: bool, by: float) -> str:
        return "met" if ok else f"missed (x{by:.2f})"

    def pooled_of(sets: Sequence[str], method: str = "qp") -> list[float]:
        vals: list[float] = []
        for s in sets:
            vals += [t for t in pooled.get((s, method, "default", "loop"), []) if np.isfinite(t)]
        return vals

    def row(goal: str, key: str, value: float) -> str:
        target = TARGETS[key]
        return (
            f"| {goal} | <= {target:g} us | {value:.1f} us | "
            f"{verdict(value <= target, value / target)} |"
        )

    for api, one, step_m in (
        ("`allocate()`", "qp", "qp_step"),
        ("`Allocator`", "qp_allocator", "qp_step_allocator"),
    ):
        traj = medians.get(("paper_trajectory", f"{one} / default / loop"))
        bind, step = pooled_of(BINDING, one), pooled_of(BINDING, step_m)
        goals = (
            ("one allocation, paper trajectory, median", "trajectory_median", traj),
            ("one allocation, limits binding, median", "binding_median", _pct(bind, 50)),
            ("one allocation, limits binding, p99", "p99", _pct(bind, 99)),
            ("complete step from q, limits binding, median", "step_median", _pct(step, 50)),
        )
        out += [row(f"{api}: {g}", k, v) for g, k, v in goals if v is not None]
    others = (
        ("thrusters set: complete step from q, median", "thrusters_step", "thrusters", "qp_step"),
        (
            "4 + 5 robot, limits binding: step from q, median",
            "robot45_step",
            "robot_45",
            "qp_step",
        ),
        (
            "UVMS (6 + 6 joints, 6-D), limits binding: step from q, median",
            "uvms_step",
            "uvms",
            "qp_step",
        ),
    )
    for goal, key, set_name, method in others:
        v = _pct(pooled_of((set_name,), method), 50)
        if v is not None:
            out.append(row(goal, key, v))
    for method, statics, key in (
        ("exact", "loop", "exact_median"),
        ("paper", "paper", "paper_median"),
    ):
        v = medians.get(("paper_trajectory", f"{method} / - / {statics}"))
        if v is not None:
            out.append(
                row(f"`{method}` from prepared kinematics, paper trajectory, median", key, v)
            )
    if batch:
        size = max(r["case"] for r in batch)
        for b in batch:
            if b["case"] == size:
                m = b["method"].removeprefix("batch_")
                key = "batch_qp" if m == "qp" else "batch_closed_form"
                out.append(
                    row(
                        f"`allocate_batch` {m}, {size} configurations, per configuration",
                        key,
                        float(b["runtime_us"]),
                    )
                )
    comparisons = (
        ("default QP", d, "cvxpy_cascade / cvxpy / loop", 100.0),
        ("default QP", d, "daqp_raw_cascade / daqp / loop", 1.0),
        (
            "complete step from q",
            "qp_step / default / loop",
            "daqp_raw_cascade / daqp / loop",
            1.0,
        ),
        ("thrusters set: default QP", d, "daqp_raw_cascade / daqp / loop", 2.0),
        (
            "UVMS: complete step from q",
            "qp_step / default / loop",
            "pinocchio_daqp / daqp / loop",
            3.0,
        ),
    )
    for label, ours, peer, factor in comparisons:
        ratios = []
        where_sets = {"thrusters": ("thrusters",), "UVMS": ("uvms",)}
        for s in where_sets.get(label.split(" ")[0].rstrip(":"), BINDING):
            mine, theirs = medians.get((s, ours)), medians.get((s, peer))
            if mine and theirs and success.get((s, ours), 0) >= success.get((s, peer), 0):
                ratios.append(theirs / mine)
        if ratios:
            r = min(ratios)
            name = peer.split(" / ")[0]
            where = (
                "thrusters set"
                if label.startswith("thrusters")
                else "UVMS set"
                if label.startswith("UVMS")
                else "limits binding, worst set"
            )
            out.append(
                f"| {label} vs {name} ({where}, equal or better success) | "
                f">= {factor:g}x faster | {r:.1f}x | {verdict(r >= factor, factor / r)} |"
            )
    for srow in sim:
        factor = 1e3 / srow["runtime_us"]
        if srow["method"] == "sim_planar_qp":
            out.append(
                f"| simulation, planar robot, default QP at 1 kHz | >= 10x real time | "
                f"{factor:.1f}x | {verdict(factor >= 10.0, 10.0 / factor)} |"
            )
        elif srow["method"] == "sim_uvms_qp":
            out.append(f"| simulation, UVMS, default QP at 1 kHz | recorded | {factor:.1f}x | - |")
    out.append("")
    return out
