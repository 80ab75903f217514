"""The plants notebook runs end to end in fast mode (TOOLBOX_FAST=1)."""

from __future__ import annotations


def test_notebook_runs_in_fast_mode(run_notebook):
    run = run_notebook("02_plants_and_twins.ipynb", timeout=120)
    assert run.images >= 1  # figures show inline
    assert run.text.count("not answered yet") >= 2  # the exercise checks ran
    assert run.videos == 1 or "no video here: " in run.text  # MuJoCo, unless GL is off
    text = run.text
    ratio = float(text.split("ratio ")[1].split(",")[0])
    assert abs(ratio - 1) < 0.02  # the Riccati check, as in tests/test_plants_lqr.py
