"""The value-gradient learners' one source against closed forms, on both runners: the VGL(1)
target is the gradient of the trajectory's discounted return (central finite differences of
rollouts, closed loop for the actor-critic learners, open loop for the critic-only one); NSVGL's
window target likewise; the robot's automatic-differentiation Jacobians against finite
differences of its RK4 step; the compiled and the eager runner of one program give one learning
run; the command line's ``--engine``."""

from __future__ import annotations

import json

import casadi as ca
import numpy as np
import pytest
import torch

from toolbox.vgl import io, make_agent, tasks
from toolbox.vgl.common import DTYPE, EagerPlant, EagerRunner, evaluate, train
from toolbox.vgl.engine_casadi import CasadiRunner, TracedPlant
from toolbox.xp import CASADI, TORCH

pytestmark = pytest.mark.usefixtures("one_torch_thread")

GAMMA, STEPS, EPS = 0.9, 8, 1e-6
X0 = torch.tensor([[[0.2, -0.3]], [[-0.25, 0.4]]], dtype=DTYPE)  # wheels turning: sgn is smooth


def _agent(algo: str, **options):
    """Two runs on the robot (friction and Coulomb terms on, no disturbance: plant = model),
    tanh MLP networks, lambda = 1, the critic zero (so the bootstrap at x_T is 0)."""
    task = tasks.make("diffdrive", rho=0.5)
    agent = make_agent(algo, task, runs=2, seed=3, gamma=GAMMA, horizon=STEPS, lam=1.0,
                       **options)
    state = agent.state_dict()
    for name in state:
        if name != "actor":
            state[name] = {k: torch.zeros_like(v) for k, v in state[name].items()}
    agent.load_state_dict(state)
    task.disturbance = None
    return agent


def _return(agent, x0: torch.Tensor, controls: torch.Tensor | None = None) -> torch.Tensor:
    """``sum_t gamma^t U(x_t, u_t)`` over ``STEPS`` steps from ``x0``: the agent's own controls
    (closed loop), or the given ones (open loop)."""
    task = agent.task
    if controls is None:
        traj = agent.rollout(x0, STEPS)
        x, u = traj.x[:, :, :STEPS], traj.u
    else:
        xs = [x0]
        for t in range(STEPS - 1):
            xs.append(task.step(xs[-1], controls[:, :, t]))
        x, u = torch.stack(xs, 2), controls
    discount = GAMMA ** torch.arange(STEPS, dtype=DTYPE)
    return ((task.utility(x, u) * discount).sum(-1))


def _return_gradient(agent, open_loop: bool) -> np.ndarray:
    """Central differences of :func:`_return` in ``x0`` ``(R, 1, n)``."""
    controls = agent.rollout(X0, STEPS).u if open_loop else None
    out = np.zeros(X0.shape)
    for i in range(2):
        step = torch.zeros_like(X0)
        step[..., i] = EPS
        diff = _return(agent, X0 + step, controls) - _return(agent, X0 - step, controls)
        out[:, :, i] = (diff / (2 * EPS)).numpy()
    return out


def _target0(agent, runner: str) -> np.ndarray:
    """``p_0`` of the learner's backward fold (``lambda = 1``: ``G'_0``), on one runner."""
    w = agent.weights()
    dist = agent.disturbance()
    if runner == "torch":
        run = EagerRunner(EagerPlant(agent.task))
        return agent.backward(run, w, agent.rollout_fold(run, w, X0, dist, STEPS),
                              STEPS)[0].numpy()
    run = CasadiRunner(TracedPlant(agent.task))
    ws = {k: ca.MX.sym(k, 1, v.shape[-1]) for k, v in w.items()}
    x0, d = ca.MX.sym("x0", 1, 2), ca.MX.sym("d", 1, 2)
    p0 = agent.backward(run, ws, agent.rollout_fold(run, ws, x0, d, STEPS), STEPS)[0]
    fun = ca.Function("p0", [*ws.values(), x0, d], [p0])
    return np.stack([np.array(fun(*[w[k][r].numpy() for k in ws], X0[r].numpy(),
                                  dist[r].numpy())) for r in range(2)])


