"""Online model-free n-step HDP, NSHDP(lambda) (seed paper V), batched over runs.

Al-Dabooni & Wunsch, "Online model-free n-step HDP with stability analysis" (paper V of the seed);
``docs/adp.md`` section 6. Two action-dependent critics and one actor:

- CN(0), ``J0(x, u)``: trained online at every step on the one-step TD error
  ``e0 = gamma J0(x_{t+1}, A(x_{t+1})) - [J0(x_t, u_t) - r_t]`` (Si & Wang's internal cycles).
- CN(lambda), ``Jl(x, u)``: trained with an ``n_steps`` delay: once a run holds the last ``n``
  transitions, the oldest gets the truncated lambda-return over them
  (``R = r + gamma [(1 - lambda) Jl' + lambda R']``, bootstrapped with ``Jl`` at the newest
  state); at the end of a trial every transition still held gets its (shorter) return, so a
  failure reaches all of them at once. No trace storage beyond those ``n`` transitions.
- actor ``A(x)``: ``e = (1 - lambda) e0_a dJ0/du + lambda el_a dJl/du`` with
  ``e*_a = J*(x, A(x)) - U_c``: the two back-propagated paths weighted by lambda.

The learning-rate schedule and internal cycles are Si & Wang's (as in
:mod:`toolbox.adp.adhdp`); ``n_steps`` (10) is our choice.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from toolbox.adp.common import (
    DTYPE,
    Agent,
    OnlineTraining,
    check_config,
    column,
    make_actor,
    make_critic,
    schedule,
    step_,
    td_cycles,
)
from toolbox.adp.engine_casadi import make_cycles
from toolbox.adp.returns import lambda_returns


@dataclass(frozen=True)
class NSHDPConfig(OnlineTraining):
    """Hyper-parameters of NSHDP(lambda); the on-line training settings as
    :class:`~toolbox.adp.common.OnlineTraining`.

    Attributes
    ----------
    gamma : discount in ``(0, 1]``.
    lam : trace parameter in ``[0, 1]`` (also the weight of the CN(lambda) actor path).
    n_steps : the delay / length of the truncated lambda-return.
    """

    gamma: float = 0.95
    lam: float = 0.95
    n_steps: int = 10


class NSHDP(Agent):
    """``runs`` independent NSHDP(lambda) learners advancing together.

    Parameters
    ----------
    config : hyper-parameters.
    obs_dim, act_dim : observation and action sizes.
    runs : number of runs ``R``.
    seed : seed of the initial weights.

    Examples
    --------
    >>> agent = NSHDP(NSHDPConfig(n_steps=3), 4, 1, runs=2, seed=0)
    >>> z = torch.zeros(2, 4, dtype=torch.float64)
    >>> f = torch.tensor([False, False])
    >>> agent.learn(z, agent.act(z), torch.zeros(2, dtype=torch.float64), z, f, f,
    ...             torch.tensor([True, True]))
    >>> agent.count.tolist()
    [1, 1]
    """

    def __init__(self, config: NSHDPConfig, obs_dim: int, act_dim: int, runs: int, seed: int):
        check_config(config)
        self.config, self.obs_dim, self.act_dim, self.runs = config, obs_dim, act_dim, runs
        gen = torch.Generator().manual_seed(seed)
        c = config
        n_in = obs_dim + act_dim
        self.nets = {
            "critic": make_critic(c.approximator, runs, n_in, c.hidden, c.shortcut, c.init, gen,
                                  c.slope, c.bias),
            "critic_lambda": make_critic(c.approximator, runs, n_in, c.hidden, c.shortcut, c.init,
                                         gen, c.slope, c.bias),
            "actor": make_actor(c.approximator, runs, obs_dim, act_dim, c.hidden, c.shortcut,
                                c.init, gen, c.slope, c.bias),
        }
        self.params = {name: net.init_params() for name, net in self.nets.items()}
        n = c.n_steps
        self.buf = {"xu": torch.zeros(runs, n, n_in, dtype=DTYPE),
                    "r": torch.zeros(runs, n, dtype=DTYPE),
                    "obs_next": torch.zeros(runs, n, obs_dim, dtype=DTYPE),
                    "terminal": torch.zeros(runs, n, dtype=torch.bool)}
        self.count = torch.zeros(runs, dtype=torch.long)
        self.steps = torch.zeros(runs, dtype=torch.long)
        self.cycles = make_cycles("nshdp", self)

    def learn(self, obs: torch.Tensor, u: torch.Tensor, r: torch.Tensor, obs_next: torch.Tensor,
              terminal: torch.Tensor, reset: torch.Tensor, active: torch.Tensor) -> None:
        """One online step: CN(0), the delayed CN(lambda) update, then the actor.

        Parameters are those of :meth:`toolbox.adp.adhdp.ADHDP.learn`.
        """
        c, actor = self.config, self.nets["actor"]
        pa = self.params["actor"]
        lc = schedule(c.lr_critic, c.lr_critic_final, c.lr_decay, c.lr_decay_every, self.steps)
        la = schedule(c.lr_actor, c.lr_actor_final, c.lr_decay, c.lr_decay_every, self.steps)
        live = (~terminal).to(DTYPE)
        xu = torch.cat([obs, u], -1)

        u_next = actor.forward(pa, obs_next[:, None])[0][:, 0]
        if self.cycles is not None:
            self.cycles.critic_step(self.params["critic"], xu, torch.cat([obs_next, u_next], -1),
                                    r, live, lc, active)
        else:
            td_cycles(self.nets["critic"], self.params["critic"], xu,
                      torch.cat([obs_next, u_next], -1), r, live, c.gamma, c.critic_cycles,
                      c.critic_tol, lc, active)

        self._push(active, xu, r, obs_next, terminal)
        full = active & ~reset & (self.count >= c.n_steps)
        flush = active & reset
        oldest = torch.arange(c.n_steps)[None] == 0
        held = torch.arange(c.n_steps)[None] < self.count[:, None]
        samples = (full[:, None] & oldest) | (flush[:, None] & held)
        if bool(samples.any()):
            self._learn_lambda(samples, lc)
        self.count = torch.where(reset, 0, self.count)

        self._learn_actor(obs_next, active & ~terminal, la)
        self.steps = torch.where(reset, 0, self.steps + 1)

    def _push(self, active: torch.Tensor, xu: torch.Tensor, r: torch.Tensor,
              obs_next: torch.Tensor, terminal: torch.Tensor) -> None:
        """Append to each active run's last-``n`` window (the oldest drops out when full)."""
        n = self.config.n_steps
        full = (self.count >= n)[:, None]
        for key, value in (("xu", xu), ("r", r), ("obs_next", obs_next), ("terminal", terminal)):
            buf = self.buf[key]
            shifted = torch.cat([buf[:, 1:], buf[:, :1]], dim=1)
            mask = full.view(-1, *([1] * (buf.dim() - 1)))
            buf = torch.where(mask, shifted, buf)
            at = torch.clamp(self.count, max=n - 1)
            rows = torch.nonzero(active).flatten()
            buf[rows, at[rows]] = value[rows]
            self.buf[key] = buf
        self.count = torch.where(active, torch.clamp(self.count + 1, max=n), self.count)

    def _learn_lambda(self, samples: torch.Tensor, lr: torch.Tensor) -> None:
        """Critic-cycle steps of CN(lambda) on the marked window entries toward their returns."""
        c, critic, actor = self.config, self.nets["critic_lambda"], self.nets["actor"]
        pc, b = self.params["critic_lambda"], self.buf
        u_next = actor.forward(self.params["actor"], b["obs_next"])[0]
        v_next = critic.forward(pc, torch.cat([b["obs_next"], u_next], -1))[0][..., 0]
        target = lambda_returns(b["r"], v_next, b["terminal"], self.count, c.gamma, c.lam)
        weight = samples.to(DTYPE)
        weight = (weight / weight.sum(1, keepdim=True).clamp(min=1))[..., None]
        if self.cycles is not None:
            self.cycles.window_step(pc, b["xu"], target, samples, weight[..., 0], lr)
            return
        runs = samples.any(1)
        for _ in range(c.critic_cycles):
            j, cache = critic.forward(pc, b["xu"])
            e = (j[..., 0] - target) * samples
            need = runs & (0.5 * (e * e).max(1).values > c.critic_tol)
            if not bool(need.any()):
                break
            grads, _ = critic.backward(pc, cache, e[..., None] * weight)
            step_(pc, grads, lr * need)

    def _learn_actor(self, obs: torch.Tensor, learner: torch.Tensor, lr: torch.Tensor) -> None:
        """Actor cycles through both critics, the paths weighted ``1 - lambda`` and ``lambda``."""
        c, actor = self.config, self.nets["actor"]
        pa = self.params["actor"]
        if self.cycles is not None:
            self.cycles.actor_step(pa, [self.params["critic"], self.params["critic_lambda"]], obs,
                                   learner, lr)
            return
        for _ in range(c.actor_cycles):
            ua, cache_a = actor.forward(pa, obs[:, None])
            xu = torch.cat([obs[:, None], ua], -1)
            grad_u = torch.zeros_like(ua)
            worst = torch.zeros(obs.shape[0], dtype=DTYPE)
            for name, weight in (("critic", 1 - c.lam), ("critic_lambda", c.lam)):
                net, pc = self.nets[name], self.params[name]
                j, cache_c = net.forward(pc, xu)
                e = j - c.u_c
                worst = torch.maximum(worst, 0.5 * e[:, 0, 0] ** 2)
                _, gx = net.backward(pc, cache_c, weight * e, need_params=False)
                grad_u = grad_u + gx[..., self.obs_dim:]
            need = learner & (worst > c.actor_tol)
            if not bool(need.any()):
                break
            grads, _ = actor.backward(pa, cache_a, grad_u * column(need))
            step_(pa, grads, lr)
