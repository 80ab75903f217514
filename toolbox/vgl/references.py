"""Reference trackers the value-gradient learners are measured against (robot velocity tracking).

* :func:`computed_torque`: inverse dynamics with the true model (friction, Coriolis terms and,
  by default, each run's disturbance): the torques that make the error decay as
  ``e_dot = -k e``, clipped to the actuator bounds;
* :func:`lqr`: the discounted LQR (``control.dlqr``) on the velocity dynamics linearised at the
  reference (the exact RK4 Jacobians there), with the feed-forward torque that holds the
  reference, for the task's own ``Q``, ``R`` and the learners' ``gamma``.

Both are controllers ``u = c(x)`` on the error ``x``; :func:`rollout` runs one on the task from
the same initial states and disturbances the learners see (same seed).

Examples
--------
>>> from toolbox.vgl import tasks
>>> task = tasks.make("diffdrive")
>>> out = rollout(task, computed_torque(task), runs=2, steps=100, seed=0)
>>> 0.2 < out["mse"] < 0.25
True
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import control
import numpy as np
import torch

from toolbox.adp.common import check_fraction, check_positive
from toolbox.models import diffdrive
from toolbox.vgl.common import DTYPE, Trajectory, trajectory_mse

Controller = Callable[[torch.Tensor], torch.Tensor]


def _fit(hold: np.ndarray, demand: np.ndarray, bound: float) -> np.ndarray:
    """Largest ``s`` in ``[0, 1]`` per sample with ``|hold + s demand| <= bound`` (the direction
    of the demanded acceleration is kept when the torques saturate)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        room = np.where(demand > 0, bound - hold, -bound - hold) / demand
    room = np.where(np.abs(demand) > 0, room, np.inf)
    return np.clip(room.min(-1, keepdims=True), 0.0, 1.0)


def computed_torque(task: Any, gain: float = 10.0, *,
                    compensate_disturbance: bool = True) -> Controller:
    """Inverse-dynamics tracker with the true model: ``tau = B^-1 (M (-gain e) + V v + F(v))``.

    Parameters
    ----------
    task : a :class:`~toolbox.vgl.tasks.RobotTracking`.
    gain : error decay rate ``k`` (1/s) of ``e_dot = -k e``. Where the torques would exceed
        the bounds, the demanded acceleration is scaled down (its direction kept), so a large
        gain approaches the time-optimal response.
    compensate_disturbance : also cancel each run's disturbance (read at call time, after
        :meth:`~toolbox.vgl.tasks.RobotTracking.reset`).

    Examples
    --------
    >>> from toolbox.vgl import tasks
    >>> task = tasks.make("diffdrive")
    >>> _ = task.reset(1, 1, torch.Generator())
    >>> computed_torque(task)(torch.zeros(1, 1, 2, dtype=DTYPE)).abs().max().item() < 0.1
    True
    """
    check_positive("gain", gain)

    def control_law(x: torch.Tensor) -> torch.Tensor:
        e = x.detach().numpy()
        dist = task.disturbance.numpy() if compensate_disturbance and task.disturbance is not None \
            else None
        v = e + task.ref.numpy()
        hold = diffdrive.holding_torque(v, np.zeros_like(e), task.p, dist)
        demand = diffdrive.holding_torque(v, -gain * e, task.p, dist) - hold
        return task.clip(torch.from_numpy(hold + _fit(hold, demand, task.u_max) * demand))

    return control_law


def lqr_gain(task: Any, gamma: float = 0.99) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(K, P, u_ss)``: the discounted LQR of the velocity dynamics linearised at the reference.

    ``A, B`` are the exact RK4 Jacobians at zero error and the holding torque ``u_ss``;
    ``control.dlqr(sqrt(gamma) A, sqrt(gamma) B, Q, R)`` gives the gain of
    ``min sum gamma^t (x'Qx + du'R du)``.

    Examples
    --------
    >>> from toolbox.vgl import tasks
    >>> k, p, u_ss = lqr_gain(tasks.make("diffdrive"))
    >>> k.shape, bool(np.all(np.linalg.eigvalsh(p) > 0))
    ((2, 2), True)
    """
    check_fraction("gamma", gamma, low_open=True)
    ref = task.ref.numpy()
    u_ss = diffdrive.holding_torque(ref, np.zeros(2), task.p)
    zero = torch.zeros(1, 1, 2, dtype=DTYPE)
    f_x, f_u = task.jacobians(zero, torch.from_numpy(u_ss).reshape(1, 1, 2))
    a, b = f_x[0, 0].numpy(), f_u[0, 0].numpy()
    s = np.sqrt(gamma)
    k, p, _ = control.dlqr(s * a, s * b, task.Q.numpy(), task.R.numpy())
    return np.asarray(k), np.asarray(p), u_ss


def lqr(task: Any, gamma: float = 0.99) -> Controller:
    """LQR tracker ``u = u_ss - K e`` (see :func:`lqr_gain`), clipped to the bounds.

    Examples
    --------
    >>> from toolbox.vgl import tasks
    >>> task = tasks.make("diffdrive")
    >>> lqr(task)(torch.zeros(1, 1, 2, dtype=DTYPE)).shape
    torch.Size([1, 1, 2])
    """
    k, _, u_ss = lqr_gain(task, gamma)
    k_t, u_t = torch.tensor(k, dtype=DTYPE), torch.tensor(u_ss, dtype=DTYPE)

    def control_law(x: torch.Tensor) -> torch.Tensor:
        return task.clip(u_t - x @ k_t.T)

    return control_law


def rollout(task: Any, controller: Controller, *, runs: int, steps: int = 100, seed: int = 0,
            batch: int = 1) -> dict[str, Any]:
    """Run ``controller`` on ``task`` for ``steps`` steps from the learners' initial states
    (same ``seed``, so the same disturbances); return the trajectory and its MSE.

    Returns
    -------
    dict with ``trajectory`` (:class:`~toolbox.vgl.common.Trajectory`), ``mse_per_run`` and
    ``mse`` (their mean).

    Examples
    --------
    >>> from toolbox.vgl import tasks
    >>> task = tasks.make("diffdrive")
    >>> rollout(task, lqr(task), runs=3, steps=10)["trajectory"].u.shape
    torch.Size([3, 1, 10, 2])
    """
    check_positive("runs", runs, integer=True)
    check_positive("steps", steps, integer=True)
    gen = torch.Generator().manual_seed(int(seed) + 7919)
    x = task.reset(runs, batch, gen)
    xs, us = [x], []
    with torch.no_grad():
        for _ in range(steps):
            u = controller(x)
            x = task.advance(x, u)
            us.append(u)
            xs.append(x)
    traj = Trajectory(torch.stack(xs, 2), torch.stack(us, 2), {})
    per_run = trajectory_mse(task, traj)
    return {"trajectory": traj, "mse_per_run": per_run.tolist(), "mse": float(per_run.mean())}
