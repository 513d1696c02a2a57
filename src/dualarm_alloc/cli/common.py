"""What every command of the CLI shares: the parser, argument types, shared options, output.

The options that several commands take (``--out``, ``--seed``, ``--backend``,
``--no-figures``) are defined once here (:func:`add_out`, :func:`add_seed`,
:func:`add_backend`, :func:`add_no_figures`). A user's mistake is a
:class:`UsageError`: one line on stderr and exit code 2, never a traceback.
"""

from __future__ import annotations

import argparse
import math
import re
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, NoReturn

import numpy as np

from ..exceptions import AllocationError
from ..result import AllocationResult

__all__ = [
    "EXAMPLE_F_E",
    "EXAMPLE_Q",
    "EXAMPLE_W_D",
    "Parser",
    "Progress",
    "Subparsers",
    "UsageError",
    "add_backend",
    "add_no_figures",
    "add_out",
    "add_robot",
    "add_seed",
    "backend_name",
    "floats",
    "number",
    "out_dir",
    "result_table",
    "robot_arg",
]

#: The worked example of docs/design.md: the paper robot's configuration [rad],
#: task wrench and disturbance [N, N, N·m].
EXAMPLE_Q = (-1.1, -1.3, 1.0, float(np.pi / 2 - 0.6), -1.2, -0.9)
EXAMPLE_F_E = (10.0, 50.0, 0.0)
EXAMPLE_W_D = (150.0, -80.0, 12.0)


#: What ``ArgumentParser.add_subparsers`` returns: each command adds its parser to it
#: (argparse names no public type for it; it is generic only to the type checker).
if TYPE_CHECKING:
    from ..robot import Robot

    Subparsers = argparse._SubParsersAction[Any]
else:
    Subparsers = argparse._SubParsersAction


class UsageError(Exception):
    """A user's mistake on the command line: printed as one line, exit code 2."""


class Parser(argparse.ArgumentParser):
    """argparse with one-line errors (argparse prints the usage block too)."""

    def error(self, message: str) -> NoReturn:
        """Exit with ``message`` on one line and code 2."""
        self.exit(2, f"{self.prog}: error: {message} (see --help)\n")


def floats(text: str) -> list[float]:
    """An argparse type: comma- or space-separated finite numbers (no empty entries)."""
    # One comma (with spaces around it, or not) or spaces separate two numbers; a
    # stray comma ("1,,2") is a mistake, not a separator.
    parts = re.split(r"\s*,\s*|\s+", text.strip())
    if not parts or any(not p for p in parts):
        raise argparse.ArgumentTypeError(f"expected numbers separated by commas, got {text!r}")
    try:
        values = [float(v) for v in parts]
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"expected numbers, got {text!r}") from exc
    if not all(math.isfinite(v) for v in values):
        raise argparse.ArgumentTypeError(f"expected finite numbers, got {text!r}")
    return values


def number(
    kind: Callable[[str], float], positive: bool, least: float | None = None
) -> Callable[[str], float]:
    """An argparse type: a finite number of ``kind``, optionally positive or at least ``least``."""

    def parse(text: str) -> float:
        try:
            value = kind(text)
        except ValueError as exc:
            what = "an integer" if kind is int else "a number"
            raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}") from exc
        if not math.isfinite(value):
            raise argparse.ArgumentTypeError(f"must be finite, got {text}")
        if positive and value <= 0:
            raise argparse.ArgumentTypeError(f"must be positive, got {text}")
        if least is not None and value < least:
            raise argparse.ArgumentTypeError(f"must be at least {least:g}, got {text}")
        return value

    return parse


def add_out(p: argparse.ArgumentParser, default: str | None, what: str = "output folder") -> None:
    """``--out DIR``: where the command writes (created if missing)."""
    p.add_argument("--out", default=default, help=f"{what}, created if missing")


def add_seed(p: argparse.ArgumentParser, what: str = "seed of the current") -> None:
    """``--seed N``: a non-negative integer."""
    p.add_argument("--seed", type=number(int, positive=False, least=0), default=0, help=what)


def add_backend(
    p: argparse.ArgumentParser, what: str = "QP backend (default: the library's)"
) -> None:
    """``--backend NAME``: a QP backend of the registry."""
    p.add_argument("--backend", default=None, help=what)


