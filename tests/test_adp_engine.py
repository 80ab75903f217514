"""The on-line learners' one source: the compiled loops against closed forms and the eager run.

Each learner's cycles are written once (``toolbox/adp/<learner>.py``) and run compiled
(:mod:`toolbox.adp.engine_casadi`, the default) or eagerly on torch. References: the closed-form
update of a quadratic critic (its gradient is the vector of input monomials), central
differences of a compiled loss, and the eager run of the same source (the glue: flattening,
chunking, per-run early exit, mapping over the runs). The critics' fixed points against the
discounted Riccati solution are ``tests/test_adp_lq.py`` (on the compiled engine, the default).
"""

from __future__ import annotations

import argparse
import shutil

import casadi as ca
import numpy as np
import pytest
import torch

from toolbox.adp import make_agent, runner, tasks
from toolbox.adp.common import eager_loop, td_cycle
from toolbox.adp.engine_casadi import CompiledLoop
from toolbox.adp.noise import Noise
from toolbox.nets import Quadratic
from toolbox.xp import CASADI

D = torch.float64

CASES = {
    "adhdp": ("adhdp", "cartpole", {}),
    "nshdp-n3": ("nshdp", "cartpole", {"lam": 0.5, "n_steps": 3}),
    "grhdp-next-prev": ("grhdp", "cartpole", {"goal_side": "next", "internal_reward": "prev"}),
    "hdp": ("hdp", "cartpole", {}),
    "hdp-lambda": ("hdp-lambda", "cartpole", {"window": 5}),
    "hdp-lq": ("hdp", "lq2", {"approximator": "lq"}),
    "grhdp-lq": ("grhdp", "lq2", {"approximator": "lq"}),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_compiled_and_eager_engines_run_the_same_source(case):
    algo, plant, options = CASES[case]
    out = {}
    for engine in ("casadi", "torch"):
        task = tasks.make(plant)
        agent = make_agent(algo, task, runs=3, seed=1, engine=engine, **options)
        res = runner.train(agent, task, runs=3, seed=1, noise=Noise.parse("sensor:0.05"),
                           max_steps=12, success_steps=20, max_trials=50, progress_bar=False)
        out[engine] = agent.state_dict(), res
    a, b = out["casadi"][0], out["torch"][0]
    gap = max(float((a[n][k] - b[n][k]).abs().max() / (1 + b[n][k].abs().max()))
              for n in a for k in a[n] if a[n][k].numel())
    assert gap < 1e-10, gap
    assert np.array_equal(out["casadi"][1].trials, out["torch"][1].trials)


def test_compiled_td_cycle_is_the_closed_form_update_of_a_quadratic_critic():
    # J(x) = w . phi(x), phi the monomials x_i x_j (i <= j): one cycle moves w by
    # lr e phi(x_prev), e = alpha live J(x_next) - J(x_prev) + r, while e^2 / 2 > tol
    q = Quadratic(1, 2)
    rng = np.random.default_rng(0)
    runs, alpha, lr, tol = 4, 0.9, 0.05, 1e-3
    w = rng.normal(size=(runs, 1, 3))
    x_prev, x_next = rng.normal(size=(runs, 1, 2)), rng.normal(size=(runs, 1, 2))
    reward, live = rng.normal(size=(runs, 1, 1)), np.array([1.0, 0.0, 1.0, 1.0])[:, None, None]
    data = [torch.tensor(v) for v in (x_prev, x_next, reward, live, np.full((runs, 1, 1), lr))]

    def cycle(ns, w, d):
        return td_cycle(ns, q, w, d, alpha, tol)

    def phi(x):
        return np.stack([x[..., 0] ** 2, x[..., 0] * x[..., 1], x[..., 1] ** 2], -1)

    loop = CompiledLoop(cycle, 3, [(1, 2), (1, 2), (1, 1), (1, 1), (1, 1)], cycles=7, chunk=3)
    go = torch.tensor([True, True, False, True])
    got = loop.run(torch.tensor(w), data, go).numpy()
    ref = w.copy()
    for r in range(runs):
        for _ in range(7 if go[r] else 0):
            e = (alpha * live[r] * (ref[r] * phi(x_next[r])).sum()
                 - (ref[r] * phi(x_prev[r])).sum() + reward[r])
            if 0.5 * e.item() ** 2 <= tol:
                break
            ref[r] = ref[r] + lr * e * phi(x_prev[r])
    np.testing.assert_allclose(got, ref, rtol=1e-12, atol=1e-14)
    assert np.array_equal(got[2], w[2])  # not a candidate: untouched
    eager = eager_loop(cycle, torch.tensor(w), data, go, 7).numpy()
    np.testing.assert_allclose(eager, ref, rtol=1e-12, atol=1e-14)


def test_compiled_actor_gradient_against_central_differences():
    # the ADHDP actor's step is -lr dE_a/dw_a, E_a = (J(x, A(x)) - U_c)^2 / 2 through the critic
    agent = make_agent("adhdp", tasks.make("cartpole"), runs=1, seed=0, actor_tol=0.0)
    wc = agent.row("critic")[0].numpy()
    wa = agent.row("actor")[0].numpy()
    obs = np.array([[0.3, -0.2, 0.5, 0.1]])
    w = ca.SX.sym("w", 1, wa.shape[1])
    lr = 0.1
    w_next, _ = agent.actor_cycle(CASADI, w, [ca.DM(obs), ca.DM(wc), ca.DM(lr)])
    critic, actor = agent.nets["critic"], agent.nets["actor"]
    e = critic.apply(CASADI, ca.DM(wc), ca.horzcat(ca.DM(obs), actor.apply(CASADI, w, ca.DM(obs))))
    step = ca.Function("step", [w], [w_next])
    loss = ca.Function("loss", [w], [0.5 * e * e])
    grad = (wa - np.array(step(wa))) / lr
    eps = 1e-6
    for i in range(wa.shape[1]):
        wp, wm = wa.copy(), wa.copy()
        wp[0, i] += eps
        wm[0, i] -= eps
        fd = (float(loss(wp)) - float(loss(wm))) / (2 * eps)
        assert grad[0, i] == pytest.approx(fd, rel=1e-5, abs=1e-10)


@pytest.mark.skipif(shutil.which("gcc") is None, reason="no C compiler on this machine")
def test_the_cycle_compiled_to_c_gives_the_virtual_machines_numbers():
    # reference: CasADi's SX virtual machine on the same cycle, the same data
    agent = make_agent("nshdp", tasks.make("cartpole"), runs=1, seed=2)
    gen = torch.Generator().manual_seed(3)
    runs = 5
    data = [torch.rand(runs, 1, 4, generator=gen, dtype=D) * 2 - 1,
            agent.row("critic").expand(runs, -1, -1), agent.row("critic_lambda").expand(runs, -1, -1),
            torch.full((runs, 1, 1), 0.3, dtype=D)]
    w = agent.row("actor").expand(runs, -1, -1) + 0.1 * torch.rand(runs, 1, 30, generator=gen,
                                                                   dtype=D)
    loop = CompiledLoop(agent.actor_cycle, 30, [(1, 4), (1, 36), (1, 36), (1, 1)], cycles=100)
    go = torch.tensor([True, True, False, True, True])
    vm = loop.run(w, data, go)
    loop.compile_native()
    assert loop.native
    np.testing.assert_array_equal(loop.run(w, data, go).numpy(), vm.numpy())
    assert not torch.equal(vm, w)


def test_an_unknown_engine_is_refused():
    with pytest.raises(ValueError, match="engine='cuda' is not known; allowed: casadi, torch"):
        make_agent("nshdp", tasks.make("cartpole"), runs=1, seed=0, engine="cuda")


def test_the_command_line_passes_the_engine_to_every_learner():
    from toolbox.adp.cli import config_options, sweep_cells

    ns = argparse.Namespace(algo="hdp-lambda", lam=None, gamma=None, lr_critic=None,
                            lr_actor=None, engine="torch")
    assert config_options(ns) == {"engine": "torch"}
    sweep = argparse.Namespace(plant="cartpole", algos="adhdp,nshdp", noise=["none"], seeds="0",
                               lam=None, runs=2, success_steps=50, max_trials=5, max_steps=None,
                               engine="casadi")
    assert [c.options for c in sweep_cells(sweep)] == [{"engine": "casadi"},
                                                       {"lam": 0.95, "engine": "casadi"}]
    with pytest.raises(ValueError, match="--engine 'cuda' is not known"):
        config_options(argparse.Namespace(algo="adhdp", lam=None, gamma=None, lr_critic=None,
                                          lr_actor=None, engine="cuda"))
