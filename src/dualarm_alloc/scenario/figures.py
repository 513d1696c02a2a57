"""The paper's figures (4-7) and the thrust comparison, as PNG files (matplotlib)."""

from __future__ import annotations

import textwrap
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


#: Resolution of the written PNG files [dots per inch]; notebooks pass a smaller one.
DPI = 110


def _save(fig: Any, path: Path, dpi: int = DPI, layout: bool = True) -> None:
    """Lay out (unless the caller did), write and close a figure."""
    if layout:
        fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    _plt().close(fig)


def _chain(res: ScenarioResult, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    robot = res.robot
    kin = robot.kinematics(q)
    order = list(robot.chain.order)
    pts = np.vstack(([0.0, 0.0], kin.joints[order], kin.x_e[None, :2]))
    return pts, kin.x_b


def fig4(res: ScenarioResult, path: Path, snapshots: int = 6, dpi: int = DPI) -> None:
    """Configuration snapshots along the task, with B, E and the vehicle box."""
    plt = _plt()
    from matplotlib.lines import Line2D

    robot = res.robot
    nc = robot.n_clamp
    fig, ax = plt.subplots(figsize=(7.5, 6.2))
    idx = np.linspace(0, len(res.t) - 1, snapshots).astype(int)
    for j, k in enumerate(idx):
        pts, x_b = _chain(res, res.q[k])
        alpha = 0.3 + 0.7 * j / max(1, snapshots - 1)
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
        corners = np.array(
            [
                c + sx * box.width / 2 * ex + sy * box.length / 2 * ey
                for sx, sy in ((1, 1), (-1, 1), (-1, -1), (1, -1), (1, 1))
            ]
        )
        ax.plot(corners[:, 0], corners[:, 1], ":", color="k", alpha=alpha, lw=0.8)
        ax.plot(*x_b[:2], "D", color="tab:green", ms=5, alpha=alpha)
        ax.plot(*pts[-1], "*", color="tab:purple", ms=9, alpha=alpha)
        if j in (0, snapshots - 1):  # the E points lie close together: label the ends only
            ax.annotate(
                f"t = {res.t[k]:.0f} s",
                pts[-1],
                xytext=(-10, 10) if j == 0 else (8, -12),
                textcoords="offset points",
                fontsize=8,
            )
    ax.plot(res.poses[:, 0], res.poses[:, 1], "-", color="k", lw=1.5)
    ax.plot([0], [0], "ks", ms=7)
    handles = [
        Line2D([], [], color="tab:blue", marker="o", ms=3, label="clamping arm (O to J6)"),
        Line2D([], [], color="tab:green", lw=3, label="platform link J6-J3"),
        Line2D([], [], color="tab:red", marker="o", ms=3, label="task arm (J3 to E)"),
        Line2D([], [], color="k", ls=":", lw=0.8, label="vehicle box"),
        Line2D([], [], color="tab:green", marker="D", ls="", label="B (disturbance acts here)"),
        Line2D([], [], color="tab:purple", marker="*", ls="", ms=9, label="E (tool), with time"),
        Line2D([], [], color="k", lw=1.5, label="task arc"),
        Line2D([], [], color="k", marker="s", ls="", label="clamp O"),
        Line2D([], [], color="gray", alpha=0.35, lw=4, label="faint = early, solid = late"),
    ]
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(f"Fig. 4: {snapshots} configurations along the task, t = 0 to {res.t[-1]:.0f} s")
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=8)
    _save(fig, path, dpi)


def fig5(res: ScenarioResult, path: Path, dpi: int = DPI) -> None:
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
    _save(fig, path, dpi)


def _tau(res: ScenarioResult, method: str) -> np.ndarray:
    return np.column_stack([res.column(method, f"tau_{j}") for j in range(6)])


