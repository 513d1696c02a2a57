"""A campaign's grid: what to vary, read from TOML, and the points it makes.

A grid file names the ``kind`` of run, sets fixed values at its top level and
lists, under ``[grid]``, the values of each parameter that varies::

    kind = "scenario"        # the static run along the task path ("simulate": MuJoCo)
    steps = 101              # a fixed setting
    chunk = 8                # points per Dask task (default: 8 static, 1 simulation)

    [grid]
    current_direction = { start = -3.14159, stop = 3.14159, num = 8 }   # linspace
    vehicle_dx = [-0.1, 0.0, 0.1]
    method = ["qp", "exact"]

The points are the Cartesian product of the ``[grid]`` lists, in the file's
order. With ``samples = N`` (and ``sample_seed``) the points are ``N`` seeded
random draws instead: a table ``{ low = a, high = b }`` is drawn uniformly
(integers inclusive), ``{ choice = [...] }`` from the list, and a sample
without a ``seed`` parameter gets its index as its current seed; a plain list
is crossed with every sample (so that, say, two methods meet the same
currents).

Every parameter not set keeps its documented default (:data:`PARAMETERS`), so
each point is the complete set of values that determines its row, and its
:func:`point_id` (a hash of the kind and those values) names it on disk.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import sys
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, overload

import numpy as np

from ..exceptions import GridError

__all__ = ["KINDS", "PARAMETERS", "Grid", "Parameter", "Points", "load_grid", "point_id"]

#: The kinds of run a campaign is made of.
KINDS = ("scenario", "simulate")
#: The most points a grid makes unless asked for more (``max_points``; the CLI's ``--yes``).
MAX_POINTS = 1_000_000
#: Top-level keys of a grid file that are not parameters.
SETTINGS = ("kind", "samples", "sample_seed", "chunk", "grid", "name")


@dataclass(frozen=True)
class Parameter:
    """One parameter of a campaign point.

    Attributes
    ----------
    name : str
        Its key in the grid file and its column in the results.
    type : type
        ``float``, ``int``, ``bool`` or ``str``.
    default : object
        Its value when the grid does not set it (``None``: see ``doc``).
    unit : str
        SI unit, ``""`` for none.
    doc : str
        What it means.
    kinds : tuple of str
        The kinds of run that take it.
    choices : tuple of str, optional
        The values a ``str`` parameter takes.
    low, high : float, optional
        Smallest and largest value allowed.
    positive : bool
        Must be strictly positive.
    """

    name: str
    type: type
    default: Any
    unit: str
    doc: str
    kinds: tuple[str, ...] = KINDS
    choices: tuple[str, ...] | None = None
    low: float | None = None
    positive: bool = False
    high: float | None = None

    def check(self, value: Any, where: str) -> Any:
        """``value`` as this parameter's type, or :class:`GridError` naming ``where``."""
        if value is None and self.default is None:
            return None
        t = self.type
        if t is float and isinstance(value, (int, float)) and not isinstance(value, bool):
            value = float(value)
            if not math.isfinite(value):
                raise GridError(f"{where}: must be finite, got {value}")
        elif t is int and isinstance(value, (int, np.integer)) and not isinstance(value, bool):
            value = int(value)
        elif not (t in (bool, str) and isinstance(value, t)):
            raise GridError(f"{where}: expected {t.__name__}, got {value!r}")
        if self.choices is not None and value not in self.choices:
            raise GridError(f"{where}: expected one of {list(self.choices)}, got {value!r}")
        if self.positive and value <= 0:
            raise GridError(f"{where}: must be positive, got {value}")
        if self.low is not None and value < self.low:
            raise GridError(f"{where}: must be at least {self.low:g}, got {value}")
        if self.high is not None and value > self.high:
            raise GridError(f"{where}: must be at most {self.high:g}, got {value}")
        return value


def _p(*args: Any, **kw: Any) -> Parameter:
    return Parameter(*args, **kw)


