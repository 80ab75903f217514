"""The fast path of the value-gradient learners: a learner's program traced once by CasADi.

A learner is written once, against the array namespace of :mod:`toolbox.xp`, as a program of
folds over a trajectory (:meth:`toolbox.vgl.common.Agent.program`). Here that program is traced
for one run on CasADi symbols and compiled: every fold's step function becomes one ``SX``
function (a flat list of scalar instructions, a few nanoseconds each) iterated by ``mapaccum``,
the whole iteration one ``casadi.Function`` mapped over the runs, so a learning iteration of all
runs is one call. This file holds that glue and nothing of any algorithm:

* :class:`TracedPlant`: the plant as the traced learner sees it, the task's own equations
  (:meth:`toolbox.vgl.tasks.Task.model`, e.g. :func:`toolbox.models.diffdrive.tracking_step`)
  on symbols, their Jacobians by CasADi's algorithmic differentiation, and :meth:`~TracedPlant.held`
  (a sub-computation whose inputs are independent symbols, so what it differentiates treats them
  as held, as torch's fresh leaves do);
* :class:`CasadiRunner`: ``fold`` as ``mapaccum``, ``call`` as one traced function;
* :func:`compile_program`: the mapped iteration, and the conversions to and from the agent's
  torch weights.

The eager runner (:class:`toolbox.vgl.common.EagerRunner`) runs the same program on torch; the
training loop, its random stream and the divergence rule are :func:`toolbox.vgl.common.train`'s
for both. The compiled path applies to the tasks whose model and plant are CasADi-traceable
(:attr:`~toolbox.vgl.task_base.Task.traceable`: the analytic robot and the LQ plant); the MuJoCo
twin steps MuJoCo and ``nonlinear2`` has torch equations only, so they run eagerly
(:func:`unsupported` says why).

Examples
--------
>>> from toolbox.vgl import make_agent, tasks
>>> agent = make_agent("nsvgl", tasks.make("diffdrive"), runs=2, net="tsrnf", horizon=5)
>>> agent.engine
'casadi'
>>> step = compile_program(agent)
>>> out = step(agent.weights(), tasks.make("diffdrive").reset(2, 1, torch.Generator()),
...            agent.disturbance())
>>> out["x"].shape, out["weights"]["critic0"].shape
(torch.Size([2, 1, 6, 2]), torch.Size([2, 1, 72]))
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from typing import Any

import casadi as ca
import numpy as np
import torch

from toolbox.xp import CASADI

SX, MX = ca.SX, ca.MX


def unsupported(agent: Any) -> str | None:
    """Why ``agent`` cannot run on the compiled path (``None``: it can).

    Examples
    --------
    >>> from toolbox.vgl import make_agent, tasks
    >>> unsupported(make_agent("vgl", tasks.make("lq"))) is None
    True
    >>> print(unsupported(make_agent("vgl", tasks.make("nonlinear2"))))
    plant nonlinear2 is not traceable by CasADi (its equations are torch only); it runs eagerly
    """
    task = agent.task
    if not task.traceable:
        return f"plant {task.name} is not traceable by CasADi ({task.untraceable}); it runs eagerly"
    return None


def _symbols(prefix: str, values: Sequence[Any]) -> list[Any]:
    return [SX.sym(f"{prefix}{i}", *v.shape) for i, v in enumerate(values)]


def _trace(name: str, fn: Callable, plant: Any, shapes: Sequence[Any]) -> ca.Function:
    """``fn(CASADI, plant, *symbols)`` as one SX function of symbols shaped like ``shapes``."""
    syms = _symbols("a", shapes)
    return ca.Function(name, syms, list(fn(CASADI, plant, *syms)))


class TracedPlant:
    """A traceable task as the traced learner sees it (see the module text).

    Examples
    --------
    >>> from toolbox.vgl import tasks
    >>> plant = TracedPlant(tasks.make("diffdrive"))
    >>> fx, fu = plant.jacobians(CASADI, SX.sym("x", 1, 2), SX.sym("u", 1, 2))
    >>> len(fx), fu[0].shape
    (2, (1, 2))
    """

    def __init__(self, task: Any) -> None:
        self.task = task
        self._jacobians: dict[int, ca.Function] = {}

    def advance(self, ns: Any, x: Any, u: Any, disturbance: Any) -> Any:
        """The plant: the model with the run's disturbance."""
        return self.task.model(CASADI, x, u, disturbance)

    def model(self, ns: Any, x: Any, u: Any) -> Any:
        """The learner's model ``f(x, u)``."""
        return self.task.model(CASADI, x, u)

    def jacobians(self, ns: Any, x: Any, u: Any) -> tuple[list, list]:
        """The rows of ``F_x``, ``F_u`` at ``(x, u)`` (any expressions), by AD of the model."""
        rows, n = x.shape[0], self.task.n
        if rows not in self._jacobians:
            xs, us = SX.sym("x", rows, n), SX.sym("u", rows, self.task.m)
            f = self.task.model(CASADI, xs, us)
            out = [CASADI.gradient(ca.sum1(f[:, i]), v) for v in (xs, us) for i in range(n)]
            self._jacobians[rows] = ca.Function("jacobians", [xs, us], out)
        out = self._jacobians[rows].call([x, u])
        return list(out[:n]), list(out[n:])

    def input_matrix(self, ns: Any, x: Any) -> list:
        """The rows of ``g(x) = df/du`` at ``(x, 0)``."""
        return self.jacobians(ns, x, SX.zeros(x.shape[0], self.task.m))[1]

    def held(self, fn: Callable, *args: Any) -> tuple:
        """``fn(ns, plant, *args)`` traced on symbols of its own, then applied to ``args``."""
        return tuple(_trace("held", fn, self, args).call(list(args)))


