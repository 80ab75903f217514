"""The differential-drive robot tracking the circle reference: the torch twin of the VGL task.

:class:`RobotTracking` (state: the velocity tracking error, control: the wheel torques, RK4 at
0.01 s on the equations of :mod:`toolbox.models.diffdrive`), the reference it tracks and its
friction level ``rho``. The MJCF twin (:mod:`toolbox.vgl.mjcf_task`) extends it; both are made by
:func:`toolbox.vgl.tasks.make`.

Examples
--------
>>> task = RobotTracking(rho=0.001)
>>> task.step(torch.zeros(1, 1, 2, dtype=DTYPE), torch.zeros(1, 1, 2, dtype=DTYPE)).shape
torch.Size([1, 1, 2])
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import torch

from toolbox.base import DTYPE
from toolbox.models import diffdrive
from toolbox.vgl.task_base import Task
from toolbox.xp import TORCH, Namespace

#: the circle reference: forward speed (m/s) and the yaw rate that makes the centre of mass draw
#: a circle of 0.93 m diameter (the axle centre runs on radius sqrt(0.465^2 - d^2)).
REFERENCE_SPEED = 0.5
CIRCLE_DIAMETER = 0.93
REFERENCE_RATE = REFERENCE_SPEED / math.sqrt((CIRCLE_DIAMETER / 2) ** 2 - diffdrive.DEFAULT.d ** 2)



def _robot_params(rho: float) -> diffdrive.DiffDriveParams:
    nominal = diffdrive.DEFAULT
    return diffdrive.params(F_v=rho * nominal.F_v, F_d=rho * nominal.F_d)


def check_rho(rho: float) -> float:
    """Refuse a friction/disturbance level outside ``[0, 10]``.

    Examples
    --------
    >>> check_rho(-1.0)
    Traceback (most recent call last):
    ...
    ValueError: rho=-1.0 is not allowed; allowed: a number in [0, 10] (1 = the nominal friction)
    """
    ok = isinstance(rho, (int, float)) and not isinstance(rho, bool) and math.isfinite(rho)
    if not ok or not 0 <= rho <= 10:
        raise ValueError(f"rho={rho!r} is not allowed; allowed: a number in [0, 10] "
                         "(1 = the nominal friction)")
    return float(rho)


@dataclass
class RobotTracking(Task):
    """Velocity tracking of the circle reference by the differential-drive robot (torch twin).

    State: the tracking error ``x = [v - v_r, omega - omega_r]`` for the constant reference
    ``(v_r, omega_r)`` that draws the 0.93 m circle; control: the wheel torques
    ``[tau_R, tau_L]`` (N m, bounded by ``torque_max``); RK4 at 0.01 s on the Fierro & Lewis
    velocity dynamics of :mod:`toolbox.models.diffdrive` (the pose does not feed back).

    ``rho`` is the friction/disturbance level: viscous and Coulomb wheel friction are ``rho``
    times the nominal ``F_v = 0.5``, ``F_d = 0.8``, and every run gets its own constant wheel-torque
    disturbance drawn uniformly in ``[-rho F_d, rho F_d]`` per wheel (at :meth:`reset`). The
    learner's model Jacobians come from the same equations; the disturbance is not modelled (it is
    additive, so it does not change the Jacobians, only the trajectories).

    Parameters
    ----------
    rho : friction/disturbance level in ``[0, 10]`` (the seed's tables start at 0.001).
    q, r : utility weights on the error and the torques (``Q = q I``, ``R = r I``).
    reference : ``(v_r, omega_r)``.
    spread : with ``batch > 1`` trajectories per run, trajectory 0 starts at rest and the others
        at errors uniform in ``[-spread, spread]^2`` (exploration around the reference).

    Examples
    --------
    >>> task = RobotTracking(rho=0.001)
    >>> round(task.reference[1], 4)
    1.101
    """

    rho: float = 0.001
    q: float = 1.0
    r: float = 1e-3
    reference: tuple[float, float] = (REFERENCE_SPEED, REFERENCE_RATE)
    spread: float = 0.0
    disturbance: torch.Tensor | None = field(default=None, repr=False)

    name = "diffdrive"
    traceable = True
    #: the networks see ``x / 1.2`` (errors reach ``omega_r`` = 1.1 rad/s at rest)
    input_scale = 1.2
    #: the critic outputs ``50 net(.)``: ``2 P x`` of the LQR reference reaches about 60
    gradient_scale = 50.0

    def __post_init__(self) -> None:
        check_rho(self.rho)
        for label in ("q", "r"):
            value = getattr(self, label)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f"{label}={value!r} is not allowed; allowed: a finite number > 0")
        self.p = _robot_params(self.rho)
        self.n, self.m, self.u_max = 2, 2, self.p.torque_max
        self.Q = self.q * torch.eye(2, dtype=DTYPE)
        self.R = self.r * torch.eye(2, dtype=DTYPE)
        self.ref = torch.tensor(self.reference, dtype=DTYPE)

    def model(self, ns: Namespace, x: Any, u: Any, disturbance: Any = None) -> Any:
        """One RK4 step of the error, ``(B, 2)`` arrays of ``ns`` (:mod:`toolbox.xp`): the
        equations of :func:`toolbox.models.diffdrive.tracking_step`, with ``disturbance`` the
        plant, without it the learner's model.

        Examples
        --------
        >>> import casadi as ca
        >>> from toolbox.xp import CASADI
        >>> RobotTracking().model(CASADI, ca.SX.sym("x", 1, 2), ca.SX.sym("u", 1, 2)).shape
        (1, 2)
        """
        return diffdrive.tracking_step(ns, x, u, self.reference, self.p, disturbance)

    def step(self, x: torch.Tensor, u: torch.Tensor) -> torch.Tensor:
        """The learner's model: one RK4 step of the error, without the disturbance
        (differentiable; :meth:`~toolbox.vgl.task_base.Task.jacobians` by autograd).

        Examples
        --------
        >>> task = RobotTracking()
        >>> task.step(torch.zeros(1, 1, 2, dtype=DTYPE), torch.zeros(1, 1, 2, dtype=DTYPE)).shape
        torch.Size([1, 1, 2])
        """
        return self.model(TORCH, x, u)

    def advance(self, x: torch.Tensor, u: torch.Tensor) -> torch.Tensor:
        """The plant: one RK4 step of the error with each run's disturbance (drawn at reset).

        Examples
        --------
        >>> task = RobotTracking(rho=1.0)
        >>> x = task.reset(2, 1, torch.Generator().manual_seed(0))
        >>> bool((task.advance(x, 0 * x) != task.step(x, 0 * x)).any())
        True
        """
        with torch.no_grad():
            return self.model(TORCH, x, u, self.disturbance)

    def reset(self, runs: int, batch: int, generator: torch.Generator) -> torch.Tensor:
        """At rest (error ``-reference``; exploring trajectories see ``spread``); draws each run's
        disturbance.

        Examples
        --------
        >>> RobotTracking().reset(3, 1, torch.Generator())[0, 0, 0].item()
        -0.5
        """
        self.disturbance = (torch.rand(runs, 1, 2, generator=generator, dtype=DTYPE) * 2 - 1) \
            * self.rho * diffdrive.DEFAULT.F_d
        x = (-self.ref).expand(runs, batch, 2).clone()
        if batch > 1:  # exploring trajectories: uniform errors in [-spread, spread]^2
            x[:, 1:] = (torch.rand(runs, batch - 1, 2, generator=generator, dtype=DTYPE) * 2 - 1) \
                * self.spread
        return x

    def params_with_disturbance(self, run: int) -> diffdrive.DiffDriveParams:
        """The :mod:`toolbox.models.diffdrive` parameters of run ``run`` (after :meth:`reset`).

        Examples
        --------
        >>> task = RobotTracking(rho=1.0)
        >>> _ = task.reset(2, 1, torch.Generator().manual_seed(0))
        >>> abs(task.params_with_disturbance(0).tau_d_R) <= 0.8
        True
        """
        d = torch.zeros(2, dtype=DTYPE) if self.disturbance is None else self.disturbance[run, 0]
        return diffdrive.params(F_v=self.p.F_v, F_d=self.p.F_d, tau_d_R=float(d[0]),
                                tau_d_L=float(d[1]))

    def error(self, x: torch.Tensor) -> torch.Tensor:
        """The velocity error of trajectory 0 of each run (the one from rest): exploring
        trajectories (``batch > 1``) do not count in the learning curve.

        Examples
        --------
        >>> RobotTracking().error(torch.zeros(2, 4, 10, 2, dtype=DTYPE)).shape
        torch.Size([2, 1, 10, 2])
        """
        return x[:, :1]

    def pose_trajectory(self, torques: np.ndarray, run: int = 0) -> np.ndarray:
        """X-Y-heading of the centre of mass under the recorded ``torques`` ``(T, 2)`` from rest
        at the origin: the full five-state twin of :mod:`toolbox.models.diffdrive`, RK4.

        Examples
        --------
        >>> RobotTracking().pose_trajectory(np.zeros((3, 2))).shape
        (4, 3)
        """
        p = self.params_with_disturbance(run)
        x = np.zeros(5)
        out = [x[:3].copy()]
        for u in np.asarray(torques, dtype=float):
            x = diffdrive.rk4_step(x, u, p=p)
            out.append(x[:3].copy())
        return np.array(out)