#: Every parameter of a point, by name.
PARAMETERS: dict[str, Parameter] = {
    p.name: p
    for p in (
        _p("method", str, "qp", "", "the allocator; 'thrusters' (static only): the arms do "
           "the task, the thrusters take the platform wrench up to their capacity",
           choices=("none", "paper", "exact", "qp", "thrusters")),
        _p("seed", int, 0, "", "seed of the current", low=0),
        _p("tau_max", float, 40.0, "N·m", "torque limit of every joint: the QP keeps it, the "
           "others are scored against it", positive=True),
        _p("thrust_max", float, 0.0, "N", "thruster capacity: each planar thruster's force "
           "(its moment: times THRUST_ARM); each UVMS thruster's thrust; 0: no thrusters",
           low=0.0),
        _p("current_speed", float, None, "m/s", "mean current speed; unset: the paper's "
           "calibration (planar: 201.07 N peak drag at B on the nominal path; the UVMS: its "
           "scenario's 0.3 m/s)", low=0.0),
        _p("current_direction", float, None, "rad", "mean direction the water flows to "
           "(side angle, the UVMS's heading); unset: the model's default", low=-1e3, high=1e3),
        _p("size_factor", float, 1.0, "", "the paper's Fig. 7 scale of the arms",
           kinds=("scenario",), positive=True),
        _p("vehicle_dx", float, 0.0, "m", "B's start offset from the nominal, world x",
           kinds=("scenario",)),
        _p("vehicle_dy", float, 0.0, "m", "B's start offset from the nominal, world y",
           kinds=("scenario",)),
        _p("park_vehicle", bool, False, "", "hold the vehicle still along the path (the task "
           "arm alone follows the arc)", kinds=("scenario",)),
        _p("tangential", float, 50.0, "N", "the task's tangential force", kinds=("scenario",)),
        _p("steps", int, 201, "", "time steps along the 10 s task", kinds=("scenario",), low=2),
        _p("motion", str, "min_change", "", "the closed chain's free motion: the paper's "
           "minimum change, or planned under the point's current for the least peak torque "
           "(the UVMS with thrusters: the least peak thrust); a plan per point, some seconds "
           "each for the planar robot, a minute or two for the UVMS",
           kinds=("scenario", "simulate"), choices=("min_change", "planned")),
        _p("compensation_tol", float, 1.0, "N, N·m", "a step is compensated when the platform "
           "wrench left (force and moment) is within this", kinds=("scenario",),
           positive=True),
        _p("robot", str, "paper", "", "the paper's planar robot or the shipped UVMS",
           kinds=("simulate",), choices=("paper", "uvms")),
        _p("contact", str, "weld", "", "the tool's contact", kinds=("simulate",),
           choices=("weld", "friction")),
        _p("estimator", str, "ideal", "", "what the allocator is told of the disturbance",
           kinds=("simulate",), choices=("ideal", "observer")),
        _p("current_model", str, "drag", "", "the library's drag or MuJoCo's medium",
           kinds=("simulate",), choices=("drag", "medium")),
        _p("duration", float, 2.0, "s", "simulated time", kinds=("simulate",), positive=True),
        _p("task_duration", float, None, "s", "how long the task's path takes; unset: the "
           "paper's 10 s, the static run at rest at every step (set: the static run allocates "
           "the robot in motion)", positive=True),
        _p("feedforward", str, "dynamic", "", "the planned motion's inertial load in every "
           "allocation, or a robot at rest", kinds=("simulate",),
           choices=("dynamic", "static")),
        _p("dt", float, 1e-3, "s", "control and integration step", kinds=("simulate",),
           positive=True),
    )
}  # fmt: skip


#: The work estimate's cost of one unit [s] (measured on the developers' 2-core machine, one
#: worker): a static point's step (four methods allocated and audited), a simulated control
#: step of the planar robot and of the UVMS.
COST_STATIC_STEP = 1.5e-3
COST_SIM_STEP = {"paper": 4e-5, "uvms": 4e-4}
#: A planned motion's planning [s] (``motion = "planned"``), by robot: the planar one on
#: 101 knots, the UVMS on 51 (seed 0's peak torque: 104 s, 226 SLSQP iterations).
COST_PLAN = {"paper": 6.0, "uvms": 100.0}
#: A simulation plans with its feedforward: the dynamic allocation's plan costs this many
#: times the static one's (the planar seed 0: 34.6 s against 7.0 s; the UVMS's thrust on
#: seed 0: 129 s against about 100 s).
COST_PLAN_DYNAMIC = {"paper": 5.0, "uvms": 1.3}
#: A campaign estimated to take longer than this [s] of one worker's time needs ``--yes``.
MAX_WORK = 86400.0


