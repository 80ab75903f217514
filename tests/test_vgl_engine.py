"""The CasADi engine (:mod:`toolbox.vgl.engine_casadi`) against the torch engine: from the same
initial weights and the same random stream, the same weights, learning curves, value gradients
and trajectories, to 1e-9 relative, for every supported network and algorithm; the command line's
``--engine``; and the refusals."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from toolbox.vgl import engine_casadi, io, make_agent, tasks
from toolbox.vgl.common import evaluate, train

RTOL = 1e-9


pytestmark = pytest.mark.usefixtures("one_torch_thread")


def _pair(algo: str, plant: str = "diffdrive", runs: int = 2, seed: int = 1, spread: float = 0.0,
          **options):
    agents = []
    for _ in range(2):
        task = tasks.make(plant, rho=0.5) if plant == "diffdrive" else tasks.make(plant)
        if spread:
            task.spread = spread
        agents.append(make_agent(algo, task, runs=runs, seed=seed, **options))
    return agents


def _close(a: np.ndarray, b: np.ndarray, what: str) -> float:
    """Largest difference relative to the largest magnitude (so near-zero entries do not make a
    relative error meaningless); asserts it is below :data:`RTOL`."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    assert a.shape == b.shape, what
    assert np.array_equal(np.isnan(a), np.isnan(b)), what
    ok = ~np.isnan(a)
    scale = max(float(np.max(np.abs(a[ok]))) if ok.any() else 0.0, 1e-300)
    err = float(np.max(np.abs(a[ok] - b[ok]))) / scale if ok.any() else 0.0
    assert err < RTOL, f"{what}: relative difference {err:.2e}"
    return err


def _compare(ta, ca_, rt, rc) -> float:
    worst = max(_close(rt.mse, rc.mse, "mse"), _close(rt.gradient, rc.gradient, "gradient"))
    np.testing.assert_array_equal(rt.diverged_at, rc.diverged_at)
    for key in ("x", "u"):
        worst = max(worst, _close(rt.first[key], rc.first[key], f"first {key}"),
                    _close(rt.last[key], rc.last[key], f"last {key}"))
    for net, weights in ta.params.items():
        for name, w in weights.items():
            worst = max(worst, _close(w.detach().numpy(),
                                      ca_.params[net][name].detach().numpy(), f"{net}.{name}"))
    assert ta.iterations_done == ca_.iterations_done
    assert torch.equal(ta.active, ca_.active)
    return worst


CASES = [(algo, net, theta) for algo in ("vgl", "snvgl")
         for net, theta in (("mlp", None), ("rnf", True), ("rnf", False), ("tsrnf", True),
                            ("tsrnf", False))]


@pytest.mark.parametrize("algo,net,theta", CASES)
def test_engines_agree_on_the_robot(algo, net, theta):
    """Three iterations of 15 steps (rho = 0.5: friction and disturbances matter), two runs."""
    options = {} if theta is None else {"net_options": {"theta": theta}}
    ta, tc = _pair(algo, net=net, lam=0.9, horizon=15, **options)
    rt = train(ta, 3, seed=4)
    rc = engine_casadi.train(tc, 3, seed=4)
    assert rt.summary()["diverged"] == 0
    _compare(ta, tc, rt, rc)


@pytest.mark.parametrize("algo,options", [
    ("dhp", {"net": "fnn"}),
    ("torque", {"net": "tsrnf"}),
    ("snvgl", {"net": "rnf", "solve_iterations": 3, "lam": 0.5}),
    ("vgl", {"net": "mlp", "batch": 3, "lam": 0.7}),
])
def test_engines_agree_on_the_variants(algo, options):
    """DHP, optimal torque (no solve), several solve iterations, exploring starts (batch 3)."""
    ta, tc = _pair(algo, horizon=10, spread=1.1 if options.get("batch") else 0.0, **options)
    _compare(ta, tc, train(ta, 2, seed=2), engine_casadi.train(tc, 2, seed=2))


def test_engines_agree_on_the_linear_quadratic_check():
    ta, tc = _pair("vgl", plant="lq", net="linear", lam=0.5, horizon=20, batch=2)
    _compare(ta, tc, train(ta, 3, seed=0), engine_casadi.train(tc, 3, seed=0))


def test_divergence_is_detected_alike():
    """A learning rate that blows the runs up: the same runs retire at the same iteration, get
    their initial weights back, and the curves carry NaN alike."""
    ta, tc = _pair("vgl", runs=3, net="mlp", horizon=20, lr_critic=40.0, lr_actor=40.0)
    rt, rc = train(ta, 6, seed=0), engine_casadi.train(tc, 6, seed=0)
    assert (rt.diverged_at >= 0).any()
    _compare(ta, tc, rt, rc)


