"""``dualarm-alloc explore``: the allocation and its audit in the browser, live (viser)."""

from __future__ import annotations

import argparse

from .common import Subparsers, UsageError, number

__all__ = ["add", "run"]


def add(sub: Subparsers, fmt: type[argparse.HelpFormatter]) -> None:
    """The ``explore`` subcommand."""
    e = sub.add_parser(
        "explore",
        help="an explorer in the browser: sliders, the robot in 3-D, torques against limits",
        description="Serve a local page (viser) that shows the robot in 3-D with the wrench "
        "arrows (f_e, the audit's w_e, the current's w_d, the platform wrench left s), bars "
        "of the joint torques against their limit and a table of the audit; sliders set the "
        "current's speed and direction, the torque limit, the method and the vehicle's "
        "offset, and the allocation and audit update live. Ctrl-C stops it.",
        formatter_class=fmt,
    )
    e.add_argument("--robot", choices=("paper", "uvms"), default="paper", help="the robot")
    e.add_argument("--host", default="127.0.0.1", help="the address to serve on")
    e.add_argument("--port", type=number(int, positive=True), default=8080, help="the port")
    e.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Serve until interrupted."""
    from ..exceptions import ExtraNotInstalled

    if not 0 < args.port < 65536:
        raise UsageError(f"--port {args.port}: expected 1..65535")
    try:
        import viser  # noqa: F401
    except ImportError:
        raise UsageError(str(ExtraNotInstalled("the explorer", "viser", "explore"))) from None
    from ..explore import serve

    print(f"serving the explorer at http://{args.host}:{args.port} (Ctrl-C stops it)")
    try:
        serve(args.robot, host=args.host, port=int(args.port), block=True)
    except OSError as exc:
        raise UsageError(
            f"--port {args.port}: cannot serve there ({exc.strerror or exc})"
        ) from None
    return 0
