"""VGL(lambda) (Fairbank & Alonso): actor-critic value-gradient learning, batched over runs.

The critic ``G(x)`` learns the value gradient ``dJ/dx`` of the cost-to-go ``J = sum gamma^k U``;
the actor ``u = A(x)`` learns to minimise ``U + gamma J(f(x, u))``. One iteration:

1. roll the actor out on the plant for ``horizon`` steps (recurrent networks carry their state);
2. take the model Jacobians ``F_x, F_u`` (row = output), the utility gradients and the actor's
   Jacobian ``A_x = du/dx`` along the trajectory;
3. targets, backwards from the critic's ``G(x_T)`` (:meth:`VGL.learn_step`, one step of the
   backward fold of :meth:`~toolbox.vgl.common.Agent.program`)::

       G'_t = U_x + gamma F_x' p_{t+1} + A_x' (U_u + gamma F_u' p_{t+1}),
       p_t = lambda G'_t + (1 - lambda) G_t;

4. critic: a gradient step on ``1/2 |(G'_t - G_t) / s|^2`` (targets held; ``s`` the gradient
   scale), averaged over the trajectory;
5. actor: a gradient step on ``u_t . (U_u + gamma F_u' G_{t+1})`` (the derivative of
   ``U + gamma J(x_{t+1})`` with respect to ``u_t``, held), averaged over the trajectory.

With ``lambda = 0`` this is DHP (:mod:`toolbox.vgl.dhp`). On a linear plant with quadratic cost
and linear networks the critic tends to ``2 P x`` and the actor to ``-K x`` of the discounted
Riccati equation (``tests/test_vgl.py``).

Examples
--------
>>> from toolbox.vgl import tasks
>>> task = tasks.make("lq")
>>> agent = VGL(VGLConfig(net="linear", lam=0.5, horizon=10), task, runs=2, seed=0)
>>> from toolbox.vgl.common import train
>>> train(agent, 3).mse.shape
(2, 3)
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, ClassVar

from toolbox.vgl.common import ActorCritic, jacobian_rows, rmatvec, sum_all, utility_grads
from toolbox.xp import Namespace


@dataclass(frozen=True)
class VGLConfig:
    """Settings of VGL(lambda).

    Attributes
    ----------
    lam : trace parameter ``lambda`` in ``[0, 1]``.
    gamma : discount in ``(0, 1]``.
    lr_critic, lr_actor : learning rates (on the scaled network outputs).
    horizon : steps per iteration (trajectory length; the seed's 100).
    batch : trajectories per run and iteration.
    net : approximator for both networks: ``mlp``, ``fnn``, ``rnf``, ``tsrnf``, ``linear``.
    net_options : keyword options of the approximator (e.g. ``{"theta": False}``).
    input_scale, gradient_scale : ``G = gradient_scale * net(x / input_scale)`` (``None``: the
        task's own).

    Examples
    --------
    >>> VGLConfig().lam
    0.9
    """

    lam: float = 0.9
    gamma: float = 0.99
    lr_critic: float = 0.05
    lr_actor: float = 0.05
    horizon: int = 100
    batch: int = 1
    net: str = "mlp"
    net_options: dict[str, Any] = field(default_factory=dict)
    input_scale: float | None = None
    gradient_scale: float | None = None


class VGL(ActorCritic):
    """``R`` independent VGL(lambda) learners (critic ``G(x)``, actor ``u(x)``).

    The control and the actor's output are :class:`~toolbox.vgl.common.ActorCritic`'s; the
    trace parameter is :attr:`~toolbox.vgl.common.Agent.lam` (0 for DHP).

    Parameters
    ----------
    config : :class:`VGLConfig`.
    task : a task of :mod:`toolbox.vgl.tasks`.
    runs : independent runs ``R``.
    seed : seeds the initial weights.

    Examples
    --------
    >>> from toolbox.vgl import tasks
    >>> VGL(VGLConfig(), tasks.make("diffdrive"), runs=3, seed=0).params["actor"]["W1"].shape
    torch.Size([3, 3, 6])
    """

    rates: ClassVar[dict[str, str]] = {"critic": "lr_critic", "actor": "lr_actor"}

    def __init__(self, config: Any, task: Any, runs: int = 1, seed: int = 0) -> None:
        self._setup(config, task, runs, seed, {"critic": task.n, "actor": task.m})

    def learn_step(self, ns: Namespace, plant: Any, p: Any, g_next: Any, grad_critic: Any,
                   grad_actor: Any, g_sum: Any, x: Any, u: Any, s_critic: Any, s_actor: Any,
                   w_critic: Any, w_actor: Any) -> tuple:
        """Step ``t`` of the backward pass (:meth:`~toolbox.vgl.common.Agent.program`): from the
        trace ``p = p_{t+1}`` and ``g_next = G_{t+1}``, the target ``G'_t`` and the weight
        gradients of the critic's and the actor's losses at ``x_t``, added to the sums; returns
        ``p_t``, ``G_t`` and the sums.
        """
        c = self.config
        samples = x.shape[-2] * c.horizon
        g = self.critic_out(ns, "critic", w_critic, x, s_critic)[0]
        f_x, f_u = plant.jacobians(ns, x, u)
        u_x, u_u = utility_grads(ns, self.task, x, u)
        u_pred = self.actor_out(ns, w_actor, x, s_actor)[0]
        a_x = jacobian_rows(ns, u_pred, x)
        target = u_x + rmatvec(ns, a_x, u_u) \
            + c.gamma * (rmatvec(ns, f_x, p) + rmatvec(ns, a_x, rmatvec(ns, f_u, p)))
        dq_du = u_u + c.gamma * rmatvec(ns, f_u, g_next)
        err = (g - target) / self.gradient_scale
        critic_loss = 0.5 * sum_all(ns, err * err) / samples
        actor_loss = sum_all(ns, u_pred * dq_du) / samples
        return (self.lam * target + (1 - self.lam) * g, g,
                grad_critic + ns.gradient(critic_loss, w_critic),
                grad_actor + ns.gradient(actor_loss, w_actor), g_sum + ns.sum_rows(g))
