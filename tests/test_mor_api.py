"""python-control habits of ``reduce_model`` (lists of orders, method aliases, names), the
quality warnings, and the checks on what it is given (descriptor, complex, non-finite, sizes)."""

from __future__ import annotations

import json
import warnings

import control
import matplotlib
import numpy as np
import pytest
from toolbox.models import lti_benchmarks

from toolbox import reduce_model
from toolbox.mor import plots
from toolbox.mor.hcpe import hcpe
from toolbox.mor.metrics import hankel_singular_values
from toolbox.mor.reduce import ReductionQualityWarning
from toolbox.mor.system import d2c, from_arrays


@pytest.fixture(scope="module")
def g8():
    return lti_benchmarks.load("g8")


def _pade_delay():
    """A textbook plant: 1 s delay (5th-order Pade approximant) in series with 1/(s+1)."""
    num, den = control.pade(1.0, 5)
    return control.tf(num, den) * control.tf([1], [1, 1])


def test_a_list_of_orders_returns_a_list_equal_to_single_calls(g8):
    for method in ("hcpe", "bt"):
        many = reduce_model(control.ss(g8), [2, 3], method=method)
        assert isinstance(many, list) and [m.nstates for m in many] == [2, 3]
        for model, order in zip(many, (2, 3)):
            one = reduce_model(control.ss(g8), order, method=method)
            np.testing.assert_allclose(model.A, one.A, rtol=1e-12, atol=1e-12)
    assert [m.nstates for m in reduce_model(control.ss(g8), np.array([3, 2]), method="spa")
            ] == [3, 2]
    pairs = reduce_model(g8, (2,), numerator="ls", full_output=True)
    assert len(pairs) == 1 and pairs[0][1].order == 2
    with pytest.raises(ValueError, match="order: an empty list"):
        reduce_model(g8, [])


def test_python_control_method_names_are_aliases(g8):
    ss = control.ss(g8)
    for alias, name in (("truncate", "bt"), ("matchdc", "spa")):
        a, b = reduce_model(ss, 3, method=alias), reduce_model(ss, 3, method=name)
        np.testing.assert_array_equal(a.A, b.A)
        assert a.name == f"g8_{name}_r3"
    # control.balred's own truncation, same Hankel singular values: the same DC gain.
    ref = control.balred(ss, 3, method="truncate")
    np.testing.assert_allclose(control.dcgain(reduce_model(ss, 3, method="truncate")),
                               control.dcgain(ref), rtol=1e-8)


def test_names_carry_the_original_and_a_suffix(g8):
    assert reduce_model(g8, 2).name == "g8_hcpe-pade_r2"
    assert reduce_model(g8, 2, numerator="ls", refine=True).name == "g8_hcpe-ls-refine_r2"
    anon = control.ss(control.tf([1, 3], [1, 6, 11, 6]))  # python-control's sys[N]
    assert anon.name.startswith("sys[")
    assert reduce_model(anon, 1, method="spa").name == "spa_r1"


def test_quality_warning_fires_on_a_bad_pade_model_and_names_the_remedy():
    plant = _pade_delay()
    with pytest.warns(ReductionQualityWarning, match="numerator='ls'") as rec:
        # IDM centres: the Pade model is worse than zero (the default centre is not, here)
        _red, info = reduce_model(plant, 3, center="idm", full_output=True)
    assert info.rel_step_mse >= 1 and info.warnings == [str(rec[0].message)]
    assert f"{info.rel_step_mse:.3g}" in info.warnings[0]
    # The remedy is real: least squares on the same system, no warning, and far better.
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        _ls, info_ls = reduce_model(plant, 3, numerator="ls", full_output=True)
    assert info_ls.rel_step_mse < 0.1 * info.rel_step_mse and info_ls.warnings == []


def test_quality_warning_compares_with_the_order_below(g8):
    """G8's Pade error with IDM centres rises from order 4 to 5 (REFERENCE: Pade error need
    not fall)."""
    with pytest.warns(ReductionQualityWarning, match="Pade model of order 4"):
        _, info5 = reduce_model(g8, 5, center="idm", full_output=True)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        _, info4 = reduce_model(g8, 4, center="idm", full_output=True)
        _, info2 = reduce_model(g8, 2, center="idm", full_output=True)  # no warning at 2
    assert info5.step_mse > info4.step_mse and info2.warnings == []


