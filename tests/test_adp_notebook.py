"""``notebooks/04_adp_cartpole.ipynb`` runs end to end in fast mode.

Its own asserts check the LQR reference (closed-loop radius below 1, the pole kept within 12 deg);
here we check that both learners trained and were compared with LQR.
"""

from __future__ import annotations

import re


def test_adp_cartpole_notebook_runs(run_notebook):
    run = run_notebook("04_adp_cartpole.ipynb", timeout=600)
    assert run.images >= 1  # figures show inline
    assert run.text.count("not answered yet") >= 2  # the exercise checks ran
    assert run.videos == 1 or "no video here: " in run.text  # MuJoCo, unless GL is off
    text = run.text
    assert re.search(r"adhdp : success \d+% of 3 runs", text)
    assert re.search(r"nshdp : success \d+% of 3 runs", text)
    assert "LQR gain K" in text and "LQR: largest |theta|" in text
