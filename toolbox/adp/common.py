"""What every ADP agent shares: argument checks, learning-rate schedules, weight updates, faults.

An agent holds ``R`` independent runs: every weight tensor has a leading run dimension, every
per-run quantity (learning rate, step counter, mask) is a tensor of shape ``(R,)``.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import torch

from toolbox.base import DTYPE
from toolbox.nets import BatchedMLP, Params, Quadratic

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
    engine : ``"torch"``, or ``"casadi"``: the internal cycles compiled with CasADi and run only
        for the runs that still need them (:mod:`toolbox.adp.engine_casadi`; same updates, the
        weights agree to rounding).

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
    engine: str = "torch"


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


def step_(params: Params, grads: Params, scale: torch.Tensor) -> None:
    """In place ``w -= scale[run] * grad`` for every weight; ``scale`` is ``(R,)`` (0 = frozen run).

    Examples
    --------
    >>> p = {"W": torch.ones(2, 1, dtype=DTYPE)}
    >>> step_(p, {"W": torch.ones(2, 1, dtype=DTYPE)}, torch.tensor([0.5, 0.0], dtype=DTYPE))
    >>> p["W"].squeeze(1).tolist()
    [0.5, 1.0]
    """
    for name, grad in grads.items():
        w = params[name]
        w.sub_(scale.view(-1, *([1] * (w.dim() - 1))) * grad)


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


def column(mask: torch.Tensor) -> torch.Tensor:
    """A ``(R,)`` mask as a float ``(R, 1, 1)`` multiplier.

    Examples
    --------
    >>> column(torch.tensor([True, False])).shape
    torch.Size([2, 1, 1])
    """
    return mask.to(DTYPE).view(-1, 1, 1)


def td_cycles(critic: BatchedMLP | Quadratic, params: Params, x_prev: torch.Tensor,
              x_next: torch.Tensor, reward: torch.Tensor, live: torch.Tensor, alpha: float,
              cycles: int, tol: float, lr: torch.Tensor, active: torch.Tensor) -> torch.Tensor:
    """Si & Wang's internal critic cycles on ``e = alpha J(x_next) live - [J(x_prev) - reward]``.

    Up to ``cycles`` semi-gradient steps on ``J(x_prev)`` (the target is re-evaluated each
    cycle), each only for the runs whose ``e^2 / 2`` is above ``tol``. Inputs are critic inputs
    ``(R, n)``; ``live`` is 0 where ``x_next`` is a failure (no bootstrap).

    Returns
    -------
    The TD error ``e`` ``(R,)`` before the first cycle.

    Examples
    --------
    >>> from toolbox.nets import Quadratic
    >>> q = Quadratic(1, 1)
    >>> p = q.init_params()
    >>> x = torch.ones(1, 1, dtype=DTYPE)
    >>> e = td_cycles(q, p, x, x, torch.tensor([-1.0], dtype=DTYPE), torch.zeros(1, dtype=DTYPE),
    ...               0.95, 200, 0.0, torch.tensor([0.2], dtype=DTYPE), torch.tensor([True]))
    >>> round(float(q.forward(p, x[:, None])[0]), 6)  # J(x) -> r at a failure
    -1.0
    """
    pair = torch.stack([x_prev, x_next], dim=1)
    first = None
    for _ in range(cycles):
        j, cache = critic.forward(params, pair)
        e = alpha * live * j[:, 1, 0] - (j[:, 0, 0] - reward)
        first = e if first is None else first
        need = active & (0.5 * e * e > tol)
        if not bool(need.any()):
            break
        grad_y = torch.zeros_like(j)
        grad_y[:, 0, 0] = -e
        grads, _ = critic.backward(params, cache, grad_y)
        step_(params, grads, lr * need)
    return first if first is not None else torch.zeros_like(reward)
