"""A long run through the QP allocator: memory must not grow, results must not drift.

The paper trajectory (prepared kinematics) is replayed ``steps`` times through
the default QP with the scenario's torque limit while ``tracemalloc`` watches
the Python heap; the torques of the first pass are then recomputed in a fresh
interpreter and compared bit for bit.
"""

from __future__ import annotations

import hashlib
import subprocess
import sys
import time
import tracemalloc
from typing import Any

import numpy as np

__all__ = ["long_run"]

_FRESH = """
import hashlib, numpy as np
from dualarm_alloc import allocate, Limits
from dualarm_alloc.scenario import ScenarioConfig, run_scenario
res = run_scenario(ScenarioConfig(steps={traj}))
lim = Limits(res.config.tau_max)
h = hashlib.sha256()
for k in range(len(res.t)):
    kin = res.robot.kinematics(res.q[k])
    r = allocate(res.robot, kin, res.f_e[k], res.w_d[k], method="qp", limits=lim)
    h.update(r.tau.tobytes())
print(h.hexdigest())
"""


def long_run(steps: int = 100_000, traj_steps: int = 201) -> dict[str, Any]:
    """Run ``steps`` allocations; returns memory, timing and the determinism check."""
    from dualarm_alloc import Limits, allocate
    from dualarm_alloc.scenario import ScenarioConfig, run_scenario

    res = run_scenario(ScenarioConfig(steps=traj_steps))
    robot, lim = res.robot, Limits(res.config.tau_max)
    kins = [robot.kinematics(q) for q in res.q]
    n = len(kins)
    first = hashlib.sha256()
    tracemalloc.start()
    checkpoints: list[tuple[int, int]] = []
    t0 = time.perf_counter()
    for k in range(steps):
        i = k % n
        r = allocate(robot, kins[i], res.f_e[i], res.w_d[i], method="qp", limits=lim)
        if k < n:
            first.update(r.tau.tobytes())
        if (k + 1) % max(1, steps // 10) == 0:
            checkpoints.append((k + 1, tracemalloc.get_traced_memory()[0]))
    elapsed = time.perf_counter() - t0
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    fresh = subprocess.run(
        [sys.executable, "-c", _FRESH.format(traj=traj_steps)],
        capture_output=True,
        text=True,
        check=True,
    ).stdout.strip()
    # Python's allocator free lists fill during the first thousand or so calls
    # (bounded, not a leak); growth is measured over the second half.
    base = checkpoints[len(checkpoints) // 2 - 1][1] if len(checkpoints) >= 2 else 0
    return {
        "steps": steps,
        "elapsed_s": elapsed,
        "per_step_us": elapsed / steps * 1e6,
        "memory_half_B": base,
        "memory_last_checkpoint_B": checkpoints[-1][1] if checkpoints else 0,
        "memory_growth_B": (checkpoints[-1][1] - base) if checkpoints else 0,
        "memory_peak_B": peak,
        "checkpoints": checkpoints,
        "same_as_fresh_process": fresh == first.hexdigest(),
        "max_abs_tau": float(np.max(np.abs(r.tau))),
    }