#: The parameters :func:`estimate_seconds` reads.
ESTIMATED = ("motion", "steps", "duration", "dt", "robot", "feedforward")


def estimate_seconds(kind: str, point: Mapping[str, Any]) -> float:
    """A rough estimate of one point's work for one worker [s] (see :data:`COST_SIM_STEP`)."""
    robot = "paper" if kind == "scenario" else str(point["robot"])
    plan = COST_PLAN.get(robot, COST_PLAN["uvms"]) if point.get("motion") == "planned" else 0.0
    if kind == "simulate" and point.get("feedforward") == "dynamic":
        plan *= COST_PLAN_DYNAMIC.get(robot, COST_PLAN_DYNAMIC["uvms"])
    if kind == "scenario":
        return float(point["steps"]) * COST_STATIC_STEP + plan
    steps = float(point["duration"]) / float(point["dt"])
    return steps * COST_SIM_STEP.get(robot, COST_SIM_STEP["uvms"]) + 0.2 + plan


def parameters(kind: str) -> dict[str, Parameter]:
    """The parameters a ``kind`` of run takes, by name."""
    return {n: p for n, p in PARAMETERS.items() if kind in p.kinds}


def _key(value: Any) -> str:
    """A value (or a point) as canonical JSON: 0.1 and 0.1 alike, 1 and True apart."""
    return json.dumps(value, sort_keys=True)


