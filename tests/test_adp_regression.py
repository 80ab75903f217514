"""The same-numbers check (toolbox.experiments.regression) on saved cells and on a real tiny cell.

References: a saved cell against itself (identical, every p-value 1), the closed form of the exact
Mann-Whitney p-value for two completely separated samples (``2 / C(n + m, n)``), the
hypergeometric sum that defines Fisher's two-sided p-value (computed here with ``math.comb``), and
a real cell trained twice from one seed (identical: same seed, same numbers).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from toolbox.adp.sweep import Cell, run_cell
from toolbox.experiments import regression

DATA = Path(__file__).resolve().parents[1] / "reports" / "data"
ADHDP_NONE = DATA / "adp_cartpole" / "cartpole_adhdp_none_s0_r100_4eda30da.json"


def saved_balance() -> dict:
    return json.loads(ADHDP_NONE.read_text())


def saved_tracking() -> dict:
    return json.loads((DATA / "vgl_paper7_rho0.001.json").read_text())["rows"][0]


def fisher_by_hand(a: int, n: int, b: int, m: int) -> float:
    """Two-sided Fisher p: the hypergeometric probabilities no larger than the observed one."""
    hits, total = a + b, n + m

    def prob(k: int) -> float:
        return math.comb(n, k) * math.comb(m, hits - k) / math.comb(total, hits)

    observed = prob(a)
    support = range(max(0, hits - m), min(n, hits) + 1)
    return sum(prob(k) for k in support if prob(k) <= observed * (1 + 1e-9))


def test_saved_cell_against_itself_is_identical() -> None:
    cell = saved_balance()
    out = regression.compare_balance(cell, cell)
    assert out["identical"] and out["same"] and out["verdict"] == "identical"
    assert out["runs_equal"] == cell["runs"]
    assert out["p_fisher"] == 1.0 and out["p_mannwhitney"] == pytest.approx(1.0)
    track = saved_tracking()
    out = regression.compare_tracking(track, track)
    assert out["verdict"] == "identical" and out["max_rel_diff"] == 0.0


def test_one_changed_run_is_not_identical_but_same() -> None:
    cell = saved_balance()
    changed = dict(cell, trials=list(cell["trials"]))
    first = cell["success"].index(True)
    changed["trials"][first] += 1
    out = regression.compare_balance(cell, changed)
    assert not out["identical"] and out["runs_equal"] == cell["runs"] - 1
    assert out["verdict"] == "same" and out["p_fisher"] == 1.0


def test_success_counts_against_the_hypergeometric_sum() -> None:
    cell = saved_balance()
    ok = np.array(cell["success"])
    worse = dict(cell, success=list(ok & (np.arange(ok.size) >= 30)))
    out = regression.compare_balance(cell, worse)
    a, b = int(ok.sum()), int(np.array(worse["success"]).sum())
    assert out["p_fisher"] == pytest.approx(fisher_by_hand(a, ok.size, b, ok.size), rel=1e-9)
    assert out["p_fisher"] < regression.LEVEL and out["verdict"] == "different"


def test_final_mse_shifted_past_the_saved_range_against_the_closed_form() -> None:
    track = saved_tracking()
    finals = np.array(track["mse_final_iter_per_run"])
    assert len(set(finals.tolist())) == finals.size  # distinct: the exact test applies
    shifted = dict(track, mse_final_iter_per_run=list(finals + 2 * np.ptp(finals) + 1e-3))
    out = regression.compare_tracking(track, shifted)
    n = finals.size
    assert out["p_mannwhitney"] == pytest.approx(2 / math.comb(2 * n, n), rel=1e-12)
    assert out["verdict"] == "different" and not out["same"]


def test_prefix_of_a_saved_cell_at_its_end_is_the_saved_cell() -> None:
    track = saved_tracking()
    prefix = regression.tracking_prefix(track, track["iterations"])
    assert regression.compare_tracking(track, prefix)["verdict"] == "identical"
    with pytest.raises(ValueError, match="iterations=7"):
        regression.tracking_prefix(track, 7)


def test_a_real_cell_regenerated_from_its_seed_is_identical() -> None:
    cell = Cell("adhdp", runs=6, seed=3, success_steps=40, max_trials=4)
    first, again = run_cell(cell), run_cell(cell)
    assert regression.compare_balance(first, again)["verdict"] == "identical"
    other = run_cell(Cell("adhdp", runs=6, seed=4, success_steps=40, max_trials=4))
    assert not regression.compare_balance(first, other)["identical"]


def test_bad_level_names_the_argument() -> None:
    cell = saved_balance()
    with pytest.raises(ValueError, match="level=2"):
        regression.compare_balance(cell, cell, level=2)
