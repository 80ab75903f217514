"""Plants as batched learning tasks, and the registry ``toolbox train PLANT`` looks names up in.

A task advances ``R`` runs at once: states are ``(R, n)`` torch tensors (float64). It gives the
agents scaled observations, turns an actor output into a plant command, and says which transitions
failed. Register a new plant with :func:`register` (``register("maze2d", factory, mode=...)``);
the CLI and the experiments find it by name.

Modes: ``"balance"`` tasks have a failure signal and are scored by trials to balance ``N`` steps
(the cart-pole); ``"episodes"`` tasks run fixed-length episodes and are scored by return (the
linear-quadratic plant, the nonlinear benchmark, dm_control tasks).
"""

from __future__ import annotations

import importlib
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol

import casadi as ca
import numpy as np
import torch

from toolbox.adp.cartpole_task import CartPole, cartpole_step_torch
from toolbox.adp.common import DTYPE
from toolbox.xp import TORCH, Namespace

__all__ = ["KNOWN", "LAZY", "REGISTRY", "CartPole", "Entry", "LinearQuadratic", "Task",
           "cartpole_step_torch", "entry", "make", "register"]


class Task(Protocol):
    """What the runner needs from a plant (every tensor has the run dimension first)."""

    name: str
    mode: str
    obs_dim: int
    act_dim: int
    episode_steps: int

    def initial_states(self, runs: int, generator: torch.Generator) -> torch.Tensor:
        """Each run's initial state ``(R, n)``."""

    def restart(self, x0: torch.Tensor, generator: torch.Generator) -> torch.Tensor:
        """States a new trial starts from, given the runs' initial states."""

    def command(self, u: torch.Tensor) -> torch.Tensor:
        """The plant command for actor output ``u`` (before actuator noise)."""

    def step(self, x: torch.Tensor, command: torch.Tensor) -> torch.Tensor:
        """Next states."""

    def reward(self, x: torch.Tensor, u: torch.Tensor,
               x_next: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Reinforcement ``(R,)`` and failure flags ``(R,)`` of the transitions."""

    def observe(self, x: torch.Tensor) -> torch.Tensor:
        """The agents' view ``(R, obs_dim)`` of the states (noise is added by the runner)."""

    def reward_grad_u(self, obs: Any, u: Any, ns: Namespace = TORCH) -> Any:
        """``d r / d u`` (model-based HDP's actor needs it), in the namespace ``ns``."""


@dataclass
class LinearQuadratic:
    """A discrete LTI plant ``x+ = A x + B u`` with reward ``-(x'Qx + u'Ru)``: the LQ check.

    Default: a 2-state plant with one unstable mode (eigenvalues 1.05 and 0.8), ``Q = I``,
    ``R = 1``. Episodes of ``episode_steps`` steps from states uniform in ``[-1, 1]^2``; no
    failure, so the end of an episode is a truncation (it bootstraps).

    Examples
    --------
    >>> task = LinearQuadratic()
    >>> x = torch.ones(1, 2, dtype=torch.float64)
    >>> task.reward(x, torch.zeros(1, 1, dtype=torch.float64), x)[0].item()
    -2.0
    """

    a: tuple[tuple[float, ...], ...] = ((1.0, 0.1), (0.05, 0.85))
    b: tuple[tuple[float, ...], ...] = ((0.0,), (0.5,))
    q: tuple[tuple[float, ...], ...] = ((1.0, 0.0), (0.0, 1.0))
    r: tuple[tuple[float, ...], ...] = ((1.0,),)
    episode_steps: int = 20
    name: str = "lq2"
    mode: str = "episodes"

    def __post_init__(self) -> None:
        self.A, self.B, self.Q, self.R = (torch.tensor(m, dtype=DTYPE)
                                          for m in (self.a, self.b, self.q, self.r))
        self.obs_dim, self.act_dim = self.B.shape

    def initial_states(self, runs: int, generator: torch.Generator) -> torch.Tensor:
        """Uniform in ``[-1, 1]^n``."""
        return torch.rand(runs, self.obs_dim, generator=generator, dtype=DTYPE) * 2 - 1

    def restart(self, x0: torch.Tensor, generator: torch.Generator) -> torch.Tensor:
        """A fresh uniform draw for every episode (the excitation the check needs)."""
        return self.initial_states(x0.shape[0], generator)

    def command(self, u: torch.Tensor) -> torch.Tensor:
        """The action itself."""
        return u

    def step(self, x: torch.Tensor, command: torch.Tensor) -> torch.Tensor:
        """``A x + B u``."""
        return x @ self.A.T + command @ self.B.T

    def reward(self, x: torch.Tensor, u: torch.Tensor,
               x_next: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """``-(x'Qx + u'Ru)``; never fails."""
        cost = ((x @ self.Q) * x).sum(1) + ((u @ self.R) * u).sum(1)
        return -cost, torch.zeros(x.shape[0], dtype=torch.bool)

    def observe(self, x: torch.Tensor) -> torch.Tensor:
        """The state itself."""
        return x

    def reward_grad_u(self, obs: Any, u: Any, ns: Namespace = TORCH) -> Any:
        """``-2 R u`` (in the namespace ``ns`` of :mod:`toolbox.xp`)."""
        r = self.R if ns is TORCH else ca.DM(self.R.numpy())
        return -2 * ns.matmul(u, r)

    def lqr(self, gamma: float) -> tuple[np.ndarray, np.ndarray]:
        """Discounted LQR gain ``K`` (``u = -K x``) and Riccati matrix ``P`` (value ``-x'Px``).

        ``control.dlqr`` on ``(sqrt(gamma) A, sqrt(gamma) B)`` solves the discounted problem.

        Examples
        --------
        >>> k, p = LinearQuadratic().lqr(0.95)
        >>> k.shape, p.shape
        ((1, 2), (2, 2))
        """
        import control

        s = math.sqrt(gamma)
        k, p, _ = control.dlqr(s * self.A.numpy(), s * self.B.numpy(), self.Q.numpy(),
                               self.R.numpy())
        return np.asarray(k), np.asarray(p)


@dataclass(frozen=True)
class Entry:
    """A registered task: its factory, its mode and one line about it."""

    factory: Callable[..., Any]
    mode: str
    summary: str


REGISTRY: dict[str, Entry] = {}


def register(name: str, factory: Callable[..., Any], *, mode: str, summary: str) -> None:
    """Make ``name`` available to :func:`make` and to ``toolbox train NAME``.

    Examples
    --------
    >>> register("lq2-slow", lambda **kw: LinearQuadratic(episode_steps=40, **kw),
    ...          mode="episodes", summary="the LQ plant with 40-step episodes")
    >>> make("lq2-slow").episode_steps
    40
    >>> del REGISTRY["lq2-slow"]
    """
    if mode not in ("balance", "episodes"):
        raise ValueError(f"mode={mode!r} is not a task mode; allowed: balance, episodes")
    REGISTRY[name] = Entry(factory, mode, summary)


#: Tasks whose modules pull in MuJoCo or dm_control (which plain cart-pole training does not
#: need): name -> (module, factory in it, mode, summary), registered on first use of the name.
#: The modules themselves do not import this registry, so nothing imports in a circle.
LAZY: dict[str, tuple[str, str, str, str]] = {
    "mjcf:cartpole": (
        "toolbox.adp.tasks_mjcf", "MjcfCartPole", "balance",
        "Si & Wang cart-pole on the MJCF twin (MuJoCo RK4 0.01 s), batched through mujoco.rollout"),
    "dmc:cartpole-balance": (
        "toolbox.adp.tasks_dmc", "cartpole_balance", "episodes",
        ("dm_control suite cartpole-balance (their physics and smooth reward, 1000-step "
         "episodes), one environment per run")),
    "nonlinear2": (
        "toolbox.adp.tasks_nonlinear", "Nonlinear2Task", "episodes",
        ("nonlinear 2-state discrete-time benchmark (Zhang, Wei & Luo 2008), quadratic cost, "
         "batched in torch")),
}

#: Every name ``toolbox train`` accepts for the HDP family, the lazily registered ones included.
KNOWN = ("cartpole", "lq2", *LAZY)


def entry(name: str) -> Entry:
    """The registry entry of ``name``, registering a :data:`LAZY` one on first use.

    Examples
    --------
    >>> entry("cartpole").mode
    'balance'
    >>> entry("cartpool")
    Traceback (most recent call last):
    ...
    ValueError: plant 'cartpool' is not known; allowed: cartpole, dmc:cartpole-balance, lq2, ...
    """
    if name not in REGISTRY and name in LAZY:
        module, factory, mode, summary = LAZY[name]
        register(name, getattr(importlib.import_module(module), factory), mode=mode,
                 summary=summary)
    if name not in REGISTRY:
        known = sorted(set(KNOWN) | set(REGISTRY))
        raise ValueError(f"plant {name!r} is not known; allowed: {', '.join(known)}")
    return REGISTRY[name]


def make(name: str, **options: Any) -> Any:
    """Build the registered task ``name`` with ``options``.

    Examples
    --------
    >>> make("cartpole", binary=False).binary
    False
    """
    return entry(name).factory(**options)


register("cartpole", CartPole, mode="balance",
         summary="Si & Wang cart-pole on the analytic twin (Euler 0.02 s), batched in torch")
register("lq2", LinearQuadratic, mode="episodes",
         summary="2-state discrete LTI with quadratic cost (the LQ check)")
