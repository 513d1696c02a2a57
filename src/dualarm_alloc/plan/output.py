"""What ``dualarm-alloc plan`` writes: a CSV of both motions, figures and a report."""

from __future__ import annotations

import csv
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from .._validate import FloatArray
from .planar import PlannedMotion

__all__ = ["write_plan_csv", "write_plan_figures", "write_plan_report"]


def _spatial(p: PlannedMotion) -> bool:
    return bool(p.poses.ndim == 3)  # the UVMS's tool poses are (N, 4, 4)


def _x_b(p: PlannedMotion, q: FloatArray) -> FloatArray:
    """B's pose along ``q``: planar ``(x, y, theta)``; the UVMS ``(p, rotation vector)``."""
    from ..batch import batch_kinematics

    if _spatial(p):
        return np.array([p.robot.kinematics(qk).x_b for qk in q])
    out: FloatArray = batch_kinematics(p.robot, q, nullspace=False)["x_b"]
    return out


def _peaks(p: PlannedMotion, planned: bool = True) -> tuple[FloatArray, str]:
    """The objective's load at each step (the peak over the joints or thrusters), its label."""
    if p.objective == "thrust":
        u = p.thrust if planned else p.baseline_thrust
        assert u is not None
        return np.abs(u).max(axis=1), "max |u| over the thrusters [N]"
    tau = p.tau if planned else p.baseline_tau
    return np.abs(tau).max(axis=1), "max |tau*| over the joints [N·m]"


def write_plan_csv(p: PlannedMotion, path: Path) -> None:
    """One row per knot and motion (``planned``, ``min-change``): q, B's pose, tau, w_d, u.

    ``u``: the UVMS's thrust, where it has one.
    """
    n = p.q.shape[1]
    if _spatial(p):
        pose = ["x_b", "y_b", "z_b", "rx_b", "ry_b", "rz_b"]
        wrench = ["w_d_fx", "w_d_fy", "w_d_fz", "w_d_mx", "w_d_my", "w_d_mz"]
    else:
        pose, wrench = ["x_b", "y_b", "theta_b"], ["w_d_x", "w_d_y", "w_d_m"]
    m = 0 if p.thrust is None else p.thrust.shape[1]
    cols = ["t", "motion", *(f"q_{j}" for j in range(n)), *pose,
            *(f"tau_{j}" for j in range(n)), *wrench, *(f"u_{i}" for i in range(m))]  # fmt: skip
    with open(path, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(cols)
        none = np.zeros((len(p.t), 0))
        motions = (
            ("planned", p.q, p.tau, p.w_d, none if p.thrust is None else p.thrust),
            ("min-change", p.baseline_q, p.baseline_tau, p.baseline_w_d,
             none if p.baseline_thrust is None else p.baseline_thrust),
        )  # fmt: skip
        for name, q, tau, wd, u in motions:
            xb = _x_b(p, q)
            for k in range(len(p.t)):
                w.writerow([f"{p.t[k]:.6g}", name, *(f"{v:.12g}" for v in q[k]),
                            *(f"{v:.9g}" for v in xb[k]), *(f"{v:.9g}" for v in tau[k]),
                            *(f"{v:.9g}" for v in wd[k]),
                            *(f"{v:.9g}" for v in u[k])])  # fmt: skip


def write_plan_figures(p: PlannedMotion, out: Path, limit: float | None = None,
                       hindsight: PlannedMotion | None = None) -> list[Path]:  # fmt: skip
    """``plan_path.png``, ``plan_torque.png`` and ``plan_convergence.png``.

    For the objective ``"thrust"``, ``plan_thrust.png`` instead of ``plan_torque.png``.

    With ``hindsight`` (the plan made knowing the whole current, beside a receding
    horizon's), its path and torque are drawn too.
    """
    name = "planned" if p.horizon is None else f"receding {p.horizon:g} s"
    from ..scenario.figures import _plt, _save

    plt = _plt()
    paths = []
    xb, xb0 = _x_b(p, p.q), _x_b(p, p.baseline_q)
    if _spatial(p):
        paths.append(_spatial_path(p, xb, xb0, out, name))
        return [*paths, *_load_and_convergence(p, out, name, limit, hindsight)]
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
    return [*paths, *_load_and_convergence(p, out, name, limit, hindsight)]


def _spatial_path(p: PlannedMotion, xb: FloatArray, xb0: FloatArray, out: Path,
                  name: str) -> Path:  # fmt: skip
    """The UVMS's B seen from above and from the side (the clamp frame's axes)."""
    from ..scenario.figures import _plt, _save

    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(9, 4.2), constrained_layout=True)
    tool = p.poses[:, :3, 3]
    for ax, (i, j) in zip(axes, ((0, 1), (0, 2)), strict=True):
        ax.plot(xb0[:, i], xb0[:, j], "k--", label="B, minimum-change")
        ax.plot(xb[:, i], xb[:, j], "C0-", label=f"B, {name}")
        ax.plot(tool[:, i], tool[:, j], "C3:", label="E, the task's path")
        ax.plot([0], [0], "ks", label="O, the clamp")
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel("xyz"[i] + " [m]")
        ax.set_ylabel("xyz"[j] + " [m]")
    axes[0].set_title("Where the vehicle goes: from above")
    axes[1].set_title("from the side")
    axes[0].legend(fontsize=8)
    path = out / "plan_path.png"
    _save(fig, path, dpi=120, layout=False)  # constrained layout
    return path


