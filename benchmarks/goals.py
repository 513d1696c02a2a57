"""What the focused goal runs share (``benchmarks.media``, ``.plan``, ``.coldstart``).

Each measures an issue's goals in one run and writes ``NAME.json`` (the numbers) and
``NAME.md`` (the Goals table) into ``--out``; :func:`write_goals` is that last step.
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

__all__ = ["parser", "write_goals"]


def parser(name: str, doc: str | None) -> argparse.ArgumentParser:
    """``python -m benchmarks.NAME``'s parser, with ``--out`` (default benchmarks/results)."""
    p = argparse.ArgumentParser(prog=f"python -m benchmarks.{name}", description=doc)
    p.add_argument("--out", default="benchmarks/results", help="output folder")
    return p


def write_goals(out: str | Path, name: str, data: dict[str, Any],
                report: Callable[[dict[str, Any]], str]) -> int:  # fmt: skip
    """Write ``NAME.json`` and ``NAME.md`` into ``out`` and print the table; returns 0."""
    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    (folder / f"{name}.json").write_text(json.dumps(data, indent=1, default=float))
    text = report(data)
    (folder / f"{name}.md").write_text(text)
    print(text)
    return 0
