"""The cart-pole table's learning curves, held against the table's own numbers.

The curves are drawn from the saved 100-run cells in ``reports/data/adp_cartpole/``; the
percentage learned by the last trial must be the cell's success rate, and the mean trial read off
the curve's steps must be the cell's mean trials, computed from the per-run trial counts.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from toolbox.experiments.adp_cartpole import (
    main,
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


def test_a_cell_compared_with_itself_gives_its_own_numbers_and_p_one():
    row = json.loads(CELLS[0].read_text())
    line = twin_comparison([row], [row]).splitlines()[2].split("|")
    rate, trials, diverged = (v.strip() for v in line[3].split("/"))
    assert float(rate) == pytest.approx(row["success_rate"], abs=0.5)
    assert float(trials.split("(")[0]) == pytest.approx(row["mean_trials"], abs=0.05)
    assert int(diverged) == row["diverged"]
    assert line[3] == line[4]
    assert float(line[5]) == float(line[6]) == 1.0


def test_the_mjcf_cells_are_found_under_the_table_keys():
    saved = {p.stem for p in Path("reports/data/adp_cartpole_mjcf").glob("*.json")}
    keys = {c.key() for c in table_cells(engine="casadi", plant="mjcf:cartpole")}
    assert saved and saved <= keys


def test_a_twin_comparison_needs_the_analytic_plant(capsys):
    with pytest.raises(SystemExit):
        main(["--saved-only", "--plant", "mjcf:cartpole", "--twin", "reports/data/adp_cartpole_mjcf"])
    assert "--twin" in capsys.readouterr().err
