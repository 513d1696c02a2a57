"""numba's ``njit`` where the optional extra ``fast`` is installed, the plain function otherwise.

The compiled kernels of the library are written once, in the subset of Python
and numpy that numba compiles; without numba the interpreter runs the same
code (the same numbers, slower). Compiled code is cached on disk by numba, so
only the first run on a machine pays for the compilation.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeVar, cast

__all__ = ["COMPILED", "jit", "jitable"]

F = TypeVar("F", bound=Callable[..., Any])

try:
    from numba import njit as _njit
except ImportError:  # pragma: no cover - exercised only without the extra
    COMPILED = False

    def jit(fn: F) -> F:
        """The function itself (numba is not installed)."""
        return fn

    def jitable(fn: F) -> F:
        """The function itself (numba is not installed)."""
        return fn

else:
    from numba.extending import register_jitable as _register_jitable

    COMPILED = True

    def jitable(fn: F) -> F:
        """``fn`` unchanged for Python, and callable from compiled code.

        For the plain-float helpers of the core (:func:`.small.cond3`),
        which must not import numba themselves.
        """
        _register_jitable(fn)
        return fn

    def jit(fn: F) -> F:
        """``fn`` compiled in nopython mode, cached on disk (a cold cache is announced once)."""
        _announce_if_cold(fn)
        return cast(F, _njit(cache=True, nogil=True)(fn))


#: Said once per process, on the first kernel whose compiled code is not on disk yet.
COLD_NOTICE = (
    "dualarm_alloc: compiling its numba kernels for this machine (once: they are cached on "
    "disk; a few minutes in all on a slow machine). `dualarm-alloc warmup` does it ahead."
)
_announced = [False]


def _announce_if_cold(fn: Callable[..., Any]) -> None:
    """One line on stderr when ``fn``'s compiled code is not in numba's disk cache."""
    import os
    import sys
    from pathlib import Path

    if _announced[0] or os.environ.get("NUMBA_CACHE_DIR") or os.environ.get("NUMBA_DISABLE_JIT"):
        return  # a cache elsewhere: not ours to look into
    src = Path(fn.__code__.co_filename)
    if not list((src.parent / "__pycache__").glob(f"{src.stem}.{fn.__name__}-*.nbi")):
        _announced[0] = True
        print(COLD_NOTICE, file=sys.stderr)
