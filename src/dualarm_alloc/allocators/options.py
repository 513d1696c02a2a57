"""The options of ``method="qp"``, as one validated, frozen value.

:func:`~dualarm_alloc.allocate` builds a :class:`QPOptions` per call from its
keyword arguments, :class:`~dualarm_alloc.Allocator` once at construction;
both hand it to the same allocator, and the problem builder reads it. What
can be checked without the configuration is checked here, where the user
wrote it; what needs the joint count (the torque box, row weights of the
effort level) is checked when the problem is built.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

from .. import _validate as check
from .._validate import FloatArray
from ..exceptions import InputError
from ..limits import Limits, Thrusters, WrenchLimits
from .backends.base import Backend

__all__ = ["DEFAULT_ORDER", "DEFAULT_PRIORITY_WEIGHTS", "QPOptions"]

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
    default_path : bool
        True when only a torque box is given and every other option is at its
        default: the problem the specialised default path solves exactly
        (:mod:`dualarm_alloc.allocators.default_path`), where the robot's shape allows it.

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
    default_path: bool = False
    #: The wrench dimensions the band, thrusters and polygons are written in (empty:
    #: none of them); a robot of another dimension is refused by :func:`check_dimension`.
    dims: frozenset[int] = field(default=frozenset(), init=False, repr=False, compare=False)
    #: The default-order strict problem without bands, polygons or row weights:
    #: the shape the compiled loop solve takes and the unconstrained optimum solves.
    simple: bool = field(default=False, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        # The default problem first: the per-call cost of allocate() is this check.
        if not _is_default(self):
            _check_types(self)  # normalises order, task_band and row_weights
        _check_flags(self)
        object.__setattr__(self, "default_path", _is_default(self))
        object.__setattr__(self, "dims", _dims(self))
        object.__setattr__(
            self,
            "simple",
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


def _is_default(o: QPOptions) -> bool:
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


_NAMES = frozenset(f.name for f in fields(QPOptions) if f.init) - {"default_path"}
#: Validated options by their keyword items (see :meth:`QPOptions.from_kwargs`).
_MEMO: dict[tuple[tuple[str, Any], ...], QPOptions] = {}
_MEMO_SIZE = 256
