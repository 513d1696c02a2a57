"""``dualarm-alloc plan``: a scenario's self-motion planned for the least torque or thrust."""

from __future__ import annotations

import argparse
from typing import Any

from .common import Progress, Subparsers, UsageError, add_no_figures, add_out, add_seed, number

__all__ = ["add", "run"]


def add(sub: Subparsers, fmt: type[argparse.HelpFormatter]) -> None:
    """The ``plan`` subcommand."""
    p = sub.add_parser(
        "plan",
        help="plan the closed chain's self-motion for the least torque",
        description="Plan where the vehicle goes along the task (the closed chain's free "
        "motion) so that the allocation needs the least: on the paper robot the peak torque, "
        "the QP's capability within --tau-max, or the effort; on the UVMS's plate circle the "
        "peak thrust of its eight thrusters (the default there), the peak torque or the "
        "effort. The loop is closed at every knot, B's speed and acceleration bounded. "
        "Writes plan.csv (both motions), figures and report.md into --out.",
        formatter_class=fmt,
    )
    p.add_argument("--robot", choices=("paper", "uvms"), default="paper",
                   help="the planar paper robot's scenario, or the shipped UVMS's plate "
                   "circle")  # fmt: skip
    p.add_argument("--objective", choices=("peak_torque", "capability", "effort", "thrust"),
                   default=None, help="what to minimise (default peak_torque on the paper "
                   "robot, thrust on the UVMS)")  # fmt: skip
    add_seed(p)
    p.add_argument("--steps", type=number(int, positive=True, least=5), default=None,
                   help="the scenario's steps over its 10 s (default 101 on the paper robot, "
                   "201 on the UVMS)")  # fmt: skip
    p.add_argument("--knots", type=number(int, positive=True, least=5), default=None,
                   help="knots the plan is made on (default 101 on the paper robot, 51 on "
                   "the UVMS, at most --steps)")  # fmt: skip
    p.add_argument("--tau-max", type=number(float, positive=True), default=None,
                   help="the QP's torque limit of --objective capability [N·m]")  # fmt: skip
    p.add_argument("--start", choices=("fixed", "free"), default="free",
                   help="keep the scenario's start configuration, or choose it too")  # fmt: skip
    p.add_argument("--vehicle-speed", type=number(float, positive=True), default=0.1,
                   help="bound on B's speed [m/s]")  # fmt: skip
    p.add_argument("--vehicle-accel", type=number(float, positive=True), default=0.05,
                   help="bound on B's acceleration [m/s²]")  # fmt: skip
    p.add_argument("--max-iter", type=number(int, positive=True), default=None,
                   help="SLSQP's iteration limit (default 200, the UVMS 400)")  # fmt: skip
    p.add_argument("--horizon", type=number(float, positive=True), default=None,
                   help="plan on a receding horizon of this long [s] under the current's "
                   "forecast (and compare with the plan made with hindsight)")  # fmt: skip
    p.add_argument("--replan-every", type=number(float, positive=True), default=None,
                   help="replan this often [s] (default a quarter of --horizon)")  # fmt: skip
    p.add_argument("--feedforward", choices=("static", "dynamic"), default="static",
                   help="the allocation planned with: the robot at rest at every knot, or "
                   "in motion (the arms', the vehicle's and its added mass's inertial "
                   "loads)")  # fmt: skip
    add_out(p, "out_plan")
    add_no_figures(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Plan, then write the CSV, the figures and the report."""
    uvms = args.robot == "uvms"
    if args.objective is None:
        args.objective = "thrust" if uvms else "peak_torque"
    steps = (201 if uvms else 101) if args.steps is None else int(args.steps)
    if args.knots is not None and args.knots > steps:
        raise UsageError(f"--knots must be at most --steps ({steps})")
    if uvms and args.objective == "capability":
        raise UsageError("--objective capability is the paper robot's; the UVMS plans thrust, "
                         "peak_torque or effort")  # fmt: skip
    if not uvms and args.objective == "thrust":
        raise UsageError("--objective thrust is the UVMS's (--robot uvms): the paper robot's "
                         "plans have no thrusters")  # fmt: skip
    if uvms and args.feedforward == "dynamic" and args.horizon is not None:
        raise UsageError("--feedforward dynamic plans the UVMS with the whole current known: "
                         "no --horizon")  # fmt: skip
    if args.objective == "capability" and args.tau_max is None:
        raise UsageError("--objective capability needs --tau-max (the QP's limit)")
    if args.objective != "capability" and args.tau_max is not None:
        raise UsageError("--tau-max is the QP's limit of --objective capability")
    if args.replan_every is not None and args.horizon is None:
        raise UsageError("--replan-every is the receding horizon's: give --horizon too")
    if args.horizon is not None and args.replan_every is not None:
        if args.replan_every > args.horizon:
            raise UsageError("--replan-every must be at most --horizon")
    from .common import out_dir

    out = out_dir(args.out)
    from ..plan import plan_motion
    from ..plan.output import write_plan_csv, write_plan_figures, write_plan_report
    from ..scenario import ScenarioConfig
    from ..scenario.spatial import SpatialConfig

    total = int(args.max_iter) if args.max_iter is not None else (400 if uvms else 200)
    config = (SpatialConfig(steps=steps, seed=int(args.seed)) if uvms else
              ScenarioConfig(steps=steps, seed=int(args.seed)))  # fmt: skip
    opts = {"objective": args.objective, "limits": args.tau_max, "start": args.start,
            "vehicle_speed": args.vehicle_speed, "vehicle_accel": args.vehicle_accel,
            "max_iter": total, "knots": args.knots,
            "feedforward": args.feedforward}  # fmt: skip
    runs: list[tuple[str, dict[str, Any]]] = [("plan", {})]
    if args.horizon is not None:  # hindsight first, then the receding horizon beside it
        runs.append(("receding", {"horizon": args.horizon, "replan_every": args.replan_every}))
    plans = []
    for label, extra in runs:
        bar = Progress(label, "iterations")

        def show(i: int, _v: float, b: Progress = bar) -> None:
            b(min(i, total - 1), total)

        plans.append(plan_motion(config, **opts, **extra, progress=show))
        bar(total, total)
    p, hindsight = plans[-1], (plans[0] if len(plans) > 1 else None)
    write_plan_csv(p, out / "plan.csv")
    figures = [] if args.no_figures else write_plan_figures(p, out, args.tau_max, hindsight)
    knots = len(p.knot_t) if p.knot_t is not None else steps
    scenario = "The UVMS's plate circle" if uvms else "The paper's scenario"
    settings = (
        f"{scenario} (seed {args.seed}, {steps} steps, planned on {knots} knots), objective "
        f"{args.objective}, start {args.start}, B within {args.vehicle_speed:g} m/s and "
        f"{args.vehicle_accel:g} m/s², the {args.feedforward} allocation. Command: "
        "`dualarm-alloc " + " ".join(args.argv) + "`."
    )
    if args.horizon is not None:
        settings += (f" Receding horizon {args.horizon:g} s, replanned every "
                     f"{p.replan_every:g} s.")  # fmt: skip
    write_plan_report(p, out / "report.md", figures, settings, hindsight)
    print(f"{p.status}: {p.objective} {p.baseline_value:.4g} -> {p.value:.4g} "
          f"({p.against_baseline}) in {p.elapsed:.1f} s; wrote "
          f"{out / 'plan.csv'}, {len(figures)} figures and {out / 'report.md'}")  # fmt: skip
    return 0
