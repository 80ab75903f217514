"""The batched training loop: ``R`` runs of one agent on one task, advancing in lock-step.

``balance`` tasks (the cart-pole): a run learns until one trial lasts ``success_steps`` steps
(success; the run stops) or until ``max_trials`` trials have failed. After a failure the plant
restarts and the weights are kept (Si & Wang's protocol). ``episodes`` tasks: every run plays
``max_trials`` episodes of the task's length; the score is the return per episode.

Faults: after every step each run's weights and state are checked; a run with a non-finite or
exploding (``> 1e6``) weight, or a non-finite state, is marked *diverged*, counted as a failure,
frozen (its weights zeroed), and the other runs go on.
"""

from __future__ import annotations

import itertools
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import torch

from toolbox.adp.common import DTYPE, check_positive
from toolbox.adp.noise import Noise
from toolbox.progress import progress


@dataclass
class TrainResult:
    """What a batched training produced, per run.

    Attributes
    ----------
    success : ``(R,)`` the run learned to balance (``balance``) or finished (``episodes``).
    trials : ``(R,)`` the trial on which the run succeeded, or the trials it used.
    diverged : ``(R,)`` the run was stopped for non-finite or exploding weights.
    episode_returns : per run, the return of every finished trial/episode.
    trial_steps : per run, the length of every finished trial/episode.
    steps : batched steps taken.
    wall_s : seconds.
    last_trial : traces of the recorded run's last trial (``obs``, ``u``, ``r``, ``value``,
        ``state``), when recording was asked for.
    unfinished : ``(R,)`` the run was still learning when the ``max_steps`` budget ran out
        (counted as a failure).
    """

    success: np.ndarray
    trials: np.ndarray
    diverged: np.ndarray
    episode_returns: list[list[float]]
    trial_steps: list[list[int]]
    steps: int
    wall_s: float
    last_trial: dict[str, np.ndarray] = field(default_factory=dict)
    unfinished: np.ndarray | None = None

    def summary(self) -> dict[str, Any]:
        """Success rate (%), mean/std trials over successful runs, and the per-run numbers.

        Examples
        --------
        >>> r = TrainResult(np.array([True, False]), np.array([4, 10]), np.array([False, True]),
        ...                 [[], []],
        ...                 [[], []], 10, 0.1)
        >>> r.summary()["success_rate"], r.summary()["mean_trials"]
        (50.0, 4.0)
        """
        ok = self.success
        trials = self.trials[ok]
        return {"success_rate": 100.0 * float(ok.mean()),
                "mean_trials": float(trials.mean()) if trials.size else None,
                "std_trials": float(trials.std()) if trials.size else None,
                "runs": int(ok.size), "diverged": int(self.diverged.sum()),
                "diverged_runs": np.flatnonzero(self.diverged).tolist(),
                "unfinished": 0 if self.unfinished is None else int(self.unfinished.sum()),
                "trials": self.trials.tolist(), "success": ok.tolist(),
                "steps": self.steps, "wall_s": self.wall_s}


