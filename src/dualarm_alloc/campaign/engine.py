"""Running a campaign: the points not yet written, in chunks, on Dask or in this process.

Engines:

``"local"`` (the default)
    A Dask ``LocalCluster`` of ``workers`` single-threaded processes on this
    machine (default: one per core).
``"dask"``
    An existing Dask cluster, at the scheduler address ``scheduler``
    (``tcp://HOST:PORT``). Its workers write the rows themselves, so the output
    folder must be on a filesystem they share with this machine.
``"serial"``
    This process, one chunk after another: no Dask (for debugging, and for a
    notebook that wants no cluster).

Each task is one chunk of points (:attr:`Grid.chunk`): it evaluates them and
writes their rows (:mod:`~dualarm_alloc.campaign.store`). Dask reschedules the
chunks of a worker that dies on the others (a retry, not a lost campaign),
and a rerun skips every point already written.
"""

from __future__ import annotations

import hashlib
import itertools
import math
import os
import signal
from collections import Counter
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from time import perf_counter
from typing import Any

from ..exceptions import CampaignError, ExtraNotInstalled, InputError
from . import store
from .evaluate import MOTION_PARAMETERS, evaluate
from .grid import Grid, point_id

__all__ = ["ENGINES", "CampaignInterrupted", "CampaignSummary", "run_campaign"]

#: The engines :func:`run_campaign` runs on.
ENGINES = ("local", "dask", "serial")


@dataclass(frozen=True)
class CampaignSummary:
    """What a campaign run did.

    Attributes
    ----------
    out : Path
        The dataset folder.
    total : int
        Points of the grid.
    reused : int
        Points found already written, not recomputed.
    computed : int
        Points computed and written by this run.
    not_ok : int
        Of those, the points whose status is not ``"ok"``.
    elapsed : float
        Wall-clock time [s].
    engine : str
        The engine used.
    startup : float
        Of ``elapsed``, the time to start the engine: the cluster and its workers
        ready, the library and its compiled kernels loaded in each [s] (0 for
        ``"serial"``).
    other_versions : dict
        Of the reused points, how many each other library version wrote (its rows
        are kept as they are: delete the folder to recompute them).
    damaged : tuple of (str, str)
        The chunk files that did not prove themselves (``file``, ``why``): moved to
        ``_damaged/``, their points computed again.
    """

    out: Path
    total: int
    reused: int
    computed: int
    not_ok: int
    elapsed: float
    engine: str
    startup: float = 0.0
    other_versions: dict[str, int] = field(default_factory=dict)
    damaged: tuple[tuple[str, str], ...] = ()

    @property
    def done(self) -> int:
        """Points written, now and before."""
        return self.reused + self.computed

    def __str__(self) -> str:
        extra = f", {self.not_ok} without metrics (see status)" if self.not_ok else ""
        for version, count in sorted(self.other_versions.items()):
            extra += f", {count} of them written by version {version}"
        if self.damaged:
            extra += f", {len(self.damaged)} damaged chunk(s) recomputed"
        return f"done: {self.done} points ({self.reused} reused{extra})"

    @property
    def rate(self) -> float:
        """Points computed per second once the engine was up [1/s] (nan for none)."""
        busy = self.elapsed - self.startup
        return self.computed / busy if self.computed and busy > 0 else math.nan


class CampaignInterrupted(KeyboardInterrupt):
    """A campaign stopped by Ctrl-C (or SIGTERM in the CLI); ``summary`` says what was written."""

    def __init__(self, summary: CampaignSummary) -> None:
        super().__init__(
            f"interrupted: {summary.done} of {summary.total} points written "
            "(rerun the same command to resume)"
        )
        self.summary = summary


def run_chunk(kind: str, out: str, points: list[dict[str, Any]]) -> tuple[str, int, int]:
    """A task: evaluate a chunk, write its rows; returns (file name, rows, rows not ok)."""
    rows = evaluate(kind, points)
    path = store.write_rows(Path(out), kind, rows)
    return path.name, len(rows), sum(r["status"] != "ok" for r in rows)


def _distributed() -> Any:
    try:
        import distributed
    except ImportError as exc:
        raise ExtraNotInstalled("campaigns on Dask", "dask[distributed]", "campaign") from exc
    return distributed


