r"""Ocean current: speed and side angle as saturated first-order Gauss–Markov processes.

Fossen (1994), *Guidance and Control of Ocean Vehicles*, Sect. 3.2 models the
average current speed :math:`V_c` (and likewise its direction) by

.. math::

    \dot V + \mu V = w, \qquad V_\min \le V \le V_\max,

with :math:`w` zero-mean Gaussian white noise. We write it about a mean
:math:`m` and discretise it exactly on a fixed step :math:`\Delta t`: with
:math:`a = e^{-\mu \Delta t}` and the stationary standard deviation
:math:`\sigma` (so the noise intensity is :math:`2\mu\sigma^2`),

.. math::

    V_{k+1} = \mathrm{clip}\big(m + a (V_k - m) + \sigma \sqrt{1 - a^2}\,\xi_k,\
    V_\min,\ V_\max\big), \qquad \xi_k \sim \mathcal N(0, 1).

Without saturation the process is stationary with mean :math:`m`, variance
:math:`\sigma^2` and autocorrelation :math:`e^{-\mu |\tau|}`. The paper does
not give its parameters; the defaults below are ours, chosen as a strong
tidal current (about 1.6 m/s; Fossen's examples use 0.5-2 m/s) and then
scaled so that the peak drag matches the paper's 201.07 N
(:func:`dualarm_alloc.scenario.run.calibrate_current`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from .. import _validate as check
from .._validate import FloatArray
from ..exceptions import InputError

__all__ = ["CurrentModel", "CurrentSeries", "GaussMarkov"]


@dataclass(frozen=True)
class GaussMarkov:
    r"""One saturated first-order Gauss–Markov process.

    Parameters
    ----------
    mean : float
        Mean :math:`m` (unit of the process).
    sigma : float
        Stationary standard deviation :math:`\sigma`, before saturation.
    mu : float
        Inverse correlation time :math:`\mu` [1/s].
    lower, upper : float
        Saturation bounds.
    """

    mean: float
    sigma: float
    mu: float
    lower: float
    upper: float

    def __post_init__(self) -> None:
        for name in ("mean", "lower", "upper"):
            object.__setattr__(self, name, check.scalar(name, getattr(self, name)))
        object.__setattr__(self, "sigma", check.scalar("sigma", self.sigma))
        if self.sigma < 0:
            raise InputError("sigma", f"must be non-negative, got {self.sigma}")
        object.__setattr__(self, "mu", check.scalar("mu", self.mu, positive=True))
        if not self.lower <= self.mean <= self.upper:
            raise InputError(
                "lower",
                f"need lower <= mean <= upper, got {self.lower}, {self.mean}, {self.upper}",
            )

    def sample(
        self, steps: int, dt: float, rng: np.random.Generator, start: float | None = None
    ) -> FloatArray:
        """``steps`` values on the step ``dt`` [s], starting at ``start`` (default the mean)."""
        a = math.exp(-self.mu * dt)
        gain = self.sigma * math.sqrt(1.0 - a * a)
        noise = rng.standard_normal(steps - 1) * gain
        out = np.empty(steps)
        v = self.mean if start is None else float(start)
        out[0] = v
        m, lo, hi = self.mean, self.lower, self.upper
        for k in range(1, steps):
            v = m + a * (v - m) + noise[k - 1]
            v = lo if v < lo else hi if v > hi else v
            out[k] = v
        return out

    def scaled(self, factor: float) -> GaussMarkov:
        """The process times ``factor`` (mean, sigma and bounds)."""
        lo, hi = sorted((self.lower * factor, self.upper * factor))
        return replace(
            self, mean=self.mean * factor, sigma=self.sigma * abs(factor), lower=lo, upper=hi
        )


@dataclass(frozen=True)
class CurrentSeries:
    """A sampled current: time [s], speed [m/s], side angle [rad] (world frame)."""

    t: FloatArray
    speed: FloatArray
    angle: FloatArray


@dataclass(frozen=True)
class CurrentModel:
    """Speed and side angle of the current, each a :class:`GaussMarkov` process.

    The side angle is the direction the water flows to, measured from the
    world x axis. Defaults: speed mean 1.6 m/s, sigma 0.3 m/s, mu 0.5 1/s,
    saturated to [0.4, 2.6] m/s; angle mean 0.3 rad, sigma 0.35 rad, mu
    0.3 1/s, saturated to [-0.6, 1.2] rad (ours: the paper gives none).
    """

    speed: GaussMarkov = GaussMarkov(1.6, 0.3, 0.5, 0.4, 2.6)
    angle: GaussMarkov = GaussMarkov(0.3, 0.35, 0.3, -0.6, 1.2)

    def sample(self, steps: int, dt: float, seed: int) -> CurrentSeries:
        """Sample both processes from one seeded generator (bit-for-bit repeatable)."""
        if steps < 2:
            raise InputError("steps", f"need at least 2 steps, got {steps}")
        check.scalar("dt", dt, positive=True)
        rng = np.random.default_rng(seed)
        speed = self.speed.sample(steps, dt, rng)
        angle = self.angle.sample(steps, dt, rng)
        t = np.arange(steps, dtype=np.float64) * np.float64(dt)
        return CurrentSeries(t, speed, angle)

    def scaled(self, factor: float) -> CurrentModel:
        """The same current with every speed times ``factor``."""
        return replace(self, speed=self.speed.scaled(factor))
