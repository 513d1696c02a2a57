"""The first call on a cold numba cache: how long each shape takes to compile.

``python -m benchmarks.coldstart [--out DIR]`` runs ``dualarm-alloc warmup`` in a
fresh interpreter with an empty cache directory (``NUMBA_CACHE_DIR``), so that
every kernel compiles as on a fresh clone, and writes ``coldstart.md`` and
``coldstart.json``: the seconds of each first call (the planar closed forms,
the QP of 3 + 3, with thrusters, of the 4 + 5 robot, a batch, the UVMS's QP and
dynamics, ...), each counted after the ones before it (kernels they share are
compiled once, by the first), and their sum. The goal is 15 s in all; a second
run on the warm cache shows what loading the cache costs.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
import tempfile
import time
from typing import Any

__all__ = ["cold_start", "main"]

GOAL_S = 15.0
_LINE = re.compile(r"^(?P<name>.+?)\s+(?P<s>\d+(?:\.\d+)?) s$")


def _warmup(cache: str) -> tuple[dict[str, float], float]:
    env = {**os.environ, "NUMBA_CACHE_DIR": cache}
    t0 = time.perf_counter()
    out = subprocess.run([sys.executable, "-m", "dualarm_alloc", "warmup"], env=env,
                         capture_output=True, text=True, check=True)  # fmt: skip
    wall = time.perf_counter() - t0
    times = {}
    for line in out.stderr.splitlines():
        m = _LINE.match(line.strip())
        if m:
            times[m["name"].strip()] = float(m["s"])
    return times, wall


def cold_start() -> dict[str, Any]:
    """The warm-up's first calls on an empty cache, then on the cache it filled."""
    with tempfile.TemporaryDirectory() as cache:
        cold, cold_wall = _warmup(cache)
        warm, warm_wall = _warmup(cache)
    return {"cold": cold, "cold_wall_s": cold_wall, "warm": warm, "warm_wall_s": warm_wall}


def report(r: dict[str, Any]) -> str:
    """The table of :func:`cold_start` (Markdown)."""
    total = sum(r["cold"].values())
    rows = [
        "# First calls on a cold numba cache",
        "",
        f"Generated {time.strftime('%Y-%m-%d %H:%M')} by `python -m benchmarks.coldstart`: "
        "`dualarm-alloc warmup` in a fresh interpreter with an empty `NUMBA_CACHE_DIR`, then "
        "again on the cache it filled. Each first call is counted after the ones above it.",
        "",
        "| first call | cold [s] | warm cache [s] |",
        "|---|---|---|",
    ]
    for name, s in r["cold"].items():
        rows.append(f"| {name} | {s:.1f} | {r['warm'].get(name, float('nan')):.2f} |")
    verdict = "met" if total <= GOAL_S else "missed"
    rows += [
        f"| **all** | **{total:.1f}** (goal <= {GOAL_S:g}: {verdict}) | "
        f"{sum(r['warm'].values()):.2f} |",
        "",
        f"The interpreter's whole wall time: {r['cold_wall_s']:.1f} s cold, "
        f"{r['warm_wall_s']:.1f} s warm (imports included).",
        "",
    ]
    return "\n".join(rows)


def main(argv: list[str] | None = None) -> int:
    """Measure and write coldstart.md and coldstart.json into --out."""
    from benchmarks.goals import parser, write_goals

    p = parser("coldstart", __doc__)
    args = p.parse_args(argv)
    return write_goals(args.out, "coldstart", cold_start(), report)


if __name__ == "__main__":
    sys.exit(main())
