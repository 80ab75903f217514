"""``toolbox.experiments.mor_report``: the sentences of ``reports/mor.md`` against the rows of a
real comparison (G8, orders 2 and 3, no GA), recomputed here from the rows themselves."""

from __future__ import annotations

import re

import numpy as np
import pytest
from toolbox.models import lti_benchmarks

from toolbox.experiments.mor_report import BASELINES, _cells, best_baseline, claim_lines
from toolbox.mor.compare import as_dicts, compare


@pytest.fixture(scope="module")
def g8_cells():
    methods = ["hcpe-ls", "hcpe-ls-refine", "hcpe-ls-refine+d", *BASELINES]
    rows = compare(lti_benchmarks.load("g8"), [2, 3], methods=methods,
                   t=np.linspace(0.0, 20.0, 1001))
    return _cells(as_dicts(rows))


def test_best_baseline_is_the_lowest_classical_mse(g8_cells):
    for order in (2, 3):
        name, value = best_baseline(g8_cells, order)
        assert value == min(g8_cells[(m, order)] for m in BASELINES)
        assert g8_cells[(name, order)] == value and name in BASELINES


def test_the_claim_counts_the_orders_and_states_the_ratios(g8_cells):
    verdict, ratios = claim_lines(g8_cells, [2, 3], "hcpe-ls-refine+d")
    held = sum(g8_cells[("hcpe-ls-refine+d", o)] <= best_baseline(g8_cells, o)[1] for o in (2, 3))
    assert f"at {held} of 2 orders" in verdict
    shown = [float(x) for x in re.findall(r"(\d+\.\d+) \(order", ratios)]
    want = [best_baseline(g8_cells, o)[1] / g8_cells[("hcpe-ls-refine+d", o)] for o in (2, 3)]
    assert shown == pytest.approx(want, abs=0.006)
