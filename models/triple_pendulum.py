"""Triple inverted pendulum on a cart (4 degrees of freedom): the analytic twin.

Twin of ``mjcf/triple_pendulum.xml``. Generalised coordinates are MuJoCo's: cart position ``x``
(m) and the *relative* joint angles ``theta1`` (link 1 from upright), ``theta2`` (link 2 from
link 1), ``theta3`` (link 3 from link 2), positive toward +x. State
``[x, theta1, theta2, theta3, x_dot, theta1_dot, theta2_dot, theta3_dot]``; input the horizontal
force on the cart (N); outputs the cart position and the three joint angles.

Each link is a uniform rod (centre of mass at half length, inertia ``m L^2 / 12`` about it); the
equations are the Euler-Lagrange equations written in absolute link angles
``phi_i = theta_1 + ... + theta_i``, where the mass matrix has the classical chain form
``M_ij = a_ij cos(phi_i - phi_j)``, and mapped to the relative angles by ``phi = T theta``
(``M_rel = T' M T``). Viscous damping acts on the relative joints, as MuJoCo's joint damping does.

Parameter choice (no single published rig is copied): a laboratory-scale pendulum of aluminium
rods on a belt-driven cart, links 0.5, 0.4, 0.3 m and 0.30, 0.24, 0.18 kg (about 0.6 kg/m), a
1.0 kg cart, bearing damping 1e-3 N m s, a 24 m rail (+/-12 m, so cart set-points up to 10 m fit)
and a +/-100 N actuator. These are the scale of published rigs, e.g. Glueck, Eder & Kugi,
"Swing-up control of a triple pendulum on a cart with experimental validation", Automatica 49
(2013), which uses links of 0.3 to 0.5 m and cart-mounted force actuation.

Examples
--------
>>> from toolbox.models import triple_pendulum as tp
>>> sys = tp.linearize()
>>> sys.nstates, sys.output_labels
(8, ['x', 'theta1', 'theta2', 'theta3'])
>>> int(sum(sys.poles().real > 0))  # unstable modes of the upright equilibrium
3
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca
import control
import numpy as np
from toolbox.models import _twin

STATES = ("x", "theta1", "theta2", "theta3",
          "x_dot", "theta1_dot", "theta2_dot", "theta3_dot")
INPUTS = ("force",)
OUTPUTS = ("x", "theta1", "theta2", "theta3")


@dataclass(frozen=True)
class TriplePendulumParams:
    """Triple-pendulum parameters (chosen; see the module docstring for the reasoning).

    Attributes
    ----------
    g : gravity, m/s^2.
    m_cart : cart mass, kg.
    m1, m2, m3 : link masses, kg (uniform rods, bottom to top).
    l1, l2, l3 : link lengths, m.
    damping : viscous damping of each relative joint, N m s.
    force_max : actuator bound, N.
    rail : half length of the rail, m (joint range of ``x``).
    """

    g: float = 9.81
    m_cart: float = 1.0
    m1: float = 0.30
    m2: float = 0.24
    m3: float = 0.18
    l1: float = 0.5
    l2: float = 0.4
    l3: float = 0.3
    damping: float = 1e-3
    force_max: float = 100.0
    rail: float = 12.0

    def __post_init__(self) -> None:
        _twin.check_ranges(self, positive=("m_cart", "m1", "m2", "m3", "l1", "l2", "l3",
                                           "force_max", "rail"), nonnegative=("g", "damping"))


DEFAULT = TriplePendulumParams()


def params(**overrides: float) -> TriplePendulumParams:
    """Return the default parameters with ``overrides``.

    Examples
    --------
    >>> params(m1=0.4).m1
    0.4
    """
    return _twin.with_overrides(DEFAULT, overrides)


def _chain(p: TriplePendulumParams) -> tuple[list[float], list[float], list[float], list[float]]:
    """Per link: mass, length, first moment ``h_i`` and inertia about the joint ``J_i``."""
    m, length = [p.m1, p.m2, p.m3], [p.l1, p.l2, p.l3]
    above = [sum(m[i + 1:]) for i in range(3)]
    h = [m[i] * length[i] / 2 + length[i] * above[i] for i in range(3)]
    inertia = [m[i] * length[i] ** 2 / 3 + length[i] ** 2 * above[i] for i in range(3)]
    return m, length, h, inertia


def dynamics(x: Any, u: Any, p: TriplePendulumParams = DEFAULT) -> Any:
    """Continuous dynamics ``x_dot = f(x, u)``; numpy in, numpy out, casadi in, casadi out.

    Examples
    --------
    >>> np.abs(dynamics(np.zeros(8), np.zeros(1))).max()
    np.float64(0.0)
    """
    o = _twin.ops(x, u)
    m, length, h, inertia = _chain(p)
    theta, rate = [x[1], x[2], x[3]], [x[5], x[6], x[7]]
    phi = [theta[0], theta[0] + theta[1], theta[0] + theta[1] + theta[2]]
    phi_d = [rate[0], rate[0] + rate[1], rate[0] + rate[1] + rate[2]]
    # absolute-angle mass matrix and bias (Coriolis, centrifugal, gravity) of the chain
    mass = o.zeros(4, 4)
    bias = o.zeros(4, 1)
    mass[0, 0] = p.m_cart + sum(m)
    bias[0] = -sum(h[i] * o.sin(phi[i]) * phi_d[i] ** 2 for i in range(3))
    for i in range(3):
        mass[0, i + 1] = mass[i + 1, 0] = h[i] * o.cos(phi[i])
        mass[i + 1, i + 1] = inertia[i]
        for j in range(i + 1, 3):
            a = length[i] * h[j]
            mass[i + 1, j + 1] = mass[j + 1, i + 1] = a * o.cos(phi[i] - phi[j])
        bias[i + 1] = (sum(length[min(i, j)] * h[max(i, j)] * o.sin(phi[i] - phi[j]) * phi_d[j] ** 2
                           for j in range(3) if j != i)
                       - p.g * h[i] * o.sin(phi[i]))
    # relative angles: phi = T theta, so M_rel = T' M T and bias_rel = T' bias
    t = np.array([[1, 0, 0, 0], [0, 1, 0, 0], [0, 1, 1, 0], [0, 1, 1, 1]], dtype=float)
    m_rel = o.matmul(o.matmul(t.T, mass), t)
    force = o.vector([u[0], -p.damping * rate[0], -p.damping * rate[1], -p.damping * rate[2]])
    acc = o.solve(m_rel, force.reshape((4, 1)) - o.matmul(t.T, bias))
    return o.vector([x[4], x[5], x[6], x[7], acc[0], acc[1], acc[2], acc[3]])


def output(x: Any, u: Any, p: TriplePendulumParams = DEFAULT) -> Any:
    """Measured outputs: cart position and the three joint angles.

    Examples
    --------
    >>> output(np.arange(8.0), np.zeros(1))
    array([0., 1., 2., 3.])
    """
    return _twin.ops(x, u).vector([x[0], x[1], x[2], x[3]])


def casadi_dynamics(p: TriplePendulumParams = DEFAULT) -> ca.Function:
    """The dynamics as a casadi ``Function`` ``(x, u) -> x_dot``.

    Examples
    --------
    >>> casadi_dynamics().size1_out(0)
    8
    """
    return _twin.casadi_function("triple_pendulum", dynamics, len(STATES), len(INPUTS), p)


def equilibrium(p: TriplePendulumParams = DEFAULT,
                cart: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """The upright equilibrium with the cart at ``cart`` metres, zero force.

    Examples
    --------
    >>> equilibrium(cart=10.0)[0][:2]
    array([10.,  0.])
    """
    if not abs(cart) <= p.rail:
        raise ValueError(f"cart={cart!r} is outside the rail [-{p.rail:g}, {p.rail:g}] m")
    x = np.zeros(len(STATES))
    x[0] = cart
    return x, np.zeros(len(INPUTS))


def rk4_step(x: np.ndarray, u: np.ndarray, dt: float,
             p: TriplePendulumParams = DEFAULT) -> np.ndarray:
    """One RK4 step of length ``dt`` with the force held (also the MJCF twin's scheme).

    Examples
    --------
    >>> rk4_step(np.zeros(8), np.array([1.0]), 0.01)[4] > 0
    np.True_
    """
    return _twin.rk4_step(dynamics, x, u, dt, p)


def lqr_weights(p: TriplePendulumParams = DEFAULT) -> tuple[np.ndarray, np.ndarray]:
    """LQR weights ``(Q, R)`` for balancing: angles 10x the cart position, force 0.01 per N^2.

    Examples
    --------
    >>> lqr_weights()[1]
    array([[0.01]])
    """
    return np.diag([1.0, 10, 10, 10, 0.1, 0.1, 0.1, 0.1]), np.array([[0.01]])


def linearize(x: np.ndarray | None = None, u: np.ndarray | None = None,
              **overrides: float) -> control.StateSpace:
    """Exact (casadi) continuous linearisation, at the upright equilibrium by default.

    Examples
    --------
    >>> linearize(m1=0.4).state_labels[:2]
    ['x', 'theta1']
    """
    p = params(**overrides)
    x0, u0 = equilibrium(p)
    return _twin.jacobian_ss(dynamics, output, x0 if x is None else x, u0 if u is None else u, p,
                             STATES, INPUTS, OUTPUTS, "triple_pendulum")


def apply_to_spec(spec: Any, p: TriplePendulumParams) -> None:
    """Write ``p`` into the MJCF spec of ``mjcf/triple_pendulum.xml``, in place.

    Examples
    --------
    >>> from toolbox.mjcf import load_spec
    >>> spec = load_spec("triple_pendulum")
    >>> apply_to_spec(spec, params(l2=0.6))
    >>> float(spec.body("link3").pos[2])
    0.6
    """
    spec.option.gravity = [0.0, 0.0, -p.g]
    spec.body("cart").mass = p.m_cart
    spec.joint("x").range = [-p.rail, p.rail]
    spec.geom("rail").fromto = [-p.rail, 0.0, 0.0, p.rail, 0.0, 0.0]
    spec.actuator("force").ctrlrange = [-p.force_max, p.force_max]
    for i, (mass, length) in enumerate([(p.m1, p.l1), (p.m2, p.l2), (p.m3, p.l3)], start=1):
        body = spec.body(f"link{i}")
        body.mass = mass
        body.ipos = [0.0, 0.0, length / 2]
        rod = mass * length**2 / 12
        body.inertia = [rod, rod, 1e-3 * rod]
        spec.geom(f"link{i}").fromto = [0.0, 0.0, 0.0, 0.0, 0.0, length]
        spec.joint(f"theta{i}").damping = [p.damping, 0.0, 0.0]
        if i > 1:
            body.pos = [0.0, 0.0, [p.l1, p.l2][i - 2]]
