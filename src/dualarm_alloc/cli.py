"""Command-line interface: ``dualarm-alloc COMMAND``.

``reproduce``
    The paper's scenario end to end: CSV tables, figures and a report.
``allocate``
    Torques and audits of the closed forms (and the QP with ``--tau-max``)
    for one configuration; the defaults are the worked example of
    ``docs/design.md``.

The benchmark suite lives beside the library: ``python -m benchmarks`` from a
checkout.
A mistake in the arguments gets one line on stderr and exit code 2, never a
traceback.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import NoReturn

import numpy as np

from . import __version__
from .allocate import allocate
from .exceptions import AllocationError
from .model import DualArm
from .result import AllocationResult

__all__ = ["main"]

EXAMPLE_Q = (-1.1, -1.3, 1.0, float(np.pi / 2 - 0.6), -1.2, -0.9)
EXAMPLE_F_E = (10.0, 50.0, 0.0)
EXAMPLE_W_D = (150.0, -80.0, 12.0)


class UsageError(Exception):
    """A user's mistake on the command line: printed as one line, exit code 2."""


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (argparse prints the usage block too)."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see --help)\n")


def _floats(text: str) -> list[float]:
    try:
        values = [float(v) for v in text.replace(",", " ").split()]
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"expected numbers, got {text!r}") from exc
    if not values or not all(math.isfinite(v) for v in values):
        raise argparse.ArgumentTypeError(f"expected finite numbers, got {text!r}")
    return values


def _number(
    kind: Callable[[str], float], positive: bool, least: float | None = None
) -> Callable[[str], float]:
    """An argparse type: a finite number of ``kind``, optionally positive or at least ``least``."""

    def parse(text: str) -> float:
        try:
            value = kind(text)
        except ValueError as exc:
            raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from exc
        if not math.isfinite(value):
            raise argparse.ArgumentTypeError(f"must be finite, got {text}")
        if positive and value <= 0:
            raise argparse.ArgumentTypeError(f"must be positive, got {text}")
        if least is not None and value < least:
            raise argparse.ArgumentTypeError(f"must be at least {least:g}, got {text}")
        return value

    return parse


def _out_dir(path: str, flag: str = "--out") -> Path:
    """Create (or accept) the output folder now, before any work is done."""
    out = Path(path)
    if out.exists() and not out.is_dir():
        raise UsageError(f"{flag} {path}: exists and is not a folder")
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / ".dualarm-alloc-write-test"
        probe.write_text("")
        probe.unlink()
    except OSError as exc:
        raise UsageError(f"{flag} {path}: cannot write there ({exc.strerror or exc})") from exc
    return out


def _backend(name: str | None) -> str | None:
    if name is None:
        return None
    from .allocators.backends import available_backends, get_backend

    try:
        get_backend(name)
    except AllocationError as exc:
        raise UsageError(f"--backend {name}: {exc}; installed: {available_backends()}") from exc
    return name


def _fmt(v: np.ndarray) -> str:
    return " ".join(f"{x:10.4f}" for x in v)


def _table(results: Sequence[AllocationResult], f_e: np.ndarray) -> str:
    lines = []
    for r in results:
        a = r.audit
        lines += [
            f"method {r.method}  status {r.status.value}  solver {r.solver or 'closed form'}  "
            f"{r.solve_time * 1e6:.1f} us",
            f"  tau [N·m]            {_fmt(r.tau)}",
            f"  w_e audited [N,N,Nm] {_fmt(a.w_e)}   (asked {_fmt(f_e)})",
            f"  w_e paper bookkeeping{_fmt(r.residuals.task_paper + f_e)}",
            f"  s on platform        {_fmt(a.s)}",
            f"  w_O on clamp         {_fmt(a.w_O)}",
            "",
        ]
    return "\n".join(lines)


class Progress:
    """A progress bar on stderr: redrawn in place on a terminal, a line per quarter in a log."""

    def __init__(self, label: str) -> None:
        self.label = label
        self.tty = sys.stderr.isatty()
        self._last = -1

    def __call__(self, done: int, total: int) -> None:
        pct = 100 * done // max(total, 1)
        step = 1 if self.tty else 25
        if pct // step == self._last // step and done != total:
            return
        self._last = pct
        bar = f"{self.label:<12} [{'#' * (pct // 4):<25}] {pct:3d}%"
        if self.tty:
            print("\r" + bar, end="\n" if done == total else "", file=sys.stderr, flush=True)
        else:
            print(bar, file=sys.stderr, flush=True)


def _cmd_reproduce(args: argparse.Namespace) -> int:
    from .scenario.figures import write_figures
    from .scenario.report import write_csv, write_report, write_sweep_csv
    from .scenario.run import ScenarioConfig, run_scenario, seed_spread, size_sweep

    out = _out_dir(args.out)
    config = ScenarioConfig(steps=args.steps, seed=args.seed, backend=_backend(args.backend))
    res = run_scenario(config, progress=Progress("scenario"))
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


