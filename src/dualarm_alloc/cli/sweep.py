"""``dualarm-alloc sweep``: a campaign, every point of a grid on Dask, one Parquet row each."""

from __future__ import annotations

import argparse
import signal
import sys
from pathlib import Path
from typing import Any

from .common import Progress, Subparsers, UsageError, add_out, number, out_dir

__all__ = ["add", "grid_path", "parameters_table", "run"]


def add(sub: Subparsers, fmt: type[argparse.HelpFormatter]) -> None:
    """The ``sweep`` subcommand."""
    w = sub.add_parser(
        "sweep",
        help="a campaign: a grid or Monte Carlo of runs on Dask, rows in Parquet",
        description="Run every point of a grid file (TOML: kind = 'scenario' or 'simulate', "
        "fixed settings, and [grid] lists or samples = N) and write one row per point to a "
        "Parquet dataset under --out. A rerun with the same --out skips the points already "
        "written; Ctrl-C or SIGTERM leaves only complete rows. --grid also takes the name of "
        "a shipped grid: capability, fig7_seeds, thrust_season, simulate, speed.",
        formatter_class=fmt,
    )
    w.add_argument("--grid", default=None, help="grid file (TOML), or a shipped grid's name")
    add_out(w, None, "dataset folder")
    w.add_argument(
        "--parameters",
        action="store_true",
        help="list every parameter a grid can set (kinds, type, default, unit) and stop",
    )
    w.add_argument(
        "--engine",
        choices=("local", "dask", "serial"),
        default="local",
        help="local: a Dask LocalCluster here; dask: an existing cluster (--scheduler); "
        "serial: this process, no Dask",
    )
    w.add_argument("--scheduler", default=None, help="tcp://HOST:PORT of --engine dask")
    w.add_argument(
        "--workers",
        type=number(int, positive=True),
        default=None,
        help="worker processes of --engine local (default: one per core)",
    )
    w.add_argument(
        "--yes",
        action="store_true",
        help=f"run a grid of more than {1_000_000:,} points (refused without)",
    )
    w.add_argument(
        "--extend",
        action="store_true",
        help="--out holds another grid's campaign and this grid adds points to it (more "
        "seeds, a longer list): run it there (one folder holds one campaign otherwise)",
    )
    w.set_defaults(func=run)


def grid_path(text: str) -> Path:
    """A grid file, or the name of a shipped one (``capability``, ``fig7_seeds``, ...)."""
    p = Path(text)
    if p.exists():
        return p
    from importlib import resources

    shipped = resources.files("dualarm_alloc") / "data" / "grids" / f"{text}.toml"
    if shipped.is_file():
        return Path(str(shipped))
    names = sorted(
        f.name.removesuffix(".toml")
        for f in (resources.files("dualarm_alloc") / "data" / "grids").iterdir()
    )
    raise UsageError(f"--grid {text}: no such file, nor a shipped grid ({', '.join(names)})")


def parameters_table() -> str:
    """Every campaign parameter: its kinds, type, default, unit and meaning."""
    from ..campaign import PARAMETERS

    lines = []
    for p in PARAMETERS.values():
        default = "unset" if p.default is None else repr(p.default)
        unit = f" [{p.unit}]" if p.unit else ""
        choices = f" one of {', '.join(p.choices)};" if p.choices else ""
        lines.append(
            f"{p.name:<18} {'/'.join(p.kinds):<18} {p.type.__name__:<5} {default:<8}"
            f"{unit}{choices} {p.doc}"
        )
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    """Run the campaign's points not yet written, with a progress bar."""
    from ..campaign import CampaignInterrupted, load_grid, run_campaign
    from ..campaign.grid import MAX_POINTS, MAX_WORK

    if args.parameters:
        print(parameters_table())
        return 0
    if args.grid is None or args.out is None:
        raise UsageError("sweep needs --grid and --out (or --parameters to list them)")
    grid = load_grid(grid_path(args.grid), max_points=None if args.yes else MAX_POINTS)
    out = out_dir(args.out)
    if args.engine == "dask" and not args.scheduler:
        raise UsageError("--engine dask needs --scheduler tcp://HOST:PORT")
    if args.scheduler and args.engine != "dask":
        raise UsageError("--scheduler is for --engine dask")
    if args.workers and args.engine != "local":
        raise UsageError(f"--workers is for --engine local, not {args.engine}")

    def stop(signum: int, frame: Any) -> None:
        raise KeyboardInterrupt

    work = grid.work()
    if work > MAX_WORK and not args.yes:
        raise UsageError(
            f"--grid {args.grid}: {len(grid):,} points, about {work / 3600:.0f} h of one "
            "worker's time: --yes to run it"
        )
    previous = signal.signal(signal.SIGTERM, stop)
    print(
        f"{grid.kind} campaign: {len(grid):,} points in chunks of {grid.chunk}, engine "
        f"{args.engine}"
        + (f" ({args.workers} workers)" if args.workers else "")
        + f"; about {_duration(work)} of one worker's time (a rough estimate)",
        file=sys.stderr,
    )
    try:
        summary = run_campaign(
            grid,
            out,
            engine=args.engine,
            scheduler=args.scheduler,
            workers=args.workers,
            progress=Progress("campaign", unit="points"),
            extend=args.extend,
        )
    except CampaignInterrupted as exc:
        print(f"dualarm-alloc: {exc}", file=sys.stderr)
        return 130
    finally:
        signal.signal(signal.SIGTERM, previous)
    for name, why in summary.damaged:
        print(f"dualarm-alloc: {name}: {why}; moved to _damaged/, its points computed again",
              file=sys.stderr)  # fmt: skip
    start = f", the engine's start {summary.startup:.1f} s" if summary.startup else ""
    print(f"{summary} in {summary.elapsed:.1f} s{start}; read with pandas.read_parquet('{out}')")
    return 0


def _duration(seconds: float) -> str:
    """A work estimate in words: seconds, minutes or hours."""
    if seconds < 90:
        return f"{seconds:.0f} s"
    if seconds < 5400:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.1f} h"
