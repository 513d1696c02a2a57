"""The scenario's tidy CSV tables and its Markdown report beside the paper's numbers."""

from __future__ import annotations

import csv
import math
import platform
from collections import Counter
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from .. import __version__
from .run import (
    CLOSED_FORM,
    COLUMNS,
    METHODS,
    PAPER_PEAK_ADDED_TORQUE,
    PAPER_PEAK_FORCE,
    ScenarioResult,
)

__all__ = ["growth", "summary", "write_csv", "write_report", "write_sweep_csv"]

#: What each column of ``scenario.csv`` holds, with its unit.
COLUMN_DOCS = (
    ("step, t", "time step, time [s]"),
    ("method", "none, paper (Eq. 10), exact, qp, thrusters (arms as none, thrusters cancel w_d)"),
    ("status", "the allocator's status (optimal, compensation_partial, task_degraded)"),
    ("solver", f"what produced the torque: a QP solver's name, or '{CLOSED_FORM}' (no solver)"),
    ("tau_0 .. tau_5", "joint torques, paper order q1..q6 [N·m]"),
    ("w_e_x, w_e_y, w_e_m", "audited wrench the tool exerts at E [N, N, N·m]"),
    ("fe_paper_*", "the paper's serial bookkeeping (J_e^T)^+ tau of that wrench [N, N, N·m]"),
    ("s_*", "platform wrench the arms leave for thrusters, at B [N, N, N·m]"),
    ("w_O_*", "audited wrench on the clamp, about O [N, N, N·m]"),
    ("w_d_*, f_e_*", "disturbance at B and task wrench at E [N, N, N·m]"),
    ("speed, angle", "current speed [m/s] and side angle [rad]"),
    ("tau_max_abs, added_tau_max_abs", "largest abs(tau) and abs(tau - J_e^T f_e) [N·m]"),
    ("thrust_force, thrust_moment", "thrust the vehicle must give (thrusters only) [N], [N·m]"),
    ("solve_us", "allocation time [us]"),
)


def write_csv(res: ScenarioResult, path: Path) -> None:
    """One row per step and method (long format), columns :data:`COLUMNS`."""
    with path.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(COLUMNS))
        w.writeheader()
        w.writerows(res.rows)


def write_sweep_csv(sweep: Sequence[dict[str, float]], path: Path) -> None:
    """One row per dict: per size factor (:func:`size_sweep`), or per seed and size."""
    with path.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(sweep[0]))
        w.writeheader()
        w.writerows(sweep)


def _max(res: ScenarioResult, method: str, name: str) -> float:
    return float(np.max(np.abs(res.column(method, name))))


def _hyp_max(res: ScenarioResult, method: str, x: str, y: str) -> float:
    return float(np.max(np.hypot(res.column(method, x), res.column(method, y))))


def _task_error_max(res: ScenarioResult, method: str) -> float:
    dx = res.column(method, "w_e_x") - res.column(method, "f_e_x")
    dy = res.column(method, "w_e_y") - res.column(method, "f_e_y")
    return float(np.max(np.hypot(dx, dy)))


def summary(res: ScenarioResult) -> dict[str, float]:
    """The headline numbers of a run [N, N·m]."""
    f_b = np.hypot(res.w_d[:, 0], res.w_d[:, 1])
    out = {
        "peak_force_b": float(f_b.max()),
        "peak_moment_b": float(np.max(np.abs(res.w_d[:, 2]))),
        "thrust_force_max": _max(res, "thrusters", "thrust_force"),
    }
    for m in METHODS:
        out[f"{m}_tau_max"] = _max(res, m, "tau_max_abs")
        out[f"{m}_added_max"] = _max(res, m, "added_tau_max_abs")
        out[f"{m}_task_error_max"] = _task_error_max(res, m)
        out[f"{m}_platform_left_max"] = _hyp_max(res, m, "s_x", "s_y")
    return out


def growth(factors: Sequence[float], values: Sequence[float]) -> tuple[float, float]:
    """Two growth measures of a curve over the size factor.

    Returns ``(slope, ratio)``: the least-squares slope [unit per unit size
    factor], the absolute growth a reader sees on Fig. 7, and the ratio of
    the last value to the first, the relative growth.
    """
    slope = float(np.polyfit(np.asarray(factors, float), np.asarray(values, float), 1)[0])
    return slope, float(values[-1]) / max(float(values[0]), 1e-300)


