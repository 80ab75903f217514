"""reduce_model and the HC-PE hierarchy, held against closed forms, published values and
the same quantity computed another way."""

from __future__ import annotations

import warnings

import control
import numpy as np
import pytest
import scipy.cluster.hierarchy as sch
from toolbox.models import lti_benchmarks

from toolbox import reduce_model
from toolbox.mor import metrics
from toolbox.mor import numerators as nums
from toolbox.mor.hcpe import hcpe
from toolbox.mor.modal import PoleSet
from toolbox.mor.timedomain import step_mse

T_BUILDING = np.linspace(0.0, 20.0, 2001)  # the seed's grid (docs/mor.md section 9)
T_LIT = np.linspace(0.0, 20.0, 4001)


@pytest.fixture(scope="module")
def building():
    return lti_benchmarks.load("building")


@pytest.fixture(scope="module")
def g8():
    return lti_benchmarks.load("g8")


@pytest.fixture(scope="module")
def building_pade(building):
    return hcpe(building, t=T_BUILDING)


@pytest.fixture(scope="module")
def building_ls(building):
    return hcpe(building, numerator="ls", t=T_BUILDING)


def _moments(ss: control.StateSpace, count: int) -> np.ndarray:
    """Time moments -C A^-(k+1) B, computed directly from the realisation."""
    out, x = [], ss.B
    for _ in range(count):
        x = np.linalg.solve(ss.A, x)
        out.append(float((-ss.C @ x)[0, 0]))
    return np.array(out)


def test_pade_g8_order2_keeps_dc_gain(g8):
    g2 = reduce_model(g8, 2)
    assert isinstance(g2, control.TransferFunction)
    assert abs(float(control.dcgain(g2)) - 1.0) < 1e-10  # G8(0) = 40320/40320


@pytest.mark.parametrize("order", [2, 3, 5])
def test_pade_matches_the_first_r_time_moments(g8, order):
    """Closed-form residues reproduce the moment conditions computed from the matrices."""
    gr = reduce_model(control.ss(g8), order)
    m_full = _moments(control.ss(g8), order)
    m_red = _moments(gr, order)
    np.testing.assert_allclose(m_red, m_full, rtol=1e-8)


def test_pade_residue_formula_agrees_with_the_moment_equations(g8):
    """Two independent routes to the same numerator: closed-form residues vs the Taylor
    (Vandermonde) equations, on a well-conditioned case."""
    res = hcpe(g8, t=T_LIT)
    lv = res.level(3)
    poles = PoleSet.from_units(lv.centres)
    ev = res._ev
    _, T = ev.basis(poles)
    theta_taylor = nums.pade(T, ev.moments)
    theta_closed = ev.pade_theta(np.array([p for p, _ in poles.groups]), lambda: T)
    np.testing.assert_allclose(theta_closed, theta_taylor, rtol=1e-7)


def test_ls_numerator_never_above_pade_for_the_same_poles(building_pade):
    """The LS numerator is the global minimiser of the same MSE."""
    ev = building_pade._ev
    for lv in building_pade.levels[1:]:
        poles = PoleSet.from_units(lv.centres)
        Phi, _ = ev.basis(poles)
        theta, d = nums.least_squares(Phi, ev.target)
        assert ev.target.mse(Phi, theta, d) <= lv.mse * (1 + 1e-9), lv.order


def test_building_order6_pade_beats_balanced_truncation(building, building_pade):
    """Seed Fig. 12: HC-PE-PA 1.758e-9 vs BT 2.827e-8 (BT measured here in the same run)."""
    bt = reduce_model(building, 6, method="bt")
    mse_bt = step_mse(building, bt, T_BUILDING)
    assert abs(mse_bt - 2.95e-8) / 2.95e-8 < 0.02  # docs/mor.md section 9: BT 2.95e-08 here
    assert building_pade.mse[6] < mse_bt
    modified = hcpe(building, t=T_BUILDING, center="modified")
    assert modified.mse[6] < mse_bt


