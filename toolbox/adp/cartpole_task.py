"""The Si & Wang cart-pole as a batched balancing task, and its batched torch step.

:class:`CartPole` (and :func:`cartpole_step_torch`, which integrates
:func:`toolbox.models.cartpole.dynamics` on ``(R, 4)`` torch states: the equations are written
once, there) is what the registry of :mod:`toolbox.adp.tasks` calls ``cartpole`` and
what the MJCF twin (:mod:`toolbox.adp.tasks_mjcf`) extends; a module of its own so that neither
imports the registry.

Examples
--------
>>> task = CartPole()
>>> task.initial_states(3, torch.Generator().manual_seed(0)).shape
torch.Size([3, 4])
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import torch

from toolbox.adp.common import DTYPE
from toolbox.models import cartpole as cartpole_model
from toolbox.xp import TORCH, Namespace


def cartpole_step_torch(x: torch.Tensor, force: torch.Tensor,
                        p: cartpole_model.CartPoleParams = cartpole_model.DEFAULT,
                        integrator: str = "euler", dt: float | None = None) -> torch.Tensor:
    """One batched step of the Si & Wang cart-pole: ``models/cartpole.py``'s equations on torch.

    Parameters
    ----------
    x : ``(R, 4)`` states ``[x, theta, x_dot, theta_dot]``.
    force : ``(R,)`` force on the cart, N.
    p : plant parameters.
    integrator : ``"euler"`` (the plant's own scheme) or ``"rk4"``.
    dt : step, s (default ``p.dt``).

    Examples
    --------
    >>> x = torch.zeros(1, 4, dtype=torch.float64)
    >>> float(cartpole_step_torch(x, torch.tensor([10.0], dtype=torch.float64))[0, 2])
    0.1951219512195122
    """
    h = p.dt if dt is None else dt

    def f(s: torch.Tensor) -> torch.Tensor:
        return cartpole_model.dynamics(s.T, force[None], p).T

    if integrator == "euler":
        return x + h * f(x)
    if integrator == "rk4":
        k1 = f(x)
        k2 = f(x + h / 2 * k1)
        k3 = f(x + h / 2 * k2)
        k4 = f(x + h * k3)
        return x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    raise ValueError(f"integrator={integrator!r} is not known; allowed: euler, rk4")


@dataclass
class CartPole:
    """Si & Wang cart-pole balancing on the analytic twin (``models/cartpole.py``), batched.

    Reinforcement -1 at failure (``|theta| > 12 deg`` or ``|x| > 2.4 m``), 0 otherwise. The actor
    output ``u`` in ``[-1, 1]`` becomes ``F = 10 sign(u)`` N (``binary``, Si & Wang) or
    ``F = 10 u``. Each run draws its initial pole angle uniform in ``[-init_angle, init_angle]``
    (cart at rest at 0); every later trial restarts from a fresh draw in the same range
    (``redraw``, the default; ``redraw=False`` restarts each trial from the run's first state).
    The agents see the state divided by
    ``obs_scale`` (the failure box and typical rates map to about +/-1).

    Examples
    --------
    >>> task = CartPole()
    >>> x0 = task.initial_states(3, torch.Generator().manual_seed(0))
    >>> tuple(x0.shape), bool((x0[:, 1].abs() <= task.init_angle).all())
    ((3, 4), True)
    """

    params: cartpole_model.CartPoleParams = cartpole_model.DEFAULT
    binary: bool = True
    integrator: str = "euler"
    init_angle: float = 0.1
    redraw: bool = True
    obs_scale: tuple[float, ...] = (2.4, math.radians(12.0), 1.5, 2.0)
    name: str = "cartpole"
    mode: str = "balance"
    obs_dim: int = 4
    act_dim: int = 1
    episode_steps: int = 0

    def initial_states(self, runs: int, generator: torch.Generator) -> torch.Tensor:
        """Pole angle uniform in ``[-init_angle, init_angle]``, everything else zero."""
        x0 = torch.zeros(runs, 4, dtype=DTYPE)
        x0[:, 1] = (torch.rand(runs, generator=generator, dtype=DTYPE) * 2 - 1) * self.init_angle
        return x0

    def restart(self, x0: torch.Tensor, generator: torch.Generator) -> torch.Tensor:
        """A fresh draw (``redraw``) or the run's initial state."""
        return self.initial_states(x0.shape[0], generator) if self.redraw else x0.clone()

    def command(self, u: torch.Tensor) -> torch.Tensor:
        """``sign(u)`` (binary force) or ``u``, in units of ``force_max``."""
        return torch.where(u >= 0, 1.0, -1.0).to(DTYPE) if self.binary else u.clamp(-1.0, 1.0)

    def step(self, x: torch.Tensor, command: torch.Tensor) -> torch.Tensor:
        """One control period (0.02 s)."""
        return cartpole_step_torch(x, self.params.force_max * command[:, 0], self.params,
                                   self.integrator)

    def failed(self, x: torch.Tensor) -> torch.Tensor:
        """Si & Wang's failure signal."""
        return (x[:, 1].abs() > self.params.theta_fail) | (x[:, 0].abs() > self.params.x_fail)

    def reward(self, x: torch.Tensor, u: torch.Tensor,
               x_next: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """-1 at failure, 0 otherwise."""
        fail = self.failed(x_next)
        return -fail.to(DTYPE), fail

    def observe(self, x: torch.Tensor) -> torch.Tensor:
        """The state divided by ``obs_scale``."""
        return x / torch.tensor(self.obs_scale, dtype=DTYPE)

    def reward_grad_u(self, obs: Any, u: Any, ns: Namespace = TORCH) -> Any:
        """The failure signal has no gradient in ``u``: zero (any namespace of :mod:`toolbox.xp`)."""
        return 0 * u