def fig6(res: ScenarioResult, path: Path, dpi: int = DPI) -> None:
    """Torques of every method, the platform force left, and the forces at E."""
    plt = _plt()
    from matplotlib.lines import Line2D

    t = res.t
    colors = [f"C{j}" for j in range(6)]
    fig, axs = plt.subplots(2, 3, figsize=(15, 7.5), sharex=True)
    panels = (
        (axs[0, 0], "none", "(a) no compensation, J_e^T f_e"),
        (axs[0, 1], "paper", "(b) Eq. 10"),
        (axs[0, 2], "exact", "(c) exact (dotted) and QP (solid)"),
    )
    for ax, method, title in panels:
        tau = _tau(res, method)
        for j in range(6):
            ax.plot(t, tau[:, j], color=colors[j], ls=":" if method == "exact" else "-", lw=1)
        ax.set_title(title, fontsize=10)
        ax.set_ylabel("joint torque [N·m]")
    qp = _tau(res, "qp")
    for j in range(6):
        axs[0, 2].plot(t, qp[:, j], color=colors[j], lw=1.6)
    for sign in (-1, 1):
        axs[0, 2].axhline(sign * res.config.tau_max, color="k", lw=0.8, ls="--")
    joints = [Line2D([], [], color=colors[j], label=f"τ{j + 1}") for j in range(6)]
    axs[0, 0].legend(handles=joints, fontsize=7, ncol=3)
    axs[0, 1].legend(handles=joints, fontsize=7, ncol=3)
    axs[0, 2].legend(
        handles=[
            Line2D([], [], color="gray", ls=":", label="exact"),
            Line2D([], [], color="gray", lw=1.6, label="QP"),
            Line2D([], [], color="k", ls="--", lw=0.8, label=f"±{res.config.tau_max:g} N·m limit"),
        ],
        fontsize=7,
    )
    # (d) |s|: Eq. 10's and exact's are ~0 throughout, so each zero line gets its own
    # width and style and stays visible under the others.
    styles = (
        ("none", dict(color="k", lw=1.2)),
        ("paper", dict(color="tab:red", lw=4, alpha=0.35)),
        ("exact", dict(color="tab:orange", lw=2, ls="--")),
        ("qp", dict(color="tab:green", lw=1.2)),
    )
    for m, style in styles:
        s = np.hypot(res.column(m, "s_x"), res.column(m, "s_y"))
        axs[1, 0].plot(t, s, label=m, **style)
    axs[1, 0].set_title("(d) platform force the arms leave, |s|", fontsize=10)
    axs[1, 0].set_ylabel("force at B [N]")
    axs[1, 0].legend(fontsize=7)
    # The bookkeeping, the QP and exact coincide with f_e: wide translucent lines under thin ones.
    at_e = (
        (
            "paper",
            "fe_paper",
            {"color": "tab:red", "lw": 5, "alpha": 0.3},
            "Eq. 10, paper bookkeeping (J_e^T)^+ τ",
        ),
        ("qp", "w_e", {"color": "tab:green", "lw": 2.5, "alpha": 0.6}, "QP, audited w_e"),
        ("exact", "w_e", {"color": "k", "lw": 1.2, "ls": ":"}, "exact, audited w_e (= task f_e)"),
        (
            "paper",
            "w_e",
            {"color": "tab:red", "lw": 1.2, "ls": "--"},
            "Eq. 10, audited contact w_e",
        ),
    )
    for ax, comp in ((axs[1, 1], "x"), (axs[1, 2], "y")):
        for method, prefix, style, label in at_e:
            ax.plot(t, res.column(method, f"{prefix}_{comp}"), label=label, **style)
        ax.set_title(
            f"({'e' if comp == 'x' else 'f'}) task force at E, {comp} component", fontsize=10
        )
        ax.set_ylabel(f"f_{comp} [N]")
        ax.legend(fontsize=7)
    for ax in axs[1]:
        ax.set_xlabel("time [s]")
    fig.suptitle("Fig. 6: torques and the wrenches they really deliver (statics audit)")
    _save(fig, path, dpi)


