"""The exercise solutions (``notebooks/solutions/``) run in Jupyter's inline backend, show a
figure, and pass the same check cells as the coursework notebooks they answer."""

from __future__ import annotations

from pathlib import Path

import nbformat
import pytest

NOTEBOOKS = Path(__file__).resolve().parents[1] / "notebooks"
SOLUTIONS = sorted(p.name for p in (NOTEBOOKS / "solutions").glob("*.ipynb"))
COURSEWORK = sorted(p.name for p in NOTEBOOKS.glob("[0-9][0-9]_*.ipynb"))


def _checks(nb: nbformat.NotebookNode) -> list[str]:
    return [c.source for c in nb.cells
            if any(t.startswith("check-") for t in c.get("metadata", {}).get("tags", []))]


def test_every_notebook_has_a_solution_with_its_own_checks():
    assert SOLUTIONS == COURSEWORK
    for name in COURSEWORK:
        nb = nbformat.read(NOTEBOOKS / name, as_version=4)
        checks = _checks(nb)
        assert 2 <= len(checks) <= 4, name
        assert "## Learning goals" in nb.cells[0].source and "$" in nb.cells[0].source, name
        assert "**Run time**" in nb.cells[0].source, name
        assert checks == _checks(nbformat.read(NOTEBOOKS / "solutions" / name, as_version=4))


@pytest.mark.parametrize("name", SOLUTIONS)
def test_solution_passes_its_checks(run_notebook, name):
    run = run_notebook(f"solutions/{name}", timeout=300)
    assert run.images >= 1  # figures show inline
    n = len(_checks(run.notebook))
    assert [f"Exercise {k}: checks passed" in run.text for k in range(1, n + 1)] == [True] * n
    assert "not answered yet" not in run.text
