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
        self._ref_numpy = self.ref.numpy().copy()
        p = self.p
        mass = diffdrive.mass_matrix(p)
        wheel_of_v = np.array([[1 / p.r, 1 / p.r], [p.b / p.r, -p.b / p.r]])  # w = v @ this
        torque_to_acc = wheel_of_v.T / np.diag(mass)  # (M^-1 B)', applied as tau @ this
        c = p.d * (p.m_T - 2 * p.m_w)
        coriolis = np.array([c / mass[0, 0], -c / mass[1, 1]])
        self._numpy_mats = (wheel_of_v, torque_to_acc, coriolis)
        self._torch_mats = tuple(torch.tensor(a, dtype=DTYPE) for a in self._numpy_mats)

    def velocity_dynamics(self, v: Any, u: Any, disturbance: Any = None) -> Any:
        """``[v_dot, omega_dot]``: :func:`toolbox.models.diffdrive.velocity_dynamics`, batched,
        for torch tensors (differentiable) or numpy arrays alike.

        Written with matrix products: wheel rates ``w = W v``, wheel torques
        ``tau - F_v w - F_d sgn(w) (+ tau_d)``, accelerations ``M^-1 (B tau_w + coriolis)``.

        Examples
        --------
        >>> task = RobotTracking(rho=0.0)
        >>> round(task.velocity_dynamics(torch.zeros(2, dtype=DTYPE),
        ...                              torch.ones(2, dtype=DTYPE))[0].item(), 5)
        0.04938
        """
        lib = torch if isinstance(v, torch.Tensor) else np
        mats = self._torch_mats if lib is torch else self._numpy_mats
        wheel_of_v, torque_to_acc, coriolis = mats
        wheel = v @ wheel_of_v
        tau = u - self.p.F_v * wheel - self.p.F_d * lib.sign(wheel)
        if disturbance is not None:
            tau = tau + disturbance
        ang = v[..., 1:2]
        return tau @ torque_to_acc + ang * (v[..., [1, 0]] * coriolis)

    def _rk4(self, v: Any, u: Any, disturbance: Any) -> Any:
        dt = self.p.dt
        k1 = self.velocity_dynamics(v, u, disturbance)
        k2 = self.velocity_dynamics(v + dt / 2 * k1, u, disturbance)
        k3 = self.velocity_dynamics(v + dt / 2 * k2, u, disturbance)
        k4 = self.velocity_dynamics(v + dt * k3, u, disturbance)
        return v + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)

    def step(self, x: torch.Tensor, u: torch.Tensor) -> torch.Tensor:
        """The learner's model: one RK4 step of the error, without the disturbance.

        Differentiable torch when a gradient is asked for, else the same equations in numpy.

        Examples
        --------
        >>> task = RobotTracking()
        >>> task.step(torch.zeros(1, 1, 2, dtype=DTYPE), torch.zeros(1, 1, 2, dtype=DTYPE)).shape
        torch.Size([1, 1, 2])
        """
        if torch.is_grad_enabled() and (x.requires_grad or u.requires_grad):
            return self._rk4(x + self.ref, u, None) - self.ref
        ref = self._ref_numpy
        return torch.from_numpy(self._rk4(x.detach().numpy() + ref, u.detach().numpy(), None) - ref)

    def _dynamics_jacobian(self, v: np.ndarray) -> np.ndarray:
        """``d v_dot / d v`` ``(..., 2, 2)`` (row = output); the sign's derivative is 0."""
        wheel_of_v, torque_to_acc, coriolis = self._numpy_mats
        viscous = -self.p.F_v * (wheel_of_v @ torque_to_acc).T
        lin, ang = v[..., 0], v[..., 1]
        jac = np.broadcast_to(viscous, v.shape[:-1] + (2, 2)).copy()
        jac[..., 0, 1] += 2 * coriolis[0] * ang
        jac[..., 1, 0] += coriolis[1] * ang
        jac[..., 1, 1] += coriolis[1] * lin
        return jac

    def jacobians(self, x: torch.Tensor, u: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Exact RK4 Jacobians ``(F_x, F_u)`` (row = output), propagated through the four stages
        in numpy (``tests/test_vgl.py`` holds them against autograd).

        Examples
        --------
        >>> task = RobotTracking()
        >>> fx, fu = task.jacobians(torch.zeros(1, 1, 2, dtype=DTYPE),
        ...                         torch.zeros(1, 1, 2, dtype=DTYPE))
        >>> fx.shape, fu.shape
        (torch.Size([1, 1, 2, 2]), torch.Size([1, 1, 2, 2]))
        """
        dt = self.p.dt
        v = x.detach().numpy() + self._ref_numpy
        uu = u.detach().numpy()
        eye = np.eye(2)
        j_u = self._numpy_mats[1].T
        k_prev = None
        dk_dv, dk_du, ks_v, ks_u = None, None, [], []
        for c in (0.0, 0.5, 0.5, 1.0):
            if k_prev is None:
                stage_v, dv_dv, dv_du = v, eye, np.zeros(2)
            else:
                stage_v = v + c * dt * k_prev
                dv_dv, dv_du = eye + c * dt * dk_dv, c * dt * dk_du
            jac = self._dynamics_jacobian(stage_v)
            dk_dv = jac @ dv_dv
            dk_du = jac @ dv_du + j_u if k_prev is not None else np.broadcast_to(
                j_u, jac.shape).copy()
            k_prev = self.velocity_dynamics(stage_v, uu, None)
            ks_v.append(dk_dv)
            ks_u.append(dk_du)
        f_x = eye + dt / 6 * (ks_v[0] + 2 * ks_v[1] + 2 * ks_v[2] + ks_v[3])
        f_u = dt / 6 * (ks_u[0] + 2 * ks_u[1] + 2 * ks_u[2] + ks_u[3])
        return torch.from_numpy(f_x), torch.from_numpy(f_u)

    def advance(self, x: torch.Tensor, u: torch.Tensor) -> torch.Tensor:
        """The plant: one RK4 step of the error with each run's disturbance (drawn at reset),
        computed in numpy (no gradient is needed here, and small numpy arrays are faster).

        Examples
        --------
        >>> task = RobotTracking(rho=1.0)
        >>> x = task.reset(2, 1, torch.Generator().manual_seed(0))
        >>> bool((task.advance(x, 0 * x) != task.step(x, 0 * x)).any())
        True
        """
        ref = self._ref_numpy
        dist = None if self.disturbance is None else self.disturbance.numpy()
        out = self._rk4(x.detach().numpy() + ref, u.detach().numpy(), dist) - ref
        return torch.from_numpy(out)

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
