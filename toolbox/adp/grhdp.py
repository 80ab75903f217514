"""Goal representation HDP, GrHDP (He, Ni & Fu 2012), batched over runs: the baseline of paper V.

He, H., Ni, Z. & Fu, J. (2012), "A three-network architecture for on-line learning and
optimization based on adaptive dynamic programming", Neurocomputing 78, 3-13. Three networks:

- goal (reference) network ``s = G(x, u)`` in ``[-1, 1]``: an internal reinforcement signal;
- critic ``J(x, u, s)``, trained on ``e_c = alpha J(t) - [J(t-1) - s(t)]`` (the internal
  reinforcement replaces ``r``; ``s(t) = G(x(t), u(t))``);
- actor ``u = A(x)``, ``e_a = J(x, A(x), G(x, A(x))) - U_c``, back-propagated through the critic
  and through the goal network.

The goal network learns from the true reinforcement, ``e_f = alpha J(t) - [J(t-1) - r(t)]``,
through the critic's ``s`` input. As in :mod:`toolbox.adp.adhdp` we take both gradients
through the ``t-1`` side by default (semi-gradient; defined at a failure, where ``J(t) = 0``);
He et al. take the goal gradient through ``J(t)`` (``goal_side="next"``). At a failure the
internal reinforcement of the critic target is the true one (``s(t) := r(t)``, our choice: it
grounds the critic where ``J(t) = 0``). Cycles and learning-rate schedule: Si & Wang's.

Which ``s`` stands in for ``r(t)`` in the critic target: He et al.'s ``s(t) = G(x(t), u(t))``
(``internal_reward="next"``, the default), or ``s(t-1) = G(x(t-1), u(t-1))``
(``internal_reward="prev"``, an option). ``r(t)`` is the reinforcement of the transition
``x(t-1) -> x(t)``: on the cart-pole a function of ``x(t)`` (failure), on a quadratic cost
``-(x'Qx + u'Ru)`` of ``(x(t-1), u(t-1))``, which ``G(x(t-1), u(t-1))`` can represent exactly.

The linear-quadratic check (``approximator="lq"``, ``toolbox/experiments/adp_lq.py``): the goal
network is a quadratic form with affine terms in ``(x, u)``, the critic ``J = [x, u]' H [x, u] +
h s`` (:class:`GoalCritic`: quadratic in ``(x, u)``, linear in ``s``), the actor linear.

The three loops are cycle functions of :class:`~toolbox.adp.common.OnlineLearner` (compiled by
default, ``engine="torch"`` eagerly).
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
from toolbox.nets import BatchedMLP, Quadratic
from toolbox.xp import TORCH, Namespace


@dataclass(frozen=True)
class GrHDPConfig(OnlineTraining):
    """Hyper-parameters of GrHDP; the on-line training settings as
    :class:`~toolbox.adp.common.OnlineTraining`.

    Attributes
    ----------
    goal_cycles, goal_tol : internal cycles of the goal network and their stopping tolerance.
    lr_goal : goal-network learning rate (it follows the critic's schedule shape).
    internal_reward : ``"next"`` (He et al.: ``s(t) = G(x(t), u(t))`` replaces ``r(t)`` in the
        critic target) or ``"prev"`` (``s(t-1) = G(x(t-1), u(t-1))``).
    goal_side : the goal gradient through ``J(t-1)`` (``"prev"``, semi-gradient, defined at a
        failure) or through ``alpha J(t)`` (``"next"``, He et al.; zero at a failure).
    restart_schedule : the learning rates restart from their initial values at every trial
        (our reading of Si & Wang); ``False``: they decay once, over the whole run.
    """

    alpha: float = 0.95
    lr_goal: float = 0.3
    goal_cycles: int = 50
    goal_tol: float = 0.05
    internal_reward: str = "next"
    goal_side: str = "prev"
    restart_schedule: bool = True


class GoalCritic:
    """The linear-quadratic GrHDP critic ``J(x, u, s) = [x, u]' H [x, u] + h s``, ``R`` runs.

    Quadratic in the state and action, linear in the internal reinforcement ``s``: the family
    that holds the exact answer (``s = r``, ``J = s + gamma Q'`` on the departing side, or the
    equivalent split on the arriving side). A full quadratic form in ``(x, u, s)`` has no term
    linear in ``s`` (``dJ/ds`` is then proportional to the state, zero where the critic starts),
    and its ``s^2`` and ``s x`` terms make ``dJ/ds`` grow with ``s``.

    Examples
    --------
    >>> net = GoalCritic(1, 2)
    >>> p = {"W": torch.tensor([[1.0, 0.0, 2.0, 3.0]], dtype=DTYPE)}
    >>> net.forward(p, torch.tensor([[[1.0, 1.0, 0.5]]], dtype=DTYPE))[0].item()  # 1 + 2 + 1.5
    4.5
    """

    def __init__(self, runs: int, n_xu: int, *, generator: torch.Generator | None = None,
                 dtype: torch.dtype = DTYPE):
        self.runs, self.n_in = runs, n_xu + 1
        self.quadratic = Quadratic(runs, n_xu, generator=generator, dtype=dtype)
        self.dtype = dtype
        self.n_weights = self.quadratic.n_weights + 1

    def init_params(self) -> dict[str, torch.Tensor]:
        """Zero weights ``{"W": (R, n_xu (n_xu + 1) / 2 + 1)}`` (the last one is ``h``)."""
        q = self.quadratic.init_params()["W"]
        return {"W": torch.cat([q, torch.zeros(self.runs, 1, dtype=self.dtype)], 1)}

    def flat(self, params: dict[str, torch.Tensor]) -> torch.Tensor:
        """The weights as rows ``(R, 1, N)`` (one ``W`` row, stored as the quadratic form's)."""
        return self.quadratic.flat(params)

    def unflat(self, rows: torch.Tensor) -> dict[str, torch.Tensor]:
        """:meth:`flat`'s rows back as ``{"W"}``."""
        return self.quadratic.unflat(rows)

    def apply(self, ns: Namespace, w: Any, x: Any) -> Any:
        """``J`` ``(B, 1)`` of inputs ``(B, n_xu + 1)`` (``s`` last), the weights a row ``(1, N)``.

        Examples
        --------
        >>> import casadi as ca
        >>> from toolbox.xp import CASADI
        >>> float(GoalCritic(1, 1).apply(CASADI, ca.DM([[2.0, 3.0]]), ca.DM([[1.0, 4.0]])))
        14.0
        """
        n, k = self.n_in - 1, self.n_weights - 1
        return (self.quadratic.apply(ns, ns.cols(w, 0, k), ns.cols(x, 0, n))
                + ns.cols(x, n) * ns.cols(w, k))

    def forward(self, params: dict[str, torch.Tensor], x: torch.Tensor) -> tuple[torch.Tensor, None]:
        """Outputs ``(R, B, 1)`` for inputs ``(R, B, n_xu + 1)`` (``s`` last)."""
        return self.apply(TORCH, self.flat(params), x), None


class GrHDP(OnlineLearner):
    """``runs`` independent GrHDP learners advancing together.

    Parameters
    ----------
    config : hyper-parameters.
    obs_dim, act_dim : observation and action sizes.
    runs : number of runs ``R``.
    seed : seed of the initial weights.

    Examples
    --------
    >>> agent = GrHDP(GrHDPConfig(), 4, 1, runs=2, seed=0)
    >>> z = torch.zeros(2, 4, dtype=torch.float64)
    >>> t = torch.tensor([True, True])
    >>> agent.learn(z, agent.act(z), -torch.ones(2, dtype=torch.float64), z, t, t, t)
    >>> bool(agent.healthy().all())
    True
    """

    def build(self, gen: torch.Generator) -> dict[str, Any]:
        c, runs = self.config, self.runs
        for name in ("internal_reward", "goal_side"):
            if getattr(c, name) not in ("next", "prev"):
                raise ValueError(f"{name}={getattr(c, name)!r} is not known; "
                                 "allowed: next, prev")
        n_xu = self.obs_dim + self.act_dim
        goal = (BatchedMLP(runs, n_xu, c.hidden, 1, shortcut=c.shortcut, out="tanh", init=c.init,
                           slope=c.slope, bias=c.bias, generator=gen, dtype=DTYPE)
                if c.approximator == "mlp"
                else Quadratic(runs, n_xu, linear=True, init=0.1, generator=gen, dtype=DTYPE))
        return {
            "goal": goal,
            "critic": (make_critic(c.approximator, runs, n_xu + 1, c.hidden, c.shortcut, c.init,
                                   gen, c.slope, c.bias) if c.approximator == "mlp"
                       else GoalCritic(runs, n_xu, generator=gen)),
            "actor": make_actor(c.approximator, runs, self.obs_dim, self.act_dim, c.hidden,
                                c.shortcut, c.init, gen, c.slope, c.bias),
        }

    def value(self, obs: torch.Tensor, u: torch.Tensor) -> torch.Tensor:
        """``J(x, u, G(x, u))`` ``(R,)``.

        Examples
        --------
        >>> a = GrHDP(GrHDPConfig(), 4, 1, runs=3, seed=0)
        >>> a.value(torch.zeros(3, 4, dtype=DTYPE), torch.zeros(3, 1, dtype=DTYPE)).shape
        torch.Size([3])
        """
        xu = torch.cat([obs, u], -1)[:, None]
        s = self.nets["goal"].forward(self.params["goal"], xu)[0]
        return self.nets["critic"].forward(self.params["critic"], torch.cat([xu, s], -1))[0][:, 0, 0]

    def goal_cycle(self, ns: Namespace, w: Any, data: Sequence[Any]) -> tuple[Any, Any]:
        """The goal network on ``e_f = alpha J(t) - [J(t-1) - r(t)]``, ``s = G(x, u)`` in ``J``.

        ``data``: ``(x, u)`` at ``t-1`` and ``t``, the critic's weights, ``r``, ``live``, the
        rate. The gradient goes through ``J(t-1)`` (``goal_side="prev"``: ``-e_f dJ(t-1)/dw``)
        or ``alpha J(t)`` (``"next"``: ``alpha live e_f dJ(t)/dw``).
        """
        xu_prev, xu_next, wc, reward, live, lr = data
        c, goal, critic = self.config, self.nets["goal"], self.nets["critic"]
        j_prev = critic.apply(ns, wc, ns.cat([xu_prev, goal.apply(ns, w, xu_prev)]))
        j_next = critic.apply(ns, wc, ns.cat([xu_next, goal.apply(ns, w, xu_next)]))
        e = c.alpha * live * j_next - (j_prev - reward)
        need = ns.step(0.5 * e * e - c.goal_tol)
        grad = (-e * ns.gradient(j_prev, w) if c.goal_side == "prev"
                else c.alpha * live * e * ns.gradient(j_next, w))
        return w - lr * need * grad, need

    def critic_cycle(self, ns: Namespace, w: Any, data: Sequence[Any]) -> tuple[Any, Any]:
        """``e_c = alpha J(t) - [J(t-1) - s(t)]``, the internal reinforcement for ``r``."""
        return td_cycle(ns, self.nets["critic"], w, data, self.config.alpha,
                        self.config.critic_tol)

    def actor_cycle(self, ns: Namespace, w: Any, data: Sequence[Any]) -> tuple[Any, Any]:
        """``e_a = J(x, A(x), G(x, A(x))) - U_c`` through the critic and the goal network."""
        obs, wg, wc, lr = data
        xu = ns.cat([obs, self.nets["actor"].apply(ns, w, obs)])
        j = self.nets["critic"].apply(ns, wc, ns.cat([xu, self.nets["goal"].apply(ns, wg, xu)]))
        return descend(ns, w, lr, [(1.0, j - self.config.u_c)], self.config.actor_tol)

    def learn(self, obs: torch.Tensor, u: torch.Tensor, r: torch.Tensor, obs_next: torch.Tensor,
              terminal: torch.Tensor, reset: torch.Tensor, active: torch.Tensor) -> None:
        """One online step: goal network, critic, actor (each with internal cycles).

        Parameters are those of :meth:`toolbox.adp.adhdp.ADHDP.learn`.
        """
        c = self.config
        live = (~terminal).to(DTYPE).view(-1, 1, 1)
        r3 = r.view(-1, 1, 1)
        u_next = self.act(obs_next)
        pair = torch.stack([torch.cat([obs, u], -1), torch.cat([obs_next, u_next], -1)], 1)
        self.loop("goal", "goal", self.goal_cycle,
                  [pair[:, :1], pair[:, 1:], self.row("critic"), r3, live,
                   self.rate(c.lr_goal, c.lr_critic_final)], active, c.goal_cycles)

        s = self.nets["goal"].forward(self.params["goal"], pair)[0]
        side = 1 if c.internal_reward == "next" else 0
        s_next = s[:, side:side + 1] * live + r3 * (1 - live)
        x = torch.cat([pair, s], -1)
        self.loop("critic", "critic", self.critic_cycle,
                  [x[:, :1], x[:, 1:], s_next, live, self.rate(c.lr_critic, c.lr_critic_final)],
                  active, c.critic_cycles)

        self.loop("actor", "actor", self.actor_cycle,
                  [obs_next[:, None], self.row("goal"), self.row("critic"),
                   self.rate(c.lr_actor, c.lr_actor_final)], active & ~terminal, c.actor_cycles)
        restart = reset if c.restart_schedule else torch.zeros_like(reset)
        self.steps = torch.where(restart, 0, self.steps + 1)