def _band(values: Sequence[float] | np.ndarray, fmt: str = ".2f") -> str:
    v = np.asarray(values, float)
    return f"{np.median(v):{fmt}} [{v.min():{fmt}}, {v.max():{fmt}}]"


def _setup(res: ScenarioResult, s: dict[str, float]) -> list[str]:
    c = res.config
    sp, an = c.current.speed.scaled(res.current_scale), c.current.angle
    return [
        "## Set-up (what the paper does not give is ours, and said so)",
        "",
        f"- Robot: paper lengths (Sect. 4.1), size factor {c.size_factor:g}; vehicle box "
        f"{res.robot.vehicle.width} x {res.robot.vehicle.length} x "
        f"{res.robot.vehicle.height} m, centre {res.robot.vehicle.offset} m behind B.",
        f"- Initial configuration (ours; the paper gives none): q0 = "
        f"[{', '.join(f'{v:.4f}' for v in c.q0)}] rad.",
        f"- Task: arc of radius {c.task.radius} m through {math.degrees(c.task.angle):.0f} deg "
        f"in {c.task.duration} s, {c.task.surface} surface, hand normal to it; "
        f"{c.task.tangential} N tangential, {c.task.normal} N normal, {c.task.moment} N·m.",
        (
            f"- Vehicle: B offset by ({c.vehicle_offset[0]:g}, {c.vehicle_offset[1]:g}) m "
            "from where q0 puts it, angle kept, work piece unmoved."
            if any(c.vehicle_offset)
            else "- Vehicle: where q0 puts it."
        ),
        (
            "- Joint motion: the vehicle parked; the task arm alone follows the arc."
            if c.park_vehicle
            else "- Joint motion: planned for the least peak torque of the exact allocation "
            "under this current (`dualarm_alloc.plan.plan_motion`, B within 0.1 m/s and "
            "0.05 m/s², the yaw within 0.1 rad/s and 0.05 rad/s², 101 knots, the loop "
            "closed at every step); the size sweep and the seed spread stay on the "
            "minimum-change motion, the paper's."
            if res.motion == "planned"
            else "- Joint motion: the closed configuration nearest to the previous one at each "
            "step."
        ),
        f"- Current (ours; the paper gives none): speed Gauss–Markov mean {sp.mean:.3f} m/s, "
        f"sigma {sp.sigma:.3f} m/s, mu {sp.mu} 1/s, saturated to [{sp.lower:.3f}, "
        f"{sp.upper:.3f}] m/s; side angle mean {an.mean} rad, sigma {an.sigma} rad, "
        f"mu {an.mu} 1/s, saturated to [{an.lower}, {an.upper}] rad. Discretised exactly "
        f"(a = exp(-mu dt)) on a fixed {c.current.grid_dt} s grid and interpolated at the "
        f"{c.steps} steps, so the step count changes the resolution, not the current.",
        f"- Calibration: the speed process was scaled by {res.current_scale:.4f} so that the "
        f"peak force at B is {c.peak_force} N, the paper's (drag is quadratic in speed, so "
        f"the peak is met to rounding: {s['peak_force_b']:.2f} N).",
        f"- Drag: rho = {c.drag.rho} kg/m³, C_d = {c.drag.C_d} per face, at the box centre, "
        "moved to B.",
        f"- QP: torque limit {c.tau_max} N·m on every joint, backend "
        f"{c.backend or 'default'}, strict priority task > compensation > effort.",
        "- Motion: "
        + (
            "the robot at rest at every step (the paper's quasi-static allocation)."
            if c.task_duration is None
            else f"the arc in {c.task_duration:g} s; every allocation and audit carries the "
            "motion's inertial load (the rigid bodies, the hull's added mass in the water): "
            "`s` is what the vehicle still needs to follow the motion."
        ),
        "",
    ]


