"""Execute every notebook in place, so that the committed copies show their outputs.

Run from the repository root after changing a notebook or the code it shows:

    python notebooks/execute.py            # all of them
    python notebooks/execute.py 02         # those whose name starts with 02

The test suite executes the notebooks too (in memory) and checks that the committed
copies carry outputs and figures.
"""

from __future__ import annotations

import sys
from pathlib import Path

import nbclient
import nbformat

ROOT = Path(__file__).resolve().parent.parent


def execute(path: Path) -> nbformat.NotebookNode:
    """Run ``path`` with the repository root as working folder; return the executed notebook."""
    nb = nbformat.read(path, as_version=4)
    nbclient.NotebookClient(
        nb, timeout=300, kernel_name="python3", resources={"metadata": {"path": str(ROOT)}}
    ).execute()
    return nb


def main(prefixes: list[str]) -> None:
    """Execute the notebooks whose names start with one of ``prefixes`` (all without)."""
    for path in sorted((ROOT / "notebooks").glob("*.ipynb")):
        if prefixes and not any(path.name.startswith(p) for p in prefixes):
            continue
        nb = execute(path)
        for cell in nb.cells:  # stable files: no per-run metadata
            cell.metadata.pop("execution", None)
        nbformat.write(nb, path)
        print(f"{path.name}: {path.stat().st_size / 1024:.0f} kB")


if __name__ == "__main__":
    main(sys.argv[1:])
