"""The linear-quadratic check of every HDP-family algorithm against ``control.dlqr``.

On the 2-state plant of :class:`toolbox.adp.tasks.LinearQuadratic` (reward ``-(x'Qx + u'Ru)``)
with a quadratic critic and a linear actor (``approximator="lq"``: the exact answer is in the
family), each algorithm's learned policy ``u = W x`` should approach the discounted LQR policy
``u = -K x`` and its critic's value ``J(x, A(x))`` (or ``V(x)``) should approach the Riccati
value ``-x' P x``. Sign or transpose errors in an update move these far away.

Exploration: Gaussian ``N(0, 0.5^2)`` on the action (the critic sees it), episodes of 20 steps
from uniform states in ``[-1, 1]^2``. The learning rates per algorithm are below
(:data:`SETTINGS`); constant rates, one update cycle per step.

HDP's state-value critic ``V(x)`` is trained on ``r(x, u + w) + gamma V(x')`` and so evaluates the
behaviour policy, exploration ``w`` included: ``-(x' P_K x + c)`` with ``c = s^2 (tr R + gamma tr
B'P_K B) / (1 - gamma)`` (about 7.8 here). Its quadratic critic has affine terms
(``HDPConfig.bias``); without them the constant is absorbed into ``P`` (value error 0.67, own-policy
error 0.65, gain error 0.30 at 300 episodes, against 0.07, 0.07 and 0.11 with them).

GrHDP's critic ``J(x, u, s)`` sees the reinforcement only through the goal network's ``s``, and the
goal network learns only through ``dJ/ds``. Its LQ critic is quadratic in ``(x, u)`` and linear in
``s`` (:class:`toolbox.adp.grhdp.GoalCritic`); a full quadratic form in ``(x, u, s)`` has no term
linear in ``s``, so ``dJ/ds`` starts at zero and grows with ``s`` (with ``lr_goal`` 0.001 the
critic stayed near 0, value error 1.06; with 0.01 both runs diverged).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import torch

from toolbox.adp import make_agent, runner, tasks
from toolbox.adp.common import DTYPE
from toolbox.adp.noise import Noise

GAMMA = 0.95
#: standard deviation of the Gaussian exploration on the action
EXPLORE = 0.5
#: algorithms whose critic evaluates the behaviour policy (exploration included): HDP's ``V(x)``
#: is trained on ``r(x, u + w) + gamma V(x')``; the action-dependent critics bootstrap on the
#: greedy action ``A(x')`` and evaluate the deterministic policy
BEHAVIOUR_VALUE = ("hdp",)
_CONSTANT = {"lr_decay": 0.0, "critic_cycles": 1, "actor_cycles": 1, "critic_tol": 0.0,
             "actor_tol": 0.0}
SETTINGS: dict[str, dict[str, Any]] = {
    "adhdp": {"alpha": GAMMA, "lr_critic": 0.01, "lr_critic_final": 0.01, "lr_actor": 0.002,
              "lr_actor_final": 0.002, **_CONSTANT},
    "hdp": {"gamma": GAMMA, "lr_critic": 0.05, "lr_actor": 0.02, "lr_model": 0.2,
            "critic_cycles": 1, "actor_cycles": 1, "model_cycles": 1},
    "hdp-lambda": {"gamma": GAMMA, "lam": 0.5, "window": 20, "critic_epochs": 5,
                   "actor_epochs": 2, "lr_critic": 0.02, "lr_actor": 0.002},
    "nshdp": {"gamma": GAMMA, "lam": 0.5, "n_steps": 5, "lr_critic": 0.01,
              "lr_critic_final": 0.01, "lr_actor": 0.002, "lr_actor_final": 0.002, **_CONSTANT},
    "grhdp": {"alpha": GAMMA, "lr_critic": 0.01, "lr_critic_final": 0.01, "lr_actor": 0.002,
              "lr_actor_final": 0.002, "lr_goal": 0.01, "goal_cycles": 1, "goal_tol": 0.0,
              **_CONSTANT},
}


def lq_check(algo: str, *, episodes: int = 300, runs: int = 4, seed: int = 0,
             every: int | None = None) -> dict[str, Any]:
    """Train ``algo`` on the LQ plant; compare its gain and value with ``control.dlqr``.

    Parameters
    ----------
    algo : an algorithm name of :data:`toolbox.adp.ALGORITHMS`.
    episodes : training episodes (20 steps each).
    runs : independent runs (batched).
    seed : seed of weights, states and exploration.
    every : also record the learning curves, every ``every`` episodes (``None``: only the end).

    Returns
    -------
    dict with ``K_lqr``, ``P_lqr``, per-run learned gains ``K`` and fitted value matrices ``P``,
    the worst relative gain error ``gain_error`` (``max |K - K_lqr| / max |K_lqr|``) and value
    error ``value_error`` (the same for ``P``), with ``every`` a ``history`` of ``episode``,
    ``gain_error`` and ``value_error`` ``(records, runs)`` (the same measures per run), ``P_own`` (the exact discounted value of each
    run's own learned policy, from the Lyapunov equation) with ``own_value_error`` (``P`` against
    it: how well the critic evaluates the policy it has), the fitted constants ``c`` (value
    ``-(x'Px + c)``) against ``c_own``, the constant exploration adds to the value of the
    behaviour policy (:data:`BEHAVIOUR_VALUE` algorithms; 0 for the others) with
    ``constant_error`` (``max |c - c_own| / max(|c_own|, 1)``), and ``wall_s``.

    Examples
    --------
    >>> out = lq_check("adhdp", episodes=5, runs=1)
    >>> out["K_lqr"].shape
    (1, 2)
    """
    task = tasks.make("lq2")
    k_lqr, p_lqr = task.lqr(GAMMA)
    if every is not None and not (isinstance(every, int) and every >= 1):
        raise ValueError(f"every={every!r} is not allowed; allowed: None or an integer >= 1 "
                         "(episodes)")
    agent = make_agent(algo, task, runs=runs, seed=seed, approximator="lq", **SETTINGS[algo])
    scale_k, scale_p = np.abs(k_lqr).max(), np.abs(p_lqr).max()
    history: dict[str, list[Any]] = {"episode": [], "gain_error": [], "value_error": []}

    def errors() -> tuple[np.ndarray, np.ndarray]:
        k = _gains(agent)
        p = np.stack([_fit_value(agent, i, task.obs_dim)[0] for i in range(runs)])
        return (np.abs(k - k_lqr).max(axis=(1, 2)) / scale_k,
                np.abs(p - p_lqr).max(axis=(1, 2)) / scale_p)

    def record(step: int, _agent: Any, ended: torch.Tensor) -> None:
        episode = step // task.episode_steps
        if bool(ended.any()) and episode % every == 0:
            gain_error, value_error = errors()
            history["episode"].append(episode)
            history["gain_error"].append(gain_error)
            history["value_error"].append(value_error)

    if every is not None:
        gain_error, value_error = errors()
        history = {"episode": [0], "gain_error": [gain_error], "value_error": [value_error]}
    res = runner.train(agent, task, runs=runs, seed=seed + 1, noise=Noise(explore=EXPLORE),
                       max_trials=episodes, callback=record if every is not None else None)
    gains = _gains(agent)
    fits = [_fit_value(agent, i, task.obs_dim) for i in range(runs)]
    values, consts = np.stack([f[0] for f in fits]), np.array([f[1] for f in fits])
    own = np.stack([_policy_value(task, gains[i], GAMMA) for i in range(runs)])
    sigma = EXPLORE if algo in BEHAVIOUR_VALUE else 0.0
    own_c = np.array([_noise_constant(task, own[i], GAMMA, sigma) for i in range(runs)])
    return {"algo": algo, "K_lqr": k_lqr, "P_lqr": p_lqr, "K": gains, "P": values, "P_own": own,
            "c": consts, "c_own": own_c,
            "gain_error": float(np.abs(gains - k_lqr).max() / scale_k),
            "value_error": float(np.abs(values - p_lqr).max() / scale_p),
            "own_value_error": float(np.abs(values - own).max() / np.abs(own).max()),
            "constant_error": float(np.abs(consts - own_c).max() / max(np.abs(own_c).max(), 1.0)),
            "model_error": _model_error(agent, task),
            "diverged": int(res.diverged.sum()), "wall_s": res.wall_s,
            **({"history": {k: np.asarray(v) for k, v in history.items()}}
               if every is not None else {})}


def _gains(agent: Any) -> np.ndarray:
    """Each run's linear actor as an LQR gain ``K`` (``u = -K x``), ``(R, m, n)``."""
    return -agent.params["actor"]["W2"].transpose(1, 2).numpy()


def _model_error(agent: Any, task: Any) -> float | None:
    """HDP's linear model ``x' = [A B] [x; u]`` against the plant: max-abs error relative to the
    largest entry of ``[A B]`` (``None`` for the model-free algorithms)."""
    if "model" not in agent.params:
        return None
    ab = np.concatenate([task.A.numpy(), task.B.numpy()], 1)
    learned = agent.params["model"]["W2"].transpose(1, 2).numpy()
    return float(np.abs(learned - ab).max() / np.abs(ab).max())


def _noise_constant(task: Any, p_own: np.ndarray, gamma: float, sigma: float) -> float:
    """``c = s^2 (tr R + gamma tr B'PB) / (1 - gamma)``: what exploration ``N(0, s^2)`` on the
    action adds to the discounted cost ``x'Px`` of the policy (0 for ``s = 0``)."""
    if sigma == 0.0:
        return 0.0
    b, r = task.B.numpy(), task.R.numpy()
    return float(sigma ** 2 * (np.trace(r) + gamma * np.trace(b.T @ p_own @ b)) / (1 - gamma))


def _policy_value(task: Any, gain: np.ndarray, gamma: float) -> np.ndarray:
    """``P`` with ``x'Px`` the discounted cost of ``u = -gain x`` (inf if it does not converge)."""
    import scipy.linalg

    a, b = task.A.numpy(), task.B.numpy()
    closed = np.sqrt(gamma) * (a - b @ gain)
    if np.abs(np.linalg.eigvals(closed)).max() >= 1:
        return np.full_like(a, np.inf)
    cost = task.Q.numpy() + gain.T @ task.R.numpy() @ gain
    return scipy.linalg.solve_discrete_lyapunov(closed.T, cost)


def _fit_value(agent: Any, run: int, n: int) -> tuple[np.ndarray, float]:
    """Least-squares ``P`` and ``c`` with ``-(x'Px + c) = J(x, A(x))`` over a grid of states.

    The fit also has linear terms (the grid is symmetric, so they do not leak into ``P``); the
    constant is the part of a behaviour-policy value (HDP's ``V``) that exploration adds.
    """
    grid = np.stack(np.meshgrid(*[np.linspace(-1, 1, 5)] * n), -1).reshape(-1, n)
    obs = torch.tensor(grid, dtype=DTYPE)[None].expand(agent.runs, -1, -1)
    values = np.stack([agent.value(obs[:, k], agent.act(obs[:, k]))[run].item()
                       for k in range(grid.shape[0])])
    iu = np.triu_indices(n)
    feats = np.stack([grid[:, i] * grid[:, j] * (1 if i == j else 2) for i, j in zip(*iu)], 1)
    feats = np.concatenate([feats, grid, np.ones((grid.shape[0], 1))], 1)
    coef = np.linalg.lstsq(feats, -values, rcond=None)[0]
    p = np.zeros((n, n))
    p[iu] = coef[:len(iu[0])]
    return p + np.triu(p, 1).T, float(coef[-1])


def plot_lq_check(results: list[dict[str, Any]], path: str | Path) -> Path:
    """Learning curves of the LQ check: gain and value errors against episodes, one line per
    algorithm (the mean over runs, the band from the best to the worst run).

    Parameters
    ----------
    results : :func:`lq_check` outputs, each with a ``history`` (``every`` given).
    path : the figure file to write.

    Examples
    --------
    >>> import tempfile, os
    >>> out = lq_check("adhdp", episodes=4, runs=2, every=2)
    >>> with tempfile.TemporaryDirectory() as d:
    ...     os.path.basename(plot_lq_check([out], os.path.join(d, "lq.png")))
    'lq.png'
    """
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8), sharex=True)
    for out in results:
        if "history" not in out:
            raise ValueError(f"results for {out.get('algo')!r} have no history; allowed: "
                             "lq_check(..., every=N) outputs")
        h = out["history"]
        for ax, key in zip(axes, ("gain_error", "value_error")):
            curve = np.asarray(h[key], dtype=float)
            line, = ax.semilogy(h["episode"], curve.mean(1), label=out["algo"])
            ax.fill_between(h["episode"], curve.min(1), curve.max(1), color=line.get_color(),
                            alpha=0.2)
    axes[0].set_title("policy gain: max |K - K_lqr| / max |K_lqr|")
    axes[1].set_title("critic: max |P - P_riccati| / max |P_riccati|")
    for ax in axes:
        ax.set_xlabel("episode (20 steps)")
        ax.grid(True, which="both", alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def main(argv: list[str] | None = None) -> int:
    """``python -m toolbox.experiments.adp_lq``: every algorithm's LQ check, its table and figure.

    Prints one line per algorithm (``--json``: one object on stdout) and writes the learning
    curves to ``--figure``.
    """
    import argparse
    import json

    parser = argparse.ArgumentParser(prog="python -m toolbox.experiments.adp_lq")
    parser.add_argument("--algos", default=",".join(SETTINGS))
    parser.add_argument("--episodes", type=int, default=300)
    parser.add_argument("--runs", type=int, default=2)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--every", type=int, default=10)
    parser.add_argument("--figure", default="reports/figures/adp_lq_check.png")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    algos = [a for a in args.algos.split(",") if a]
    unknown = [a for a in algos if a not in SETTINGS]
    if unknown:
        parser.error(f"--algos: {', '.join(unknown)} not known; allowed: {', '.join(SETTINGS)}")
    results = [lq_check(a, episodes=args.episodes, runs=args.runs, seed=args.seed,
                        every=args.every) for a in algos]
    plot_lq_check(results, args.figure)
    keys = ("gain_error", "value_error", "own_value_error", "diverged", "wall_s")
    summary = {out["algo"]: {k: out[k] for k in keys} for out in results}
    if args.json:
        print(json.dumps({"figure": args.figure, "episodes": args.episodes, "runs": args.runs,
                          "seed": args.seed, "results": summary}))
    else:
        for algo, row in summary.items():
            print(f"{algo:11s} gain {row['gain_error']:.3f}  value {row['value_error']:.3f}  "
                  f"own {row['own_value_error']:.3f}  diverged {row['diverged']}")
        print(f"wrote {args.figure}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