def test_descriptor_model_equals_its_standard_form():
    rng = np.random.default_rng(3)
    A = np.diag(-np.arange(1.0, 7.0)) + 0.1 * rng.normal(size=(6, 6))
    B, C = rng.normal(size=(6, 1)), rng.normal(size=(1, 6))
    E = np.eye(6) + 0.3 * rng.normal(size=(6, 6))
    desc = from_arrays(A, B, C, E=E)
    std = control.ss(np.linalg.solve(E, A), np.linalg.solve(E, B), C, 0)
    np.testing.assert_allclose(hankel_singular_values(desc), hankel_singular_values(std),
                               rtol=1e-9)
    np.testing.assert_allclose(reduce_model(desc, 2).A, reduce_model(std, 2).A, rtol=1e-9)
    with pytest.raises(ValueError, match="E is singular"):
        from_arrays(A, B, C, E=np.diag([1.0, 1, 1, 1, 1, 0]))


def test_complex_and_non_finite_matrices_are_refused():
    with pytest.raises(ValueError, match="matrix A is complex"):
        from_arrays([[-1 + 1j]], [[1.0]], [[1.0]])
    with pytest.raises(ValueError, match="matrix B has NaN or Inf"):
        from_arrays([[-1.0]], [[np.inf]], [[1.0]])
    with pytest.raises(ValueError, match="matrix C has NaN or Inf"):
        reduce_model(control.ss([[-1.0, 0], [0, -2]], [[1.0], [1]], [[np.nan, 1]], 0), 1)


@pytest.mark.parametrize("kw, text", [({"numerator": "ga", "popsize": 0}, "popsize must be"),
                                      ({"max_units": 0}, "max_units must be"),
                                      ({"numerator": "ga", "maxiter": -1}, "maxiter must be"),
                                      ({"numerator": "ga", "popsize": 1.5}, "popsize must be")])
def test_bad_sizes_are_refused_naming_the_argument(g8, kw, text):
    with pytest.raises((ValueError, TypeError), match=text):
        reduce_model(g8, 2, **kw)


def test_discrete_models_name_the_right_conversion(g8):
    gd = control.sample_system(control.ss(g8), 0.05)
    with pytest.raises(ValueError, match="d2c"):
        reduce_model(gd, 2)
    gc = d2c(gd)
    np.testing.assert_allclose(np.sort(gc.poles().real), np.sort(control.ss(g8).poles().real),
                               rtol=1e-8)
    np.testing.assert_allclose(control.dcgain(gc), control.dcgain(g8), rtol=1e-9)


def test_plots_read_well(g8):
    res = hcpe(g8)
    axes = res.plot()
    assert isinstance(axes, np.ndarray) and not isinstance(axes, matplotlib.figure.Figure)
    assert "order 8" in axes[0].get_title() and "g8" in axes[0].get_title()
    ticks = axes[1].xaxis.get_major_locator().tick_values(1, 7)
    assert np.allclose(ticks, np.round(ticks))  # integer levels
    bt = reduce_model(g8, 3, method="bt")
    fig = plots.step_comparison(g8, [bt, res.model(3)], np.linspace(0, 10, 201))
    legend = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert legend[0] == "g8 (original, 8 states)" and legend[1] == "g8_bt_r3 (3 states)"
    assert not any("None" in s or s.endswith("-") for s in legend)
    assert "order 3" in fig.axes[0].get_title() and fig.axes[-1].get_xlabel() == "time (s)"
    matplotlib.pyplot.close("all")


def test_cli_mimo_descriptor_file_reports_order_states(tmp_path, capsys):
    from toolbox.cli import main

    rng = np.random.default_rng(0)
    A = np.diag(-np.arange(1.0, 7.0))
    E = np.diag(np.linspace(1.0, 2.0, 6))
    path = tmp_path / "m.npz"
    np.savez(path, A=A, B=rng.normal(size=(6, 2)), C=rng.normal(size=(2, 6)), E=E)
    assert main(["reduce", str(path), "--order", "2", "--numerator", "ls", "--json"]) == 0
    obj = json.loads(capsys.readouterr().out)
    assert obj["order"] == 2 and len(obj["poles"]) == 2 and obj["name"] == "m_hcpe-ls_r2"
    original = np.diag(A) / np.diag(E)  # the poles of E^-1 A
    assert all(original.min() <= p[0] <= original.max() and p[1] == 0 for p in obj["poles"])
    np.savez(path, A=A, B=np.ones((6, 1)), C=np.ones((1, 6)), E=np.diag([1.0] * 5 + [0.0]))
    assert main(["reduce", str(path), "--order", "2"]) == 2
    err = capsys.readouterr()
    assert "E is singular" in err.err and err.err.count("\n") == 1 and err.out == ""
