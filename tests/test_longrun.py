"""A shortened long run: no heap growth, and the same torques as a fresh process."""

from __future__ import annotations

from benchmarks.longrun import long_run


def test_long_run_neither_grows_nor_drifts() -> None:
    out = long_run(steps=10_000, traj_steps=41)
    assert out["same_as_fresh_process"]
    # Over the second half of the run the traced heap must not grow by more
    # than a few small objects (the allocator's free lists fill in the first).
    assert out["memory_growth_B"] < 16 * 1024, out["checkpoints"]