def run_campaign(
    grid: Grid,
    out: str | Path,
    *,
    engine: str = "local",
    scheduler: str | None = None,
    workers: int | None = None,
    progress: Callable[[int, int], None] | None = None,
    extend: bool = False,
) -> CampaignSummary:
    """Compute every point of ``grid`` not yet written under ``out``.

    Parameters
    ----------
    grid : Grid
        The points.
    out : str or Path
        The dataset folder (created if needed).
    engine : {"local", "dask", "serial"}
        Where the chunks run (see the module's doc).
    scheduler : str, optional
        The scheduler address of ``engine="dask"``.
    workers : int, optional
        Worker processes of ``engine="local"`` (default: one per core).
    progress : callable, optional
        ``progress(done, total)`` after every chunk, in points to compute.
    extend : bool
        ``out`` holds another grid's campaign and this grid adds points to it
        (every point it holds is in this grid): run it there. Without, a folder
        of another grid is refused (one folder, one campaign).

    Returns
    -------
    CampaignSummary

    Raises
    ------
    InputError
        For a bad engine, scheduler or worker count, or an ``out`` that holds
        another campaign (another kind, or another grid without ``extend``).
    CampaignError
        If chunks raised (the others are written; a rerun retries the rest),
        or the workers wrote where this machine cannot see.
    CampaignInterrupted
        On Ctrl-C: the chunks written stay, the unfinished leave nothing.
    ExtraNotInstalled
        Without Dask or pyarrow (``pip install 'dualarm_alloc[campaign]'``).
    """
    if not isinstance(grid, Grid):
        raise InputError("grid", f"expected a Grid, got {type(grid).__name__}")
    if engine not in ENGINES:
        raise InputError("engine", f"expected one of {ENGINES}, got {engine!r}")
    if engine == "dask" and not scheduler:
        raise InputError("scheduler", "engine 'dask' needs a scheduler address (tcp://HOST:PORT)")
    if engine != "dask" and scheduler:
        raise InputError("scheduler", f"a scheduler address is for engine 'dask', not {engine!r}")
    if workers is not None and (
        isinstance(workers, bool) or not isinstance(workers, int) or workers < 1
    ):
        raise InputError("workers", f"expected a positive integer, got {workers!r}")
    if workers is not None and engine != "local":
        raise InputError(
            "workers", f"a worker count is for engine 'local' (a cluster has its own), "
            f"not {engine!r}"
        )  # fmt: skip
    start = perf_counter()
    path = Path(out)
    path.mkdir(parents=True, exist_ok=True)
    ours = store.check_manifest(path, grid, extend)
    store.remove_partial(path)
    damaged: list[tuple[str, str]] = []
    written = store.written_ids(path, damaged)
    from .. import __version__

    if ours:  # every row there is one of the grid's points: count them
        reused = len(written)
        others = Counter(v for v in written.values() if v != __version__)
    else:  # written under another schema: look for each point among them (a pass of ids)
        reused, others = 0, Counter[str]()
        for i in (point_id(grid.kind, p) for p in grid.points):
            if (v := written.get(i)) is not None:
                reused += 1
                if v != __version__:
                    others[v] += 1
    total = len(grid) - reused
    chunks = _chunks(grid, written)
    state: dict[str, Any] = {"computed": 0, "not_ok": 0, "startup": 0.0}

    def summary() -> CampaignSummary:
        return CampaignSummary(
            path, len(grid), reused, state["computed"], state["not_ok"],
            perf_counter() - start, engine, state["startup"], dict(others), tuple(damaged),
        )  # fmt: skip

    def finished(name: str, rows: int, not_ok: int) -> None:
        if not (path / name).exists():
            raise CampaignError(
                f"a worker wrote {name}, which is not under {path} here: the output folder "
                "must be on a filesystem the cluster's workers share with this machine"
            )
        state["computed"] += rows
        state["not_ok"] += not_ok
        if progress is not None:
            progress(state["computed"], total)

    try:
        if progress is not None and total:
            progress(0, total)
        if engine == "serial":
            for chunk in chunks:
                finished(*run_chunk(grid.kind, str(path), chunk))
        elif total:  # nothing to do starts no cluster
            state["startup"] = _run_dask(
                grid.kind, path, chunks, engine, scheduler, workers, finished
            )
    except KeyboardInterrupt as exc:
        store.remove_partial(path)
        raise CampaignInterrupted(summary()) from exc
    return summary()


def _chunks(grid: Grid, written: Mapping[str, str]) -> Iterator[list[dict[str, Any]]]:
    """The grid's points not ``written``, in chunks of :attr:`Grid.chunk`, made as they are read.

    A static grid is walked with its motion's parameters varying slowest, so that
    the points of a chunk share their joint motion (computed once per process);
    rows do not depend on the order.
    """
    first = MOTION_PARAMETERS if grid.kind == "scenario" else ()
    todo = (p for p in grid.points.ordered(first)
            if not written or point_id(grid.kind, p) not in written)  # fmt: skip
    while chunk := list(itertools.islice(todo, grid.chunk)):
        yield chunk


