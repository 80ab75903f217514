"""SNVGL(lambda) (paper VII): a single value-gradient critic and no actor.

For a control-affine plant ``x_{t+1} = f(x_t) + g(x_t) u_t`` with ``U = x'Qx + u'Ru`` the greedy
control satisfies ``dU/du + gamma g' G(x_{t+1}) = 0``, i.e.::

    u_t = -(gamma / 2) R^-1 g(x_t)' G(x_{t+1})

which is implicit in ``x_{t+1}``. It is solved by fixed-point iteration: start from
``G(x_t)`` (paper III's "optimal torque", ``solve_iterations = 0``), then ``solve_iterations``
times predict ``x_{t+1}`` with the model and re-evaluate ``G`` there. ``g(x) = df/du`` at
``(x, 0)`` (:meth:`~toolbox.vgl.tasks.Task.input_matrix`); the control is clipped to the plant's
bounds.

The critic learns as in VGL(lambda) (:mod:`toolbox.vgl.vgl`) with the targets::

    G'_t = U_x + gamma F_x' p_{t+1},   p_t = lambda G'_t + (1 - lambda) G_t

The actor term ``A_x' (U_u + gamma F_u' p_{t+1})`` is dropped: the control is defined by
``U_u + gamma F_u' G_{t+1} = 0``, so the term vanishes for ``lambda = 0`` and unclipped controls
(for ``lambda > 0`` it is the paper's approximation).

Examples
--------
>>> from toolbox.vgl import tasks
>>> from toolbox.vgl.common import train
>>> agent = SNVGL(SNVGLConfig(net="linear", horizon=10), tasks.make("lq"), runs=2, seed=0)
>>> train(agent, 2).mse.shape
(2, 2)
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from toolbox.vgl.common import Agent, States, rmatvec, sum_all, utility_grads
from toolbox.xp import Namespace


@dataclass(frozen=True)
class CriticOnlyConfig:
    """Settings every critic-only learner has (SNVGL(lambda) and the optimal-torque learner).

    Attributes
    ----------
    lam, gamma, lr_critic, horizon, batch, net, net_options, input_scale, gradient_scale : as
        for :class:`~toolbox.vgl.vgl.VGLConfig`.

    Examples
    --------
    >>> CriticOnlyConfig().lam
    0.9
    """

    lam: float = 0.9
    gamma: float = 0.99
    lr_critic: float = 0.05
    horizon: int = 100
    batch: int = 1
    net: str = "mlp"
    net_options: dict[str, Any] = field(default_factory=dict)
    input_scale: float | None = None
    gradient_scale: float | None = None


@dataclass(frozen=True)
class SNVGLConfig(CriticOnlyConfig):
    """Settings of SNVGL(lambda): those of :class:`CriticOnlyConfig` and ``solve_iterations``.

    Attributes
    ----------
    solve_iterations : fixed-point iterations for the implicit ``G(x_{t+1})`` (0: use ``G(x_t)``).

    Examples
    --------
    >>> SNVGLConfig().solve_iterations
    1
    """

    solve_iterations: int = 1


class SNVGL(Agent):
    """``R`` independent SNVGL(lambda) learners: one critic, the control from the critic.

    Examples
    --------
    >>> from toolbox.vgl import tasks
    >>> sorted(SNVGL(SNVGLConfig(), tasks.make("diffdrive"), runs=2).params)
    ['critic']
    """

    rates: ClassVar[dict[str, str]] = {"critic": "lr_critic"}

    def __init__(self, config: Any, task: Any, runs: int = 1, seed: int = 0) -> None:
        self._setup(config, task, runs, seed, {"critic": task.n})
        self.r_inv = np.linalg.inv(task.R.numpy())

    def greedy(self, ns: Namespace, g: list, grad_next: Any) -> Any:
        """``u = -(gamma / 2) R^-1 g' G``, clipped to the bounds (``g`` the rows of the input
        matrix, ``G`` ``(B, n)``).

        Examples
        --------
        >>> import torch
        >>> from toolbox.vgl import tasks
        >>> from toolbox.xp import TORCH
        >>> agent = SNVGL(SNVGLConfig(gamma=1.0), tasks.make("lq"))
        >>> g = [torch.tensor([[1.0, 0.0]], dtype=torch.float64),
        ...      torch.tensor([[0.0, 2.0]], dtype=torch.float64)]
        >>> agent.greedy(TORCH, g, torch.tensor([[1.0, 1.0]], dtype=torch.float64)).tolist()
        [[-0.5, -1.0]]
        """
        u = -(self.config.gamma / 2) * ns.matmul(rmatvec(ns, g, grad_next),
                                                 ns.const(self.r_inv.T))
        u_max = self.task.u_max
        return u if u_max is None else ns.clip(u, -u_max, u_max)

    def control(self, ns: Namespace, plant: Any, w: dict[str, Any], x: Any,
                states: States) -> tuple[Any, States]:
        """The greedy control from the critic (fixed-point solve); advances the critic's state."""
        g = plant.input_matrix(ns, x)
        grad, state = self.critic_out(ns, "critic", w["critic"], x, states["critic"])
        u = self.greedy(ns, g, grad)
        for _ in range(self.config.solve_iterations):
            grad_next = self.critic_out(ns, "critic", w["critic"], plant.model(ns, x, u), state)[0]
            u = self.greedy(ns, g, grad_next)
        return u, {"critic": state}

    def learn_step(self, ns: Namespace, plant: Any, p: Any, g_next: Any, grad_critic: Any,
                   g_sum: Any, x: Any, u: Any, s_critic: Any, w_critic: Any) -> tuple:
        """Step ``t`` of the backward pass: the target ``G'_t = U_x + gamma F_x' p_{t+1}`` and
        the critic's weight gradient at ``x_t``; returns ``p_t``, ``G_t`` and the sums.
        """
        c = self.config
        g = self.critic_out(ns, "critic", w_critic, x, s_critic)[0]
        f_x = plant.jacobians(ns, x, u)[0]
        target = utility_grads(ns, self.task, x, u)[0] + c.gamma * rmatvec(ns, f_x, p)
        err = (g - target) / self.gradient_scale
        loss = 0.5 * sum_all(ns, err * err) / (x.shape[-2] * c.horizon)
        return (self.lam * target + (1 - self.lam) * g, g,
                grad_critic + ns.gradient(loss, w_critic), g_sum + ns.sum_rows(g))
