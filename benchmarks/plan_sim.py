"""The UVMS's thrust plan in MuJoCo: what the planned motion asks of the thrusters in motion.

``python -m benchmarks.plan_sim [--out DIR] [--seeds 1]`` plans the plate circle
of the shipped UVMS for the least peak thrust (``plan_motion(SpatialConfig(steps=51,
seed=s), objective="thrust")``, the planner's statics: the drag of the current and
of the vehicle's own twist, no inertia), then simulates 10 s of it in MuJoCo with
the QP and the eight thrusters within the URDF's effort limits, beside the
simulation's own minimum-change run (the vehicle held still, the tool arm alone
moving), each with the dynamic and the static feedforward. It writes
``plan_sim.md`` and ``plan_sim.json``.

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
        p = plan_motion(SpatialConfig(steps=51, seed=seed), objective="thrust")
        row: dict[str, Any] = {"seed": seed, "plan": p.value, "base": p.baseline_value,
                               "status": p.status, "plan_s": p.elapsed}  # fmt: skip
        for name, motion in (("planned", p), ("held", "min_change")):
            for ff in ("dynamic", "static"):
                row[f"{name}_{ff}"] = _run(motion, ff, seed)
                print(f"seed {seed} {name} {ff}: {row[f'{name}_{ff}']}", file=sys.stderr)
        out.append(row)
    return {"rows": out}


def report(r: dict[str, Any]) -> str:
    """The table (Markdown)."""
    lines = [
        "# The UVMS's thrust plan in MuJoCo",
        "",
        f"Generated {time.strftime('%Y-%m-%d %H:%M')} by `python -m benchmarks.plan_sim`: the "
        f"plate circle planned for the least peak thrust on 51 knots (the planner's statics), "
        f"{DURATION:g} s in MuJoCo with the QP and the eight thrusters within the URDF's effort "
        "limits, against the simulation's minimum-change run (the vehicle held still). Window: "
        "0.5 s to 0.2 s before the end.",
        "",
        "| seed | plan's peak thrust (statics) [N] | its minimum change (all joints) [N] | run | "
        "feedforward | drift [mm] | peak thrust [N] | f_e error median | largest | "
        "peak torque [N·m] |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for x in r["rows"]:
        for name in ("planned", "held"):
            for ff in ("dynamic", "static"):
                m = x[f"{name}_{ff}"]
                lines.append(
                    f"| {x['seed']} | {x['plan']:.1f} | {x['base']:.1f} | {name} | {ff} | "
                    f"{m['drift_mm']:.3f} | {m['thrust']:.1f} | {100 * m['err_median']:.2f} % | "
                    f"{100 * m['err_max']:.2f} % | {m['tau_peak']:.1f} |"
                )
    lines += [
        "",
        "The planner's value is the thrust of the statics along the plan; in MuJoCo the "
        "dynamic feedforward also carries the moving vehicle's inertia and added mass, which "
        "the planner does not yet weigh.",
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
