"""ADHDP / direct HDP (Si & Wang 2001), batched over independent runs.

Si, J. & Wang, Y.-T. (2001), "On-line learning control by association and reinforcement",
IEEE Trans. Neural Networks 12(2), 264-276. ``docs/adp.md`` section 3.

Critic ``J(x, u)`` (action-dependent), actor ``u = A(x)``, both three-layer tanh networks. At each
time step ``t`` (the plant has just moved from ``x(t-1)`` under ``u(t-1)`` to ``x(t)`` and returned
the reinforcement ``r(t)``: -1 at failure, 0 otherwise on the cart-pole):

1. critic, up to ``critic_cycles`` internal cycles while ``E_c = e_c^2 / 2 > critic_tol``::

       e_c(t) = alpha J(t) - [J(t-1) - r(t)],   J(t) = J(x(t), A(x(t))),  J(t) = 0 at failure

2. actor, up to ``actor_cycles`` cycles while ``E_a = e_a^2 / 2 > actor_tol``::

       e_a(t) = J(t) - U_c,   dE_a/dw_a = e_a dJ/du du/dw_a

3. ``u(t) = A(x(t))`` with the new actor drives the plant.

Learning rates start at ``lr_critic`` / ``lr_actor`` (0.3), drop by ``lr_decay`` (0.05) every
``lr_decay_every`` (5) steps to ``lr_*_final`` (0.005), and restart at every trial (Si & Wang's
values; restarting per trial is our reading). Hidden layers of 6 units, critic tolerance
0.05, actor tolerance 0.005, 50 / 100 cycles (Si & Wang).

The networks follow Si & Wang's network equations as public reimplementations of the paper
restate them (the paper itself was not at hand): no bias terms anywhere and the bipolar sigmoid
``(1 - e^-a) / (1 + e^-a) = tanh(a / 2)`` (``slope=0.5``) in the hidden layers and at the actor
output. Without biases the actor is an odd function of the state, ``A(-x) = -A(x)``, as the
cart-pole's symmetric balancing law is. With biases (the earlier default of this module) the
actor saturates to one constant force within 1-3 trials, the critic then only ever sees that
action, ``dJ/du`` carries no information and every later trial lasts about 10 steps: 0 of 8 runs
learned in 100 trials, against 98 of 100 runs (mean 18 trials) with the bias-free networks
(``reports/adp_cartpole.md``).

One documented departure: Si & Wang take the critic gradient through ``J(t)``
(``alpha e_c dJ(t)/dw_c``); we take it through ``J(t-1)`` (the semi-gradient TD(0) form,
``-e_c dJ(t-1)/dw_c``). Both have the Bellman equation ``J(t-1) = r(t) + alpha J(t)`` as fixed
point, but only the second is defined at a failure (where ``J(t)`` is the constant 0) and it is the
one whose linear-quadratic limit is the Riccati solution (``tests/test_adp_lq.py``).

Engines: the loops below are cycle functions (:class:`~toolbox.adp.common.OnlineLearner`),
compiled by default (``engine="casadi"``) or run eagerly on torch (``engine="torch"``).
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
    action_critic_and_actor,
    descend,
    td_cycle,
)
from toolbox.xp import Namespace


@dataclass(frozen=True)
class ADHDPConfig(OnlineTraining):
    """Hyper-parameters of ADHDP; defaults are Si & Wang's cart-pole values.

    Attributes
    ----------
    alpha : discount factor in ``(0, 1]``.

    The on-line training settings are those of :class:`~toolbox.adp.common.OnlineTraining`.
    """

    alpha: float = 0.95


class ADHDP(OnlineLearner):
    """``runs`` independent ADHDP learners advancing together.

    Parameters
    ----------
    config : hyper-parameters.
    obs_dim, act_dim : sizes of the observation and of the action.
    runs : number of independent runs ``R``.
    seed : seed of the initial weights.

    Examples
    --------
    >>> agent = ADHDP(ADHDPConfig(), obs_dim=4, act_dim=1, runs=2, seed=0)
    >>> obs = torch.zeros(2, 4, dtype=torch.float64)
    >>> u = agent.act(obs)
    >>> agent.learn(obs, u, torch.tensor([0.0, -1.0], dtype=torch.float64), obs,
    ...             torch.tensor([False, True]), torch.tensor([False, True]),
    ...             torch.tensor([True, True]))
    >>> bool(agent.healthy().all())
    True
    """

    def build(self, gen: torch.Generator) -> dict[str, Any]:
        return action_critic_and_actor(self.config, self.runs, self.obs_dim, self.act_dim, gen)

    def critic_cycle(self, ns: Namespace, w: Any, data: Sequence[Any]) -> tuple[Any, Any]:
        """Step 1: ``e_c = alpha J(t) - [J(t-1) - r(t)]``, a semi-gradient step on ``J(t-1)``."""
        return td_cycle(ns, self.nets["critic"], w, data, self.config.alpha,
                        self.config.critic_tol)

    def actor_cycle(self, ns: Namespace, w: Any, data: Sequence[Any]) -> tuple[Any, Any]:
        """Step 2: ``e_a = J(x, A(x)) - U_c``, a step on ``e_a^2 / 2`` through the critic."""
        obs, w_critic, lr = data
        j = self.nets["critic"].apply(ns, w_critic, ns.cat([obs, self.nets["actor"].apply(ns, w,
                                                                                     obs)]))
        return descend(ns, w, lr, [(1.0, j - self.config.u_c)], self.config.actor_tol)

    def learn(self, obs: torch.Tensor, u: torch.Tensor, r: torch.Tensor, obs_next: torch.Tensor,
              terminal: torch.Tensor, reset: torch.Tensor, active: torch.Tensor) -> None:
        """Learn from one transition per run ``(obs, u) -> (r, obs_next)``.

        Parameters
        ----------
        obs, u : ``(R, n)``, ``(R, m)``: the observation and the action taken.
        r : ``(R,)`` reinforcement of the transition.
        obs_next : ``(R, n)`` the next observation.
        terminal : ``(R,)`` the transition ended in failure (no bootstrap).
        reset : ``(R,)`` the trial ends here (failure or time limit); the schedule restarts.
        active : ``(R,)`` runs that learn (finished or diverged runs are frozen).
        """
        c = self.config
        live = (~terminal).to(DTYPE).view(-1, 1, 1)
        u_next = self.act(obs_next)
        self.loop("critic", "critic", self.critic_cycle,
                  [torch.cat([obs, u], -1)[:, None], torch.cat([obs_next, u_next], -1)[:, None],
                   r.view(-1, 1, 1), live, self.rate(c.lr_critic, c.lr_critic_final)],
                  active, c.critic_cycles)
        self.loop("actor", "actor", self.actor_cycle,
                  [obs_next[:, None], self.row("critic"), self.rate(c.lr_actor, c.lr_actor_final)],
                  active & ~terminal, c.actor_cycles)
        self.steps = torch.where(reset, 0, self.steps + 1)
