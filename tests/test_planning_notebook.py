"""The mazes-and-planning notebook runs end to end in fast mode (TOOLBOX_FAST=1)."""

from __future__ import annotations


def test_notebook_runs_in_fast_mode_and_checks_hold(run_notebook):
    run = run_notebook("06_mazes_and_planning.ipynb", timeout=300)
    assert run.images >= 1  # figures show inline
    assert run.text.count("not answered yet") >= 2  # the exercise checks ran
    assert run.videos == 1 or "no video here: " in run.text  # MuJoCo, unless GL is off
    text = run.text
    assert "BFS shortest paths: 12 12" in text
    assert "value iteration == gamma**(d-1): True" in text
    assert "shortest paths (BFS): [12, 8, 4]  greedy paths: [12, 8, 4]" in text
    assert "shared model == union of experiences: True" in text
    assert "collisions: 0  reached: [True]" in text
