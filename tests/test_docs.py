"""The notebooks run, and every README code block runs as written."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
NOTEBOOKS = sorted((ROOT / "notebooks").glob("*.ipynb"))


def test_there_are_seven_notebooks() -> None:
    assert [p.name for p in NOTEBOOKS] == [
        "01_reproduce_the_paper.ipynb",
        "02_closed_form_vs_qp.ipynb",
        "03_where_the_disturbance_goes.ipynb",
        "04_spatial_uvms.ipynb",
        "05_allocator_in_the_loop.ipynb",
        "06_campaigns.ipynb",
        "07_planned_self_motion.ipynb",
    ]


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebook_executes(path: Path) -> None:
    """Every notebook runs from a fresh kernel (in memory; the committed copy is not touched)."""
    nbformat = pytest.importorskip("nbformat")
    nbclient = pytest.importorskip("nbclient")
    pytest.importorskip("matplotlib")
    nb = nbformat.read(path, as_version=4)
    client = nbclient.NotebookClient(
        nb, timeout=120, kernel_name="python3", resources={"metadata": {"path": str(ROOT)}}
    )
    client.execute()  # raises CellExecutionError on the first failing cell
    assert _images(nb) >= (1 if _draws(nb) else 0)


def _draws(nb) -> bool:
    return any(
        "plt.show()" in c.source or "display(Image" in c.source
        for c in nb.cells
        if c.cell_type == "code"
    )


def _images(nb) -> int:
    return sum(
        "image/png" in o.get("data", {})
        for c in nb.cells
        if c.cell_type == "code"
        for o in c.outputs
    )


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_committed_notebooks_show_their_results(path: Path) -> None:
    """Committed executed: every code cell ran, no error, a figure wherever one is drawn."""
    nbformat = pytest.importorskip("nbformat")
    nb = nbformat.read(path, as_version=4)
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert all(c.execution_count is not None for c in code), "run notebooks/execute.py"
    assert not any(o.output_type == "error" for c in code for o in c.outputs)
    assert any(c.outputs for c in code)
    if _draws(nb):
        assert _images(nb) >= 1
    assert path.stat().st_size < 500_000  # figures at a modest resolution
    assert 'matplotlib.use("Agg")' not in "".join(c.source for c in code)


def test_user_docs_stand_alone() -> None:
    """README, notebooks, docs and docstrings cite nothing a user does not have."""
    import ast

    texts = {p: p.read_text() for p in [ROOT / "README.md", *NOTEBOOKS]}
    texts.update({p: p.read_text() for p in (ROOT / "docs").glob("*.md")})
    for py in (ROOT / "src" / "dualarm_alloc").rglob("*.py"):
        tree = ast.parse(py.read_text())
        for node in ast.walk(tree):
            if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
                texts[py] = texts.get(py, "") + (ast.get_docstring(node) or "")
    for path, text in texts.items():
        for bad in ("DESIGN", "shared/", "Issue 3", "issue 3"):
            assert bad not in text, f"{path.name} cites {bad!r}"
    assert (ROOT / "docs" / "design.md").exists()
    assert "docs/design.md" in texts[ROOT / "README.md"]


def test_readme_code_blocks_run(tmp_path, monkeypatch) -> None:
    text = (ROOT / "README.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert len(blocks) >= 2
    monkeypatch.chdir(tmp_path)
    namespace: dict[str, object] = {}
    for block in blocks:  # later blocks may use names from earlier ones, as a reader would
        exec(compile(block, "README.md", "exec"), namespace)


def test_readme_opens_with_the_two_commands() -> None:
    text = (ROOT / "README.md").read_text()
    first = re.search(r"```bash\n(.*?)```", text, flags=re.S)
    assert first is not None
    lines = [ln for ln in first.group(1).splitlines() if ln.strip()]
    assert "dualarm-alloc reproduce" in lines[0] and "pytest" in lines[1]
    ci = (ROOT / ".ci" / "run").read_text()
    assert "-m pytest" in ci and 'install --quiet -e ".[all]"' in ci


@pytest.mark.parametrize("module", ["model", "limits", "allocator", "allocators.backends"])
def test_docstring_examples(module: str) -> None:
    """The ``>>>`` examples in the public docstrings run and print what they say."""
    import doctest
    import importlib

    mod = importlib.import_module(f"dualarm_alloc.{module}")
    result = doctest.testmod(mod, optionflags=doctest.NORMALIZE_WHITESPACE)
    assert result.attempted > 0 and result.failed == 0
