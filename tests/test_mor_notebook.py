"""The model-reduction notebook runs end to end in fast mode (TOOLBOX_FAST=1)."""

from __future__ import annotations


def test_notebook_runs_and_reports_the_seed_comparison(run_notebook):
    run = run_notebook("01_model_reduction.ipynb")
    assert run.images >= 1  # figures show inline
    assert run.text.count("not answered yet") >= 2  # the exercise checks ran
    text = run.text
    dc = float(text.split("DC gain:")[1].split()[0])
    assert abs(dc - 1.0) < 1e-9  # G8(0) = 1, kept by the Pade numerator
    hcpe6 = float(text.split("order 6 step MSE (HC-PE-PA):")[1].split()[0])
    bt6 = float(text.split("order 6 step MSE (BT):")[1].split()[0])
    assert hcpe6 < bt6  # seed Fig. 12: HC-PE-PA beats balanced truncation
