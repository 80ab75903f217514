"""Plants for value-gradient learning: batched torch dynamics, utilities and model Jacobians.

A task advances ``R`` runs times ``B`` parallel trajectories at once: states are ``(R, B, n)``,
controls ``(R, B, m)``. Every task gives the learner what VGL needs:

* ``step(x, u)``: the model ``x_{t+1} = f(x_t, u_t)`` (differentiable torch for the analytic
  tasks), and ``advance(x, u)``: the true plant (the same function, except for the MJCF twin);
* ``utility(x, u) = x'Qx + u'Ru`` and its gradients ``(2 Q x, 2 R u)``;
* ``jacobians(x, u) -> (F_x, F_u)``, ``F_x[..., i, j] = d f_i / d x_j`` (row = output, so the
  VGL target uses the transposes ``F_x' p``);
* ``reset(runs, batch, generator)``: the initial states of a trajectory.

Tasks: :class:`LinearQuadratic` (the Riccati check), :class:`RobotTracking` (the
differential-drive robot of :mod:`toolbox.models.diffdrive` tracking a circle reference, RK4 at
0.01 s, in torch), :class:`MJCFRobotTracking` (the same task on the MuJoCo twin, model Jacobians
from MuJoCo finite differences) and :class:`Nonlinear2` (paper VI's "Case I" stand-in).

Examples
--------
>>> task = make("diffdrive")
>>> x = task.reset(2, 1, torch.Generator().manual_seed(0))
>>> task.step(x, torch.zeros(2, 1, 2, dtype=DTYPE)).shape
torch.Size([2, 1, 2])
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch

from toolbox.base import DTYPE
from toolbox.vgl.robot_task import (
    CIRCLE_DIAMETER,
    REFERENCE_RATE,
    REFERENCE_SPEED,
    RobotTracking,
    check_rho,
)
from toolbox.vgl.task_base import Task

__all__ = ["CIRCLE_DIAMETER", "PLANTS", "REFERENCE_RATE", "REFERENCE_SPEED", "TRACEABLE",
           "LinearQuadratic", "Nonlinear2", "RobotTracking", "Task", "check_rho", "make"]


def _check_matrix(name: str, value: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.shape != shape or not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} has shape {arr.shape} (or non-finite entries); allowed: a finite "
                         f"{shape[0]}x{shape[1]} matrix")
    return arr


class LinearQuadratic(Task):
    """``x_{t+1} = A x + B u`` with ``U = x'Qx + u'Ru``: the plant of the Riccati check.

    Parameters
    ----------
    a, b : system matrices ``(n, n)``, ``(n, m)``.
    q, r : utility weights (identity by default); ``r`` must be positive definite.
    spread : initial states uniform in ``[-spread, spread]^n``.

    Examples
    --------
    >>> LinearQuadratic(np.eye(2), np.eye(2)).m
    2
    """

    name = "lq"
    traceable = True

    def __init__(self, a: np.ndarray, b: np.ndarray, *, q: np.ndarray | None = None,
                 r: np.ndarray | None = None, spread: float = 1.0) -> None:
        a = np.asarray(a, dtype=float)
        n = a.shape[0] if a.ndim == 2 else 0
        a = _check_matrix("a", a, (n, n))
        b = np.asarray(b, dtype=float)
        m = b.shape[1] if b.ndim == 2 else 0
        b = _check_matrix("b", b, (n, m))
        q = _check_matrix("q", np.eye(n) if q is None else q, (n, n))
        r = _check_matrix("r", np.eye(m) if r is None else r, (m, m))
        if np.any(np.linalg.eigvalsh((r + r.T) / 2) <= 0):
            raise ValueError("r is not positive definite; allowed: a symmetric positive definite "
                             "matrix")
        self.n, self.m, self.spread = n, m, float(spread)
        self.A, self.B = torch.tensor(a, dtype=DTYPE), torch.tensor(b, dtype=DTYPE)
        self.Q, self.R = torch.tensor((q + q.T) / 2, dtype=DTYPE), torch.tensor((r + r.T) / 2,
                                                                                 dtype=DTYPE)

    def model(self, ns: Any, x: Any, u: Any, disturbance: Any = None) -> Any:
        """``A x + B u`` on ``(B, n)`` arrays of ``ns`` (:mod:`toolbox.xp`; no disturbance).

        Examples
        --------
        >>> import casadi as ca
        >>> from toolbox.xp import CASADI
        >>> LinearQuadratic(np.eye(2), np.eye(2)).model(CASADI, ca.SX.sym("x", 1, 2),
        ...                                             ca.SX.sym("u", 1, 2)).shape
        (1, 2)
        """
        return ns.matmul(x, ns.const(self.A.numpy().T)) + ns.matmul(u, ns.const(self.B.numpy().T))

    def step(self, x: torch.Tensor, u: torch.Tensor) -> torch.Tensor:
        """``A x + B u``.

        Examples
        --------
        >>> LinearQuadratic(2 * np.eye(1), np.eye(1)).step(torch.ones(1, 1, 1, dtype=DTYPE),
        ...                                                torch.zeros(1, 1, 1, dtype=DTYPE)).item()
        2.0
        """
        return x @ self.A.T + u @ self.B.T

    def jacobians(self, x: torch.Tensor, u: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """The constant ``(A, B)`` broadcast to the batch.

        Examples
        --------
        >>> LinearQuadratic(np.eye(2), np.eye(2)).jacobians(torch.zeros(3, 4, 2, dtype=DTYPE),
        ...     torch.zeros(3, 4, 2, dtype=DTYPE))[0].shape
        torch.Size([3, 4, 2, 2])
        """
        lead = x.shape[:-1]
        return self.A.expand(*lead, self.n, self.n), self.B.expand(*lead, self.n, self.m)

    def reset(self, runs: int, batch: int, generator: torch.Generator) -> torch.Tensor:
        """Uniform initial states in ``[-spread, spread]^n``.

        Examples
        --------
        >>> LinearQuadratic(np.eye(2), np.eye(2)).reset(3, 4, torch.Generator()).shape
        torch.Size([3, 4, 2])
        """
        return (torch.rand(runs, batch, self.n, generator=generator, dtype=DTYPE) * 2 - 1) \
            * self.spread


class Nonlinear2(Task):
    """Paper VI's "Case I" stand-in: a control-affine 2-state benchmark of
    :mod:`toolbox.models.nonlinear2` (default ``"zhang2008"``: Zhang, Wei & Luo 2008,
    ``x1' = -0.8 x2``, ``x2' = sin(0.8 x1 - x2) + 1.8 x2 - x2 u``), utility ``x'x + u'u``,
    initial states uniform in the system's start square (or all at ``x0``); closed-form Jacobians
    from the model.

    Examples
    --------
    >>> y = Nonlinear2().step(torch.tensor([[[0.5, -0.2]]], dtype=DTYPE),
    ...                       torch.tensor([[[0.1]]], dtype=DTYPE))
    >>> [round(v, 6) for v in y[0, 0].tolist()]
    [0.16, 0.224642]
    """

    name = "nonlinear2"

    def __init__(self, system: str = "zhang2008",
                 x0: tuple[float, float] | None = None) -> None:
        from toolbox.models import nonlinear2

        self._model, self._p = nonlinear2, nonlinear2.params(system=system)
        q, r = nonlinear2.cost_weights(self._p)
        self.n, self.m = 2, 1
        self.Q, self.R = torch.tensor(q, dtype=DTYPE), torch.tensor(r, dtype=DTYPE).reshape(1, 1)
        self.spread = float(nonlinear2.system(self._p).domain)
        self.x0 = None if x0 is None else torch.tensor(x0, dtype=DTYPE)

    def step(self, x: torch.Tensor, u: torch.Tensor) -> torch.Tensor:
        """``f(x) + g(x) u`` (:func:`toolbox.models.nonlinear2.step`, torch in and out).

        Examples
        --------
        >>> Nonlinear2().step(torch.zeros(1, 1, 2, dtype=DTYPE),
        ...                   torch.ones(1, 1, 1, dtype=DTYPE)).abs().tolist()
        [[[0.0, 0.0]]]
        """
        return self._model.step(x, u, self._p)

    def jacobians(self, x: torch.Tensor, u: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """The model's closed-form ``(F_x, F_u)`` (row = output).

        Examples
        --------
        >>> z = torch.zeros(2, 3, 2, dtype=DTYPE)
        >>> [j.shape for j in Nonlinear2().jacobians(z, z[..., :1])]
        [torch.Size([2, 3, 2, 2]), torch.Size([2, 3, 2, 1])]
        """
        return (self._model.jacobian_x(x, u, self._p).to(DTYPE),
                self._model.jacobian_u(x, u, self._p).to(DTYPE))

    def reset(self, runs: int, batch: int, generator: torch.Generator) -> torch.Tensor:
        """Every trajectory at ``x0``, or uniform in the start square ``[-spread, spread]^2``.

        Examples
        --------
        >>> Nonlinear2().reset(2, 3, torch.Generator()).shape
        torch.Size([2, 3, 2])
        >>> Nonlinear2(x0=(0.6, 0.6)).reset(1, 1, torch.Generator()).tolist()
        [[[0.6, 0.6]]]
        """
        if self.x0 is not None:
            return self.x0.expand(runs, batch, 2).clone()
        return (torch.rand(runs, batch, 2, generator=generator, dtype=DTYPE) * 2 - 1) * self.spread


PLANTS = ("diffdrive", "mjcf:diffdrive", "lq", "nonlinear2")
#: the plants whose model and plant CasADi traces (:attr:`Task.traceable`: the compiled path)
TRACEABLE = ("diffdrive", "lq")


def make(plant: str, *, rho: float = 0.001) -> Task:
    """The task called ``plant`` (``diffdrive``, ``mjcf:diffdrive``, ``lq``, ``nonlinear2``).

    ``lq`` is a double-integrator-like 2-state, 2-input linear plant with ``Q = R = I``.

    Examples
    --------
    >>> make("lq").n
    2
    >>> make("cartpole")
    Traceback (most recent call last):
    ...
    ValueError: plant='cartpole' is not a value-gradient task; allowed: diffdrive, mjcf:diffdrive, \
lq, nonlinear2
    """
    if plant == "diffdrive":
        return RobotTracking(rho=rho)
    if plant == "mjcf:diffdrive":
        from toolbox.vgl.mjcf_task import MJCFRobotTracking

        return MJCFRobotTracking(rho=rho)
    if plant == "lq":
        return LinearQuadratic(np.array([[1.0, 0.1], [0.0, 1.0]]),
                               np.array([[0.005, 0.0], [0.1, 0.05]]))
    if plant == "nonlinear2":
        return Nonlinear2()
    raise ValueError(f"plant={plant!r} is not a value-gradient task; allowed: {', '.join(PLANTS)}")