def _load_and_convergence(p: PlannedMotion, out: Path, name: str, limit: float | None,
                          hindsight: PlannedMotion | None) -> list[Path]:  # fmt: skip
    """The objective's load along the task for both motions, and the solver's convergence."""
    from ..scenario.figures import _plt, _save

    plt = _plt()
    paths = []
    fig, ax = plt.subplots(figsize=(7, 3.8), constrained_layout=True)
    base, label = _peaks(p, planned=False)
    ax.plot(p.t, base, "k--", label="minimum-change")
    ax.plot(p.t, _peaks(p)[0], "C0-", label=name)
    if hindsight is not None:
        ax.plot(hindsight.t, _peaks(hindsight)[0], "C2-", lw=0.9, label="hindsight")
    if limit is not None:
        ax.axhline(limit, color="C3", lw=0.8, label="QP limit")
    ax.set_xlabel("t [s]")
    ax.set_ylabel(label)
    thrust = p.objective == "thrust"
    ax.set_title("The QP's peak thrust along the task (eight thrusters)" if thrust else
                 "The exact allocation's peak torque along the task")  # fmt: skip
    ax.legend()
    paths.append(out / ("plan_thrust.png" if thrust else "plan_torque.png"))
    _save(fig, paths[-1], dpi=120, layout=False)  # constrained layout
    fig, ax = plt.subplots(figsize=(5.5, 3.5), constrained_layout=True)
    ax.plot(np.arange(1, len(p.history) + 1), p.history, "C0.-")
    if p.objective != "capability" and p.objective != "thrust":  # the knots' own measure
        ax.axhline(p.baseline_value, color="k", ls="--")
    ax.set_xlabel("SLSQP iteration")
    ax.set_ylabel({"effort": "effort [N²·m²·s]", "thrust": "peak |u| at the knots [N]"}.get(
        p.objective, "peak |tau*| [N·m]"))  # fmt: skip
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
    unit = {"peak_torque": "N·m", "capability": "N", "effort": "N²·m²·s",
            "thrust": "N"}[p.objective]  # fmt: skip
    lines = [
        "# The self-motion planned for the least "
        + ("thrust" if p.objective == "thrust" else "torque"),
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
        *(["Every knot of the plan is closed (the tool on its pose, the clamp at O); B's "
           "speed and acceleration and the vehicle's angular rate and acceleration are within "
           "their bounds, every joint within the URDF's position limits and the clamping "
           "arm off its singularities. The thrust is the QP's with the eight thrusters within "
           "the URDF's effort limits, under the hull's Fossen damping (the current and the "
           "vehicle's own motion) at every step of the scenario: the same run as "
           "`run_spatial` on the minimum-change motion"
           + (", every step's allocation carrying the motion's inertial load (the arms, the "
              "vehicle and its added mass: `run_spatial(dynamic=True)`)."
              if p.feedforward == "dynamic" else ".")] if _spatial(p) else [
           "Every knot of the plan is closed (the tool on its path, the clamp at O), B's "
           "speed and acceleration and the yaw's are within their bounds, and each arm stays "
           "within its reach; the torques are the exact allocation under the current's drag "
           "at the planned pose of the hull"
           + (", each carrying the motion's inertial load (the arms, the vehicle and its "
              "added mass)." if p.feedforward == "dynamic" else ".")]),
        "",
    ]  # fmt: skip
    for f in figures:
        lines += [f"![{f.stem}]({f.name})", ""]
    path.write_text("\n".join(lines), encoding="utf-8")