def _methods_table(res: ScenarioResult, s: dict[str, float]) -> list[str]:
    names = {
        "none": "none (J_e^T f_e)",
        "paper": "Eq. (10)",
        "exact": "exact (J_e^T f_e - J_B^T w_d)",
        "qp": f"QP, limit {res.config.tau_max:g} N·m",
        "thrusters": "thrusters (arms as none)",
    }
    lines = [
        "## The five methods, audited at every step",
        "",
        "| method | max torque [N·m] | max added torque [N·m] | max task-force error [N] "
        "| max platform force the arms leave [N] | max thrust [N] |",
        "|---|---|---|---|---|---|",
    ]
    for m in METHODS:
        thrust = s["thrust_force_max"] if m == "thrusters" else 0.0
        lines.append(
            f"| {names[m]} | {s[f'{m}_tau_max']:.2f} | {s[f'{m}_added_max']:.2f} | "
            f"{s[f'{m}_task_error_max']:.2e} | {s[f'{m}_platform_left_max']:.2f} | "
            f"{thrust:.2f} |"
        )
    statuses = Counter(r["status"] for r in res.rows if r["method"] == "qp")
    lines += [
        "",
        "The task-force error is the audited contact wrench against f_e (force part). "
        "'thrusters' is the paper's alternative: the arms do the task only and the vehicle's "
        "thrusters deliver the whole disturbance (its torques are those of 'none'). "
        f"QP statuses over the run: {dict(statuses)}.",
        "",
    ]
    return lines


def _spread_table(spread: Sequence[dict[str, float]], s: dict[str, float]) -> list[str]:
    main = [r for r in spread if r["size_factor"] == 1.0]
    seeds = sorted({int(r["seed"]) for r in main})
    return [
        f"## Our numbers beside the paper's, over {len(seeds)} current seeds",
        "",
        f"Median [min, max] over seeds {seeds[0]}..{seeds[-1]} (each calibrated as the main "
        "run), and the main run's seed alone. Rows marked *calibrated* match the paper "
        "because we scaled the current to them: they are not a result.",
        "",
        "| quantity [unit] | paper | ours, main seed | ours, median [range] over seeds |",
        "|---|---|---|---|",
        f"| max force at B [N] (*calibrated*) | {PAPER_PEAK_FORCE} | "
        f"{s['peak_force_b']:.2f} | {_band([r['peak_force_b'] for r in main])} |",
        f"| max added torque, Eq. (10) [N·m] | {PAPER_PEAK_ADDED_TORQUE} | "
        f"{s['paper_added_max']:.2f} | {_band([r['paper_added_max'] for r in main])} |",
        f"| max added torque, exact [N·m] | - | {s['exact_added_max']:.2f} | "
        f"{_band([r['exact_added_max'] for r in main])} |",
        f"| max audited task-force error, Eq. (10) [N] | 0 (claimed) | "
        f"{s['paper_task_error_max']:.2f} | "
        f"{_band([r['paper_task_error_max'] for r in main])} |",
        f"| thrust force needed without arm compensation [N] (*calibrated*) | "
        f"{PAPER_PEAK_FORCE} | {s['thrust_force_max']:.2f} | "
        f"{_band([r['peak_force_b'] for r in main])} |",
        f"| max moment at B [N·m] | (Fig. 5d) | {s['peak_moment_b']:.2f} | - |",
        "",
        "Eq. (10) balances the platform (s = 0) but the audit shows that the tool does not "
        "deliver f_e: its paper bookkeeping (J_e^T)^+ tau equals f_e while the contact wrench "
        "differs by (J_e^T)^+ J_B^T w_d. The exact torque delivers f_e and balances the "
        "platform, at the price of the torque above: the clamp arm carries the disturbance "
        "into the clamp. The paper's efficiency claim (small added torque) holds for Eq. (10) "
        "only because it lets the task contact carry part of the disturbance.",
        "",
    ]