def test_euclidean_hierarchy_is_worse_than_hcpe(building, building_pade):
    """Seed Fig. 4: the distance-based hierarchy has large errors."""
    euclid = hcpe(building, method="euclid", t=T_BUILDING, min_order=6)
    assert euclid.mse[6] > 10 * building_pade.mse[6]


def test_hcpe_models_of_stable_systems_are_stable(building_pade, building_ls):
    for res in (building_pade, building_ls):
        for lv in res.levels:
            assert np.all(lv.poles().real < 0)


def test_random_stable_systems_reduce_to_stable_models():
    np.random.seed(3)
    for _ in range(3):
        sys = control.rss(10, 1, 1)
        if np.any(sys.poles().real >= -1e-6):
            continue
        red = reduce_model(sys, 4, numerator="ls")
        assert metrics.is_stable(red)


@pytest.mark.parametrize("order", [2, 6, 10])
def test_ls_refine_with_feedthrough_beats_every_baseline(building, building_ls, order):
    """Issue claim 2, at three orders (`toolbox demo` sweeps all of 2..12: reports/demo.md)."""
    model, info = reduce_model(building, order, numerator="ls", refine=True, feedthrough=True,
                               t=T_BUILDING, full_output=True)
    before, after = info.refine_mse
    assert after <= before
    mse = step_mse(building, model, T_BUILDING)
    assert abs(mse - after) <= 1e-6 * after  # the reported MSE is the model's MSE
    assert metrics.is_stable(model)
    best = min(step_mse(building, reduce_model(building, order, method=m), T_BUILDING)
               for m in ("bt", "spa", "hankel", "irka"))
    assert mse <= best


def test_refinement_never_makes_a_model_worse(g8):
    model, info = reduce_model(g8, 3, numerator="ls", refine=True, t=T_LIT, full_output=True)
    plain = reduce_model(g8, 3, numerator="ls", t=T_LIT)
    assert step_mse(g8, model, T_LIT) <= step_mse(g8, plain, T_LIT) * (1 + 1e-9)
    assert info.refine_mse[1] <= info.refine_mse[0]


def test_ga_is_reproducible_and_not_better_than_ls(building_pade):
    _, a = building_pade.ga(4, seed=7, maxiter=40)
    _, b = building_pade.ga(4, seed=7, maxiter=40)
    assert a.mse == b.mse and np.array_equal(a.theta, b.theta)
    lv = building_pade.level(4)
    Phi, _ = building_pade._ev.basis(PoleSet.from_units(lv.centres))
    theta, d = nums.least_squares(Phi, building_pade._ev.target)
    assert building_pade._ev.target.mse(Phi, theta, d) <= a.mse * (1 + 1e-9)
    assert a.mse <= lv.mse  # semi-random mode starts from the Pade solution


def test_linkage_is_scipy_compatible(building_pade):
    Z = building_pade.linkage
    assert sch.is_valid_linkage(Z)
    assert Z.shape == (building_pade.units.size - 1, 4)
    assert np.all(np.diff(Z[:, 2]) >= 0)
    assert Z[-1, 3] == building_pade.units.size


def test_every_order_is_reachable_and_exact(building_pade):
    for order in range(1, 13):
        assert building_pade.model(order).nstates == order


def test_types_and_labels_are_kept(g8):
    ss_in = control.ss(g8, inputs="force", outputs="speed")
    out = reduce_model(ss_in, 3, numerator="ls")
    assert isinstance(out, control.StateSpace)
    assert out.input_labels == ["force"] and out.output_labels == ["speed"]
    tf_out = reduce_model(control.tf(ss_in), 3, method="spa")
    assert isinstance(tf_out, control.TransferFunction)
    assert tf_out.output_labels == ["speed"]


