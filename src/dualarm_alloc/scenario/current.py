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
:math:`\sigma^2` and autocorrelation :math:`e^{-\mu |\tau|}`.

The path is drawn on a fixed time grid (:attr:`CurrentModel.grid_dt`, 0.1 s)
and linearly interpolated at the times a run asks for, so a run's step count
changes its resolution, not the current it sees: with 501 or 2001 steps the
scenario meets the same disturbance. The paper does
not give its parameters; the defaults below are ours, chosen as a strong
tidal current (about 1.6 m/s; Fossen's examples use 0.5-2 m/s) and then
scaled so that the peak drag matches the paper's 201.07 N
(:func:`dualarm_alloc.scenario.run.calibrate_current`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
import numpy.typing as npt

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

    def forecast(self, value: float, lag: npt.ArrayLike) -> FloatArray:
        r"""The conditional mean ``lag`` [s] after the process was ``value``.

        :math:`E[V(t + s) \mid V(t) = v] = m + (v - m)\,e^{-\mu s}`, the exact
        forecast of the unsaturated process (the saturation is neglected: the
        forecast stays between ``value`` and the mean, within the bounds).
        """
        s = _lag(lag)
        out: FloatArray = self.mean + (float(value) - self.mean) * np.exp(-self.mu * s)
        return out

    def spread(self, lag: npt.ArrayLike) -> FloatArray:
        r"""The conditional standard deviation ``lag`` [s] ahead of a known value.

        :math:`\sigma \sqrt{1 - e^{-2 \mu s}}` (unsaturated): zero at the present,
        the stationary :math:`\sigma` far ahead.
        """
        s = _lag(lag)
        out: FloatArray = self.sigma * np.sqrt(1.0 - np.exp(-2.0 * self.mu * s))
        return out

    def shifted(self, delta: float) -> GaussMarkov:
        """The process plus ``delta`` (mean and bounds; sigma kept)."""
        d = check.scalar("delta", delta)
        return replace(self, mean=self.mean + d, lower=self.lower + d, upper=self.upper + d)

    def scaled(self, factor: float) -> GaussMarkov:
        """The process times ``factor`` (mean, sigma and bounds)."""
        lo, hi = sorted((self.lower * factor, self.upper * factor))
        return replace(
            self, mean=self.mean * factor, sigma=self.sigma * abs(factor), lower=lo, upper=hi
        )


def _lag(lag: npt.ArrayLike) -> FloatArray:
    """Times ahead of the present [s]: finite and non-negative, or an InputError."""
    s = np.asarray(lag, dtype=float)
    if np.any(s < 0) or not np.all(np.isfinite(s)):
        raise InputError("lag", "expected finite non-negative times [s]")
    return s


@dataclass(frozen=True)
class CurrentSeries:
    """A sampled current: time [s], speed [m/s], side angle [rad] (world frame)."""

    t: FloatArray
    speed: FloatArray
    angle: FloatArray

    def water(self) -> FloatArray:
        """The water's velocity (N, 2) in world axes [m/s]: ``speed (cos angle, sin angle)``."""
        out: FloatArray = self.speed[:, None] * np.column_stack((np.cos(self.angle),
                                                                np.sin(self.angle)))  # fmt: skip
        return out


@dataclass(frozen=True)
class CurrentModel:
    """Speed and side angle of the current, each a :class:`GaussMarkov` process.

    The side angle is the direction the water flows to, measured from the
    world x axis. Defaults: speed mean 1.6 m/s, sigma 0.3 m/s, mu 0.5 1/s,
    saturated to [0.4, 2.6] m/s; angle mean 0.3 rad, sigma 0.35 rad, mu
    0.3 1/s, saturated to [-0.6, 1.2] rad (ours: the paper gives none).
    ``grid_dt`` [s] is the step of the fixed grid the path is drawn on.
    """

    speed: GaussMarkov = GaussMarkov(1.6, 0.3, 0.5, 0.4, 2.6)
    angle: GaussMarkov = GaussMarkov(0.3, 0.35, 0.3, -0.6, 1.2)
    grid_dt: float = 0.1

    def __post_init__(self) -> None:
        object.__setattr__(self, "grid_dt", check.scalar("grid_dt", self.grid_dt, positive=True))

    def path(self, duration: float, seed: int) -> CurrentSeries:
        """The path on its own grid ``0, grid_dt, ...`` up to ``duration`` [s] (or just past it).

        Speed and angle draw from two independent streams of one seed, so each
        path is bit-for-bit repeatable and neither depends on the other's length.
        """
        d = check.scalar("duration", duration, positive=True)
        n = max(2, math.ceil(d / self.grid_dt - 1e-9) + 1)
        speed_seq, angle_seq = np.random.SeedSequence(_seed(seed)).spawn(2)
        speed = self.speed.sample(n, self.grid_dt, np.random.default_rng(speed_seq))
        angle = self.angle.sample(n, self.grid_dt, np.random.default_rng(angle_seq))
        return CurrentSeries(np.arange(n, dtype=np.float64) * self.grid_dt, speed, angle)

    def sample(self, t: npt.ArrayLike, seed: int) -> CurrentSeries:
        """The current of seed ``seed`` at the times ``t`` [s] (non-decreasing, from 0).

        Linear interpolation of :meth:`path`: the same seed gives the same
        current whatever the times asked for.
        """
        times = check.vector("t", t)
        if times.size < 1 or times[0] < 0 or np.any(np.diff(times) < 0):
            raise InputError("t", "expected non-decreasing times from 0 [s]")
        grid = self.path(max(float(times[-1]), self.grid_dt), seed)
        return CurrentSeries(
            times, np.interp(times, grid.t, grid.speed), np.interp(times, grid.t, grid.angle)
        )

    def forecast(
        self, t_now: float, speed: float, angle: float, t: npt.ArrayLike
    ) -> CurrentSeries:
        """The current forecast at the times ``t`` [s] from its state at ``t_now``.

        Each process's conditional mean (:meth:`GaussMarkov.forecast`) from the
        speed [m/s] and side angle [rad] measured at ``t_now``: what a
        controller knows of the current ahead, with the model and the present.
        """
        times = check.vector("t", t)
        lag = times - check.scalar("t_now", t_now)
        return CurrentSeries(times, self.speed.forecast(speed, lag),
                             self.angle.forecast(angle, lag))  # fmt: skip

    def scaled(self, factor: float) -> CurrentModel:
        """The same current with every speed times ``factor``."""
        return replace(self, speed=self.speed.scaled(factor))

    def centred(self, speed: float | None = None, angle: float | None = None) -> CurrentModel:
        """The same current about another mean speed [m/s] and/or mean side angle [rad].

        The speed process is scaled to the new mean (its sigma and bounds in
        proportion), the angle process shifted (its sigma kept); ``None``
        keeps a mean as it is.
        """
        out: CurrentModel = centred(self, "speed", speed, "angle", angle)
        return out


def centred(model: Any, speed_field: str, speed: float | None, angle_field: str,
            angle: float | None) -> Any:  # fmt: skip
    """``model`` (a dataclass of :class:`GaussMarkov` fields) about new mean speed and angle.

    The field ``speed_field`` is scaled to the mean ``speed`` [m/s], ``angle_field``
    shifted to the mean ``angle`` [rad]; ``None`` keeps a mean as it is.
    """
    out = model
    if speed is not None:
        v = check.scalar("speed", speed)
        if v < 0:
            raise InputError("speed", f"must be non-negative, got {v}")
        process = getattr(out, speed_field)
        out = replace(out, **{speed_field: process.scaled(v / process.mean)})
    if angle is not None:
        process = getattr(out, angle_field)
        shift = check.scalar(angle_field, angle) - process.mean
        out = replace(out, **{angle_field: process.shifted(shift)})
    return out


def _seed(seed: int) -> int:
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise InputError("seed", f"expected a non-negative integer, got {seed!r}")
    return int(seed)