def test_training_continues_where_it_stopped():
    ta, tc = _pair("snvgl", net="tsrnf", horizon=10)
    engine = engine_casadi.CasadiEngine(tc)
    train(ta, 2, seed=0)
    engine_casadi.train(tc, 2, seed=0, engine=engine)
    _compare(ta, tc, train(ta, 2, seed=1), engine_casadi.train(tc, 2, seed=1, engine=engine))


def test_paper7_report_has_the_table_columns(tmp_path):
    from toolbox.experiments import vgl_robot

    rows = [{"rho": 0.001, "net": net, "algo": algo, "theta": theta, "mse_all_iter": 0.1,
             "mse_final_iter": 0.05, "mse_all_iter_per_run": [0.1], "mse_final_iter_per_run":
             [0.05], "diverged": 0, "wall_s": 1.0, "build_s": 0.5, "curve_every": 1}
            for net in ("rnf", "tsrnf") for algo in ("vgl", "snvgl") for theta in (True, False)]
    out = {"rho": 0.001, "runs": 1, "iterations": 2, "seed": 0, "engine": "casadi", "jobs": 2,
           "wall_s": 9.0, "rows": rows}
    md, data = vgl_robot.write_paper7(out, tmp_path)
    text = md.read_text()
    assert "| rho | net | algorithm | theta | MSE all iterations | MSE last iteration |" in text
    assert text.count("| 0.001 | ") == 8 and "--paper7 --engine casadi" in text
    assert json.loads(data.read_text())["rows"][0]["net"] == "rnf"


def test_unsupported_agents_are_refused():
    with pytest.raises(ValueError, match="not supported by the casadi engine"):
        engine_casadi.train(make_agent("nsvgl", tasks.make("diffdrive"), horizon=5), 1)
    with pytest.raises(ValueError, match="not supported by the casadi engine"):
        engine_casadi.train(make_agent("vgl", tasks.make("nonlinear2"), horizon=5), 1)
    with pytest.raises(ValueError, match="iterations=0"):
        engine_casadi.train(make_agent("vgl", tasks.make("diffdrive"), horizon=5), 0)


@pytest.mark.parametrize("args,match", [
    (["diffdrive", "--algo", "nsvgl"], "--engine casadi: --algo nsvgl is not supported"),
    (["mjcf:diffdrive", "--algo", "vgl"], "--engine casadi: plant mjcf:diffdrive is not"),
    (["cartpole", "--algo", "hdp-lambda"], "--engine casadi does not apply to --algo hdp-lambda"),
])
def test_cli_refuses_the_casadi_engine_where_it_does_not_apply(args, match, capsys):
    from toolbox.cli import main

    assert main(["train", *args, "--engine", "casadi"]) == 2
    err = capsys.readouterr().err
    assert match in err and len(err.strip().splitlines()) == 1


def test_cli_casadi_engine_saves_what_evaluate_replays(tmp_path, capsys, monkeypatch):
    """``--engine casadi`` trains the numbers ``--engine torch`` trains; the saved agent is an
    ordinary torch agent that ``toolbox evaluate`` replays (trajectories shortened to 10 steps
    to keep the test quick)."""
    from toolbox.cli import main
    from toolbox.vgl import cli as vgl_cli

    real = vgl_cli.make_config
    monkeypatch.setattr(vgl_cli, "make_config",
                        lambda algo, **options: real(algo, **{**options, "horizon": 10}))

    common = ["train", "diffdrive", "--algo", "vgl", "--net", "tsrnf", "--iterations", "2",
              "--runs", "2", "--seed", "3", "--json"]
    reports = {}
    for engine in ("torch", "casadi"):
        folder = tmp_path / engine
        assert main([*common, "--engine", engine, "--save", str(folder)]) == 0
        reports[engine] = json.loads(capsys.readouterr().out)
    assert reports["casadi"]["engine"] == "casadi" and reports["torch"]["engine"] == "torch"
    np.testing.assert_allclose(reports["casadi"]["mse_all_iter_per_run"],
                               reports["torch"]["mse_all_iter_per_run"], rtol=RTOL)
    assert main(["evaluate", str(tmp_path / "casadi"), "--steps", "50", "--json"]) == 0
    replay = json.loads(capsys.readouterr().out)
    agent, _ = io.load(tmp_path / "torch")
    np.testing.assert_allclose(replay["mse_per_run"], evaluate(agent, 50)["mse_per_run"],
                               rtol=1e-8)
