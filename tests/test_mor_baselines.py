"""Tests for toolbox.mor.baselines: each against a bound, a closed form or an independent computation."""

from __future__ import annotations

import importlib.resources
import warnings

import control
import numpy as np
import pytest
import scipy.linalg as sla

from toolbox.mor.baselines import balanced_truncation, hankel_norm, irka, singular_perturbation
from toolbox.mor.metrics import h2_error, hankel_singular_values, hinf_error

METHODS = [balanced_truncation, singular_perturbation, hankel_norm, irka]
DISCRETE_METHODS = [balanced_truncation, singular_perturbation, hankel_norm]

# G8 = (18s^7 + ... + 40320) / ((s+1)...(s+8)), DC gain 1 (models/data/literature_systems.json).
G8 = control.tf([18, 514, 5982, 36380, 122664, 222088, 185760, 40320],
                [1, 36, 546, 4536, 22449, 67284, 118124, 109584, 40320])


@pytest.fixture(scope="module")
def build():
    with importlib.resources.as_file(
        importlib.resources.files("toolbox.models") / "data" / "build.npz"
    ) as path:
        data = np.load(path)
        return control.ss(data["A"], data["B"], data["C"], data["D"],
                          inputs=["u_floor1"], outputs=["v_floor1"])


@pytest.fixture(scope="module")
def build_hsv(build):
    return hankel_singular_values(build)


@pytest.fixture(scope="module")
def g8():
    return control.ss(G8)


def _eval(sys: control.StateSpace, s: complex, derivative: bool = False) -> np.ndarray:
    """G(s) or G'(s) = -C (sI - A)^-2 B from the realisation."""
    resolvent_b = np.linalg.solve(s * np.eye(sys.nstates) - sys.A, sys.B)
    if derivative:
        return -sys.C @ np.linalg.solve(s * np.eye(sys.nstates) - sys.A, resolvent_b)
    return sys.C @ resolvent_b + sys.D


def _quiet_irka(sys, order, **kw):
    """IRKA that must converge to a stable model: any warning fails the test."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        return irka(sys, order, **kw)


# Balanced truncation ------------------------------------------------------------------------


def test_bt_build_order6_within_bounds(build, build_hsv):
    gr = balanced_truncation(build, 6)
    err = hinf_error(build, gr)
    assert build_hsv[6] <= err <= 2 * build_hsv[6:].sum()
    # docs/mor.md section 9: sigma_7 = 6.45e-4, BT order-6 H-inf error about 1.21e-3.
    assert build_hsv[6] == pytest.approx(6.45e-4, rel=1e-3)
    assert err == pytest.approx(1.21e-3, rel=5e-3)
    # A truncated balanced continuous model keeps sigma_1..sigma_r.
    np.testing.assert_allclose(hankel_singular_values(gr), build_hsv[:6], rtol=1e-8)


def test_labels_dt_and_feedthrough_kept(build):
    for method in METHODS:
        gr = method(build, 4) if method is not irka else _quiet_irka(build, 4)
        assert gr.nstates == 4
        assert gr.input_labels == ["u_floor1"] and gr.output_labels == ["v_floor1"]
        assert gr.dt == build.dt
        if method in (balanced_truncation, irka):
            np.testing.assert_array_equal(gr.D, build.D)


def _bt_reference_discrete(sys: control.StateSpace, order: int) -> control.StateSpace:
    """Independent square-root BT from scipy's discrete Lyapunov solver and Cholesky."""
    lc = np.linalg.cholesky(sla.solve_discrete_lyapunov(sys.A, sys.B @ sys.B.T))
    lo = np.linalg.cholesky(sla.solve_discrete_lyapunov(sys.A.T, sys.C.T @ sys.C))
    u, s, vt = np.linalg.svd(lo.T @ lc)
    t = lc @ vt[:order].T / np.sqrt(s[:order])
    ti = (u[:, :order] / np.sqrt(s[:order])).T @ lo.T
    return control.ss(ti @ sys.A @ t, ti @ sys.B, sys.C @ t, sys.D, sys.dt)


@pytest.fixture(scope="module")
def discrete_g8(g8):
    return control.c2d(g8, 0.2)


def test_bt_discrete_stays_discrete_and_matches_discrete_gramians(discrete_g8):
    gd = discrete_g8
    gr = balanced_truncation(gd, 3)
    assert gr.dt == 0.2 and gr.isdtime(strict=True)
    # HSVs from the discrete Gramians (scipy), against the square-root ones.
    wc = sla.solve_discrete_lyapunov(gd.A, gd.B @ gd.B.T)
    wo = sla.solve_discrete_lyapunov(gd.A.T, gd.C.T @ gd.C)
    hsv_ref = np.sqrt(np.sort(np.linalg.eigvals(wc @ wo).real)[::-1])
    hsv = hankel_singular_values(gd)
    np.testing.assert_allclose(hsv[:4], hsv_ref[:4], rtol=1e-8)
    # The reduced model equals an independent discrete BT (as a transfer function).
    assert hinf_error(gr, _bt_reference_discrete(gd, 3)) <= 1e-8 * hsv[0]
    err = hinf_error(gd, gr)
    assert hsv[3] <= err <= 2 * hsv[3:].sum()


