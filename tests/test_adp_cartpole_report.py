"""The cart-pole table's learning curves, held against the table's own numbers.

The curves are drawn from the saved 100-run cells in ``reports/data/adp_cartpole/``; the
percentage learned by the last trial must be the cell's success rate, and the mean trial read off
the curve's steps must be the cell's mean trials, computed from the per-run trial counts. A small
real run checks the report's success rate against the one its trial lengths give, and the twin
comparison of two different cells is checked against Fisher's test summed by hand.
"""

from __future__ import annotations

import json
from math import comb
from pathlib import Path

import numpy as np
import pytest

from toolbox.adp import make_agent, runner, tasks
from toolbox.experiments.adp_cartpole import (
    main,
    markdown_table,
    plot_success_curves,
    pooled_table,
    success_curve,
    table_cells,
    twin_comparison,
)

CELLS = sorted(Path("reports/data/adp_cartpole").glob("cartpole_*.json"))


@pytest.mark.parametrize("path", CELLS[:4], ids=lambda p: p.stem[:40])
def test_success_curve_ends_at_the_success_rate_and_its_steps_give_the_mean_trials(path):
    row = json.loads(path.read_text())
    curve = success_curve(row)
    assert np.all(np.diff(curve) >= 0)
    assert curve[-1] == pytest.approx(row["success_rate"])
    steps = np.diff(np.concatenate([[0.0], curve]))  # percent of the runs learning at trial k
    mean = (np.arange(1, curve.size + 1) * steps).sum() / curve[-1]
    assert mean == pytest.approx(row["mean_trials"], rel=1e-9)


def test_the_figure_is_drawn_from_the_saved_cells(tmp_path):
    assert CELLS, "no saved cells in reports/data/adp_cartpole"
    rows = [json.loads(p.read_text()) for p in CELLS]
    assert plot_success_curves(rows, tmp_path / "c.png").stat().st_size > 10_000


def test_the_pooled_table_of_one_seed_is_the_cell_itself():
    row = json.loads(CELLS[0].read_text())
    line = pooled_table([row]).splitlines()[2].split("|")
    assert float(line[5]) == pytest.approx(row["success_rate"], abs=0.5)
    mean, ci = line[6].split("[")
    low, high = (float(v) for v in ci.rstrip(" ]").split(","))
    assert float(mean) == pytest.approx(row["mean_trials"], abs=0.05)
    assert low < row["mean_trials"] < high
    assert int(line[8]) == row["diverged"]


def test_pooling_two_seeds_counts_every_run():
    a, b = (json.loads(p.read_text()) for p in CELLS[:2])
    b = b | {"algo": a["algo"], "noise": a["noise"], "cell": a["cell"] | {"seed": 1}}
    line = pooled_table([a, b]).splitlines()[2].split("|")
    assert int(line[4]) == len(a["trials"]) + len(b["trials"])
    won = [t for r in (a, b) for t, ok in zip(r["trials"], r["success"]) if ok]
    assert float(line[6].split("[")[0]) == pytest.approx(np.mean(won), abs=0.05)


def test_seeds_that_are_not_integers_are_refused(capsys):
    with pytest.raises(SystemExit):
        main(["--saved-only", "--seeds", "0,x"])
    assert "--seeds" in capsys.readouterr().err


def _fisher_two_sided(a: int, n_a: int, b: int, n_b: int) -> float:
    """Fisher's exact two-sided p-value summed from the hypergeometric law by hand."""
    won, n = a + b, n_a + n_b

    def prob(k: int) -> float:
        return comb(n_a, k) * comb(n_b, won - k) / comb(n, won)

    p_seen = prob(a)
    ks = range(max(0, won - n_b), min(won, n_a) + 1)
    return min(1.0, sum(prob(k) for k in ks if prob(k) <= p_seen * (1 + 1e-7)))


def test_two_different_cells_compared_give_their_own_rates_and_fisher_p():
    analytic = json.loads(next(Path("reports/data/adp_cartpole").glob(
        "cartpole_adhdp_none_s0_r100_*.json")).read_text())
    mjcf = json.loads(next(Path("reports/data/adp_cartpole_mjcf").glob(
        "mjcf:cartpole_adhdp_none_*.json")).read_text())
    line = twin_comparison([analytic], [mjcf]).splitlines()[2].split("|")
    won = [sum(r["success"]) for r in (analytic, mjcf)]
    for col, row, w in zip((3, 4), (analytic, mjcf), won):
        assert float(line[col].split("/")[0]) == pytest.approx(100 * w / len(row["success"]),
                                                               abs=0.5)
    assert won[0] != won[1]  # two different cells, not one compared with itself
    p = _fisher_two_sided(won[0], len(analytic["success"]), won[1], len(mjcf["success"]))
    assert float(line[5]) == pytest.approx(p, abs=0.005)
    assert p < 1.0


def test_a_real_run_gives_the_success_rate_its_trial_lengths_give():
    """A small real training (6 runs, trials of 100 steps, at most 3 trials): the success rate
    re-derived from the lengths of the trials the runs played must be what the saved-cell row
    (``run_cell``'s form) and the report's tables show."""
    runs, success_steps, max_trials = 6, 100, 3
    task = tasks.make("cartpole")
    agent = make_agent("adhdp", task, runs=runs, seed=0)
    res = runner.train(agent, task, runs=runs, seed=0, success_steps=success_steps,
                       max_trials=max_trials, progress_bar=False)
    row = {"cell": {"seed": 0}, "algo": "adhdp", "noise": "none", **res.summary()}
    won = [any(n >= success_steps for n in steps[:max_trials]) for steps in res.trial_steps]
    rate = 100 * sum(won) / runs
    assert 0 < sum(won) < runs  # the check is only meaningful with both outcomes
    first = [next(k + 1 for k, n in enumerate(steps) if n >= success_steps)
             for steps, ok in zip(res.trial_steps, won) if ok]
    assert row["success_rate"] == pytest.approx(rate)
    assert success_curve(row, max_trials)[-1] == pytest.approx(rate)
    assert float(markdown_table([row]).splitlines()[2].split("|")[3]) == round(rate)
    pooled = pooled_table([row]).splitlines()[2].split("|")
    assert float(pooled[5]) == round(rate)
    assert float(pooled[6].split("[")[0]) == pytest.approx(np.mean(first), abs=0.05)


def test_the_mjcf_cells_are_found_under_the_table_keys():
    saved = {p.stem for p in Path("reports/data/adp_cartpole_mjcf").glob("*.json")}
    keys = {c.key() for c in table_cells(engine="casadi", plant="mjcf:cartpole")}
    assert saved and saved <= keys


def test_a_twin_comparison_needs_the_analytic_plant(capsys):
    with pytest.raises(SystemExit):
        main(["--saved-only", "--plant", "mjcf:cartpole", "--twin", "reports/data/adp_cartpole_mjcf"])
    assert "--twin" in capsys.readouterr().err
