"""What ``dualarm-alloc simulate`` writes: a CSV, figures and a report of the runs."""

from __future__ import annotations

import csv
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .run import SimResult

__all__ = ["summary", "write_sim_csv", "write_sim_figures", "write_sim_report"]

#: The transient the claims leave out [s].
SETTLE = 0.5


def summary(r: SimResult) -> dict[str, float]:
    """Peaks after the first 0.5 s: drift, task-wrench error, audit miss, PD torque."""
    a = r.t > SETTLE
    if not np.any(a):
        a = np.ones_like(r.t, dtype=bool)
    return {
        "drift_max_mm": 1e3 * float(r.drift[a].max()),
        "task_error_max": float(np.linalg.norm(r.w_e - r.f_e, axis=1)[a].max()),
        "audit_miss_max": float(np.linalg.norm(r.w_e - r.w_e_audit, axis=1)[a].max()),
        "pd_torque_max": float(np.abs(r.tau_pd[a]).max()),
        "tau_max": float(np.abs(r.tau[a]).max()),
        "thrust_max": 0.0 if r.u is None else float(np.abs(r.u[a]).max()),
        "realtime_factor": float(r.realtime_factor),
        "slip_max_mm": math.nan if r.slip is None else 1e3 * float(r.slip.max()),
        "slip_time": slip_time(r),
    }


def slip_time(r: SimResult, threshold: float = 1e-3) -> float:
    """When the tool tip first slid ``threshold`` along the piece [s] (nan: never, or a weld)."""
    if r.slip is None:
        return math.nan
    hit = np.flatnonzero(r.slip > threshold)
    return float(r.t[hit[0]]) if hit.size else math.nan


def write_sim_csv(runs: Mapping[str, SimResult], path: Path) -> None:
    """One row per recorded step and method."""
    first = next(iter(runs.values()))
    n = first.tau.shape[1]
    cols = ["t", "method", "drift", "drift_angle"]
    for w in ("w_e", "f_e", "w_e_audit", "w_d"):
        cols += [f"{w}_x", f"{w}_y", f"{w}_m"]
    cols += [f"tau_{i}" for i in range(n)] + [f"tau_pd_{i}" for i in range(n)]
    m = max((r.u.shape[1] for r in runs.values() if r.u is not None), default=0)
    cols += [f"u_{i}" for i in range(m)]
    with open(path, "w", newline="", encoding="utf-8") as fh:
        writer = csv.writer(fh)
        writer.writerow(cols)
        for name, r in runs.items():
            for k in range(r.t.size):
                row: list[Any] = [f"{r.t[k]:.6g}", name, f"{r.drift[k]:.6e}"]
                row.append(f"{r.drift_angle[k]:.6e}")
                for arr in (r.w_e, r.f_e, r.w_e_audit, r.w_d, r.tau, r.tau_pd):
                    row += [f"{v:.8g}" for v in arr[k]]
                u = [] if r.u is None else [f"{v:.8g}" for v in r.u[k]]
                row += u + [""] * (m - len(u))
                writer.writerow(row)


def write_sim_figures(runs: Mapping[str, SimResult], out: Path, robot: Any = None) -> list[Path]:
    """Drift per method; contact wrench against f_e with the audit's prediction; torques.

    For a spatial ``robot``, also a few frames of the robot as simulated.
    """
    from ..scenario.figures import _plt, _save

    plt = _plt()
    paths = []
    fig, ax = plt.subplots(figsize=(7.5, 4))
    for name, r in runs.items():
        ax.semilogy(r.t, np.maximum(1e3 * r.drift, 1e-6), label=name)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("vehicle drift at B [mm]")
    ax.set_title("How far the vehicle leaves its planned pose")
    ax.legend()
    p = out / "sim_drift.png"
    _save(fig, p, dpi=120)
    paths.append(p)
    names = list(runs)
    fig, axes = plt.subplots(len(names), 1, figsize=(7.5, 2.6 * len(names)), sharex=True)
    axes = np.atleast_1d(axes)
    for ax, name in zip(axes, names, strict=True):
        r = runs[name]
        s = r.t > 0.02  # after the first steps' impulse (the start is not at rest)
        for i, (c, lab) in enumerate((("tab:blue", "f_x"), ("tab:orange", "f_y"))):
            ax.plot(r.t[s], r.w_e[s, i], color=c, label=f"{lab} measured")
            ax.plot(r.t[s], r.f_e[s, i], color=c, ls="--", label=f"{lab} commanded")
            ax.plot(r.t[s], r.w_e_audit[s, i], color=c, ls=":", label=f"{lab} audit")
        ax.set_ylabel(f"{name}\nw_e [N]")
    axes[0].legend(fontsize=7, ncol=3)
    axes[-1].set_xlabel("t [s]")
    fig.suptitle("Contact wrench at E: MuJoCo's constraint force, f_e and the audit")
    p = out / "sim_contact.png"
    _save(fig, p, dpi=120)
    paths.append(p)
    fig, axes = plt.subplots(1, len(names), figsize=(3.6 * len(names), 3.4), sharey=True)
    axes = np.atleast_1d(axes)
    for ax, name in zip(axes, names, strict=True):
        ax.plot(runs[name].t, runs[name].tau)
        ax.set_title(name)
        ax.set_xlabel("t [s]")
    axes[0].set_ylabel("tau applied [N·m]")
    p = out / "sim_torques.png"
    _save(fig, p, dpi=120)
    paths.append(p)
    if robot is not None and getattr(robot, "dim", 3) == 6:
        paths.append(_frames(runs, robot, out))
    return paths


