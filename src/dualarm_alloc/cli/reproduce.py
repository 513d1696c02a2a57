"""``dualarm-alloc reproduce``: the paper's scenario end to end (or the UVMS's)."""

from __future__ import annotations

import argparse

from .common import (
    Progress,
    Subparsers,
    UsageError,
    add_backend,
    add_no_figures,
    add_out,
    add_seed,
    backend_name,
    number,
    out_dir,
)

__all__ = ["add", "run"]


def add(sub: Subparsers, fmt: type[argparse.HelpFormatter]) -> None:
    """The ``reproduce`` subcommand."""
    r = sub.add_parser(
        "reproduce",
        help="the paper's scenario: tables, figures, report",
        description="The paper's scenario end to end: the arc task, the Gauss-Markov current, "
        "five audited methods at every step, the size-factor sweep and the spread over "
        "current seeds. Writes scenario.csv, size_sweep.csv, seed_spread.csv, PNG figures "
        "and report.md into --out.",
        formatter_class=fmt,
    )
    r.add_argument(
        "--robot",
        choices=("paper", "uvms"),
        default="paper",
        help="paper: the planar scenario of the paper; uvms: the spatial scenario of the "
        "shipped UVMS (a circle on a plate; writes spatial.csv, figures and report.md; "
        "--seeds and --no-sweep do not apply)",
    )
    add_out(r, "out")
    add_seed(r, "seed of the main run's current")
    r.add_argument(
        "--seeds",
        type=number(int, positive=False, least=0),
        default=20,
        help="seeds 0..N-1 for the spread of the headline numbers and Fig. 7 (0: skip)",
    )
    add_backend(r)
    r.add_argument(
        "--steps",
        type=number(int, positive=False, least=2),
        default=None,
        help="time steps over the 10 s task (at least 2; default 1001 for the paper, 201 "
        "for uvms); the current does not change with it",
    )
    r.add_argument(
        "--task-duration",
        type=number(float, positive=True),
        default=None,
        help="the arc takes this long [s], and every allocation carries the motion's inertial "
        "load (the robot in motion; default: at rest at every step, as the paper)",
    )
    r.add_argument(
        "--motion",
        choices=("min_change", "planned"),
        default="min_change",
        help="the closed chain's free motion (where the vehicle goes): the paper's minimum "
        "change of the joints, or planned for the least peak torque under this current "
        "(dualarm-alloc plan; the planar robot only)",
    )
    r.add_argument("--no-sweep", action="store_true", help="skip the size-factor sweep")
    add_no_figures(r)
    r.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the scenario and write its tables, figures and report."""
    if args.robot == "uvms":
        if args.task_duration is not None:
            raise UsageError("--task-duration: the spatial scenario runs at rest (use simulate "
                             "--robot uvms --task-duration for the UVMS in motion)")  # fmt: skip
        if args.motion != "min_change":
            raise UsageError("--motion planned: the planner plans the planar paper robot "
                             "only (the UVMS is not planned yet)")  # fmt: skip
        return _spatial(args)
    from ..scenario.figures import write_figures
    from ..scenario.report import write_csv, write_report, write_sweep_csv
    from ..scenario.run import ScenarioConfig, run_scenario, seed_spread, size_sweep

    out = out_dir(args.out)
    steps = 1001 if args.steps is None else args.steps
    config = ScenarioConfig(steps=steps, seed=args.seed, backend=backend_name(args.backend),
                            task_duration=args.task_duration)  # fmt: skip
    path = None
    if args.motion == "planned":
        from ..plan import plan_motion

        bar = Progress("plan", "iterations")
        plan = plan_motion(config, progress=lambda i, _v: bar(min(i, 199), 200))
        bar(200, 200)
        print(f"planned the motion: peak exact torque {plan.baseline_value:.1f} -> "
              f"{plan.value:.1f} N·m ({plan.status}, {plan.elapsed:.1f} s)")  # fmt: skip
        path = plan.as_motion()
    res = run_scenario(config, progress=Progress("scenario"), path=path)
    write_csv(res, out / "scenario.csv")
    sweep = spread = None
    if not args.no_sweep:
        sweep = size_sweep(
            config, current_scale=res.current_scale, progress=Progress("size sweep")
        )
        write_sweep_csv(sweep, out / "size_sweep.csv")
    if args.seeds:
        spread = seed_spread(config, seeds=range(args.seeds), progress=Progress("seed spread"))
        write_sweep_csv(spread, out / "seed_spread.csv")
    figures = [] if args.no_figures else write_figures(res, sweep, out, spread)
    write_report(res, sweep, out / "report.md", figures, spread)
    print(
        f"wrote {out / 'scenario.csv'}, {len(figures)} figures and {out / 'report.md'} "
        f"(scenario {res.elapsed:.1f} s)"
    )
    return 0


def _spatial(args: argparse.Namespace) -> int:
    """The spatial scenario of the shipped UVMS (the planar sweeps have no counterpart)."""
    from ..scenario.spatial import (
        SpatialConfig,
        run_spatial,
        write_spatial_csv,
        write_spatial_figures,
        write_spatial_report,
    )

    out = out_dir(args.out)
    steps = 201 if args.steps is None else args.steps
    config = SpatialConfig(steps=steps, seed=args.seed, backend=backend_name(args.backend))
    res = run_spatial(config, progress=Progress("uvms"))
    write_spatial_csv(res, out / "spatial.csv")
    figures = [] if args.no_figures else write_spatial_figures(res, out)
    write_spatial_report(res, out / "report.md", figures)
    print(
        f"wrote {out / 'spatial.csv'}, {len(figures)} figures and {out / 'report.md'} "
        f"(spatial scenario {res.elapsed:.1f} s)"
    )
    return 0
