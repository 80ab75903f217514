"""Si & Wang's internal training cycles compiled with CasADi: a second engine for the on-line
learners (ADHDP, NSHDP(lambda), GrHDP with tanh networks).

Where the time goes in the torch engine: every batched step runs up to 50 critic and 100 actor
cycles (and 50 goal cycles in GrHDP), each cycle some 70 torch operations on tensors of a few
hundred numbers, for as long as *any* run of the batch still needs a cycle. The cost is the
dispatch of those operations, not their arithmetic, so it does not shrink as runs finish: a
100-run batch with three runs still learning costs what it cost at the start.

Here every cycle loop is a :class:`CycleLoop`: one cycle of one run written as CasADi ``SX``
expressions (the same update as the torch loop: the error, the test ``e^2 / 2 > tol``, the step
``w - lr * need * grad``), unrolled ``chunk`` times into a :class:`casadi.Function`, mapped over
the runs. It is called only for the runs that still need cycles, and a run drops out of the loop
as soon as its error is below the tolerance. That is the torch loop's own rule per run: a run
whose error is below the tolerance takes no step, so its weights and error stay as they are, and
its later cycles are no-ops there too. The cost of a step is therefore proportional to the cycles
the learning runs actually need.

The agents keep their torch weights; a step converts them to ``(R, N)`` numpy rows (row-major,
``W1`` then ``W2``) and back. Everything between the loops (the actor's ``u(t+1)``, the learning
rate schedule, NSHDP's window and lambda-returns) is the torch code, unchanged.

Agreement with the torch engine: the same arithmetic in another order (CasADi's algorithmic
differentiation against the hand-written backward passes), so the weights agree to rounding
(``tests/test_adp_engine.py``: about 1e-15 after a few hundred steps). Over thousands of steps
a cart-pole learner is chaotic (a run's trial count hangs on whether one trial lasts a step
longer), so the engines agree in distribution, not run by run, over a whole table cell.

Choose it with ``engine="casadi"`` in the config (``toolbox train ... --engine casadi``,
``toolbox sweep ... --engine casadi``). Supported: ``adhdp``, ``nshdp``, ``grhdp`` with
``approximator="mlp"`` (:func:`check_supported`).

Examples
--------
>>> from toolbox.adp import make_agent, runner, tasks
>>> agent = make_agent("adhdp", tasks.make("cartpole"), runs=2, seed=0, engine="casadi")
>>> res = runner.train(agent, tasks.make("cartpole"), runs=2, seed=0, success_steps=20,
...                    max_trials=3, progress_bar=False)
>>> res.trials.shape
(2,)
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import casadi as ca
import numpy as np
import torch

from toolbox.adp.common import DTYPE
from toolbox.nets import BatchedMLP, Params

#: the engines an on-line learner's ``engine`` field may name
ENGINES = ("torch", "casadi")
#: the algorithms the CasADi engine runs
ALGOS = ("adhdp", "nshdp", "grhdp")
#: cycles per compiled call: a run leaves the loop at most this many no-op cycles late
CHUNK = 10


def check_supported(algo: str, config: Any) -> None:
    """Refuse an ``engine`` the configuration cannot run, with the reason.

    Examples
    --------
    >>> from toolbox.adp.adhdp import ADHDPConfig
    >>> check_supported("adhdp", ADHDPConfig(engine="casadi", approximator="lq"))
    Traceback (most recent call last):
    ...
    ValueError: engine='casadi' runs approximator='mlp' only; got approximator='lq' (use engine='torch')
    """
    engine = getattr(config, "engine", "torch")
    if engine not in ENGINES:
        raise ValueError(f"engine={engine!r} is not known; allowed: {', '.join(ENGINES)}")
    if engine == "torch":
        return
    if algo not in ALGOS:
        raise ValueError(f"engine='casadi' runs {', '.join(ALGOS)}; got algo={algo!r} "
                         "(use engine='torch')")
    if config.approximator != "mlp":
        raise ValueError(f"engine='casadi' runs approximator='mlp' only; got "
                         f"approximator={config.approximator!r} (use engine='torch')")


# --- networks as SX expressions -------------------------------------------------------------

def n_weights(net: BatchedMLP) -> int:
    """Weights of one run of ``net`` (``W1`` and ``W2``).

    Examples
    --------
    >>> n_weights(BatchedMLP(1, 5, 6, 1, bias=False))
    36
    """
    return (net.n_in + int(net.bias)) * net.n_hidden + net.n_z * net.n_out


def mlp(net: BatchedMLP, w: ca.SX, x: ca.SX) -> ca.SX:
    """``net``'s output ``(n_out, 1)`` for one run: weights ``w`` (row-major ``W1``, ``W2``),
    input column ``x``; the expression :meth:`BatchedMLP.forward` evaluates.

    Examples
    --------
    >>> net = BatchedMLP(1, 2, 0, 1, shortcut=True, bias=False)
    >>> float(ca.evalf(mlp(net, ca.SX([1.0, 2.0]), ca.SX([1.0, 1.0]))))
    3.0
    """
    n1 = net.n_in + int(net.bias)
    split = n1 * net.n_hidden
    w1 = ca.reshape(w[:split], net.n_hidden, n1)  # W1 transposed: (H, n1)
    w2 = ca.reshape(w[split:], net.n_out, net.n_z)  # W2 transposed: (out, n_z)
    xa = ca.vertcat(x, 1) if net.bias else x
    parts = []
    if net.n_hidden:
        parts.append(ca.tanh(net.slope * (w1 @ xa)))
    if net.shortcut:
        parts.append(xa)
    elif net.bias:
        parts.append(ca.SX(1))
    y = w2 @ ca.vertcat(*parts)
    return ca.tanh(net.slope * y) if net.out == "tanh" else y


def flat(params: Params) -> np.ndarray:
    """The weights of every run as rows ``(R, N)``: ``W1`` then ``W2``, each row-major.

    Examples
    --------
    >>> p = {"W1": torch.zeros(3, 2, 4, dtype=DTYPE), "W2": torch.ones(3, 5, 1, dtype=DTYPE)}
    >>> flat(p).shape
    (3, 13)
    """
    runs = params["W1"].shape[0]
    return np.concatenate([params[k].reshape(runs, -1).numpy() for k in ("W1", "W2")], 1)


def unflat_(params: Params, rows: np.ndarray, idx: np.ndarray) -> None:
    """Write weight rows ``(len(idx), N)`` (as :func:`flat`) back into runs ``idx`` in place.

    Examples
    --------
    >>> p = {"W1": torch.zeros(2, 1, 1, dtype=DTYPE), "W2": torch.zeros(2, 1, 1, dtype=DTYPE)}
    >>> unflat_(p, np.array([[1.0, 2.0]]), np.array([1]))
    >>> p["W2"].flatten().tolist()
    [0.0, 2.0]
    """
    if idx.size == 0:
        return
    at = 0
    index = torch.as_tensor(idx)
    for key in ("W1", "W2"):
        w = params[key]
        size = int(np.prod(w.shape[1:]))
        block = torch.as_tensor(rows[:, at:at + size]).reshape(-1, *w.shape[1:])
        w[index] = block.to(DTYPE)
        at += size


# --- a compiled loop of internal cycles -----------------------------------------------------

#: one cycle: ``(w, data) -> (w_next, need)`` in SX, ``need`` 1.0 where the run stepped
CycleFn = Callable[[ca.SX, Sequence[ca.SX]], tuple[ca.SX, ca.SX]]


class CycleLoop:
    """Up to ``cycles`` internal cycles of one run, compiled, driven over the runs that need them.

    Parameters
    ----------
    n_w : weights of the network the loop trains.
    data_sizes : sizes of the loop's other (fixed) inputs, per run.
    cycle : one cycle in SX (see :data:`CycleFn`).
    cycles : the most cycles per call of :meth:`run`.
    chunk : cycles per compiled call.

    Examples
    --------
    >>> # halve w until w^2 / 2 <= 0.01: w = 1 -> 0.125 in 3 cycles
    >>> def cycle(w, data):
    ...     need = 0.5 * w * w > 0.01
    ...     return w - 0.5 * need * w, need
    >>> loop = CycleLoop(1, [], cycle, cycles=50, chunk=4)
    >>> loop.run(np.array([[1.0]]), [], np.array([True])).tolist()
    [[0.125]]
    """

    def __init__(self, n_w: int, data_sizes: Sequence[int], cycle: CycleFn, cycles: int,
                 chunk: int = CHUNK):
        self.cycles, self.chunk = cycles, max(1, min(chunk, cycles)) if cycles else 1
        w = ca.SX.sym("w", n_w)
        data = [ca.SX.sym(f"d{i}", n) for i, n in enumerate(data_sizes)]
        self._fns: dict[int, ca.Function] = {}
        self._maps: dict[tuple[int, int], ca.Function] = {}
        one = ca.Function("cycle", [w, *data], list(cycle(w, data)))
        sizes = {self.chunk, cycles % self.chunk} - {0}
        for k in sizes:
            wk, need = w, ca.SX(0)
            for _ in range(k):
                wk, need = one(wk, *data)
            self._fns[k] = ca.Function(f"cycles{k}", [w, *data], [wk, need],
                                       {"cse": True})

    def _mapped(self, k: int, runs: int) -> ca.Function:
        key = (k, runs)
        if key not in self._maps:
            self._maps[key] = self._fns[k].map(runs) if runs > 1 else self._fns[k]
        return self._maps[key]

    def run(self, w: np.ndarray, data: Sequence[np.ndarray], candidates: np.ndarray) -> np.ndarray:
        """The weights ``(R, N)`` after the loop, for every run (non-candidates unchanged).

        Parameters
        ----------
        w : weight rows ``(R, N)``.
        data : the fixed inputs, each ``(R, n_i)``.
        candidates : ``(R,)`` the runs that may cycle (the loop's mask).
        """
        w = w.copy()
        idx = np.flatnonzero(candidates)
        done = 0
        while idx.size and done < self.cycles:
            k = min(self.chunk, self.cycles - done)
            fn = self._mapped(k, idx.size)
            out_w, need = fn(w[idx].T, *[d[idx].T for d in data])
            w[idx] = np.asarray(out_w).reshape(-1, idx.size).T
            idx = idx[np.asarray(need).reshape(-1) > 0]
            done += k
        return w


def _rows(*tensors: torch.Tensor) -> list[np.ndarray]:
    """Tensors ``(R, ...)`` as float64 numpy rows ``(R, n)``."""
    return [t.detach().to(DTYPE).reshape(t.shape[0], -1).numpy() for t in tensors]


def _mask(t: torch.Tensor) -> np.ndarray:
    return t.detach().numpy().astype(bool)


# --- the loops of the three algorithms -------------------------------------------------------

def td_loop(critic: BatchedMLP, discount: float, tol: float, cycles: int) -> CycleLoop:
    """Si & Wang's critic cycles (:func:`toolbox.adp.common.td_cycles`), compiled.

    Data per run: ``x_prev``, ``x_next`` (critic inputs), ``reward``, ``live``, ``lr``. The
    cycle: ``e = discount live J(x_next) - [J(x_prev) - reward]``, a semi-gradient step
    ``w - lr need (-e) dJ(x_prev)/dw`` where ``need = e^2 / 2 > tol``.

    Examples
    --------
    >>> loop = td_loop(BatchedMLP(1, 2, 3, 1, bias=False), 0.95, 0.05, 50)
    >>> loop.cycles
    50
    """
    n = critic.n_in

    def cycle(w: ca.SX, d: Sequence[ca.SX]) -> tuple[ca.SX, ca.SX]:
        x_prev, x_next, reward, live, lr = d
        j_prev = mlp(critic, w, x_prev)
        e = discount * live * mlp(critic, w, x_next) - (j_prev - reward)
        need = 0.5 * e * e > tol
        return w - lr * need * (-e) * ca.gradient(j_prev, w), need

    return CycleLoop(n_weights(critic), [n, n, 1, 1, 1], cycle, cycles)


def actor_loop(actor: BatchedMLP, objectives: Sequence[tuple[float, Callable[..., ca.SX], int]],
               obs_dim: int, u_c: float, tol: float, cycles: int) -> CycleLoop:
    """Actor cycles toward ``U_c`` through one or more critics, compiled.

    ``objectives``: ``(weight, J, n_fixed)`` with ``J(x, u, fixed)`` the SX value of a critic
    path whose fixed weights are ``n_fixed`` numbers of data. Data per run: ``obs``, then each
    path's fixed weights, then ``lr``. The cycle: ``e_i = J_i(x, A(x)) - U_c``,
    ``need = max_i e_i^2 / 2 > tol``, ``w - lr dA/dw' sum_i weight_i e_i dJ_i/du need``
    (ADHDP: one path; NSHDP: CN(0) and CN(lambda) weighted ``1 - lambda`` and ``lambda``;
    GrHDP: ``J(x, u, G(x, u))``, through the goal network).

    Examples
    --------
    >>> a = BatchedMLP(1, 2, 3, 1, bias=False, out="tanh")
    >>> loop = actor_loop(a, [(1.0, lambda x, u, f: -(u.T @ u), 0)], 2, 0.0, 0.005, 100)
    >>> loop.cycles
    100
    """
    n_w = n_weights(actor)

    def cycle(w: ca.SX, d: Sequence[ca.SX]) -> tuple[ca.SX, ca.SX]:
        obs, lr = d[0], d[-1]
        u = mlp(actor, w, obs)
        ua = ca.SX.sym("ua", u.shape[0])
        grad_u, worst = ca.SX.zeros(u.shape[0]), ca.SX(0)
        for (weight, value, _), fixed in zip(objectives, d[1:-1]):
            j = value(obs, ua, fixed)
            e = j - u_c
            worst = ca.fmax(worst, 0.5 * e * e)
            grad_u = grad_u + weight * e * ca.gradient(j, ua)
        grad_u, worst = ca.vertsplit(ca.substitute(ca.vertcat(grad_u, worst), ua, u),
                                     [0, u.shape[0], u.shape[0] + 1])
        need = worst > tol
        return w - lr * ca.jtimes(u, w, grad_u * need, True), need

    sizes = [obs_dim, *[n for _, _, n in objectives], 1]
    return CycleLoop(n_w, sizes, cycle, cycles)


def critic_path(critic: BatchedMLP) -> tuple[Callable[..., ca.SX], int]:
    """``J(x, u)`` of an action-dependent critic, its weights as the fixed data.

    Examples
    --------
    >>> critic_path(BatchedMLP(1, 5, 6, 1, bias=False))[1]
    36
    """
    return (lambda x, u, fixed: mlp(critic, fixed, ca.vertcat(x, u))), n_weights(critic)


def goal_critic_path(goal: BatchedMLP, critic: BatchedMLP) -> tuple[Callable[..., ca.SX], int]:
    """GrHDP's ``J(x, u, G(x, u))``: fixed data the goal's weights, then the critic's."""
    n_g = n_weights(goal)

    def value(x: ca.SX, u: ca.SX, fixed: ca.SX) -> ca.SX:
        xu = ca.vertcat(x, u)
        return mlp(critic, fixed[n_g:], ca.vertcat(xu, mlp(goal, fixed[:n_g], xu)))

    return value, n_g + n_weights(critic)


def window_loop(critic: BatchedMLP, n_steps: int, tol: float, cycles: int) -> CycleLoop:
    """NSHDP's CN(lambda) cycles on its window toward fixed lambda-returns, compiled.

    Data per run: the window's critic inputs ``(n_steps, n_in)`` row-major, ``target``,
    ``samples`` (1 where an entry is trained), ``weight`` (its share of the step), ``lr``. The
    cycle: ``e_k = (J(xu_k) - target_k) samples_k``, ``need = max_k e_k^2 / 2 > tol``,
    ``w - lr need sum_k weight_k e_k dJ(xu_k)/dw``.

    Examples
    --------
    >>> window_loop(BatchedMLP(1, 5, 6, 1, bias=False), 10, 0.05, 50).cycles
    50
    """
    n = critic.n_in

    def cycle(w: ca.SX, d: Sequence[ca.SX]) -> tuple[ca.SX, ca.SX]:
        xu, target, samples, weight, lr = d
        worst, grad = ca.SX(0), ca.SX.zeros(w.shape[0])
        for k in range(n_steps):
            j = mlp(critic, w, xu[k * n:(k + 1) * n])
            e = (j - target[k]) * samples[k]
            worst = ca.fmax(worst, 0.5 * e * e)
            grad = grad + weight[k] * e * ca.gradient(j, w)
        need = worst > tol
        return w - lr * need * grad, need

    return CycleLoop(n_weights(critic), [n_steps * n, n_steps, n_steps, n_steps, 1], cycle,
                     cycles)


def goal_loop(goal: BatchedMLP, critic: BatchedMLP, alpha: float, tol: float, cycles: int,
              side: str) -> CycleLoop:
    """GrHDP's goal-network cycles (:meth:`toolbox.adp.grhdp.GrHDP.learn`), compiled.

    Data per run: ``x_prev``, ``x_next`` (the pair of ``(x, u)``), the critic's weights,
    ``reward``, ``live``, ``lr``. The cycle: ``s = G(xu)``, ``e = alpha live J(x_next, s_next)
    - [J(x_prev, s_prev) - r]``, ``need = e^2 / 2 > tol``, and a step on the goal's weights
    through ``-e J(x_prev, .)`` (``side="prev"``) or ``alpha live e J(x_next, .)``
    (``"next"``), the critic's input gradient on ``s`` chained into the goal network.
    """
    n_xu = goal.n_in
    n_c = n_weights(critic)

    def cycle(w: ca.SX, d: Sequence[ca.SX]) -> tuple[ca.SX, ca.SX]:
        x_prev, x_next, wc, reward, live, lr = d
        s_prev, s_next = mlp(goal, w, x_prev), mlp(goal, w, x_next)
        j_prev = mlp(critic, wc, ca.vertcat(x_prev, s_prev))
        j_next = mlp(critic, wc, ca.vertcat(x_next, s_next))
        e = alpha * live * j_next - (j_prev - reward)
        need = 0.5 * e * e > tol
        grad = (-e * ca.gradient(j_prev, w) if side == "prev"
                else alpha * live * e * ca.gradient(j_next, w))
        return w - lr * need * grad, need

    return CycleLoop(n_weights(goal), [n_xu, n_xu, n_c, 1, 1, 1], cycle, cycles)


# --- the engines of the agents ---------------------------------------------------------------

class ADHDPCycles:
    """The compiled loops of an :class:`~toolbox.adp.adhdp.ADHDP` agent."""

    def __init__(self, agent: Any):
        c, nets = agent.config, agent.nets
        self.td = td_loop(nets["critic"], c.alpha, c.critic_tol, c.critic_cycles)
        self.actor = actor_loop(nets["actor"], [(1.0, *critic_path(nets["critic"]))],
                                agent.obs_dim, c.u_c, c.actor_tol, c.actor_cycles)

    def critic_step(self, params: Params, x_prev: torch.Tensor, x_next: torch.Tensor,
                    reward: torch.Tensor, live: torch.Tensor, lr: torch.Tensor,
                    active: torch.Tensor, loop: CycleLoop | None = None) -> None:
        """The critic loop on ``params`` in place (as :func:`~toolbox.adp.common.td_cycles`)."""
        loop = loop or self.td
        w = flat(params)
        new = loop.run(w, _rows(x_prev, x_next, reward, live, lr), _mask(active))
        moved = np.flatnonzero(_mask(active))
        unflat_(params, new[moved], moved)

    def actor_step(self, pa: Params, critics: Sequence[Params], obs: torch.Tensor,
                   learner: torch.Tensor, lr: torch.Tensor, loop: CycleLoop | None = None) -> None:
        """The actor loop on ``pa`` in place, the critics' weights fixed."""
        loop = loop or self.actor
        fixed = [flat(p) for p in critics]
        new = loop.run(flat(pa), [*_rows(obs), *fixed, *_rows(lr)], _mask(learner))
        moved = np.flatnonzero(_mask(learner))
        unflat_(pa, new[moved], moved)


class NSHDPCycles(ADHDPCycles):
    """The compiled loops of an :class:`~toolbox.adp.nshdp.NSHDP` agent."""

    def __init__(self, agent: Any):
        c, nets = agent.config, agent.nets
        self.td = td_loop(nets["critic"], c.gamma, c.critic_tol, c.critic_cycles)
        self.window = window_loop(nets["critic_lambda"], c.n_steps, c.critic_tol,
                                  c.critic_cycles)
        self.actor = actor_loop(
            nets["actor"], [(1 - c.lam, *critic_path(nets["critic"])),
                            (c.lam, *critic_path(nets["critic_lambda"]))],
            agent.obs_dim, c.u_c, c.actor_tol, c.actor_cycles)

    def window_step(self, params: Params, xu: torch.Tensor, target: torch.Tensor,
                    samples: torch.Tensor, weight: torch.Tensor, lr: torch.Tensor) -> None:
        """CN(lambda)'s loop on ``params`` in place (the runs with a sample to learn)."""
        runs = _mask(samples.any(1))
        new = self.window.run(flat(params), _rows(xu, target, samples.to(DTYPE), weight, lr),
                              runs)
        moved = np.flatnonzero(runs)
        unflat_(params, new[moved], moved)


class GrHDPCycles(ADHDPCycles):
    """The compiled loops of a :class:`~toolbox.adp.grhdp.GrHDP` agent."""

    def __init__(self, agent: Any):
        c, nets = agent.config, agent.nets
        self.goal = goal_loop(nets["goal"], nets["critic"], c.alpha, c.goal_tol, c.goal_cycles,
                              c.goal_side)
        self.td = td_loop(nets["critic"], c.alpha, c.critic_tol, c.critic_cycles)
        self.actor = actor_loop(nets["actor"], [(1.0, *goal_critic_path(nets["goal"],
                                                                        nets["critic"]))],
                                agent.obs_dim, c.u_c, c.actor_tol, c.actor_cycles)

    def goal_step(self, pg: Params, pc: Params, x_prev: torch.Tensor, x_next: torch.Tensor,
                  reward: torch.Tensor, live: torch.Tensor, lr: torch.Tensor,
                  active: torch.Tensor) -> None:
        """The goal network's loop on ``pg`` in place, the critic fixed."""
        data = [*_rows(x_prev, x_next), flat(pc), *_rows(reward, live, lr)]
        new = self.goal.run(flat(pg), data, _mask(active))
        moved = np.flatnonzero(_mask(active))
        unflat_(pg, new[moved], moved)

    def actor_step_grhdp(self, pa: Params, pg: Params, pc: Params, obs: torch.Tensor,
                         learner: torch.Tensor, lr: torch.Tensor) -> None:
        """The actor loop through ``J(x, u, G(x, u))``, goal and critic fixed."""
        fixed = np.concatenate([flat(pg), flat(pc)], 1)
        new = self.actor.run(flat(pa), [*_rows(obs), fixed, *_rows(lr)], _mask(learner))
        moved = np.flatnonzero(_mask(learner))
        unflat_(pa, new[moved], moved)


def make_cycles(algo: str, agent: Any) -> ADHDPCycles | None:
    """The compiled loops for ``agent`` when its config asks for ``engine="casadi"``, else None.

    Examples
    --------
    >>> from toolbox.adp.adhdp import ADHDP, ADHDPConfig
    >>> make_cycles("adhdp", ADHDP(ADHDPConfig(), 4, 1, runs=1, seed=0)) is None
    True
    """
    check_supported(algo, agent.config)
    if getattr(agent.config, "engine", "torch") != "casadi":
        return None
    return {"adhdp": ADHDPCycles, "nshdp": NSHDPCycles, "grhdp": GrHDPCycles}[algo](agent)
