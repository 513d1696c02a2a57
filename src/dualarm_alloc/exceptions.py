"""The exceptions of dualarm_alloc.

Every error the library raises derives from :class:`AllocationError`. Each
subclass also derives from the built-in exception it refines, so callers that
catch ``ValueError`` or ``ImportError`` keep working.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = [
    "AllocationError",
    "BackendNotFound",
    "CampaignError",
    "ConvergenceError",
    "ExtraNotInstalled",
    "GeometryError",
    "GridError",
    "InfeasibleError",
    "InputError",
    "LoopClosureError",
    "RenderingError",
    "SimulationError",
    "SingularConfigurationError",
    "SolverError",
    "URDFError",
    "UnreachablePoseError",
]


class AllocationError(Exception):
    """Root of every error raised by dualarm_alloc.

    Every one pickles with its message and attributes, so that a worker
    process or a Dask task can send it back as it was raised.
    """

    def __reduce__(self) -> tuple[Any, ...]:
        # The subclasses' __init__ take their own fields; rebuild without it.
        return (_rebuild, (type(self), self.args, self.__dict__))


def _rebuild(cls: type[AllocationError], args: tuple[Any, ...], state: dict[str, Any]) -> Any:
    """An exception of ``cls`` with ``args`` and the attributes ``state``, unpickled."""
    self = cls.__new__(cls)
    self.args = args
    self.__dict__.update(state)
    return self


class InputError(AllocationError, ValueError):
    """An argument has the wrong shape, a non-finite entry or a forbidden value.

    Parameters
    ----------
    field : str
        Name of the offending argument, as the caller wrote it.
    message : str
        What was expected and what was given.
    """

    def __init__(self, field: str, message: str) -> None:
        super().__init__(f"{field}: {message}")
        self.field = field


class GeometryError(InputError):
    """A robot geometry that cannot exist (non-positive length, too few joints)."""


class GridError(InputError):
    """A campaign's grid file or table that cannot make a campaign: the message says where."""

    def __init__(self, message: str) -> None:
        super().__init__("grid", message)


class LoopClosureError(AllocationError, RuntimeError):
    """The closed chain cannot be closed on the requested task-hand pose."""


class UnreachablePoseError(LoopClosureError):
    """The task-hand pose lies outside what the dependent joints can reach.

    Attributes
    ----------
    distance : float
        Distance between the two ends the dependent sub-chain must join [m].
    reach : tuple of float
        The interval ``(min, max)`` of distances the sub-chain can span [m].
    """

    def __init__(self, message: str, distance: float, reach: tuple[float, float]) -> None:
        super().__init__(message)
        self.distance = distance
        self.reach = reach


class ConvergenceError(LoopClosureError):
    """Newton's method on the loop-closure equations did not converge.

    Attributes
    ----------
    residual : float
        Norm of the loop-closure residual at the last iterate.
    iterations : int
        Iterations performed.
    """

    def __init__(self, message: str, residual: float, iterations: int) -> None:
        super().__init__(message)
        self.residual = residual
        self.iterations = iterations


class SingularConfigurationError(AllocationError, np.linalg.LinAlgError):
    """A matrix the computation must invert is singular at this configuration.

    Attributes
    ----------
    matrix : str
        Name of the matrix (``"G_v"``, ``"J_e"``, ...).
    condition : float
        Its 2-norm condition number (``inf`` when exactly singular).
    limit : float
        The condition number above which it counts as singular.
    row : int or None
        In a batch, the first row where it is singular; ``None`` for one
        configuration.
    """

    def __init__(
        self, matrix: str, condition: float, limit: float, row: int | None = None
    ) -> None:
        where = "" if row is None else f" (row {row})"
        super().__init__(
            f"{matrix}{where} is singular at this configuration: condition number "
            f"{condition:.3g} exceeds the limit {limit:.3g}"
        )
        self.matrix = matrix
        self.condition = condition
        self.limit = limit
        self.row = row


class BackendNotFound(AllocationError, ImportError):
    """A QP backend was asked for by name but is not installed or not known."""


class ExtraNotInstalled(AllocationError, ImportError):
    """A feature needs an optional dependency that is not installed.

    The message names the ``pip install`` that brings it.
    """

    def __init__(self, feature: str, package: str, extra: str) -> None:
        super().__init__(
            f"{feature} needs the package {package!r}: pip install 'dualarm_alloc[{extra}]'"
        )
        self.package = package
        self.extra = extra


class RenderingError(AllocationError, RuntimeError):
    """No OpenGL context for offscreen rendering: the message says what to install or set."""


class URDFError(GeometryError):
    """A URDF that cannot be read, or that does not describe a dual arm the model takes.

    Malformed XML, unknown frame names, the clamp and the tool on one chain,
    a frame not below the vehicle, or a joint type the loop cannot take.
    """

    def __init__(self, message: str) -> None:
        super().__init__("urdf", message)


class InfeasibleError(AllocationError, ValueError):
    """The hard constraints of an allocation problem contradict each other.

    Attributes
    ----------
    problem : object
        The prioritised problem that was handed to the backend.
    diagnostic : str
        Which constraints conflict, as far as could be determined.
    """

    def __init__(self, message: str, problem: Any = None, diagnostic: str = "") -> None:
        super().__init__(message if not diagnostic else f"{message}: {diagnostic}")
        self.problem = problem
        self.diagnostic = diagnostic


class SolverError(AllocationError, RuntimeError):
    """A backend failed (its own error, an iteration limit, a bad status).

    Attributes
    ----------
    problem : object
        The problem that was handed to the backend.
    backend : str
        The backend's registry name.
    raw : object
        What the backend returned, when it returned anything.
    """

    def __init__(self, message: str, problem: Any = None, backend: str = "", raw: Any = None):
        super().__init__(message)
        self.problem = problem
        self.backend = backend
        self.raw = raw


class SimulationError(AllocationError, RuntimeError):
    """A simulation could not go on; ``step`` and ``t`` say where.

    An allocation failed during the run, or MuJoCo's integration diverged.

    Attributes
    ----------
    step : int
        The control step.
    t : float
        Its time [s].
    """

    def __init__(self, message: str, step: int, t: float) -> None:
        super().__init__(f"step {step} (t = {t:.4g} s): {message}")
        self.step = step
        self.t = t


class CampaignError(AllocationError, RuntimeError):
    """Chunks of a campaign failed (not points: those get a status in their row)."""
