"""Shared test helpers."""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

NOTEBOOKS = Path(__file__).resolve().parents[1] / "notebooks"


@dataclass
class NotebookRun:
    """An executed notebook: its printed text, how many images and HTML5 videos it displayed."""

    text: str
    images: int
    videos: int
    notebook: nbformat.NotebookNode


@pytest.fixture
def run_notebook(monkeypatch) -> Callable[[str, int], NotebookRun]:
    """Execute ``notebooks/NAME`` in fast mode (TOOLBOX_FAST=1) as a student's Jupyter does.

    The kernel gets no ``MPLBACKEND`` (``make test`` sets Agg), so it draws with its own inline
    backend and figures show as ``image/png`` outputs.
    """

    def run(name: str, timeout: int = 300) -> NotebookRun:
        monkeypatch.setenv("TOOLBOX_FAST", "1")
        monkeypatch.delenv("MPLBACKEND", raising=False)
        monkeypatch.setenv("MUJOCO_GL", os.environ.get("MUJOCO_GL", "disable"))
        path = NOTEBOOKS / name
        nb = nbformat.read(path, as_version=4)
        NotebookClient(nb, timeout=timeout, kernel_name="python3",
                       resources={"metadata": {"path": str(path.parent)}}).execute()
        outputs = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])]
        text = "".join(o.get("text", "") for o in outputs)
        assert "TqdmWarning" not in text and "Warning:" not in text, text[:2000]
        images = sum("image/png" in o.get("data", {}) for o in outputs)
        videos = sum("<video" in o.get("data", {}).get("text/html", "") for o in outputs)
        return NotebookRun(text, images, videos, nb)

    return run


@pytest.fixture(scope="module")
def one_torch_thread():
    """Run a module's tests on one torch thread (tiny tensors: threads only add overhead)."""
    import torch

    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)
