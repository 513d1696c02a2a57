"""How the static allocation stops being enough as the task speeds up.

:func:`speed_study` runs the scenario (:func:`~dualarm_alloc.sim.simulate`) at
several task durations, each with the dynamic and the static feedforward, and
measures while the path is traversed: the vehicle's peak drift and the peak
contact-wrench error ``|w_e - f_e| / (|f_e| + |w_d|)``. :func:`write_speed`
writes them as a CSV, a figure and a Markdown table.
"""

from __future__ import annotations

import csv
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .. import _validate as check
from ..exceptions import InputError
from .result import SimResult

__all__ = ["SpeedRow", "speed_study", "speed_window", "write_speed"]

#: The paper's arc (and the plate circle) take this long [s].
BASE_DURATION = 10.0
#: The start's transient the measure leaves out, at most [s] (half a fast task at most).
SETTLE = 0.5


@dataclass(frozen=True)
class SpeedRow:
    """One run of the study.

    Attributes
    ----------
    task_duration : float
        How long the path took [s].
    speed : float
        Times the paper's speed (``10 s / task_duration``).
    feedforward : str
        ``"dynamic"`` or ``"static"``.
    drift_mm : float
        The vehicle's peak drift from its plan while the path is traversed [mm].
    wrench_error : float
        The peak of ``|w_e - f_e| / (|f_e| + |w_d|)`` then.
    pd_torque : float
        The joint PD's peak torque then [N·m]: how hard it fights.
    """

    task_duration: float
    speed: float
    feedforward: str
    drift_mm: float
    wrench_error: float
    pd_torque: float


def speed_window(r: SimResult, task_duration: float) -> Any:
    """The recorded steps while the path is traversed, after the start's transient."""
    return (r.t > min(SETTLE, 0.5 * task_duration)) & (r.t < task_duration)


def _row(r: SimResult, task_duration: float) -> SpeedRow:
    a = speed_window(r, task_duration)
    if not np.any(a):
        raise InputError("durations", f"{task_duration:g} s leaves no recorded step to measure")
    err = np.linalg.norm(r.w_e - r.f_e, axis=1)
    scale = np.linalg.norm(r.f_e, axis=1) + np.linalg.norm(r.w_d, axis=1)
    return SpeedRow(
        task_duration, BASE_DURATION / task_duration, r.feedforward,
        1e3 * float(r.drift[a].max()), float((err[a] / scale[a]).max()),
        float(np.abs(r.tau_pd[a]).max()),
    )  # fmt: skip


def speed_study(
    robot: Any = None,
    durations: Sequence[float] = (10.0, 5.0, 2.0, 1.0, 0.5),
    *,
    method: str = "exact",
    seed: int = 0,
    dt: float = 1e-3,
    progress: Callable[[str, int, int], None] | None = None,
    **options: Any,
) -> list[SpeedRow]:
    """The scenario at each task duration, with the dynamic and the static feedforward.

    Each run lasts its task (the robot stops at the path's end, which is not
    measured). ``progress(label, done, total)`` is told of each run's steps.

    Raises
    ------
    InputError
        For an empty or non-positive ``durations``.
    """
    from .run import simulate

    ds = [check.scalar("durations", d, positive=True) for d in durations]
    if not ds:
        raise InputError("durations", "give at least one task duration")
    rows = []
    for T in ds:
        for ff in ("dynamic", "static"):
            label = f"{T:g} s {ff}"
            tick = None if progress is None else (lambda a, b, _l=label: progress(_l, a, b))
            r = simulate(robot, method, duration=T, dt=dt, seed=seed, task_duration=T,
                         feedforward=ff, progress=tick, **options)  # fmt: skip
            rows.append(_row(r, T))
    return rows


def write_speed(
    rows: Sequence[SpeedRow], out: Path, figures: bool = True
) -> tuple[Path, list[Path], list[str]]:
    """``speed.csv``, the figure ``speed.png`` and the report's lines of a study."""
    csv_path = out / "speed.csv"
    with open(csv_path, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(["task_duration", "speed", "feedforward", "drift_mm", "wrench_error",
                    "pd_torque"])  # fmt: skip
        for r in rows:
            w.writerow([f"{r.task_duration:g}", f"{r.speed:g}", r.feedforward, f"{r.drift_mm:.6g}",
                        f"{r.wrench_error:.6g}", f"{r.pd_torque:.6g}"])  # fmt: skip
    lines = [
        "## Static against dynamic feedforward, as the task speeds up",
        "",
        "The same path traversed faster (10 s is the paper's speed); peaks while it is "
        f"traversed, after the first {SETTLE:g} s (half the task at most). The wrench error "
        "is |w_e - f_e| / (|f_e| + |w_d|).",
        "",
        "| task [s] | speed | drift, dynamic [mm] | drift, static [mm] | wrench error, dynamic "
        "| wrench error, static | PD torque, dynamic [N·m] | PD torque, static [N·m] |",
        "|---|---|---|---|---|---|---|---|",
    ]
    by = {(r.task_duration, r.feedforward): r for r in rows}
    durations = sorted({r.task_duration for r in rows}, reverse=True)
    for T in durations:
        d, s = by.get((T, "dynamic")), by.get((T, "static"))
        if d is None or s is None:
            continue
        lines.append(
            f"| {T:g} | {d.speed:g}x | {d.drift_mm:.3f} | {s.drift_mm:.3f} | "
            f"{100 * d.wrench_error:.2f} % | {100 * s.wrench_error:.2f} % | "
            f"{d.pd_torque:.2f} | {s.pd_torque:.2f} |"
        )
    paths: list[Path] = []
    if figures:
        from ..scenario.figures import _plt, _save

        plt = _plt()
        fig, axes = plt.subplots(1, 2, figsize=(9, 3.6))
        for ff, style in (("dynamic", "o-"), ("static", "s--")):
            rs = sorted((r for r in rows if r.feedforward == ff), key=lambda r: r.speed)
            sp = [r.speed for r in rs]
            axes[0].loglog(sp, [max(r.drift_mm, 1e-6) for r in rs], style, label=ff)
            axes[1].loglog(sp, [max(100 * r.wrench_error, 1e-6) for r in rs], style, label=ff)
        axes[0].set_ylabel("peak drift at B [mm]")
        axes[1].set_ylabel("peak |w_e - f_e| / (|f_e| + |w_d|) [%]")
        for ax in axes:
            ax.set_xlabel("speed [x the paper's]")
            ax.legend()
        fig.suptitle("Where the static allocation stops being enough")
        p = out / "speed.png"
        _save(fig, p, dpi=120)
        paths.append(p)
        lines += ["", f"![speed]({p.name})"]
    return csv_path, paths, lines
