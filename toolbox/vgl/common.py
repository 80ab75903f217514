"""What every value-gradient learner shares: the one-source helpers, the agent template, the loop.

Every learner is written once, against the array namespace ``ns`` of :mod:`toolbox.xp`, as a
*program*: a few folds of per-step functions over a trajectory (:meth:`Agent.program`). A runner
executes it:

* :class:`EagerRunner`: torch, eagerly, on tensors with a leading run axis ``(R, B, n)``;
  gradients by :mod:`torch.autograd`; the plant is the task itself (:class:`EagerPlant`: any task,
  the MuJoCo twin included);
* :class:`toolbox.vgl.engine_casadi.CasadiRunner`: the same program traced once for one run on
  CasADi symbols (the folds become ``mapaccum``, the plant the task's own equations,
  differentiated algorithmically), compiled and mapped over the runs: the fast path, the default
  wherever the plant can be traced (:func:`toolbox.vgl.engine_casadi.unsupported`).

Shape convention (:mod:`toolbox.xp`): every quantity is a ``(B, k)`` matrix (``B`` samples); a
network's weights are one flat row ``(1, P)`` per run; a Jacobian ``d y / d x`` is the list of its
rows, each ``(B, n)`` (row ``i`` = output ``i``), so a gradient travels backwards through it as
:func:`rmatvec`. The agent keeps its weights as named tensors ``(R, ...)`` (:attr:`Agent.params`)
for saving and plotting, flattened for a program and written back after it.

Recurrent networks carry their state along the trajectory; their weights are learned through
the current step only (the state is an input: truncated, not back-propagated through time).
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
import torch

from toolbox.adp.common import check_fraction, check_positive
from toolbox.base import DTYPE
from toolbox.nets import KINDS, make_net
from toolbox.progress import progress
from toolbox.vgl import engine_casadi
from toolbox.xp import TORCH, Namespace

#: a weight larger than this in magnitude counts as divergence
EXPLODED = 1e6
#: an iteration whose mean squared error exceeds this counts as divergence
MSE_EXPLODED = 1e8
#: the approximators an agent accepts (``linear``: the LQ check's ``y = W x``)
NETS = tuple(KINDS) + ("linear",)
#: how an agent can be trained: the compiled CasADi program or eager torch (the same program)
ENGINES = ("casadi", "torch")
#: from this many iterations :func:`train` flattens the compiled program (its build pays off)
EXPAND_FROM = 1000

Params = dict[str, torch.Tensor]
States = dict[str, Any]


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

    def apply(self, ns: Namespace, w: Any, x: Any, state: Any = None) -> tuple[Any, None]:
        """``x W`` for the flat weight row ``w`` ``(1, n_in n_out)`` and inputs ``x`` ``(B, n_in)``.

        Examples
        --------
        >>> import casadi as ca
        >>> from toolbox.xp import CASADI
        >>> Linear(1, 2, 1).apply(CASADI, ca.DM([[1.0, 2.0]]), ca.DM([[3.0, 4.0]]))[0]
        DM(11)
        """
        return ns.matmul(x, ns.reshape(w, self.n_in, self.n_out)), None

    def forward(self, params: Params, x: torch.Tensor,
                state: torch.Tensor | None = None) -> tuple[torch.Tensor, None]:
        """``x W`` for ``x`` ``(R, B, n_in)``: :meth:`apply` on torch.

        Examples
        --------
        >>> Linear(1, 1, 1).forward({"W": torch.full((1, 1, 1), 2.0, dtype=DTYPE)},
        ...                         torch.ones(1, 1, 1, dtype=DTYPE))[0].item()
        2.0
        """
        return self.apply(TORCH, flat(params), x)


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


# --- weights as flat rows -------------------------------------------------------------------------
def flat(params: Params) -> torch.Tensor:
    """The runs' weights as one flat row per run ``(R, 1, P)``: every tensor in dict order, each
    in C order (the order every network's ``apply`` reads). Differentiable.

    Examples
    --------
    >>> flat({"a": torch.ones(2, 2, 3), "b": torch.zeros(2, 1)}).shape
    torch.Size([2, 1, 7])
    """
    runs = next(iter(params.values())).shape[0]
    return torch.cat([w.reshape(runs, 1, -1) for w in params.values()], -1)


def unflat(rows: torch.Tensor, like: Params) -> Params:
    """Inverse of :func:`flat`: tensors shaped like ``like``.

    Examples
    --------
    >>> p = {"a": torch.arange(6.0).reshape(2, 3), "b": torch.ones(2, 1, 2)}
    >>> q = unflat(flat(p), p)
    >>> bool(torch.equal(q["a"], p["a"])), q["b"].shape
    (True, torch.Size([2, 1, 2]))
    """
    out, offset = {}, 0
    for name, w in like.items():
        size = math.prod(w.shape[1:])
        out[name] = rows[:, 0, offset:offset + size].reshape(w.shape).clone()
        offset += size
    return out


# --- one-source helpers -------------------------------------------------------------------------
def rmatvec(ns: Namespace, rows: Sequence[Any], v: Any) -> Any:
    """``A' v`` per sample, ``A`` given by its rows (each ``(B, k)``), ``v`` ``(B, n)``: a
    gradient travelling backwards through a Jacobian (row = output).

    Examples
    --------
    >>> a = [torch.tensor([[1.0, 2.0]]), torch.tensor([[3.0, 4.0]])]
    >>> rmatvec(TORCH, a, torch.tensor([[1.0, 1.0]])).tolist()
    [[4.0, 6.0]]
    """
    out = rows[0] * ns.cols(v, 0)
    for i in range(1, len(rows)):
        out = out + rows[i] * ns.cols(v, i)
    return out


def jacobian_rows(ns: Namespace, y: Any, x: Any) -> list[Any]:
    """``d y / d x`` per sample as its rows (``y`` ``(B, k)`` a function of ``x`` ``(B, n)``, the
    samples independent): row ``i`` is the gradient of ``y_i``.

    Examples
    --------
    >>> x = torch.tensor([[1.0, 2.0]], dtype=DTYPE, requires_grad=True)
    >>> [r.tolist() for r in jacobian_rows(TORCH, x * x, x)]
    [[[2.0, 0.0]], [[0.0, 4.0]]]
    """
    return [ns.gradient(ns.sum_rows(ns.cols(y, i)), x) for i in range(y.shape[-1])]


def utility_grads(ns: Namespace, task: Any, x: Any, u: Any) -> tuple[Any, Any]:
    """``(dU/dx, dU/du) = (2 x Q, 2 u R)`` of ``U = x'Qx + u'Ru`` (``Q``, ``R`` symmetric).

    Examples
    --------
    >>> from toolbox.vgl import tasks
    >>> one = torch.ones(1, 2, dtype=DTYPE)
    >>> [g.tolist() for g in utility_grads(TORCH, tasks.make("lq"), one, one)]
    [[[2.0, 2.0]], [[2.0, 2.0]]]
    """
    return (ns.matmul(x, ns.const(2 * task.Q.numpy())),
            ns.matmul(u, ns.const(2 * task.R.numpy())))


def sum_all(ns: Namespace, x: Any) -> Any:
    """The sum of every entry of ``x`` ``(B, k)``, a per-run scalar ``(1, 1)``.

    Examples
    --------
    >>> sum_all(TORCH, torch.ones(2, 3, 4)).shape
    torch.Size([2, 1, 1])
    """
    return ns.sum_rows(ns.sum(x))


class EagerPlant:
    """A task as the eager learners see it: the plant steps (:meth:`advance`), the model
    (:meth:`model`) and its Jacobians from the task itself (autograd of its torch equations,
    closed forms, or MuJoCo finite differences), on torch tensors ``(R, B, n)``.

    Examples
    --------
    >>> from toolbox.vgl import tasks
    >>> z = torch.zeros(1, 1, 2, dtype=DTYPE)
    >>> len(EagerPlant(tasks.make("lq")).jacobians(TORCH, z, z)[0])
    2
    """

    def __init__(self, task: Any) -> None:
        self.task = task

    def advance(self, ns: Namespace, x: Any, u: Any, disturbance: Any) -> Any:
        """The true plant's next state (the task's own disturbance)."""
        return self.task.advance(x.detach(), u.detach())

    def model(self, ns: Namespace, x: Any, u: Any) -> Any:
        """The learner's model ``f(x, u)``."""
        return self.task.step(x, u)

    def jacobians(self, ns: Namespace, x: Any, u: Any) -> tuple[list, list]:
        """The rows of ``F_x`` and ``F_u`` at ``(x, u)`` (held: no gradient through them)."""
        fx, fu = self.task.jacobians(x.detach(), u.detach())
        return [fx[..., i, :] for i in range(fx.shape[-2])], [fu[..., i, :]
                                                              for i in range(fu.shape[-2])]

    def input_matrix(self, ns: Namespace, x: Any) -> list:
        """The rows of ``g(x) = df/du`` at ``(x, 0)``."""
        g = self.task.input_matrix(x.detach())
        return [g[..., i, :] for i in range(g.shape[-2])]

    def held(self, fn: Callable, *args: Any) -> tuple:
        """``fn(ns, plant, *args)`` on fresh leaves (what it differentiates treats its inputs as
        held); the outputs detached."""
        out = fn(TORCH, self, *[_leaf(a) for a in args])
        return tuple(o.detach() for o in out)


