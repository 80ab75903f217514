"""Experiments 2-4 of the HDP family on more plants: the MJCF twin, dm_control, nonlinear2.

- **twins** (experiment 2): cart-pole balancing (trials to balance ``success_steps`` steps over
  ``runs`` runs) on the analytic twin (``cartpole``) and on the MJCF twin (``mjcf:cartpole``),
  side by side, for ADHDP and HDP(0.95), the same seeds and settings on both.
- **dmc** (experiment 3): dm_control's ``cartpole-balance`` (their physics and smooth reward in
  ``[0, 1]``, 1000-step episodes) through :mod:`toolbox.adp.tasks_dmc`: episode return over
  training for ADHDP, HDP(0.95) and NSHDP(0.95), mean with a band.
- **nonlinear** (experiment 4): the nonlinear 2-state benchmark (:mod:`toolbox.models.nonlinear2`,
  Zhang, Wei & Luo 2008) through :mod:`toolbox.adp.tasks_nonlinear`: learning curves over runs
  of HDP(0), HDP(0.95), NSHDP(0.95) and GrHDP, mean with a band, of (a) the critic's MSE against
  the grid-computed optimal value ``-V*`` and (b) the actor's cost gap to ``V*``.

``python -m toolbox.experiments.adp_plants [--part P|all]`` (``P`` in :data:`PARTS`) writes
``reports/adp_plants.md`` and ``reports/figures/adp_plants_*.png``, and keeps each part's raw
numbers in ``reports/figures/adp_plants_<part>.json`` so parts can be run as separate commands
(each under 10 minutes on 2 cores). ``TOOLBOX_FAST=1`` shrinks every budget (the tests).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch

from toolbox.adp import make_agent, runner, tasks
from toolbox.adp.common import DTYPE
from toolbox.adp.noise import Noise
from toolbox.base import budget

#: the parts, each one command under 10 minutes; the two ``twins-*`` make one table.
_TWIN_PARTS: dict[str, tuple[tuple[str, str], ...]] = {
    "twins-adhdp-analytic": (("ADHDP", "cartpole"),),
    "twins-adhdp-mjcf": (("ADHDP", "mjcf:cartpole"),),
    "twins-hdp": (("HDP(0.95)", "cartpole"), ("HDP(0.95)", "mjcf:cartpole")),
}
_DMC_PARTS: dict[str, tuple[str, ...]] = {
    "dmc-adhdp": ("ADHDP",), "dmc-hdp": ("HDP(0.95)",), "dmc-nshdp": ("NSHDP(0.95)",)}
PARTS = (*_TWIN_PARTS, *_DMC_PARTS, "dmc-baselines", "nonlinear")
REPORTS = Path(__file__).resolve().parents[2] / "reports"

#: experiment 2: algorithm label -> (algo, options); the cart-pole defaults of experiment 1.
TWIN_ALGOS: dict[str, tuple[str, dict[str, Any]]] = {
    "ADHDP": ("adhdp", {}),
    "HDP(0.95)": ("hdp-lambda", {"lam": 0.95}),
}

#: experiment 3: the reward is in [0, 1] per step, so the actor's desired objective is the
#: value of reward 1 forever, ``1 / (1 - gamma) = 20`` (``U_c = 0`` is the failure-signal case).
#: The positive reward keeps the TD error above Si & Wang's tolerances, so every step would run
#: all 50 + 100 internal cycles (53 and 101 ms per batched step for ADHDP and NSHDP, 3 runs);
#: the on-line learners are capped at 10 + 10 cycles to fit the 10-minute budget.
_DMC_CYCLES = {"critic_cycles": 10, "actor_cycles": 10}
DMC_ALGOS: dict[str, tuple[str, dict[str, Any]]] = {
    "ADHDP": ("adhdp", {"u_c": 20.0, **_DMC_CYCLES}),
    "HDP(0.95)": ("hdp-lambda", {"lam": 0.95, "u_c": 20.0}),
    "NSHDP(0.95)": ("nshdp", {"lam": 0.95, "u_c": 20.0, **_DMC_CYCLES}),
}

#: experiment 4: networks with biases (the value is an even function of the state, which a
#: bias-free tanh network, an odd function, cannot represent), constant rates, one update cycle
#: per step for the on-line learners (as in the LQ check, :mod:`toolbox.experiments.adp_lq`).
_ONLINE = {"bias": True, "lr_decay": 0.0, "critic_cycles": 1, "actor_cycles": 1,
           "critic_tol": 0.0, "actor_tol": 0.0, "lr_critic": 0.02, "lr_critic_final": 0.02,
           "lr_actor": 0.002, "lr_actor_final": 0.002}
_BATCH = {"bias": True, "window": 30, "lr_critic": 0.02, "lr_actor": 0.002}
NONLINEAR_ALGOS: dict[str, tuple[str, dict[str, Any]]] = {
    "HDP(0)": ("hdp-lambda", {**_BATCH, "lam": 0.0}),
    "HDP(0.95)": ("hdp-lambda", {**_BATCH, "lam": 0.95}),
    "NSHDP(0.95)": ("nshdp", {**_ONLINE, "lam": 0.95}),
    "GrHDP": ("grhdp", {**_ONLINE, "lr_goal": 0.02, "goal_cycles": 1, "goal_tol": 0.0}),
}
#: experiment 4's plant: start square and action bound (``u = u_max a``).
NONLINEAR_TASK = {"domain": 0.5, "u_max": 1.0, "episode_steps": 30}
NONLINEAR_EXPLORE = 0.1


def fast() -> bool:
    """``TOOLBOX_FAST=1`` in the environment (tiny budgets).

    Examples
    --------
    >>> isinstance(fast(), bool)
    True
    """
    return budget().fast


def budgets() -> dict[str, dict[str, int]]:
    """The run/trial/episode budgets of each part (full, or tiny under ``TOOLBOX_FAST``).

    Examples
    --------
    >>> sorted(budgets())
    ['dmc', 'nonlinear', 'twins']
    """
    if fast():
        return {"twins": {"runs": 2, "max_trials": 3, "success_steps": 50},
                "dmc": {"runs": 2, "episodes": 2, "time_limit": 0.2},
                "nonlinear": {"runs": 2, "episodes": 4, "every": 2, "grid": 5, "points": 21}}
    return {"twins": {"runs": 20, "max_trials": 50, "success_steps": 1000},
            "dmc": {"runs": 3, "episodes": 10, "time_limit": 10.0},
            "nonlinear": {"runs": 10, "episodes": 300, "every": 10, "grid": 11, "points": 101}}


def twins(*, runs: int, max_trials: int, success_steps: int, seed: int = 0,
          cells: tuple[tuple[str, str], ...] = tuple(
              (a, p) for a in TWIN_ALGOS for p in ("cartpole", "mjcf:cartpole"))
          ) -> dict[str, Any]:
    """Experiment 2: success and trials on ``cartpole`` and ``mjcf:cartpole``, per algorithm.

    Examples
    --------
    >>> out = twins(runs=1, max_trials=1, success_steps=5, cells=(("ADHDP", "mjcf:cartpole"),))
    >>> sorted(out["rows"][0])[:3]
    ['algo', 'diverged', 'mean_trials']
    """
    rows = []
    for label, plant in cells:
        algo, options = TWIN_ALGOS[label]
        task = tasks.make(plant)
        agent = make_agent(algo, task, runs=runs, seed=seed, **options)
        res = runner.train(agent, task, runs=runs, seed=seed, success_steps=success_steps,
                           max_trials=max_trials, progress_bar=False)
        s = res.summary()
        rows.append({"algo": label, "plant": plant, **{k: s[k] for k in (
            "success_rate", "mean_trials", "std_trials", "runs", "diverged", "trials",
            "success", "steps", "wall_s")}})
    return {"rows": rows, "seed": seed, "max_trials": max_trials, "success_steps": success_steps}


def dmc(*, runs: int, episodes: int, time_limit: float, seed: int = 0,
        algos: tuple[str, ...] = tuple(DMC_ALGOS)) -> dict[str, Any]:
    """Experiment 3: per-episode returns on ``dmc:cartpole-balance``, per algorithm.

    Examples
    --------
    >>> out = dmc(runs=1, episodes=1, time_limit=0.05, algos=("ADHDP",))
    >>> len(out["curves"]["ADHDP"]["returns"][0])
    1
    """
    from toolbox.adp.tasks_dmc import make_dmc

    curves = {}
    for label in algos:
        algo, options = DMC_ALGOS[label]
        task = make_dmc("dmc:cartpole-balance", time_limit=time_limit)
        agent = make_agent(algo, task, runs=runs, seed=seed, **options)
        res = runner.train(agent, task, runs=runs, seed=seed, max_trials=episodes,
                           progress_bar=False)
        curves[label] = {"returns": res.episode_returns, "diverged": int(res.diverged.sum()),
                         "wall_s": res.wall_s, "steps": res.steps}
    return {"curves": curves, "seed": seed, "episode_steps": task.episode_steps,
            "episodes": episodes, "runs": runs}


def dmc_baselines(*, runs: int, time_limit: float, seed: int = 0, **_: Any) -> dict[str, Any]:
    """Returns of fixed policies on dm_control's own ``cartpole-balance`` (environment seeds
    ``seed .. seed + runs - 1``): zero force, full force +1, uniform random actions.

    Examples
    --------
    >>> sorted(dmc_baselines(runs=1, time_limit=0.05)["returns"])
    ['+1', 'random', 'zero']
    """
    from dm_control import suite

    out: dict[str, list[float]] = {}
    for name in ("zero", "+1", "random"):
        out[name] = []
        for k in range(runs):
            env = suite.load("cartpole", "balance",
                             task_kwargs={"random": seed + k, "time_limit": time_limit})
            rng = np.random.default_rng(seed + k)
            ts, total = env.reset(), 0.0
            while not ts.last():
                a = {"zero": 0.0, "+1": 1.0}.get(name, None)
                ts = env.step(np.array([rng.uniform(-1, 1) if a is None else a]))
                total += ts.reward
            out[name].append(total)
    return {"returns": out, "runs": runs, "time_limit": time_limit}


def grid_values(agent: Any, obs: torch.Tensor) -> torch.Tensor:
    """The critic's ``J(x, A(x))`` ``(R, B)`` at observations ``(B, n)``, every run.

    Uses only the agents' public ``act`` and ``value`` (one call per state).

    Examples
    --------
    >>> from toolbox.adp.tasks_nonlinear import Nonlinear2Task
    >>> task = Nonlinear2Task()
    >>> agent = make_agent("hdp-lambda", task, runs=2, seed=0)
    >>> tuple(grid_values(agent, task.evaluation_states(3)).shape)
    (2, 9)
    """
    with torch.no_grad():
        cols = []
        for k in range(obs.shape[0]):
            o = obs[k].expand(agent.runs, -1)
            cols.append(agent.value(o, agent.act(o)))
        return torch.stack(cols, 1)


def policy_cost(agent: Any, task: Any, x0: torch.Tensor,
                horizon: int = 60) -> tuple[torch.Tensor, torch.Tensor]:
    """Discounted cost ``sum_k gamma^k U`` of each run's actor from states ``x0`` ``(B, 2)``.

    Rolls the actor (no noise) on the exact dynamics for ``horizon`` steps. The actor is
    evaluated on the whole batch at once through ``agent.nets[agent.actor_name]`` (the network
    :meth:`toolbox.adp.common.Agent.act` calls with one state per run).

    Returns
    -------
    cost : ``(R, B)``.
    stable : ``(R, B)`` the closed loop ended within ``0.01`` of the origin (a finite cost).

    Examples
    --------
    >>> from toolbox.adp.tasks_nonlinear import Nonlinear2Task
    >>> task = Nonlinear2Task()
    >>> agent = make_agent("hdp-lambda", task, runs=2, seed=0)
    >>> cost, stable = policy_cost(agent, task, torch.zeros(1, 2, dtype=torch.float64))
    >>> float(cost.abs().max()), bool(stable.all())
    (0.0, True)
    """
    from toolbox.models import nonlinear2 as model

    net, params = agent.nets[agent.actor_name], agent.params[agent.actor_name]
    with torch.no_grad():
        x = x0[None].expand(agent.runs, -1, -1).clone()
        cost = torch.zeros(agent.runs, x0.shape[0], dtype=DTYPE)
        for k in range(horizon):
            cmd = task.command(net.forward(params, task.observe(x))[0])
            cost += task.gamma**k * model.utility(x, cmd, task.params)
            x = task.step(x, cmd)
        stable = torch.isfinite(cost) & (x.abs().amax(-1) < 0.01)
        return cost, stable


def nonlinear(*, runs: int, episodes: int, every: int, grid: int, points: int,
              seed: int = 0) -> dict[str, Any]:
    """Experiment 4: critic MSE against ``-V*`` and actor cost gap, every ``every`` episodes.

    Parameters
    ----------
    runs, episodes : independent runs and training episodes (``episode_steps`` each).
    every : measure after every ``every`` episodes (and before training).
    grid : the measurement states are a ``grid x grid`` square over the start square.
    points : nodes per axis of the value-iteration reference.
    seed : seed of weights, states and exploration.

    Examples
    --------
    >>> out = nonlinear(runs=1, episodes=1, every=1, grid=3, points=21)
    >>> out["episodes_at"], len(out["curves"]["GrHDP"]["critic_mse"][0])
    ([0, 1], 2)
    """
    from toolbox.adp.tasks_nonlinear import Nonlinear2Task, reference

    task = Nonlinear2Task(**NONLINEAR_TASK)
    x_eval = task.evaluation_states(grid)
    start = time.perf_counter()
    ref = reference(task.system, task.gamma, task.u_max, points)
    v_star = torch.as_tensor(ref(x_eval.numpy()), dtype=DTYPE)
    ref_s = time.perf_counter() - start
    at = [0, *range(every, episodes + 1, every)]
    curves = {}
    for label, (algo, options) in NONLINEAR_ALGOS.items():
        agent = make_agent(algo, task, runs=runs, seed=seed, **options)
        mse, gap, stab = [], [], []
        returns, t0 = [[] for _ in range(runs)], time.perf_counter()
        diverged = np.zeros(runs, dtype=bool)
        for ep in range(episodes + 1):
            if ep in at:
                j = grid_values(agent, task.observe(x_eval))
                mse.append(((j + v_star[None]) ** 2).mean(1).tolist())
                cost, stable = policy_cost(agent, task, x_eval)
                excess = torch.where(stable, cost - v_star[None], 0.0).sum(1)
                count = stable.sum(1)
                gap.append(torch.where(count > 0, excess / count.clamp(min=1), torch.nan).tolist())
                stab.append(stable.to(DTYPE).mean(1).tolist())
            if ep == episodes:
                break
            res = runner.train(agent, task, runs=runs, seed=seed * 100_003 + ep + 1,
                               noise=Noise(explore=NONLINEAR_EXPLORE), max_trials=1,
                               progress_bar=False)
            diverged |= res.diverged
            for i in range(runs):
                returns[i].extend(res.episode_returns[i])
        curves[label] = {"critic_mse": np.array(mse).T.tolist(), "cost_gap": np.array(gap).T.tolist(),
                         "stable_fraction": np.array(stab).T.tolist(),
                         "returns": returns, "diverged": int(diverged.sum()),
                         "wall_s": time.perf_counter() - t0}
    return {"curves": curves, "episodes_at": at, "seed": seed, "runs": runs,
            "v_star_mean": float(v_star.mean()), "v_star_ms": float((v_star**2).mean()),
            "reference": {"points": points, "iterations": ref.iterations,
                          "residual": ref.residual, "half_width": ref.half_width,
                          "wall_s": ref_s}, "task": {**NONLINEAR_TASK, "gamma": task.gamma,
                                                     "system": task.system}}


def _band_plot(ax: Any, x: np.ndarray, runs: np.ndarray, label: str, log: bool = False) -> None:
    runs = np.asarray(runs, dtype=float)
    finite = np.where(np.isfinite(runs), runs, np.nan)
    mean, std = np.nanmean(finite, 0), np.nanstd(finite, 0)
    line = ax.plot(x, mean, label=label)[0]
    low = np.maximum(mean - std, np.nanmin(finite, 0)) if log else mean - std
    ax.fill_between(x, low, mean + std, color=line.get_color(), alpha=0.2)


def figures(results: dict[str, Any], folder: Path) -> list[Path]:
    """Write the figures of the parts present in ``results``; return their paths.

    Examples
    --------
    >>> import tempfile
    >>> figures({}, Path(tempfile.mkdtemp()))
    []
    """
    import matplotlib.pyplot as plt

    folder.mkdir(parents=True, exist_ok=True)
    out = []
    if "twins" in results:
        rows = results["twins"]["rows"]
        fig, ax = plt.subplots(1, 2, figsize=(9, 3.5))
        labels = [f"{r['algo']}\n{r['plant']}" for r in rows]
        ax[0].bar(labels, [r["success_rate"] for r in rows])
        ax[0].set_ylabel("success %")
        ax[1].bar(labels, [r["mean_trials"] or 0 for r in rows],
                  yerr=[r["std_trials"] or 0 for r in rows])
        ax[1].set_ylabel("mean trials (successful runs)")
        for a in ax:
            a.tick_params(axis="x", labelsize=7)
        fig.suptitle("cart-pole: analytic vs MJCF twin")
        fig.tight_layout()
        out.append(folder / "adp_plants_twins.png")
        fig.savefig(out[-1], dpi=110)
        plt.close(fig)
    if "dmc" in results:
        fig, ax = plt.subplots(figsize=(6, 3.5))
        for label, c in results["dmc"]["curves"].items():
            n = min(len(r) for r in c["returns"])
            _band_plot(ax, np.arange(1, n + 1), np.array([r[:n] for r in c["returns"]]), label)
        ax.set_xlabel("episode")
        ax.set_ylabel("episode return")
        ax.set_title("dm_control cartpole-balance (mean +/- 1 std over runs)")
        ax.legend()
        fig.tight_layout()
        out.append(folder / "adp_plants_dmc.png")
        fig.savefig(out[-1], dpi=110)
        plt.close(fig)
    if "nonlinear" in results:
        r = results["nonlinear"]
        fig, ax = plt.subplots(1, 3, figsize=(14, 3.8))
        x = np.array(r["episodes_at"])
        for label, c in r["curves"].items():
            _band_plot(ax[0], x, np.array(c["critic_mse"]), label, log=True)
            _band_plot(ax[1], x, np.array(c["stable_fraction"]), label)
            _band_plot(ax[2], x, np.array(c["cost_gap"], dtype=float), label)
        ax[0].set_yscale("log")
        ax[0].set_ylabel("critic MSE vs -V* on the grid")
        ax[1].set_ylabel("fraction of grid states stabilised")
        ax[2].set_ylabel("actor cost - V* (stabilised states)")
        for a in ax:
            a.set_xlabel("episode")
            a.legend(fontsize=7)
        fig.suptitle("nonlinear2 (Zhang, Wei & Luo 2008): mean +/- 1 std over runs")
        fig.tight_layout()
        out.append(folder / "adp_plants_nonlinear.png")
        fig.savefig(out[-1], dpi=110)
        plt.close(fig)
    return out


def _fmt(v: Any, spec: str = ".1f") -> str:
    return "-" if v is None else format(v, spec)


def markdown(results: dict[str, Any], commands: dict[str, str]) -> str:
    """The report ``reports/adp_plants.md`` for the parts present in ``results``.

    Examples
    --------
    >>> markdown({}, {}).splitlines()[0]
    '# HDP family on more plants (issue 5, experiments 2-4)'
    """
    lines = ["# HDP family on more plants (issue 5, experiments 2-4)", "",
             ("Written by `python -m toolbox.experiments.adp_plants` "
             "(`toolbox/experiments/adp_plants.py`). Shared 2-core CPU machine, one torch "
             "thread, other jobs beside it (wall times are pessimistic). Raw numbers per part: "
             "`reports/figures/adp_plants_<part>.json`. Nothing was tuned after looking at "
             "these results except where said."), ""]
    if fast():
        lines += ["**TOOLBOX_FAST=1: tiny budgets, the numbers mean nothing.**", ""]
    if "twins" in results:
        t = results["twins"]
        lines += ["## Experiment 2: cart-pole, analytic twin vs MJCF twin", "",
                  f"Command: `{commands.get('twins', '')}`", "",
                  (f"Same seed ({t['seed']}), same initial-state draws and agents on both "
                  f"plants; success = a trial of {t['success_steps']} steps within "
                  f"{t['max_trials']} trials. `cartpole`: Euler 0.02 s on the equations; "
                  "`mjcf:cartpole`: MuJoCo RK4 2 x 0.01 s with frictionloss (Coulomb-like) "
                  "cart friction. Defaults of experiment 1 (bias-free networks, Si & Wang "
                  "cycles), binary +/-10 N, no noise. A run that needs more than "
                  f"{t['max_trials']} trials counts as a failure, so the rows are censored "
                  "there (experiment 1, 1000 trials allowed, 100 runs: medians 9 trials for "
                  "ADHDP and 61 for HDP(0.95), `reports/adp_cartpole.md`). With 20 runs a "
                  "difference of a few runs in the success rate is within chance."), "",
                  ("| algorithm | plant | success % | mean trials (std) | runs | diverged "
                  "| batched steps | wall s |"), "|---|---|---|---|---|---|---|---|"]
        for r in t["rows"]:
            lines.append(f"| {r['algo']} | {r['plant']} | {r['success_rate']:.0f} | "
                         f"{_fmt(r['mean_trials'])} ({_fmt(r['std_trials'])}) | {r['runs']} | "
                         f"{r['diverged']} | {r['steps']} | {r['wall_s']:.0f} |")
        lines += [""]
        from scipy.stats import fisher_exact

        for label in dict.fromkeys(r["algo"] for r in t["rows"]):
            pair = {r["plant"]: r for r in t["rows"] if r["algo"] == label}
            if len(pair) == 2:
                a, m = pair["cartpole"], pair["mjcf:cartpole"]
                ok_a = round(a["success_rate"] * a["runs"] / 100)
                ok_m = round(m["success_rate"] * m["runs"] / 100)
                p = fisher_exact([[ok_a, a["runs"] - ok_a], [ok_m, m["runs"] - ok_m]]).pvalue
                lines.append(f"- {label}: {ok_a}/{a['runs']} (analytic) vs {ok_m}/{m['runs']} "
                             f"(MJCF) successes, Fisher exact p = {p:.2f}.")
        lines += ["", "Trials per run (the trial of success, or the trials used):", ""]
        for r in t["rows"]:
            lines.append(f"- {r['algo']} on {r['plant']}: {r['trials']}")
        lines += ["", "![twins](figures/adp_plants_twins.png)", ""]
    if "dmc" in results:
        d = results["dmc"]
        lines += ["## Experiment 3: dm_control `cartpole-balance`", "",
                  f"Command: `{commands.get('dmc', '')}`", "",
                  (f"{d['runs']} runs x {d['episodes']} episodes of {d['episode_steps']} steps "
                  "(dm_control's own physics, initial states and smooth reward in [0, 1] per "
                  "step, so an episode return is at most "
                  f"{d['episode_steps']}). Kept small: each batched step costs a Python "
                  "loop over the runs' environments. The actor's desired objective is "
                  "`U_c = 20` (= 1/(1-gamma), the value of reward 1 forever) instead of the "
                  "failure-signal `U_c = 0`; ADHDP and NSHDP run at most 10 critic and 10 "
                  "actor cycles per step (Si & Wang's 50 + 100 would all run, since the "
                  "positive reward keeps the error above their tolerances: 53 and 101 ms per "
                  "batched step; a first attempt with them ran out of the 10-minute budget); "
                  "everything else is the cart-pole default "
                  "(bias-free networks, Si & Wang rates). The observation is dm_control's "
                  "(cart position, cos, sin of the pole angle, two velocities), unscaled."), "",
                  ("| algorithm | first-episode return (mean) | last-episode return (mean) | "
                  "best return | diverged | wall s |"), "|---|---|---|---|---|---|"]
        for label, c in d["curves"].items():
            first = np.mean([r[0] for r in c["returns"] if r])
            last = np.mean([r[-1] for r in c["returns"] if r])
            best = max(max(r) for r in c["returns"] if r)
            lines.append(f"| {label} | {first:.1f} | {last:.1f} | {best:.1f} | "
                         f"{c['diverged']} | {c['wall_s']:.0f} |")
        base = results.get("dmc_baselines")
        if base:
            lines += ["", ("Fixed policies on the same task (dm_control's environment stepped "
                      f"directly, {base['runs']} seeds; `{base.get('command', '')}`): "
                      + "; ".join(f"{k}: " + ", ".join(f"{v:.1f}" for v in vals)
                                  for k, vals in base["returns"].items()) + ".")]
            plus = float(np.mean(base["returns"]["+1"]))
            for label, c in d["curves"].items():
                last = float(np.mean([r[-1] for r in c["returns"] if r]))
                if abs(last - plus) < 0.02 * plus:
                    lines += ["", (f"- {label}: the last-episode return ({last:.1f}) is the "
                              f"constant full-force policy's ({plus:.1f}), far below zero "
                              "force: consistent with an actor locked into one saturated force "
                              "(as experiment 1's networks with biases did; here the observed "
                              "cos(angle) ~ 1 is a constant input, i.e. a bias).")]
        lines += ["", "Returns per run and episode:", ""]
        for label, c in d["curves"].items():
            lines.append(f"- {label}: " + "; ".join(
                "[" + ", ".join(f"{v:.1f}" for v in r) + "]" for r in c["returns"]))
        lines += ["", "![dmc](figures/adp_plants_dmc.png)", ""]
    if "nonlinear" in results:
        r = results["nonlinear"]
        ref, task = r["reference"], r["task"]
        lines += ["## Experiment 4: nonlinear 2-state benchmark", "",
                  f"Command: `{commands.get('nonlinear', '')}`", "",
                  ("Plant: `models/nonlinear2.py`, system `zhang2008` (H. Zhang, Q. Wei, Y. Luo, "
                  "IEEE TSMC-B 38(4), 2008): `x1+ = -0.8 x2`, `x2+ = sin(0.8 x1 - x2) + 1.8 x2 "
                  "- x2 u`, utility `x'x + u^2`, discount "
                  f"{task['gamma']}. Episodes of {task['episode_steps']} steps from states "
                  f"uniform in [-{task['domain']}, {task['domain']}]^2, `u = "
                  f"{task['u_max']} a` for the actor output `a` in [-1, 1], Gaussian exploration "
                  f"N(0, {NONLINEAR_EXPLORE}^2) on `a`. (From [-1, 1]^2 the plant is open-loop "
                  "unstable and the untrained actors drove the states to overflow, so the start "
                  "square is [-0.5, 0.5]^2.)"), "",
                  ("Reference `V*`: modified policy iteration on a "
                  f"{ref['points']} x {ref['points']} grid over [-{ref['half_width']}, "
                  f"{ref['half_width']}]^2 (cubic-spline interpolation, 81 actions refined by "
                  f"a parabola), {ref['iterations']} greedy steps, last change "
                  f"{ref['residual']:.1e}, {ref['wall_s']:.1f} s. It is checked in "
                  "`tests/test_adp_plants.py` against the discounted LQ value of the "
                  "linearisation near the origin and by rolling out its greedy policy on the "
                  "exact dynamics."), "",
                  ("Curves, measured on a grid over the start square every "
                  f"{r['episodes_at'][1] - r['episodes_at'][0] if len(r['episodes_at']) > 1 else 0}"
                  " episodes (and before training): (a) the critic MSE `mean_x (J(x, A(x)) + "
                  "V*(x))^2` through the agents' `value` (for NSHDP its one-step critic CN(0)); "
                  "the critic estimates the return of the reward `-U`, so it should "
                  "approach `-V*` as its policy approaches the optimal one, so (a) mixes critic "
                  "error and policy sub-optimality; (b) the fraction of grid states from which the "
                  "actor alone (no noise, exact plant, 60 steps) brings the state within 0.01 of "
                  "the origin; (c) on those states, the mean of `C_A(x) - V*(x)`, `C_A` the "
                  "actor's discounted cost over the 60 steps. For scale: mean `V*` over the grid "
                  f"{r['v_star_mean']:.3f}, mean `V*^2` {r['v_star_ms']:.3f} (the MSE of a zero "
                  f"critic). Band: +/- 1 std over {r['runs']} runs. (A first run of this "
                  "part averaged `C_A - V*` over all grid states; a few diverging closed loops "
                  "(costs near 1e38) swamped it, so it was split into (b) and (c); the "
                  "training settings were not changed.)"), "",
                  ("Settings (ours, chosen before these runs from short probes; the papers' "
                  "settings are not known): networks with biases (the value is even in `x`; a "
                  "bias-free tanh network is odd and cannot fit it), 6 hidden units, constant "
                  "rates 0.02 (critic) and 0.002 (actor); HDP(lambda) learns from each 30-step "
                  "episode as one batch; NSHDP and GrHDP one update cycle per step."), "",
                  ("| algorithm | critic MSE at 0 | critic MSE at end (mean, std) | stabilised "
                  "at 0 | stabilised at end (mean, std) | cost gap at 0 | cost gap at end | "
                  "diverged | wall s |"),
                  "|---|---|---|---|---|---|---|---|---|"]
        for label, c in r["curves"].items():
            m, st = np.array(c["critic_mse"]), np.array(c["stable_fraction"])
            g = np.array(c["cost_gap"], dtype=float)
            lines.append(f"| {label} | {np.mean(m[:, 0]):.4f} | {np.mean(m[:, -1]):.4f} "
                         f"({np.std(m[:, -1]):.4f}) | {np.mean(st[:, 0]):.3f} | "
                         f"{np.mean(st[:, -1]):.3f} ({np.std(st[:, -1]):.3f}) | "
                         f"{np.nanmean(g[:, 0]):.4f} | {np.nanmean(g[:, -1]):.4f} | "
                         f"{c['diverged']} | {c['wall_s']:.0f} |")
        for key, title in (("critic_mse", "critic MSE"), ("stable_fraction", "stabilised fraction"),
                           ("cost_gap", "cost gap on stabilised states")):
            lines += ["", f"Mean {title} at each measurement (episodes {r['episodes_at']}):", ""]
            for label, c in r["curves"].items():
                lines.append(f"- {label}: " + ", ".join(
                    f"{v:.4f}" for v in np.nanmean(np.array(c[key], dtype=float), 0)))
        lines += ["", "![nonlinear](figures/adp_plants_nonlinear.png)", ""]
    return "\n".join(lines) + "\n"


def run(parts: tuple[str, ...] = PARTS, *, seed: int = 0, reports: Path = REPORTS,
        command: str = "python -m toolbox.experiments.adp_plants") -> Path:
    """Run ``parts``, keep their raw JSON, and rewrite the report from every part on disk.

    Examples
    --------
    >>> import tempfile
    >>> run((), reports=Path(tempfile.mkdtemp())).name
    'adp_plants.md'
    """
    for part in parts:
        if part not in PARTS:
            raise ValueError(f"part={part!r} is not known; allowed: {', '.join(PARTS)}, all")
    torch.set_num_threads(1)
    folder = reports / "figures"
    folder.mkdir(parents=True, exist_ok=True)
    b = budgets()
    prefix = "TOOLBOX_FAST=1 " if fast() else ""
    for part in parts:
        if part in _TWIN_PARTS:
            out = twins(seed=seed, cells=_TWIN_PARTS[part], **b["twins"])
        elif part in _DMC_PARTS:
            out = dmc(seed=seed, algos=_DMC_PARTS[part], **b["dmc"])
        elif part == "dmc-baselines":
            out = dmc_baselines(seed=seed, **b["dmc"])
        else:
            out = nonlinear(seed=seed, **b[part])
        out["command"] = f"{prefix}OMP_NUM_THREADS=1 {command} --part {part} --seed {seed}"
        (folder / f"adp_plants_{part}.json").write_text(json.dumps(out))
    results: dict[str, Any] = {}
    commands: dict[str, str] = {}
    for part in PARTS:
        path = folder / f"adp_plants_{part}.json"
        if not path.exists():
            continue
        data = json.loads(path.read_text())
        if part in _TWIN_PARTS:
            merged = results.setdefault("twins", {**data, "rows": []})
            merged["rows"] += data["rows"]
            commands["twins"] = "; ".join(filter(None, [commands.get("twins"), data["command"]]))
        elif part == "dmc-baselines":
            results["dmc_baselines"] = data
        elif part in _DMC_PARTS:
            merged = results.setdefault("dmc", {**data, "curves": {}})
            merged["curves"].update(data["curves"])
            commands["dmc"] = "; ".join(filter(None, [commands.get("dmc"), data["command"]]))
        else:
            results[part] = data
            commands[part] = data.get("command", "")
    figures(results, folder)
    report = reports / "adp_plants.md"
    report.write_text(markdown(results, commands))
    return report


def main(argv: list[str] | None = None) -> int:
    """``python -m toolbox.experiments.adp_plants [--part P] [--seed S]``.

    Examples
    --------
    >>> main(["--part", "nope"])
    Traceback (most recent call last):
    ...
    ValueError: part='nope' is not known; allowed: twins-adhdp-analytic, twins-adhdp-mjcf, twins-hdp, dmc-adhdp, dmc-hdp, dmc-nshdp, dmc-baselines, nonlinear, all
    """
    parser = argparse.ArgumentParser(prog="python -m toolbox.experiments.adp_plants")
    parser.add_argument("--part", default="all", help=f"{', '.join(PARTS)} or all")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    parts = PARTS if args.part == "all" else (args.part,)
    report = run(parts, seed=args.seed)
    print(report)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
