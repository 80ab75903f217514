"""Nonlinear 2-state discrete-time benchmarks of the ADP literature (control-affine, one input).

``docs/plants.md`` section 5 ("Case I" of papers IV-VI): the seed's own system was not found, so the
toolbox uses standard systems from the ADP literature, each registered in :data:`SYSTEMS` by name
and written once against a small math namespace (numpy, casadi or torch in, the same out)::

    x(k+1) = f(x(k)) + g(x(k)) u(k),        U(x, u) = x' Q x + u' R u,   Q = I, R = 1

``"zhang2008"`` (the default) -- H. Zhang, Q. Wei and Y. Luo, "A novel infinite-time optimal
tracking control scheme for a class of discrete-time nonlinear systems via the greedy HDP
iteration algorithm", IEEE Trans. Syst., Man, Cybern. B 38(4):937-942, 2008, and reused by Wei,
Liu and co-authors (e.g. D. Liu, D. Wang, D. Zhao, Q. Wei and N. Jin, "Neural-network-based
optimal control for a class of unknown discrete-time nonlinear systems using globalized dual
heuristic programming", IEEE Trans. Autom. Sci. Eng. 9(3):628-634, 2012)::

    x1(k+1) = -0.8 x2(k)
    x2(k+1) = sin(0.8 x1(k) - x2(k)) + 1.8 x2(k) - x2(k) u(k)       f = [-0.8 x2, sin(.) + 1.8 x2]
                                                                     g = [0, -x2]

Its linearisation at the origin is ``A = [[0, -0.8], [0.8, 0.8]]`` (eigenvalues
``0.4 +/- 0.69i``, modulus 0.8) with ``B = g(0) = 0``: stable, and the input acts only away from
``x2 = 0``, so the optimal value near the origin is the Lyapunov form of ``A``.

``"altamimi2008"`` -- A. Al-Tamimi, F. L. Lewis and M. Abu-Khalaf, "Discrete-time nonlinear HJB
solution using approximate dynamic programming: convergence proof", IEEE Trans. Syst., Man,
Cybern. B 38(4):943-949, 2008 (the nonlinear example)::

    x1(k+1) = 0.2 x1(k) exp(x2(k)^2)
    x2(k+1) = 0.3 x2(k)^3 - 0.2 u(k)                                 g = [0, -0.2]

The equations are restated from the papers' example sections as they are commonly quoted; the
papers themselves were not re-read for this module. Costs ``Q = I``, ``R = 1`` as in both. Add a
system with :func:`register_system`.

Jacobian layout: row = output, column = input, ``jacobian_x(x, u)[..., i, j] = d x_i(k+1) /
d x_j(k)``; ``jacobian_u(x, u)[..., i, 0] = d x_i(k+1) / d u = g_i(x)``. Every function takes a
single state ``(2,)`` or a batch ``(..., 2)`` (numpy or torch; inputs ``(..., 1)``); casadi
symbols go through :func:`casadi_step`.

Examples
--------
>>> from toolbox.models import nonlinear2
>>> nonlinear2.step(np.array([0.5, -0.2]), np.array([0.1]))
array([0.16      , 0.22464247])
>>> nonlinear2.linearize().A
array([[ 0. , -0.8],
       [ 0.8,  0.8]])
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass
from types import SimpleNamespace
from typing import Any

import casadi as ca
import control
import numpy as np
from toolbox.models import _twin

STATES = ("x1", "x2")
INPUTS = ("u",)
OUTPUTS = ("x1", "x2")

#: ``(x1, x2, ops) -> (c1, c2)``: a vector field written against the math namespace ``ops``.
Field = Callable[[Any, Any, SimpleNamespace], tuple[Any, Any]]
#: ``(x1, x2, ops) -> ((d c1/d x1, d c1/d x2), (d c2/d x1, d c2/d x2))``.
FieldJacobian = Callable[[Any, Any, SimpleNamespace], tuple[tuple[Any, Any], tuple[Any, Any]]]


@dataclass(frozen=True)
class AffineSystem:
    """A control-affine 2-state system ``x+ = f(x) + g(x) u`` with closed-form Jacobians.

    Attributes
    ----------
    name : registry name.
    citation : where the equations come from.
    f, g : drift and input column, ``(x1, x2, ops) -> (c1, c2)`` (constants as ``0 * x1 + c``
        so that they broadcast).
    f_jac, g_jac : their Jacobians, row = component, column = state.
    domain : half-width of the square ``[-domain, domain]^2`` the benchmark starts from.
    grid : half-width of a square that holds the optimal trajectories from that start square
        (where a reference value function is tabulated).
    """

    name: str
    citation: str
    f: Field
    g: Field
    f_jac: FieldJacobian
    g_jac: FieldJacobian
    domain: float = 1.0
    grid: float = 2.0


SYSTEMS: dict[str, AffineSystem] = {}


def register_system(system: AffineSystem) -> None:
    """Add ``system`` to :data:`SYSTEMS` under ``system.name`` (replacing one of that name).

    Examples
    --------
    >>> lin = AffineSystem("decay", "a test system", lambda a, b, o: (0.5 * a, 0.5 * b),
    ...                    lambda a, b, o: (0 * a, 0 * a + 1.0),
    ...                    lambda a, b, o: ((0 * a + 0.5, 0 * a), (0 * a, 0 * a + 0.5)),
    ...                    lambda a, b, o: ((0 * a, 0 * a), (0 * a, 0 * a)))
    >>> register_system(lin)
    >>> step(np.array([1.0, 1.0]), np.array([1.0]), Nonlinear2Params(system="decay"))
    array([0.5, 1.5])
    >>> del SYSTEMS["decay"]
    """
    if not isinstance(system, AffineSystem):
        raise TypeError(f"system={system!r} is not an AffineSystem")
    SYSTEMS[system.name] = system


def _zero(a: Any) -> Any:
    return 0 * a


register_system(AffineSystem(
    "zhang2008",
    "Zhang, Wei & Luo, IEEE TSMC-B 38(4):937-942, 2008 (also Liu, Wang, Zhao, Wei & Jin, "
    "IEEE T-ASE 9(3), 2012)",
    f=lambda a, b, o: (-0.8 * b, o.sin(0.8 * a - b) + 1.8 * b),
    g=lambda a, b, o: (_zero(a), -b),
    f_jac=lambda a, b, o: ((_zero(a), _zero(a) - 0.8),
                           (0.8 * o.cos(0.8 * a - b), 1.8 - o.cos(0.8 * a - b))),
    g_jac=lambda a, b, o: ((_zero(a), _zero(a)), (_zero(a), _zero(a) - 1.0)),
    domain=0.5,
))
register_system(AffineSystem(
    "altamimi2008",
    "Al-Tamimi, Lewis & Abu-Khalaf, IEEE TSMC-B 38(4):943-949, 2008",
    f=lambda a, b, o: (0.2 * a * o.exp(b**2), 0.3 * b**3),
    g=lambda a, b, o: (_zero(a), _zero(a) - 0.2),
    f_jac=lambda a, b, o: ((0.2 * o.exp(b**2), 0.4 * a * b * o.exp(b**2)),
                           (_zero(a), 0.9 * b**2)),
    g_jac=lambda a, b, o: ((_zero(a), _zero(a)), (_zero(a), _zero(a))),
    grid=1.25,
))


@dataclass(frozen=True)
class Nonlinear2Params:
    """Which system, and the utility weights.

    Attributes
    ----------
    system : a name in :data:`SYSTEMS` (``"zhang2008"``).
    q1, q2 : diagonal of ``Q`` (1, 1).
    r : ``R`` (1).
    """

    system: str = "zhang2008"
    q1: float = 1.0
    q2: float = 1.0
    r: float = 1.0

    def __post_init__(self) -> None:
        _twin.check_ranges(self, positive=("r",), nonnegative=("q1", "q2"))


DEFAULT = Nonlinear2Params()


def params(**overrides: Any) -> Nonlinear2Params:
    """Return the default parameters with ``overrides`` (``system`` must be registered).

    Examples
    --------
    >>> params(system="altamimi2008", r=0.5).r
    0.5
    """
    name = overrides.pop("system", DEFAULT.system)
    _system(name)
    return dataclasses.replace(_twin.with_overrides(DEFAULT, overrides), system=name)


def system(p: Nonlinear2Params = DEFAULT) -> AffineSystem:
    """The registered :class:`AffineSystem` that ``p`` names.

    Examples
    --------
    >>> system().domain  # zhang2008 is open-loop unstable from parts of [-1, 1]^2
    0.5
    """
    return _system(p.system)


def _system(name: str) -> AffineSystem:
    if name not in SYSTEMS:
        raise ValueError(f"system={name!r} is not known; allowed: {', '.join(sorted(SYSTEMS))}")
    return SYSTEMS[name]


def _ops(x: Any) -> SimpleNamespace:
    """numpy or torch namespace for ``x`` (casadi goes through :func:`casadi_step`)."""
    if type(x).__module__.startswith("torch"):
        import torch

        return SimpleNamespace(sin=torch.sin, cos=torch.cos, exp=torch.exp,
                               stack=lambda items: torch.stack(items, dim=-1))
    return SimpleNamespace(sin=np.sin, cos=np.cos, exp=np.exp,
                           stack=lambda items: np.stack(np.broadcast_arrays(*items), axis=-1))


def _as_state(x: Any) -> Any:
    return x if type(x).__module__.startswith("torch") else np.asarray(x, dtype=float)


def drift(x: Any, p: Nonlinear2Params = DEFAULT) -> Any:
    """``f(x)``, shape of ``x``.

    Examples
    --------
    >>> drift(np.array([0.0, 1.0]))
    array([-0.8       ,  0.95852902])
    """
    x = _as_state(x)
    o = _ops(x)
    return o.stack(list(system(p).f(x[..., 0], x[..., 1], o)))


def input_matrix(x: Any, p: Nonlinear2Params = DEFAULT) -> Any:
    """``g(x)``, shape ``(..., 2, 1)``.

    Examples
    --------
    >>> input_matrix(np.array([0.3, 2.0]))[:, 0]
    array([ 0., -2.])
    """
    x = _as_state(x)
    o = _ops(x)
    return o.stack(list(system(p).g(x[..., 0], x[..., 1], o)))[..., None]


def step(x: Any, u: Any, p: Nonlinear2Params = DEFAULT) -> Any:
    """One step ``f(x) + g(x) u``; ``x`` ``(..., 2)``, ``u`` ``(..., 1)``.

    Examples
    --------
    >>> step(np.zeros(2), np.array([5.0]))  # g(0) = 0 for zhang2008
    array([0., 0.])
    """
    x = _as_state(x)
    u = _as_state(u)
    return drift(x, p) + (input_matrix(x, p) * u[..., None, :]).sum(-1)


def utility(x: Any, u: Any, p: Nonlinear2Params = DEFAULT) -> Any:
    """``U(x, u) = q1 x1^2 + q2 x2^2 + r u^2`` (shape ``x.shape[:-1]``).

    Examples
    --------
    >>> float(utility(np.array([1.0, 2.0]), np.array([3.0])))
    14.0
    """
    x = _as_state(x)
    u = _as_state(u)
    return p.q1 * x[..., 0] ** 2 + p.q2 * x[..., 1] ** 2 + p.r * (u**2).sum(-1)


def _stack_rows(rows: tuple[tuple[Any, Any], tuple[Any, Any]], o: SimpleNamespace) -> Any:
    first, second = o.stack(list(rows[0])), o.stack(list(rows[1]))
    if type(first).__module__.startswith("torch"):
        import torch

        return torch.stack([first, second], dim=-2)
    return np.stack(np.broadcast_arrays(first, second), axis=-2)


def jacobian_x(x: Any, u: Any, p: Nonlinear2Params = DEFAULT) -> Any:
    """``d x(k+1) / d x(k) = df/dx + (dg/dx) u``, shape ``(..., 2, 2)``, row = output.

    Examples
    --------
    >>> jacobian_x(np.zeros(2), np.zeros(1))
    array([[ 0. , -0.8],
           [ 0.8,  0.8]])
    """
    x = _as_state(x)
    u = _as_state(u)
    o = _ops(x)
    s = system(p)
    a, b = x[..., 0], x[..., 1]
    return _stack_rows(s.f_jac(a, b, o), o) + _stack_rows(s.g_jac(a, b, o), o) * u[..., None]


def jacobian_u(x: Any, u: Any, p: Nonlinear2Params = DEFAULT) -> Any:
    """``d x(k+1) / d u(k) = g(x)``, shape ``(..., 2, 1)``.

    Examples
    --------
    >>> jacobian_u(np.array([0.0, 0.5]), np.zeros(1))[:, 0]
    array([ 0. , -0.5])
    """
    return input_matrix(x, p)


_CASADI = SimpleNamespace(sin=ca.sin, cos=ca.cos, exp=ca.exp)


def casadi_step(p: Nonlinear2Params = DEFAULT) -> ca.Function:
    """The step as a casadi ``Function`` ``(x, u) -> x_next`` (for exact AD Jacobians).

    Examples
    --------
    >>> fun = casadi_step()
    >>> x, u = ca.SX.sym("x", 2), ca.SX.sym("u", 1)
    >>> jac = ca.Function("j", [x, u], [ca.jacobian(fun(x, u), x)])
    >>> np.array(jac([0.0, 0.0], [0.0]))
    array([[ 0. , -0.8],
           [ 0.8,  0.8]])
    """
    s = system(p)
    x, u = ca.SX.sym("x", 2), ca.SX.sym("u", 1)
    f1, f2 = s.f(x[0], x[1], _CASADI)
    g1, g2 = s.g(x[0], x[1], _CASADI)
    return ca.Function(f"{s.name}_step", [x, u], [ca.vertcat(f1 + g1 * u[0], f2 + g2 * u[0])],
                       ["x", "u"], ["x_next"])


def equilibrium(p: Nonlinear2Params = DEFAULT) -> tuple[np.ndarray, np.ndarray]:
    """The origin with zero input (every registered system has ``f(0) = 0``).

    Examples
    --------
    >>> equilibrium()[0]
    array([0., 0.])
    """
    return np.zeros(2), np.zeros(1)


def linearize(x: np.ndarray | None = None, u: np.ndarray | None = None,
              p: Nonlinear2Params = DEFAULT) -> control.StateSpace:
    """The discrete-time (``dt = 1``) linearisation at ``(x, u)``, the origin by default.

    Examples
    --------
    >>> sys = linearize(p=params(system="altamimi2008"))
    >>> sys.B[:, 0], sys.dt
    (array([ 0. , -0.2]), 1)
    """
    x0, u0 = equilibrium(p)
    x0 = x0 if x is None else np.asarray(x, float)
    u0 = u0 if u is None else np.asarray(u, float)
    return control.ss(jacobian_x(x0, u0, p), jacobian_u(x0, u0, p), np.eye(2), np.zeros((2, 1)),
                      dt=1, states=list(STATES), inputs=list(INPUTS), outputs=list(OUTPUTS),
                      name=system(p).name)


def cost_weights(p: Nonlinear2Params = DEFAULT) -> tuple[np.ndarray, np.ndarray]:
    """``(Q, R)`` of the utility.

    Examples
    --------
    >>> cost_weights()[0]
    array([[1., 0.],
           [0., 1.]])
    """
    return np.diag([p.q1, p.q2]), np.array([[p.r]])


def discounted_lq_value(gamma: float, p: Nonlinear2Params = DEFAULT) -> np.ndarray:
    """``P`` of the discounted LQ problem of the linearisation: ``V(x) ~ x' P x`` near the origin.

    The discounted DARE (``sqrt(gamma) A``, ``sqrt(gamma) B``); when ``B = 0`` (zhang2008) it is
    the discounted Lyapunov equation ``P = Q + gamma A' P A``.

    Examples
    --------
    >>> np.round(discounted_lq_value(0.95, params(system="altamimi2008")), 4) + 0.0
    array([[1.0395, 0.    ],
           [0.    , 1.    ]])
    """
    if not (isinstance(gamma, (int, float)) and 0 < gamma <= 1 and math.isfinite(gamma)):
        raise ValueError(f"gamma={gamma!r} is not allowed; allowed: a number in (0, 1]")
    import scipy.linalg

    lin = linearize(p=p)
    q, r = cost_weights(p)
    a, b = math.sqrt(gamma) * lin.A, math.sqrt(gamma) * lin.B
    if not np.any(b):
        return scipy.linalg.solve_discrete_lyapunov(a.T, q)
    return scipy.linalg.solve_discrete_are(a, b, q, r)
