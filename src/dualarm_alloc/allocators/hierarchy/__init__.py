"""The backend-free prioritised problem and its strict and weighted drivers."""

from .problem import Level, PrioritisedProblem
from .strict import HierarchySolution, solve_strict
from .weighted import solve_weighted

__all__ = [
    "HierarchySolution",
    "Level",
    "PrioritisedProblem",
    "solve_strict",
    "solve_weighted",
]