def _sweep_section(
    sweep: Sequence[dict[str, float]], spread: Sequence[dict[str, float]] | None
) -> list[str]:
    lines = [
        "## Fig. 7: size factor",
        "",
        "Main seed; with a spread, median [min, max] over the seeds below it.",
        "",
        "| size factor [-] | mean task torque [N·m] | mean added, Eq. 10 [N·m] | "
        "mean added, exact [N·m] | max added, Eq. 10 [N·m] |",
        "|---|---|---|---|---|",
    ]
    for row in sweep:
        lines.append(
            f"| {row['size_factor']:g} | {row['task_tau_mean']:.2f} | "
            f"{row['paper_added_mean']:.2f} | {row['exact_added_mean']:.2f} | "
            f"{row['paper_added_max']:.2f} |"
        )
    f = [r["size_factor"] for r in sweep]
    slope_t, ratio_t = growth(f, [r["task_tau_mean"] for r in sweep])
    slope_a, ratio_a = growth(f, [r["paper_added_mean"] for r in sweep])
    lines += [
        "",
        "The paper: “as the size factor increases, the amount of joint torque for "
        "end-effector's force increases more rapidly than the additional joint torque”. "
        "It speaks of the amounts plotted in its Fig. 7, so its measure is the **slope** "
        "(N·m per unit size factor); the **ratio** last/first is the relative growth. "
        "They can disagree, so we give both:",
        "",
        "| growth of the mean torque [unit in the row] | task torque | Eq. (10)'s added torque | "
        "task grows faster? |",
        "|---|---|---|---|",
        f"| slope [N·m per unit size factor], main seed | {slope_t:.2f} | {slope_a:.2f} | "
        f"{'yes' if slope_t > slope_a else 'no'} |",
        f"| ratio size {f[-1]:g} / size {f[0]:g} [-], main seed | {ratio_t:.2f} | "
        f"{ratio_a:.2f} | {'yes' if ratio_t > ratio_a else 'no'} |",
    ]
    if spread:
        seeds = sorted({int(r["seed"]) for r in spread})
        per_seed = []
        for seed in seeds:
            rows = sorted(
                (r for r in spread if r["seed"] == seed and r["size_factor"] in f),
                key=lambda r: r["size_factor"],
            )
            ff = [r["size_factor"] for r in rows]
            st, rt = growth(ff, [r["task_tau_mean"] for r in rows])
            sa, ra = growth(ff, [r["paper_added_mean"] for r in rows])
            per_seed.append((st, sa, rt, ra))
        arr = np.array(per_seed)
        lines += [
            f"| slope, median [range] over {len(seeds)} seeds | {_band(arr[:, 0])} | "
            f"{_band(arr[:, 1])} | in {int(np.sum(arr[:, 0] > arr[:, 1]))} of {len(seeds)} |",
            f"| ratio, median [range] over {len(seeds)} seeds | {_band(arr[:, 2])} | "
            f"{_band(arr[:, 3])} | in {int(np.sum(arr[:, 2] > arr[:, 3]))} of {len(seeds)} |",
            "",
            "| size factor [-] | mean task torque [N·m] | mean added, Eq. 10 [N·m], "
            "median [range] over seeds |",
            "|---|---|---|",
        ]
        for size in f:
            rows = [r for r in spread if r["size_factor"] == size]
            lines.append(
                f"| {size:g} | {_band([r['task_tau_mean'] for r in rows])} | "
                f"{_band([r['paper_added_mean'] for r in rows])} |"
            )
    lines += [
        "",
        "The task torque J_e^T f_e does not depend on the current (its range over seeds is a "
        "point); the added torque does.",
        "",
    ]
    return lines


def write_report(
    res: ScenarioResult,
    sweep: Sequence[dict[str, float]] | None,
    path: Path,
    figures: Sequence[Path] = (),
    spread: Sequence[dict[str, float]] | None = None,
) -> None:
    """The Markdown report: our numbers beside the paper's, and how they were made."""
    c = res.config
    s = summary(res)
    main_spread = spread or [
        {"seed": c.seed, "size_factor": 1.0, **{k: s[k] for k in _SPREAD_KEYS}}
    ]
    lines = [
        "# The paper's scenario, reproduced",
        "",
        f"dualarm_alloc {__version__}, Python {platform.python_version()}, "
        f"{res.elapsed:.1f} s for {c.steps} steps x {len(METHODS)} methods. "
        f"Main seed {c.seed}.",
        "",
        *_setup(res, s),
        *_spread_table(main_spread, s),
        *_methods_table(res, s),
    ]
    if sweep:
        lines += _sweep_section(sweep, spread)
    if figures:
        lines += ["## Figures", ""] + [f"![{p.stem}]({p.name})" for p in figures] + [""]
    lines += ["## Files", "", "`scenario.csv`: one row per step and method.", ""]
    lines += ["| column | what [unit] |", "|---|---|"]
    lines += [f"| {name} | {what} |" for name, what in COLUMN_DOCS]
    lines += [
        "",
        "`size_sweep.csv`: one row per size factor (main seed); `seed_spread.csv`: one row "
        "per seed and size factor. Their torques are in N·m, forces in N.",
        "",
    ]
    path.write_text("\n".join(lines))


#: The spread's per-seed keys that a single run also has (see :func:`summary`).
_SPREAD_KEYS = ("peak_force_b", "paper_added_max", "exact_added_max", "paper_task_error_max")