def fig7(
    sweep: Sequence[dict[str, float]],
    path: Path,
    spread: Sequence[dict[str, float]] | None = None,
    dpi: int = DPI,
) -> None:
    """Size-factor sweep: task torque against added torque; bands over seeds if given."""
    plt = _plt()
    f = [s["size_factor"] for s in sweep]
    fig, ax = plt.subplots(figsize=(7, 4.8))
    curves = (
        ("task_tau_mean", "k", "o-", "task torque J_e^T f_e (mean)"),
        ("paper_added_mean", "tab:red", "o-", "added by Eq. 10 (mean)"),
        ("exact_added_mean", "tab:orange", "s--", "added by exact (mean)"),
    )
    for key, color, style, label in curves:
        ax.plot(f, [s[key] for s in sweep], style, color=color, label=f"{label}, main seed")
        if spread:
            by_size = [[r[key] for r in spread if r["size_factor"] == x] for x in f]
            lo, hi = [min(v) for v in by_size], [max(v) for v in by_size]
            ax.fill_between(f, lo, hi, color=color, alpha=0.15, lw=0)
    if spread:
        n = len({r["seed"] for r in spread})
        ax.fill_between([], [], [], color="gray", alpha=0.15, label=f"range over {n} seeds")
    ax.set_xlabel("size factor [-]")
    ax.set_ylabel("mean |torque| [N·m]")
    ax.set_title("Fig. 7: size effect")
    ax.legend(fontsize=8)
    _save(fig, path, dpi)


def fig_thrust(res: ScenarioResult, path: Path, dpi: int = DPI) -> None:
    """Thrust the vehicle would need against the arms' added internal torque."""
    plt = _plt()
    t = res.t
    thrust = res.column("thrusters", "thrust_force")
    added = {m: res.column(m, "added_tau_max_abs") for m in ("paper", "exact")}
    fig, ax1 = plt.subplots(figsize=(9, 5.2))
    ax1.plot(t, thrust, "k", label="thrust force |f| the vehicle needs alone [N]")
    ax1.set_ylabel("thrust force [N]")
    ax1.set_xlabel("time [s]")
    ax2 = ax1.twinx()
    ax2.plot(t, added["paper"], "r", label="Eq. 10: max |added joint torque| [N·m]")
    ax2.plot(t, added["exact"], color="tab:orange", label="exact: max |added joint torque| [N·m]")
    ax2.set_ylabel("max |added joint torque| [N·m]")
    # One baseline: both axes start at zero, each with head room.
    ax1.set_ylim(0.0, 1.1 * float(thrust.max()))
    ax2.set_ylim(0.0, 1.1 * float(max(a.max() for a in added.values())))
    k = int(np.argmax(thrust))
    ax1.annotate(
        f"{thrust[k]:.0f} N",
        (t[k], thrust[k]),
        xytext=(0, 6),
        textcoords="offset points",
        ha="center",
        fontsize=8,
    )
    for m, color in (("paper", "r"), ("exact", "tab:orange")):
        k = int(np.argmax(added[m]))
        ax2.annotate(
            f"{added[m][k]:.1f} N·m",
            (t[k], added[m][k]),
            xytext=(0, 6),
            textcoords="offset points",
            ha="center",
            fontsize=8,
            color=color,
        )
    lines = ax1.get_lines() + ax2.get_lines()
    fig.subplots_adjust(left=0.08, right=0.92, top=0.92, bottom=0.3)
    fig.legend(
        lines,
        [ln.get_label() for ln in lines],
        fontsize=8,
        loc="lower center",
        ncol=2,
        bbox_to_anchor=(0.5, 0.1),
        frameon=False,
    )
    ax1.set_title("Thrust against internal torque")
    caption = (
        f"Peaks: thrust {thrust.max():.0f} N if the vehicle cancels the current alone; "
        f"added joint torque {added['paper'].max():.1f} N·m with Eq. 10 (which loads the "
        f"task contact) or {added['exact'].max():.1f} N·m with the exact torque (which "
        "delivers the task wrench)."
    )
    fig.text(0.5, 0.015, "\n".join(textwrap.wrap(caption, 110)), ha="center", fontsize=8)
    _save(fig, path, dpi, layout=False)


def write_figures(
    res: ScenarioResult,
    sweep: Sequence[dict[str, float]] | None,
    out: Path,
    spread: Sequence[dict[str, float]] | None = None,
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
        fig7(sweep, out / "fig7_size_sweep.png", spread)
        paths.append(out / "fig7_size_sweep.png")
    return paths
