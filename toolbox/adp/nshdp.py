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
:mod:`toolbox.adp.adhdp`); ``n_steps`` (10) is our choice. The three loops are cycle functions of
:class:`~toolbox.adp.common.OnlineLearner` (compiled by default, ``engine="torch"`` eagerly); the
window and the lambda-returns are batched torch code between them.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import torch

from toolbox.adp.common import (
    DTYPE,
    OnlineLearner,
    OnlineTraining,
    descend,
    make_actor,
    make_critic,
    td_cycle,
)
from toolbox.adp.returns import lambda_returns
from toolbox.xp import Namespace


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


class NSHDP(OnlineLearner):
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

    def build(self, gen: torch.Generator) -> dict[str, Any]:
        c, runs, n = self.config, self.runs, self.obs_dim + self.act_dim
        return {
            "critic": make_critic(c.approximator, runs, n, c.hidden, c.shortcut, c.init, gen,
                                  c.slope, c.bias),
            "critic_lambda": make_critic(c.approximator, runs, n, c.hidden, c.shortcut, c.init,
                                         gen, c.slope, c.bias),
            "actor": make_actor(c.approximator, runs, self.obs_dim, self.act_dim, c.hidden,
                                c.shortcut, c.init, gen, c.slope, c.bias),
        }

    def setup(self) -> None:
        n, runs = self.config.n_steps, self.runs
        self.buf = {"xu": torch.zeros(runs, n, self.obs_dim + self.act_dim, dtype=DTYPE),
                    "r": torch.zeros(runs, n, dtype=DTYPE),
                    "obs_next": torch.zeros(runs, n, self.obs_dim, dtype=DTYPE),
                    "terminal": torch.zeros(runs, n, dtype=torch.bool)}
        self.count = torch.zeros(runs, dtype=torch.long)

    def critic_cycle(self, ns: Namespace, w: Any, data: Sequence[Any]) -> tuple[Any, Any]:
        """CN(0): ``e0 = gamma J0(x_{t+1}, A(x_{t+1})) - [J0(x_t, u_t) - r_t]`` (semi-gradient)."""
        return td_cycle(ns, self.nets["critic"], w, data, self.config.gamma,
                        self.config.critic_tol)

    def window_cycle(self, ns: Namespace, w: Any, data: Sequence[Any]) -> tuple[Any, Any]:
        """CN(lambda) on the window: ``e_k = (Jl(xu_k) - R_k) s_k`` toward the fixed returns.

        ``data``: the window's inputs ``(n, n_in)``, returns ``R_k``, sample marks ``s_k`` and
        weights (each ``(n, 1)``), the rate. A step on ``sum_k weight_k e_k^2 / 2`` while
        ``max_k e_k^2 / 2 > critic_tol``.
        """
        xu, target, samples, weight, lr = data
        e = (self.nets["critic_lambda"].apply(ns, w, xu) - target) * samples
        need = ns.step(ns.max(ns.T(0.5 * e * e)) - self.config.critic_tol)
        return w - lr * need * ns.gradient(ns.sum_rows(weight * 0.5 * e * e), w), need

    def actor_cycle(self, ns: Namespace, w: Any, data: Sequence[Any]) -> tuple[Any, Any]:
        """``e*_a = J*(x, A(x)) - U_c`` of both critics, the paths weighted ``1 - lambda``, ``lambda``."""
        obs, w0, wl, lr = data
        c = self.config
        xu = ns.cat([obs, self.nets["actor"].apply(ns, w, obs)])
        e0 = self.nets["critic"].apply(ns, w0, xu) - c.u_c
        el = self.nets["critic_lambda"].apply(ns, wl, xu) - c.u_c
        return descend(ns, w, lr, [(1 - c.lam, e0), (c.lam, el)], c.actor_tol)

    def learn(self, obs: torch.Tensor, u: torch.Tensor, r: torch.Tensor, obs_next: torch.Tensor,
              terminal: torch.Tensor, reset: torch.Tensor, active: torch.Tensor) -> None:
        """One online step: CN(0), the delayed CN(lambda) update, then the actor.

        Parameters are those of :meth:`toolbox.adp.adhdp.ADHDP.learn`.
        """
        c = self.config
        lc = self.rate(c.lr_critic, c.lr_critic_final)
        la = self.rate(c.lr_actor, c.lr_actor_final)
        live = (~terminal).to(DTYPE).view(-1, 1, 1)
        xu = torch.cat([obs, u], -1)
        u_next = self.act(obs_next)
        self.loop("critic", "critic", self.critic_cycle,
                  [xu[:, None], torch.cat([obs_next, u_next], -1)[:, None], r.view(-1, 1, 1),
                   live, lc], active, c.critic_cycles)

        self._push(active, xu, r, obs_next, terminal)
        full = active & ~reset & (self.count >= c.n_steps)
        flush = active & reset
        oldest = torch.arange(c.n_steps)[None] == 0
        held = torch.arange(c.n_steps)[None] < self.count[:, None]
        samples = (full[:, None] & oldest) | (flush[:, None] & held)
        if bool(samples.any()):
            self._learn_lambda(samples, lc)
        self.count = torch.where(reset, 0, self.count)

        self.loop("actor", "actor", self.actor_cycle,
                  [obs_next[:, None], self.row("critic"), self.row("critic_lambda"), la],
                  active & ~terminal, c.actor_cycles)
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
        """CN(lambda)'s cycles on the marked window entries toward their lambda-returns."""
        c, critic, actor = self.config, self.nets["critic_lambda"], self.nets["actor"]
        b = self.buf
        u_next = actor.forward(self.params["actor"], b["obs_next"])[0]
        v_next = critic.forward(self.params["critic_lambda"],
                                torch.cat([b["obs_next"], u_next], -1))[0][..., 0]
        target = lambda_returns(b["r"], v_next, b["terminal"], self.count, c.gamma, c.lam)
        weight = samples.to(DTYPE)
        weight = weight / weight.sum(1, keepdim=True).clamp(min=1)
        self.loop("window", "critic_lambda", self.window_cycle,
                  [b["xu"], target[..., None], samples.to(DTYPE)[..., None], weight[..., None],
                   lr], samples.any(1), c.critic_cycles)
