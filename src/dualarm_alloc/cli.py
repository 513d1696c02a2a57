"""Command-line interface: ``dualarm-alloc COMMAND``.

``allocate``
    Torques and audits of the closed forms (and the QP when limits are given)
    for one configuration; defaults are the DESIGN example.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

import numpy as np

from .allocate import allocate
from .exceptions import AllocationError
from .model import DualArm
from .result import AllocationResult

__all__ = ["main"]

DESIGN_Q = (-1.1, -1.3, 1.0, float(np.pi / 2 - 0.6), -1.2, -0.9)
DESIGN_F_E = (10.0, 50.0, 0.0)
DESIGN_W_D = (150.0, -80.0, 12.0)


def _floats(text: str) -> list[float]:
    try:
        return [float(v) for v in text.replace(",", " ").split()]
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"expected numbers, got {text!r}") from exc


def _fmt(v: np.ndarray) -> str:
    return " ".join(f"{x:10.4f}" for x in v)


def _table(results: Sequence[AllocationResult], f_e: np.ndarray) -> str:
    lines = []
    for r in results:
        a = r.audit
        lines += [
            f"method {r.method}  status {r.status.value}  solver {r.solver or '-'}  "
            f"{r.solve_time * 1e6:.1f} us",
            f"  tau [N·m]            {_fmt(r.tau)}",
            f"  w_e audited [N,N,Nm] {_fmt(a.w_e)}   (asked {_fmt(f_e)})",
            f"  w_e paper bookkeeping{_fmt(r.residuals.task_paper + f_e)}",
            f"  s on platform        {_fmt(a.s)}",
            f"  w_O on clamp         {_fmt(a.w_O)}",
            "",
        ]
    return "\n".join(lines)


def _cmd_allocate(args: argparse.Namespace) -> int:
    robot = DualArm.paper().scaled(args.size)
    q, f_e, w_d = np.array(args.q), np.array(args.f_e), np.array(args.w_d)
    results = [allocate(robot, q, f_e, w_d, method=m) for m in ("paper", "exact")]
    print(f"q   = {_fmt(q)} rad")
    print(f"f_e = {_fmt(f_e)}   w_d = {_fmt(w_d)}\n")
    print(_table(results, f_e))
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``dualarm-alloc``."""
    p = argparse.ArgumentParser(prog="dualarm-alloc", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True)
    a = sub.add_parser("allocate", help="torques and audits for one configuration")
    a.add_argument("--q", type=_floats, default=list(DESIGN_Q), help="6 joint angles [rad]")
    a.add_argument("--f-e", type=_floats, default=list(DESIGN_F_E), help="task wrench [N N Nm]")
    a.add_argument("--w-d", type=_floats, default=list(DESIGN_W_D), help="disturbance [N N Nm]")
    a.add_argument("--size", type=float, default=1.0, help="size factor of the arms")
    a.set_defaults(func=_cmd_allocate)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; returns the exit code (2 for a rejected input)."""
    args = build_parser().parse_args(argv)
    try:
        code: int = args.func(args)
    except AllocationError as exc:
        print(f"dualarm-alloc: error: {type(exc).__name__}: {exc}", file=sys.stderr)
        return 2
    return code


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
