"""The reduced-models notebook runs end to end in fast mode (TOOLBOX_FAST=1)."""

from __future__ import annotations


def test_notebook_runs_in_fast_mode_and_the_servo_holds(run_notebook):
    run = run_notebook("03_reduced_models_and_lqr.ipynb", timeout=180)
    assert run.images >= 1  # figures show inline
    assert run.text.count("not answered yet") >= 2  # the exercise checks ran
    assert run.videos == 1 or "no video here: " in run.text  # MuJoCo, unless GL is off
    text = run.text
    assert "stabilises the full linear loop: True" in text
    assert text.count("upright=True") == 8  # 5 of 6 LQR runs (a 10 m step falls) + 3 servo
    assert "s=10.0: upright=False" in text