def _cmd_allocate(args: argparse.Namespace) -> int:
    robot = DualArm.paper().scaled(args.size)
    if args.backend is not None and args.tau_max is None:
        raise UsageError("--backend chooses the QP's solver: it needs --tau-max")
    backend = _backend(args.backend)
    for flag, values, size in (
        ("--q", args.q, robot.n_joints),
        ("--f-e", args.f_e, 3),
        ("--w-d", args.w_d, 3),
    ):
        if len(values) != size:
            raise UsageError(f"{flag}: expected {size} numbers, got {len(values)}")
    q, f_e, w_d = np.array(args.q), np.array(args.f_e), np.array(args.w_d)
    results = [allocate(robot, q, f_e, w_d, method=m) for m in ("none", "paper", "exact")]
    if args.tau_max is not None:
        from .limits import Limits

        results.append(
            allocate(robot, q, f_e, w_d, method="qp", limits=Limits(args.tau_max), backend=backend)
        )
    print(f"q   = {_fmt(q)} rad")
    print(f"f_e = {_fmt(f_e)}   w_d = {_fmt(w_d)}\n")
    print(_table(results, f_e))
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``dualarm-alloc``."""
    fmt = argparse.ArgumentDefaultsHelpFormatter
    p = _Parser(
        prog="dualarm-alloc",
        description="Joint torques of a dual-arm underwater robot, audited by closed-chain "
        "statics. SI units throughout: m, rad, N, N·m, s.",
        epilog="Run 'dualarm-alloc COMMAND --help' for the options of each command.",
    )
    p.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    r = sub.add_parser(
        "reproduce",
        help="the paper's scenario: tables, figures, report",
        description="The paper's scenario end to end: the arc task, the Gauss-Markov current, "
        "five audited methods at every step, the size-factor sweep and the spread over "
        "current seeds. Writes scenario.csv, size_sweep.csv, seed_spread.csv, PNG figures "
        "and report.md into --out.",
        formatter_class=fmt,
    )
    r.add_argument("--out", default="out", help="output folder, created if missing")
    r.add_argument("--seed", type=int, default=0, help="seed of the main run's current")
    r.add_argument(
        "--seeds",
        type=_number(int, positive=False, least=0),
        default=20,
        help="seeds 0..N-1 for the spread of the headline numbers and Fig. 7 (0: skip)",
    )
    r.add_argument("--backend", default=None, help="QP backend (default: the library's)")
    r.add_argument(
        "--steps",
        type=_number(int, positive=False, least=2),
        default=1001,
        help="time steps over the 10 s task (at least 2); the current does not change with it",
    )
    r.add_argument("--no-sweep", action="store_true", help="skip the size-factor sweep")
    r.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    r.set_defaults(func=_cmd_reproduce)
    a = sub.add_parser(
        "allocate",
        help="torques and audits for one configuration",
        description="Torques and audits of none, Eq. (10) and exact (and the QP with "
        "--tau-max) for one configuration of the paper robot. Vectors are comma- or "
        "space-separated; write a value that starts with a minus sign as --q=-1.1,-1.3,... "
        "(with '=') or quoted with a leading space (--q ' -1.1 -1.3 ...').",
        formatter_class=fmt,
    )
    for flag, default, metavar, what in (
        ("--q", EXAMPLE_Q, "Q1,...,Q6", "joint angles, paper order q1..q6 [rad]"),
        ("--f-e", EXAMPLE_F_E, "FX,FY,M", "task wrench on the work piece at E [N, N, N·m]"),
        ("--w-d", EXAMPLE_W_D, "FX,FY,M", "disturbance wrench on the platform at B [N, N, N·m]"),
    ):
        a.add_argument(flag, type=_floats, default=list(default), metavar=metavar, help=what)
    a.add_argument(
        "--size",
        type=_number(float, positive=True),
        default=1.0,
        help="size factor of the arms' link lengths (positive)",
    )
    a.add_argument(
        "--tau-max",
        type=_number(float, positive=True),
        default=None,
        help="also run the QP with this torque limit on every joint [N·m] (positive)",
    )
    a.add_argument("--backend", default=None, help="QP backend for --tau-max")
    a.set_defaults(func=_cmd_allocate)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; returns the exit code (2 for a rejected input, 1 for a failed run)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        code: int = args.func(args)
    except UsageError as exc:
        print(f"{parser.prog}: error: {exc}", file=sys.stderr)
        return 2
    except AllocationError as exc:
        print(f"{parser.prog}: error: {type(exc).__name__}: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"{parser.prog}: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"{parser.prog}: interrupted", file=sys.stderr)
        return 130
    return code


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
