"""The MOR suite: its builders against physics, and every method held to it (fast sizes).

Closed forms used: the heat equation's steady state ``T = q (1 - x)`` and lowest eigenvalue
``-(pi/2)^2``; a cantilever's tip compliance ``L^3/(3 EI)`` and first frequency
``1.8751^2 sqrt(EI/(m L^4))``; the fixed-free chain's frequencies
``2 sin((2k-1) pi / (2(2n+1)))`` and static compliance; a taut string's Green's function and
frequencies (``k pi`` in the limit); the two-inertia drive's resonance ``sqrt(k (1/J1 + 1/J2))``; the Pade
delay against ``exp(-j w T)``.
"""

from __future__ import annotations

import control
import numpy as np
import pytest
from toolbox.models import building as building_twin
from toolbox.models import lti_benchmarks
from toolbox.models import mor_suite as ms

import toolbox
from toolbox.mor import metrics
from toolbox.mor.timedomain import step_mse

SUITE = {e.name: e for e in ms.suite(fast=True)}
METHODS = ("hcpe", "euclid", "bt", "spa", "hankel", "irka")
#: The order contract holds for any clustering options; the pre-stage keeps these tests fast.
_CHEAP = {"hcpe": {"max_units": 8}, "euclid": {"max_units": 8}}


def _oscillatory(g: control.StateSpace) -> np.ndarray:
    """Natural frequencies |p| of the complex poles, one per pair, ascending."""
    p = g.poles()
    return np.sort(np.abs(p[p.imag > 0]))


def test_heat_dc_gain_and_slowest_pole_converge_at_second_order():
    for n in (20, 40):
        assert float(control.dcgain(ms.heat_equation(n))) == pytest.approx(0.5, abs=1e-10)
    err = [abs(ms.heat_equation(n).poles().real.max() + (np.pi / 2) ** 2) for n in (40, 80)]
    assert err[0] / err[1] == pytest.approx(4.0, rel=0.05)
    assert err[1] < 1e-3


def test_beam_tip_compliance_first_frequency_and_rayleigh_damping():
    g = ms.cantilever_beam(8, zeta=0.005)
    assert float(control.dcgain(g)) == pytest.approx(1.0 / 3.0, rel=1e-10)
    w = _oscillatory(g)
    exact = 1.875104068711961 ** 2
    assert exact < w[0] < exact * (1 + 1e-5)  # Hermite elements converge from above, as h^4
    p = g.poles()
    p1 = p[np.argmin(np.abs(p - 1j * w[0]))]
    assert -p1.real / abs(p1) == pytest.approx(0.005, rel=1e-6)


