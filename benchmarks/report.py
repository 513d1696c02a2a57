"""The benchmark's Markdown report, generated from the rows the runner measured."""

from __future__ import annotations

import datetime as _dt
import math
import platform
from collections.abc import Sequence
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["shifted_geometric_mean", "write_report"]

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
#: The simulation rows of the Goals table (``method`` of benchmarks.measure.sim_rows).
SIM_CASES = {
    "sim_planar_exact": "planar robot, `exact`",
    "sim_planar_qp": "planar robot, default QP",
    "sim_planar_qp_binding": "planar robot, QP with limits binding half the steps",
    "sim_uvms_exact": "UVMS, `exact`",
    "sim_uvms_qp": "UVMS, default QP with the URDF's limits",
}
#: The simulation rows with a goal (issue 23): the rest are recorded.
SIM_GOALS = ("sim_planar_exact", "sim_planar_qp")


def shifted_geometric_mean(values: Sequence[float], shift: float = SGM_SHIFT_US) -> float:
    """``exp(mean(log(v + shift))) - shift``."""
    v = np.asarray(values, dtype=float)
    return float(np.exp(np.mean(np.log(v + shift))) - shift)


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
    from benchmarks.measure import PROFILE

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
            "| run | wall clock per control step [us] | MuJoCo's mj_step in it [us] | "
            "loop / mj_step | real-time factor | routes (steps) |",
            "|---|---|---|---|---|---|",
        ]
        for r in srows:
            routes = str(r["settings"]).removeprefix("dt 1 ms; ")
            lines.append(
                f"| {r['method']} ({r['case']} steps) | {r['runtime_us']:.0f} | "
                f"{r.get('mj_step_us', math.nan):.0f} | {r.get('loop_cost', math.nan):.2f}x | "
                f"{1e3 / r['runtime_us']:.1f}x | {routes} |"
            )
        lines += [
            "",
            "Each run: `dualarm_alloc.sim.simulate` with the current on (the state, the drag, "
            "the allocator, the command, MuJoCo's step, the recording every 10 steps and the "
            "audit of the recorded torques after the run); the better of two runs. "
            "`mj_step` is timed in the same run, on the same model and states "
            "(`SimResult.loop_cost`).",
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
            "thrusters set: complete step from q",
            "qp_step / default / loop",
            "daqp_raw_cascade / daqp / loop",
            3.0,
        ),
        (
            "UVMS: complete step from q",
            "qp_step / default / loop",
            "pinocchio_daqp / daqp / loop",
            5.0,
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
    # The robot in motion (issue 24): the dynamic step against the static step of the same
    # configurations, and against Pinocchio's RNEA + DAQP written by hand.
    dyn = medians.get(("uvms_motion", "qp_step / default / loop"))
    sta = medians.get(("uvms_motion", "qp_step_static / default / loop"))
    peer_t = medians.get(("uvms_motion", "pinocchio_rnea_daqp / daqp / loop"))
    if dyn and sta:
        r = float(dyn / sta)
        out.append(
            "| UVMS in motion: the dynamic QP step from (q, qd, qdd) vs the static step from q "
            f"(same states) | costs <= 2x | {r:.2f}x | {verdict(r <= 2.0, r / 2.0)} |"
        )
    if dyn and peer_t:
        ok = success.get(("uvms_motion", "qp_step / default / loop"), 0) >= success.get(
            ("uvms_motion", "pinocchio_rnea_daqp / daqp / loop"), 0
        )
        r = float(peer_t / dyn)
        out.append(
            "| UVMS in motion: the dynamic QP step vs Pinocchio RNEA + DAQP "
            f"({'equal or better' if ok else 'WORSE'} success) | >= 3x faster | {r:.1f}x | "
            f"{verdict(r >= 3.0 and ok, 3.0 / r)} |"
        )
    # Closed forms from q against the default QP from q, where the limits bind.
    for method in ("exact", "paper"):
        statics = "paper" if method == "paper" else "loop"
        ratios = []
        for s_name in BINDING:
            qp_t = medians.get((s_name, "qp_step / default / loop"))
            mine = medians.get((s_name, f"{method}_step / - / {statics}"))
            if qp_t and mine:
                ratios.append(qp_t / mine)
        if ratios:
            r = min(ratios)
            out.append(
                f"| `{method}` from q vs the default QP from q (limits binding, worst set) | "
                f"costs no more (>= 1x) | {r:.2f}x | {verdict(r >= 1.0, 1.0 / r)} |"
            )
    for srow in sim:
        factor = 1e3 / srow["runtime_us"]
        cost = srow.get("loop_cost", math.nan)
        if srow["method"] not in SIM_CASES:
            continue
        name = SIM_CASES[srow["method"]]
        if srow["method"] in SIM_GOALS:
            out.append(
                f"| simulation, {name}: one loop step vs MuJoCo's mj_step in it | <= 3x | "
                f"{cost:.2f}x ({factor:.1f}x real time) | {verdict(cost <= 3.0, cost / 3.0)} |"
            )
        else:
            out.append(
                f"| simulation, {name}: one loop step vs MuJoCo's mj_step in it | recorded | "
                f"{cost:.2f}x ({factor:.1f}x real time) | - |"
            )
    out.append("")
    return out
