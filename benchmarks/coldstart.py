"""The first call on a cold numba cache: how long each shape takes to compile.

``python -m benchmarks.coldstart [--out DIR]`` runs ``dualarm-alloc warmup`` in a
fresh interpreter with an empty cache directory (``NUMBA_CACHE_DIR``), so that
every kernel compiles as on a fresh clone, and writes ``coldstart.md`` and
``coldstart.json``: the seconds of each first call (the planar closed forms,
the QP of 3 + 3, with thrusters, of the 4 + 5 robot, a batch, the UVMS's QP and
dynamics, ...), each counted after the ones before it (kernels they share are
compiled once, by the first), and their sum. The goal is 15 s in all; a second
run on the warm cache shows what loading the cache costs.

The cold run also records numba's own compile events (``numba:compile``): the
seconds of each kernel compiled from Python (with everything it calls compiled
inside it), and of the kernels and numba overloads those call, so that the
report says where the compile time goes.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

__all__ = ["cold_start", "main"]

GOAL_S = 15.0
_LINE = re.compile(r"^(?P<name>.+?)\s+(?P<s>\d+(?:\.\d+)?) s$")


#: The warm-up, with numba's compile events written to the file ``$DUALARM_COMPILES``.
_RECORDED = """
import json, os, sys, time
from numba.core import event

def kernel(ev):
    f = getattr(ev.data.get("dispatcher"), "py_func", None)
    return f"{f.__module__}.{f.__qualname__}" if f is not None else "?"

class Compiles(event.Listener):
    def __init__(self):
        self.starts, self.rows = [], []
    def on_start(self, ev):
        self.starts.append((time.perf_counter(), kernel(ev)))
    def on_end(self, ev):
        t0, name = self.starts.pop()
        parent = self.starts[-1][1] if self.starts else None
        self.rows.append({"kernel": name, "s": time.perf_counter() - t0,
                          "depth": len(self.starts), "parent": parent})

compiles = Compiles()
event.register("numba:compile", compiles)
from dualarm_alloc.cli import main
code = main(["warmup"])
with open(os.environ["DUALARM_COMPILES"], "w") as f:
    json.dump(compiles.rows, f)
sys.exit(code)
"""


def _warmup(cache: str, record: Path | None = None) -> tuple[dict[str, float], float]:
    env = {**os.environ, "NUMBA_CACHE_DIR": cache}
    cmd = [sys.executable, "-m", "dualarm_alloc", "warmup"]
    if record is not None:
        env["DUALARM_COMPILES"] = str(record)
        cmd = [sys.executable, "-c", _RECORDED]
    t0 = time.perf_counter()
    out = subprocess.run(cmd, env=env, capture_output=True, text=True, check=True)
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
        record = Path(cache) / "compiles.json"
        cold, cold_wall = _warmup(cache, record)
        compiles = json.loads(record.read_text())
        warm, warm_wall = _warmup(cache)
    return {"cold": cold, "cold_wall_s": cold_wall, "warm": warm, "warm_wall_s": warm_wall,
            "compiles": compiles}  # fmt: skip


def _largest(compiles: list[dict[str, Any]], depth: int, n: int) -> list[tuple[str, float, int]]:
    """The ``n`` kernels of the largest compile time at ``depth``: name, seconds, times."""
    total: dict[str, list[float]] = {}
    for c in compiles:
        if c["depth"] == depth:
            total.setdefault(c["kernel"], []).append(c["s"])
    out = sorted(((k, sum(v), len(v)) for k, v in total.items()), key=lambda x: -x[1])
    return out[:n]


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
    compiles = r.get("compiles")
    if compiles:
        rows += [
            "Where the cold compile goes (numba's `numba:compile` events; a kernel's seconds "
            "include what it calls, compiled inside it):",
            "",
            "| kernel compiled from Python | [s] | | what they call, largest | [s] |",
            "|---|---|---|---|---|",
        ]
        top, inner = _largest(compiles, 0, 8), _largest(compiles, 1, 8)
        for i in range(max(len(top), len(inner))):
            a = (f"`{top[i][0]}`", f"{top[i][1]:.1f}") if i < len(top) else ("", "")
            b = (f"`{inner[i][0]}`", f"{inner[i][1]:.1f}") if i < len(inner) else ("", "")
            rows.append(f"| {a[0]} | {a[1]} | | {b[0]} | {b[1]} |")
        own = [c for c in compiles if c["kernel"].startswith("numba.")
               and not (c["parent"] or "").startswith("numba.")]  # fmt: skip
        rows += ["", f"numba's own overloads (its library code) compiled into them: "
                 f"{sum(c['s'] for c in own):.1f} s in {len(own)} compilations.", ""]  # fmt: skip
    return "\n".join(rows)


def main(argv: list[str] | None = None) -> int:
    """Measure and write coldstart.md and coldstart.json into --out."""
    from benchmarks.goals import parser, write_goals

    p = parser("coldstart", __doc__)
    args = p.parse_args(argv)
    return write_goals(args.out, "coldstart", cold_start(), report)


if __name__ == "__main__":
    sys.exit(main())