class Points(Sequence[dict[str, Any]]):
    """A grid's points, each made when asked for: the grid holds its axes, not its points.

    A sequence (``len``, indexing, slices, iteration in the grid's order), so that
    a grid of 1e7 points costs the memory of its lists of values. The points are
    ``samples`` blocks (1 without ``samples``), each the Cartesian product of the
    ``axes`` (the last varies fastest) over the ``base`` values and that sample's
    draws.
    """

    def __init__(
        self,
        base: Mapping[str, Any],
        axes: Mapping[str, list[Any]],
        draws: Mapping[str, _Draw] | None = None,
        samples: int = 1,
        seeded: bool = True,
    ) -> None:
        self._base = dict(base)
        self._axes = {n: list(v) for n, v in axes.items()}
        self._draws = dict(draws or {})
        self._samples = samples
        self._seeded = seeded
        self._block = math.prod(len(v) for v in self._axes.values())
        self._made: set[str] | None = None

    def __len__(self) -> int:
        return self._samples * self._block

    def check_unique(self) -> None:
        """Refuse a grid that makes a point twice (a value listed twice, a draw repeated).

        Checked on the lists and the draws, not on the points: the product of lists
        without repeats has none, and samples differ by their seed or their draws.
        """
        for name, values in self._axes.items():
            if len({_key(v) for v in values}) != len(values):
                raise GridError(f"grid.{name}: a value is listed twice (the grid repeats a point)")
        if self._seeded and self._samples > 1:
            if not self._draws:
                raise GridError(
                    "samples = N with a fixed seed and nothing drawn repeats one point"
                )
            rows = np.column_stack([d.index for d in self._draws.values()])
            if len(np.unique(rows, axis=0)) != len(rows):
                raise GridError("two samples drew the same values (the grid repeats a point)")

    def _sample(self, s: int) -> dict[str, Any]:
        """The base values with sample ``s``'s draws (and its seed, unless seeded)."""
        drawn = {} if self._seeded else {"seed": s}
        return {**self._base, **drawn, **{n: d(s) for n, d in self._draws.items()}}

    @overload
    def __getitem__(self, i: int) -> dict[str, Any]: ...
    @overload
    def __getitem__(self, i: slice) -> list[dict[str, Any]]: ...
    def __getitem__(self, i: int | slice) -> dict[str, Any] | list[dict[str, Any]]:
        if isinstance(i, slice):
            return [self[k] for k in range(*i.indices(len(self)))]
        n = len(self)
        if i < 0:
            i += n
        if not 0 <= i < n:
            raise IndexError(f"point {i} of a grid of {n}")
        s, j = divmod(i, self._block)
        point = self._sample(s)
        for name in reversed(self._axes):
            values = self._axes[name]
            j, k = divmod(j, len(values))
            point[name] = values[k]
        return point

    def __iter__(self) -> Iterator[dict[str, Any]]:
        return self.ordered()

    def ordered(self, first: Sequence[str] = ()) -> Iterator[dict[str, Any]]:
        """Every point, the axes named in ``first`` varying slowest (then the file's order).

        The engine walks a static grid with the motion's parameters first, so that
        the points of a chunk share their joint motion. Without ``first``, the
        grid's own order (that of indexing).
        """
        names = [n for n in first if n in self._axes]
        names += [n for n in self._axes if n not in names]
        for s in range(self._samples):
            sample = self._sample(s)
            for combo in itertools.product(*(self._axes[n] for n in names)):
                yield {**sample, **dict(zip(names, combo, strict=True))}

    def __contains__(self, point: object) -> bool:
        """Whether ``point`` is one of the grid's: read off the lists, not searched for.

        A grid with ``samples`` looks it up among its points (made once, kept).
        """
        if not isinstance(point, Mapping) or set(point) != set(self[0]):
            return False
        if self._samples > 1 or self._draws:
            if self._made is None:
                self._made = {_key(p) for p in self}
            return _key(point) in self._made
        for name, value in point.items():
            allowed = self._axes.get(name, [self._base[name]])
            if not any(_key(value) == _key(v) for v in allowed):
                return False
        return True

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Sequence) or isinstance(other, (str, bytes)):
            return NotImplemented
        return len(self) == len(other) and all(a == b for a, b in zip(self, other, strict=True))

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        return f"<{len(self):,} points over {sorted(self._axes) or 'no axes'}>"

    def values(self, name: str) -> set[Any]:
        """Every value parameter ``name`` takes in the grid (a draw's: all its samples)."""
        if name in self._axes:
            return set(self._axes[name])
        if name in self._draws:
            return {self._draws[name](s) for s in range(self._samples)}
        if name == "seed" and not self._seeded:
            return set(range(self._samples))
        return {self._base[name]}

    def tally(self, names: Sequence[str]) -> Iterator[tuple[dict[str, Any], int]]:
        """``(values, count)``: each combination of the ``names`` parameters and its points.

        What a sum over the points needs when it depends only on a few parameters
        (the work estimate): it walks those parameters' combinations, not the points.
        """
        along = [n for n in names if n in self._axes]
        count = self._block // math.prod(len(self._axes[n]) for n in along)
        per_sample = any(n in self._draws or (n == "seed" and not self._seeded) for n in names)
        samples = range(self._samples) if per_sample else range(1)
        weight = count * (1 if per_sample else self._samples)
        for s in samples:
            sample = self._sample(s)
            fixed = {n: sample[n] for n in names if n not in along and n in sample}
            for combo in itertools.product(*(self._axes[n] for n in along)):
                yield {**fixed, **dict(zip(along, combo, strict=True))}, weight


def point_id(kind: str, point: Mapping[str, Any]) -> str:
    """The name of a point: a hash of its kind and every parameter's value."""
    text = json.dumps({"kind": kind, **point}, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:20]


