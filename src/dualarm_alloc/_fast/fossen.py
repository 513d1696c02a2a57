"""Fossen's added-mass form (:mod:`dualarm_alloc.hydrodynamics`), callable from compiled code.

The formulas are written once, in :mod:`dualarm_alloc.hydrodynamics`, in the
numpy numba compiles; importing this module registers them with numba (where
it is installed), so that the dynamics' and the simulation's kernels call them.
"""

from __future__ import annotations

from ..hydrodynamics import _fluid6, fluid_wrench, relative_fluid_wrench
from .jit import jitable

__all__ = ["fluid_wrench", "relative_fluid_wrench"]

for _fn in (_fluid6, fluid_wrench, relative_fluid_wrench):
    jitable(_fn)
