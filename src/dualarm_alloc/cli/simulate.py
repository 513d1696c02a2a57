"""``dualarm-alloc simulate``: the allocator in the loop, a MuJoCo run per method."""

from __future__ import annotations

import argparse
from typing import Any

from .common import (
    Progress,
    Subparsers,
    UsageError,
    add_no_figures,
    add_out,
    add_seed,
    number,
    out_dir,
)

__all__ = ["add", "run"]


def add(sub: Subparsers, fmt: type[argparse.HelpFormatter]) -> None:
    """The ``simulate`` subcommand."""
    s = sub.add_parser(
        "simulate",
        help="the allocator in the loop: a MuJoCo simulation",
        description="A dynamic MuJoCo simulation of the paper's scenario with each method in "
        "the control loop at 1/dt Hz: the vehicle free, the clamp welded at O, the tool welded "
        "to the arc, the current's drag on the hull, a joint PD on the planned path. Writes "
        "sim.csv, PNG figures and report.md into --out.",
        formatter_class=fmt,
    )
    s.add_argument(
        "--robot",
        choices=("paper", "uvms"),
        default="paper",
        help="paper (the planar robot on the paper's arc) or uvms (the shipped UVMS from "
        "its URDF, on the plate circle)",
    )
    s.add_argument(
        "--method",
        default="exact,paper,none",
        help="comma-separated methods to simulate (exact, paper, none, qp)",
    )
    s.add_argument(
        "--tau-max",
        type=number(float, positive=True),
        default=None,
        help="torque limit of --method qp [N·m] (positive)",
    )
    s.add_argument(
        "--duration", type=number(float, positive=True), default=10.0, help="simulated time [s]"
    )
    s.add_argument(
        "--dt", type=number(float, positive=True), default=1e-3, help="control and time step [s]"
    )
    add_seed(s)
    s.add_argument(
        "--contact",
        choices=("weld", "friction"),
        default="weld",
        help="weld: the tool welded to the arc; friction: it presses the work piece (100 N) "
        "through a Coulomb contact and holds still, and the report says when it slips",
    )
    s.add_argument(
        "--feedforward",
        choices=("dynamic", "static", "both"),
        default="dynamic",
        help="dynamic: every allocation carries the planned motion's inertial load (the "
        "rigid bodies, the hull's added mass); static: a robot at rest; both: each method "
        "twice, side by side",
    )
    s.add_argument(
        "--task-duration",
        type=number(float, positive=True),
        default=None,
        help="how long the task's path takes [s] (the paper's arc and the plate circle: 10; "
        "1 is 10x faster)",
    )
    s.add_argument(
        "--speeds",
        default=None,
        metavar="T1,T2,...",
        help="also the speed study: exact with both feedforwards at each of these task "
        "durations [s] (say 10,5,2,1,0.5); writes speed.csv, speed.png and a report section",
    )
    s.add_argument(
        "--video",
        default=None,
        metavar="FILE",
        help="also render each run to a video (.mp4, .mkv, .webm or .gif; 25 fps, 640x480) "
        "offscreen; with several runs FILE-<method>.mp4 each (needs dualarm_alloc[video])",
    )
    s.add_argument(
        "--bag",
        default=None,
        metavar="DIR",
        help="also write each run as a ROS 2 bag (rosbag2, MCAP storage) into DIR; with "
        "several runs DIR/<method> each (needs dualarm_alloc[ros])",
    )
    add_out(s, "out_sim")
    add_no_figures(s)
    s.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Simulate every method asked for and write the CSV, figures and report."""
    from ..allocators.options import METHODS

    methods = [m.strip() for m in args.method.split(",") if m.strip()]
    bad = [m for m in methods if m not in METHODS]
    if not methods or bad:
        raise UsageError(f"--method {args.method}: expected some of {', '.join(METHODS)}")
    if "qp" in methods and args.tau_max is None:
        raise UsageError("--method qp needs --tau-max (the torque limit it keeps)")
    if args.tau_max is not None and "qp" not in methods:
        raise UsageError("--tau-max is the torque limit of --method qp, which is not asked for")
    speeds = _durations(args.speeds)
    _check_outputs(args.video, args.bag)

    robot: Any = None
    if args.robot == "uvms":
        from ..spatial import SpatialDualArm

        robot = SpatialDualArm.uvms()
    out = out_dir(args.out)
    from ..limits import Limits
    from ..sim import simulate
    from ..sim.output import write_sim_csv, write_sim_figures, write_sim_report

    runs = {}
    feeds = ("dynamic", "static") if args.feedforward == "both" else (args.feedforward,)
    for m in methods:
        opts: dict[str, Any] = {"limits": Limits(args.tau_max)} if m == "qp" else {}
        for ff in feeds:
            name = m if ff == "dynamic" or len(feeds) == 1 else f"{m} (static)"
            runs[name] = simulate(
                robot,
                method=m,
                contact=args.contact,
                duration=args.duration,
                dt=args.dt,
                seed=args.seed,
                progress=Progress(f"sim {name}"),
                feedforward=ff,
                task_duration=args.task_duration,
                **opts,
            )
    written = _write_media(runs, args.video, args.bag)
    write_sim_csv(runs, out / "sim.csv")
    figures = [] if args.no_figures else write_sim_figures(runs, out, robot)
    what = (
        "The shipped UVMS, the spatial scenario's plate circle and 3-D current"
        if args.robot == "uvms"
        else "Paper robot, the paper's arc task and current"
    )
    settings = (
        f"{what} (seed {args.seed}), "
        f"{args.duration:g} s at dt = {args.dt:g} s, contact: {args.contact}, estimator: ideal"
        + ("" if args.tau_max is None else f", qp torque limit {args.tau_max:g} N·m")
        + f", feedforward: {args.feedforward}"
        + ("" if args.task_duration is None else f", task duration {args.task_duration:g} s")
        + ". Command: `dualarm-alloc "
        + " ".join(args.argv)
        + "`."
    )
    extra: list[str] = []
    if speeds:
        from ..sim.speed import speed_study, write_speed

        bars: dict[str, Progress] = {}

        def tick(label: str, done: int, total: int) -> None:
            bars.setdefault(label, Progress(f"speed {label}"))(done, total)

        rows = speed_study(robot, speeds, seed=args.seed, dt=args.dt, progress=tick)
        _, speed_figs, extra = write_speed(rows, out, figures=not args.no_figures)
        figures = [*figures, *speed_figs]
    if written:
        extra = [*extra, "## Videos and bags", "",
                 *(f"- `{p}`" for p in written), ""]  # fmt: skip
    write_sim_report(runs, out / "report.md", [f for f in figures if f.stem != "speed"],
                     settings, extra)  # fmt: skip
    rt = min(r.realtime_factor for r in runs.values())
    print(f"wrote {out / 'sim.csv'}, {len(figures)} figures and {out / 'report.md'} "
          f"(slowest run {rt:.1f}x real time)")  # fmt: skip
    for p in written:
        print(f"wrote {p}")
    return 0


def _check_outputs(video: str | None, bag: str | None) -> None:
    """``--video`` and ``--bag`` checked before a run: the format, the extras, a free path."""
    from pathlib import Path

    from ..exceptions import ExtraNotInstalled, InputError

    if video is not None:
        from ..sim.video import VIDEO_FORMATS, encoders

        try:
            encoders(video)
        except InputError:
            raise UsageError(
                f"--video {video}: expected a file ending {', '.join(VIDEO_FORMATS)}"
            ) from None
        except ExtraNotInstalled as exc:
            raise UsageError(f"--video: {exc}") from None
    if bag is not None:
        if Path(bag).exists():
            raise UsageError(f"--bag {bag}: exists; give a new directory")
        from ..ros._messages import rosbags_module

        try:
            rosbags_module()
        except ExtraNotInstalled as exc:
            raise UsageError(f"--bag: {exc}") from None


def _write_media(runs: dict[str, Any], video: str | None, bag: str | None) -> list[Any]:
    """Each run's video and bag: at the paths given with one run, one per method with several."""
    from pathlib import Path

    written = []
    several = len(runs) > 1
    for name, result in runs.items():
        slug = name.replace(" (", "-").replace(")", "").replace(" ", "-")
        if video is not None:
            v = Path(video)
            target = v.with_name(f"{v.stem}-{slug}{v.suffix}") if several else v
            written.append(result.render(target, progress=Progress(f"video {name}", "frames")))
        if bag is not None:
            target = Path(bag) / slug if several else Path(bag)
            written.append(result.write_bag(target, progress=Progress(f"bag {name}")))
    return written


def _durations(text: str | None) -> list[float]:
    """``--speeds``: comma-separated positive task durations [s]."""
    if text is None:
        return []
    out = []
    for part in text.split(","):
        try:
            v = float(part)
        except ValueError:
            raise UsageError(f"--speeds {text}: {part.strip()!r} is not a number") from None
        if not (v > 0 and v < float("inf")):
            raise UsageError(f"--speeds {text}: task durations must be positive, got {part}")
        out.append(v)
    return out
