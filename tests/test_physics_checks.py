"""Inputs checked for physics and size before any work (issue 16 item 3).

Plant parameters outside their physical ranges, in the analytic twin and the MJCF alike; the
sampling time of the discrete linearisation; sizes that cannot fit in memory; agents and
trainings that do not match.
"""

from __future__ import annotations

import re

import numpy as np
import pytest
import scipy.linalg
from toolbox.models import building, cartpole, diffdrive, nonlinear2, triple_pendulum

import toolbox
from toolbox.base import available_memory, tensor_bytes
from toolbox.sim.linearize import linearize_discrete
from toolbox.sim.loading import load_model, load_spec


@pytest.mark.parametrize("twin, name, value, allowed", [
    (cartpole, "l", -0.5, "> 0"),
    (cartpole, "m", 0.0, "> 0"),
    (cartpole, "mu_p", -1e-3, ">= 0"),
    (cartpole, "dt", -0.02, "> 0"),
    (building, "beta", -0.5, ">= 0"),
    (building, "k_x", -1e6, ">= 0"),
    (building, "floor_mass", -6e5, "> 0"),
    (diffdrive, "I_T", -5.0, "> 0"),
    (diffdrive, "F_v", -0.5, ">= 0"),
    (triple_pendulum, "l2", -0.4, "> 0"),
    (triple_pendulum, "damping", -1e-3, ">= 0"),
    (nonlinear2, "r", 0.0, "> 0"),
])
def test_a_twin_refuses_unphysical_parameters_naming_them(twin, name, value, allowed):
    message = rf"parameter {name}={re.escape(repr(value))} .*allowed: a number {allowed}"
    with pytest.raises(ValueError, match=message):
        twin.params(**{name: value})
    cls = type(twin.DEFAULT)
    with pytest.raises(ValueError, match=message):  # the constructor itself
        cls(**{name: value})


@pytest.mark.parametrize("plant, name, value", [
    ("cartpole", "l", -0.5), ("building", "beta", -0.5), ("building", "k_x", -1e6),
    ("triple_pendulum", "m1", -0.3),
])
def test_linearize_refuses_unphysical_parameters(plant, name, value):
    with pytest.raises(ValueError, match=rf"parameter {name}=.* is not allowed"):
        toolbox.linearize(plant, **{name: value})


def test_an_mjcf_model_refuses_negative_damping_and_stiffness(tmp_path):
    spec = load_spec("cartpole")
    spec.joint("theta").damping = [-0.5, 0.0, 0.0]
    path = tmp_path / "bad_cartpole.xml"
    path.write_text(spec.to_xml())
    with pytest.raises(ValueError, match="joint 'theta' has damping -0.5; allowed: >= 0"):
        load_model(path)
    model = load_model("cartpole")
    model.jnt_stiffness[1] = -5.0  # an MjModel handed over directly
    with pytest.raises(ValueError, match="joint 'theta' has stiffness -5; allowed: >= 0"):
        toolbox.linearize(model)


def test_the_discrete_linearisation_uses_dt():
    continuous = toolbox.linearize("cartpole")
    sys = linearize_discrete("cartpole", dt=0.05)
    assert sys.dt == 0.05
    # one RK4 step of a linear system is exp(A dt) to fifth order: the closed form
    np.testing.assert_allclose(sys.A, scipy.linalg.expm(continuous.A * 0.05), atol=1e-4)
    assert np.abs(linearize_discrete("cartpole").A - sys.A).max() > 0.1  # not the 0.01 s step
    with pytest.raises(ValueError, match="dt=-0.05 is not allowed; allowed: a finite number > 0"):
        linearize_discrete("cartpole", dt=-0.05)
    with pytest.raises(ValueError, match="dt=0.05 does not apply to the continuous"):
        toolbox.linearize("cartpole", dt=0.05)


def _estimate(message: str) -> float:
    number, unit = re.search(r"needs about ([\d.e+]+) (\w+) of memory", message).groups()
    return float(number) * {"B": 1, "KB": 1e3, "MB": 1e6, "GB": 1e9, "TB": 1e12}[unit]


def test_agents_too_big_for_memory_are_refused_with_the_estimate():
    from toolbox import adp, vgl
    from toolbox.adp import tasks as adp_tasks
    from toolbox.vgl import tasks as vgl_tasks

    runs = 10**9
    for family, task in ((adp, adp_tasks.make("cartpole")), (vgl, vgl_tasks.make("lq"))):
        algo = "adhdp" if family is adp else "vgl"
        with pytest.raises(ValueError, match=r"runs=1000000000 needs about .* \(estimate\)") as e:
            family.make_agent(algo, task, runs=runs, seed=0)
        # the estimate is a one-run agent's weights times the runs, computed here by hand
        one = family.make_agent(algo, task, runs=1, seed=0).state_dict()
        by_hand = runs * sum(w.numel() * w.element_size() for net in one.values()
                             for w in net.values())
        assert _estimate(str(e.value)) == pytest.approx(by_hand, rel=5e-3)
        assert family.make_agent(algo, task, runs=2000, seed=0).runs == 2000  # fits: built


def test_a_maze_too_big_for_memory_is_refused_with_the_estimate():
    from toolbox.mazes.grid import Maze

    with pytest.raises(ValueError, match=r"shape=\(100000, 100000\) needs about") as e:
        Maze((100_000, 100_000), start=(0, 0), goal=(1, 0))
    # 1e10 states: distances (int64) and 4 actions x (int64 + float64 + bool) tables
    assert _estimate(str(e.value)) == pytest.approx(1e10 * (8 + 4 * 17), rel=5e-3)
    assert _estimate(str(e.value)) > 0.8 * available_memory()
    assert tensor_bytes({"t": np.zeros((10, 4), dtype=np.int64)}) == 320


def test_runs_and_algorithms_are_refused_naming_them():
    from toolbox.adp import make_agent, make_config, runner, tasks

    task = tasks.make("cartpole")
    with pytest.raises(ValueError, match="runs=0 is not allowed; allowed: an integer > 0"):
        make_agent("adhdp", task, runs=0, seed=0)
    with pytest.raises(ValueError, match="'foo' is not known; allowed: adhdp, hdp"):
        make_config("foo")
    with pytest.raises(ValueError, match="'foo' is not known; allowed: adhdp, hdp"):
        make_agent("foo", task, runs=1, seed=0, config=make_config("adhdp"))
    agent = make_agent("adhdp", task, runs=4, seed=0)
    with pytest.raises(ValueError, match="runs=2 does not match the agent, which holds 4 runs"):
        runner.train(agent, task, runs=2, seed=0, success_steps=20, max_trials=2)
