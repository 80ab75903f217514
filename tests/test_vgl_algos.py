"""NSVGL's online learning, the optimal-torque variant, the MJCF twin's finite-difference model,
the nonlinear benchmark and the experiments' fast mode."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from toolbox.vgl import io, make_agent, tasks
from toolbox.vgl.common import DTYPE, evaluate, train

pytestmark = pytest.mark.usefixtures("one_torch_thread")


def test_nsvgl_learns_and_round_trips(tmp_path):
    task = tasks.make("diffdrive")
    agent = make_agent("nsvgl", task, runs=2, seed=0, horizon=30, n_steps=5)
    res = train(agent, 3, seed=0)
    assert res.summary()["diverged"] == 0
    assert np.all(res.mse[:, -1] < res.mse[:, 0])  # online learning improves within 3 trajectories
    io.save(tmp_path, agent, algo="nsvgl", plant="diffdrive", rho=0.001, seed=0, summary={})
    again, meta = io.load(tmp_path)
    assert meta["family"] == "vgl" and sorted(again.params) == ["actor", "critic0", "critic_lambda"]
    assert evaluate(again, 50)["mse_per_run"] == evaluate(agent, 50)["mse_per_run"]


def test_optimal_torque_is_snvgl_without_solve():
    task = tasks.make("diffdrive")
    a = train(make_agent("torque", task, runs=2, seed=2, horizon=20), 2, seed=2)
    b = train(make_agent("snvgl", task, runs=2, seed=2, horizon=20, solve_iterations=0), 2, seed=2)
    np.testing.assert_array_equal(a.mse, b.mse)


def test_mjcf_twin_model_and_plant():
    """The MJCF task: its plant follows the analytic twin over 1 s of varying torques (1 %), and its
    finite-difference model has the twin's structure: F_x near the identity, F_u with the twin's
    signs and symmetry. MuJoCo's soft contacts make the one-period torque response 20 % weaker
    (tolerance 30 %) and add a 0.14 % per-period decay of the velocities (tolerance 0.3 %)."""
    from toolbox.vgl.mjcf_task import MJCFRobotTracking

    mj, an = MJCFRobotTracking(rho=1.0), tasks.RobotTracking(rho=1.0)
    xm = mj.reset(1, 1, torch.Generator().manual_seed(0))
    xa = an.reset(1, 1, torch.Generator().manual_seed(0))
    for k in range(100):
        u = torch.tensor([[[10 + 5 * np.sin(0.05 * k), 6 + 5 * np.cos(0.03 * k)]]], dtype=DTYPE)
        xm, xa = mj.advance(xm, u), an.advance(xa, u)
    np.testing.assert_allclose((xm + mj.ref).numpy(), (xa + an.ref).numpy(), rtol=0.01, atol=0.01)
    fx, fu = an.jacobians(torch.zeros(1, 1, 2, dtype=DTYPE),
                          torch.from_numpy(mj.u_ss).reshape(1, 1, 2))
    np.testing.assert_allclose(mj.f_x, fx[0, 0].numpy(), atol=3e-3)
    np.testing.assert_allclose(mj.f_u, fu[0, 0].numpy(), rtol=0.3)


def test_nonlinear2_task_is_the_model():
    """The task wraps models/nonlinear2 (zhang2008): closed-form Jacobians equal autograd's, the
    input matrix is g(x) = [0, -x2]', and the step is affine in u."""
    from toolbox.models import nonlinear2

    task = tasks.Nonlinear2()
    gen = torch.Generator().manual_seed(0)
    x = task.reset(2, 3, gen)
    u = torch.randn(2, 3, 1, generator=gen, dtype=DTYPE)
    for mine, auto in zip(task.jacobians(x, u), tasks.Task.jacobians(task, x, u), strict=True):
        torch.testing.assert_close(mine, auto, rtol=1e-12, atol=1e-12)
    g = task.input_matrix(x)
    torch.testing.assert_close(g, nonlinear2.input_matrix(x).to(DTYPE))
    torch.testing.assert_close(task.step(x, u) - task.step(x, 0 * u), (g @ u[..., None])[..., 0])


def test_experiments_fast_mode():
    from toolbox.experiments import vgl_robot

    rows = vgl_robot.paper7_table(vgl_robot.RobotBudget(1, 1, 1, 1, (0.001,), 1, 1, 1, 1))
    assert len(rows) == 8 and all(np.isfinite(r["mse_all_iter"]) for r in rows)
    assert {(r["net"], r["algo"], r["theta"]) for r in rows} == {
        (n, a, t) for n in ("rnf", "tsrnf") for a in ("vgl", "snvgl") for t in (True, False)}
    ref = vgl_robot.references(runs=2)
    assert ref["lqr"]["mse"] < ref["computed torque"]["mse"] < 0.3
