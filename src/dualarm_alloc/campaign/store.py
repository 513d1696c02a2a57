"""A campaign's results on disk: a Parquet dataset, one file per finished chunk, proven.

Each task writes its chunk's rows to ``part-<hash>.parquet`` under the output
folder (the hash names the chunk's points), first to a hidden temporary file
and then renamed into place, so a file is either complete or absent: a run
stopped at any instant leaves only complete rows, and a chunk retried after
its worker died writes the same file again.

Beside each chunk, ``_part-<hash>.json`` records what it must hold: its row
count, its points' ids and the SHA-256 of its bytes, written (atomically)
before the chunk itself. A chunk counts only when it proves itself against
that record (:func:`validate`): its bytes hash to the checksum, its Parquet
footer reads, its rows are the recorded points. A rerun moves a chunk that
does not aside to ``_damaged/`` and computes its points again;
:func:`read_results` refuses a folder with one. ``pandas.read_parquet(DIR)``
reads the dataset: it skips the files whose names start with ``_`` or ``.``
(the records, ``_damaged/``, and ``_campaign.json``, which records the grid).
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

__all__ = [
    "MANIFEST",
    "check_manifest",
    "read_results",
    "schema",
    "validate",
    "write_rows",
    "written_ids",
]

#: The file that records a campaign's grid beside its rows.
MANIFEST = "_campaign.json"
_PART = "part-"
#: Where a rerun moves the chunks that do not prove themselves.
DAMAGED = "_damaged"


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


def _record(chunk: Path) -> Path:
    """The chunk's record: ``_part-<hash>.json`` beside it."""
    return chunk.with_name("_" + chunk.name.removesuffix(".parquet") + ".json")


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _atomic_text(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.{uuid.uuid4().hex}.tmp")
    try:
        tmp.write_text(text)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def write_rows(out: Path, kind: str, rows: Sequence[dict[str, Any]]) -> Path:
    """Write one chunk's rows as a complete file and its record, atomically; returns its path."""
    pa = _pa()
    table = pa.Table.from_pylist(list(rows), schema=schema(kind))
    ids = [r["point_id"] for r in rows]
    digest = hashlib.sha256("".join(ids).encode()).hexdigest()[:20]
    final = out / f"{_PART}{digest}.parquet"
    tmp = out / f".{final.name}.{uuid.uuid4().hex}.tmp"
    try:
        pa.parquet.write_table(table, tmp)
        record = {"kind": kind, "rows": len(ids), "point_ids": ids, "sha256": _sha256(tmp)}
        _atomic_text(_record(final), json.dumps(record) + "\n")  # the record first
        os.replace(tmp, final)
    finally:
        if tmp.exists():
            tmp.unlink()
    return final


def parts(out: Path) -> list[Path]:
    """The chunk files under ``out`` (proven or not: see :func:`validate`)."""
    return sorted(out.glob(f"{_PART}*.parquet"))


def validate(chunk: Path) -> tuple[list[str], str | None]:
    """``(point ids, None)`` of a chunk that proves itself, or ``([], why not)``.

    It must have its record, hash to the recorded checksum, have a Parquet
    footer that reads, and hold exactly the recorded points.
    """
    pa = _pa()
    rec_path = _record(chunk)
    try:
        record = json.loads(rec_path.read_text())
        want, rows, digest = list(record["point_ids"]), int(record["rows"]), record["sha256"]
    except FileNotFoundError:
        return [], "no checksum record (written by an older version, or by another program)"
    except (OSError, ValueError, KeyError, TypeError) as exc:
        return [], f"its record {rec_path.name} is unreadable ({exc})"
    try:
        if chunk.stat().st_size == 0:
            return [], "empty file"
        if _sha256(chunk) != digest:
            return [], "its bytes differ from the checksum written with it (damaged)"
        meta = pa.parquet.ParquetFile(chunk).metadata
        if meta.num_rows != rows:
            return [], f"{meta.num_rows} rows where {rows} were written"
        got = pa.parquet.read_table(chunk, columns=["point_id"]).column(0).to_pylist()
    except (OSError, pa.ArrowException) as exc:
        return [], f"unreadable Parquet ({str(exc).splitlines()[0] if str(exc) else exc})"
    if got != want:
        return [], "its rows are not the points recorded for it"
    return got, None


def written_ids(out: Path, damaged: list[tuple[str, str]] | None = None) -> dict[str, str]:
    """Every row already written under ``out`` and proven: its ``point_id`` and library version.

    A chunk that does not prove itself (:func:`validate`) is moved to
    ``_damaged/`` with its record, and named in ``damaged`` as ``(file, why)``:
    its points are not written, the campaign computes them again.
    """
    pa = _pa()
    ids: dict[str, str] = {}
    for f in parts(out):
        _, why = validate(f)
        if why is not None:
            aside = out / DAMAGED
            aside.mkdir(exist_ok=True)
            os.replace(f, aside / f.name)
            if _record(f).exists():
                os.replace(_record(f), aside / _record(f).name)
            if damaged is not None:
                damaged.append((f.name, why))
            continue
        t = pa.parquet.read_table(f, columns=["point_id", "version"])
        ids.update(zip(t.column(0).to_pylist(), t.column(1).to_pylist(), strict=True))
    return ids


def remove_partial(out: Path) -> int:
    """Delete the temporary files of chunks that never finished; returns how many."""
    n = 0
    for pattern in (f".{_PART}*.tmp", f"._{_PART}*.tmp"):  # the chunks' and their records'
        for f in out.glob(pattern):
            f.unlink(missing_ok=True)
            n += 1
    return n


def id_schema(kind: str) -> str:
    """A hash of what a point's id is made of: the kind's parameters and their defaults.

    Rows written under the same schema by a grid that this one holds are this
    grid's points: their ids need not be looked for among the grid's.
    """
    spec = [(n, repr(p.default)) for n, p in sorted(parameters(kind).items())]
    return hashlib.sha256(json.dumps([kind, spec]).encode()).hexdigest()[:16]


def check_manifest(out: Path, grid: Grid, extend: bool = False) -> bool:
    """Record ``grid`` under ``out``, or check that the folder is this grid's campaign.

    One folder holds one campaign. A folder with another grid's record is
    refused, naming the difference; with ``extend`` a grid that holds every
    point of the recorded one (more seeds, a longer list) replaces the record.
    Returns whether every row there is a point of ``grid`` by construction (the
    same grid or a subset, recorded under the same :func:`id_schema`).

    Raises
    ------
    InputError
        If ``out`` holds another kind of run, another grid (unless ``extend``
        and a superset), chunk files without a record, or an unreadable record.
    """
    from .. import __version__

    path = out / MANIFEST
    record = {"kind": grid.kind, "version": __version__, "grid": json.loads(grid.source),
              "points": len(grid), "id_schema": id_schema(grid.kind)}  # fmt: skip
    if path.exists():
        try:
            old = json.loads(path.read_text())
            kind, table = old.get("kind"), old.get("grid")
        except (OSError, ValueError, AttributeError) as exc:
            raise InputError("out", f"{path}: unreadable campaign record ({exc})") from exc
        if kind != grid.kind:
            raise InputError("out", f"{out} holds a {kind!r} campaign; this grid is {grid.kind!r}")
        same = bool(old.get("id_schema") == record["id_schema"])
        if table == json.loads(grid.source):
            return same
        diff = _difference(table, json.loads(grid.source))
        if extend:
            try:
                old_points = Grid.from_dict(table, max_points=None).points
            except Exception as exc:  # an old record this version cannot rebuild
                raise InputError("out", f"{path}: cannot read its grid ({exc})") from exc
            missing = sum(1 for p in old_points if p not in grid.points)
            if missing:
                raise InputError(
                    "out", f"--extend: this grid leaves out {missing} of the {len(old_points)} "
                    f"points {out} holds ({diff}): a superset only"
                )  # fmt: skip
            _atomic_text(path, json.dumps(record, indent=2, sort_keys=True) + "\n")
            return same
        raise InputError(
            "out", f"{out} holds another campaign ({diff}): one folder, one campaign (a new "
            "--out, or --extend for a grid that adds points to it)"
        )  # fmt: skip
    if parts(out):
        raise InputError("out", f"{out} holds chunk files but no {MANIFEST}: not a campaign")
    _atomic_text(path, json.dumps(record, indent=2, sort_keys=True) + "\n")
    return True


def _difference(old: Any, new: Any) -> str:
    """What differs between two grid tables, in a few words."""
    if not isinstance(old, dict):
        return "its record has no grid"
    out = []
    for key in sorted(set(old) | set(new)):
        if key == "grid":
            continue
        if old.get(key) != new.get(key):
            out.append(f"{key}: {old.get(key)!r} there, {new.get(key)!r} here")
    og, ng = old.get("grid", {}) or {}, new.get("grid", {}) or {}
    for key in sorted(set(og) | set(ng)):
        if og.get(key) != ng.get(key):
            out.append(f"grid.{key}: {og.get(key)!r} there, {ng.get(key)!r} here")
    return "; ".join(out[:3]) + ("; ..." if len(out) > 3 else "") if out else "another table"


def read_results(out: str | Path) -> Any:
    """The campaign's rows as a pandas DataFrame, every chunk proven first.

    Raises
    ------
    InputError
        If ``out`` has no rows, or a chunk that does not prove itself (named,
        with why: a rerun of the campaign moves it aside and recomputes it).
    """
    _pa()
    try:
        import pandas as pd
    except ImportError as exc:
        raise ExtraNotInstalled("campaign results as a DataFrame", "pandas", "campaign") from exc
    p = Path(out)
    chunks = parts(p)
    if not chunks:
        raise InputError("out", f"{out}: no campaign rows there")
    bad = [(c.name, why) for c in chunks if (why := validate(c)[1]) is not None]
    if bad:
        name, why = bad[0]
        more = f" (and {len(bad) - 1} more)" if len(bad) > 1 else ""
        raise InputError(
            "out", f"{out}: chunk {name} is not whole: {why}{more}; rerun the campaign to "
            "recompute it"
        )  # fmt: skip
    return pd.read_parquet(p)
