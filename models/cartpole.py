"""Cart-pole of Barto, Sutton & Anderson (1983) as used by Si & Wang (2001): the analytic twin.

Twin of ``mjcf/cartpole.xml``. State ``x = [x, theta, x_dot, theta_dot]`` in MuJoCo's order
(positions then velocities): cart position (m, positive right), pole angle from upright (rad,
positive when the pole leans toward +x), and their rates. Input: horizontal force on the cart (N).
Outputs: cart position and pole angle.

Equations (``docs/plants.md`` section 1; Si & Wang 2001, restated by He, Ni & Fu 2012)::

    theta_dd = [g sin th + cos th (-F - m l th_d^2 sin th + mu_c sgn x_d) / (m_c + m)
                - mu_p th_d / (m l)] / [l (4/3 - m cos^2 th / (m_c + m))]
    x_dd     = [F + m l (th_d^2 sin th - theta_dd cos th) - mu_c sgn x_d] / (m_c + m)

These are the Euler-Lagrange equations of a uniform pole (inertia about its centre m (2l)^2 / 12,
hence the 4/3) hinged on a cart, with Coulomb friction ``mu_c`` on the cart and viscous friction
``mu_p`` (N m s) on the hinge; the MJCF twin has exactly this structure (joint ``damping`` for
``mu_p``, joint ``frictionloss`` for ``mu_c``). Coulomb friction has no derivative at rest: the
linearisation (here and in :func:`toolbox.sim.linearize.linearize`) takes it as zero.

Examples
--------
>>> from toolbox.models import cartpole
>>> sys = cartpole.linearize()
>>> sys.state_labels
['x', 'theta', 'x_dot', 'theta_dot']
>>> round(float(max(sys.poles().real)), 3)  # unstable pole, rad/s
3.972
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from types import SimpleNamespace
from typing import Any

import casadi as ca
import control
import numpy as np
from toolbox.models import _twin

STATES = ("x", "theta", "x_dot", "theta_dot")
INPUTS = ("force",)
OUTPUTS = ("x", "theta")


@dataclass(frozen=True)
class CartPoleParams:
    """Cart-pole parameters; every default from Si & Wang (2001), ``docs/plants.md`` section 1.

    Attributes
    ----------
    g : gravity, m/s^2 (9.8).
    m_c : cart mass, kg (1.0).
    m : pole mass, kg (0.1).
    l : half pole length, m (0.5); the pole is a uniform rod of length 2 l.
    mu_c : cart-track Coulomb friction coefficient, N (0.0005).
    mu_p : pole-hinge viscous friction coefficient, N m s (0.000002).
    force_max : actuator bound, N (10; Si & Wang's bang-bang force is +/-10 N).
    theta_fail : failure angle, rad (12 deg).
    x_fail : failure cart position, m (2.4).
    dt : the plant's own Euler step, s (0.02; not confirmed, ``docs/departures.md`` section 2).
    """

    g: float = 9.8
    m_c: float = 1.0
    m: float = 0.1
    l: float = 0.5
    mu_c: float = 0.0005
    mu_p: float = 0.000002
    force_max: float = 10.0
    theta_fail: float = math.radians(12.0)
    x_fail: float = 2.4
    dt: float = 0.02

    def __post_init__(self) -> None:
        _twin.check_ranges(self, positive=("m_c", "m", "l", "force_max", "theta_fail", "x_fail",
                                           "dt"), nonnegative=("g", "mu_c", "mu_p"))


DEFAULT = CartPoleParams()


def params(**overrides: float) -> CartPoleParams:
    """Return the default parameters with ``overrides`` (names as in :class:`CartPoleParams`).

    Examples
    --------
    >>> params(m=0.2).m
    0.2
    """
    return _twin.with_overrides(DEFAULT, overrides)


def _ops(x: Any, u: Any) -> Any:
    """:func:`toolbox.models._twin.ops`, and torch for torch tensors (batched columns)."""
    if type(x).__module__.startswith("torch"):
        import torch

        return SimpleNamespace(sin=torch.sin, cos=torch.cos, sign=torch.sign,
                               vector=lambda items: torch.stack(list(items)))
    return _twin.ops(x, u)


def dynamics(x: Any, u: Any, p: CartPoleParams = DEFAULT) -> Any:
    """Continuous dynamics ``x_dot = f(x, u)``; numpy, casadi or torch in, the same out.

    Torch tensors may hold a batch: ``x`` ``(4, R)`` and ``u`` ``(1, R)`` give ``(4, R)`` (the
    batched task :class:`toolbox.adp.cartpole_task.CartPole` steps this way).

    Examples
    --------
    >>> dynamics(np.zeros(4), np.zeros(1))
    array([0., 0., 0., 0.])
    """
    o = _ops(x, u)
    th, x_d, th_d, force = x[1], x[2], x[3], u[0]
    total = p.m_c + p.m
    s, c = o.sin(th), o.cos(th)
    friction = p.mu_c * o.sign(x_d)
    th_dd = ((p.g * s + c * (-force - p.m * p.l * th_d**2 * s + friction) / total
              - p.mu_p * th_d / (p.m * p.l))
             / (p.l * (4.0 / 3.0 - p.m * c**2 / total)))
    x_dd = (force + p.m * p.l * (th_d**2 * s - th_dd * c) - friction) / total
    return o.vector([x_d, th_d, x_dd, th_dd])


def output(x: Any, u: Any, p: CartPoleParams = DEFAULT) -> Any:
    """Measured outputs ``[x, theta]``.

    Examples
    --------
    >>> output(np.array([1.0, 0.1, 0, 0]), np.zeros(1))
    array([1. , 0.1])
    """
    return _twin.ops(x, u).vector([x[0], x[1]])


def casadi_dynamics(p: CartPoleParams = DEFAULT) -> ca.Function:
    """The dynamics as a casadi ``Function`` ``(x, u) -> x_dot``.

    Examples
    --------
    >>> casadi_dynamics().size1_out(0)
    4
    """
    return _twin.casadi_function("cartpole", dynamics, len(STATES), len(INPUTS), p)


def equilibrium(p: CartPoleParams = DEFAULT) -> tuple[np.ndarray, np.ndarray]:
    """The upright equilibrium ``(x, u)``: everything zero.

    Examples
    --------
    >>> equilibrium()[0]
    array([0., 0., 0., 0.])
    """
    return np.zeros(len(STATES)), np.zeros(len(INPUTS))


def rk4_step(x: np.ndarray, u: np.ndarray, dt: float, p: CartPoleParams = DEFAULT) -> np.ndarray:
    """One RK4 step of length ``dt`` with the force held.

    Examples
    --------
    >>> rk4_step(np.zeros(4), np.array([10.0]), 0.01)[2] > 0
    np.True_
    """
    return _twin.rk4_step(dynamics, x, u, dt, p)


def euler_step(x: np.ndarray, u: np.ndarray, p: CartPoleParams = DEFAULT) -> np.ndarray:
    """The plant's own scheme: one explicit Euler step of ``p.dt`` (Si & Wang's 0.02 s).

    Examples
    --------
    >>> euler_step(np.zeros(4), np.array([10.0]))[2]  # 0.02 s * x_dd
    np.float64(0.1951219512195122)
    """
    return x + p.dt * dynamics(x, u, p)


def failed(x: np.ndarray, p: CartPoleParams = DEFAULT) -> bool:
    """Si & Wang's failure signal: ``|theta| > 12 deg`` or ``|x| > 2.4 m``.

    Examples
    --------
    >>> failed(np.array([0.0, 0.3, 0, 0]))
    True
    """
    return bool(abs(x[1]) > p.theta_fail or abs(x[0]) > p.x_fail)


def lqr_weights(p: CartPoleParams = DEFAULT) -> tuple[np.ndarray, np.ndarray]:
    """LQR weights ``(Q, R)`` for balancing: angle 10x the cart position, force 0.1 per N^2.

    Examples
    --------
    >>> lqr_weights()[0].shape
    (4, 4)
    """
    return np.diag([1.0, 10.0, 0.1, 0.1]), np.array([[0.1]])


def linearize(x: np.ndarray | None = None, u: np.ndarray | None = None,
              **overrides: float) -> control.StateSpace:
    """Exact (casadi) continuous linearisation at ``(x, u)``, the upright equilibrium by default.

    Examples
    --------
    >>> linearize(m=0.2).input_labels
    ['force']
    """
    p = params(**overrides)
    x0, u0 = equilibrium(p)
    return _twin.jacobian_ss(dynamics, output, x0 if x is None else x, u0 if u is None else u, p,
                             STATES, INPUTS, OUTPUTS, "cartpole")


def apply_to_spec(spec: Any, p: CartPoleParams) -> None:
    """Write ``p`` into the MJCF spec of ``mjcf/cartpole.xml`` (a ``mujoco.MjSpec``), in place.

    Examples
    --------
    >>> from toolbox.mjcf import load_spec
    >>> spec = load_spec("cartpole")
    >>> apply_to_spec(spec, params(m=0.2))
    >>> spec.body("pole").mass
    0.2
    """
    spec.option.gravity = [0.0, 0.0, -p.g]
    spec.body("cart").mass = p.m_c
    pole = spec.body("pole")
    pole.mass = p.m
    pole.ipos = [0.0, 0.0, p.l]
    rod = p.m * (2 * p.l) ** 2 / 12
    pole.inertia = [rod, rod, 1e-3 * rod]
    spec.geom("pole").fromto = [0.0, 0.0, 0.0, 0.0, 0.0, 2 * p.l]
    spec.joint("theta").damping = [p.mu_p, 0.0, 0.0]
    spec.joint("x").frictionloss = p.mu_c
    spec.actuator("force").ctrlrange = [-p.force_max, p.force_max]
