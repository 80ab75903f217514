"""Classic (model-based) HDP: state-value critic ``V(x)``, model network, actor (Werbos 1992).

Werbos, P. J. (1992), "Approximate dynamic programming for real-time control and neural
modeling", in Handbook of Intelligent Control. ``docs/adp.md`` section 4. Three networks:

- model ``x' = M(x, u)``: trained online on the observed transitions (squared prediction error);
- critic ``V(x)``: TD(0), ``e = gamma V(x_{t+1}) - [V(x_t) - r_t]`` (Si & Wang's cycles);
- actor ``u = A(x)``: gradient ascent on ``Q(x, u) = r(x, u) + gamma V(M(x, u))``, back-propagated
  through the critic and the model; ``dr/du`` comes from the task (zero for the cart-pole's
  failure signal, ``-2 R u`` for a quadratic cost).

The learning rates are constant (the model must keep up with the actor); they and the cycles are
our choices, the dataclass defaults. The three loops are cycle functions of
:class:`~toolbox.adp.common.OnlineLearner` (compiled by default, ``engine="torch"`` eagerly).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import torch

from toolbox.adp.common import (
    DTYPE,
    ENGINES,
    OnlineLearner,
    make_actor,
    make_critic,
    td_cycle,
)
from toolbox.nets import BatchedMLP, Quadratic
from toolbox.xp import Namespace


@dataclass(frozen=True)
class HDPConfig:
    """Hyper-parameters of classic HDP.

    Attributes
    ----------
    gamma : discount in ``(0, 1]``.
    hidden, shortcut, init : networks (the model always has the input-to-output shortcut, so it
        starts near a linear model).
    lr_critic, lr_actor, lr_model : learning rates.
    critic_cycles, actor_cycles, model_cycles : internal cycles per step.
    critic_tol : the critic's cycles stop below this ``e^2 / 2``.
    approximator : ``"mlp"``, or ``"lq"`` (quadratic critic, linear actor and model).
    bias : constant inputs of the networks (``"mlp"``), or the affine terms of the quadratic
        critic (``"lq"``: ``V(x) = [x, 1]' S [x, 1]``). The critic learns the value of the
        behaviour policy, exploration included: for ``u = -K x + w``, ``w ~ N(0, s^2 I)``, that is
        ``-(x' P_K x + c)`` with the constant ``c = s^2 (tr R + gamma tr B'P_K B) / (1 - gamma)``,
        which a bias-free (even, purely quadratic) critic cannot represent: it inflates ``P``
        instead (by about 60 % in the LQ check, and the gain with it).
    engine : ``"casadi"`` (compiled, the default) or ``"torch"`` (eager), as
        :class:`~toolbox.adp.common.OnlineTraining`.
    """

    gamma: float = 0.95
    hidden: int = 6
    shortcut: bool = False
    init: float = 0.5
    lr_critic: float = 0.1
    lr_actor: float = 0.1
    lr_model: float = 0.1
    critic_cycles: int = 5
    actor_cycles: int = 5
    model_cycles: int = 5
    critic_tol: float = 0.0
    approximator: str = "mlp"
    bias: bool = True
    engine: str = ENGINES[0]


class HDP(OnlineLearner):
    """``runs`` independent model-based HDP learners advancing together.

    Parameters
    ----------
    config : hyper-parameters.
    obs_dim, act_dim : observation and action sizes.
    runs : number of runs ``R``.
    seed : seed of the initial weights.
    reward_grad_u : ``(obs, u, ns) -> d r / d u`` of the task, written against :mod:`toolbox.xp`
        (default: zero).

    Examples
    --------
    >>> agent = HDP(HDPConfig(), 4, 1, runs=2, seed=0)
    >>> agent.value(torch.zeros(2, 4, dtype=DTYPE), torch.zeros(2, 1, dtype=DTYPE)).shape
    torch.Size([2])
    """

    def __init__(self, config: HDPConfig, obs_dim: int, act_dim: int, runs: int, seed: int,
                 reward_grad_u: Callable[..., Any] | None = None):
        self.reward_grad_u = reward_grad_u
        super().__init__(config, obs_dim, act_dim, runs, seed)

    def build(self, gen: torch.Generator) -> dict[str, Any]:
        c, runs, n, m = self.config, self.runs, self.obs_dim, self.act_dim
        lq = c.approximator == "lq"
        return {
            "model": BatchedMLP(runs, n + m, 0 if lq else c.hidden, n, shortcut=True, bias=not lq,
                                init=0.0 if lq else 0.1, generator=gen, dtype=DTYPE),
            "critic": (Quadratic(runs, n, linear=c.bias, generator=gen, dtype=DTYPE)
                       if lq else make_critic(c.approximator, runs, n, c.hidden, c.shortcut,
                                              c.init, gen, bias=c.bias)),
            "actor": make_actor(c.approximator, runs, n, m, c.hidden, c.shortcut, c.init, gen,
                                bias=c.bias),
        }

    def cache_key(self) -> Any:
        # the actor's equations include the task's reward gradient
        return (self.obs_dim, self.act_dim, repr(getattr(self.reward_grad_u, "__self__", None)),
                getattr(self.reward_grad_u, "__qualname__", None))

    def value(self, obs: torch.Tensor, u: torch.Tensor) -> torch.Tensor:
        """The state value ``V(obs)`` ``(R,)`` (``u`` is not used).

        Examples
        --------
        >>> a = HDP(HDPConfig(), 2, 1, runs=1, seed=0)
        >>> a.value(torch.zeros(1, 2, dtype=DTYPE), torch.zeros(1, 1, dtype=DTYPE)).shape
        torch.Size([1])
        """
        return self.nets["critic"].forward(self.params["critic"], obs[:, None])[0][:, 0, 0]

    def model_cycle(self, ns: Namespace, w: Any, data: Sequence[Any]) -> tuple[Any, Any]:
        """The model on the squared prediction error ``|M(x, u) - x'|^2 / 2`` (not at a failure)."""
        xu, obs_next, known, lr = data
        err = self.nets["model"].apply(ns, w, xu) - obs_next
        loss = known * ns.sum(0.5 * err * err)
        return w - lr * ns.gradient(loss, w), ns.ones(known)

    def critic_cycle(self, ns: Namespace, w: Any, data: Sequence[Any]) -> tuple[Any, Any]:
        """TD(0): ``e = gamma V(x_{t+1}) - [V(x_t) - r_t]`` (Si & Wang's cycle)."""
        return td_cycle(ns, self.nets["critic"], w, data, self.config.gamma,
                        self.config.critic_tol)

    def actor_cycle(self, ns: Namespace, w: Any, data: Sequence[Any]) -> tuple[Any, Any]:
        """Ascent on ``Q(x, u) = r(x, u) + gamma V(M(x, u))`` through the critic and the model."""
        obs, wm, wc, known, lr = data
        u = self.nets["actor"].apply(ns, w, obs)
        v = self.nets["critic"].apply(ns, wc, self.nets["model"].apply(ns, wm, ns.cat([obs, u])))
        grad = self.config.gamma * ns.gradient(v, w)
        if self.reward_grad_u is not None:
            grad = grad + ns.jtimes(u, w, self.reward_grad_u(obs, u, ns=ns))
        return w + lr * known * grad, ns.ones(known)

    def learn(self, obs: torch.Tensor, u: torch.Tensor, r: torch.Tensor, obs_next: torch.Tensor,
              terminal: torch.Tensor, reset: torch.Tensor, active: torch.Tensor) -> None:
        """One online step: model, critic, actor.

        Parameters are those of :meth:`toolbox.adp.adhdp.ADHDP.learn`.
        """
        c = self.config
        known = (~terminal).to(DTYPE).view(-1, 1, 1)
        rate = torch.ones(self.runs, 1, 1, dtype=DTYPE)
        self.loop("model", "model", self.model_cycle,
                  [torch.cat([obs, u], -1)[:, None], obs_next[:, None], known, c.lr_model * rate],
                  active, c.model_cycles)
        self.loop("critic", "critic", self.critic_cycle,
                  [obs[:, None], obs_next[:, None], r.view(-1, 1, 1), known, c.lr_critic * rate],
                  active, c.critic_cycles)
        self.loop("actor", "actor", self.actor_cycle,
                  [obs_next[:, None], self.row("model"), self.row("critic"), known,
                   c.lr_actor * rate], active, c.actor_cycles)
