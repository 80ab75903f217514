"""The fast HC-PE search (issue 13 item 4) against the exhaustive one, and its Pade shortcut
against the closed-form residues (no timing here: benchmarks/mor_scale.py times it)."""

from __future__ import annotations

import numpy as np
import pytest
from toolbox.models import mor_suite

from toolbox.mor import numerators as nums
from toolbox.mor.centres import cluster_centre
from toolbox.mor.hcpe import _PadeLevel, hcpe


@pytest.fixture(scope="module")
def chain():
    return mor_suite.mass_spring_chain(12)  # 24 states, 12 lightly damped pairs


@pytest.mark.parametrize("numerator", ["pade", "ls"])
def test_lazy_search_matches_the_exhaustive_search(chain, numerator):
    full = hcpe(chain, numerator=numerator, min_order=4)
    lazy = hcpe(chain, numerator=numerator, min_order=4, max_units=4)
    assert full.prestage is None
    assert lazy.prestage == {"neighbours": 4, "exhaustive_below": 4}
    assert sum(lv.candidates for lv in lazy.levels) < sum(lv.candidates for lv in full.levels)
    for order in (4, 6, 8):
        assert lazy.mse[order] <= 2 * full.mse[order]


def test_cached_pade_residues_equal_the_closed_form(chain):
    res = hcpe(chain, min_order=8)
    lam, R = res._ev.modal
    for lv in (res.levels[0], res.level(8)):
        cache = _PadeLevel(lv.centres, lam, R)
        n = lv.centres.size
        for i in range(n):
            for j in range(i + 1, n):
                c = cluster_centre(res.units[list(lv.clusters[i] + lv.clusters[j])],
                                   res.center)
                units = np.append(np.delete(lv.centres, [i, j]), c)
                np.testing.assert_allclose(cache.residues(i, j, c),
                                           nums.pade_residues(units, lam, R),
                                           rtol=1e-9, atol=1e-12 * np.abs(R).max())
