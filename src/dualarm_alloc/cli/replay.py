"""``dualarm-alloc replay``: a recorded motion (a ROS 2 bag) through an allocator and the audit."""

from __future__ import annotations

import argparse
from typing import Any

from .common import (
    Subparsers,
    UsageError,
    add_backend,
    add_no_figures,
    add_out,
    add_robot,
    backend_name,
    floats,
    number,
    out_dir,
    robot_arg,
)

__all__ = ["add", "run"]


def add(sub: Subparsers, fmt: type[argparse.HelpFormatter]) -> None:
    """The ``replay`` subcommand."""
    r = sub.add_parser(
        "replay",
        help="a recorded ROS 2 bag's motion through the allocator and the audit",
        description="Read a robot's joint states (sensor_msgs/JointState, matched by joint "
        "name) and optionally the task's and the disturbance's wrenches "
        "(geometry_msgs/WrenchStamped) from a rosbag2 (sqlite3 or MCAP), allocate every "
        "sample with --method and audit it. Writes replay.csv, figures, report.md and a bag "
        "of the allocated torques (replay_bag/, stamped like the recording) into --out. "
        "Missing joints, time that does not increase, a dropped message and a wrench without "
        "a matching joint state are refused.",
        formatter_class=fmt,
    )
    r.add_argument("bag", help="the rosbag2 directory (or its .mcap / .db3 file)")
    add_robot(r, default="uvms")
    r.add_argument("--joint-topic", default="/joint_states", help="the JointState topic")
    r.add_argument("--wrench-topic", default=None,
                   help="the task wrench's WrenchStamped topic (frame tool or world)")  # fmt: skip
    r.add_argument("--disturbance-topic", default=None,
                   help="the disturbance's WrenchStamped topic (frame point_b or "
                   "world)")  # fmt: skip
    r.add_argument("--f-e", type=floats, default=None, metavar="F...",
                   help="a constant task wrench in world axes instead of --wrench-topic "
                   "[N, N·m] (default zeros)")  # fmt: skip
    r.add_argument("--w-d", type=floats, default=None, metavar="F...",
                   help="a constant disturbance at B in world axes instead of "
                   "--disturbance-topic [N, N·m] (default zeros)")  # fmt: skip
    r.add_argument("--method", default="qp", help="exact, paper, none or qp")
    r.add_argument(
        "--tau-max", type=number(float, positive=True), default=None,
        help="qp's torque limit on every joint [N·m]; default the URDF's effort limits",
    )  # fmt: skip
    add_backend(r)
    r.add_argument("--feedforward", choices=("static", "dynamic"), default="static",
                   help="dynamic: each sample's inertial load from the recorded rates "
                   "(and their differences)")  # fmt: skip
    r.add_argument("--max-gap", type=number(float, positive=True), default=None,
                   help="the longest gap between joint states accepted [s] (default 1.5 "
                   "periods)")  # fmt: skip
    r.add_argument("--tolerance", type=number(float, positive=True), default=None,
                   help="how far a wrench message may be from its joint state [s] (default "
                   "half a period)")  # fmt: skip
    r.add_argument("--storage", choices=("mcap", "sqlite3"), default="mcap",
                   help="the output bag's storage")  # fmt: skip
    add_out(r, "out_replay")
    add_no_figures(r)
    r.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Read, replay, and write the CSV, figures, report and bag."""
    from pathlib import Path

    from ..allocators.options import METHODS
    from ..exceptions import ExtraNotInstalled

    if args.method not in METHODS:
        raise UsageError(f"--method {args.method}: expected one of {', '.join(METHODS)}")
    if args.method != "qp" and (args.tau_max is not None or args.backend is not None):
        raise UsageError("--tau-max and --backend are options of --method qp")
    if not Path(args.bag).exists():
        raise UsageError(f"{args.bag}: no such bag")
    try:
        from ..ros._messages import rosbags_module

        rosbags_module()
    except ExtraNotInstalled as exc:
        raise UsageError(str(exc)) from None
    robot = robot_arg(args)
    opts: dict[str, Any] = {}
    if args.method == "qp":
        from ..limits import Limits

        if args.tau_max is not None:
            opts["limits"] = Limits(args.tau_max)
        elif getattr(robot, "urdf", None) is not None:
            opts["limits"] = Limits.from_urdf(robot)
        else:
            raise UsageError("--method qp on the planar robot needs --tau-max")
        if args.backend is not None:
            opts["backend"] = backend_name(args.backend)
    out = out_dir(args.out)
    bag_out = out / "replay_bag"
    if bag_out.exists():
        raise UsageError(f"--out {args.out}: {bag_out} exists (choose a new --out)")
    from ..ros.output import write_replay_csv, write_replay_figures, write_replay_report
    from ..ros.replay import read_recording, replay, robot_joint_names, write_replay_bag

    rec = read_recording(
        robot, args.bag, joint_topic=args.joint_topic, wrench_topic=args.wrench_topic,
        disturbance_topic=args.disturbance_topic, f_e=args.f_e, w_d=args.w_d,
        max_gap=args.max_gap, tolerance=args.tolerance,
    )  # fmt: skip
    result = replay(robot, rec, args.method, feedforward=args.feedforward, **opts)
    names = robot_joint_names(robot)
    write_replay_csv(result, names, out / "replay.csv")
    write_replay_bag(result, robot, bag_out, storage=args.storage)
    figures = [] if args.no_figures else write_replay_figures(result, names, out)
    settings = "Command: `dualarm-alloc " + " ".join(args.argv) + "`."
    write_replay_report(result, out / "report.md", figures, settings, bag_out)
    span = float(rec.t[-1]) if len(rec.t) > 1 else 0.0
    print(f"replayed {len(rec.t)} samples ({span:.3g} s) in {result.elapsed:.2f} s; wrote "
          f"{out / 'replay.csv'}, {bag_out}, {len(figures)} figures and "
          f"{out / 'report.md'}")  # fmt: skip
    return 0
