"""MuJoCo closed loop with an LQR designed on a plant's analytic twin.

The controller is the discrete LQR of the exact zero-order-hold discretisation (at MuJoCo's step
``h``) of the twin's continuous linearisation, with stage cost ``h (x'Qx + u'Ru) / 2`` and the
twin's ``lqr_weights``; its Riccati value ``x0' P x0 / 2`` predicts the rollout's cost.
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import mujoco
import numpy as np

from toolbox.progress import progress
from toolbox.sim.loading import load_model, twin


@dataclass
class Rollout:
    """What a closed-loop run measured.

    Attributes
    ----------
    times, states, inputs : the trajectory (states ``[qpos, qvel]``).
    cost : accumulated stage cost.  predicted : Riccati value ``x0' P x0 / 2``.
    saturated : steps where the LQR asked for more than the actuator range (MuJoCo clamps).
    """

    times: np.ndarray
    states: np.ndarray
    inputs: np.ndarray
    cost: float
    predicted: float
    saturated: int


def initial_state(plant: str, seed: int, angle_deg: float = 5.0) -> np.ndarray:
    """A seeded perturbation: the first joint tilted by +/-``angle_deg`` for the pendulums,
    random storey drifts up to 1 cm for the building.

    Examples
    --------
    >>> float(np.degrees(abs(initial_state("cartpole", 0)[1])))
    5.0
    """
    model = load_model(plant)
    rng = np.random.default_rng(seed)
    x0 = np.zeros(2 * model.nv)
    if plant == "building":
        x0[:model.nq] = rng.uniform(-0.01, 0.01, model.nq) * np.tile([1, 1, 1 / 15], model.nq // 3)
    else:
        x0[1] = np.radians(angle_deg) * rng.choice([-1.0, 1.0])
    return x0


def lqr_rollout(plant: str, x0: np.ndarray, seconds: float) -> Rollout:
    """Run the twin-designed LQR on the MuJoCo model of ``plant`` for ``seconds``.

    Examples
    --------
    >>> run = lqr_rollout("cartpole", initial_state("cartpole", 0), 5.0)
    >>> abs(run.cost / run.predicted - 1) < 0.02
    True
    """
    module = twin(plant)
    if module is None or not hasattr(module, "lqr_weights"):
        raise ValueError(f"plant {plant!r} has no LQR design; --controller lqr works for "
                         "cartpole, triple_pendulum, building")
    if not (np.isfinite(seconds) and 0 < seconds <= 600):
        raise ValueError(f"--seconds {seconds!r} must be in (0, 600]")
    model = load_model(plant)
    h = float(model.opt.timestep)
    lin = module.linearize()
    q, r = module.lqr_weights()
    sampled = control.c2d(control.ss(lin.A, lin.B, np.eye(lin.nstates), 0), h, method="zoh")
    gain, riccati, _ = control.dlqr(sampled.A, sampled.B, h * q, h * r, method="scipy")
    data = mujoco.MjData(model)
    data.qpos[:], data.qvel[:] = x0[:model.nq], x0[model.nq:]
    lo, hi = model.actuator_ctrlrange.T
    steps = round(seconds / h)
    states, inputs, cost, saturated = [x0.copy()], [], 0.0, 0
    for _ in progress(range(steps), desc=f"{plant} LQR", unit="step"):
        x = np.r_[data.qpos, data.qvel]
        u = -gain @ x
        saturated += int(np.any((u < lo) | (u > hi)))
        cost += 0.5 * h * float(x @ q @ x + u @ r @ u)
        data.ctrl[:] = u
        mujoco.mj_step(model, data)
        states.append(np.r_[data.qpos, data.qvel])
        inputs.append(u)
    return Rollout(np.arange(steps + 1) * h, np.array(states), np.array(inputs), cost,
                   0.5 * float(x0 @ riccati @ x0), saturated)
