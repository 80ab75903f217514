"""HC-PE at scale (toolbox.mor.dominant) and the large suite (models/mor_large.py).

Small sizes only: the sparse path is checked against the dense one (eigenvalues and residues,
the exact step response, the dense HC-PE), and each suite model against its physics.
"""

from __future__ import annotations

import control
import numpy as np
import pytest
import scipy.sparse.linalg as spla
from toolbox.models import mor_large

from toolbox import reduce_model
from toolbox.mor import dominant
from toolbox.mor.timedomain import step_response

SMALL = {
    "heat": lambda: mor_large.heat_plate(20, 17, ly=0.8),      # symmetric, E = I
    "plate": lambda: mor_large.kirchhoff_plate(10, 8),         # non-symmetric, diagonal E
    "fe_heat": lambda: mor_large.fe_heat(12, 10),              # descriptor, consistent mass
    "springs": lambda: mor_large.spring_network(12, 9),        # random, lightly damped
}


def _dense_modal(model):
    A, B, C, D = model.dense()
    lam, V = np.linalg.eig(A)
    R = (C @ V)[0] * np.linalg.solve(V, B)[:, 0]
    return (A, B, C, D), lam, R


@pytest.mark.parametrize("name", sorted(SMALL))
def test_dominant_poles_and_residues_match_the_dense_eigendecomposition(name):
    model = SMALL[name]()
    _, lam, R_dense = _dense_modal(model)
    poles, R = dominant.dominant_poles(dominant.as_sparse(model), 30)
    assert poles.size >= 10
    for p, r in zip(poles, R[:, 0, 0]):
        j = int(np.argmin(np.abs(lam - p)))
        assert abs(lam[j] - p) <= 1e-9 * abs(p)
        assert abs(R_dense[j] - r) <= 1e-8 * np.abs(R_dense).max()
    # the poles found are the ones nearest the origin (pairs once)
    nearest = np.sort(np.abs(lam))[: 2 * poles.size]
    assert np.abs(poles).max() <= nearest[-1] * (1 + 1e-9)


@pytest.mark.parametrize("name", sorted(SMALL))
def test_sparse_time_stepping_matches_the_exact_step_response(name):
    model = SMALL[name]()
    A, B, C, D = model.dense()
    prep = dominant.prepare_large(model)
    exact = step_response(A, B, C, D, prep.t)
    rel_rms = np.sqrt(np.mean((prep.y - exact) ** 2) / np.mean(exact ** 2))
    assert rel_rms < 1e-5
    # the stepper's a priori estimate on the dominant modes is of the right size
    assert prep.dominant.stepper_error < 1e-5
    assert 0.99 < prep.dominant.step_share <= 1.0


def test_descriptor_model_equals_its_standard_form():
    model = mor_large.fe_heat(12, 10)
    A, B, C, D = model.dense()                       # E^-1 A, E^-1 B
    lam = np.linalg.eigvals(A)
    poles, _ = dominant.dominant_poles(dominant.as_sparse(model), 12)
    standard = dominant.as_sparse((A, B, C, D))
    poles_std, _ = dominant.dominant_poles(standard, 12)
    assert np.allclose(np.sort(poles.real), np.sort(poles_std.real), rtol=1e-10)
    assert np.min(np.abs(lam[:, None] - poles[None, :]), axis=0).max() < 1e-9 * abs(lam).max()
    s = dominant.as_sparse(model)
    assert np.allclose(s.dcgain(), standard.dcgain(), rtol=1e-10)


