"""The UVMS's thrust plans in MuJoCo: what a planned motion asks of the thrusters in motion.

``python -m benchmarks.plan_sim [--out DIR] [--seeds 1]`` plans the plate circle
of the shipped UVMS for the least peak thrust twice
(``plan_motion(SpatialConfig(steps=201, seed=s), objective="thrust", feedforward=...)``,
51 knots judged on 201 steps): with the statics (the drag of the current and of
the vehicle's own twist) and with the dynamic allocation (the vehicle's inertia
and added mass too). Each is simulated for 10 s in MuJoCo with the QP and the
eight thrusters within the URDF's effort limits, beside the simulation's own
minimum-change run (the vehicle held still, the tool arm alone moving), with the
dynamic and the static feedforward. It writes ``plan_sim.md`` and ``plan_sim.json``.

Measured over the window from 0.5 s to 0.2 s before the path's end (the run
starts on the plan and the path stops dead at its end): the vehicle's largest
drift from its plan, the largest thrust, and the contact wrench's error against
f_e relative to the largest ``|f_e| + |w_d|`` (median and largest).
"""

from __future__ import annotations

import sys
import time
from typing import Any

import numpy as np

__all__ = ["main", "plan_sim_goals"]

#: The simulated time [s] (the plate circle's 10 s).
DURATION = 10.0
#: The allocations a plan is made with.
PLANS = ("static", "dynamic")


def _run(motion: Any, feedforward: str, seed: int) -> dict[str, Any]:
    from dualarm_alloc.limits import Limits
    from dualarm_alloc.sim import simulate
    from dualarm_alloc.spatial import SpatialDualArm, uvms

    robot = SpatialDualArm.uvms()
    t0 = time.perf_counter()
    r = simulate(robot, "qp", duration=DURATION, seed=seed, motion=motion,
                 feedforward=feedforward, limits=Limits.from_urdf(robot),
                 thrusters=uvms.thrusters())  # fmt: skip
    wall = time.perf_counter() - t0
    w = (r.t >= 0.5) & (r.t <= DURATION - 0.2)
    peak = (np.linalg.norm(r.f_e[:, :3], axis=1) + np.linalg.norm(r.w_d[:, :3], axis=1)).max()
    err = np.linalg.norm((r.w_e - r.f_e)[w, :3], axis=1) / peak
    assert r.u is not None
    return {"drift_mm": 1e3 * float(r.drift[w].max()), "thrust": float(np.abs(r.u[w]).max()),
            "err_median": float(np.median(err)), "err_max": float(err.max()),
            "tau_peak": float(np.abs(r.tau[w]).max()), "wall_s": wall}  # fmt: skip


def plan_sim_goals(seeds: int = 1) -> dict[str, Any]:
    """Per seed: the plan's own value, and the four runs in MuJoCo."""
    from dualarm_alloc.plan import plan_motion
    from dualarm_alloc.scenario.spatial import SpatialConfig

    out = []
    for seed in range(seeds):
        row: dict[str, Any] = {"seed": seed}
        motions: list[tuple[str, Any]] = []
        for planned in PLANS:
            p = plan_motion(SpatialConfig(steps=201, seed=seed), objective="thrust",
                            feedforward=planned)  # fmt: skip
            row[planned] = {"plan": p.value, "base": p.baseline_value, "status": p.status,
                            "plan_s": p.elapsed, "iterations": p.iterations}  # fmt: skip
            print(f"seed {seed} planned with the {planned} allocation: {row[planned]}",
                  file=sys.stderr)  # fmt: skip
            motions.append((planned, p))
        for name, motion in (*motions, ("held", "min_change")):
            for ff in ("dynamic", "static"):
                row[f"{name}_{ff}"] = _run(motion, ff, seed)
                print(f"seed {seed} {name} {ff}: {row[f'{name}_{ff}']}", file=sys.stderr)
        out.append(row)
    return {"rows": out}


def report(r: dict[str, Any]) -> str:
    """The tables (Markdown)."""
    lines = [
        "# The UVMS's thrust plans in MuJoCo",
        "",
        f"Generated {time.strftime('%Y-%m-%d %H:%M')} by `python -m benchmarks.plan_sim`: the "
        "plate circle planned for the least peak thrust on 51 knots (judged on 201 steps), with "
        "the statics and with the dynamic allocation, then "
        f"{DURATION:g} s in MuJoCo with the QP and the eight thrusters within the URDF's effort "
        "limits, against the simulation's minimum-change run (the vehicle held still). Window: "
        "0.5 s to 0.2 s before the end.",
        "",
        "| seed | planned with | peak thrust, plan [N] | its minimum change (all joints) [N] | "
        "status | SLSQP iterations | planning [s] |",
        "|---|---|---|---|---|---|---|",
    ]
    for x in r["rows"]:
        for planned in PLANS:
            p = x[planned]
            lines.append(f"| {x['seed']} | {planned} | {p['plan']:.1f} | {p['base']:.1f} | "
                         f"{p['status']} | {p['iterations']} | {p['plan_s']:.0f} |")  # fmt: skip
    lines += [
        "",
        "| seed | run | feedforward | drift [mm] | peak thrust [N] | f_e error median | "
        "largest | peak torque [N·m] |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for x in r["rows"]:
        for name in (*PLANS, "held"):
            run = "vehicle held (minimum change)" if name == "held" else f"plan ({name})"
            for ff in ("dynamic", "static"):
                m = x[f"{name}_{ff}"]
                lines.append(
                    f"| {x['seed']} | {run} | {ff} | {m['drift_mm']:.3f} | {m['thrust']:.1f} | "
                    f"{100 * m['err_median']:.2f} % | {100 * m['err_max']:.2f} % | "
                    f"{m['tau_peak']:.1f} |"
                )
    lines += [
        "",
        "Errors of f_e are relative to the run's largest |f_e| + |w_d| (force rows). A static "
        "feedforward's low thrust is bought with drift: the vehicle is pushed off its plan.",
    ]
    return "\n".join([*lines, ""])


def main(argv: list[str] | None = None) -> int:
    """Run it; write plan_sim.md and plan_sim.json into --out."""
    from benchmarks.goals import parser, write_goals

    p = parser("plan_sim", __doc__)
    p.add_argument("--seeds", type=int, default=1, help="current seeds 0..N-1")
    args = p.parse_args(argv)
    return write_goals(args.out, "plan_sim", plan_sim_goals(args.seeds), report)


if __name__ == "__main__":
    sys.exit(main())
