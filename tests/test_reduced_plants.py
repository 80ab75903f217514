"""The reduced-plants pipelines (fast mode) held to references computed in the same test.

References: the full model's own step and impulse responses (amplitude bounds), balanced
truncation computed alongside (the baseline each HC-PE claim is compared with), the full
linear model for the MuJoCo runs (small-angle agreement), Hankel-singular-value bounds for the
building reductions, and the linear closed loop for the MuJoCo building.
"""

from __future__ import annotations

import os

import numpy as np
import pytest

os.environ.setdefault("MUJOCO_GL", "disable")

from toolbox.experiments import reduced_plants as rp


@pytest.fixture(scope="module")
def pendulum(tmp_path_factory):
    return rp.run_pendulum(str(tmp_path_factory.mktemp("pendulum")), fast=True)


@pytest.fixture(scope="module")
def building(tmp_path_factory):
    return rp.run_building(str(tmp_path_factory.mktemp("building")), fast=True)


def test_pendulum_poles_table2_unstable_open_stable_closed(pendulum):
    open_p = np.asarray(pendulum.numbers["pendulum_open_loop_poles"])
    closed = np.asarray(pendulum.numbers["pendulum_closed_loop_poles"])
    assert open_p.size == closed.size == 8
    assert int(np.sum(open_p.real > 1e-6)) == 3 and np.all(closed.real < 0)
    assert "| 8 |" in pendulum.tables["pendulum_poles"]


def test_pendulum_per_output_step_mse_bounded_and_compared_with_bt(pendulum):
    mse = pendulum.numbers["pendulum_step_mse_per_output"]
    mean_square = np.asarray(pendulum.numbers["pendulum_step_mean_square"])
    assert set(mse) == set(rp.METHODS)
    best, bt = np.asarray(mse["hcpe-ls-refine"]), np.asarray(mse["bt"])
    # cart: within 2 % RMS of the unit step, and an order of magnitude better than BT
    assert best[0] < (0.02 * np.sqrt(mean_square[0])) ** 2 and best[0] < 0.1 * bt[0]
    # every output: better than predicting zero, and better than BT on the first link
    assert np.all(best < mean_square) and best[1] < bt[1]
    # the seed's HC-PE-PA at order 3 with its improved modified cluster centre (the default,
    # toolbox/mor/centres.py): the cart within 10 % of the unit step (IDM centres: about half)
    assert np.asarray(mse["hcpe-pade"])[0] < 0.1


def test_pendulum_impulse_and_mass_change(pendulum):
    imp = pendulum.numbers["pendulum_impulse_mse_per_output"]
    mj = np.asarray(imp["MuJoCo (nonlinear)"])
    mean_square = np.asarray(pendulum.numbers["pendulum_impulse_mean_square"])
    assert np.all(mj < 1e-2 * mean_square)  # MuJoCo = the linear model for a 0.5 N s kick
    mass = pendulum.numbers["pendulum_mass_change"]
    assert mass["stable"]
    change = np.asarray(mass["step_mse_per_output"]["old full model (8)"])
    assert change[0] < 1e-3  # the cart loop is robust to +30 % link mass
    # the old reduced model predicts the new plant about as well as the old one
    old, new = (np.asarray(pendulum.numbers["pendulum_step_mse_per_output"]["hcpe-ls-refine"]),
                np.asarray(mass["step_mse_per_output"]["hcpe-ls-refine"]))
    assert np.all(new < 2 * old + change)


def test_pendulum_mujoco_tracks_the_setpoints_as_the_linear_model_predicts(pendulum):
    track = pendulum.numbers["pendulum_mujoco_tracking"]
    for s in (4.0, 6.0):
        run = track[f"step {s:g}"]
        assert run["upright"] and run["final_error"] < 1e-3 * s
        assert run["rms_cart_error"]["full linear"] < 0.02 * s
    shaped = track["shaped 10"]
    assert shaped["upright"] and shaped["final_error"] < 1e-3 * 10
    assert shaped["rms_cart_error"]["hcpe-ls-refine"] < 0.01 * 10


def test_servo_on_the_reduced_model_stabilises_full_and_mujoco(pendulum):
    servo = pendulum.numbers["pendulum_servo"]["hcpe-ls-refine"]
    assert servo["full_linear_stable"] and servo["keeps_mujoco_upright"]
    red, full = servo["step_metrics"]["reduced"], servo["step_metrics"]["full linear"]
    mj = servo["step_metrics"]["MuJoCo 4"]
    assert abs(full["rise_time"] - red["rise_time"]) < 0.15 * red["rise_time"]
    assert abs(mj["rise_time"] - full["rise_time"]) < 0.05 * full["rise_time"]
    for k, v in pendulum.numbers["pendulum_servo"].items():  # verdicts are computed, not set
        assert v["full_linear_stable"] == (v["full_linear_max_real_pole"] < 0), k


def test_building_reductions_respect_hankel_bounds(building):
    hsv = np.asarray(building.numbers["building_hankel_singular_values"])
    rows = {r["method"]: r for r in building.numbers["building_sweep"]}
    r = rp.BUILDING_LQR_ORDER
    for method in ("bt", "spa"):
        assert hsv[r] * (1 - 1e-6) <= rows[method]["hinf"] <= 2 * hsv[r:].sum()
    assert rows["hcpe-pade"]["hinf"] >= hsv[r] * (1 - 1e-6)
    assert all(row["stable"] for row in rows.values())


def test_building_lqr_reduced_vs_full_on_linear_and_mujoco(building):
    lq = building.numbers["building_lqr"]
    openl, full = lq["open loop"], lq["full LQR (state feedback)"]
    assert full["stable_full_linear"]
    for entry in lq.values():  # MuJoCo's building is linear: the two runs agree
        a, b = entry["full_linear"], entry["mujoco"]
        assert abs(a["peak_drift"] - b["peak_drift"]) < 0.02 * a["peak_drift"]
    assert full["full_linear"]["rms_velocity"] < 0.9 * openl["full_linear"]["rms_velocity"]
    assert full["mujoco"]["peak_force"] <= 2.0e6 * (1 + 1e-9)  # inside the actuator range
    red = lq[f"hcpe-pade order-{rp.BUILDING_LQR_ORDER} LQG"]
    assert red["stable_full_linear"] and red["mujoco_decays"]
    assert red["mujoco"]["rms_velocity"] < openl["mujoco"]["rms_velocity"]
