"""``dualarm-alloc sweep-figures``: a campaign's capability map and Fig. 7 bands."""

from __future__ import annotations

import argparse
from pathlib import Path

from .common import Subparsers, UsageError, number, out_dir

__all__ = ["add", "run"]


def add(sub: Subparsers, fmt: type[argparse.HelpFormatter]) -> None:
    """The ``sweep-figures`` subcommand."""
    f = sub.add_parser(
        "sweep-figures",
        help="a campaign's figures: capability map, Fig. 7 bands, speed map",
        description="Draw what a campaign's rows support: the capability map (over vehicle "
        "positions and current directions, for one torque limit) and the Monte Carlo Fig. 7 "
        "(added torque against size factor, bands over seeds).",
        formatter_class=fmt,
    )
    f.add_argument("dir", help="the campaign's dataset folder")
    f.add_argument(
        "--out",
        default=None,
        help="folder for the PNG files (default: dir/_figures, which Parquet readers skip)",
    )
    f.add_argument(
        "--tau-max",
        type=number(float, positive=True),
        default=None,
        help="the torque limit to map, when the campaign has several [N·m]",
    )
    f.add_argument("--method", default=None, help="the method to map (default qp, if present)")
    f.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Draw the figures the campaign's rows support."""
    from ..campaign import PARAMETERS, read_results
    from ..campaign.figures import capability_map, fig7_bands, speed_map

    df = read_results(args.dir)
    # Beside the rows, in a folder the Parquet reader skips (its name starts with "_").
    out = out_dir(args.out or str(Path(args.dir) / "_figures"), "--out")
    params = [c for c in df.columns if c in PARAMETERS]
    varied = {c for c in params if df[c].nunique(dropna=True) > 1}
    written = []
    if {"vehicle_dx", "vehicle_dy"} & varied:
        x, y = ("vehicle_dx", "vehicle_dy")
        if "vehicle_dx" not in varied or "vehicle_dy" not in varied:
            x = "vehicle_dx" if "vehicle_dx" in varied else "vehicle_dy"
            y = "current_direction"
        facet = "current_direction" if y != "current_direction" and (
            "current_direction" in varied) else None  # fmt: skip
        method = args.method or ("qp" if "qp" in set(df["method"]) else None)
        tau = args.tau_max
        if tau is None and "tau_max" in varied:
            tau = float(sorted(df["tau_max"].unique())[0])
        path = out / "capability_map.png"
        capability_map(df, x=x, y=y, facet=facet, tau_max=tau, method=method, path=path)
        written.append(path)
    if "size_factor" in varied and "seed" in varied:
        path = out / "fig7_bands.png"
        fig7_bands(df, path=path)
        written.append(path)
    if {"task_duration", "feedforward"} <= varied and "current_speed" in df.columns:
        path = out / "speed_map.png"
        speed_map(df, method=args.method, path=path)
        written.append(path)
    if not written:
        raise UsageError(
            f"{args.dir}: the campaign varies the parameters {sorted(varied)}; the figures "
            "need vehicle_dx or vehicle_dy (capability map), size_factor and seed "
            "(Fig. 7 bands), or task_duration and feedforward (the speed map)"
        )
    print("wrote " + ", ".join(str(p) for p in written))
    return 0