def add_robot(p: argparse.ArgumentParser, default: str = "paper") -> None:
    """``--robot paper|uvms|PATH.urdf``, with a URDF's ``--vehicle --clamp --tool --point-b``."""
    p.add_argument(
        "--robot",
        default=default,
        help="paper, uvms, or the path of a URDF file (needs --vehicle, --clamp, --tool)",
    )
    p.add_argument("--vehicle", default=None, help="URDF link of the vehicle")
    p.add_argument("--clamp", default=None, help="URDF link held at O by the structure")
    p.add_argument("--tool", default=None, help="URDF link whose origin is the tool point E")
    p.add_argument(
        "--point-b", type=floats, default=None, metavar="X,Y,Z",
        help="B in the vehicle frame [m] (default its origin)",
    )  # fmt: skip


def robot_arg(args: argparse.Namespace) -> Robot:
    """The robot of :func:`add_robot`'s options: the paper's, the shipped UVMS, or a URDF file."""
    from ..model import DualArm

    frames = (args.vehicle, args.clamp, args.tool)
    if args.robot == "paper":
        if any(f is not None for f in frames) or args.point_b is not None:
            raise UsageError("--vehicle/--clamp/--tool/--point-b need --robot PATH.urdf")
        return DualArm.paper().scaled(getattr(args, "size", 1.0))
    if getattr(args, "size", 1.0) != 1.0:
        raise UsageError("--size scales the planar paper robot only")
    from ..spatial import SpatialDualArm

    if args.robot == "uvms":
        if any(f is not None for f in frames):
            raise UsageError("--robot uvms names its own frames; --vehicle etc. are for a URDF")
        return SpatialDualArm.uvms()
    if any(f is None for f in frames):
        missing = [
            n for n, f in zip(("--vehicle", "--clamp", "--tool"), frames, strict=True) if f is None
        ]
        raise UsageError(f"--robot {args.robot}: a URDF needs {', '.join(missing)}")
    if args.point_b is not None and len(args.point_b) != 3:
        raise UsageError(f"--point-b: expected 3 numbers, got {len(args.point_b)}")
    return SpatialDualArm.from_urdf(
        args.robot, vehicle=args.vehicle, clamp=args.clamp, tool=args.tool, point_b=args.point_b
    )


def add_no_figures(p: argparse.ArgumentParser) -> None:
    """``--no-figures``: skip the PNG figures."""
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures")


def out_dir(path: str, flag: str = "--out") -> Path:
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


def backend_name(name: str | None) -> str | None:
    """``name`` if it is an installed backend (``None`` for the default), else a UsageError."""
    if name is None:
        return None
    from ..allocators.backends import available_backends, get_backend

    try:
        get_backend(name)
    except AllocationError as exc:
        raise UsageError(f"--backend {name}: {exc}; installed: {available_backends()}") from exc
    return name


def _fmt(v: np.ndarray) -> str:
    return " ".join(f"{x:10.4f}" for x in v)


def result_table(results: Sequence[AllocationResult], f_e: np.ndarray) -> str:
    """The torques and audits of each result, as text."""
    lines = []
    for r in results:
        a = r.audit
        lines += [
            f"method {r.method}  status {r.status.value}  solver {r.solver or 'closed form'}  "
            f"route {r.route}  {r.solve_time * 1e6:.1f} us",
            f"  tau [N·m]            {_fmt(r.tau)}",
            f"  w_e audited [N, N·m] {_fmt(a.w_e)}   (asked {_fmt(f_e)})",
            f"  w_e paper bookkeeping{_fmt(r.residuals.task_paper + f_e)}",
            f"  s on platform        {_fmt(a.s)}",
            f"  w_O on clamp         {_fmt(a.w_O)}",
            "",
        ]
    return "\n".join(lines)


class Progress:
    """A progress bar on stderr: redrawn in place on a terminal, a line per quarter in a log.

    With ``unit`` (say ``"points"``) it also shows ``done/total unit`` and the
    time left, from the rate so far.
    """

    def __init__(self, label: str, unit: str | None = None) -> None:
        self.label = label
        self.unit = unit
        self.tty = sys.stderr.isatty()
        self._last = -1
        self._start = time.monotonic()

    def __call__(self, done: int, total: int) -> None:
        """Show ``done`` of ``total``."""
        pct = 100 * done // max(total, 1)
        step = 1 if self.tty else 25
        if pct // step == self._last // step and done != total:
            return
        self._last = pct
        bar = f"{self.label:<12} [{'#' * (pct // 4):<25}] {pct:3d}%"
        if self.unit is not None:
            bar += f" {done}/{total} {self.unit}"
            elapsed = time.monotonic() - self._start
            if 0 < done < total:
                left = elapsed * (total - done) / done
                bar += f", {int(left // 60)}:{int(left % 60):02d} left"
            elif done == total:
                bar += f" in {elapsed:.1f} s"
        if self.tty:
            print("\r" + bar, end="\n" if done == total else "", file=sys.stderr, flush=True)
        else:
            print(bar, file=sys.stderr, flush=True)
