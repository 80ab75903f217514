"""Value-gradient learning: the robot twin, the VGL target, the Riccati check, SNVGL's control,
divergence handling, references, settings and the command line."""

from __future__ import annotations

import json
import subprocess
import sys

import control
import numpy as np
import pytest
import torch
from toolbox.models import diffdrive

from toolbox.vgl import make_agent, references, tasks
from toolbox.vgl.common import DTYPE, EagerPlant, flat, train
from toolbox.xp import TORCH

pytestmark = pytest.mark.usefixtures("one_torch_thread")


def _riccati(task: tasks.LinearQuadratic, gamma: float) -> tuple[np.ndarray, np.ndarray]:
    """Discounted LQR of ``sum gamma^t (x'Qx + u'Ru)``: dlqr on ``sqrt(gamma) (A, B)``."""
    s = np.sqrt(gamma)
    k, p, _ = control.dlqr(s * task.A.numpy(), s * task.B.numpy(), task.Q.numpy(), task.R.numpy())
    return np.asarray(k), np.asarray(p)


# --- the robot twin -------------------------------------------------------------------------------
def test_torch_robot_matches_models_diffdrive():
    """RobotTracking's RK4 step (numpy and torch paths) against models/diffdrive.rk4_step."""
    task = tasks.RobotTracking(rho=1.0)
    gen = torch.Generator().manual_seed(3)
    task.reset(4, 3, gen)
    x = torch.randn(4, 3, 2, generator=gen, dtype=DTYPE)
    u = 15 * torch.randn(4, 3, 2, generator=gen, dtype=DTYPE)
    plant = task.advance(x, u)
    model = task.step(x.clone().requires_grad_(True), u).detach()
    for r in range(4):
        p = task.params_with_disturbance(r)
        p0 = diffdrive.params(F_v=p.F_v, F_d=p.F_d)
        for b in range(3):
            full = np.concatenate([[0.3, -0.2, 0.1], x[r, b].numpy() + task.ref.numpy()])
            want = diffdrive.rk4_step(full, u[r, b].numpy(), p=p)[3:] - task.ref.numpy()
            want0 = diffdrive.rk4_step(full, u[r, b].numpy(), p=p0)[3:] - task.ref.numpy()
            np.testing.assert_allclose(plant[r, b].numpy(), want, rtol=0, atol=1e-12)
            np.testing.assert_allclose(model[r, b].numpy(), want0, rtol=0, atol=1e-12)


def test_robot_pose_and_circle():
    """The pose replay is the five-state twin; the reference draws a 0.93 m circle."""
    task = tasks.RobotTracking(rho=0.0)
    task.reset(1, 1, torch.Generator())
    out = references.rollout(task, references.lqr(task), runs=1, steps=1500)
    pose = task.pose_trajectory(out["trajectory"].u[0, 0].numpy())
    tail = pose[700:, :2]  # after the transient: on the circle
    centre = (tail.max(0) + tail.min(0)) / 2
    radius = np.linalg.norm(tail - centre, axis=1)
    # the centre of mass sits d ahead of the axle: diameter 2 sqrt(R_axle^2 + d^2) = 0.93 m
    assert radius.mean() == pytest.approx(tasks.CIRCLE_DIAMETER / 2, rel=0.01)
    assert radius.std() < 0.005


# --- the linear-quadratic (Riccati) check ---------------------------------------------------------
@pytest.mark.parametrize("algo,lam,iterations", [("vgl", 0.9, 300), ("dhp", None, 1000)])
def test_lq_critic_and_actor_reach_riccati(algo, lam, iterations):
    """On x+ = Ax + Bu with U = x'x + u'u, gamma = 0.95, linear critic and actor: the critic
    tends to 2 P x and the actor to -K x of the discounted Riccati equation (control.dlqr on
    sqrt(gamma) (A, B)). Tolerances: 2P within 1 % (max entry), K within 1e-3."""
    gamma = 0.95
    task = tasks.make("lq")
    k, p = _riccati(task, gamma)
    options = {"net": "linear", "horizon": 20, "batch": 8, "gamma": gamma, "lr_critic": 0.5,
               "lr_actor": 0.5}
    if lam is not None:
        options["lam"] = lam
    agent = make_agent(algo, task, runs=2, seed=0, **options)
    res = train(agent, iterations, seed=0)
    assert res.summary()["diverged"] == 0
    critic = agent.params["critic"]["W"].detach().numpy()  # G = x W, so W' = 2P
    actor = agent.params["actor"]["W"].detach().numpy()    # u = x W, so W' = -K
    for r in range(2):
        np.testing.assert_allclose(critic[r].T, 2 * p, rtol=0, atol=0.01 * np.abs(2 * p).max())
        np.testing.assert_allclose(actor[r].T, -k, rtol=0, atol=1e-3)