@pytest.mark.parametrize("method", DISCRETE_METHODS, ids=lambda f: f.__name__)
def test_discrete_methods_respect_hankel_bounds(method, discrete_g8):
    hsv = hankel_singular_values(discrete_g8)
    gr = method(discrete_g8, 3)
    assert gr.dt == 0.2
    assert hsv[3] * (1 - 1e-9) <= hinf_error(discrete_g8, gr) <= 2 * hsv[3:].sum()


def test_irka_refuses_discrete(discrete_g8):
    with pytest.raises(ValueError, match="sys must be continuous time"):
        irka(discrete_g8, 3)


# Singular perturbation ----------------------------------------------------------------------


@pytest.mark.parametrize("order", [1, 2, 3, 4, 6])
def test_spa_matches_dc_gain_of_g8(g8, order):
    gr = singular_perturbation(g8, order)
    assert _eval(gr, 0.0).item() == pytest.approx(1.0, abs=1e-12)
    hsv = hankel_singular_values(g8)
    # at order 6 one state is removed and the bound 2 * sigma_7 is attained, to rounding
    assert hsv[order] * (1 - 1e-9) <= hinf_error(g8, gr) <= 2 * hsv[order:].sum() * (1 + 1e-7)


def test_spa_discrete_matches_gain_at_z1(discrete_g8):
    gr = singular_perturbation(discrete_g8, 2)
    z1 = _eval(discrete_g8, 1.0).item()
    assert _eval(gr, 1.0).item() == pytest.approx(z1, abs=1e-12)


# Hankel-norm approximation ------------------------------------------------------------------


@pytest.mark.parametrize(("system", "order"), [("build", 6), ("build", 3), ("g8", 2), ("g8", 4)])
def test_hankel_norm_error_is_sigma_r_plus_1(system, order, request):
    sys = request.getfixturevalue(system)
    hsv = hankel_singular_values(sys)
    gr = hankel_norm(sys, order)
    assert gr.nstates == order
    err_hsv = hankel_singular_values(sys - gr)
    assert err_hsv[0] == pytest.approx(hsv[order], rel=1e-7)
    assert hsv[order] * (1 - 1e-9) <= hinf_error(sys, gr) <= hsv[order:].sum()


def test_hankel_norm_discrete_error_is_sigma_r_plus_1(discrete_g8):
    hsv = hankel_singular_values(discrete_g8)
    gr = hankel_norm(discrete_g8, 3)
    assert hankel_singular_values(discrete_g8 - gr)[0] == pytest.approx(hsv[3], rel=1e-7)


# IRKA ---------------------------------------------------------------------------------------


@pytest.mark.parametrize(("system", "order"), [("g8", 2), ("g8", 3), ("build", 6)])
def test_irka_meets_h2_interpolation_conditions(system, order, request):
    sys = request.getfixturevalue(system)
    gr = _quiet_irka(sys, order)
    for lam in np.linalg.eigvals(gr.A):
        s = -lam
        for derivative in (False, True):
            full = _eval(sys, s, derivative).item()
            red = _eval(gr, s, derivative).item()
            assert abs(red - full) <= 1e-6 * abs(full), (s, derivative)


def test_irka_mimo_tangential_interpolation():
    rng = np.random.default_rng(2)
    blocks = [np.array([[-a, w], [-w, -a]])
              for a, w in zip(rng.uniform(0.05, 1, 10), rng.uniform(1, 20, 10))]
    a = sla.block_diag(*blocks, -np.diag(rng.uniform(0.5, 10, 10)))
    t = rng.standard_normal((30, 30))
    sys = control.ss(t @ a @ np.linalg.inv(t), rng.standard_normal((30, 2)),
                     rng.standard_normal((3, 30)), np.zeros((3, 2)))
    gr = _quiet_irka(sys, 6)
    lam, x = np.linalg.eig(gr.A)
    bdir = np.linalg.solve(x, gr.B)  # rows: b_i'
    cdir = gr.C @ x                  # columns: c_i
    for i, s in enumerate(-lam):
        b, c = bdir[i], cdir[:, i]
        scale = np.linalg.norm(_eval(sys, s))
        assert np.linalg.norm((_eval(sys, s) - _eval(gr, s)) @ b) <= 1e-6 * scale
        assert np.linalg.norm(c @ (_eval(sys, s) - _eval(gr, s))) <= 1e-6 * scale
        d_full, d_red = _eval(sys, s, True), _eval(gr, s, True)
        assert abs(c @ (d_full - d_red) @ b) <= 1e-6 * abs(c @ d_full @ b)
    assert h2_error(sys, gr) < h2_error(sys, balanced_truncation(sys, 6))


