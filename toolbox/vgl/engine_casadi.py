"""A second engine for the value-gradient learners: one whole learning iteration as a CasADi
expression graph, evaluated by the CasADi SX virtual machine.

The torch engine (:func:`toolbox.vgl.common.train` with :mod:`toolbox.vgl.vgl` and
:mod:`toolbox.vgl.snvgl`) spends almost all its time in Python and torch dispatch on tensors of a
few elements: 100 sequential steps per iteration, each a dozen small operations. Here the same
algorithm is written once as CasADi ``SX`` expressions of one run's iteration and compiled into a
:class:`casadi.Function` (a flat list of scalar instructions, a few nanoseconds each), mapped over
the runs; a learning iteration is one Python call.

What one call computes, per run (exactly what the torch agent does, in the same order):

1. the rollout of ``config.horizon`` steps on the plant (:meth:`~toolbox.vgl.tasks.Task.advance`:
   the robot's RK4 step with the run's disturbance), with the actor's control (VGL, DHP) or the
   greedy control from the critic with its fixed-point solve (SNVGL, optimal torque), recurrent
   network states carried along the trajectory;
2. the learning step of :meth:`toolbox.vgl.vgl.VGL.learn` or :meth:`toolbox.vgl.snvgl.SNVGL.learn`:
   model Jacobians ``F_x, F_u`` propagated through the RK4 stages as
   :meth:`~toolbox.vgl.tasks.RobotTracking.jacobians` does, the policy Jacobian and the weight
   gradients by CasADi's algorithmic differentiation, the VGL(lambda) targets backwards from
   ``G(x_T)``, one gradient step on the critic's and the actor's losses. The weight gradients treat the trajectory, the recurrent states and the targets
   as inputs (truncated, not back-propagated through time), as torch does: the learning step is a
   separate function of its own symbols, differentiated before it is applied to the rollout;
3. the iteration's trajectory MSE (:func:`~toolbox.vgl.common.trajectory_mse`) and the mean
   critic output (:attr:`~toolbox.vgl.common.IterationLog.gradient`).

The random stream is the torch engine's: :func:`train` draws every iteration's initial states and
disturbances with the torch task's own :meth:`~toolbox.vgl.tasks.RobotTracking.reset` and the same
generator as :func:`toolbox.vgl.common.train`; divergence is detected in numpy with the same rule
(weights non-finite or above :data:`~toolbox.vgl.common.EXPLODED`, MSE non-finite or above
:data:`~toolbox.vgl.common.MSE_EXPLODED`: the run gets its initial weights back and is frozen).
The result is the same :class:`~toolbox.vgl.common.TrainResult`, and the trained weights are
loaded back into the torch agent, so saving, evaluating and the reports work unchanged.
``tests/test_vgl_engine.py`` holds both engines to the same weights and curves (about 1e-15
relative after a few iterations).

Size and speed: with common-subexpression elimination an iteration of 100 steps is 85k (MLP) to
190k (TSRNF, VGL) instructions per run, built in 3-10 s per configuration, and runs 10 to 50 times
faster than the torch engine (``benchmarks/vgl_engine_speed.py``,
``reports/vgl_engine_speed.md``).

Supported: algorithms ``vgl``, ``dhp``, ``snvgl``, ``torque``; plants ``diffdrive`` (the analytic
robot) and ``lq``; networks ``mlp``, ``fnn``, ``rnf``, ``tsrnf``, ``linear``
(:func:`unsupported` says why anything else is refused).

Examples
--------
>>> from toolbox.vgl import make_agent, tasks
>>> agent = make_agent("vgl", tasks.make("diffdrive"), runs=2, seed=0, net="tsrnf", horizon=10)
>>> res = train(agent, 2, seed=0)
>>> res.mse.shape, res.summary()["diverged"]
((2, 2), 0)
"""

from __future__ import annotations

import time
from typing import Any

import casadi as ca
import numpy as np
import torch

from toolbox.progress import progress
from toolbox.vgl.common import (
    DTYPE,
    EXPLODED,
    MSE_EXPLODED,
    Linear,
    TrainResult,
)
from toolbox.vgl.snvgl import SNVGL
from toolbox.vgl.tasks import LinearQuadratic, RobotTracking
from toolbox.vgl.vgl import VGL

#: algorithm names (of :data:`toolbox.vgl.ALGORITHMS`) the engine runs
ALGOS = ("dhp", "vgl", "snvgl", "torque")
#: plants (of :data:`toolbox.vgl.tasks.PLANTS`) the engine runs
PLANTS = ("diffdrive", "lq")
#: networks the engine runs
NETS = ("mlp", "fnn", "rnf", "tsrnf", "linear")

SX = ca.SX


def unsupported(algo: str, plant: str, net: str) -> str | None:
    """Why the CasADi engine does not run ``algo`` on ``plant`` with ``net`` (``None``: it does).

    Examples
    --------
    >>> unsupported("vgl", "diffdrive", "tsrnf") is None
    True
    >>> print(unsupported("nsvgl", "diffdrive", "mlp"))
    --algo nsvgl is not supported by the casadi engine; allowed: dhp, vgl, snvgl, torque
    >>> print(unsupported("vgl", "mjcf:diffdrive", "mlp"))
    plant mjcf:diffdrive is not supported by the casadi engine; allowed: diffdrive, lq
    """
    if algo not in ALGOS:
        return (f"--algo {algo} is not supported by the casadi engine; allowed: "
                f"{', '.join(ALGOS)}")
    if plant not in PLANTS:
        return (f"plant {plant} is not supported by the casadi engine; allowed: "
                f"{', '.join(PLANTS)}")
    if net not in NETS:
        return f"--net {net} is not supported by the casadi engine; allowed: {', '.join(NETS)}"
    return None


