"""Classic (model-based) HDP: state-value critic ``V(x)``, model network, actor (Werbos 1992).

Werbos, P. J. (1992), "Approximate dynamic programming for real-time control and neural
modeling", in Handbook of Intelligent Control. ``docs/adp.md`` section 4. Three networks:

- model ``x' = M(x, u)``: trained online on the observed transitions (squared prediction error);
- critic ``V(x)``: TD(0), ``e = gamma V(x_{t+1}) - [V(x_t) - r_t]`` (Si & Wang's cycles);
- actor ``u = A(x)``: gradient ascent on ``Q(x, u) = r(x, u) + gamma V(M(x, u))``, back-propagated
  through the critic and the model; ``dr/du`` comes from the task (zero for the cart-pole's
  failure signal, ``-2 R u`` for a quadratic cost).

The learning rates are constant (the model must keep up with the actor); they and the cycles are
our choices, the dataclass defaults.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import torch

from toolbox.adp.common import (
    DTYPE,
    Agent,
    check_config,
    column,
    make_actor,
    make_critic,
    step_,
    td_cycles,
)
from toolbox.nets import BatchedMLP, Quadratic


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


class HDP(Agent):
    """``runs`` independent model-based HDP learners advancing together.

    Parameters
    ----------
    config : hyper-parameters.
    obs_dim, act_dim : observation and action sizes.
    runs : number of runs ``R``.
    seed : seed of the initial weights.
    reward_grad_u : ``(obs, u) -> d r / d u`` of the task (default: zero).

    Examples
    --------
    >>> agent = HDP(HDPConfig(), 4, 1, runs=2, seed=0)
    >>> agent.value(torch.zeros(2, 4, dtype=DTYPE), torch.zeros(2, 1, dtype=DTYPE)).shape
    torch.Size([2])
    """

    def __init__(self, config: HDPConfig, obs_dim: int, act_dim: int, runs: int, seed: int,
                 reward_grad_u: Any = None):
        check_config(config)
        self.config, self.obs_dim, self.act_dim, self.runs = config, obs_dim, act_dim, runs
        self.reward_grad_u = reward_grad_u
        gen = torch.Generator().manual_seed(seed)
        c = config
        lq = c.approximator == "lq"
        self.nets = {
            "model": BatchedMLP(runs, obs_dim + act_dim, 0 if lq else c.hidden, obs_dim,
                                shortcut=True, bias=not lq, init=0.0 if lq else 0.1,
                                generator=gen, dtype=DTYPE),
            "critic": (Quadratic(runs, obs_dim, linear=c.bias, generator=gen, dtype=DTYPE)
                       if lq else make_critic(c.approximator, runs, obs_dim, c.hidden, c.shortcut,
                                              c.init, gen, bias=c.bias)),
            "actor": make_actor(c.approximator, runs, obs_dim, act_dim, c.hidden, c.shortcut,
                                c.init, gen, bias=c.bias),
        }
        self.params = {name: net.init_params() for name, net in self.nets.items()}

    def value(self, obs: torch.Tensor, u: torch.Tensor) -> torch.Tensor:
        """The state value ``V(obs)`` ``(R,)`` (``u`` is not used).

        Examples
        --------
        >>> a = HDP(HDPConfig(), 2, 1, runs=1, seed=0)
        >>> a.value(torch.zeros(1, 2, dtype=DTYPE), torch.zeros(1, 1, dtype=DTYPE)).shape
        torch.Size([1])
        """
        return self.nets["critic"].forward(self.params["critic"], obs[:, None])[0][:, 0, 0]

    def learn(self, obs: torch.Tensor, u: torch.Tensor, r: torch.Tensor, obs_next: torch.Tensor,
              terminal: torch.Tensor, reset: torch.Tensor, active: torch.Tensor) -> None:
        """One online step: model, critic, actor.

        Parameters are those of :meth:`toolbox.adp.adhdp.ADHDP.learn`.
        """
        c = self.config
        model, critic, actor = self.nets["model"], self.nets["critic"], self.nets["actor"]
        pm, pc, pa = self.params["model"], self.params["critic"], self.params["actor"]
        scale = active.to(DTYPE)
        known = active & ~terminal
        xu = torch.cat([obs, u], -1)[:, None]
        for _ in range(c.model_cycles):
            pred, cache = model.forward(pm, xu)
            grads, _ = model.backward(pm, cache, (pred - obs_next[:, None]) * column(known))
            step_(pm, grads, c.lr_model * scale)

        td_cycles(critic, pc, obs, obs_next, r, (~terminal).to(DTYPE), c.gamma, c.critic_cycles,
                  c.critic_tol, c.lr_critic * scale, active)

        for _ in range(c.actor_cycles):
            ua, cache_a = actor.forward(pa, obs_next[:, None])
            pred, cache_m = model.forward(pm, torch.cat([obs_next[:, None], ua], -1))
            _, cache_v = critic.forward(pc, pred)
            _, gv = critic.backward(pc, cache_v, torch.ones(pred.shape[0], 1, 1, dtype=DTYPE),
                                    need_params=False)
            _, gm = model.backward(pm, cache_m, c.gamma * gv, need_params=False)
            grad_q = gm[..., self.obs_dim:]
            if self.reward_grad_u is not None:
                grad_q = grad_q + self.reward_grad_u(obs_next, ua[:, 0])[:, None]
            grads, _ = actor.backward(pa, cache_a, -grad_q * column(known))
            step_(pa, grads, c.lr_actor * scale)