def _probe_scheduler(address: str, wait: float = 3.0) -> None:
    """Refuse, in one line, a ``tcp://`` address that is not a Dask scheduler's.

    A Dask scheduler speaks first: it sends its handshake on every new connection.
    A server that accepts and stays silent (an HTTP server, such as the
    dashboard's port) is not one; distributed would otherwise wait on it, or
    read its reply as a frame length. Other protocols are left to distributed.
    """
    import socket

    if not address.startswith("tcp://"):
        return
    host, _, port = address[len("tcp://") :].rstrip("/").rpartition(":")
    try:
        port_n = int(port)
    except ValueError:
        raise InputError("scheduler", f"{address}: expected tcp://HOST:PORT") from None
    try:
        with socket.create_connection((host.strip("[]"), port_n), timeout=wait) as sock:
            sock.settimeout(wait)
            first = sock.recv(1)
    except TimeoutError:
        raise InputError(
            "scheduler", f"{address} accepts connections but does not speak Dask's protocol "
            "(an HTTP server, the dashboard's port? a scheduler listens on tcp://HOST:8786 by "
            "default)"
        ) from None  # fmt: skip
    except OSError as exc:
        raise InputError("scheduler", f"cannot reach a Dask scheduler at {address}: "
                         f"{exc.strerror or exc}") from None  # fmt: skip
    if not first:
        raise InputError("scheduler", f"{address} closed the connection: not a Dask scheduler")


@contextmanager
def _workers_ignore_ctrl_c() -> Iterator[None]:
    """Start worker processes with SIGINT ignored (they inherit it), this one unchanged.

    Ctrl-C in a terminal reaches every process of the group; this process stops the
    campaign and closes the cluster, and the workers need not each print a traceback.
    """
    try:
        previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    except ValueError:  # not the main thread: signals are not ours to change
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def _run_dask(
    kind: str,
    path: Path,
    chunks: Iterator[list[dict[str, Any]]],
    engine: str,
    scheduler: str | None,
    workers: int | None,
    finished: Callable[[str, int, int], None],
) -> float:
    """The chunks as Dask tasks, each finished one told to ``finished``; the start time [s]."""
    distributed = _distributed()
    t0 = perf_counter()
    cluster = None
    if engine == "local":
        import dask

        # Nobody watches this cluster's dashboard: its workers' sampling profiler
        # (every 10 ms, holding the GIL) would only slow the work down.
        with (
            _workers_ignore_ctrl_c(),
            dask.config.set({"distributed.worker.profile.enabled": False}),
        ):
            cluster = distributed.LocalCluster(
                n_workers=workers or os.cpu_count() or 1,
                threads_per_worker=1,
                processes=True,
                dashboard_address=":0",
                silence_logs=40,  # errors only: a worker's restart is not the user's business
            )
        client = distributed.Client(cluster)
    else:
        _probe_scheduler(str(scheduler))
        try:
            client = distributed.Client(scheduler, timeout="10s")
        except (OSError, TimeoutError, ValueError, EOFError) as exc:
            why = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
            raise InputError("scheduler", f"cannot reach a Dask scheduler at {scheduler}: {why}"
                             ) from None  # fmt: skip
        except MemoryError:  # a server that answers, but not Dask's protocol (HTTP: a length)
            raise InputError(
                "scheduler",
                f"{scheduler} answers, but not as a Dask scheduler (the dashboard's "
                "HTTP port? the scheduler listens on tcp://HOST:8786 by default)",
            ) from None
    errors: list[str] = []
    pending: set[Any] = set()
    submitted = 0
    # A bounded queue: a few chunks per worker in flight, the rest not yet made.
    window = 4 * max(1, len(client.scheduler_info().get("workers", {})))
    try:
        client.run(_warm_worker, kind)  # every worker loads the library before the work
        startup = perf_counter() - t0
        done = distributed.as_completed()

        def submit(n: int) -> None:
            nonlocal submitted
            for chunk in itertools.islice(chunks, n):
                key = "dualarm-chunk-" + hashlib.sha256(repr(chunk).encode()).hexdigest()[:16]
                fut = client.submit(run_chunk, kind, str(path), chunk, key=key)
                pending.add(fut)
                done.add(fut)
                submitted += 1

        submit(window)
        for fut in done:
            pending.discard(fut)
            if fut.status == "error":
                errors.append(f"{type(fut.exception()).__name__}: {fut.exception()}")
            else:
                finished(*fut.result())
            submit(1)
    except BaseException:
        client.cancel(list(pending))
        raise
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    if errors:
        raise CampaignError(
            f"{len(errors)} of {submitted} chunks failed (the others are written; a rerun "
            f"retries the failed ones); first: {errors[0]}"
        )
    return startup


def _warm_worker(kind: str) -> None:
    """Load what a chunk of ``kind`` needs on a worker: one tiny point, thrown away.

    The library, the compiled kernels it loads on first use (from numba's disk
    cache) and, for a simulation, MuJoCo: the engine's start, not the work's.
    """
    from .grid import Grid

    fixed = {"steps": 2, "thrust_max": 10.0} if kind == "scenario" else {"duration": 2e-3}
    evaluate(kind, list(Grid.product(kind, fixed).points))