def _check_agent(agent: Any) -> None:
    """Refuse an agent the engine cannot mirror (by type, not by name)."""
    if type(agent).learn is not VGL.learn and type(agent).learn is not SNVGL.learn:
        raise ValueError(f"agent {type(agent).__name__} is not supported by the casadi engine; "
                         f"allowed: the agents of {', '.join(ALGOS)}")
    if type(agent.task) not in (RobotTracking, LinearQuadratic):
        raise ValueError(f"task {type(agent.task).__name__} is not supported by the casadi "
                         f"engine; allowed: the tasks of {', '.join(PLANTS)}")
    base = VGL if isinstance(agent, VGL) else SNVGL
    if type(agent).act is not base.act or type(agent).rollout is not base.rollout:
        raise ValueError(f"agent {type(agent).__name__} overrides act or rollout; not supported "
                         "by the casadi engine")


# --- weights ------------------------------------------------------------------------------------
def layout(params: dict[str, torch.Tensor]) -> list[tuple[str, tuple[int, ...], int]]:
    """``(name, per-run shape, offset)`` of each weight tensor in a run's flat weight vector
    (dict order, each tensor in C order).

    Examples
    --------
    >>> layout({"W1": torch.zeros(3, 2, 4), "W2": torch.zeros(3, 5, 1)})
    [('W1', (2, 4), 0), ('W2', (5, 1), 8)]
    """
    out, offset = [], 0
    for name, w in params.items():
        shape = tuple(int(s) for s in w.shape[1:])
        out.append((name, shape, offset))
        offset += int(np.prod(shape, dtype=int))
    return out


def flatten(params: dict[str, torch.Tensor]) -> np.ndarray:
    """The runs' weights as one ``(R, P)`` array (the order of :func:`layout`).

    Examples
    --------
    >>> flatten({"a": torch.ones(2, 2, 3), "b": torch.zeros(2, 1)}).shape
    (2, 7)
    """
    runs = next(iter(params.values())).shape[0]
    return np.concatenate([w.detach().numpy().reshape(runs, -1) for w in params.values()], 1)


