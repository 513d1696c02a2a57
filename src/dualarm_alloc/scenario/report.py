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
    COLUMNS,
    PAPER_PEAK_ADDED_TORQUE,
    PAPER_PEAK_FORCE,
    ScenarioResult,
)

__all__ = ["write_csv", "write_report", "write_sweep_csv"]


def write_csv(res: ScenarioResult, path: Path) -> None:
    """One row per step and method (long format), columns :data:`COLUMNS`."""
    with path.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(COLUMNS))
        w.writeheader()
        w.writerows(res.rows)


def write_sweep_csv(sweep: Sequence[dict[str, float]], path: Path) -> None:
    """One row per size factor."""
    with path.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(sweep[0]))
        w.writeheader()
        w.writerows(sweep)


def _max(res: ScenarioResult, method: str, name: str) -> float:
    return float(np.max(np.abs(res.column(method, name))))


def summary(res: ScenarioResult) -> dict[str, float]:
    """The headline numbers of a run."""
    f_b = np.hypot(res.w_d[:, 0], res.w_d[:, 1])
    err = {}
    for m in ("none", "paper", "exact", "qp"):
        dx = res.column(m, "w_e_x") - res.column(m, "f_e_x")
        dy = res.column(m, "w_e_y") - res.column(m, "f_e_y")
        err[m] = float(np.max(np.hypot(dx, dy)))
    s_qp = np.hypot(res.column("qp", "s_x"), res.column("qp", "s_y"))
    return {
        "peak_force_b": float(f_b.max()),
        "peak_moment_b": float(np.max(np.abs(res.w_d[:, 2]))),
        "paper_added_max": _max(res, "paper", "added_tau_max_abs"),
        "exact_added_max": _max(res, "exact", "added_tau_max_abs"),
        "none_tau_max": _max(res, "none", "tau_max_abs"),
        "paper_tau_max": _max(res, "paper", "tau_max_abs"),
        "exact_tau_max": _max(res, "exact", "tau_max_abs"),
        "qp_tau_max": _max(res, "qp", "tau_max_abs"),
        "paper_task_error_max": err["paper"],
        "exact_task_error_max": err["exact"],
        "qp_task_error_max": err["qp"],
        "qp_platform_left_max": float(s_qp.max()),
        "thrust_force_max": _max(res, "thrusters", "thrust_force"),
    }


def write_report(
    res: ScenarioResult,
    sweep: Sequence[dict[str, float]] | None,
    path: Path,
    figures: Sequence[Path] = (),
) -> None:
    """The Markdown report: our numbers beside the paper's, and how they were made."""
    c = res.config
    s = summary(res)
    statuses = Counter(r["status"] for r in res.rows if r["method"] == "qp")
    sp, an = c.current.speed.scaled(res.current_scale), c.current.angle
    lines = [
        "# The paper's scenario, reproduced",
        "",
        f"dualarm_alloc {__version__}, Python {platform.python_version()}, "
        f"{res.elapsed:.1f} s for {c.steps} steps x 5 methods. Seed {c.seed}.",
        "",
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
        "- Joint motion: the closed configuration nearest to the previous one at each step.",
        f"- Current (ours; the paper gives none): speed Gauss–Markov mean {sp.mean:.3f} m/s, "
        f"sigma {sp.sigma:.3f} m/s, mu {sp.mu} 1/s, saturated to [{sp.lower:.3f}, "
        f"{sp.upper:.3f}] m/s; side angle mean {an.mean} rad, sigma {an.sigma} rad, "
        f"mu {an.mu} 1/s, saturated to [{an.lower}, {an.upper}] rad.",
        f"- Calibration: the speed process was scaled by {res.current_scale:.4f} so that the "
        f"peak force at B is {c.peak_force} N (drag is quadratic in speed, so the peak is "
        f"met to rounding: {s['peak_force_b']:.2f} N).",
        f"- Drag: rho = {c.drag.rho} kg/m³, C_d = {c.drag.C_d} per face, at the box centre, "
        "moved to B.",
        f"- QP: torque limit {c.tau_max} N·m on every joint, backend "
        f"{c.backend or 'default'}, strict priority task > compensation > effort.",
        "",
        "## Our numbers beside the paper's",
        "",
        "| quantity | paper | ours |",
        "|---|---|---|",
        f"| max force at B [N] | {PAPER_PEAK_FORCE} | {s['peak_force_b']:.2f} |",
        f"| max moment at B [N·m] | (Fig. 5d) | {s['peak_moment_b']:.2f} |",
        f"| max added torque, Eq. (10) [N·m] | {PAPER_PEAK_ADDED_TORQUE} | "
        f"{s['paper_added_max']:.2f} |",
        f"| max added torque, exact [N·m] | - | {s['exact_added_max']:.2f} |",
        f"| max torque: none / Eq. 10 / exact / QP [N·m] | - | {s['none_tau_max']:.2f} / "
        f"{s['paper_tau_max']:.2f} / {s['exact_tau_max']:.2f} / {s['qp_tau_max']:.2f} |",
        f"| max audited task-force error, Eq. (10) [N] | 0 (claimed) | "
        f"{s['paper_task_error_max']:.2f} |",
        f"| max audited task-force error, exact / QP [N] | - | "
        f"{s['exact_task_error_max']:.2e} / {s['qp_task_error_max']:.2e} |",
        f"| max platform force left by the QP [N] | - | {s['qp_platform_left_max']:.2f} |",
        f"| thrust force needed without arm compensation [N] | 201.07 | "
        f"{s['thrust_force_max']:.2f} |",
        "",
        f"QP statuses over the run: {dict(statuses)}.",
        "",
        "Eq. (10) balances the platform (s = 0) but the audit shows that the tool does not "
        "deliver f_e: its paper bookkeeping (J_e^T)^+ tau equals f_e while the contact wrench "
        "differs by (J_e^T)^+ J_B^T w_d. The exact torque delivers f_e and balances the "
        "platform, at the price of the torque above: the clamp arm carries the disturbance "
        "into the clamp. The paper's efficiency claim (small added torque) holds for Eq. (10) "
        "only because it lets the task contact carry part of the disturbance.",
        "",
    ]
    if sweep:
        lines += [
            "## Fig. 7: size factor",
            "",
            "| size factor | mean task torque | mean added, Eq. 10 | mean added, exact |"
            " max added, Eq. 10 |",
            "|---|---|---|---|---|",
        ]
        for row in sweep:
            lines.append(
                f"| {row['size_factor']:g} | {row['task_tau_mean']:.2f} | "
                f"{row['paper_added_mean']:.2f} | {row['exact_added_mean']:.2f} | "
                f"{row['paper_added_max']:.2f} |"
            )
        first, last = sweep[0], sweep[-1]
        g_task = last["task_tau_mean"] / first["task_tau_mean"]
        g_add = last["paper_added_mean"] / max(first["paper_added_mean"], 1e-12)
        lines += [
            "",
            f"From size {first['size_factor']:g} to {last['size_factor']:g} the mean task torque "
            f"grows x{g_task:.2f} and Eq. (10)'s added torque x{g_add:.2f}. The paper reports "
            "the task torque growing faster than the added torque; "
            + ("we see the same trend." if g_task > g_add else "we do not see that trend."),
            "",
        ]
    if figures:
        lines += ["## Figures", ""] + [f"![{p.stem}]({p.name})" for p in figures] + [""]
    path.write_text("\n".join(lines))