def _leaf(value: Any) -> Any:
    if isinstance(value, torch.Tensor) and value.is_floating_point():
        return value.detach().requires_grad_(True)
    return value


class EagerRunner:
    """Runs a learner's program eagerly on torch tensors with a leading run axis.

    A fold calls its step function once per step (each call's inputs fresh autograd leaves, so
    what a step differentiates is its own inputs: the carry from the previous step is held, as in
    CasADi's ``mapaccum``); sequences are Python lists of per-step tensors.

    Examples
    --------
    >>> run = EagerRunner(None)
    >>> carry, (seen,) = run.fold(lambda ns, plant, c, x: (c + x, c), (torch.zeros(1, 1),),
    ...                           (run.sequence([[[1.0]], [[2.0]]]),), (), 2)
    >>> carry[0].item(), [s.item() for s in seen]
    (3.0, [0.0, 1.0])
    """

    ns = TORCH

    def __init__(self, plant: Any) -> None:
        self.plant = plant

    def call(self, fn: Callable, *args: Any) -> tuple:
        """``fn(ns, plant, *args)`` once; the outputs detached."""
        with torch.enable_grad():
            out = fn(TORCH, self.plant, *[_leaf(a) for a in args])
        return tuple(o.detach() for o in out)

    def fold(self, fn: Callable, carry: tuple, steps: tuple, consts: tuple, n: int,
             reverse: bool = False) -> tuple[tuple, tuple]:
        """``n`` steps of ``fn(ns, plant, *carry, *step_inputs, *consts) -> (*carry, *outputs)``
        (from the last step back with ``reverse``); the final carry and the per-step outputs."""
        outs: list = [None] * n
        for t in (range(n - 1, -1, -1) if reverse else range(n)):
            res = self.call(fn, *carry, *[s[t] for s in steps], *consts)
            carry, outs[t] = res[:len(carry)], res[len(carry):]
        return tuple(carry), tuple(list(col) for col in zip(*outs, strict=True))

    def zeros(self, like: Any, n: int) -> Any:
        """Zeros ``(B, n)`` with the leading shape of ``like``."""
        return torch.zeros(*like.shape[:-1], n, dtype=DTYPE)

    def sequence(self, values: Sequence[Any]) -> list:
        """A per-step input of constants (each a ``(r, c)`` array)."""
        return [torch.as_tensor(np.asarray(v, dtype=float), dtype=DTYPE) for v in values]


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


