"""The notebooks of examples/ run top to bottom (short settings: EXOPIN_EXAMPLES_SHORT=1).

Each is executed in a fresh Jupyter kernel (nbclient, ipykernel) in a temporary folder, so what a
notebook writes stays there; a cell that raises fails the test with the cell's error.
"""

from __future__ import annotations

import os
from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
NOTEBOOKS = sorted(EXAMPLES.glob("*.ipynb"))


def test_there_are_the_three_notebooks_the_docs_promise():
    names = [p.stem for p in NOTEBOOKS]
    assert any("tour" in n for n in names)
    assert any("own_exoskeleton" in n for n in names)
    assert any("certify" in n for n in names)


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_the_notebook_runs(path, tmp_path, monkeypatch):
    monkeypatch.setenv("EXOPIN_EXAMPLES_SHORT", "1")
    monkeypatch.setenv("MPLBACKEND", "Agg")
    book = nbformat.read(path, as_version=4)
    assert all(not cell.get("outputs") for cell in book.cells if cell.cell_type == "code"), (
        "commit the notebooks without outputs (CI runs them)"
    )
    client = NotebookClient(
        book, timeout=300, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}}
    )
    client.execute(env=dict(os.environ))
    errors = [
        out for cell in book.cells for out in cell.get("outputs", []) if out.output_type == "error"
    ]
    assert not errors
    assert sum(1 for c in book.cells if c.cell_type == "code" and c.outputs) >= 3  # it printed
