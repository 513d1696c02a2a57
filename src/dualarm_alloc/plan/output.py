"""What ``dualarm-alloc plan`` writes: a CSV of both motions, figures and a report."""

from __future__ import annotations

import csv
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from .._validate import FloatArray
from .planar import PlannedMotion

__all__ = ["write_plan_csv", "write_plan_figures", "write_plan_report"]


def _x_b(p: PlannedMotion, q: FloatArray) -> FloatArray:
    from ..batch import batch_kinematics

    out: FloatArray = batch_kinematics(p.robot, q, nullspace=False)["x_b"]
    return out


def write_plan_csv(p: PlannedMotion, path: Path) -> None:
    """One row per knot and motion (``planned``, ``min-change``): q, B's pose, tau, w_d."""
    n = p.q.shape[1]
    cols = ["t", "motion", *(f"q_{j}" for j in range(n)), "x_b", "y_b", "theta_b",
            *(f"tau_{j}" for j in range(n)), "w_d_x", "w_d_y", "w_d_m"]  # fmt: skip
    with open(path, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(cols)
        motions = (
            ("planned", p.q, p.tau, p.w_d),
            ("min-change", p.baseline_q, p.baseline_tau, p.baseline_w_d),
        )
        for name, q, tau, wd in motions:
            xb = _x_b(p, q)
            for k in range(len(p.t)):
                w.writerow([f"{p.t[k]:.6g}", name, *(f"{v:.12g}" for v in q[k]),
                            *(f"{v:.9g}" for v in xb[k]), *(f"{v:.9g}" for v in tau[k]),
                            *(f"{v:.9g}" for v in wd[k])])  # fmt: skip


def write_plan_figures(p: PlannedMotion, out: Path, limit: float | None = None,
                       hindsight: PlannedMotion | None = None) -> list[Path]:  # fmt: skip
    """``plan_path.png``, ``plan_torque.png`` and ``plan_convergence.png``.

    With ``hindsight`` (the plan made knowing the whole current, beside a receding
    horizon's), its path and torque are drawn too.
    """
    name = "planned" if p.horizon is None else f"receding {p.horizon:g} s"
    from ..scenario.figures import _plt, _save

    plt = _plt()
    paths = []
    xb, xb0 = _x_b(p, p.q), _x_b(p, p.baseline_q)
    fig, ax = plt.subplots(figsize=(5.5, 4.5), constrained_layout=True)
    ax.plot(xb0[:, 0], xb0[:, 1], "k--", label="B, minimum-change")
    ax.plot(xb[:, 0], xb[:, 1], "C0-", label=f"B, {name}")
    if hindsight is not None:
        xh = _x_b(p, hindsight.q)
        ax.plot(xh[:, 0], xh[:, 1], "C2-", lw=0.9, label="B, hindsight")
    ax.plot(p.poses[:, 0], p.poses[:, 1], "C3:", label="E, the task's path")
    ax.plot([0], [0], "ks", label="O, the clamp")
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title("Where the vehicle goes")
    ax.legend(fontsize=8)
    paths.append(out / "plan_path.png")
    _save(fig, paths[-1], dpi=120, layout=False)  # constrained layout
    fig, ax = plt.subplots(figsize=(7, 3.8), constrained_layout=True)
    ax.plot(p.t, np.abs(p.baseline_tau).max(axis=1), "k--", label="minimum-change")
    ax.plot(p.t, np.abs(p.tau).max(axis=1), "C0-", label=name)
    if hindsight is not None:
        ax.plot(hindsight.t, np.abs(hindsight.tau).max(axis=1), "C2-", lw=0.9,
                label="hindsight")  # fmt: skip
    if limit is not None:
        ax.axhline(limit, color="C3", lw=0.8, label="QP limit")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("max |tau*| over the joints [N·m]")
    ax.set_title("The exact allocation's peak torque along the task")
    ax.legend()
    paths.append(out / "plan_torque.png")
    _save(fig, paths[-1], dpi=120, layout=False)  # constrained layout
    fig, ax = plt.subplots(figsize=(5.5, 3.5), constrained_layout=True)
    ax.plot(np.arange(1, len(p.history) + 1), p.history, "C0.-")
    ax.axhline(p.baseline_value if p.objective != "capability" else np.nan, color="k", ls="--")
    ax.set_xlabel("SLSQP iteration")
    ax.set_ylabel("peak |tau*| [N·m]" if p.objective != "effort" else "effort [N²·m²·s]")
    ax.set_title("Convergence")
    paths.append(out / "plan_convergence.png")
    _save(fig, paths[-1], dpi=120, layout=False)  # constrained layout
    return paths


def write_plan_report(p: PlannedMotion, path: Path, figures: Sequence[Path], settings: str,
                      hindsight: PlannedMotion | None = None) -> None:  # fmt: skip
    """A Markdown report: the objective of both motions, the plan's status, the figures.

    With ``hindsight``, a receding horizon's realised objective beside it.
    """
    peak, peak0 = np.abs(p.tau).max(), np.abs(p.baseline_tau).max()
    unit = {"peak_torque": "N·m", "capability": "N", "effort": "N²·m²·s"}[p.objective]
    lines = [
        "# The self-motion planned for the least torque",
        "",
        settings,
        "",
        "| motion | objective | value | peak abs(tau*) [N·m] |",
        "|---|---|---|---|",
        f"| minimum-change | {p.objective} | {p.baseline_value:.4g} {unit} | {peak0:.2f} |",
        f"| {'planned' if p.horizon is None else 'receding horizon (realised)'} | "
        f"{p.objective} | {p.value:.4g} {unit} | {peak:.2f} |",
        *([] if hindsight is None else [
            f"| planned with hindsight | {p.objective} | {hindsight.value:.4g} {unit} | "
            f"{np.abs(hindsight.tau).max():.2f} |"]),
        "",
        *([] if p.horizon is None else [
            f"The receding horizon planned {p.horizon:g} s ahead every {p.replan_every:g} s "
            f"({p.windows} plans) under the current's forecast from the present (the "
            "Gauss–Markov conditional mean and the currents one conditional standard deviation "
            "from it); its value is the one realised under the real current"
            + ("" if hindsight is None else
               f", {100 * (p.value / hindsight.value - 1):+.1f} % from the plan made knowing "
               "the whole current") + ".", ""]),
        f"Status **{p.status}** after {p.iterations} SLSQP iterations in {p.elapsed:.1f} s "
        f"({p.message}); the plan is {p.against_baseline}"
        + ("" if p.baseline_value else " (the baseline is already 0)") + ".",
        "",
        "Every knot of the plan is closed (the tool on its path, the clamp at O), B's speed "
        "and acceleration and the yaw's are within their bounds, and each arm stays within "
        "its reach; the torques are the exact allocation under the current's drag at the "
        "planned pose of the hull.",
        "",
    ]  # fmt: skip
    for f in figures:
        lines += [f"![{f.stem}]({f.name})", ""]
    path.write_text("\n".join(lines), encoding="utf-8")
