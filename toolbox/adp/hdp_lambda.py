"""Model-free (action-dependent) HDP(lambda), forward view, batch over a trial (seed paper IV).

Al-Dabooni & Wunsch, "The boundedness conditions for model-free HDP(lambda)" (paper IV of the
seed); ``docs/adp.md`` section 5. No eligibility traces are stored: the critic targets are the
forward-view lambda-returns (:func:`toolbox.adp.returns.lambda_returns`)::

    R_t = r_t + gamma [(1 - lambda) J(x_{t+1}, A(x_{t+1})) + lambda R_{t+1}]

A run collects its transitions with the actor fixed; when its trial ends (failure or time limit)
or the window of ``window`` steps is full (then the return is truncated and bootstraps), the run
learns from the whole batch: ``critic_epochs`` full-batch gradient steps of the critic ``J(x, u)``
toward the returns (computed once per batch), then ``actor_epochs`` steps of the actor on the
mean of ``e_a^2 / 2``, ``e_a = J(x_t, A(x_t)) - U_c`` (as in ADHDP). Runs that end a batch at
different times learn at different times; the others are masked.

``lam = 0`` with ``window = 1`` is online one-step action-dependent HDP (ADHDP without the
internal cycles). The window, epochs and learning rates are our choices (paper IV gives none
that survive in the front matter); they are the dataclass defaults. The two loops are cycle
functions of :class:`~toolbox.adp.common.OnlineLearner` (compiled by default, ``engine="torch"``
eagerly); the returns are batched torch code before them.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import torch

from toolbox.adp.common import DTYPE, ENGINES, OnlineLearner, action_critic_and_actor
from toolbox.adp.returns import lambda_returns
from toolbox.xp import Namespace


@dataclass(frozen=True)
class HDPLambdaConfig:
    """Hyper-parameters of HDP(lambda).

    Attributes
    ----------
    gamma : discount in ``(0, 1]``.
    lam : trace parameter in ``[0, 1]``.
    u_c : the desired objective of the actor error.
    hidden, shortcut, init, slope, bias : networks (as :class:`toolbox.adp.adhdp.ADHDPConfig`).
    window : the most steps a batch holds.
    critic_epochs, actor_epochs : full-batch gradient steps per batch.
    lr_critic, lr_actor : learning rates of those steps.
    approximator : ``"mlp"`` or ``"lq"``.
    engine : ``"casadi"`` (compiled, the default) or ``"torch"`` (eager), as
        :class:`~toolbox.adp.common.OnlineTraining`.
    """

    gamma: float = 0.95
    lam: float = 0.95
    u_c: float = 0.0
    hidden: int = 6
    shortcut: bool = False
    init: float = 0.5
    slope: float = 0.5
    bias: bool = False
    window: int = 50
    critic_epochs: int = 10
    actor_epochs: int = 10
    lr_critic: float = 0.3
    lr_actor: float = 0.3
    approximator: str = "mlp"
    engine: str = ENGINES[0]


class HDPLambda(OnlineLearner):
    """``runs`` independent HDP(lambda) learners advancing together.

    Parameters
    ----------
    config : hyper-parameters.
    obs_dim, act_dim : observation and action sizes.
    runs : number of runs ``R``.
    seed : seed of the initial weights.

    Examples
    --------
    >>> agent = HDPLambda(HDPLambdaConfig(window=2), 4, 1, runs=2, seed=0)
    >>> z = torch.zeros(2, 4, dtype=torch.float64)
    >>> f = torch.tensor([False, False])
    >>> for _ in range(2):
    ...     agent.learn(z, agent.act(z), torch.zeros(2, dtype=torch.float64), z, f, f,
    ...                 torch.tensor([True, True]))
    >>> agent.count.tolist()  # the full window was learned from and emptied
    [0, 0]
    """

    def build(self, gen: torch.Generator) -> dict[str, Any]:
        return action_critic_and_actor(self.config, self.runs, self.obs_dim, self.act_dim, gen)

    def setup(self) -> None:
        w, runs = self.config.window, self.runs
        self.buf = {"obs": torch.zeros(runs, w, self.obs_dim, dtype=DTYPE),
                    "u": torch.zeros(runs, w, self.act_dim, dtype=DTYPE),
                    "r": torch.zeros(runs, w, dtype=DTYPE),
                    "obs_next": torch.zeros(runs, w, self.obs_dim, dtype=DTYPE),
                    "terminal": torch.zeros(runs, w, dtype=torch.bool)}
        self.count = torch.zeros(runs, dtype=torch.long)

    def critic_cycle(self, ns: Namespace, w: Any, data: Sequence[Any]) -> tuple[Any, Any]:
        """A full-batch step on ``sum_t weight_t (J(x_t, u_t) - R_t)^2 / 2`` (returns fixed)."""
        xu, target, weight, lr = data
        e = self.nets["critic"].apply(ns, w, xu) - target
        return w - lr * ns.gradient(ns.sum_rows(weight * 0.5 * e * e), w), ns.ones(lr)

    def actor_cycle(self, ns: Namespace, w: Any, data: Sequence[Any]) -> tuple[Any, Any]:
        """A full-batch step on ``sum_t weight_t e_a^2 / 2``, ``e_a = J(x_t, A(x_t)) - U_c``."""
        obs, wc, weight, lr = data
        xu = ns.cat([obs, self.nets["actor"].apply(ns, w, obs)])
        e = self.nets["critic"].apply(ns, wc, xu) - self.config.u_c
        return w - lr * ns.gradient(ns.sum_rows(weight * 0.5 * e * e), w), ns.ones(lr)

    def learn(self, obs: torch.Tensor, u: torch.Tensor, r: torch.Tensor, obs_next: torch.Tensor,
              terminal: torch.Tensor, reset: torch.Tensor, active: torch.Tensor) -> None:
        """Store one transition per active run; learn where a trial ends or a window fills.

        Parameters are those of :meth:`toolbox.adp.adhdp.ADHDP.learn`.
        """
        rows = torch.nonzero(active).flatten()
        at = self.count[rows]
        for key, value in (("obs", obs), ("u", u), ("r", r), ("obs_next", obs_next),
                           ("terminal", terminal)):
            self.buf[key][rows, at] = value[rows]
        self.count = self.count + active.long()
        due = active & (reset | (self.count >= self.config.window))
        if bool(due.any()):
            self._learn_batch(due)
            self.count = torch.where(due, 0, self.count)

    def _learn_batch(self, due: torch.Tensor) -> None:
        c, b = self.config, self.buf
        count = torch.where(due, self.count, 0)
        valid = (torch.arange(c.window)[None] < count[:, None]).to(DTYPE)
        weight = (valid / count.clamp(min=1)[:, None].to(DTYPE))[..., None]
        u_next = self.nets["actor"].forward(self.params["actor"], b["obs_next"])[0]
        v_next = self.nets["critic"].forward(self.params["critic"],
                                             torch.cat([b["obs_next"], u_next], -1))[0][..., 0]
        target = lambda_returns(b["r"], v_next, b["terminal"], count, c.gamma, c.lam)
        one = torch.ones(self.runs, 1, 1, dtype=DTYPE)
        self.loop("critic", "critic", self.critic_cycle,
                  [torch.cat([b["obs"], b["u"]], -1), target[..., None], weight,
                   c.lr_critic * one], due, c.critic_epochs)
        self.loop("actor", "actor", self.actor_cycle,
                  [b["obs"], self.row("critic"), weight, c.lr_actor * one], due, c.actor_epochs)
