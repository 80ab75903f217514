"""The CasADi engine of the on-line learners against the torch engine.

Reference: the torch agents (``tests/test_adp_nets.py`` holds their backward passes against
autograd, ``tests/test_adp_lq.py`` their fixed points against the Riccati solution). The CasADi
engine computes the same updates in another order, so the two must agree to rounding.

Two checks. (1) Lock-step: a twin agent drives the runner with the torch agent's actions and
gives every transition to both engines; after each step the CasADi weights are compared with the
torch weights and then reset to them, so rounding cannot grow through the learner's chaotic
dynamics and every step is a fresh comparison from the same weights (failures, trial restarts,
noise and the learning-rate schedule included). (2) Free-running from the same seed for a short
budget: the same weights and the same trial counts.
"""

from __future__ import annotations

import copy
import dataclasses

import numpy as np
import pytest
import torch

from toolbox.adp import make_agent, runner, tasks
from toolbox.adp.engine_casadi import make_cycles
from toolbox.adp.noise import Noise

CASES = {
    "adhdp": {},
    "adhdp-shortcut-bias": {"shortcut": True, "bias": True},
    "nshdp": {"lam": 0.95},
    "nshdp-n3": {"lam": 0.5, "n_steps": 3},
    "grhdp": {},
    "grhdp-next-prev": {"goal_side": "next", "internal_reward": "prev"},
}


def algo_of(case: str) -> str:
    return case.split("-")[0]


class Twin:
    """Acts as the torch agent; learns with both engines, compares, then resyncs."""

    def __init__(self, agent, algo: str):
        self.torch = agent
        self.casadi = copy.deepcopy(agent)
        self.casadi.config = dataclasses.replace(agent.config, engine="casadi")
        self.casadi.cycles = make_cycles(algo, self.casadi)
        self.worst = 0.0
        self.compared = 0

    def act(self, obs):
        return self.torch.act(obs)

    def learn(self, *args):
        self.torch.learn(*(a.clone() for a in args))
        self.casadi.learn(*(a.clone() for a in args))
        for name, weights in self.torch.params.items():
            for key, w in weights.items():
                other = self.casadi.params[name][key]
                ok = torch.isfinite(w)
                scale = max(1.0, float(w[ok].abs().max()) if bool(ok.any()) else 1.0)
                self.worst = max(self.worst, float((other[ok] - w[ok]).abs().max()) / scale
                                 if bool(ok.any()) else 0.0)
                other.copy_(w)
        for key in ("steps", "count"):
            if hasattr(self.torch, key):
                setattr(self.casadi, key, getattr(self.torch, key).clone())
        if hasattr(self.torch, "buf"):
            self.casadi.buf = {k: v.clone() for k, v in self.torch.buf.items()}
        self.compared += 1

    def healthy(self):
        return self.torch.healthy()

    def freeze(self, mask):
        self.torch.freeze(mask)
        self.casadi.freeze(mask)


@pytest.mark.parametrize("case", sorted(CASES))
def test_every_step_matches_the_torch_engine_from_the_same_weights(case):
    algo = algo_of(case)
    task = tasks.make("cartpole")
    agent = make_agent(algo, task, runs=8, seed=3, **CASES[case])
    twin = Twin(agent, algo)
    runner.train(twin, task, runs=8, seed=3, noise=Noise.parse("sensor:0.05"), max_steps=150,
                 success_steps=100, max_trials=200, progress_bar=False)
    assert twin.compared > 100, twin.compared
    assert twin.worst < 1e-11


@pytest.mark.parametrize("algo", ["adhdp", "nshdp", "grhdp"])
def test_free_running_engines_agree_over_a_short_budget(algo):
    out = {}
    for engine in ("torch", "casadi"):
        task = tasks.make("cartpole")
        agent = make_agent(algo, task, runs=6, seed=0, engine=engine)
        res = runner.train(agent, task, runs=6, seed=0, max_steps=100, progress_bar=False)
        out[engine] = (agent.state_dict(), res)
    a, b = out["torch"][0], out["casadi"][0]
    gap = max(float((a[n][k] - b[n][k]).abs().max()) for n in a for k in a[n])
    assert gap < 1e-12
    assert np.array_equal(out["torch"][1].trials, out["casadi"][1].trials)


def test_an_engine_the_config_cannot_run_is_refused():
    task = tasks.make("lq2")
    with pytest.raises(ValueError, match="engine='casadi' runs approximator='mlp' only"):
        make_agent("adhdp", task, runs=1, seed=0, approximator="lq", engine="casadi")
    with pytest.raises(ValueError, match="engine='cuda' is not known; allowed: torch, casadi"):
        make_agent("nshdp", tasks.make("cartpole"), runs=1, seed=0, engine="cuda")


def test_the_command_line_refuses_the_engine_where_it_does_not_apply():
    import argparse

    from toolbox.adp.cli import config_options, sweep_cells

    ns = argparse.Namespace(algo="hdp-lambda", lam=None, gamma=None, lr_critic=None,
                            lr_actor=None, engine="casadi")
    with pytest.raises(ValueError, match="--engine casadi does not apply to --algo hdp-lambda"):
        config_options(ns)
    sweep = argparse.Namespace(plant="cartpole", algos="adhdp,nshdp", noise=["none"], seeds="0",
                               lam=None, runs=2, success_steps=50, max_trials=5, max_steps=None,
                               engine="casadi")
    assert [c.options for c in sweep_cells(sweep)] == [{"engine": "casadi"},
                                                       {"lam": 0.95, "engine": "casadi"}]
