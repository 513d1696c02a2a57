"""The compiled kernels: one specialisation per problem shape, whatever mix of read-only
and writable arrays (and literals) reaches them, and the exact types where the source
reading guesses wrong."""

from __future__ import annotations

import numpy as np
import pytest

from dualarm_alloc._fast import jit as jitmod
from dualarm_alloc._fast.jit import written_args

numba = pytest.importorskip("numba")


def _writes(a, b, c, d, e, f, g, h):  # read by written_args
    v = b[1:]
    v[0] = 1.0  # b, through a view
    c[d[0]] = 2.0  # c (not d: it only indexes)
    e += 1.0  # in place
    np.copyto(f, a)  # f (not a)
    np.add(a, a, out=g)  # g
    h.fill(0.0)  # h
    return a.sum()


def test_the_arguments_a_kernel_writes_are_read_from_its_source() -> None:
    names = "abcdefgh"
    assert {names[i] for i in written_args(_writes)} == {"b", "c", "e", "f", "g", "h"}


def test_the_library_kernels_writes_are_found() -> None:
    from dualarm_alloc._fast import linalg, loop_statics, primal

    def named(k: object) -> set[str]:
        code = k.py_func.__code__  # type: ignore[attr-defined]
        return {code.co_varnames[i] for i in written_args(k.py_func)}  # type: ignore[attr-defined]

    assert named(linalg.back) == {"y"} and named(linalg.mv) == set()
    assert named(loop_statics.solve_loop) == set()  # its inputs are only read
    assert named(primal._drop) == {"W", "side", "inW"}  # a working set it edits


def _double(a, out):
    for i in range(a.shape[0]):
        out[i] = 2.0 * a[i]
    return out


def _kernel(fn):
    """``fn`` as the library compiles it, without the disk cache (a test's own function)."""
    if not jitmod.COMPILED:
        pytest.skip("numba is not installed")
    return jitmod.OneShape(py_func=fn, locals={}, targetoptions={"nopython": True, "nogil": True})


def test_read_only_and_writable_inputs_share_one_compiled_kernel() -> None:
    k = _kernel(_double)
    a = np.arange(4.0)
    frozen = a.copy()
    frozen.setflags(write=False)
    out = np.empty(4)
    k(a, out)
    k(frozen, out)
    np.testing.assert_array_equal(out, 2.0 * a)
    assert len(k.overloads) == 1
    (sig,) = k.overloads
    assert not sig[0].mutable and sig[1].mutable  # the input read-only, the output written

    @numba.njit
    def caller(x, y):  # a literal and a writable array, compiled
        k(x, y)
        return k(np.ones(4), y)

    np.testing.assert_array_equal(caller(a, out), 2.0 * np.ones(4))
    assert len(k.overloads) == 1


_scratch = numba.njit(lambda y: y.fill(7.0)) if jitmod.COMPILED else None


def _hidden(a):  # writes a through a function the reading trusts
    _scratch(a)
    return a[0]


def test_a_write_the_reading_misses_compiles_the_exact_types() -> None:
    k = _kernel(_hidden)
    assert written_args(_hidden) == frozenset()  # the guess: a is only read
    a = np.zeros(3)
    assert k(a) == 7.0 and (a == 7.0).all()  # numba refused the read-only guess
    (sig,) = k.overloads
    assert sig[0].mutable


def test_a_kernel_pickles_as_numba_kernels_do() -> None:
    import pickle

    from dualarm_alloc._fast import linalg

    back = pickle.loads(pickle.dumps(linalg.mv))
    np.testing.assert_allclose(back(np.eye(2), np.array([1.0, 2.0])), [1.0, 2.0])