def test_snvgl_lq_critic_reaches_riccati():
    """SNVGL(0.9) with a linear critic: 2 P x without any actor (the control is the critic's)."""
    gamma = 0.95
    task = tasks.make("lq")
    _, p = _riccati(task, gamma)
    agent = make_agent("snvgl", task, runs=2, seed=0, net="linear", horizon=20, batch=8,
                       gamma=gamma, lr_critic=0.5, lam=0.9, solve_iterations=5)
    train(agent, 300, seed=0)
    critic = agent.params["critic"]["W"].detach().numpy()
    for r in range(2):
        np.testing.assert_allclose(critic[r].T, 2 * p, rtol=0, atol=0.01 * np.abs(2 * p).max())


# --- SNVGL's control ------------------------------------------------------------------------------
def test_snvgl_control_closed_form():
    """For G(x) = 2Px: with no solve, u = -(gamma/2) R^-1 B' 2P x exactly; solving the implicit
    G(x_{t+1}) gives u = -(R + gamma B'PB)^-1 gamma B'PA x, the LQR law."""
    gamma = 0.9
    a = np.array([[1.0, 0.1], [0.0, 1.0]])
    b = np.array([[0.0], [0.1]])
    task = tasks.LinearQuadratic(a, b, r=np.array([[0.5]]))
    k, p = _riccati(task, gamma)
    x = torch.tensor([[[1.0, -2.0], [0.3, 0.4]]], dtype=DTYPE)
    for iters, want in ((0, -(gamma / 2) * (x.numpy() @ (2 * p) @ b) / 0.5),
                        (60, -(x.numpy() @ k.T))):
        agent = make_agent("snvgl", task, runs=1, net="linear", gamma=gamma,
                           solve_iterations=iters)
        agent.load_state_dict({"critic": {"W": torch.tensor(2 * p, dtype=DTYPE)[None]}})
        u = agent.act(x, agent.initial_states(2))[0].detach()
        np.testing.assert_allclose(u.numpy(), want, rtol=1e-9, atol=1e-12)


def test_greedy_control_on_the_robot_uses_the_input_matrix():
    """The robot's g(x) = df/du at (x, 0) (autograd) in u = -(gamma/2) R^-1 g' G."""
    task = tasks.RobotTracking(rho=0.2)
    x = torch.tensor([[[-0.5, -1.1]]], dtype=DTYPE)
    grad = torch.tensor([[[-30.0, -40.0]]], dtype=DTYPE)
    g = tasks.Task.jacobians(task, x, torch.zeros(1, 1, 2, dtype=DTYPE))[1]
    want = -(0.99 / 2) * (g[0, 0].T @ grad[0, 0]) / task.r
    agent = make_agent("snvgl", task, gamma=0.99)
    got = agent.greedy(TORCH, EagerPlant(task).input_matrix(TORCH, x), grad)
    torch.testing.assert_close(got[0, 0], want, rtol=1e-12, atol=1e-12)