def unflatten(flat: np.ndarray, like: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    """Inverse of :func:`flatten`: tensors shaped like ``like``.

    Examples
    --------
    >>> p = {"a": torch.arange(6.0).reshape(2, 3), "b": torch.ones(2, 1, 2)}
    >>> q = unflatten(flatten(p), p)
    >>> bool(torch.equal(q["a"], p["a"])), q["b"].shape
    (True, torch.Size([2, 1, 2]))
    """
    out = {}
    runs = flat.shape[0]
    for name, shape, offset in layout(like):
        size = int(np.prod(shape, dtype=int))
        out[name] = torch.from_numpy(np.ascontiguousarray(
            flat[:, offset:offset + size]).reshape(runs, *shape)).to(DTYPE)
    return out


# --- networks as expressions ---------------------------------------------------------------------
def _dot(xs: list, ys: list) -> Any:
    total = xs[0] * ys[0]
    for a, b in zip(xs[1:], ys[1:], strict=True):
        total = total + a * b
    return total


def _sum(xs: list) -> Any:
    total = xs[0]
    for v in xs[1:]:
        total = total + v
    return total


class NetExpr:
    """One run's network of a torch :class:`~toolbox.nets.BatchedNet` as CasADi expressions.

    ``forward(w, x, state)`` mirrors the torch ``forward`` for one sample: ``w`` the run's flat
    weights (:func:`layout`), ``x`` a list of ``n_in`` scalars, ``state`` the recurrent state
    (list of ``n_state`` scalars, ``None`` if not recurrent); it returns the output list and the
    next state.

    Examples
    --------
    >>> from toolbox.vgl import make_agent, tasks
    >>> agent = make_agent("vgl", tasks.make("diffdrive"), runs=1, net="rnf")
    >>> net = NetExpr(agent.nets["critic"], agent.params["critic"])
    >>> net.size, net.n_state
    (36, 6)
    """

    def __init__(self, net: Any, params: dict[str, torch.Tensor]) -> None:
        self.layout = layout(params)
        self.size = sum(int(np.prod(s, dtype=int)) for _, s, _ in self.layout)
        self.n_in, self.n_out = net.n_in, net.n_out
        self.recurrent = bool(getattr(net, "recurrent", False))
        if isinstance(net, Linear):
            self.kind = "linear"
        elif hasattr(net, "mlp"):
            self.kind, self.mlp = "mlp", net.mlp
        elif hasattr(net, "alpha"):
            self.kind = "fuzzy"
            self.alpha = net.alpha.numpy().astype(int)
            self.n_mf, self.normalized = net.n_mf, net.normalized
            self.linear_consequents = net.linear_consequents
        else:
            raise ValueError(f"network {type(net).__name__} is not supported by the casadi "
                             f"engine; allowed: {', '.join(NETS)}")
        self.n_state = net.n_state if self.recurrent else 0

    def _views(self, w: Any) -> dict[str, Any]:
        flat = ca.vertsplit(w)
        views = {}
        for name, shape, offset in self.layout:
            size = int(np.prod(shape, dtype=int))
            arr = np.empty(size, dtype=object)
            for k in range(size):
                arr[k] = flat[offset + k]
            views[name] = arr.reshape(shape)
        return views

    def forward(self, w: Any, x: list, state: list | None = None) -> tuple[list, list | None]:
        """Outputs (list of ``n_out``) and next state of the network at input ``x``.

        Examples
        --------
        >>> from toolbox.vgl import make_agent, tasks
        >>> agent = make_agent("vgl", tasks.make("diffdrive"), runs=1, net="mlp")
        >>> net = NetExpr(agent.nets["critic"], agent.params["critic"])
        >>> w = ca.DM(flatten(agent.params["critic"])[0])
        >>> y, _ = net.forward(w, [0.1, -0.2])
        >>> torch_y = agent.nets["critic"].forward(agent.params["critic"],
        ...     torch.tensor([[[0.1, -0.2]]], dtype=DTYPE))[0]
        >>> bool(abs(float(y[0]) - torch_y[0, 0, 0].item()) < 1e-14)
        True
        """
        p = self._views(w)
        if self.kind == "linear":
            return [_dot(list(x), list(p["W"][:, j])) for j in range(self.n_out)], None
        if self.kind == "mlp":
            return self._mlp(p, x), None
        return self._fuzzy(p, x, state)

    def _mlp(self, p: dict[str, Any], x: list) -> list:
        m = self.mlp
        xa = list(x) + ([1.0] if m.bias else [])
        parts: list = []
        if m.n_hidden:
            parts += [ca.tanh(m.slope * _dot(xa, list(p["W1"][:, j]))) for j in range(m.n_hidden)]
        if m.shortcut:
            parts += xa
        elif m.bias:
            parts += [1.0]
        y = [_dot(parts, list(p["W2"][:, j])) for j in range(m.n_out)]
        if m.out == "tanh":
            y = [ca.tanh(m.slope * v) for v in y]
        return y

    def _fuzzy(self, p: dict[str, Any], x: list, state: list | None) -> tuple[list, list | None]:
        n, big_m = self.n_in, self.n_mf
        arg = [[None] * big_m for _ in range(n)]
        for i in range(n):
            for j in range(big_m):
                u = x[i]
                if self.recurrent:
                    prev = 0.0 if state is None else state[i * big_m + j]
                    u = u + p["theta"][i, j] * prev
                d = (u - p["c"][i, j]) / p["sigma"][i, j]
                arg[i][j] = -d * d
        log_w = [_sum([arg[i][int(self.alpha[k, i])] for i in range(n)])
                 for k in range(self.alpha.shape[0])]
        if self.normalized:
            top = log_w[0]
            for v in log_w[1:]:
                top = ca.fmax(top, v)
            e = [ca.exp(v - top) for v in log_w]
            total = _sum(e)
            weights = [v / total for v in e]
        else:
            weights = [ca.exp(v) for v in log_w]
        if self.linear_consequents:
            y = [_sum([weights[k] * (_dot(list(x), list(p["a"][k, :, j])) + p["b"][k, j])
                       for k in range(len(weights))]) for j in range(self.n_out)]
        else:
            y = [_dot(weights, list(p["omega"][:, j])) for j in range(self.n_out)]
        new_state = [ca.exp(arg[i][j]) for i in range(n) for j in range(big_m)] \
            if self.recurrent else None
        return y, new_state


# --- plants as expressions -----------------------------------------------------------------------
class ModelExpr:
    """A task's model ``step``, plant ``advance``, utility gradients and control bounds as CasADi
    expressions of lists of scalars (mirroring :mod:`toolbox.vgl.tasks` operation by operation).

    Examples
    --------
    >>> from toolbox.vgl import tasks
    >>> task = tasks.make("diffdrive")
    >>> model = ModelExpr(task)
    >>> x, u = [0.1, -0.3], [1.0, 2.0]
    >>> ours = [float(v) for v in model.step(x, u)]
    >>> theirs = task.step(torch.tensor([[x]], dtype=DTYPE), torch.tensor([[u]], dtype=DTYPE))
    >>> bool(np.allclose(ours, theirs[0, 0].numpy(), rtol=1e-14, atol=0))
    True
    """

    def __init__(self, task: Any) -> None:
        self.task = task
        self.n, self.m = task.n, task.m
        self.u_max = task.u_max
        self.Q = task.Q.numpy().copy()
        self.R = task.R.numpy().copy()
        if isinstance(task, RobotTracking):
            self.kind = "robot"
            self.ref = task._ref_numpy.copy()
            self.mats = task._numpy_mats
            self.F_v, self.F_d, self.dt = task.p.F_v, task.p.F_d, task.p.dt
        elif isinstance(task, LinearQuadratic):
            self.kind = "lq"
            self.A, self.B = task.A.numpy().copy(), task.B.numpy().copy()
        else:
            raise TypeError(f"task {type(task).__name__} is not supported by the casadi engine; "
                            f"allowed: the tasks of {', '.join(PLANTS)}")

    def _velocity_dynamics(self, v: list, u: list, dist: list | None) -> list:
        wheel_of_v, torque_to_acc, coriolis = self.mats
        wheel = [_dot(v, list(wheel_of_v[:, j])) for j in range(2)]
        tau = [u[j] - self.F_v * wheel[j] - self.F_d * ca.sign(wheel[j]) for j in range(2)]
        if dist is not None:
            tau = [tau[j] + dist[j] for j in range(2)]
        swapped = [v[1], v[0]]
        return [_dot(tau, list(torque_to_acc[:, j])) + v[1] * (swapped[j] * coriolis[j])
                for j in range(2)]

    def _rk4(self, v: list, u: list, dist: list | None) -> list:
        dt = self.dt
        f = self._velocity_dynamics
        k1 = f(v, u, dist)
        k2 = f([v[i] + dt / 2 * k1[i] for i in range(2)], u, dist)
        k3 = f([v[i] + dt / 2 * k2[i] for i in range(2)], u, dist)
        k4 = f([v[i] + dt * k3[i] for i in range(2)], u, dist)
        return [v[i] + dt / 6 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]) for i in range(2)]

    def _robot(self, x: list, u: list, dist: list | None) -> list:
        v = [x[i] + self.ref[i] for i in range(2)]
        return [y - self.ref[i] for i, y in enumerate(self._rk4(v, u, dist))]

    def _dynamics_jacobian(self, v: list) -> list:
        """``d v_dot / d v`` (row = output) as :meth:`RobotTracking._dynamics_jacobian`."""
        wheel_of_v, torque_to_acc, coriolis = self.mats
        viscous = -self.F_v * (wheel_of_v @ torque_to_acc).T
        lin, ang = v[0], v[1]
        return [[viscous[0, 0], viscous[0, 1] + 2 * coriolis[0] * ang],
                [viscous[1, 0] + coriolis[1] * ang, viscous[1, 1] + coriolis[1] * lin]]

    def jacobians(self, x: list, u: list) -> tuple[list, list]:
        """``(F_x, F_u)`` (lists of rows; row = output) of :meth:`step`: for the robot the exact
        RK4 Jacobians propagated through the four stages as
        :meth:`toolbox.vgl.tasks.RobotTracking.jacobians` does, for ``lq`` the constant ``A, B``.

        Examples
        --------
        >>> from toolbox.vgl import tasks
        >>> task = tasks.make("diffdrive")
        >>> fx, fu = ModelExpr(task).jacobians([0.1, -0.3], [1.0, 2.0])
        >>> tx, tu = task.jacobians(torch.tensor([[[0.1, -0.3]]], dtype=DTYPE),
        ...                         torch.tensor([[[1.0, 2.0]]], dtype=DTYPE))
        >>> bool(np.allclose(np.array(fu, dtype=float), tu[0, 0].numpy(), rtol=1e-14, atol=0))
        True
        """
        if self.kind != "robot":
            return ([list(r) for r in self.A], [list(r) for r in self.B])

        def mm(a: list, b: list) -> list:
            return [[a[i][0] * b[0][j] + a[i][1] * b[1][j] for j in range(len(b[0]))]
                    for i in range(2)]

        def add(a: list, b: list) -> list:
            return [[a[i][j] + b[i][j] for j in range(len(a[0]))] for i in range(len(a))]

        def scale(c: float, a: list) -> list:
            return [[c * v for v in row] for row in a]

        dt = self.dt
        v = [x[i] + self.ref[i] for i in range(2)]
        eye = [[1.0, 0.0], [0.0, 1.0]]
        j_u = [list(r) for r in self.mats[1].T]
        k_prev = dk_dv = dk_du = None
        ks_v, ks_u = [], []
        for c in (0.0, 0.5, 0.5, 1.0):
            if k_prev is None:
                stage_v, dv_dv, dv_du = v, eye, None
            else:
                stage_v = [v[i] + c * dt * k_prev[i] for i in range(2)]
                dv_dv, dv_du = add(eye, scale(c * dt, dk_dv)), scale(c * dt, dk_du)
            jac = self._dynamics_jacobian(stage_v)
            dk_dv = mm(jac, dv_dv) if dv_du is not None else jac
            dk_du = add(mm(jac, dv_du), j_u) if dv_du is not None else j_u
            k_prev = self._velocity_dynamics(stage_v, u, None)
            ks_v.append(dk_dv)
            ks_u.append(dk_du)

        def combine(ks: list) -> list:
            return [[dt / 6 * (ks[0][i][j] + 2 * ks[1][i][j] + 2 * ks[2][i][j] + ks[3][i][j])
                     for j in range(2)] for i in range(2)]

        f_x = add(eye, combine(ks_v))
        return f_x, combine(ks_u)

    def step(self, x: list, u: list) -> list:
        """The learner's model ``f(x, u)`` (no disturbance)."""
        if self.kind == "robot":
            return self._robot(x, u, None)
        return [_dot(list(x), list(self.A[i])) + _dot(list(u), list(self.B[i]))
                for i in range(self.n)]

    def advance(self, x: list, u: list, dist: list) -> list:
        """The plant's next state (the robot with the run's disturbance ``dist``)."""
        if self.kind == "robot":
            return self._robot(x, u, dist)
        return self.step(x, u)

    def utility_grads(self, x: list, u: list) -> tuple[list, list]:
        """``(2 Q x, 2 R u)`` as ``torch``'s ``2 * x @ Q``."""
        ux = [_dot([2 * v for v in x], list(self.Q[:, j])) for j in range(self.n)]
        uu = [_dot([2 * v for v in u], list(self.R[:, j])) for j in range(self.m)]
        return ux, uu

    def clip(self, u: list) -> list:
        """``u`` limited to ``[-u_max, u_max]``."""
        if self.u_max is None:
            return list(u)
        return [ca.fmin(ca.fmax(v, -self.u_max), self.u_max) for v in u]

    def squash(self, y: list) -> list:
        """``u_max tanh(y)`` for a bounded plant, else ``y``."""
        return list(y) if self.u_max is None else [self.u_max * ca.tanh(v) for v in y]