def test_mimo_order_is_the_number_of_states_and_mse_the_channel_average():
    np.random.seed(11)
    sys = control.rss(10, 2, 2)
    sys = control.ss(sys.A - (max(0, sys.poles().real.max()) + 0.5) * np.eye(10), sys.B,
                     sys.C, sys.D)
    red, info = reduce_model(sys, 4, numerator="ls", full_output=True)
    assert red.nstates == 4  # one state per reduced pole (rank-one residues)
    lv = info.hierarchy.level(4)
    np.testing.assert_allclose(np.sort_complex(red.poles()), np.sort_complex(lv.poles()),
                               rtol=1e-9)
    per_channel = [step_mse(sys[i, j], red[i, j], info.hierarchy.prep.t)
                   for i in range(2) for j in range(2)]
    assert abs(np.mean(per_channel) - info.step_mse) <= 1e-8 * info.step_mse
    # A numerator per channel over the same poles is the unconstrained least-squares optimum.
    assert lv.mse <= info.step_mse * (1 + 1e-9)


def test_unstable_plant_is_stabilised_on_request():
    plant = control.ss(control.tf([1, 2], [1, 1, -6, 0.5]))  # poles include a positive one
    red, info = reduce_model(plant, 2, stabilize="lqr", full_output=True)
    K = info.stabilizing_gain
    closed = np.linalg.eigvals(plant.A - plant.B @ K)
    assert np.all(closed.real < 0)
    assert metrics.is_stable(red)


def test_poles_on_the_imaginary_axis_are_kept():
    plant = control.ss(control.tf([1, 5], [1, 10, 31, 30, 0]))  # integrator and 3 poles
    red = reduce_model(plant, 2, numerator="ls")
    poles = red.poles()
    assert np.min(np.abs(poles)) < 1e-9
    assert np.all(poles.real <= 1e-9)


def test_discrete_systems_are_reduced_in_discrete_time_or_refused(g8):
    gd = control.sample_system(control.ss(g8), 0.1)
    bt = reduce_model(gd, 3, method="bt")
    assert bt.dt == 0.1
    np.testing.assert_allclose(control.dcgain(bt), control.dcgain(gd), rtol=0.05)
    with pytest.raises(ValueError, match="discrete-time"):
        reduce_model(gd, 3)
    with pytest.raises(ValueError, match="discrete-time"):
        reduce_model(gd, 3, method="irka")


@pytest.mark.parametrize("order, exc, text", [
    (0, ValueError, "1 <= order < 8"), (8, ValueError, "1 <= order < 8"),
    (2.5, TypeError, "order must be an integer"), ("3", TypeError, "order must be an integer"),
    (True, TypeError, "order must be an integer")])
def test_bad_orders(g8, order, exc, text):
    with pytest.raises(exc, match=text):
        reduce_model(g8, order)


def test_bad_arguments(g8):
    with pytest.raises(ValueError, match="method must be one of"):
        reduce_model(g8, 2, method="pod")
    with pytest.raises(ValueError, match="numerator must be one of"):
        reduce_model(g8, 2, numerator="prony")
    with pytest.raises(TypeError, match="not accepted by method='bt'"):
        reduce_model(g8, 2, method="bt", center="idm")
    with pytest.raises(ValueError, match="refine=True needs numerator='ls'"):
        reduce_model(g8, 2, refine=True)
    with pytest.raises(ValueError, match="improper"):
        reduce_model(control.tf([1, 0, 0], [1, 1]), 1)
    with pytest.raises(ValueError, match="NaN or Inf"):
        reduce_model(control.tf([1, np.nan], [1, 2, 3]), 1)
    with pytest.raises(TypeError, match="control.TransferFunction or control.StateSpace"):
        reduce_model(np.eye(3), 1)
    with pytest.raises(ValueError, match="numerator='ls' applies|applies to the clustering"):
        reduce_model(g8, 2, method="bt", numerator="ls")
    with pytest.raises(ValueError, match="uniformly spaced"):
        reduce_model(g8, 2, t=np.array([0.0, 1.0, 3.0]))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        reduce_model(g8, 2)  # a clean call raises no warning