# --- recurrent networks unrolled ------------------------------------------------------------------
@pytest.mark.parametrize("net", ["rnf", "tsrnf"])
def test_recurrent_states_replayed_in_batch(net):
    """The batched critic evaluation with the stored states equals the sequential one."""
    task = tasks.make("diffdrive")
    agent = make_agent("vgl", task, runs=2, seed=0, net=net, horizon=8)
    traj = agent.rollout(task.reset(2, 1, torch.Generator().manual_seed(0)), 8)
    w = flat(agent.params["critic"]).detach()
    states = traj.states["critic"]  # before each step
    batched = agent.critic_out(TORCH, "critic", w, traj.x[:, 0, :8],
                               states.reshape(2, 8, -1))[0]
    state, seq = None, []
    for t in range(8):
        y, state = agent.critic_out(TORCH, "critic", w, traj.x[:, :, t], state)
        seq.append(y)
    torch.testing.assert_close(batched, torch.cat(seq, 1), rtol=1e-12, atol=1e-12)
    assert agent.nets["critic"].recurrent


# --- runs, seeds, divergence ----------------------------------------------------------------------
def test_same_seed_same_numbers_and_runs_independent():
    task = tasks.make("diffdrive", rho=0.5)
    a = train(make_agent("vgl", task, runs=3, seed=4, horizon=20), 3, seed=4)
    b = train(make_agent("vgl", task, runs=3, seed=4, horizon=20), 3, seed=4)
    c = train(make_agent("vgl", task, runs=3, seed=5, horizon=20), 3, seed=5)
    np.testing.assert_array_equal(a.mse, b.mse)
    assert not np.allclose(a.mse, c.mse)


def test_divergence_is_detected_per_run():
    """Run 0's weights are blown up: it is retired at once, the others are untouched."""
    task = tasks.make("lq")
    options = {"net": "linear", "horizon": 10, "batch": 2, "gamma": 0.95, "lr_critic": 0.5,
               "lr_actor": 0.5}
    clean = make_agent("vgl", task, runs=3, seed=0, **options)
    faulty = make_agent("vgl", task, runs=3, seed=0, **options)
    state = faulty.state_dict()
    state["critic"]["W"][0] = 1e9
    faulty.load_state_dict(state)
    ok = train(clean, 5, seed=0)
    bad = train(faulty, 5, seed=0)
    assert bad.diverged_at.tolist() == [0, -1, -1]
    assert np.isnan(bad.mse[0]).all()
    np.testing.assert_array_equal(bad.mse[1:], ok.mse[1:])
    s = bad.summary()
    assert s["diverged"] == 1 and s["mse_final_iter_per_run"][0] is None
    assert s["mse_final_iter"] == pytest.approx(ok.mse[1:, -1].mean())


def test_exploding_learning_rate_reported_not_raised():
    task = tasks.make("lq")
    agent = make_agent("vgl", task, runs=2, seed=0, net="linear", horizon=10, lr_critic=1e4,
                       lr_actor=1e4)
    res = train(agent, 30, seed=0)
    s = res.summary()
    assert s["diverged"] == 2 and s["mse_all_iter"] is None
    assert all(v >= 0 for v in s["diverged_at"])
    assert agent.healthy().all()  # retired runs got their initial weights back


# --- references -----------------------------------------------------------------------------------
def test_lqr_reference_matches_casadi_linearisation():
    """The reference LQR (RK4 Jacobians at the reference) against dlqr on the casadi
    linearisation of models/diffdrive discretised by zero-order hold (tolerance: the O(dt^5)
    difference between RK4 and the matrix exponential, 1e-6 relative)."""
    task = tasks.RobotTracking(rho=0.5)
    k, _, u_ss = references.lqr_gain(task, 0.99)
    sys_c = diffdrive.linearize(task.ref.numpy(), u_ss, F_v=task.p.F_v, F_d=task.p.F_d)
    sys_d = control.c2d(control.ss(sys_c.A, sys_c.B, np.eye(2), 0), task.p.dt)
    s = np.sqrt(0.99)
    k2, _, _ = control.dlqr(s * sys_d.A, s * sys_d.B, np.eye(2), task.r * np.eye(2))
    np.testing.assert_allclose(k, k2, rtol=1e-6)


