"""dm_control suite tasks (their physics, their reward) as batched learning tasks: ``dmc:<d>-<t>``.

``R`` suite environments, one per run, each seeded from the runner's generator. The task state
tensor is the MuJoCo physics state of each run (``physics.get_state()``: ``[qpos, qvel, act]``);
:meth:`DMCTask.step` puts it into the run's environment (only when it differs from what the
environment holds, so an uninterrupted episode is stepped exactly as ``Environment.step`` steps
it) and advances it as ``Environment.step`` does (``task.before_step``, ``physics.step`` with the
environment's sub-steps, ``task.after_step``), and takes the reward from ``task.get_reward``. The
agents see the environment's flattened observation (``task.get_observation`` of that state).

Episodes: the suite's time limit (cartpole: 10 s = 1000 steps of 0.01 s); the suite tasks here
have no failure signal (``get_termination`` is ``None``), so mode ``"episodes"``: a trial is an
episode, ``max_trials`` episodes per run, ``TrainResult.episode_returns`` their returns. Every
episode starts from the suite's own ``initialize_episode`` draw, from the run's environment
generator, one draw per episode (the sequence ``Environment.reset`` would give).

Examples
--------
>>> task = DMCTask("cartpole", "balance")
>>> x = task.initial_states(2, torch.Generator().manual_seed(0))
>>> task.obs_dim, task.episode_steps, tuple(x.shape)
(5, 1000, (2, 4))
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import torch
from dm_control import suite
from dm_control.rl import control

from toolbox.adp.common import DTYPE
from toolbox.xp import TORCH, Namespace


class DMCTask:
    """``R`` dm_control suite environments ``domain``-``task`` advanced together.

    Parameters
    ----------
    domain, task : a suite task (``suite.ALL_TASKS``).
    time_limit : episode length, s (cartpole's default, 10 s).

    Examples
    --------
    >>> DMCTask("cartpole", "balance").act_dim
    1
    """

    mode = "episodes"

    def __init__(self, domain: str = "cartpole", task: str = "balance",
                 time_limit: float = 10.0) -> None:
        if (domain, task) not in suite.ALL_TASKS:
            raise ValueError(f"task={domain}-{task!r} is not a dm_control suite task; allowed: "
                             f"{', '.join(f'{d}-{t}' for d, t in suite.ALL_TASKS[:6])}, ...")
        if not (isinstance(time_limit, (int, float)) and math.isfinite(time_limit)
                and time_limit > 0):
            raise ValueError(f"time_limit={time_limit!r} is not allowed; allowed: a finite "
                             "number > 0 (s)")
        self.domain, self.task_name, self.time_limit = domain, task, float(time_limit)
        self.name = f"dmc:{domain}-{task}"
        probe = self._env(0)
        spec = probe.action_spec()
        self.act_dim = int(np.prod(spec.shape))
        self.low = torch.tensor(np.array(spec.minimum, dtype=float), dtype=DTYPE)
        self.high = torch.tensor(np.array(spec.maximum, dtype=float), dtype=DTYPE)
        self.substeps = round(probe.control_timestep() / probe.physics.timestep())
        self.obs_dim = int(sum(np.prod(s.shape) for s in probe.observation_spec().values()))
        self.episode_steps = round(self.time_limit / probe.control_timestep())
        self.envs: list[control.Environment] = []
        self._scratch: list[Any] = []
        self._next: torch.Tensor | None = None

    def _env(self, seed: int) -> control.Environment:
        return suite.load(self.domain, self.task_name,
                          task_kwargs={"random": seed, "time_limit": self.time_limit})

    def _draw(self, i: int) -> np.ndarray:
        """One ``initialize_episode`` draw of run ``i`` (on its scratch physics)."""
        physics = self._scratch[i]
        with physics.reset_context():
            self.envs[i].task.initialize_episode(physics)
        return physics.get_state().copy()

    def initial_states(self, runs: int, generator: torch.Generator) -> torch.Tensor:
        """Build the ``runs`` environments (seeds from ``generator``) and draw first states."""
        seeds = torch.randint(0, 2**31 - 1, (runs,), generator=generator).tolist()
        self.envs = [self._env(int(s)) for s in seeds]
        self._scratch = [env.physics.copy(share_model=True) for env in self.envs]
        first = torch.as_tensor(np.stack([self._draw(i) for i in range(runs)]), dtype=DTYPE)
        self._next = torch.as_tensor(np.stack([self._draw(i) for i in range(runs)]), dtype=DTYPE)
        return first

    def restart(self, x0: torch.Tensor, generator: torch.Generator) -> torch.Tensor:
        """Each run's next episode start (drawn ahead; consumed when a run is stepped from it)."""
        if self._next is None:
            raise ValueError("restart() before initial_states(); allowed: initial_states first")
        return self._next.clone()

    def command(self, u: torch.Tensor) -> torch.Tensor:
        """The actor output clipped to the action bounds."""
        return torch.maximum(torch.minimum(u, self.high), self.low)

    def step(self, x: torch.Tensor, command: torch.Tensor) -> torch.Tensor:
        """One environment step per run; keeps the rewards for :meth:`reward`."""
        out, rewards = [], []
        cmd = command.detach().numpy()
        for i, env in enumerate(self.envs):
            state = x[i].detach().numpy()
            if self._next is not None and torch.equal(x[i], self._next[i]):
                self._next[i] = torch.as_tensor(self._draw(i), dtype=DTYPE)
            physics = env.physics
            if not np.array_equal(physics.get_state(), state):
                physics.set_state(state)
                physics.forward()
            env.task.before_step(cmd[i], physics)
            physics.step(self.substeps)
            env.task.after_step(physics)
            rewards.append(float(env.task.get_reward(physics)))
            out.append(physics.get_state().copy())
        x_next = torch.as_tensor(np.stack(out), dtype=DTYPE)
        self._last = (x_next, torch.tensor(rewards, dtype=DTYPE))
        return x_next

    def reward(self, x: torch.Tensor, u: torch.Tensor,
               x_next: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """The suite's reward of the last :meth:`step` (which must have produced ``x_next``)."""
        last = getattr(self, "_last", None)
        if last is None or last[0] is not x_next:
            raise ValueError("reward() needs the x_next of the last step(); allowed: call step "
                             "first and pass its result")
        return last[1], torch.zeros(x.shape[0], dtype=torch.bool)

    def observe(self, x: torch.Tensor) -> torch.Tensor:
        """The flattened suite observation of each run's state ``(R, obs_dim)``."""
        rows = []
        for i, physics in enumerate(self._scratch):
            physics.set_state(x[i].detach().numpy())
            physics.forward()
            obs = self.envs[i].task.get_observation(physics)
            rows.append(np.concatenate([np.asarray(v, dtype=float).ravel()
                                        for v in obs.values()]))
        return torch.as_tensor(np.stack(rows), dtype=DTYPE)

    def reward_grad_u(self, obs: Any, u: Any, ns: Namespace = TORCH) -> Any:
        """Not available from observations (the suite reward depends on the full state): zero.

        Model-based HDP (``--algo hdp``) uses it; the model-free family does not.
        """
        return 0 * u


def make_dmc(name: str = "dmc:cartpole-balance", **options: Any) -> DMCTask:
    """A :class:`DMCTask` from a ``dmc:<domain>-<task>`` name.

    Examples
    --------
    >>> make_dmc("dmc:cartpole-balance").name
    'dmc:cartpole-balance'
    """
    if not name.startswith("dmc:"):
        raise ValueError(f"name={name!r} is not allowed; allowed: dmc:<domain>-<task>")
    domain, _, task = name[4:].partition("-")
    return DMCTask(domain, task, **options)


def cartpole_balance(**options: Any) -> DMCTask:
    """dm_control's ``cartpole-balance`` (``dmc:cartpole-balance`` in :mod:`toolbox.adp.tasks`).

    Examples
    --------
    >>> cartpole_balance(time_limit=0.2).episode_steps
    20
    """
    return make_dmc("dmc:cartpole-balance", **options)