def _col(v: Any) -> list:
    return ca.vertsplit(v) if isinstance(v, (SX, ca.DM)) else list(v)


# --- the engine ----------------------------------------------------------------------------------
class CasadiEngine:
    """The compiled learning iteration of a torch agent's configuration (all its runs).

    Parameters
    ----------
    agent : a :class:`~toolbox.vgl.vgl.VGL` (or DHP) or :class:`~toolbox.vgl.snvgl.SNVGL` (or
        optimal-torque) agent on a supported task; only its configuration, networks and task are
        read (weights are passed to :meth:`iteration`).
    parallelization : ``"serial"`` or ``"thread"``: how the runs are mapped.
    threads : threads with ``"thread"``.
    cse : common-subexpression elimination when the function is built (fewer instructions).

    Attributes
    ----------
    one : the single-run iteration :class:`casadi.Function`; inputs ``wc, wa, x0, dist``
        (critic and actor flat weights, the initial states ``(n, B)`` column-major, the run's
        disturbance ``(m,)``), outputs ``wc_new, wa_new, mse, gradient, X, U``.
    mapped : ``one`` mapped over the ``R`` runs (inputs and outputs side by side).

    Examples
    --------
    >>> from toolbox.vgl import make_agent, tasks
    >>> agent = make_agent("snvgl", tasks.make("diffdrive"), runs=2, net="tsrnf", horizon=5)
    >>> eng = CasadiEngine(agent)
    >>> eng.one.n_instructions() > 0, eng.actor is None
    (True, True)
    """

    def __init__(self, agent: Any, *, parallelization: str = "serial", threads: int = 1,
                 cse: bool = True) -> None:
        _check_agent(agent)
        if parallelization not in ("serial", "thread"):
            raise ValueError(f"parallelization={parallelization!r} is not allowed; allowed: "
                             "serial, thread")
        self.agent, self.config, self.task = agent, agent.config, agent.task
        self.runs = agent.runs
        self.actor_critic = isinstance(agent, VGL)
        self.model = ModelExpr(agent.task)
        self.critic = NetExpr(agent.nets["critic"], agent.params["critic"])
        self.actor = NetExpr(agent.nets["actor"], agent.params["actor"]) \
            if self.actor_critic else None
        self.input_scale = float(agent.input_scale)
        self.gradient_scale = float(agent.gradient_scale)
        self.gamma = float(self.config.gamma)
        self.lam = float(agent.lam)
        self.horizon = int(self.config.horizon)
        self.batch = int(self.config.batch)
        self.solve_iterations = 0 if self.actor_critic else int(self.config.solve_iterations)
        self.r_inv = None if self.actor_critic else agent.r_inv.numpy().copy()
        start = time.perf_counter()
        self.one = self._build(cse)
        self.mapped = self.one.map(self.runs, parallelization, threads) if self.runs > 1 \
            else self.one
        self.build_s = time.perf_counter() - start

    # per-sample pieces ----------------------------------------------------------------------
    def _critic_out(self, w: Any, x: list, state: list | None) -> tuple[list, list | None]:
        y, nxt = self.critic.forward(w, [v / self.input_scale for v in x], state)
        return [self.gradient_scale * v for v in y], nxt

    def _actor_out(self, w: Any, x: list, state: list | None) -> tuple[list, list | None]:
        y, nxt = self.actor.forward(w, [v / self.input_scale for v in x], state)
        return self.model.squash(y), nxt

    def _functions(self) -> dict[str, ca.Function]:
        """Per-step functions, each built once from scalar expressions and then called on
        symbols (CasADi inlines an ``SX`` function called on ``SX``), so the Python cost of
        building the iteration is a few calls per step.

        ``step``: one rollout step ``(wc, wa, x, sc, sa, dist) -> (x_next, u, sc_next, sa_next)``
        (:meth:`~toolbox.vgl.common.ActorCritic.act` or :meth:`~toolbox.vgl.snvgl.SNVGL.act`,
        then the plant). ``prep``: one learning sample ``(wc, wa, x, u, sc, sa, g_next) ->
        (g, direct, back, dq_du)`` (the critic output, the target's direct and backward terms,
        the actor's held descent direction). ``target``: ``(direct, back, p, g) -> (target,
        p_prev)``, one step of the recursion. ``vjp_c``, ``vjp_a``: ``(w, x, s, v) -> J_w' v``,
        the weight gradient of ``v . net(x, s)`` for one sample (critic, actor).
        """
        n, m = self.model.n, self.model.m
        gamma, lam = self.gamma, self.lam
        x, u, dist = SX.sym("x", n), SX.sym("u", m), SX.sym("dist", m)
        wc = SX.sym("wc", self.critic.size)
        wa = SX.sym("wa", self.actor.size if self.actor is not None else 0)
        nsc = max(self.critic.n_state, 1)
        nsa = max(self.actor.n_state, 1) if self.actor is not None else 1
        sc, sa = SX.sym("sc", nsc), SX.sym("sa", nsa)
        sc_list = _col(sc)[:self.critic.n_state] if self.critic.recurrent else None
        sa_list = (_col(sa)[:self.actor.n_state]
                   if self.actor is not None and self.actor.recurrent else None)
        xl, ul = _col(x), _col(u)

        def mat(rows: list) -> Any:
            return ca.vertcat(*[ca.horzcat(*r) for r in rows])

        out: dict[str, ca.Function] = {}
        g, sc_next = self._critic_out(wc, xl, sc_list)
        g = ca.vertcat(*g)
        critic = ca.Function("critic", [wc, x, sc], [g, ca.vertcat(*(sc_next or [0]))])
        model_step = ca.Function("model_step", [x, u], [ca.vertcat(*self.model.step(xl, ul))])
        # rollout step
        if self.actor is not None:
            a, sa_next = self._actor_out(wa, xl, sa_list)
            u_act = ca.vertcat(*a)
            sa_out = ca.vertcat(*sa_next) if sa_next is not None else sa
            sc_out = ca.vertcat(*sc_next) if self.critic.recurrent else sc
        else:
            g_in = mat(self.model.jacobians(xl, [0.0] * m)[1])
            u_act = self._greedy(g_in, g)
            sc_new = ca.vertcat(*sc_next) if self.critic.recurrent else sc
            for _ in range(self.solve_iterations):
                grad_next = critic(wc, model_step(x, u_act), sc_new)[0]
                u_act = self._greedy(g_in, grad_next)
            sc_out, sa_out = sc_new, sa
        x_next = ca.vertcat(*self.model.advance(xl, _col(u_act), _col(dist)))
        out["step"] = ca.Function("rollout_step", [wc, wa, x, sc, sa, dist],
                                  [x_next, u_act, sc_out, sa_out])
        # one learning sample
        g_next = SX.sym("g_next", n)
        f_x, f_u = (mat(j) for j in self.model.jacobians(xl, ul))
        ux, uu = (ca.vertcat(*v) for v in self.model.utility_grads(xl, ul))
        if self.actor is not None:
            a_pred = ca.vertcat(*self._actor_out(wa, xl, sa_list)[0])
            pi_x = ca.jacobian(a_pred, x)
            direct = ux + ca.mtimes(pi_x.T, uu)
            back = gamma * (f_x + ca.mtimes(f_u, pi_x)).T
            dq = uu + gamma * ca.mtimes(f_u.T, g_next)
        else:
            a_pred, direct, back, dq = None, ux, gamma * f_x.T, SX.zeros(m)
        out["prep"] = ca.Function("learn_sample", [wc, wa, x, u, sc, sa, g_next],
                                  [g, direct, back, dq])
        d_s, b_s, p_s, g_s = SX.sym("d", n), SX.sym("b", n, n), SX.sym("p", n), SX.sym("g", n)
        target = d_s + ca.mtimes(b_s, p_s)
        out["target"] = ca.Function("target_step", [d_s, b_s, p_s, g_s],
                                    [target, lam * target + (1 - lam) * g_s])
        out["critic"] = critic
        vc = SX.sym("vc", n)
        out["vjp_c"] = ca.Function("vjp_c", [wc, x, sc, vc], [ca.jtimes(g, wc, vc, True)])
        if self.actor is not None:
            va = SX.sym("va", m)
            out["vjp_a"] = ca.Function("vjp_a", [wa, x, sa, va],
                                       [ca.jtimes(a_pred, wa, va, True)])
        return out

    def _greedy(self, g_in: Any, grad: Any) -> Any:
        """``clip(-(gamma / 2) (g' G) R^-1')`` (:func:`toolbox.vgl.snvgl.greedy_control`)."""
        m = self.model.m
        rv = _col(ca.mtimes(g_in.T, grad))
        c = -(self.gamma / 2)
        u = [c * _dot(rv, list(self.r_inv[k])) for k in range(m)]
        return ca.vertcat(*self.model.clip(u))

    def _learn(self, fn: dict[str, ca.Function]) -> ca.Function:
        """The learning step as a function of its own symbols: the trajectory ``X`` ``(n, B (T +
        1))``, controls ``U``, network states ``Sc``, ``Sa``, all held (inputs), so the weight
        gradients are truncated as in torch."""
        n, m = self.model.n, self.model.m
        T, B = self.horizon, self.batch
        wc = SX.sym("wc", self.critic.size)
        wa = SX.sym("wa", self.actor.size if self.actor is not None else 0)
        X = SX.sym("X", n, B * (T + 1))
        U = SX.sym("U", m, B * T)
        Sc = SX.sym("Sc", max(self.critic.n_state, 1), B * (T + 1))
        Sa = SX.sym("Sa", max(self.actor.n_state, 1) if self.actor is not None else 1,
                    B * (T + 1))
        N, scale = B * T, self.gradient_scale
        v_rows, dq_rows, g_sum = [], [], None
        XS, XA = [], []  # each sample's (network input, network state), critic and actor
        for b in range(B):
            col = b * (T + 1)
            g_end = fn["critic"](wc, X[:, col + T], Sc[:, col + T])[0]
            g, direct, back = [None] * T, [None] * T, [None] * T
            g_next = g_end
            for t in range(T - 1, -1, -1):
                g[t], direct[t], back[t], dq = fn["prep"](
                    wc, wa, X[:, col + t], U[:, b * T + t], Sc[:, col + t], Sa[:, col + t],
                    g_next)
                g_next = g[t]
                if self.actor is not None:
                    dq_rows.append(dq / N)
                    XA.append((X[:, col + t], Sa[:, col + t]))
            p = g_end
            for t in range(T - 1, -1, -1):  # VGL(lambda) targets, backwards from G(x_T)
                target, p = fn["target"](direct[t], back[t], p, g[t])
                v_rows.append((g[t] - target) / scale / scale / N)
                XS.append((X[:, col + t], Sc[:, col + t]))
            part = g[0]
            for t in range(1, T):
                part = part + g[t]
            g_sum = part if g_sum is None else g_sum + part
        # weight gradients: one vector-Jacobian product per sample (its network inputs held),
        # summed from the last step back (the order that keeps the fewest values alive)
        grad_c = None
        for (x_k, s_k), v_k in zip(XS, v_rows, strict=True):
            term = fn["vjp_c"](wc, x_k, s_k, v_k)
            grad_c = term if grad_c is None else grad_c + term
        outs = [wc - self.config.lr_critic * grad_c]
        if self.actor is not None:
            grad_a = None
            for (x_k, s_k), dq_k in zip(XA, dq_rows, strict=True):
                term = fn["vjp_a"](wa, x_k, s_k, dq_k)
                grad_a = term if grad_a is None else grad_a + term
            outs.append(wa - self.config.lr_actor * grad_a)
        else:
            outs.append(wa)
        outs.append(g_sum / N)
        return ca.Function("learn", [wc, wa, X, U, Sc, Sa], outs)

    def _build(self, cse: bool) -> ca.Function:
        n, m = self.model.n, self.model.m
        T, B = self.horizon, self.batch
        fn = self._functions()
        learn = self._learn(fn)
        wc = SX.sym("wc", self.critic.size)
        wa = SX.sym("wa", self.actor.size if self.actor is not None else 0)
        x0 = SX.sym("x0", n, B)
        dist = SX.sym("dist", m)
        nsc = max(self.critic.n_state, 1)
        nsa = max(self.actor.n_state, 1) if self.actor is not None else 1
        xs, us, scs, sas = [], [], [], []
        for b in range(B):  # the rollout; every network state starts at zero
            x, sc, sa = x0[:, b], SX.zeros(nsc), SX.zeros(nsa)
            xs.append(x)
            scs.append(sc)
            sas.append(sa)
            for _ in range(T):
                x, u, sc, sa = fn["step"](wc, wa, x, sc, sa, dist)
                xs.append(x)
                us.append(u)
                scs.append(sc)
                sas.append(sa)
        X, U = ca.horzcat(*xs), ca.horzcat(*us)
        wc_new, wa_new, grad_mean = learn(wc, wa, X, U, ca.horzcat(*scs), ca.horzcat(*sas))
        if isinstance(self.task, RobotTracking):  # the error is trajectory 0's, steps 1..T
            err = X[:, 1:T + 1]
        else:
            err = ca.horzcat(*[X[:, b * (T + 1) + 1:(b + 1) * (T + 1)] for b in range(B)])
        mse = ca.sum1(ca.sum2(err * err)) / (err.numel())
        return ca.Function("vgl_iteration", [wc, wa, x0, dist],
                           [wc_new, wa_new, mse, grad_mean, ca.vec(X), ca.vec(U)],
                           ["wc", "wa", "x0", "dist"],
                           ["wc_new", "wa_new", "mse", "gradient", "X", "U"], {"cse": cse})

    # numeric ---------------------------------------------------------------------------------
    def iteration(self, wc: np.ndarray, wa: np.ndarray, x0: np.ndarray,
                  dist: np.ndarray) -> dict[str, np.ndarray]:
        """One learning iteration of every run.

        Parameters
        ----------
        wc, wa : flat weights ``(R, P_c)``, ``(R, P_a)`` (``P_a = 0`` without an actor).
        x0 : initial states ``(R, B, n)``.
        dist : per-run disturbances ``(R, m)`` (zeros where the task has none).

        Returns
        -------
        dict with ``wc``, ``wa`` (updated weights, every run), ``mse`` ``(R,)``, ``gradient``
        ``(R, n)``, ``x`` ``(R, B, T + 1, n)``, ``u`` ``(R, B, T, m)``.

        Examples
        --------
        >>> from toolbox.vgl import make_agent, tasks
        >>> agent = make_agent("vgl", tasks.make("diffdrive"), runs=2, net="mlp", horizon=3)
        >>> eng = CasadiEngine(agent)
        >>> x0 = agent.task.reset(2, 1, torch.Generator()).numpy()
        >>> out = eng.iteration(flatten(agent.params["critic"]), flatten(agent.params["actor"]),
        ...                     x0, np.zeros((2, 2)))
        >>> out["x"].shape, out["wc"].shape
        ((2, 1, 4, 2), (2, 32))
        """
        R, T, B, n, m = self.runs, self.horizon, self.batch, self.model.n, self.model.m
        x0_cols = x0.reshape(R * B, n).T  # (n, B) per run, the runs side by side
        res = self.mapped(wc.T, wa.T if wa.size else np.zeros((0, R)), x0_cols, dist.T)
        wc_new, wa_new, mse, grad, xs, us = (np.array(r) for r in res)
        return {"wc": wc_new.T.reshape(R, -1), "wa": wa_new.T.reshape(R, -1),
                "mse": mse.reshape(R), "gradient": grad.T.reshape(R, n),
                "x": xs.T.reshape(R, B, T + 1, n), "u": us.T.reshape(R, B, T, m)}


