"""The nonlinear 2-state discrete-time benchmark as a batched learning task, with its reference.

Plant: :mod:`toolbox.models.nonlinear2` (``zhang2008`` by default; equations and citations
there), stepped in torch by the very expressions the numpy model uses. Reward ``-U(x, u)`` with
``U = x'Qx + u'Ru`` of the plant command; episodes of ``episode_steps`` steps from states uniform
in ``[-domain, domain]^2``, a fresh draw every episode, no failure (the end of an episode is a
truncation). The actor output ``a`` in ``[-1, 1]`` becomes the command ``u = u_max a``; the agents
see ``x / domain``. Defaults: the system's start square (``[-0.5, 0.5]^2`` for zhang2008, which
is open-loop unstable from parts of ``[-1, 1]^2``) and ``u_max = 1``.

Reference for the learning curves: the optimal discounted value ``V*(x) = min sum_k gamma^k
U(x_k, u_k)`` computed by modified policy iteration on a grid (:func:`value_iteration`: cubic-
spline interpolation of ``V`` between grid nodes, greedy step over a fine action grid refined by
a parabola through the best three actions, bounded actions ``|u| <= u_max``). A critic that
estimates the return of the reward ``-U`` should approach ``-V*`` as its policy approaches the
optimal one; :meth:`Nonlinear2Task.critic_mse` is the mean squared error over a state grid.
The reference is checked near the origin against the discounted LQ value of the linearisation
(:func:`toolbox.models.nonlinear2.discounted_lq_value`) and by rolling out its greedy policy on
the exact dynamics (``tests/test_adp_plants.py``).

Examples
--------
>>> task = Nonlinear2Task()
>>> x = task.initial_states(3, torch.Generator().manual_seed(0))
>>> tuple(task.step(x, task.command(torch.zeros(3, 1, dtype=torch.float64))).shape)
(3, 2)
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import torch
from scipy import ndimage

from toolbox.adp.common import DTYPE
from toolbox.models import nonlinear2 as model
from toolbox.xp import TORCH, Namespace


@dataclass(frozen=True)
class ValueGrid:
    """A value function on a regular square grid, interpolated by cubic splines.

    Attributes
    ----------
    half_width : the grid spans ``[-half_width, half_width]^2``.
    values : ``(n, n)`` values at the nodes, ``values[i, j] = V(x1_i, x2_j)``.
    policy : ``(n, n)`` greedy action at the nodes.
    iterations : greedy improvement steps taken.
    residual : the last sup-norm change of ``values``.
    """

    half_width: float
    values: np.ndarray
    policy: np.ndarray
    iterations: int
    residual: float
    coeffs: np.ndarray = field(repr=False, compare=False, default=None)

    @property
    def nodes(self) -> np.ndarray:
        """The node coordinates along each axis."""
        return np.linspace(-self.half_width, self.half_width, self.values.shape[0])

    def __call__(self, x: np.ndarray) -> np.ndarray:
        """``V(x)`` for states ``(..., 2)`` (clamped to the grid).

        Examples
        --------
        >>> vg = value_iteration(model.params(system="altamimi2008"), 0.9, points=21, actions=5)
        >>> round(float(vg(np.zeros(2))), 12)
        0.0
        """
        return _interpolate(self.coeffs, self.half_width, self.values.shape[0], np.asarray(x))


def _interpolate(coeffs: np.ndarray, half_width: float, n: int, x: np.ndarray) -> np.ndarray:
    scale = (n - 1) / (2 * half_width)
    idx = np.clip((x + half_width) * scale, 0, n - 1)
    flat = idx.reshape(-1, 2).T
    out = ndimage.map_coordinates(coeffs, flat, order=3, mode="nearest", prefilter=False)
    return out.reshape(x.shape[:-1])


def _spline(values: np.ndarray) -> np.ndarray:
    return ndimage.spline_filter(values, order=3, mode="nearest")


def value_iteration(p: model.Nonlinear2Params = model.DEFAULT, gamma: float = 0.95, *,
                    u_max: float = 1.0, half_width: float | None = None, points: int = 101,
                    actions: int = 81, sweeps: int = 30, tol: float = 1e-9,
                    max_iterations: int = 200) -> ValueGrid:
    """Optimal discounted value of :mod:`toolbox.models.nonlinear2` on a grid.

    Modified policy iteration: each greedy step (over ``actions`` evenly spaced actions in
    ``[-u_max, u_max]``, refined by the vertex of the parabola through the best action and its
    neighbours) is followed by ``sweeps`` evaluations of the greedy policy. Between nodes ``V`` is
    a cubic spline; successors outside the grid are clamped to its edge (choose ``half_width``
    so that the region of interest maps inside).

    Parameters
    ----------
    p : the plant.
    gamma : discount in ``(0, 1)``.
    u_max : action bound.
    half_width : the grid is ``[-half_width, half_width]^2`` (default: the system's ``grid``).
    points : nodes per axis (odd, so the origin is a node).
    actions : actions per greedy step (odd, so ``u = 0`` is one).
    sweeps : policy evaluations per greedy step.
    tol : stop when a greedy step changes no node value by more than ``tol``.
    max_iterations : the most greedy steps.

    Returns
    -------
    ValueGrid

    Examples
    --------
    >>> vg = value_iteration(gamma=0.9, points=41, actions=21)
    >>> x = np.array([0.1, 0.0])
    >>> p = model.discounted_lq_value(0.9)
    >>> bool(abs(vg(x) - x @ p @ x) < 1e-2 * (x @ p @ x))
    True
    """
    if not (isinstance(gamma, (int, float)) and 0 < gamma < 1):
        raise ValueError(f"gamma={gamma!r} is not allowed; allowed: a number in (0, 1)")
    for name, value in (("points", points), ("actions", actions)):
        if not (isinstance(value, int) and value >= 3 and value % 2 == 1):
            raise ValueError(f"{name}={value!r} is not allowed; allowed: an odd integer >= 3")
    half_width = model.system(p).grid if half_width is None else half_width
    for name, value in (("u_max", u_max), ("half_width", half_width)):
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
            raise ValueError(f"{name}={value!r} is not allowed; allowed: a finite number > 0")
    axis = np.linspace(-half_width, half_width, points)
    states = np.stack(np.meshgrid(axis, axis, indexing="ij"), -1).reshape(-1, 1, 2)
    us = np.linspace(-u_max, u_max, actions)
    du = us[1] - us[0]
    nxt = model.step(states, us[None, :, None], p)                    # (N, A, 2)
    cost = model.utility(states, us[None, :, None], p)                # (N, A)
    values = np.zeros(points * points)
    coeffs = _spline(values.reshape(points, points))
    residual, it, policy = math.inf, 0, np.zeros(points * points)
    for it in range(1, max_iterations + 1):
        q = cost + gamma * _interpolate(coeffs, half_width, points, nxt)
        best = np.argmin(q, axis=1)
        policy = us[best]
        inner = (best > 0) & (best < actions - 1)
        rows = np.nonzero(inner)[0]
        qm, q0, qp = (q[rows, best[rows] + k] for k in (-1, 0, 1))
        curv = qm - 2 * q0 + qp
        shift = np.where(curv > 0, 0.5 * (qm - qp) / np.where(curv > 0, curv, 1.0), 0.0)
        policy[rows] = policy[rows] + np.clip(shift, -1.0, 1.0) * du
        x_pol = model.step(states[:, 0], policy[:, None], p)
        u_cost = model.utility(states[:, 0], policy[:, None], p)
        new = values
        for _ in range(sweeps):
            new = u_cost + gamma * _interpolate(coeffs, half_width, points, x_pol)
            coeffs = _spline(new.reshape(points, points))
        residual = float(np.max(np.abs(new - values)))
        values = new
        if residual <= tol:
            break
    return ValueGrid(half_width, values.reshape(points, points), policy.reshape(points, points),
                     it, residual, coeffs)


@functools.lru_cache(maxsize=8)
def reference(system: str = "zhang2008", gamma: float = 0.95, u_max: float = 1.0,
              points: int = 101) -> ValueGrid:
    """:func:`value_iteration` for the default utility, cached (the tests and experiments share it).

    Examples
    --------
    >>> reference(points=21).values.shape
    (21, 21)
    """
    return value_iteration(model.params(system=system), gamma, u_max=u_max, points=points)


@dataclass
class Nonlinear2Task:
    """Batched episodes of the nonlinear 2-state benchmark (:mod:`toolbox.models.nonlinear2`).

    Examples
    --------
    >>> task = Nonlinear2Task(episode_steps=10, u_max=2.0)
    >>> x = torch.tensor([[1.0, 2.0]], dtype=torch.float64)
    >>> task.reward(x, torch.tensor([[0.5]], dtype=torch.float64), x)[0].item()  # u = 1
    -6.0
    >>> Nonlinear2Task().domain
    0.5
    """

    system: str = "zhang2008"
    u_max: float = 1.0
    domain: float | None = None
    episode_steps: int = 30
    gamma: float = 0.95
    name: str = "nonlinear2"
    mode: str = "episodes"
    obs_dim: int = 2
    act_dim: int = 1

    def __post_init__(self) -> None:
        self.params = model.params(system=self.system)
        if self.domain is None:
            self.domain = model.system(self.params).domain
        for name in ("u_max", "domain"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f"{name}={value!r} is not allowed; allowed: a finite number > 0")
        if not (isinstance(self.episode_steps, int) and self.episode_steps > 0):
            raise ValueError(f"episode_steps={self.episode_steps!r} is not allowed; allowed: an "
                             "integer > 0")

    def initial_states(self, runs: int, generator: torch.Generator) -> torch.Tensor:
        """Uniform in ``[-domain, domain]^2``."""
        return (torch.rand(runs, 2, generator=generator, dtype=DTYPE) * 2 - 1) * self.domain

    def restart(self, x0: torch.Tensor, generator: torch.Generator) -> torch.Tensor:
        """A fresh uniform draw for every episode."""
        return self.initial_states(x0.shape[0], generator)

    def command(self, u: torch.Tensor) -> torch.Tensor:
        """``u_max`` times the actor output clipped to ``[-1, 1]``."""
        return self.u_max * u.clamp(-1.0, 1.0)

    def step(self, x: torch.Tensor, command: torch.Tensor) -> torch.Tensor:
        """``f(x) + g(x) u`` (the model's own expressions, in torch)."""
        return model.step(x, command, self.params)

    def reward(self, x: torch.Tensor, u: torch.Tensor,
               x_next: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """``-U(x, u_max clip(u))``; never fails."""
        return -model.utility(x, self.command(u), self.params), torch.zeros(
            x.shape[0], dtype=torch.bool)

    def observe(self, x: torch.Tensor) -> torch.Tensor:
        """``x / domain``."""
        return x / self.domain

    def reward_grad_u(self, obs: Any, u: Any, ns: Namespace = TORCH) -> Any:
        """``-2 r u_max^2 u`` inside ``[-1, 1]``, zero where the command is clipped (any ``ns``)."""
        grad = -2 * self.params.r * self.u_max**2 * u
        return ns.where(ns.abs(u) <= 1.0, grad, 0 * grad)

    def evaluation_states(self, points: int = 21) -> torch.Tensor:
        """A ``points x points`` grid over ``[-domain, domain]^2``, ``(points^2, 2)``."""
        axis = torch.linspace(-self.domain, self.domain, points, dtype=DTYPE)
        return torch.stack(torch.meshgrid(axis, axis, indexing="ij"), -1).reshape(-1, 2)

    def reference_value(self, x: torch.Tensor, points: int = 101) -> torch.Tensor:
        """``V*(x)`` (a cost, positive) from the cached :func:`reference`."""
        vg = reference(self.system, self.gamma, self.u_max, points)
        return torch.as_tensor(vg(x.numpy()), dtype=DTYPE)

    def critic_mse(self, critic_values: torch.Tensor, x: torch.Tensor,
                   points: int = 101) -> torch.Tensor:
        """Per run, ``mean_x (J(x) + V*(x))^2`` for critic values ``(R, B)`` at states ``(B, 2)``.

        The critic estimates the discounted return of the reward ``-U``, hence ``J ~ -V*``.
        """
        return ((critic_values + self.reference_value(x, points)[None]) ** 2).mean(1)