def test_chain_frequencies_and_static_compliance():
    n = 20
    g = ms.mass_spring_chain(n, zeta=0.005)
    k = np.arange(1, n + 1)
    exact = 2 * np.sin((2 * k - 1) * np.pi / (2 * (2 * n + 1)))
    np.testing.assert_allclose(_oscillatory(g), exact, rtol=1e-9)
    assert float(control.dcgain(g)) == pytest.approx(n // 2, rel=1e-9)
    zeta = -g.poles().real / np.abs(g.poles())
    assert zeta.max() == pytest.approx(0.005, rel=1e-6)


def test_string_green_function_and_frequencies():
    ne = 30
    g = ms.string_3x3(ne)
    xs = np.round(np.array([1 / 6, 0.5, 5 / 6]) * ne) / ne
    xf = np.round(np.array([0.25, 0.5, 0.75]) * ne) / ne
    green = np.where(xs[:, None] <= xf[None, :], xs[:, None] * (1 - xf[None, :]),
                     xf[None, :] * (1 - xs[:, None]))
    np.testing.assert_allclose(control.dcgain(g), green, rtol=1e-9, atol=1e-12)
    # linear elements, consistent mass: w_k^2 = 6 (1 - cos(k pi h)) / (h^2 (2 + cos(k pi h)))
    kph = np.pi * np.arange(1, ne) / ne
    discrete = np.sqrt(6 * (1 - np.cos(kph)) / (2 + np.cos(kph))) * ne
    np.testing.assert_allclose(_oscillatory(g), discrete, rtol=1e-9)
    np.testing.assert_allclose(discrete[:3], np.pi * np.arange(1, 4), rtol=5e-3)


def test_building_models_are_stable_and_match_their_references():
    b = SUITE["building"].system
    assert b.nstates == 48 and metrics.is_stable(b)
    np.testing.assert_allclose(metrics.hankel_singular_values(b)[:10],
                               lti_benchmarks.building_hsv()[:10], rtol=1e-6)
    m = SUITE["mjcf_building"].system
    assert metrics.is_stable(m)
    twin = building_twin.linearize()
    np.testing.assert_allclose(np.sort_complex(m.poles()), np.sort_complex(twin.poles()),
                               rtol=1e-5)
    # a force on a spring-supported structure gives no steady velocity
    assert abs(float(control.dcgain(m))) < 1e-9 * float(np.abs(m.C @ m.B).max() + 1)


def test_pendulum_loop_tracks_the_cart_reference():
    g = SUITE["pendulum_lqr"].system
    assert metrics.is_stable(g)
    np.testing.assert_allclose(np.asarray(control.dcgain(g)).ravel(), [1, 0, 0, 0], atol=1e-9)


def test_integrator_unstable_and_delay_systems():
    drive = SUITE["integrator_drive"].system
    p = drive.poles()
    assert np.sum(np.abs(p) < 1e-9) == 1 and np.all(p[np.abs(p) >= 1e-9].real < 0)
    assert _oscillatory(drive)[0] == pytest.approx(np.sqrt(200.0 * (1 / 1.0 + 1 / 0.5)),
                                                   rel=0.02)
    unst = SUITE["unstable"].system
    assert np.sum(unst.poles().real > 0) == 1
    assert np.max(unst.poles().real) == pytest.approx(1.0, rel=1e-9)
    assert float(control.dcgain(unst)) == pytest.approx(-1.0 / 6.0, rel=1e-9)
    delay = SUITE["delay_pade"].system
    for w in (0.3, 1.0):
        exact = np.exp(-1j * w) / ((1j * w + 1) * (0.5j * w + 1))
        assert complex(delay(1j * w)) == pytest.approx(exact, abs=1e-5)


def test_random_systems_are_seeded_and_stable():
    a, b = ms.random_stable(12, 2, 2, seed=3), ms.random_stable(12, 2, 2, seed=3)
    np.testing.assert_array_equal(a.A, b.A)
    assert not np.allclose(a.A, ms.random_stable(12, 2, 2, seed=4).A)
    assert metrics.is_stable(a) and (a.ninputs, a.noutputs) == (2, 2)
    g = ms.resonant_real(20)
    p = g.poles()
    for pair in (-0.5 + 30j, -1 + 100j, -2 + 300j):
        assert np.min(np.abs(p - pair)) < 1e-12
    assert np.sum(p.imag == 0) == 20


def test_suite_lists_thirteen_named_labelled_systems():
    assert len(SUITE) == 13
    for name, e in SUITE.items():
        g = e.system
        assert isinstance(g, control.StateSpace) and g.name == name
        assert g.input_labels and g.output_labels
        assert len(e.orders) == 3 and max(e.orders) < g.nstates
    with pytest.raises(ValueError, match="names"):
        ms.suite(fast=True, names=["nope"])


@pytest.mark.parametrize("name", list(SUITE))
def test_every_method_returns_order_states(name):
    e = SUITE[name]
    r = e.orders[0]
    for method in METHODS:
        red = toolbox.reduce_model(e.system, r, method=method, **_CHEAP.get(method, {}))
        assert red.nstates == r, (name, method, red.nstates)
    if e.system.ninputs * e.system.noutputs > 1:  # the numerator shapes a MIMO realisation
        for numerator, opts in (("ls", {}), ("ga", {"popsize": 5, "maxiter": 5})):
            red = toolbox.reduce_model(e.system, r, numerator=numerator, max_units=8, **opts)
            assert red.nstates == r, (name, numerator, red.nstates)


@pytest.mark.parametrize("name", ["integrator_drive", "unstable", "delay_pade"])
def test_transfer_function_input_gives_order_poles(name):
    e = SUITE[name]
    tf = control.tf(e.system)
    for method in METHODS:
        red = toolbox.reduce_model(tf, e.orders[1], method=method)
        assert isinstance(red, control.TransferFunction)
        assert len(red.den[0][0]) - 1 == e.orders[1], (name, method)


@pytest.mark.parametrize("name", list(SUITE))
def test_ls_refine_never_worse_than_bt_and_spa(name):
    e = SUITE[name]
    r = e.orders[0]
    t = np.linspace(0.0, 5.0 / _slowest_decay(e.system), 2001)
    # the guarantee holds for any hierarchy: the pre-clustering stage keeps the test fast
    ref = toolbox.reduce_model(e.system, r, numerator="ls", refine=True, t=t, max_units=8)
    assert ref.nstates == r
    best = min(step_mse(e.system, toolbox.reduce_model(e.system, r, method=m), t)
               for m in ("bt", "spa"))
    assert step_mse(e.system, ref, t) <= best * (1 + 1e-9)


def _slowest_decay(g: control.StateSpace) -> float:
    decay = -g.poles().real
    return float(decay[decay > 1e-9 * np.maximum(1, np.abs(g.poles()))].min())