def train(agent: Any, iterations: int, *, seed: int = 0, show: bool | None = None,
          engine: CasadiEngine | None = None, parallelization: str = "serial",
          threads: int = 1) -> TrainResult:
    """:func:`toolbox.vgl.common.train` on the CasADi engine: same protocol, same random stream,
    same divergence rule, same :class:`~toolbox.vgl.common.TrainResult`; the trained weights,
    divergence flags and iteration count are written back into ``agent``.

    Parameters
    ----------
    agent : a torch agent of a supported algorithm (its weights are the starting point).
    iterations : learning iterations.
    seed : seeds the initial states and disturbances as in the torch engine.
    show : progress bar (``None``: when interactive).
    engine : a :class:`CasadiEngine` already built for this agent (built here if ``None``, and
        then the build counts in the result's ``wall_s``).
    parallelization, threads : how the runs are mapped (see :class:`CasadiEngine`).

    Examples
    --------
    >>> from toolbox.vgl import make_agent, tasks
    >>> from toolbox.vgl.common import train as torch_train
    >>> a = make_agent("snvgl", tasks.make("diffdrive"), runs=2, seed=1, horizon=8)
    >>> b = make_agent("snvgl", tasks.make("diffdrive"), runs=2, seed=1, horizon=8)
    >>> ra, rb = torch_train(a, 3, seed=4), train(b, 3, seed=4)
    >>> bool(np.allclose(ra.mse, rb.mse, rtol=1e-10, atol=0))
    True
    """
    if isinstance(iterations, bool) or not isinstance(iterations, int) or iterations < 1:
        raise ValueError(f"iterations={iterations!r} is not allowed; allowed: an integer >= 1")
    start = time.perf_counter()
    engine = engine or CasadiEngine(agent, parallelization=parallelization, threads=threads)
    config, task = agent.config, agent.task
    R, n, m = agent.runs, task.n, task.m
    has_actor = engine.actor is not None
    gen = torch.Generator().manual_seed(int(seed) + 7919)
    wc = flatten(agent.params["critic"])
    wa = flatten(agent.params["actor"]) if has_actor else np.zeros((R, 0))
    wc0 = flatten(agent.initial["critic"])
    wa0 = flatten(agent.initial["actor"]) if has_actor else np.zeros((R, 0))
    active = agent.active.numpy().copy()
    diverged_at = agent.diverged_at.numpy().copy()
    mse = np.full((R, iterations), np.nan)
    grads = np.full((iterations, R, n), np.nan)
    first = last = None
    base = agent.iterations_done
    for it in progress(range(iterations), desc=f"{type(agent).__name__} (casadi)",
                       total=iterations, unit="iteration", enabled=show):
        x0 = task.reset(R, config.batch, gen).numpy()
        dist = getattr(task, "disturbance", None)
        dist = np.zeros((R, m)) if dist is None else dist.numpy().reshape(R, m)
        out = engine.iteration(wc, wa, x0, dist)
        wc = np.where(active[:, None], out["wc"], wc)
        wa = np.where(active[:, None], out["wa"], wa)
        err = out["mse"]
        healthy = np.all(np.abs(wc) < EXPLODED, axis=1) & np.all(np.abs(wa) < EXPLODED, axis=1)
        bad = active & ~(healthy & np.isfinite(err) & (err < MSE_EXPLODED))
        if bad.any():
            wc[bad], wa[bad] = wc0[bad], wa0[bad]
            diverged_at[bad] = base + it
            active &= ~bad
        mse[:, it] = np.where(active, err, np.nan)
        grads[it] = np.where(active[:, None], out["gradient"], np.nan)
        if it == 0:
            first = {"x": out["x"].copy(), "u": out["u"].copy()}
        last = out
    wall = time.perf_counter() - start
    state = {"critic": unflatten(wc, agent.params["critic"])}
    if has_actor:
        state["actor"] = unflatten(wa, agent.params["actor"])
    agent.load_state_dict(state)
    agent.active = torch.from_numpy(active.copy())
    agent.diverged_at = torch.from_numpy(diverged_at.copy())
    agent.iterations_done = base + iterations
    return TrainResult(mse, grads, diverged_at.copy(), first,
                       {"x": last["x"].copy(), "u": last["u"].copy()}, wall)
