"""``dualarm-alloc warmup``: compile every kernel ahead, so that no first call waits.

numba caches what it compiles on disk, beside the package; the first call of
each kernel on a machine compiles it (minutes on a slow machine, in all). This
command makes those first calls now, one shape after another, and says how
long each took: the planar closed forms and QP (3 + 3, with thrusters, 4 + 5),
a batch, the UVMS (with Pinocchio), its dynamics, and a simulated step of each
robot (with MuJoCo). A second run takes seconds.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from time import perf_counter
from typing import Any

from .common import Subparsers

__all__ = ["add", "run", "steps"]


def add(sub: Subparsers, fmt: type[argparse.HelpFormatter]) -> None:
    """The ``warmup`` subcommand."""
    w = sub.add_parser(
        "warmup",
        help="compile every kernel ahead (the first calls then do not wait)",
        description="Compile the library's numba kernels now, for every problem shape, and "
        "cache them on disk: the planar closed forms and QP, thrusters, the 4 + 5 robot, a "
        "batch, the UVMS and its dynamics (with Pinocchio), a simulated step of each robot (with "
        "MuJoCo).",
        formatter_class=fmt,
    )
    w.set_defaults(func=run)


def steps() -> list[tuple[str, Callable[[], Any]]]:
    """``(name, call)`` of every shape the warm-up compiles, the extras' where installed."""
    import importlib.util

    import numpy as np

    from ..allocate import allocate
    from ..batch import allocate_batch
    from ..limits import Limits, Thrusters
    from ..model import DualArm

    paper = DualArm.paper()
    q = np.array([-1.1, -1.3, 1.0, np.pi / 2 - 0.6, -1.2, -0.9])
    f, w = np.array([10.0, 50.0, 0.0]), np.array([150.0, -80.0, 12.0])
    r45 = DualArm(clamp_hand=0.1, clamp_links=(0.30, 0.25, 0.20, 0.15), platform=0.25,
                  task_links=(0.30, 0.20, 0.15), task_hand=0.1)  # fmt: skip
    q45 = np.array([0.3, -0.4, 0.5, -0.6, 0.7, -0.2, 0.4, -0.3, 0.2])
    out: list[tuple[str, Callable[[], Any]]] = [
        ("planar closed forms", lambda: [allocate(paper, q, f, w, m) for m in ("none", "paper",
                                                                               "exact")]),
        ("planar QP (3 + 3)", lambda: allocate(paper, q, f, w, "qp", limits=Limits(20.0))),
        ("planar QP with thrusters", lambda: allocate(
            paper, q, f, w, "qp", limits=Limits(20.0), thrusters=Thrusters.planar(60.0, 15.0)
        )),
        ("QP of the 4 + 5 robot", lambda: allocate(r45, q45, f, w, "qp", limits=Limits(15.0))),
        ("a batch", lambda: allocate_batch(paper, np.array([q, q]), np.array([f, f]),
                                           np.array([w, w]), "qp", limits=Limits(20.0))),
    ]  # fmt: skip
    if importlib.util.find_spec("pinocchio") is not None:
        from ..spatial import SpatialDualArm, uvms

        def uvms_qp() -> Any:
            robot = SpatialDualArm.uvms()
            f6, w6 = np.array([0.0, 0.0, -100.0, 0, 0, 0]), np.array([200.0, 50, 0, 0, 0, 10])
            lim = Limits.from_urdf(robot)
            allocate(robot, uvms.HOME, f6, w6, "qp", limits=lim)
            allocate(robot, uvms.HOME, f6, w6, "qp", limits=lim, thrusters=uvms.thrusters())
            z = np.full(12, 0.1)
            return allocate(robot, uvms.HOME, f6, w6, "qp", limits=lim, qd=z, qdd=z)

        out.append(("the UVMS's QP and its dynamics", uvms_qp))
        out.append(("planar dynamics", lambda: allocate(paper, q, f, w, qd=np.full(6, 0.1),
                                                        qdd=np.full(6, 0.1))))  # fmt: skip
    if importlib.util.find_spec("mujoco") is not None:
        from ..sim import simulate

        out.append(("a simulated control step", lambda: simulate(duration=0.01)))
        if importlib.util.find_spec("pinocchio") is not None:  # the hull's fluid, compiled
            from ..spatial import SpatialDualArm

            out.append(("a simulated UVMS step", lambda: simulate(SpatialDualArm.uvms(),
                                                                 duration=0.005)))  # fmt: skip
    return out


def run(args: argparse.Namespace) -> int:
    """Make every first call now; one line each with its time."""
    start = perf_counter()
    for name, call in steps():
        t0 = perf_counter()
        call()
        print(f"{name:34s} {perf_counter() - t0:7.1f} s", file=sys.stderr)
    print(f"warm: every kernel compiled and cached ({perf_counter() - start:.1f} s)")
    return 0
