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
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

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
)
from toolbox.adp.engine_casadi import make_cycles
from toolbox.nets import BatchedMLP, Quadratic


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

    def init_params(self) -> dict[str, torch.Tensor]:
        """Zero weights ``{"W": (R, n_xu (n_xu + 1) / 2 + 1)}`` (the last one is ``h``)."""
        q = self.quadratic.init_params()["W"]
        return {"W": torch.cat([q, torch.zeros(self.runs, 1, dtype=self.dtype)], 1)}

    def forward(self, params: dict[str, torch.Tensor], x: torch.Tensor) -> tuple[torch.Tensor, Any]:
        """Outputs ``(R, B, 1)`` for inputs ``(R, B, n_xu + 1)`` (``s`` last), and the cache."""
        w = params["W"]
        y, cache = self.quadratic.forward({"W": w[:, :-1]}, x[..., :-1])
        return y + w[:, None, -1:] * x[..., -1:], (cache, x[..., -1:])

    def backward(self, params: dict[str, torch.Tensor], cache: Any, grad_y: torch.Tensor,
                 need_params: bool = True) -> tuple[dict[str, torch.Tensor] | None, torch.Tensor]:
        """Gradients of ``sum(grad_y * y)``: weights and input (as :class:`Quadratic`).

        Examples
        --------
        >>> net = GoalCritic(1, 1)
        >>> p = {"W": torch.tensor([[2.0, 3.0]], dtype=DTYPE)}
        >>> y, c = net.forward(p, torch.tensor([[[1.0, 4.0]]], dtype=DTYPE))
        >>> g, gx = net.backward(p, c, torch.ones_like(y))
        >>> g["W"].tolist(), gx.tolist()  # d/dW = (x^2, s), d/d(x, s) = (2 W0 x, h)
        ([[1.0, 4.0]], [[[4.0, 3.0]]])
        """
        qcache, s = cache
        w = params["W"]
        grads, gx = self.quadratic.backward({"W": w[:, :-1]}, qcache, grad_y, need_params)
        gx = torch.cat([gx, grad_y * w[:, None, -1:]], -1)
        if need_params:
            grads = {"W": torch.cat([grads["W"], (grad_y * s).sum(1)], 1)}
        return grads, gx


