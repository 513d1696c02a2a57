"""The method and its options, checked once: :class:`QPOptions` and :func:`request`.

:func:`request` is the one check of a method, its options and the torque
metric, for every entry point: :func:`~dualarm_alloc.allocate` calls it per
call, :class:`~dualarm_alloc.Allocator` once at construction,
:func:`~dualarm_alloc.allocate_batch` per batch and
:func:`~dualarm_alloc.sim.simulate` per run. The routes of
:mod:`~dualarm_alloc.allocators.routes` and the problem builder read the
:class:`Request` it returns. What can be checked without the configuration
is checked here, where the user wrote it; what needs the configuration (the
torque box against ``tau_prev``, row weights of the effort level) is checked
when the problem is built.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from typing import Any, NamedTuple

import numpy as np

from .. import _validate as check
from .._validate import FloatArray
from ..exceptions import InputError
from ..limits import Limits, Thrusters, WrenchLimits
from ..model import walks_chain
from ..robot import Robot, as_robot
from .backends import get_backend
from .backends.base import Backend

__all__ = [
    "DEFAULT_ORDER",
    "DEFAULT_PRIORITY_WEIGHTS",
    "METHODS",
    "QPOptions",
    "Request",
    "request",
]

#: Names accepted by ``allocate(..., method=...)``.
METHODS = ("none", "paper", "exact", "qp")

#: The default priority order, highest first.
DEFAULT_ORDER = ("task", "compensation", "effort")
#: Default level weights of ``priority="weighted"``.
DEFAULT_PRIORITY_WEIGHTS = {"task": 1e6, "compensation": 1e3, "effort": 1.0}


@dataclass(frozen=True, slots=True, eq=False)
class QPOptions:
    """Every option of the prioritised QP, checked once.

    The fields are the keyword options of ``allocate(..., method="qp")``
    (see :func:`~dualarm_alloc.allocate` for their meaning and units), all
    but ``weight`` and ``tau_prev``, which depend on the robot and on the
    step.

    Attributes
    ----------
    box_only : bool
        Only a torque box (:class:`~dualarm_alloc.Limits`) is given, every
        other option of the problem at its default.
    default_levels : bool
        The strict default-order levels without a task band, wrench polygons
        or row weights (thrusters, torque boxes, rate bounds and an effort
        weight allowed).
    dims : frozenset of int
        The wrench dimensions the band, thrusters and polygons are written in
        (empty: none of them).

    Notes
    -----
    These three are facts of the problem, found once; the routing table
    (:mod:`~dualarm_alloc.allocators.routes`) reads them.

    Raises
    ------
    InputError
        For a value of the wrong type or outside its range, naming the option.
    """

    limits: Limits | None = None
    thrusters: Thrusters | None = None
    statics: str = "loop"
    backend: str | Backend | None = None
    priority: str = "strict"
    order: tuple[str, ...] = DEFAULT_ORDER
    row_weights: Mapping[str, Any] | None = None
    priority_weights: Mapping[str, float] | None = None
    task_band: FloatArray | None = None
    clamp_limits: WrenchLimits | None = None
    contact_limits: WrenchLimits | None = None
    skip_unconstrained: bool = True
    fallback: str | Backend | None = "auto"
    box_only: bool = field(default=False, init=False, repr=False, compare=False)
    dims: frozenset[int] = field(default=frozenset(), init=False, repr=False, compare=False)
    default_levels: bool = field(default=False, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        # The default problem first: the per-call cost of allocate() is this check.
        if not _box_only(self):
            _check_types(self)  # normalises order, task_band and row_weights
        _check_flags(self)
        object.__setattr__(self, "box_only", _box_only(self))
        object.__setattr__(self, "dims", _dims(self))
        object.__setattr__(
            self,
            "default_levels",
            self.task_band is None
            and self.clamp_limits is None
            and self.contact_limits is None
            and self.order == DEFAULT_ORDER
            and not self.row_weights
            and self.priority == "strict",
        )

    @classmethod
    def from_kwargs(cls, options: Mapping[str, Any]) -> QPOptions:
        """The options from keyword arguments; unknown names are an :class:`InputError`.

        A controller that calls ``allocate`` with the same option objects every
        step gets the same validated value back: the options are memoised by
        the identity of immutable values (a ``Limits``, a backend name), never
        for arrays or mappings, which are checked anew at every call.
        """
        try:
            key: tuple[tuple[str, Any], ...] | None = tuple(options.items())
            hit = _MEMO.get(key)  # type: ignore[arg-type]
        except TypeError:  # an unhashable value (an array, a mapping)
            key, hit = None, None
        if hit is not None:
            return hit
        unknown = options.keys() - _NAMES
        if unknown:
            raise InputError(
                "options", f"unknown options {sorted(unknown)}; expected some of {sorted(_NAMES)}"
            )
        out = cls(**options)
        if key is not None:
            if len(_MEMO) >= _MEMO_SIZE:
                _MEMO.clear()
            _MEMO[key] = out
        return out


def _box_only(o: QPOptions) -> bool:
    """Only a torque box, every other option of the problem at its default."""
    return (
        type(o.limits) is Limits
        and o.thrusters is None
        and o.statics == "loop"
        and o.backend is None
        and o.priority == "strict"
        and o.order is DEFAULT_ORDER
        and o.row_weights is None
        and o.task_band is None
        and o.clamp_limits is None
        and o.contact_limits is None
    )


def _dims(o: QPOptions) -> frozenset[int]:
    dims = set()
    if o.task_band is not None:
        dims.add(int(o.task_band.shape[0]))
    if o.thrusters is not None:
        dims.add(int(o.thrusters.B_u.shape[0]))
    for lim in (o.clamp_limits, o.contact_limits):
        if lim is not None:
            dims.add(int(lim.G.shape[1]))
    return frozenset(dims)


def check_dimension(o: QPOptions, d: int) -> None:
    """Raise where an option's wrench dimension is not the robot's ``d``.

    Raises
    ------
    InputError
        For a task band, thruster matrix or wrench polygon of another dimension.
    """
    if o.task_band is not None and o.task_band.shape[0] != d:
        raise InputError("task_band", f"has {o.task_band.shape[0]} entries for {d}-D wrenches")
    if o.thrusters is not None and o.thrusters.B_u.shape[0] != d:
        raise InputError(
            "thrusters", f"B_u has {o.thrusters.B_u.shape[0]} rows for {d}-D wrenches"
        )
    for name in ("clamp_limits", "contact_limits"):
        lim = getattr(o, name)
        if lim is not None and lim.G.shape[1] != d:
            raise InputError(name, f"G has {lim.G.shape[1]} columns for {d}-D wrenches")


def _check_flags(o: QPOptions) -> None:
    if not isinstance(o.skip_unconstrained, bool):
        raise InputError(
            "skip_unconstrained", f"expected True or False, got {o.skip_unconstrained!r}"
        )
    fb = o.fallback
    if fb is not None and not isinstance(fb, (str, Backend)):
        raise InputError("fallback", f"expected a backend name, a Backend or None, got {fb!r}")
    pw = o.priority_weights
    if pw is not None:
        if not isinstance(pw, Mapping) or not pw.keys() <= set(DEFAULT_ORDER):
            raise InputError(
                "priority_weights", f"expected a mapping of {DEFAULT_ORDER} to weights, got {pw!r}"
            )
        for name, value in pw.items():
            check.scalar(f"priority_weights[{name!r}]", value, positive=True)


def _check_types(o: QPOptions) -> None:
    set_ = object.__setattr__
    if o.limits is not None and not isinstance(o.limits, Limits):
        raise InputError("limits", f"expected a Limits, got {type(o.limits).__name__}")
    if o.thrusters is not None and not isinstance(o.thrusters, Thrusters):
        raise InputError("thrusters", f"expected a Thrusters, got {type(o.thrusters).__name__}")
    if o.statics not in ("loop", "paper"):
        raise InputError("statics", f"expected 'loop' or 'paper', got {o.statics!r}")
    if o.priority not in ("strict", "weighted"):
        raise InputError("priority", f"expected 'strict' or 'weighted', got {o.priority!r}")
    if o.backend is not None and not isinstance(o.backend, (str, Backend)):
        raise InputError("backend", f"expected a backend name or a Backend, got {o.backend!r}")
    if isinstance(o.order, str) or sorted(o.order) != sorted(DEFAULT_ORDER):
        raise InputError("order", f"expected a permutation of {DEFAULT_ORDER}, got {o.order!r}")
    order = tuple(o.order)
    set_(o, "order", DEFAULT_ORDER if order == DEFAULT_ORDER else order)
    for name in ("clamp_limits", "contact_limits"):
        value = getattr(o, name)
        if value is not None and not isinstance(value, WrenchLimits):
            raise InputError(name, f"expected a WrenchLimits, got {type(value).__name__}")
    if o.statics == "paper":
        for name in ("thrusters", "clamp_limits", "contact_limits"):
            if getattr(o, name) is not None:
                raise InputError(name, "is only modelled with statics='loop'")
    if o.task_band is not None:
        band = check.vector("task_band", o.task_band)
        if band.shape[0] not in (3, 6):
            raise InputError(
                "task_band", f"expected 3 (planar) or 6 (spatial) entries, got {band}"
            )
        if np.any(band < 0):
            raise InputError("task_band", f"must be non-negative, got {band}")
        band.setflags(write=False)
        set_(o, "task_band", band)
    rw = o.row_weights
    if rw is not None:
        if not isinstance(rw, Mapping) or not rw.keys() <= set(DEFAULT_ORDER):
            raise InputError(
                "row_weights", f"expected a mapping of {DEFAULT_ORDER} to weights, got {rw!r}"
            )
        set_(o, "row_weights", dict(rw) or None)


_NAMES = frozenset(f.name for f in fields(QPOptions) if f.init)
#: Validated options by their keyword items (see :meth:`QPOptions.from_kwargs`).
_MEMO: dict[tuple[tuple[str, Any], ...], QPOptions] = {}
_MEMO_SIZE = 256


#: The options of a closed form, which takes none.
NO_OPTIONS = QPOptions()


class Request(NamedTuple):
    """What an allocation is asked, checked once: the robot, the method and its options.

    Attributes
    ----------
    robot : Robot
        The robot.
    method : str
        One of :data:`METHODS`.
    options : QPOptions
        The options of ``"qp"`` (all defaults for a closed form).
    weight : (n, n) ndarray or None
        The SPD torque metric: ``"paper"``'s generalised inverse, or the
        effort weight of ``"qp"``.
    backend : Backend
        The backend the options name (the default: the native solver), found once.
    walks : bool
        The robot is planar and its kinematics are its chain's walk
        (:func:`~dualarm_alloc.model.walks_chain`): the compiled code can walk it.
    arms : (int, int)
        The joints of the task arm and of the clamping arm.
    cache : dict
        A cache slot of the routing table: what a route computes once for
        the request (the compiled step's packed arguments).
    inertia : bool
        ``weight="inertia"``: the paper's metric is the inverse of the closed
        chain's joint-space inertia at each configuration (``weight`` is then
        ``None``).

    The last four but ``inertia`` are the routing table's, found or kept once.
    """

    robot: Robot
    method: str
    options: QPOptions
    weight: FloatArray | None
    backend: Backend
    walks: bool
    arms: tuple[int, int]
    cache: dict[str, Any]
    inertia: bool = False


def request(
    robot: Robot,
    method: str,
    weight: Any = None,
    options: Mapping[str, Any] | None = None,
) -> Request:
    """The one check of a method, its options and its metric.

    ``options`` are the keyword options of :func:`~dualarm_alloc.allocate`, or
    ``{"options": QPOptions(...)}``. Without a weight, a request is memoised
    by the robot's identity, the method and the identity of the option
    values (as :meth:`QPOptions.from_kwargs` memoises), so that a controller
    calling ``allocate`` with the same objects every step has it checked once.

    Raises
    ------
    InputError
        For something that is not a robot, an unknown method, an unknown or
        malformed option, options given to a closed form, a weight that is
        not SPD or given to ``"none"``/``"exact"`` (whose torque is unique),
        or an option written for another wrench dimension than the robot's.
    """
    key: tuple[Any, ...] | None = None
    if weight is None:
        try:
            key = (id(robot), method, tuple(options.items()) if options else ())
            hit = _REQUESTS.get(key)
        except TypeError:  # an unhashable value (an array, a mapping): checked anew
            key, hit = None, None
        if hit is not None and hit.robot is robot:
            return hit
    as_robot(robot)
    if method not in METHODS:
        raise InputError("method", f"expected one of {METHODS}, got {method!r}")
    opts = NO_OPTIONS
    if options:
        if method != "qp":
            raise InputError(
                "options", f"method {method!r} takes no options, got {sorted(options)}"
            )
        if "options" in options:
            opts = options["options"]
            if not isinstance(opts, QPOptions):
                raise InputError("options", f"expected a QPOptions, got {type(opts).__name__}")
            if len(options) > 1:
                raise InputError(
                    "options",
                    f"give options=QPOptions(...) or keyword options, not both: "
                    f"{sorted(set(options) - {'options'})}",
                )
        else:
            opts = QPOptions.from_kwargs(options)
    W = None
    inertia = isinstance(weight, str)
    if inertia:
        if weight != "inertia" or method != "paper":
            raise InputError(
                "weight", f"a string weight is 'inertia', for method 'paper'; got {weight!r} "
                f"for {method!r}"
            )  # fmt: skip
    elif weight is not None:
        if method in ("none", "exact"):
            raise InputError(
                "weight", f"method {method!r} has a unique torque and takes no weight"
            )
        W = check.spd("weight", weight, robot.n_joints)
        W.setflags(write=False)
    if opts.dims and opts.dims != {robot.dim}:  # found once, with the options
        check_dimension(opts, robot.dim)
    b = opts.backend
    backend = b if isinstance(b, Backend) else get_backend(b)
    out = Request(robot, method, opts, W, backend, walks_chain(robot),
                  (robot.n_task, robot.n_clamp), {}, inertia)  # fmt: skip
    if key is not None:
        if len(_REQUESTS) >= _MEMO_SIZE:
            _REQUESTS.clear()
        _REQUESTS[key] = out  # it holds the robot: its id is not reused while here
    return out


#: Checked requests by their robot's identity, method and option items (see :func:`request`).
_REQUESTS: dict[tuple[Any, ...], Request] = {}