class Agent:
    """The template of the batched value-gradient learners.

    A learner names its networks (:meth:`_setup`: name -> output size), gives the control
    (:meth:`control`) and one step of its learning (:meth:`learn_step`), written against ``ns``;
    this class runs the rest: the rollout (:meth:`rollout_step`), the program of a trajectory
    learner (:meth:`program`: the rollout, then the targets backwards from ``x_T`` with the weight
    gradients summed, then a gradient step on every learning network), the runners, the weights,
    divergence. An online learner (NSVGL) overrides :meth:`program`.

    The critic's output is scaled: ``G(x) = gradient_scale * net(x / input_scale)``; a bounded
    actor is ``u = u_max tanh(net(x / input_scale))``.
    """

    nets: dict[str, Any]
    params: dict[str, Params]
    config: Any
    task: Any
    runs: int
    #: learning rate (config field) of each learning network
    rates: ClassVar[dict[str, str]] = {}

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
        self.names = list(names)
        self.initial = self.state_dict()
        self.active = torch.ones(runs, dtype=torch.bool)
        self.diverged_at = torch.full((runs,), -1, dtype=torch.long)
        self.iterations_done = 0
        self.engine = "torch" if engine_casadi.unsupported(self) else "casadi"
        self._compiled: Any = None

    # --- networks, written once ---------------------------------------------------------------
    def state_size(self, name: str) -> int:
        """Width of network ``name``'s recurrent state (1, unused, if it has none).

        Examples
        --------
        >>> from toolbox.vgl import make_agent, tasks
        >>> make_agent("vgl", tasks.make("lq"), net="tsrnf").state_size("critic")
        6
        """
        net = self.nets[name]
        return net.n_state if net.recurrent else 1

    def critic_out(self, ns: Namespace, name: str, w: Any, x: Any, state: Any) -> tuple[Any, Any]:
        """``G = gradient_scale * net(x / input_scale)`` of critic ``name`` and its next state.

        Examples
        --------
        >>> from toolbox.vgl import make_agent, tasks
        >>> agent = make_agent("dhp", tasks.make("lq"), runs=2, seed=0)
        >>> w = flat(agent.params["critic"])
        >>> agent.critic_out(TORCH, "critic", w, torch.zeros(2, 3, 2, dtype=DTYPE), None)[0].shape
        torch.Size([2, 3, 2])
        """
        y, nxt = self.nets[name].apply(ns, w, x / self.input_scale, state)
        return self.gradient_scale * y, (state if nxt is None else nxt)

    def squash(self, ns: Namespace, y: Any) -> Any:
        """The actor's output map: ``u_max tanh(y)`` for a bounded plant, else ``y``.

        Examples
        --------
        >>> from toolbox.vgl import make_agent, tasks
        >>> agent = make_agent("vgl", tasks.make("diffdrive"), runs=1, seed=0)
        >>> agent.squash(TORCH, torch.tensor([100.0])).item()
        20.0
        """
        u_max = self.task.u_max
        return y if u_max is None else u_max * ns.tanh(y)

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

    # --- the learner's hooks ------------------------------------------------------------------
    def control(self, ns: Namespace, plant: Any, w: dict[str, Any], x: Any,
                states: States) -> tuple[Any, States]:
        """The control ``(B, m)`` at ``x`` and every network's next state."""  # pragma: no cover
        raise NotImplementedError

    def learn_step(self, ns: Namespace, plant: Any, *args: Any) -> tuple:
        """One step of the backward pass of :meth:`program`."""  # pragma: no cover
        raise NotImplementedError

    # --- the program --------------------------------------------------------------------------
    def rollout_step(self, ns: Namespace, plant: Any, x: Any, *args: Any) -> tuple:
        """``(x, *states, *weights, disturbance) -> (x_next, *next states, x, u, *states)``: one
        step of the plant under :meth:`control` (states and weights in :attr:`names` order)."""
        k = len(self.names)
        states = dict(zip(self.names, args[:k], strict=True))
        w = dict(zip(self.names, args[k:2 * k], strict=True))
        u, nxt = self.control(ns, plant, w, x, states)
        x_next = plant.advance(ns, x, u, args[2 * k])
        return (x_next, *[nxt[n] for n in self.names], x, u, *[states[n] for n in self.names])

    def rollout_fold(self, run: Any, w: dict[str, Any], x0: Any, disturbance: Any,
                     steps: int) -> tuple[tuple, tuple]:
        """The rollout of ``steps`` steps from ``x0`` (every network state zero at the start):
        ``((x_T, *states_T), (x_t, u_t, *states_t sequences))``."""
        states = tuple(run.zeros(x0, self.state_size(n)) for n in self.names)
        return run.fold(self.rollout_step, (x0, *states), (),
                        (*[w[n] for n in self.names], disturbance), steps)

    def program(self, run: Any, w: dict[str, Any], x0: Any, disturbance: Any) -> dict[str, Any]:
        """One learning iteration of a trajectory learner, for a runner ``run``.

        The rollout of ``config.horizon`` steps; the bootstrap ``G(x_T)``; the backward fold of
        :meth:`learn_step` from ``t = T - 1`` to 0, carrying the trace ``p_t`` and ``G_t`` and
        summing the weight gradients and the critic outputs; a gradient step on each network of
        :attr:`rates`. Returns ``weights`` (new flat rows), ``x`` and ``x_last`` (the states),
        ``u``, ``gradient`` (the mean critic output).
        """
        steps = self.config.horizon
        rollout = self.rollout_fold(run, w, x0, disturbance, steps)
        carry = self.backward(run, w, rollout, steps)
        new = {n: w[n] - getattr(self.config, self.rates[n]) * g
               for n, g in zip(self.rates, carry[2:-1], strict=True)}
        return {"weights": {**w, **new}, "x": rollout[1][0], "x_last": rollout[0][0],
                "u": rollout[1][1], "gradient": carry[-1] / (x0.shape[-2] * steps)}

    def backward(self, run: Any, w: dict[str, Any], rollout: tuple[tuple, tuple],
                 steps: int) -> tuple:
        """The backward fold of :meth:`learn_step` over a rollout of ``steps`` steps
        (:meth:`rollout_fold`), from ``G(x_T)``: the final carry ``(p_0, G_0, *weight gradient
        sums, critic output sum)``."""
        (x_last, *s_last), (xs, us, *s_seq) = rollout
        ws = [w[n] for n in self.names]
        g_last, = run.call(self.bootstrap, x_last, *s_last, *ws)
        carry = (g_last, g_last, *[run.zeros(w[n], w[n].shape[-1]) for n in self.rates],
                 run.zeros(w[self.names[0]], self.task.n))
        return run.fold(self.learn_step, carry, (xs, us, *s_seq), tuple(ws), steps,
                        reverse=True)[0]

    def bootstrap(self, ns: Namespace, plant: Any, x: Any, *args: Any) -> tuple:
        """``G(x_T)`` of the critic that the backward pass starts from."""
        k = len(self.names)
        states = dict(zip(self.names, args[:k], strict=True))
        w = dict(zip(self.names, args[k:], strict=True))
        return (self.critic_out(ns, "critic", w["critic"], x, states["critic"])[0],)

    # --- running it ---------------------------------------------------------------------------
    def weights(self) -> dict[str, torch.Tensor]:
        """Every network's weights as flat rows ``(R, 1, P)`` (detached).

        Examples
        --------
        >>> from toolbox.vgl import make_agent, tasks
        >>> make_agent("vgl", tasks.make("lq"), runs=2, net="linear").weights()["actor"].shape
        torch.Size([2, 1, 4])
        """
        return {n: flat(self.params[n]).detach() for n in self.names}

    def disturbance(self) -> torch.Tensor:
        """Each run's plant disturbance ``(R, 1, m)`` (zeros where the task has none)."""
        d = getattr(self.task, "disturbance", None)
        return torch.zeros(self.runs, 1, self.task.m, dtype=DTYPE) if d is None \
            else d.reshape(self.runs, 1, self.task.m)

    def compile(self, parallelization: str = "serial", threads: int = 1,
                expand: bool = False) -> float:
        """Build the compiled program now (runs mapped ``parallelization``, ``"serial"`` or
        ``"thread"`` with ``threads``; ``expand``: one flat function, see
        :class:`~toolbox.vgl.engine_casadi.CompiledProgram`) and train on it; returns the
        seconds the build took.

        Examples
        --------
        >>> from toolbox.vgl import make_agent, tasks
        >>> agent = make_agent("vgl", tasks.make("lq"), runs=2, horizon=5)
        >>> agent.compile() > 0, agent.engine
        (True, 'casadi')
        """
        set_engine(self, "casadi")
        self._compiled = engine_casadi.compile_program(self, parallelization, threads, expand)
        return self._compiled.build_s

    def iteration(self, x0: torch.Tensor, rate: torch.Tensor) -> IterationLog:
        """One learning iteration of every run on :attr:`engine` (``"casadi"``: the compiled
        program, built at the first call; ``"torch"``: eagerly); runs with ``rate`` 0 keep their
        weights.

        Examples
        --------
        >>> from toolbox.vgl import make_agent, tasks
        >>> task = tasks.make("lq")
        >>> agent = make_agent("dhp", task, runs=2, seed=0, horizon=5)
        >>> agent.iteration(task.reset(2, 1, torch.Generator()), torch.ones(2)).gradient.shape
        torch.Size([2, 2])
        """
        if self.engine == "casadi":
            if self._compiled is None:
                self._compiled = engine_casadi.compile_program(self)
            out = self._compiled(self.weights(), x0, self.disturbance())
        else:
            run = EagerRunner(EagerPlant(self.task))
            res = self.program(run, self.weights(), x0, self.disturbance())
            out = {"weights": res["weights"], "x": torch.stack(res["x"] + [res["x_last"]], 2),
                   "u": torch.stack(res["u"], 2), "gradient": res["gradient"][:, 0]}
        keep = rate <= 0
        with torch.no_grad():
            for name in self.names:
                new = unflat(out["weights"][name], self.params[name])
                for key, w in self.params[name].items():
                    w.copy_(torch.where(keep.view(-1, *([1] * (w.dim() - 1))), w, new[key]))
        return IterationLog(Trajectory(out["x"], out["u"], {}), out["gradient"])

    def initial_states(self, batch: int) -> States:
        """Every network's state before a trajectory: zeros ``(R, batch, k)``.

        Examples
        --------
        >>> from toolbox.vgl import make_agent, tasks
        >>> make_agent("dhp", tasks.make("lq"), runs=1, seed=0).initial_states(2)["critic"].shape
        torch.Size([1, 2, 1])
        """
        return {n: torch.zeros(self.runs, batch, self.state_size(n), dtype=DTYPE)
                for n in self.names}

    def act(self, x: torch.Tensor, states: States) -> tuple[torch.Tensor, States]:
        """The control ``(R, B, m)`` at ``x`` (eager torch) and the networks' next states.

        Examples
        --------
        >>> from toolbox.vgl import make_agent, tasks
        >>> agent = make_agent("nsvgl", tasks.make("diffdrive"), runs=2)
        >>> agent.act(torch.zeros(2, 1, 2, dtype=DTYPE), agent.initial_states(1))[0].shape
        torch.Size([2, 1, 2])
        """
        w = self.weights()
        with torch.enable_grad():
            u, nxt = self.control(TORCH, EagerPlant(self.task), w, _leaf(x),
                                  {n: states[n] for n in self.names})
        return u.detach(), {n: v.detach() for n, v in nxt.items()}

    def rollout(self, x0: torch.Tensor, steps: int) -> Trajectory:
        """Run the current controller on the plant for ``steps`` steps from ``x0`` (no learning,
        eager torch).

        Examples
        --------
        >>> from toolbox.vgl import make_agent, tasks
        >>> task = tasks.make("lq")
        >>> agent = make_agent("dhp", task, runs=2, seed=0)
        >>> agent.rollout(task.reset(2, 3, torch.Generator()), 5).u.shape
        torch.Size([2, 3, 5, 2])
        """
        run = EagerRunner(EagerPlant(self.task))
        (x_last, *_), (xs, us, *s_seq) = self.rollout_fold(run, self.weights(), x0,
                                                          self.disturbance(), steps)
        states = {n: (torch.stack(seq, 2) if self.nets[n].recurrent else None)
                  for n, seq in zip(self.names, s_seq, strict=True)}
        return Trajectory(torch.stack(xs + [x_last], 2), torch.stack(us, 2), states)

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

    def actor_out(self, ns: Namespace, w: Any, x: Any, state: Any) -> tuple[Any, Any]:
        """``u = squash(actor(x / input_scale))`` and the actor's next state.

        Examples
        --------
        >>> from toolbox.vgl import make_agent, tasks
        >>> agent = make_agent("vgl", tasks.make("diffdrive"), runs=2)
        >>> w = agent.weights()["actor"]
        >>> agent.actor_out(TORCH, w, torch.zeros(2, 1, 2, dtype=DTYPE), None)[0].shape
        torch.Size([2, 1, 2])
        """
        y, nxt = self.nets["actor"].apply(ns, w, x / self.input_scale, state)
        return self.squash(ns, y), (state if nxt is None else nxt)

    def control(self, ns: Namespace, plant: Any, w: dict[str, Any], x: Any,
                states: States) -> tuple[Any, States]:
        """The actor's control; advances the actor's and every recurrent critic's state."""
        u, actor_state = self.actor_out(ns, w["actor"], x, states["actor"])
        new = dict(states, actor=actor_state)
        for name, net in self.nets.items():
            if name != "actor" and net.recurrent:
                new[name] = self.critic_out(ns, name, w[name], x, states[name])[1]
        return u, new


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