def test_computed_torque_holds_the_reference():
    """At zero error the computed torque cancels friction, Coriolis and the disturbance."""
    task = tasks.RobotTracking(rho=1.0)
    x = task.reset(3, 1, torch.Generator().manual_seed(0)) * 0
    u = references.computed_torque(task)(x)
    torch.testing.assert_close(task.advance(x, u), x, rtol=0, atol=1e-12)
    assert references.rollout(task, references.computed_torque(task), runs=3)["mse"] < 0.3


# --- bad settings ---------------------------------------------------------------------------------
@pytest.mark.parametrize("algo,options,match", [
    ("vgl", {"lam": 1.5}, "lam=1.5"),
    ("vgl", {"gamma": 0.0}, "gamma=0.0"),
    ("snvgl", {"lr_critic": -1.0}, "lr_critic=-1.0"),
    ("vgl", {"net": "cnn"}, "net='cnn'"),
    ("nsvgl", {"n_steps": 0}, "n_steps=0"),
    ("dhp", {"lam": 0.5}, "lam=0.5 does not apply to dhp"),
])
def test_bad_settings_refused(algo, options, match):
    with pytest.raises(ValueError, match=match):
        make_agent(algo, tasks.make("diffdrive"), runs=1, **options)


def test_bad_task_settings_refused():
    with pytest.raises(ValueError, match="rho=-1"):
        tasks.make("diffdrive", rho=-1)
    with pytest.raises(ValueError, match="plant='cartpole'"):
        tasks.make("cartpole")
    with pytest.raises(ValueError, match="iterations=0"):
        train(make_agent("dhp", tasks.make("lq")), 0)


def _toolbox(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "toolbox", *args], capture_output=True, text=True,
                          check=False,
                          timeout=120, env={"OMP_NUM_THREADS": "1", "PATH": "/usr/bin:/bin"})


@pytest.mark.parametrize("args,match", [
    (["--algo", "dhp", "--lambda", "0.5"], "--lambda does not apply to --algo dhp"),
    (["--algo", "vgl", "--no-theta"], "--no-theta does not apply to --net mlp"),
    (["--algo", "snvgl", "--lr-actor", "0.1"], "--lr-actor does not apply"),
    (["--algo", "vgl", "--noise", "actuator:0.1"], "--noise does not apply"),
    (["--algo", "vgl", "--rho", "-2"], "rho=-2.0"),
    (["--algo", "vgl", "--iterations", "0"], "--iterations=0"),
    (["--algo", "vgl", "--net", "cnn"], "--net 'cnn'"),
])
def test_cli_refuses_bad_options(args, match, capsys):
    from toolbox.cli import main

    assert main(["train", "diffdrive", *args]) == 2
    out = capsys.readouterr()
    assert out.out == ""
    assert match in out.err and len(out.err.strip().splitlines()) == 1


# --- command line end to end ----------------------------------------------------------------------
def test_cli_json_and_save_evaluate_round_trip(tmp_path, capsys):
    out = _toolbox("train", "diffdrive", "--algo", "snvgl", "--net", "tsrnf", "--lambda", "0.9",
                   "--iterations", "2", "--runs", "2", "--seed", "3", "--json",
                   "--save", str(tmp_path))
    assert out.returncode == 0, out.stderr
    report = json.loads(out.stdout)
    assert report["runs"] == 2 and report["iterations"] == 2 and report["diverged"] == 0
    assert 0 < report["mse_final_iter"] < 2 and report["wall_s"] > 0
    assert set(report) >= {"mse_all_iter", "mse_final_iter", "runs", "wall_s"}
    meta = json.loads((tmp_path / "agent.json").read_text())
    assert meta["family"] == "vgl"

    from toolbox.cli import main
    from toolbox.vgl import io
    from toolbox.vgl.common import evaluate

    assert main(["evaluate", str(tmp_path), "--steps", "100", "--seed", "3", "--json"]) == 0
    replay = json.loads(capsys.readouterr().out)
    # the same controller, learned weights: replaying in-process gives the same numbers
    agent, _ = io.load(tmp_path)
    assert replay["mse_per_run"] == pytest.approx(evaluate(agent, 100, seed=3)["mse_per_run"],
                                                  rel=1e-12)
    assert agent.iterations_done == 2