class CasadiRunner:
    """Traces a learner's program for one run (see :class:`toolbox.vgl.common.EagerRunner`, whose
    interface it shares): a sequence is a horizontal stack of per-step ``(r, c)`` blocks.

    Examples
    --------
    >>> run = CasadiRunner(None)
    >>> carry, (seen,) = run.fold(lambda ns, plant, c, x: (c + x, c), (MX.zeros(1, 1),),
    ...                           (run.sequence([[[1.0]], [[2.0]]]),), (), 2)
    >>> float(ca.evalf(carry[0])), ca.evalf(seen).shape
    (3.0, (1, 2))
    """

    ns = CASADI

    def __init__(self, plant: Any) -> None:
        self.plant = plant

    def call(self, fn: Callable, *args: Any) -> tuple:
        """``fn(ns, plant, *args)`` once."""
        return tuple(_trace("call", fn, self.plant, args).call(list(args)))

    def fold(self, fn: Callable, carry: tuple, steps: tuple, consts: tuple, n: int,
             reverse: bool = False) -> tuple[tuple, tuple]:
        """``n`` steps of ``fn`` as one ``mapaccum`` (inputs and outputs as in the eager
        runner); ``reverse`` runs from the last step back."""
        blocks = [SX.sym(f"s{i}", s.shape[0], s.shape[1] // n) for i, s in enumerate(steps)]
        syms = _symbols("c", carry) + blocks + _symbols("k", consts)
        step = ca.Function("step", syms, list(fn(CASADI, self.plant, *syms)))
        steps = tuple(self._reverse(s, n) for s in steps) if reverse else steps
        res = step.mapaccum("fold", n, len(carry)).call([*carry, *steps, *consts])
        final = [r[:, r.shape[1] - c.shape[1]:] for r, c in zip(res, carry, strict=False)]
        outs = res[len(carry):]
        return tuple(final), tuple(self._reverse(o, n) for o in outs) if reverse else tuple(outs)

    @staticmethod
    def _reverse(seq: Any, n: int) -> Any:
        return ca.horzcat(*reversed(ca.horzsplit(seq, seq.shape[1] // n)))

    def zeros(self, like: Any, n: int) -> Any:
        """Zeros ``(B, n)`` with the rows of ``like``."""
        return MX.zeros(like.shape[0], n)

    def sequence(self, values: Sequence[Any]) -> Any:
        """A per-step input of constants (each a ``(r, c)`` array), stacked."""
        return ca.DM(np.hstack([np.asarray(v, dtype=float) for v in values]))


def _stack_runs(a: np.ndarray) -> np.ndarray:
    """``(R, r, c)`` -> ``(r, R c)``: the runs side by side, as a mapped function takes them."""
    return np.ascontiguousarray(a.transpose(1, 0, 2).reshape(a.shape[1], -1))


def _split_runs(a: Any, runs: int) -> np.ndarray:
    """Inverse of :func:`_stack_runs`."""
    a = np.array(a)
    return a.reshape(a.shape[0], runs, -1).transpose(1, 0, 2)


class CompiledProgram:
    """An agent's learning iteration as one compiled function of all its runs.

    Parameters
    ----------
    agent : a value-gradient agent on a traceable task (:func:`unsupported`).
    parallelization, threads : how the runs are mapped (``"serial"`` or ``"thread"``).
    expand : flatten the folds into one SX function with common subexpressions shared (1.3 to
        1.6 times faster to evaluate, 5-15 s more to build on the robot).

    Attributes
    ----------
    one : the iteration of one run; inputs each network's flat weight row, ``x0`` ``(B, n)``,
        the disturbance ``(1, m)``; outputs the new rows, the states ``(B, n (T + 1))``, the
        controls ``(B, m T)`` and the mean critic output ``(1, n)``.
    build_s : seconds the tracing and the expansion took.
    """

    def __init__(self, agent: Any, parallelization: str = "serial", threads: int = 1,
                 expand: bool = False) -> None:
        reason = unsupported(agent)
        if reason is not None:
            raise ValueError(f"agent {type(agent).__name__} cannot be compiled: {reason}")
        if parallelization not in ("serial", "thread"):
            raise ValueError(f"parallelization={parallelization!r} is not allowed; allowed: "
                             "serial, thread")
        start = time.perf_counter()
        task, batch = agent.task, agent.config.batch
        self.names, self.runs, self.n, self.m = list(agent.names), agent.runs, task.n, task.m
        weights = agent.weights()
        w = {k: MX.sym(k, 1, weights[k].shape[-1]) for k in self.names}
        x0, dist = MX.sym("x0", batch, task.n), MX.sym("disturbance", 1, task.m)
        res = agent.program(CasadiRunner(TracedPlant(task)), w, x0, dist)
        outs = [res["weights"][k] for k in self.names] + [
            ca.horzcat(res["x"], res["x_last"]), res["u"], res["gradient"]]
        self.one = ca.Function("iteration", [*w.values(), x0, dist], outs)
        if expand:
            sx_in = self.one.sx_in()
            self.one = ca.Function("iteration", sx_in, self.one.expand().call(sx_in),
                                   {"cse": True})
        self.mapped = self.one.map(self.runs, parallelization, threads) if self.runs > 1 \
            else self.one
        self.build_s = time.perf_counter() - start

    def __call__(self, weights: dict[str, torch.Tensor], x0: torch.Tensor,
                 disturbance: torch.Tensor) -> dict[str, Any]:
        """One iteration of every run: new flat weight rows ``(R, 1, P)``, ``x``
        ``(R, B, T + 1, n)``, ``u`` ``(R, B, T, m)``, ``gradient`` ``(R, n)`` (torch)."""
        args = [_stack_runs(weights[k].numpy()) for k in self.names]
        args += [_stack_runs(x0.numpy()), _stack_runs(disturbance.numpy())]
        out = [_split_runs(v, self.runs) for v in self.mapped.call(args)]
        k = len(self.names)
        runs, batch = self.runs, x0.shape[1]
        return {"weights": {name: torch.from_numpy(out[i].copy())
                            for i, name in enumerate(self.names)},
                "x": torch.from_numpy(out[k].reshape(runs, batch, -1, self.n).copy()),
                "u": torch.from_numpy(out[k + 1].reshape(runs, batch, -1, self.m).copy()),
                "gradient": torch.from_numpy(out[k + 2][:, 0].copy())}


def compile_program(agent: Any, parallelization: str = "serial", threads: int = 1,
                    expand: bool = False) -> CompiledProgram:
    """The compiled learning iteration of ``agent`` (see :class:`CompiledProgram`).

    Examples
    --------
    >>> from toolbox.vgl import make_agent, tasks
    >>> compile_program(make_agent("snvgl", tasks.make("lq"), runs=3, horizon=4)).runs
    3
    """
    return CompiledProgram(agent, parallelization, threads, expand)
