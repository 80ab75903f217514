"""Unstable plants: the unstable (and imaginary-axis) poles are kept exactly and the stable
part is reduced, so the reduced model approximates the plant itself; the LQR closed loop is
reduced only when asked for."""

from __future__ import annotations

import control
import numpy as np
import pytest

from toolbox import reduce_model
from toolbox.mor.timedomain import step_response

# 1 / ((s - 1)(s + 2)(s + 3)): G(0) = 1 / (-1 * 2 * 3) = -1/6.
PLANT = control.tf([1], np.poly([1.0, -2.0, -3.0]))


def _unstable(sys) -> np.ndarray:
    p = control.ss(sys).poles()
    return np.sort(p[p.real > 0].real)


@pytest.mark.parametrize("kw", [{}, {"numerator": "ls"}, {"numerator": "ls", "refine": True},
                                {"numerator": "ga", "popsize": 5, "maxiter": 5},
                                {"method": "euclid"}])
def test_the_unstable_pole_is_kept_exactly_and_the_dc_gain_is_the_plants(kw):
    red, info = reduce_model(PLANT, 2, full_output=True, **kw)
    assert control.ss(red).nstates == 2
    np.testing.assert_allclose(_unstable(red), [1.0], rtol=1e-9)
    assert info.stabilizing_gain is None
    np.testing.assert_allclose(info.kept_poles.real, [1.0], rtol=1e-9)
    # DC gain: within 10 % of the plant's -1/6 (BT gives -0.173, the LQR loop +0.164).
    assert abs(float(control.dcgain(red)) + 1 / 6) < 0.1 / 6


def test_pade_keeps_the_dc_gain_exactly_and_bt_keeps_the_pole_too():
    red = reduce_model(PLANT, 2)
    assert abs(float(control.dcgain(red)) + 1 / 6) < 1e-12  # moments of the stable part
    bt = reduce_model(PLANT, 2, method="bt")
    np.testing.assert_allclose(_unstable(bt), _unstable(red), rtol=1e-9)


def test_stable_part_error_is_the_whole_error():
    """The kept part is exact, so the model's error is that of its stable part: the same
    number as reducing the stable part alone (residues at -2 and -3: -1/3 and 1/4)."""
    stable = control.tf([-1 / 3], [1, 2]) + control.tf([1 / 4], [1, 3])
    t = np.linspace(0, 2.5, 2001)
    red = reduce_model(PLANT, 2, numerator="ls", t=t)
    red_s = reduce_model(stable, 1, numerator="ls", t=t)
    unstable = control.ss(control.tf([1 / 12], [1, -1]))
    y = step_response(*(np.asarray(getattr(control.ss(PLANT), k)) for k in "ABCD"), t)
    both = control.parallel(control.ss(red_s), unstable)
    e_red = step_response(*(np.asarray(getattr(control.ss(red), k)) for k in "ABCD"), t) - y
    e_both = step_response(*(np.asarray(getattr(both, k)) for k in "ABCD"), t) - y
    np.testing.assert_allclose(e_red, e_both, atol=1e-9)


def test_lqr_closed_loop_only_on_request():
    red, info = reduce_model(PLANT, 2, stabilize="lqr", full_output=True)
    assert info.stabilizing_gain is not None and np.all(control.ss(red).poles().real < 0)
    ss = control.ss(PLANT)
    K = control.place(ss.A, ss.B, [-1.0, -2.0, -4.0])
    red_k, info_k = reduce_model(ss, 2, stabilize=K, full_output=True)
    np.testing.assert_array_equal(info_k.stabilizing_gain, K)
    # The loop's DC gain C (BK - A)^-1 B is kept by the Pade numerator.
    loop = control.ss(ss.A - ss.B @ K, ss.B, ss.C, ss.D)
    assert abs(float(control.dcgain(red_k)) - float(control.dcgain(loop))) < 1e-10


def test_mimo_unstable_plant_keeps_its_pole_with_order_states():
    rng = np.random.default_rng(1)
    A = np.diag([0.5, -1.0, -2.0, -4.0, -7.0])
    B, C = rng.normal(size=(5, 2)), rng.normal(size=(2, 5))
    plant = control.ss(A, B, C, np.zeros((2, 2)))
    for kw in ({}, {"numerator": "ls"}):
        red = reduce_model(plant, 3, **kw)
        assert red.nstates == 3
        np.testing.assert_allclose(_unstable(red), [0.5], rtol=1e-9)


def test_integrator_and_unstable_pole_both_kept_and_counted():
    plant = control.ss(control.tf([1, 4], np.poly([0.0, 2.0, -1.0, -5.0, -9.0])))
    red = reduce_model(plant, 3, numerator="ls")
    p = np.sort_complex(red.poles())
    assert red.nstates == 3
    assert np.min(np.abs(p)) < 1e-9 and np.any(np.abs(p - 2.0) < 1e-9)
    with pytest.raises(ValueError, match="must exceed the 2 unstable or imaginary-axis"):
        reduce_model(plant, 2)


def test_all_poles_on_the_axis_is_a_clear_error():
    with pytest.raises(ValueError, match="all 4 poles are unstable or on the imaginary axis"):
        reduce_model(control.tf([1], [1, 0, 5, 0, 4]), 2)  # poles +/- j, +/- 2j