def test_large_path_of_reduce_model_against_the_dense_hcpe(monkeypatch):
    model = mor_large.heat_plate(8, 6, ly=0.8)
    A, B, C, D = model.dense()
    ss = control.ss(A, B, C, D)
    t = np.linspace(0, 5 / 24.93, 501)  # five time constants of the slowest pole, -24.93
    dense = reduce_model(ss, [3, 5], numerator="ls", refine=True, full_output=True, t=t)
    y = dense[0][1].hierarchy.prep.y
    monkeypatch.setattr(dominant, "LARGE_STATES", 20)  # the same model on the large path
    large = reduce_model(ss, [3, 5], numerator="ls", refine=True, full_output=True, t=t)
    for (_, info_d), (red, info) in zip(dense, large):
        assert info.dominant is not None and info.dominant.poles_considered == 46
        assert red.nstates == info.order
        y_red = step_response(*(np.asarray(getattr(red, k)) for k in "ABCD"), t)
        rel = np.mean((y_red - y) ** 2) / np.mean(y ** 2)
        # within a factor 3 of the dense HC-PE, above the stepper's floor (rel. RMS 1e-5)
        assert rel <= 3 * info_d.rel_step_mse + 1e-10
    # sparse matrices go the same way
    red, info = reduce_model((model.A, model.B, model.C, model.D), 4, numerator="pade",
                             max_units=10, full_output=True, t=t)
    assert info.dominant is not None and red.nstates == 4 and info.rel_step_mse < 1e-3


def test_heat_plate_slowest_pole_against_the_closed_form():
    # -alpha pi^2 (1/lx^2 + 1/ly^2), approached at second order in the grid step
    errs = []
    for nx in (20, 40):
        model = mor_large.heat_plate(nx, nx // 2, alpha=0.5, lx=1.0, ly=0.5)
        slowest = spla.eigsh(model.A, k=1, sigma=0, which="LM", return_eigenvectors=False)[0]
        errs.append(abs(slowest / (-0.5 * np.pi ** 2 * (1 + 4)) - 1))
    assert errs[1] < 2e-3
    assert 3.5 < errs[0] / errs[1] < 4.5


def test_fe_heat_slowest_pole_against_the_closed_form():
    errs = []
    for nx in (15, 30):
        model = mor_large.fe_heat(nx, nx)
        poles, _ = dominant.dominant_poles(dominant.as_sparse(model), 3)
        errs.append(abs(poles.real.max() / (-2 * np.pi ** 2) - 1))
    assert errs[1] < 2e-3
    assert 3.5 < errs[0] / errs[1] < 4.5


def test_kirchhoff_plate_first_frequency_against_the_closed_form():
    # simply supported plate: omega_11 = pi^2 (1/lx^2 + 1/ly^2) sqrt(D / m); Rayleigh zeta
    errs = []
    for nx in (16, 32):
        model = mor_large.kirchhoff_plate(nx, nx // 2 * 3 // 2, ly=0.75, rigidity=2.0,
                                          mass=0.5)
        poles, _ = dominant.dominant_poles(dominant.as_sparse(model), 6)
        p = poles[np.argmin(np.abs(poles))]
        errs.append(abs(abs(p) / (np.pi ** 2 * (1 + 1 / 0.75 ** 2) * 2.0) - 1))
        assert abs(-p.real / abs(p) - model.physics["zeta"]) < 1e-9
    assert errs[1] < 5e-3
    assert errs[0] > errs[1]


def test_uniform_spring_lattice_lowest_frequency_is_the_lattice_formula():
    model = mor_large.spring_network(12, 9, uniform=True)
    poles, _ = dominant.dominant_poles(dominant.as_sparse(model), 6)
    p = poles[np.argmin(np.abs(poles))]
    w = 2 * np.hypot(np.sin(np.pi / 26), np.sin(np.pi / 20))
    assert abs(abs(p) / w - 1) < 1e-10
    assert abs(-p.real / abs(p) - 0.01) < 1e-10


def test_bad_inputs_name_the_argument():
    with pytest.raises(TypeError, match="sys must be"):
        dominant.as_sparse("matrix")
    with pytest.raises(ValueError, match="inconsistent shapes"):
        dominant.as_sparse((np.eye(3), np.ones((2, 1)), np.ones((1, 3))))
    with pytest.raises(ValueError, match="nx must be an integer"):
        mor_large.heat_plate(2, 10)
