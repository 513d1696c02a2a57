"""The planner's goals of one run: the self-motion against the minimum-change motion.

``python -m benchmarks.plan [--out DIR] [--seeds 10]`` plans the paper's
scenario (101 knots, B within 0.1 m/s and 0.05 m/s², a free start) for each
current seed: for the peak torque of the exact allocation and for the QP's
capability within 40 N·m; then, with the start kept where the robot is, for the
peak torque on a receding horizon (2 s ahead, replanned every 0.5 s, under the
current's forecast) and with hindsight. It writes ``plan.md`` and ``plan.json``:

- the peak torque's reduction against the minimum-change motion, its median
  over the seeds (goal >= 40 %) and whether it is ever higher (goal: never);
- the seeds whose QP within 40 N·m compensates at every knot (goal >= 8 of
  10; the minimum-change motion's, beside it);
- the planning's wall time against the task's own 10 s (goal < 10 s);
- the receding horizon's realised peak against the plan made with hindsight
  (goal: within 15 %, median over the seeds);
- the UVMS's plate circle (201 steps, planned on 51 knots, the same bounds,
  the start kept) for the peak thrust of its eight thrusters, judged by the QP
  within the URDF's effort limits on every step, on ``--uvms-seeds`` current
  seeds (goal: at least 30 % lower than on the minimum-change motion, on every
  seed); planned and judged with the statics, and again with the robot in
  motion (``feedforward="dynamic"``: the vehicle's inertia and added mass); and
  on a receding horizon (2 s ahead, replanned every 1 s, under the 3-D current's
  forecast), recorded against its plan with hindsight.
"""

from __future__ import annotations

import sys
import time
from typing import Any

import numpy as np

__all__ = ["main", "plan_goals"]


def plan_goals(seeds: int = 10, uvms_seeds: int = 3) -> dict[str, Any]:
    """Both objectives on ``seeds`` current seeds, the UVMS's thrust on ``uvms_seeds``."""
    from dualarm_alloc.plan import plan_motion
    from dualarm_alloc.scenario import ScenarioConfig
    from dualarm_alloc.scenario.spatial import SpatialConfig

    uvms = []
    for seed in range(uvms_seeds):
        for ff in ("static", "dynamic"):
            u = plan_motion(SpatialConfig(seed=seed), objective="thrust", feedforward=ff)
            uvms.append(_uvms_row(seed, ff, u))
            print(f"uvms seed {seed} ({ff}): peak thrust {u.baseline_value:.1f} -> "
                  f"{u.value:.1f} N ({u.status}, {u.elapsed:.0f} s)", file=sys.stderr)  # fmt: skip
        hindsight = uvms[-2]["plan"]  # the static plan's, made with the whole current known
        u = plan_motion(SpatialConfig(seed=seed), objective="thrust", horizon=2.0,
                        replan_every=1.0)  # fmt: skip
        uvms.append({**_uvms_row(seed, "static, receding 2 s every 1 s", u),
                     "hindsight": hindsight})  # fmt: skip
        print(f"uvms seed {seed} (receding): peak thrust {u.baseline_value:.1f} -> "
              f"{u.value:.1f} N ({u.status}, {u.elapsed:.0f} s; hindsight {hindsight:.1f})",
              file=sys.stderr)  # fmt: skip

    rows = []
    for seed in range(seeds):
        cfg = ScenarioConfig(steps=101, seed=seed)
        p = plan_motion(cfg, start="free")
        c = plan_motion(cfg, objective="capability", limits=40.0, start="free")
        h = plan_motion(cfg)  # the start kept, as a controller starts where the robot is
        r = plan_motion(cfg, horizon=2.0, replan_every=0.5)
        rows.append({
            "seed": seed, "peak_base": p.baseline_value, "peak_plan": p.value,
            "reduction": p.improvement, "peak_s": p.elapsed, "peak_status": p.status,
            "left_base": c.baseline_value, "left_plan": c.value, "cap_s": c.elapsed,
            "cap_status": c.status, "rh_plan": r.value, "rh_s": r.elapsed, "rh_status": r.status,
            "rh_hindsight": h.value, "rh_ratio": r.value / h.value,
        })  # fmt: skip
        print(f"seed {seed}: peak {p.baseline_value:.1f} -> {p.value:.1f} N·m "
              f"({p.elapsed:.1f} s); left {c.baseline_value:.1f} -> {c.value:.2g} N "
              f"({c.elapsed:.1f} s); receding {r.value:.1f} N·m ({r.elapsed:.1f} s)",
              file=sys.stderr)  # fmt: skip
    return {"rows": rows, "uvms": uvms}