class GrHDP(Agent):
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

    def __init__(self, config: GrHDPConfig, obs_dim: int, act_dim: int, runs: int, seed: int):
        check_config(config)
        for name in ("internal_reward", "goal_side"):
            if getattr(config, name) not in ("next", "prev"):
                raise ValueError(f"{name}={getattr(config, name)!r} is not known; "
                                 "allowed: next, prev")
        self.config, self.obs_dim, self.act_dim, self.runs = config, obs_dim, act_dim, runs
        gen = torch.Generator().manual_seed(seed)
        c = config
        n_xu = obs_dim + act_dim
        goal = (BatchedMLP(runs, n_xu, c.hidden, 1, shortcut=c.shortcut, out="tanh", init=c.init,
                           slope=c.slope, bias=c.bias, generator=gen, dtype=DTYPE)
                if c.approximator == "mlp"
                else Quadratic(runs, n_xu, linear=True, init=0.1, generator=gen, dtype=DTYPE))
        self.nets = {
            "goal": goal,
            "critic": (make_critic(c.approximator, runs, n_xu + 1, c.hidden, c.shortcut, c.init,
                                   gen, c.slope, c.bias) if c.approximator == "mlp"
                       else GoalCritic(runs, n_xu, generator=gen)),
            "actor": make_actor(c.approximator, runs, obs_dim, act_dim, c.hidden, c.shortcut,
                                c.init, gen, c.slope, c.bias),
        }
        self.params = {name: net.init_params() for name, net in self.nets.items()}
        self.steps = torch.zeros(runs, dtype=torch.long)
        self.cycles = make_cycles("grhdp", self)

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

    def learn(self, obs: torch.Tensor, u: torch.Tensor, r: torch.Tensor, obs_next: torch.Tensor,
              terminal: torch.Tensor, reset: torch.Tensor, active: torch.Tensor) -> None:
        """One online step: goal network, critic, actor (each with internal cycles).

        Parameters are those of :meth:`toolbox.adp.adhdp.ADHDP.learn`.
        """
        c = self.config
        goal, critic, actor = self.nets["goal"], self.nets["critic"], self.nets["actor"]
        pg, pc, pa = self.params["goal"], self.params["critic"], self.params["actor"]
        lr = {k: schedule(start, final, c.lr_decay, c.lr_decay_every, self.steps) for k, start, final
              in (("critic", c.lr_critic, c.lr_critic_final), ("actor", c.lr_actor,
                  c.lr_actor_final), ("goal", c.lr_goal, c.lr_critic_final))}
        live = (~terminal).to(DTYPE)
        u_next = actor.forward(pa, obs_next[:, None])[0]
        pair = torch.stack([torch.cat([obs, u], -1), torch.cat([obs_next, u_next[:, 0]], -1)], 1)
        if self.cycles is not None:
            self._learn_compiled(pair, r, live, lr, active, active & ~terminal, reset)
            return

        for _ in range(c.goal_cycles):
            s, cache_g = goal.forward(pg, pair)
            j, cache_c = critic.forward(pc, torch.cat([pair, s], -1))
            e = c.alpha * live * j[:, 1, 0] - (j[:, 0, 0] - r)
            need = active & (0.5 * e * e > c.goal_tol)
            if not bool(need.any()):
                break
            grad_j = torch.zeros_like(j)
            if c.goal_side == "prev":
                grad_j[:, 0, 0] = -e
            else:
                grad_j[:, 1, 0] = c.alpha * live * e
            _, gx = critic.backward(pc, cache_c, grad_j, need_params=False)
            grads, _ = goal.backward(pg, cache_g, gx[..., -1:])
            step_(pg, grads, lr["goal"] * need)

        s = goal.forward(pg, pair)[0]
        side = 1 if c.internal_reward == "next" else 0
        s_next = s[:, side, 0] * live + r * (1 - live)
        for _ in range(c.critic_cycles):
            j, cache_c = critic.forward(pc, torch.cat([pair, s], -1))
            e = c.alpha * live * j[:, 1, 0] - (j[:, 0, 0] - s_next)
            need = active & (0.5 * e * e > c.critic_tol)
            if not bool(need.any()):
                break
            grad_j = torch.zeros_like(j)
            grad_j[:, 0, 0] = -e
            grads, _ = critic.backward(pc, cache_c, grad_j)
            step_(pc, grads, lr["critic"] * need)

        learner = active & ~terminal
        for _ in range(c.actor_cycles):
            ua, cache_a = actor.forward(pa, obs_next[:, None])
            xu = torch.cat([obs_next[:, None], ua], -1)
            sa, cache_g = goal.forward(pg, xu)
            j, cache_c = critic.forward(pc, torch.cat([xu, sa], -1))
            e = j - c.u_c
            need = learner & (0.5 * e[:, 0, 0] ** 2 > c.actor_tol)
            if not bool(need.any()):
                break
            _, gx = critic.backward(pc, cache_c, e * column(need), need_params=False)
            _, gs = goal.backward(pg, cache_g, gx[..., -1:], need_params=False)
            grad_u = gx[..., self.obs_dim:-1] + gs[..., self.obs_dim:]
            grads, _ = actor.backward(pa, cache_a, grad_u)
            step_(pa, grads, lr["actor"])
        restart = reset if c.restart_schedule else torch.zeros_like(reset)
        self.steps = torch.where(restart, 0, self.steps + 1)

    def _learn_compiled(self, pair: torch.Tensor, r: torch.Tensor, live: torch.Tensor,
                        lr: dict[str, torch.Tensor], active: torch.Tensor, learner: torch.Tensor,
                        reset: torch.Tensor) -> None:
        """:meth:`learn`'s three loops with the CasADi engine (the same updates)."""
        c, cycles = self.config, self.cycles
        pg, pc, pa = self.params["goal"], self.params["critic"], self.params["actor"]
        cycles.goal_step(pg, pc, pair[:, 0], pair[:, 1], r, live, lr["goal"], active)
        s = self.nets["goal"].forward(pg, pair)[0]
        side = 1 if c.internal_reward == "next" else 0
        s_next = s[:, side, 0] * live + r * (1 - live)
        x = torch.cat([pair, s], -1)
        cycles.critic_step(pc, x[:, 0], x[:, 1], s_next, live, lr["critic"], active)
        cycles.actor_step_grhdp(pa, pg, pc, pair[:, 1, :self.obs_dim], learner, lr["actor"])
        restart = reset if c.restart_schedule else torch.zeros_like(reset)
        self.steps = torch.where(restart, 0, self.steps + 1)
