"""What every ADP agent shares: argument checks, schedules, the learners' template, faults.

An agent holds ``R`` independent runs: every weight tensor has a leading run dimension, every
per-run quantity (learning rate, step counter, mask) is a tensor of shape ``(R,)``.

:class:`OnlineLearner` is the template of the HDP family: a learner builds its networks
(:meth:`~OnlineLearner.build`) and writes its internal training loops as *cycle functions*
``cycle(ns, w, data) -> (w_next, need)`` against :mod:`toolbox.xp`; :meth:`~OnlineLearner.loop`
runs a cycle function for up to ``cycles`` cycles, per run while ``need`` holds, either eagerly on
batched torch tensors (``engine="torch"``, autograd) or compiled (``engine="casadi"``, the
default: :mod:`toolbox.adp.engine_casadi`). Both run the same source.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import torch

from toolbox.adp.engine_casadi import ENGINES, Cycle, check_engine, compiled_loop
from toolbox.base import DTYPE
from toolbox.nets import BatchedMLP, Params, Quadratic
from toolbox.xp import TORCH, Namespace

#: a weight larger than this in magnitude counts as divergence
EXPLODED = 1e6


def check_fraction(name: str, value: Any, *, low_open: bool = False) -> None:
    """Refuse ``value`` unless it is a number in ``[0, 1]`` (``(0, 1]`` with ``low_open``).

    Examples
    --------
    >>> check_fraction("lam", 0.95)
    >>> check_fraction("gamma", 0.0, low_open=True)
    Traceback (most recent call last):
    ...
    ValueError: gamma=0.0 is not allowed; allowed: a number in (0, 1]
    """
    interval = "(0, 1]" if low_open else "[0, 1]"
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
    if not ok or value > 1 or value < 0 or (low_open and value == 0):
        raise ValueError(f"{name}={value!r} is not allowed; allowed: a number in {interval}")


def check_positive(name: str, value: Any, *, integer: bool = False, zero: bool = False) -> None:
    """Refuse ``value`` unless it is a finite positive number (an integer with ``integer``).

    Examples
    --------
    >>> check_positive("lr_critic", -0.1)
    Traceback (most recent call last):
    ...
    ValueError: lr_critic=-0.1 is not allowed; allowed: a finite number > 0
    """
    kind = "an integer" if integer else "a finite number"
    bound = ">= 0" if zero else "> 0"
    ok = isinstance(value, int) if integer else isinstance(value, (int, float))
    ok = ok and not isinstance(value, bool) and math.isfinite(value)
    if not ok or value < 0 or (value == 0 and not zero):
        raise ValueError(f"{name}={value!r} is not allowed; allowed: {kind} {bound}")


@dataclass(frozen=True)
class OnlineTraining:
    """Si & Wang's on-line training settings, shared by ADHDP, NSHDP(lambda) and GrHDP.

    Attributes
    ----------
    u_c : the desired ultimate objective ``U_c`` (0: no failure).
    hidden : hidden tanh units of critic and actor.
    shortcut : Werbos' input-to-output connections in both networks.
    init : initial weights uniform in ``[-init, init]``.
    slope : the tanh units compute ``tanh(slope a)`` (0.5: Si & Wang's bipolar sigmoid).
    bias : constant inputs to the hidden and output layers (Si & Wang's networks have none).
    lr_critic, lr_critic_final, lr_actor, lr_actor_final : learning-rate schedule ends.
    lr_decay, lr_decay_every : the schedule's decrement and its period in steps.
    critic_cycles, actor_cycles : maximum internal training cycles per time step.
    critic_tol, actor_tol : a cycle loop stops once ``e^2 / 2`` is below this.
    approximator : ``"mlp"`` (tanh networks) or ``"lq"`` (quadratic critic, linear actor: the
        linear-quadratic check).
    engine : ``"casadi"`` (the default: the internal cycles compiled, each run cycling only while
        it needs to, :mod:`toolbox.adp.engine_casadi`) or ``"torch"`` (the same source run
        eagerly with autograd: for reading and debugging; the weights agree to rounding).

    Examples
    --------
    >>> OnlineTraining().critic_cycles
    50
    """

    u_c: float = 0.0
    hidden: int = 6
    shortcut: bool = False
    init: float = 0.5
    slope: float = 0.5
    bias: bool = False
    lr_critic: float = 0.3
    lr_critic_final: float = 0.005
    lr_actor: float = 0.3
    lr_actor_final: float = 0.005
    lr_decay: float = 0.05
    lr_decay_every: int = 5
    critic_cycles: int = 50
    actor_cycles: int = 100
    critic_tol: float = 0.05
    actor_tol: float = 0.005
    approximator: str = "mlp"
    engine: str = ENGINES[0]


def check_config(config: Any) -> None:
    """Check the fields every config shares by name: ``gamma``/``alpha``, ``lam``, ``lr_*``, ints.

    Examples
    --------
    >>> from toolbox.adp.adhdp import ADHDPConfig
    >>> check_config(ADHDPConfig(alpha=1.5))
    Traceback (most recent call last):
    ...
    ValueError: alpha=1.5 is not allowed; allowed: a number in (0, 1]
    """
    for f in dataclasses.fields(config):
        value = getattr(config, f.name)
        if f.name in ("gamma", "alpha"):
            check_fraction(f.name, value, low_open=True)
        elif f.name == "lam":
            check_fraction(f.name, value)
        elif f.name.startswith("lr_") and f.name not in ("lr_decay_every",):
            check_positive(f.name, value, zero=f.name == "lr_decay")
        elif f.name in ("hidden",) or f.name.endswith(("_cycles", "_epochs")):
            check_positive(f.name, value, integer=True, zero=True)
        elif f.name in ("lr_decay_every", "n_steps", "window"):
            check_positive(f.name, value, integer=True)
        elif f.name.endswith("_tol") or f.name in ("init", "slope"):
            check_positive(f.name, value, zero=True)
    approximator = getattr(config, "approximator", "mlp")
    if approximator not in ("mlp", "lq"):
        raise ValueError(f"approximator={approximator!r} is not known; allowed: mlp, lq")
    check_engine(getattr(config, "engine", ENGINES[0]))


def schedule(start: float, final: float, decay: float, every: int,
             steps: torch.Tensor) -> torch.Tensor:
    """Si & Wang's learning rate: ``start`` lowered by ``decay`` every ``every`` steps to ``final``.

    Examples
    --------
    >>> schedule(0.3, 0.005, 0.05, 5, torch.tensor([0, 5, 100])).tolist()
    [0.3, 0.25, 0.005]
    """
    rate = start - decay * torch.div(steps, every, rounding_mode="floor").to(DTYPE)
    return torch.clamp(rate, min=min(final, start))


def make_critic(approximator: str, runs: int, n_in: int, hidden: int, shortcut: bool,
                init: float, generator: torch.Generator, slope: float = 1.0,
                bias: bool = True) -> BatchedMLP | Quadratic:
    """A critic: a tanh MLP (units ``tanh(slope a)``) with linear output, or a quadratic form.

    Examples
    --------
    >>> make_critic("lq", 2, 3, 6, False, 0.5, torch.Generator()).n_in
    3
    """
    if approximator == "lq":
        return Quadratic(runs, n_in, generator=generator, dtype=DTYPE)
    return BatchedMLP(runs, n_in, hidden, 1, shortcut=shortcut, bias=bias, init=init, slope=slope,
                      generator=generator, dtype=DTYPE)


def make_actor(approximator: str, runs: int, n_in: int, n_out: int, hidden: int, shortcut: bool,
               init: float, generator: torch.Generator, slope: float = 1.0,
               bias: bool = True) -> BatchedMLP:
    """An actor: a tanh MLP with tanh output in ``[-1, 1]`` (units ``tanh(slope a)``), or
    (``"lq"``) a linear map ``u = W x``.

    Examples
    --------
    >>> make_actor("lq", 2, 3, 1, 6, False, 0.5, torch.Generator()).n_hidden
    0
    """
    if approximator == "lq":
        return BatchedMLP(runs, n_in, 0, n_out, shortcut=True, bias=False, init=0.0,
                          generator=generator, dtype=DTYPE)
    return BatchedMLP(runs, n_in, hidden, n_out, shortcut=shortcut, bias=bias, out="tanh",
                      init=init, slope=slope, generator=generator, dtype=DTYPE)


class Agent:
    """Base of the batched agents: named weight sets, fault detection, save/load of weights.

    Subclasses set ``self.nets`` (name -> approximator) and ``self.params`` (name -> weights) and
    implement ``act(obs)`` and ``learn(obs, u, r, obs_next, terminal, reset, active)``.
    """

    nets: dict[str, BatchedMLP | Quadratic]
    params: dict[str, Params]
    actor_name = "actor"

    def act(self, obs: torch.Tensor) -> torch.Tensor:
        """The actor's action ``(R, m)`` for observations ``(R, n)``.

        Examples
        --------
        >>> from toolbox.adp.adhdp import ADHDP, ADHDPConfig
        >>> ADHDP(ADHDPConfig(), 4, 1, runs=3, seed=0).act(torch.zeros(3, 4, dtype=DTYPE)).shape
        torch.Size([3, 1])
        """
        y, _ = self.nets[self.actor_name].forward(self.params[self.actor_name], obs[:, None])
        return y[:, 0]

    def value(self, obs: torch.Tensor, u: torch.Tensor) -> torch.Tensor:
        """The critic's value ``(R,)`` of taking ``u`` at ``obs`` (action-dependent critics).

        Examples
        --------
        >>> from toolbox.adp.adhdp import ADHDP, ADHDPConfig
        >>> a = ADHDP(ADHDPConfig(), 4, 1, runs=3, seed=0)
        >>> a.value(torch.zeros(3, 4, dtype=DTYPE), torch.zeros(3, 1, dtype=DTYPE)).shape
        torch.Size([3])
        """
        y, _ = self.nets["critic"].forward(self.params["critic"], torch.cat([obs, u], -1)[:, None])
        return y[:, 0, 0]

    def healthy(self) -> torch.Tensor:
        """Per run: every weight finite and below :data:`EXPLODED` in magnitude.

        Examples
        --------
        >>> from toolbox.adp.adhdp import ADHDP, ADHDPConfig
        >>> ADHDP(ADHDPConfig(), 4, 1, runs=2, seed=0).healthy().tolist()
        [True, True]
        """
        ok = None
        for weights in self.params.values():
            for w in weights.values():
                flat = w.reshape(w.shape[0], -1)
                good = (flat.abs() < EXPLODED).all(dim=1)  # False for NaN too
                ok = good if ok is None else ok & good
        return ok

    def freeze(self, mask: torch.Tensor) -> None:
        """Zero the weights of the runs in ``mask`` (a diverged run stops producing NaN).

        Examples
        --------
        >>> from toolbox.adp.adhdp import ADHDP, ADHDPConfig
        >>> a = ADHDP(ADHDPConfig(), 4, 1, runs=2, seed=0)
        >>> a.freeze(torch.tensor([True, False]))
        >>> float(a.params["actor"]["W1"][0].abs().sum())
        0.0
        """
        for weights in self.params.values():
            for w in weights.values():
                w[mask] = 0.0

    def state_dict(self) -> dict[str, dict[str, torch.Tensor]]:
        """All weights, by network and tensor name (copies).

        Examples
        --------
        >>> from toolbox.adp.adhdp import ADHDP, ADHDPConfig
        >>> sorted(ADHDP(ADHDPConfig(), 4, 1, runs=1, seed=0).state_dict())
        ['actor', 'critic']
        """
        return {n: {k: w.clone() for k, w in p.items()} for n, p in self.params.items()}

    def load_state_dict(self, state: dict[str, dict[str, torch.Tensor]]) -> None:
        """Replace the weights by ``state`` (shapes must match).

        Examples
        --------
        >>> from toolbox.adp.adhdp import ADHDP, ADHDPConfig
        >>> a = ADHDP(ADHDPConfig(), 4, 1, runs=1, seed=0)
        >>> b = ADHDP(ADHDPConfig(), 4, 1, runs=1, seed=1)
        >>> b.load_state_dict(a.state_dict())
        >>> bool(torch.equal(a.params["critic"]["W1"], b.params["critic"]["W1"]))
        True
        """
        for name, weights in self.params.items():
            for key, w in weights.items():
                new = state[name][key]
                if new.shape != w.shape:
                    raise ValueError(f"weights {name}.{key} have shape {tuple(new.shape)}; "
                                     f"expected {tuple(w.shape)}")
                weights[key] = new.to(DTYPE).clone()


def eager_loop(cycle: Cycle, w: torch.Tensor, data: Sequence[torch.Tensor],
               candidates: torch.Tensor, cycles: int) -> torch.Tensor:
    """Up to ``cycles`` cycles on batched torch tensors, each run while it still needs them.

    The reading of :class:`~toolbox.adp.engine_casadi.CompiledLoop`: a run stops at its first
    cycle whose ``need`` is 0 (its later cycles would not move it); gradients by autograd.

    Examples
    --------
    >>> def halve(ns, w, data):
    ...     need = ns.step(0.5 * w * w - 0.01)
    ...     return w - 0.5 * need * w, need
    >>> w = torch.tensor([[[1.0]], [[0.05]]], dtype=DTYPE)
    >>> eager_loop(halve, w, [], torch.tensor([True, True]), 50)[:, 0, 0].tolist()
    [0.125, 0.05]
    """
    go = candidates.clone()
    for _ in range(cycles):
        if not bool(go.any()):
            break
        with torch.enable_grad():
            w_next, need = cycle(TORCH, w.detach().requires_grad_(True), data)
        go = go & (need.detach().reshape(-1) > 0)
        w = torch.where(go[:, None, None], w_next.detach(), w)
    return w


def td_cycle(ns: Namespace, critic: Any, w: Any, data: Sequence[Any], discount: float,
             tol: float) -> tuple[Any, Any]:
    """One of Si & Wang's critic cycles on ``e = discount live J(x_next) - [J(x_prev) - r]``.

    ``data``: the critic inputs ``x_prev``, ``x_next`` ``(1, n)``, the reinforcement ``r``, ``live``
    (0 where ``x_next`` is a failure: no bootstrap) and the learning rate, each ``(1, 1)``. The
    step is the semi-gradient one, ``w - lr need (-e) dJ(x_prev)/dw``, ``need = e^2 / 2 > tol``
    (the target is re-evaluated every cycle).

    Examples
    --------
    >>> q = Quadratic(1, 1)
    >>> one = torch.ones(1, 1, 1, dtype=DTYPE)
    >>> w = eager_loop(lambda ns, w, d: td_cycle(ns, q, w, d, 0.95, 0.0), 0 * one,
    ...                [one, one, -one, 0 * one, 0.2 * one], torch.tensor([True]), 200)
    >>> round(float(w), 6)  # J(x) -> r at a failure
    -1.0
    """
    x_prev, x_next, reward, live, lr = data
    j_prev = critic.apply(ns, w, x_prev)
    e = discount * live * critic.apply(ns, w, x_next) - (j_prev - reward)
    need = ns.step(0.5 * e * e - tol)
    return w - lr * need * (-e) * ns.gradient(j_prev, w), need


def descend(ns: Namespace, w: Any, lr: Any, errors: Sequence[tuple[float, Any]],
            tol: float) -> tuple[Any, Any]:
    """One actor cycle: a step on ``sum_i weight_i e_i^2 / 2`` while ``max_i e_i^2 / 2 > tol``.

    ``errors``: ``(weight_i, e_i)``, each ``e_i`` ``(1, 1)`` and a function of ``w`` (ADHDP: one
    error ``J(x, A(x)) - U_c``; NSHDP: both critics' errors, weighted ``1 - lambda`` and
    ``lambda``).

    Examples
    --------
    >>> w = torch.full((1, 1, 1), 2.0, dtype=DTYPE, requires_grad=True)
    >>> w_next, need = descend(TORCH, w, 0.5, [(1.0, w - 1.0)], 0.0)
    >>> float(w_next.detach()), float(need)
    (1.5, 1.0)
    """
    loss, worst = 0.0, None
    for weight, e in errors:
        loss = loss + weight * 0.5 * e * e
        worst = 0.5 * e * e if worst is None else ns.fmax(worst, 0.5 * e * e)
    need = ns.step(worst - tol)
    return w - lr * need * ns.gradient(loss, w), need


def action_critic_and_actor(config: Any, runs: int, obs_dim: int, act_dim: int,
                            generator: torch.Generator) -> dict[str, Any]:
    """Si & Wang's two networks, drawn in this order: the critic ``J(x, u)``, then the actor.

    Examples
    --------
    >>> from toolbox.adp.adhdp import ADHDPConfig
    >>> nets = action_critic_and_actor(ADHDPConfig(), 2, 4, 1, torch.Generator())
    >>> nets["critic"].n_in, nets["actor"].n_out
    (5, 1)
    """
    c = config
    return {"critic": make_critic(c.approximator, runs, obs_dim + act_dim, c.hidden, c.shortcut,
                                  c.init, generator, c.slope, c.bias),
            "actor": make_actor(c.approximator, runs, obs_dim, act_dim, c.hidden, c.shortcut,
                                c.init, generator, c.slope, c.bias)}

class OnlineLearner(Agent):
    """The template of the on-line HDP learners: networks, rates, and loops of cycle functions.

    A learner overrides :meth:`build` (its networks), optionally :meth:`setup` (buffers), and
    writes ``learn`` from :meth:`loop` calls and batched torch code between them. The config's
    ``engine`` field picks how the loops run (see :class:`OnlineTraining`).

    Parameters
    ----------
    config : hyper-parameters (a dataclass).
    obs_dim, act_dim : observation and action sizes.
    runs : number of runs ``R``.
    seed : seed of the initial weights.
    """

    def __init__(self, config: Any, obs_dim: int, act_dim: int, runs: int, seed: int):
        check_config(config)
        self.config, self.obs_dim, self.act_dim, self.runs = config, obs_dim, act_dim, runs
        self.nets = self.build(torch.Generator().manual_seed(seed))
        self.params = {name: net.init_params() for name, net in self.nets.items()}
        self.steps = torch.zeros(runs, dtype=torch.long)
        self.setup()

    def build(self, generator: torch.Generator) -> dict[str, Any]:
        """The networks by name (hook)."""
        raise NotImplementedError

    def setup(self) -> None:
        """Extra per-run state, e.g. a window of transitions (hook; default: none)."""

    def cache_key(self) -> Any:
        """What, besides the class and the config, the cycle functions' equations depend on."""
        return (self.obs_dim, self.act_dim)

    def row(self, name: str) -> torch.Tensor:
        """The weights of network ``name`` as rows ``(R, 1, N)`` (data for another loop)."""
        return self.nets[name].flat(self.params[name])

    def rate(self, start: float, final: float) -> torch.Tensor:
        """Si & Wang's schedule at each run's step count, ``(R, 1, 1)``."""
        c = self.config
        return schedule(start, final, c.lr_decay, c.lr_decay_every, self.steps).view(-1, 1, 1)

    def loop(self, name: str, net: str, cycle: Cycle, data: Sequence[torch.Tensor],
             candidates: torch.Tensor, cycles: int) -> None:
        """Train network ``net`` by up to ``cycles`` cycles of ``cycle`` (in place).

        Parameters
        ----------
        name : the loop's name (it keys the compiled function).
        net : the network whose weights the cycles move.
        cycle : ``(ns, w, data) -> (w_next, need)``, ``w`` the weight row ``(1, N)``.
        data : the loop's fixed inputs, each ``(R, rows, cols)``.
        candidates : ``(R,)`` the runs that may cycle.
        cycles : the most cycles.
        """
        w = self.row(net)
        if self.config.engine == "torch":
            w = eager_loop(cycle, w, data, candidates, cycles)
        else:
            key = (type(self).__name__, name, repr(self.config), self.cache_key())
            shapes = [tuple(d.shape[1:]) for d in data]
            w = compiled_loop(key, cycle, w.shape[-1], shapes, cycles).run(w, data, candidates)
        self.params[net] = self.nets[net].unflat(w)
