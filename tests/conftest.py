"""Shared test helpers."""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

NOTEBOOKS = Path(__file__).resolve().parents[1] / "notebooks"


@pytest.fixture
def run_notebook(monkeypatch) -> Callable[[str, int], str]:
    """Execute ``notebooks/NAME`` in fast mode (TOOLBOX_FAST=1) and return its printed text."""

    def run(name: str, timeout: int = 300) -> str:
        monkeypatch.setenv("TOOLBOX_FAST", "1")
        monkeypatch.setenv("MPLBACKEND", "Agg")
        monkeypatch.setenv("MUJOCO_GL", os.environ.get("MUJOCO_GL", "disable"))
        nb = nbformat.read(NOTEBOOKS / name, as_version=4)
        NotebookClient(nb, timeout=timeout, kernel_name="python3",
                       resources={"metadata": {"path": str(NOTEBOOKS)}}).execute()
        return "".join(o.get("text", "") for c in nb.cells if c.cell_type == "code"
                       for o in c.get("outputs", []))

    return run


@pytest.fixture(scope="module")
def one_torch_thread():
    """Run a module's tests on one torch thread (tiny tensors: threads only add overhead)."""
    import torch

    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)
