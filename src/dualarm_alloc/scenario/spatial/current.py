r"""The spatial scenario's current: speed, heading and elevation, each Gauss–Markov.

The same saturated first-order process as the planar scenario's
(:class:`~dualarm_alloc.scenario.current.GaussMarkov`; Fossen 1994, Sect. 3.2).
The water velocity is :math:`v_c = V\,R_G\,(\cos e \cos h,\ \cos e \sin h,\ \sin e)`
with G the vehicle's frame at the start, taken as level.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ... import _validate as check
from ..._validate import FloatArray
from ...exceptions import InputError
from ..current import GaussMarkov, _seed, centred

__all__ = ["Current3D"]


@dataclass(frozen=True)
class Current3D:
    """A 3-D current: speed [m/s], heading and elevation [rad], each Gauss–Markov.

    Heading is measured about the geographic z axis from its x axis, elevation
    up from the horizontal plane, both in the geographic frame G. Defaults
    (ours): speed 0.3 m/s (sigma 0.1, mu 0.5 1/s, within [0.05, 0.6]), a
    moderate current for work on a structure; heading 0.5 rad (sigma 0.3,
    mu 0.3 1/s); elevation 0 (sigma 0.05, within +-0.2 rad).
    """

    speed: GaussMarkov = field(default_factory=lambda: GaussMarkov(0.3, 0.1, 0.5, 0.05, 0.6))
    heading: GaussMarkov = field(
        default_factory=lambda: GaussMarkov(0.5, 0.3, 0.3, -math.pi, math.pi)
    )
    elevation: GaussMarkov = field(default_factory=lambda: GaussMarkov(0.0, 0.05, 0.3, -0.2, 0.2))
    grid_dt: float = 0.1

    def __post_init__(self) -> None:
        object.__setattr__(self, "grid_dt", check.scalar("grid_dt", self.grid_dt, positive=True))

    def centred(self, speed: float | None = None, heading: float | None = None) -> Current3D:
        """The same current about another mean speed [m/s] and/or mean heading [rad].

        The speed process is scaled to the new mean, the heading shifted (as
        :meth:`~dualarm_alloc.scenario.current.CurrentModel.centred`); ``None``
        keeps a mean as it is.
        """
        out: Current3D = centred(self, "speed", speed, "heading", heading)
        return out

    def sample(self, t: Any, seed: int) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Speed, heading and elevation at the times ``t`` [s], for ``seed``.

        Drawn on the fixed grid ``grid_dt`` and interpolated, so the number of
        steps changes the resolution, not the current.
        """
        times = check.vector("t", t)
        if times.size < 1 or times[0] < 0 or np.any(np.diff(times) < 0):
            raise InputError("t", "expected non-decreasing times from 0 [s]")
        n = max(2, math.ceil(float(times[-1]) / self.grid_dt - 1e-9) + 1)
        grid = np.arange(n, dtype=float) * self.grid_dt
        streams = np.random.SeedSequence(_seed(seed)).spawn(3)
        out = []
        for process, stream in zip(
            (self.speed, self.heading, self.elevation), streams, strict=True
        ):
            path = process.sample(n, self.grid_dt, np.random.default_rng(stream))
            out.append(np.interp(times, grid, path))
        return out[0], out[1], out[2]

    def velocity(self, t: Any, seed: int, R_G: FloatArray) -> FloatArray:
        """The water velocity (N, 3) in world axes [m/s]; ``R_G`` is G's axes in the world."""
        return _water(*self.sample(t, seed), R_G)

    def forecast(self, t_now: float, now: tuple[float, float, float], t: Any,
                 R_G: FloatArray) -> FloatArray:  # fmt: skip
        """The water velocity (N, 3) forecast at the times ``t`` from the present.

        ``now`` is the speed [m/s], heading and elevation [rad] measured at
        ``t_now`` [s]; each is its process's conditional mean
        (:meth:`GaussMarkov.forecast`) ``t - t_now`` later. World axes, as
        :meth:`velocity`.
        """
        lag = np.asarray(t, dtype=float) - float(t_now)
        V, h, e = (p.forecast(v, lag) for p, v in
                   zip((self.speed, self.heading, self.elevation), now, strict=True))  # fmt: skip
        return _water(V, h, e, R_G)


def _water(V: FloatArray, h: FloatArray, e: FloatArray, R_G: FloatArray) -> FloatArray:
    """Speed, heading and elevation (N,) as the water's velocity (N, 3) in world axes."""
    local = np.column_stack((np.cos(e) * np.cos(h), np.cos(e) * np.sin(h), np.sin(e)))
    out: FloatArray = (V[:, None] * local) @ np.asarray(R_G).T
    return out