def set_engine(agent: Agent, engine: str | None) -> None:
    """Train ``agent`` on ``engine`` from now on (``None``: keep its own, the fast path where
    it applies); refuse an unknown engine or the compiled one where it does not apply.

    Examples
    --------
    >>> from toolbox.vgl import make_agent, tasks
    >>> agent = make_agent("nsvgl", tasks.make("diffdrive"))
    >>> agent.engine
    'casadi'
    >>> set_engine(agent, "jax")
    Traceback (most recent call last):
    ...
    ValueError: engine='jax' is not known; allowed: casadi, torch
    """
    if engine is None:
        return
    if engine not in ENGINES:
        raise ValueError(f"engine={engine!r} is not known; allowed: {', '.join(ENGINES)}")
    reason = engine_casadi.unsupported(agent) if engine == "casadi" else None
    if reason is not None:
        raise ValueError(f"engine='casadi' does not apply: {reason}; allowed: engine='torch'")
    agent.engine = engine


def train(agent: Agent, iterations: int, *, seed: int = 0, show: bool | None = None,
          engine: str | None = None) -> TrainResult:
    """Train all runs of ``agent`` together for ``iterations`` iterations (one trajectory of
    ``config.horizon`` steps each), detecting divergence per run.

    ``engine`` (:func:`set_engine`): ``"casadi"`` (the default wherever the plant can be
    traced: the compiled program, built at the first call and kept by the agent, flattened
    from :data:`EXPAND_FROM` iterations on) or
    ``"torch"`` (the same program, eagerly). A run whose weights become non-finite or exceed
    :data:`EXPLODED`, or whose trajectory's mean squared error is non-finite or exceeds
    :data:`MSE_EXPLODED`, is retired (see :meth:`Agent.retire`): counted, reported in
    ``diverged_at``, its later curve ``NaN``; the other runs go on unaffected.

    Examples
    --------
    >>> from toolbox.vgl import make_agent, tasks
    >>> agent = make_agent("dhp", tasks.make("lq"), runs=3, seed=0, horizon=10)
    >>> res = train(agent, 4, seed=0)
    >>> res.mse.shape, res.summary()["diverged"]
    ((3, 4), 0)
    """
    check_positive("iterations", iterations, integer=True)
    set_engine(agent, engine)
    if agent.engine == "casadi" and agent._compiled is None:
        agent.compile(expand=iterations >= EXPAND_FROM)
    config, task = agent.config, agent.task
    gen = torch.Generator().manual_seed(int(seed) + 7919)
    mse = np.full((agent.runs, iterations), np.nan)
    grads = np.full((iterations, agent.runs, task.n), np.nan)
    first = last = None
    start = time.perf_counter()
    base = agent.iterations_done
    label = f"{type(agent).__name__} ({agent.engine})"
    for it in progress(range(iterations), desc=label, total=iterations, unit="iteration",
                       enabled=show):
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
