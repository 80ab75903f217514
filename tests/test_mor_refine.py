"""Pole refinement's safeguards (issue 13 item 3): monotone, stable with a margin, DC gain kept,
never worse than the best of BT and SPA on the clustering grid."""

from __future__ import annotations

import control
import numpy as np
import pytest

from toolbox import reduce_model
from toolbox.mor import numerators as nums
from toolbox.mor.hcpe import hcpe
from toolbox.mor.refine import MARGIN, refine_best, refine_poles
from toolbox.mor.timedomain import default_time_grid, step_mse


def _pade_delay() -> control.StateSpace:
    """0.5 e^{-s} / (s + 1) with the delay by its 2nd-order Pade approximant."""
    num, den = control.pade(1.0, 2)
    return control.ss(control.tf(num, den) * control.tf([0.5], [1.0, 1.0]))


def _rss(seed: int) -> control.StateSpace:
    np.random.seed(seed)
    return control.rss(30, 1, 1)


def _chain(n: int = 20, zeta: float = 0.01) -> control.StateSpace:
    """Unit masses and springs fixed at one end, modal damping ``zeta``; force and position
    at the free end."""
    K = 2 * np.eye(n) - np.eye(n, k=1) - np.eye(n, k=-1)
    K[-1, -1] = 1.0
    w2, V = np.linalg.eigh(K)
    damping = V @ np.diag(2 * zeta * np.sqrt(w2)) @ V.T
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-K, -damping]])
    B = np.zeros((2 * n, 1))
    B[-1] = 1.0
    C = np.zeros((1, 2 * n))
    C[0, n - 1] = 1.0
    return control.ss(A, B, C, 0)


CASES = [("pade-delay", _pade_delay, 1)] + \
    [(f"rss30-seed{s}", lambda s=s: _rss(s), 4) for s in range(5)] + [("chain20", _chain, 6)]


@pytest.mark.parametrize("name,build,order", CASES, ids=[c[0] for c in CASES])
def test_refine_is_never_worse_than_its_start_bt_or_spa(name, build, order):
    sys = build()
    red, info = reduce_model(sys, order, numerator="ls", refine=True, full_output=True)
    t = default_time_grid(sys.poles())  # the clustering grid (2001 points, 5 slowest tau)
    np.testing.assert_allclose(info.hierarchy.prep.t, t)
    mse = step_mse(sys, red, t)
    start = step_mse(sys, reduce_model(sys, order, numerator="ls"), t)
    bt = step_mse(sys, reduce_model(sys, order, method="bt"), t)
    spa = step_mse(sys, reduce_model(sys, order, method="spa"), t)
    assert mse <= min(start, bt, spa) * (1 + 1e-9)
    assert abs(mse - info.refine_mse[1]) <= 1e-6 * mse  # the reported MSE is the model's
    assert info.refine_start in ("hcpe", "bt", "spa")
    assert red.nstates == order
    assert np.all(np.real(red.poles()) < 0)


def test_pade_delay_refinement_keeps_dc_gain_and_a_pole_margin():
    """The failure of issue 13: ls + refine drifted to a pole at -0.002 with DC gain 53.7."""
    sys = _pade_delay()
    res = hcpe(sys, numerator="ls", min_order=1)
    out = refine_best(res, 1)
    slowest = float(np.min(-np.real(sys.poles())))
    for label in ("hcpe+refine", "bt+refine", "spa+refine"):
        assert label in out.candidates
    assert np.all(-np.real(out.model.poles()) >= MARGIN * slowest * (1 - 1e-9))
    if out.refined:
        assert out.dc_change <= 1e-9
    assert abs(float(np.squeeze(control.dcgain(out.model))) - 0.5) <= 0.02


def test_refined_poles_keep_dc_gain_exactly_and_never_raise_the_mse():
    """Every refinement from every start keeps G(0) = 0.5 (the constraint) and ends at or
    below its own start."""
    sys = _rss(1)
    res = hcpe(sys, numerator="ls", min_order=4)
    prep, target = res.prep, res._ev.target
    dc = prep.moments(1).reshape(-1) + target.d
    g0 = float(np.squeeze(control.dcgain(sys)))
    slowest = float(np.min(-prep.units.real))
    for units in (res.level(4).centres, np.array([-slowest * 1e-3 + 0j, -1 + 1j, -2.0 + 0j])):
        u, before, after = refine_poles(units, prep.t, target, dc=dc, slowest=slowest)
        assert after <= before
        assert np.all(-u.real >= MARGIN * slowest * (1 - 1e-9))
        from toolbox.mor.modal import PoleSet
        from toolbox.mor.refine import constrained_fit

        ps = PoleSet.from_units(u)
        theta, d = constrained_fit(ps.basis(prep.t), ps.taylor(1)[0], target, dc=dc)
        model = control.ss(*ps.realise(theta.reshape(-1, 1, 1), d))
        assert abs(float(np.squeeze(control.dcgain(model))) - g0) <= 1e-9 * max(1, abs(g0))


def test_unconstrained_refinement_of_one_pole_finds_the_exact_pole():
    t = np.linspace(0, 10, 201)
    y = (np.expm1(-2.0 * t) / -2.0)[:, None]
    u, m0, m1 = refine_poles(np.array([-1.0 + 0j]), t, nums.FitTarget(y=y, d=np.zeros(1)),
                             dc=np.array([0.5]), slowest=2.0)
    assert abs(u[0].real + 2.0) < 1e-6 and m1 < 1e-16 < m0


def test_improved_centre_reproduces_the_seeds_building_figure():
    """Seed Fig. 12 / Table: HC-PE-PA 1.758e-09 on the building model at order 6 (t = 0..20 s,
    2001 points), with the dissertation's improved modified cluster centre (the default)."""
    from toolbox.models import lti_benchmarks

    res = hcpe(lti_benchmarks.load("building"), t=np.linspace(0.0, 20.0, 2001), min_order=6)
    assert res.center == "improved"
    assert abs(res.mse[6] - 1.758e-9) / 1.758e-9 < 0.01