@dataclass(frozen=True)
class Grid:
    """A campaign's points: the ``kind`` of run and the parameters of each point.

    Build it with :func:`load_grid` (a file), :meth:`from_dict` (a table) or
    :meth:`product` (keyword lists).

    Attributes
    ----------
    kind : str
        ``"scenario"`` or ``"simulate"``.
    points : Points
        Every point, complete (every parameter of the kind with its value), made
        when asked for: a sequence over the grid's lists, not a list of points.
    chunk : int
        Points per task.
    varied : tuple of str
        The parameters the grid varies, in the file's order.
    source : str
        The table it was built from, as JSON (kept with the results).
    """

    kind: str
    points: Points
    chunk: int
    varied: tuple[str, ...]
    source: str

    def __len__(self) -> int:
        return len(self.points)

    def work(self) -> float:
        """The estimated work of every point, for one worker [s] (:func:`estimate_seconds`).

        Summed over the combinations of the parameters the estimate reads, each
        with its count of points: a grid of 1e7 points is estimated at once.
        """
        return float(sum(n * estimate_seconds(self.kind, v)
                         for v, n in self.points.tally(ESTIMATED)))  # fmt: skip

    @property
    def ids(self) -> list[str]:
        """:func:`point_id` of every point, in order, as a list (the engine streams them)."""
        return [point_id(self.kind, p) for p in self.points]

    @classmethod
    def product(cls, kind: str, fixed: Mapping[str, Any] | None = None, **grid: Any) -> Grid:
        """The Cartesian product of ``grid``'s lists, the ``fixed`` values for the rest."""
        return cls.from_dict({"kind": kind, **(fixed or {}), "grid": grid})

    @classmethod
    def from_dict(cls, table: Mapping[str, Any], *, max_points: int | None = MAX_POINTS) -> Grid:
        """A grid from the table a TOML grid file parses to (see the module's doc).

        A grid of more than ``max_points`` points (:data:`MAX_POINTS`; ``None``:
        no limit) is refused before its points are made.
        """
        if not isinstance(table, Mapping):
            raise GridError(f"expected a table, got {type(table).__name__}")
        kind = table.get("kind")
        if kind not in KINDS:
            raise GridError(f"kind: expected one of {list(KINDS)}, got {kind!r}")
        params = parameters(kind)
        unknown = set(table) - set(SETTINGS) - set(params)
        if unknown:
            raise GridError(
                f"unknown key(s) {sorted(unknown)} for kind {kind!r}; parameters: "
                f"{sorted(params)}; settings: {sorted(set(SETTINGS) - {'grid'})}"
            )
        grid = table.get("grid", {})
        if not isinstance(grid, Mapping):
            raise GridError("[grid] must be a table of parameter values")
        bad = set(grid) - set(params)
        if bad:
            raise GridError(f"[grid]: unknown parameter(s) {sorted(bad)}; known: {sorted(params)}")
        both = set(grid) & set(table)
        if both:
            raise GridError(f"{sorted(both)} set both at the top level and under [grid]")
        fixed = {n: p.check(table[n], n) for n, p in params.items() if n in table}
        base = {n: fixed.get(n, p.default) for n, p in params.items()}
        samples = table.get("samples")
        if samples is None:
            if "sample_seed" in table:
                raise GridError("sample_seed needs samples = N")
            axes = {n: _values(params[n], v, f"grid.{n}") for n, v in grid.items()}
            _size(math.prod(len(v) for v in axes.values()), max_points)
            points = Points(base, axes)
        else:
            if isinstance(samples, int) and not isinstance(samples, bool):
                plain = [len(v) for v in grid.values() if isinstance(v, Sequence)
                         and not isinstance(v, (str, bytes))]  # fmt: skip
                _size(samples * math.prod(plain), max_points)
            points = _draw(params, base, grid, samples, table.get("sample_seed", 0), fixed)
        points.check_unique()
        if kind == "simulate" and "thrusters" in points.values("method"):
            raise GridError("method 'thrusters' is a static comparison: kind 'scenario' only")
        default_chunk = 8 if kind == "scenario" else 1
        chunk = table.get("chunk", default_chunk)
        if isinstance(chunk, bool) or not isinstance(chunk, int) or chunk < 1:
            raise GridError(f"chunk: expected a positive integer, got {chunk!r}")
        source = json.dumps(dict(table), sort_keys=True, default=str)
        return cls(kind, points, chunk, tuple(grid), source)


def _size(count: int, max_points: int | None) -> None:
    """Refuse a grid of more than ``max_points`` points before it is made."""
    if max_points is not None and count > max_points:
        raise GridError(
            f"the grid makes {count:,} points, over the {max_points:,} limit: a smaller grid, "
            "or --yes (Grid.from_dict(table, max_points=None)) to run it"
        )


