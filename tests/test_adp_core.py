"""HDP family: networks, plant, lambda-returns, noise, batching, faults, CLI (references inline)."""

from __future__ import annotations

import argparse
import json

import casadi as ca
import numpy as np
import pytest
import torch
from toolbox.models import cartpole

from toolbox.adp import ALGORITHMS, io, make_agent, runner, tasks
from toolbox.adp.noise import Noise
from toolbox.adp.returns import lambda_returns
from toolbox.adp.tasks import cartpole_step_torch
from toolbox.nets import BatchedMLP, Quadratic
from toolbox.train_cli import register
from toolbox.xp import CASADI

D = torch.float64


@pytest.mark.parametrize("shortcut,hidden,out,bias,slope",
                         [(False, 6, "tanh", True, 1.0), (True, 6, "linear", True, 1.0),
                          (True, 0, "linear", True, 1.0), (False, 6, "tanh", False, 0.5)])
def test_mlp_one_source_torch_and_casadi_and_finite_differences(shortcut, hidden, out, bias,
                                                                 slope):
    # reference: the same forward traced by CasADi per run, and central differences of it
    net = BatchedMLP(3, 5, hidden, 2, shortcut=shortcut, out=out, bias=bias, slope=slope,
                     generator=torch.Generator().manual_seed(1))
    params = net.init_params()
    x = torch.randn(3, 4, 5, dtype=D, generator=torch.Generator().manual_seed(2))
    y = net.forward(params, x)[0]
    rows = net.flat(params)
    w = ca.SX.sym("w", 1, net.n_weights)
    xs = ca.SX.sym("x", 4, 5)
    ys = net.apply(CASADI, w, xs)
    loss = ca.sum1(ca.sum2(ys * ys))
    fun = ca.Function("f", [w, xs], [ys, loss, CASADI.gradient(loss, w)])
    for r in range(3):
        yc, _, gc = (np.array(v) for v in fun(rows[r].numpy(), x[r].numpy()))
        np.testing.assert_allclose(yc, y[r].numpy(), rtol=1e-13, atol=1e-14)
        w0, eps = rows[r].numpy(), 1e-6
        for i in (0, net.n_weights // 2, net.n_weights - 1):
            wp, wm = w0.copy(), w0.copy()
            wp[0, i] += eps
            wm[0, i] -= eps
            fd = (float(fun(wp, x[r].numpy())[1]) - float(fun(wm, x[r].numpy())[1])) / (2 * eps)
            assert gc[0, i] == pytest.approx(fd, rel=1e-6, abs=1e-9)
    # autograd through the torch forward gives the same gradient
    pw = {k: v.clone().requires_grad_() for k, v in params.items()}
    yt = net.forward(pw, x)[0]
    auto = torch.autograd.grad((yt * yt).sum(), [pw["W1"], pw["W2"]], allow_unused=True)
    auto = [torch.zeros_like(pw[k]) if a is None else a for k, a in zip(("W1", "W2"), auto)]
    for r in range(3):
        np.testing.assert_allclose(net.flat(dict(zip(("W1", "W2"), auto)))[r].numpy(),
                                   np.array(fun(rows[r].numpy(), x[r].numpy())[2]), atol=1e-12)


def test_quadratic_is_the_form_of_its_matrix_in_both_namespaces():
    q = Quadratic(2, 3, linear=True, init=1.0, generator=torch.Generator().manual_seed(0))
    params = q.init_params()
    x = torch.randn(2, 7, 3, dtype=D, generator=torch.Generator().manual_seed(1))
    y = q.forward(params, x)[0]
    xa = torch.cat([x, torch.ones(2, 7, 1, dtype=D)], -1)
    s = q.matrix(params)
    assert torch.allclose(y[..., 0], torch.einsum("rbi,rij,rbj->rb", xa, s, xa))
    yc = q.apply(CASADI, ca.DM(q.flat(params)[1].numpy()), ca.DM(x[1].numpy()))
    np.testing.assert_allclose(np.array(ca.evalf(yc)), y[1].numpy(), rtol=1e-13)
    # d(x'Sx)/dS_ij = x_i x_j (twice off the diagonal, where w_ij is S_ij + S_ji)
    w = ca.SX.sym("w", 1, q.n_weights)
    g = ca.Function("g", [w], [CASADI.gradient(ca.sum1(q.apply(CASADI, w, ca.DM(x[0].numpy()))),
                                               w)])
    outer = torch.einsum("bi,bj->ij", xa[0], xa[0])
    iu = torch.triu_indices(4, 4)
    np.testing.assert_allclose(np.array(g(q.flat(params)[0].numpy()))[0],
                               outer[iu[0], iu[1]].numpy(), rtol=1e-12)


@pytest.mark.parametrize("integrator", ["euler", "rk4"])
def test_torch_cartpole_matches_numpy_twin(integrator):
    rng = np.random.default_rng(0)
    x = rng.uniform(-1, 1, (50, 4)) * [2.0, 0.2, 1.5, 2.0]
    force = rng.uniform(-10, 10, 50)
    mine = cartpole_step_torch(torch.tensor(x), torch.tensor(force), integrator=integrator)
    if integrator == "euler":
        ref = np.stack([cartpole.euler_step(xi, np.array([f])) for xi, f in zip(x, force)])
    else:
        ref = np.stack([cartpole.rk4_step(xi, np.array([f]), 0.02) for xi, f in zip(x, force)])
    assert np.abs(mine.numpy() - ref).max() < 1e-12


def test_lambda_returns_closed_forms():
    gamma, lam = 0.9, 0.7
    r = torch.tensor([[0.1, 0.2, 0.3, 0.4]], dtype=D)
    v = torch.tensor([[1.0, 2.0, 3.0, 4.0]], dtype=D)
    never = torch.zeros(1, 4, dtype=torch.bool)
    out = lambda_returns(r, v, never, torch.tensor([4]), gamma, lam)[0].numpy()
    # explicit truncated lambda-return of step 0: weighted n-step returns (Sutton & Barto 12.3)
    g = [r[0, 0] + gamma * v[0, 0],
         r[0, 0] + gamma * r[0, 1] + gamma**2 * v[0, 1],
         r[0, 0] + gamma * r[0, 1] + gamma**2 * r[0, 2] + gamma**3 * v[0, 2],
         sum(gamma**k * r[0, k] for k in range(4)) + gamma**4 * v[0, 3]]
    expected = (1 - lam) * (g[0] + lam * g[1] + lam**2 * g[2]) + lam**3 * g[3]
    assert out[0] == pytest.approx(float(expected), abs=1e-12)
    assert out[3] == pytest.approx(0.4 + 0.9 * 4.0)  # the last step bootstraps fully
    failed = torch.tensor([[False, True, False, False]])
    out = lambda_returns(r, v, failed, torch.tensor([2]), gamma, lam)[0].numpy()
    assert out[1] == pytest.approx(0.2) and out[2:].tolist() == [0.0, 0.0]


@pytest.mark.parametrize("spec,word", [("actuator:-0.1", "level"), ("sensr:0.1", "KIND"),
                                       ("sensor:0.1,sensor:0.2", "twice")])
def test_bad_noise_specs_are_refused(spec, word):
    with pytest.raises(ValueError, match=word):
        Noise.parse(spec)


def test_sensor_noise_has_the_stated_spread():
    g = torch.Generator().manual_seed(0)
    obs = Noise(sensor_gauss=0.1).observe(torch.ones(20000, 4, dtype=D), g)
    assert float(obs.var()) == pytest.approx(0.1, rel=0.05)  # relative Gaussian, variance 0.1


@pytest.mark.parametrize("algo", list(ALGORITHMS))
def test_tiny_end_to_end_is_reproducible_and_batched_runs_are_independent(algo):
    task = tasks.make("cartpole")

    def run(runs):
        agent = make_agent(algo, task, runs=runs, seed=7)
        res = runner.train(agent, task, runs=runs, seed=3, success_steps=20, max_trials=3)
        return res, agent

    a, agent_a = run(2)
    b, _ = run(2)
    assert a.trials.tolist() == b.trials.tolist() and a.trial_steps == b.trial_steps
    # the batch runs as long as its longest run: the sum of that run's trial lengths
    assert all(1 <= t <= 3 for t in a.trials) and a.steps == max(map(sum, a.trial_steps))
    assert not a.diverged.any()
    assert all(torch.isfinite(w).all() for p in agent_a.state_dict().values() for w in p.values())


def test_adhdp_learns_to_balance_with_si_and_wang_settings():
    # Si & Wang's cycles, tolerances, rates and bias-free bipolar-sigmoid networks. Measured with
    # these seeds: 8 of 8 runs balance 200 steps within 20 trials (trials 6, 1, 4, 18, 1, 4, 3, 2);
    # the same agent with biases (the earlier default) balances 0 of 8 (every trial ~10 steps).
    task = tasks.make("cartpole")
    agent = make_agent("adhdp", task, runs=8, seed=0)
    res = runner.train(agent, task, runs=8, seed=0, success_steps=200, max_trials=20)
    assert int(res.success.sum()) >= 6 and not res.diverged.any()


def test_a_diverging_run_is_counted_and_the_others_go_on():
    task = tasks.make("cartpole")
    agent = make_agent("adhdp", task, runs=3, seed=0)
    ref = make_agent("adhdp", task, runs=3, seed=0)
    agent.params["critic"]["W2"][1] = float("nan")
    res = runner.train(agent, task, runs=3, seed=0, success_steps=30, max_trials=3)
    good = runner.train(ref, task, runs=3, seed=0, success_steps=30, max_trials=3)
    assert res.diverged.tolist() == [False, True, False]
    assert not res.success[1]
    assert res.trial_steps[0] == good.trial_steps[0] and res.trial_steps[2] == good.trial_steps[2]


def _cli(argv):
    parser = argparse.ArgumentParser()
    register(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(argv)
    return args.func(args)


@pytest.mark.parametrize("argv,word", [
    (["--algo", "nshdp", "--lambda", "1.2"], "--lambda"),
    (["--algo", "adhdp", "--lambda", "0.5"], "does not apply"),
    (["--algo", "hdp", "--gamma", "0"], "--gamma"),
    (["--algo", "grhdp", "--lr-actor", "-0.1"], "--lr-actor"),
    (["--algo", "adhdp", "--noise", "sensor:1.5"], "level"),
])
def test_cli_refuses_bad_input_naming_the_argument(argv, word):
    with pytest.raises(ValueError, match=word):
        _cli(["train", "cartpole", *argv])


def test_cli_train_json_save_and_evaluate_reproduce(tmp_path, capsys):
    folder = tmp_path / "agent"
    assert _cli(["train", "cartpole", "--algo", "hdp-lambda", "--runs", "2", "--max-trials", "3",
                 "--success-steps", "40", "--json", "--save", str(folder)]) == 0
    report = json.loads(capsys.readouterr().out)
    assert set(report) >= {"success_rate", "mean_trials", "std_trials", "runs", "wall_s", "trials"}
    assert report["runs"] == 2 and len(report["trials"]) == 2
    agent, task, _ = io.load(folder)
    first = io.evaluate(agent, task, steps=40, seed=5)
    assert _cli(["evaluate", str(folder), "--json", "--seed", "5"]) == 0
    assert json.loads(capsys.readouterr().out)["steps_up"] == first["steps_up"]
