"""The order of a reduced model is its number of states, for every method, SISO and MIMO, TF
and SS; the MIMO rank-one realisation held against exact models and the unconstrained fit."""

from __future__ import annotations

import warnings

import control
import numpy as np
import pytest
from toolbox.models import lti_benchmarks

from toolbox import reduce_model
from toolbox.mor import numerators as nums
from toolbox.mor.hcpe import hcpe
from toolbox.mor.modal import FitData, PoleSet, rank_one_fit
from toolbox.mor.timedomain import step_mse, step_response

CASES = [{"method": "hcpe"}, {"method": "hcpe", "numerator": "ls"},
         {"method": "hcpe", "numerator": "ls", "refine": True},
         {"method": "hcpe", "numerator": "ga", "popsize": 3, "maxiter": 4},
         {"method": "euclid"}, {"method": "bt"}, {"method": "spa"}, {"method": "hankel"},
         {"method": "irka"}]


def _stable_rss(n: int, p: int, m: int, seed: int) -> control.StateSpace:
    np.random.seed(seed)
    sys = control.rss(n, p, m)
    shift = max(0.0, sys.poles().real.max()) + 0.3
    return control.ss(sys.A - shift * np.eye(n), sys.B, sys.C, sys.D)


@pytest.fixture(scope="module")
def mimo():
    return _stable_rss(6, 2, 2, seed=5)


def _states(model) -> int:
    """States of a model; a transfer function's minimal realisation (python-control's
    ``ss(tf)`` of a MIMO transfer function is not always minimal, for BT and SPA too)."""
    if isinstance(model, control.TransferFunction):
        return control.minreal(control.ss(model), tol=1e-9, verbose=False).nstates
    return model.nstates


@pytest.mark.parametrize("kw", CASES, ids=lambda kw: "-".join(map(str, kw.values())))
def test_nstates_equals_order_mimo_ss_and_tf(mimo, kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        red = reduce_model(mimo, 3, **kw)
        assert isinstance(red, control.StateSpace) and red.nstates == 3
        red_tf = reduce_model(control.tf(mimo), 2, **kw)
        assert isinstance(red_tf, control.TransferFunction)
        assert _states(red_tf) == 2


@pytest.mark.parametrize("kw", CASES, ids=lambda kw: "-".join(map(str, kw.values())))
def test_nstates_equals_order_siso_tf_and_ss(kw):
    g8 = lti_benchmarks.load("g8")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert reduce_model(control.ss(g8), 3, **kw).nstates == 3
        assert control.ss(reduce_model(g8, 3, **kw)).nstates == 3


@pytest.mark.parametrize("p, m", [(1, 2), (2, 1), (3, 2)])
def test_nstates_equals_order_for_one_input_or_one_output(p, m):
    sys = _stable_rss(5, p, m, seed=2)
    for kw in ({}, {"numerator": "ls", "refine": True})[:2 if min(p, m) == 1 else 1]:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # Pade is poor on random systems (warned)
            red, info = reduce_model(sys, 3, full_output=True, **kw)
        assert red.nstates == 3
        # Step MSE reported = MSE of the returned model, computed another way.
        assert abs(step_mse(sys, red, info.hierarchy.prep.t) - info.step_mse) <= \
            1e-8 * info.step_mse


def test_single_output_realisation_is_exact():
    """One output, two inputs: the transposed realisation carries every channel's numerator
    exactly, so its step error equals the level's (per-channel numerator) error."""
    sys = _stable_rss(6, 1, 2, seed=4)
    res = hcpe(sys, numerator="ls")
    red = res.model(3)
    assert red.nstates == 3
    assert abs(step_mse(sys, red, res.prep.t) - res.mse[3]) <= 1e-8 * res.mse[3]


def test_rank_one_fit_recovers_an_exact_rank_one_model_from_a_perturbed_start():
    """A 2x2 model with poles -1, -3 (real) and -0.5 +/- 2j whose residues are rank one:
    alternating least squares from a perturbed start reproduces it to rounding."""
    rng = np.random.default_rng(0)
    ps = PoleSet.from_units(np.array([-3.0, -1.0, -0.5 + 2j]))
    A, _ = ps.blocks()
    B, C = rng.normal(size=(4, 2)), rng.normal(size=(2, 4))
    t = np.linspace(0, 15, 1501)
    y = step_response(A, B, C, np.zeros((2, 2)), t)
    Phi = ps.basis(t)
    theta, _ = nums.least_squares(Phi, nums.FitTarget(y.reshape(t.size, 4), np.zeros(4)))
    start = theta.reshape(4, 2, 2) + 0.05 * rng.normal(size=(4, 2, 2))
    (Ar, Br, Cr, Dr), mse = rank_one_fit(ps, [start], np.zeros((2, 2)), FitData(t, y))
    assert Ar.shape == (4, 4) and mse < 1e-20 * np.mean(y ** 2)
    np.testing.assert_allclose(step_response(Ar, Br, Cr, Dr, t), y, atol=1e-9)


def test_mimo_model_is_bounded_by_the_per_channel_fit_and_beats_its_svd_start(mimo):
    """The per-channel numerator over the same poles (r * min(p, m) states) is a lower bound;
    the rank-one SVD start is an upper bound (ALS never increases the MSE)."""
    res = hcpe(mimo, numerator="ls")
    lv = res.level(3)
    poles = PoleSet.from_units(lv.centres)
    fit = FitData(res.prep.t, res._ev.target.y.reshape(-1, 2, 2))
    _, mse = rank_one_fit(poles, [lv.theta.reshape(-1, 2, 2)], lv.d, fit)
    from toolbox.mor.modal import _rank_one_start

    B0, C0 = _rank_one_start(poles, lv.theta.reshape(-1, 2, 2))
    A, _ = poles.blocks()
    y0 = step_response(A, B0, C0, lv.d.reshape(2, 2), res.prep.t)
    start = float(np.mean((y0 - fit.y) ** 2))
    assert lv.mse <= mse * (1 + 1e-9) and mse <= start * (1 + 1e-12)
    red = res.model(3)
    assert abs(step_mse(mimo, red, res.prep.t) - mse) <= 1e-8 * mse


def test_mimo_refine_is_never_worse_than_its_start_bt_or_spa(mimo):
    red, info = reduce_model(mimo, 3, numerator="ls", refine=True, full_output=True)
    t = info.hierarchy.prep.t
    others = [reduce_model(mimo, 3, numerator="ls"), reduce_model(mimo, 3, method="bt"),
              reduce_model(mimo, 3, method="spa")]
    assert red.nstates == 3
    assert step_mse(mimo, red, t) <= min(step_mse(mimo, m, t) for m in others) * (1 + 1e-9)
