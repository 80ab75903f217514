"""The value-gradient notebook runs end to end in fast mode (TOOLBOX_FAST=1)."""

from __future__ import annotations


def test_notebook_runs_in_fast_mode(run_notebook):
    run = run_notebook("05_value_gradient_robot.ipynb", timeout=120)
    assert run.images >= 1  # figures show inline
    assert run.text.count("not answered yet") >= 2  # the exercise checks ran
    assert run.videos == 1 or "no video here: " in run.text  # MuJoCo, unless GL is off
    text = run.text
    assert "diverged 0 of 2" in text
    lqr = float(text.split("LQR MSE ")[1].split(",")[0])
    assert 0.15 < lqr < 0.3  # the LQR reference of tests/test_vgl.py's task
    assert float(text.split("largest move of a membership centre: ")[1].split()[0]) > 0
    gap = float(text.split("between the two runners: ")[1].split()[0])
    assert gap < 1e-9  # the compiled program repeats the eager one's numbers
