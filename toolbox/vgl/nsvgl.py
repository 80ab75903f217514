"""NSVGL(lambda) (paper VI): two value-gradient critics, one-step and n-step, trained online.

Two critics and an actor learn at every time step (no trajectory batch, no eligibility-trace
matrix; only a window of the last ``n_steps`` transitions is kept):

* ``CN(0)``, ``G0(x)``: DHP's one-step target at ``x_t``,
  ``G0'_t = D_t + gamma M_t' G0(x_{t+1})`` with ``D_t = U_x + A_x' U_u`` and the closed-loop
  Jacobian ``M_t = F_x + F_u A_x`` (row = output);
* ``CN(lambda)``, ``Gl(x)``: the truncated n-step lambda-target of the oldest state in the window,
  applied with an ``n_steps`` delay: from ``p = Gl(x_{t+1})`` backwards over the window
  ``G'_s = D_s + gamma M_s' p``, ``p = lambda G'_s + (1 - lambda) Gl(x_s)``; at the end of a
  trajectory the window is flushed with ever shorter windows;
* the actor descends ``U_u + gamma F_u' [(1 - lambda) G0(x_{t+1}) + lambda Gl(x_{t+1})]``: trained
  through both critics, the two paths weighted by ``lambda``.

Examples
--------
>>> from toolbox.vgl import tasks
>>> from toolbox.vgl.common import train
>>> agent = NSVGL(NSVGLConfig(net="linear", horizon=5), tasks.make("lq"), runs=2, seed=0)
>>> train(agent, 2).mse.shape
(2, 2)
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import partial
from typing import Any, ClassVar

from toolbox.vgl.common import ActorCritic, jacobian_rows, rmatvec, sum_all, utility_grads
from toolbox.vgl.vgl import VGLConfig
from toolbox.xp import Namespace


@dataclass(frozen=True)
class NSVGLConfig(VGLConfig):
    """Settings of NSVGL(lambda): those of :class:`~toolbox.vgl.vgl.VGLConfig` and ``n_steps``.

    Attributes
    ----------
    n_steps : length of the n-step window of ``CN(lambda)`` (its update delay).

    Examples
    --------
    >>> NSVGLConfig().n_steps
    10
    """

    n_steps: int = 10


class NSVGL(ActorCritic):
    """``R`` independent NSVGL(lambda) learners (critics ``critic0``, ``critic_lambda``, actor).

    The control and the actor's output are :class:`~toolbox.vgl.common.ActorCritic`'s. The
    window is one array per run, ``n_steps`` slots of one :meth:`entry` each (the newest last).

    Examples
    --------
    >>> from toolbox.vgl import tasks
    >>> sorted(NSVGL(NSVGLConfig(), tasks.make("diffdrive"), runs=2).params)
    ['actor', 'critic0', 'critic_lambda']
    """

    rates: ClassVar[dict[str, str]] = {"critic0": "lr_critic", "critic_lambda": "lr_critic", "actor": "lr_actor"}

    def __init__(self, config: Any, task: Any, runs: int = 1, seed: int = 0) -> None:
        self._setup(config, task, runs, seed,
                    {"critic0": task.n, "critic_lambda": task.n, "actor": task.m})

    # --- a window entry: (x, Gl's state, D, M) -----------------------------------------------
    @property
    def entry_width(self) -> int:
        """Columns of one window entry: ``x``, ``critic_lambda``'s state, ``D``, ``M``'s rows.

        Examples
        --------
        >>> from toolbox.vgl import tasks
        >>> NSVGL(NSVGLConfig(net="tsrnf"), tasks.make("diffdrive")).entry_width
        14
        """
        n = self.task.n
        return 2 * n + self.state_size("critic_lambda") + n * n

    def entry(self, ns: Namespace, plant: Any, x: Any, u: Any, s_lambda: Any, s_actor: Any,
              w_actor: Any) -> tuple:
        """What step ``t`` puts in the window, and the actor's ``U_u``, ``F_u`` rows: ``D_t =
        U_x + A_x' U_u`` and the closed-loop Jacobian ``M_t = F_x + F_u A_x`` (row = output)."""
        f_x, f_u = plant.jacobians(ns, x, u)
        u_x, u_u = utility_grads(ns, self.task, x, u)
        a_x = jacobian_rows(ns, self.actor_out(ns, w_actor, x, s_actor)[0], x)
        d = u_x + rmatvec(ns, a_x, u_u)
        m = [f_x[i] + rmatvec(ns, a_x, f_u[i]) for i in range(len(f_x))]
        return (ns.cat([x, s_lambda, d, *m]), u_u, *f_u)

    def _parts(self, ns: Namespace, e: Any) -> tuple[Any, Any, Any, list]:
        n, ks = self.task.n, self.state_size("critic_lambda")
        m = [ns.cols(e, 2 * n + ks + i * n, 2 * n + ks + (i + 1) * n) for i in range(n)]
        return ns.cols(e, 0, n), ns.cols(e, n, n + ks), ns.cols(e, n + ks, 2 * n + ks), m

    def _slot(self, ns: Namespace, window: Any, k: int) -> tuple[Any, Any, Any, list]:
        width = self.entry_width
        return self._parts(ns, ns.cols(window, k * width, (k + 1) * width))

    def window_target(self, ns: Namespace, plant: Any, w_lambda: Any, window: Any, x_end: Any,
                      s_end: Any, first: int = 0) -> tuple:
        """The truncated lambda-target of slot ``first`` (the window's oldest entry),
        bootstrapped by ``Gl(x_end)``: backwards over the slots ``G'_s = D_s + gamma M_s' p``,
        ``p = lambda G'_s + (1 - lambda) Gl(x_s)``; and that slot's ``x`` and state."""
        c = self.config
        p = self.critic_out(ns, "critic_lambda", w_lambda, x_end, s_end)[0]
        for k in range(c.n_steps - 1, first - 1, -1):
            x, state, d, m = self._slot(ns, window, k)
            target = d + c.gamma * rmatvec(ns, m, p)
            if k > first:
                p = c.lam * target + (1 - c.lam) * self.critic_out(
                    ns, "critic_lambda", w_lambda, x, state)[0]
        x, state, _, _ = self._slot(ns, window, first)
        return target, x, state

    def critic_gradient(self, ns: Namespace, plant: Any, w: Any, x: Any, state: Any,
                        target: Any, name: str) -> tuple:
        """``lr_critic`` times the weight gradient of critic ``name``'s loss
        ``1/2 |(G - G') / s|^2`` at ``x`` (mean over the batch; the target an input, held)."""
        err = (self.critic_out(ns, name, w, x, state)[0] - target) / self.gradient_scale
        loss = 0.5 * sum_all(ns, err * err) / x.shape[-2]
        return (self.config.lr_critic * ns.gradient(loss, w),)

    def actor_gradient(self, ns: Namespace, plant: Any, w: Any, x: Any, state: Any,
                       dq_du: Any) -> tuple:
        """``lr_actor`` times the weight gradient of ``u . dQ/du`` (``dQ/du`` held)."""
        loss = sum_all(ns, self.actor_out(ns, w, x, state)[0] * dq_du) / x.shape[-2]
        return (self.config.lr_actor * ns.gradient(loss, w),)

    # --- one online step ----------------------------------------------------------------------
    def online_step(self, ns: Namespace, plant: Any, x: Any, s0: Any, s_lambda: Any,
                    s_actor: Any, w0: Any, w_lambda: Any, w_actor: Any, window: Any, g_sum: Any,
                    full: Any, disturbance: Any) -> tuple:
        """Step ``t``: act, advance the plant, then the three updates (``CN(0)``, the actor,
        ``CN(lambda)`` on the window's oldest entry once the window is ``full``)."""
        c = self.config
        u, n0, n_lambda, n_actor = plant.held(self._act, x, s0, s_lambda, s_actor, w0, w_lambda,
                                              w_actor)
        x_next = plant.advance(ns, x, u, disturbance)
        g0_next, gl_next = plant.held(self._next_values, x_next, n0, n_lambda, w0, w_lambda)
        entry, u_u, *f_u = plant.held(self.entry, x, u, s_lambda, s_actor, w_actor)
        g0 = self.critic_out(ns, "critic0", w0, x, s0)[0]
        _, _, d, m = self._parts(ns, entry)
        target0 = d + c.gamma * rmatvec(ns, m, g0_next)
        step0, = plant.held(partial(self.critic_gradient, name="critic0"), w0, x, s0, target0)
        dq_du = u_u + c.gamma * rmatvec(ns, f_u, (1 - c.lam) * g0_next + c.lam * gl_next)
        step_actor, = plant.held(self.actor_gradient, w_actor, x, s_actor, dq_du)
        width = self.entry_width
        window = entry if c.n_steps == 1 else ns.cat([ns.cols(window, width, c.n_steps * width),
                                                      entry])
        target, x_old, s_old = plant.held(self.window_target, w_lambda, window, x_next, n_lambda)
        step_lambda, = plant.held(partial(self.critic_gradient, name="critic_lambda"), w_lambda,
                                  x_old, s_old, target)
        return (x_next, n0, n_lambda, n_actor, w0 - step0, w_lambda - full * step_lambda,
                w_actor - step_actor, window, g_sum + ns.sum_rows(g0), x, u)

    def _act(self, ns: Namespace, plant: Any, x: Any, s0: Any, s_lambda: Any, s_actor: Any,
             w0: Any, w_lambda: Any, w_actor: Any) -> tuple:
        w = {"critic0": w0, "critic_lambda": w_lambda, "actor": w_actor}
        u, nxt = self.control(ns, plant, w, x,
                              {"critic0": s0, "critic_lambda": s_lambda, "actor": s_actor})
        return u, nxt["critic0"], nxt["critic_lambda"], nxt["actor"]

    def _next_values(self, ns: Namespace, plant: Any, x: Any, s0: Any, s_lambda: Any, w0: Any,
                     w_lambda: Any) -> tuple:
        return (self.critic_out(ns, "critic0", w0, x, s0)[0],
                self.critic_out(ns, "critic_lambda", w_lambda, x, s_lambda)[0])

    def flush_step(self, ns: Namespace, plant: Any, w_lambda: Any, window: Any, x_end: Any,
                   s_end: Any, first: int) -> tuple:
        """At the end of a trajectory: the update of ``CN(lambda)`` on slot ``first`` with the
        shorter window ``first .. n_steps - 1`` bootstrapped by ``Gl(x_T)``."""
        target, x, state = plant.held(partial(self.window_target, first=first), w_lambda,
                                      window, x_end, s_end)
        step, = plant.held(partial(self.critic_gradient, name="critic_lambda"), w_lambda, x,
                           state, target)
        return (w_lambda - step,)

    def program(self, run: Any, w: dict[str, Any], x0: Any, disturbance: Any) -> dict[str, Any]:
        """One trajectory of ``horizon`` steps with the three online updates at every step, then
        the flush of the window (:meth:`flush_step`, ever shorter windows)."""
        c = self.config
        steps, n_steps = c.horizon, c.n_steps
        states = tuple(run.zeros(x0, self.state_size(n)) for n in self.names)
        carry = (x0, *states, w["critic0"], w["critic_lambda"], w["actor"],
                 run.zeros(x0, n_steps * self.entry_width), run.zeros(w["critic0"], self.task.n))
        full = run.sequence([[[1.0 if t >= n_steps - 1 else 0.0]] for t in range(steps)])
        carry, (xs, us) = run.fold(self.online_step, carry, (full,), (disturbance,), steps)
        x_last, _, s_lambda, _, w0, w_lambda, w_actor, window, g_sum = carry
        for first in range(n_steps - min(steps, n_steps - 1), n_steps):
            w_lambda, = run.call(partial(self.flush_step, first=first), w_lambda, window, x_last,
                                 s_lambda)
        return {"weights": {"critic0": w0, "critic_lambda": w_lambda, "actor": w_actor},
                "x": xs, "x_last": x_last, "u": us, "gradient": g_sum / (x0.shape[-2] * steps)}