def train(agent: Any, task: Any, *, runs: int, seed: int, noise: Noise | None = None,
          success_steps: int = 1000, max_trials: int = 1000, record: int | None = None,
          progress_bar: bool | None = None, max_steps: int | None = None,
          callback: Callable[[int, Any, torch.Tensor], None] | None = None) -> TrainResult:
    """Train ``runs`` independent runs of ``agent`` on ``task`` together.

    Parameters
    ----------
    agent : a batched agent (``act``, ``learn``, ``healthy``, ``freeze``) built for ``runs``.
    task : a batched task (:mod:`toolbox.adp.tasks`).
    runs : number of runs ``R`` (must match the agent).
    seed : seed of the initial states and of all noise.
    noise : sensor, actuator and exploration noise.
    success_steps : a trial this long is a success (``balance`` tasks).
    max_trials : the most trials (``balance``) or the number of episodes (``episodes``).
    record : index of a run whose last trial is traced (for figures), or ``None``.
    progress_bar : draw a progress bar (default: on a terminal).
    max_steps : stop after this many batched steps (the runs still learning count as failed).
    callback : called as ``callback(step, agent, ended)`` after every batched step (``ended``:
        ``(R,)`` the runs whose trial or episode ended at this step), e.g. to record learning
        curves; it must not change the agent.

    Returns
    -------
    TrainResult

    Examples
    --------
    >>> from toolbox.adp import adhdp, tasks
    >>> agent = adhdp.ADHDP(adhdp.ADHDPConfig(), 4, 1, runs=2, seed=0)
    >>> res = train(agent, tasks.make("cartpole"), runs=2, seed=0, success_steps=50, max_trials=20)
    >>> res.trials.shape
    (2,)
    """
    noise = noise or Noise()
    check_positive("runs", runs, integer=True)
    if runs != getattr(agent, "runs", runs):
        raise ValueError(f"runs={runs} does not match the agent, which holds {agent.runs} runs; "
                         f"allowed: runs={agent.runs} (or build the agent with runs={runs})")
    check_positive("success_steps", success_steps, integer=True)
    check_positive("max_trials", max_trials, integer=True)
    if max_steps is not None:
        check_positive("max_steps", max_steps, integer=True)
    episodes = task.mode == "episodes"
    length = task.episode_steps if episodes else success_steps
    gen = torch.Generator().manual_seed(seed)
    start = time.perf_counter()
    x0 = task.initial_states(runs, gen)
    x = task.restart(x0, gen)
    trials = torch.ones(runs, dtype=torch.long)
    trial_len = torch.zeros(runs, dtype=torch.long)
    active = torch.ones(runs, dtype=torch.bool)
    success = torch.zeros(runs, dtype=torch.bool)
    diverged = torch.zeros(runs, dtype=torch.bool)
    ret = torch.zeros(runs, dtype=DTYPE)
    returns: list[list[float]] = [[] for _ in range(runs)]
    lengths: list[list[int]] = [[] for _ in range(runs)]
    trace: dict[str, list[Any]] = {}
    last: dict[str, np.ndarray] = {}
    obs = noise.observe(task.observe(x), gen)
    steps = 0
    for steps in progress(itertools.count(1), desc=f"train {task.name}", unit="step",
                          total=min(max_steps or max_trials * length, max_trials * length),
                          postfix=lambda: f"{runs - int(active.sum())}/{runs} runs finished, "  # noqa: B023
                          f"trial {int(trials.max())}/{max_trials}", enabled=progress_bar):  # noqa: B023
        with torch.no_grad():
            u = noise.explore_action(agent.act(obs), gen)
            x_next = task.step(x, noise.actuate(task.command(u), gen))
            r, failed = task.reward(x, u, x_next)
            trial_len += 1
            done = trial_len >= length
            reset = failed | done
            obs_next = noise.observe(task.observe(x_next), gen)
            if record is not None:
                _trace(trace, agent, record, obs, u, r, x)
            agent.learn(obs, u, r, obs_next, failed, reset, active)
        ret += r
        ended = active & reset
        for i in torch.nonzero(ended).flatten().tolist():
            returns[i].append(float(ret[i]))
            lengths[i].append(int(trial_len[i]))
        ret = torch.where(reset, 0.0, ret)
        if callback is not None:
            callback(steps, agent, ended)
        if record is not None and bool(ended[record]):
            last = {k: torch.stack(v).numpy() for k, v in trace.items()}
            trace = {}
        if episodes:
            finished = ended & (trials >= max_trials)
            success |= finished
            trials = trials + (ended & ~finished).long()
            active &= ~finished
        else:
            won = active & done & ~failed
            lost = active & failed
            exhausted = lost & (trials >= max_trials)
            success |= won
            trials = trials + (lost & ~exhausted).long()
            active &= ~won & ~exhausted
        bad = active & ~(agent.healthy() & torch.isfinite(x_next).all(1))
        if bool(bad.any()):
            diverged |= bad
            active &= ~bad
            agent.freeze(bad)
        restart = task.restart(x0, gen)
        x = torch.where((reset | ~active)[:, None], restart, x_next)
        trial_len = torch.where(reset, 0, trial_len)
        obs = torch.where(reset[:, None], noise.observe(task.observe(x), gen), obs_next)
        if not bool(active.any()) or steps == max_steps:
            break
    return TrainResult(success.numpy(), trials.numpy(), diverged.numpy(), returns, lengths, steps,
                       time.perf_counter() - start, last, active.numpy().copy())


def _trace(trace: dict[str, list[Any]], agent: Any, i: int, obs: torch.Tensor, u: torch.Tensor,
           r: torch.Tensor, x: torch.Tensor) -> None:
    value = agent.value(obs, u)
    for key, v in (("obs", obs[i]), ("u", u[i]), ("r", r[i]), ("value", value[i]),
                   ("state", x[i])):
        trace.setdefault(key, []).append(v.clone())
