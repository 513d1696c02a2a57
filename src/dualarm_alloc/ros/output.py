"""What ``dualarm-alloc replay`` writes: a CSV, figures and a report of a replayed recording."""

from __future__ import annotations

import csv
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from .replay import ReplayResult

__all__ = ["write_replay_csv", "write_replay_figures", "write_replay_report"]

AXES6 = ("fx", "fy", "fz", "mx", "my", "mz")
AXES3 = ("fx", "fy", "mz")


def _axes(d: int) -> tuple[str, ...]:
    return AXES6 if d == 6 else AXES3


def write_replay_csv(result: ReplayResult, names: Sequence[str], path: Path) -> None:
    """One row per sample: t, q, tau, f_e, the audit's w_e, s, the status."""
    rec = result.recording
    ax = _axes(rec.f_e.shape[1])
    cols = ["t", "stamp_ns", *(f"q_{n}" for n in names), *(f"tau_{n}" for n in names)]
    for w in ("f_e", "w_e_audit", "s", "w_d"):
        cols += [f"{w}_{a}" for a in ax]
    cols.append("status")
    with open(path, "w", newline="", encoding="utf-8") as fh:
        writer = csv.writer(fh)
        writer.writerow(cols)
        for r in range(len(rec.t)):
            writer.writerow(
                [f"{rec.t[r]:.9f}", int(rec.stamps[r])]
                + [f"{v:.9g}" for v in rec.q[r]]
                + [f"{v:.9g}" for v in result.tau[r]]
                + [f"{v:.9g}" for w in (rec.f_e, result.w_e, result.s, rec.w_d) for v in w[r]]
                + [str(result.status[r])]
            )


def write_replay_figures(result: ReplayResult, names: Sequence[str], out: Path) -> list[Path]:
    """``replay_torques.png`` (each joint's torque over its limit) and ``replay_wrench.png``."""
    from ..scenario.figures import _plt, _save

    plt = _plt()
    rec = result.recording
    paths = []
    fig, ax = plt.subplots(figsize=(8, 4), constrained_layout=True)
    scale = np.ones(len(names)) if result.limit is None else np.asarray(result.limit, dtype=float)
    for j, name in enumerate(names):
        ax.plot(rec.t, result.tau[:, j] / scale[j], lw=1, label=name)
    if result.limit is not None:
        for y in (-1, 1):
            ax.axhline(y, color="k", lw=0.8, ls="--")
        ax.set_ylabel("tau / limit")
    else:
        ax.set_ylabel("tau [N·m, N]")
    ax.set_xlabel("t [s]")
    ax.set_title(f"Allocated torques ({result.method}) along the recording")
    ax.legend(fontsize=6, ncol=2, loc="upper right")
    paths.append(out / "replay_torques.png")
    _save(fig, paths[-1], dpi=120, layout=False)  # constrained layout
    fig, ax = plt.subplots(figsize=(8, 4), constrained_layout=True)
    ax.plot(rec.t, np.linalg.norm(result.w_e - rec.f_e, axis=1), label="|w_e (audit) - f_e|")
    ax.plot(rec.t, np.linalg.norm(result.s, axis=1), label="|s| left to the vehicle")
    ax.plot(rec.t, np.linalg.norm(rec.f_e, axis=1), ls=":", label="|f_e|")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("[N, N·m]")
    ax.set_title("The statics audit along the recording")
    ax.legend()
    paths.append(out / "replay_wrench.png")
    _save(fig, paths[-1], dpi=120, layout=False)  # constrained layout
    return paths


def write_replay_report(result: ReplayResult, path: Path, figures: Sequence[Path],
                        settings: str, bag: Path | None) -> None:  # fmt: skip
    """A Markdown report: the recording, the peaks, the status counts, the figures."""
    rec = result.recording
    N = len(rec.t)
    span = float(rec.t[-1]) if N > 1 else 0.0
    task = np.linalg.norm(result.w_e - rec.f_e, axis=1)
    left = np.linalg.norm(result.s, axis=1)
    statuses, counts = np.unique(np.asarray(result.status).astype(str), return_counts=True)
    ratio = (
        "-"
        if result.limit is None
        else f"{float((np.abs(result.tau) / np.asarray(result.limit)).max()):.3f}"
    )
    lines = [
        "# A recorded motion through the allocator and the statics audit",
        "",
        settings,
        "",
        f"{N} samples over {span:.3g} s from `{rec.source}`"
        + (f"; ignored joints: {', '.join(rec.ignored)}" if rec.ignored else "")
        + ".",
        "",
        "| method | feedforward | max abs(w_e - f_e) [N] | max abs(s) [N] | max tau / limit "
        "| allocation + audit [s] | x real time |",
        "|---|---|---|---|---|---|---|",
        f"| {result.method} | {result.feedforward} | {task.max():.3g} | {left.max():.3g} | "
        f"{ratio} | {result.elapsed:.3f} | "
        f"{(span / result.elapsed if result.elapsed > 0 else float('inf')):.0f} |",
        "",
        "Status per sample: "
        + ", ".join(f"{s} {c}" for s, c in zip(statuses, counts, strict=True)) + ".",
        "",
    ]  # fmt: skip
    if bag is not None:
        lines += [f"The allocated torques as a bag, stamped like the recording: `{bag}`.", ""]
    for f in figures:
        lines += [f"![{f.stem}]({f.name})", ""]
    path.write_text("\n".join(lines), encoding="utf-8")
