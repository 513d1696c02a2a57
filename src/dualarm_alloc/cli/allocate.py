"""``dualarm-alloc allocate``: the torques and audits of one configuration."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

import numpy as np

from .common import (
    EXAMPLE_F_E,
    EXAMPLE_Q,
    EXAMPLE_W_D,
    Subparsers,
    UsageError,
    add_backend,
    add_robot,
    backend_name,
    floats,
    number,
    result_table,
    robot_arg,
)

if TYPE_CHECKING:
    from ..robot import Robot

__all__ = ["add", "run"]


def add(sub: Subparsers, fmt: type[argparse.HelpFormatter]) -> None:
    """The ``allocate`` subcommand."""
    a = sub.add_parser(
        "allocate",
        help="torques and audits for one configuration",
        description="Torques and audits of none, Eq. (10) and exact (and the QP with "
        "--tau-max or --urdf-limits) for one configuration: of the paper robot (default; "
        "the defaults are the worked example), of the shipped UVMS (--robot uvms) or of a "
        "URDF (--robot PATH.urdf --vehicle LINK --clamp LINK --tool LINK). Spatial wrenches "
        "are fx,fy,fz,mx,my,mz in the clamp frame's axes. Vectors are comma- or "
        "space-separated; write a value that starts with a minus sign as --q=-1.1,-1.3,... "
        "(with '=') or quoted with a leading space (--q ' -1.1 -1.3 ...').",
        formatter_class=fmt,
    )
    add_robot(a)
    for flag, metavar, what in (
        ("--q", "Q1,...", "joint values in the robot's order [rad, m]"),
        ("--f-e", "F...", "task wrench on the work piece at E [N, N·m]"),
        ("--w-d", "F...", "disturbance wrench on the platform at B [N, N·m]"),
    ):
        a.add_argument(
            flag,
            type=floats,
            default=None,
            metavar=metavar,
            help=f"{what}; default: the worked example (paper), the home and zeros (spatial)",
        )
    a.add_argument(
        "--size",
        type=number(float, positive=True),
        default=1.0,
        help="size factor of the arms' link lengths (positive)",
    )
    a.add_argument(
        "--tau-max",
        type=number(float, positive=True),
        default=None,
        help="also run the QP with this torque limit on every joint [N·m] (positive)",
    )
    a.add_argument(
        "--urdf-limits",
        action="store_true",
        help="also run the QP with the URDF's effort limits (spatial robots)",
    )
    add_backend(a, "QP backend for --tau-max")
    a.set_defaults(func=run)


def _home(robot: Robot) -> list[float]:
    """A start configuration of a spatial robot: the UVMS's HOME, else all zeros."""
    from ..spatial import uvms

    if getattr(robot, "name", "") == "uvms_rexrov_oberon7x2":
        return [float(v) for v in uvms.HOME]
    return [0.0] * robot.n_joints


def run(args: argparse.Namespace) -> int:
    """Print the torques and audits of every method at one configuration."""
    from ..allocate import allocate
    from ..limits import Limits

    robot = robot_arg(args)
    if args.backend is not None and args.tau_max is None and not args.urdf_limits:
        raise UsageError("--backend chooses the QP's solver: it needs --tau-max or --urdf-limits")
    if args.tau_max is not None and args.urdf_limits:
        raise UsageError("give --tau-max or --urdf-limits, not both")
    backend = backend_name(args.backend)
    d = robot.dim
    spatial = d == 6
    q_arg = args.q if args.q is not None else (_home(robot) if spatial else list(EXAMPLE_Q))
    f_arg = args.f_e if args.f_e is not None else ([0.0] * 6 if spatial else list(EXAMPLE_F_E))
    w_arg = args.w_d if args.w_d is not None else ([0.0] * 6 if spatial else list(EXAMPLE_W_D))
    for flag, values, size in (
        ("--q", q_arg, robot.n_joints),
        ("--f-e", f_arg, d),
        ("--w-d", w_arg, d),
    ):
        if len(values) != size:
            raise UsageError(f"{flag}: expected {size} numbers, got {len(values)}")
    q, f_e, w_d = np.array(q_arg), np.array(f_arg), np.array(w_arg)
    results = [allocate(robot, q, f_e, w_d, method=m) for m in ("none", "paper", "exact")]
    limits = None
    if args.tau_max is not None:
        limits = Limits(args.tau_max)
    elif args.urdf_limits:
        if not spatial:
            raise UsageError("--urdf-limits needs a robot read from a URDF (--robot)")
        limits = Limits.from_urdf(robot)
    if limits is not None:
        results.append(allocate(robot, q, f_e, w_d, method="qp", limits=limits, backend=backend))
    if spatial:
        names = getattr(robot, "joint_names", ())
        print(
            f"robot: {getattr(robot, 'name', '')}, joints (order of q and tau): {', '.join(names)}"
        )
    fmt = " ".join
    print(f"q   = {fmt(f'{x:10.4f}' for x in q)} rad")
    print(f"f_e = {fmt(f'{x:10.4f}' for x in f_e)}   w_d = {fmt(f'{x:10.4f}' for x in w_d)}\n")
    print(result_table(results, f_e))
    return 0
