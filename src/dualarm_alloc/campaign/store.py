"""A campaign's results on disk: a Parquet dataset, one file per finished chunk.

Each task writes its chunk's rows to ``part-<hash>.parquet`` under the output
folder (the hash names the chunk's points), first to a hidden temporary file
and then renamed into place, so a file is either complete or absent: a run
stopped at any instant leaves only complete rows, and a chunk retried after
its worker died writes the same file again. ``pandas.read_parquet(DIR)`` reads
the dataset (it skips the hidden files and ``_campaign.json``, which records
the grid).
"""

from __future__ import annotations

import hashlib
import json
import os
import uuid
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ..exceptions import ExtraNotInstalled, InputError
from .evaluate import METRICS
from .grid import Grid, parameters

__all__ = ["MANIFEST", "check_manifest", "read_results", "schema", "write_rows", "written_ids"]

#: The file that records a campaign's grid beside its rows.
MANIFEST = "_campaign.json"
_PART = "part-"


def _pa() -> Any:
    try:
        import pyarrow as pa
        import pyarrow.parquet  # the submodule pa.parquet
    except ImportError as exc:
        raise ExtraNotInstalled("campaign results", "pyarrow", "campaign") from exc
    return pa


def schema(kind: str) -> Any:
    """The Arrow schema of a ``kind``'s rows: id, parameters, metrics, status, version."""
    pa = _pa()
    types = {float: pa.float64(), int: pa.int64(), bool: pa.bool_(), str: pa.string()}
    fields = [pa.field("point_id", pa.string(), nullable=False)]
    fields += [pa.field(n, types[p.type]) for n, p in parameters(kind).items()]
    fields += [pa.field(n, pa.float64()) for n in METRICS[kind]]
    fields += [pa.field(n, pa.string()) for n in ("status", "error", "version")]
    return pa.schema(fields)


def write_rows(out: Path, kind: str, rows: Sequence[dict[str, Any]]) -> Path:
    """Write one chunk's rows as a complete file, atomically; returns its path."""
    pa = _pa()
    table = pa.Table.from_pylist(list(rows), schema=schema(kind))
    digest = hashlib.sha256("".join(r["point_id"] for r in rows).encode()).hexdigest()[:20]
    final = out / f"{_PART}{digest}.parquet"
    tmp = out / f".{final.name}.{uuid.uuid4().hex}.tmp"
    try:
        pa.parquet.write_table(table, tmp)
        os.replace(tmp, final)
    finally:
        if tmp.exists():
            tmp.unlink()
    return final


def parts(out: Path) -> list[Path]:
    """The complete chunk files under ``out``."""
    return sorted(out.glob(f"{_PART}*.parquet"))


def written_ids(out: Path) -> dict[str, str]:
    """Every row already written under ``out``: its ``point_id`` and the library version."""
    pa = _pa()
    ids: dict[str, str] = {}
    for f in parts(out):
        t = pa.parquet.read_table(f, columns=["point_id", "version"])
        ids.update(zip(t.column(0).to_pylist(), t.column(1).to_pylist(), strict=True))
    return ids


def remove_partial(out: Path) -> int:
    """Delete the temporary files of chunks that never finished; returns how many."""
    n = 0
    for f in out.glob(f".{_PART}*.tmp"):
        f.unlink(missing_ok=True)
        n += 1
    return n


def check_manifest(out: Path, grid: Grid) -> None:
    """Record ``grid`` under ``out``, or check that what is there is a campaign of its kind.

    Raises
    ------
    InputError
        If ``out`` holds the rows of another kind of run (their columns differ).
    """
    from .. import __version__

    path = out / MANIFEST
    if path.exists():
        try:
            kind = json.loads(path.read_text()).get("kind")
        except (OSError, ValueError) as exc:
            raise InputError("out", f"{path}: unreadable campaign record ({exc})") from exc
        if kind != grid.kind:
            raise InputError("out", f"{out} holds a {kind!r} campaign; this grid is {grid.kind!r}")
        return
    if parts(out):
        raise InputError("out", f"{out} holds chunk files but no {MANIFEST}: not a campaign")
    record = {"kind": grid.kind, "version": __version__, "grid": json.loads(grid.source)}
    path.write_text(json.dumps(record, indent=2, sort_keys=True) + "\n")


def read_results(out: str | Path) -> Any:
    """The campaign's rows as a pandas DataFrame (``pandas.read_parquet(out)``)."""
    _pa()
    try:
        import pandas as pd
    except ImportError as exc:
        raise ExtraNotInstalled("campaign results as a DataFrame", "pandas", "campaign") from exc
    p = Path(out)
    if not parts(p):
        raise InputError("out", f"{out}: no campaign rows there")
    return pd.read_parquet(p)