@pytest.mark.parametrize("runner", ["torch", "casadi"])
@pytest.mark.parametrize("algo,open_loop", [("vgl", False), ("snvgl", True)])
def test_vgl_target_is_the_gradient_of_the_return(algo, open_loop, runner):
    """lambda = 1 and a zero critic: VGL's G'_0 = U_x + A_x' U_u + gamma (F_x + F_u A_x)' p_1 is
    the gradient of the closed-loop discounted return (the tanh MLP actor differentiated along
    with the nonlinear robot); SNVGL's G'_0 = U_x + gamma F_x' p_1 (no actor term) that of the
    return with the controls held. Finite differences of rollouts; tolerance 1e-6 relative."""
    agent = _agent(algo)
    want = _return_gradient(agent, open_loop)
    got = _target0(agent, runner)
    np.testing.assert_allclose(got, want, rtol=1e-6, atol=1e-6 * np.abs(want).max())
    assert np.abs(want).max() > 0.1


def test_nsvgl_window_target_is_the_gradient_of_the_return():
    """NSVGL's n-step target of its window's oldest entry (n = the trajectory, lambda = 1, zero
    lambda-critic) is the gradient of the closed-loop return over the window."""
    agent = _agent("nsvgl", n_steps=STEPS)
    want = _return_gradient(agent, open_loop=False)
    traj = agent.rollout(X0, STEPS)
    plant, w = EagerPlant(agent.task), agent.weights()
    states = agent.initial_states(1)
    with torch.enable_grad():
        entries = [plant.held(agent.entry, traj.x[:, :, t], traj.u[:, :, t],
                              states["critic_lambda"], states["actor"], w["actor"])[0]
                   for t in range(STEPS)]
        target = plant.held(agent.window_target, w["critic_lambda"], torch.cat(entries, -1),
                            traj.x[:, :, STEPS], states["critic_lambda"])[0]
    np.testing.assert_allclose(target.numpy(), want, rtol=1e-6,
                               atol=1e-6 * np.abs(want).max())


@pytest.mark.parametrize("runner", ["torch", "casadi"])
def test_robot_jacobians_by_ad_match_finite_differences(runner):
    """F_x, F_u of the robot's RK4 step (models/diffdrive.tracking_step) by torch autograd and
    by CasADi AD, against central differences of the step (tolerance 1e-7 relative)."""
    task = tasks.RobotTracking(rho=1.0)
    gen = torch.Generator().manual_seed(0)
    x = torch.randn(1, 3, 2, generator=gen, dtype=DTYPE)
    u = 10 * torch.randn(1, 3, 2, generator=gen, dtype=DTYPE)
    if runner == "torch":
        fx, fu = (np.stack([r.numpy() for r in rows], -2)
                  for rows in EagerPlant(task).jacobians(TORCH, x, u))
    else:
        rows = TracedPlant(task).jacobians(CASADI, ca.DM(x[0].numpy()), ca.DM(u[0].numpy()))
        fx, fu = (np.stack([np.array(r) for r in part], -2)[None] for part in rows)
    for got, arg in ((fx, 0), (fu, 1)):
        for j in range(2):
            step = torch.zeros(1, 3, 2, dtype=DTYPE)
            step[..., j] = 1e-6 if arg == 0 else 1e-5
            plus = task.step(x + step, u) if arg == 0 else task.step(x, u + step)
            minus = task.step(x - step, u) if arg == 0 else task.step(x, u - step)
            fd = ((plus - minus) / (2 * step[0, 0, j])).detach().numpy()
            np.testing.assert_allclose(got[..., :, j], fd, rtol=1e-7, atol=1e-9)