def _frames(runs: Mapping[str, SimResult], robot: Any, out: Path) -> Path:
    """The spatial robot at three recorded times of the first run, in its start's axes."""
    from types import SimpleNamespace

    from ..scenario.figures import _plt, _save

    plt = _plt()
    from ..scenario.spatial import draw_robot, equal_axes_3d

    name, r = next(iter(runs.items()))
    ks = [0, r.t.size // 2, r.t.size - 1]
    kins = [robot.kinematics(r.q[k]) for k in ks]
    view = SimpleNamespace(
        robot=robot,
        points=np.array([k.joints for k in kins]),
        X_e=np.array([k.X_e for k in kins]),
        p_b=np.array([k.p_b for k in kins]),
        R_b=np.array([k.R_b for k in kins]),
    )
    fig = plt.figure(figsize=(7, 6))
    ax = fig.add_subplot(projection="3d")
    drawn = [draw_robot(ax, view, i, a) for i, a in enumerate((1.0, 0.45, 0.25))]  # type: ignore[arg-type]
    equal_axes_3d(ax, np.vstack(drawn))
    ax.set_title(f"{name}: the robot at t = " + ", ".join(f"{r.t[k]:.1f}" for k in ks) + " s")
    p = out / "sim_frames.png"
    _save(fig, p, dpi=110)
    return p


def write_sim_report(
    runs: Mapping[str, SimResult],
    path: Path,
    figures: Sequence[Path],
    settings: str,
    extra: Sequence[str] = (),
) -> None:
    """A Markdown report: the settings, one row per method, the figures, then ``extra`` lines."""
    longest = max(float(r.t[-1]) for r in runs.values())
    window = (
        f"Peaks after the first {SETTLE:g} s."
        if longest > SETTLE
        else f"Peaks over the whole run: it is no longer than the first {SETTLE:g} s that the "
        "claims otherwise leave out (the start's transient is in them)."
    )
    lines = [
        "# The allocator in the loop: MuJoCo simulation of the paper's scenario",
        "",
        settings,
        "",
        "Measured in the simulation: the vehicle's drift from its planned pose, and the wrench "
        "on the work piece from MuJoCo's constraint force on the task-hand weld; 'audit miss' "
        "compares that wrench with the audit's prediction for the torque applied (the "
        "dynamic audit with the dynamic feedforward). " + window,
        "",
        "| method | feedforward | max drift [mm] | max abs(w_e - f_e) [N] | max audit miss [N] "
        "| max PD torque [N·m] | max tau [N·m] | max thrust | real-time factor |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for name, r in runs.items():
        s = summary(r)
        lines.append(
            f"| {name} | {r.feedforward} | {s['drift_max_mm']:.3f} | {s['task_error_max']:.2f} | "
            f"{s['audit_miss_max']:.3f} | {s['pd_torque_max']:.2f} | {s['tau_max']:.1f} | "
            f"{s['thrust_max']:.0f} | {s['realtime_factor']:.1f} |"
        )
    frictional = {n: r for n, r in runs.items() if r.slip is not None}
    if frictional:
        lines += [
            "",
            "The tool presses the work piece through a frictional contact: whether and when "
            "it slips (slides more than 1 mm along the piece) under each method:",
            "",
            "| method | slips | first at [s] | largest slide [mm] |",
            "|---|---|---|---|",
        ]
        for name, r in frictional.items():
            s = summary(r)
            t = s["slip_time"]
            lines.append(
                f"| {name} | {'no' if math.isnan(t) else 'yes'} | "
                f"{'-' if math.isnan(t) else f'{t:.2f}'} | {s['slip_max_mm']:.2f} |"
            )
    if "exact" in runs and "none" in runs:
        ex, no = summary(runs["exact"]), summary(runs["none"])
        lines += [
            "",
            f"Without compensation (`none`) the vehicle drifts "
            f"{no['drift_max_mm'] / max(ex['drift_max_mm'], 1e-12):.0f}x farther than with "
            f"`exact`, and the joint PD works "
            f"{no['pd_torque_max'] / max(ex['pd_torque_max'], 1e-12):.0f}x harder: it holds "
            "the vehicle against the current, and gives way.",
        ]
    lines.append("")
    for f in figures:
        lines += [f"![{f.stem}]({f.name})", ""]
    if extra:
        lines += [*extra, ""]
    path.write_text("\n".join(lines), encoding="utf-8")
