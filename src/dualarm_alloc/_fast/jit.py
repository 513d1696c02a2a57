"""numba's compiler where the optional extra ``fast`` is installed, the plain function otherwise.

The compiled kernels of the library are written once, in the subset of Python
and numpy that numba compiles; without numba the interpreter runs the same
code (the same numbers, slower). Compiled code is cached on disk by numba, so
only the first run on a machine pays for the compilation.

Each kernel is compiled once per problem shape (:class:`OneShape`): numba would
compile it again for every mix of read-only and writable arrays and literal
arguments that reaches it (a result's arrays are read-only, a scratch array is
not), which made the first calls of the library compile some kernels five
times. Which arguments a kernel writes is read from its source
(:func:`written_args`); the others are compiled read-only, and a writable
array passes there for free.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeVar, cast

__all__ = ["COMPILED", "jit", "jitable", "written_args"]

F = TypeVar("F", bound=Callable[..., Any])

try:
    from numba.extending import register_jitable as _register_jitable
except ImportError:  # pragma: no cover - exercised only without the extra
    COMPILED = False

    def jit(fn: F) -> F:
        """The function itself (numba is not installed)."""
        return fn

    def jitable(fn: F) -> F:
        """The function itself (numba is not installed)."""
        return fn

else:
    COMPILED = True

    from numba.core import errors as _errors
    from numba.core import sigutils as _sigutils
    from numba.core import types as _types
    from numba.core.registry import CPUDispatcher

    class OneShape(CPUDispatcher):
        """A kernel compiled once per shape (see :func:`written_args`)."""

        _written: frozenset[int] | None = None

        def canonical(self, args: tuple[Any, ...]) -> tuple[Any, ...]:
            """``args`` with literals plain and the arrays the kernel only reads read-only."""
            if self._written is None:
                self._written = written_args(self.py_func)
            out = []
            for i, a in enumerate(args):
                a = _types.unliteral(a)  # type: ignore[no-untyped-call]
                if isinstance(a, _types.Array) and a.mutable and i not in self._written:
                    a = a.copy(readonly=True)
                out.append(a)
            return tuple(out)

        def compile(self, sig: Any) -> Any:
            args, ret = _sigutils.normalize_signature(sig)  # type: ignore[no-untyped-call]
            args = tuple(args)
            if args in self.overloads or any(isinstance(a, _types.Omitted) for a in args):
                return super().compile(sig)
            canon = self.canonical(args)
            if canon == args:
                return super().compile(sig)
            try:
                entry = super().compile(canon if ret is None else ret(*canon))
            except _errors.NumbaError:  # the source read wrong: the exact types, then
                return super().compile(sig)
            # Calls from Python with the exact types go straight to the canonical code.
            self._insert([a._code for a in args], entry, False)  # type: ignore[attr-defined]
            return entry

    def jitable(fn: F) -> F:
        """``fn`` unchanged for Python, and callable from compiled code.

        For the plain-float helpers of the core (:func:`.small.cond3`),
        which must not import numba themselves.
        """
        _register_jitable(fn)
        return fn

    def jit(fn: F) -> F:
        """``fn`` compiled in nopython mode, once per shape, cached on disk.

        A cold cache is announced once. The kernel is compiled for its canonical
        argument types (:func:`written_args`): one specialisation where numba
        would make one per mix of read-only and writable arrays.
        """
        from numba.core import config

        _announce_if_cold(fn)
        if getattr(config, "DISABLE_JIT", False):
            return fn
        kernel = OneShape(py_func=fn, locals={}, targetoptions={"nopython": True, "nogil": True})
        kernel.enable_caching()
        return cast(F, kernel)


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


#: numpy functions and array methods that write into an argument.
_WRITERS = frozenset({"copyto", "put", "place", "putmask", "fill_diagonal", "fill", "sort",
                      "resize", "itemset", "setflags", "partition"})  # fmt: skip


def _root(node: Any) -> str | None:
    """The name a subscript or attribute chain starts from (``a`` of ``a.T[0, 1:]``)."""
    import ast

    while isinstance(node, (ast.Subscript, ast.Attribute, ast.Starred)):
        node = node.value
    return node.id if isinstance(node, ast.Name) else None


#: Methods and numpy functions whose result may be a view of the array they are given.
_VIEWS = frozenset({"reshape", "ravel", "transpose", "view", "swapaxes", "squeeze", "T",
                    "asarray", "ascontiguousarray", "asfortranarray", "atleast_1d",
                    "atleast_2d", "real", "imag", "flat"})  # fmt: skip


def _viewed(expr: Any) -> set[str]:
    """The names whose memory ``expr`` may view (``a``, ``a[1:]``, ``a.T``, ``a.reshape(..)``)."""
    import ast

    if isinstance(expr, ast.Name):
        return {expr.id}
    if isinstance(expr, (ast.Subscript, ast.Starred)):
        return _viewed(expr.value)
    if isinstance(expr, ast.Attribute):
        return _viewed(expr.value) if expr.attr in _VIEWS or expr.attr == "T" else set()
    if isinstance(expr, ast.IfExp):
        return _viewed(expr.body) | _viewed(expr.orelse)
    if isinstance(expr, ast.Call) and isinstance(expr.func, ast.Attribute):
        if expr.func.attr in _VIEWS:
            root = _root(expr.func.value)
            if root in ("np", "numpy"):
                return _viewed(expr.args[0]) if expr.args else set()
            return _viewed(expr.func.value)
    return set()


def written_args(fn: Callable[..., Any], _seen: frozenset[int] = frozenset()) -> frozenset[int]:
    """The positions of ``fn``'s arguments it writes into, read from its source.

    An argument is written if it, or a name bound to a view of it (``a[1:]``,
    ``a.T``, ``a.reshape(..)``), is stored into by subscript (or ``+=``), is
    mutated by a method that writes (``fill``, ``sort``, ``np.copyto``), is given
    as ``out=``, or is given to a kernel or plain function of the package that
    writes it (read in turn). A guess that numba checks: an array typed
    read-only that is written fails to compile, and :class:`OneShape` then
    compiles the exact types. Unknown source: every argument.
    """
    if fn in _WRITTEN:
        return _WRITTEN[fn]
    _WRITTEN[fn] = out = _read_writes(fn, _seen)
    return out


#: :func:`written_args` of every function read so far.
_WRITTEN: dict[Callable[..., Any], frozenset[int]] = {}


def _definition(fn: Callable[..., Any]) -> Any:
    """``fn``'s ``def`` in its module's syntax tree (each module parsed once), or None."""
    import ast

    code = fn.__code__
    defs = _DEFS.get(code.co_filename)
    if defs is None:
        try:
            with open(code.co_filename, encoding="utf-8") as f:
                tree = ast.parse(f.read())
        except (OSError, SyntaxError, ValueError):
            tree = ast.Module(body=[], type_ignores=[])
        defs = _DEFS[code.co_filename] = {}
        for node in tree.body:  # the kernels are the modules' own functions
            if isinstance(node, ast.FunctionDef):
                for line in [node.lineno] + [d.lineno for d in node.decorator_list]:
                    defs[line] = node
    found = defs.get(code.co_firstlineno)
    return found if found is not None and found.name == fn.__name__ else None


#: Every module's ``def``s by line, as :func:`_definition` read them.
_DEFS: dict[str, dict[int, Any]] = {}


def _read_writes(fn: Callable[..., Any], _seen: frozenset[int]) -> frozenset[int]:
    """:func:`written_args`, read from the source."""
    import ast
    import inspect

    fdef = _definition(fn)
    if fdef is None:
        return frozenset(range(fn.__code__.co_argcount))
    params = [a.arg for a in fdef.args.args]
    views: dict[str, set[str]] = {p: {p} for p in params}  # name -> the arguments it may view
    binds: list[tuple[Any, Any]] = []
    nodes = list(ast.walk(fdef))
    for node in nodes:
        if isinstance(node, ast.Assign):
            for t in node.targets:
                if isinstance(t, ast.Tuple) and isinstance(node.value, ast.Tuple):
                    binds += list(zip(t.elts, node.value.elts, strict=False))
                else:
                    binds.append((t, node.value))
        elif isinstance(node, ast.AnnAssign) and node.value is not None:
            binds.append((node.target, node.value))
        elif isinstance(node, ast.For):
            binds.append((node.target, node.iter))  # for row in a: a row of a
    changed = True
    while changed:
        changed = False
        for target, value in binds:
            names = [target.id] if isinstance(target, ast.Name) else []
            if isinstance(target, ast.Tuple):
                names = [e.id for e in target.elts if isinstance(e, ast.Name)]
            src = set().union(*(views.get(v, set()) for v in _viewed(value)))
            for name in names:
                if not src <= views.setdefault(name, set()):
                    views[name] |= src
                    changed = True
    hit: set[str] = set()
    env = getattr(fn, "__globals__", {})
    for node in nodes:
        if isinstance(node, (ast.Assign, ast.AugAssign, ast.AnnAssign)):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            for t in targets:
                for s in t.elts if isinstance(t, ast.Tuple) else [t]:
                    if isinstance(s, ast.Subscript) and (r := _root(s)) is not None:
                        hit.add(r)  # a[i] = .., a[i], b[j] = .. (not the index's names)
            if isinstance(node, ast.AugAssign) and isinstance(node.target, ast.Name):
                hit.add(node.target.id)  # an array's ``a += b`` is in place
        if not isinstance(node, ast.Call):
            continue
        func = node.func
        hit |= {r for kw in node.keywords if kw.arg == "out" and (r := _root(kw.value))}
        if isinstance(func, ast.Attribute) and func.attr in _WRITERS:
            first = node.args[:1] if _root(func.value) in ("np", "numpy") else [func.value]
            hit |= {r for a in first if (r := _root(a)) is not None}
            continue
        callee = env.get(func.id) if isinstance(func, ast.Name) else None
        inner = getattr(callee, "py_func", callee)
        if inspect.isfunction(inner) and inner.__module__.startswith(__package__.split(".")[0]):
            if id(inner) in _seen or inner is fn:
                pos = frozenset(range(len(node.args)))  # recursion: assume the worst
            else:
                pos = written_args(inner, _seen | {id(fn)})
            hit |= {r for i, a in enumerate(node.args) if i in pos and (r := _root(a))}
    written = set().union(*(views.get(h, set()) for h in hit)) if hit else set()
    return frozenset(i for i, p in enumerate(params) if p in written)