@pytest.mark.parametrize("algo,options", [
    ("vgl", {"net": "tsrnf"}),
    ("dhp", {"net": "fnn"}),
    ("snvgl", {"net": "rnf", "solve_iterations": 2}),
    ("torque", {"net": "tsrnf", "net_options": {"theta": False}}),
    ("nsvgl", {"net": "tsrnf", "n_steps": 4}),
    ("vgl", {"net": "mlp", "batch": 3}),
])
def test_the_two_runners_of_one_program_learn_alike(algo, options):
    """The compiled program and the eager one, same weights and random stream: the same
    weights, curves and trajectories after two iterations (1e-9 relative; the arithmetic is the
    same, its order differs)."""
    results, agents = [], []
    for engine in ("torch", "casadi"):
        task = tasks.make("diffdrive", rho=0.5)
        task.spread = 1.1
        agent = make_agent(algo, task, runs=2, seed=1, horizon=8, **options)
        results.append(train(agent, 2, seed=2, engine=engine))
        agents.append(agent)
    assert agents[1].engine == "casadi" and results[0].summary()["diverged"] == 0
    np.testing.assert_allclose(results[1].mse, results[0].mse, rtol=1e-9)
    np.testing.assert_allclose(results[1].last["x"], results[0].last["x"], rtol=1e-9, atol=1e-12)
    for name, w in agents[0].weights().items():
        np.testing.assert_allclose(agents[1].weights()[name], w, rtol=1e-9, atol=1e-12)


def test_where_the_compiled_path_does_not_apply():
    """The MuJoCo twin and nonlinear2 train eagerly by default; asking for casadi is refused."""
    assert make_agent("vgl", tasks.make("nonlinear2"), horizon=5).engine == "torch"
    with pytest.raises(ValueError, match="plant nonlinear2 is not traceable by CasADi"):
        train(make_agent("vgl", tasks.make("nonlinear2"), horizon=5), 1, engine="casadi")
    assert tasks.TRACEABLE == tuple(p for p in ("diffdrive", "lq") if tasks.make(p).traceable)


@pytest.mark.parametrize("args,match", [
    (["nonlinear2", "--algo", "nsvgl"], "--engine casadi does not apply to plant nonlinear2"),
    (["mjcf:diffdrive", "--algo", "vgl"], "--engine casadi does not apply to plant mjcf:diff"),
])
def test_cli_refuses_the_casadi_engine_where_it_does_not_apply(args, match, capsys):
    from toolbox.cli import main

    assert main(["train", *args, "--engine", "casadi"]) == 2
    err = capsys.readouterr().err
    assert match in err and len(err.strip().splitlines()) == 1


def test_cli_default_is_the_fast_path_and_evaluate_replays_it(tmp_path, capsys, monkeypatch):
    """``toolbox train`` compiles without a flag and learns what ``--engine torch`` learns; the
    saved agent is an ordinary agent that ``toolbox evaluate`` replays (10-step trajectories to
    keep the test quick)."""
    from toolbox.cli import main
    from toolbox.vgl import cli as vgl_cli

    real = vgl_cli.make_config
    monkeypatch.setattr(vgl_cli, "make_config",
                        lambda algo, **options: real(algo, **{**options, "horizon": 10}))
    common = ["train", "diffdrive", "--algo", "vgl", "--net", "tsrnf", "--iterations", "2",
              "--runs", "2", "--seed", "3", "--json"]
    reports = {}
    for engine in ("torch", None):
        folder = tmp_path / str(engine)
        flag = [] if engine is None else ["--engine", engine]
        assert main([*common, *flag, "--save", str(folder)]) == 0
        reports[engine] = json.loads(capsys.readouterr().out)
    assert reports[None]["engine"] == "casadi" and reports["torch"]["engine"] == "torch"
    np.testing.assert_allclose(reports[None]["mse_all_iter_per_run"],
                               reports["torch"]["mse_all_iter_per_run"], rtol=1e-9)
    assert main(["evaluate", str(tmp_path / "None"), "--steps", "50", "--json"]) == 0
    replay = json.loads(capsys.readouterr().out)
    agent, _ = io.load(tmp_path / "torch")
    np.testing.assert_allclose(replay["mse_per_run"], evaluate(agent, 50)["mse_per_run"],
                               rtol=1e-8)
