"""Command-line interface: ``dualarm-alloc COMMAND``.

``reproduce``
    The paper's scenario end to end: CSV tables, figures and a report.
``allocate``
    Torques and audits of the closed forms (and the QP with ``--tau-max``)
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
    from pathlib import Path

    from .scenario.figures import write_figures
    from .scenario.report import write_csv, write_report, write_sweep_csv
    from .scenario.run import ScenarioConfig, run_scenario, size_sweep

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    config = ScenarioConfig(steps=args.steps, seed=args.seed, backend=args.backend)
    res = run_scenario(config, progress=Progress("scenario"))
    write_csv(res, out / "scenario.csv")
    sweep = None
    if not args.no_sweep:
        sweep = size_sweep(
            config, current_scale=res.current_scale, progress=Progress("size sweep")
        )
        write_sweep_csv(sweep, out / "size_sweep.csv")
    figures = [] if args.no_figures else write_figures(res, sweep, out)
    write_report(res, sweep, out / "report.md", figures)
    print(
        f"wrote {out / 'scenario.csv'}, {len(figures)} figures and {out / 'report.md'} "
        f"(scenario {res.elapsed:.1f} s)"
    )
    return 0


def _cmd_bench(args: argparse.Namespace) -> int:
    from pathlib import Path

    from .bench.runner import run_benchmark

    out = Path(args.out)
    rows = run_benchmark(
        quick=args.quick,
        out=out,
        seed=args.seed,
        log=lambda m: print(m, file=sys.stderr, flush=True),
    )
    print(f"wrote {len(rows)} rows to {out / 'latest.csv'} and {out / 'report.md'}")
    return 0


def _cmd_allocate(args: argparse.Namespace) -> int:
    robot = DualArm.paper().scaled(args.size)
    q, f_e, w_d = np.array(args.q), np.array(args.f_e), np.array(args.w_d)
    results = [allocate(robot, q, f_e, w_d, method=m) for m in ("none", "paper", "exact")]
    if args.tau_max is not None:
        from .limits import Limits

        results.append(
            allocate(
                robot, q, f_e, w_d, method="qp", limits=Limits(args.tau_max), backend=args.backend
            )
        )
    print(f"q   = {_fmt(q)} rad")
    print(f"f_e = {_fmt(f_e)}   w_d = {_fmt(w_d)}\n")
    print(_table(results, f_e))
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``dualarm-alloc``."""
    p = argparse.ArgumentParser(prog="dualarm-alloc", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser("reproduce", help="the paper's scenario: tables, figures, report")
    r.add_argument("--out", default="out", help="output folder (default: out)")
    r.add_argument("--seed", type=int, default=0, help="seed of the current (default 0)")
    r.add_argument("--backend", default=None, help="QP backend (default: the library's)")
    r.add_argument("--steps", type=int, default=1001, help="time steps (default 1001)")
    r.add_argument("--no-sweep", action="store_true", help="skip the size-factor sweep")
    r.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    r.set_defaults(func=_cmd_reproduce)
    b = sub.add_parser("bench", help="the benchmark suite: closed forms, QPs and peers")
    b.add_argument("--quick", action="store_true", help="a small smoke run (< 60 s)")
    b.add_argument("--out", default="benchmarks/results", help="default: benchmarks/results")
    b.add_argument("--seed", type=int, default=0)
    b.set_defaults(func=_cmd_bench)
    a = sub.add_parser("allocate", help="torques and audits for one configuration")
    a.add_argument("--q", type=_floats, default=list(DESIGN_Q), help="6 joint angles [rad]")
    a.add_argument("--f-e", type=_floats, default=list(DESIGN_F_E), help="task wrench [N N Nm]")
    a.add_argument("--w-d", type=_floats, default=list(DESIGN_W_D), help="disturbance [N N Nm]")
    a.add_argument("--size", type=float, default=1.0, help="size factor of the arms")
    a.add_argument("--tau-max", type=float, default=None, help="also run the QP with this limit")
    a.add_argument("--backend", default=None, help="QP backend for --tau-max")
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