@pytest.mark.parametrize("order", range(4, 11))
def test_irka_h2_not_worse_than_bt_on_build(build, order):
    assert h2_error(build, _quiet_irka(build, order)) <= h2_error(
        build, balanced_truncation(build, order))


def test_irka_sparse_path_penzl_like():
    # Penzl's example with 200 real poles (n = 206, sparse A): conditions as above.
    a = sla.block_diag([[-1, 100], [-100, -1]], [[-1, 200], [-200, -1]],
                       [[-1, 400], [-400, -1]], -np.diag(np.arange(1.0, 201.0)))
    b = np.concatenate([10 * np.ones(6), np.ones(200)])[:, None]
    sys = control.ss(a, b, b.T, 0)
    gr = _quiet_irka(sys, 6)
    for s in -np.linalg.eigvals(gr.A):
        assert abs(_eval(gr, s) - _eval(sys, s)).item() <= 1e-6 * abs(_eval(sys, s)).item()
    assert h2_error(sys, gr) <= h2_error(sys, balanced_truncation(sys, 6))


def test_irka_warns_when_not_converged(build):
    with pytest.warns(RuntimeWarning, match="did not converge in 1 iterations"):
        irka(build, 6, maxiter=1)


# Unstable inputs ----------------------------------------------------------------------------


@pytest.fixture(scope="module")
def unstable_build(build):
    """Building plus an unstable mode 1/(s - 0.5) in parallel."""
    return control.ss(sla.block_diag(build.A, [[0.5]]), np.vstack([build.B, [[1.0]]]),
                      np.hstack([build.C, [[1.0]]]), build.D)


@pytest.mark.parametrize("method", METHODS, ids=lambda f: f.__name__)
def test_unstable_pole_kept_exactly(method, build, unstable_build):
    gr = method(unstable_build, 7)
    poles = np.linalg.eigvals(gr.A)
    assert np.min(np.abs(poles - 0.5)) <= 1e-12
    assert np.sum(poles.real > 0) == 1
    # The unstable parts cancel: the L-inf error is that of reducing the stable part to 6.
    ref = hinf_error(build, method(build, 6))
    assert hinf_error(unstable_build, gr) == pytest.approx(ref, rel=1e-6)


def test_integrator_and_axis_poles_kept(build):
    # Poles at 0 and +/- 2j: all kept exactly, stable part reduced to order - 3.
    sys = control.ss(sla.block_diag(build.A, [[0.0]], [[0.0, 2.0], [-2.0, 0.0]]),
                     np.vstack([build.B, [[1.0], [1.0], [0.0]]]),
                     np.hstack([build.C, [[1.0, 1.0, 0.0]]]), build.D)
    gr = balanced_truncation(sys, 9)
    poles = np.linalg.eigvals(gr.A)
    for p in (0.0, 2j, -2j):
        assert np.min(np.abs(poles - p)) <= 1e-12
    with pytest.raises(ValueError, match=r"order must be at least the number of unstable.*\(3\)"):
        balanced_truncation(sys, 2)


# Argument checks ----------------------------------------------------------------------------


@pytest.mark.parametrize("method", METHODS, ids=lambda f: f.__name__)
def test_bad_order_refused(method, g8):
    for bad in (1.0, True, "2"):
        with pytest.raises(TypeError, match=r"order must be an integer with 1 <= order < 8"):
            method(g8, bad)
    for bad in (0, 8, -1):
        with pytest.raises(ValueError, match=r"order must satisfy 1 <= order < 8"):
            method(g8, bad)
    assert method(g8, np.int64(2)).nstates == 2


@pytest.mark.parametrize("method", METHODS, ids=lambda f: f.__name__)
def test_non_finite_refused(method):
    a = np.diag([-1.0, -2.0, -3.0])
    with pytest.raises(ValueError, match=r"sys: matrix B has NaN or Inf"):
        method(control.ss(a, [[1.0], [np.inf], [1.0]], [[1.0, 1.0, 1.0]], 0), 1)


def test_transfer_function_accepted(g8):
    assert isinstance(balanced_truncation(G8, 3), control.StateSpace)
    assert hinf_error(balanced_truncation(G8, 3), balanced_truncation(g8, 3)) <= 1e-10


def test_stiff_finite_element_beam_keeps_its_slow_modes_reducible():
    # A stiff FE model (||A|| ~ 1e7) with light damping: the slow modes are stable and BT
    # reduces them; the error obeys the balanced-truncation bound 2 * sum of the tail HSVs.
    from toolbox.models.mor_suite import cantilever_beam

    g = cantilever_beam(50)
    r = balanced_truncation(g, 4)
    assert r.nstates == 4 and np.all(np.real(r.poles()) < 0)
    hsv = hankel_singular_values(g)
    assert hinf_error(g, r) <= 2 * hsv[4:].sum() * (1 + 1e-6)
