"""Command-line interface: ``dualarm-alloc COMMAND``, one module per command.

``reproduce`` (:mod:`.reproduce`)
    The paper's scenario end to end: CSV tables, figures and a report
    (``--robot uvms``: the spatial scenario of the shipped UVMS).
``simulate`` (:mod:`.simulate`)
    The allocator in the loop: a MuJoCo simulation of the paper's scenario
    for each method, with a CSV, figures and a report; ``--video`` and
    ``--bag`` render it and write it as a ROS 2 bag.
``replay`` (:mod:`.replay`)
    A recorded motion from a ROS 2 bag (joint states, wrenches) through an
    allocator and the statics audit, with a CSV, figures, a report and a bag
    of the torques.
``explore`` (:mod:`.explore`)
    A local page in the browser (viser): the robot in 3-D, the wrench
    arrows, the torques against their limits; sliders for the current, the
    limit, the method and the vehicle's offset.
``plan`` (:mod:`.plan`)
    The closed chain's self-motion along the paper's task planned for the
    least torque, with a CSV of both motions, figures and a report.
``sweep`` (:mod:`.sweep`)
    A campaign: every point of a grid file (a grid or a Monte Carlo of the
    static scenario or the simulation) on Dask, one Parquet row per point,
    resumable.
``sweep-figures`` (:mod:`.sweep_figures`)
    A campaign's capability map and Monte Carlo Fig. 7.
``allocate`` (:mod:`.allocate`)
    Torques and audits of the closed forms (and the QP with ``--tau-max``,
    or the URDF's effort limits with ``--urdf-limits``) for one
    configuration of the paper robot (the defaults are the worked example),
    of the shipped UVMS (``--robot uvms``) or of any URDF
    (``--robot PATH.urdf --vehicle LINK --clamp LINK --tool LINK``).
``warmup`` (:mod:`.warmup`)
    Compile every kernel ahead (numba caches them on disk), so that no first
    call waits.

What the commands share (the parser, the argument types, the options
``--out``, ``--seed``, ``--backend`` and ``--no-figures``) is :mod:`.common`.
The benchmark suite lives beside the library: ``python -m benchmarks`` from a
checkout. A mistake in the arguments gets one line on stderr and exit code 2,
never a traceback.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from .. import __version__
from ..exceptions import AllocationError
from . import (
    allocate,
    explore,
    plan,
    replay,
    reproduce,
    simulate,
    sweep,
    sweep_figures,
    warmup,
)
from .common import Parser, UsageError

__all__ = ["COMMANDS", "UsageError", "build_parser", "main"]

#: The command modules, in the order ``--help`` lists them.
COMMANDS = (reproduce, simulate, replay, explore, plan, sweep, sweep_figures, allocate, warmup)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``dualarm-alloc``."""
    p = Parser(
        prog="dualarm-alloc",
        description="Joint torques of a dual-arm underwater robot, audited by closed-chain "
        "statics. SI units throughout: m, rad, N, N·m, s.",
        epilog="Run 'dualarm-alloc COMMAND --help' for the options of each command.",
    )
    p.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for command in COMMANDS:
        command.add(sub, argparse.ArgumentDefaultsHelpFormatter)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; returns the exit code (2 for a rejected input, 1 for a failed run)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    args.argv = list(sys.argv[1:] if argv is None else argv)  # the command, for the reports
    try:
        code: int = args.func(args)
    except UsageError as exc:
        print(f"{parser.prog}: error: {exc}", file=sys.stderr)
        return 2
    except AllocationError as exc:
        print(f"{parser.prog}: error: {type(exc).__name__}: {exc}", file=sys.stderr)
        return 2
    except FileNotFoundError as exc:  # an input that is not there: the user's, like a typo
        print(f"{parser.prog}: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"{parser.prog}: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"{parser.prog}: interrupted", file=sys.stderr)
        return 130
    return code
