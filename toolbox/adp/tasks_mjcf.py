"""The MuJoCo twin of the cart-pole (``mjcf/cartpole.xml``) as a batched balancing task.

Same task as :class:`toolbox.adp.tasks.CartPole` -- the Si & Wang failure signal
(``|theta| > 12 deg`` or ``|x| > 2.4 m``), reinforcement -1 at failure and 0 otherwise,
``F = 10 sign(u)`` N (or ``10 u``), the same initial-state draws and observation scaling -- but
each 0.02 s control period is two MuJoCo RK4 steps of 0.01 s of the compiled MJCF model, for all
``R`` runs at once through :func:`mujoco.rollout.rollout` (one ``MjData``, the batch loop in C).
The state tensor is MuJoCo's ``[qpos, qvel]`` = ``[x, theta, x_dot, theta_dot]``, the analytic
twin's order.

Differences from the analytic twin (``docs/plants.md`` section 1): MuJoCo's cart friction is a
``frictionloss`` constraint (a regularised Coulomb force, soft near zero velocity) rather than
``mu_c sgn(x_dot)``, and the integrator is RK4 at 0.01 s rather than Euler at 0.02 s; the
trajectories agree to the tolerance measured in ``tests/test_adp_plants.py``.

Examples
--------
>>> task = MjcfCartPole()
>>> x = torch.zeros(2, 4, dtype=torch.float64)
>>> x_next = task.step(x, torch.tensor([[1.0], [-1.0]], dtype=torch.float64))
>>> bool(x_next[0, 2] > 0 > x_next[1, 2])
True
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import mujoco
import numpy as np
import torch
from mujoco import rollout

from toolbox.adp.cartpole_task import CartPole
from toolbox.adp.common import DTYPE
from toolbox.sim.loading import load_model


@dataclass
class MjcfCartPole(CartPole):
    """Si & Wang cart-pole balancing on the MJCF twin, batched (see the module docstring).

    Attributes
    ----------
    params, binary, init_angle, redraw, obs_scale : as :class:`toolbox.adp.tasks.CartPole`
        (``params`` are written into the MJCF model before it is compiled).
    integrator : unused (MuJoCo's RK4 from the MJCF file); kept for the parent's interface.

    Examples
    --------
    >>> MjcfCartPole().substeps
    2
    """

    name: str = "mjcf:cartpole"

    def __post_init__(self) -> None:
        self.model = load_model("cartpole", **dataclasses.asdict(self.params))
        self.data = mujoco.MjData(self.model)
        ratio = self.params.dt / self.model.opt.timestep
        self.substeps = round(ratio)
        if self.substeps < 1 or not math.isclose(ratio, self.substeps, rel_tol=1e-9):
            raise ValueError(f"params.dt={self.params.dt!r} is not a multiple of the MJCF "
                             f"timestep {self.model.opt.timestep}; allowed: k * "
                             f"{self.model.opt.timestep}")
        self._spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
        self._nstate = mujoco.mj_stateSize(self.model, self._spec)
        self._base = np.empty(self._nstate)
        mujoco.mj_getState(self.model, self.data, self._base, self._spec)
        self._qpos = 1  # full-physics state: [time, qpos, qvel, act, ...]
        self._qvel = 1 + self.model.nq

    def step(self, x: torch.Tensor, command: torch.Tensor) -> torch.Tensor:
        """One control period: ``substeps`` MuJoCo steps with the force held, every run."""
        runs = x.shape[0]
        start = np.tile(self._base, (runs, 1))
        xs = x.detach().numpy()
        start[:, self._qpos:self._qpos + self.model.nq] = xs[:, :self.model.nq]
        start[:, self._qvel:self._qvel + self.model.nv] = xs[:, self.model.nq:]
        force = self.params.force_max * command.detach().numpy()[:, :1]
        ctrl = np.repeat(force[:, None, :], self.substeps, axis=1)
        state, _ = rollout.rollout(self.model, self.data, start, ctrl, nstep=self.substeps)
        last = state[:, -1]
        out = np.concatenate([last[:, self._qpos:self._qpos + self.model.nq],
                              last[:, self._qvel:self._qvel + self.model.nv]], axis=1)
        return torch.as_tensor(out, dtype=DTYPE)