def _values(param: Parameter, value: Any, where: str) -> list[Any]:
    """A ``[grid]`` entry as its list of values (a list, or a linspace table)."""
    if isinstance(value, Mapping):
        keys = set(value)
        if keys != {"start", "stop", "num"}:
            raise GridError(f"{where}: a table needs start, stop and num, got {sorted(keys)}")
        if param.type is not float:
            raise GridError(f"{where}: a linspace needs a float parameter")
        num = value["num"]
        if isinstance(num, bool) or not isinstance(num, int) or num < 1:
            raise GridError(f"{where}.num: expected a positive integer, got {num!r}")
        start = param.check(value["start"], f"{where}.start")
        stop = param.check(value["stop"], f"{where}.stop")
        span = np.linspace(start, stop, num)
        span[np.abs(span) < 1e-12 * max(abs(start), abs(stop))] = 0.0  # 0, not 5.6e-17
        value = span.tolist()
    if isinstance(value, np.ndarray) and value.ndim == 1:  # np.linspace(...) in a notebook
        value = value.tolist()
    if isinstance(value, (str, bytes)) or not isinstance(value, Sequence):
        raise GridError(f"{where}: expected a list of values, got {value!r}")
    if not value:
        raise GridError(f"{where}: the list is empty")
    return [param.check(v, f"{where}[{i}]") for i, v in enumerate(value)]


class _Draw:
    """Sample ``s``'s value of a drawn parameter: ``values[index[s]]``, or ``cast(index[s])``."""

    def __init__(self, index: np.ndarray, values: list[Any] | None, cast: type) -> None:
        self.index, self.values, self.cast = index, values, cast

    def __call__(self, s: int) -> Any:
        v = self.index[s]
        return self.values[int(v)] if self.values is not None else self.cast(v)


def _draw(
    params: dict[str, Parameter],
    base: dict[str, Any],
    grid: Mapping[str, Any],
    samples: Any,
    sample_seed: Any,
    fixed: Mapping[str, Any],
) -> Points:
    """``samples`` seeded draws, each crossed with the product of ``grid``'s plain lists.

    The draws are kept as arrays (one number per sample), not as points.
    """
    if isinstance(samples, bool) or not isinstance(samples, int) or samples < 1:
        raise GridError(f"samples: expected a positive integer, got {samples!r}")
    if isinstance(sample_seed, bool) or not isinstance(sample_seed, int) or sample_seed < 0:
        raise GridError(f"sample_seed: expected a non-negative integer, got {sample_seed!r}")
    rng = np.random.default_rng(sample_seed)
    draws: dict[str, _Draw] = {}
    axes: dict[str, list[Any]] = {}
    for name, value in grid.items():
        p, where = params[name], f"grid.{name}"
        if not isinstance(value, Mapping):
            axes[name] = _values(p, value, where)
        elif set(value) == {"choice"}:
            values = _values(p, value["choice"], f"{where}.choice")
            draws[name] = _Draw(rng.integers(0, len(values), samples), values, int)
        elif set(value) == {"low", "high"}:
            if p.type not in (float, int):
                raise GridError(f"{where}: a range needs a number parameter")
            lo, hi = p.check(value["low"], f"{where}.low"), p.check(value["high"], f"{where}.high")
            if lo > hi:
                raise GridError(f"{where}: low {lo} is above high {hi}")
            if p.type is int:
                draws[name] = _Draw(rng.integers(lo, hi, samples, endpoint=True), None, int)
            else:  # within [low, high], both checked: every draw is a valid value
                draws[name] = _Draw(rng.uniform(lo, hi, samples), None, float)
        else:
            raise GridError(
                f"{where}: with samples, expected a list (crossed with every sample), "
                f"{{ low, high }} or {{ choice = [...] }}, got keys {sorted(value)}"
            )
    seeded = "seed" in grid or "seed" in fixed
    return Points(base, axes, draws, samples, seeded)


def load_grid(path: str | Path, *, max_points: int | None = MAX_POINTS) -> Grid:
    """Read a grid file (TOML; see the module's doc; ``max_points`` as :meth:`Grid.from_dict`).

    Raises
    ------
    GridError
        If the file cannot be read or parsed, or does not make a campaign.
    """
    if sys.version_info >= (3, 11):
        import tomllib
    else:  # pragma: no cover - Python 3.10
        import tomli as tomllib
    p = Path(path)
    try:
        text = p.read_text()
    except OSError as exc:
        raise GridError(f"{path}: cannot read it ({exc.strerror or exc})") from exc
    try:
        table = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise GridError(f"{path}: not valid TOML ({exc})") from exc
    return Grid.from_dict(table, max_points=max_points)
