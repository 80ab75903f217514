"""What every value-gradient learner shares: networks, the VGL(lambda) target, the losses, the
agent bases (:class:`Agent`, :class:`ActorCritic`), the batched loop.

An agent holds ``R`` independent runs: every weight tensor has a leading run dimension, every
per-run quantity (learning-rate mask, divergence flag) is a tensor of shape ``(R,)``. Networks are
any :class:`toolbox.nets.BatchedNet` (``mlp``, ``fnn``, ``rnf``, ``tsrnf`` from
:func:`toolbox.nets.make_net`, or :class:`Linear` for the linear-quadratic check); gradients are
taken by :mod:`torch.autograd`. Recurrent networks are unrolled along the trajectory in the
forward pass; their weights are learned through the current step only (the recurrent state is
treated as an input: truncated, not back-propagated through time).

Layout convention: a Jacobian ``F_x[..., i, j] = d f_i / d x_j`` has the output as its row, so a
gradient travels backwards through it as ``F_x' p`` (:func:`vgl_targets`).
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

from toolbox.adp.common import check_fraction, check_positive
from toolbox.base import DTYPE
from toolbox.nets import KINDS, make_net
from toolbox.progress import progress

#: a weight larger than this in magnitude counts as divergence
EXPLODED = 1e6
#: an iteration whose mean squared error exceeds this counts as divergence
MSE_EXPLODED = 1e8
#: the approximators an agent accepts (``linear``: the LQ check's ``y = W x``)
NETS = tuple(KINDS) + ("linear",)

Params = dict[str, torch.Tensor]
States = dict[str, torch.Tensor | None]


class Linear:
    """``R`` independent linear maps ``y = x W`` (no bias): the approximator of the LQ check.

    The exact value gradient ``2 P x`` and the LQR law ``-K x`` are in the family, so the check
    tests the algorithm, not the fit. Follows the :class:`toolbox.nets.BatchedNet` interface.

    Examples
    --------
    >>> net = Linear(2, 3, 1)
    >>> net.forward(net.init_params(), torch.ones(2, 4, 3, dtype=DTYPE))[0].shape
    torch.Size([2, 4, 1])
    """

    recurrent = False

    def __init__(self, runs: int, n_in: int, n_out: int, *, init: float = 0.0,
                 generator: torch.Generator | None = None, dtype: torch.dtype = DTYPE) -> None:
        self.runs, self.n_in, self.n_out, self.init = runs, n_in, n_out, init
        self.generator, self.dtype = generator, dtype

    def init_params(self) -> Params:
        """``{"W": (R, n_in, n_out)}`` uniform in ``[-init, init]``.

        Examples
        --------
        >>> Linear(1, 2, 2).init_params()["W"].abs().max().item()
        0.0
        """
        w = torch.rand(self.runs, self.n_in, self.n_out, generator=self.generator, dtype=self.dtype)
        return {"W": (2 * w - 1) * self.init}

    def initial_state(self, batch: int) -> None:
        """``None``: not recurrent.

        Examples
        --------
        >>> Linear(1, 1, 1).initial_state(3) is None
        True
        """

    def forward(self, params: Params, x: torch.Tensor,
                state: torch.Tensor | None = None) -> tuple[torch.Tensor, None]:
        """``x W`` for ``x`` ``(R, B, n_in)``.

        Examples
        --------
        >>> Linear(1, 1, 1).forward({"W": torch.full((1, 1, 1), 2.0, dtype=DTYPE)},
        ...                         torch.ones(1, 1, 1, dtype=DTYPE))[0].item()
        2.0
        """
        return torch.bmm(x, params["W"]), None


def make_network(kind: str, runs: int, n_in: int, n_out: int, generator: torch.Generator,
                 options: dict[str, Any] | None = None) -> Any:
    """A batched approximator by name: :func:`toolbox.nets.make_net` or :class:`Linear`.

    Examples
    --------
    >>> make_network("linear", 2, 3, 1, torch.Generator()).n_in
    3
    >>> make_network("cnn", 2, 3, 1, torch.Generator())
    Traceback (most recent call last):
    ...
    ValueError: net='cnn' is not known; allowed: mlp, fnn, rnf, tsrnf, linear
    """
    if kind not in NETS:
        raise ValueError(f"net={kind!r} is not known; allowed: {', '.join(NETS)}")
    options = dict(options or {})
    if kind == "linear":
        return Linear(runs, n_in, n_out, generator=generator, dtype=DTYPE, **options)
    return make_net(kind, runs, n_in, n_out, generator=generator, dtype=DTYPE, **options)


def vgl_targets(g: torch.Tensor, u_x: torch.Tensor, u_u: torch.Tensor, f_x: torch.Tensor,
                f_u: torch.Tensor, pi_x: torch.Tensor | None, gamma: float,
                lam: float) -> torch.Tensor:
    """The VGL(lambda) targets ``G'_t`` along a trajectory (``docs/vgl.md`` section 2), backwards::

        G'_t = dU/dx + gamma F_x' p_{t+1} + pi_x' [dU/du + gamma F_u' p_{t+1}]
        p_t  = lambda G'_t + (1 - lambda) G_t,   p_T = G_T  (the critic bootstraps the end)

    Parameters
    ----------
    g : critic outputs ``G_t`` ``(..., T + 1, n)`` at ``x_0 .. x_T``.
    u_x, u_u : utility gradients ``(..., T, n)``, ``(..., T, m)``.
    f_x, f_u : model Jacobians ``(..., T, n, n)``, ``(..., T, n, m)`` (row = output).
    pi_x : policy Jacobians ``du/dx`` ``(..., T, m, n)``; ``None`` drops the policy term
        (critic-only learners, whose control satisfies ``dU/du + gamma F_u' G = 0``).
    gamma, lam : discount and trace parameter; ``lam = 0`` gives DHP's one-step target.

    Returns
    -------
    ``(..., T, n)`` targets.

    Examples
    --------
    >>> one = torch.ones(1, 1, 1)
    >>> vgl_targets(torch.zeros(2, 1), one[0], one[0], one, one, None, 0.5, 0.0).item()
    1.0
    """
    steps = u_x.shape[-2]
    if pi_x is None:
        direct, back = u_x, gamma * f_x.transpose(-1, -2)
    else:
        pi_t = pi_x.transpose(-1, -2)
        direct = u_x + (pi_t @ u_u[..., None])[..., 0]
        back = gamma * (f_x + f_u @ pi_x).transpose(-1, -2)
    mixed = (1 - lam) * g
    p = g[..., steps, :, None]
    out = [None] * steps
    for t in range(steps - 1, -1, -1):
        target = direct[..., t, :] + (back[..., t, :, :] @ p)[..., 0]
        out[t] = target
        p = (lam * target + mixed[..., t, :])[..., None]
    return torch.stack(out, -2)


def rmatvec(a: torch.Tensor, v: torch.Tensor) -> torch.Tensor:
    """``a' v`` for matrices ``a`` ``(..., n, k)`` and vectors ``v`` ``(..., n)``: a gradient
    travelling backwards through a Jacobian (row = output).

    Examples
    --------
    >>> rmatvec(torch.tensor([[1.0, 2.0], [3.0, 4.0]]), torch.tensor([1.0, 1.0])).tolist()
    [4.0, 6.0]
    """
    return (a.transpose(-1, -2) @ v[..., None])[..., 0]


def control_gradient(u_u: torch.Tensor, f_u: torch.Tensor, grad_next: torch.Tensor,
                     gamma: float) -> torch.Tensor:
    """``dQ/du = U_u + gamma F_u' G(x_{t+1})``, the actor's descent direction (held).

    Examples
    --------
    >>> one = torch.ones(1, 1)
    >>> control_gradient(one[0], one, torch.ones(1), 0.5).item()
    1.5
    """
    return u_u + gamma * rmatvec(f_u, grad_next)


def critic_loss(g: torch.Tensor, target: torch.Tensor, scale: float) -> torch.Tensor:
    """``1/2 |(G - G') / scale|^2`` averaged over each run's samples, summed over the runs.

    ``g`` and ``target`` are ``(R, ..., n)``; the sum keeps each run's gradient its own.

    Examples
    --------
    >>> critic_loss(torch.ones(2, 3, 1), torch.zeros(2, 3, 1), 2.0).item()
    0.25
    """
    err = (g - target) / scale
    return 0.5 * (err * err).sum(-1).reshape(g.shape[0], -1).mean(1).sum()


def actor_loss(u: torch.Tensor, dq_du: torch.Tensor) -> torch.Tensor:
    """``u . dQ/du`` (``dQ/du`` held) averaged over each run's samples, summed over the runs.

    Examples
    --------
    >>> actor_loss(torch.ones(2, 3, 1), torch.full((2, 3, 1), 2.0)).item()
    4.0
    """
    return (u * dq_du).sum(-1).reshape(u.shape[0], -1).mean(1).sum()


def model_derivatives(task: Any, traj: Any) -> tuple[torch.Tensor, ...]:
    """``F_x, F_u, U_x, U_u`` at the trajectory's ``(x_t, u_t)``, ``t = 0 .. T-1``.

    Examples
    --------
    >>> from toolbox.vgl import tasks
    >>> x = torch.zeros(1, 1, 3, 2, dtype=DTYPE)
    >>> [d.shape[-1] for d in model_derivatives(tasks.make("lq"), Trajectory(x, x[:, :, 1:], {}))]
    [2, 2, 2, 2]
    """
    x_t = traj.x[:, :, :traj.u.shape[2]]
    return (*task.jacobians(x_t, traj.u), *task.utility_grads(x_t, traj.u))


def input_jacobian(fun: Any, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """``y = fun(x)`` ``(R, B, k)`` and ``dy/dx`` ``(R, B, k, n)`` by autograd, per sample.

    ``fun`` must treat the samples independently (a network given per-sample states does).

    Examples
    --------
    >>> w = torch.tensor([[[1.0], [3.0]]], dtype=DTYPE)
    >>> input_jacobian(lambda x: torch.bmm(x, w), torch.zeros(1, 4, 2, dtype=DTYPE))[1][0, 0]
    tensor([[1., 3.]], dtype=torch.float64)
    """
    with torch.enable_grad():
        xg = x.detach().requires_grad_(True)
        y = fun(xg)
        rows = [torch.autograd.grad(y[..., i].sum(), xg, retain_graph=i < y.shape[-1] - 1)[0]
                for i in range(y.shape[-1])]
    return y.detach(), torch.stack(rows, -2)


def gradient_step(params: Params, loss: torch.Tensor, rate: torch.Tensor) -> None:
    """In place ``w -= rate[run] * d loss / d w`` for every weight (``rate`` ``(R,)``; a run with
    rate 0 is frozen and untouched even when its gradient is not finite).

    ``loss`` sums independent per-run terms, so each run's gradient is its own.

    Examples
    --------
    >>> p = {"W": torch.ones(2, 1, dtype=DTYPE, requires_grad=True)}
    >>> gradient_step(p, (p["W"] ** 2).sum(), torch.tensor([0.25, 0.0], dtype=DTYPE))
    >>> p["W"].squeeze(1).tolist()
    [0.5, 1.0]
    """
    names = list(params)
    grads = torch.autograd.grad(loss, [params[k] for k in names], allow_unused=True)
    with torch.no_grad():
        for name, grad in zip(names, grads, strict=True):
            if grad is not None:
                w = params[name]
                r = rate.view(-1, *([1] * (w.dim() - 1)))
                w.sub_(torch.where(r > 0, r * grad, 0.0))  # a frozen run's NaN stays out


@dataclass
class Trajectory:
    """One batched rollout: states ``(R, B, T + 1, n)``, controls ``(R, B, T, m)``, and each
    recurrent network's state before each step ``(R, B, T + 1, k)`` (``None``: not recurrent)."""

    x: torch.Tensor
    u: torch.Tensor
    states: dict[str, torch.Tensor | None]


@dataclass
class IterationLog:
    """What one learning iteration reports, per run: the trajectory and the mean critic output."""

    trajectory: Trajectory
    gradient: torch.Tensor


def check_config(config: Any) -> None:
    """Check the fields every config shares by name: ``gamma``, ``lam``, ``lr_*``, sizes, ``net``.

    Examples
    --------
    >>> from toolbox.vgl.vgl import VGLConfig
    >>> check_config(VGLConfig(lam=1.5))
    Traceback (most recent call last):
    ...
    ValueError: lam=1.5 is not allowed; allowed: a number in [0, 1]
    """
    for f in dataclasses.fields(config):
        value = getattr(config, f.name)
        if f.name == "gamma":
            check_fraction(f.name, value, low_open=True)
        elif f.name == "lam":
            check_fraction(f.name, value)
        elif f.name.startswith("lr_"):
            check_positive(f.name, value)
        elif f.name in ("horizon", "batch", "n_steps"):
            check_positive(f.name, value, integer=True)
        elif f.name in ("solve_iterations",):
            check_positive(f.name, value, integer=True, zero=True)
        elif f.name in ("input_scale", "gradient_scale") and value is not None:
            check_positive(f.name, value)
    if config.net not in NETS:
        raise ValueError(f"net={config.net!r} is not known; allowed: {', '.join(NETS)}")
    if not isinstance(config.net_options, dict):
        raise TypeError(f"net_options={config.net_options!r} is not allowed; allowed: a dict")


class Agent:
    """Base of the batched value-gradient agents.

    Subclasses set ``self.nets`` (name -> approximator), ``self.params`` (name -> weights) and
    implement :meth:`act` (the control, advancing recurrent states) and :meth:`learn` (one
    iteration's weight update from a :class:`Trajectory`).

    The critic's output is scaled: ``G(x) = gradient_scale * net(x / input_scale)``; a bounded
    actor is ``u = u_max tanh(net(x / input_scale))``.
    """

    nets: dict[str, Any]
    params: dict[str, Params]
    config: Any
    task: Any
    runs: int

    def _setup(self, config: Any, task: Any, runs: int, seed: int, names: dict[str, int]) -> None:
        check_config(config)
        check_positive("runs", runs, integer=True)
        self.config, self.task, self.runs, self.seed = config, task, runs, seed
        self.input_scale = config.input_scale or getattr(task, "input_scale", 1.0)
        self.gradient_scale = config.gradient_scale or getattr(task, "gradient_scale", 1.0)
        gen = torch.Generator().manual_seed(int(seed))
        self.nets, self.params = {}, {}
        for name, n_out in names.items():
            net = make_network(config.net, runs, task.n, n_out, gen, config.net_options)
            self.nets[name] = net
            self.params[name] = {k: v.requires_grad_(True) for k, v in net.init_params().items()}
        self.initial = self.state_dict()
        self.active = torch.ones(runs, dtype=torch.bool)
        self.diverged_at = torch.full((runs,), -1, dtype=torch.long)
        self.iterations_done = 0

    # --- networks -----------------------------------------------------------------------------
    def critic_output(self, name: str, x: torch.Tensor,
                      state: torch.Tensor | None = None) -> tuple[torch.Tensor, Any]:
        """``G = gradient_scale * net(x / input_scale)`` of critic ``name``, and its next state.

        Examples
        --------
        >>> from toolbox.vgl import make_agent, tasks
        >>> agent = make_agent("dhp", tasks.make("lq"), runs=2, seed=0)
        >>> agent.critic_output("critic", torch.zeros(2, 3, 2, dtype=DTYPE))[0].shape
        torch.Size([2, 3, 2])
        """
        y, nxt = self.nets[name].forward(self.params[name], x / self.input_scale, state)
        return self.gradient_scale * y, nxt

    def squash(self, y: torch.Tensor) -> torch.Tensor:
        """The actor's output map: ``u_max tanh(y)`` for a bounded plant, else ``y``.

        Examples
        --------
        >>> from toolbox.vgl import make_agent, tasks
        >>> agent = make_agent("vgl", tasks.make("diffdrive"), runs=1, seed=0)
        >>> agent.squash(torch.tensor([100.0])).item()
        20.0
        """
        u_max = self.task.u_max
        return y if u_max is None else u_max * torch.tanh(y)

    @property
    def lam(self) -> float:
        """The trace parameter (0 for DHP, which has none).

        Examples
        --------
        >>> from toolbox.vgl import make_agent, tasks
        >>> make_agent("vgl", tasks.make("lq"), lam=0.3).lam
        0.3
        """
        return float(getattr(self.config, "lam", 0.0))

    def critic_along(self, name: str, traj: Trajectory) -> torch.Tensor:
        """Critic ``name``'s outputs at ``x_0 .. x_T`` of ``traj``, ``(R, B, T + 1, n)``.

        Examples
        --------
        >>> from toolbox.vgl import make_agent, tasks
        >>> task = tasks.make("lq")
        >>> agent = make_agent("dhp", task, runs=2, seed=0)
        >>> agent.critic_along("critic", agent.rollout(task.reset(2, 3, torch.Generator()), 4)).shape
        torch.Size([2, 3, 5, 2])
        """
        steps = traj.x.shape[2]
        g = self.critic_output(name, *self.flat(name, traj, steps))[0]
        return g.reshape(self.runs, traj.x.shape[1], steps, self.task.n)

    def initial_states(self, batch: int) -> States:
        """Every network's recurrent state before a trajectory (``None``: not recurrent).

        Examples
        --------
        >>> from toolbox.vgl import make_agent, tasks
        >>> make_agent("dhp", tasks.make("lq"), runs=1, seed=0).initial_states(2)
        {'critic': None, 'actor': None}
        """
        return {name: net.initial_state(batch) for name, net in self.nets.items()}

    def act(self, x: torch.Tensor, states: States) -> tuple[torch.Tensor, States]:
        """The control ``(R, B, m)`` at ``x`` and the networks' next states."""  # pragma: no cover
        raise NotImplementedError

    def learn(self, traj: Trajectory, rate: torch.Tensor) -> torch.Tensor:
        """One iteration's update; returns the mean critic output ``(R, n)``."""  # pragma: no cover
        raise NotImplementedError

    def iteration(self, x0: torch.Tensor, rate: torch.Tensor) -> IterationLog:
        """One learning iteration: a rollout of ``config.horizon`` steps, then :meth:`learn`.

        Examples
        --------
        >>> from toolbox.vgl import make_agent, tasks
        >>> task = tasks.make("lq")
        >>> agent = make_agent("dhp", task, runs=2, seed=0)
        >>> agent.iteration(task.reset(2, 1, torch.Generator()), torch.ones(2)).gradient.shape
        torch.Size([2, 2])
        """
        traj = self.rollout(x0, self.config.horizon)
        return IterationLog(traj, self.learn(traj, rate))

    # --- rollouts -----------------------------------------------------------------------------
    def rollout(self, x0: torch.Tensor, steps: int) -> Trajectory:
        """Run the current controller on the plant for ``steps`` steps from ``x0`` (no learning).

        Examples
        --------
        >>> from toolbox.vgl import make_agent, tasks
        >>> task = tasks.make("lq")
        >>> agent = make_agent("dhp", task, runs=2, seed=0)
        >>> agent.rollout(task.reset(2, 3, torch.Generator()), 5).u.shape
        torch.Size([2, 3, 5, 2])
        """
        states = self.initial_states(x0.shape[1])
        xs, us = [x0], []
        kept: dict[str, list] = {k: [v] for k, v in states.items() if v is not None}
        with torch.no_grad():
            for _ in range(steps):
                u, states = self.act(xs[-1], states)
                us.append(u)
                xs.append(self.task.advance(xs[-1], u))
                for k, seq in kept.items():
                    seq.append(states[k])
        stacked = {k: (torch.stack(kept[k], 2) if k in kept else None) for k in states}
        return Trajectory(torch.stack(xs, 2), torch.stack(us, 2), stacked)

    def flat(self, name: str, traj: Trajectory, upto: int) -> tuple[torch.Tensor, Any]:
        """Inputs ``x_0 .. x_{upto-1}`` and network ``name``'s states, as ``(R, B*upto, .)``.

        Examples
        --------
        >>> from toolbox.vgl import make_agent, tasks
        >>> task = tasks.make("lq")
        >>> agent = make_agent("dhp", task, runs=2, seed=0)
        >>> traj = agent.rollout(task.reset(2, 3, torch.Generator()), 4)
        >>> agent.flat("critic", traj, 5)[0].shape
        torch.Size([2, 15, 2])
        """
        x = traj.x[:, :, :upto].reshape(self.runs, -1, self.task.n)
        s = traj.states.get(name)
        if s is not None:
            s = s[:, :, :upto].reshape(self.runs, -1, s.shape[-1])
        return x, s

    # --- faults -------------------------------------------------------------------------------
    def healthy(self) -> torch.Tensor:
        """Per run: every weight finite and below :data:`EXPLODED` in magnitude.

        Examples
        --------
        >>> from toolbox.vgl import make_agent, tasks
        >>> make_agent("dhp", tasks.make("lq"), runs=2, seed=0).healthy().tolist()
        [True, True]
        """
        ok = torch.ones(self.runs, dtype=torch.bool)
        for weights in self.params.values():
            for w in weights.values():
                ok &= (w.detach().reshape(self.runs, -1).abs() < EXPLODED).all(dim=1)
        return ok

    def retire(self, mask: torch.Tensor, iteration: int) -> None:
        """Mark the runs in ``mask`` diverged at ``iteration``: they get their initial weights back
        and learn no more (so they stop producing non-finite numbers).

        Examples
        --------
        >>> from toolbox.vgl import make_agent, tasks
        >>> agent = make_agent("dhp", tasks.make("lq"), runs=2, seed=0)
        >>> agent.retire(torch.tensor([True, False]), 3)
        >>> agent.active.tolist(), agent.diverged_at.tolist()
        ([False, True], [3, -1])
        """
        mask = mask & self.active
        with torch.no_grad():
            for name, weights in self.params.items():
                for key, w in weights.items():
                    w[mask] = self.initial[name][key][mask]
        self.diverged_at[mask] = iteration
        self.active &= ~mask

    # --- weights ------------------------------------------------------------------------------
    def state_dict(self) -> dict[str, dict[str, torch.Tensor]]:
        """All weights, by network and tensor name (detached copies).

        Examples
        --------
        >>> from toolbox.vgl import make_agent, tasks
        >>> sorted(make_agent("vgl", tasks.make("lq"), runs=1, seed=0).state_dict())
        ['actor', 'critic']
        """
        return {n: {k: w.detach().clone() for k, w in p.items()} for n, p in self.params.items()}

    def load_state_dict(self, state: dict[str, dict[str, torch.Tensor]]) -> None:
        """Replace the weights by ``state`` (same networks and shapes).

        Examples
        --------
        >>> from toolbox.vgl import make_agent, tasks
        >>> a = make_agent("vgl", tasks.make("lq"), runs=1, seed=0, net="linear")
        >>> w = {"W": torch.ones(1, 2, 2)}
        >>> a.load_state_dict({"critic": w, "actor": w})
        >>> a.params["critic"]["W"].sum().item()
        4.0
        """
        for name, weights in self.params.items():
            for key, w in weights.items():
                new = state[name][key]
                if new.shape != w.shape:
                    raise ValueError(f"weights {name}.{key} have shape {tuple(new.shape)}; "
                                     f"expected {tuple(w.shape)}")
                weights[key] = new.detach().to(DTYPE).clone().requires_grad_(True)


class ActorCritic(Agent):
    """Base of the agents with an actor network ``"actor"`` beside their critics.

    The control is the actor's, ``u = squash(actor(x / input_scale))``; every recurrent critic
    is stepped along with it so its state follows the trajectory.
    """

    def actor_output(self, x: torch.Tensor, state: torch.Tensor | None) -> tuple[torch.Tensor, Any]:
        """``u = squash(actor(x / input_scale))`` and the actor's next state.

        Examples
        --------
        >>> from toolbox.vgl import make_agent, tasks
        >>> agent = make_agent("vgl", tasks.make("diffdrive"), runs=2)
        >>> agent.actor_output(torch.zeros(2, 1, 2, dtype=DTYPE), None)[0].shape
        torch.Size([2, 1, 2])
        """
        y, nxt = self.nets["actor"].forward(self.params["actor"], x / self.input_scale, state)
        return self.squash(y), nxt

    def act(self, x: torch.Tensor, states: States) -> tuple[torch.Tensor, States]:
        """The actor's control; advances the actor's and every recurrent critic's state.

        Examples
        --------
        >>> from toolbox.vgl import make_agent, tasks
        >>> agent = make_agent("nsvgl", tasks.make("diffdrive"), runs=2)
        >>> agent.act(torch.zeros(2, 1, 2, dtype=DTYPE), agent.initial_states(1))[0].shape
        torch.Size([2, 1, 2])
        """
        u, actor_state = self.actor_output(x, states["actor"])
        new = dict(states, actor=actor_state)
        for name, net in self.nets.items():
            if name != "actor" and net.recurrent:
                new[name] = self.critic_output(name, x, states[name])[1]
        return u, new


@dataclass
class TrainResult:
    """Per-run learning curves and what was recorded along the way.

    Attributes
    ----------
    mse : ``(R, iterations)`` mean squared tracking error of each iteration's trajectory (mean
        over steps 1..T and the state components); ``NaN`` from a run's divergence on.
    gradient : ``(iterations, R, n)`` mean critic output (value gradient) along each trajectory.
    diverged_at : ``(R,)`` iteration at which a run diverged, ``-1`` if it did not.
    first, last : the first and the last iteration's trajectories (numpy ``x``, ``u``).
    wall_s : seconds of training.
    """

    mse: np.ndarray
    gradient: np.ndarray
    diverged_at: np.ndarray
    first: dict[str, np.ndarray]
    last: dict[str, np.ndarray]
    wall_s: float

    def summary(self) -> dict[str, Any]:
        """``mse_all_iter`` (mean over iterations, then over healthy runs), ``mse_final_iter``,
        per-run values, ``runs``, ``diverged``, ``wall_s``.

        Examples
        --------
        >>> r = TrainResult(np.array([[1.0, 3.0], [np.nan, np.nan]]), np.zeros((2, 2, 1)),
        ...                 np.array([-1, 0]), {}, {}, 0.5)
        >>> s = r.summary()
        >>> s["mse_all_iter"], s["mse_final_iter"], s["diverged"]
        (2.0, 3.0, 1)
        """
        ok = self.diverged_at < 0
        per_all = np.where(ok, np.nanmean(np.where(ok[:, None], self.mse, 0.0), axis=1), np.nan)
        per_final = np.where(ok, self.mse[:, -1], np.nan)
        mean_all = float(np.mean(per_all[ok])) if ok.any() else None
        mean_final = float(np.mean(per_final[ok])) if ok.any() else None
        return {"mse_all_iter": mean_all, "mse_final_iter": mean_final,
                "mse_all_iter_per_run": [None if not math.isfinite(v) else float(v)
                                         for v in per_all],
                "mse_final_iter_per_run": [None if not math.isfinite(v) else float(v)
                                           for v in per_final],
                "runs": int(self.mse.shape[0]), "iterations": int(self.mse.shape[1]),
                "diverged": int((~ok).sum()),
                "diverged_at": [int(v) for v in self.diverged_at],
                "wall_s": round(float(self.wall_s), 3)}


def trajectory_mse(task: Any, traj: Trajectory) -> torch.Tensor:
    """Per run: mean over steps ``1..T``, batch and components of the squared tracking error.

    Examples
    --------
    >>> from toolbox.vgl import tasks
    >>> x = torch.ones(2, 1, 4, 2, dtype=DTYPE)
    >>> trajectory_mse(tasks.make("lq"), Trajectory(x, x[:, :, 1:], {})).tolist()
    [1.0, 1.0]
    """
    err = task.error(traj.x[:, :, 1:])
    return (err * err).reshape(err.shape[0], -1).mean(1)


def _numpy(traj: Trajectory) -> dict[str, np.ndarray]:
    return {"x": traj.x.detach().numpy().copy(), "u": traj.u.detach().numpy().copy()}


def train(agent: Agent, iterations: int, *, seed: int = 0, show: bool | None = None) -> TrainResult:
    """Train all runs of ``agent`` together for ``iterations`` iterations (one trajectory of
    ``config.horizon`` steps each), detecting divergence per run.

    A run whose weights become non-finite or exceed :data:`EXPLODED`, or whose trajectory's mean
    squared error is non-finite or exceeds :data:`MSE_EXPLODED`, is retired (see
    :meth:`Agent.retire`): counted, reported in ``diverged_at``, its later curve ``NaN``; the
    other runs go on unaffected.

    Examples
    --------
    >>> from toolbox.vgl import make_agent, tasks
    >>> agent = make_agent("dhp", tasks.make("lq"), runs=3, seed=0)
    >>> res = train(agent, 4, seed=0)
    >>> res.mse.shape, res.summary()["diverged"]
    ((3, 4), 0)
    """
    check_positive("iterations", iterations, integer=True)
    config, task = agent.config, agent.task
    gen = torch.Generator().manual_seed(int(seed) + 7919)
    mse = np.full((agent.runs, iterations), np.nan)
    grads = np.full((iterations, agent.runs, task.n), np.nan)
    first = last = None
    start = time.perf_counter()
    base = agent.iterations_done
    for it in progress(range(iterations), desc=f"{type(agent).__name__}", total=iterations,
                       unit="iteration", enabled=show):
        x0 = task.reset(agent.runs, config.batch, gen)
        rate = agent.active.to(DTYPE)
        log = agent.iteration(x0, rate)
        err = trajectory_mse(task, log.trajectory)
        bad = agent.active & ~(agent.healthy() & torch.isfinite(err) & (err < MSE_EXPLODED))
        if bad.any():
            agent.retire(bad, base + it)
        ok = agent.active.numpy()
        mse[:, it] = np.where(ok, err.numpy(), np.nan)
        grads[it] = np.where(ok[:, None], log.gradient.detach().numpy(), np.nan)
        if it == 0:
            first = _numpy(log.trajectory)
        last = log.trajectory
    agent.iterations_done = base + iterations
    return TrainResult(mse, grads, agent.diverged_at.numpy().copy(), first, _numpy(last),
                       time.perf_counter() - start)


def evaluate(agent: Agent, steps: int, *, seed: int = 0) -> dict[str, Any]:
    """Replay the agent's controller for ``steps`` steps without learning; per-run MSE.

    Examples
    --------
    >>> from toolbox.vgl import make_agent, tasks
    >>> out = evaluate(make_agent("dhp", tasks.make("lq"), runs=2, seed=0), 10)
    >>> out["runs"], len(out["mse_per_run"])
    (2, 2)
    """
    check_positive("steps", steps, integer=True)
    gen = torch.Generator().manual_seed(int(seed) + 7919)
    traj = agent.rollout(agent.task.reset(agent.runs, agent.config.batch, gen), steps)
    err = trajectory_mse(agent.task, traj)
    per_run = [float(v) if math.isfinite(float(v)) else None for v in err]
    finite = [v for v in per_run if v is not None]
    return {"runs": agent.runs, "steps": steps, "mse_per_run": per_run,
            "mse": float(np.mean(finite)) if finite else None}
