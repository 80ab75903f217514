"""Sparse, descriptor, file and pyMOR inputs of ``reduce_model`` (``toolbox.mor.large``) and the
pyMOR baselines, each against the dense path or a closed form."""

from __future__ import annotations

import json
import warnings

import control
import numpy as np
import pytest
import scipy.io
import scipy.sparse as sps
import scipy.sparse.linalg as spla
from pymor.models.iosys import LTIModel

from toolbox import reduce_model
from toolbox.mor import baselines, large
from toolbox.mor.metrics import h2_error, hankel_singular_values
from toolbox.mor.timedomain import step_response


def heat(n: int, *, mass: bool = False):
    """1-D heat equation on (0, 1), Dirichlet ends, heat in at x = 1/4, temperature out at 1/2.

    ``mass=False``: finite differences, ``x' = A x + B u``. ``mass=True``: linear finite
    elements, ``M x' = -K x + F u`` (consistent mass matrix ``M``, returned as ``E``).
    """
    h = 1.0 / (n + 1)
    ones = np.ones(n - 1)
    lap = sps.diags([ones, -2.0 * np.ones(n), ones], [-1, 0, 1], format="csc") / h**2
    b = np.zeros((n, 1))
    b[n // 4, 0] = 1.0 / h
    c = np.zeros((1, n))
    c[0, n // 2] = 1.0
    if not mass:
        return lap, b, c
    m = sps.diags([ones, 4.0 * np.ones(n), ones], [-1, 0, 1], format="csc") * (h / 6.0)
    return -lap * h, b * h, c, m  # K = -h lap (stiffness), F = h b


def steps(sys: control.StateSpace, t: np.ndarray) -> np.ndarray:
    return step_response(*(np.asarray(getattr(sys, k), float) for k in "ABCD"), t)


T = np.linspace(0.0, 0.5, 201)


def test_sparse_path_equals_dense_bt():
    """pyMOR's low-rank BT of a 150-state sparse model against slycot's dense BT: the same
    Hankel singular values (1e-7 of sigma_1), step response (rel. 1e-6) and bound."""
    a, b, c = heat(150)
    lti = large.as_system((a, b, c), dense_max=100)
    assert isinstance(lti, LTIModel) and sps.issparse(lti.A.matrix)
    dense = control.ss(a.toarray(), b, c, 0)
    red, info = baselines.reduce_baseline(lti, 6, "bt")
    ref = reduce_model(dense, 6, method="bt", full_output=True)
    hsv = hankel_singular_values(dense)
    assert info.engine == "pymor" and ref[1].engine == "slycot"
    assert np.max(np.abs(info.hsv[:10] - hsv[:10])) <= 1e-7 * hsv[0]  # ADI residual 1e-10
    y, yr, yd = steps(dense, T), steps(red, T), steps(ref[0], T)
    assert np.max(np.abs(yr - yd)) <= 1e-6 * np.max(np.abs(y))
    bound = 2.0 * np.sum(hsv[6:])  # 2 sum_{k>r} sigma_k from the dense Gramians
    assert info.error_bound == pytest.approx(bound, rel=1e-4)
    assert ref[1].error_bound == pytest.approx(bound, rel=1e-8)


def test_sparse_spa_matches_dc_and_dense_spa():
    a, b, c = heat(150)
    lti = large.as_system((a, b, c), dense_max=100)
    red, _ = baselines.reduce_baseline(lti, 4, "spa")
    dense = control.ss(a.toarray(), b, c, 0)
    ref = baselines.singular_perturbation(dense, 4)
    dc = float(control.dcgain(dense))
    assert float(control.dcgain(red)) == pytest.approx(dc, rel=1e-8)  # SPA matches G(0)
    assert np.max(np.abs(steps(red, T) - steps(ref, T))) <= 1e-6 * abs(dc)


def test_sparse_irka_meets_the_dense_irka():
    a, b, c = heat(150)
    lti = large.as_system((a, b, c), dense_max=100)
    red, info = baselines.reduce_baseline(lti, 4, "irka")
    dense = control.ss(a.toarray(), b, c, 0)
    assert info.engine == "pymor" and info.error_bound is None
    assert h2_error(dense, red) == pytest.approx(h2_error(dense, baselines.irka(dense, 4)),
                                                 rel=1e-5)


def test_descriptor_model_against_its_inverse_form():
    """FE heat ``M x' = -K x + F u`` kept in descriptor form on pyMOR against the dense
    ``E^-1 A`` form on slycot: same HSVs and BT step response."""
    k, f, c, m = heat(150, mass=True)
    lti = large.as_system({"A": -k, "B": f, "C": c, "E": m}, dense_max=100)
    assert isinstance(lti, LTIModel) and lti.E.__class__.__name__ != "IdentityOperator"
    std = large.as_system({"A": -k, "B": f, "C": c, "E": m})
    assert isinstance(std, control.StateSpace)
    mi = np.linalg.inv(m.toarray())
    assert np.allclose(std.A, mi @ -k.toarray(), rtol=1e-12, atol=1e-9 * np.abs(std.A).max())
    red, info = baselines.reduce_baseline(lti, 5, "bt")
    ref = reduce_model(std, 5, method="bt")
    hsv = hankel_singular_values(std)
    assert np.max(np.abs(info.hsv[:8] - hsv[:8])) <= 1e-7 * hsv[0]  # ADI residual 1e-10
    y = steps(std, T)
    assert np.max(np.abs(steps(red, T) - steps(ref, T))) <= 1e-6 * np.max(np.abs(y))


@pytest.mark.parametrize("ext", [".mat", ".npz"])
def test_file_round_trip_keeps_sparse_and_reduces_alike(tmp_path, ext):
    a, b, c = heat(40)
    e = sps.identity(40, format="csc") * 2.0
    path = tmp_path / f"heat{ext}"
    large.save_matrices(path, A=a, B=b, C=c, D=np.zeros((1, 1)), E=e)
    back = large.read_matrices(path)
    assert sorted(back) == ["A", "B", "C", "D", "E"] and sps.issparse(back["A"])
    assert abs(back["A"] - a).max() == 0 and np.array_equal(back["B"], b)
    from_file = reduce_model(str(path), 4, method="bt")
    from_tuple = reduce_model((a, b, c, None, e), 4, method="bt")
    assert from_file.name == "heat_bt_r4"
    assert np.allclose(steps(from_file, T), steps(from_tuple, T), rtol=0, atol=1e-12)
    # E = 2 I halves the dynamics: the same as A / 2, B / 2
    half = reduce_model(control.ss(a.toarray() / 2, b / 2, c, 0), 4, method="bt")
    assert np.allclose(steps(from_file, T), steps(half, T), rtol=0, atol=1e-10)


def test_benchmark_style_mat_file_read(tmp_path):
    """A SLICOT/MOR Wiki style file: sparse A and E, dense B and C, MATLAB 5 format."""
    k, f, c, m = heat(30, mass=True)
    path = tmp_path / "rail.mat"
    scipy.io.savemat(path, {"A": -k, "B": f, "C": c, "E": m})
    sys = large.as_system(str(path))
    assert isinstance(sys, control.StateSpace) and sys.name == "rail"
    ref = np.linalg.solve(m.toarray(), -k.toarray())
    assert np.allclose(sys.A, ref, rtol=1e-12, atol=1e-9 * np.abs(ref).max())


def test_ltimodel_input_equals_statespace_input():
    a, b, c = heat(20)
    lti = LTIModel.from_matrices(a, b, c)
    ss = control.ss(a.toarray(), b, c, 0)
    for method in ("bt", "irka"):
        r1, r2 = reduce_model(lti, 3, method=method), reduce_model(ss, 3, method=method)
        assert np.allclose(steps(r1, T), steps(r2, T), rtol=0, atol=1e-10)


def test_large_sparse_model_bound_holds_and_cli(tmp_path):
    """1200 states through the CLI (a .mat file): the pyMOR path, whose a priori bound is above
    the H-infinity error sampled by sparse solves, itself above sigma_{r+1}."""
    from toolbox.cli import main

    a, b, c = heat(1200)
    path = tmp_path / "big.mat"
    large.save_matrices(path, A=a, B=b, C=c)
    import contextlib
    import io

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert main(["reduce", str(path), "--order", "6", "--method", "bt", "--json"]) == 0
    obj = json.loads(buf.getvalue())
    assert obj["engine"] == "pymor" and obj["states"] == 1200 and obj["order"] == 6
    red = control.ss(*(np.array(obj[k]) for k in "ABCD"))
    w = np.logspace(-1, 6, 60)
    eye = sps.identity(1200, format="csc")
    g = np.array([(c @ spla.spsolve(1j * x * eye - a, b.ravel().astype(complex)))[0] for x in w])
    gr = np.array([red(1j * x).item() for x in w])
    err = np.max(np.abs(g - gr))
    lti = large.as_system(str(path))
    hsv = lti.hsv()
    assert hsv[6] * 0.99 <= err <= obj["error_bound"] * (1 + 1e-6)


@pytest.mark.parametrize("bad, match", [
    ({"A": -np.eye(3), "B": np.ones((3, 1))}, r"missing matrix \['C'\].*allowed keys"),
    ({"A": -np.eye(3), "B": np.ones((3, 1)), "C": np.ones((1, 3)), "F": 1},
     r"unknown key\(s\) \['F'\]"),
    ((-np.ones((3, 2)), np.ones((3, 1)), np.ones((1, 3))), r"A has shape \(3, 2\).*square"),
    ((-np.eye(3), np.ones((2, 1)), np.ones((1, 3))), r"inconsistent shapes.*need A \(n, n\)"),
    ((-np.eye(3), np.ones((3, 1)), np.ones((1, 3)), np.ones((2, 2))), r"D has shape \(2, 2\)"),
    ((-sps.eye(3), np.ones((3, 1)), np.ones((1, 3)), None, sps.diags([1.0, 1.0, 0.0])),
     r"E is singular.*invertible E"),
    ((-np.eye(3), np.ones((3, 1))), r"tuple of 2 matrices; allowed"),
    ((-np.eye(2) * 1j, np.ones((2, 1)), np.ones((1, 2))), r"matrix A is complex"),
])
def test_bad_matrix_inputs_name_the_argument(bad, match):
    with pytest.raises(ValueError, match=match):
        reduce_model(bad, 1, method="bt")


def test_bad_files_and_methods(tmp_path):
    path = tmp_path / "second.mat"
    scipy.io.savemat(path, {"M": np.eye(2), "K": np.eye(2), "B": np.ones((2, 1))})
    with pytest.raises(ValueError, match=r"keys \['B', 'K', 'M'\].*second-order.*A, B, C"):
        reduce_model(str(path), 1)
    with pytest.raises(ValueError, match="extension must be .mat or .npz"):
        reduce_model(str(tmp_path / "m.txt"), 1)
    with pytest.raises(FileNotFoundError, match="does not exist"):
        reduce_model(str(tmp_path / "none.npz"), 1)
    a, b, c = heat(large.DENSE_MAX + 1)
    with pytest.raises(ValueError, match=r"method='hankel'.*allowed methods are 'bt', 'spa'"):
        reduce_model((a, b, c), 2, method="hankel")


def test_statespace_engine_chosen_by_size_and_damping():
    """Above PYMOR_MIN_N states a sparse stable StateSpace gets BT on pyMOR (same step response
    as slycot's BT); a lightly damped chain, where ADI does not converge, falls back on slycot."""
    from toolbox.models import mor_suite

    n = baselines.PYMOR_MIN_N + 20
    a, b, c = heat(n)
    ss = control.ss(a.toarray(), b, c, 0)
    red, info = reduce_model(ss, 6, method="bt", full_output=True)
    assert info.engine == "pymor"
    y = steps(ss, T)
    assert np.max(np.abs(steps(red, T) - steps(baselines.balanced_truncation(ss, 6), T))) \
        <= 1e-6 * np.max(np.abs(y))
    chain = mor_suite.mass_spring_chain(n // 2 + 1)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the failed ADI attempt is not reported: slycot took over
        _, info = reduce_model(chain, 6, method="bt", full_output=True)
    assert info.engine == "slycot"


def test_cli_refuses_bad_files_in_one_line(tmp_path, capsys):
    from toolbox.cli import main

    path = tmp_path / "second.mat"
    scipy.io.savemat(path, {"M": np.eye(2), "K": np.eye(2), "B": np.ones((2, 1))})
    assert main(["reduce", str(path), "--order", "1"]) == 2
    err = capsys.readouterr()
    assert "second-order" in err.err and err.err.count("\n") == 1 and err.out == ""
    a, b, c = heat(large.DENSE_MAX + 1)
    big = tmp_path / "big.npz"
    large.save_matrices(big, A=a, B=b, C=c)
    assert main(["compare", str(big)]) == 2
    assert "at most 1000 states" in capsys.readouterr().err


def test_order_above_the_low_rank_gramians_rank_is_capped_with_a_warning():
    a, b, c = heat(150)
    lti = large.as_system((a, b, c), dense_max=100)
    with pytest.warns(RuntimeWarning, match="numerical rank [0-9]+, below the requested"):
        red, info = baselines.reduce_baseline(lti, 60, "bt")
    rank = int(np.sum(info.hsv > info.hsv[0] * np.finfo(float).eps * 150))
    assert red.nstates == rank < 60 and info.adi_converged
    assert info.error_bound == pytest.approx(2.0 * np.sum(info.hsv[rank:]), abs=1e-300)


def test_ill_conditioned_e_stays_descriptor():
    """A small model whose E has condition number 1e10 (> E_COND_MAX) is not inverted."""
    a, b, c = heat(30)
    e = sps.diags(np.r_[np.ones(29), 1e-10])
    lti = large.as_system((a, b, c, None, e))
    assert isinstance(lti, LTIModel) and lti.order == 30
    assert abs(lti.E.matrix - e).max() == 0
