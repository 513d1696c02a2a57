"""The paper's figures (4-7) and the thrust comparison, as PNG files (matplotlib)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .run import PAPER_PEAK_FORCE, ScenarioResult

__all__ = ["write_figures"]


def _plt() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig: Any, path: Path) -> None:
    """Lay out, write and close a figure."""
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    _plt().close(fig)


def _chain(res: ScenarioResult, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    robot = res.robot
    kin = robot.kinematics(q)
    order = robot._layout[0]
    pts = np.vstack(([0.0, 0.0], kin.joints[order], kin.x_e[None, :2]))
    return pts, kin.x_b


def fig4(res: ScenarioResult, path: Path, snapshots: int = 6) -> None:
    """Configuration snapshots along the task."""
    plt = _plt()
    robot = res.robot
    nc = robot.n_clamp
    fig, ax = plt.subplots(figsize=(6.5, 6))
    idx = np.linspace(0, len(res.t) - 1, snapshots).astype(int)
    for j, k in enumerate(idx):
        pts, x_b = _chain(res, res.q[k])
        alpha = 0.35 + 0.65 * j / max(1, snapshots - 1)
        # O, clamp hand, clamp links up to the shoulder J6 (blue), platform (green),
        # task arm and hand (red).
        ax.plot(pts[: nc + 1, 0], pts[: nc + 1, 1], "-o", color="tab:blue", alpha=alpha, ms=3)
        ax.plot(
            pts[nc : nc + 2, 0], pts[nc : nc + 2, 1], "-", color="tab:green", lw=3, alpha=alpha
        )
        ax.plot(pts[nc + 1 :, 0], pts[nc + 1 :, 1], "-o", color="tab:red", alpha=alpha, ms=3)
        th = x_b[2]
        ex, ey = np.array([np.cos(th), np.sin(th)]), np.array([-np.sin(th), np.cos(th)])
        box = robot.vehicle
        c = x_b[:2] + box.offset * ey
        corners = [
            c + sx * box.width / 2 * ex + sy * box.length / 2 * ey
            for sx, sy in ((1, 1), (-1, 1), (-1, -1), (1, -1), (1, 1))
        ]
        corners_arr = np.array(corners)
        ax.plot(corners_arr[:, 0], corners_arr[:, 1], ":", color="k", alpha=alpha, lw=0.8)
    ax.plot(res.poses[:, 0], res.poses[:, 1], "-", color="k", lw=1.5, label="task arc")
    ax.plot([0], [0], "ks", label="clamp O")
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title("Fig. 4: configurations along the task (blue clamp, red task arm)")
    ax.legend(loc="best", fontsize=8)
    _save(fig, path)


def fig5(res: ScenarioResult, path: Path) -> None:
    """Current speed, side angle, force and moment at B."""
    plt = _plt()
    fig, axs = plt.subplots(2, 2, figsize=(10, 6), sharex=True)
    t = res.t
    axs[0, 0].plot(t, res.current.speed)
    axs[0, 0].set_ylabel("(a) current speed [m/s]")
    axs[0, 1].plot(t, np.degrees(res.current.angle))
    axs[0, 1].set_ylabel("(b) side angle [deg]")
    f = np.hypot(res.w_d[:, 0], res.w_d[:, 1])
    axs[1, 0].plot(t, res.w_d[:, 0], label="f_x")
    axs[1, 0].plot(t, res.w_d[:, 1], label="f_y")
    axs[1, 0].plot(t, f, "k", label="|f|")
    axs[1, 0].axhline(PAPER_PEAK_FORCE, color="gray", ls="--", lw=0.8, label="paper peak")
    axs[1, 0].set_ylabel("(c) force at B [N]")
    axs[1, 0].legend(fontsize=8)
    axs[1, 1].plot(t, res.w_d[:, 2])
    axs[1, 1].set_ylabel("(d) moment at B [N·m]")
    for ax in axs[1]:
        ax.set_xlabel("time [s]")
    fig.suptitle("Fig. 5: disturbance model")
    _save(fig, path)


def _tau(res: ScenarioResult, method: str) -> np.ndarray:
    return np.column_stack([res.column(method, f"tau_{j}") for j in range(6)])


def fig6(res: ScenarioResult, path: Path) -> None:
    """Torques without and with compensation, forces at B and at E."""
    plt = _plt()
    t = res.t
    fig, axs = plt.subplots(2, 2, figsize=(11, 7), sharex=True)
    for j in range(6):
        axs[0, 0].plot(t, _tau(res, "none")[:, j], label=f"τ{j + 1}")
        axs[0, 1].plot(t, _tau(res, "paper")[:, j], label=f"τ{j + 1} Eq.10")
    axs[0, 1].set_prop_cycle(None)
    for j in range(6):
        axs[0, 1].plot(t, _tau(res, "exact")[:, j], ls=":", lw=1)
    axs[0, 0].set_ylabel("(a) torque, no compensation [N·m]")
    axs[0, 1].set_ylabel("(b) torque, Eq. 10 (solid), exact (dotted) [N·m]")
    axs[0, 0].legend(fontsize=7, ncol=3)
    for m, ls in (("none", "-"), ("paper", "--"), ("qp", ":")):
        s = np.hypot(res.column(m, "s_x"), res.column(m, "s_y"))
        axs[1, 0].plot(t, s, ls=ls, label=f"{m}: |s| left on the platform")
    axs[1, 0].set_ylabel("(c) net force on B [N]")
    axs[1, 0].legend(fontsize=7)
    for comp, c in (("x", "tab:blue"), ("y", "tab:orange")):
        axs[1, 1].plot(
            t,
            res.column("paper", f"fe_paper_{comp}"),
            color=c,
            lw=2.5,
            alpha=0.4,
            label=f"Eq.10 paper bookkeeping f_{comp}",
        )
        axs[1, 1].plot(
            t,
            res.column("paper", f"w_e_{comp}"),
            color=c,
            ls="--",
            label=f"Eq.10 audited contact w_e,{comp}",
        )
        axs[1, 1].plot(
            t,
            res.column("exact", f"w_e_{comp}"),
            color=c,
            ls=":",
            label=f"exact audited w_e,{comp}",
        )
    axs[1, 1].set_ylabel("(d) task force at E [N]")
    axs[1, 1].legend(fontsize=6)
    for ax in axs[1]:
        ax.set_xlabel("time [s]")
    fig.suptitle("Fig. 6: torques and the wrenches they really deliver (statics audit)")
    _save(fig, path)


def fig7(sweep: Sequence[dict[str, float]], path: Path) -> None:
    """Size-factor sweep: task torque against added torque."""
    plt = _plt()
    f = [s["size_factor"] for s in sweep]
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    ax.plot(f, [s["task_tau_mean"] for s in sweep], "ko-", label="task torque J_e^T f_e (mean)")
    ax.plot(f, [s["paper_added_mean"] for s in sweep], "ro-", label="added by Eq. 10 (mean)")
    ax.plot(
        f,
        [s["exact_added_mean"] for s in sweep],
        "s--",
        color="tab:orange",
        label="added by exact (mean)",
    )
    ax.set_xlabel("size factor")
    ax.set_ylabel("mean |torque| [N·m]")
    ax.set_title("Fig. 7: size effect")
    ax.legend(fontsize=8)
    _save(fig, path)


def fig_thrust(res: ScenarioResult, path: Path) -> None:
    """Thrust the vehicle would need against the arms' added internal torque."""
    plt = _plt()
    t = res.t
    fig, ax1 = plt.subplots(figsize=(8, 4.5))
    ax1.plot(t, res.column("thrusters", "thrust_force"), "k", label="thrust force |f| [N]")
    ax1.set_ylabel("thrust force [N]")
    ax1.set_xlabel("time [s]")
    ax2 = ax1.twinx()
    ax2.plot(t, res.column("paper", "added_tau_max_abs"), "r", label="Eq. 10 added torque [N·m]")
    ax2.plot(
        t,
        res.column("exact", "added_tau_max_abs"),
        color="tab:orange",
        label="exact added torque [N·m]",
    )
    ax2.set_ylabel("max |added joint torque| [N·m]")
    lines = ax1.get_lines() + ax2.get_lines()
    ax1.legend(lines, [ln.get_label() for ln in lines], fontsize=8, loc="upper left")
    ax1.set_title("Thrust against internal torque")
    _save(fig, path)


def write_figures(
    res: ScenarioResult, sweep: Sequence[dict[str, float]] | None, out: Path
) -> list[Path]:
    """Write every figure into ``out``; returns the paths."""
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, fn in (
        ("fig4_configurations.png", fig4),
        ("fig5_disturbance.png", fig5),
        ("fig6_torques_forces.png", fig6),
        ("fig_thrust_vs_torque.png", fig_thrust),
    ):
        fn(res, out / name)
        paths.append(out / name)
    if sweep:
        fig7(sweep, out / "fig7_size_sweep.png")
        paths.append(out / "fig7_size_sweep.png")
    return paths