def _uvms_row(seed: int, allocation: str, u: Any) -> dict[str, Any]:
    """A UVMS plan's row: its thrust against the minimum change's, and B on the judged steps."""
    pb = np.array([u.robot.kinematics(q).p_b for q in u.q])
    dt = float(u.t[1] - u.t[0])
    return {"seed": seed, "feedforward": allocation, "base": u.baseline_value, "plan": u.value,
            "reduction": u.improvement, "s": u.elapsed, "status": u.status,
            "iterations": u.iterations,
            "speed": float(np.linalg.norm(np.diff(pb, axis=0), axis=1).max() / dt),
            "accel": float(np.linalg.norm(np.diff(pb, 2, axis=0), axis=1).max() / dt**2),
            "travel": float(np.linalg.norm(pb[-1] - pb[0]))}  # fmt: skip


def report(r: dict[str, Any]) -> str:
    """The Goals table (Markdown)."""
    rows = r["rows"]
    red = np.array([x["reduction"] for x in rows])
    higher = sum(x["peak_plan"] > x["peak_base"] + 1e-9 for x in rows)
    comp = sum(x["left_plan"] <= 1e-6 for x in rows)
    comp0 = sum(x["left_base"] <= 1e-6 for x in rows)
    times = np.array([x["peak_s"] for x in rows] + [x["cap_s"] for x in rows])
    ratio = np.array([x["rh_ratio"] for x in rows])
    n = len(rows)
    uv = r.get("uvms", [])
    uvms_goal = []
    for ff, how in (("static", "the statics"), ("dynamic", "the robot in motion")):
        of = [x for x in uv if x.get("feedforward", "static") == ff]
        if not of:
            continue
        ured = np.array([x["reduction"] for x in of])
        uvms_goal.append(
            f"| UVMS plate circle: peak thrust (eight thrusters, the QP on 201 steps), {how} | "
            f">= 30 % lower, every seed | {100 * ured.min():.1f} % lowest, "
            f"{100 * np.median(ured):.1f} % median over {len(of)} seeds | "
            f"{'met' if ured.min() >= 0.3 else 'missed'} |"
        )
    lines = [
        "# Planner benchmark: the self-motion against the minimum-change motion",
        "",
        f"Generated {time.strftime('%Y-%m-%d %H:%M')} by `python -m benchmarks.plan`: the "
        f"paper's scenario, 101 knots, B within 0.1 m/s and 0.05 m/s², free start, seeds "
        f"0-{n - 1}.",
        "",
        "| goal | target | measured | verdict |",
        "|---|---|---|---|",
        f"| peak torque, median reduction | >= 40 % | {100 * np.median(red):.1f} % (range "
        f"{100 * red.min():.1f}-{100 * red.max():.1f} %) | "
        f"{'met' if np.median(red) >= 0.4 else 'missed'} |",
        f"| peak torque never higher | 0 seeds | {higher} | "
        f"{'met' if higher == 0 else 'missed'} |",
        f"| QP within 40 N·m compensates at every knot | >= 8 of 10 | {comp} of {n} "
        f"(minimum-change: {comp0} of {n}) | {'met' if comp >= 0.8 * n else 'missed'} |",
        f"| planning time for the 10 s task | < 10 s | median {np.median(times):.1f} s, max "
        f"{times.max():.1f} s | {'met' if times.max() < 10 else 'missed'} |",
        f"| receding horizon (2 s, every 0.5 s) against hindsight, start kept | within 15 %, "
        f"median | "
        f"{100 * (np.median(ratio) - 1):+.1f} % (range {100 * (ratio.min() - 1):+.1f} to "
        f"{100 * (ratio.max() - 1):+.1f} %) | {'met' if np.median(ratio) <= 1.15 else 'missed'} |",
        *uvms_goal,
        *_uvms_receding(uv),
        "",
        "| seed | peak min-change [N·m] | peak planned [N·m] | reduction | time [s] | "
        "left by the QP min-change [N] | planned [N] | time [s] | start kept: hindsight "
        "[N·m] | receding [N·m] | time [s] |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for x in rows:
        lines.append(
            f"| {x['seed']} | {x['peak_base']:.1f} | {x['peak_plan']:.1f} | "
            f"{100 * x['reduction']:.1f} % | {x['peak_s']:.1f} | {x['left_base']:.1f} | "
            f"{x['left_plan']:.2g} | {x['cap_s']:.1f} | {x['rh_hindsight']:.1f} | "
            f"{x['rh_plan']:.1f} "
            f"({x['rh_status']}) | {x['rh_s']:.0f} |"
        )
    if uv:
        head = ("| UVMS seed | allocation | peak thrust min-change [N] | planned [N] | "
                "reduction | status | ")  # fmt: skip
        lines += ["", head + "SLSQP iterations | time [s] | B's largest speed on the 201 "
                  "steps [m/s] | acceleration [m/s²] | start to end [m] |",
                  "|---|---|---|---|---|---|---|---|---|---|---|"]  # fmt: skip
        lines += [f"| {x['seed']} | {x.get('feedforward', 'static')} | {x['base']:.1f} | "
                  f"{x['plan']:.1f} | "
                  f"{100 * x['reduction']:.1f} % | {x['status']} | {x['iterations']} | "
                  f"{x['s']:.0f} | {x['speed']:.3f} | {x['accel']:.3f} | "
                  f"{x['travel']:.2f} |" for x in uv]  # fmt: skip
        lines += [
            "",
            "The vehicle is bounded on the 51 knots (0.1 m/s, 0.05 m/s²); the spline "
            "between them, closed at every step, is what the speeds above measure. 'dynamic': "
            "planned and judged with every step's inertial load (the vehicle's inertia and "
            "added mass), against the minimum-change motion judged the same way.",
        ]
    return "\n".join([*lines, ""])


def _uvms_receding(uv: list[dict[str, Any]]) -> list[str]:
    """The Goals row of the UVMS's receding horizon against its plan with hindsight (recorded)."""
    rh = [x for x in uv if "hindsight" in x]
    if not rh:
        return []
    gap = np.array([x["plan"] / x["hindsight"] - 1 for x in rh])
    kept = sum(x["status"] in ("optimal", "improved") for x in rh)
    return [
        f"| UVMS plate circle: receding horizon (2 s, every 1 s) against hindsight, start "
        f"kept, the default bounds | recorded | {100 * np.median(gap):+.1f} % median (range "
        f"{100 * gap.min():+.1f} to {100 * gap.max():+.1f} %); within the bounds and below the "
        f"minimum change on {kept} of {len(rh)} seeds | - |"
    ]


def main(argv: list[str] | None = None) -> int:
    """Run the planner's goals; write plan.md and plan.json into --out."""
    from benchmarks.goals import parser, write_goals

    p = parser("plan", __doc__)
    p.add_argument("--seeds", type=int, default=10, help="current seeds 0..N-1")
    p.add_argument("--uvms-seeds", type=int, default=3, help="the UVMS's current seeds 0..N-1")
    args = p.parse_args(argv)
    return write_goals(args.out, "plan", plan_goals(args.seeds, args.uvms_seeds), report)


if __name__ == "__main__":
    sys.exit(main())
